//! `rpo bench checks`: the planner's feasibility checks on 1, 2, … check threads
//! (`planner.check_threads`), measured in one run, each against the first count.
//!
//! - **Checks per second**, in-process: fixed jobs (a camera-like cloud of a cuboid in the
//!   pull or the grasp start region, the PGP skeleton's skills, and one sampler job's
//!   candidates on it, masks registered beforehand) run through the planner's own
//!   `Search::evaluate_batch` on a `CheckPool`, passes of the thread counts interleaved so load
//!   from elsewhere falls on all of them alike. The verdicts must be the same for every count.
//! - **Where the time goes** on one thread: each check's own time (mean, median, p90, max) and
//!   the best a pool could do with the jobs one at a time (a job ends with its longest check).
//! - **Time to a PGP plan**, through the real process set: `rpo eval` on PGP problems (the
//!   demo's, under a different search seed each, or `--problems`), once per thread count with
//!   `--set planner.check_threads=N` and a service prefix of its own; the median planning time
//!   of the planned ones.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail};
use planner::search::CheckPool;
use planner::skills::MotionPlanner;
use report::median;
use robot::RobotModel;
use shared_types::cli::ConfigArgs;
use shared_types::config::Config;
use shared_types::messages::SamplerKind;

use world::check_rate::{Spread, check_all, fixed_jobs, spread};
use world::problems::Problem;
use world::problems::demo_problem;

/// `rpo bench checks`.
#[derive(Debug, Clone, clap::Args)]
pub struct CheckThreadsArgs {
    /// Check thread counts to compare, the first the baseline of the ratios.
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    pub threads: Vec<usize>,
    /// Objects (jobs) per skill of the in-process checks, pull and grasp.
    #[arg(long, default_value_t = 12)]
    pub objects: usize,
    /// Timed passes over the jobs per thread count (the median pass counts).
    #[arg(long, default_value_t = 5)]
    pub passes: usize,
    /// Sampler kind of the candidates, in-process and in the process set.
    #[arg(long, value_enum, default_value_t = SamplerKind::Heuristic)]
    pub sampler: SamplerKind,
    /// PGP tasks per thread count through the process set (0: checks per second only).
    #[arg(long, default_value_t = 8)]
    pub tasks: usize,
    /// Planning budget of one PGP task (s).
    #[arg(long, default_value_t = 30.0)]
    pub budget_s: f64,
    /// PGP problem file for the tasks (its first `--tasks`); default: the demo's problem under
    /// `--tasks` search seeds.
    #[arg(long)]
    pub problems: Option<PathBuf>,
    /// Seed of the objects, the candidates and the searches.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

/// The figures of one thread count.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Check threads.
    pub threads: usize,
    /// Feasibility checks per second (median pass).
    pub checks_per_s: f64,
    /// Every pass's checks per second.
    pub passes: Vec<f64>,
    /// Every pass's CPU time of this process per wall second (cores it used).
    pub own_cores: Vec<f64>,
    /// Every pass's CPU time of everything else on the host per wall second (cores taken by
    /// other load).
    pub other_cores: Vec<f64>,
    /// The PGP tasks: (planned, run), median planning time (s) and samples of the planned.
    pub pgp: Option<PgpFigures>,
}

/// What the PGP tasks of one thread count gave.
#[derive(Debug, Clone, PartialEq)]
pub struct PgpFigures {
    /// Tasks planned.
    pub planned: usize,
    /// Tasks run.
    pub run: usize,
    /// Median planning time of the planned (s).
    pub median_s: Option<f64>,
    /// Median samples of the planned.
    pub median_samples: Option<f64>,
}

