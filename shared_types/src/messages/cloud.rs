use iceoryx2::prelude::ZeroCopySend;
use nalgebra::Point3;

use super::MsgHeader;
use crate::validate::MessageError;

/// A point in metres (world frame unless said otherwise).
///
/// The wire form of a point: converts to and from nalgebra's [`Point3`] with `From`. To f64 the
/// conversion is exact; from f64 each coordinate is rounded to the nearest f32 (`as f32`: ties
/// to even, beyond the f32 range to ±∞, NaN stays NaN), so a wire point read as f64 and written
/// back is the same point bit for bit.
///
/// ```
/// use nalgebra::Point3;
/// use shared_types::messages::Point3f;
/// let wire = Point3f::from(Point3::new(0.1_f64, -0.2, 0.3));
/// assert_eq!(wire, Point3f::new(0.1, -0.2, 0.3));
/// let p: Point3<f64> = wire.into();
/// assert_eq!(p.x, 0.1_f32 as f64);
/// ```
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

/// Exact: every f32 is an f64.
impl From<Point3f> for Point3<f64> {
    fn from(p: Point3f) -> Self {
        Point3::new(f64::from(p.x), f64::from(p.y), f64::from(p.z))
    }
}

/// Exact, as for the owned point.
impl From<&Point3f> for Point3<f64> {
    fn from(p: &Point3f) -> Self {
        Point3::from(*p)
    }
}

/// Rounds each coordinate to the nearest f32 (`as f32`).
impl From<Point3<f64>> for Point3f {
    fn from(p: Point3<f64>) -> Self {
        Point3f::new(p.x as f32, p.y as f32, p.z as f32)
    }
}

/// Rounds each coordinate to the nearest f32 (`as f32`), as for the owned point.
impl From<&Point3<f64>> for Point3f {
    fn from(p: &Point3<f64>) -> Self {
        Point3f::from(*p)
    }
}

/// Exact: the same three f32s.
impl From<Point3f> for Point3<f32> {
    fn from(p: Point3f) -> Self {
        Point3::new(p.x, p.y, p.z)
    }
}

/// Exact, as for the owned point.
impl From<&Point3f> for Point3<f32> {
    fn from(p: &Point3f) -> Self {
        Point3::from(*p)
    }
}

/// Exact: the same three f32s.
impl From<Point3<f32>> for Point3f {
    fn from(p: Point3<f32>) -> Self {
        Point3f::new(p.x, p.y, p.z)
    }
}

/// Exact: `[x, y, z]`.
impl From<Point3f> for [f32; 3] {
    fn from(p: Point3f) -> Self {
        [p.x, p.y, p.z]
    }
}

/// Exact: `[x, y, z]`.
impl From<[f32; 3]> for Point3f {
    fn from([x, y, z]: [f32; 3]) -> Self {
        Point3f::new(x, y, z)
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

    #[test]
    fn a_wire_point_survives_the_trip_through_f64_bit_for_bit() {
        for p in [
            Point3f::new(0.4, -0.0123456, 0.02),
            Point3f::new(1e-7, f32::MAX, -0.0),
            Point3f::new(f32::MIN_POSITIVE, -1.0 / 3.0, 12345.678),
        ] {
            let wide = Point3::<f64>::from(p);
            assert_eq!(
                (wide.x, wide.y, wide.z),
                (p.x as f64, p.y as f64, p.z as f64)
            );
            let back = Point3f::from(wide);
            assert_eq!(
                [back.x.to_bits(), back.y.to_bits(), back.z.to_bits()],
                [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]
            );
            assert_eq!(Point3f::from(Point3::<f32>::from(&p)), p);
            assert_eq!(Point3f::from(<[f32; 3]>::from(p)), p);
        }
    }

    #[test]
    fn an_f64_point_is_rounded_to_the_nearest_f32() {
        let p = Point3::new(0.1_f64, 1.0 + 2f64.powi(-24), 1e300);
        let wire = Point3f::from(&p);
        assert_eq!(wire.x, 0.1_f32);
        assert_eq!(wire.y, 1.0, "a tie rounds to even");
        assert_eq!(wire.z, f32::INFINITY, "beyond the f32 range");
        let back = Point3::<f64>::from(wire);
        assert!((back.x - 0.1).abs() <= 0.1 * f64::from(f32::EPSILON) / 2.0);
        assert!(Point3f::from(Point3::new(f64::NAN, 0.0, 0.0)).x.is_nan());
    }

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
