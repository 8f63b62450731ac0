//! Problems that can be solved, by construction (`rpo problems`, `docs/architecture.md` §12).
//!
//! From a stable start of a test-split cuboid in the first skill's region, a random plan of
//! the skeleton is run with the true model: each step's parameters are drawn from the true
//! shape as in data generation (a pull before a grasp ends inside the grasp region), must be
//! feasible for the planner, and are executed in physics; the step counts when the object ends
//! within 1 cm / 15° of the step's subgoal, resting, with sticking contact. The object's final
//! pose is the goal, so every problem has a solution: the witness plan. Everything about one
//! problem is a function of its seed (kept in the file), so `rpo problems --replay` re-runs the
//! construction and checks it still reaches the same goal.

use std::collections::BTreeMap;

use dataset::split::Split;
use indicatif::ProgressBar;
use nalgebra::Isometry3;
use planner::skills::{MotionPlanner, ObjectGeometry, SkillParams};
use rand::seq::IndexedRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use shapes::{Family, ObjectSource};
use shared_types::config::Config;
use shared_types::messages::SkillKind;
use shared_types::progress;
use shared_types::symmetry::Symmetry;
use shared_types::{ObjectShape, Pose7};
use simulator::SimWorld;

use crate::judge::{Tolerances, judge};
use crate::privileged::{PrivilegedOptions, PrivilegedSampler};
use crate::problems::{
    Problem, ProblemsError, ValidProblem, Witness, WitnessStep, region, resting, skeleton_name,
    stable,
};
use crate::trials::{Flow, TrialError, TrialPool};
use crate::world::{SetupError, robot_model, trim_to_contact};

/// The problem file format written by construction (`format` at the top of the file).
pub const FORMAT: &str = "rpo-problems/2";

/// Largest position error of a witness step against its subgoal (m).
pub const STEP_POS_TOL_M: f64 = 0.01;
/// Largest orientation error of a witness step against its subgoal (rad).
pub const STEP_ORI_TOL_RAD: f64 = 15.0 * std::f64::consts::PI / 180.0;
/// A replayed goal this close to the file's counts as the same (m, rad).
pub const REPLAY_TOL: (f64, f64) = (0.001, 0.01);

/// Settle time of a placed start (s), before the first step.
const SETTLE_S: f64 = 0.5;
/// Time the arms hold still after each step's trimmed trajectory (s).
const SETTLE_AFTER_S: f64 = 0.3;
/// A placed start that settles further than this is redrawn (m, rad).
const SETTLE_MOVE: (f64, f64) = (0.002, 0.02);

/// Knobs of construction.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ConstructOptions {
    /// Start states tried per problem before it is given up.
    pub attempts: u32,
    /// Parameter draws per step before the start state is given up.
    pub draws: u32,
}

impl Default for ConstructOptions {
    fn default() -> Self {
        ConstructOptions {
            attempts: 8,
            draws: 12,
        }
    }
}

/// Why a problem could not be built.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConstructFailure {
    /// Resting height of the first start state drawn (m).
    pub start_height_m: f64,
    /// The last attempt's reason: the step and what ended it.
    pub reason: String,
}

/// What the construction of one problem gave.
#[derive(Debug, Clone, PartialEq)]
pub struct Constructed {
    /// The settled start.
    pub start: Isometry3<f64>,
    /// The witness plan's end: the goal.
    pub goal: Isometry3<f64>,
    /// Resting height at the start (m).
    pub start_height_m: f64,
    /// The witness.
    pub witness: Witness,
}

/// A start state that worked: the settled start, the goal and the witness steps.
type Attempted = (Isometry3<f64>, Isometry3<f64>, Vec<WitnessStep>);

/// Builds problems: the planner, the privileged samplers and the physics world.
pub struct Constructor {
    planner: MotionPlanner,
    /// Draws whose pull and push subgoals stay in the skills' own regions.
    free: PrivilegedSampler,
    /// Draws whose pull and push subgoals end inside the grasp region (before a grasp).
    into_grasp: PrivilegedSampler,
    template: SimWorld,
    tolerances: Tolerances,
    config: Config,
    options: ConstructOptions,
}

