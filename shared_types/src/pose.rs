//! The pose type of messages and files: position + unit quaternion (x, y, z, w), f64.

use iceoryx2::prelude::ZeroCopySend;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::validate::MessageError;

/// A rigid pose, world frame unless said otherwise. `{"pos": [x,y,z], "quat_xyzw": [x,y,z,w]}`
/// in files; the same layout in shared memory.
///
/// The wire form of a pose: converts to and from nalgebra's [`Isometry3`] with `From` (the
/// same as [`Pose7::to_isometry`] and [`Pose7::from_isometry`]), and to and from its seven
/// numbers `[x, y, z, qx, qy, qz, qw]` (exact, as stored).
///
/// ```
/// use nalgebra::{Isometry3, Vector3};
/// use shared_types::Pose7;
/// let iso = Isometry3::new(Vector3::new(0.4, 0.0, 0.02), Vector3::z() * 0.3);
/// let wire = Pose7::from(&iso);
/// let back: Isometry3<f64> = wire.into();
/// assert!((back.translation.vector - iso.translation.vector).norm() < 1e-12);
/// assert_eq!(Pose7::from(<[f64; 7]>::from(wire)), wire);
/// ```
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ZeroCopySend)]
#[serde(deny_unknown_fields)]
pub struct Pose7 {
    /// Position in metres.
    pub pos: [f64; 3],
    /// Orientation as a quaternion (x, y, z, w).
    pub quat_xyzw: [f64; 4],
}

impl Default for Pose7 {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Pose7 {
    /// The identity pose.
    pub const IDENTITY: Pose7 = Pose7 {
        pos: [0.0; 3],
        quat_xyzw: [0.0, 0.0, 0.0, 1.0],
    };

    /// Checks that every number is finite and the quaternion is (close to) unit length.
    pub fn validate(&self, what: &'static str) -> Result<(), MessageError> {
        if self
            .pos
            .iter()
            .chain(self.quat_xyzw.iter())
            .any(|v| !v.is_finite())
        {
            return Err(MessageError::NonFinite { field: what });
        }
        let n = self.quat_xyzw.iter().map(|v| v * v).sum::<f64>().sqrt();
        if (n - 1.0).abs() > 1e-3 {
            return Err(MessageError::OutOfRange {
                field: what,
                detail: format!("quaternion norm {n:.4}, expected 1"),
            });
        }
        Ok(())
    }

    /// Converts to a nalgebra isometry (the quaternion is renormalised).
    pub fn to_isometry(&self) -> Isometry3<f64> {
        let [x, y, z, w] = self.quat_xyzw;
        Isometry3::from_parts(
            Translation3::new(self.pos[0], self.pos[1], self.pos[2]),
            UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
        )
    }

    /// Converts from a nalgebra isometry.
    pub fn from_isometry(iso: &Isometry3<f64>) -> Self {
        let t = iso.translation.vector;
        let q = iso.rotation.quaternion();
        Pose7 {
            pos: [t.x, t.y, t.z],
            quat_xyzw: [q.i, q.j, q.k, q.w],
        }
    }

