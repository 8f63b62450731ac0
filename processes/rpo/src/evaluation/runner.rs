//! Running planning problems through the real processes: reset the scene, let the planner plan
//! on the camera's cloud with the chosen sampler workers and execute the plan in the simulator,
//! then judge the execution against the problem's goal. Used by `rpo eval` and `rpo demo`.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Duration;

use anyhow::{Context, Result};
use iceoryx2::prelude::Service;
use nalgebra::Isometry3;
use serde::Serialize;
use shared_types::Pose7;
use shared_types::config::Config;
use shared_types::messages::{
    ContactSample, PlanBudget, PlanRequest, PlanResultHeader, PlanTimings, SamplerKind, SkillKind,
    Status,
};
use shared_types::symmetry::Symmetry;

use process_set::plan_client::PlanClient;
use process_set::world_client::{WorldClient, WorldError};
use report::stats::median;
use world::judge::{ExecutionOutcome, FailureClass, Tolerances, judge};
use world::problems::{Entry, ValidProblem};

/// How problems are run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EvalSettings {
    /// The sampler kind.
    pub sampler: SamplerKind,
    /// Planning budget per problem (s).
    pub budget_s: f64,
    /// Candidates per problem at most (0: the planner's configured cap).
    pub max_samples: u64,
    /// Seed of the searches (problem `i` uses `seed + i`).
    pub seed: u64,
    /// Settle time after placing the object (s).
    pub settle_s: f64,
}

/// One step of a found plan, as reported.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepReport {
    /// Skill name.
    pub skill: String,
    /// Subgoal transform (world frame).
    pub transform: Pose7,
    /// Right palm contact pose, if used.
    pub palm_right: Option<Pose7>,
    /// Left palm contact pose, if used.
    pub palm_left: Option<Pose7>,
    /// Whether sticking contact held in this step during the execution.
    pub sticking: Option<bool>,
}

/// Where the task's time went (s).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct TimeBreakdown {
    /// Camera → planner hop.
    pub cloud_hop_s: f64,
    /// Sampler jobs answered.
    pub sampler_jobs: u64,
    /// Transport of sampler jobs (job and result hops, see `PlanTimings`).
    pub sampler_transport_s: f64,
    /// The part of the sampler transport the planner waited for (see `PlanTimings`).
    pub sampler_waited_transport_s: f64,
    /// Sampler round trips (sent → read; includes the workers' queues and the time results
    /// waited while the planner checked feasibility).
    pub sampler_round_trip_s: f64,
    /// Sampler compute.
    pub sampler_compute_s: f64,
    /// Registration jobs answered.
    pub registration_jobs: u64,
    /// Transport of registration jobs.
    pub registration_transport_s: f64,
    /// The part of the registration transport the planner waited for.
    pub registration_waited_transport_s: f64,
    /// Registration round trips.
    pub registration_round_trip_s: f64,
    /// Registration compute.
    pub registration_compute_s: f64,
    /// Feasibility checks in the planner.
    pub feasibility_s: f64,
    /// Transport of the execution (round trip minus the simulator's compute).
    pub execute_transport_s: f64,
    /// The simulator's compute.
    pub execute_compute_s: f64,
    /// Jobs re-sent to another worker.
    pub resent_jobs: u64,
    /// Jobs dropped as poison (sent `planner.job_attempts` times, never answered).
    pub dropped_jobs: u64,
}