/// The seed of problem `j` of object `k` under the file's `seed`.
pub fn problem_seed(seed: u64, k: usize, j: usize) -> u64 {
    let mut z = seed ^ ((k as u64) << 32 | j as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The resting height of `shape` at `pose` (m).
pub fn resting_height(shape: &ObjectShape, pose: &Isometry3<f64>) -> f64 {
    let z: Vec<f64> = shape.hull_vertices().iter().map(|v| (pose * v).z).collect();
    z.iter().cloned().fold(f64::MIN, f64::max) - z.iter().cloned().fold(f64::MAX, f64::min)
}

impl Constructor {
    /// A constructor under `config`.
    pub fn new(config: &Config, options: ConstructOptions) -> Result<Constructor, SetupError> {
        let model = robot_model(config)?;
        let base = PrivilegedOptions::from_config(config);
        let with_targets = |target: (f64, f64), target_y: (f64, f64)| {
            let mut o = base;
            o.regions.pull_x_m = [target.0, target.1];
            o.regions.pull_y_m = [target_y.0, target_y.1];
            PrivilegedSampler::new(&model, o)
        };
        let pull = region(&config.regions, SkillKind::PullRight);
        let grasp = region(&config.regions, SkillKind::Grasp);
        let (Some(free), Some(into_grasp)) = (
            with_targets(pull.x_m, pull.y_m),
            with_targets(grasp.x_m, grasp.y_m),
        ) else {
            return Err(SetupError::Robot("an arm has no box palm".into()));
        };
        Ok(Constructor {
            planner: MotionPlanner::with_model(model, config),
            free,
            into_grasp,
            template: SimWorld::new(config)?,
            tolerances: Tolerances::from_config(config),
            config: config.clone(),
            options,
        })
    }

    /// Builds the problem of `shape` and `skills` whose random stream is `seed`.
    pub fn build(
        &self,
        shape: &ObjectShape,
        skills: &[SkillKind],
        seed: u64,
    ) -> Result<Constructed, ConstructFailure> {
        let Some(&first) = skills.first() else {
            return Err(ConstructFailure {
                start_height_m: 0.0,
                reason: "empty skeleton".into(),
            });
        };
        let faces = simulator::stable_poses(shape);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut failure = ConstructFailure {
            start_height_m: f64::NAN,
            reason: "no attempt".into(),
        };
        for attempt in 0..self.options.attempts {
            let u: f64 = rng.random();
            let mut acc = 0.0;
            let Some(face) = faces
                .iter()
                .find(|f| {
                    acc += f.probability;
                    u <= acc
                })
                .or(faces.first())
            else {
                failure.reason = "the object has no stable pose".into();
                return Err(failure);
            };
            let r0 = region(&self.config.regions, first);
            let xy = (
                rng.random_range(r0.x_m.0..=r0.x_m.1),
                rng.random_range(r0.y_m.0..=r0.y_m.1),
            );
            let placed = resting(
                &face.pose,
                xy,
                rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
            );
            let height = resting_height(shape, &placed);
            if failure.start_height_m.is_nan() {
                failure.start_height_m = height;
            }
            match self.attempt(shape, skills, &placed, &mut rng) {
                Ok((start, goal, steps)) => {
                    return Ok(Constructed {
                        start,
                        goal,
                        start_height_m: height,
                        witness: Witness {
                            seed,
                            attempt,
                            steps,
                        },
                    });
                }
                Err(reason) => failure.reason = reason,
            }
        }
        Err(failure)
    }

    /// One start state: settle it, then each step in turn; the settled start, the goal and the
    /// steps, or why it failed.
    fn attempt(
        &self,
        shape: &ObjectShape,
        skills: &[SkillKind],
        placed: &Isometry3<f64>,
        rng: &mut ChaCha8Rng,
    ) -> Result<Attempted, String> {
        let mut world = self.template.clone();
        let settled = world
            .reset(shape, placed, SETTLE_S)
            .map_err(|e| format!("start: {e}"))?;
        if settled.moved_m > SETTLE_MOVE.0 || settled.rotated_rad > SETTLE_MOVE.1 {
            return Err("start: moved while settling".into());
        }
        let start = settled.settled;
        let mut pose = start;
        let mut steps = Vec::with_capacity(skills.len());
        for (i, &skill) in skills.iter().enumerate() {
            let sampler = if skills.get(i + 1) == Some(&SkillKind::Grasp) {
                &self.into_grasp
            } else {
                &self.free
            };
            let (params, reached) = self
                .step(&mut world, shape, skill, &pose, sampler, rng)
                .map_err(|why| format!("step {} ({}): {why}", i + 1, skill.name()))?;
            steps.push(WitnessStep {
                skill: skill.name().to_string(),
                palm_right: params.palm_right.as_ref().map(Pose7::from_isometry),
                palm_left: params.palm_left.as_ref().map(Pose7::from_isometry),
                transform: Pose7::from_isometry(&params.transform),
                reached: Pose7::from_isometry(&reached),
            });
            pose = reached;
        }
        Ok((start, pose, steps))
    }

    /// Draws, plans and executes one step from `pose` until a draw works: its parameters and
    /// where the object came to rest, or the last draw's reason.
    fn step(
        &self,
        world: &mut SimWorld,
        shape: &ObjectShape,
        skill: SkillKind,
        pose: &Isometry3<f64>,
        sampler: &PrivilegedSampler,
        rng: &mut ChaCha8Rng,
    ) -> Result<(SkillParams, Isometry3<f64>), String> {
        let geometry = ObjectGeometry::from_shape(shape, *pose).ok_or("degenerate object")?;
        let mut why = String::from("no draw");
        for _ in 0..self.options.draws {
            let params = match sampler.sample(skill, shape, pose, rng) {
                Ok(p) => p,
                Err(e) => {
                    why = e.code().to_string();
                    continue;
                }
            };
            let plan = match self.planner.plan(&params, &geometry, None, 0) {
                Ok(p) => p,
                Err(e) => {
                    why = format!("infeasible ({})", e.code());
                    continue;
                }
            };
            let begin = world
                .reset(shape, pose, 0.0)
                .map_err(|e| format!("reset: {e}"))?
                .settled;
            let waypoints = trim_to_contact(&plan.waypoints, 0.25, 0.25);
            let report = match world.execute_cut(waypoints, SETTLE_AFTER_S) {
                Ok(r) => r,
                Err(e) => {
                    why = format!("simulator: {e}");
                    continue;
                }
            };
            let outcome = judge(
                &begin,
                &report,
                &params.transform,
                &[skill],
                &self.tolerances,
                &Symmetry::of_shape(shape),
            );
            if let Some(class) = outcome.failure(STEP_POS_TOL_M, STEP_ORI_TOL_RAD) {
                why = format!("executed: {}", class.name());
                continue;
            }
            if !outcome.sticking {
                why = "executed: contact_lost".into();
                continue;
            }
            if let Err(e) = stable(shape, &report.final_pose) {
                why = format!("ended not at rest: {e}");
                continue;
            }
            return Ok((params, report.final_pose));
        }
        Err(why)
    }
}

/// Settings of a constructed problem file.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConstructSettings {
    /// The skeleton, skill names.
    pub skeleton: Vec<String>,
    /// Object families (`shapes::Family` names).
    pub shapes: Vec<String>,
    /// Distinct objects (test split).
    pub objects: usize,
    /// Problem slots per object.
    pub per_object: usize,
    /// Seed of the sizes and of every problem's seed.
    pub seed: u64,
    /// Construction knobs.
    pub options: ConstructOptions,
}

/// One problem slot's outcome.
pub type SlotResult = Result<Problem, ConstructFailure>;

/// The objects of a file, each with its family's name: `objects` test-split objects drawn with
/// `seed`. Cuboids alone are sizes of the configured edge range, as they always were; with
/// other families the objects take the families in turn, each drawn from its own stream until
/// one of the test split comes; a user's mesh is every object.
pub fn objects_of(
    source: &ObjectSource,
    objects: usize,
    seed: u64,
    config: &Config,
) -> Result<Vec<(String, ObjectShape)>, ProblemsError> {
    let families = match source {
        _ if source.is_cuboids() => {
            return Ok(object_sizes(objects, seed, config)?
                .into_iter()
                .map(|dims| {
                    (
                        Family::Cuboid.name().to_string(),
                        ObjectShape::Cuboid { dims },
                    )
                })
                .collect());
        }
        ObjectSource::Mesh { name, shape } => {
            return Ok(vec![(name.clone(), shape.clone()); objects]);
        }
        ObjectSource::Families(families) => families,
    };
    let mut streams: Vec<ChaCha8Rng> = families.iter().map(|f| f.stream(seed)).collect();
    (0..objects)
        .map(|k| {
            let i = k % families.len();
            let one = ObjectSource::Families(vec![families[i]]);
            one.draw_from(0, Split::Test, &mut streams[i])
                .map(|(name, shape)| (name.to_string(), shape))
                .ok_or(ProblemsError::NoTestObject {
                    family: families[i].name(),
                    draws: shapes::source::SPLIT_DRAWS,
                })
        })
        .collect()
}

/// The object sizes of a file: `objects` test-split sizes drawn with `seed`.
pub fn object_sizes(
    objects: usize,
    seed: u64,
    config: &Config,
) -> Result<Vec<[f64; 3]>, ProblemsError> {
    let sizes = crate::problems::test_sizes(config)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    Ok((0..objects)
        .filter_map(|_| sizes.choose(&mut rng).copied())
        .collect())
}

/// Construction statistics of one skeleton: slots and failures, overall and by start resting
/// height (1 cm bins), and the failures' last reasons.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct ConstructStats {
    /// Problem slots.
    pub slots: usize,
    /// Slots whose construction failed.
    pub failed: usize,
    /// Per 1 cm start-height bin (lower edge in cm): (slots, failed).
    pub by_height_cm: BTreeMap<u32, (usize, usize)>,
    /// Per object family: (slots, failed).
    pub by_family: BTreeMap<String, (usize, usize)>,
    /// How the failed slots' last attempts ended (reason without the numbers).
    pub reasons: BTreeMap<String, usize>,
}

