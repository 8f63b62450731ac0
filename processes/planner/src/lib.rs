//! The planner's library: the skills' motion planning and feasibility checks on the robot model
//! (`robot`), the tree search over a plan skeleton and the planner process. Used by the planner
//! process and by data generation.
#![warn(missing_docs)]

pub mod search;
pub mod serve;
pub mod skills;
