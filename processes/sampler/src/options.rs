//! The samplers' tunables, from the `[sampler]`, `[regions]` and `[skills]` sections.

use shared_types::config::{Config, RegionsConfig};

use crate::learned::LearnedOptions;
use crate::object_faces::FaceOptions;

/// Tunables of the samplers; [`SamplerOptions::from_config`] takes the configured ones.
#[derive(Debug, Clone, PartialEq)]
pub struct SamplerOptions {
    /// RANSAC inlier distance (m).
    pub ransac_threshold_m: f64,
    /// RANSAC tries per plane.
    pub ransac_iterations: usize,
    /// Fewest points of a face.
    pub min_face_points: usize,
    /// Most faces segmented.
    pub max_faces: usize,
    /// Neighbours of a point's normal estimate.
    pub normal_neighbours: usize,
    /// A point joins a face only if its normal is within `acos` of this of the face's.
    pub normal_min_cos: f64,
    /// Points of a heuristic grasp mask.
    pub mask_points: usize,
    /// Least height of a palm box above the table at the start and the goal (m).
    pub clearance_m: f64,
    /// Draws per candidate before it is given up.
    pub tries: usize,
    /// Where pull and push subgoals may take the object (`[regions]`).
    pub regions: RegionsConfig,
    /// Heuristic pull: largest centroid travel (m).
    pub pull_max_travel_m: f64,
    /// Heuristic pull: largest yaw change (rad).
    pub pull_max_yaw_rad: f64,
    /// Heuristic pull: share of subgoals drawn in the grasp precondition region.
    pub pull_to_grasp_share: f64,
    /// Heuristic push: arc length range (m).
    pub push_length_m: (f64, f64),
    /// Heuristic push: largest yaw change (rad).
    pub push_max_yaw_rad: f64,
    /// Turning radius of the push's Dubins path (m); heuristic arcs turn no tighter.
    pub dubins_radius_m: f64,
    /// Heuristic grasp: largest tilt of the fingers below horizontal (rad); beyond about 10°
    /// the arms' elbows and wrists run into the body and their limits during the turn.
    pub grasp_max_tilt_rad: f64,
    /// The learned sampler's models and draws (`[sampler.learned]`).
    pub learned: LearnedOptions,
}

impl Default for SamplerOptions {
    /// The bundled configuration's.
    fn default() -> Self {
        SamplerOptions::from_config(&Config::default_config())
    }
}

impl SamplerOptions {
    /// The configured tunables: `[sampler]`, the regions and the Dubins radius of `[skills]`.
    pub fn from_config(config: &Config) -> SamplerOptions {
        let s = &config.sampler;
        SamplerOptions {
            ransac_threshold_m: s.ransac_threshold_m,
            ransac_iterations: s.ransac_iterations,
            min_face_points: s.min_face_points,
            max_faces: s.max_faces,
            normal_neighbours: s.normal_neighbours,
            normal_min_cos: s.normal_min_cos,
            mask_points: s.mask_points,
            clearance_m: s.clearance_m,
            tries: s.tries,
            regions: config.regions,
            pull_max_travel_m: s.pull_max_travel_m,
            pull_max_yaw_rad: s.pull_max_yaw_deg.to_radians(),
            pull_to_grasp_share: s.pull_to_grasp_share,
            push_length_m: (s.push_length_m[0], s.push_length_m[1]),
            push_max_yaw_rad: s.push_max_yaw_rad,
            dubins_radius_m: config.skills.dubins_radius_m,
            grasp_max_tilt_rad: s.grasp_max_tilt_deg.to_radians(),
            learned: LearnedOptions::from_config(config),
        }
    }

    /// The face search settings.
    pub fn face_options(&self) -> FaceOptions {
        FaceOptions {
            threshold_m: self.ransac_threshold_m,
            iterations: self.ransac_iterations,
            min_inliers: self.min_face_points,
            max_faces: self.max_faces,
            normal_neighbours: self.normal_neighbours,
            normal_min_cos: self.normal_min_cos,
        }
    }
}
