//! The CVAE: one or two encoder/decoder branches over the cloud graph, per the variant.

use candle_core::{Device, Tensor};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use crate::batch::{Batch, GEOMETRY, PALMS, TRANSFORM};
use crate::config::{LatentMode, ModelConfig, SubgoalMode};
use crate::error::ModelError;
use crate::layers::{GraphContext, Stack};
use crate::params::{Linear, ParamSet};

/// What a conditional palm decoder sees as the subgoal.
pub(crate) enum SubgoalInput<'a> {
    /// Training: the batch's true subgoal.
    Teacher(&'a Batch),
    /// Inference: the subgoal branch's own prediction (top-k mask or the predicted T).
    Predicted,
    /// Inference for a fixed subgoal: per-node features, [nodes, 1] mask bits or [nodes, 7] T.
    Given(Tensor),
}

/// Whether the latent is sampled (training) or its mean used (validation).
pub enum Noise<'a> {
    /// z = μ.
    Mean,
    /// z = μ + σ ε, ε standard normal from the generator.
    Sample(&'a mut ChaCha8Rng),
}

/// Which inputs an encoder sees besides the geometry.
#[derive(Debug, Clone, Copy)]
struct Inputs {
    mask: bool,
    palms: bool,
    transform: bool,
}

impl Inputs {
    fn width(self) -> usize {
        GEOMETRY
            + usize::from(self.mask)
            + PALMS * usize::from(self.palms)
            + TRANSFORM * usize::from(self.transform)
    }
}

#[derive(Debug, Clone)]
struct Heads {
    mask: Option<Linear>,
    transform: Option<Linear>,
    /// Existence (2 per point) and palm proposals (14 per point).
    palms: Option<(Linear, Linear)>,
}

#[derive(Debug, Clone)]
struct Branch {
    inputs: Inputs,
    encoder_in: Linear,
    encoder: Stack,
    encoder_out: Linear,
    decoder_geometry: Linear,
    decoder_latent: Linear,
    /// Per-channel gain from the latent: the geometry features are scaled by `1 + gain(z)`.
    decoder_gain: Linear,
    /// The subgoal fed to a conditional palm decoder (mask bit or T per node).
    decoder_subgoal: Option<(SubgoalMode, Linear)>,
    decoder: Stack,
    heads: Heads,
}

/// What the decoder produced for `draws` clouds of `points` points.
#[derive(Debug, Clone)]
pub struct Decoded {
    /// [draws, points], in `mask` subgoal mode.
    pub mask_logits: Option<Tensor>,
    /// [draws, 7]: T in model units (pos / length scale, raw quaternion), in `direct_t` mode.
    pub transform: Option<Tensor>,
    /// [draws, points, 2]: contact ranking for the right and the left palm.
    pub existence_logits: Tensor,
    /// [draws, points, 2, 7]: per point, right and left palm relative to the centroid, model units.
    pub palms: Tensor,
}

/// A training forward pass: the decoded outputs and each branch's posterior (μ, log σ²).
#[derive(Debug)]
pub struct Forward {
    /// Decoder outputs.
    pub decoded: Decoded,
    /// Per branch: μ and log σ², [clouds, latent_dim] each.
    pub posteriors: Vec<(Tensor, Tensor)>,
}

/// The conditional VAE of `docs/architecture.md` §8 in the configured variant.
#[derive(Debug)]
pub struct Cvae {
    config: ModelConfig,
    params: ParamSet,
    branches: Vec<Branch>,
}

/// Per-cloud decoder features computed once for any number of draws: [clouds or 1, points, hidden].
pub(crate) struct DecoderBase {
    per_branch: Vec<Tensor>,
}

