//! The in-process world of one skill: the physics world, the camera rig, the planner's motion
//! checks and the privileged parameter sampler, wired together without IPC.
//!
//! [`World::episode`] is data generation's view: a start state is drawn; several skill parameter
//! candidates are drawn from the privileged model and planned on it; at the first feasible one
//! the object is settled in a copy of the pristine physics world, and the feasible ones are
//! executed with physics (the object reset to the settled pose before each) and judged. The
//! cameras capture the settled scene once, when the first candidate is accepted.
//! [`World::sampled_start`] is the single-step trials' and the fidelity bench's: a sampler's
//! candidates on the cameras' cloud, as the pipeline's planner gets them. Everything about start
//! state `i` is a pure function of `(seed, i)`, so results do not depend on how work is spread
//! over threads.

use shared_types::counters::{Counters, Stage};

use nalgebra::{Isometry3, Point3};
use planner::skills::{MotionPlanner, ObjectGeometry, SkillParams, SkillPlan};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robot::RobotModel;
use shared_types::Pose7;
use shared_types::config::Config;
use shared_types::messages::{JointWaypoint, SkillKind};
use shared_types::symmetry::Symmetry;
use simulator::SimWorld;
use thiserror::Error;

use crate::judge::{ExecutionOutcome, Tolerances, judge};
use crate::privileged::{PrivilegedOptions, PrivilegedSampler};
use crate::start_state::{SkillRegion, StartState};
use dataset::record::{MASK_HEIGHT_M, Record, table_mask};
use dataset::split::{Split, sizes_of};
use shapes::{Family, ObjectSource};

/// Largest motion of a placed start state while it settles (m); more drops the start state.
const SETTLE_MOVE_M: f64 = 0.001;
/// Largest turn of a placed start state while it settles (rad).
const SETTLE_TURN_RAD: f64 = 0.01;

/// Tunables of the world's episodes (the CLI's flags).
#[derive(Debug, Clone, PartialEq)]
pub struct WorldOptions {
    /// Parameter candidates drawn per start state.
    pub candidates_per_start: usize,
    /// Settle time after placing the object (s).
    pub settle_s: f64,
    /// Time the arms hold still after the (trimmed) trajectory before judging (s).
    pub settle_after_s: f64,
    /// Largest final position error of an accepted record (m).
    pub pos_tol_m: f64,
    /// Largest `1 − |q_w|` of the final orientation error quaternion of an accepted record.
    pub ori_tol: f64,
    /// Execute only from `lead_s` before the first contact waypoint to `tail_s` after the last
    /// one (the arms start there at once); `false` plays the whole plan from home to home.
    pub trim: bool,
    /// Free-space time kept before contact when trimming (s).
    pub lead_s: f64,
    /// Free-space time kept after contact when trimming (s).
    pub tail_s: f64,
    /// Parameter sampling.
    pub sampler: PrivilegedOptions,
    /// The objects the start states draw from (a family drawn uniformly); cuboids by default.
    pub objects: ObjectSource,
    /// Keep at most this many points of each full cloud (a seeded uniform random subset, in
    /// capture order); `None` keeps the whole fused cloud (capped at `ipc.max_cloud_points` like
    /// the pipeline's).
    pub full_points_max: Option<usize>,
}

impl Default for WorldOptions {
    fn default() -> Self {
        WorldOptions {
            candidates_per_start: 4,
            settle_s: 0.5,
            settle_after_s: 0.3,
            pos_tol_m: 0.003,
            ori_tol: 0.01,
            trim: true,
            lead_s: 0.25,
            tail_s: 0.25,
            sampler: PrivilegedOptions::default(),
            objects: ObjectSource::Families(vec![Family::Cuboid]),
            full_points_max: None,
        }
    }
}

