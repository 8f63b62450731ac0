//! Decoder-only inference: K latent draws for one cloud as one batch, and the helpers that turn a
//! draw into skill parameters (top-k mask, best-ranked palms as world-frame poses).

use std::time::{Duration, Instant};

use candle_core::{Device, Tensor};
use rand_chacha::ChaCha8Rng;

use crate::batch::{TRANSFORM, cloud_geometry, transform_feature};
use crate::config::{LatentMode, SubgoalMode};
use crate::cvae::{Cvae, SubgoalInput, standard_normal};
use crate::error::ModelError;
use crate::graph::KnnGraph;
use crate::layers::GraphContext;
use crate::sample::top_k_indices;
use crate::sample::{Pose7, Sample, SampleError};

/// One latent draw's outputs for the query cloud.
#[derive(Debug, Clone, PartialEq)]
pub struct Draw {
    /// Per point, the logit of ending on the table (`mask` subgoal mode).
    pub mask_logits: Option<Vec<f32>>,
    /// Per point, contact-ranking logits for the right and the left palm.
    pub existence_logits: Vec<[f32; 2]>,
    /// Per point, the proposed right and left palm: position relative to the centroid (m), raw quaternion.
    pub palms: Vec<[Pose7; 2]>,
    /// The directly regressed subgoal T, world frame, unit quaternion (`direct_t` mode).
    pub transform: Option<Pose7>,
}

/// A palm taken from the best-ranked point's proposal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PalmProposal {
    /// World-frame pose: centroid added back, unit quaternion.
    pub pose: Pose7,
    /// Index of the point whose proposal it is.
    pub point: usize,
    /// That point's existence logit.
    pub logit: f32,
}

/// A subgoal fixed in advance, for which a conditional model proposes palms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GivenSubgoal<'a> {
    /// Per point: does it end on the table (a `mask` model).
    Mask(&'a [bool]),
    /// The subgoal transform T, world frame (a `direct_t` model).
    Transform(Pose7),
}

/// Where the time of one inference went.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct InferTiming {
    /// The cloud's once-per-job part: centroid, features, kNN graph, the decoder's geometry
    /// projection.
    pub graph: Duration,
    /// The decoder over all draws as one batch, and reading its outputs back.
    pub decoder: Duration,
}

/// The K draws for one cloud.
#[derive(Debug, Clone, PartialEq)]
pub struct Inference {
    /// Centroid of the query cloud, world frame.
    pub centroid: [f32; 3],
    /// One entry per latent draw.
    pub draws: Vec<Draw>,
}

impl Draw {
    /// The `k` points with the largest mask logits as a mask (`None` without a mask head).
    pub fn top_k_mask(&self, k: usize) -> Option<Vec<bool>> {
        let logits = self.mask_logits.as_ref()?;
        let mut mask = vec![false; logits.len()];
        for i in top_k_indices(logits, k) {
            mask[i] = true;
        }
        Some(mask)
    }

    /// Right and left palm from the proposals of the points ranked best for each.
    pub fn best_palms(&self, centroid: [f32; 3]) -> [Option<PalmProposal>; 2] {
        [0, 1].map(|side| {
            let (point, logit) = self
                .existence_logits
                .iter()
                .enumerate()
                .map(|(i, l)| (i, l[side]))
                .fold(None, |best: Option<(usize, f32)>, (i, l)| match best {
                    Some((_, b)) if b >= l => best,
                    _ if l.is_nan() => best,
                    _ => Some((i, l)),
                })?;
            let p = self.palms.get(point)?[side];
            Some(PalmProposal {
                pose: world_pose(&p, centroid)?,
                point,
                logit,
            })
        })
    }
}

/// Pose relative to the centroid → world frame, quaternion normalised (`None` for a zero quaternion).
fn world_pose(relative: &Pose7, centroid: [f32; 3]) -> Option<Pose7> {
    let norm = relative[3..].iter().map(|v| v * v).sum::<f32>().sqrt();
    if !norm.is_finite() || norm < 1e-9 {
        return None;
    }
    let mut p = *relative;
    for a in 0..3 {
        p[a] += centroid[a];
    }
    for v in &mut p[3..] {
        *v /= norm;
    }
    Some(p)
}

