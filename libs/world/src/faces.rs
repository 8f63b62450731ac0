//! The faces a palm is put on, at the object's pose (world frame): a cuboid's six, or the
//! facets of any other shape's convex hull (a cylinder's as its many-sided prism, whose side
//! facets are the strips a flat palm touches along a line).

use nalgebra::{Isometry3, Point3, Vector3};
use rand::Rng;
use shared_types::ObjectShape;
use simulator::hull::ConvexHull;

/// One face at a pose (world frame).
#[derive(Debug, Clone, PartialEq)]
pub struct Face {
    /// A cuboid face: the object axis it is normal to (0, 1, 2). A hull facet: 3 + its index.
    pub axis: usize,
    /// Outward unit normal.
    pub normal: Vector3<f64>,
    /// Centre of the face (a facet's area centroid).
    pub centre: Point3<f64>,
    /// Unit tangents spanning the face (a facet's: along its longest edge, and across).
    pub tangents: [Vector3<f64>; 2],
    /// Half extents along the tangents (a facet's: of its bounding rectangle).
    pub half: [f64; 2],
    /// A facet's polygon, counter-clockwise about the normal; empty for a cuboid face, which is
    /// its rectangle.
    pub polygon: Vec<Point3<f64>>,
    /// Area (m²).
    pub area: f64,
}

/// The faces of `shape` at `pose`: a cuboid's six, otherwise the facets of its hull.
pub fn faces_of(shape: &ObjectShape, pose: &Isometry3<f64>) -> Vec<Face> {
    match shape {
        ObjectShape::Cuboid { dims } => cuboid_faces(dims, pose),
        _ => hull_faces(shape, pose),
    }
}

/// The six faces of a cuboid of `dims` at `pose`.
pub fn cuboid_faces(dims: &[f64; 3], pose: &Isometry3<f64>) -> Vec<Face> {
    let r = pose.rotation;
    let mut faces = Vec::with_capacity(6);
    for axis in 0..3 {
        let (i, j) = ((axis + 1) % 3, (axis + 2) % 3);
        for sign in [1.0, -1.0] {
            let mut local = Vector3::zeros();
            local[axis] = sign;
            let normal = r * local;
            let centre = pose * Point3::from(local * dims[axis] / 2.0);
            let (mut ti, mut tj) = (Vector3::zeros(), Vector3::zeros());
            ti[i] = 1.0;
            tj[j] = 1.0;
            faces.push(Face {
                axis,
                normal,
                centre,
                tangents: [r * ti, r * tj],
                half: [dims[i] / 2.0, dims[j] / 2.0],
                polygon: Vec::new(),
                area: dims[i] * dims[j],
            });
        }
    }
    faces
}

/// The facets of the hull of `shape` at `pose`.
fn hull_faces(shape: &ObjectShape, pose: &Isometry3<f64>) -> Vec<Face> {
    let Some(hull) = ConvexHull::new(&shape.hull_vertices()) else {
        return Vec::new();
    };
    hull.facets
        .iter()
        .enumerate()
        .filter_map(|(k, f)| {
            let polygon: Vec<Point3<f64>> =
                f.polygon.iter().map(|&i| pose * hull.vertices[i]).collect();
            let normal = pose.rotation * f.normal.into_inner();
            let (area, centre) = polygon_area_centroid(&polygon, &normal)?;
            // The first tangent runs along the longest edge: a rectangle's frame is its own.
            let n_vertices = polygon.len();
            let longest = (0..n_vertices)
                .map(|i| polygon[(i + 1) % n_vertices] - polygon[i])
                .max_by(|a, b| a.norm().total_cmp(&b.norm()))?;
            let t0 = (longest - normal * normal.dot(&longest)).try_normalize(1e-12)?;
            let t1 = normal.cross(&t0);
            let half = [t0, t1].map(|t| {
                polygon
                    .iter()
                    .map(|v| (v - centre).dot(&t).abs())
                    .fold(0.0, f64::max)
            });
            Some(Face {
                axis: 3 + k,
                normal,
                centre,
                tangents: [t0, t1],
                half,
                polygon,
                area,
            })
        })
        .collect()
}

/// Area and centroid of a planar convex polygon of normal `n`; `None` if it has no area.
fn polygon_area_centroid(polygon: &[Point3<f64>], n: &Vector3<f64>) -> Option<(f64, Point3<f64>)> {
    let a = polygon.first()?;
    let (mut area, mut moment) = (0.0, Vector3::zeros());
    for w in polygon[1..].windows(2) {
        let t = (w[0] - a).cross(&(w[1] - a)).dot(n) / 2.0;
        area += t;
        moment += (a.coords + w[0].coords + w[1].coords) / 3.0 * t;
    }
    (area > 1e-12).then(|| (area, Point3::from(moment / area)))
}

