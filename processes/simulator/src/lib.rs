//! The simulator's library: the physical truth of the pipeline (`docs/architecture.md` §2, §5).
//!
//! - [`SimWorld`]: a rapier world with the table (top at z = 0), the dual-arm robot as kinematic
//!   bodies driven by joint trajectories, and one object; resets, settles, executes trajectories
//!   and measures palm–object contact forces.
//! - [`stable_poses()`]: the resting poses of an object shape and their probabilities.
//!
//! The robot comes from the `robot` library's one model of the URDF (its link tree).
//!
//! Nothing here touches IPC; `main.rs` wraps it in services.
#![warn(missing_docs)]

mod error;
pub mod guard;
pub mod hull;
pub mod robot_bodies;
pub mod serve;
pub mod stable_poses;
pub mod trajectory;
pub mod world;

pub use error::SimError;
pub use guard::MotionGuard;
pub use stable_poses::{StablePose, stable_poses};
pub use trajectory::Trajectory;
pub use world::{ExecutionReport, SettleReport, SimWorld};
