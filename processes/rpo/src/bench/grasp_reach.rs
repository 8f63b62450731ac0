//! `rpo bench grasp-reach`: how often a grasp of a grasp-region start state exists, by the
//! object's resting height.
//!
//! Per start state (a split's cuboid in a stable pose at a random yaw and xy of the grasp start
//! region, inside the grasp precondition, as data generation draws them), up to `draws`
//! privileged grasp parameters are drawn and planned; the start state has a grasp when one of
//! them is feasible. Rows are 1 cm bins of the resting height; each names the planner verdicts
//! (and sampling failures) of the start states that had none, so the limit shows.

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use planner::skills::{MotionPlanner, ObjectGeometry};
use rayon::prelude::*;
use robot::RobotModel;
use serde::Serialize;
use shared_types::config::Config;
use shared_types::messages::SkillKind;

use dataset::Split;
use shared_types::InputError;
use world::construct::resting_height;
use world::episode_rng;
use world::privileged::{PrivilegedOptions, PrivilegedSampler};
use world::start_state::StartState;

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

/// One resting-height bin.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct HeightRow {
    /// Lower edge of the bin (cm).
    pub height_cm: u32,
    /// Start states in the bin.
    pub starts: u64,
    /// Those for which some draw kept both palms clear of the table at the start and after the
    /// quarter turn (the palm geometry allows a grasp; the planner then judges it).
    pub clear: u64,
    /// Those with a feasible grasp among the draws.
    pub graspable: u64,
    /// Over the start states without one: how often each verdict ended a draw.
    pub failures: BTreeMap<String, u64>,
}

impl HeightRow {
    /// Share of start states with a feasible grasp.
    pub fn share(&self) -> f64 {
        if self.starts == 0 {
            0.0
        } else {
            self.graspable as f64 / self.starts as f64
        }
    }
}

/// What one start state gave: its resting height and either a grasp or the draws' verdicts.
#[derive(Serialize)]
struct StartReach {
    start_id: u64,
    dims: [f64; 3],
    pose: shared_types::Pose7,
    height_m: f64,
    clear: bool,
    graspable: bool,
    #[serde(skip)]
    failures: Vec<&'static str>,
    verdicts: Vec<String>,
}

fn reach_of(
    planner: &MotionPlanner,
    sampler: &PrivilegedSampler,
    config: &Config,
    args: &GraspReachArgs,
    start_id: u64,
) -> Option<StartReach> {
    let mut rng = episode_rng(args.seed, start_id);
    let grasp = config.regions.grasp();
    let region = config
        .regions
        .start(SkillKind::Grasp)
        .within(grasp.x_m, grasp.y_m)?;
    let start = StartState::sample(&region, args.split, &config.object, &mut rng)?;
    let object = ObjectGeometry::from_shape(&start.shape, start.pose)?;
    let mut reach = StartReach {
        start_id,
        dims: start.dims,
        pose: shared_types::Pose7::from_isometry(&start.pose),
        height_m: resting_height(&start.shape, &start.pose),
        clear: false,
        graspable: false,
        failures: Vec::new(),
        verdicts: Vec::new(),
    };
    for _ in 0..args.draws {
        match sampler.sample(SkillKind::Grasp, &start.dims, &start.pose, &mut rng) {
            Err(e) => {
                reach.failures.push(e.code());
                reach.verdicts.push(e.code().to_string());
            }
            Ok(params) => {
                reach.clear = true;
                match planner.plan(&params, &object, None, 0) {
                    Ok(_) => {
                        reach.graspable = true;
                        reach.failures.clear();
                        return Some(reach);
                    }
                    Err(e) => {
                        reach.failures.push(e.code());
                        reach.verdicts.push(world::sampler_quality::describe(
                            planner, &e, &params, &object,
                        ));
                    }
                }
            }
        }
    }
    Some(reach)
}

/// Runs the measurement: one row per 1 cm resting-height bin that holds a start state.
pub fn measure(args: &GraspReachArgs, config: &Config) -> Result<Vec<HeightRow>> {
    if args.starts == 0 || args.draws == 0 {
        return Err(InputError("--starts and --draws must be at least 1".into()).into());
    }
    let urdf = config.robot_urdf()?;
    let model = RobotModel::from_urdf(&urdf)?;
    let sampler = PrivilegedSampler::new(&model, PrivilegedOptions::from_config(config))
        .context("an arm has no box palm")?;
    let planner = MotionPlanner::with_model(model, config);
    let bar = ProgressBar::new(args.starts).with_style(
        ProgressStyle::with_template("grasp reach {bar:30} {pos}/{len} start states {eta}")
            .expect("a valid template"),
    );
    let reaches: Vec<Option<StartReach>> = (0..args.starts)
        .into_par_iter()
        .map(|i| {
            let r = reach_of(&planner, &sampler, config, args, i);
            bar.inc(1);
            r
        })
        .collect();
    bar.finish_and_clear();
    if let Some(path) = &args.dump {
        let mut text = String::new();
        for r in reaches.iter().flatten() {
            text.push_str(&serde_json::to_string(r)?);
            text.push('\n');
        }
        std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))?;
    }
    let mut rows: BTreeMap<u32, HeightRow> = BTreeMap::new();
    for r in reaches.into_iter().flatten() {
        let bin = (r.height_m * 100.0).floor().max(0.0) as u32;
        let row = rows.entry(bin).or_insert_with(|| HeightRow {
            height_cm: bin,
            ..HeightRow::default()
        });
        row.starts += 1;
        if r.clear {
            row.clear += 1;
        }
        if r.graspable {
            row.graspable += 1;
        }
        for code in r.failures {
            *row.failures.entry(code.to_string()).or_insert(0) += 1;
        }
    }
    Ok(rows.into_values().collect())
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
    let rows = measure(args, config)?;
    print(&rows);
    if let Some(out) = &args.out {
        let doc = serde_json::json!({"args": args, "rows": rows});
        std::fs::write(out, serde_json::to_string_pretty(&doc)?)
            .with_context(|| format!("writing {}", out.display()))?;
        eprintln!("wrote {}", out.display());
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn low_boxes_have_grasps_and_boxes_below_the_palm_reach_do_not() {
        let config = Config::default_config();
        let args = GraspReachArgs {
            starts: 60,
            draws: 20,
            seed: 0,
            split: Split::Test,
            out: None,
            dump: None,
        };
        let rows = measure(&args, &config).unwrap();
        let share = |lo: u32, hi: u32| {
            let (s, g) = rows
                .iter()
                .filter(|r| (lo..hi).contains(&r.height_cm))
                .fold((0, 0), |(s, g), r| (s + r.starts, g + r.graspable));
            assert!(s > 0, "no start state {lo}-{hi} cm high");
            g as f64 / s as f64
        };
        // A palm with its fingers down ends 3 cm below its tip, 6 mm clearance: under 3.7 cm
        // nothing reaches a side face; from 5 cm up most start states have a grasp.
        assert_eq!(share(3, 4), 0.0);
        assert!(share(5, 16) > 0.6, "{rows:?}");
        assert_eq!(
            rows.iter().map(|r| r.starts).sum::<u64>(),
            args.starts,
            "every start state is counted once"
        );
    }
}
