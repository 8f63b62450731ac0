//! Task runs on iceoryx2's `local::Service` against fake sampler workers: threads that open a
//! real job inbox and the shared result outbox and announce themselves like the real ones.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use shared_types::Pose7;
use shared_types::clock::monotonic_ns;
use shared_types::config::Config;
use shared_types::ipc::{Inbox, Outbox};
use shared_types::messages::{
    Candidate, CandidatesHeader, MsgHeader, Point3f, SampleRequestHeader, SkillKind, Status,
    WorkerKind,
};
use shared_types::pool::{WorkerAnnouncer, pool_limits};
use shared_types::services::ServiceNames;

use super::*;
use crate::search::centroid;
use crate::skills::{palm_from_axes, transform_about};

/// A job as a fake worker holds it.
type Job = (SampleRequestHeader, Vec<Point3f>);
/// A fake worker's answer to a job: its header and candidates.
type Answer = (CandidatesHeader, Vec<Candidate>);
/// A fake worker's behaviour: given the jobs it holds (it takes those it answers out), the
/// answers to send, or `None` to say it leaves (it then answers nothing more).
type Behaviour = Box<dyn FnMut(&mut Vec<Job>) -> Option<Vec<Answer>> + Send>;

/// A task's node, config and pools, opened before any worker announces itself.
struct Harness {
    node: Node<local::Service>,
    config: Config,
    pools: WorkerPools<local::Service>,
    results: ResultInboxes<local::Service>,
    motion: MotionPlanner,
    checks: CheckPool,
}

impl Harness {
    fn new(tag: &str, tweak: impl FnOnce(&mut PlannerConfig)) -> Harness {
        let mut config = Config::default_config();
        config.ipc.service_prefix = format!(
            "rpo_test_task_{tag}_{}_{}",
            std::process::id(),
            monotonic_ns()
        );
        let p = &mut config.planner;
        p.budget_s = 5.0;
        p.worker_wait_s = 0.2;
        // Workers here leave with a goodbye; a stalled test thread is never taken for dead.
        p.worker_timeout_s = 5.0;
        p.job_deadline_s = 30.0;
        p.candidates_per_job = 2;
        p.barren_after_failed_jobs = 3;
        tweak(p);
        let node = NodeBuilder::new().create::<local::Service>().unwrap();
        let pools = WorkerPools::open(&node, &config).unwrap();
        let results = ResultInboxes::open(&node, &config).unwrap();
        let motion = MotionPlanner::from_config(&config).unwrap();
        let checks = CheckPool::new(config.planner.check_threads).unwrap();
        Harness {
            node,
            config,
            pools,
            results,
            motion,
            checks,
        }
    }

    /// Starts a fake sampler worker and waits until it has announced itself.
    fn worker(&self, id: u64, behaviour: Behaviour) -> FakeWorker {
        FakeWorker::spawn(&self.config, id, behaviour)
    }

    /// Runs a one-step right pull of the test box to its goal; the report and the run time.
    fn run(&mut self) -> (TaskReport, Duration) {
        self.run_with(None)
    }

    /// [`Harness::run`], abandoned when `abandoned` says so.
    fn run_with(
        &mut self,
        abandoned: Option<&mut dyn FnMut() -> Option<u64>>,
    ) -> (TaskReport, Duration) {
        self.pools.refresh(&self.node).unwrap();
        let p = &self.config.planner;
        let cloud = box_cloud();
        let settings = TaskSettings {
            trace_id: 0x7a5c,
            seed: 11,
            budget: Duration::from_secs_f64(p.budget_s),
            max_samples: p.max_samples as u64,
            worker_wait: Duration::from_secs_f64(p.worker_wait_s),
            barren_after: p.barren_after_failed_jobs,
            flavour: None,
            candidates_per_job: p.candidates_per_job as u32,
            goal: goal(&cloud),
            symmetry: shared_types::symmetry::Symmetry::none(),
            tolerance: GoalTolerance {
                pos_m: p.goal_pos_tol_m,
                ori_rad: p.goal_ori_tol_deg.to_radians(),
            },
        };
        let ports = TaskPorts {
            node: &self.node,
            pools: &mut self.pools,
            results: &self.results,
            checks: &self.checks,
        };
        let started = Instant::now();
        let run = TaskRun::new(
            ports,
            &self.motion,
            &[SkillKind::PullRight],
            cloud,
            settings,
            started,
        )
        .unwrap();
        let run = match abandoned {
            Some(check) => run.abandoned_when(check),
            None => run,
        };
        let report = run.run();
        (report, started.elapsed())
    }
}

