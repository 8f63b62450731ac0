//! Why the model could not be built or run.

use crate::config::ConfigError;
use crate::sample::SampleError;

/// Errors of building or running the model.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The config does not describe a buildable model.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A record does not fit the model.
    #[error("record {index}: {source}")]
    Sample {
        /// Index of the record in the batch.
        index: usize,
        /// What is wrong with it.
        #[source]
        source: SampleError,
    },
    /// A batch or a query with no record.
    #[error("model: empty batch")]
    EmptyBatch,
    /// Latent draws of the wrong width.
    #[error("model: latent draws have {found} values each, the model takes {expected}")]
    LatentWidth {
        /// Values per draw given.
        found: usize,
        /// Values per draw the model takes.
        expected: usize,
    },
    /// A given subgoal the model cannot condition on (not the conditional variant, or a mask
    /// for a direct-T model, or of the wrong length).
    #[error("model: cannot propose palms for a given subgoal: {0}")]
    GivenSubgoal(String),
    /// A tensor operation failed.
    #[error("model: tensor op failed: {0}")]
    Tensor(#[from] candle_core::Error),
}
