//! Records turned into the tensors one forward pass takes: per-node features, graph, targets.

use candle_core::{Device, Tensor};

use crate::config::ModelConfig;
use crate::error::ModelError;
use crate::graph::KnnGraph;
use crate::layers::GraphContext;
use crate::sample::{Pose7, Sample, centroid, contact_labels, palm_present};

/// Features per node of the cloud's geometry: centred xyz, centroid (both in model units).
pub(crate) const GEOMETRY: usize = 6;
/// Features per node of the two palms.
pub(crate) const PALMS: usize = 14;
/// Features per node of the subgoal transform.
pub(crate) const TRANSFORM: usize = 7;

/// A batch of records ready for the model.
#[derive(Debug)]
pub struct Batch {
    pub(crate) clouds: usize,
    pub(crate) points: usize,
    /// [nodes, 6]
    pub(crate) geometry: Tensor,
    /// [nodes, 1]
    pub(crate) mask: Tensor,
    /// [nodes, 14]
    pub(crate) palms: Tensor,
    /// [nodes, 7]
    pub(crate) transform: Tensor,
    pub(crate) graph: GraphContext,
    pub(crate) targets: Targets,
}

/// What the decoder is trained to reproduce.
#[derive(Debug)]
pub(crate) struct Targets {
    /// [clouds, points]
    pub(crate) mask: Tensor,
    /// [clouds, points, 2]: right, left
    pub(crate) existence: Tensor,
    /// [clouds, 1, 2]: 1 where the palm is used
    pub(crate) presence: Tensor,
    /// [clouds, 1, 2, 7]: palm pose relative to the centroid, model units
    pub(crate) palms: Tensor,
    /// [clouds, 7]
    pub(crate) transform: Tensor,
    /// Host copies for the metrics.
    pub(crate) host: Vec<HostTargets>,
}

/// One record's targets on the host, for the validation metrics.
#[derive(Debug, Clone)]
pub(crate) struct HostTargets {
    pub(crate) centroid: [f32; 3],
    pub(crate) mask: Vec<bool>,
    pub(crate) existence: [Vec<bool>; 2],
    pub(crate) palms: [Option<Pose7>; 2],
}

/// Centroid and per-node geometry features of one cloud.
pub(crate) fn cloud_geometry(points: &[[f32; 3]], scale: f32) -> ([f32; 3], Vec<f32>) {
    let c = centroid(points);
    let mut f = Vec::with_capacity(points.len() * GEOMETRY);
    for p in points {
        f.extend((0..3).map(|a| (p[a] - c[a]) / scale));
        f.extend((0..3).map(|a| c[a] / scale));
    }
    (c, f)
}

/// A palm pose relative to the centroid in model units; zeros stay zeros (unused palm).
fn palm_feature(pose: &Pose7, c: &[f32; 3], scale: f32) -> [f32; 7] {
    if !palm_present(pose) {
        return [0.0; 7];
    }
    let mut f = *pose;
    for a in 0..3 {
        f[a] = (pose[a] - c[a]) / scale;
    }
    f
}

/// The subgoal transform in model units.
pub(crate) fn transform_feature(t: &Pose7, scale: f32) -> [f32; 7] {
    let mut f = *t;
    for v in f.iter_mut().take(3) {
        *v /= scale;
    }
    f
}

impl Batch {
    /// Builds a batch from records, checking each against the config.
    pub fn new(samples: &[&Sample], config: &ModelConfig) -> Result<Self, ModelError> {
        if samples.is_empty() {
            return Err(ModelError::EmptyBatch);
        }
        let n = config.num_points;
        let s = config.length_scale_m;
        let dev = Device::Cpu;
        let mut geometry = Vec::new();
        let mut relative = Vec::new();
        let (mut mask, mut palms, mut transform): (Vec<f32>, Vec<f32>, Vec<f32>) =
            (Vec::new(), Vec::new(), Vec::new());
        let mut t_mask: Vec<f32> = Vec::new();
        let mut t_exist: Vec<f32> = Vec::new();
        let mut t_presence: Vec<f32> = Vec::new();
        let mut t_palms: Vec<f32> = Vec::new();
        let mut t_transform: Vec<f32> = Vec::new();
        let mut graphs = Vec::with_capacity(samples.len());
        let mut host = Vec::with_capacity(samples.len());
        for (index, sample) in samples.iter().enumerate() {
            sample
                .validate(n)
                .map_err(|source| ModelError::Sample { index, source })?;
            let (c, g) = cloud_geometry(&sample.points, s);
            for chunk in g.chunks(GEOMETRY) {
                relative.extend_from_slice(&chunk[..3]);
            }
            geometry.extend(g);
            let pf: Vec<[f32; 7]> = sample
                .palms()
                .iter()
                .map(|p| palm_feature(p, &c, s))
                .collect();
            let tf = transform_feature(&sample.transform, s);
            let labels: Vec<Vec<bool>> = sample
                .palms()
                .iter()
                .map(|p| {
                    if palm_present(p) {
                        contact_labels(&sample.points, [p[0], p[1], p[2]], config.contact_points)
                    } else {
                        vec![false; n]
                    }
                })
                .collect();
            for i in 0..n {
                let bit = if sample.mask[i] { 1.0 } else { 0.0 };
                mask.push(bit);
                t_mask.push(bit);
                palms.extend(pf.iter().flatten());
                transform.extend(tf);
                t_exist.extend(labels.iter().map(|l| if l[i] { 1.0f32 } else { 0.0 }));
            }
            t_presence.extend(
                sample
                    .palms()
                    .iter()
                    .map(|p| if palm_present(p) { 1.0f32 } else { 0.0 }),
            );
            t_palms.extend(pf.iter().flatten());
            t_transform.extend(tf);
            graphs.push(KnnGraph::of_cloud(&sample.points, config.knn_k));
            host.push(HostTargets {
                centroid: c,
                mask: sample.mask.clone(),
                existence: [labels[0].clone(), labels[1].clone()],
                palms: [
                    palm_present(&sample.palm_right).then_some(sample.palm_right),
                    palm_present(&sample.palm_left).then_some(sample.palm_left),
                ],
            });
        }
        let b = samples.len();
        let nodes = b * n;
        let graph = KnnGraph::batch(&graphs.iter().collect::<Vec<_>>(), n);
        let relative = Tensor::from_vec(relative, (nodes, 3), &dev)?;
        Ok(Self {
            clouds: b,
            points: n,
            geometry: Tensor::from_vec(geometry, (nodes, GEOMETRY), &dev)?,
            mask: Tensor::from_vec(mask, (nodes, 1), &dev)?,
            palms: Tensor::from_vec(palms, (nodes, PALMS), &dev)?,
            transform: Tensor::from_vec(transform, (nodes, TRANSFORM), &dev)?,
            graph: GraphContext::new(&graph, n, config.heads, relative)?,
            targets: Targets {
                mask: Tensor::from_vec(t_mask, (b, n), &dev)?,
                existence: Tensor::from_vec(t_exist, (b, n, 2), &dev)?,
                presence: Tensor::from_vec(t_presence, (b, 1, 2), &dev)?,
                palms: Tensor::from_vec(t_palms, (b, 1, 2, 7), &dev)?,
                transform: Tensor::from_vec(t_transform, (b, 7), &dev)?,
                host,
            },
        })
    }

    /// Number of records.
    pub fn len(&self) -> usize {
        self.clouds
    }

    /// Whether the batch holds no record (never true for a built batch).
    pub fn is_empty(&self) -> bool {
        self.clouds == 0
    }
}
