//! The sections of [`Config`], one struct per TOML table, and their validation.

use serde::{Deserialize, Serialize};

use super::ConfigError;
use super::check::{finite, positive, range};
use super::skills::{RegionsConfig, SkillsConfig};
use super::units::Degrees;
use crate::ipc::PortLimits;
use crate::messages::MAX_MODEL_POINTS;

/// Longest `ipc.service_prefix`: service names (prefix plus up to ~40 characters) must stay well
/// inside iceoryx2's name limits.
pub const MAX_PREFIX_LEN: usize = 64;

/// The whole configuration of the pipeline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Transport settings.
    pub ipc: IpcConfig,
    /// The table.
    pub table: TableConfig,
    /// The manipulated object's material and size distribution.
    pub object: ObjectConfig,
    /// The physics engine.
    pub physics: PhysicsConfig,
    /// The robot.
    pub robot: RobotConfig,
    /// The cameras.
    pub camera: CameraConfig,
    /// The registration workers.
    pub registration: RegistrationConfig,
    /// The sampler workers.
    pub sampler: SamplerConfig,
    /// The multi-step planner.
    pub planner: PlannerConfig,
    /// Motion generation and feasibility of the skills.
    pub skills: SkillsConfig,
    /// The workspace regions of the skills.
    pub regions: RegionsConfig,
}

/// `[registration]`: the workers that turn a table-contact mask into a subgoal transform.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegistrationConfig {
    /// Registration workers the launch script starts.
    pub workers: usize,
    /// ICP iterations at most.
    pub icp_max_iterations: usize,
    /// ICP stops when an iteration moves the points less than this (m).
    pub icp_tolerance_m: f64,
    /// A masked point within this distance of the table counts as placed (fitness, m).
    pub fitness_tolerance_m: f64,
    /// ICP leaves out, per iteration, masked points whose height deviates from the masked
    /// median by more than this (m; robust to a few mislabelled points); absent: none is left
    /// out.
    #[serde(default)]
    pub icp_max_correspondence_m: Option<f64>,
}

impl Default for RegistrationConfig {
    /// The bundled configuration's.
    fn default() -> Self {
        super::Config::default_config().registration
    }
}

/// `[sampler]`: the sampler workers and the samplers' tunables (the options type the `sampler`
/// crate takes as it is).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SamplerConfig {
    /// Kinds the launch script starts, one entry per worker.
    pub workers: Vec<crate::messages::SamplerKind>,
    /// Inlier distance of the RANSAC plane fits (m).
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
    /// Points of a candidate's table-contact mask.
    pub mask_points: usize,
    /// Least height of a palm box above the table at the start and the goal (m).
    pub clearance_m: f64,
    /// Draws per candidate before it is given up.
    pub tries: usize,
    /// Heuristic pull: largest centroid travel (m).
    pub pull_max_travel_m: f64,
    /// Heuristic pull: largest yaw change.
    pub pull_max_yaw_deg: Degrees,
    /// Heuristic pull: share of subgoals drawn in the grasp precondition region (where the other
    /// arm's grasp can begin) instead of nearby.
    pub pull_to_grasp_share: f64,
    /// Heuristic push: arc length range (m).
    pub push_length_m: [f64; 2],
    /// Heuristic push: largest yaw change (rad).
    pub push_max_yaw_rad: f64,
    /// Heuristic grasp: largest tilt of the fingers below horizontal (far face down) or from
    /// straight down (near face down); beyond about 10° the arms' elbows and wrists run into the
    /// body and their limits during the turn.
    pub grasp_max_tilt_deg: Degrees,
    /// The learned sampler.
    pub learned: LearnedConfig,
}

