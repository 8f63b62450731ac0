//! How often a grasp of a grasp-region start state exists, by the object's resting height.
//!
//! Per start state (a split's cuboid in a stable pose at a random yaw and xy of the grasp start
//! region, inside the grasp precondition, as data generation draws them), up to `draws`
//! privileged grasp parameters are drawn and planned; the start state has a grasp when one of
//! them is feasible. Rows are 1 cm bins of the resting height; each names the planner verdicts
//! (and sampling failures) of the start states that had none, so the limit shows.

use std::collections::BTreeMap;

use dataset::Split;
use indicatif::ProgressBar;
use planner::skills::{MotionPlanner, ObjectGeometry};
use serde::Serialize;
use shared_types::InputError;
use shared_types::config::Config;
use shared_types::messages::SkillKind;
use shared_types::progress;

use crate::construct::resting_height;
use crate::privileged::{PrivilegedOptions, PrivilegedSampler};
use crate::start_state::StartState;
use crate::trials::{Flow, TrialError, TrialPool};
use crate::world::{SetupError, episode_rng, robot_model};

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
#[derive(Debug, Clone, Serialize)]
pub struct StartReach {
    /// The start state's index.
    pub start_id: u64,
    /// The cuboid (m).
    pub dims: [f64; 3],
    /// Its start pose.
    pub pose: shared_types::Pose7,
    /// Its resting height (m).
    pub height_m: f64,
    /// Some draw kept both palms clear of the table.
    pub clear: bool,
    /// Some draw was feasible.
    pub graspable: bool,
    #[serde(skip)]
    failures: Vec<&'static str>,
    /// Every draw's verdict, described.
    pub verdicts: Vec<String>,
}

/// What to measure: how many start states, draws per start, seed and split.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReachSettings {
    /// Start states to draw.
    pub starts: u64,
    /// Privileged grasp draws planned per start state.
    pub draws: usize,
    /// Seed of the start states and parameters.
    pub seed: u64,
    /// Object sizes to draw from.
    pub split: Split,
}

fn reach_of(
    planner: &MotionPlanner,
    sampler: &PrivilegedSampler,
    config: &Config,
    args: &ReachSettings,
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
        match sampler.sample(SkillKind::Grasp, &start.shape, &start.pose, &mut rng) {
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
                        reach.verdicts.push(crate::sampler_quality::describe(
                            planner, &e, &params, &object,
                        ));
                    }
                }
            }
        }
    }
    Some(reach)
}

/// Why the measurement could not run.
#[derive(Debug, thiserror::Error)]
pub enum ReachError {
    /// No start state or no draw asked for.
    #[error("{0}")]
    Input(#[from] InputError),
    /// The robot or the world cannot be set up.
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// The worker threads failed.
    #[error(transparent)]
    Trials(#[from] TrialError),
}

/// Runs the measurement on `pool`: one row per 1 cm resting-height bin that holds a start
/// state, and every start state's reach (in start order).
pub fn measure(
    args: &ReachSettings,
    config: &Config,
    pool: &TrialPool,
    bar: &ProgressBar,
) -> Result<(Vec<HeightRow>, Vec<StartReach>), ReachError> {
    if args.starts == 0 || args.draws == 0 {
        return Err(InputError::new("--starts and --draws must be at least 1").into());
    }
    let model = robot_model(config)?;
    let sampler = PrivilegedSampler::new(&model, PrivilegedOptions::from_config(config))
        .ok_or_else(|| SetupError::Robot("an arm has no box palm".into()))?;
    let planner = MotionPlanner::with_model(model, config);
    let mut reaches = Vec::new();
    pool.run(
        args.starts,
        || (),
        |_, i| reach_of(&planner, &sampler, config, args, i),
        |_, r| {
            reaches.extend(r);
            progress::advance(bar, 1);
            Ok::<_, TrialError>(Flow::More)
        },
    )?;
    let mut rows: BTreeMap<u32, HeightRow> = BTreeMap::new();
    for r in &reaches {
        let bin = (r.height_m * 100.0).floor().max(0.0) as u32;
        let row = rows.entry(bin).or_insert_with(|| HeightRow {
            height_cm: bin,
            ..HeightRow::default()
        });
        row.starts += 1;
        row.clear += u64::from(r.clear);
        row.graspable += u64::from(r.graspable);
        for code in &r.failures {
            *row.failures.entry(code.to_string()).or_insert(0) += 1;
        }
    }
    Ok((rows.into_values().collect(), reaches))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn low_boxes_have_grasps_and_boxes_below_the_palm_reach_do_not() {
        let config = Config::default_config();
        let args = ReachSettings {
            starts: 60,
            draws: 20,
            seed: 0,
            split: Split::Test,
        };
        let pool = TrialPool::new(2).unwrap();
        let bar = ProgressBar::hidden();
        let (rows, reaches) = measure(&args, &config, &pool, &bar).unwrap();
        assert_eq!(reaches.len() as u64, args.starts);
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
