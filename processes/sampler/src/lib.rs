//! Samplers of skill candidates from the object pointcloud alone (`docs/architecture.md` §8
//! and §11), behind one trait, [`CandidateSampler`], and the sampler worker that serves any of
//! them over iceoryx2 ([`serve`]).
//!
//! The learned sampler ([`Learned`]) runs the `model` crate's CVAE decoders (one model per skill
//! family, `[sampler.learned]`; the left arm's pull and push mirror the cloud in y).
//!
//! The baselines ([`Uniform`], [`Heuristic`]) find the cloud's planar faces (RANSAC) and draw,
//! per skill:
//! - pull: a palm on the top face and an SE(2) subgoal T;
//! - push: a palm on a side face and an SE(2) subgoal T;
//! - grasp: two palms on antipodal side faces and a table-contact mask (registration turns it
//!   into T);
//! - on the skeleton's last step only the palms, T being the transformation to go.
//!
//! Palm convention (the planner's): the palm frame's y axis is the contacted face's outward
//! normal, its z axis the fingers. Every candidate keeps the palm boxes above the table at the
//! start and, where T is known, at the goal.
//!
//! Adding a sampler kind is one type implementing [`CandidateSampler`] and one
//! `shared_types::messages::SamplerKind` variant, matched in [`new_sampler`].
//!
//! ```no_run
//! use sampler::{SampleJob, SamplerOptions, new_sampler};
//! use shared_types::messages::{Point3f, SamplerKind, SkillKind};
//!
//! let model = robot::RobotModel::bundled().unwrap();
//! let sampler = new_sampler(SamplerKind::Heuristic, &model, SamplerOptions::default()).unwrap();
//! let cloud: Vec<Point3f> = Vec::new(); // the object's ~100 points, world frame
//! let job = SampleJob {
//!     skill: SkillKind::PullRight,
//!     cloud: &cloud,
//!     n_candidates: 16,
//!     transform_to_go: None,
//!     seed: 7,
//! };
//! let candidates = sampler.sample(&job);
//! ```
#![warn(missing_docs)]

mod baseline;
mod candidate;
mod grasp;
mod heuristic;
mod job;
pub mod learned;
mod object_faces;
mod options;
mod palm_box;
mod pull_push;
pub mod serve;
pub mod synthetic;
mod uniform;

use robot::RobotModel;
use shared_types::messages::{Candidate, SamplerKind};

pub use grasp::{face_down_of, face_down_transform, mask_transform, mask_transform_of, turn_axis};
pub use heuristic::Heuristic;
pub use job::{SampleError, SampleJob};
pub use learned::{Learned, LearnedError, LearnedOptions};
pub use object_faces::{Face, FaceOptions, ObjectFaces};
pub use options::SamplerOptions;
pub use palm_box::{PalmBox, PalmBoxes, palm_pose};
pub use uniform::Uniform;

/// A sampler of skill candidates: a job (cloud, skill, count, seed) in, candidates or a typed
/// error out. The same job and seed give the same candidates.
pub trait CandidateSampler: Send {
    /// Which kind this is (announced in the worker's hello).
    fn kind(&self) -> SamplerKind;

    /// Up to `job.n_candidates` candidates, each passing [`Candidate::validate`]; an error when
    /// the cloud gives none.
    fn sample(&self, job: &SampleJob) -> Result<Vec<Candidate>, SampleError>;
}

/// Why a sampler could not be built.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// A baseline's setup failed (the robot has no box palms).
    #[error(transparent)]
    Baseline(#[from] SampleError),
    /// The learned sampler's models could not be loaded or do not fit the config.
    #[error(transparent)]
    Learned(#[from] LearnedError),
}

/// The sampler of `kind` for the palms of `model`.
pub fn new_sampler(
    kind: SamplerKind,
    model: &RobotModel,
    options: SamplerOptions,
) -> Result<Box<dyn CandidateSampler>, SetupError> {
    Ok(match kind {
        SamplerKind::Uniform => Box::new(Uniform::new(model, options)?),
        SamplerKind::Heuristic => Box::new(Heuristic::new(model, options)?),
        SamplerKind::Learned => Box::new(Learned::new(model, &options)?),
    })
}

#[cfg(test)]
mod tests;
