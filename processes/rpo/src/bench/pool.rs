//! Benchmarks of the worker pools and of a planning task's wall time:
//! - `rpo bench samplers`: candidate throughput of N sampler workers kept busy through the pool
//!   dispatcher (two jobs in flight per worker), on a cloud of a resting cuboid.
//! - `rpo bench task`: a results file of `rpo eval` turned into the per-hop latency table and the
//!   breakdown of the tasks' wall time into transport vs compute per stage.

use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use iceoryx2::prelude::*;
use serde::Serialize;
use serde_json::Value;
use shared_types::Pose7;
use shared_types::cli::ConfigArgs;
use shared_types::config::Config;
use shared_types::ipc::{Inbox, PortLimits, create_node};
use shared_types::messages::{
    Candidate, CandidatesHeader, MsgHeader, Point3f, SampleRequestHeader, SamplerKind, SkillKind,
    WorkerKind,
};
use shared_types::pool::{Dispatcher, Registry};
use shared_types::services::ServiceNames;

use process_set::launch::{Launched, WorkerSpec, ensure_workers};

/// One cell of the throughput benchmark.
#[derive(Debug, Clone, Serialize)]
pub struct Throughput {
    /// Sampler kind.
    pub kind: String,
    /// Skill asked for.
    pub skill: String,
    /// Workers.
    pub workers: usize,
    /// Jobs answered.
    pub jobs: u64,
    /// Candidates received.
    pub candidates: u64,
    /// Measured time (s).
    pub seconds: f64,
    /// Candidates per second.
    pub candidates_per_s: f64,
    /// Mean job round trip (ms).
    pub mean_round_trip_ms: f64,
}

/// Surface points of a 6.5 × 8.5 × 5 cm box resting at (0.4, 0) (the faces a camera sees: top
/// and sides), 100 of them.
pub fn bench_cloud() -> Vec<Point3f> {
    let d = [0.065f32, 0.085, 0.05];
    let mut pts = Vec::new();
    let n = 5;
    for i in 0..n {
        for j in 0..n {
            let u = (i as f32 + 0.5) / n as f32 - 0.5;
            let v = (j as f32 + 0.5) / n as f32 - 0.5;
            pts.push([u * d[0], v * d[1], 0.5 * d[2]]);
            pts.push([0.5 * d[0], u * d[1], v * d[2]]);
            pts.push([-0.5 * d[0], u * d[1], v * d[2]]);
            pts.push([u * d[0], 0.5 * d[1], v * d[2]]);
        }
    }
    pts.iter()
        .map(|p| Point3f::new(p[0] + 0.4, p[1], p[2] + 0.5 * d[2]))
        .collect()
}

