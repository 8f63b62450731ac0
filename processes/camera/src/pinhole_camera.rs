//! One simulated depth camera: an ideal pinhole with square pixels.
//!
//! Camera frame (OpenCV convention): x to the right of the image, y down the image, z along the
//! optical axis (forward). Pixel `(u, v)` is column `u`, row `v` from the top-left; continuous
//! image coordinates put pixel `(u, v)`'s centre at `(u + 0.5, v + 0.5)`. Depth is the distance
//! along the optical axis (the camera-frame z), as a real depth camera reports it, not the range
//! along the ray.

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use parry3d::math::Vector;
use parry3d::query::Ray;
use shared_types::config::{CameraConfig, CameraView};

use crate::error::CameraError;

/// A pinhole depth camera: pose, intrinsics, resolution and depth range.
#[derive(Debug, Clone, PartialEq)]
pub struct PinholeCamera {
    camera_to_world: Isometry3<f64>,
    width_px: usize,
    height_px: usize,
    /// Focal length in pixels (square pixels: the same along u and v).
    focal_px: f64,
    depth_max_m: f64,
    // f32 copies for ray generation (parry speaks f32).
    origin: Vector,
    /// Camera x, y, z axes in the world frame.
    axes: [Vector; 3],
}

impl PinholeCamera {
    /// A camera at `camera_to_world` (camera frame as in the module docs) with a vertical field of
    /// view of `vfov_deg` and `width_px × height_px` pixels, seeing up to `depth_max_m`.
    pub fn new(
        camera_to_world: Isometry3<f64>,
        width_px: usize,
        height_px: usize,
        vfov_deg: f64,
        depth_max_m: f64,
    ) -> Result<PinholeCamera, CameraError> {
        if width_px == 0 || width_px > 16384 {
            return Err(CameraError::Config {
                key: "camera.width_px",
                value: width_px.to_string(),
                allowed: "1..=16384",
            });
        }
        if height_px == 0 || height_px > 16384 {
            return Err(CameraError::Config {
                key: "camera.height_px",
                value: height_px.to_string(),
                allowed: "1..=16384",
            });
        }
        if !(vfov_deg.is_finite() && vfov_deg > 0.0 && vfov_deg < 179.0) {
            return Err(CameraError::Config {
                key: "camera.vfov_deg",
                value: vfov_deg.to_string(),
                allowed: "(0, 179) degrees",
            });
        }
        if !(depth_max_m.is_finite() && depth_max_m > 0.0) {
            return Err(CameraError::Config {
                key: "camera.depth_max_m",
                value: depth_max_m.to_string(),
                allowed: "finite and > 0",
            });
        }
        let t = camera_to_world.translation.vector;
        let q = camera_to_world.rotation.coords;
        if !t.iter().chain(q.iter()).all(|v| v.is_finite()) {
            return Err(CameraError::Config {
                key: "camera pose",
                value: format!("{camera_to_world:?}"),
                allowed: "finite numbers",
            });
        }
        let focal_px = height_px as f64 / 2.0 / (vfov_deg.to_radians() / 2.0).tan();
        let r = camera_to_world.rotation.to_rotation_matrix();
        let col = |i: usize| {
            let c = r.matrix().column(i);
            Vector::new(c[0] as f32, c[1] as f32, c[2] as f32)
        };
        Ok(PinholeCamera {
            camera_to_world,
            width_px,
            height_px,
            focal_px,
            depth_max_m,
            origin: Vector::new(t.x as f32, t.y as f32, t.z as f32),
            axes: [col(0), col(1), col(2)],
        })
    }

    /// A camera at `eye` looking at `target`, upright (image rows parallel to the table when
    /// the view is not vertical; a vertical view keeps world +x at the top of the image).
    pub fn look_at(
        eye: Point3<f64>,
        target: Point3<f64>,
        width_px: usize,
        height_px: usize,
        vfov_deg: f64,
        depth_max_m: f64,
    ) -> Result<PinholeCamera, CameraError> {
        let forward = target - eye;
        let dist = forward.norm();
        if !(dist.is_finite() && dist > 1e-9) {
            return Err(CameraError::Config {
                key: "camera.distance_m",
                value: dist.to_string(),
                allowed: "eye and target must be distinct finite points",
            });
        }
        let z = forward / dist;
        let mut x = z.cross(&Vector3::z());
        if x.norm() < 1e-9 {
            // Looking straight up or down: pick image "up" = world +x.
            x = z.cross(&Vector3::x());
        }
        let x = x.normalize();
        let y = z.cross(&x);
        let rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
        let iso = Isometry3::from_parts(
            Translation3::from(eye.coords),
            UnitQuaternion::from_rotation_matrix(&rot),
        );
        PinholeCamera::new(iso, width_px, height_px, vfov_deg, depth_max_m)
    }