/// The subgoal heads of branch `name`: a mask logit or a direct T, as the variant asks.
fn subgoal_heads(
    config: &ModelConfig,
    params: &mut ParamSet,
    name: &str,
    rng: &mut ChaCha8Rng,
) -> candle_core::Result<Heads> {
    let h = config.hidden;
    Ok(Heads {
        mask: match config.subgoal {
            SubgoalMode::Mask => {
                Some(params.linear(&format!("{name}.head.mask"), h, 1, true, rng)?)
            }
            SubgoalMode::DirectT => None,
        },
        transform: match config.subgoal {
            SubgoalMode::DirectT => {
                Some(params.linear(&format!("{name}.head.transform"), h, 7, true, rng)?)
            }
            SubgoalMode::Mask => None,
        },
        palms: None,
    })
}

/// The palm heads of branch `name`: the existence logits and the palm proposals.
fn palm_heads(
    config: &ModelConfig,
    params: &mut ParamSet,
    name: &str,
    rng: &mut ChaCha8Rng,
) -> candle_core::Result<(Linear, Linear)> {
    let h = config.hidden;
    Ok((
        params.linear(&format!("{name}.head.existence"), h, 2, true, rng)?,
        params.linear(&format!("{name}.head.palms"), h, 14, true, rng)?,
    ))
}

impl Cvae {
    /// Builds the model with weights drawn from `seed`.
    pub fn new(config: &ModelConfig, seed: u64) -> Result<Self, ModelError> {
        Self::build(config, seed, ParamSet::default())
    }

    /// Names and shapes of the parameters `config` describes, computed without allocating them.
    pub fn parameter_shapes(
        config: &ModelConfig,
    ) -> Result<std::collections::BTreeMap<String, Vec<usize>>, ModelError> {
        Ok(Self::build(config, 0, ParamSet::dry())?
            .params
            .shapes()
            .clone())
    }

    fn build(config: &ModelConfig, seed: u64, mut params: ParamSet) -> Result<Self, ModelError> {
        use rand::SeedableRng;
        config.validate()?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let all = Inputs {
            mask: true,
            palms: true,
            transform: true,
        };
        let mut branches = Vec::new();
        // Parameters are made (and their seeded initial values drawn) in this order.
        match config.latent {
            LatentMode::Joint => {
                let mut heads = subgoal_heads(config, &mut params, "joint", &mut rng)?;
                heads.palms = Some(palm_heads(config, &mut params, "joint", &mut rng)?);
                let branch = Branch::new(&mut params, "joint", config, all, None, heads, &mut rng);
                branches.push(branch?);
            }
            LatentMode::Conditional | LatentMode::Independent => {
                let subgoal_only = Inputs {
                    palms: false,
                    ..all
                };
                let heads = subgoal_heads(config, &mut params, "subgoal", &mut rng)?;
                let branch = Branch::new(
                    &mut params,
                    "subgoal",
                    config,
                    subgoal_only,
                    None,
                    heads,
                    &mut rng,
                );
                branches.push(branch?);
                let (inputs, given) = if config.latent == LatentMode::Conditional {
                    (all, Some(config.subgoal))
                } else {
                    let palms_only = Inputs {
                        mask: false,
                        palms: true,
                        transform: false,
                    };
                    (palms_only, None)
                };
                let heads = Heads {
                    mask: None,
                    transform: None,
                    palms: Some(palm_heads(config, &mut params, "palms", &mut rng)?),
                };
                let branch =
                    Branch::new(&mut params, "palms", config, inputs, given, heads, &mut rng);
                branches.push(branch?);
            }
        }
        Ok(Self {
            config: config.clone(),
            params,
            branches,
        })
    }

    /// The architecture and variant.
    pub fn config(&self) -> &ModelConfig {
        &self.config
    }

    /// The trainable variables.
    pub fn params(&self) -> &ParamSet {
        &self.params
    }

    /// Width of one latent draw: `latent_dim` per branch.
    pub fn latent_width(&self) -> usize {
        self.branches.len() * self.config.latent_dim
    }

