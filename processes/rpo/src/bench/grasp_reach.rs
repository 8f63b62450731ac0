//! `rpo bench grasp-reach`: how often a grasp of a grasp-region start state exists, by the
//! object's resting height (`world::grasp_reach` measures; this prints and writes).

use std::path::PathBuf;

use anyhow::{Context, Result};
use serde::Serialize;
use shared_types::config::Config;
use shared_types::progress;

use dataset::Split;
use world::grasp_reach::{HeightRow, ReachSettings, measure};
use world::trials::{TrialPool, workers_or_cores};

/// Arguments of `rpo bench grasp-reach`.
#[derive(Debug, Clone, clap::Args, Serialize)]
pub struct GraspReachArgs {
    /// Start states to draw.
    #[arg(long, default_value_t = 600)]
    pub starts: u64,
    /// Privileged grasp draws planned per start state.
    #[arg(long, default_value_t = 20)]
    pub draws: usize,
    /// Seed of the start states and parameters.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Object sizes to draw from.
    #[arg(long, value_enum, default_value = "test")]
    pub split: Split,
    /// Write the rows as JSON here too.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Write one JSON line per start state here (size, pose, height, every draw's verdict).
    #[arg(long, value_name = "FILE")]
    pub dump: Option<PathBuf>,
}

/// Prints the rows as a table, with the share over heights ≥ 4.5 cm's bins (5 cm and up).
pub fn print(rows: &[HeightRow]) {
    println!(
        "{:>10} {:>7} {:>6} {:>9} {:>7} {:>9}  verdicts of the draws on start states without a grasp",
        "height cm", "starts", "clear", "graspable", "share", "of clear"
    );
    for r in rows {
        let mut verdicts: Vec<(&String, &u64)> = r.failures.iter().collect();
        verdicts.sort_by(|a, b| b.1.cmp(a.1));
        let text: Vec<String> = verdicts
            .iter()
            .take(4)
            .map(|(c, n)| format!("{c} {n}"))
            .collect();
        println!(
            "{:>4}-{:<5} {:>7} {:>6} {:>9} {:>7.2} {:>9.2}  {}",
            r.height_cm,
            r.height_cm + 1,
            r.starts,
            r.clear,
            r.graspable,
            r.share(),
            r.graspable as f64 / r.clear.max(1) as f64,
            text.join(", ")
        );
    }
    let total = |from: u32| {
        rows.iter()
            .filter(|r| r.height_cm >= from)
            .fold((0, 0, 0), |(s, c, g), r| {
                (s + r.starts, c + r.clear, g + r.graspable)
            })
    };
    for (name, from) in [("all heights", 0), ("heights >= 5 cm", 5)] {
        let (s, c, g) = total(from);
        println!(
            "{name}: graspable {g}/{s} = {:.2}; palms clear {c}/{s} = {:.2}; graspable of clear {:.2}",
            g as f64 / s.max(1) as f64,
            c as f64 / s.max(1) as f64,
            g as f64 / c.max(1) as f64
        );
    }
}

/// `rpo bench grasp-reach`.
pub fn run(args: &GraspReachArgs, config: &Config) -> Result<Vec<HeightRow>> {
    let settings = ReachSettings {
        starts: args.starts,
        draws: args.draws,
        seed: args.seed,
        split: args.split,
    };
    let bar = progress::bar("grasp reach", args.starts, "start states");
    let pool = TrialPool::new(workers_or_cores(None))?;
    let (rows, reaches) = measure(&settings, config, &pool, &bar)?;
    bar.finish_and_clear();
    if let Some(path) = &args.dump {
        let mut text = String::new();
        for r in &reaches {
            text.push_str(&serde_json::to_string(r)?);
            text.push('\n');
        }
        std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))?;
    }
    print(&rows);
    if let Some(out) = &args.out {
        let doc = serde_json::json!({"args": args, "rows": rows});
        std::fs::write(out, serde_json::to_string_pretty(&doc)?)
            .with_context(|| format!("writing {}", out.display()))?;
        eprintln!("wrote {}", out.display());
    }
    Ok(rows)
}