/// The outcome of one problem (the results file's entry).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProblemResult {
    /// Problem id.
    pub id: String,
    /// Whether the problem could run (an invalid one, e.g. a second problem with the same id,
    /// counts in no rate; its reason says why).
    pub valid: bool,
    /// Skeleton short name.
    pub skeleton: String,
    /// Whether a plan reaching the goal was found within the budget.
    pub planned: bool,
    /// Planning wall time (s).
    pub planning_time_s: f64,
    /// Candidates evaluated.
    pub samples: u64,
    /// Whether the plan was executed.
    pub executed: bool,
    /// Final object position error against the goal (m), when executed.
    pub pos_error_m: Option<f64>,
    /// Final object orientation error against the goal (rad), when executed.
    pub ori_error_rad: Option<f64>,
    /// Whether sticking contact held through every step of the execution.
    pub sticking_contact: bool,
    /// Whether the executed object ended within the planner's goal tolerances.
    pub goal_reached: bool,
    /// Why it failed (invalid problem, no plan in budget, execution failure); `None` on success.
    pub reason: Option<String>,
    /// The class of an executed plan that missed its goal: `left_table`, `physics_diverged`,
    /// `toppled`, `contact_lost` or `slipped` (`None` when it reached it or never ran).
    pub failure_class: Option<FailureClass>,
    /// The plan.
    pub steps: Vec<StepReport>,
    /// Time breakdown of the task.
    pub timings: TimeBreakdown,
}

impl ProblemResult {
    /// A valid problem that failed before any plan, for `reason`.
    pub fn failed(id: &str, skeleton: &str, reason: String) -> ProblemResult {
        ProblemResult {
            id: id.to_string(),
            valid: true,
            skeleton: skeleton.to_string(),
            planned: false,
            planning_time_s: 0.0,
            samples: 0,
            executed: false,
            pos_error_m: None,
            ori_error_rad: None,
            sticking_contact: false,
            goal_reached: false,
            reason: Some(reason),
            failure_class: None,
            steps: Vec::new(),
            timings: TimeBreakdown::default(),
        }
    }
}

/// The per-skeleton summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SkeletonSummary {
    /// Problems in the file.
    pub problems: usize,
    /// Problems that could run (valid).
    pub valid: usize,
    /// Planned / valid.
    pub planning_success: f64,
    /// Executed with sticking contact in every step / executed.
    pub sticking_contact_success: f64,
    /// Executed and within the goal tolerances / executed.
    pub goal_reached_rate: f64,
    /// Median planning time of the planned problems (s).
    pub median_planning_time_s: Option<f64>,
    /// Median samples of the planned problems.
    pub median_samples: Option<f64>,
    /// Median samples over every valid problem (planned or not).
    pub median_samples_all: Option<f64>,
    /// Executed plans that missed the goal, by failure class.
    pub failure_classes: BTreeMap<&'static str, usize>,
}

/// Summaries per skeleton (and `all`).
pub fn summarize(results: &[ProblemResult]) -> BTreeMap<String, SkeletonSummary> {
    let mut groups: BTreeMap<String, Vec<&ProblemResult>> = BTreeMap::new();
    for r in results {
        groups.entry(r.skeleton.clone()).or_default().push(r);
        groups.entry("all".into()).or_default().push(r);
    }
    groups
        .into_iter()
        .map(|(name, rs)| {
            let valid: Vec<&&ProblemResult> = rs.iter().filter(|r| r.valid).collect();
            let planned: Vec<&&&ProblemResult> = valid.iter().filter(|r| r.planned).collect();
            let executed: Vec<&&&ProblemResult> = valid.iter().filter(|r| r.executed).collect();
            let rate = |n: usize, d: usize| if d == 0 { 0.0 } else { n as f64 / d as f64 };
            let summary = SkeletonSummary {
                problems: rs.len(),
                valid: valid.len(),
                planning_success: rate(planned.len(), valid.len()),
                sticking_contact_success: rate(
                    executed.iter().filter(|r| r.sticking_contact).count(),
                    executed.len(),
                ),
                goal_reached_rate: rate(
                    executed.iter().filter(|r| r.goal_reached).count(),
                    executed.len(),
                ),
                median_planning_time_s: median(planned.iter().map(|r| r.planning_time_s)),
                median_samples: median(planned.iter().map(|r| r.samples as f64)),
                median_samples_all: median(valid.iter().map(|r| r.samples as f64)),
                failure_classes: executed.iter().filter_map(|r| r.failure_class).fold(
                    BTreeMap::new(),
                    |mut m, c| {
                        *m.entry(c.name()).or_insert(0) += 1;
                        m
                    },
                ),
            };
            (name, summary)
        })
        .collect()
}