    /// Encodes the batch, draws the latents and decodes (teacher-forced subgoal in the conditional variant).
    pub fn forward(&self, batch: &Batch, mut noise: Noise<'_>) -> Result<Forward, ModelError> {
        let (b, n) = (batch.clouds, batch.points);
        let base = self.decoder_base(&batch.geometry, b, n)?;
        let mut posteriors = Vec::new();
        let mut latents = Vec::new();
        for branch in &self.branches {
            let (mu, logvar) = branch.encode(batch, self.config.latent_dim)?;
            let z = match &mut noise {
                Noise::Mean => mu.clone(),
                Noise::Sample(rng) => {
                    let eps = standard_normal(rng, b * self.config.latent_dim);
                    let eps = Tensor::from_vec(eps, mu.shape(), &Device::Cpu)?;
                    (&mu + (logvar.affine(0.5, 0.0)?.exp()? * eps)?)?
                }
            };
            posteriors.push((mu, logvar));
            latents.push(z);
        }
        let decoded = self.decode_with(
            &base,
            &latents,
            &batch.graph,
            b,
            n,
            SubgoalInput::Teacher(batch),
        )?;
        Ok(Forward {
            decoded,
            posteriors,
        })
    }

    /// The decoder's latent-free features of `clouds` clouds: geometry [clouds·points, 6] projected.
    pub(crate) fn decoder_base(
        &self,
        geometry: &Tensor,
        clouds: usize,
        points: usize,
    ) -> Result<DecoderBase, ModelError> {
        let per_branch = self
            .branches
            .iter()
            .map(|br| {
                br.decoder_geometry
                    .forward(geometry)?
                    .reshape((clouds, points, self.config.hidden))
            })
            .collect::<candle_core::Result<Vec<_>>>()?;
        Ok(DecoderBase { per_branch })
    }

    /// Decodes `latents` (per branch [draws, latent_dim]) over `graph` ([draws·points] nodes).
    ///
    /// `subgoal` says what the conditional palm branch sees: the batch's true subgoal, the
    /// subgoal branch's prediction, or a given one.
    pub(crate) fn decode_with(
        &self,
        base: &DecoderBase,
        latents: &[Tensor],
        graph: &GraphContext,
        draws: usize,
        points: usize,
        subgoal: SubgoalInput<'_>,
    ) -> Result<Decoded, ModelError> {
        let hidden = self.config.hidden;
        let nodes = draws * points;
        let mut mask_logits: Option<Tensor> = None;
        let mut transform: Option<Tensor> = None;
        let mut palms_out = None;
        for ((branch, geometry), z) in self.branches.iter().zip(&base.per_branch).zip(latents) {
            let zl = branch
                .decoder_latent
                .forward(z)?
                .reshape((draws, 1, hidden))?;
            let gain = (branch.decoder_gain.forward(z)? + 1.0)?.reshape((draws, 1, hidden))?;
            let mut h0 = geometry
                .broadcast_mul(&gain)?
                .broadcast_add(&zl)?
                .reshape((nodes, hidden))?;
            if let Some((mode, layer)) = &branch.decoder_subgoal {
                let given = match (&subgoal, mode) {
                    (SubgoalInput::Teacher(batch), SubgoalMode::Mask) => batch.mask.clone(),
                    (SubgoalInput::Teacher(batch), SubgoalMode::DirectT) => batch.transform.clone(),
                    (SubgoalInput::Given(features), _) => features.clone(),
                    (SubgoalInput::Predicted, SubgoalMode::Mask) => match &mask_logits {
                        Some(logits) => {
                            top_k_bits(logits, self.config.mask_top_k)?.reshape((nodes, 1))?
                        }
                        None => {
                            return Err(candle_core::Error::Msg(
                                "conditional decoder without a mask head".into(),
                            )
                            .into());
                        }
                    },
                    (SubgoalInput::Predicted, SubgoalMode::DirectT) => match &transform {
                        Some(t) => {
                            Tensor::broadcast_as(&t.unsqueeze(1)?, (draws, points, TRANSFORM))?
                                .reshape((nodes, TRANSFORM))?
                        }
                        None => {
                            return Err(candle_core::Error::Msg(
                                "conditional decoder without a transform head".into(),
                            )
                            .into());
                        }
                    },
                };
                h0 = (h0 + layer.forward(&given.detach())?)?;
            }
            let h = branch.decoder.forward(h0.relu()?, graph)?;
            if let Some(head) = &branch.heads.mask {
                mask_logits = Some(head.forward(&h)?.reshape((draws, points))?);
            }
            if let Some(head) = &branch.heads.transform {
                let pooled = h.reshape((draws, points, hidden))?.mean(1)?;
                transform = Some(head.forward(&pooled)?);
            }
            if let Some((existence, palms)) = &branch.heads.palms {
                palms_out = Some((
                    existence.forward(&h)?.reshape((draws, points, 2))?,
                    palms.forward(&h)?.reshape((draws, points, 2, 7))?,
                ));
            }
        }
        let Some((existence_logits, palms)) = palms_out else {
            return Err(candle_core::Error::Msg("model has no palm head".into()).into());
        };
        Ok(Decoded {
            mask_logits,
            transform,
            existence_logits,
            palms,
        })
    }
}