impl ConstructStats {
    /// Counts one slot.
    pub fn add(&mut self, family: &str, height_m: f64, failure: Option<&ConstructFailure>) {
        self.slots += 1;
        let bin = (height_m * 100.0).floor().max(0.0) as u32;
        let row = self.by_height_cm.entry(bin).or_default();
        row.0 += 1;
        let by_family = self.by_family.entry(family.to_string()).or_default();
        by_family.0 += 1;
        if let Some(f) = failure {
            self.failed += 1;
            row.1 += 1;
            by_family.1 += 1;
            *self.reasons.entry(f.reason.clone()).or_insert(0) += 1;
        }
    }

    /// Share of slots that failed.
    pub fn failed_share(&self) -> f64 {
        self.failed as f64 / self.slots.max(1) as f64
    }
}

/// Prints one skeleton's statistics.
pub fn print_stats(name: &str, s: &ConstructStats) {
    println!(
        "{name}: {} of {} problem slots built, construction failed for {} ({:.1} %)",
        s.slots - s.failed,
        s.slots,
        s.failed,
        100.0 * s.failed_share()
    );
    let bins: Vec<String> = s
        .by_height_cm
        .iter()
        .map(|(cm, (n, f))| format!("{cm}-{} cm {f}/{n}", cm + 1))
        .collect();
    println!("  failed by start height: {}", bins.join(", "));
    if s.by_family.len() > 1 {
        let families: Vec<String> = s
            .by_family
            .iter()
            .map(|(name, (n, f))| format!("{name} {f}/{n}"))
            .collect();
        println!("  failed by family: {}", families.join(", "));
    }
    let mut reasons: Vec<(&String, &usize)> = s.reasons.iter().collect();
    reasons.sort_by(|a, b| b.1.cmp(a.1));
    for (r, n) in reasons.iter().take(5) {
        println!("  {n:>4} x {r}");
    }
}

