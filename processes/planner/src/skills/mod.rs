//! The primitive skills (`docs/architecture.md` §6): typed parameters → palm Cartesian paths → joint
//! trajectories for both arms, with a feasibility verdict naming the first failed check.
//!
//! Palm convention: the palm tip frame sits at the centre of the contact face; its **y axis is
//! the contacted face's outward normal** (it points from the object into the palm).
//! Sticking contact: every palm pose in contact is `T_k · palm_start`, where `T_k` is the
//! object's motion so far.

mod dubins;
mod grasp;
mod motion;
mod object;
mod params;
mod pull;
mod push;
mod stability;

pub use dubins::{DubinsPath, dubins_path};
pub use motion::{GraspStart, Infeasible, MotionPlanner, MotionSetupError, SkillPlan};
pub use object::ObjectGeometry;
pub use params::{SkillOptions, SkillParams};

pub use robot::{palm_from_axes, skill_arm, transform_about};

#[cfg(test)]
mod tests;
