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
//! A sampler takes `[sampler]` as it is (`shared_types::config::SamplerConfig`) and a
//! [`SamplerContext`] of the few values it needs from other sections.
//!
//! Layers, each using only those below it:
//! 1. `job`, `candidate`, `context`, `candidate_sampler`: the job, its error, the wire form of
//!    a draw, the context, the trait;
//! 2. `geometry`: faces, palm boxes, face-down and mask subgoals, SE(2) subgoals and push arcs;
//! 3. `baseline` (the rules, [`Uniform`], [`Heuristic`]) and, apart from it, `learned`;
//! 4. `fallback` (a learned sampler with a baseline for its skills without a model), `serve`
//!    and this root, which builds each kind.
//!
//! ```no_run
//! use sampler::{SampleJob, SamplerContext, new_sampler};
//! use shared_types::config::Config;
//! use shared_types::messages::{Point3f, SamplerKind, SkillKind};
//!
//! let config = Config::default_config();
//! let model = robot::RobotModel::bundled().unwrap();
//! let context = SamplerContext::of(&config);
//! let sampler = new_sampler(SamplerKind::Heuristic, &model, &config.sampler, context).unwrap();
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
mod candidate_sampler;
mod context;
mod fallback;
mod geometry;
mod job;
pub mod learned;
pub mod serve;
pub mod synthetic;

use robot::RobotModel;
use shared_types::config::SamplerConfig;
use shared_types::messages::SamplerKind;

pub use baseline::{Heuristic, Uniform};
pub use candidate_sampler::CandidateSampler;
pub use context::SamplerContext;
pub use geometry::{
    Face, FaceOptions, ObjectFaces, PalmBoxes, face_down_of, face_down_transform, mask_transform,
    mask_transform_of, palm_pose, planar, push_arc, se2_about, turn_axis,
};
pub use job::{SampleError, SampleJob};
pub use learned::{Learned, LearnedError};

use fallback::WithFallback;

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

/// The sampler of `kind` for the palms of `model`, tuned by `config` (`[sampler]`); a learned
/// one hands the skills it has no model for to `config.learned`'s fallback baseline.
pub fn new_sampler(
    kind: SamplerKind,
    model: &RobotModel,
    config: &SamplerConfig,
    context: SamplerContext,
) -> Result<Box<dyn CandidateSampler>, SetupError> {
    Ok(match kind {
        SamplerKind::Uniform => Box::new(Uniform::new(model, config, context)?),
        SamplerKind::Heuristic => Box::new(Heuristic::new(model, config, context)?),
        SamplerKind::Learned => {
            let learned = Learned::new(model, config, context)?;
            let fallback: Option<Box<dyn CandidateSampler>> = match config.learned.fallback_kind() {
                Some(SamplerKind::Uniform) => Some(Box::new(Uniform::new(model, config, context)?)),
                Some(SamplerKind::Heuristic) => {
                    Some(Box::new(Heuristic::new(model, config, context)?))
                }
                Some(SamplerKind::Learned) | None => None,
            };
            Box::new(WithFallback { learned, fallback })
        }
    })
}

#[cfg(test)]
mod tests;