/// A thread serving sampler jobs through the real pool services.
struct FakeWorker {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl FakeWorker {
    fn spawn(config: &Config, id: u64, mut behaviour: Behaviour) -> FakeWorker {
        let stop = Arc::new(AtomicBool::new(false));
        let (ready_tx, ready_rx) = mpsc::channel();
        let names = ServiceNames::new(&config.ipc.service_prefix);
        let limits = config.port_limits();
        let stopped = stop.clone();
        let thread = std::thread::spawn(move || {
            let node = NodeBuilder::new().create::<local::Service>().unwrap();
            let pool = pool_limits(&limits);
            let jobs: Inbox<local::Service, [Point3f], SampleRequestHeader> =
                Inbox::slice(&node, &names.sampler_jobs(id), &pool).unwrap();
            let results: Outbox<local::Service, [Candidate], CandidatesHeader> =
                Outbox::slice(&node, &names.sampler_results(), &pool, 64).unwrap();
            let mut hello =
                WorkerAnnouncer::open(&node, &names, &limits, id, WorkerKind::Sampler, 1).unwrap();
            hello.announce().unwrap();
            ready_tx.send(()).unwrap();
            serve(id, &jobs, &results, &mut hello, &mut behaviour, &stopped);
        });
        ready_rx.recv_timeout(Duration::from_secs(5)).unwrap();
        FakeWorker {
            stop,
            thread: Some(thread),
        }
    }
}

impl Drop for FakeWorker {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The fake worker's loop: heartbeats, jobs addressed to it, the behaviour's answers; after
/// the behaviour says it leaves, silence (its ports stay open so the goodbye is read).
fn serve(
    id: u64,
    jobs: &Inbox<local::Service, [Point3f], SampleRequestHeader>,
    results: &Outbox<local::Service, [Candidate], CandidatesHeader>,
    hello: &mut WorkerAnnouncer<local::Service>,
    behaviour: &mut Behaviour,
    stop: &AtomicBool,
) {
    let mut held: Vec<Job> = Vec::new();
    let mut left = false;
    while !stop.load(Ordering::Relaxed) {
        let _ = jobs.listener.timed_wait(|_| {}, Duration::from_millis(5));
        if left {
            continue;
        }
        hello.beat().unwrap();
        while let Some(s) = jobs.try_receive().unwrap() {
            if s.user_header().target_worker == id {
                held.push((*s.user_header(), s.payload().to_vec()));
            }
        }
        match behaviour(&mut held) {
            Some(answers) => {
                for (h, c) in answers {
                    results.send_slice(h, |h| h.header.stamp(), &c).unwrap();
                }
            }
            None => {
                hello.leave();
                left = true;
            }
        }
    }
}

/// The answer of worker `id` to `job`.
fn answer(id: u64, job: &SampleRequestHeader, status: Status, c: Vec<Candidate>) -> Answer {
    let header = CandidatesHeader {
        header: MsgHeader::reply_to(&job.header),
        worker_id: id,
        status: status as u32,
        n_candidates: c.len() as u32,
        compute_ns: 1_000,
        job_idle_ns: 0,
    };
    (header, c)
}

/// A behaviour answering every job at once with `make(job)`.
fn answer_all(id: u64, make: fn(&Job) -> (Status, Vec<Candidate>)) -> Behaviour {
    Box::new(move |held| {
        Some(
            held.drain(..)
                .map(|job| {
                    let (status, c) = make(&job);
                    answer(id, &job.0, status, c)
                })
                .collect(),
        )
    })
}

/// Surface points of the 6 × 8 × 5 cm test box resting on the table at (0.4, −0.15).
fn box_cloud() -> Vec<Point3<f64>> {
    let d = [0.06, 0.08, 0.05];
    let n = 3;
    let mut pts = Vec::new();
    for i in 0..=n {
        for j in 0..=n {
            let u = i as f64 / n as f64 - 0.5;
            let v = j as f64 / n as f64 - 0.5;
            for s in [-0.5, 0.5] {
                pts.push(Point3::new(s * d[0], u * d[1], v * d[2]));
                pts.push(Point3::new(u * d[0], s * d[1], v * d[2]));
                pts.push(Point3::new(u * d[0], v * d[1], s * d[2]));
            }
        }
    }
    // 96 points: no more than a model's cloud.
    assert!(pts.len() <= shared_types::messages::MAX_MODEL_POINTS);
    pts.iter()
        .map(|p| Point3::new(p.x + 0.4, p.y - 0.15, p.z + d[2] / 2.0))
        .collect()
}

/// The goal: the box turned 0.3 rad about z and moved 5 cm in x, 3 cm in y.
fn goal(cloud: &[Point3<f64>]) -> Isometry3<f64> {
    let c = centroid(cloud);
    transform_about(
        [c.x, c.y, c.z],
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.3),
        [c.x + 0.05, c.y + 0.03, c.z],
    )
}

/// A right palm flat on top of the job's cloud at (x, y), fingers along +x.
fn top_palm(job: &Job, x: f64, y: f64) -> Candidate {
    let top = job.1.iter().map(|p| p.z as f64).fold(f64::MIN, f64::max);
    let palm = palm_from_axes(
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 0.0],
        [x, y, top],
    );
    Candidate {
        palm_right: Pose7::from_isometry(&palm),
        ..Default::default()
    }
}