impl Face {
    /// Whether `p` (on the face's plane) lies within the face shrunk by `fraction` about its
    /// centre.
    pub fn contains(&self, p: &Point3<f64>, fraction: f64) -> bool {
        if self.polygon.is_empty() {
            return (0..2).all(|k| {
                (p - self.centre).dot(&self.tangents[k]).abs() <= self.half[k] * fraction
            });
        }
        let shrunk = |v: &Point3<f64>| self.centre + (v - self.centre) * fraction;
        let n = self.polygon.len();
        (0..n).all(|i| {
            let (a, b) = (shrunk(&self.polygon[i]), shrunk(&self.polygon[(i + 1) % n]));
            self.normal.cross(&(b - a)).dot(&(p - a)) >= 0.0
        })
    }

    /// Where the line from `p` into the object along the face's inward normal meets the plane
    /// of `other`; `None` if it runs parallel to it.
    pub fn across(&self, p: &Point3<f64>, other: &Face) -> Option<Point3<f64>> {
        let inward = -self.normal;
        let rate = inward.dot(&other.normal);
        if rate.abs() < 1e-9 {
            return None;
        }
        let t = (other.centre - p).dot(&other.normal) / rate;
        Some(p + inward * t)
    }
}

/// A uniform point of `face` within `fraction` of its extent from the centre: a cuboid face's
/// rectangle of half extents times `fraction`, a facet's polygon shrunk by `fraction`.
pub fn face_point<R: Rng + ?Sized>(face: &Face, fraction: f64, rng: &mut R) -> Point3<f64> {
    if face.polygon.is_empty() {
        let mut p = face.centre;
        for k in 0..2 {
            let h = face.half[k] * fraction;
            p += face.tangents[k] * rng.random_range(-h..=h);
        }
        return p;
    }
    // A triangle of the fan from the first vertex, by area, then a uniform point in it.
    let a = face.polygon[0];
    let triangles: Vec<(Point3<f64>, Point3<f64>, f64)> = face.polygon[1..]
        .windows(2)
        .map(|w| (w[0], w[1], (w[0] - a).cross(&(w[1] - a)).norm()))
        .collect();
    let total: f64 = triangles.iter().map(|t| t.2).sum();
    let mut pick = rng.random_range(0.0..total.max(f64::MIN_POSITIVE));
    let (b, c, _) = triangles
        .iter()
        .find(|t| {
            pick -= t.2;
            pick <= 0.0
        })
        .copied()
        .unwrap_or(triangles[triangles.len() - 1]);
    let (mut u, mut v): (f64, f64) = (rng.random(), rng.random());
    if u + v > 1.0 {
        (u, v) = (1.0 - u, 1.0 - v);
    }
    let q = a + (b - a) * u + (c - a) * v;
    face.centre + (q - face.centre) * fraction
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn a_meshed_box_has_the_faces_of_the_cuboid() {
        let dims = [0.05, 0.08, 0.12];
        let pose = Isometry3::translation(0.4, 0.1, 0.06);
        let mesh = ObjectShape::ConvexMesh {
            vertices: ObjectShape::Cuboid { dims }
                .hull_vertices()
                .iter()
                .map(|p| [p.x, p.y, p.z])
                .collect(),
        };
        let (boxed, meshed) = (cuboid_faces(&dims, &pose), faces_of(&mesh, &pose));
        assert_eq!(meshed.len(), 6);
        for f in &boxed {
            let g = meshed
                .iter()
                .find(|g| (g.normal - f.normal).norm() < 1e-9)
                .expect("same normal");
            assert!((g.centre - f.centre).norm() < 1e-9 && (g.area - f.area).abs() < 1e-12);
            let mut h = g.half;
            h.sort_by(f64::total_cmp);
            let mut e = f.half;
            e.sort_by(f64::total_cmp);
            assert!(
                (h[0] - e[0]).abs() < 1e-9 && (h[1] - e[1]).abs() < 1e-9,
                "{h:?} {e:?}"
            );
        }
    }

    #[test]
    fn points_drawn_on_a_facet_lie_on_it_and_across_lands_on_the_opposite_one() {
        let prism = shapes_hexagon();
        let pose = Isometry3::translation(0.4, 0.0, 0.05);
        let faces = faces_of(&prism, &pose);
        assert_eq!(faces.len(), 8);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        for f in &faces {
            for _ in 0..50 {
                let p = face_point(f, 0.8, &mut rng);
                assert!(f.contains(&p, 0.8 + 1e-9), "{p} off {:?}", f.normal);
                assert!((p - f.centre).dot(&f.normal).abs() < 1e-12);
            }
            let opposite = faces
                .iter()
                .find(|g| g.normal.dot(&f.normal) < -0.999)
                .unwrap();
            let p = face_point(f, 0.5, &mut rng);
            let q = f.across(&p, opposite).unwrap();
            assert!(opposite.contains(&q, 1.0), "{q}");
        }
    }

    fn shapes_hexagon() -> ObjectShape {
        let mut vertices = Vec::new();
        for z in [-0.05, 0.05] {
            for k in 0..6 {
                let a = std::f64::consts::TAU * k as f64 / 6.0;
                vertices.push([0.04 * a.cos(), 0.04 * a.sin(), z]);
            }
        }
        ObjectShape::ConvexMesh { vertices }
    }
}