/// Why the world (or a problem constructor) could not be built: a bad configuration.
#[derive(Debug, Error)]
pub enum SetupError {
    /// The robot description is unusable.
    #[error("robot model: {0}")]
    Robot(String),
    /// The camera configuration is unusable.
    #[error("camera: {0}")]
    Camera(#[from] camera::CameraError),
    /// The physics world cannot be built.
    #[error("simulator: {0}")]
    Sim(#[from] simulator::SimError),
    /// A bad request of the caller's, e.g. no family given draws objects of the split (every
    /// one held out, for training data).
    #[error("{0}")]
    Input(#[from] shared_types::InputError),
    /// The configured edge range holds no size of the split.
    #[error(
        "object.min_edge_m..object.max_edge_m = {min}..{max} holds no {split} size on the 5 mm lattice"
    )]
    NoSizes {
        /// The split.
        split: &'static str,
        /// Configured smallest edge.
        min: f64,
        /// Configured largest edge.
        max: f64,
    },
    /// The skill's start region and its precondition do not overlap.
    #[error("the start region of {0} misses its precondition region")]
    NoRegion(&'static str),
}

/// The robot model of `config`.
pub fn robot_model(config: &Config) -> Result<RobotModel, SetupError> {
    let urdf = config
        .robot_urdf()
        .map_err(|e| SetupError::Robot(e.to_string()))?;
    RobotModel::from_urdf(&urdf).map_err(|e| SetupError::Robot(e.to_string()))
}

/// What became of one candidate.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Planned, executed and judged successful.
    Accepted(Box<Record>),
    /// Rejected, with the reason's code (an `Infeasible::code()`, a sampling or execution code).
    Rejected(&'static str),
}

/// The stages of an episode whose wall time is counted ([`StageTimes`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WorldStage {
    /// Start-state draws (and the palm-room check on them).
    Draw,
    /// Physics world construction.
    World,
    /// Placement and settling.
    Settle,
    /// Camera capture and downsampling.
    Capture,
    /// Parameter sampling and motion planning.
    Plan,
    /// Physics execution and judging.
    Execute,
}

impl Stage for WorldStage {
    const ALL: &'static [WorldStage] = &[
        WorldStage::Draw,
        WorldStage::World,
        WorldStage::Settle,
        WorldStage::Capture,
        WorldStage::Plan,
        WorldStage::Execute,
    ];
    fn name(self) -> &'static str {
        match self {
            WorldStage::Draw => "draw",
            WorldStage::World => "world",
            WorldStage::Settle => "settle",
            WorldStage::Capture => "capture",
            WorldStage::Plan => "plan",
            WorldStage::Execute => "execute",
        }
    }
}

/// Wall time spent per stage of an episode (summed over whatever ran).
pub type StageTimes = Counters<WorldStage>;

/// What the physics did with one feasible candidate: the measured errors and the verdict.
#[derive(Debug, Clone, PartialEq)]
pub struct Executed {
    /// The start state's index.
    pub start_id: u64,
    /// The candidate's index within its start state.
    pub candidate: usize,
    /// The object's dimensions (m).
    pub dims: [f64; 3],
    /// The settled start pose the execution began from.
    pub start_pose: Isometry3<f64>,
    /// The executed skill parameters (palms and the intended T).
    pub params: SkillParams,
    /// The judged execution (errors, contact, sanity).
    pub outcome: ExecutionOutcome,
    /// `1 − |q_w|` of the final orientation error quaternion (the acceptance measure).
    pub ori_one_minus_qw: f64,
    /// `None` if the candidate was accepted, else the `exec_*` rejection code.
    pub rejection: Option<&'static str>,
    /// The cloud points a sampler's grasp candidate named as its table-contact mask (before the
    /// execution; empty for the data generator's own draws and for candidates carrying T).
    pub mask_points: Vec<Point3<f64>>,
}

/// How a start state's sampler candidates are drawn and how many are executed
/// ([`World::sampled_start`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampledTrial {
    /// Seed of the cameras' noise.
    pub frame_seed: u64,
    /// Seed of the sampler job.
    pub job_seed: u64,
    /// Candidates asked of the sampler (one job).
    pub candidates: usize,
    /// Feasible candidates executed at most, first in candidate order.
    pub executions: usize,
}

