//! Exact ray casts against the object's shape, in f64.
//!
//! parry casts rays against cylinders (and other support-map shapes) with GJK, which stops
//! several millimetres short of a cylinder's flat cap at grazing angles (seen here: hits up to
//! 4 mm above the top face of a 3 × 8 cm cylinder). The object cloud must lie on the surface, so
//! the object is cast analytically: slabs for a cuboid, a quadric plus slabs for a cylinder, and
//! half-space clipping for a convex mesh.

use nalgebra::{Isometry3, Point3, Vector3};
use parry3d::shape::SharedShape;
use shared_types::ObjectShape;

/// A ray-castable form of an object shape, in the object frame (cylinder axis = z).
#[derive(Debug, Clone)]
pub enum ObjectCaster {
    /// An axis-aligned box with these half extents.
    Cuboid {
        /// Half extents (m).
        half: Vector3<f64>,
    },
    /// A cylinder about the z axis.
    Cylinder {
        /// Radius (m).
        radius: f64,
        /// Half of the height (m).
        half_height: f64,
    },
    /// A convex polyhedron as half-spaces `n · x ≤ d` (unit `n`).
    Planes(Vec<(Vector3<f64>, f64)>),
    /// A closed triangle mesh, cast triangle by triangle (parry's bounding-volume tree, in
    /// `f32`: exact intersections, not GJK). Hollow: a ray that starts inside gets the range to
    /// the surface, not 0 (cameras look from outside; a solid cast costs an inside test per ray).
    Mesh(SharedShape),
}

impl ObjectCaster {
    /// The caster of `shape`; `None` for a convex mesh that spans no volume.
    pub fn new(shape: &ObjectShape) -> Option<ObjectCaster> {
        match shape {
            ObjectShape::Cuboid { dims } => Some(ObjectCaster::Cuboid {
                half: Vector3::from(*dims) / 2.0,
            }),
            ObjectShape::Cylinder { radius, height } => Some(ObjectCaster::Cylinder {
                radius: *radius,
                half_height: height / 2.0,
            }),
            ObjectShape::ConvexMesh { .. } => {
                let (hull, _) = cloud::shape::parry_shape(shape)?;
                planes_of(&hull).map(ObjectCaster::Planes)
            }
            ObjectShape::TriMesh { .. } => {
                cloud::shape::parry_shape(shape).map(|(mesh, _)| ObjectCaster::Mesh(mesh))
            }
        }
    }

    /// Range along the ray `origin + t · dir` (object frame, any non-zero `dir`, `t` in units
    /// of `dir`) to the first hit of the solid shape, if in `[0, max_t]`; 0 when the origin is
    /// inside.
    pub fn cast_local(&self, origin: &Point3<f64>, dir: &Vector3<f64>, max_t: f64) -> Option<f64> {
        let (enter, exit) = match self {
            ObjectCaster::Cuboid { half } => {
                let mut span = (f64::NEG_INFINITY, f64::INFINITY);
                for k in 0..3 {
                    span = intersect(span, slab(origin[k], dir[k], half[k])?);
                }
                span
            }
            ObjectCaster::Cylinder {
                radius,
                half_height,
            } => {
                let caps = slab(origin.z, dir.z, *half_height)?;
                intersect(caps, disc(origin, dir, *radius)?)
            }
            ObjectCaster::Planes(planes) => {
                let mut span = (f64::NEG_INFINITY, f64::INFINITY);
                for (n, d) in planes {
                    let denom = n.dot(dir);
                    let num = d - n.dot(&origin.coords);
                    if denom.abs() < 1e-15 {
                        if num < 0.0 {
                            return None;
                        }
                    } else if denom < 0.0 {
                        span.0 = span.0.max(num / denom);
                    } else {
                        span.1 = span.1.min(num / denom);
                    }
                }
                span
            }
            ObjectCaster::Mesh(mesh) => {
                let f = |v: &Vector3<f64>| {
                    parry3d::math::Vector::new(v.x as f32, v.y as f32, v.z as f32)
                };
                let ray = parry3d::query::Ray::new(f(&origin.coords), f(dir));
                return mesh
                    .cast_local_ray(&ray, max_t as f32, false)
                    .map(|t| t as f64);
            }
        };
        (enter <= exit && exit >= 0.0 && enter <= max_t).then(|| enter.max(0.0))
    }

    /// [`ObjectCaster::cast_local`] for a world ray against the shape at `pose`.
    #[inline]
    pub fn cast(
        &self,
        pose: &Isometry3<f64>,
        origin: &Point3<f64>,
        dir: &Vector3<f64>,
        max_t: f64,
    ) -> Option<f64> {
        self.cast_local(
            &pose.inverse_transform_point(origin),
            &pose.inverse_transform_vector(dir),
            max_t,
        )
    }
}

/// The `t` interval where `o + t · d` lies in `[-h, h]`; `None` if never.
#[inline]
fn slab(o: f64, d: f64, h: f64) -> Option<(f64, f64)> {
    if d.abs() < 1e-15 {
        return (o.abs() <= h).then_some((f64::NEG_INFINITY, f64::INFINITY));
    }
    let (a, b) = ((-h - o) / d, (h - o) / d);
    Some(if a <= b { (a, b) } else { (b, a) })
}

