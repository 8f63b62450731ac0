//! Object shapes: the runtime type (serde, for files and config). Their parry form lives in
//! `cloud::shape`.
//!
//! Conventions: the object frame has its origin at the centroid; a cuboid's `dims` are its full
//! extents along x, y, z; a cylinder's axis is its z axis (URDF convention; parry's cylinder runs
//! along y, converted in `cloud::shape` and nowhere else).

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::validate::MessageError;

/// Most vertices a mesh object may have.
pub const MAX_MESH_VERTICES: usize = 20_000;

/// Most triangles a triangle-mesh object may have.
pub const MAX_MESH_TRIANGLES: usize = 20_000;

/// Largest bounding radius of any object (m).
pub const MAX_OBJECT_RADIUS_M: f64 = 1.0;

/// How far a mesh's centre of mass may lie from its frame's origin, as a share of its bounding
/// radius.
pub const CENTRE_TOLERANCE: f64 = 1e-3;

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
    /// A closed triangle mesh, convex or not (object frame, centre of mass at the origin). Its
    /// triangles wind counter-clockwise seen from outside, and every edge is shared by exactly
    /// two of them.
    TriMesh {
        /// Vertices (m).
        vertices: Vec<[f64; 3]>,
        /// Triangles as indices into `vertices`.
        triangles: Vec<[u32; 3]>,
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
            ObjectShape::TriMesh { triangles, .. } => {
                write!(f, "triangle mesh of {} triangles", triangles.len())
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
                mesh_vertices_valid(vertices)?;
                if !spans_volume(&self.hull_vertices()) {
                    return Err(MessageError::OutOfRange {
                        field: "object.vertices",
                        detail: "vertices span no volume".into(),
                    });
                }
            }
            ObjectShape::TriMesh {
                vertices,
                triangles,
            } => {
                mesh_vertices_valid(vertices)?;
                trimesh_valid(vertices, triangles)?;
            }
        }
        if self.bounding_radius() > MAX_OBJECT_RADIUS_M {
            return Err(MessageError::OutOfRange {
                field: "object.size",
                detail: format!(
                    "bounding radius {:.3} m, allowed up to {MAX_OBJECT_RADIUS_M} m",
                    self.bounding_radius()
                ),
            });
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
            ObjectShape::ConvexMesh { vertices } | ObjectShape::TriMesh { vertices, .. } => {
                vertices
                    .iter()
                    .map(|v| Point3::new(v[0], v[1], v[2]))
                    .collect()
            }
        }
    }

    /// A triangle mesh moved so that its centre of mass is the origin (see
    /// [`mesh_volume_centroid`]); validate it before use.
    pub fn centred_trimesh(vertices: Vec<[f64; 3]>, triangles: Vec<[u32; 3]>) -> ObjectShape {
        let (_, c) = mesh_volume_centroid(&vertices, &triangles);
        ObjectShape::TriMesh {
            vertices: vertices
                .into_iter()
                .map(|v| [v[0] - c.x, v[1] - c.y, v[2] - c.z])
                .collect(),
            triangles,
        }
    }

    /// A regular octahedron of circumradius `r` as a triangle mesh (a small closed mesh for
    /// tests and examples).
    pub fn octahedron(r: f64) -> ObjectShape {
        let vertices = vec![
            [r, 0.0, 0.0],
            [-r, 0.0, 0.0],
            [0.0, r, 0.0],
            [0.0, -r, 0.0],
            [0.0, 0.0, r],
            [0.0, 0.0, -r],
        ];
        let mut triangles = Vec::with_capacity(8);
        for (x, sx) in [(0, 1), (1, -1)] {
            for (y, sy) in [(2, 1), (3, -1)] {
                for (z, sz) in [(4, 1), (5, -1)] {
                    triangles.push(if sx * sy * sz > 0 {
                        [x, y, z]
                    } else {
                        [x, z, y]
                    });
                }
            }
        }
        ObjectShape::TriMesh {
            vertices,
            triangles,
        }
    }

    /// Whether the shape is its own convex hull.
    pub fn is_convex(&self) -> bool {
        !matches!(self, ObjectShape::TriMesh { .. })
    }

    /// Radius of a sphere about the origin that encloses the shape.
    pub fn bounding_radius(&self) -> f64 {
        match self {
            ObjectShape::Cuboid { dims } => Vector3::new(dims[0], dims[1], dims[2]).norm() / 2.0,
            ObjectShape::Cylinder { radius, height } => {
                (radius * radius + height * height / 4.0).sqrt()
            }
            ObjectShape::ConvexMesh { .. } | ObjectShape::TriMesh { .. } => self
                .hull_vertices()
                .iter()
                .map(|p| p.coords.norm())
                .fold(0.0, f64::max),
        }
    }
}

