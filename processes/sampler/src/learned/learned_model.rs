//! One loaded and checked model of a skill family.

use std::path::{Path, PathBuf};

use model::io::{Expect, ModelInfo};
use model::{Cvae, SubgoalMode};

use super::error::LearnedError;

/// One loaded model.
#[derive(Debug)]
pub struct LearnedModel {
    /// The network.
    pub cvae: Cvae,
    /// Its description.
    pub info: ModelInfo,
    /// Where it was loaded from (stem).
    pub stem: PathBuf,
}

impl LearnedModel {
    /// Loads and checks the `key` model at `stem` for clouds of `num_points`.
    pub fn load(key: &'static str, stem: &Path, num_points: usize) -> Result<Self, LearnedError> {
        let expect = Expect {
            skill: Some(key.to_owned()),
            num_points: Some(num_points),
            ..Expect::default()
        };
        let (cvae, info) = model::io::load(stem, &expect).map_err(|source| LearnedError::Load {
            key,
            source: Box::new(source),
        })?;
        if key != "grasp" && info.config.subgoal != SubgoalMode::DirectT {
            return Err(LearnedError::Subgoal {
                key,
                path: model::io::paths(stem).1,
                found: "mask",
            });
        }
        Ok(LearnedModel {
            cvae,
            info,
            stem: stem.to_owned(),
        })
    }
}