/// `[sampler.learned]`: the learned sampler's models and draws.
///
/// A model is named by its path stem: `config/models/grasp` is `config/models/grasp.safetensors`
/// plus `config/models/grasp.json` (a path ending in `.safetensors` or `.json` names the same
/// pair). Relative paths are taken from the current directory, like `robot.urdf_path`; an empty
/// one means no learned model for that skill (its jobs then fail with that reason).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearnedConfig {
    /// Grasp-reorient model.
    pub grasp: String,
    /// Pull model, trained on `pull_right` data; `pull_left` mirrors the cloud in y.
    pub pull: String,
    /// Push model, trained on `push_right` data; `push_left` mirrors the cloud in y.
    pub push: String,
    /// Points of a learned grasp candidate's mask: the top-k mask logits (orig 15 of 100).
    pub top_k: usize,
    /// On a skeleton's last step, latent draws per wanted candidate of a model whose palms do
    /// not take the subgoal as input (joint): the candidates are the draws whose own subgoal
    /// agrees best with the transformation to go.
    pub agreement_draws: usize,
    /// A grasp's palms and mask are moved onto faces of the cloud (the baselines' RANSAC
    /// segmentation): each palm flat onto the side face its normal is nearest, the mask onto the
    /// face holding most of the top-k points (its own top-k points by logit).
    pub snap_to_faces: bool,
    /// The sampler serving the skills without a model: `heuristic`, `uniform`, or "" (their jobs
    /// fail with that reason).
    pub fallback: String,
}

impl LearnedConfig {
    /// Checks every value of `[sampler.learned]`; the error names the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        range(
            "sampler.learned.top_k",
            self.top_k,
            1,
            crate::messages::MAX_MODEL_POINTS,
        )?;
        range(
            "sampler.learned.agreement_draws",
            self.agreement_draws,
            1,
            64,
        )?;
        if !["", "uniform", "heuristic"].contains(&self.fallback.as_str()) {
            return Err(ConfigError::Range {
                key: "sampler.learned.fallback".into(),
                value: format!("{:?}", self.fallback),
                allowed: "allowed \"heuristic\", \"uniform\" or \"\" (none)".into(),
            });
        }
        Ok(())
    }

    /// The baseline `fallback` names (`None` for "" and for anything but a baseline).
    pub fn fallback_kind(&self) -> Option<crate::messages::SamplerKind> {
        use crate::messages::SamplerKind;
        SamplerKind::from_name(&self.fallback).filter(|k| *k != SamplerKind::Learned)
    }

    /// The model stem configured for `skill`'s family (both arms share one); `None` if empty.
    pub fn stem(&self, skill: crate::messages::SkillKind) -> Option<std::path::PathBuf> {
        use crate::messages::SkillKind;
        let path = match skill {
            SkillKind::Grasp => &self.grasp,
            SkillKind::PullRight | SkillKind::PullLeft => &self.pull,
            SkillKind::PushRight | SkillKind::PushLeft => &self.push,
        };
        if path.is_empty() {
            return None;
        }
        let stem = std::path::PathBuf::from(
            path.strip_suffix(".safetensors")
                .or_else(|| path.strip_suffix(".json"))
                .unwrap_or(path),
        );
        // A relative stem is found from the current directory, else from this checkout's root
        // (where the bundled `config/models/` lives), so the binaries work from anywhere.
        let found = |s: &std::path::Path| s.with_extension("json").exists();
        if stem.is_relative() && !found(&stem) {
            let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
            let in_root = root.join(&stem);
            if found(&in_root) {
                return Some(in_root);
            }
        }
        Some(stem)
    }
}

/// `[planner]`: the tree search over a plan skeleton.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlannerConfig {
    /// Wall-clock budget of one planning task (s).
    pub budget_s: f64,
    /// Candidates evaluated per task at most.
    pub max_samples: usize,
    /// Candidates asked of a sampler worker per job.
    pub candidates_per_job: usize,
    /// Goal test: position error below this (m).
    pub goal_pos_tol_m: f64,
    /// Goal test: orientation error below this (deg).
    pub goal_ori_tol_deg: f64,
    /// A job not answered within this is re-sent to another worker (s).
    pub job_deadline_s: f64,
    /// With no worker of a needed kind, wait this long for one before failing the task (s).
    pub worker_wait_s: f64,
    /// A worker silent for this long is presumed dead (s).
    pub worker_timeout_s: f64,
    /// Times a job is sent at most (to the first worker and, when that one dies, hangs or
    /// misses the deadline, to others); a job that outlives them is dropped as poison.
    #[serde(default = "default_job_attempts")]
    pub job_attempts: u32,
    /// A node whose sampler jobs all came back without a candidate is no longer sampled after
    /// this many of them.
    pub barren_after_failed_jobs: u32,
    /// Threads the planner checks a job's candidates on, at once (0: one per core of the host).
    /// A job's children and counts are the same whatever the number.
    #[serde(default)]
    pub check_threads: usize,
}

fn default_job_attempts() -> u32 {
    crate::pool::DEFAULT_JOB_ATTEMPTS
}

