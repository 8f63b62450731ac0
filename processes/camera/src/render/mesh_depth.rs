//! A triangle-mesh object's ranges in one view, by rasterisation instead of a ray cast per pixel.
//!
//! The mesh's vertices are moved into the camera frame and projected once; every triangle then
//! fills the pixel centres it covers with its inverse depth there (linear in image coordinates
//! on a plane, so exact, not an approximation), the nearest kept. A pixel's range along its unit
//! ray follows from its depth. Like the hollow ray cast, both sides of a triangle are seen.
//!
//! Coverage is inclusive with a tolerance far below a pixel, so that a pixel centre on an edge
//! shared by two triangles is never lost to rounding; the ray cast agrees up to float rounding
//! on triangle edges. A mesh that reaches behind the camera, or nearer than [`NEAR_M`], is not
//! rasterised: its view casts rays.

use nalgebra::{Isometry3, Point3};
use parry3d::shape::TriMesh;

use super::Window;
use crate::pinhole_camera::PinholeCamera;

/// The least depth (m) a vertex may have for the mesh to be rasterised.
const NEAR_M: f64 = 1e-3;

/// How far (px) outside a triangle a pixel centre may lie and still be covered by it.
const EDGE_TOLERANCE_PX: f64 = 1e-7;

/// How far (px) past a triangle's bounds, or where its edges cross a line of pixels, centres are
/// tested: far more than the rounding of those bounds, so that the exact test decides.
const SPAN_MARGIN_PX: f64 = 1e-3;

/// The nearest inverse depth per pixel of a window.
#[derive(Debug, Clone)]
pub(super) struct MeshDepth {
    window: Window,
    width: usize,
    /// 1 / depth (1/m) of the nearest triangle, row-major over the window; 0 where none.
    inv_depth: Vec<f64>,
}

impl MeshDepth {
    /// Rasterises `mesh` (object frame) at world pose `pose` over `window` of `view`, ignoring
    /// triangles entirely beyond the depth range. `None` when a vertex lies behind the camera or
    /// nearer than [`NEAR_M`].
    pub(super) fn render(
        view: &PinholeCamera,
        mesh: &TriMesh,
        pose: &Isometry3<f64>,
        window: Window,
    ) -> Option<MeshDepth> {
        let to_camera = view.pose().inverse() * pose;
        let focal_px = view.focal_px();
        let (cx, cy) = view.principal_point();
        // Image coordinates and inverse depth of each vertex.
        let mut projected = Vec::with_capacity(mesh.vertices().len());
        for v in mesh.vertices() {
            let p = to_camera * Point3::new(v.x as f64, v.y as f64, v.z as f64);
            if p.z.is_nan() || p.z < NEAR_M {
                return None;
            }
            let w = 1.0 / p.z;
            projected.push([cx + focal_px * p.x * w, cy + focal_px * p.y * w, w]);
        }
        let width = window.u1 - window.u0;
        let mut depth = MeshDepth {
            window,
            width,
            inv_depth: vec![0.0; width * (window.v1 - window.v0)],
        };
        let w_far = 1.0 / view.depth_max_m();
        for triangle in mesh.indices() {
            let mut corners = [[0.0; 3]; 3];
            for (c, i) in corners.iter_mut().zip(triangle) {
                *c = *projected.get(*i as usize)?;
            }
            if corners.iter().all(|c| c[2] < w_far) {
                continue;
            }
            depth.fill(&corners);
        }
        Some(depth)
    }