impl Cvae {
    /// Runs the decoder for `draws` latents from the prior, drawn from `rng`.
    pub fn infer(
        &self,
        points: &[[f32; 3]],
        draws: usize,
        rng: &mut ChaCha8Rng,
    ) -> Result<Inference, ModelError> {
        self.infer_with_latents(points, &self.prior_latents(draws, rng))
    }

    /// `draws` latents from the prior N(0, I), row-major (`draws × latent_width` values), as
    /// [`Cvae::infer`] draws them.
    pub fn prior_latents(&self, draws: usize, rng: &mut ChaCha8Rng) -> Vec<f32> {
        standard_normal(rng, draws * self.latent_width())
    }

    /// Runs the decoder for the given latents (`draws × latent_width` values, row-major).
    ///
    /// The graph and the cloud's own features are computed once; the draws run as one batch.
    pub fn infer_with_latents(
        &self,
        points: &[[f32; 3]],
        latents: &[f32],
    ) -> Result<Inference, ModelError> {
        self.infer_timed(points, latents, None).map(|(out, _)| out)
    }

    /// Runs the decoder for the given latents with the palm decoder conditioned on `given`
    /// instead of the subgoal branch's own prediction: palms for a subgoal fixed in advance.
    ///
    /// Only the `conditional` variant conditions its palms on the subgoal; `given` must be a mask
    /// of the cloud's length for a `mask` model and a transform for a `direct_t` one.
    pub fn infer_given(
        &self,
        points: &[[f32; 3]],
        latents: &[f32],
        given: GivenSubgoal<'_>,
    ) -> Result<Inference, ModelError> {
        self.infer_timed(points, latents, Some(given))
            .map(|(out, _)| out)
    }

    /// [`Cvae::infer_with_latents`] (or [`Cvae::infer_given`] with `given`) and where its time went.
    pub fn infer_timed(
        &self,
        points: &[[f32; 3]],
        latents: &[f32],
        given: Option<GivenSubgoal<'_>>,
    ) -> Result<(Inference, InferTiming), ModelError> {
        let started = Instant::now();
        let config = self.config();
        let n = config.num_points;
        let width = self.latent_width();
        check_cloud(points, n)?;
        if latents.is_empty() {
            return Err(ModelError::EmptyBatch);
        }
        if !latents.len().is_multiple_of(width) {
            return Err(ModelError::LatentWidth {
                found: latents.len(),
                expected: width,
            });
        }
        let draws = latents.len() / width;
        let scale = config.length_scale_m;
        let subgoal = match given {
            None => SubgoalInput::Predicted,
            Some(given) => SubgoalInput::Given(self.given_features(given, draws)?),
        };
        let (centroid, geometry) = cloud_geometry(points, scale);
        let dev = Device::Cpu;
        let relative: Vec<f32> = geometry.chunks(6).flat_map(|c| c[..3].to_vec()).collect();
        let geometry = Tensor::from_vec(geometry, (n, 6), &dev)?;
        let base = self.decoder_base(&geometry, 1, n)?;
        let graph = KnnGraph::of_cloud(points, config.knn_k).repeated(draws, n);
        let relative = Tensor::from_vec(relative, (n, 3), &dev)?.repeat((draws, 1))?;
        let graph = GraphContext::new(&graph, n, config.heads, relative)?;
        let graph_done = Instant::now();
        let z = Tensor::from_slice(latents, (draws, width), &dev)?;
        let per_branch = (0..width / config.latent_dim)
            .map(|b| z.narrow(1, b * config.latent_dim, config.latent_dim))
            .collect::<candle_core::Result<Vec<_>>>()?;
        let decoded = self.decode_with(&base, &per_branch, &graph, draws, n, subgoal)?;

        let mask = decoded
            .mask_logits
            .as_ref()
            .map(|m| m.to_vec2::<f32>())
            .transpose()?;
        let transform = decoded
            .transform
            .as_ref()
            .map(|t| t.to_vec2::<f32>())
            .transpose()?;
        let existence = decoded.existence_logits.flatten_all()?.to_vec1::<f32>()?;
        let palms = decoded.palms.flatten_all()?.to_vec1::<f32>()?;
        let draws = (0..draws)
            .map(|k| Draw {
                mask_logits: mask.as_ref().map(|m| m[k].clone()),
                existence_logits: (0..n)
                    .map(|i| [existence[(k * n + i) * 2], existence[(k * n + i) * 2 + 1]])
                    .collect(),
                palms: (0..n)
                    .map(|i| {
                        [0, 1].map(|side| {
                            let at = ((k * n + i) * 2 + side) * 7;
                            let mut p = [0.0; 7];
                            p.copy_from_slice(&palms[at..at + 7]);
                            for v in &mut p[..3] {
                                *v *= scale;
                            }
                            p
                        })
                    })
                    .collect(),
                transform: transform.as_ref().and_then(|t| {
                    let mut p = [0.0; 7];
                    p.copy_from_slice(&t[k][..7]);
                    for v in &mut p[..3] {
                        *v *= scale;
                    }
                    world_pose(&p, [0.0; 3])
                }),
            })
            .collect();
        let timing = InferTiming {
            graph: graph_done - started,
            decoder: graph_done.elapsed(),
        };
        Ok((Inference { centroid, draws }, timing))
    }

