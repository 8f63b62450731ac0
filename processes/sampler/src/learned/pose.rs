//! Conversions between the model's poses and isometries, and the distances and scores the
//! learned sampler ranks draws by.

use nalgebra::Isometry3;
use shared_types::Pose7;

/// A model pose (xyz + quaternion xyzw, f32) as an isometry: the wire pose's seven numbers,
/// widened exactly (the quaternion is renormalised).
pub(super) fn iso(p: &model::Pose7) -> Isometry3<f64> {
    Pose7::from(p.map(f64::from)).into()
}

/// An isometry as a model pose: the wire pose's seven numbers, each rounded to the nearest f32.
pub(super) fn pose7(t: &Isometry3<f64>) -> model::Pose7 {
    <[f64; 7]>::from(Pose7::from(t)).map(|v| v as f32)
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
