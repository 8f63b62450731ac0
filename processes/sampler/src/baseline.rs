//! What the two baselines share: the face search on the cloud, the palm boxes, the retry loop
//! over draws, and the skills' geometry (`pull_push`, `grasp`). Where they differ — which point,
//! which face, which subgoal — a [`Rules`] implementation decides ([`crate::Uniform`],
//! [`crate::Heuristic`]).

use nalgebra::{Isometry3, Point3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use robot::{PalmBox, RobotModel};
use shared_types::messages::{Candidate, MAX_MODEL_POINTS, Point3f, SkillKind};

use crate::candidate::Draw;
use crate::grasp::{ContactFrame, MaskChoice};
use crate::job::{SampleError, SampleJob};
use crate::object_faces::{Face, ObjectFaces};
use crate::options::SamplerOptions;
use crate::palm_box::PalmBoxes;

/// The decisions in which the baselines differ, called by the shared skill geometry in a fixed
/// order (so a seed gives the same candidates).
pub(crate) trait Rules {
    /// Pull: where on the top face the palm goes.
    fn pull_contact(&self, faces: &ObjectFaces, top: &Face, rng: &mut ChaCha8Rng) -> Point3<f64>;

    /// Pull: the subgoal for an object of centroid `c`.
    fn pull_subgoal(
        &self,
        options: &SamplerOptions,
        c: &Point3<f64>,
        rng: &mut ChaCha8Rng,
    ) -> Isometry3<f64>;

    /// Push: the palm on side `face` (`None`: draw again).
    fn push_palm(
        &self,
        options: &SamplerOptions,
        faces: &ObjectFaces,
        face: &Face,
        boxed: &PalmBox,
        rng: &mut ChaCha8Rng,
    ) -> Option<Isometry3<f64>>;

    /// Push: the subgoal of a push along `-normal` by `skill`'s arm.
    fn push_subgoal(
        &self,
        options: &SamplerOptions,
        skill: SkillKind,
        c: &Point3<f64>,
        normal: &Vector3<f64>,
        rng: &mut ChaCha8Rng,
    ) -> Isometry3<f64>;

    /// Grasp: the antipodal pair of this draw (`best`: the pair across the wanted axis).
    fn grasp_pair<'a>(
        &self,
        pairs: &[(&'a Face, &'a Face)],
        best: Option<(&'a Face, &'a Face)>,
        rng: &mut ChaCha8Rng,
    ) -> (&'a Face, &'a Face);

    /// Grasp: whether the mask side is the face away from the robot (for the object `faces`
    /// shows).
    fn grasp_far(&self, faces: &ObjectFaces, rng: &mut ChaCha8Rng) -> bool;

    /// Grasp: the mask side for palms on faces of normal ±`axis`.
    fn grasp_mask<'a>(
        &self,
        faces: &'a ObjectFaces,
        axis: &Vector3<f64>,
        away: &Vector3<f64>,
        far: bool,
        rng: &mut ChaCha8Rng,
    ) -> Option<MaskChoice<'a>>;

    /// Grasp: the fingers' angle from straight down towards `away` (rad; negative tilts them
    /// back towards the robot), for a grasp that turns the far face down (`far`) or the near one.
    fn grasp_fingers_angle(&self, options: &SamplerOptions, far: bool, rng: &mut ChaCha8Rng)
    -> f64;

    /// Grasp: the cloud points of the mask.
    fn grasp_mask_points(
        &self,
        options: &SamplerOptions,
        faces: &ObjectFaces,
        choice: &MaskChoice,
    ) -> Vec<usize>;

    /// Grasp: the contact's shift from the reference contact (along `away`, up).
    fn grasp_shift(
        &self,
        frame: &ContactFrame,
        palms: &PalmBoxes,
        options: &SamplerOptions,
        t: &Isometry3<f64>,
        rng: &mut ChaCha8Rng,
    ) -> Option<(f64, f64)>;
}

/// The shared part of a baseline sampler: the robot's palm boxes and the tunables.
#[derive(Debug, Clone)]
pub struct Baseline {
    pub(crate) palms: PalmBoxes,
    /// Tunables.
    pub options: SamplerOptions,
}

impl Baseline {
    /// The shared part for the palms of `model`.
    pub fn new(model: &RobotModel, options: SamplerOptions) -> Result<Baseline, SampleError> {
        Ok(Baseline {
            palms: PalmBoxes::of(model).ok_or(SampleError::NoPalm)?,
            options,
        })
    }

    /// Up to `job.n_candidates` candidates by `rules`, each passing [`Candidate::validate`] with
    /// its palms clear of the table at the start (and at the goal where the subgoal is known).
    /// Fewer come back when draws run out of tries; an error when none does.
    pub(crate) fn sample<R: Rules>(
        &self,
        rules: &R,
        job: &SampleJob,
    ) -> Result<Vec<Candidate>, SampleError> {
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
            match self.draw(rules, job, &faces, &mut rng) {
                Ok(draw) => out.push(draw.to_candidate(n_points)),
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
    fn draw<R: Rules>(
        &self,
        rules: &R,
        job: &SampleJob,
        faces: &ObjectFaces,
        rng: &mut ChaCha8Rng,
    ) -> Result<Draw, SampleError> {
        match job.skill {
            SkillKind::PullRight | SkillKind::PullLeft => {
                self.pull(rules, job.skill, faces, job.transform_to_go, rng)
            }
            SkillKind::PushRight | SkillKind::PushLeft => {
                self.push(rules, job.skill, faces, job.transform_to_go, rng)
            }
            SkillKind::Grasp => self.grasp(rules, faces, job.transform_to_go, rng),
        }
    }
}
