//! The palms' collision boxes and contact poses, for the table clearance of sampled contacts.

use nalgebra::{Isometry3, Point3, Vector3};
use robot::RobotModel;
use robot::palm_from_axes;

use robot::PalmBox;

/// A contact point raised for table clearance stays this far below the face's top (m).
pub const CONTACT_EDGE_M: f64 = 0.005;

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
