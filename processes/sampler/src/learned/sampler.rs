//! The learned sampler: its models, and a job's draws decoded in batches, refilled until enough
//! candidates clear the table.

use model::{GivenSubgoal, LatentMode, SubgoalMode};
use nalgebra::{Isometry3, Point3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use robot::RobotModel;
use shared_types::config::SamplerConfig;
use shared_types::messages::{Candidate, MAX_MODEL_POINTS, Point3f, SamplerKind, SkillKind};

use super::error::LearnedError;
use super::job_timing::{JobStage, JobTiming};
use super::learned_model::LearnedModel;
use super::pose::pose7;
use super::proposal::{Proposal, Proposer};
use super::{grasp, mirror, single};
use crate::candidate_sampler::CandidateSampler;
use crate::context::SamplerContext;
use crate::geometry::{FaceOptions, ObjectFaces, PalmBoxes};
use crate::job::{SampleError, SampleJob};

/// Batches of draws after the first that refill candidates dropped for table clearance.
pub const REFILL_ROUNDS: usize = 3;

/// Draws per missing candidate in a refill batch (most draws fail the table clearance on low
/// objects, whose palms have little room).
pub const REFILL_DRAWS: usize = 4;

/// Seeds the face segmentation's stream apart from the latent draws'.
const FACE_STREAM: u64 = 0x6661_6365;

/// Height below which a point counts as on the table after T (m): the datasets' mask rule.
const MASK_HEIGHT_M: f64 = 0.01;

/// The learned sampler: a model per skill family and the palm boxes. A skill without a model
/// is refused ([`SampleError::NoModel`]); `sampler::new_sampler` hands such skills to the
/// configured fallback baseline.
#[derive(Debug)]
pub struct Learned {
    grasp: Option<LearnedModel>,
    pull: Option<LearnedModel>,
    push: Option<LearnedModel>,
    palms: PalmBoxes,
    clearance_m: f64,
    top_k: usize,
    agreement_draws: usize,
    /// The face segmentation grasp palms and masks are snapped with (`None`: kept as drawn).
    snap: Option<FaceOptions>,
}

/// A job's cloud as the model sees it: in the right arm's world (a left-arm job's mirrored).
struct SeenCloud {
    /// Whether it is mirrored.
    mirrored: bool,
    /// The points.
    seen: Vec<Point3<f64>>,
    /// The same, as the model takes them.
    points: Vec<[f32; 3]>,
    /// The transformation to go, in the same world.
    to_go: Option<Isometry3<f64>>,
}

impl Learned {
    /// Loads the models `config.learned` names for clouds of `context.cloud_points`, for the
    /// palms of `robot`; refuses a model that does not fit.
    pub fn new(
        robot: &RobotModel,
        config: &SamplerConfig,
        context: SamplerContext,
    ) -> Result<Learned, LearnedError> {
        let l = &config.learned;
        let load = |key: &'static str, skill: SkillKind| {
            l.stem(skill)
                .map(|s| LearnedModel::load(key, &s, context.cloud_points))
                .transpose()
        };
        let grasp = load("grasp", SkillKind::Grasp)?;
        let pull = load("pull", SkillKind::PullRight)?;
        let push = load("push", SkillKind::PushRight)?;
        if grasp.is_none() && pull.is_none() && push.is_none() {
            return Err(LearnedError::NoModel);
        }
        Ok(Learned {
            grasp,
            pull,
            push,
            palms: PalmBoxes::of(robot).ok_or(LearnedError::NoPalm)?,
            clearance_m: config.clearance_m,
            top_k: l.top_k,
            agreement_draws: l.agreement_draws,
            snap: l.snap_to_faces.then(|| FaceOptions::of(config)),
        })
    }

    /// The loaded model serving `skill`.
    pub fn model(&self, skill: SkillKind) -> Option<&LearnedModel> {
        match skill {
            SkillKind::Grasp => self.grasp.as_ref(),
            SkillKind::PullRight | SkillKind::PullLeft => self.pull.as_ref(),
            SkillKind::PushRight | SkillKind::PushLeft => self.push.as_ref(),
        }
    }

    /// [`CandidateSampler::sample`] and where its time went (also when it gave none).
    pub fn sample_timed(
        &self,
        job: &SampleJob,
    ) -> (Result<Vec<Candidate>, SampleError>, JobTiming) {
        let mut timing = JobTiming::default();
        let out = self.sample_into(job, &mut timing);
        (out, timing)
    }

    fn sample_into(
        &self,
        job: &SampleJob,
        timing: &mut JobTiming,
    ) -> Result<Vec<Candidate>, SampleError> {
        let model = self.model(job.skill).ok_or(SampleError::NoModel {
            skill: job.skill.name(),
            key: job.skill.family(),
        })?;
        let cloud = seen_cloud(job, model.cvae.config().num_points)?;
        let mut rng = ChaCha8Rng::seed_from_u64(job.seed);
        let mut out: Vec<Candidate> = Vec::with_capacity(job.n_candidates);
        // The cloud's faces, once per job, for snapping grasp palms and masks onto them (its own
        // stream: the draws do not depend on whether they are snapped).
        let faces = match (self.snap, job.skill) {
            (Some(options), SkillKind::Grasp) => {
                let started = timing.stages.start(JobStage::Faces);
                let faces = ObjectFaces::new(
                    cloud.seen.clone(),
                    &options,
                    &mut ChaCha8Rng::seed_from_u64(job.seed ^ FACE_STREAM),
                );
                timing.stages.stop(started);
                faces
            }
            _ => None,
        };
        let selects = cloud.to_go.is_some() && model.cvae.config().latent == LatentMode::Joint;
        for round in 0..=REFILL_ROUNDS {
            let missing = job.n_candidates - out.len();
            if missing == 0 {
                break;
            }
            let per = if round == 0 { 1 } else { REFILL_DRAWS };
            let draws = missing * per * if selects { self.agreement_draws } else { 1 };
            let mut proposals = self.propose(
                model,
                job.skill,
                (&cloud, faces.as_ref()),
                draws,
                &mut rng,
                timing,
            )?;
            if selects {
                let started = timing.stages.start(JobStage::TopK);
                proposals.sort_by(|a, b| a.disagreement.total_cmp(&b.disagreement));
                timing.stages.stop(started);
            }
            let started = timing.stages.start(JobStage::Palms);
            let kept = proposals.into_iter().take(missing);
            out.extend(kept.map(|p| candidate(p, cloud.mirrored, job.cloud.len())));
            timing.stages.stop(started);
        }
        if out.is_empty() {
            return Err(SampleError::NoClearance {
                skill: job.skill.name(),
                tries: timing.draws,
            });
        }
        Ok(out)
    }

    /// Decodes `draws` latents and keeps the draws whose palms clear the table.
    fn propose(
        &self,
        model: &LearnedModel,
        skill: SkillKind,
        (cloud, faces): (&SeenCloud, Option<&ObjectFaces>),
        draws: usize,
        rng: &mut ChaCha8Rng,
        timing: &mut JobTiming,
    ) -> Result<Vec<Proposal>, SampleError> {
        let cvae = &model.cvae;
        let config = cvae.config();
        let (seen, to_go) = (&cloud.seen, cloud.to_go);
        let latents = cvae.prior_latents(draws, rng);
        let on_table: Option<Vec<bool>> =
            to_go.map(|t| seen.iter().map(|p| (t * p).z < MASK_HEIGHT_M).collect());
        let given = match (to_go, config.latent, config.subgoal, &on_table) {
            (Some(t), LatentMode::Conditional, SubgoalMode::DirectT, _) => {
                Some(GivenSubgoal::Transform(pose7(&t)))
            }
            (Some(_), LatentMode::Conditional, SubgoalMode::Mask, Some(mask)) => {
                Some(GivenSubgoal::Mask(mask))
            }
            _ => None,
        };
        let (inference, t) = cvae
            .infer_timed(&cloud.points, &latents, given)
            .map_err(|e| SampleError::Model(e.to_string()))?;
        timing.stages.add(JobStage::Graph, t.graph);
        timing.stages.add(JobStage::Decoder, t.decoder);
        timing.draws += draws;
        let centroid = inference.centroid;
        let proposer = Proposer {
            palms: &self.palms,
            clearance_m: self.clearance_m,
            top_k: self.top_k,
            seen,
            faces,
            centroid,
            c: Point3::new(
                f64::from(centroid[0]),
                f64::from(centroid[1]),
                f64::from(centroid[2]),
            ),
            top_z: seen.iter().map(|p| p.z).fold(f64::NEG_INFINITY, f64::max),
            to_go,
            on_table: on_table.as_deref(),
            length_scale_m: config.length_scale_m,
        };
        let mut out = Vec::with_capacity(draws);
        for d in &inference.draws {
            out.extend(match skill {
                SkillKind::Grasp => grasp::proposal(&proposer, d, timing),
                _ => single::proposal(&proposer, d, skill, timing),
            });
        }
        Ok(out)
    }
}

