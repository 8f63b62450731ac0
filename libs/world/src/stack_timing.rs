//! Timings of the robot and skill stack with success rates (`rpo bench robot`): FK, Jacobian, IK
//! from random and from near seeds on reachable targets (FK of random configurations), one
//! collision check, one skill feasibility check and one physics execution.

use std::time::Instant;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use planner::skills::{MotionPlanner, ObjectGeometry, SkillParams, palm_from_axes as palm};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robot::collision::{CollisionChecker, Environment, PalmContact};
use robot::{Arm, ArmChain, IkOptions, IkSolver, Joints, RobotModel};
use serde::Serialize;
use shared_types::ObjectShape;
use shared_types::config::Config;
use shared_types::messages::SkillKind;
use simulator::SimWorld;

use crate::world::{SetupError, robot_model};

/// Why the timings could not be taken.
#[derive(Debug, thiserror::Error)]
pub enum StackError {
    /// The robot or the physics world cannot be set up.
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// The benchmark's object has no geometry.
    #[error("bad benchmark object")]
    Object,
    /// The benchmark's pull is not feasible under this configuration.
    #[error("benchmark pull infeasible: {0}")]
    Infeasible(String),
}

/// One row of the table.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// What was timed.
    pub name: String,
    /// Repetitions.
    pub count: usize,
    /// Mean time per repetition (µs).
    pub mean_us: f64,
    /// Success rate, where it applies.
    pub success: Option<f64>,
}

fn time<F: FnMut(usize) -> bool>(name: &str, count: usize, mut f: F) -> Row {
    let start = Instant::now();
    let mut ok = 0usize;
    for i in 0..count {
        if f(i) {
            ok += 1;
        }
    }
    let mean_us = start.elapsed().as_secs_f64() * 1e6 / count as f64;
    Row {
        name: name.into(),
        count,
        mean_us,
        success: Some(ok as f64 / count as f64),
    }
}

/// Runs every benchmark; `n` is the number of IK targets.
pub fn run(config: &Config, n: usize, seed: u64) -> Result<Vec<Row>, StackError> {
    let model = robot_model(config)?;
    let chain = model.arm(Arm::Right);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let qs: Vec<Joints> = (0..n).map(|_| random_joints(chain, &mut rng)).collect();
    let mut rows = Vec::new();
    let sink = kinematics_rows(chain, &qs, &mut rng, seed, &mut rows);
    rows.push(collision_row(config, &model, &qs));
    rows.extend(pull_rows(config, &model, n)?);
    if sink.is_nan() {
        eprintln!("(ignore) {sink}");
    }
    Ok(rows)
}

/// Joint values drawn uniformly within `chain`'s limits.
fn random_joints(chain: &ArmChain, rng: &mut ChaCha8Rng) -> Joints {
    let (lo, hi) = (chain.lower(), chain.upper());
    Joints::from_fn(|k, _| rng.random_range(lo[k]..hi[k]))
}

/// Times FK, FK with the Jacobian, and IK from random and from near seeds, to the tips at
/// `qs`; more joint values are drawn from `rng`. Returns a sum of the results, so that the
/// timed work cannot be optimised away.
fn kinematics_rows(
    chain: &ArmChain,
    qs: &[Joints],
    rng: &mut ChaCha8Rng,
    seed: u64,
    rows: &mut Vec<Row>,
) -> f64 {
    let n = qs.len();
    let targets: Vec<Isometry3<f64>> = qs.iter().map(|q| chain.fk(q)).collect();
    let mut sink = 0.0;
    let mut fk = time("FK (palm tip)", n * 10, |i| {
        sink += chain.fk(&qs[i % n]).translation.x;
        true
    });
    fk.success = None;
    rows.push(fk);
    let mut jac = time("FK + Jacobian 6x7", n * 10, |i| {
        sink += chain.fk_jacobian(&qs[i % n]).1[(0, 0)];
        true
    });
    jac.success = None;
    rows.push(jac);

    let solver = IkSolver::new(chain, IkOptions::default());
    let seeds: Vec<Joints> = (0..n).map(|_| random_joints(chain, rng)).collect();
    let mut ik_rng = ChaCha8Rng::seed_from_u64(seed ^ 1);
    rows.push(time("IK, random seed (reachable targets)", n, |i| {
        solver
            .solve(&targets[i], &seeds[i], None, &mut ik_rng)
            .is_ok()
    }));
    let near: Vec<Joints> = qs
        .iter()
        .map(|q| q + Joints::from_fn(|_, _| rng.random_range(-0.05..0.05)))
        .collect();
    rows.push(time("IK, near seed (±0.05 rad)", n, |i| {
        solver
            .solve(&targets[i], &near[i], None, &mut ik_rng)
            .is_ok()
    }));
    sink
}