/// A pull on the middle of the box's top: it reaches the goal.
fn pull_on_top(job: &Job) -> Candidate {
    let n = job.1.len() as f64;
    let x = job.1.iter().map(|p| p.x as f64).sum::<f64>() / n;
    let y = job.1.iter().map(|p| p.y as f64).sum::<f64>() / n;
    top_palm(job, x, y)
}

/// Issue 14, defect 2: a task the driver gave up on was never cancelled; it ran its whole budget
/// and its plan could execute on the next problem's scene.
#[test]
fn a_task_whose_scene_was_reset_stops_as_abandoned_and_drops_its_jobs() {
    let mut h = Harness::new("abandoned", |p| p.budget_s = 30.0);
    // Nothing feasible: without the reset the task would run its 30 s.
    let _w = h.worker(
        1,
        answer_all(1, |job| (Status::Ok, vec![top_palm(job, 1.5, 0.0)])),
    );
    let clock = Instant::now();
    let mut asked = 0;
    let mut check = || {
        asked += 1;
        (clock.elapsed() > Duration::from_millis(200)).then_some(0xb)
    };
    let (report, _) = h.run_with(Some(&mut check));
    match &report.end {
        Ok(TaskEnd::Stopped(stop @ StopReason::Abandoned { scene: 0xb })) => {
            assert_eq!(stop.status(), Status::Failed);
            let text = stop.to_string();
            assert!(text.contains("scene was reset (trace 0xb)"), "{text}");
        }
        other => panic!("not abandoned: {other:?}"),
    }
    assert!(asked > 1, "asked on every round");
    assert!(report.samples > 0, "it ran until the reset");
    assert_eq!(h.pools.samplers.outstanding(), 0, "no job left in flight");
}

