//! The primitive skills (DESIGN §6): typed parameters → palm Cartesian paths → joint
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

pub use dubins::{DubinsPath, dubins_path};
pub use motion::{GraspStart, Infeasible, MotionPlanner, SkillPlan};
pub use object::ObjectGeometry;
pub use params::{SkillOptions, SkillParams};

use shared_types::messages::SkillKind;

use crate::robot::Arm;

/// A palm pose from its axes in the world frame (columns x, y = face normal, z = fingers) and
/// the contact point; the axes must be orthonormal and right-handed.
pub fn palm_from_axes(
    x: [f64; 3],
    y: [f64; 3],
    z: [f64; 3],
    pos: [f64; 3],
) -> nalgebra::Isometry3<f64> {
    use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
    let m = Matrix3::from_columns(&[Vector3::from(x), Vector3::from(y), Vector3::from(z)]);
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m));
    Isometry3::from_parts(Translation3::new(pos[0], pos[1], pos[2]), rot)
}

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

/// The arm a single-palm skill uses.
pub fn skill_arm(skill: SkillKind) -> Option<Arm> {
    match skill {
        SkillKind::PullRight | SkillKind::PushRight => Some(Arm::Right),
        SkillKind::PullLeft | SkillKind::PushLeft => Some(Arm::Left),
        SkillKind::Grasp => None,
    }
}

#[cfg(test)]
mod tests;
