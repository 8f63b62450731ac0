//! Planning end to end through the real processes: `rpo problems` and `rpo eval` launch the
//! simulator, camera, planner, registration and sampler workers, plan each problem on the
//! camera's cloud, execute it in the simulator and judge it. Also: a bad problem among good ones,
//! and a sampler worker killed with SIGKILL in the middle of a run (its jobs re-sent).

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use common::{bin, nodes_under, rpo, run_with_timeout, unique_prefix};
use serde_json::Value;

const T: Duration = Duration::from_secs(600);

struct Scratch {
    dir: PathBuf,
    prefix: String,
}

impl Scratch {
    fn new(tag: &str) -> Scratch {
        let prefix = unique_prefix(tag);
        let dir = std::env::temp_dir().join(&prefix);
        std::fs::create_dir_all(&dir).unwrap();
        Scratch { dir, prefix }
    }

    fn set(&self) -> String {
        format!("ipc.service_prefix={}", self.prefix)
    }

    fn path(&self, name: &str) -> String {
        self.dir.join(name).display().to_string()
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn read_json(path: &str) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn eval(s: &Scratch, problems: &str, extra: &[&str]) -> (std::process::Output, Value) {
    let out_path = s.path("results.json");
    let set = s.set();
    let mut args = vec![
        "--set",
        &set,
        "--set",
        "physics.settle_s=0.3",
        "eval",
        "--problems",
        problems,
        "--out",
        &out_path,
    ];
    args.extend_from_slice(extra);
    let out = rpo(&args, T);
    let results = if Path::new(&out_path).exists() {
        read_json(&out_path)
    } else {
        Value::Null
    };
    (out, results)
}

fn write_problems(s: &Scratch, name: &str, problems: Value) -> String {
    let path = s.path(name);
    std::fs::write(
        &path,
        serde_json::json!({ "problems": problems }).to_string(),
    )
    .unwrap();
    path
}

/// A cuboid of a test-split size resting on its largest face.
fn pull_problem(id: &str, start: [f64; 2], goal: [f64; 2], yaw: f64) -> Value {
    let (s, c) = (yaw / 2.0).sin_cos();
    serde_json::json!({
        "id": id,
        "object": {"shape": "cuboid", "dims": [0.065, 0.085, 0.05]},
        "start": {"pos": [start[0], start[1], 0.025], "quat_xyzw": [0.0, 0.0, 0.0, 1.0]},
        "goal": {"pos": [goal[0], goal[1], 0.025], "quat_xyzw": [0.0, 0.0, s, c]},
        "skeleton": ["pull_right"],
    })
}

/// How many results the results file at `path` holds so far (0 while it is missing).
fn results_written(path: &str) -> usize {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|t| serde_json::from_str::<Value>(&t).ok())
        .map_or(0, |v| v["results"].as_array().map_or(0, |a| a.len()))
}

/// Waits until the running `eval` has written `n` results.
fn wait_for_results(eval: &mut std::process::Child, path: &str, n: usize, start: Instant) {
    while results_written(path) < n {
        assert!(start.elapsed() < T, "eval made no progress");
        if let Some(status) = eval.try_wait().unwrap() {
            panic!("eval ended early: {status}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Sends signal `sig` (e.g. `TERM`) to process `pid`.
fn send_signal(sig: &str, pid: &str) {
    let sent = Command::new("kill")
        .args([&format!("-{sig}"), pid])
        .status()
        .unwrap();
    assert!(sent.success(), "kill -{sig} {pid}");
}

/// Waits for `eval` to end (within `limit`) and returns its status and stderr.
fn wait_for_exit(
    eval: &mut std::process::Child,
    limit: Duration,
    what: &str,
) -> (std::process::ExitStatus, String) {
    let start = Instant::now();
    let status = loop {
        if let Some(status) = eval.try_wait().unwrap() {
            break status;
        }
        assert!(start.elapsed() < limit, "{what}");
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut stderr = String::new();
    std::io::Read::read_to_string(eval.stderr.as_mut().unwrap(), &mut stderr).unwrap();
    (status, stderr)
}

fn assert_success(r: &Value) {
    assert_eq!(r["planned"], true, "{r}");
    assert_eq!(r["executed"], true, "{r}");
    assert_eq!(r["sticking_contact"], true, "{r}");
    assert_eq!(r["goal_reached"], true, "{r}");
    assert!(r["reason"].is_null(), "{r}");
    assert!(r["pos_error_m"].as_f64().unwrap() < 0.05, "{r}");
}

#[test]
fn pull_problems_are_planned_and_executed_and_bad_or_unsampleable_ones_get_their_reason() {
    let s = Scratch::new("plan1");
    let bad = pull_problem("off-table", [0.3, -0.15], [2.0, 0.0], 0.0);
    let problems = write_problems(
        &s,
        "problems.json",
        serde_json::json!([
            pull_problem("pull-a", [0.32, -0.15], [0.38, -0.1], 0.4),
            bad,
            pull_problem("pull-b", [0.4, -0.05], [0.35, -0.15], -0.3),
            // Standing on its 3 × 7 cm end: no palm fits on the top face, so every sampler job
            // comes back empty and the task ends long before its budget.
            {
                "id": "no-top-face",
                "object": {"shape": "cuboid", "dims": [0.03, 0.07, 0.135]},
                "start": {"pos": [0.41, 0.04, 0.0675], "quat_xyzw": [0.0, 0.0, 0.0, 1.0]},
                "goal": {"pos": [0.45, 0.0, 0.0675], "quat_xyzw": [0.0, 0.0, 0.0, 1.0]},
                "skeleton": ["pull_right"],
            },
        ]),
    );
    let (out, results) = eval(
        &s,
        &problems,
        &["--sampler", "heuristic", "--budget-s", "20", "--seed", "1"],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rs = results["results"].as_array().unwrap();
    assert_eq!(rs.len(), 4);
    assert_eq!(rs[1]["id"], "off-table");
    assert_eq!(rs[1]["planned"], false);
    assert!(
        rs[1]["reason"].as_str().unwrap().contains("off the table"),
        "{}",
        rs[1]
    );
    assert_success(&rs[0]);
    assert_success(&rs[2]);
    assert_eq!(rs[3]["planned"], false);
    assert!(
        rs[3]["reason"]
            .as_str()
            .unwrap()
            .starts_with("no node left to sample"),
        "{}",
        rs[3]
    );
    assert!(
        rs[3]["planning_time_s"].as_f64().unwrap() < 10.0,
        "{}",
        rs[3]
    );
    assert_eq!(results["summary"]["p"]["valid"], 3);
    assert!(
        (results["summary"]["p"]["planning_success"]
            .as_f64()
            .unwrap()
            - 2.0 / 3.0)
            .abs()
            < 1e-9
    );
    assert_eq!(results["config"]["complete"], true);
    // Everything the run started is gone again.
    assert!(
        nodes_under(&s.prefix).is_empty(),
        "{:?}",
        nodes_under(&s.prefix)
    );
}

#[test]
fn a_pull_then_grasp_problem_is_planned_and_executed() {
    let s = Scratch::new("plan2");
    let q = std::f64::consts::FRAC_1_SQRT_2;
    // Tall enough for the palms to grasp it clear of the table before and after the turn.
    let problems = write_problems(
        &s,
        "problems.json",
        serde_json::json!([{
            "id": "pg",
            "object": {"shape": "cuboid", "dims": [0.075, 0.065, 0.08]},
            "start": {"pos": [0.38, -0.05, 0.04], "quat_xyzw": [0.0, 0.0, 0.0, 1.0]},
            // A quarter turn about y: the object ends on its x face.
            "goal": {"pos": [0.4, 0.0, 0.0375], "quat_xyzw": [0.0, q, 0.0, q]},
            "skeleton": ["pull_right", "grasp"],
        }]),
    );
    let (out, results) = eval(
        &s,
        &problems,
        &["--sampler", "heuristic", "--budget-s", "60", "--seed", "1"],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r = &results["results"][0];
    assert_eq!(r["planned"], true, "{r}");
    assert_eq!(r["executed"], true, "{r}");
    assert_eq!(r["steps"].as_array().unwrap().len(), 2, "{r}");
    assert_eq!(r["steps"][1]["skill"], "grasp", "{r}");
    assert!(r["pos_error_m"].as_f64().unwrap() < 0.05, "{r}");
}

#[test]
fn a_sampler_killed_mid_run_loses_no_problem() {
    let s = Scratch::new("kill");
    let set = s.set();
    let run_dir = s.dir.join("run");
    // The whole set with two uniform samplers, detached, so the test knows their pids.
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/launch.sh");
    let bin_dir = bin("rpo").parent().unwrap().to_path_buf();
    let launch = |args: &[&str]| {
        run_with_timeout(
            Command::new("bash")
                .arg(&script)
                .args(args)
                .env("RPO_BIN_DIR", &bin_dir)
                .env("RPO_RUN_DIR", &run_dir),
            T,
        )
    };
    let workers = r#"sampler.workers=["uniform","uniform"]"#;
    let out = launch(&["--detach", "--set", &set, "--set", workers]);
    // A failing assertion below still ends the detached set.
    let _kill = common::KillOnDrop::new(&[&s.prefix]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let problems = s.path("problems.json");
    let out = rpo(
        &[
            "--set",
            &set,
            "problems",
            "--skeleton",
            "pull_right",
            "--objects",
            "2",
            "--per-object",
            "3",
            "--seed",
            "5",
            "--out",
            &problems,
        ],
        T,
    );
    assert!(out.status.success());

    let results_path = s.path("results.json");
    let mut eval = Command::new(bin("rpo"))
        .args([
            "--set",
            &set,
            "--set",
            workers,
            "--set",
            "physics.settle_s=0.3",
            "eval",
            "--problems",
            &problems,
            "--sampler",
            "uniform",
            "--samplers",
            "2",
            "--budget-s",
            "10",
            "--out",
            &results_path,
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Kill one sampler once two problems are done.
    let start = Instant::now();
    wait_for_results(&mut eval, &results_path, 2, start);
    // The pid file's first word is the pid (then its start time and name).
    let pid_file = std::fs::read_to_string(run_dir.join("sampler-uniform-0.pid")).unwrap();
    let pid = pid_file.split_whitespace().next().unwrap().to_string();
    send_signal("KILL", &pid);
    let (status, stderr) = wait_for_exit(&mut eval, T, "eval hangs after the kill");
    assert!(status.success(), "{stderr}");
    let results = read_json(&results_path);
    let rs = results["results"].as_array().unwrap();
    assert_eq!(rs.len(), 6, "every problem has a result");
    for r in rs {
        // A problem may fail to plan, but never for want of an answer.
        let reason = r["reason"].as_str().unwrap_or("");
        assert!(
            !reason.contains("planner:") && !reason.contains("no sampler worker"),
            "{r}"
        );
    }
    let planned = rs.iter().filter(|r| r["planned"] == true).count();
    assert!(planned >= 4, "{planned} of 6 planned: {results}");

    let out = launch(&["stop", "--set", &set]);
    assert!(out.status.success());
    assert!(
        nodes_under(&s.prefix).is_empty(),
        "{:?}",
        nodes_under(&s.prefix)
    );
}

/// A cuboid asked to end on another face by a pull alone, which only slides and turns it on the
/// table: the search draws and checks candidates until its budget is spent, so the samplers are
/// kept busy for all of it.
fn unreachable_pull_problem(id: &str, start: [f64; 2]) -> Value {
    let q = std::f64::consts::FRAC_1_SQRT_2;
    serde_json::json!({
        "id": id,
        "object": {"shape": "cuboid", "dims": [0.065, 0.085, 0.05]},
        "start": {"pos": [start[0], start[1], 0.025], "quat_xyzw": [0.0, 0.0, 0.0, 1.0]},
        "goal": {"pos": [start[0], start[1], 0.0325], "quat_xyzw": [0.0, q, 0.0, q]},
        "skeleton": ["pull_right"],
    })
}

/// The pid of an alive iceoryx2 node whose name starts with `<prefix>/<start>`.
fn pid_of_node_starting(prefix: &str, start: &str) -> Option<u32> {
    use iceoryx2::node::NodeView;
    use iceoryx2::prelude::*;
    let wanted = format!("{prefix}/{start}");
    let mut pid = None;
    let _ = Node::<ipc::Service>::list(Config::global_config(), |state| {
        if let NodeState::Alive(v) = &state
            && let Some(d) = v.details()
            && d.name().to_string().starts_with(&wanted)
        {
            pid = Some(d.process_id().value() as u32);
        }
        CallbackProgression::Continue
    });
    pid
}

/// What [`signal_a_busy_sampler`] saw.
struct BusyRun {
    /// The signalled sampler's pid.
    pid: u32,
    status: std::process::ExitStatus,
    stderr: String,
    /// Whether the signalled sampler still ran once the eval had ended.
    outlived_the_eval: bool,
    /// The problems' results, in order.
    results: Vec<Value>,
}

/// Two unsolvable 10 s pull tasks keep both uniform samplers busy (the job deadline is set far
/// out, so a re-send can only come from a worker's death or silence); 3 s into the second task
/// one sampler gets `signal`, and the eval runs to its end.
fn signal_a_busy_sampler(s: &Scratch, signal: &str) -> BusyRun {
    let problems = write_problems(
        s,
        "problems.json",
        serde_json::json!([
            unreachable_pull_problem("flip-a", [0.40, 0.0]),
            unreachable_pull_problem("flip-b", [0.38, -0.05]),
        ]),
    );
    let results_path = s.path("results.json");
    let set = s.set();
    let mut eval = Command::new(bin("rpo"))
        .args([
            "--set",
            &set,
            "--set",
            "physics.settle_s=0.3",
            "--set",
            "planner.job_deadline_s=60",
            "eval",
            "--problems",
            &problems,
            "--sampler",
            "uniform",
            "--samplers",
            "2",
            "--budget-s",
            "10",
            "--out",
            &results_path,
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // The second task starts within a second of the first result (a reset and a capture) and
    // runs 10 s: 3 s after that result it is well under way.
    wait_for_results(&mut eval, &results_path, 1, Instant::now());
    std::thread::sleep(Duration::from_secs(3));
    assert_eq!(results_written(&results_path), 1, "the second task runs");
    let pid = pid_of_node_starting(&s.prefix, "sampler-").expect("a sampler's node");
    send_signal(signal, &pid.to_string());
    let (status, stderr) = wait_for_exit(&mut eval, T, "eval hangs after the signal");
    let alive = Command::new("kill")
        .args(["-0", &pid.to_string()])
        .stderr(std::process::Stdio::null())
        .status()
        .unwrap()
        .success();
    let outlived_the_eval = alive && !is_zombie(pid);
    // Whatever happened, a stopped process must not outlive the test.
    let _ = Command::new("kill")
        .args(["-KILL", &pid.to_string()])
        .stderr(std::process::Stdio::null())
        .status();
    let results = read_json(&results_path)["results"]
        .as_array()
        .cloned()
        .unwrap_or_default();
    BusyRun {
        pid,
        status,
        stderr,
        outlived_the_eval,
        results,
    }
}

/// The second problem's result, once every problem has exactly one; it re-sent at least one
/// job and dropped none.
fn resent_and_none_dropped(run: &BusyRun) -> &Value {
    let ids: Vec<&str> = run
        .results
        .iter()
        .map(|r| r["id"].as_str().unwrap())
        .collect();
    assert_eq!(ids, ["flip-a", "flip-b"], "every problem has one result");
    let second = &run.results[1];
    let resent = second["timings"]["resent_jobs"].as_u64().unwrap();
    assert!(resent >= 1, "no job re-sent: {second}");
    assert_eq!(second["timings"]["dropped_jobs"], 0, "{second}");
    second
}

/// Issue 14, defect 5: the kill tests never showed that a job was re-sent (pull problems plan
/// within milliseconds, so a killed worker rarely held one). Here both samplers are busy for a
/// whole 10 s task when one is SIGKILLed 3 s into it: the jobs it held are re-sent to the other,
/// none is dropped, and the task runs to its budget.
#[test]
fn a_sampler_killed_in_the_middle_of_a_busy_task_has_its_jobs_re_sent() {
    let s = Scratch::new("resend");
    let run = signal_a_busy_sampler(&s, "KILL");
    assert!(run.status.success(), "{}", run.stderr);
    assert!(
        run.stderr.contains("died (killed by signal 9)"),
        "{}",
        run.stderr
    );
    let killed = resent_and_none_dropped(&run);
    let reason = killed["reason"].as_str().unwrap_or("");
    assert!(reason.contains("budget of 10.0 s spent"), "{killed}");
    assert!(
        nodes_under(&s.prefix).is_empty(),
        "{:?}",
        nodes_under(&s.prefix)
    );
}

/// Issue 14, poison jobs: a worker that hangs (here SIGSTOPped in the middle of a busy task, so
/// it holds jobs and sends no heartbeat) is presumed dead by the planner, which re-sends its
/// jobs, and is killed and replaced by the supervisor; every problem still gets one result.
#[test]
fn a_hung_sampler_is_replaced_and_its_jobs_are_re_sent() {
    let s = Scratch::new("hung");
    let run = signal_a_busy_sampler(&s, "STOP");
    let (pid, stderr) = (run.pid, &run.stderr);
    assert!(run.status.success(), "{stderr}");
    assert!(
        stderr.contains(&format!("(pid {pid}) stopped its heartbeat; replacing it")),
        "{stderr}"
    );
    assert!(
        stderr.contains("restarted (pid"),
        "no replacement started: {stderr}"
    );
    assert!(!run.outlived_the_eval, "the hung sampler {pid} still runs");
    resent_and_none_dropped(&run);
    assert!(
        nodes_under(&s.prefix).is_empty(),
        "{:?}",
        nodes_under(&s.prefix)
    );
}

/// Whether process `pid` has ended and waits to be reaped.
fn is_zombie(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .ok()
        .and_then(|s| {
            s.rsplit(')')
                .next()
                .map(|r| r.trim_start().starts_with('Z'))
        })
        .unwrap_or(true)
}

/// The pid of the alive iceoryx2 node `<prefix>/<name>`.
fn pid_of_node(prefix: &str, name: &str) -> Option<u32> {
    use iceoryx2::node::NodeView;
    use iceoryx2::prelude::*;
    let wanted = format!("{prefix}/{name}");
    let mut pid = None;
    let _ = Node::<ipc::Service>::list(Config::global_config(), |state| {
        if let NodeState::Alive(v) = &state
            && let Some(d) = v.details()
            && d.name().to_string() == wanted
        {
            pid = Some(d.process_id().value() as u32);
        }
        CallbackProgression::Continue
    });
    pid
}

/// Issue 14, defect 2: a SIGKILLed planner made every later problem wait its full timeout and
/// `rpo eval` exited 0. Now its death is noticed, it is restarted, the interrupted problem runs
/// once more, and every problem has exactly one result.
#[test]
fn a_planner_killed_mid_run_is_restarted_and_no_problem_waits_for_it() {
    let s = Scratch::new("killplanner");
    let problems = write_problems(
        &s,
        "problems.json",
        serde_json::json!([
            pull_problem("pull-a", [0.32, -0.15], [0.38, -0.1], 0.4),
            pull_problem("pull-b", [0.4, -0.05], [0.35, -0.15], -0.3),
            pull_problem("pull-c", [0.32, -0.15], [0.38, -0.1], 0.4),
            pull_problem("pull-d", [0.4, -0.05], [0.35, -0.15], -0.3),
            pull_problem("pull-e", [0.32, -0.15], [0.38, -0.1], 0.4),
            pull_problem("pull-f", [0.4, -0.05], [0.35, -0.15], -0.3),
        ]),
    );
    let results_path = s.path("results.json");
    let set = s.set();
    let mut eval = Command::new(bin("rpo"))
        .args([
            "--set",
            &set,
            "--set",
            "physics.settle_s=0.3",
            "eval",
            "--problems",
            &problems,
            "--sampler",
            "heuristic",
            "--budget-s",
            "20",
            "--out",
            &results_path,
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    wait_for_results(&mut eval, &results_path, 1, Instant::now());
    let pid = pid_of_node(&s.prefix, "planner").expect("the planner's node");
    send_signal("KILL", &pid.to_string());
    let (status, stderr) = wait_for_exit(&mut eval, T, "eval hangs after the planner died");
    assert!(status.success(), "{stderr}");
    assert!(
        stderr.contains("planner died (killed by signal 9)"),
        "{stderr}"
    );
    assert!(stderr.contains("planner restarted"), "{stderr}");
    let results = read_json(&results_path);
    let rs = results["results"].as_array().unwrap();
    let ids: Vec<&str> = rs.iter().map(|r| r["id"].as_str().unwrap()).collect();
    assert_eq!(
        ids,
        ["pull-a", "pull-b", "pull-c", "pull-d", "pull-e", "pull-f"],
        "every problem has exactly one result"
    );
    for r in rs {
        let reason = r["reason"].as_str().unwrap_or("");
        assert!(!reason.contains("no message on"), "waited out: {r}");
    }
    assert!(
        nodes_under(&s.prefix).is_empty(),
        "{:?}",
        nodes_under(&s.prefix)
    );
}

/// Issue 14, defect 2: a sampler worker that exits at start (its model file missing) was waited
/// for until the 60 s readiness deadline; its exit is reported at once, with its reason.
#[test]
fn a_worker_that_exits_at_start_is_reported_at_once() {
    let s = Scratch::new("deadworker");
    let problems = write_problems(
        &s,
        "problems.json",
        serde_json::json!([pull_problem("pull-a", [0.32, -0.15], [0.38, -0.1], 0.4)]),
    );
    let set = s.set();
    let missing = format!("sampler.learned.pull=\"{}\"", s.path("no-such-model"));
    let out = rpo(
        &[
            "--set",
            &set,
            "--set",
            &missing,
            "eval",
            "--problems",
            &problems,
            "--sampler",
            "learned",
            "--out",
            &s.path("results.json"),
        ],
        T,
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    assert!(
        stderr.contains("sampler exited before it was ready (exit code 2)"),
        "{stderr}"
    );
    assert!(!stderr.contains("did not become ready within"), "{stderr}");
    assert!(
        nodes_under(&s.prefix).is_empty(),
        "{:?}",
        nodes_under(&s.prefix)
    );
}

/// SIGTERM to a running `rpo eval`: it keeps the results of the finished problems, stops the
/// processes it launched and exits with an error naming the interruption.
#[test]
fn an_eval_stopped_with_sigterm_keeps_its_results_and_stops_what_it_launched() {
    let s = Scratch::new("sigterm");
    let problems = write_problems(
        &s,
        "problems.json",
        serde_json::json!([
            pull_problem("pull-a", [0.32, -0.15], [0.38, -0.1], 0.4),
            pull_problem("pull-b", [0.4, -0.05], [0.35, -0.15], -0.3),
            pull_problem("pull-c", [0.32, -0.15], [0.38, -0.1], 0.4),
            pull_problem("pull-d", [0.4, -0.05], [0.35, -0.15], -0.3),
        ]),
    );
    let results_path = s.path("results.json");
    let set = s.set();
    let mut eval = Command::new(bin("rpo"))
        .args([
            "--set",
            &set,
            "--set",
            "physics.settle_s=0.3",
            "eval",
            "--problems",
            &problems,
            "--sampler",
            "heuristic",
            "--budget-s",
            "20",
            "--out",
            &results_path,
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    wait_for_results(&mut eval, &results_path, 1, Instant::now());
    send_signal("TERM", &eval.id().to_string());
    let (status, stderr) =
        wait_for_exit(&mut eval, Duration::from_secs(30), "eval ignores SIGTERM");
    assert_eq!(status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("interrupted by a signal"), "{stderr}");
    let results = read_json(&results_path);
    let n = results["results"].as_array().unwrap().len();
    assert!((1..4).contains(&n), "{n} results: {results}");
    assert_eq!(results["config"]["complete"], false);
    assert!(
        nodes_under(&s.prefix).is_empty(),
        "{:?}",
        nodes_under(&s.prefix)
    );
}