/// Runs the benchmark and prints its tables.
pub fn run(args: &CheckThreadsArgs, config_args: &ConfigArgs, config: &Config) -> Result<()> {
    if args.threads.is_empty() || args.threads.iter().any(|t| *t == 0 || *t > 64) {
        return Err(crate::input("--threads must be between 1 and 64"));
    }
    if args.objects == 0 || args.passes == 0 {
        return Err(crate::input("--objects and --passes must be at least 1"));
    }
    let model = RobotModel::from_urdf(&config.robot_urdf()?)?;
    let planner = MotionPlanner::with_model(model.clone(), config);
    eprintln!(
        "checks: {} pull and {} grasp jobs of {} {} candidates ...",
        args.objects,
        args.objects,
        config.planner.candidates_per_job,
        args.sampler.name()
    );
    let jobs = fixed_jobs(args.sampler, args.objects, args.seed, config, &model)?;
    let total: usize = jobs.iter().map(|j| j.candidates.len()).sum();
    let mut rows: Vec<Row> = args
        .threads
        .iter()
        .map(|&threads| Row {
            threads,
            checks_per_s: 0.0,
            passes: Vec::new(),
            own_cores: Vec::new(),
            other_cores: Vec::new(),
            pgp: None,
        })
        .collect();
    let pools = args
        .threads
        .iter()
        .map(|&t| CheckPool::new(t))
        .collect::<Result<Vec<_>, _>>()?;
    let mut verdicts = Vec::new();
    for pool in &pools {
        // Unmeasured: warms the pool and records the verdicts to compare.
        verdicts.push(check_all(&planner, &jobs, pool).1);
    }
    let same = verdicts.windows(2).all(|w| w[0] == w[1]);
    for _ in 0..args.passes {
        for (row, pool) in rows.iter_mut().zip(&pools) {
            let before = cpu_clock();
            let (elapsed, _) = check_all(&planner, &jobs, pool);
            let wall = elapsed.as_secs_f64();
            row.passes.push(total as f64 / wall);
            if let (Some((own0, host0)), Some((own1, host1))) = (before, cpu_clock()) {
                row.own_cores.push((own1 - own0) / wall);
                row.other_cores
                    .push(((host1 - host0) - (own1 - own0)).max(0.0) / wall);
            }
        }
    }
    for row in &mut rows {
        row.checks_per_s = median(row.passes.iter().copied()).unwrap_or(0.0);
    }
    let spread = spread(&planner, &jobs);
    if args.tasks > 0 {
        let problems = pgp_problems(args, config)?;
        let mut ran = Ok(());
        for row in &mut rows {
            eprintln!(
                "pgp: {} tasks with {} check thread(s) through the process set ...",
                args.tasks, row.threads
            );
            match pgp_tasks(args, config_args, &problems, row.threads) {
                Ok(figures) => row.pgp = Some(figures),
                Err(e) => {
                    ran = Err(e);
                    break;
                }
            }
        }
        if args.problems.is_none() {
            let _ = std::fs::remove_file(&problems);
        }
        ran?;
    }
    print_table(&rows, total, same, &spread);
    if !same {
        bail!("the verdicts differ between thread counts");
    }
    Ok(())
}

/// The PGP problem file the tasks run: `--problems`, or the demo's problem once per task (each
/// task gets its own search seed from `rpo eval`).
fn pgp_problems(args: &CheckThreadsArgs, config: &Config) -> Result<PathBuf> {
    if let Some(p) = &args.problems {
        return Ok(p.clone());
    }
    let demo = demo_problem(config)?.problem;
    let problems: Vec<Problem> = (0..args.tasks)
        .map(|i| Problem {
            id: format!("pgp-{i}"),
            ..demo.clone()
        })
        .collect();
    let path = std::env::temp_dir().join(format!("rpo-bench-checks-{}.json", std::process::id()));
    std::fs::write(
        &path,
        serde_json::json!({ "problems": problems }).to_string(),
    )
    .with_context(|| format!("writing {}", path.display()))?;
    Ok(path)
}

/// `rpo eval` of the PGP tasks with `threads` check threads, in a process set of its own.
fn pgp_tasks(
    args: &CheckThreadsArgs,
    config_args: &ConfigArgs,
    problems: &Path,
    threads: usize,
) -> Result<PgpFigures> {
    let out = std::env::temp_dir().join(format!(
        "rpo-bench-checks-{}-{threads}.json",
        std::process::id()
    ));
    let rpo = std::env::current_exe().context("finding rpo")?;
    let status = Command::new(&rpo)
        .arg("eval")
        .arg("--problems")
        .arg(problems)
        .args(["--sampler", args.sampler.name()])
        .args(["--budget-s", &args.budget_s.to_string()])
        .args(["--limit", &args.tasks.to_string()])
        .args(["--seed", &args.seed.to_string()])
        .arg("--out")
        .arg(&out)
        .args(config_args.to_args())
        .args(["--set", &format!("planner.check_threads={threads}")])
        .args([
            "--set",
            &format!(
                "ipc.service_prefix=rpo_bench_checks_{}_{threads}",
                std::process::id()
            ),
        ])
        .stdout(std::process::Stdio::null())
        .status()
        .context("running rpo eval")?;
    if !status.success() {
        bail!("rpo eval with {threads} check thread(s) failed: {status}");
    }
    let text =
        std::fs::read_to_string(&out).with_context(|| format!("reading {}", out.display()))?;
    let _ = std::fs::remove_file(&out);
    let doc: serde_json::Value = serde_json::from_str(&text)?;
    let results = doc["results"].as_array().cloned().unwrap_or_default();
    let planned: Vec<&serde_json::Value> =
        results.iter().filter(|r| r["planned"] == true).collect();
    let field = |k: &str| median(planned.iter().filter_map(|r| r[k].as_f64()));
    Ok(PgpFigures {
        planned: planned.len(),
        run: results.len(),
        median_s: field("planning_time_s"),
        median_samples: field("samples"),
    })
}

