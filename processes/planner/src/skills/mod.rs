//! The primitive skills (`docs/architecture.md` §6): typed parameters → palm Cartesian paths → joint
//! trajectories for both arms, with a feasibility verdict naming the first failed check.
//!
//! Palm convention: the palm tip frame sits at the centre of the contact face; its **y axis is
//! the contacted face's outward normal** (it points from the object into the palm).
//! Sticking contact: every palm pose in contact is `T_k · palm_start`, where `T_k` is the
//! object's motion so far.
//!
//! Layers, each using only those below it (no module imports one that imports it back):
//!
//! 1. `verdict` ([`Infeasible`]) and `segment` (palm paths, interpolation); beside them the
//!    leaves `params`, `object`, `dubins`, `wrist`;
//! 2. `checks` ([`SkillWorld`], the parameter, SE(2), palm–table and precondition checks) and
//!    `stability` (the quasi-static checks on the same checks type);
//! 3. the skills `pull`, `push` and `grasp`: parameters → checked segments;
//! 4. `follow`: the IK path follower, segments → a checked joint trajectory ([`SkillPlan`]);
//! 5. `motion`: the dispatcher [`MotionPlanner`], which owns the robot, the table and the
//!    tunables (`[skills]`, read as [`shared_types::config::SkillsConfig`]) and lends each stage
//!    what it needs.

mod checks;
mod dubins;
mod follow;
mod grasp;
mod motion;
mod object;
mod params;
mod pull;
mod push;
mod segment;
mod stability;
mod verdict;
mod wrist;

pub use checks::{MAX_EXTENT_M, SkillWorld};
pub use dubins::{DubinsPath, dubins_path};
pub use follow::SkillPlan;
pub use motion::{GraspStart, MotionPlanner, MotionSetupError};
pub use object::ObjectGeometry;
pub use params::{SkillCandidate, SkillParams};
pub use verdict::Infeasible;

pub use robot::{palm_from_axes, skill_arm, transform_about};

#[cfg(test)]
mod tests;
