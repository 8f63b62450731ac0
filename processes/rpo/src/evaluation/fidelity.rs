//! `rpo bench fidelity`: how faithfully physics executes what the planner deems feasible
//! (`world::fidelity` measures it; this prints and writes it).

use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use serde::Serialize;
use shared_types::config::Config;
use shared_types::messages::SkillKind;
use shared_types::progress;

use dataset::Split;
use shared_types::InputError;
use world::fidelity::{
    FidelityTolerances, Percentiles, SkillFidelity, Source, collect, sample_json, summarise,
};
use world::trials::{TrialPool, workers_or_cores};
use world::{World, WorldOptions};

/// Arguments of `rpo bench fidelity`.
#[derive(Debug, Clone, clap::Args, Serialize)]
pub struct FidelityArgs {
    /// Skill: pull_right, pull_left, push_right, push_left, grasp, or all.
    #[arg(long, default_value = "all")]
    pub skill: String,
    /// Feasible samples to execute per skill.
    #[arg(long, default_value_t = 500)]
    pub samples: usize,
    /// Seed of the start states and parameters (as in `rpo datagen`).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Worker threads (default: one per core).
    #[arg(long)]
    pub workers: Option<usize>,
    /// Object sizes to draw from.
    #[arg(long, value_enum, default_value = "train")]
    pub split: Split,
    /// The objects (`--shapes` families, drawn uniformly, or `--mesh FILE`).
    #[command(flatten)]
    #[serde(flatten)]
    pub objects: shapes::cli::ObjectArgs,
    /// Where the candidates come from: `privileged` (the data generator's draws from the true
    /// object), or a sampler kind (uniform, heuristic, learned) proposing on the cameras' cloud,
    /// planned on the geometry the cloud shows, as in `rpo eval`.
    #[arg(long, default_value = "privileged")]
    pub sampler: String,
    /// Write the results as JSON here too.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Write one JSON line per executed sample here (errors, contact, cause of a miss).
    #[arg(long, value_name = "FILE")]
    pub dump: Option<PathBuf>,
}

/// Runs `rpo bench fidelity`.
pub fn run(args: &FidelityArgs, config: &Config) -> Result<Vec<SkillFidelity>> {
    let skills: Vec<SkillKind> = if args.skill == "all" {
        SkillKind::ALL.to_vec()
    } else {
        vec![SkillKind::from_name(&args.skill).ok_or_else(|| {
            InputError(format!(
                "unknown skill {:?}: expected all or one of {}",
                args.skill,
                SkillKind::ALL.map(|s| s.name()).join(", ")
            ))
        })?]
    };
    if args.samples == 0 {
        return Err(InputError("--samples must be at least 1".into()).into());
    }
    if args.workers == Some(0) {
        return Err(InputError("--workers must be at least 1".into()).into());
    }
    let pool = TrialPool::new(workers_or_cores(args.workers))?;
    let workers = pool.workers();
    let tol = FidelityTolerances::default();
    let source = Source::parse(&args.sampler, config)?;
    let mut rows = Vec::new();
    let objects = args
        .objects
        .source(config)
        .map_err(|e| InputError(e.to_string()))?;
    let mut dump = match &args.dump {
        Some(path) => Some(std::io::BufWriter::new(
            std::fs::File::create(path)
                .map_err(|e| InputError(format!("cannot create {}: {e}", path.display())))?,
        )),
        None => None,
    };
    for skill in skills {
        let options = WorldOptions {
            objects: objects.clone(),
            ..WorldOptions::default()
        };
        let world =
            World::new(config, skill, args.split, options).context("setting up the samples")?;
        let bounds = (
            world.tolerances().max_speed_mps,
            world.tolerances().max_table_penetration_m,
        );
        let progress = progress::bar(
            &format!("fidelity {}", skill.name()),
            args.samples as u64,
            "samples",
        );
        let clock = Instant::now();
        let max_starts = 1000 + 100 * args.samples as u64;
        let (samples, starts) = collect(
            &world,
            &source,
            args.samples,
            args.seed,
            &pool,
            max_starts,
            &progress,
        )?;
        progress.finish_and_clear();
        if let Some(w) = dump.as_mut() {
            for e in &samples {
                writeln!(w, "{}", sample_json(e, &tol)).context("writing the per-sample dump")?;
            }
        }
        let mut row = summarise(skill, &samples, &tol, bounds);
        row.start_states = starts;
        row.elapsed_s = clock.elapsed().as_secs_f64();
        print_skill(&row);
        rows.push(row);
    }
    print_summary(&rows, &tol);
    if let Some(out) = &args.out {
        let doc = serde_json::json!({
            "args": args,
            "tolerances": tol,
            "workers": workers,
            "skills": rows,
        });
        std::fs::write(out, serde_json::to_string_pretty(&doc)? + "\n")
            .with_context(|| format!("writing {}", out.display()))?;
    }
    Ok(rows)
}