/// Checks a mesh's vertex count and that every coordinate is finite.
fn mesh_vertices_valid(vertices: &[[f64; 3]]) -> Result<(), MessageError> {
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
    Ok(())
}

/// Checks a triangle mesh: indices in range, no degenerate triangle, closed and consistently
/// wound (each directed edge once, its reverse once), enclosing a positive volume, centred on
/// its centre of mass.
fn trimesh_valid(vertices: &[[f64; 3]], triangles: &[[u32; 3]]) -> Result<(), MessageError> {
    let bad = |detail: String| MessageError::OutOfRange {
        field: "object.triangles",
        detail,
    };
    if triangles.len() < 4 || triangles.len() > MAX_MESH_TRIANGLES {
        return Err(bad(format!(
            "{} triangles, allowed 4..={MAX_MESH_TRIANGLES}",
            triangles.len()
        )));
    }
    let n = vertices.len() as u32;
    let mut edges = std::collections::HashMap::with_capacity(3 * triangles.len());
    for (i, t) in triangles.iter().enumerate() {
        if t.iter().any(|&k| k >= n) {
            return Err(bad(format!(
                "triangle {i} indexes a vertex past the {n} there are"
            )));
        }
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
            return Err(bad(format!("triangle {i} repeats a vertex")));
        }
        for k in 0..3 {
            let edge = (t[k], t[(k + 1) % 3]);
            if edges.insert(edge, i).is_some() {
                return Err(bad(format!(
                    "edge {}-{} runs the same way in two triangles (not closed and \
                     consistently wound)",
                    edge.0, edge.1
                )));
            }
        }
    }
    if let Some((a, b)) = edges.keys().find(|(a, b)| !edges.contains_key(&(*b, *a))) {
        return Err(bad(format!(
            "edge {a}-{b} borders one triangle only: the mesh is not watertight"
        )));
    }
    let (volume, centre) = mesh_volume_centroid(vertices, triangles);
    let radius = vertices
        .iter()
        .map(|v| Vector3::from(*v).norm())
        .fold(0.0, f64::max);
    if volume.is_nan() || volume <= 1e-9 {
        return Err(bad(format!(
            "it encloses {volume:.3e} m³ (inside out, or no volume)"
        )));
    }
    if !inside_hull(vertices, &centre) {
        return Err(bad(
            "its centre of mass lies outside its hull: the mesh intersects itself".into(),
        ));
    }
    if centre.coords.norm() > CENTRE_TOLERANCE * radius {
        return Err(bad(format!(
            "its centre of mass is {:.2} mm from the origin (meshes are centred on it)",
            centre.coords.norm() * 1e3
        )));
    }
    Ok(())
}