    /// Position as a vector.
    pub fn position(&self) -> Vector3<f64> {
        Vector3::new(self.pos[0], self.pos[1], self.pos[2])
    }
}

/// [`Pose7::to_isometry`]: the quaternion is renormalised.
impl From<Pose7> for Isometry3<f64> {
    fn from(p: Pose7) -> Self {
        p.to_isometry()
    }
}

/// [`Pose7::to_isometry`]: the quaternion is renormalised.
impl From<&Pose7> for Isometry3<f64> {
    fn from(p: &Pose7) -> Self {
        p.to_isometry()
    }
}

/// [`Pose7::from_isometry`]: exact.
impl From<Isometry3<f64>> for Pose7 {
    fn from(iso: Isometry3<f64>) -> Self {
        Pose7::from_isometry(&iso)
    }
}

/// [`Pose7::from_isometry`]: exact.
impl From<&Isometry3<f64>> for Pose7 {
    fn from(iso: &Isometry3<f64>) -> Self {
        Pose7::from_isometry(iso)
    }
}

/// The seven numbers `[x, y, z, qx, qy, qz, qw]`, exact.
impl From<Pose7> for [f64; 7] {
    fn from(p: Pose7) -> Self {
        let [x, y, z] = p.pos;
        let [qx, qy, qz, qw] = p.quat_xyzw;
        [x, y, z, qx, qy, qz, qw]
    }
}

/// The pose of seven numbers `[x, y, z, qx, qy, qz, qw]`, exact (not normalised, not checked:
/// [`Pose7::validate`] does that).
impl From<[f64; 7]> for Pose7 {
    fn from([x, y, z, qx, qy, qz, qw]: [f64; 7]) -> Self {
        Pose7 {
            pos: [x, y, z],
            quat_xyzw: [qx, qy, qz, qw],
        }
    }
}

/// Position error (m) and rotation angle (rad) between two poses.
pub fn pose_error(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    let dp = (a.translation.vector - b.translation.vector).norm();
    let da = a.rotation.angle_to(&b.rotation);
    (dp, da)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn isometry_round_trip() {
        let iso = Isometry3::new(Vector3::new(0.1, -0.2, 0.3), Vector3::new(0.4, 0.5, -0.6));
        let back = Pose7::from_isometry(&iso).to_isometry();
        let (dp, da) = pose_error(&iso, &back);
        assert!(dp < 1e-12 && da < 1e-9);
    }

    #[test]
    fn the_from_conversions_are_the_isometry_methods() {
        let iso = Isometry3::new(Vector3::new(0.1, -0.2, 0.3), Vector3::new(0.4, 0.5, -0.6));
        let wire = Pose7::from(&iso);
        assert_eq!(wire, Pose7::from_isometry(&iso));
        assert_eq!(Pose7::from(iso), wire);
        assert_eq!(Isometry3::from(wire), wire.to_isometry());
        assert_eq!(Isometry3::from(&wire), wire.to_isometry());
        let (dp, da) = pose_error(&iso, &Isometry3::from(wire));
        assert!(dp < 1e-12 && da < 1e-9);
    }

    #[test]
    fn a_pose_is_its_seven_numbers_in_order() {
        let p = Pose7 {
            pos: [1.0, 2.0, 3.0],
            quat_xyzw: [0.0, 0.0, 0.6, 0.8],
        };
        let seven = <[f64; 7]>::from(p);
        assert_eq!(seven, [1.0, 2.0, 3.0, 0.0, 0.0, 0.6, 0.8]);
        assert_eq!(Pose7::from(seven), p);
        // A non-unit quaternion is kept as given; reading it as an isometry renormalises it.
        let raw = Pose7::from([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 2.0]);
        assert_eq!(raw.quat_xyzw, [0.0, 0.0, 0.0, 2.0]);
        assert_eq!(Isometry3::from(raw), Isometry3::identity());
    }

    #[test]
    fn rejects_nan_and_non_unit_quaternion() {
        let mut p = Pose7::IDENTITY;
        p.pos[1] = f64::NAN;
        assert!(p.validate("pose").is_err());
        let q = Pose7 {
            pos: [0.0; 3],
            quat_xyzw: [0.0, 0.0, 0.0, 2.0],
        };
        assert!(q.validate("pose").is_err());
        assert!(Pose7::IDENTITY.validate("pose").is_ok());
    }

    #[test]
    fn json_layout_matches_the_file_format() {
        let p: Pose7 = serde_json::from_str(r#"{"pos":[1,2,3],"quat_xyzw":[0,0,0,1]}"#).unwrap();
        assert_eq!(p.pos, [1.0, 2.0, 3.0]);
        assert!(serde_json::from_str::<Pose7>(r#"{"pos":[1,2,3],"quat":[0,0,0,1]}"#).is_err());
    }
}
