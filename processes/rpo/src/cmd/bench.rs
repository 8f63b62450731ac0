//! `rpo bench`: benchmarks of every stage.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Subcommand;
use rpo::bench::latency::{self, Mode};
use rpo::input;
use serde_json::json;
use shared_types::cli::ConfigArgs;
use shared_types::config::Config;
use shared_types::messages::SamplerKind;

/// Benchmarks.
#[derive(Subcommand)]
pub enum BenchCommand {
    /// One-way PointCloud latency between two processes: iceoryx2 (wait and spin) vs a Unix socket.
    Latency {
        /// Cloud sizes in points.
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "100,1000,4096,16384,65536"
        )]
        sizes: Vec<usize>,
        /// Measured messages per cell.
        #[arg(long, default_value_t = 10_000)]
        messages: u64,
        /// Unmeasured warm-up messages per cell.
        #[arg(long, default_value_t = 1_000)]
        warmup: u64,
        /// Transports to measure.
        #[arg(
            long,
            value_enum,
            value_delimiter = ',',
            default_value = "iox-wait,iox-spin,uds"
        )]
        modes: Vec<Mode>,
        /// Write the results as JSON here too.
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
    },
    /// Candidate throughput of 1, 2, ... sampler workers kept busy through the worker pool; for
    /// `--kind learned` also the time of one 32-candidate job split into graph, decoder, top-k
    /// and palms (in-process, one thread; free and last-step jobs).
    Samplers {
        /// Sampler kind.
        #[arg(long, value_enum, default_value_t = SamplerKind::Uniform)]
        kind: SamplerKind,
        /// Skill asked for.
        #[arg(long, default_value = "grasp")]
        skill: String,
        /// Worker counts to measure (one run each).
        #[arg(long, value_delimiter = ',', default_value = "1,2")]
        workers: Vec<usize>,
        /// Seconds per run.
        #[arg(long, default_value_t = 5.0)]
        seconds: f64,
    },
    /// Per-hop latency and transport-vs-compute breakdown of the tasks in an `rpo eval` results file.
    Task {
        /// The results file.
        #[arg(long)]
        results: PathBuf,
    },
    /// Kinematics, IK, collision, skill feasibility and physics timings (with success rates).
    Robot {
        /// IK targets (FK of random configurations within the limits).
        #[arg(long, default_value_t = 10_000)]
        targets: usize,
        /// Random seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Write the results as JSON here too.
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
    },
    /// Physics fidelity: the share of feasible plans (privileged draws, or a sampler's candidates
    /// on the cameras' cloud) whose execution ends within 1 cm and 15 deg of their subgoal.
    Fidelity(rpo::evaluation::fidelity::FidelityArgs),
    /// Share of grasp-region start states with a feasible privileged grasp, by resting height.
    GraspReach(rpo::bench::grasp_reach::GraspReachArgs),
    /// The planner's feasibility checks on 1 and 2 check threads (`planner.check_threads`), in one
    /// run: checks per second in-process on fixed jobs (pull and grasp candidates of a sampler on
    /// camera-like cuboid clouds, through the planner's own batch check), the spread of one
    /// check's time, and the median time to a PGP plan through the real process set (`rpo eval`
    /// per thread count); a table with each count's ratio to the first.
    Checks(rpo::bench::check_threads::CheckThreadsArgs),
    /// What an object's shape costs each stage, in one run: a camera capture, a second of physics
    /// in contact, the planner's geometry of the cloud and the first reset (a mesh's
    /// decomposition), for a cuboid, a cylinder, an L-shape and a bottle and a mug of 2 000
    /// triangles; a table with each cost's ratio to the cuboid's.
    Shapes {
        /// Repetitions per object (medians are reported).
        #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u16).range(1..=1000))]
        reps: u16,
        /// Write the results as JSON here too.
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
    },
    /// (internal) The sending side of `bench latency`.
    #[command(hide = true)]
    LatencyPeer {
        #[arg(long, value_enum)]
        mode: Mode,
        #[arg(long)]
        points: usize,
        #[arg(long)]
        messages: u64,
        #[arg(long)]
        endpoint: String,
    },
}

impl BenchCommand {
    /// Whether the command needs the pipeline's configuration (the latency benchmark runs
    /// without one).
    pub fn needs_config(&self) -> bool {
        !matches!(
            self,
            BenchCommand::Latency { .. } | BenchCommand::LatencyPeer { .. }
        )
    }
}

