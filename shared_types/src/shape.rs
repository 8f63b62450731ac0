//! Object shapes: the runtime type (serde, for files and config). Their parry form lives in
//! `cloud::shape`.
//!
//! Conventions: the object frame has its origin at the centroid; a cuboid's `dims` are its full
//! extents along x, y, z; a cylinder's axis is its z axis (URDF convention; parry's cylinder runs
//! along y, converted in `cloud::shape` and nowhere else).

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::validate::MessageError;

/// Most vertices a convex-mesh object may have (fixed capacity of the message).
pub const MAX_MESH_VERTICES: usize = 128;

/// Segments used where a cylinder must be polygonised (e.g. convex hulls).
pub const CYLINDER_SEGMENTS: usize = 32;

/// The shape of a manipulated object, in its own frame (origin at the centroid).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
pub enum ObjectShape {
    /// A box with full extents `dims` (m) along its x, y, z axes.
    Cuboid {
        /// Full extents (m).
        dims: [f64; 3],
    },
    /// A cylinder along its z axis.
    Cylinder {
        /// Radius (m).
        radius: f64,
        /// Height along z (m).
        height: f64,
    },
    /// A convex polyhedron given by its vertices (object frame, centroid at the origin).
    ConvexMesh {
        /// Vertices (m).
        vertices: Vec<[f64; 3]>,
    },
}

/// The shape as a person reads it: `cuboid 80 x 130 x 130 mm`, `cylinder r 30 mm, h 100 mm`.
impl std::fmt::Display for ObjectShape {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ObjectShape::Cuboid { dims } => write!(
                f,
                "cuboid {:.0} x {:.0} x {:.0} mm",
                dims[0] * 1e3,
                dims[1] * 1e3,
                dims[2] * 1e3
            ),
            ObjectShape::Cylinder { radius, height } => write!(
                f,
                "cylinder r {:.0} mm, h {:.0} mm",
                radius * 1e3,
                height * 1e3
            ),
            ObjectShape::ConvexMesh { vertices } => {
                write!(f, "convex mesh of {} vertices", vertices.len())
            }
        }
    }
}

impl ObjectShape {
    /// Checks sizes are positive and finite (and below 1 m) and meshes are usable.
    pub fn validate(&self) -> Result<(), MessageError> {
        let positive = |field: &'static str, v: f64| {
            if !v.is_finite() {
                Err(MessageError::NonFinite { field })
            } else if v <= 0.0 || v > 1.0 {
                Err(MessageError::OutOfRange {
                    field,
                    detail: format!("{v} m, allowed (0, 1]"),
                })
            } else {
                Ok(())
            }
        };
        match self {
            ObjectShape::Cuboid { dims } => {
                for d in dims {
                    positive("object.dims", *d)?;
                }
            }
            ObjectShape::Cylinder { radius, height } => {
                positive("object.radius", *radius)?;
                positive("object.height", *height)?;
            }
            ObjectShape::ConvexMesh { vertices } => {
                if vertices.len() < 4 || vertices.len() > MAX_MESH_VERTICES {
                    return Err(MessageError::OutOfRange {
                        field: "object.vertices",
                        detail: format!(
                            "{} vertices, allowed 4..={MAX_MESH_VERTICES}",
                            vertices.len()
                        ),
                    });
                }
                if vertices.iter().flatten().any(|v| !v.is_finite()) {
                    return Err(MessageError::NonFinite {
                        field: "object.vertices",
                    });
                }
                if !spans_volume(&self.hull_vertices()) {
                    return Err(MessageError::OutOfRange {
                        field: "object.vertices",
                        detail: "vertices span no volume".into(),
                    });
                }
            }
        }
        Ok(())
    }

    /// Vertices of the shape (cylinders polygonised with [`CYLINDER_SEGMENTS`]), object frame.
    pub fn hull_vertices(&self) -> Vec<Point3<f64>> {
        match self {
            ObjectShape::Cuboid { dims } => {
                let h = Vector3::new(dims[0], dims[1], dims[2]) / 2.0;
                let mut v = Vec::with_capacity(8);
                for sx in [-1.0, 1.0] {
                    for sy in [-1.0, 1.0] {
                        for sz in [-1.0, 1.0] {
                            v.push(Point3::new(sx * h.x, sy * h.y, sz * h.z));
                        }
                    }
                }
                v
            }
            ObjectShape::Cylinder { radius, height } => {
                let mut v = Vec::with_capacity(2 * CYLINDER_SEGMENTS);
                for i in 0..CYLINDER_SEGMENTS {
                    let a = i as f64 / CYLINDER_SEGMENTS as f64 * std::f64::consts::TAU;
                    for z in [-height / 2.0, height / 2.0] {
                        v.push(Point3::new(radius * a.cos(), radius * a.sin(), z));
                    }
                }
                v
            }
            ObjectShape::ConvexMesh { vertices } => vertices
                .iter()
                .map(|v| Point3::new(v[0], v[1], v[2]))
                .collect(),
        }
    }

    /// Radius of a sphere about the origin that encloses the shape.
    pub fn bounding_radius(&self) -> f64 {
        match self {
            ObjectShape::Cuboid { dims } => Vector3::new(dims[0], dims[1], dims[2]).norm() / 2.0,
            ObjectShape::Cylinder { radius, height } => {
                (radius * radius + height * height / 4.0).sqrt()
            }
            ObjectShape::ConvexMesh { .. } => self
                .hull_vertices()
                .iter()
                .map(|p| p.coords.norm())
                .fold(0.0, f64::max),
        }
    }
}

