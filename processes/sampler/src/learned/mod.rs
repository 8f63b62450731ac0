//! The learned sampler (`docs/architecture.md` §8): the `model` crate's CVAE decoders, one model
//! per skill family from `[sampler.learned]`.
//!
//! Per job: the cloud's graph and features once, the job's latent draws as one batch
//! ([`model::Cvae::infer_timed`]); a grasp candidate's mask is the top-k mask logits of a draw
//! (registration makes T, as for the baselines) or, for a `direct_t` model, the draw's T itself;
//! the palms are the proposals of the points ranked best for each palm. Pull and push carry the
//! draw's T projected onto SE(2) about the centroid and one palm. The left arm's pull and push
//! mirror the cloud in y, run the right arm's model and mirror its palm and T back.
//!
//! On a skeleton's last step T is the transformation to go. A `conditional` model's palm decoder
//! takes the subgoal as input, so it is fed that T (a `direct_t` model) or the points T puts on
//! the table (a `mask` model): palms proposed for that very T. A `joint` model's palms come with
//! their own subgoal, so `agreement_draws` draws per wanted candidate are made and those whose
//! subgoal agrees best with T are kept (mask: the share of the top-k points T puts on the table;
//! direct T: position error over the model's length unit plus the angle). An `independent`
//! model's palms ignore the subgoal: its draws are taken as they come.
//!
//! A grasp's palms are put flat onto a pair of the cloud's segmented side faces
//! (`snap_to_faces`), levelled, and must face each other; the mask is snapped onto a face the
//! grasp can turn down. Every candidate keeps the palm boxes clear of the table at the start and at the goal (T, or for a mask the face-down
//! estimate the baselines use), a grasp's palms turned about its axis if need be; draws that do
//! not are dropped and refilled by at most [`REFILL_ROUNDS`] more batches. Skills without a
//! model go to the configured fallback baseline.

mod mirror;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use model::io::{Expect, LoadError, ModelInfo};
use model::{Cvae, Draw, GivenSubgoal, LatentMode, SubgoalMode};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use robot::{PalmBox, RobotModel};
use shared_types::Pose7;
use shared_types::config::Config;
use shared_types::messages::{Candidate, MAX_MODEL_POINTS, Point3f, SamplerKind, SkillKind};
use thiserror::Error;

use crate::candidate::Draw as CandidateDraw;
use crate::grasp::mask_transform_of;
use crate::job::{SampleError, SampleJob};
use crate::object_faces::{FaceOptions, ObjectFaces};
use crate::palm_box::{PalmBoxes, rise_to_clear};
use crate::pull_push::{CONTACT_EDGE_M, planar};
use crate::{CandidateSampler, SamplerOptions};

/// Batches of draws after the first that refill candidates dropped for table clearance.
pub const REFILL_ROUNDS: usize = 3;

/// Draws per missing candidate in a refill batch (most draws fail the table clearance on low
/// objects, whose palms have little room).
pub const REFILL_DRAWS: usize = 4;

/// Grasp palms on the cloud must face each other this closely (−cos of their normals; the
/// planner refuses below 0.9).
const ANTIPODAL_MIN_COS: f64 = 0.95;

/// Seeds the face segmentation's stream apart from the latent draws'.
const FACE_STREAM: u64 = 0x6661_6365;

/// Height below which a point counts as on the table after T (m): the datasets' mask rule.
const MASK_HEIGHT_M: f64 = 0.01;

/// The learned sampler's settings (`[sampler.learned]` and the camera's point count).
#[derive(Debug, Clone, PartialEq)]
pub struct LearnedOptions {
    /// Model stems (`NAME.safetensors` + `NAME.json`) of grasp, pull and push; `None`: none.
    pub grasp: Option<PathBuf>,
    /// Pull (trained on `pull_right`).
    pub pull: Option<PathBuf>,
    /// Push (trained on `push_right`).
    pub push: Option<PathBuf>,
    /// Points of a grasp mask.
    pub top_k: usize,
    /// Last step, joint model: draws per wanted candidate.
    pub agreement_draws: usize,
    /// Points per cloud the models must take (`camera.downsample_points`).
    pub num_points: usize,
    /// Grasp palms are put onto the cloud's side faces and the mask onto the one face holding
    /// most of its points.
    pub snap_to_faces: bool,
    /// The baseline serving the skills without a model (`None`: their jobs fail).
    pub fallback: Option<SamplerKind>,
}

