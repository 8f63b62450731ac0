//! The object as the skills see it: collision geometry and a pose.

use nalgebra::{Isometry3, Point3};
use parry3d::math::Vector;
use parry3d::shape::SharedShape;

/// Object geometry for collision checks: a convex shape in its own frame and its world pose.
/// Built from a pointcloud (planning) or from the true shape (privileged data generation).
#[derive(Clone)]
pub struct ObjectGeometry {
    /// Convex shape in the object's frame.
    pub shape: SharedShape,
    /// World pose of that frame.
    pub pose: Isometry3<f64>,
    /// Lowest z of the shape's points in its frame relative to the pose origin (for checks).
    pub points: Vec<Point3<f64>>,
    /// How far above the lowest point a point may lie and still count as standing on the table
    /// (m): a cloud's noise, or a true shape's settling (see [`SUPPORT_BAND_CLOUD_M`]).
    pub support_band_m: f64,
}

/// The support band of a cloud (m): the cameras' depth noise and the registration's tilt.
pub const SUPPORT_BAND_CLOUD_M: f64 = 0.003;

/// The support band of a true shape (m): above what physics leaves of a settled face's tilt,
/// below the 0.4-0.7 mm that the next strip round a polygonised cylinder's side (2-3.5 cm
/// radius) stands above the table.
pub const SUPPORT_BAND_SHAPE_M: f64 = 0.00025;

impl ObjectGeometry {
    /// The convex hull of a world-frame cloud (frame = world, pose = identity). `None` if the
    /// cloud spans no volume.
    pub fn from_cloud(points: &[Point3<f64>]) -> Option<ObjectGeometry> {
        let pts: Vec<Vector> = points
            .iter()
            .map(|p| Vector::new(p.x as f32, p.y as f32, p.z as f32))
            .collect();
        let shape = SharedShape::convex_hull(&pts)?;
        Some(ObjectGeometry {
            shape,
            pose: Isometry3::identity(),
            points: points.to_vec(),
            support_band_m: SUPPORT_BAND_CLOUD_M,
        })
    }

    /// A known shape at a known pose (privileged), with sample points of its hull.
    pub fn from_shape(
        shape: &shared_types::ObjectShape,
        pose: Isometry3<f64>,
    ) -> Option<ObjectGeometry> {
        let (s, local) = cloud::shape::parry_shape(shape)?;
        let local = cloud::convert::pose_to_iso(&local);
        let shape = if local == Isometry3::identity() && shape.is_convex() {
            s
        } else {
            // Bake the local offset into a hull of the shape's vertices; the planner works on
            // the hull of a shape that is not convex.
            let pts: Vec<Vector> = shape
                .hull_vertices()
                .iter()
                .map(|p| Vector::new(p.x as f32, p.y as f32, p.z as f32))
                .collect();
            SharedShape::convex_hull(&pts)?
        };
        let points = shape_points(&shape);
        Some(ObjectGeometry {
            shape,
            pose,
            points,
            support_band_m: SUPPORT_BAND_SHAPE_M,
        })
    }

    /// The geometry moved by the world-frame transform `t`.
    pub fn transformed(&self, t: &Isometry3<f64>) -> ObjectGeometry {
        ObjectGeometry {
            shape: self.shape.clone(),
            pose: t * self.pose,
            points: self.points.clone(),
            support_band_m: self.support_band_m,
        }
    }

    /// World-frame points of the geometry at its pose.
    pub fn world_points(&self) -> impl Iterator<Item = Point3<f64>> + '_ {
        self.points.iter().map(|p| self.pose * p)
    }

    /// The world-frame centroid of the points.
    pub fn centroid(&self) -> Point3<f64> {
        let n = self.points.len().max(1) as f64;
        Point3::from(
            self.world_points()
                .fold(nalgebra::Vector3::zeros(), |a, p| a + p.coords)
                / n,
        )
    }
}

fn shape_points(shape: &SharedShape) -> Vec<Point3<f64>> {
    if let Some(poly) = shape.as_convex_polyhedron() {
        poly.points()
            .iter()
            .map(|p| Point3::new(p.x as f64, p.y as f64, p.z as f64))
            .collect()
    } else if let Some(c) = shape.as_cuboid() {
        let h = c.half_extents;
        let mut v = Vec::new();
        for sx in [-1.0, 1.0] {
            for sy in [-1.0, 1.0] {
                for sz in [-1.0, 1.0] {
                    v.push(Point3::new(
                        sx * h.x as f64,
                        sy * h.y as f64,
                        sz * h.z as f64,
                    ));
                }
            }
        }
        v
    } else {
        Vec::new()
    }
}
