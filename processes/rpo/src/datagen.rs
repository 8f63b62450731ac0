//! Data generation by rejection sampling with privileged object knowledge (`docs/architecture.md` §7):
//! `rpo datagen --skill S --records N --out DIR`.
//!
//! Start states are drawn (an object of the split, a stable pose by probability, a random yaw and
//! xy in the skill's region), settled in the simulator and captured by the camera rig once; skill
//! parameters are drawn from the true model (`world::privileged`), planned and executed with
//! physics; a candidate becomes a record when the judged execution is sane, keeps sticking
//! contact and ends within the pose tolerances of its subgoal. Start state `i` uses its own
//! random stream of `(seed, i)` and a copy of the pristine physics world, and episodes are
//! consumed in index order: the same seed gives the same records whatever the number of workers.
//!
//! Output: `DIR/data.npz` (arrays: [`dataset`]) and `DIR/manifest.json` (config, arguments,
//! counts, rejection reasons, timing, split rule). NumPy: `np.load("DIR/data.npz")["points"]`.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use serde::Serialize;
use serde_json::json;
use shared_types::config::Config;
use shared_types::messages::SkillKind;
use shared_types::progress;

use crate::input;
use dataset::{Dataset, Split, npy, record, split};
use shapes::cli::ObjectArgs;
use world::datagen::{Generated, generate};
use world::privileged::PrivilegedOptions;
use world::trials::{TrialPool, workers_or_cores};
use world::{World, WorldOptions};

/// Arguments of `rpo datagen`.
#[derive(Debug, Clone, clap::Args, Serialize)]
pub struct DatagenArgs {
    /// Skill: pull_right, pull_left, push_right, push_left or grasp.
    #[arg(long)]
    pub skill: String,
    /// Records to generate.
    #[arg(long)]
    pub records: usize,
    /// Output directory (created if missing); gets data.npz and manifest.json.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Seed: the same seed gives the same dataset, whatever the number of workers.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Worker threads (default: one per core).
    #[arg(long)]
    pub workers: Option<usize>,
    /// Object sizes to draw from (see `datagen::split`).
    #[arg(long, value_enum, default_value = "train")]
    pub split: Split,
    /// The objects (`--shapes` families, drawn uniformly: held-out families have test objects
    /// only; or `--mesh FILE`).
    #[command(flatten)]
    #[serde(flatten)]
    pub objects: ObjectArgs,
    /// Parameter candidates drawn per start state (each start state is settled and captured once).
    #[arg(long, default_value_t = 4)]
    pub candidates_per_start: usize,
    /// Settle time after placing the object (s).
    #[arg(long, default_value_t = 0.5)]
    pub settle_s: f64,
    /// Time the arms hold still after the executed trajectory, before judging (s).
    #[arg(long, default_value_t = 0.3)]
    pub settle_after_s: f64,
    /// Largest final position error of an accepted record (m).
    #[arg(long, default_value_t = 0.003)]
    pub pos_tol_m: f64,
    /// Largest 1 − |q_w| of the final orientation error quaternion of an accepted record.
    #[arg(long, default_value_t = 0.01)]
    pub ori_tol: f64,
    /// Execute whole plans, home to home (default: only the contact part, from 0.25 s before the
    /// first contact waypoint to 0.25 s after the last; the arms start there at once).
    #[arg(long)]
    pub full_execution: bool,
    /// Keep at most this many points of each full cloud (a seeded uniform random subset, in
    /// capture order; default: all, which at 640 x 480 is about 18 000 points, ~220 KB a record).
    #[arg(long, value_name = "POINTS")]
    pub full_points_max: Option<usize>,
    /// Give up after this many start states (default: 1000 + 200 per record).
    #[arg(long)]
    pub max_start_states: Option<u64>,
}

/// Most records one `rpo datagen` run makes (each keeps its full cloud in memory until the end:
/// tens of kilobytes).
pub const MAX_RECORDS: usize = 100_000;

