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
    /// Checks the header against its payload: lengths agree, the sampled cloud fits the
    /// models (1..=[`MAX_MODEL_POINTS`](super::MAX_MODEL_POINTS) points) and every point is
    /// finite.
    pub fn validate(&self, points: &[Point3f]) -> Result<(), MessageError> {
        let n = self.n_sampled as usize;
        if n == 0 || n > super::MAX_MODEL_POINTS {
            return Err(MessageError::OutOfRange {
                field: "cloud.n_sampled",
                detail: format!("{n} points, allowed 1..={}", super::MAX_MODEL_POINTS),
            });
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A sampled cloud larger than a candidate's mask is refused on receipt (the planner sliced
    /// `mask[..n_sampled]` and panicked on one).
    #[test]
    fn a_sampled_cloud_must_fit_the_models() {
        let header = |n_sampled: u32, n_full: u32| CloudHeader {
            n_sampled,
            n_full,
            ..Default::default()
        };
        let points = vec![Point3f::new(0.4, 0.0, 0.05); 300];
        assert!(header(100, 200).validate(&points).is_ok());
        let big = header(200, 100).validate(&points).unwrap_err().to_string();
        assert!(big.contains("cloud.n_sampled"), "{big}");
        assert!(header(0, 300).validate(&points).is_err());
        assert!(header(100, 100).validate(&points).is_err());
        let mut nan = points.clone();
        nan[7].z = f32::NAN;
        assert!(header(100, 200).validate(&nan).is_err());
    }
}