    /// Covers the pixel centres of one projected triangle (corners: image u, v and 1 / depth),
    /// in lines of pixels along its longer extent: image rows, or columns for a tall triangle
    /// (a sliver of a finely revolved mesh covers a pixel or two per row, over many rows).
    fn fill(&mut self, corners: &[[f64; 3]; 3]) {
        let extent = |k: usize| {
            let (lo, hi) = corners
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), c| {
                    (lo.min(c[k]), hi.max(c[k]))
                });
            hi - lo
        };
        let Window { u0, u1, v0, v1 } = self.window;
        if extent(0) < extent(1) {
            let columns = corners.map(|[u, v, w]| [v, u, w]);
            self.sweep(&columns, (v0, v1), (u0, u1), (self.width, 1));
        } else {
            self.sweep(corners, (u0, u1), (v0, v1), (1, self.width));
        }
    }

    /// Covers the pixel centres of a triangle with corners `(x, y, 1 / depth)` in pixel units,
    /// line y by line y: `xs` and `ys` are the window's half-open ranges of pixels along x and y,
    /// `strides` the buffer's steps per pixel along x and y.
    fn sweep(
        &mut self,
        corners: &[[f64; 3]; 3],
        xs: (usize, usize),
        ys: (usize, usize),
        strides: (usize, usize),
    ) {
        let [a, b, c] = corners;
        let area = edge(a, b, c);
        // Zero (an edge-on triangle) or not a number.
        if !area.is_normal() {
            return;
        }
        let sign = area.signum();
        // Edge k is the one opposite corner k: its function, zero on the edge, is the area the
        // edge spans with a point, and the corner's barycentric weight is that over `area`.
        let edges = [(b, c), (c, a), (a, b)].map(|(p, q)| {
            let length = ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt();
            (p, q, EDGE_TOLERANCE_PX * length)
        });
        // Inside edge k: slope · (x − p.x) + along · (y − p.y) + tolerance ≥ 0, so a line y is
        // inside for x on one side of where the edge crosses it: x = at − per_y · (y − p.y), a
        // lower bound where the slope is positive, an upper one where it is negative. An edge
        // along the lines bounds none: the bounds in y and the test per pixel see to it.
        let unbounded = |at: f64| (at, 0.0, 0.0);
        let bounds = edges.map(|(p, q, tolerance)| {
            let slope = sign * (p[1] - q[1]);
            let along = sign * (q[0] - p[0]);
            let crossing = (p[0] - tolerance / slope, along / slope, p[1]);
            if slope > 0.0 {
                (crossing, unbounded(f64::INFINITY))
            } else if slope < 0.0 {
                (unbounded(f64::NEG_INFINITY), crossing)
            } else {
                (unbounded(f64::NEG_INFINITY), unbounded(f64::INFINITY))
            }
        });
        let w_lo = a[2].min(b[2]).min(c[2]);
        let w_hi = a[2].max(b[2]).max(c[2]);
        let (x_lo, x_hi) = centres_within(a[0].min(b[0]).min(c[0]), a[0].max(b[0]).max(c[0]), xs);
        let (y_lo, y_hi) = centres_within(a[1].min(b[1]).min(c[1]), a[1].max(b[1]).max(c[1]), ys);
        for y_px in y_lo..y_hi {
            let line = (y_px - ys.0) * strides.1;
            let y = y_px as f64 + 0.5;
            let mut span = (f64::NEG_INFINITY, f64::INFINITY);
            for ((lo_at, lo_per_y, lo_y), (hi_at, hi_per_y, hi_y)) in &bounds {
                span.0 = span.0.max(lo_at - lo_per_y * (y - lo_y));
                span.1 = span.1.min(hi_at - hi_per_y * (y - hi_y));
            }
            let (first, end) = centres_within(span.0, span.1, (x_lo, x_hi));
            for x_px in first..end {
                let p = [x_px as f64 + 0.5, y];
                let mut w = 0.0;
                let mut inside = true;
                for ((p0, p1, tolerance), corner) in edges.iter().zip(corners) {
                    let e = edge(p0, p1, &p);
                    inside &= e * sign >= -tolerance;
                    w += e * corner[2];
                }
                if !inside {
                    continue;
                }
                // Clamped: a centre just outside a sliver must not extrapolate far.
                let w = (w / area).clamp(w_lo, w_hi);
                let best = &mut self.inv_depth[line + (x_px - xs.0) * strides.0];
                if w > *best {
                    *best = w;
                }
            }
        }
    }

    /// Range (m) along the unit ray of pixel `(u, v)` to the nearest triangle, if any covers it
    /// (any distance: the caller applies the depth range); `cos` is the ray's cosine to the
    /// optical axis, as [`PinholeCamera::pixel_dir`] gives it. `None` outside the window.
    #[inline]
    pub(super) fn range(&self, u: usize, v: usize, cos: f32) -> Option<f32> {
        let Window { u0, u1, v0, v1 } = self.window;
        if !(u0..u1).contains(&u) || !(v0..v1).contains(&v) {
            return None;
        }
        let w = self.inv_depth[(v - v0) * self.width + u - u0];
        if w <= 0.0 {
            return None;
        }
        Some((1.0 / (w * cos as f64)) as f32)
    }
}

/// The half-open range of pixels, within `range`, whose centres (pixel i's at i + 0.5) lie in
/// `[lo, hi]` or within [`SPAN_MARGIN_PX`] of it.
#[inline]
fn centres_within(lo: f64, hi: f64, range: (usize, usize)) -> (usize, usize) {
    let clip = |x: f64| x.max(range.0 as f64).min(range.1 as f64);
    // Both clipped values are non-negative, where truncation is the floor.
    let from = clip(lo - 0.5 - SPAN_MARGIN_PX);
    let mut first = from as usize;
    if (first as f64) < from {
        first += 1;
    }
    let end = clip(hi + 0.5 + SPAN_MARGIN_PX) as usize;
    (first, end.max(first))
}

