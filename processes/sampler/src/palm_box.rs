//! The palms' collision boxes, for the table clearance of sampled contact poses.

use nalgebra::{Isometry3, Point3, Vector3};
use planner::robot::{ArmChain, LinkShape, RobotModel};
use planner::skills::palm_from_axes;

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

/// How far `palm` must rise so that its box clears the table by `clearance_m` (0 if it does).
pub fn rise_to_clear(boxed: &PalmBox, palm: &Isometry3<f64>, clearance_m: f64) -> f64 {
    (clearance_m + 1e-4 - boxed.lowest_z(palm)).max(0.0)
}

/// Both palms' boxes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PalmBoxes {
    /// Right palm.
    pub right: PalmBox,
    /// Left palm.
    pub left: PalmBox,
}

impl PalmBoxes {
    /// The palm boxes of `model`; `None` if an arm has no box palm.
    pub fn of(model: &RobotModel) -> Option<PalmBoxes> {
        Some(PalmBoxes {
            right: PalmBox::of(&model.right)?,
            left: PalmBox::of(&model.left)?,
        })
    }
}

/// The palm pose with its y axis along `normal` (the contacted face's outward normal), its
/// fingers (z axis) along `fingers` projected onto the face, its tip at `at`. `None` when
/// `fingers` is (nearly) parallel to `normal`.
pub fn palm_pose(
    normal: &Vector3<f64>,
    fingers: &Vector3<f64>,
    at: &Point3<f64>,
) -> Option<Isometry3<f64>> {
    let y = normal.try_normalize(1e-9)?;
    let z = (fingers - y * fingers.dot(&y)).try_normalize(1e-6)?;
    let x = y.cross(&z);
    Some(palm_from_axes(
        x.into(),
        y.into(),
        z.into(),
        at.coords.into(),
    ))
}
