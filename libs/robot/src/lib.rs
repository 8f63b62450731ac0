//! The robot (`docs/architecture.md` §5): one model from the URDF for every process.
//! Two 7-DOF arm chains ending in palm tip frames with forward kinematics, the Jacobian, a
//! singularity measure and damped-least-squares IK ([`ArmChain`], [`IkSolver`]); the whole link
//! tree for the simulator's physics bodies ([`LinkTree`]); the palms' collision boxes for
//! samplers ([`PalmBox`]); and collision checking of both arms against the table, the object,
//! the body and each other ([`collision`]).
//!
//! ```
//! let model = robot::RobotModel::bundled().unwrap();
//! let home = robot::Joints::from_column_slice(&[0.413, -1.325, -1.040, -0.053, -0.484, 0.841, -1.546]);
//! let tip = model.arm(robot::Arm::Right).fk(&home);
//! assert!(tip.translation.z > 0.0);
//! ```
#![warn(missing_docs)]

mod arm;
mod chain;
pub mod collision;
mod ik;
mod link_tree;
mod model;
mod palm_box;

pub use arm::{Arm, CHAIN_ORDER, RobotError};
pub use chain::{ArmChain, ChainJoint, LinkGeometry, LinkShape};
pub use ik::{IkError, IkOptions, IkSolution, IkSolver, wrap_into_limits};
pub use link_tree::{ArmJoints, LinkCollision, LinkTree, TreeLink};
pub use model::{RobotModel, joints_from_slice};
pub use palm_box::{FINGERS_UP_Z, PalmBox, palm_from_axes};

use shared_types::messages::SkillKind;

/// Joints per arm.
pub const DOF: usize = 7;

/// A joint configuration of one arm (rad, URDF chain order j1, j2, j7, j3, j4, j5, j6).
pub type Joints = nalgebra::SVector<f64, DOF>;

/// The world-frame subgoal that rotates the object by `rot` about its centroid `c` and moves the
/// centroid to `c_new`.
pub fn transform_about(
    c: [f64; 3],
    rot: nalgebra::UnitQuaternion<f64>,
    c_new: [f64; 3],
) -> nalgebra::Isometry3<f64> {
    use nalgebra::Translation3;
    Translation3::new(c_new[0], c_new[1], c_new[2]) * rot * Translation3::new(-c[0], -c[1], -c[2])
}

/// The arm a single-palm skill uses (`None` for the two-palm grasp).
pub fn skill_arm(skill: SkillKind) -> Option<Arm> {
    match skill {
        SkillKind::PullRight | SkillKind::PushRight => Some(Arm::Right),
        SkillKind::PullLeft | SkillKind::PushLeft => Some(Arm::Left),
        SkillKind::Grasp => None,
    }
}
