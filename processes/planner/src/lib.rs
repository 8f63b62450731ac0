//! The planner's library: the skills' motion planning and feasibility checks on the robot model
//! (`robot`), the tree search over a plan skeleton (`search`), one task's run of it over the
//! worker pools (`task`) and the planner process (`serve`). Used by the planner process and by
//! data generation.
#![warn(missing_docs)]

pub mod search;
pub mod serve;
pub mod skills;
pub mod task;
