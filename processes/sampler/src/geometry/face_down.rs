//! Which turn puts a face of the object on the table: the grasp axis a subgoal needs, and the
//! subgoal that turns a face down (an estimate of what registering its points gives).

use std::f64::consts::PI;

use nalgebra::{Isometry3, Point3, Unit, UnitQuaternion, Vector3};
use robot::transform_about;

use super::object_faces::ObjectFaces;

/// A face whose normal is within this of perpendicular to the grasp axis (|cos| below it,
/// about 17° off) is one the grasp can turn onto the table with a quarter turn about that axis.
pub const MASK_AXIS_COS: f64 = 0.3;

/// A last-step subgoal tilting the object by less than this needs no particular grasp axis.
const TILT_FREE_RAD: f64 = 15.0 * PI / 180.0;

/// The horizontal axis a grasp must turn the object about to achieve `rotation` (which then
/// only adds a yaw): `rotation = Rz(α) · R(h, θ)` with `h = u × z`, `u = rotation⁻¹ z`.
/// `None` when the rotation tilts the object by less than 15°.
pub fn turn_axis(rotation: &UnitQuaternion<f64>) -> Option<Vector3<f64>> {
    let u = rotation.inverse() * Vector3::z();
    if u.z.clamp(-1.0, 1.0).acos() < TILT_FREE_RAD {
        return None;
    }
    u.cross(&Vector3::z()).try_normalize(1e-9)
}

/// The subgoal that turns the outward `normal` of a face of the cloud to −z (the smallest
/// rotation about the centroid) and puts the lowest point on z = 0: an estimate of what
/// registering that face's points onto the table gives.
pub fn face_down_transform(faces: &ObjectFaces, normal: &Vector3<f64>) -> Isometry3<f64> {
    face_down_of(&faces.points, &faces.centroid, normal)
}

/// [`face_down_transform`] of bare points about their centroid `c`.
pub fn face_down_of(
    points: &[Point3<f64>],
    c: &Point3<f64>,
    normal: &Vector3<f64>,
) -> Isometry3<f64> {
    let down = -Vector3::z();
    let rot = UnitQuaternion::rotation_between(normal, &down).unwrap_or_else(|| {
        // The face looks straight up: turn it over about a horizontal axis.
        let axis = Unit::try_new(normal.cross(&Vector3::x()), 1e-9).unwrap_or(Vector3::y_axis());
        UnitQuaternion::from_axis_angle(&axis, PI)
    });
    let lowest = points
        .iter()
        .map(|p| (rot * (p - c)).z)
        .fold(f64::INFINITY, f64::min);
    transform_about(c.coords.into(), rot, [c.x, c.y, -lowest])
}