/// The options of a generator from the command line.
pub fn options_of(args: &DatagenArgs, config: &Config) -> Result<WorldOptions> {
    Ok(WorldOptions {
        candidates_per_start: args.candidates_per_start,
        settle_s: args.settle_s,
        settle_after_s: args.settle_after_s,
        pos_tol_m: args.pos_tol_m,
        ori_tol: args.ori_tol,
        trim: !args.full_execution,
        sampler: PrivilegedOptions::from_config(config),
        full_points_max: args.full_points_max,
        objects: args.objects.source(config)?,
        ..WorldOptions::default()
    })
}

/// The skill of `args`, or an input error naming the first bad argument.
fn check_args(args: &DatagenArgs) -> Result<SkillKind> {
    let skill = SkillKind::from_name(&args.skill).ok_or_else(|| {
        input(format!(
            "unknown skill {:?}: expected one of {}",
            args.skill,
            SkillKind::ALL.map(|s| s.name()).join(", ")
        ))
    })?;
    if args.records == 0 || args.records > MAX_RECORDS {
        return Err(input(format!(
            "--records {}: allowed 1..={MAX_RECORDS}",
            args.records
        )));
    }
    if args.workers == Some(0) {
        return Err(input("--workers must be at least 1"));
    }
    if args.candidates_per_start == 0 {
        return Err(input("--candidates-per-start must be at least 1"));
    }
    if args.max_start_states == Some(0) {
        return Err(input("--max-start-states must be at least 1"));
    }
    for (flag, v, max) in [
        ("--settle-s", args.settle_s, simulator::world::MAX_SETTLE_S),
        (
            "--settle-after-s",
            args.settle_after_s,
            simulator::world::MAX_SETTLE_S,
        ),
        ("--pos-tol-m", args.pos_tol_m, 1.0),
        ("--ori-tol", args.ori_tol, 1.0),
    ] {
        if !(v.is_finite() && (0.0..=max).contains(&v)) {
            return Err(input(format!("{flag} must be within [0, {max}], got {v}")));
        }
    }
    Ok(skill)
}

/// Creates `dir` and checks that a file can be written in it.
fn prepare_out_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| {
        input(format!(
            "cannot create output directory {}: {e}",
            dir.display()
        ))
    })?;
    let probe = dir.join(".rpo-datagen-write-test");
    std::fs::File::create(&probe)
        .and_then(|mut f| f.write_all(b"ok"))
        .map_err(|e| {
            input(format!(
                "output directory {} is not writable: {e}",
                dir.display()
            ))
        })?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// Runs `rpo datagen`.
pub fn run(args: &DatagenArgs, config: &Config) -> Result<()> {
    let skill = check_args(args)?;
    let least = config.camera.downsample_points;
    if args.full_points_max.is_some_and(|m| m < least) {
        return Err(input(format!(
            "--full-points-max must be at least camera.downsample_points ({least})"
        )));
    }
    prepare_out_dir(&args.out)?;
    let pool = TrialPool::new(workers_or_cores(args.workers))?;
    let workers = pool.workers();
    let world = World::new(config, skill, args.split, options_of(args, config)?)
        .context("setting up data generation")?;
    let max_starts = args
        .max_start_states
        .unwrap_or(1000 + 200 * args.records as u64);

    let progress = progress::bar(
        &format!("datagen {}", skill.name()),
        args.records as u64,
        "records",
    );
    let done = generate(
        &world,
        args.records,
        args.seed,
        &pool,
        max_starts,
        &progress,
    )?;
    progress.finish_and_clear();

    let data = args.out.join(dataset::DATA_FILE);
    if !done.records.is_empty() {
        Dataset::write_npz(&data, &done.records)
            .with_context(|| format!("writing {}", data.display()))?;
    }
    let manifest = manifest(args, config, &world, workers, &done)?;
    let path = args.out.join(dataset::MANIFEST_FILE);
    std::fs::write(&path, serde_json::to_string_pretty(&manifest)? + "\n")
        .with_context(|| format!("writing {}", path.display()))?;
    let t = &done.tally;
    eprintln!(
        "datagen {}: {} records from {} candidates ({:.1} % accepted) and {} start states in {:.1} s \
         ({:.2} records/s) -> {}",
        skill.name(),
        done.records.len(),
        t.candidates,
        100.0 * t.acceptance_ratio(),
        t.start_states,
        done.elapsed.as_secs_f64(),
        done.records.len() as f64 / done.elapsed.as_secs_f64().max(1e-9),
        args.out.display()
    );
    if !done.complete {
        bail!(
            "only {} of {} records after {} start states (--max-start-states); wrote what there is",
            done.records.len(),
            args.records,
            t.start_states
        );
    }
    Ok(())
}