/// Runs one valid problem through the processes.
pub fn run_problem<S: Service>(
    world: &mut WorldClient<S>,
    planner: &mut PlanClient<S>,
    problem: &ValidProblem,
    settings: &EvalSettings,
    seed: u64,
    config: &Config,
) -> ProblemResult {
    let p = &problem.problem;
    let fail = |why: String| ProblemResult::failed(&p.id, &problem.skeleton_name, why);
    let captured = match world.reset_and_capture(&p.object, &p.start, settings.settle_s) {
        Ok(c) => c,
        Err(e) => return fail(format!("scene reset: {e}")),
    };
    let goal = p.goal.to_isometry();
    let budget = PlanBudget {
        budget_s: settings.budget_s,
        max_samples: settings.max_samples,
    };
    let request = PlanRequest::for_problem(
        captured.trace_id,
        &captured.settled,
        &goal,
        &problem.skills,
        Some(settings.sampler),
        budget,
        seed,
    )
    .with_symmetry(&Symmetry::of_shape(&p.object), &captured.settled);
    // The planner's budget, the execution (a few simulated seconds per step) and the deadlines.
    let timeout = Duration::from_secs_f64(settings.budget_s)
        + config.request_timeout() * 2
        + Duration::from_secs(30 * problem.skills.len() as u64);
    let (result, contacts) = match planner.plan(request, timeout) {
        Ok(r) => r,
        Err(e) => return fail(format!("planner: {}", WorldError::from(e))),
    };
    judge_result(problem, &captured.settled, &goal, &result, contacts, config)
}

/// Turns the planner's answer into a result, judging the execution.
pub fn judge_result(
    problem: &ValidProblem,
    start: &Isometry3<f64>,
    goal: &Isometry3<f64>,
    result: &PlanResultHeader,
    contacts: Vec<ContactSample>,
    config: &Config,
) -> ProblemResult {
    let p = &problem.problem;
    let mut out = ProblemResult {
        planning_time_s: seconds(result.timings.planning_ns),
        samples: result.samples,
        timings: time_breakdown(&result.timings),
        ..ProblemResult::failed(&p.id, &problem.skeleton_name, String::new())
    };
    let reason = result.reason.as_str();
    out.reason = (!reason.is_empty()).then(|| reason.to_string());
    if result.status != Status::Ok as u32 {
        if out.reason.is_none() {
            out.reason = Some(format!("planner status {}", result.status));
        }
        return out;
    }
    out.planned = result.planned();
    let (skills, intended) = step_reports(result, &mut out.steps);
    if !result.executed() {
        return out;
    }
    out.executed = true;
    let report = simulator::ExecutionReport {
        start_pose: result.start_pose.to_isometry(),
        final_pose: result.final_pose.to_isometry(),
        samples: contacts,
        max_object_speed_mps: result.max_object_speed_mps,
        lowest_z_m: result.lowest_z_m,
    };
    let tolerances = Tolerances::from_config(config);
    let symmetry = Symmetry::of_shape(&p.object);
    let outcome = judge(start, &report, &intended, &skills, &tolerances, &symmetry);
    for (step, contact) in out.steps.iter_mut().zip(&outcome.steps) {
        step.sticking = Some(contact.held);
    }
    out.sticking_contact = outcome.sticking && outcome.sane;
    let end = &report.final_pose;
    let goal = symmetry.nearest_pose(goal, end);
    let pos = (end.translation.vector - goal.translation.vector).norm();
    let ori = end.rotation.angle_to(&goal.rotation);
    out.pos_error_m = Some(pos);
    out.ori_error_rad = Some(ori);
    out.goal_reached =
        pos < config.planner.goal_pos_tol_m && ori < config.planner.goal_ori_tol_deg.to_radians();
    if !out.goal_reached {
        out.failure_class = outcome
            .failure(
                config.planner.goal_pos_tol_m,
                config.planner.goal_ori_tol_deg.to_radians(),
            )
            .or(Some(FailureClass::Slipped));
    }
    if out.reason.is_none() {
        out.reason = execution_failure(&outcome, out.goal_reached, pos, ori);
    }
    out
}

