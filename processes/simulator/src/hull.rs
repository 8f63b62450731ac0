//! A convex hull in f64 with coplanar triangles merged into polygonal facets.
//!
//! parry's quickhull (f32) gives the hull's topology; every plane is then recomputed in f64 from
//! the original vertices, and a facet's polygon is the planar convex hull of all vertices lying
//! on its supporting plane, so exact inputs (a cuboid's corners) give exact facets.

use nalgebra::{Point3, Unit, Vector2, Vector3};
use parry3d::math::Vector;
use parry3d::transformation::try_convex_hull;

/// Relative tolerance (times the shape's size) for "a vertex lies on a facet's plane".
const PLANE_TOLERANCE: f64 = 1e-7;

/// One facet of a [`ConvexHull`]: a convex polygon on a supporting plane.
#[derive(Debug, Clone, PartialEq)]
pub struct HullFacet {
    /// Outward unit normal.
    pub normal: Unit<Vector3<f64>>,
    /// Plane offset: `normal · x = offset` on the facet, `< offset` inside.
    pub offset: f64,
    /// Indices into [`ConvexHull::vertices`], counter-clockwise seen from outside.
    pub polygon: Vec<usize>,
}

/// The convex hull of a point set, facets merged across coplanar triangles.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvexHull {
    /// The input points (all of them, hull vertices or not).
    pub vertices: Vec<Point3<f64>>,
    /// The facets.
    pub facets: Vec<HullFacet>,
}

impl ConvexHull {
    /// The hull of `points`; `None` when they span no volume or are not finite.
    pub fn new(points: &[Point3<f64>]) -> Option<ConvexHull> {
        if points.len() < 4
            || points
                .iter()
                .any(|p| !p.coords.iter().all(|v| v.is_finite()))
        {
            return None;
        }
        let mean = points.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / points.len() as f64;
        let scale = points
            .iter()
            .map(|p| (p.coords - mean).norm())
            .fold(0.0, f64::max);
        if scale <= 0.0 {
            return None;
        }
        let eps = PLANE_TOLERANCE * scale;

        let glam_pts: Vec<Vector> = points
            .iter()
            .map(|p| Vector::new(p.x as f32, p.y as f32, p.z as f32))
            .collect();
        let (hull_pts, triangles) = try_convex_hull(&glam_pts).ok()?;
        // parry renormalises its points: map each output vertex back to the nearest input.
        let to_input: Vec<usize> = hull_pts
            .iter()
            .map(|h| {
                let h = Vector3::new(h.x as f64, h.y as f64, h.z as f64);
                let mut best = (0, f64::INFINITY);
                for (i, p) in points.iter().enumerate() {
                    let d = (p.coords - h).norm_squared();
                    if d < best.1 {
                        best = (i, d);
                    }
                }
                best.0
            })
            .collect();

        let mut facets: Vec<HullFacet> = Vec::new();
        let mut seen: Vec<Vec<usize>> = Vec::new();
        for tri in &triangles {
            let [a, b, c] = tri.map(|i| points[to_input[i as usize]]);
            let cross = (b - a).cross(&(c - a));
            if cross.norm() <= eps * scale {
                continue;
            }
            let mut n = cross.normalize();
            if n.dot(&(a.coords - mean)) < 0.0 {
                n = -n;
            }
            let offset = points
                .iter()
                .map(|p| n.dot(&p.coords))
                .fold(f64::NEG_INFINITY, f64::max);
            let mut on_plane: Vec<usize> = (0..points.len())
                .filter(|&i| n.dot(&points[i].coords) >= offset - eps)
                .collect();
            if on_plane.len() < 3 {
                continue;
            }
            on_plane.sort_unstable();
            if seen.contains(&on_plane) {
                continue;
            }
            let polygon = planar_hull(points, &on_plane, &n);
            seen.push(on_plane);
            if polygon.len() >= 3 {
                facets.push(HullFacet {
                    normal: Unit::new_unchecked(n),
                    offset,
                    polygon,
                });
            }
        }
        if facets.len() < 4 {
            return None;
        }
        Some(ConvexHull {
            vertices: points.to_vec(),
            facets,
        })
    }

