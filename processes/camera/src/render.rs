//! Ray casting: full depth images, and the object-only fast path the rig uses.
//!
//! The object is cast exactly (see [`crate::object_caster`]); other bodies with parry.
//!
//! The fast path casts only the pixels inside the projection of the object's world AABB (every
//! ray that can hit the object passes there), casts the object first, and then asks only the
//! bodies that can stand between the camera and the object (a cone test per view, then a
//! bounding-sphere test per ray) whether they hit closer. A triangle-mesh object is not cast
//! per pixel but rasterised once per view over that window (see [`mesh_depth`]), which gives
//! the same ranges.

use parry3d::bounding_volume::BoundingSphere;
use parry3d::math::Vector;
use parry3d::query::Ray;
use rayon::prelude::*;
use shared_types::messages::{Point3f, SceneState};

use crate::depth_image::DepthImage;
use crate::depth_noise::ViewNoise;
use crate::object_caster::ObjectCaster;
use crate::pinhole_camera::PinholeCamera;
use crate::scene_view::{ObjectGeometry, SceneBody, SceneView};

mod mesh_depth;

use mesh_depth::MeshDepth;

/// Renders the full, noise-free depth image of `view` with segmentation: each pixel holds the
/// nearest hit within the depth range and the id of the body hit (the object is
/// [`SceneState::OBJECT_ID`]). For tests and debugging: the rig's capture casts far fewer rays.
pub fn render_depth(view: &PinholeCamera, scene: &SceneView) -> DepthImage {
    let mut image = DepthImage::empty(view.width_px(), view.height_px());
    let origin = view.origin_f32();
    let depth_max = view.depth_max_m() as f32;
    let object = scene.object_geometry();
    image.rows_mut().enumerate().for_each(|(v, (depths, ids))| {
        for (u, (depth, id)) in depths.iter_mut().zip(ids.iter_mut()).enumerate() {
            let (dir, cos) = view.pixel_dir(u, v);
            let ray = Ray::new(origin, dir);
            let mut best = depth_max / cos;
            let mut hit = None;
            if let Some(t) = object.and_then(|g| cast_object(g, &ray, best)) {
                best = t;
                hit = Some(SceneState::OBJECT_ID);
            }
            for b in scene.bodies() {
                // The object wins ties: a body must be strictly nearer.
                if let Some(t) = cast_body(b, &ray, best).filter(|t| *t < best) {
                    best = t;
                    hit = Some(b.id());
                }
            }
            if let Some(h) = hit {
                *depth = best * cos;
                *id = h;
            }
        }
    });
    image
}

/// Casts only the rays of `view` that can hit the object and returns the visible object points
/// (world frame, row-major order), with depth noise when `noise` is given. Empty when the
/// object is out of view, beyond the depth range, or hidden. A triangle mesh is rasterised
/// instead of cast, unless it reaches behind (or within 1 mm of) the camera.
pub fn render_object_points(
    view: &PinholeCamera,
    scene: &SceneView,
    noise: Option<&ViewNoise>,
) -> Vec<Point3f> {
    object_points(view, scene, noise, true)
}

/// [`render_object_points`]; with `rasterise` false, a triangle mesh is cast ray by ray too.
fn object_points(
    view: &PinholeCamera,
    scene: &SceneView,
    noise: Option<&ViewNoise>,
    rasterise: bool,
) -> Vec<Point3f> {
    let Some(g) = scene.object_geometry() else {
        return Vec::new();
    };
    let Some(window) = object_window(view, g) else {
        return Vec::new();
    };
    let raster = match &g.caster {
        ObjectCaster::Mesh(shape) if rasterise => shape
            .as_trimesh()
            .and_then(|mesh| MeshDepth::render(view, mesh, &g.pose, window)),
        _ => None,
    };
    let occluders = occluders(view, scene, g);
    let origin = view.origin_f32();
    let depth_max = view.depth_max_m() as f32;
    let rows: Vec<Vec<Point3f>> = (window.v0..window.v1)
        .into_par_iter()
        .map(|v| {
            let mut row_noise = noise.map(|n| n.row(v));
            let mut out = Vec::new();
            for u in window.u0..window.u1 {
                let (dir, cos) = view.pixel_dir(u, v);
                let ray = Ray::new(origin, dir);
                let max_range = depth_max / cos;
                let hit = match &raster {
                    Some(depth) => depth.range(u, v, cos).filter(|t| *t <= max_range),
                    None => cast_object(g, &ray, max_range),
                };
                let Some(t) = hit else {
                    continue;
                };
                if occluders
                    .iter()
                    .any(|b| cast_body(b, &ray, t).is_some_and(|tb| tb < t))
                {
                    continue;
                }
                let range = match row_noise.as_mut() {
                    None => t,
                    Some(n) => {
                        let depth = n.perturb(t * cos);
                        if !(depth > 0.0 && depth <= depth_max) {
                            continue;
                        }
                        depth / cos
                    }
                };
                let p = origin + dir * range;
                out.push(Point3f::from(p.to_array()));
            }
            out
        })
        .collect();
    rows.concat()
}

/// A half-open pixel window `[u0, u1) × [v0, v1)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Window {
    u0: usize,
    u1: usize,
    v0: usize,
    v1: usize,
}

