//! The per-point message-passing stacks: GAT layers or PointNet++ set abstraction, with residuals.

use candle_core::{Result, Tensor};
use rand_chacha::ChaCha8Rng;

use crate::config::EncoderKind;
use crate::gat_op::{ATTENTION_SLOPE, GatAttention, gat_attention};
use crate::graph::KnnGraph;
use crate::max_op::{NeighbourMax, neighbour_max};
use crate::params::{Linear, ParamSet};

/// A batch's graph in the forms the layers use.
#[derive(Debug, Clone)]
pub struct GraphContext {
    /// The fused attention op, carrying the neighbour lists.
    pub(crate) attention: GatAttention,
    /// The fused neighbourhood max of the set-abstraction layers.
    pub(crate) max: NeighbourMax,
    /// Per node: its position relative to the cloud centroid, in model units [nodes, 3].
    pub(crate) relative: Tensor,
    /// Points per cloud (the nodes are whole clouds one after another).
    pub(crate) points: usize,
}

impl GraphContext {
    /// Builds the context for `graph` with per-node relative positions `relative` [nodes, 3].
    pub(crate) fn new(
        graph: &KnnGraph,
        points: usize,
        heads: usize,
        relative: Tensor,
    ) -> Result<Self> {
        let max = NeighbourMax::new(&graph.neighbours, graph.k)?;
        let attention = GatAttention::new(&graph.neighbours, graph.k, heads, ATTENTION_SLOPE)?;
        Ok(Self {
            attention,
            max,
            relative,
            points,
        })
    }
}

/// One residual layer: `h + relu(local(h) + global(max over the cloud of h))`.
#[derive(Debug, Clone)]
struct Layer {
    local: Local,
    global: Linear,
}

#[derive(Debug, Clone)]
enum Local {
    Gat {
        project: Linear,
        score_src: Tensor,
        score_dst: Tensor,
        bias: Tensor,
    },
    SetAbstraction {
        features: Linear,
        positions: Linear,
    },
}

/// `layers` residual message-passing layers of width `hidden`.
#[derive(Debug, Clone)]
pub struct Stack {
    layers: Vec<Layer>,
}

impl Stack {
    /// Creates the stack's parameters under `name`.
    pub(crate) fn new(
        params: &mut ParamSet,
        name: &str,
        kind: EncoderKind,
        hidden: usize,
        layers: usize,
        heads: usize,
        rng: &mut ChaCha8Rng,
    ) -> Result<Self> {
        let bound = 1.0 / (hidden as f32).sqrt();
        let layers = (0..layers)
            .map(|l| {
                let name = format!("{name}.{l}");
                let local = match kind {
                    EncoderKind::Gat => Local::Gat {
                        project: params.linear(
                            &format!("{name}.project"),
                            hidden,
                            hidden,
                            false,
                            rng,
                        )?,
                        score_src: params.uniform(
                            format!("{name}.score_src"),
                            &[hidden, heads],
                            bound,
                            rng,
                        )?,
                        score_dst: params.uniform(
                            format!("{name}.score_dst"),
                            &[hidden, heads],
                            bound,
                            rng,
                        )?,
                        bias: params.uniform(format!("{name}.bias"), &[hidden], 0.0, rng)?,
                    },
                    EncoderKind::Pointnet2 => Local::SetAbstraction {
                        features: params.linear(
                            &format!("{name}.features"),
                            hidden,
                            hidden,
                            true,
                            rng,
                        )?,
                        positions: params.linear(
                            &format!("{name}.positions"),
                            3,
                            hidden,
                            false,
                            rng,
                        )?,
                    },
                };
                let global =
                    params.linear(&format!("{name}.global"), hidden, hidden, false, rng)?;
                Ok(Layer { local, global })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Self { layers })
    }

    /// Runs the stack on node features `h` [nodes, hidden].
    pub(crate) fn forward(&self, mut h: Tensor, graph: &GraphContext) -> Result<Tensor> {
        for layer in &self.layers {
            let (nodes, hidden) = h.dims2()?;
            let clouds = nodes / graph.points.max(1);
            let pooled = h.reshape((clouds, graph.points, hidden))?.max(1)?;
            let global = layer.global.forward(&pooled)?.unsqueeze(1)?;
            let local = match &layer.local {
                Local::Gat {
                    project,
                    score_src,
                    score_dst,
                    bias,
                } => {
                    let x = project.forward(&h)?;
                    let s = x.matmul(score_src)?;
                    let d = x.matmul(score_dst)?;
                    gat_attention(&x, &s, &d, &graph.attention)?.broadcast_add(bias)?
                }
                Local::SetAbstraction {
                    features,
                    positions,
                } => {
                    // max_j (W h_j + P (p_j − p_i)) = max_j (W h_j + P p_j) − P p_i
                    let own = positions.forward(&graph.relative)?;
                    let u = (features.forward(&h)? + &own)?;
                    (neighbour_max(&u, &graph.max)? - own)?
                }
            };
            let update = local
                .reshape((clouds, graph.points, hidden))?
                .broadcast_add(&global)?;
            h = (h + update.relu()?.reshape((nodes, hidden))?)?;
        }
        Ok(h)
    }
}