    /// Volume and centroid of the solid (uniform density).
    pub fn volume_centroid(&self) -> (f64, Point3<f64>) {
        let used: Vec<usize> = {
            let mut u: Vec<usize> = self
                .facets
                .iter()
                .flat_map(|f| f.polygon.iter().copied())
                .collect();
            u.sort_unstable();
            u.dedup();
            u
        };
        let p0 = used
            .iter()
            .fold(Vector3::zeros(), |a, &i| a + self.vertices[i].coords)
            / used.len() as f64;
        let mut volume = 0.0;
        let mut moment = Vector3::zeros();
        for f in &self.facets {
            let a = self.vertices[f.polygon[0]].coords;
            for w in f.polygon[1..].windows(2) {
                let (b, c) = (self.vertices[w[0]].coords, self.vertices[w[1]].coords);
                let v = (a - p0).dot(&(b - p0).cross(&(c - p0))) / 6.0;
                volume += v;
                moment += v * (p0 + a + b + c) / 4.0;
            }
        }
        (volume, Point3::from(moment / volume))
    }

    /// Solid angle (sr) a facet subtends from `eye` (inside the hull).
    pub fn facet_solid_angle(&self, facet: &HullFacet, eye: &Point3<f64>) -> f64 {
        let a = self.vertices[facet.polygon[0]] - eye;
        facet.polygon[1..]
            .windows(2)
            .map(|w| {
                triangle_solid_angle(
                    &a,
                    &(self.vertices[w[0]] - eye),
                    &(self.vertices[w[1]] - eye),
                )
            })
            .sum()
    }

    /// The facet's polygon as coordinates.
    fn corners(&self, facet: &HullFacet) -> Vec<Vector3<f64>> {
        facet
            .polygon
            .iter()
            .map(|&i| self.vertices[i].coords)
            .collect()
    }

    /// Whether the projection of `p` along the facet normal lies strictly inside the facet's
    /// polygon (by more than a small tolerance relative to the facet's size).
    pub fn projects_inside(&self, facet: &HullFacet, p: &Point3<f64>) -> bool {
        let n = facet.normal.into_inner();
        let poly = self.corners(facet);
        let size = poly
            .iter()
            .map(|v| (v - poly[0]).norm())
            .fold(0.0, f64::max);
        let margin = 1e-9 * size;
        (0..poly.len()).all(|i| {
            let a = poly[i];
            let b = poly[(i + 1) % poly.len()];
            // Inward edge normal in the facet plane (polygon is CCW about n).
            let inward = n.cross(&(b - a)).normalize();
            inward.dot(&(p.coords - a)) > margin
        })
    }

    /// The facet an object resting on facet `f` topples onto when its centre of mass `com`
    /// projects outside it: the neighbour across the edge through which the line from the
    /// facet's centre to the projection leaves the polygon. `None` when it rests on `f`.
    pub fn topples_to(&self, f: usize, com: &Point3<f64>) -> Option<usize> {
        let facet = &self.facets[f];
        if self.projects_inside(facet, com) {
            return None;
        }
        let n = facet.normal.into_inner();
        let poly = self.corners(facet);
        let centre = poly.iter().sum::<Vector3<f64>>() / poly.len() as f64;
        let target = com.coords - n * n.dot(&(com.coords - centre));
        let towards = target - centre;
        // The exit edge: the first edge line the ray from the centre crosses.
        let (mut exit, mut first) = (None, f64::INFINITY);
        for i in 0..poly.len() {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            let outward = (b - a).cross(&n);
            let rate = outward.dot(&towards);
            if rate > 0.0 {
                let t = outward.dot(&(a - centre)) / rate;
                if t < first {
                    (first, exit) = (t, Some((a, b)));
                }
            }
        }
        let (a, b) = exit?;
        let size = poly.iter().map(|v| (v - centre).norm()).fold(0.0, f64::max);
        let on = |g: &HullFacet, v: &Vector3<f64>| {
            (g.normal.dot(v) - g.offset).abs() <= PLANE_TOLERANCE.max(1e-9) * size.max(1e-3) * 10.0
        };
        (0..self.facets.len())
            .filter(|&g| g != f)
            .filter(|&g| on(&self.facets[g], &a) && on(&self.facets[g], &b))
            .max_by(|&g, &h| {
                let d = |k: usize| self.facets[k].normal.dot(&n);
                d(g).total_cmp(&d(h))
            })
    }
}

/// Solid angle of the triangle (a, b, c) seen from the origin (Van Oosterom & Strackee 1983).
pub fn triangle_solid_angle(a: &Vector3<f64>, b: &Vector3<f64>, c: &Vector3<f64>) -> f64 {
    let (la, lb, lc) = (a.norm(), b.norm(), c.norm());
    let num = a.dot(&b.cross(c)).abs();
    let den = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
    2.0 * num.atan2(den)
}