/// All that came of one start state.
#[derive(Debug, Clone, PartialEq)]
pub struct Episode {
    /// The start state's index.
    pub start_id: u64,
    /// Why the start state itself was unusable (then `outcomes` is empty).
    pub start_rejection: Option<&'static str>,
    /// One outcome per candidate, in draw order.
    pub outcomes: Vec<Outcome>,
    /// The executed (feasible) candidates' measurements, in draw order; kept even when the start
    /// state is dropped afterwards (too few cloud points).
    pub executions: Vec<Executed>,
    /// Time per stage.
    pub times: StageTimes,
}

/// The in-process world of one skill, drawing object sizes of one split.
pub struct World {
    config: Config,
    skill: SkillKind,
    split: Split,
    region: SkillRegion,
    options: WorldOptions,
    planner: MotionPlanner,
    rig: camera::CameraRig,
    sampler: PrivilegedSampler,
    tolerances: Tolerances,
    /// The world every start state begins from (table and robot at home, no object), copied.
    template: SimWorld,
}

/// A drawn start state: the placement, the seed of its camera noise and the object's geometry.
struct DrawnStart {
    start: StartState,
    frame_seed: u64,
    object: ObjectGeometry,
}

/// What a start state's candidates share, each built when first needed: the settled physics
/// world (with the settled pose and the scene the cameras see) and the cameras' frame.
#[derive(Default)]
struct StartScene {
    physics: Option<(SimWorld, Isometry3<f64>, camera::SceneView)>,
    frame: Option<camera::serve::Frame>,
}

/// How one candidate ended: with an outcome of its own, or dropping its whole start state.
enum CandidateEnd {
    /// The candidate's outcome.
    Judged(Outcome),
    /// The start state is unusable, with the start rejection code.
    DropStart(&'static str),
}

impl Episode {
    /// Start state `start_id` before anything happened to it.
    fn new(start_id: u64) -> Episode {
        Episode {
            start_id,
            start_rejection: None,
            outcomes: Vec::new(),
            executions: Vec::new(),
            times: StageTimes::new(),
        }
    }
}

/// `episode` with its start state rejected for `code`.
fn rejected(mut episode: Episode, code: &'static str) -> Episode {
    episode.start_rejection = Some(code);
    episode
}

/// The random stream of start state `start_id` under `seed`.
pub fn episode_rng(seed: u64, start_id: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(start_id);
    rng
}

impl World {
    /// A generator for `skill` drawing sizes of `split` under `config`.
    pub fn new(
        config: &Config,
        skill: SkillKind,
        split: Split,
        options: WorldOptions,
    ) -> Result<World, SetupError> {
        let model = robot_model(config)?;
        let sampler = PrivilegedSampler::new(&model, options.sampler)
            .ok_or_else(|| SetupError::Robot("an arm has no box palm".into()))?;
        let mut region = config.regions.start(skill);
        if skill == SkillKind::Grasp {
            // Starts outside the grasp precondition can never give a record: drawing only
            // inside it keeps the distribution of accepted records and saves the work.
            let grasp = config.regions.grasp();
            region = region
                .within(grasp.x_m, grasp.y_m)
                .ok_or(SetupError::NoRegion(skill.name()))?;
        }
        let planner = MotionPlanner::with_model(model, config);
        let rig = camera::CameraRig::new(&config.camera)?;
        let template = SimWorld::new(config)?;
        let o = &config.object;
        if !options.objects.has(split) {
            let held_out: Vec<&str> = Family::ALL
                .iter()
                .filter(|f| f.held_out())
                .map(|f| f.name())
                .collect();
            return Err(shared_types::InputError::new(format!(
                "no object family given has {} objects ({} are held out: test objects only)",
                split.name(),
                held_out.join(", ")
            ))
            .into());
        }
        if matches!(&options.objects, ObjectSource::Families(f) if f.contains(&Family::Cuboid))
            && sizes_of(split, o.min_edge_m, o.max_edge_m).is_empty()
        {
            return Err(SetupError::NoSizes {
                split: split.name(),
                min: o.min_edge_m,
                max: o.max_edge_m,
            });
        }
        let tolerances = Tolerances::from_config(config);
        Ok(World {
            config: config.clone(),
            skill,
            split,
            region,
            options,
            planner,
            rig,
            sampler,
            tolerances,
            template,
        })
    }

