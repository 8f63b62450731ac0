//! The robot model from the URDF: two 7-DOF arm chains ending in palm tip frames, each link's
//! collision geometry, forward kinematics, the Jacobian and inverse kinematics (nalgebra, f64).

mod chain;
mod ik;
mod model;
mod palm_box;

pub use chain::{ArmChain, ChainJoint, LinkGeometry, LinkShape};
pub use ik::{IkError, IkOptions, IkSolution, IkSolver, wrap_into_limits};
pub use model::{Arm, CHAIN_ORDER, RobotError, RobotModel, joints_from_slice};
pub use palm_box::{FINGERS_UP_Z, PalmBox};

/// Joints per arm.
pub const DOF: usize = 7;

/// A joint configuration of one arm (rad, URDF chain order j1, j2, j7, j3, j4, j5, j6).
pub type Joints = nalgebra::SVector<f64, DOF>;
