//! SE(2) subgoals of pull and push: a yaw about the centroid and a move on the table.

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use robot::transform_about;

/// The SE(2) subgoal turning the object by `dyaw` about its centroid `c` and moving the
/// centroid to (x, y) at the same height.
pub fn planar(c: &Point3<f64>, dyaw: f64, x: f64, y: f64) -> Isometry3<f64> {
    transform_about(
        c.coords.into(),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), dyaw),
        [x, y, c.z],
    )
}

/// The centroid's move (dx, dy) at the end of a push along a constant-curvature arc: `length_m`
/// of arc that starts heading along the push direction −`normal` (its horizontal part) and
/// turns that heading by `dyaw` (rad); a straight line when `dyaw` is under 1e-9 rad.
///
/// ```
/// let (dx, dy) = sampler::push_arc(&nalgebra::Vector3::new(-1.0, 0.0, 0.0), 0.1, 0.0);
/// assert!((dx - 0.1).abs() < 1e-12 && dy.abs() < 1e-12);
/// ```
pub fn push_arc(normal: &Vector3<f64>, length_m: f64, dyaw: f64) -> (f64, f64) {
    let heading = (-normal.y).atan2(-normal.x);
    if dyaw.abs() < 1e-9 {
        (length_m * heading.cos(), length_m * heading.sin())
    } else {
        let rho = length_m / dyaw;
        (
            rho * ((heading + dyaw).sin() - heading.sin()),
            rho * (heading.cos() - (heading + dyaw).cos()),
        )
    }
}

/// T projected onto SE(2) about the centroid `c`: the yaw of T's rotation, the centroid moved in
/// x and y only.
pub fn se2_about(t: &Isometry3<f64>, c: &Point3<f64>) -> Isometry3<f64> {
    let x = t.rotation * Vector3::x();
    let yaw = x.y.atan2(x.x);
    let moved = t * c;
    planar(c, yaw, moved.x, moved.y)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_push_arc_of_a_turn_ends_on_its_circle_and_a_straight_one_along_the_push() {
        let normal = Vector3::new(0.6, -0.8, 0.0);
        let (dx, dy) = push_arc(&normal, 0.12, 0.0);
        assert!((dx + 0.6 * 0.12).abs() < 1e-12 && (dy - 0.8 * 0.12).abs() < 1e-12);
        // A turn by dyaw along an arc of radius ρ = length / dyaw spans a chord of 2ρ·sin(dyaw/2).
        let (length, dyaw) = (0.1, 0.4);
        let (dx, dy) = push_arc(&normal, length, dyaw);
        let chord = 2.0 * (length / dyaw) * (dyaw / 2.0).sin();
        assert!((dx.hypot(dy) - chord).abs() < 1e-12);
        // It starts along −n and bends to the left for a positive turn.
        let ahead = -normal;
        assert!(dx * ahead.x + dy * ahead.y > 0.0);
        assert!(ahead.x * dy - ahead.y * dx > 0.0);
    }
}
