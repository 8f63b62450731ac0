//! The planner's library: the robot model (kinematics, IK, collision geometry), the skills'
//! motion planning and feasibility checks, the tree search over a plan skeleton (`search`) and
//! one task's run of it over the worker pools (`task`). Used by the planner process and by data
//! generation.
#![warn(missing_docs)]

pub mod collision;
pub mod robot;
pub mod search;
pub mod serve;
pub mod skills;
pub mod task;