/// Counter-clockwise (about `n`) convex hull of the points `idx`, which lie on a plane of normal
/// `n`; returns indices into `points`.
fn planar_hull(points: &[Point3<f64>], idx: &[usize], n: &Vector3<f64>) -> Vec<usize> {
    let seed = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let u = n.cross(&seed).normalize();
    let v = n.cross(&u);
    let mut pts: Vec<(Vector2<f64>, usize)> = idx
        .iter()
        .map(|&i| {
            (
                Vector2::new(points[i].coords.dot(&u), points[i].coords.dot(&v)),
                i,
            )
        })
        .collect();
    pts.sort_by(|a, b| a.0.x.total_cmp(&b.0.x).then(a.0.y.total_cmp(&b.0.y)));
    let cross = |o: &Vector2<f64>, a: &Vector2<f64>, b: &Vector2<f64>| {
        (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
    };
    // Andrew's monotone chain (lower then upper half); collinear points are dropped.
    let mut hull: Vec<(Vector2<f64>, usize)> = Vec::with_capacity(2 * pts.len());
    let chain = |hull: &mut Vec<(Vector2<f64>, usize)>, p: (Vector2<f64>, usize), start: usize| {
        while hull.len() >= start + 2
            && cross(&hull[hull.len() - 2].0, &hull[hull.len() - 1].0, &p.0) <= 0.0
        {
            hull.pop();
        }
        hull.push(p);
    };
    for p in &pts {
        chain(&mut hull, *p, 0);
    }
    hull.pop();
    let start = hull.len();
    for p in pts.iter().rev() {
        chain(&mut hull, *p, start);
    }
    hull.pop();
    // (u, v, n) is right-handed (v = n × u), so CCW in (u, v) is CCW seen from outside.
    hull.into_iter().map(|(_, i)| i).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube_corners(h: [f64; 3]) -> Vec<Point3<f64>> {
        let mut v = Vec::new();
        for sx in [-1.0, 1.0] {
            for sy in [-1.0, 1.0] {
                for sz in [-1.0, 1.0] {
                    v.push(Point3::new(sx * h[0], sy * h[1], sz * h[2]));
                }
            }
        }
        v
    }

    #[test]
    fn box_has_six_quad_facets_and_exact_volume() {
        let hull = ConvexHull::new(&cube_corners([0.025, 0.05, 0.075])).unwrap();
        assert_eq!(hull.facets.len(), 6);
        assert!(hull.facets.iter().all(|f| f.polygon.len() == 4));
        let (vol, c) = hull.volume_centroid();
        assert!((vol - 0.05 * 0.1 * 0.15).abs() < 1e-15, "{vol}");
        assert!(c.coords.norm() < 1e-15);
        for f in &hull.facets {
            // Axis-aligned normals, exactly.
            assert_eq!(
                f.normal.iter().filter(|v| v.abs() == 1.0).count(),
                1,
                "{:?}",
                f.normal
            );
        }
    }

    #[test]
    fn solid_angles_sum_to_four_pi_and_polygons_are_ccw() {
        let mut pts = cube_corners([0.03, 0.04, 0.05]);
        pts.push(Point3::new(0.0, 0.0, 0.09)); // a roof
        pts.push(Point3::new(0.01, 0.0, 0.0)); // interior point, ignored
        let hull = ConvexHull::new(&pts).unwrap();
        let (_, c) = hull.volume_centroid();
        let total: f64 = hull
            .facets
            .iter()
            .map(|f| hull.facet_solid_angle(f, &c))
            .sum();
        assert!((total - 4.0 * std::f64::consts::PI).abs() < 1e-9, "{total}");
        for f in &hull.facets {
            let p: Vec<_> = f.polygon.iter().map(|&i| hull.vertices[i].coords).collect();
            let area_normal = (1..p.len() - 1).fold(Vector3::zeros(), |a, i| {
                a + (p[i] - p[0]).cross(&(p[i + 1] - p[0]))
            });
            assert!(
                area_normal.dot(&f.normal) > 0.0,
                "facet not CCW about its normal"
            );
        }
    }

    #[test]
    fn degenerate_input_gives_none() {
        assert!(ConvexHull::new(&[Point3::origin(); 6]).is_none());
        let flat: Vec<_> = (0..6)
            .map(|i| Point3::new(i as f64, (i * i) as f64, 0.0))
            .collect();
        assert!(ConvexHull::new(&flat).is_none());
        assert!(ConvexHull::new(&[Point3::new(f64::NAN, 0.0, 0.0); 5]).is_none());
    }
}
