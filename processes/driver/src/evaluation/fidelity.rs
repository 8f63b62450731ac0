//! `rpo bench fidelity`: how faithfully physics executes what the planner deems feasible.
//!
//! The samples are the data generator's own ([`Generator::episode`]): privileged start states and
//! skill parameters that pass the planner's feasibility check, executed with physics and judged.
//! A sample is *within* when it stayed sane (slower than the speed bound, no point of the object
//! deeper than the penetration bound below the table, still on the table) and ended within
//! [`FidelityTolerances`] (1 cm, 15°) of its intended subgoal. Every miss gets one class, the
//! first that applies of [`FailureClass`]. Beside it: how often sticking contact was judged held
//! among the samples within, and the distribution of the palm force it is judged on. The same
//! seed gives the same samples whatever the number of workers.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::Serialize;
use shared_types::config::Config;
use shared_types::messages::SkillKind;

use crate::InputError;
use crate::datagen::{Executed, GenOptions, Generator, Split};
use crate::evaluation::execution::FailureClass;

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

/// Pose tolerances of a faithful execution.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FidelityTolerances {
    /// Largest final position error (m).
    pub pos_m: f64,
    /// Largest final orientation error (rad).
    pub ori_rad: f64,
}

impl Default for FidelityTolerances {
    /// A step reaches its subgoal within 1 cm and 15°.
    fn default() -> Self {
        FidelityTolerances {
            pos_m: 0.01,
            ori_rad: 15f64.to_radians(),
        }
    }
}

/// The class of a sample's miss of its subgoal (`FailureClass`), `None` if it is within the
/// tolerances.
pub fn miss_of(e: &Executed, tol: &FidelityTolerances) -> Option<FailureClass> {
    e.outcome.failure(tol.pos_m, tol.ori_rad)
}

/// Percentiles of a sample of values.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Percentiles {
    /// Median.
    pub p50: f64,
    /// 90th percentile.
    pub p90: f64,
    /// 95th percentile.
    pub p95: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest.
    pub max: f64,
}