impl Default for LearnedOptions {
    /// No models; the bundled configuration's draws.
    fn default() -> Self {
        LearnedOptions {
            grasp: None,
            pull: None,
            push: None,
            top_k: 15,
            agreement_draws: 4,
            num_points: 100,
            snap_to_faces: true,
            fallback: None,
        }
    }
}

impl LearnedOptions {
    /// The configured settings.
    pub fn from_config(config: &Config) -> LearnedOptions {
        let l = &config.sampler.learned;
        LearnedOptions {
            grasp: l.stem(SkillKind::Grasp),
            pull: l.stem(SkillKind::PullRight),
            push: l.stem(SkillKind::PushRight),
            top_k: l.top_k,
            agreement_draws: l.agreement_draws,
            num_points: config.camera.downsample_points,
            snap_to_faces: l.snap_to_faces,
            fallback: SamplerKind::from_name(&l.fallback).filter(|k| *k != SamplerKind::Learned),
        }
    }
}

/// Why the learned sampler cannot start: one line naming the config key, the file and what is
/// wrong with it.
#[derive(Debug, Error)]
pub enum LearnedError {
    /// A model file is missing, truncated, foreign, holds NaN, or does not fit the config.
    #[error("sampler.learned.{key}: {source}")]
    Load {
        /// The config key (`grasp`, `pull`, `push`).
        key: &'static str,
        /// The loader's one-line reason (it names the file).
        #[source]
        source: Box<LoadError>,
    },
    /// A model's subgoal representation cannot serve its skill.
    #[error("sampler.learned.{key}: {}: subgoal is {found}, a {key} model must predict T directly (direct_t)", path.display())]
    Subgoal {
        /// The config key.
        key: &'static str,
        /// The model's description.
        path: PathBuf,
        /// Its subgoal mode.
        found: &'static str,
    },
    /// No model is configured at all.
    #[error("sampler.learned: no model configured (set sampler.learned.grasp, .pull or .push)")]
    NoModel,
    /// The robot has no box palms.
    #[error("the robot model has no box palm on an arm")]
    NoPalm,
}

/// One loaded model.
#[derive(Debug)]
pub struct LearnedModel {
    /// The network.
    pub cvae: Cvae,
    /// Its description.
    pub info: ModelInfo,
    /// Where it was loaded from (stem).
    pub stem: PathBuf,
}

impl LearnedModel {
    /// Loads and checks the `key` model at `stem` for clouds of `num_points`.
    pub fn load(key: &'static str, stem: &Path, num_points: usize) -> Result<Self, LearnedError> {
        let expect = Expect {
            skill: Some(key.to_owned()),
            num_points: Some(num_points),
            ..Expect::default()
        };
        let (cvae, info) = model::io::load(stem, &expect).map_err(|source| LearnedError::Load {
            key,
            source: Box::new(source),
        })?;
        if key != "grasp" && info.config.subgoal != SubgoalMode::DirectT {
            return Err(LearnedError::Subgoal {
                key,
                path: model::io::paths(stem).1,
                found: "mask",
            });
        }
        Ok(LearnedModel {
            cvae,
            info,
            stem: stem.to_owned(),
        })
    }
}

/// Where the time of one job went.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct JobTiming {
    /// The cloud's once-per-batch part: features, kNN graph, the decoder's geometry projection.
    pub graph: Duration,
    /// The decoder over the batch of draws.
    pub decoder: Duration,
    /// The masks: top-k of each draw's mask logits, and the agreement of draws with a given T.
    pub top_k: Duration,
    /// The palms: best-ranked proposals, world poses, T projection, table clearance.
    pub palms: Duration,
    /// Latent draws decoded.
    pub draws: usize,
}