    /// The skill.
    pub fn skill(&self) -> SkillKind {
        self.skill
    }

    /// The options.
    pub fn options(&self) -> &WorldOptions {
        &self.options
    }

    /// The start region actually drawn from.
    pub fn region(&self) -> &SkillRegion {
        &self.region
    }

    /// The judge's tolerances (besides the pose tolerances of the options).
    pub fn tolerances(&self) -> &Tolerances {
        &self.tolerances
    }

    /// Runs start state `start_id` of the dataset seeded `seed`.
    pub fn episode(&self, seed: u64, start_id: u64) -> Episode {
        let mut episode = Episode::new(start_id);
        let mut rng = episode_rng(seed, start_id);
        let drawn = match self.draw_start(&mut rng, &mut episode.times) {
            Ok(drawn) => drawn,
            Err(code) => return rejected(episode, code),
        };
        // Candidates are drawn and planned on the placed pose; the physics settles the object
        // only once one is feasible (most start states of some skills give none). Settling
        // moves a placed stable pose by micrometres; a start state it moves further is dropped.
        let mut scene = StartScene::default();
        for candidate in 0..self.options.candidates_per_start {
            match self.candidate(&drawn, candidate, &mut rng, &mut scene, &mut episode) {
                CandidateEnd::Judged(outcome) => episode.outcomes.push(outcome),
                CandidateEnd::DropStart(code) => return rejected(episode, code),
            }
        }
        episode
    }

    /// Start state `start_id` of `seed` with candidates from `sampler` on the cameras' cloud, as
    /// the pipeline's planner gets them ([`World::sampled_start`], every feasible candidate
    /// executed).
    pub fn sampled_episode(
        &self,
        seed: u64,
        start_id: u64,
        sampler: &dyn sampler::CandidateSampler,
        registration: &shared_types::config::RegistrationConfig,
    ) -> Episode {
        let mut rng = episode_rng(seed, start_id);
        let Some(start) = StartState::sample_of(
            &self.options.objects,
            &self.region,
            self.split,
            &self.config.object,
            &mut rng,
        ) else {
            return rejected(Episode::new(start_id), "start_no_size");
        };
        let trial = SampledTrial {
            frame_seed: rng.random(),
            job_seed: rng.random(),
            candidates: self.options.candidates_per_start,
            executions: usize::MAX,
        };
        self.sampled_start(start_id, &start, &trial, sampler, registration)
    }