/// CPU seconds so far of this process (all its threads) and of the whole host (busy, all
/// cores), from `/proc` (in its 100 Hz ticks); `None` where it cannot be read.
fn cpu_clock() -> Option<(f64, f64)> {
    const TICKS_PER_S: f64 = 100.0;
    let own = std::fs::read_to_string("/proc/self/stat").ok()?;
    // After the command name in parentheses: state, then 10 fields, then utime and stime.
    let fields: Vec<&str> = own.rsplit_once(')')?.1.split_whitespace().collect();
    let ticks = |i: usize| fields.get(i).and_then(|v| v.parse::<f64>().ok());
    let own = (ticks(11)? + ticks(12)?) / TICKS_PER_S;
    let stat = std::fs::read_to_string("/proc/stat").ok()?;
    let host: Vec<f64> = stat
        .lines()
        .next()?
        .split_whitespace()
        .skip(1)
        .take(8)
        .filter_map(|v| v.parse().ok())
        .collect();
    // user nice system idle iowait irq softirq steal: busy is all but idle and iowait.
    let busy = host.iter().sum::<f64>() - host.get(3)? - host.get(4)?;
    Some((own, busy / TICKS_PER_S))
}

/// The table: checks per second and the PGP plan time per thread count, with their ratios to
/// the first count; then the spread of the checks.
pub fn print_table(rows: &[Row], checks: usize, same: bool, spread: &Spread) {
    let Some(base) = rows.first() else {
        return;
    };
    let base_s = base.pgp.as_ref().and_then(|p| p.median_s);
    println!(
        "check threads | checks/s | × {} thr | PGP median plan (s) | speed-up | PGP planned | median samples",
        base.threads
    );
    println!("---|---|---|---|---|---|---");
    for r in rows {
        let (plan, speedup, planned, samples) = match &r.pgp {
            Some(p) => (
                p.median_s.map_or("–".into(), |s| format!("{s:.2}")),
                match (base_s, p.median_s) {
                    (Some(b), Some(s)) if s > 0.0 => format!("{:.2}", b / s),
                    _ => "–".into(),
                },
                format!("{}/{}", p.planned, p.run),
                p.median_samples.map_or("–".into(), |s| format!("{s:.0}")),
            ),
            None => ("–".into(), "–".into(), "–".into(), "–".into()),
        };
        println!(
            "{} | {:.1} | {:.2} | {plan} | {speedup} | {planned} | {samples}",
            r.threads,
            r.checks_per_s,
            r.checks_per_s / base.checks_per_s.max(f64::MIN_POSITIVE),
        );
    }
    println!();
    for r in rows {
        let passes: Vec<String> = r.passes.iter().map(|p| format!("{p:.1}")).collect();
        let cores =
            |v: &[f64]| median(v.iter().copied()).map_or("–".into(), |c| format!("{c:.2}"));
        // Checks per CPU-second of the checks: what a thread gets done with a core, so pool
        // overhead shows apart from cores taken by other load.
        let per_cpu_s = median(
            r.passes
                .iter()
                .zip(&r.own_cores)
                .filter(|(_, c)| **c > 0.0)
                .map(|(p, c)| p / c),
        )
        .map_or("–".into(), |v| format!("{v:.0}"));
        println!(
            "{} thread(s): checks/s per pass {}; cores used by the checks {}, by other load {}; checks per CPU-second {per_cpu_s} (medians)",
            r.threads,
            passes.join(" "),
            cores(&r.own_cores),
            cores(&r.other_cores)
        );
    }
    let [mean, med, p90, max] = spread.check_ms;
    println!(
        "{checks} checks per pass; one check (1 thread): mean {mean:.2} ms, median {med:.2}, p90 {p90:.2}, max {max:.2}; best 2-thread speed-up with jobs one at a time {:.2}×; verdicts {} for every thread count",
        spread.two_thread_bound,
        if same { "the same" } else { "DIFFERENT" }
    );
}