impl JobTiming {
    /// All of it.
    pub fn total(&self) -> Duration {
        self.graph + self.decoder + self.top_k + self.palms
    }
}

/// The learned sampler: a model per skill family and the palm boxes.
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
    /// Serves the skills without a model.
    fallback: Option<Fallback>,
}

/// The baseline serving a learned sampler's skills without a model.
#[derive(Debug)]
enum Fallback {
    Uniform(crate::Uniform),
    Heuristic(crate::Heuristic),
}

impl Fallback {
    fn sampler(&self) -> &dyn CandidateSampler {
        match self {
            Fallback::Uniform(s) => s,
            Fallback::Heuristic(s) => s,
        }
    }
}

/// One draw turned into skill parameters, before the wire form.
struct Proposal {
    draw: CandidateDraw,
    /// Lower is better: how far the draw's own subgoal is from a given T (0 without one).
    disagreement: f64,
}

/// A model pose (xyz + quaternion xyzw, f32) as an isometry.
fn iso(p: &model::Pose7) -> Isometry3<f64> {
    let v = p.map(f64::from);
    Isometry3::from_parts(
        Translation3::new(v[0], v[1], v[2]),
        UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(v[6], v[3], v[4], v[5])),
    )
}

/// An isometry as a model pose.
fn pose7(t: &Isometry3<f64>) -> model::Pose7 {
    let p = Pose7::from_isometry(t);
    let [x, y, z] = p.pos;
    let [qx, qy, qz, qw] = p.quat_xyzw;
    [x, y, z, qx, qy, qz, qw].map(|v| v as f32)
}

fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}

