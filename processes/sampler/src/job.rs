//! One sampling job as the library sees it, and why a job gives no candidates.

use nalgebra::Isometry3;
use shared_types::messages::{Point3f, SkillKind};
use thiserror::Error;

/// One sampling job, as the library sees it.
#[derive(Debug, Clone, Copy)]
pub struct SampleJob<'a> {
    /// The skill.
    pub skill: SkillKind,
    /// The object cloud (world frame).
    pub cloud: &'a [Point3f],
    /// Candidates wanted.
    pub n_candidates: usize,
    /// On the skeleton's last step: the transformation still to go (then only palms are
    /// sampled and every candidate carries it).
    pub transform_to_go: Option<Isometry3<f64>>,
    /// Seed: the same job and seed give the same candidates.
    pub seed: u64,
}

/// Why a job gave no candidates.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SampleError {
    /// The cloud is empty, too large, or holds a non-finite point.
    #[error("bad cloud: {0}")]
    BadCloud(String),
    /// The cloud shows no face the skill needs.
    #[error("{skill}: the cloud shows no {what}")]
    NoFace {
        /// The skill's name.
        skill: &'static str,
        /// What is missing.
        what: &'static str,
    },
    /// No draw kept the palms clear of the table.
    #[error("{skill}: no palm pose clears the table in {tries} draws")]
    NoClearance {
        /// The skill's name.
        skill: &'static str,
        /// Draws made.
        tries: usize,
    },
    /// The robot model has no box palms.
    #[error("the robot model has no box palm on an arm")]
    NoPalm,
    /// The learned sampler has no model for the skill.
    #[error("{skill}: no learned model is configured (sampler.learned.{key})")]
    NoModel {
        /// The skill's name.
        skill: &'static str,
        /// The config key of its model.
        key: &'static str,
    },
    /// The learned model failed on the job (its message: a tensor operation the checks before it
    /// did not foresee).
    #[error("learned model: {0}")]
    Model(String),
}