/// `[ipc]`: transport settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IpcConfig {
    /// Prefix of every service and node name.
    pub service_prefix: String,
    /// Publishers per service.
    pub max_publishers: usize,
    /// Subscribers per service.
    pub max_subscribers: usize,
    /// Samples a subscriber buffers.
    pub subscriber_buffer: usize,
    /// Nodes per service.
    pub max_nodes: usize,
    /// Deadline of every cross-process request (s).
    pub request_timeout_s: f64,
    /// Most points of a full cloud.
    pub max_cloud_points: usize,
}

/// `[table]`: the table top is the plane z = 0.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableConfig {
    /// Centre of the top (m).
    pub center_xy_m: [f64; 2],
    /// Size of the top (m).
    pub size_xy_m: [f64; 2],
    /// Thickness (m), below z = 0.
    pub thickness_m: f64,
    /// Friction coefficient (combined by multiplication).
    pub friction: f64,
}

/// `[object]`: material and size distribution of manipulated objects.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectConfig {
    /// Mass (kg).
    pub mass_kg: f64,
    /// Friction coefficient (combined by multiplication).
    pub friction: f64,
    /// Restitution.
    pub restitution: f64,
    /// Smallest cuboid edge (m).
    pub min_edge_m: f64,
    /// Largest cuboid edge (m).
    pub max_edge_m: f64,
}

/// `[physics]`: the physics engine.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhysicsConfig {
    /// Time step (s).
    pub dt_s: f64,
    /// Gravity magnitude (m/s²), along −z.
    pub gravity_mps2: f64,
    /// Solver iterations per step.
    pub solver_iterations: usize,
    /// Default settle time after a reset (s).
    pub settle_s: f64,
    /// Object speed above which an execution is reported as failed (m/s).
    pub max_object_speed_mps: f64,
}

/// `[robot]`: the robot model and its palms.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    /// URDF file; empty for the bundled one.
    pub urdf_path: String,
    /// Palm (gel) friction coefficient.
    pub palm_friction: f64,
    /// Palm–object normal force above which contact counts as held (N).
    pub contact_force_threshold_n: f64,
    /// Right arm home configuration (rad, URDF chain order).
    pub home_right: [f64; 7],
    /// Left arm home configuration (rad, URDF chain order).
    pub home_left: [f64; 7],
}

/// One camera view around the target.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraView {
    /// Yaw of the view (deg), pybullet convention: viewing direction
    /// d = (−cos p·sin y, cos p·cos y, sin p); the camera sits at target − distance·d.
    pub yaw_deg: f64,
    /// Pitch of the view (deg); negative looks down.
    pub pitch_deg: f64,
}

/// `[camera]`: the simulated RGB-D cameras.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraConfig {
    /// Image width (px).
    pub width_px: usize,
    /// Image height (px).
    pub height_px: usize,
    /// Vertical field of view (deg).
    pub vfov_deg: f64,
    /// Point every camera looks at (m).
    pub target_m: [f64; 3],
    /// Distance of each camera from the target (m).
    pub distance_m: f64,
    /// Depth beyond which nothing is seen (m).
    pub depth_max_m: f64,
    /// Whether depth noise is added.
    pub noise: bool,
    /// Constant part of the depth noise sigma (m).
    pub noise_base_m: f64,
    /// Quadratic part of the depth noise sigma (1/m).
    pub noise_quad_per_m2: f64,
    /// Points of the downsampled cloud.
    pub downsample_points: usize,
    /// Seed of the depth noise.
    pub seed: u64,
    /// The views.
    pub views: Vec<CameraView>,
}

impl Config {
    /// Checks every value against its allowed range, section by section; the error names the
    /// key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.ipc.validate()?;
        self.table.validate()?;
        self.object.validate()?;
        self.physics.validate()?;
        self.robot.validate()?;
        self.camera.validate()?;
        self.registration.validate()?;
        self.sampler.validate()?;
        self.sampler.learned.validate()?;
        self.skills.validate()?;
        self.regions.validate()?;
        self.planner.validate()
    }

    /// Port limits for every channel.
    pub fn port_limits(&self) -> PortLimits {
        PortLimits {
            max_publishers: self.ipc.max_publishers,
            max_subscribers: self.ipc.max_subscribers,
            subscriber_buffer: self.ipc.subscriber_buffer,
            max_nodes: self.ipc.max_nodes,
        }
    }

    /// The request deadline.
    pub fn request_timeout(&self) -> std::time::Duration {
        std::time::Duration::from_secs_f64(self.ipc.request_timeout_s)
    }
}