    /// The palm decoder's subgoal input for `given`, repeated for `draws` draws.
    fn given_features(&self, given: GivenSubgoal<'_>, draws: usize) -> Result<Tensor, ModelError> {
        let config = self.config();
        let n = config.num_points;
        if config.latent != LatentMode::Conditional {
            return Err(ModelError::GivenSubgoal(format!(
                "a {} model's palms do not depend on the subgoal",
                config.variant_name()
            )));
        }
        let dev = Device::Cpu;
        let per_cloud = match (given, config.subgoal) {
            (GivenSubgoal::Mask(mask), SubgoalMode::Mask) => {
                if mask.len() != n {
                    return Err(ModelError::GivenSubgoal(format!(
                        "a mask of {} entries for {n} points",
                        mask.len()
                    )));
                }
                let bits: Vec<f32> = mask.iter().map(|m| f32::from(u8::from(*m))).collect();
                Tensor::from_vec(bits, (n, 1), &dev)?
            }
            (GivenSubgoal::Transform(t), SubgoalMode::DirectT) => {
                if !t.iter().all(|v| v.is_finite()) {
                    return Err(ModelError::GivenSubgoal(
                        "the transform holds a NaN or infinite value".into(),
                    ));
                }
                let f = transform_feature(&t, config.length_scale_m);
                Tensor::from_slice(&f, (1, TRANSFORM), &dev)?.repeat((n, 1))?
            }
            (GivenSubgoal::Mask(_), SubgoalMode::DirectT) => {
                return Err(ModelError::GivenSubgoal(
                    "a mask for a direct_t model (give the transform)".into(),
                ));
            }
            (GivenSubgoal::Transform(_), SubgoalMode::Mask) => {
                return Err(ModelError::GivenSubgoal(
                    "a transform for a mask model (give the mask)".into(),
                ));
            }
        };
        Ok(per_cloud.repeat((draws, 1))?)
    }
}