impl Percentiles {
    /// Nearest-rank percentiles of `values` (all zero when empty).
    pub fn of(values: &[f64]) -> Percentiles {
        if values.is_empty() {
            return Percentiles::default();
        }
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let at = |p: f64| v[((p * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1];
        Percentiles {
            p50: at(0.5),
            p90: at(0.9),
            p95: at(0.95),
            p99: at(0.99),
            max: v[v.len() - 1],
        }
    }
}

/// The fidelity of one skill.
#[derive(Debug, Clone, Serialize)]
pub struct SkillFidelity {
    /// The skill.
    pub skill: &'static str,
    /// Feasible samples executed.
    pub samples: usize,
    /// Samples sane and within the pose tolerances.
    pub within: usize,
    /// `within / samples`.
    pub fraction: f64,
    /// The fraction asked of this skill.
    pub target: f64,
    /// Final position error (mm).
    pub pos_error_mm: Percentiles,
    /// Final orientation error (degrees).
    pub ori_error_deg: Percentiles,
    /// Misses by cause.
    pub misses: BTreeMap<&'static str, usize>,
    /// Samples within the pose tolerances although sticking contact was judged lost in a step.
    pub within_without_sticking: usize,
    /// Median palm force of each sample's contact (the weaker active palm, N).
    pub contact_force_n: Percentiles,
    /// Share of the samples within whose sticking contact was judged held.
    pub sticking_of_within: f64,
    /// Samples the data generator accepts (its tighter position and looser orientation bounds).
    pub datagen_accepted: usize,
    /// Largest object speed over all samples (m/s) and the bound.
    pub max_speed_mps: (f64, f64),
    /// Lowest point of the object over all samples (mm, table top at 0) and the bound.
    pub lowest_z_mm: (f64, f64),
    /// Start states drawn.
    pub start_states: u64,
    /// Wall time (s).
    pub elapsed_s: f64,
}

/// The fraction of samples within tolerance asked of a skill.
pub fn target_of(skill: SkillKind) -> f64 {
    match skill {
        SkillKind::PushRight | SkillKind::PushLeft => 0.90,
        _ => 0.97,
    }
}

/// Summarises executed samples of `skill`.
pub fn summarise(
    skill: SkillKind,
    samples: &[Executed],
    tol: &FidelityTolerances,
    bounds: (f64, f64),
) -> SkillFidelity {
    let mut misses = BTreeMap::new();
    let mut within = 0;
    let mut within_without_sticking = 0;
    for e in samples {
        match miss_of(e, tol) {
            Some(m) => *misses.entry(m.name()).or_insert(0) += 1,
            None => {
                within += 1;
                if !e.outcome.sticking {
                    within_without_sticking += 1;
                }
            }
        }
    }
    let forces: Vec<f64> = samples
        .iter()
        .filter_map(|e| e.outcome.steps.first().map(|s| s.median_force_n))
        .collect();
    let pos: Vec<f64> = samples
        .iter()
        .map(|e| e.outcome.pos_error_m * 1e3)
        .collect();
    let ori: Vec<f64> = samples
        .iter()
        .map(|e| e.outcome.ori_error_rad.to_degrees())
        .collect();
    let fraction = if samples.is_empty() {
        0.0
    } else {
        within as f64 / samples.len() as f64
    };
    SkillFidelity {
        skill: skill.name(),
        samples: samples.len(),
        within,
        fraction,
        target: target_of(skill),
        pos_error_mm: Percentiles::of(&pos),
        ori_error_deg: Percentiles::of(&ori),
        misses,
        within_without_sticking,
        contact_force_n: Percentiles::of(&forces),
        sticking_of_within: if within == 0 {
            0.0
        } else {
            (within - within_without_sticking) as f64 / within as f64
        },
        datagen_accepted: samples.iter().filter(|e| e.rejection.is_none()).count(),
        max_speed_mps: (
            samples
                .iter()
                .map(|e| e.outcome.max_speed_mps)
                .fold(0.0, f64::max),
            bounds.0,
        ),
        lowest_z_mm: (
            samples
                .iter()
                .map(|e| e.outcome.lowest_z_m * 1e3)
                .fold(f64::INFINITY, f64::min),
            -bounds.1 * 1e3,
        ),
        start_states: 0,
        elapsed_s: 0.0,
    }
}

/// Runs start states `0, 1, …` of `seed` on `workers` threads, in batches, and keeps the first
/// `wanted` executed samples in start-state order (so the result does not depend on the thread
/// count); gives up after `max_start_states`. Returns the samples and the start states consumed.
pub fn collect(
    generator: &Generator,
    source: &Source,
    wanted: usize,
    seed: u64,
    workers: usize,
    max_start_states: u64,
    progress: &ProgressBar,
) -> Result<(Vec<Executed>, u64)> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(workers.max(1))
        .build()
        .context("starting the worker threads")?;
    let batch = 8 * workers.max(1) as u64;
    let mut taken = Vec::with_capacity(wanted);
    let mut consumed = 0u64;
    let mut next = 0u64;
    while taken.len() < wanted && next < max_start_states {
        let end = (next + batch).min(max_start_states);
        let episodes: Vec<_> = pool.install(|| match source {
            Source::Privileged => (next..end)
                .into_par_iter()
                .map(|i| generator.episode(seed, i))
                .collect(),
            Source::Sampler { make, registration } => (next..end)
                .into_par_iter()
                .map_init(make, |sampler, i| {
                    generator.sampled_episode(seed, i, sampler.as_ref(), registration)
                })
                .collect(),
        });
        next = end;
        for e in episodes {
            if taken.len() >= wanted {
                break;
            }
            consumed += 1;
            let room = wanted - taken.len();
            taken.extend(e.executions.into_iter().take(room));
        }
        progress.set_position(taken.len() as u64);
    }
    Ok((taken, consumed))
}

/// Where a fidelity run's candidates come from.
pub enum Source {
    /// The data generator's draws from the true object.
    Privileged,
    /// A sampler on the cameras' cloud (one per worker thread, made by `make`), masks registered
    /// with `registration`.
    Sampler {
        /// Makes one thread's sampler.
        make: Box<dyn Fn() -> Box<dyn sampler::CandidateSampler> + Send + Sync>,
        /// Mask registration settings.
        registration: cloud::table::TableOptions,
    },
}

impl Source {
    /// The source named by `--sampler` under `config`; an input error for an unknown name or a
    /// sampler that cannot be built (e.g. a missing model).
    pub fn parse(name: &str, config: &Config) -> Result<Source> {
        if name == "privileged" {
            return Ok(Source::Privileged);
        }
        let kind = shared_types::messages::SamplerKind::from_name(name).ok_or_else(|| {
            InputError(format!(
                "--sampler {name:?}: expected privileged or a sampler kind ({})",
                shared_types::messages::SamplerKind::ALL
                    .map(|k| k.name())
                    .join(", ")
            ))
        })?;
        let model = robot::RobotModel::from_urdf(&config.robot_urdf()?)?;
        let (tunables, context) = (config.sampler.clone(), sampler::SamplerContext::of(config));
        // Built once here so that a bad model is refused before any work.
        sampler::new_sampler(kind, &model, &tunables, context)
            .map_err(|e| InputError(format!("--sampler {name}: {e}")))?;
        Ok(Source::Sampler {
            make: Box::new(move || {
                sampler::new_sampler(kind, &model, &tunables, context)
                    .expect("the sampler was built once already")
            }),
            registration: cloud::table::TableOptions::from_config(&config.registration),
        })
    }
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
    let workers = args.workers.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let tol = FidelityTolerances::default();
    let source = Source::parse(&args.sampler, config)?;
    let mut rows = Vec::new();
    let mut dump = match &args.dump {
        Some(path) => Some(std::io::BufWriter::new(
            std::fs::File::create(path)
                .map_err(|e| InputError(format!("cannot create {}: {e}", path.display())))?,
        )),
        None => None,
    };
    for skill in skills {
        let generator = Generator::new(config, skill, args.split, GenOptions::default())
            .context("setting up the samples")?;
        let bounds = (
            generator.tolerances().max_speed_mps,
            generator.tolerances().max_table_penetration_m,
        );
        let progress = ProgressBar::new(args.samples as u64);
        progress.set_style(
            ProgressStyle::with_template(
                "{prefix} [{elapsed_precise}] {bar:30} {pos}/{len} samples ({per_sec}, eta {eta})",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        progress.set_prefix(format!("fidelity {}", skill.name()));
        let clock = Instant::now();
        let max_starts = 1000 + 100 * args.samples as u64;
        let (samples, starts) = collect(
            &generator,
            &source,
            args.samples,
            args.seed,
            workers,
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

/// One sample as a JSON object: where the object ended against its goal, contact and cause.
pub fn sample_json(e: &Executed, tol: &FidelityTolerances) -> serde_json::Value {
    let o = &e.outcome;
    let goal = e.params.transform * e.start_pose;
    let end = o.achieved * e.start_pose;
    let d = (end.translation.vector - goal.translation.vector) * 1e3;
    let pose = |p: &nalgebra::Isometry3<f64>| {
        let q = p.rotation.coords;
        serde_json::json!({"pos": p.translation.vector.as_slice(), "quat_xyzw": [q.x, q.y, q.z, q.w]})
    };
    serde_json::json!({
        "skill": e.params.skill.name(),
        "start_id": e.start_id,
        "candidate": e.candidate,
        "dims_m": e.dims,
        "palm_right": e.params.palm_right.as_ref().map(pose),
        "palm_left": e.params.palm_left.as_ref().map(pose),
        "start": pose(&e.start_pose),
        "goal": pose(&goal),
        "end": pose(&end),
        "error_mm": [d.x, d.y, d.z],
        "pos_error_mm": o.pos_error_m * 1e3,
        "ori_error_deg": o.ori_error_rad.to_degrees(),
        "on_intended_face": o.on_intended_face,
        "sticking": o.sticking,
        "held_fraction": o.steps.iter().map(|s| s.held_fraction).collect::<Vec<_>>(),
        "max_speed_mps": o.max_speed_mps,
        "lowest_z_mm": o.lowest_z_m * 1e3,
        "median_force_n": o.steps.iter().map(|s| s.median_force_n).collect::<Vec<_>>(),
        "miss": miss_of(e, tol).map(FailureClass::name),
        "datagen_rejection": e.rejection,
    })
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

#[cfg(test)]
mod tests;