impl IpcConfig {
    /// Checks every value of `[ipc]` against its allowed range; the error names the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let p = &self.service_prefix;
        let well_formed = p.split('/').all(|part| {
            !part.is_empty()
                && part
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || "_-".contains(c))
        });
        if p.is_empty() || p.len() > MAX_PREFIX_LEN || !well_formed {
            return Err(ConfigError::Range {
                key: "ipc.service_prefix".into(),
                value: format!("{p:?}"),
                allowed: format!(
                    "1 to {MAX_PREFIX_LEN} characters: letters, digits, '_', '-', and '/' between non-empty parts"
                ),
            });
        }
        range("ipc.max_publishers", self.max_publishers, 1, 64)?;
        range("ipc.max_subscribers", self.max_subscribers, 1, 64)?;
        range("ipc.subscriber_buffer", self.subscriber_buffer, 1, 1024)?;
        range("ipc.max_nodes", self.max_nodes, 2, 256)?;
        positive("ipc.request_timeout_s", self.request_timeout_s, 3600.0)?;
        range("ipc.max_cloud_points", self.max_cloud_points, 16, 1 << 20)?;
        Ok(())
    }
}

impl TableConfig {
    /// Checks every value of `[table]` against its allowed range; the error names the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        finite("table.center_xy_m", &self.center_xy_m)?;
        positive("table.size_xy_m[0]", self.size_xy_m[0], 10.0)?;
        positive("table.size_xy_m[1]", self.size_xy_m[1], 10.0)?;
        positive("table.thickness_m", self.thickness_m, 1.0)?;
        range("table.friction", self.friction, 0.0, 5.0)?;
        Ok(())
    }
}

impl ObjectConfig {
    /// Checks every value of `[object]` against its allowed range; the error names the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("object.mass_kg", self.mass_kg, 100.0)?;
        range("object.friction", self.friction, 0.0, 5.0)?;
        range("object.restitution", self.restitution, 0.0, 1.0)?;
        positive("object.min_edge_m", self.min_edge_m, 0.3)?;
        positive("object.max_edge_m", self.max_edge_m, 0.3)?;
        if self.min_edge_m > self.max_edge_m {
            return Err(ConfigError::Range {
                key: "object.min_edge_m".into(),
                value: self.min_edge_m.to_string(),
                allowed: format!("allowed (0, object.max_edge_m = {}]", self.max_edge_m),
            });
        }
        Ok(())
    }
}

impl PhysicsConfig {
    /// Checks every value of `[physics]` against its allowed range; the error names the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        range("physics.dt_s", self.dt_s, 1e-4, 0.05)?;
        range("physics.gravity_mps2", self.gravity_mps2, 0.0, 100.0)?;
        range("physics.solver_iterations", self.solver_iterations, 1, 100)?;
        range("physics.settle_s", self.settle_s, 0.0, 10.0)?;
        positive(
            "physics.max_object_speed_mps",
            self.max_object_speed_mps,
            100.0,
        )?;
        Ok(())
    }
}

impl RobotConfig {
    /// Checks every value of `[robot]` against its allowed range; the error names the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        range("robot.palm_friction", self.palm_friction, 0.0, 5.0)?;
        range(
            "robot.contact_force_threshold_n",
            self.contact_force_threshold_n,
            0.0,
            1000.0,
        )?;
        finite("robot.home_right", &self.home_right)?;
        finite("robot.home_left", &self.home_left)?;
        Ok(())
    }
}

impl CameraConfig {
    /// Checks every value of `[camera]` against its allowed range; the error names the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        range("camera.width_px", self.width_px, 8, 4096)?;
        range("camera.height_px", self.height_px, 8, 4096)?;
        range("camera.vfov_deg", self.vfov_deg, 1.0, 170.0)?;
        finite("camera.target_m", &self.target_m)?;
        positive("camera.distance_m", self.distance_m, 10.0)?;
        positive("camera.depth_max_m", self.depth_max_m, 20.0)?;
        range("camera.noise_base_m", self.noise_base_m, 0.0, 0.1)?;
        range("camera.noise_quad_per_m2", self.noise_quad_per_m2, 0.0, 0.1)?;
        range(
            "camera.downsample_points",
            self.downsample_points,
            1,
            crate::messages::MAX_MODEL_POINTS,
        )?;
        range("camera.views (count)", self.views.len(), 1, 16)?;
        for v in &self.views {
            finite("camera.views.yaw_deg", &[v.yaw_deg])?;
            range("camera.views.pitch_deg", v.pitch_deg, -89.9, 89.9)?;
        }
        Ok(())
    }
}