/// Whether the points span a volume: some four of them are not coplanar (1 µm tolerance).
fn spans_volume(points: &[Point3<f64>]) -> bool {
    let Some(a) = points.first() else {
        return false;
    };
    let farthest = |score: &dyn Fn(&Point3<f64>) -> f64| {
        points
            .iter()
            .map(|p| (score(p), *p))
            .fold((0.0, *a), |best, x| if x.0 > best.0 { x } else { best })
    };
    let (d, b) = farthest(&|p| (p - a).norm());
    if d < 1e-6 {
        return false;
    }
    let u = (b - a) / d;
    let (d, c) = farthest(&|p| (p - a).cross(&u).norm());
    if d < 1e-6 {
        return false;
    }
    let Some(n) = (b - a).cross(&(c - a)).try_normalize(1e-12) else {
        return false;
    };
    farthest(&|p| (p - a).dot(&n).abs()).0 >= 1e-6
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_sizes() {
        assert!(
            ObjectShape::Cuboid {
                dims: [0.1, -0.1, 0.1]
            }
            .validate()
            .is_err()
        );
        assert!(
            ObjectShape::Cuboid {
                dims: [0.1, f64::NAN, 0.1]
            }
            .validate()
            .is_err()
        );
        assert!(
            ObjectShape::Cylinder {
                radius: 0.0,
                height: 0.1
            }
            .validate()
            .is_err()
        );
        assert!(
            ObjectShape::ConvexMesh {
                vertices: vec![[0.0; 3]; 5]
            }
            .validate()
            .is_err()
        );
        // Four points in a plane span no volume; a tetrahedron does.
        let flat = vec![
            [0.0, 0.0, 0.0],
            [0.1, 0.0, 0.0],
            [0.0, 0.1, 0.0],
            [0.1, 0.1, 0.0],
        ];
        assert!(
            ObjectShape::ConvexMesh { vertices: flat }
                .validate()
                .is_err()
        );
        let tetra = vec![
            [0.0, 0.0, 0.0],
            [0.1, 0.0, 0.0],
            [0.0, 0.1, 0.0],
            [0.0, 0.0, 0.1],
        ];
        assert!(
            ObjectShape::ConvexMesh { vertices: tetra }
                .validate()
                .is_ok()
        );
        assert!(
            ObjectShape::Cuboid {
                dims: [0.05, 0.1, 0.15]
            }
            .validate()
            .is_ok()
        );
    }

    #[test]
    fn json_form() {
        let s: ObjectShape =
            serde_json::from_str(r#"{"shape":"cuboid","dims":[0.1,0.2,0.3]}"#).unwrap();
        assert_eq!(
            s,
            ObjectShape::Cuboid {
                dims: [0.1, 0.2, 0.3]
            }
        );
        let c: ObjectShape =
            serde_json::from_str(r#"{"shape":"cylinder","radius":0.1,"height":0.2}"#).unwrap();
        assert!(matches!(c, ObjectShape::Cylinder { .. }));
    }
}