    /// `start` with candidates from `sampler` on the cameras' cloud, as the pipeline's planner
    /// gets them: the start state is settled and captured; the sampler proposes
    /// `trial.candidates` candidates in one job on the 100-point cloud (masks registered to the
    /// table with `registration`), each is planned on the object geometry the cloud shows, and
    /// the first `trial.executions` feasible ones are executed on the true object and judged.
    /// The outcomes are the planner's or execution's codes, in candidate order; no records are
    /// made.
    pub fn sampled_start(
        &self,
        start_id: u64,
        start: &StartState,
        trial: &SampledTrial,
        sampler: &dyn sampler::CandidateSampler,
        registration: &shared_types::config::RegistrationConfig,
    ) -> Episode {
        let mut episode = Episode::new(start_id);
        let (mut world, settled, view) = match self.settle(start, &mut episode.times) {
            Ok(p) => p,
            Err(code) => return rejected(episode, code),
        };
        let frame = match self.capture(&view, trial.frame_seed, &mut episode) {
            Ok(f) => f,
            Err(code) => return rejected(episode, code),
        };
        let points: Vec<Point3<f64>> = frame.sampled.iter().map(Point3::from).collect();
        let Some(geometry) = ObjectGeometry::from_cloud(&points) else {
            return rejected(episode, "start_degenerate_cloud");
        };
        let clock = episode.times.start(WorldStage::Plan);
        let job = sampler::SampleJob {
            skill: self.skill,
            cloud: &frame.sampled,
            n_candidates: trial.candidates,
            transform_to_go: None,
            seed: trial.job_seed,
        };
        let candidates = match sampler.sample(&job) {
            Ok(c) => c,
            Err(_) => {
                episode.times.stop(clock);
                return rejected(episode, "sampler_no_candidate");
            }
        };
        let mut planned = Vec::new();
        for (index, c) in candidates.iter().enumerate() {
            let Some(params) =
                crate::sampler_quality::candidate_params(self.skill, c, &points, registration)
            else {
                episode.outcomes.push(Outcome::Rejected("registration"));
                continue;
            };
            match self.planner.plan(&params, &geometry, None, 0) {
                Ok(plan) => {
                    episode.outcomes.push(Outcome::Rejected("feasible"));
                    let mask = (0..points.len())
                        .filter(|&i| c.transform().is_none() && c.masked(i))
                        .map(|i| points[i])
                        .collect();
                    planned.push((index, params, plan, mask));
                }
                Err(e) => episode.outcomes.push(Outcome::Rejected(e.code())),
            }
        }
        episode.times.stop(clock);
        for (candidate, params, plan, mask_points) in planned.into_iter().take(trial.executions) {
            let clock = episode.times.start(WorldStage::Execute);
            let executed = self.execute(&mut world, start, &settled, &params, &plan.waypoints);
            episode.times.stop(clock);
            match executed {
                Ok((outcome, ori_one_minus_qw)) => {
                    let rejection = self.verdict(&outcome, ori_one_minus_qw).err();
                    episode.outcomes[candidate] =
                        Outcome::Rejected(rejection.unwrap_or("exec_within"));
                    episode.executions.push(Executed {
                        start_id,
                        candidate,
                        dims: start.dims,
                        start_pose: settled,
                        params,
                        outcome,
                        ori_one_minus_qw,
                        rejection,
                        mask_points,
                    });
                }
                Err(code) => episode.outcomes[candidate] = Outcome::Rejected(code),
            }
        }
        episode
    }

    /// Draws the start state, the camera noise seed and checks the palms can be put on the
    /// placement (settling moves the object by micrometres), all before any physics; `Err`
    /// carries the start rejection code.
    fn draw_start(
        &self,
        rng: &mut ChaCha8Rng,
        times: &mut StageTimes,
    ) -> Result<DrawnStart, &'static str> {
        let clock = times.start(WorldStage::Draw);
        let start = StartState::sample_of(
            &self.options.objects,
            &self.region,
            self.split,
            &self.config.object,
            rng,
        )
        .ok_or("start_no_size")?;
        let frame_seed: u64 = rng.random();
        let room = self
            .sampler
            .sample(self.skill, &start.shape, &start.pose, rng);
        times.stop(clock);
        room.map_err(|e| e.start_code())?;
        let object = ObjectGeometry::from_shape(&start.shape, start.pose)
            .ok_or("start_degenerate_object")?;
        Ok(DrawnStart {
            start,
            frame_seed,
            object,
        })
    }

    /// Draws, plans and (when feasible) executes and judges candidate `candidate`, settling the
    /// object and capturing the scene the first time either is needed; executions are logged
    /// in `episode`.
    fn candidate(
        &self,
        drawn: &DrawnStart,
        candidate: usize,
        rng: &mut ChaCha8Rng,
        scene: &mut StartScene,
        episode: &mut Episode,
    ) -> CandidateEnd {
        let (params, plan) = match self.plan_candidate(drawn, rng, &mut episode.times) {
            Ok(planned) => planned,
            Err(code) => return CandidateEnd::Judged(Outcome::Rejected(code)),
        };
        let (world, settled, view) = match &mut scene.physics {
            Some(p) => p,
            None => match self.settle(&drawn.start, &mut episode.times) {
                Ok(p) => scene.physics.insert(p),
                Err(code) => {
                    episode.outcomes.clear();
                    return CandidateEnd::DropStart(code);
                }
            },
        };
        let settled = *settled;
        let clock = episode.times.start(WorldStage::Execute);
        let executed = self.execute(world, &drawn.start, &settled, &params, &plan.waypoints);
        episode.times.stop(clock);
        let rejection = match executed {
            Ok((outcome, ori_one_minus_qw)) => {
                let rejection = self.verdict(&outcome, ori_one_minus_qw).err();
                episode.executions.push(Executed {
                    start_id: episode.start_id,
                    candidate,
                    dims: drawn.start.dims,
                    start_pose: settled,
                    params: params.clone(),
                    outcome,
                    ori_one_minus_qw,
                    rejection,
                    mask_points: Vec::new(),
                });
                rejection
            }
            Err(code) => Some(code),
        };
        if let Some(code) = rejection {
            return CandidateEnd::Judged(Outcome::Rejected(code));
        }
        let frame = match &scene.frame {
            Some(f) => f,
            None => match self.capture(view, drawn.frame_seed, episode) {
                Ok(rendered) => scene.frame.insert(rendered),
                Err(code) => return CandidateEnd::DropStart(code),
            },
        };
        CandidateEnd::Judged(self.accepted(drawn, &settled, &params, frame, episode.start_id))
    }

