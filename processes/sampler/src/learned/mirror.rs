//! The reflection y → −y that lets a right-arm model serve the left arm: the cloud is mirrored
//! into the right arm's world, the model proposes there, and its palm and subgoal are mirrored
//! back.

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};

/// The point mirrored in y.
pub fn point(p: &Point3<f64>) -> Point3<f64> {
    Point3::new(p.x, -p.y, p.z)
}

/// The rigid transform T seen in the mirrored world: M T M with M = diag(1, −1, 1) (a proper
/// transform again; a yaw by θ becomes a yaw by −θ).
pub fn transform(t: &Isometry3<f64>) -> Isometry3<f64> {
    let q = t.rotation.quaternion();
    let v = t.translation.vector;
    Isometry3::from_parts(
        Translation3::new(v.x, -v.y, v.z),
        UnitQuaternion::new_unchecked(Quaternion::new(q.w, -q.i, q.j, -q.k)),
    )
}

/// A palm pose mirrored in y, keeping the palm convention: its y axis (the face's outward
/// normal) and z axis (the fingers) are mirrored, x = y × z (so the frame stays right-handed).
pub fn palm(p: &Isometry3<f64>) -> Isometry3<f64> {
    // M R diag(−1, 1, 1) = (M R M) · Rz(π).
    let turned = transform(p);
    Isometry3::from_parts(
        turned.translation,
        turned.rotation * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(v: Vector3<f64>) -> Vector3<f64> {
        Vector3::new(v.x, -v.y, v.z)
    }

    #[test]
    fn a_mirrored_transform_moves_mirrored_points_to_mirrored_places() {
        let t = Isometry3::from_parts(
            Translation3::new(0.1, -0.2, 0.03),
            UnitQuaternion::from_euler_angles(0.3, -0.5, 1.1),
        );
        let mt = transform(&t);
        for p in [
            Point3::new(0.4, 0.1, 0.02),
            Point3::new(-0.3, 0.7, 0.5),
            Point3::origin(),
        ] {
            let expected = point(&(t * p));
            assert!((mt * point(&p) - expected).norm() < 1e-12);
        }
        assert!((transform(&mt).to_homogeneous() - t.to_homogeneous()).norm() < 1e-12);
        let yaw = Isometry3::rotation(Vector3::z() * 0.4);
        assert!((transform(&yaw).rotation.angle() - 0.4).abs() < 1e-12);
        assert!((transform(&yaw).rotation * Vector3::x()).y < 0.0);
    }

    #[test]
    fn a_mirrored_palm_keeps_its_normal_and_fingers_mirrored_and_stays_right_handed() {
        let p = Isometry3::from_parts(
            Translation3::new(0.4, -0.05, 0.03),
            UnitQuaternion::from_euler_angles(0.2, 0.1, -0.7),
        );
        let q = palm(&p);
        let axis = |i: &Isometry3<f64>, v: Vector3<f64>| i.rotation * v;
        assert!((axis(&q, Vector3::y()) - m(axis(&p, Vector3::y()))).norm() < 1e-12);
        assert!((axis(&q, Vector3::z()) - m(axis(&p, Vector3::z()))).norm() < 1e-12);
        assert!((axis(&q, Vector3::x()) + m(axis(&p, Vector3::x()))).norm() < 1e-12);
        assert!((q.translation.vector - Vector3::new(0.4, 0.05, 0.03)).norm() < 1e-12);
        assert!((palm(&q).to_homogeneous() - p.to_homogeneous()).norm() < 1e-12);
    }
}