impl Branch {
    fn new(
        params: &mut ParamSet,
        name: &str,
        config: &ModelConfig,
        inputs: Inputs,
        given: Option<SubgoalMode>,
        heads: Heads,
        rng: &mut ChaCha8Rng,
    ) -> candle_core::Result<Self> {
        let (h, l, kind) = (config.hidden, config.layers, config.encoder);
        let encoder_in = params.linear(
            &format!("{name}.encoder.input"),
            inputs.width(),
            h,
            true,
            rng,
        )?;
        let encoder = Stack::new(
            params,
            &format!("{name}.encoder.layer"),
            kind,
            h,
            l,
            config.heads,
            rng,
        )?;
        let encoder_out = params.linear(
            &format!("{name}.encoder.output"),
            h,
            2 * config.latent_dim,
            true,
            rng,
        )?;
        let decoder_geometry =
            params.linear(&format!("{name}.decoder.geometry"), GEOMETRY, h, true, rng)?;
        let decoder_latent = params.linear(
            &format!("{name}.decoder.latent"),
            config.latent_dim,
            h,
            false,
            rng,
        )?;
        let decoder_gain = params.linear(
            &format!("{name}.decoder.gain"),
            config.latent_dim,
            h,
            false,
            rng,
        )?;
        let decoder_subgoal = match given {
            Some(mode) => {
                let width = if mode == SubgoalMode::Mask {
                    1
                } else {
                    TRANSFORM
                };
                Some((
                    mode,
                    params.linear(&format!("{name}.decoder.subgoal"), width, h, false, rng)?,
                ))
            }
            None => None,
        };
        let decoder = Stack::new(
            params,
            &format!("{name}.decoder.layer"),
            kind,
            h,
            l,
            config.heads,
            rng,
        )?;
        Ok(Self {
            inputs,
            encoder_in,
            encoder,
            encoder_out,
            decoder_geometry,
            decoder_latent,
            decoder_gain,
            decoder_subgoal,
            decoder,
            heads,
        })
    }

    /// μ and log σ² of the posterior, [clouds, latent_dim] each.
    fn encode(&self, batch: &Batch, latent_dim: usize) -> candle_core::Result<(Tensor, Tensor)> {
        let mut parts = vec![&batch.geometry];
        if self.inputs.mask {
            parts.push(&batch.mask);
        }
        if self.inputs.palms {
            parts.push(&batch.palms);
        }
        if self.inputs.transform {
            parts.push(&batch.transform);
        }
        let x = Tensor::cat(&parts, 1)?;
        let h = self
            .encoder
            .forward(self.encoder_in.forward(&x)?.relu()?, &batch.graph)?;
        let hidden = h.dim(1)?;
        let pooled = h.reshape((batch.clouds, batch.points, hidden))?.mean(1)?;
        let stats = self.encoder_out.forward(&pooled)?;
        Ok((
            stats.narrow(1, 0, latent_dim)?,
            stats.narrow(1, latent_dim, latent_dim)?,
        ))
    }
}