    /// Draws a candidate's parameters and plans them on the placed pose (both timed as
    /// planning); `Err` carries the sampling or planning rejection code.
    fn plan_candidate(
        &self,
        drawn: &DrawnStart,
        rng: &mut ChaCha8Rng,
        times: &mut StageTimes,
    ) -> Result<(SkillParams, SkillPlan), &'static str> {
        let start = &drawn.start;
        let clock = times.start(WorldStage::Plan);
        let params = match self
            .sampler
            .sample(self.skill, &start.shape, &start.pose, rng)
        {
            Ok(p) => p,
            Err(e) => {
                times.stop(clock);
                return Err(e.code());
            }
        };
        let plan = self.planner.plan(&params, &drawn.object, None, 0);
        times.stop(clock);
        let plan = plan.map_err(|e| e.code())?;
        Ok((params, plan))
    }

    /// The cameras' frame of the settled scene, its full cloud subsampled as the options ask;
    /// `Err` carries the start rejection code (a cloud too small for the model also clears the
    /// episode's outcomes).
    fn capture(
        &self,
        view: &camera::SceneView,
        frame_seed: u64,
        episode: &mut Episode,
    ) -> Result<camera::serve::Frame, &'static str> {
        let clock = episode.times.start(WorldStage::Capture);
        let mut rendered = camera::serve::render_frame(&self.rig, view, frame_seed, &self.config);
        episode.times.stop(clock);
        if rendered.sampled.len() < self.config.camera.downsample_points {
            // Too few points for the model's cloud: the start state is dropped.
            episode.outcomes.clear();
            return Err("start_cloud_too_small");
        }
        if let Some(max) = self.options.full_points_max {
            rendered.full = random_subset(&rendered.full, max, frame_seed);
        }
        Ok(rendered)
    }

    /// The record of an accepted candidate.
    fn accepted(
        &self,
        drawn: &DrawnStart,
        settled: &Isometry3<f64>,
        params: &SkillParams,
        frame: &camera::serve::Frame,
        start_id: u64,
    ) -> Outcome {
        Outcome::Accepted(Box::new(Record {
            skill: self.skill,
            mask: table_mask(&frame.sampled, &params.transform, MASK_HEIGHT_M),
            points: frame.sampled.clone(),
            full_points: frame.full.clone(),
            palm_right: params.palm_right.as_ref().map(Pose7::from_isometry),
            palm_left: params.palm_left.as_ref().map(Pose7::from_isometry),
            transform: Pose7::from_isometry(&params.transform),
            dims: drawn.start.dims,
            start_pose: Pose7::from_isometry(settled),
            start_id,
        }))
    }

    /// A copy of the pristine world with the start state placed and settled (nothing carries
    /// over between start states: a copy steps exactly like a freshly built world), the settled
    /// pose and the scene the cameras see (arms at home); `Err` carries the start rejection code.
    fn settle(
        &self,
        start: &StartState,
        times: &mut StageTimes,
    ) -> Result<(SimWorld, Isometry3<f64>, camera::SceneView), &'static str> {
        let clock = times.start(WorldStage::World);
        let mut world = self.template.clone();
        times.stop(clock);
        let clock = times.start(WorldStage::Settle);
        let report = world.reset(&start.shape, &start.pose, self.options.settle_s);
        times.stop(clock);
        let report = report.map_err(|_| "start_sim_error")?;
        if report.moved_m > SETTLE_MOVE_M || report.rotated_rad > SETTLE_TURN_RAD {
            return Err("start_moved_settling");
        }
        // The scene as the camera would receive it over the wire.
        let (scene, mesh) = world.scene_state();
        let view =
            camera::SceneView::from_scene_state(&scene, &mesh).map_err(|_| "start_scene_error")?;
        Ok((world, report.settled, view))
    }

    /// Executes a plan from the settled start and judges it: the outcome and the `1 − |q_w|` of
    /// its orientation error; `Err` carries the code of a simulator failure.
    fn execute(
        &self,
        world: &mut SimWorld,
        start: &StartState,
        settled: &Isometry3<f64>,
        params: &SkillParams,
        waypoints: &[JointWaypoint],
    ) -> Result<(ExecutionOutcome, f64), &'static str> {
        let begin = world
            .reset(&start.shape, settled, 0.0)
            .map_err(|_| "exec_sim_error")?
            .settled;
        let waypoints = if self.options.trim {
            trim_to_contact(waypoints, self.options.lead_s, self.options.tail_s)
        } else {
            waypoints
        };
        let report = if self.options.trim {
            world.execute_cut(waypoints, self.options.settle_after_s)
        } else {
            world.execute(waypoints, self.options.settle_after_s)
        }
        .map_err(|_| "exec_sim_error")?;
        let symmetry = Symmetry::of_shape(&start.shape);
        let outcome = judge(
            &begin,
            &report,
            &params.transform,
            &[params.skill],
            &self.tolerances,
            &symmetry,
        );
        let goal = symmetry.nearest_pose(&(params.transform * begin), &report.final_pose);
        let q_err = goal.rotation.inverse() * report.final_pose.rotation;
        Ok((outcome, 1.0 - q_err.w.abs()))
    }

    /// Success: sane, sticking, and the final pose within the position and orientation
    /// tolerances of the intended one.
    fn verdict(
        &self,
        outcome: &ExecutionOutcome,
        ori_one_minus_qw: f64,
    ) -> Result<(), &'static str> {
        if !outcome.sane {
            return Err("exec_insane");
        }
        if !outcome.sticking {
            return Err("exec_no_sticking");
        }
        if outcome.pos_error_m > self.options.pos_tol_m {
            return Err("exec_pos_error");
        }
        if ori_one_minus_qw >= self.options.ori_tol {
            return Err("exec_ori_error");
        }
        Ok(())
    }
}