/// The pixels whose centres can see the object: the bounding rectangle of its projected world
/// AABB (exact for a box entirely in front of the camera), one pixel of margin, clipped to the
/// image. The whole image when the box reaches behind the camera; `None` when it is out of
/// view or entirely beyond the depth range.
fn object_window(view: &PinholeCamera, g: &ObjectGeometry) -> Option<Window> {
    let (w, h) = (view.width_px(), view.height_px());
    let full = Window {
        u0: 0,
        u1: w,
        v0: 0,
        v1: h,
    };
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    let mut nearest = f64::INFINITY;
    for c in g.aabb.vertices() {
        let p = nalgebra::Point3::new(c.x as f64, c.y as f64, c.z as f64);
        let Some((u, v, d)) = view.project(&p) else {
            return Some(full);
        };
        lo = [lo[0].min(u), lo[1].min(v)];
        hi = [hi[0].max(u), hi[1].max(v)];
        nearest = nearest.min(d);
    }
    if nearest > view.depth_max_m() {
        return None;
    }
    // Pixel i's centre is at i + 0.5: it lies in [lo, hi] for i in [lo - 0.5, hi - 0.5].
    let first = |x: f64| (x - 0.5).ceil() - 1.0;
    let last = |x: f64| (x - 0.5).floor() + 1.0;
    let clip = |x: f64, n: usize| x.clamp(0.0, n as f64) as usize;
    let window = Window {
        u0: clip(first(lo[0]), w),
        u1: clip(last(hi[0]) + 1.0, w),
        v0: clip(first(lo[1]), h),
        v1: clip(last(hi[1]) + 1.0, h),
    };
    (window.u0 < window.u1 && window.v0 < window.v1).then_some(window)
}

/// The bodies that can hide part of the object from `view`: those whose bounding sphere
/// overlaps the cone from the camera to the object's bounding sphere, nearer than its far side.
fn occluders<'a>(
    view: &PinholeCamera,
    scene: &'a SceneView,
    g: &ObjectGeometry,
) -> Vec<&'a SceneBody> {
    let origin = view.position().coords;
    let f64v =
        |v: parry3d::math::Vector| nalgebra::Vector3::new(v.x as f64, v.y as f64, v.z as f64);
    let to_object = f64v(g.sphere.center()) - origin;
    let d_obj = to_object.norm();
    let r_obj = g.sphere.radius() as f64;
    scene
        .bodies()
        .iter()
        .filter(|b| {
            let s = b.bounding_sphere();
            let r_body = s.radius() as f64;
            let to_body = f64v(s.center()) - origin;
            let d_body = to_body.norm();
            if d_body <= r_body || d_obj <= r_obj {
                return true; // the camera is inside one of the spheres
            }
            if d_body - r_body > d_obj + r_obj {
                return false; // entirely behind the object
            }
            let angle = to_object
                .cross(&to_body)
                .norm()
                .atan2(to_object.dot(&to_body));
            angle <= (r_obj / d_obj).asin() + (r_body / d_body).asin() + 1e-6
        })
        .collect()
}

/// Range along the unit ray to the object, if within `max_range`.
#[inline]
fn cast_object(g: &ObjectGeometry, ray: &Ray, max_range: f32) -> Option<f32> {
    if !ray_meets_sphere(ray.origin, ray.dir, &g.sphere, max_range) {
        return None;
    }
    let o = nalgebra::Point3::new(
        ray.origin.x as f64,
        ray.origin.y as f64,
        ray.origin.z as f64,
    );
    let d = nalgebra::Vector3::new(ray.dir.x as f64, ray.dir.y as f64, ray.dir.z as f64);
    g.caster
        .cast(&g.pose, &o, &d, max_range as f64)
        .map(|t| t as f32)
}

/// Range along the unit ray to a body, if within `max_range`.
#[inline]
fn cast_body(b: &SceneBody, ray: &Ray, max_range: f32) -> Option<f32> {
    if !ray_meets_sphere(ray.origin, ray.dir, b.bounding_sphere(), max_range) {
        return None;
    }
    b.shape().cast_ray(b.pose(), ray, max_range, true)
}

/// Whether a ray (unit `dir`) meets the sphere within `max_range` of its origin: the cheap
/// reject before an exact cast.
#[inline]
fn ray_meets_sphere(origin: Vector, dir: Vector, sphere: &BoundingSphere, max_range: f32) -> bool {
    let oc = sphere.center() - origin;
    let r = sphere.radius();
    let along = oc.dot(dir);
    let dist2 = oc.length_squared() - along * along;
    if dist2 > r * r {
        return false;
    }
    // The ray is inside the sphere for ranges along ± half.
    let half = (r * r - dist2).max(0.0).sqrt();
    along + half >= 0.0 && along - half <= max_range
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_reject_is_conservative() {
        let sphere = BoundingSphere::new(Vector::new(0.0, 0.0, 5.0), 1.0);
        let o = Vector::ZERO;
        assert!(ray_meets_sphere(o, Vector::Z, &sphere, 10.0));
        assert!(!ray_meets_sphere(o, Vector::Z, &sphere, 3.9));
        assert!(!ray_meets_sphere(o, -Vector::Z, &sphere, 10.0));
        assert!(!ray_meets_sphere(
            o,
            Vector::new(0.0, 0.3, 1.0).normalize(),
            &sphere,
            10.0
        ));
        // Origin inside the sphere.
        assert!(ray_meets_sphere(
            Vector::new(0.0, 0.0, 5.5),
            -Vector::Z,
            &sphere,
            0.1
        ));
    }
}