/// Keeps `workers` sampler workers of `kind` busy for `seconds` and counts candidates. The
/// workers run under a prefix of their own so a running pipeline is not disturbed.
pub fn sampler_throughput(
    config_args: &ConfigArgs,
    config: &Config,
    kind: SamplerKind,
    skill: SkillKind,
    workers: usize,
    seconds: f64,
) -> Result<Throughput> {
    let prefix = format!(
        "{}/bench-{}-{workers}",
        config.ipc.service_prefix,
        std::process::id()
    );
    let mut args = config_args.clone();
    args.overrides.push(format!("ipc.service_prefix={prefix}"));
    let names = ServiceNames::new(&prefix);
    let limits = config.port_limits();
    let node = create_node::<ipc::Service>(&names.node_name("bench"))?;
    let mut launched = launch_samplers(&node, &names, &limits, &args, kind, workers)?;
    let pool = shared_types::pool::pool_limits(&limits);
    let results: Inbox<ipc::Service, [Candidate], CandidatesHeader> =
        Inbox::slice(&node, &names.sampler_results(), &pool)?;
    let mut registry = Registry::open(&node, &names, &limits, Duration::from_secs(5))?;
    await_samplers(&mut registry, workers)?;
    let mut dispatcher = Dispatcher::<ipc::Service, Point3f, SampleRequestHeader>::new(
        WorkerKind::Sampler,
        ServiceNames::sampler_jobs,
        &names,
        &pool,
        128,
        Duration::from_secs(5),
    );
    let cloud = bench_cloud();
    let header = |seed: u64| SampleRequestHeader {
        header: MsgHeader::new(1, 0),
        target_worker: 0,
        skill: skill as u32,
        n_candidates: config.planner.candidates_per_job as u32,
        n_points: cloud.len() as u32,
        has_transform_to_go: 0,
        transform_to_go: Pose7::IDENTITY,
        seed,
    };
    let mut tally = Tally::default();
    let mut seed = 0;
    let clock = Instant::now();
    let length = Duration::from_secs_f64(seconds);
    while clock.elapsed() < length {
        while dispatcher.outstanding() < 2 * workers {
            seed += 1;
            dispatcher.submit(&node, &registry, header(seed), cloud.clone(), None);
        }
        let _ = results
            .listener
            .timed_wait(|_| {}, Duration::from_millis(10));
        tally.receive(&results, &mut dispatcher)?;
        registry.refresh()?;
        dispatcher.maintain(&node, &registry);
    }
    let seconds = clock.elapsed().as_secs_f64();
    launched.stop();
    Ok(tally.throughput(kind, skill, workers, seconds))
}

/// Starts `workers` sampler workers of `kind`, each given the configuration arguments `args`.
fn launch_samplers(
    node: &Node<ipc::Service>,
    names: &ServiceNames,
    limits: &PortLimits,
    args: &ConfigArgs,
    kind: SamplerKind,
    workers: usize,
) -> Result<Launched> {
    let mut launched = Launched::default();
    let spec = WorkerSpec {
        binary: "sampler",
        args: vec!["--kind".into(), kind.name().into()],
        kind: WorkerKind::Sampler,
        flavour: Some(kind as u32),
        count: workers,
    };
    ensure_workers(
        node,
        names,
        limits,
        args,
        &[spec],
        Duration::from_secs(60),
        &mut launched,
    )?;
    Ok(launched)
}

/// Waits (at most 10 s) until `workers` sampler workers have announced themselves.
fn await_samplers(registry: &mut Registry<ipc::Service>, workers: usize) -> Result<()> {
    let deadline = Instant::now() + Duration::from_secs(10);
    while registry.alive(WorkerKind::Sampler).count() < workers {
        if Instant::now() > deadline {
            bail!("the sampler workers did not announce themselves");
        }
        registry.refresh()?;
        std::thread::sleep(Duration::from_millis(20));
    }
    Ok(())
}

/// The answered jobs of a throughput run so far.
#[derive(Debug, Default)]
struct Tally {
    jobs: u64,
    candidates: u64,
    round_trips: Duration,
}

impl Tally {
    /// Counts every answer waiting in `results` that completes a job of `dispatcher`.
    fn receive(
        &mut self,
        results: &Inbox<ipc::Service, [Candidate], CandidatesHeader>,
        dispatcher: &mut Dispatcher<ipc::Service, Point3f, SampleRequestHeader>,
    ) -> Result<()> {
        while let Some(sample) = results.try_receive()? {
            let h = sample.user_header();
            if let Some(done) = dispatcher.complete(h.header.seq, &sample.header().node_id()) {
                self.jobs += 1;
                self.candidates += sample.payload().len() as u64;
                self.round_trips += done.sent_at.elapsed();
            }
        }
        Ok(())
    }