/// `max` points of `points` drawn uniformly without replacement (seeded by `seed`), kept in their
/// order; all of them when there are at most `max`.
pub fn random_subset<T: Copy>(points: &[T], max: usize, seed: u64) -> Vec<T> {
    if points.len() <= max {
        return points.to_vec();
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5ab5_e7f0_11c1_0d00);
    let mut index: Vec<usize> = (0..points.len()).collect();
    for i in 0..max {
        let j = rng.random_range(i..index.len());
        index.swap(i, j);
    }
    let mut chosen = index[..max].to_vec();
    chosen.sort_unstable();
    chosen.into_iter().map(|i| points[i]).collect()
}

/// The part of a trajectory from `lead_s` before its first contact waypoint to `tail_s` after its
/// last one (the whole trajectory when it has no contact waypoint).
pub fn trim_to_contact(waypoints: &[JointWaypoint], lead_s: f64, tail_s: f64) -> &[JointWaypoint] {
    let (Some(first), Some(last)) = (
        waypoints.iter().position(JointWaypoint::expects_contact),
        waypoints.iter().rposition(JointWaypoint::expects_contact),
    ) else {
        return waypoints;
    };
    let t0 = waypoints[first].t_s;
    let t1 = waypoints[last].t_s;
    let begin = (0..=first)
        .rev()
        .find(|&j| t0 - waypoints[j].t_s >= lead_s)
        .unwrap_or(0);
    let end = (last..waypoints.len())
        .find(|&j| waypoints[j].t_s - t1 >= tail_s)
        .unwrap_or(waypoints.len() - 1);
    &waypoints[begin..=end]
}