/// Nanoseconds in seconds.
fn seconds(ns: u64) -> f64 {
    ns as f64 * 1e-9
}

/// The planner's timings in seconds.
fn time_breakdown(t: &PlanTimings) -> TimeBreakdown {
    let s = seconds;
    TimeBreakdown {
        cloud_hop_s: s(t.cloud_hop_ns),
        sampler_jobs: t.sampler_jobs,
        sampler_transport_s: s(t.sampler_transport_ns),
        sampler_waited_transport_s: s(t.sampler_waited_transport_ns),
        sampler_round_trip_s: s(t.sampler_round_trip_ns),
        sampler_compute_s: s(t.sampler_compute_ns),
        registration_jobs: t.registration_jobs,
        registration_transport_s: s(t.registration_transport_ns),
        registration_waited_transport_s: s(t.registration_waited_transport_ns),
        registration_round_trip_s: s(t.registration_round_trip_ns),
        registration_compute_s: s(t.registration_compute_ns),
        feasibility_s: s(t.feasibility_ns),
        execute_transport_s: s(t.execute_round_trip_ns.saturating_sub(t.execute_compute_ns)),
        execute_compute_s: s(t.execute_compute_ns),
        resent_jobs: t.resent_jobs,
        dropped_jobs: t.dropped_jobs,
    }
}

/// Reports the planned steps into `steps`; the skills of the steps (those known) and the
/// subgoal of the whole plan (the steps' transforms composed).
fn step_reports(
    result: &PlanResultHeader,
    steps: &mut Vec<StepReport>,
) -> (Vec<SkillKind>, Isometry3<f64>) {
    let n = (result.n_steps as usize).min(result.steps.len());
    let skills: Vec<SkillKind> = result.steps[..n]
        .iter()
        .filter_map(|s| SkillKind::from_code(s.skill))
        .collect();
    let mut intended = Isometry3::identity();
    for step in &result.steps[..n] {
        let skill = SkillKind::from_code(step.skill);
        let (right, left) = match skill {
            Some(SkillKind::Grasp) => (true, true),
            Some(SkillKind::PullRight | SkillKind::PushRight) => (true, false),
            _ => (false, true),
        };
        intended = step.transform.to_isometry() * intended;
        steps.push(StepReport {
            skill: skill.map_or("?", |s| s.name()).to_string(),
            transform: step.transform,
            palm_right: right.then_some(step.palm_right),
            palm_left: left.then_some(step.palm_left),
            sticking: None,
        });
    }
    (skills, intended)
}

/// Why a judged execution failed, if it did: it ended `pos` m / `ori` rad from the goal.
fn execution_failure(
    outcome: &ExecutionOutcome,
    goal_reached: bool,
    pos: f64,
    ori: f64,
) -> Option<String> {
    if outcome.left_table {
        Some("execution: the object left the table".into())
    } else if !outcome.speed_ok {
        Some(format!(
            "execution: the physics diverged (the object moved at {:.1} m/s)",
            outcome.max_speed_mps
        ))
    } else if !outcome.sane {
        Some(format!(
            "execution: the physics diverged (the object sank {:.1} mm into the table)",
            -outcome.lowest_z_m * 1e3
        ))
    } else if !outcome.sticking {
        Some("execution: sticking contact lost".into())
    } else if !goal_reached {
        Some(format!(
            "execution: ended {:.1} mm / {:.1} deg from the goal",
            pos * 1e3,
            ori.to_degrees()
        ))
    } else {
        None
    }
}

/// The results file: settings, results in problem order, summary per skeleton.
pub fn write_results(
    path: &Path,
    settings: &EvalSettings,
    problems_path: &str,
    config: &Config,
    results: &[ProblemResult],
    complete: bool,
) -> Result<()> {
    let doc = serde_json::json!({
        "config": {
            "problems": problems_path,
            "eval": settings,
            "complete": complete,
            "pipeline": config,
        },
        "results": results,
        "summary": summarize(results),
    });
    shared_types::output::write_atomic(path, serde_json::to_string_pretty(&doc)?.as_bytes())
        .with_context(|| format!("writing {}", path.display()))
}