/// Whether `p` lies inside the convex hull of `vertices` (strictly, by more than 1e-9 of their
/// extent): some direction separating them is looked for among the hull's support directions.
/// A closed, consistently wound mesh that does not intersect itself has its centre of mass
/// inside; one that does may not.
fn inside_hull(vertices: &[[f64; 3]], p: &Point3<f64>) -> bool {
    // p is outside the hull iff some plane through p has every vertex on one side. Checking the
    // planes of every vertex triple is cubic; the planes normal to p's offsets from the
    // vertices and the axes, and their combinations, find the separations a self-intersecting
    // mesh makes in practice, and a centre of mass that is inside is never rejected.
    let size = vertices
        .iter()
        .map(|v| (Vector3::from(*v) - p.coords).norm())
        .fold(0.0, f64::max);
    let margin = 1e-9 * size;
    let separates = |n: &Vector3<f64>| {
        vertices
            .iter()
            .all(|v| n.dot(&(Vector3::from(*v) - p.coords)) < margin)
    };
    let mut directions: Vec<Vector3<f64>> = vec![
        Vector3::x(),
        -Vector3::x(),
        Vector3::y(),
        -Vector3::y(),
        Vector3::z(),
        -Vector3::z(),
    ];
    directions.extend(vertices.iter().map(|v| Vector3::from(*v) - p.coords));
    !directions.iter().any(separates)
}

/// Volume and centre of mass (uniform density) of a closed, outward-wound triangle mesh, by
/// signed tetrahedra from the origin.
pub fn mesh_volume_centroid(vertices: &[[f64; 3]], triangles: &[[u32; 3]]) -> (f64, Point3<f64>) {
    let mut volume = 0.0;
    let mut moment = Vector3::zeros();
    for t in triangles {
        let [a, b, c] = t.map(|k| Vector3::from(vertices[k as usize]));
        let v = a.dot(&b.cross(&c)) / 6.0;
        volume += v;
        moment += (a + b + c) * (v / 4.0);
    }
    let centre = if volume.abs() > 0.0 {
        moment / volume
    } else {
        Vector3::zeros()
    };
    (volume, centre.into())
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
    fn trimesh_checks() {
        let good = ObjectShape::octahedron(0.05);
        good.validate().unwrap();
        let ObjectShape::TriMesh {
            vertices,
            triangles,
        } = good
        else {
            unreachable!()
        };
        let with = |v: &[[f64; 3]], t: &[[u32; 3]]| {
            ObjectShape::TriMesh {
                vertices: v.to_vec(),
                triangles: t.to_vec(),
            }
            .validate()
            .map_err(|e| e.to_string())
        };
        let open = with(&vertices, &triangles[1..]).unwrap_err();
        assert!(open.contains("not watertight"), "{open}");
        let flipped: Vec<_> = triangles.iter().map(|t| [t[0], t[2], t[1]]).collect();
        let inside_out = with(&vertices, &flipped).unwrap_err();
        assert!(inside_out.contains("inside out"), "{inside_out}");
        let mut mixed = triangles.clone();
        mixed[0] = [mixed[0][0], mixed[0][2], mixed[0][1]];
        assert!(with(&vertices, &mixed).unwrap_err().contains("same way"));
        let shifted: Vec<_> = vertices.iter().map(|v| [v[0] + 0.01, v[1], v[2]]).collect();
        assert!(
            with(&shifted, &triangles)
                .unwrap_err()
                .contains("centre of mass")
        );
        let recentred = ObjectShape::centred_trimesh(shifted, triangles.clone());
        recentred.validate().unwrap();
        let mut past = triangles.clone();
        past[0][0] = 99;
        assert!(with(&vertices, &past).unwrap_err().contains("past the"));
        let mut nan = vertices.clone();
        nan[2][1] = f64::NAN;
        assert!(with(&nan, &triangles).is_err());
        let huge: Vec<_> = vertices.iter().map(|v| v.map(|x| x * 100.0)).collect();
        assert!(
            with(&huge, &triangles)
                .unwrap_err()
                .contains("bounding radius")
        );
        let (volume, _) = mesh_volume_centroid(&vertices, &triangles);
        // An octahedron of circumradius r holds 4 r³ / 3.
        assert!(
            (volume - 4.0 * 0.05f64.powi(3) / 3.0).abs() < 1e-12,
            "{volume}"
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