/// Times the collision check of the right arm at `qs` (the left at home) against the table
/// and an object.
fn collision_row(config: &Config, model: &RobotModel, qs: &[Joints]) -> Row {
    let checker = CollisionChecker::new(model, 0.003);
    let t = &config.table;
    let env = Environment::with_table(t.center_xy_m, t.size_xy_m, t.thickness_m).with_object(
        robot::collision::box_object(Vector3::new(0.04, 0.03, 0.025)),
        Isometry3::translation(0.4, -0.15, 0.025),
    );
    let left = Joints::from_column_slice(&config.robot.home_left);
    let mut free = time(
        "collision check (both arms, table, object)",
        qs.len(),
        |i| {
            checker
                .check(&qs[i], &left, &env, PalmContact::default())
                .is_ok()
        },
    );
    free.name += " [success = collision-free]";
    free
}

/// Times planning one pull (`n / 100` times, at least 10) and executing its plan with physics.
fn pull_rows(config: &Config, model: &RobotModel, n: usize) -> Result<Vec<Row>, StackError> {
    let mp = MotionPlanner::with_model(model.clone(), config);
    let shape = ObjectShape::Cuboid {
        dims: [0.08, 0.06, 0.05],
    };
    let start = Isometry3::translation(0.4, -0.15, 0.025);
    let object = ObjectGeometry::from_shape(&shape, start).ok_or(StackError::Object)?;
    let p = palm(
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 0.0],
        [0.4, -0.15, 0.05],
    );
    let tr = Translation3::new(0.33, -0.1, 0.025)
        * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.3)
        * Translation3::new(-0.4, 0.15, -0.025);
    let params = SkillParams {
        skill: SkillKind::PullRight,
        palm_right: Some(p),
        palm_left: None,
        transform: tr,
    };
    let reps = (n / 100).max(10);
    let planning = time("pull: full feasibility check + trajectory", reps, |_| {
        mp.plan(&params, &object, None, 0).is_ok()
    });
    let plan = mp
        .plan(&params, &object, None, 0)
        .map_err(|e| StackError::Infeasible(e.to_string()))?;
    let mut world = SimWorld::new(config).map_err(SetupError::from)?;
    let duration = plan.waypoints.last().map(|w| w.t_s).unwrap_or(0.0);
    let exec = time(
        &format!("pull: physics execution ({duration:.1} s simulated)"),
        10,
        |_| world.reset(&shape, &start, 0.0).is_ok() && world.execute(&plan.waypoints, 0.5).is_ok(),
    );
    Ok(vec![planning, exec])
}

/// Prints the rows as a table.
pub fn print(rows: &[Row]) {
    println!("| benchmark | n | mean µs | success |");
    println!("|---|---:|---:|---:|");
    for r in rows {
        let s = r
            .success
            .map(|s| format!("{:.2} %", s * 100.0))
            .unwrap_or_else(|| "-".into());
        println!("| {} | {} | {:.3} | {} |", r.name, r.count, r.mean_us, s);
    }
}