fn check_cloud(points: &[[f32; 3]], n: usize) -> Result<(), ModelError> {
    let probe = Sample {
        points: points.to_vec(),
        mask: vec![false; points.len()],
        ..Default::default()
    };
    probe
        .validate(n)
        .map_err(|source: SampleError| ModelError::Sample { index: 0, source })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn top_k_takes_the_largest_and_breaks_ties_low() {
        assert_eq!(
            top_k_indices(&[0.1, 3.0, -1.0, 3.0, f32::NAN, 2.0], 3),
            vec![1, 3, 5]
        );
        let d = Draw {
            mask_logits: Some(vec![0.0, 5.0, 1.0, 4.0]),
            existence_logits: vec![],
            palms: vec![],
            transform: None,
        };
        assert_eq!(d.top_k_mask(2), Some(vec![false, true, false, true]));
        assert_eq!(
            d.top_k_mask(10).map(|m| m.iter().filter(|b| **b).count()),
            Some(4)
        );
    }

    #[test]
    fn best_palms_take_the_best_ranked_points_proposal_in_the_world_frame() {
        let palm = |x: f32| [x, 0.0, 0.0, 0.0, 0.0, 0.0, 2.0];
        let d = Draw {
            mask_logits: None,
            existence_logits: vec![[0.0, 9.0], [5.0, 1.0], [2.0, f32::NAN]],
            palms: vec![
                [palm(0.1), palm(0.2)],
                [palm(0.3), palm(0.4)],
                [palm(0.5), palm(0.6)],
            ],
            transform: None,
        };
        let [right, left] = d.best_palms([1.0, 2.0, 3.0]);
        let right = right.unwrap();
        assert_eq!(right.point, 1);
        assert_eq!(right.logit, 5.0);
        assert!((right.pose[0] - 1.3).abs() < 1e-6 && right.pose[1] == 2.0 && right.pose[2] == 3.0);
        assert_eq!(&right.pose[3..], &[0.0, 0.0, 0.0, 1.0]);
        assert_eq!(left.unwrap().point, 0);
        let empty = Draw {
            mask_logits: None,
            existence_logits: vec![],
            palms: vec![],
            transform: None,
        };
        assert_eq!(empty.best_palms([0.0; 3]), [None, None]);
    }
}

#[cfg(test)]
mod model_tests {
    use crate::Cvae;
    use crate::synthetic::cuboid_dataset;
    use crate::test_support::{all_variants, tiny_config};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn inference_returns_one_draw_per_latent_with_world_frame_palms() {
        let cloud = cuboid_dataset(1, 32, 3).remove(0).points;
        for config in all_variants() {
            let model = Cvae::new(&config, 1).unwrap();
            let mut rng = ChaCha8Rng::seed_from_u64(2);
            let out = model.infer(&cloud, 5, &mut rng).unwrap();
            assert_eq!(out.draws.len(), 5);
            for d in &out.draws {
                assert_eq!(d.existence_logits.len(), 32);
                assert_eq!(d.palms.len(), 32);
                assert_eq!(
                    d.top_k_mask(6).map(|m| m.iter().filter(|b| **b).count()),
                    d.mask_logits.as_ref().map(|_| 6)
                );
                for palm in d.best_palms(out.centroid).into_iter().flatten() {
                    let norm: f32 = palm.pose[3..].iter().map(|v| v * v).sum();
                    assert!((norm - 1.0).abs() < 1e-5);
                }
                if let Some(t) = d.transform {
                    let norm: f32 = t[3..].iter().map(|v| v * v).sum();
                    assert!((norm - 1.0).abs() < 1e-5);
                }
            }
        }
    }