    /// The camera of one configured view.
    ///
    /// Convention (the original's, a pybullet yaw–pitch camera with z up): the viewing direction
    /// has elevation `pitch_deg` (negative looks down) and azimuth `yaw_deg + 90°` measured from
    /// world +x towards +y, i.e. `d = (−cos p · sin y, cos p · cos y, sin p)`; the camera sits at
    /// `target_m − distance_m · d`, so yaw 0 looks along +y and the camera stands at azimuth
    /// `yaw − 90°` around the target. The default views (yaw 30/150/210/330°, pitch −35/−35/
    /// −20/−20°) stand in front of and beside the robot, above the table, all looking down at
    /// the target.
    pub fn from_view(
        config: &CameraConfig,
        view: &CameraView,
    ) -> Result<PinholeCamera, CameraError> {
        if !(view.pitch_deg.is_finite() && view.pitch_deg.abs() < 90.0) {
            return Err(CameraError::Config {
                key: "camera.views.pitch_deg",
                value: view.pitch_deg.to_string(),
                allowed: "(-90, 90) degrees",
            });
        }
        if !view.yaw_deg.is_finite() {
            return Err(CameraError::Config {
                key: "camera.views.yaw_deg",
                value: view.yaw_deg.to_string(),
                allowed: "finite",
            });
        }
        if !(config.distance_m.is_finite() && config.distance_m > 0.0) {
            return Err(CameraError::Config {
                key: "camera.distance_m",
                value: config.distance_m.to_string(),
                allowed: "finite and > 0",
            });
        }
        let target = Point3::from(config.target_m);
        if !target.coords.iter().all(|v| v.is_finite()) {
            return Err(CameraError::Config {
                key: "camera.target_m",
                value: format!("{:?}", config.target_m),
                allowed: "finite",
            });
        }
        let (p, y) = (view.pitch_deg.to_radians(), view.yaw_deg.to_radians());
        let d = Vector3::new(-p.cos() * y.sin(), p.cos() * y.cos(), p.sin());
        let eye = target - config.distance_m * d;
        PinholeCamera::look_at(
            eye,
            target,
            config.width_px,
            config.height_px,
            config.vfov_deg,
            config.depth_max_m,
        )
    }

    /// Camera-to-world pose (camera frame as in the module docs).
    pub fn pose(&self) -> &Isometry3<f64> {
        &self.camera_to_world
    }

    /// Optical centre in the world frame.
    pub fn position(&self) -> Point3<f64> {
        Point3::from(self.camera_to_world.translation.vector)
    }

    /// Unit viewing direction (optical axis) in the world frame.
    pub fn forward(&self) -> Vector3<f64> {
        self.camera_to_world.rotation * Vector3::z()
    }

    /// Image width (px).
    pub fn width_px(&self) -> usize {
        self.width_px
    }

    /// Image height (px).
    pub fn height_px(&self) -> usize {
        self.height_px
    }

    /// Focal length (px), the same along both image axes.
    pub fn focal_px(&self) -> f64 {
        self.focal_px
    }

    /// Principal point (continuous image coordinates): the image centre.
    pub fn principal_point(&self) -> (f64, f64) {
        (self.width_px as f64 / 2.0, self.height_px as f64 / 2.0)
    }

    /// Depth beyond which nothing is seen (m).
    pub fn depth_max_m(&self) -> f64 {
        self.depth_max_m
    }

    /// Projects a world point to continuous image coordinates `(u, v)` and its depth; `None`
    /// when the point is not in front of the camera. The result may lie outside the image.
    pub fn project(&self, p_world: &Point3<f64>) -> Option<(f64, f64, f64)> {
        let p = self.camera_to_world.inverse_transform_point(p_world);
        if p.z <= 1e-9 {
            return None;
        }
        let (cx, cy) = self.principal_point();
        Some((
            cx + self.focal_px * p.x / p.z,
            cy + self.focal_px * p.y / p.z,
            p.z,
        ))
    }

    /// The world point at continuous image coordinates `(u, v)` and depth `depth_m`.
    pub fn back_project(&self, u: f64, v: f64, depth_m: f64) -> Point3<f64> {
        let (cx, cy) = self.principal_point();
        let p = Point3::new(
            (u - cx) / self.focal_px * depth_m,
            (v - cy) / self.focal_px * depth_m,
            depth_m,
        );
        self.camera_to_world * p
    }

    /// The ray through the centre of pixel `(u, v)`, world frame, unit direction.
    pub fn pixel_ray(&self, u: usize, v: usize) -> Ray {
        let (dir, _) = self.pixel_dir(u, v);
        Ray::new(self.origin, dir)
    }

