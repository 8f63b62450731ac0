//! The sampler: a job (cloud, skill, count, seed) in, validated candidates out.

use nalgebra::{Isometry3, Point3};
use robot::RobotModel;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use shared_types::config::SamplerConfig;
use shared_types::messages::{Candidate, MAX_MODEL_POINTS, Point3f, SamplerFlavour, SkillKind};
use thiserror::Error;

use crate::candidate::Draw;
use crate::object_faces::{FaceOptions, ObjectFaces};
use crate::palm_box::PalmBoxes;

/// Which baseline a worker runs (DESIGN §11).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SamplerKind {
    /// Uniform draws over the cloud's faces and the workspace.
    Uniform,
    /// RANSAC faces, antipodal pairs, palms snapped onto the cloud, short subgoals.
    Heuristic,
}

impl SamplerKind {
    /// Both kinds.
    pub const ALL: [SamplerKind; 2] = [SamplerKind::Uniform, SamplerKind::Heuristic];

    /// The flavour code announced in the worker's hello.
    pub fn flavour(self) -> SamplerFlavour {
        match self {
            SamplerKind::Uniform => SamplerFlavour::Uniform,
            SamplerKind::Heuristic => SamplerFlavour::Heuristic,
        }
    }

    /// The name used on command lines and in config (`uniform`, `heuristic`).
    pub fn name(self) -> &'static str {
        self.flavour().name()
    }

    /// Parses a name.
    pub fn from_name(name: &str) -> Option<SamplerKind> {
        SamplerKind::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// Tunables of the samplers; [`SamplerOptions::from_config`] takes the configured ones.
#[derive(Debug, Clone, Copy, PartialEq)]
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
    /// Pull subgoal region: centroid x range (m) (DESIGN §5).
    pub pull_x_m: (f64, f64),
    /// Pull subgoal region: centroid y range (m).
    pub pull_y_m: (f64, f64),
    /// Right-arm push subgoal region: centroid x range (m) (left arm: the same).
    pub push_x_m: (f64, f64),
    /// Right-arm push subgoal region: centroid y range (m) (left arm: mirrored in y).
    pub push_y_m: (f64, f64),
    /// Heuristic pull: largest centroid travel (m).
    pub pull_max_travel_m: f64,
    /// Heuristic pull: largest yaw change (rad).
    pub pull_max_yaw_rad: f64,
    /// Heuristic push: arc length range (m).
    pub push_length_m: (f64, f64),
    /// Heuristic push: largest yaw change (rad).
    pub push_max_yaw_rad: f64,
    /// Turning radius of the push's Dubins path (m); heuristic arcs turn no tighter.
    pub dubins_radius_m: f64,
    /// Heuristic grasp: largest tilt of the fingers below horizontal (rad); beyond about 10°
    /// the arms' elbows and wrists run into the body and their limits during the turn.
    pub grasp_max_tilt_rad: f64,
}

impl Default for SamplerOptions {
    fn default() -> Self {
        SamplerOptions {
            ransac_threshold_m: 0.005,
            ransac_iterations: 200,
            min_face_points: 5,
            max_faces: 8,
            normal_neighbours: 8,
            normal_min_cos: 0.85,
            mask_points: 15,
            clearance_m: 0.006,
            tries: 64,
            pull_x_m: (0.2, 0.55),
            pull_y_m: (-0.4, 0.4),
            push_x_m: (0.2, 0.4),
            push_y_m: (-0.4, 0.0),
            pull_max_travel_m: 0.15,
            pull_max_yaw_rad: std::f64::consts::FRAC_PI_2,
            push_length_m: (0.03, 0.15),
            push_max_yaw_rad: 0.5,
            dubins_radius_m: 0.125,
            grasp_max_tilt_rad: 10f64.to_radians(),
        }
    }
}