    #[test]
    fn draws_in_one_batch_equal_draws_run_one_by_one() {
        let cloud = cuboid_dataset(1, 32, 3).remove(0).points;
        let model = Cvae::new(&tiny_config(), 1).unwrap();
        let z: Vec<f32> = (0..3 * model.latent_width())
            .map(|i| (i as f32 * 0.37).sin())
            .collect();
        let together = model.infer_with_latents(&cloud, &z).unwrap();
        for (k, draw) in together.draws.iter().enumerate() {
            let w = model.latent_width();
            let alone = model
                .infer_with_latents(&cloud, &z[k * w..(k + 1) * w])
                .unwrap();
            let (a, b) = (
                draw.mask_logits.as_ref().unwrap(),
                alone.draws[0].mask_logits.as_ref().unwrap(),
            );
            assert!(a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-5));
        }
    }

    #[test]
    fn a_conditional_model_given_its_own_predicted_mask_proposes_the_same_palms() {
        use crate::config::{LatentMode, SubgoalMode};
        use crate::infer::GivenSubgoal;
        let cloud = cuboid_dataset(1, 32, 3).remove(0).points;
        let config = crate::ModelConfig {
            latent: LatentMode::Conditional,
            ..tiny_config()
        };
        let model = Cvae::new(&config, 5).unwrap();
        let z: Vec<f32> = (0..model.latent_width())
            .map(|i| (i as f32 * 0.7).sin())
            .collect();
        let free = model.infer_with_latents(&cloud, &z).unwrap();
        let own = free.draws[0].top_k_mask(config.mask_top_k).unwrap();
        let given = model
            .infer_given(&cloud, &z, GivenSubgoal::Mask(&own))
            .unwrap();
        assert_eq!(given.draws[0].palms, free.draws[0].palms);
        let other: Vec<bool> = own.iter().map(|b| !b).collect();
        let moved = model
            .infer_given(&cloud, &z, GivenSubgoal::Mask(&other))
            .unwrap();
        assert_ne!(moved.draws[0].palms, free.draws[0].palms);

        let direct = Cvae::new(
            &crate::ModelConfig {
                latent: LatentMode::Conditional,
                subgoal: SubgoalMode::DirectT,
                ..tiny_config()
            },
            5,
        )
        .unwrap();
        let t = |x: f32| [x, 0.0, 0.02, 0.0, 0.0, 0.0, 1.0];
        let a = direct
            .infer_given(&cloud, &z, GivenSubgoal::Transform(t(0.1)))
            .unwrap();
        let b = direct
            .infer_given(&cloud, &z, GivenSubgoal::Transform(t(0.3)))
            .unwrap();
        assert_ne!(a.draws[0].palms, b.draws[0].palms);
    }

    #[test]
    fn a_given_subgoal_the_model_cannot_condition_on_is_refused() {
        use crate::config::{LatentMode, SubgoalMode};
        use crate::infer::GivenSubgoal;
        let cloud = cuboid_dataset(1, 32, 3).remove(0).points;
        let mask = vec![false; 32];
        let z = vec![0.0; 8];
        let joint = Cvae::new(&tiny_config(), 1).unwrap();
        let e = joint
            .infer_given(&cloud, &z[..4], GivenSubgoal::Mask(&mask))
            .unwrap_err();
        assert!(e.to_string().contains("joint/mask/gat"), "{e}");
        let conditional = Cvae::new(
            &crate::ModelConfig {
                latent: LatentMode::Conditional,
                ..tiny_config()
            },
            1,
        )
        .unwrap();
        let t = GivenSubgoal::Transform([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
        assert!(conditional.infer_given(&cloud, &z, t).is_err());
        assert!(
            conditional
                .infer_given(&cloud, &z, GivenSubgoal::Mask(&mask[..5]))
                .is_err()
        );
        let direct = Cvae::new(
            &crate::ModelConfig {
                latent: LatentMode::Conditional,
                subgoal: SubgoalMode::DirectT,
                ..tiny_config()
            },
            1,
        )
        .unwrap();
        assert!(
            direct
                .infer_given(&cloud, &z, GivenSubgoal::Mask(&mask))
                .is_err()
        );
        let nan = GivenSubgoal::Transform([f32::NAN, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
        assert!(direct.infer_given(&cloud, &z, nan).is_err());
    }

    #[test]
    fn inference_refuses_a_cloud_of_the_wrong_size_and_bad_latents() {
        let model = Cvae::new(&tiny_config(), 1).unwrap();
        let cloud = cuboid_dataset(1, 31, 3).remove(0).points;
        assert!(model.infer_with_latents(&cloud, &[0.0; 4]).is_err());
        let cloud = cuboid_dataset(1, 32, 3).remove(0).points;
        assert!(model.infer_with_latents(&cloud, &[0.0; 5]).is_err());
        assert!(model.infer_with_latents(&cloud, &[]).is_err());
        let mut bad = cloud.clone();
        bad[3][1] = f32::INFINITY;
        assert!(model.infer_with_latents(&bad, &[0.0; 4]).is_err());
    }
}
