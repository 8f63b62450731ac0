//! Why the learned sampler cannot start.

use std::path::PathBuf;

use model::io::LoadError;
use thiserror::Error;

/// Why the learned sampler cannot start: one line naming the config key, the file and what is
/// wrong with it.
#[derive(Debug, Error)]
pub enum LearnedError {
    /// A model file is missing, truncated, foreign, holds NaN, or does not fit the config.
    #[error("sampler.learned.{key}: {source}")]
    Load {
        /// The config key (`grasp`, `pull`, `push`).
        key: &'static str,
        /// The loader's one-line reason (it names the file).
        #[source]
        source: Box<LoadError>,
    },
    /// A model's subgoal representation cannot serve its skill.
    #[error("sampler.learned.{key}: {}: subgoal is {found}, a {key} model must predict T directly (direct_t)", path.display())]
    Subgoal {
        /// The config key.
        key: &'static str,
        /// The model's description.
        path: PathBuf,
        /// Its subgoal mode.
        found: &'static str,
    },
    /// No model is configured at all.
    #[error("sampler.learned: no model configured (set sampler.learned.grasp, .pull or .push)")]
    NoModel,
    /// The robot has no box palms.
    #[error("the robot model has no box palm on an arm")]
    NoPalm,
}