impl SamplerOptions {
    /// The defaults with the configured RANSAC threshold and mask size.
    pub fn from_config(config: &SamplerConfig) -> SamplerOptions {
        SamplerOptions {
            ransac_threshold_m: config.ransac_threshold_m,
            mask_points: config.mask_points,
            ..SamplerOptions::default()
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

/// One sampling job, as the library sees it.
#[derive(Debug, Clone, Copy)]
pub struct SampleJob<'a> {
    /// The skill.
    pub skill: SkillKind,
    /// The object cloud (world frame).
    pub cloud: &'a [Point3f],
    /// Candidates wanted.
    pub n_candidates: usize,
    /// On the skeleton's last step: the transformation still to go (then only palms are
    /// sampled and every candidate carries it).
    pub transform_to_go: Option<Isometry3<f64>>,
    /// Seed: the same job and seed give the same candidates.
    pub seed: u64,
}

/// Why a job gave no candidates.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SampleError {
    /// The cloud is empty, too large, or holds a non-finite point.
    #[error("bad cloud: {0}")]
    BadCloud(String),
    /// The cloud shows no face the skill needs.
    #[error("{skill}: the cloud shows no {what}")]
    NoFace {
        /// The skill's name.
        skill: &'static str,
        /// What is missing.
        what: &'static str,
    },
    /// No draw kept the palms clear of the table.
    #[error("{skill}: no palm pose clears the table in {tries} draws")]
    NoClearance {
        /// The skill's name.
        skill: &'static str,
        /// Draws made.
        tries: usize,
    },
    /// The robot model has no box palms.
    #[error("the robot model has no box palm on an arm")]
    NoPalm,
}

/// A baseline sampler of one kind for one robot's palms.
#[derive(Debug, Clone)]
pub struct Sampler {
    kind: SamplerKind,
    pub(crate) palms: PalmBoxes,
    /// Tunables.
    pub options: SamplerOptions,
}

impl Sampler {
    /// A sampler of `kind` for the palms of `model`.
    pub fn new(
        kind: SamplerKind,
        model: &RobotModel,
        options: SamplerOptions,
    ) -> Result<Sampler, SampleError> {
        Ok(Sampler {
            kind,
            palms: PalmBoxes::of(model).ok_or(SampleError::NoPalm)?,
            options,
        })
    }

    /// Its kind.
    pub fn kind(&self) -> SamplerKind {
        self.kind
    }

    /// Up to `job.n_candidates` candidates, each passing [`Candidate::validate`] with its palms
    /// clear of the table at the start (and at the goal where the subgoal is known). Fewer come
    /// back when draws run out of tries; an error when none does.
    pub fn sample(&self, job: &SampleJob) -> Result<Vec<Candidate>, SampleError> {
        let n_points = job.cloud.len();
        if n_points == 0 || n_points > MAX_MODEL_POINTS {
            return Err(SampleError::BadCloud(format!(
                "{n_points} points, allowed 1..={MAX_MODEL_POINTS}"
            )));
        }
        if !job.cloud.iter().all(Point3f::is_finite) {
            return Err(SampleError::BadCloud("a point is not finite".into()));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(job.seed);
        let points: Vec<Point3<f64>> = job
            .cloud
            .iter()
            .map(|p| Point3::new(p.x as f64, p.y as f64, p.z as f64))
            .collect();
        let faces = ObjectFaces::new(points, &self.options.face_options(), &mut rng)
            .ok_or_else(|| SampleError::BadCloud("empty".into()))?;
        let mut out = Vec::with_capacity(job.n_candidates);
        let mut last_err = None;
        for _ in 0..job.n_candidates {
            match self.draw(job, &faces, &mut rng) {
                Ok(draw) => out.push(draw.to_candidate(job.skill, n_points)),
                Err(e @ SampleError::NoFace { .. }) => return Err(e),
                Err(e) => last_err = Some(e),
            }
        }
        match (out.is_empty(), last_err) {
            (true, Some(e)) => Err(e),
            _ => Ok(out),
        }
    }

    /// One candidate's draw, retried until its palms clear the table.
    fn draw(
        &self,
        job: &SampleJob,
        faces: &ObjectFaces,
        rng: &mut ChaCha8Rng,
    ) -> Result<Draw, SampleError> {
        match job.skill {
            SkillKind::PullRight | SkillKind::PullLeft => {
                self.pull(job.skill, faces, job.transform_to_go, rng)
            }
            SkillKind::PushRight | SkillKind::PushLeft => {
                self.push(job.skill, faces, job.transform_to_go, rng)
            }
            SkillKind::Grasp => self.grasp(faces, job.transform_to_go, rng),
        }
    }
}
