//! The rig of simulated depth cameras and its capture of the fused object cloud.

use rayon::prelude::*;
use shared_types::config::CameraConfig;
use shared_types::messages::Point3f;

use crate::capture::Capture;
use crate::depth_noise::DepthNoise;
use crate::error::CameraError;
use crate::pinhole_camera::PinholeCamera;
use crate::render::render_object_points;
use crate::sampling::farthest_point_sample;
use crate::scene_view::SceneView;

/// The configured depth cameras, their noise model and the size of the downsampled cloud.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraRig {
    views: Vec<PinholeCamera>,
    noise: Option<DepthNoise>,
    downsample_points: usize,
}

impl CameraRig {
    /// Builds the views of `config` (placement convention: [`PinholeCamera::from_view`]).
    pub fn new(config: &CameraConfig) -> Result<CameraRig, CameraError> {
        if config.views.is_empty() {
            return Err(CameraError::Config {
                key: "camera.views",
                value: "[]".into(),
                allowed: "at least one view",
            });
        }
        if config.downsample_points == 0 {
            return Err(CameraError::Config {
                key: "camera.downsample_points",
                value: "0".into(),
                allowed: ">= 1",
            });
        }
        for (key, v) in [
            ("camera.noise_base_m", config.noise_base_m),
            ("camera.noise_quad_per_m2", config.noise_quad_per_m2),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(CameraError::Config {
                    key,
                    value: v.to_string(),
                    allowed: "finite and >= 0",
                });
            }
        }
        let views = config
            .views
            .iter()
            .map(|v| PinholeCamera::from_view(config, v))
            .collect::<Result<Vec<_>, _>>()?;
        let noise = config
            .noise
            .then(|| DepthNoise::new(config.noise_base_m, config.noise_quad_per_m2, config.seed));
        Ok(CameraRig {
            views,
            noise,
            downsample_points: config.downsample_points,
        })
    }

    /// The cameras, in config order.
    pub fn views(&self) -> &[PinholeCamera] {
        &self.views
    }

    /// The depth noise model, `None` when noise is off.
    pub fn noise(&self) -> Option<&DepthNoise> {
        self.noise.as_ref()
    }

    /// Points of the downsampled cloud for the models.
    pub fn downsample_points(&self) -> usize {
        self.downsample_points
    }

    /// Renders all views and fuses the object's points (world frame). `frame_seed` varies the
    /// noise per frame: the same scene, rig seed and frame seed give the same cloud. A hidden or
    /// out-of-view object gives an empty cloud.
    pub fn capture(&self, scene: &SceneView, frame_seed: u64) -> Capture {
        let per_view: Vec<Vec<Point3f>> = self
            .views
            .par_iter()
            .enumerate()
            .map(|(i, view)| {
                let noise = self.noise.map(|n| n.for_view(frame_seed, i));
                render_object_points(view, scene, noise.as_ref())
            })
            .collect();
        Capture {
            per_view: per_view.iter().map(Vec::len).collect(),
            points: per_view.concat(),
        }
    }

    /// The cloud downsampled to [`CameraRig::downsample_points`] by farthest-point sampling.
    pub fn downsample(&self, points: &[Point3f]) -> Vec<Point3f> {
        farthest_point_sample(points, self.downsample_points)
    }
}

#[cfg(test)]
mod tests;