#[test]
fn a_task_whose_sampler_finds_nothing_feasible_ends_when_its_budget_is_spent() {
    let mut h = Harness::new("budget", |p| p.budget_s = 0.3);
    // A palm 1.5 m in front of the robot: no arm reaches it.
    let _w = h.worker(
        1,
        answer_all(1, |job| (Status::Ok, vec![top_palm(job, 1.5, 0.0)])),
    );
    let (report, took) = h.run();
    match &report.end {
        Ok(TaskEnd::Stopped(stop @ StopReason::BudgetSpent { budget_s, .. })) => {
            assert_eq!(*budget_s, 0.3);
            assert_eq!(stop.status(), Status::Ok);
            let text = stop.to_string();
            assert!(text.starts_with("budget of 0.3 s spent after "), "{text}");
            assert!(text.contains("(nodes per step 1; 1:pull_right "), "{text}");
        }
        other => panic!("not the budget: {other:?}"),
    }
    assert!(took >= Duration::from_secs_f64(0.3), "{took:?}");
    assert!(took < Duration::from_secs(20), "the run ends, {took:?}");
    assert!(report.samples > 0);
    assert!(report.counters.sampler.jobs > 0);
    assert_eq!(report.nodes, 1, "nothing grew");
}

#[test]
fn a_task_stops_at_its_sample_cap() {
    let mut h = Harness::new("cap", |p| p.max_samples = 3);
    let _w = h.worker(
        1,
        answer_all(1, |job| (Status::Ok, vec![top_palm(job, 1.5, 0.0)])),
    );
    let (report, took) = h.run();
    match &report.end {
        Ok(TaskEnd::Stopped(stop @ StopReason::SampleCap { max_samples: 3, .. })) => {
            assert!(
                stop.to_string()
                    .starts_with("sample cap of 3 reached (nodes per step 1; ")
            );
        }
        other => panic!("not the sample cap: {other:?}"),
    }
    assert!(report.samples >= 3);
    assert!(took < Duration::from_secs(20), "the run ends, {took:?}");
}

#[test]
fn a_node_whose_sampler_always_comes_back_empty_is_dropped_and_the_task_ends() {
    let mut h = Harness::new("barren", |_| {});
    let _w = h.worker(1, answer_all(1, |_| (Status::Failed, Vec::new())));
    let (report, took) = h.run();
    match &report.end {
        Ok(TaskEnd::Stopped(
            stop @ StopReason::NoNodeLeft {
                barren,
                barren_after,
                tree,
            },
        )) => {
            assert_eq!((*barren, *barren_after), (1, 3));
            assert_eq!(tree.nodes_per_step, "0");
            assert_eq!(tree.top_rejections[0].code, "sampler_failed");
            assert!(
                stop.to_string()
                    .starts_with("no node left to sample after ")
            );
        }
        other => panic!("not the barren end: {other:?}"),
    }
    // Dropped after its third empty job; the jobs already in flight then came back too.
    let jobs = report.counters.sampler.jobs;
    assert!((3..=3 + 2).contains(&jobs), "{jobs} jobs");
    assert_eq!(report.samples, jobs, "each empty job counts one sample");
    assert!(took < Duration::from_secs(20), "the run ends, {took:?}");
}

#[test]
fn a_job_of_a_worker_that_leaves_unanswered_is_re_sent_and_answered_by_another() {
    let mut h = Harness::new("resend", |_| {});
    let taken = Arc::new(Mutex::new(Vec::<u64>::new()));
    let answered = Arc::new(Mutex::new(Vec::<u64>::new()));
    // Worker 1 takes its first jobs and leaves without answering.
    let took_by_1 = taken.clone();
    let leaver: Behaviour = Box::new(move |held| {
        if held.is_empty() {
            return Some(Vec::new());
        }
        took_by_1
            .lock()
            .unwrap()
            .extend(held.iter().map(|j| j.0.header.seq));
        None
    });
    // Worker 2 holds its own jobs until one of worker 1's reaches it, then answers them all
    // with a pull that reaches the goal.
    let (of_1, answered_by_2) = (taken.clone(), answered.clone());
    let keeper: Behaviour = Box::new(move |held| {
        let of_1 = of_1.lock().unwrap();
        if !held.iter().any(|j| of_1.contains(&j.0.header.seq)) {
            return Some(Vec::new());
        }
        let mut answered = answered_by_2.lock().unwrap();
        Some(
            held.drain(..)
                .map(|job| {
                    answered.push(job.0.header.seq);
                    answer(2, &job.0, Status::Ok, vec![pull_on_top(&job)])
                })
                .collect(),
        )
    });
    let _w1 = h.worker(1, leaver);
    let _w2 = h.worker(2, keeper);
    let (report, took) = h.run();
    match &report.end {
        Ok(TaskEnd::Solved(steps)) => assert_eq!(steps.len(), 1),
        other => panic!("not solved: {other:?}"),
    }
    assert!(report.counters.resent_jobs >= 1, "{:?}", report.counters);
    let (taken, answered) = (taken.lock().unwrap(), answered.lock().unwrap());
    assert!(!taken.is_empty());
    assert!(
        taken.iter().any(|s| answered.contains(s)),
        "worker 1 took {taken:?}, worker 2 answered {answered:?}"
    );
    assert!(took < Duration::from_secs(20), "the run ends, {took:?}");
}