    /// The benchmark cell of a run that took `seconds`.
    fn throughput(
        &self,
        kind: SamplerKind,
        skill: SkillKind,
        workers: usize,
        seconds: f64,
    ) -> Throughput {
        let (jobs, candidates) = (self.jobs, self.candidates);
        Throughput {
            kind: kind.name().into(),
            skill: skill.name().into(),
            workers,
            jobs,
            candidates,
            seconds,
            candidates_per_s: candidates as f64 / seconds,
            mean_round_trip_ms: if jobs == 0 {
                0.0
            } else {
                self.round_trips.as_secs_f64() * 1e3 / jobs as f64
            },
        }
    }
}

/// Prints the throughput table and the ratio of each row to the first (one worker).
pub fn print_throughput(rows: &[Throughput]) {
    println!(
        "| sampler | skill | workers | jobs | candidates/s | vs 1 worker | mean round trip ms |"
    );
    println!("|---|---|---:|---:|---:|---:|---:|");
    let base = rows.first().map_or(1.0, |r| r.candidates_per_s.max(1e-9));
    for r in rows {
        println!(
            "| {} | {} | {} | {} | {:.0} | {:.2} | {:.2} |",
            r.kind,
            r.skill,
            r.workers,
            r.jobs,
            r.candidates_per_s,
            r.candidates_per_s / base,
            r.mean_round_trip_ms
        );
    }
}

fn f(v: &Value, k: &str) -> f64 {
    v[k].as_f64().unwrap_or(0.0)
}

/// Reads an `rpo eval` results file and prints, over its tasks, the mean latency of every hop
/// and the share of the tasks' wall time spent in transport vs compute per stage.
pub fn print_task_breakdown(path: &Path) -> Result<()> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let doc: Value = serde_json::from_str(&text).context("not a results file")?;
    let results = doc["results"].as_array().context("no results list")?;
    let tasks = PlannerTasks {
        tasks: results
            .iter()
            .filter(|r| r["timings"]["sampler_jobs"].as_u64().unwrap_or(0) > 0)
            .collect(),
    };
    if tasks.tasks.is_empty() {
        bail!("{} holds no task that reached the planner", path.display());
    }
    let executed = tasks.executed();
    let wall = tasks.wall_s();
    let (sj, rj) = (
        tasks.count("sampler_jobs"),
        tasks.count("registration_jobs"),
    );
    println!(
        "{} tasks ({} executed), {} sampler jobs, {} registration jobs, {:.1} s wall time",
        tasks.tasks.len(),
        executed,
        sj,
        rj,
        wall
    );
    tasks.print_hops(sj, rj, executed);
    tasks.print_stages(wall);
    tasks.print_transport(wall);
    Ok(())
}

/// The tasks of a results file that reached the planner.
struct PlannerTasks<'a> {
    tasks: Vec<&'a Value>,
}