/// Twice the signed area of the image triangle `(p, q, r)`: zero when `r` lies on the line
/// through `p` and `q`, of one sign on either side.
#[inline]
fn edge(p: &[f64; 3], q: &[f64; 3], r: &[f64]) -> f64 {
    (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
}

#[cfg(test)]
mod tests {
    use nalgebra::{Isometry3, Point3, Vector3};
    use parry3d::math::{Pose, Vector};
    use parry3d::query::Ray;
    use parry3d::shape::SharedShape;
    use shared_types::ObjectShape;
    use shared_types::config::Config;
    use shared_types::messages::{Point3f, SceneState};

    use super::super::{cast_object, object_points, object_window, render_object_points};
    use super::*;
    use crate::camera_rig::CameraRig;
    use crate::depth_noise::DepthNoise;
    use crate::object_caster::ObjectCaster;
    use crate::render::render_depth;
    use crate::scene_view::SceneView;

    /// A mug of 2 000 triangles (radius 40 mm, height 100 mm, wall 6 mm), open at the top.
    fn mug() -> ObjectShape {
        shapes::meshes::reference_object(&shapes::meshes::REFERENCE_MUG)
    }

    /// The mug tipped 0.6 rad about x near the cameras' target, so that they see into it.
    fn mug_pose() -> Isometry3<f64> {
        Isometry3::new(Vector3::new(0.42, -0.03, 0.07), Vector3::new(0.6, 0.0, 0.3))
    }

    fn table() -> (u32, SharedShape, Pose) {
        (
            SceneState::TABLE_ID,
            SharedShape::cuboid(0.5, 0.6, 0.025),
            Pose::from_translation(Vector::new(0.5, 0.0, -0.025)),
        )
    }

    /// The default rig's views and one close above the mug, looking into it.
    fn views() -> Vec<PinholeCamera> {
        let rig = CameraRig::new(&Config::load(None, &[]).unwrap().camera).unwrap();
        let mut views = rig.views().to_vec();
        let centre = Point3::from(mug_pose().translation.vector);
        views.push(
            PinholeCamera::look_at(
                centre + Vector3::new(0.05, -0.12, 0.25),
                centre,
                640,
                480,
                60.0,
                1.0,
            )
            .unwrap(),
        );
        views
    }

    /// The pixel whose ray a rendered point lies on.
    fn pixel_of(view: &PinholeCamera, p: &Point3f) -> (usize, usize) {
        let q = Point3::new(p.x as f64, p.y as f64, p.z as f64);
        let (u, v, _) = view.project(&q).unwrap();
        (u.floor() as usize, v.floor() as usize)
    }

    fn distance(a: &Point3f, b: &Point3f) -> f32 {
        ((a.x - b.x).powi(2) + (a.y - b.y).powi(2) + (a.z - b.z).powi(2)).sqrt()
    }

    #[test]
    fn rasterised_mug_ranges_match_the_ray_cast_pixel_by_pixel() {
        let scene = SceneView::new(mug(), mug_pose(), vec![]);
        let g = scene.object_geometry().unwrap();
        let ObjectCaster::Mesh(shape) = &g.caster else {
            panic!("the mug is cast as a mesh");
        };
        let mesh = shape.as_trimesh().unwrap();
        for (i, view) in views().iter().enumerate() {
            let window = object_window(view, g).unwrap();
            let depth = MeshDepth::render(view, mesh, &g.pose, window).unwrap();
            let depth_max = view.depth_max_m() as f32;
            let (mut hits, mut differ, mut worst) = (0usize, 0usize, 0.0f32);
            for v in 0..view.height_px() {
                for u in 0..view.width_px() {
                    let (dir, cos) = view.pixel_dir(u, v);
                    let ray = Ray::new(view.origin_f32(), dir);
                    let cast = cast_object(g, &ray, depth_max / cos);
                    let raster = depth.range(u, v, cos).filter(|t| *t <= depth_max / cos);
                    match (cast, raster) {
                        (Some(c), Some(r)) => {
                            hits += 1;
                            worst = worst.max((c - r).abs());
                        }
                        (None, None) => {}
                        _ => differ += 1,
                    }
                }
            }
            assert!(hits > 2000, "view {i}: {hits} hits");
            assert!(
                differ * 1000 <= hits * 5,
                "view {i}: {differ} of {hits} pixels differ"
            );
            assert!(worst < 1e-4, "view {i}: ranges differ by up to {worst} m");
        }
    }

    #[test]
    fn rasterised_points_match_the_cast_points_with_occluders_and_noise() {
        // A ball between view 0 and the mug hides part of it.
        let cam = views()[0].position();
        let mid = cam + (Point3::from(mug_pose().translation.vector) - cam) * 0.5;
        let ball = (
            7,
            SharedShape::ball(0.02),
            Pose::from_translation(Vector::new(mid.x as f32, mid.y as f32, mid.z as f32)),
        );
        let scene = SceneView::new(mug(), mug_pose(), vec![table(), ball]);
        let noise = DepthNoise::new(0.0025, 0.00025, 3);
        for (i, view) in views().iter().enumerate() {
            let cast = object_points(view, &scene, None, false);
            let raster = render_object_points(view, &scene, None);
            let pixels: std::collections::HashMap<_, _> =
                cast.iter().map(|p| (pixel_of(view, p), *p)).collect();
            assert_eq!(pixels.len(), cast.len(), "view {i}: one point per pixel");
            let mut matched = 0;
            for p in &raster {
                if let Some(q) = pixels.get(&pixel_of(view, p)) {
                    matched += 1;
                    assert!(distance(p, q) < 1e-4, "view {i}: {p:?} vs {q:?}");
                }
            }
            assert!(cast.len() > 500, "view {i}: {} points", cast.len());
            let lost = cast.len() + raster.len() - 2 * matched;
            assert!(
                lost * 1000 <= cast.len() * 5,
                "view {i}: {lost} of {} pixels differ",
                cast.len()
            );
            // With noise the same pixels draw the same noise (compared where no pixel differs:
            // one that does shifts the draws of the rest of its row).
            let row_noise = noise.for_view(11, i);
            let cast = object_points(view, &scene, Some(&row_noise), false);
            let raster = render_object_points(view, &scene, Some(&row_noise));
            if lost == 0 {
                assert_eq!(cast.len(), raster.len(), "view {i}");
                for (p, q) in raster.iter().zip(&cast) {
                    assert!(distance(p, q) < 1e-4, "view {i}: {p:?} vs {q:?}");
                }
            }
        }
        assert!(
            render_depth(&views()[0], &scene).count(7) > 0,
            "the ball is seen by view 0"
        );
    }

    #[test]
    fn a_camera_inside_the_mug_casts_rays_instead() {
        let scene = SceneView::new(mug(), mug_pose(), vec![table()]);
        let g = scene.object_geometry().unwrap();
        let ObjectCaster::Mesh(shape) = &g.caster else {
            panic!("the mug is cast as a mesh");
        };
        // At the mug's centre of mass, inside the cup on its axis, looking at the bottom and the
        // inner wall: the mesh surrounds the camera.
        let eye = mug_pose() * Point3::new(0.0, 0.0, 0.0);
        let target = mug_pose() * Point3::new(0.01, 0.0, -0.05);
        let view = PinholeCamera::look_at(eye, target, 160, 120, 90.0, 1.0).unwrap();
        let window = object_window(&view, g).unwrap();
        assert!(MeshDepth::render(&view, shape.as_trimesh().unwrap(), &g.pose, window).is_none());
        let points = render_object_points(&view, &scene, None);
        assert_eq!(points, object_points(&view, &scene, None, false));
        let expected = render_depth(&view, &scene).points_of(&view, SceneState::OBJECT_ID);
        assert!(expected.len() > 1000, "{} points", expected.len());
        assert_eq!(points.len(), expected.len());
        for (p, q) in points.iter().zip(&expected) {
            assert!(distance(p, q) < 1e-5, "{p:?} vs {q:?}");
        }
    }

    #[test]
    fn a_pixel_centre_on_a_shared_edge_is_covered() {
        // Two triangles of a square in front of a camera split along the diagonal through the
        // image centre, where pixel centres lie exactly on the shared edge.
        let view = PinholeCamera::new(Isometry3::identity(), 64, 64, 60.0, 2.0).unwrap();
        let s = 0.2;
        let vertices = vec![
            Vector::new(-s, -s, 0.0),
            Vector::new(s, -s, 0.0),
            Vector::new(s, s, 0.0),
            Vector::new(-s, s, 0.0),
        ];
        let mesh = TriMesh::new(vertices, vec![[0, 1, 2], [0, 2, 3]]).unwrap();
        let pose = Isometry3::translation(0.0, 0.0, 1.0);
        let window = Window {
            u0: 0,
            u1: 64,
            v0: 0,
            v1: 64,
        };
        let depth = MeshDepth::render(&view, &mesh, &pose, window).unwrap();
        let f = view.focal_px();
        let inside = |i: usize| ((i as f64 + 0.5 - 32.0) / f).abs() < s as f64;
        for v in 0..64 {
            for u in 0..64 {
                let (_, cos) = view.pixel_dir(u, v);
                let range = depth.range(u, v, cos);
                if inside(u) && inside(v) {
                    let t = range.unwrap_or_else(|| panic!("pixel ({u}, {v}) lost"));
                    assert!((t * cos - 1.0).abs() < 1e-6, "({u}, {v}): {t}");
                } else {
                    assert_eq!(range, None, "({u}, {v})");
                }
            }
        }
    }
}
