//! The one boundary between our nalgebra f64 math and parry/rapier's glam f32 types.

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use parry3d::glamx::Quat;
use parry3d::math::{Pose, Vector};

/// nalgebra f64 isometry → parry/rapier pose (f32).
pub fn iso_to_pose(iso: &Isometry3<f64>) -> Pose {
    let t = iso.translation.vector;
    let q = iso.rotation.quaternion();
    Pose::from_parts(
        Vector::new(t.x as f32, t.y as f32, t.z as f32),
        Quat::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize(),
    )
}

/// parry/rapier pose (f32) → nalgebra f64 isometry.
pub fn pose_to_iso(pose: &Pose) -> Isometry3<f64> {
    let t = pose.translation;
    let q = pose.rotation;
    Isometry3::from_parts(
        Translation3::new(t.x as f64, t.y as f64, t.z as f64),
        UnitQuaternion::from_quaternion(Quaternion::new(
            q.w as f64, q.x as f64, q.y as f64, q.z as f64,
        )),
    )
}

/// nalgebra f64 vector → glam f32 vector.
pub fn vec_to_glam(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x as f32, v.y as f32, v.z as f32)
}

/// nalgebra f64 point → glam f32 vector.
pub fn point_to_glam(p: &Point3<f64>) -> Vector {
    Vector::new(p.x as f32, p.y as f32, p.z as f32)
}

/// glam f32 vector → nalgebra f64 vector.
pub fn glam_to_vec(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x as f64, v.y as f64, v.z as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::pose::pose_error;

    #[test]
    fn pose_round_trip_is_f32_exact() {
        let iso = Isometry3::new(Vector3::new(0.4, -0.1, 0.05), Vector3::new(0.3, -1.2, 2.0));
        let back = pose_to_iso(&iso_to_pose(&iso));
        let (dp, da) = pose_error(&iso, &back);
        assert!(dp < 1e-6 && da < 1e-5, "{dp} {da}");
        let p = iso_to_pose(&iso).transform_point(Vector::new(0.1, 0.2, 0.3));
        let q = iso * Point3::new(0.1, 0.2, 0.3);
        assert!((glam_to_vec(p) - q.coords).norm() < 1e-6);
    }
}