impl PlannerTasks<'_> {
    /// Timing `k` summed over the tasks (s).
    fn sum(&self, k: &str) -> f64 {
        self.tasks.iter().map(|r| f(&r["timings"], k)).sum::<f64>()
    }

    /// Count `k` of the timings summed over the tasks.
    fn count(&self, k: &str) -> u64 {
        self.tasks
            .iter()
            .map(|r| r["timings"][k].as_u64().unwrap_or(0))
            .fold(0, u64::saturating_add)
    }

    /// How many tasks were executed.
    fn executed(&self) -> usize {
        self.tasks.iter().filter(|r| r["executed"] == true).count()
    }

    /// The tasks' wall time: planning and execution (s).
    fn wall_s(&self) -> f64 {
        self.tasks
            .iter()
            .map(|r| {
                f(r, "planning_time_s")
                    + f(&r["timings"], "execute_transport_s")
                    + f(&r["timings"], "execute_compute_s")
            })
            .sum()
    }

    /// Whether the results file has the transport the planner waited for (files from before
    /// the field do not).
    fn has_waited(&self) -> bool {
        self.tasks[0]["timings"]
            .get("sampler_waited_transport_s")
            .is_some()
    }

    /// Prints the table of the mean transport time of every hop.
    fn print_hops(&self, sj: u64, rj: u64, executed: usize) {
        println!("\n| hop | messages | mean transport µs |");
        println!("|---|---:|---:|");
        let n = self.tasks.len();
        println!(
            "| camera → planner (cloud) | {} | {} |",
            n,
            per_message(self.sum("cloud_hop_s"), n as u64)
        );
        println!(
            "| planner → sampler → planner (job + candidates) | {} | {} |",
            sj,
            per_message(self.sum("sampler_transport_s"), sj)
        );
        println!(
            "| planner → registration → planner (mask + subgoal) | {} | {} |",
            rj,
            per_message(self.sum("registration_transport_s"), rj)
        );
        println!(
            "| planner → simulator → planner (plan + outcome) | {} | {} |",
            executed,
            per_message(self.sum("execute_transport_s"), executed as u64)
        );
    }

    /// Prints the table of compute and transport per stage, as shares of the wall time `wall`.
    fn print_stages(&self, wall: f64) {
        println!(
            "\n| stage | compute s | transport s | transport waited for s | share of wall time |"
        );
        println!("|---|---:|---:|---:|---:|");
        let has_waited = self.has_waited();
        let shown = |s: f64| {
            if has_waited {
                format!("{s:.6}")
            } else {
                "-".into()
            }
        };
        let sum = |k: &str| self.sum(k);
        for (stage, compute, transport, waited) in [
            (
                "camera → planner",
                0.0,
                sum("cloud_hop_s"),
                sum("cloud_hop_s"),
            ),
            (
                "samplers",
                sum("sampler_compute_s"),
                sum("sampler_transport_s"),
                sum("sampler_waited_transport_s"),
            ),
            (
                "registration",
                sum("registration_compute_s"),
                sum("registration_transport_s"),
                sum("registration_waited_transport_s"),
            ),
            ("planner feasibility checks", sum("feasibility_s"), 0.0, 0.0),
            (
                "simulator execution",
                sum("execute_compute_s"),
                sum("execute_transport_s"),
                sum("execute_transport_s"),
            ),
        ] {
            println!(
                "| {stage} | {compute:.3} | {transport:.6} | {} | compute {:.2} %, transport {:.4} % |",
                shown(waited),
                share(compute, wall),
                share(transport, wall)
            );
        }
    }

    /// Prints the transport of every hop and the transport the planner waited for, as shares
    /// of the wall time `wall`.
    fn print_transport(&self, wall: f64) {
        let transport = self.sum("cloud_hop_s")
            + self.sum("sampler_transport_s")
            + self.sum("registration_transport_s")
            + self.sum("execute_transport_s");
        // The cloud and the execution are waited for whole; pool transport mostly overlaps the
        // planner's own work.
        let waited = self.sum("cloud_hop_s")
            + self.sum("sampler_waited_transport_s")
            + self.sum("registration_waited_transport_s")
            + self.sum("execute_transport_s");
        println!(
            "\ntransport of every hop: {:.6} s = {:.4} % of the tasks' wall time (most of it overlaps \
             the planner's feasibility checks)",
            transport,
            share(transport, wall)
        );
        if self.has_waited() {
            println!(
                "transport the planner waited for: {:.6} s = {:.4} % of the tasks' wall time",
                waited,
                share(waited, wall)
            );
        } else {
            println!(
                "transport the planner waited for: not in this results file (an older planner)"
            );
        }
    }
}

/// The mean transport of `n` messages taking `s` in all (µs). A hop is measured only on
/// messages that arrived while the planner waited for them; a hop none of whose messages did
/// has no figure ("–"), not a zero.
fn per_message(s: f64, n: u64) -> String {
    if n == 0 || s <= 0.0 {
        "–".to_string()
    } else {
        format!("{:.1}", s * 1e6 / n as f64)
    }
}

/// `s` as a percentage of the wall time `wall`.
fn share(s: f64, wall: f64) -> f64 {
    100.0 * s / wall.max(1e-12)
}
