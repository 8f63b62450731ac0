//! Learned samplers of skill parameters from segmented object pointclouds (`docs/architecture.md` §8).
//!
//! A conditional VAE over the cloud's kNN graph maps a cloud and latent draws to a per-point
//! subgoal mask (or a direct subgoal transform), per-point contact rankings and per-point palm
//! proposals. The crate holds the model ([`Cvae`]), its loss, decoder-only inference
//! ([`Cvae::infer`]), the weights files ([`io`]) and a seeded, resumable training loop
//! ([`train`]). No IPC: a worker process wraps it.

#![warn(missing_docs)]

pub mod alloc;
pub mod batch;
pub mod config;
pub mod cvae;
pub mod error;
pub mod gat_op;
pub mod graph;
pub mod infer;
pub mod io;
pub mod layers;
pub mod loss;
pub mod max_op;
pub mod params;
pub mod sample;
pub mod synthetic;
pub mod threads;
pub mod train;

pub use batch::Batch;
pub use config::{ConfigError, EncoderKind, LatentMode, ModelConfig, SubgoalMode};
pub use cvae::{Cvae, Decoded, Forward, Noise};
pub use error::ModelError;
pub use infer::{Draw, GivenSubgoal, InferTiming, Inference, PalmProposal};
pub use io::{LoadError, ModelInfo, SaveError};
pub use loss::{LossTerms, loss};
pub use sample::{Pose7, Sample, SampleError, contact_labels, palm_present, top_k_indices};

#[cfg(test)]
pub(crate) mod test_support {
    use crate::config::ModelConfig;

    /// A model small enough for unit tests: hidden 16, one layer, 32 points.
    pub(crate) fn tiny_config() -> ModelConfig {
        ModelConfig {
            num_points: 32,
            knn_k: 8,
            hidden: 16,
            layers: 1,
            heads: 2,
            latent_dim: 4,
            contact_points: 5,
            mask_top_k: 6,
            ..ModelConfig::default()
        }
    }

    /// Every (latent, subgoal, encoder) combination.
    pub(crate) fn all_variants() -> Vec<ModelConfig> {
        use crate::config::{EncoderKind, LatentMode, SubgoalMode};
        let mut out = Vec::new();
        for latent in [
            LatentMode::Joint,
            LatentMode::Conditional,
            LatentMode::Independent,
        ] {
            for subgoal in [SubgoalMode::Mask, SubgoalMode::DirectT] {
                for encoder in [EncoderKind::Gat, EncoderKind::Pointnet2] {
                    out.push(ModelConfig {
                        latent,
                        subgoal,
                        encoder,
                        ..tiny_config()
                    });
                }
            }
        }
        out
    }
}
