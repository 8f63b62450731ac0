//! `rpo-fuzz`: runs the fuzz targets for many cases and prints a table of cases/s and findings;
//! `--case N` replays one case of a finding with its panic shown in full.

use std::process::ExitCode;

use anyhow::{Result, bail};
use clap::Parser;
use rpo_fuzz::runner::replay_case;
use rpo_fuzz::{RunSettings, TARGETS, run_target, target};

/// Fuzz the readers, the message checks and the samplers.
#[derive(Debug, Parser)]
#[command(name = "rpo-fuzz")]
struct Args {
    /// Cases per target.
    #[arg(long, default_value_t = 1_000_000)]
    cases: u64,
    /// Seed of the run (case N of a seed is always the same input).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Number of the first case (a shard of a longer run starts past the others).
    #[arg(long, default_value_t = 0)]
    first_case: u64,
    /// Targets to run (all when none is named); repeatable.
    #[arg(long = "target")]
    targets: Vec<String>,
    /// Replay this one case of the (single) named target, panic shown.
    #[arg(long)]
    case: Option<u64>,
    /// List the targets and exit.
    #[arg(long)]
    list: bool,
}

fn main() -> ExitCode {
    // SAFETY: the first statement of main; no other thread exists yet.
    unsafe { model::threads::one_thread_unless_set() };
    match run(Args::parse()) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("rpo-fuzz: {e}");
            ExitCode::from(2)
        }
    }
}

/// Runs the targets; `Ok(false)` when any case found something.
fn run(args: Args) -> Result<bool> {
    if args.list {
        for t in TARGETS {
            println!("{:<22} {}", t.name, t.about);
        }
        return Ok(true);
    }
    let mut specs = Vec::new();
    for name in &args.targets {
        match target(name) {
            Some(spec) => specs.push(spec),
            None => bail!("no target {name:?} (rpo-fuzz --list names them)"),
        }
    }
    if specs.is_empty() {
        specs = TARGETS.iter().collect();
    }
    if let Some(case) = args.case {
        let [spec] = specs.as_slice() else {
            bail!("--case replays one case of one --target");
        };
        let mut t = (spec.build)();
        return match replay_case(t.as_mut(), args.seed, case) {
            Ok(()) => {
                println!("{} case {case} (seed {}): holds", spec.name, args.seed);
                Ok(true)
            }
            Err(v) => {
                println!("{} case {case} (seed {}): {v}", spec.name, args.seed);
                Ok(false)
            }
        };
    }
    println!("| target | cases | cases/s | panics | broken properties | first finding |");
    println!("|---|---:|---:|---:|---:|---|");
    let mut clean = true;
    for spec in specs {
        let mut t = (spec.build)();
        let report = run_target(
            t.as_mut(),
            RunSettings {
                cases: args.cases,
                seed: args.seed,
                first_case: args.first_case,
            },
        );
        clean &= report.clean();
        let first = report.findings.first().map_or("-".to_string(), |f| {
            let line = f.message.lines().next().unwrap_or("").replace('|', "\\|");
            format!("case {}: {line}", f.case)
        });
        println!(
            "| {} | {} | {:.0} | {} | {} | {first} |",
            spec.name,
            report.cases,
            report.rate(),
            report.panics,
            report.violations
        );
        // Every kept finding, to replay with --case.
        for f in &report.findings {
            let line = f.message.lines().next().unwrap_or("");
            eprintln!("{} case {} ({:?}): {line}", spec.name, f.case, f.kind);
        }
    }
    Ok(clean)
}