/// The `t` interval where `o + t · d` lies within `radius` of the z axis; `None` if never.
#[inline]
fn disc(o: &Point3<f64>, d: &Vector3<f64>, radius: f64) -> Option<(f64, f64)> {
    let a = d.x * d.x + d.y * d.y;
    let c = o.x * o.x + o.y * o.y - radius * radius;
    if a < 1e-30 {
        return (c <= 0.0).then_some((f64::NEG_INFINITY, f64::INFINITY));
    }
    let b = o.x * d.x + o.y * d.y;
    let delta = b * b - a * c;
    if delta < 0.0 {
        return None;
    }
    // Numerically stable roots.
    let q = -(b + b.signum() * delta.sqrt());
    let (t0, t1) = if q == 0.0 { (0.0, 0.0) } else { (q / a, c / q) };
    Some(if t0 <= t1 { (t0, t1) } else { (t1, t0) })
}

#[inline]
fn intersect(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    (a.0.max(b.0), a.1.min(b.1))
}

/// The face planes of a convex hull shape.
fn planes_of(hull: &SharedShape) -> Option<Vec<(Vector3<f64>, f64)>> {
    let poly = hull.as_convex_polyhedron()?;
    let points = poly.points();
    let adjacent = poly.vertices_adj_to_face();
    let mut planes = Vec::with_capacity(poly.faces().len());
    for face in poly.faces() {
        let vertex = *adjacent.get(face.first_vertex_or_edge as usize)? as usize;
        let p = points.get(vertex)?;
        let n = Vector3::new(
            face.normal.x as f64,
            face.normal.y as f64,
            face.normal.z as f64,
        )
        .normalize();
        planes.push((n, n.dot(&Vector3::new(p.x as f64, p.y as f64, p.z as f64))));
    }
    (planes.len() >= 4).then_some(planes)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn down_at(x: f64, y: f64) -> (Point3<f64>, Vector3<f64>) {
        (Point3::new(x, y, 1.0), -Vector3::z())
    }

    #[test]
    fn cylinder_caps_and_sides_are_exact() {
        let c = ObjectCaster::new(&ObjectShape::Cylinder {
            radius: 0.03,
            height: 0.08,
        })
        .unwrap();
        let (o, d) = down_at(0.02, 0.01);
        assert!((c.cast_local(&o, &d, 2.0).unwrap() - 0.96).abs() < 1e-12);
        let (o, d) = down_at(0.031, 0.0);
        assert_eq!(c.cast_local(&o, &d, 2.0), None);
        // Sideways along x through the axis.
        let t = c
            .cast_local(&Point3::new(-1.0, 0.0, 0.01), &Vector3::x(), 2.0)
            .unwrap();
        assert!((t - 0.97).abs() < 1e-12);
        // Grazing the cap rim from above at a shallow angle.
        let dir = Vector3::new(1.0, 0.0, -0.05).normalize();
        let o = Point3::new(-1.0, 0.0, 0.04 + 0.05 * 0.975);
        let t = c.cast_local(&o, &dir, 2.0).unwrap();
        let p = o + dir * t;
        assert!(
            (p.z - 0.04).abs() < 1e-12 && (p.x + 0.025).abs() < 1e-9,
            "{p}"
        );
        // Inside: 0; too far: None.
        assert_eq!(
            c.cast_local(&Point3::origin(), &Vector3::x(), 1.0),
            Some(0.0)
        );
        assert_eq!(c.cast_local(&o, &dir, 0.5), None);
    }

    #[test]
    fn cuboid_and_mesh_agree_with_parry() {
        let dims = [0.1, 0.06, 0.04];
        let cuboid = ObjectShape::Cuboid { dims };
        let h = [0.05, 0.03, 0.02];
        let mut vertices = Vec::new();
        for sx in [-1.0, 1.0] {
            for sy in [-1.0, 1.0] {
                for sz in [-1.0, 1.0] {
                    vertices.push([sx * h[0], sy * h[1], sz * h[2]]);
                }
            }
        }
        let mesh = ObjectShape::ConvexMesh { vertices };
        let (reference, _) = cloud::shape::parry_shape(&cuboid).unwrap();
        let casters = [
            ObjectCaster::new(&cuboid).unwrap(),
            ObjectCaster::new(&mesh).unwrap(),
        ];
        assert!(matches!(casters[1], ObjectCaster::Planes(ref p) if p.len() == 6));
        for i in 0..200 {
            let a = i as f64 * 0.37;
            let o = Point3::new(0.5 * a.cos(), 0.5 * a.sin(), 0.3 * (a * 1.7).sin());
            let target = Point3::new(
                0.04 * (a * 3.1).sin(),
                0.025 * (a * 2.3).cos(),
                0.03 * (a * 0.7).sin(),
            );
            let d = (target - o).normalize();
            let ray = parry3d::query::Ray::new(
                parry3d::math::Vector::new(o.x as f32, o.y as f32, o.z as f32),
                parry3d::math::Vector::new(d.x as f32, d.y as f32, d.z as f32),
            );
            let expected = reference.cast_local_ray(&ray, 2.0, true);
            for c in &casters {
                let got = c.cast_local(&o, &d, 2.0);
                match (expected, got) {
                    (Some(e), Some(g)) => assert!((e as f64 - g).abs() < 1e-5, "{e} vs {g}"),
                    (None, None) => {}
                    // A ray within float noise of an edge may go either way.
                    (e, g) => panic!("ray {i}: parry {e:?} vs {g:?}"),
                }
            }
        }
    }

    #[test]
    fn world_cast_uses_the_pose() {
        let c = ObjectCaster::new(&ObjectShape::Cuboid {
            dims: [0.1, 0.1, 0.1],
        })
        .unwrap();
        let pose = Isometry3::new(Vector3::new(0.4, 0.0, 0.05), Vector3::new(0.0, 0.0, 0.3));
        let t = c
            .cast(&pose, &Point3::new(0.4, 0.0, 1.0), &-Vector3::z(), 2.0)
            .unwrap();
        assert!((t - 0.9).abs() < 1e-12);
    }
}