/// ε ~ N(0, 1), `len` values.
pub(crate) fn standard_normal(rng: &mut ChaCha8Rng, len: usize) -> Vec<f32> {
    (0..len)
        .map(|_| rng.sample::<f32, _>(StandardNormal))
        .collect()
}

/// Per row of `logits` [rows, points]: 1 for its `k` largest entries, else 0 (ties to the lower index).
pub(crate) fn top_k_bits(logits: &Tensor, k: usize) -> candle_core::Result<Tensor> {
    let (rows, points) = logits.dims2()?;
    let values = logits.to_vec2::<f32>()?;
    let mut bits = vec![0.0f32; rows * points];
    for (r, row) in values.iter().enumerate() {
        for i in crate::sample::top_k_indices(row, k) {
            bits[r * points + i] = 1.0;
        }
    }
    Tensor::from_vec(bits, (rows, points), logits.device())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::cuboid_dataset;
    use crate::test_support::{all_variants, tiny_config};
    use rand::SeedableRng;

    #[test]
    fn every_variant_decodes_outputs_of_the_documented_shapes() {
        let data = cuboid_dataset(3, 32, 1);
        let refs: Vec<&crate::Sample> = data.iter().collect();
        for config in all_variants() {
            let model = Cvae::new(&config, 0).unwrap();
            let batch = Batch::new(&refs, &config).unwrap();
            let mut rng = ChaCha8Rng::seed_from_u64(0);
            let out = model.forward(&batch, Noise::Sample(&mut rng)).unwrap();
            let d = &out.decoded;
            let name = config.variant_name();
            assert_eq!(d.existence_logits.dims(), &[3, 32, 2], "{name}");
            assert_eq!(d.palms.dims(), &[3, 32, 2, 7], "{name}");
            assert_eq!(
                d.mask_logits.is_some(),
                config.subgoal == SubgoalMode::Mask,
                "{name}"
            );
            assert_eq!(
                d.transform.is_some(),
                config.subgoal == SubgoalMode::DirectT,
                "{name}"
            );
            let branches = if config.latent == LatentMode::Joint {
                1
            } else {
                2
            };
            assert_eq!(out.posteriors.len(), branches, "{name}");
            assert_eq!(model.latent_width(), branches * config.latent_dim);
        }
    }

    #[test]
    fn parameter_shapes_match_the_built_model() {
        for config in all_variants() {
            let model = Cvae::new(&config, 0).unwrap();
            let built: std::collections::BTreeMap<String, Vec<usize>> = model
                .params()
                .vars()
                .iter()
                .map(|(k, v)| (k.clone(), v.dims().to_vec()))
                .collect();
            assert_eq!(
                Cvae::parameter_shapes(&config).unwrap(),
                built,
                "{}",
                config.variant_name()
            );
        }
    }

    #[test]
    fn the_same_seed_builds_the_same_weights() {
        let a = Cvae::new(&tiny_config(), 9).unwrap();
        let b = Cvae::new(&tiny_config(), 9).unwrap();
        let c = Cvae::new(&tiny_config(), 10).unwrap();
        let flat = |m: &Cvae| -> Vec<f32> {
            m.params()
                .vars()
                .values()
                .flat_map(|v| v.flatten_all().unwrap().to_vec1::<f32>().unwrap())
                .collect()
        };
        assert_eq!(flat(&a), flat(&b));
        assert_ne!(flat(&a), flat(&c));
    }

    #[test]
    fn a_record_of_the_wrong_size_is_refused_with_its_index() {
        let config = tiny_config();
        let mut data = cuboid_dataset(2, 32, 1);
        data[1].points.pop();
        let refs: Vec<&crate::Sample> = data.iter().collect();
        let err = Batch::new(&refs, &config).unwrap_err();
        assert!(matches!(err, ModelError::Sample { index: 1, .. }), "{err}");
        assert!(matches!(
            Batch::new(&[], &config),
            Err(ModelError::EmptyBatch)
        ));
    }
}