impl Learned {
    /// Loads the configured models for the palms of `robot`; refuses a model that does not fit.
    pub fn new(robot: &RobotModel, options: &SamplerOptions) -> Result<Learned, LearnedError> {
        let l = &options.learned;
        let load = |key: &'static str, stem: &Option<PathBuf>| {
            stem.as_deref()
                .map(|s| LearnedModel::load(key, s, l.num_points))
                .transpose()
        };
        let grasp = load("grasp", &l.grasp)?;
        let pull = load("pull", &l.pull)?;
        let push = load("push", &l.push)?;
        if grasp.is_none() && pull.is_none() && push.is_none() {
            return Err(LearnedError::NoModel);
        }
        let fallback = match l.fallback {
            Some(SamplerKind::Uniform) => Some(Fallback::Uniform(
                crate::Uniform::new(robot, options.clone()).map_err(|_| LearnedError::NoPalm)?,
            )),
            Some(SamplerKind::Heuristic) => Some(Fallback::Heuristic(
                crate::Heuristic::new(robot, options.clone()).map_err(|_| LearnedError::NoPalm)?,
            )),
            _ => None,
        };
        Ok(Learned {
            grasp,
            pull,
            push,
            palms: PalmBoxes::of(robot).ok_or(LearnedError::NoPalm)?,
            clearance_m: options.clearance_m,
            top_k: l.top_k,
            agreement_draws: l.agreement_draws,
            snap: l.snap_to_faces.then(|| options.face_options()),
            fallback,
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
        let n = job.cloud.len();
        let wanted = model.cvae.config().num_points;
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
        let world: Vec<Point3<f64>> = job
            .cloud
            .iter()
            .map(|p| Point3::new(f64::from(p.x), f64::from(p.y), f64::from(p.z)))
            .collect();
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
        let mut rng = ChaCha8Rng::seed_from_u64(job.seed);
        let mut out: Vec<Candidate> = Vec::with_capacity(job.n_candidates);
        let config = model.cvae.config();
        let started = Instant::now();
        // The cloud's faces, once per job, for snapping grasp palms and masks onto them (its own
        // stream: the draws do not depend on whether they are snapped).
        let faces = match (self.snap, job.skill) {
            (Some(options), SkillKind::Grasp) => ObjectFaces::new(
                seen.clone(),
                &options,
                &mut ChaCha8Rng::seed_from_u64(job.seed ^ FACE_STREAM),
            ),
            _ => None,
        };
        timing.top_k += started.elapsed();
        let selects = to_go.is_some() && config.latent == LatentMode::Joint;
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
                (&points, &seen, faces.as_ref()),
                to_go,
                draws,
                &mut rng,
                timing,
            )?;
            if selects {
                let started = Instant::now();
                proposals.sort_by(|a, b| a.disagreement.total_cmp(&b.disagreement));
                timing.top_k += started.elapsed();
            }
            let started = Instant::now();
            for p in proposals.into_iter().take(missing) {
                let mut draw = p.draw;
                if mirrored {
                    draw = CandidateDraw {
                        palm_right: None,
                        palm_left: draw.palm_right.map(|q| mirror::palm(&q)),
                        transform: draw.transform.map(|t| mirror::transform(&t)),
                        ..draw
                    };
                }
                out.push(draw.to_candidate(n));
            }
            timing.palms += started.elapsed();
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
    #[allow(clippy::too_many_arguments)]
    fn propose(
        &self,
        model: &LearnedModel,
        skill: SkillKind,
        (points, seen, faces): (&[[f32; 3]], &[Point3<f64>], Option<&ObjectFaces>),
        to_go: Option<Isometry3<f64>>,
        draws: usize,
        rng: &mut ChaCha8Rng,
        timing: &mut JobTiming,
    ) -> Result<Vec<Proposal>, SampleError> {
        let cvae = &model.cvae;
        let config = cvae.config();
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
            .infer_timed(points, &latents, given)
            .map_err(|e| SampleError::Model(e.to_string()))?;
        timing.graph += t.graph;
        timing.decoder += t.decoder;
        timing.draws += draws;
        let centroid = inference.centroid;
        let c = Point3::new(
            f64::from(centroid[0]),
            f64::from(centroid[1]),
            f64::from(centroid[2]),
        );
        let top_z = seen.iter().map(|p| p.z).fold(f64::NEG_INFINITY, f64::max);
        let mut out = Vec::with_capacity(draws);
        for d in &inference.draws {
            let proposal = match skill {
                SkillKind::Grasp => self.grasp_proposal(
                    d,
                    centroid,
                    (seen, faces),
                    &c,
                    to_go,
                    on_table.as_deref(),
                    config.length_scale_m,
                    timing,
                ),
                _ => self.single_proposal(
                    d,
                    skill,
                    centroid,
                    seen,
                    &c,
                    top_z,
                    to_go,
                    config.length_scale_m,
                    timing,
                ),
            };
            out.extend(proposal);
        }
        Ok(out)
    }

    /// A grasp from one draw: both palms, and the mask (or the draw's T, or the given T).
    #[allow(clippy::too_many_arguments)]
    fn grasp_proposal(
        &self,
        d: &Draw,
        centroid: [f32; 3],
        (seen, faces): (&[Point3<f64>], Option<&ObjectFaces>),
        c: &Point3<f64>,
        to_go: Option<Isometry3<f64>>,
        on_table: Option<&[bool]>,
        length_scale_m: f32,
        timing: &mut JobTiming,
    ) -> Option<Proposal> {
        let started = Instant::now();
        // The palms first: they fix the grasp axis, which a mask face must lie along.
        let [right, left] = d.best_palms(centroid);
        let (right, left) = (right?, left?);
        let (pr, pl) = opposite(&iso(&right.pose), &iso(&left.pose));
        // Both palms onto a pair of opposite segmented faces, or neither (a curved side's
        // RANSAC strips are no faces to lay a palm on: there the palms go onto the outermost
        // points under them).
        let normal = |p: &Isometry3<f64>| p.rotation * Vector3::y();
        let (fr, fl) = faces
            .and_then(|f| Some((on_face(&pr, f)?, on_face(&pl, f)?)))
            .filter(|(r, l)| normal(r).dot(&normal(l)) <= -ANTIPODAL_MIN_COS)
            .unwrap_or_else(|| (on_surface(&pr, seen), on_surface(&pl, seen)));
        let boxes = [
            (&self.palms.right, level(&fr)?),
            (&self.palms.left, level(&fl)?),
        ];
        // Palms turned onto faces that are not opposite cannot squeeze the object.
        let axis = normal(&boxes[0].1);
        if axis.dot(&normal(&boxes[1].1)) > -ANTIPODAL_MIN_COS {
            timing.palms += started.elapsed();
            return None;
        }
        timing.palms += started.elapsed();
        let started = Instant::now();
        let mask: Vec<usize> = match (&d.mask_logits, faces) {
            (Some(logits), Some(faces)) => snapped(
                &model::top_k_indices(logits, self.top_k),
                logits,
                faces,
                (self.top_k, &axis),
            )?,
            (Some(logits), None) => model::top_k_indices(logits, self.top_k),
            (None, _) => Vec::new(),
        };
        let disagreement = match (on_table, d.transform, to_go) {
            (Some(table), None, _) if !mask.is_empty() => {
                1.0 - mask.iter().filter(|&&i| table[i]).count() as f64 / mask.len() as f64
            }
            (_, Some(t), Some(goal)) => transform_distance(&iso(&t), &goal, length_scale_m),
            _ => 0.0,
        };
        let goal = match (to_go, d.transform) {
            (Some(t), _) => Some(t),
            (None, Some(t)) => Some(iso(&t)),
            (None, None) => mask_transform_of(seen, c, &mask),
        };
        timing.top_k += started.elapsed();
        let started = Instant::now();
        let result = (|| {
            let goal = goal?;
            let top_z = seen.iter().map(|p| p.z).fold(f64::NEG_INFINITY, f64::max);
            let palms = turned_to_clear(&boxes, &axis, |turned| {
                lifted(turned, &goal, self.clearance_m, top_z - CONTACT_EDGE_M)
            })?;
            let (pr, pl) = (palms[0], palms[1]);
            let carries_t = to_go.is_some() || d.transform.is_some();
            Some(Proposal {
                draw: CandidateDraw {
                    palm_right: Some(pr),
                    palm_left: Some(pl),
                    transform: carries_t.then_some(goal),
                    mask: if carries_t { Vec::new() } else { mask.clone() },
                    score: sigmoid(0.5 * (right.logit + left.logit)),
                },
                disagreement,
            })
        })();
        timing.palms += started.elapsed();
        result
    }

    /// A pull or push from one draw (in the right arm's world): its palm and its SE(2) T.
    #[allow(clippy::too_many_arguments)]
    fn single_proposal(
        &self,
        d: &Draw,
        skill: SkillKind,
        centroid: [f32; 3],
        seen: &[Point3<f64>],
        c: &Point3<f64>,
        top_z: f64,
        to_go: Option<Isometry3<f64>>,
        length_scale_m: f32,
        timing: &mut JobTiming,
    ) -> Option<Proposal> {
        let started = Instant::now();
        let result = (|| {
            let palm = d.best_palms(centroid)[0]?;
            let own = d.transform.map(|t| se2_about(&iso(&t), c));
            let (t, disagreement) = match (to_go, own) {
                (Some(goal), Some(own)) => (goal, transform_distance(&own, &goal, length_scale_m)),
                (Some(goal), None) => (goal, 0.0),
                (None, Some(own)) => (own, 0.0),
                (None, None) => return None,
            };
            // The model is the right arm's; the left arm's box is its mirror image. A pull's palm
            // stays on the top face; a push's may rise along its side face.
            let boxed = (&self.palms.right, on_surface(&iso(&palm.pose), seen));
            let top_z = match skill {
                SkillKind::PullRight | SkillKind::PullLeft => boxed.1.translation.vector.z,
                _ => top_z - CONTACT_EDGE_M,
            };
            let p = lifted(&[boxed], &t, self.clearance_m, top_z)?[0];
            let mut draw = CandidateDraw::single(right_arm(skill), p, t);
            draw.score = sigmoid(palm.logit);
            Some(Proposal { draw, disagreement })
        })();
        timing.palms += started.elapsed();
        result
    }
}

/// The top-k mask `top` moved onto one face of the cloud that a grasp about `axis` can turn
/// onto the table (its normal across the axis): of those faces, the one holding most of `top`,
/// then of highest mean logit, its `k` points of highest logit (all of a smaller face). `top`
/// itself when no face is segmented across the axis at all (e.g. a cylinder's curved side). A
/// mask across an edge registers to a pose standing on that edge; one on a face the palms
/// squeeze cannot be turned down.
fn snapped(
    top: &[usize],
    logits: &[f32],
    faces: &ObjectFaces,
    (k, axis): (usize, &Vector3<f64>),
) -> Option<Vec<usize>> {
    let across: Vec<&crate::Face> = faces
        .faces
        .iter()
        .filter(|f| f.normal.dot(axis).abs() < ACROSS_AXIS_MAX_COS)
        .collect();
    if across.is_empty() {
        return Some(top.to_vec());
    }
    // Most of the top-k points, then the highest mean logit (a draw whose top-k lie on no such
    // face still prefers one of them).
    let mean = |f: &crate::Face| {
        f.inliers.iter().map(|i| logits[*i]).sum::<f32>() / f.inliers.len().max(1) as f32
    };
    let face = across.iter().max_by(|a, b| {
        let count = |f: &crate::Face| top.iter().filter(|i| f.inliers.contains(i)).count();
        count(a).cmp(&count(b)).then(mean(a).total_cmp(&mean(b)))
    })?;
    let mut points = face.inliers.clone();
    points.sort_by(|a, b| logits[*b].total_cmp(&logits[*a]));
    points.truncate(k);
    Some(points)
}

/// A face a grasp can turn down has its normal this close to perpendicular to the grasp axis
/// (cos; about 17° off).
const ACROSS_AXIS_MAX_COS: f64 = 0.3;

/// Two proposed grasp palms moved across the grasp axis (the right palm's normal) to the mean of
/// their positions there, so that they press straight against each other: palms that miss each
/// other twist the object in the grip as they squeeze.
fn opposite(right: &Isometry3<f64>, left: &Isometry3<f64>) -> (Isometry3<f64>, Isometry3<f64>) {
    let a = right.rotation * Vector3::y();
    let (r, l) = (right.translation.vector, left.translation.vector);
    let across = |v: Vector3<f64>| v - a * v.dot(&a);
    let mean = (across(r) + across(l)) / 2.0;
    let moved = |p: &Isometry3<f64>, v: Vector3<f64>| {
        Isometry3::from_parts(Translation3::from(mean + a * v.dot(&a)), p.rotation)
    };
    (moved(right, r), moved(left, l))
}

/// A proposed palm is turned flat onto the face under it when their normals are this close (cos).
const FACE_FIT_COS: f64 = 0.94;

/// Points of the cloud this close to a palm's contact point across its normal decide where its
/// face is (m).
const SURFACE_RADIUS_M: f64 = 0.025;

/// `palm` moved along its normal (its y axis, the face's outward normal) onto the outermost
/// cloud points near its contact point in that direction: a proposal's position is a few
/// millimetres off, and a palm that starts inside the object squeezes or presses it by that much
/// more than the skill means to (one outside does not touch it).
fn on_surface(palm: &Isometry3<f64>, seen: &[Point3<f64>]) -> Isometry3<f64> {
    let n = palm.rotation * Vector3::y();
    let at = palm.translation.vector;
    let near: Vec<usize> = (0..seen.len())
        .filter(|&i| {
            let d = seen[i].coords - at;
            (d - n * d.dot(&n)).norm() <= SURFACE_RADIUS_M
        })
        .collect();
    // The palm turned flat onto the face the nearby points span, when they span one close to
    // the proposed normal (the model's normals are some degrees off; a tilted palm meets the
    // face at an edge).
    let mut palm = *palm;
    if near.len() >= 5 {
        let mut face = cloud::normals::pca_normal(seen, near.iter().copied()).into_inner();
        if face.dot(&n) < 0.0 {
            face = -face;
        }
        if face.dot(&n) > FACE_FIT_COS
            && let Some(turn) = UnitQuaternion::rotation_between(&n, &face)
        {
            palm = Isometry3::from_parts(palm.translation, turn * palm.rotation);
        }
    }
    let n = palm.rotation * Vector3::y();
    let support = near
        .iter()
        .map(|&i| seen[i].coords.dot(&n))
        .fold(f64::NEG_INFINITY, f64::max);
    if !support.is_finite() {
        return palm;
    }
    let shift = support - palm.translation.vector.dot(&n);
    Translation3::from(n * shift) * palm
}

/// A proposed grasp palm is put onto a segmented side face when their normals are this close
/// (cos; about 30° off).
const FACE_SNAP_COS: f64 = 0.87;

/// `palm` turned flat onto the segmented side face whose outward normal is nearest its own (by
/// the least turn, which keeps the fingers' direction as near as it can) and moved along that
/// normal onto the face's plane; `None` when no side face is within [`FACE_SNAP_COS`]. The
/// model's normals and positions are some degrees and millimetres off: a palm that meets the
/// face at an edge, or that starts a few millimetres off it, loses the squeeze (a 7 mm squeeze
/// is gone by a 5 mm gap) and lets the object slip or drop. The plane is fitted again to the
/// face's own points (RANSAC's fit may hold a few points past its edges, some degrees off).
fn on_face(palm: &Isometry3<f64>, faces: &ObjectFaces) -> Option<Isometry3<f64>> {
    let n = palm.rotation * Vector3::y();
    let face = faces
        .sides()
        .into_iter()
        .filter(|f| f.normal.dot(&n) > FACE_SNAP_COS)
        .max_by(|a, b| a.normal.dot(&n).total_cmp(&b.normal.dot(&n)))?;
    let mut normal =
        cloud::normals::pca_normal(&faces.points, face.inliers.iter().copied()).into_inner();
    if normal.dot(&face.normal) < 0.0 {
        normal = -normal;
    }
    let mean = face
        .inliers
        .iter()
        .fold(Vector3::zeros(), |a, i| a + faces.points[*i].coords)
        / face.inliers.len().max(1) as f64;
    let turn = UnitQuaternion::rotation_between(&n, &normal)?;
    let p = palm.translation.vector;
    let at = p - normal * (p - mean).dot(&normal);
    Some(Isometry3::from_parts(
        Translation3::from(at),
        turn * palm.rotation,
    ))
}

/// Turns of the palm pair about the grasp axis tried, in order, when the proposed fingers'
/// direction leaves a palm box in the table (rad): the proposal, then ever further either way.
const GRASP_TURNS_RAD: [f64; 9] = [0.0, 0.26, -0.26, 0.52, -0.52, 0.79, -0.79, 1.05, -1.05];

/// The first of the palm pair turned about the grasp axis by [`GRASP_TURNS_RAD`] (each palm
/// about its own contact; both keep facing each other) that `clear` accepts, and what it gave.
/// The model's palms come with a fingers' direction learned to some degrees; where that
/// direction leaves a box in the table at the start or the goal, a nearby one that does not
/// is the same grasp, as the baselines solve their contacts for clearance.
fn turned_to_clear(
    palms: &[(&PalmBox, Isometry3<f64>); 2],
    axis: &Vector3<f64>,
    clear: impl Fn(&[(&PalmBox, Isometry3<f64>)]) -> Option<Vec<Isometry3<f64>>>,
) -> Option<Vec<Isometry3<f64>>> {
    let axis = nalgebra::Unit::new_normalize(*axis);
    GRASP_TURNS_RAD.iter().find_map(|&a| {
        let turn = UnitQuaternion::from_axis_angle(&axis, a);
        let turned =
            palms.map(|(b, p)| (b, Isometry3::from_parts(p.translation, turn * p.rotation)));
        clear(&turned)
    })
}

/// A grasp palm turned about its contact so that its normal is horizontal, by the least turn:
/// the object rests on a face, so the faces a grasp squeezes are upright, and a palm tilted by
/// a noisy face fit sweeps its pre-pose down into the table. `None` for a palm facing up or
/// down.
fn level(palm: &Isometry3<f64>) -> Option<Isometry3<f64>> {
    let n = palm.rotation * Vector3::y();
    let flat = Vector3::new(n.x, n.y, 0.0);
    if flat.norm() < LEVEL_MIN_HORIZONTAL {
        return None;
    }
    let turn = UnitQuaternion::rotation_between(&n, &flat.normalize())?;
    Some(Isometry3::from_parts(
        palm.translation,
        turn * palm.rotation,
    ))
}

/// Least horizontal part of a grasp palm's normal before it is levelled (cos 60° off level).
const LEVEL_MIN_HORIZONTAL: f64 = 0.5;

/// Steps of the rise ladder that lifts learned contacts clear of the table (m).
const RISE_STEP_M: f64 = 0.005;

/// Most rises [`lifted`] tries (0.5 m in [`RISE_STEP_M`] steps): an object's face is never
/// higher, and a cloud far up (a top at 1e30 m) would otherwise keep it rising for ever.
const MAX_RISE_STEPS: usize = 100;

/// The palms raised along z by the least rise (the start's need, then steps of [`RISE_STEP_M`])
/// that keeps every box clear of the table at the start and after `goal`, with every contact
/// at most `top_z` high (still on the object's face); `None` if no rise does. Like the
/// baselines, which solve the contact height for clearance, this corrects a proposal's height
/// by the table it would otherwise hit.
fn lifted(
    palms: &[(&PalmBox, Isometry3<f64>)],
    goal: &Isometry3<f64>,
    clearance_m: f64,
    top_z: f64,
) -> Option<Vec<Isometry3<f64>>> {
    let need = palms
        .iter()
        .map(|(b, p)| rise_to_clear(b, p, clearance_m))
        .fold(0.0, f64::max);
    let mut rise = need;
    for _ in 0..MAX_RISE_STEPS {
        let up = Translation3::new(0.0, 0.0, rise);
        let moved: Vec<Isometry3<f64>> = palms.iter().map(|(_, p)| up * p).collect();
        if moved.iter().any(|p| p.translation.vector.z > top_z) {
            return None;
        }
        let clear = palms
            .iter()
            .zip(&moved)
            .all(|((b, _), p)| b.clear(p, clearance_m) && b.clear(&(goal * p), clearance_m));
        if clear {
            return Some(moved);
        }
        rise += RISE_STEP_M;
    }
    None
}

/// The right arm's skill of the same family.
fn right_arm(skill: SkillKind) -> SkillKind {
    match skill {
        SkillKind::PullLeft => SkillKind::PullRight,
        SkillKind::PushLeft => SkillKind::PushRight,
        s => s,
    }
}

/// T projected onto SE(2) about the centroid `c`: the yaw of T's rotation, the centroid moved in
/// x and y only.
pub fn se2_about(t: &Isometry3<f64>, c: &Point3<f64>) -> Isometry3<f64> {
    let x = t.rotation * nalgebra::Vector3::x();
    let yaw = x.y.atan2(x.x);
    let moved = t * c;
    planar(c, yaw, moved.x, moved.y)
}

/// Distance between two transforms: position error in units of `scale_m` plus the rotation
/// angle (rad).
fn transform_distance(a: &Isometry3<f64>, b: &Isometry3<f64>, scale_m: f32) -> f64 {
    (a.translation.vector - b.translation.vector).norm() / f64::from(scale_m).max(1e-9)
        + a.rotation.angle_to(&b.rotation)
}

impl CandidateSampler for Learned {
    fn kind(&self) -> SamplerKind {
        SamplerKind::Learned
    }

    fn sample(&self, job: &SampleJob) -> Result<Vec<Candidate>, SampleError> {
        match &self.fallback {
            Some(baseline) if self.model(job.skill).is_none() => baseline.sampler().sample(job),
            _ => self.sample_timed(job).0,
        }
    }
}

#[cfg(test)]
mod tests;