/// The results of invalid entries (they keep their place in the file's order).
pub fn invalid_result(entry: &Entry) -> Option<ProblemResult> {
    match entry {
        Entry::Valid(_) => None,
        Entry::Invalid {
            id,
            skeleton_name,
            reason,
        } => Some(ProblemResult {
            valid: false,
            ..ProblemResult::failed(id, skeleton_name, format!("invalid problem: {reason}"))
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn result(
        id: &str,
        skeleton: &str,
        planned: bool,
        sticking: bool,
        samples: u64,
    ) -> ProblemResult {
        ProblemResult {
            planned,
            executed: planned,
            sticking_contact: sticking,
            goal_reached: sticking,
            samples,
            planning_time_s: samples as f64,
            ..ProblemResult::failed(id, skeleton, String::new())
        }
    }

    #[test]
    fn summary_rates_and_medians_per_skeleton() {
        let results = vec![
            result("a", "pg", true, true, 10),
            result("b", "pg", true, false, 30),
            result("c", "pg", false, false, 100),
            result("d", "gp", false, false, 50),
            ProblemResult {
                valid: false,
                ..result("bad", "gp", false, false, 0)
            },
        ];
        let s = summarize(&results);
        let pg = &s["pg"];
        assert_eq!((pg.problems, pg.valid), (3, 3));
        assert!((pg.planning_success - 2.0 / 3.0).abs() < 1e-12);
        assert!((pg.sticking_contact_success - 0.5).abs() < 1e-12);
        assert_eq!(pg.median_samples, Some(20.0));
        assert_eq!(pg.median_samples_all, Some(30.0));
        let gp = &s["gp"];
        assert_eq!((gp.problems, gp.valid), (2, 1));
        assert_eq!(gp.planning_success, 0.0);
        assert_eq!(gp.median_planning_time_s, None);
        assert_eq!(s["all"].problems, 5);
    }

    /// A file with the same id twice: the second copy is invalid, the first still counts (both
    /// were filtered out by id, and the summary read `| all | 2 | 0 | 0.00 |`).
    #[test]
    fn a_duplicate_id_leaves_the_first_copy_counted() {
        let first = result("p1", "pull", true, true, 10);
        let second = ProblemResult {
            valid: false,
            ..result("p1", "pull", false, false, 0)
        };
        let s = summarize(&[first, second]);
        let all = &s["all"];
        assert_eq!((all.problems, all.valid), (2, 1));
        assert_eq!(all.planning_success, 1.0);
        assert_eq!(all.sticking_contact_success, 1.0);
    }

    /// A diverged execution's reason says which bound it broke and by how much.
    #[test]
    fn a_diverged_execution_names_the_speed_or_the_depth() {
        let sane = ExecutionOutcome {
            achieved: Isometry3::identity(),
            pos_error_m: 0.0,
            ori_error_rad: 0.0,
            on_intended_face: true,
            steps: Vec::new(),
            sticking: true,
            max_speed_mps: 0.2,
            lowest_z_m: 0.0,
            speed_ok: true,
            above_table: true,
            sane: true,
            left_table: false,
        };
        assert_eq!(execution_failure(&sane, true, 0.0, 0.0), None);
        let fast = ExecutionOutcome {
            max_speed_mps: 4.26,
            speed_ok: false,
            sane: false,
            ..sane.clone()
        };
        let why = execution_failure(&fast, true, 0.0, 0.0).unwrap();
        assert!(why.contains("moved at 4.3 m/s"), "{why}");
        let deep = ExecutionOutcome {
            lowest_z_m: -0.0071,
            above_table: false,
            sane: false,
            ..sane
        };
        let why = execution_failure(&deep, true, 0.0, 0.0).unwrap();
        assert!(why.contains("sank 7.1 mm into the table"), "{why}");
    }
}
