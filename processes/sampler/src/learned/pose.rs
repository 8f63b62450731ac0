//! Conversions between the model's poses and isometries, and the distances and scores the
//! learned sampler ranks draws by.

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use shared_types::Pose7;

/// A model pose (xyz + quaternion xyzw, f32) as an isometry.
pub(super) fn iso(p: &model::Pose7) -> Isometry3<f64> {
    let v = p.map(f64::from);
    Isometry3::from_parts(
        Translation3::new(v[0], v[1], v[2]),
        UnitQuaternion::from_quaternion(Quaternion::new(v[6], v[3], v[4], v[5])),
    )
}

/// An isometry as a model pose.
pub(super) fn pose7(t: &Isometry3<f64>) -> model::Pose7 {
    let p = Pose7::from_isometry(t);
    let [x, y, z] = p.pos;
    let [qx, qy, qz, qw] = p.quat_xyzw;
    [x, y, z, qx, qy, qz, qw].map(|v| v as f32)
}

/// The logistic function: a logit as a score in (0, 1).
pub(super) fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}

/// Distance between two transforms: position error in units of `scale_m` plus the rotation
/// angle (rad).
pub(super) fn transform_distance(a: &Isometry3<f64>, b: &Isometry3<f64>, scale_m: f32) -> f64 {
    (a.translation.vector - b.translation.vector).norm() / f64::from(scale_m).max(1e-9)
        + a.rotation.angle_to(&b.rotation)
}
