//! Stretches of palm motion, the bottom layer of the skills with `verdict`: a skill
//! is a list of [`Segment`]s (each active palm's Cartesian path and the object's transform at
//! every waypoint), made of interpolated palm poses.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use robot::Arm;
use robot::collision::PalmContact;

/// A stretch of motion: each active arm's palm path, the object's transform so far at each
/// waypoint, whether the palms hold the object.
pub(super) struct Segment {
    pub right: Option<Vec<Isometry3<f64>>>,
    pub left: Option<Vec<Isometry3<f64>>>,
    pub object: Vec<Isometry3<f64>>,
    pub contact: bool,
    pub palms: PalmContact,
    pub speed_mps: f64,
    /// Palm angular speed (rad/s).
    pub angular_speed_rps: f64,
}

/// Palm poses from `a` (excluded) to `b` (included), at most `lin` m and `ang` rad apart.
pub(super) fn interpolate(
    a: &Isometry3<f64>,
    b: &Isometry3<f64>,
    lin: f64,
    ang: f64,
) -> Vec<Isometry3<f64>> {
    let d = (b.translation.vector - a.translation.vector).norm();
    let r = a.rotation.angle_to(&b.rotation);
    let n = ((d / lin).ceil().max((r / ang).ceil()).max(1.0)) as usize;
    (1..=n)
        .map(|i| {
            let s = i as f64 / n as f64;
            Isometry3::from_parts(
                a.translation.vector.lerp(&b.translation.vector, s).into(),
                a.rotation.slerp(&b.rotation, s),
            )
        })
        .collect()
}

/// The palm pose moved `d` metres along its own y axis (the face normal).
pub(super) fn along_normal(palm: &Isometry3<f64>, d: f64) -> Isometry3<f64> {
    let n = palm.rotation * Vector3::y();
    Translation3::from(n * d) * palm
}

/// Which palms are active for a single-arm skill.
fn contact_for(arm: Arm) -> PalmContact {
    PalmContact {
        right: arm == Arm::Right,
        left: arm == Arm::Left,
    }
}

/// One-arm segment with the other arm holding still.
pub(super) fn one_arm(
    arm: Arm,
    path: Vec<Isometry3<f64>>,
    object: Vec<Isometry3<f64>>,
    contact: bool,
    speed: f64,
    angular: f64,
) -> Segment {
    let (right, left) = match arm {
        Arm::Right => (Some(path), None),
        Arm::Left => (None, Some(path)),
    };
    Segment {
        right,
        left,
        object,
        contact,
        palms: contact_for(arm),
        speed_mps: speed,
        angular_speed_rps: angular,
    }
}

/// A segment of both palms (a grasp), both in contact with the object when `contact`.
pub(super) fn both(
    right: Vec<Isometry3<f64>>,
    left: Vec<Isometry3<f64>>,
    object: Vec<Isometry3<f64>>,
    contact: bool,
    speed: f64,
    angular: f64,
) -> Segment {
    Segment {
        right: Some(right),
        left: Some(left),
        object,
        contact,
        palms: PalmContact {
            right: true,
            left: true,
        },
        speed_mps: speed,
        angular_speed_rps: angular,
    }
}

/// A palm path of each arm (`None`: that arm does not move) and their common length.
pub(super) type PalmPaths = (
    Option<Vec<Isometry3<f64>>>,
    Option<Vec<Isometry3<f64>>>,
    usize,
);

/// Pads two palm paths to the same length with their last poses.
pub(super) fn fit(a: Option<Vec<Isometry3<f64>>>, b: Option<Vec<Isometry3<f64>>>) -> PalmPaths {
    let n = a
        .as_ref()
        .map_or(0, Vec::len)
        .max(b.as_ref().map_or(0, Vec::len));
    let pad = |v: Option<Vec<Isometry3<f64>>>| {
        v.map(|mut v| {
            let end = *v.last().unwrap_or(&Isometry3::identity());
            v.resize(n, end);
            v
        })
    };
    (pad(a), pad(b), n)
}

/// The rotation about world z by `yaw`.
pub(super) fn yaw_rotation(yaw: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
}
