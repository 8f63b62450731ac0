//! Baseline samplers (uniform, heuristic; DESIGN §11): skill candidates from the object
//! pointcloud alone.
//!
//! Every sampler finds the cloud's planar faces (RANSAC) and draws, per skill:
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
//! ```no_run
//! use sampler::{SampleJob, Sampler, SamplerKind, SamplerOptions};
//! use shared_types::messages::{Point3f, SkillKind};
//!
//! let model = robot::RobotModel::bundled().unwrap();
//! let sampler = Sampler::new(SamplerKind::Heuristic, &model, SamplerOptions::default()).unwrap();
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

mod candidate;
mod grasp;
mod object_faces;
mod palm_box;
mod pull_push;
pub mod quality;
mod sampler;
pub mod serve;
pub mod synthetic;

pub use candidate::skill_params;
pub use grasp::{face_down_transform, mask_transform};
pub use object_faces::{Face, FaceOptions, ObjectFaces};
pub use palm_box::{PalmBox, PalmBoxes, palm_pose};
pub use sampler::{SampleError, SampleJob, Sampler, SamplerKind, SamplerOptions};

#[cfg(test)]
mod tests;