/// The problem built for slot `j` of object `k` of `settings`, or why it failed; its start
/// height beside it.
pub fn build_slot(
    constructor: &Constructor,
    settings: &ConstructSettings,
    skills: &[SkillKind],
    (family, shape): &(String, ObjectShape),
    k: usize,
    j: usize,
) -> (f64, SlotResult) {
    let seed = problem_seed(settings.seed, k, j);
    match constructor.build(shape, skills, seed) {
        Ok(c) => (
            c.start_height_m,
            Ok(Problem {
                id: format!("{}-o{k:02}-{j:02}", skeleton_name(skills)),
                family: Some(family.clone()),
                object: shape.clone(),
                start: Pose7::from_isometry(&c.start),
                goal: Pose7::from_isometry(&c.goal),
                skeleton: skills.iter().map(|s| s.name().to_string()).collect(),
                witness: Some(c.witness),
            }),
        ),
        Err(f) => (f.start_height_m, Err(f)),
    }
}

/// How a witness replays now.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "verdict", rename_all = "snake_case")]
pub enum Replay {
    /// The construction reaches the file's goal again.
    Replays,
    /// It reaches another goal.
    Differs {
        /// Distance of the goals (m).
        pos_m: f64,
        /// Angle between them (rad).
        ori_rad: f64,
    },
    /// It no longer builds at all.
    Fails {
        /// Why.
        reason: String,
    },
}