impl SamplerConfig {
    /// Checks every value; the error names the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        range("sampler.workers (count)", self.workers.len(), 0, 64)?;
        positive("sampler.ransac_threshold_m", self.ransac_threshold_m, 1.0)?;
        range(
            "sampler.ransac_iterations",
            self.ransac_iterations,
            1,
            100_000,
        )?;
        range(
            "sampler.min_face_points",
            self.min_face_points,
            3,
            MAX_MODEL_POINTS,
        )?;
        range("sampler.max_faces", self.max_faces, 1, 64)?;
        range("sampler.normal_neighbours", self.normal_neighbours, 3, 64)?;
        positive("sampler.normal_min_cos", self.normal_min_cos, 1.0)?;
        range("sampler.mask_points", self.mask_points, 1, MAX_MODEL_POINTS)?;
        positive("sampler.clearance_m", self.clearance_m, 0.5)?;
        range("sampler.tries", self.tries, 1, 100_000)?;
        positive("sampler.pull_max_travel_m", self.pull_max_travel_m, 2.0)?;
        positive(
            "sampler.pull_max_yaw_deg",
            self.pull_max_yaw_deg.deg(),
            180.0,
        )?;
        if !(0.0..=1.0).contains(&self.pull_to_grasp_share) {
            return Err(ConfigError::Range {
                key: "sampler.pull_to_grasp_share".into(),
                value: self.pull_to_grasp_share.to_string(),
                allowed: "allowed [0, 1]".into(),
            });
        }
        positive("sampler.push_max_yaw_rad", self.push_max_yaw_rad, 3.2)?;
        positive(
            "sampler.grasp_max_tilt_deg",
            self.grasp_max_tilt_deg.deg(),
            90.0,
        )?;
        let [lo, hi] = self.push_length_m;
        finite("sampler.push_length_m", &[lo, hi])?;
        if !(lo > 0.0 && lo <= hi && hi <= 2.0) {
            return Err(ConfigError::Range {
                key: "sampler.push_length_m".into(),
                value: format!("[{lo}, {hi}]"),
                allowed: "0 < lo <= hi <= 2 m".into(),
            });
        }
        Ok(())
    }
}

impl RegistrationConfig {
    /// Checks every value of `[registration]` against its allowed range; the error names the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        range("registration.workers", self.workers, 0, 64)?;
        range(
            "registration.icp_max_iterations",
            self.icp_max_iterations,
            1,
            10_000,
        )?;
        positive("registration.icp_tolerance_m", self.icp_tolerance_m, 1.0)?;
        positive(
            "registration.fitness_tolerance_m",
            self.fitness_tolerance_m,
            1.0,
        )?;
        if let Some(d) = self.icp_max_correspondence_m {
            positive("registration.icp_max_correspondence_m", d, 1.0)?;
        }
        Ok(())
    }
}

impl PlannerConfig {
    /// Checks every value of `[planner]` against its allowed range; the error names the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("planner.budget_s", self.budget_s, 86_400.0)?;
        range("planner.max_samples", self.max_samples, 1, 100_000_000)?;
        range(
            "planner.candidates_per_job",
            self.candidates_per_job,
            1,
            1024,
        )?;
        positive("planner.goal_pos_tol_m", self.goal_pos_tol_m, 10.0)?;
        positive("planner.goal_ori_tol_deg", self.goal_ori_tol_deg, 180.0)?;
        range("planner.job_deadline_s", self.job_deadline_s, 0.05, 3600.0)?;
        range("planner.worker_wait_s", self.worker_wait_s, 0.01, 3600.0)?;
        range(
            "planner.worker_timeout_s",
            self.worker_timeout_s,
            0.05,
            3600.0,
        )?;
        range("planner.job_attempts", self.job_attempts, 1, 16)?;
        range(
            "planner.barren_after_failed_jobs",
            self.barren_after_failed_jobs,
            1,
            1_000_000,
        )?;
        range("planner.check_threads", self.check_threads, 0, 256)?;
        Ok(())
    }
}
