//! The fused object cloud of one frame.

use nalgebra::{Point3, Vector3};
use shared_types::messages::Point3f;

use crate::sampling::farthest_point_sample;

/// The object's points seen by all views of one frame, fused in the world frame.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Capture {
    /// All views' object points (world frame), view after view, each in row-major pixel order.
    pub points: Vec<Point3f>,
    /// How many of `points` each view contributed, in view order.
    pub per_view: Vec<usize>,
}

impl Capture {
    /// Whether no view saw the object.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The points view `index` contributed (empty for an unknown view).
    pub fn view_points(&self, index: usize) -> &[Point3f] {
        if index >= self.per_view.len() {
            return &[];
        }
        let start: usize = self.per_view[..index].iter().sum();
        let end = (start + self.per_view[index]).min(self.points.len());
        &self.points[start.min(end)..end]
    }

    /// `n` points spread over the cloud by farthest-point sampling (all if there are fewer).
    pub fn downsampled(&self, n: usize) -> Vec<Point3f> {
        farthest_point_sample(&self.points, n)
    }

    /// The centroid of the cloud, `None` when it is empty.
    pub fn centroid(&self) -> Option<Point3f> {
        if self.points.is_empty() {
            return None;
        }
        let sum: Vector3<f64> = self.points.iter().map(|p| Point3::from(p).coords).sum();
        Some(Point3f::from(Point3::from(sum / self.points.len() as f64)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn view_slices_follow_per_view() {
        let p = |x: f32| Point3f::new(x, 0.0, 0.0);
        let c = Capture {
            points: vec![p(0.0), p(1.0), p(2.0)],
            per_view: vec![1, 0, 2],
        };
        assert_eq!(c.view_points(0), &[p(0.0)]);
        assert!(c.view_points(1).is_empty());
        assert_eq!(c.view_points(2), &[p(1.0), p(2.0)]);
        assert!(c.view_points(3).is_empty());
        assert_eq!(c.centroid(), Some(p(1.0)));
        assert_eq!(Capture::default().centroid(), None);
    }
}
