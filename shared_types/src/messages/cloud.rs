use iceoryx2::prelude::ZeroCopySend;

use super::MsgHeader;
use crate::validate::MessageError;

/// A point in metres (world frame unless said otherwise).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("rpo::Point3f.v1")]
pub struct Point3f {
    /// x (m).
    pub x: f32,
    /// y (m).
    pub y: f32,
    /// z (m).
    pub z: f32,
}

impl Point3f {
    /// A new point.
    pub fn new(x: f32, y: f32, z: f32) -> Self {
        Point3f { x, y, z }
    }

    /// Whether all coordinates are finite.
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.z.is_finite()
    }
}

/// User header of the `PointCloud` message; the payload slice holds `n_sampled` downsampled
/// points followed by `n_full` points of the full fused cloud.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("rpo::CloudHeader.v1")]
pub struct CloudHeader {
    /// Trace and timing.
    pub header: MsgHeader,
    /// Points at the front of the slice downsampled for the models.
    pub n_sampled: u32,
    /// Points of the full cloud after them.
    pub n_full: u32,
    /// Time the camera spent rendering and fusing (ns).
    pub render_ns: u64,
}

impl CloudHeader {
    /// Checks the header against its payload: lengths agree and every point is finite.
    pub fn validate(&self, points: &[Point3f]) -> Result<(), MessageError> {
        let expected = self.n_sampled as usize + self.n_full as usize;
        if points.len() != expected {
            return Err(MessageError::Length {
                field: "cloud.points",
                got: points.len(),
                expected,
            });
        }
        if !points.iter().all(Point3f::is_finite) {
            return Err(MessageError::NonFinite {
                field: "cloud.points",
            });
        }
        Ok(())
    }
}