/// Re-runs the construction of `problem` from its witness seed.
pub fn replay(constructor: &Constructor, problem: &Problem, skills: &[SkillKind]) -> Replay {
    let Some(w) = &problem.witness else {
        return Replay::Fails {
            reason: "no witness".into(),
        };
    };
    match constructor.build(&problem.object, skills, w.seed) {
        Err(f) => Replay::Fails { reason: f.reason },
        Ok(c) => {
            let goal = problem.goal.to_isometry();
            let pos_m = (c.goal.translation.vector - goal.translation.vector).norm();
            let ori_rad = c.goal.rotation.angle_to(&goal.rotation);
            if pos_m <= REPLAY_TOL.0 && ori_rad <= REPLAY_TOL.1 {
                Replay::Replays
            } else {
                Replay::Differs { pos_m, ori_rad }
            }
        }
    }
}

/// Builds every slot of `settings` (object `k` is `objects[k]`) on `pool`, in slot order; the
/// built problems and the statistics.
pub fn build_skeleton(
    constructor: &Constructor,
    settings: &ConstructSettings,
    skills: &[SkillKind],
    objects: &[(String, ObjectShape)],
    pool: &TrialPool,
    bar: &ProgressBar,
) -> Result<(Vec<Problem>, ConstructStats), TrialError> {
    let per_object = settings.per_object.max(1);
    let slots = (objects.len().min(settings.objects) * settings.per_object) as u64;
    let mut stats = ConstructStats::default();
    let mut built = Vec::new();
    pool.run(
        slots,
        || (),
        |_, n| {
            let (k, j) = (n as usize / per_object, n as usize % per_object);
            build_slot(constructor, settings, skills, &objects[k], k, j)
        },
        |n, (height, r)| {
            let family = &objects[n as usize / per_object].0;
            stats.add(family, height, r.as_ref().err());
            built.extend(r.ok());
            progress::advance(bar, 1);
            Ok::<_, TrialError>(Flow::More)
        },
    )?;
    Ok((built, stats))
}

/// Replays the construction of every problem on `pool`; the verdicts in problem order.
pub fn replay_all(
    constructor: &Constructor,
    problems: &[ValidProblem],
    pool: &TrialPool,
    bar: &ProgressBar,
) -> Result<Vec<Replay>, TrialError> {
    let mut verdicts = Vec::with_capacity(problems.len());
    pool.run(
        problems.len() as u64,
        || (),
        |_, i| {
            let v = &problems[i as usize];
            replay(constructor, &v.problem, &v.skills)
        },
        |_, r| {
            verdicts.push(r);
            progress::advance(bar, 1);
            Ok::<_, TrialError>(Flow::More)
        },
    )?;
    Ok(verdicts)
}