/// The job's cloud in the right arm's world, checked against the model's point count.
fn seen_cloud(job: &SampleJob, wanted: usize) -> Result<SeenCloud, SampleError> {
    let n = job.cloud.len();
    if n != wanted || n > MAX_MODEL_POINTS {
        return Err(SampleError::BadCloud(format!(
            "{n} points, the {} model takes {wanted}",
            job.skill.family()
        )));
    }
    if !job.cloud.iter().all(Point3f::is_finite) {
        return Err(SampleError::BadCloud("a point is not finite".into()));
    }
    let mirrored = job.skill.is_left();
    let world: Vec<Point3<f64>> = job.cloud.iter().map(Point3::from).collect();
    let seen: Vec<Point3<f64>> = if mirrored {
        world.iter().map(mirror::point).collect()
    } else {
        world
    };
    let points: Vec<[f32; 3]> = seen
        .iter()
        .map(|p| [p.x as f32, p.y as f32, p.z as f32])
        .collect();
    let to_go = job
        .transform_to_go
        .map(|t| if mirrored { mirror::transform(&t) } else { t });
    Ok(SeenCloud {
        mirrored,
        seen,
        points,
        to_go,
    })
}

/// The wire form of a proposal for a cloud of `n` points, mirrored back to the left arm when
/// the job's cloud was mirrored.
fn candidate(p: Proposal, mirrored: bool, n: usize) -> Candidate {
    let mut draw = p.draw;
    if mirrored {
        draw = crate::candidate::Draw {
            palm_right: None,
            palm_left: draw.palm_right.map(|q| mirror::palm(&q)),
            transform: draw.transform.map(|t| mirror::transform(&t)),
            ..draw
        };
    }
    draw.to_candidate(n)
}

impl CandidateSampler for Learned {
    fn kind(&self) -> SamplerKind {
        SamplerKind::Learned
    }

    fn sample(&self, job: &SampleJob) -> Result<Vec<Candidate>, SampleError> {
        self.sample_timed(job).0
    }
}