/// The manifest of a finished run.
fn manifest(
    args: &DatagenArgs,
    config: &Config,
    world: &World,
    workers: usize,
    done: &Generated,
) -> Result<serde_json::Value> {
    let t = &done.tally;
    let o = world.options();
    let r = world.region();
    let tol = world.tolerances();
    let arrays = Dataset::arrays(&done.records)?;
    let arrays: serde_json::Map<String, serde_json::Value> = arrays
        .iter()
        .map(|(name, a)| {
            let dtype = match a.dtype {
                npy::Dtype::F32 => "float32",
                npy::Dtype::F64 => "float64",
                npy::Dtype::I32 => "int32",
                npy::Dtype::I64 => "int64",
                npy::Dtype::U8 => "uint8",
            };
            (name.to_string(), json!({"dtype": dtype, "shape": a.shape}))
        })
        .collect();
    let elapsed = done.elapsed.as_secs_f64();
    Ok(json!({
        "format": dataset::FORMAT,
        "data_file": dataset::DATA_FILE,
        "skill": world.skill().name(),
        "skill_code": world.skill() as i32,
        "split": args.split.name(),
        "split_rule": {
            "description": split::rule_description(),
            "lattice_m": split::LATTICE_M,
            "modulus": split::MODULUS,
            "salt": format!("{:#018x}", split::SALT),
        },
        "seed": args.seed,
        "args": args,
        "workers": workers,
        "config": config,
        "generation": {
            "candidates_per_start": o.candidates_per_start,
            "settle_s": o.settle_s,
            "settle_after_s": o.settle_after_s,
            "trimmed_execution": o.trim,
            "lead_s": o.lead_s,
            "tail_s": o.tail_s,
            "start_region": {"x_m": [r.x_m.0, r.x_m.1], "y_m": [r.y_m.0, r.y_m.1], "yaw_rad": r.yaw_rad},
            "palm_clearance_m": o.sampler.clearance_m,
            "mask_height_m": record::MASK_HEIGHT_M,
            "full_points_max": o.full_points_max,
        },
        "acceptance": {
            "pos_tol_m": o.pos_tol_m,
            "ori_tol_one_minus_abs_qw": o.ori_tol,
            "contact_force_n": tol.contact_force_n,
            "push_contact_force_n": tol.push_contact_force_n,
            "contact_fraction": tol.contact_fraction,
            "max_speed_mps": tol.max_speed_mps,
        },
        "counts": {
            "records": done.records.len(),
            "requested": args.records,
            "complete": done.complete,
            "start_states": t.start_states,
            "start_states_rejected": t.start_states_rejected,
            "candidates": t.candidates,
            "accepted": t.accepted,
        },
        "acceptance_ratio": t.acceptance_ratio(),
        "rejections": t.rejections,
        "elapsed_s": elapsed,
        "records_per_s": done.records.len() as f64 / elapsed.max(1e-9),
        "stage_time_s": t.stage_seconds(),
        "arrays": arrays,
    }))
}