/// Issue 14, defect 5: a job nobody answers was re-sent to every worker in turn, forever; it
/// is sent `planner.job_attempts` times and then dropped, and the task says so.
#[test]
fn a_job_no_worker_answers_is_dropped_after_its_attempts() {
    let mut h = Harness::new("poison", |p| {
        p.job_deadline_s = 0.1;
        p.job_attempts = 2;
        p.budget_s = 10.0;
    });
    let sends = Arc::new(Mutex::new(std::collections::BTreeMap::<u64, u32>::new()));
    // Both workers take every job and never answer (as a hung worker would).
    let sink = |sends: Arc<Mutex<std::collections::BTreeMap<u64, u32>>>| -> Behaviour {
        Box::new(move |held| {
            let mut sends = sends.lock().unwrap();
            for (job, _) in held.drain(..) {
                *sends.entry(job.header.seq).or_insert(0) += 1;
            }
            Some(Vec::new())
        })
    };
    let _w1 = h.worker(1, sink(sends.clone()));
    let _w2 = h.worker(2, sink(sends.clone()));
    let (report, took) = h.run();
    match &report.end {
        Ok(TaskEnd::Stopped(StopReason::NoNodeLeft { .. })) => {}
        other => panic!("not the end of a tree whose jobs all died: {other:?}"),
    }
    let c = &report.counters;
    assert!(c.dropped_jobs >= 3, "{c:?}");
    let first = c.first_dropped.as_deref().unwrap_or("");
    assert!(first.contains("2 send(s)"), "{first}");
    assert!(first.contains("missed the job deadline"), "{first}");
    let sends = sends.lock().unwrap();
    assert!(
        sends.values().all(|n| *n <= 2),
        "a job was sent more than twice: {sends:?}"
    );
    assert!(took < Duration::from_secs(10), "the run ends, {took:?}");
}

#[test]
fn a_task_without_a_sampler_worker_fails_after_the_worker_wait() {
    let mut h = Harness::new("noworker", |_| {});
    let (report, took) = h.run();
    match &report.end {
        Ok(TaskEnd::Stopped(stop @ StopReason::NoWorker { wanted, waited_s })) => {
            assert_eq!(*wanted, WantedWorker::Sampler(None));
            assert_eq!(*waited_s, 0.2);
            assert_eq!(stop.status(), Status::Failed);
            assert_eq!(
                stop.to_string(),
                "no sampler worker of kind any alive for 0.2 s"
            );
        }
        other => panic!("not the missing worker: {other:?}"),
    }
    assert!(took >= Duration::from_secs_f64(0.2), "{took:?}");
    assert!(took < Duration::from_secs(20), "the run ends, {took:?}");
    assert_eq!(report.counters.sampler.jobs, 0);
}

#[test]
fn task_settings_take_the_request_overrides_else_the_config() {
    let config = Config::default_config().planner;
    let mut request = PlanRequest::default();
    let s = TaskSettings::new(&config, &request);
    assert_eq!(s.budget, Duration::from_secs_f64(config.budget_s));
    assert_eq!(s.max_samples, config.max_samples as u64);
    assert_eq!(s.flavour, None);
    request.budget_s = 0.5;
    request.max_samples = 7;
    request.sampler_flavour = 2;
    let s = TaskSettings::new(&config, &request);
    assert_eq!(s.budget, Duration::from_millis(500));
    assert_eq!(s.max_samples, 7);
    assert_eq!(s.flavour, Some(2));
}