    /// The ray origin (the optical centre) as parry's vector.
    pub(crate) fn origin_f32(&self) -> Vector {
        self.origin
    }

    /// Unit world direction through the centre of pixel `(u, v)`, and the factor that turns a
    /// range along it into a depth (the cosine to the optical axis).
    #[inline]
    pub(crate) fn pixel_dir(&self, u: usize, v: usize) -> (Vector, f32) {
        let f = self.focal_px as f32;
        let xn = (u as f32 + 0.5 - self.width_px as f32 / 2.0) / f;
        let yn = (v as f32 + 0.5 - self.height_px as f32 / 2.0) / f;
        let inv_len = 1.0 / (xn * xn + yn * yn + 1.0).sqrt();
        let dir = (self.axes[0] * xn + self.axes[1] * yn + self.axes[2]) * inv_len;
        (dir, inv_len)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::config::Config;

    fn default_config() -> CameraConfig {
        Config::load(None, &[]).unwrap().camera
    }

    #[test]
    fn project_back_project_round_trip() {
        let cfg = default_config();
        let cam = PinholeCamera::from_view(&cfg, &cfg.views[0]).unwrap();
        let p = Point3::new(0.43, -0.05, 0.02);
        let (u, v, d) = cam.project(&p).unwrap();
        let q = cam.back_project(u, v, d);
        assert!((p - q).norm() < 1e-12);
        // The target projects to the image centre at the configured distance.
        let (u, v, d) = cam.project(&Point3::from(cfg.target_m)).unwrap();
        assert!(
            (u - 320.0).abs() < 1e-9 && (v - 240.0).abs() < 1e-9,
            "{u} {v}"
        );
        assert!((d - cfg.distance_m).abs() < 1e-12);
    }

    #[test]
    fn pixel_ray_hits_its_back_projection() {
        let cfg = default_config();
        let cam = PinholeCamera::from_view(&cfg, &cfg.views[2]).unwrap();
        let (u, v) = (17, 401);
        let ray = cam.pixel_ray(u, v);
        let p = cam.back_project(u as f64 + 0.5, v as f64 + 0.5, 0.7);
        let o = cam.position();
        let along = (p - o).normalize();
        let dir = Vector3::new(ray.dir.x as f64, ray.dir.y as f64, ray.dir.z as f64);
        assert!((along - dir).norm() < 1e-6);
        let (_, cos) = cam.pixel_dir(u, v);
        assert!(((p - o).norm() * cos as f64 - 0.7).abs() < 1e-6);
    }

    #[test]
    fn default_views_look_down_at_the_target_from_above_the_table() {
        let cfg = default_config();
        for view in &cfg.views {
            let cam = PinholeCamera::from_view(&cfg, view).unwrap();
            let pos = cam.position();
            assert!(pos.z > 0.3, "camera below 0.3 m: {pos}");
            assert!(
                cam.forward().z < -0.3,
                "not looking down: {}",
                cam.forward()
            );
            assert!(((pos - Point3::from(cfg.target_m)).norm() - cfg.distance_m).abs() < 1e-9);
            // Upright: image x (right) is horizontal, image y (down) points downwards.
            let r = cam.pose().rotation;
            assert!((r * Vector3::x()).z.abs() < 1e-9);
            assert!((r * Vector3::y()).z < 0.0);
        }
        // Yaw 30°: the camera stands in front of the robot on its right (y < 0).
        let cam = PinholeCamera::from_view(&cfg, &cfg.views[0]).unwrap();
        assert!(
            cam.position().x > 0.6 && cam.position().y < -0.4,
            "{}",
            cam.position()
        );
    }

    #[test]
    fn rejects_bad_settings() {
        let mut cfg = default_config();
        cfg.vfov_deg = 0.0;
        assert!(PinholeCamera::from_view(&cfg, &cfg.views[0]).is_err());
        let cfg = default_config();
        let bad = CameraView {
            yaw_deg: 0.0,
            pitch_deg: 90.0,
        };
        assert!(PinholeCamera::from_view(&cfg, &bad).is_err());
        assert!(
            PinholeCamera::look_at(Point3::origin(), Point3::origin(), 8, 8, 60.0, 1.0).is_err()
        );
        // Straight down is fine through look_at.
        let cam = PinholeCamera::look_at(
            Point3::new(0.0, 0.0, 1.0),
            Point3::origin(),
            8,
            8,
            60.0,
            2.0,
        )
        .unwrap();
        assert!((cam.forward() + Vector3::z()).norm() < 1e-12);
    }
}