fn pct(p: &Percentiles) -> String {
    format!(
        "p50 {:.2}  p90 {:.2}  p95 {:.2}  p99 {:.2}  max {:.2}",
        p.p50, p.p90, p.p95, p.p99, p.max
    )
}

/// Prints one skill's block.
pub fn print_skill(r: &SkillFidelity) {
    println!(
        "fidelity {}: {} feasible samples executed ({} start states, {:.1} s)",
        r.skill, r.samples, r.start_states, r.elapsed_s
    );
    println!(
        "  within 1 cm and 15 deg: {} / {} = {:.1} % (target {:.0} %: {})",
        r.within,
        r.samples,
        100.0 * r.fraction,
        100.0 * r.target,
        if r.fraction >= r.target {
            "met"
        } else {
            "MISSED"
        }
    );
    println!("  position error (mm):     {}", pct(&r.pos_error_mm));
    println!("  orientation error (deg): {}", pct(&r.ori_error_deg));
    let misses: Vec<String> = r.misses.iter().map(|(k, v)| format!("{k} {v}")).collect();
    println!(
        "  misses: {}",
        if misses.is_empty() {
            "none".to_string()
        } else {
            misses.join(", ")
        }
    );
    println!(
        "  sticking judged held in {:.1} % of those within; palm force (N, median per sample): {}",
        100.0 * r.sticking_of_within,
        pct(&r.contact_force_n)
    );
    println!(
        "  within although sticking was judged lost: {}; datagen would accept {} ({:.1} %)",
        r.within_without_sticking,
        r.datagen_accepted,
        100.0 * r.datagen_accepted as f64 / r.samples.max(1) as f64
    );
    println!(
        "  max object speed {:.3} m/s (bound {:.1}); lowest object point {:.2} mm (bound {:.1})",
        r.max_speed_mps.0, r.max_speed_mps.1, r.lowest_z_mm.0, r.lowest_z_mm.1
    );
}

/// Prints the one-line-per-skill summary.
pub fn print_summary(rows: &[SkillFidelity], tol: &FidelityTolerances) {
    println!();
    println!(
        "{:<11} {:>7} {:>7} {:>8} {:>7} {:>18} {:>18} {:>9} {:>9}  misses",
        "skill",
        "samples",
        "within",
        "fraction",
        "target",
        "pos p50/p95/max mm",
        "ori p50/p95/max °",
        "max m/s",
        "low mm"
    );
    for r in rows {
        let misses: Vec<String> = r.misses.iter().map(|(k, v)| format!("{k} {v}")).collect();
        println!(
            "{:<11} {:>7} {:>7} {:>7.1}% {:>6.0}% {:>18} {:>18} {:>9.3} {:>9.2}  {}",
            r.skill,
            r.samples,
            r.within,
            100.0 * r.fraction,
            100.0 * r.target,
            format!(
                "{:.1}/{:.1}/{:.1}",
                r.pos_error_mm.p50, r.pos_error_mm.p95, r.pos_error_mm.max
            ),
            format!(
                "{:.2}/{:.2}/{:.1}",
                r.ori_error_deg.p50, r.ori_error_deg.p95, r.ori_error_deg.max
            ),
            r.max_speed_mps.0,
            r.lowest_z_mm.0,
            misses.join(", ")
        );
    }
    println!(
        "(within: sane and at most {:.0} mm and {:.0} deg off the intended T)",
        tol.pos_m * 1e3,
        tol.ori_rad.to_degrees()
    );
}