/// Runs a benchmark; `config` is `None` only for those that need none.
pub fn run(cmd: BenchCommand, config_args: &ConfigArgs, config: Option<&Config>) -> Result<()> {
    let config = || config.ok_or_else(|| anyhow::anyhow!("this benchmark needs a configuration"));
    match cmd {
        BenchCommand::LatencyPeer {
            mode,
            points,
            messages,
            endpoint,
        } => latency::peer(mode, points, messages, &endpoint),
        BenchCommand::Latency {
            sizes,
            messages,
            warmup,
            modes,
            out,
        } => latency_table(sizes, messages, warmup, modes, out),
        BenchCommand::Samplers {
            kind,
            skill,
            workers,
            seconds,
        } => samplers(config_args, config()?, kind, &skill, workers, seconds),
        BenchCommand::Task { results } => {
            rpo::bench::pool::print_task_breakdown(&results).map_err(|e| input(format!("{e:#}")))
        }
        BenchCommand::Robot { targets, seed, out } => robot(config()?, targets, seed, out),
        BenchCommand::Fidelity(args) => {
            rpo::evaluation::fidelity::run(&args, config()?).map(|_| ())
        }
        BenchCommand::GraspReach(args) => {
            rpo::bench::grasp_reach::run(&args, config()?).map(|_| ())
        }
        BenchCommand::Checks(args) => rpo::bench::check_threads::run(&args, config_args, config()?),
        BenchCommand::Shapes { reps, out } => {
            let rows = world::shape_cost::measure(config()?, reps.into())?;
            print!("{}", world::shape_cost::table(&rows));
            if let Some(path) = out {
                let text = serde_json::to_string_pretty(&json!({"reps": reps, "rows": rows}))?;
                shared_types::output::write_atomic(&path, text.as_bytes())
                    .with_context(|| format!("writing {}", path.display()))?;
            }
            Ok(())
        }
    }
}

fn latency_table(
    sizes: Vec<usize>,
    messages: u64,
    warmup: u64,
    modes: Vec<Mode>,
    out: Option<PathBuf>,
) -> Result<()> {
    if sizes.is_empty() || sizes.iter().any(|s| *s == 0 || *s > 1 << 20) {
        return Err(input("--sizes must be between 1 and 1048576 points"));
    }
    if messages == 0 {
        return Err(input("--messages must be at least 1"));
    }
    let settings = latency::Settings {
        sizes,
        messages,
        warmup,
        modes,
    };
    eprintln!(
        "latency: {} measured + {} warm-up messages per cell",
        settings.messages, settings.warmup
    );
    let cells = latency::run(&settings)?;
    latency::print_table(&cells);
    if let Some(out) = out {
        let doc = json!({"settings": settings, "cells": cells, "ratios": latency::ratios(&cells)});
        std::fs::write(&out, serde_json::to_string_pretty(&doc)?)
            .with_context(|| format!("writing {}", out.display()))?;
        eprintln!("wrote {}", out.display());
    }
    Ok(())
}

fn samplers(
    config_args: &ConfigArgs,
    config: &Config,
    kind: SamplerKind,
    skill: &str,
    workers: Vec<usize>,
    seconds: f64,
) -> Result<()> {
    let skill = shared_types::messages::SkillKind::from_name(skill)
        .ok_or_else(|| input(format!("--skill {skill:?}: unknown skill")))?;
    if workers.is_empty() || workers.iter().any(|w| *w == 0 || *w > 16) {
        return Err(input("--workers must be between 1 and 16"));
    }
    if !(0.1..=600.0).contains(&seconds) {
        return Err(input("--seconds must be in [0.1, 600]"));
    }
    // The learned models are checked here, before any worker starts (exit 2 if one does not fit).
    let learned = match kind {
        SamplerKind::Learned => Some(rpo::bench::learned_job::learned_sampler(config)?),
        _ => None,
    };
    let mut rows = Vec::new();
    for w in workers {
        eprintln!("{w} {} sampler worker(s), {seconds} s ...", kind.name());
        rows.push(rpo::bench::pool::sampler_throughput(
            config_args,
            config,
            kind,
            skill,
            w,
            seconds,
        )?);
    }
    rpo::bench::pool::print_throughput(&rows);
    if let Some(learned) = learned {
        rpo::bench::learned_job::print_split(&rpo::bench::learned_job::splits(&learned, skill)?);
    }
    Ok(())
}

fn robot(config: &Config, targets: usize, seed: u64, out: Option<PathBuf>) -> Result<()> {
    if targets == 0 {
        return Err(input("--targets must be at least 1"));
    }
    let rows = world::stack_timing::run(config, targets, seed)?;
    world::stack_timing::print(&rows);
    if let Some(out) = out {
        std::fs::write(
            &out,
            serde_json::to_string_pretty(&json!({"targets": targets, "seed": seed, "rows": rows}))?,
        )
        .with_context(|| format!("writing {}", out.display()))?;
    }
    Ok(())
}
