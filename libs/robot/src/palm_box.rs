//! The palms' collision boxes relative to their tip (contact) frames, for table-clearance
//! checks of palm poses drawn by samplers.

use nalgebra::{Isometry3, Point3, Vector3};

use crate::{ArmChain, LinkShape};

/// A palm whose finger axis has a z component above this points up (never sampled).
pub const FINGERS_UP_Z: f64 = 0.05;

/// One palm's collision box relative to its tip (contact) frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PalmBox {
    /// Half extents (m).
    pub half_extents: Vector3<f64>,
    /// Box centre pose in the tip frame.
    pub in_tip: Isometry3<f64>,
}

impl PalmBox {
    /// The palm box of an arm chain (`None` if the chain has no box palm).
    pub fn of(chain: &ArmChain) -> Option<PalmBox> {
        let g = chain.geometry.iter().find(|g| g.is_palm)?;
        let LinkShape::Cuboid { half_extents } = g.shape else {
            return None;
        };
        Some(PalmBox {
            half_extents,
            in_tip: chain.tip.inverse() * g.local,
        })
    }

    /// The lowest world z of the box with the tip frame at `palm`.
    pub fn lowest_z(&self, palm: &Isometry3<f64>) -> f64 {
        let pose = palm * self.in_tip;
        let h = self.half_extents;
        let mut lowest = f64::INFINITY;
        for sx in [-1.0, 1.0] {
            for sy in [-1.0, 1.0] {
                for sz in [-1.0, 1.0] {
                    lowest = lowest.min((pose * Point3::new(sx * h.x, sy * h.y, sz * h.z)).z);
                }
            }
        }
        lowest
    }

    /// Whether `palm` keeps the box `clearance_m` above the table with its fingers not up.
    pub fn clear(&self, palm: &Isometry3<f64>, clearance_m: f64) -> bool {
        (palm.rotation * Vector3::z()).z <= FINGERS_UP_Z && self.lowest_z(palm) >= clearance_m
    }
}

/// A palm pose from its axes in the world frame (columns x, y = face normal, z = fingers) and
/// the contact point; the axes must be orthonormal and right-handed.
pub fn palm_from_axes(
    x: [f64; 3],
    y: [f64; 3],
    z: [f64; 3],
    pos: [f64; 3],
) -> nalgebra::Isometry3<f64> {
    use nalgebra::{Matrix3, Rotation3, Translation3, UnitQuaternion};
    let m = Matrix3::from_columns(&[Vector3::from(x), Vector3::from(y), Vector3::from(z)]);
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m));
    Isometry3::from_parts(Translation3::new(pos[0], pos[1], pos[2]), rot)
}
