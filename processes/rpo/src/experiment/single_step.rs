//! `rpo experiment single-step` and `rpo experiment cylinders` (`docs/architecture.md` §12): one
//! skill, one step, every sampler (arm) on the same start states, as the paper's Fig. 4 and 5.
//!
//! A trial is one start state of one object for one arm: the object is placed in a stable pose
//! in the skill's start region, settled and captured by the cameras; the arm's sampler proposes
//! `--candidates` (15) candidates in one job on the 100-point cloud; each is planned on the
//! geometry the cloud shows. (a) *planning* succeeds when one is feasible; the first feasible
//! one is executed on the true object in physics. (b) *mask placement* succeeds when the masked
//! points end within 1 cm of the table; (c) *execution* succeeds when the final pose is within
//! 1 cm / 15° of the candidate's subgoal, resting on the intended face, and the run was sane;
//! (d) the executed position and orientation errors. Every arm sees the same start states,
//! cameras' noise and job seed. Trials are appended to `trials.jsonl` as they finish, so an
//! interrupted run keeps them and `--resume` runs only the rest.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use shared_types::ObjectShape;
use shared_types::config::Config;
use shared_types::messages::SkillKind;
use shared_types::progress;

use super::arms::Arm;
use dataset::Split;
use report::chart::{BarSeries, grouped_bars};
use report::stats::{Rate, cell, median};
use shared_types::InputError;
use world::journal::{Journal, Start};
use world::single_step::{Trial, TrialObject};
use world::trials::{Flow, TrialPool, workers_or_cores};
use world::{World, WorldOptions};

/// Most trials one single-step run holds (objects × starts × arms).
pub const MAX_TRIALS: usize = 1_000_000;

/// Options both single-step experiments share.
#[derive(Debug, Clone, clap::Args, Serialize)]
pub struct TrialArgs {
    /// Start states per object.
    #[arg(long, default_value_t = 30)]
    pub starts: usize,
    /// Candidates asked of a sampler per start state (one job); planning succeeds if one of them
    /// is feasible.
    #[arg(long, default_value_t = 15)]
    pub candidates: usize,
    /// Seed of the objects, start states, cameras' noise and sampler jobs.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// An arm to run (repeatable): uniform, heuristic, learned (the configured model), or the
    /// stem of a model of the skill (e.g. config/models/variants/joint-direct_t-gat,
    /// config/models/pull). Default: uniform, heuristic, and for grasp the configured model and
    /// every model in --variants, for pull and push the bundled model.
    #[arg(long = "arm", value_name = "ARM")]
    pub arms: Vec<String>,
    /// Folder of model variants run beside the default model when no --arm is given (grasp
    /// only).
    #[arg(long, default_value = "config/models/variants")]
    pub variants: PathBuf,
    /// Worker threads (default: one per core).
    #[arg(long)]
    pub workers: Option<usize>,
    /// Output folder: trials.jsonl, results.json, table.md, chart.png.
    #[arg(long)]
    pub out: PathBuf,
    /// Continue the run in --out: trials already in its trials.jsonl are kept, not rerun.
    #[arg(long, conflicts_with = "fresh")]
    pub resume: bool,
    /// Start over in an --out that holds trials of an earlier run (they are discarded); without
    /// --resume or --fresh such a folder is refused.
    #[arg(long)]
    pub fresh: bool,
}

/// `rpo experiment single-step`.
#[derive(Debug, Clone, clap::Args, Serialize)]
pub struct SingleStepArgs {
    /// Skill: grasp, pull_right, pull_left, push_right or push_left.
    #[arg(long, default_value = "grasp")]
    pub skill: String,
    /// Objects: drawn from the test split (never trained on).
    #[arg(long, default_value_t = 20)]
    pub objects: usize,
    /// Their families (`--shapes`, taken in turn; cuboid sizes by default) or `--mesh FILE`.
    #[command(flatten)]
    #[serde(flatten)]
    pub objects_from: shapes::cli::ObjectArgs,
    /// The trials.
    #[command(flatten)]
    pub trial: TrialArgs,
}

/// `rpo experiment cylinders`.
#[derive(Debug, Clone, clap::Args, Serialize)]
pub struct CylinderArgs {
    /// Cylinder radii (m), comma-separated; every radius with every height.
    #[arg(long, value_delimiter = ',', default_value = "0.025,0.03,0.035,0.04")]
    pub radii: Vec<f64>,
    /// Cylinder heights (m), comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "0.06,0.08,0.1,0.12")]
    pub heights: Vec<f64>,
    /// The trials.
    #[command(flatten)]
    pub trial: TrialArgs,
}

/// One arm's figures.
#[derive(Debug, Clone, Serialize)]
pub struct ArmSummary {
    /// The arm.
    pub arm: String,
    /// Start states run (not skipped).
    pub starts: usize,
    /// Start states skipped (unusable for every arm).
    pub skipped: usize,
    /// (a) a feasible candidate among the job's.
    pub planning: Rate,
    /// Share of the candidates asked for that came back feasible.
    pub feasible_share: Rate,
    /// (b) masked points on the table, of the executed candidates with a mask.
    pub mask_placement: Rate,
    /// (c) execution success, of the executed.
    pub execution: Rate,
    /// Planned and executed successfully, of all start states.
    pub overall: Rate,
    /// Sticking contact, of the executed.
    pub sticking: Rate,
    /// (d) median executed position error (mm).
    pub median_pos_error_mm: Option<f64>,
    /// (d) median executed orientation error (degrees).
    pub median_ori_error_deg: Option<f64>,
    /// Misses by class, of the executed.
    pub failures: BTreeMap<String, usize>,
    /// The infeasible candidates' verdicts, with counts.
    pub verdicts: BTreeMap<String, usize>,
}

/// Summarises the trials of `arm`.
pub fn summarise(arm: &str, trials: &[Trial]) -> ArmSummary {
    let mine: Vec<&Trial> = trials.iter().filter(|t| t.arm == arm).collect();
    let run: Vec<&Trial> = mine
        .iter()
        .copied()
        .filter(|t| t.skipped.is_none())
        .collect();
    let executed: Vec<&Trial> = run.iter().copied().filter(|t| t.executed).collect();
    let mut failures = BTreeMap::new();
    let mut verdicts = BTreeMap::new();
    for t in &run {
        if let Some(f) = &t.failure {
            *failures.entry(f.clone()).or_insert(0) += 1;
        }
        for (code, n) in &t.verdicts {
            *verdicts.entry(code.clone()).or_insert(0) += n;
        }
    }
    ArmSummary {
        arm: arm.to_string(),
        starts: run.len(),
        skipped: mine.len() - run.len(),
        planning: Rate::count(run.iter().map(|t| t.planned)),
        feasible_share: Rate::of(
            run.iter().map(|t| t.feasible).sum(),
            run.iter().map(|t| t.asked).sum(),
        ),
        mask_placement: Rate::count(executed.iter().filter_map(|t| t.mask_placed)),
        execution: Rate::count(executed.iter().map(|t| t.success == Some(true))),
        overall: Rate::count(run.iter().map(|t| t.success == Some(true))),
        sticking: Rate::count(executed.iter().map(|t| t.sticking == Some(true))),
        median_pos_error_mm: median(executed.iter().filter_map(|t| t.pos_error_mm)),
        median_ori_error_deg: median(executed.iter().filter_map(|t| t.ori_error_deg)),
        failures,
        verdicts,
    }
}

/// Runs `rpo experiment single-step`.
pub fn single_step(args: &SingleStepArgs, config: &Config) -> Result<Vec<ArmSummary>> {
    let skill = SkillKind::from_name(&args.skill).ok_or_else(|| {
        InputError(format!(
            "--skill {:?}: expected one of {}",
            args.skill,
            SkillKind::ALL.map(|s| s.name()).join(", ")
        ))
    })?;
    if args.objects == 0 || args.objects > 10_000 {
        return Err(InputError(format!("--objects {}: allowed 1..=10000", args.objects)).into());
    }
    let source = args
        .objects_from
        .source(config)
        .map_err(|e| InputError(e.to_string()))?;
    if !source.is_cuboids() {
        let drawn = world::construct::objects_of(&source, args.objects, args.trial.seed, config)
            .map_err(|e| InputError(e.to_string()))?;
        let objects: Vec<TrialObject> = drawn
            .into_iter()
            .map(|(family, shape)| {
                TrialObject::new(shape, false).ok_or_else(|| {
                    InputError(format!("a {family} object has no stable pose")).into()
                })
            })
            .collect::<Result<_>>()?;
        let title = format!(
            "single step, {}: {} test-split objects ({})",
            skill.name(),
            objects.len(),
            source.describe()
        );
        return run(skill, &objects, &args.trial, args, &title, config);
    }
    let o = &config.object;
    let mut rng = ChaCha8Rng::seed_from_u64(args.trial.seed);
    let objects: Vec<TrialObject> = (0..args.objects)
        .map(|_| {
            let dims =
                dataset::split::sample_size(Split::Test, o.min_edge_m, o.max_edge_m, &mut rng)
                    .ok_or_else(|| {
                        InputError(
                            "the test split holds no size in object.min_edge_m..max_edge_m".into(),
                        )
                    })?;
            TrialObject::new(ObjectShape::Cuboid { dims }, false)
                .ok_or_else(|| InputError(format!("cuboid {dims:?} has no stable pose")).into())
        })
        .collect::<Result<_>>()?;
    let title = format!(
        "single step, {}: {} test-split cuboids",
        skill.name(),
        objects.len()
    );
    run(skill, &objects, &args.trial, args, &title, config)
}

/// Runs `rpo experiment cylinders`: the single-step grasp experiment on upright cylinders.
pub fn cylinders(args: &CylinderArgs, config: &Config) -> Result<Vec<ArmSummary>> {
    let mut objects = Vec::new();
    for &radius in &args.radii {
        for &height in &args.heights {
            let shape = ObjectShape::Cylinder { radius, height };
            if shape.validate().is_err()
                || !(0.005..=0.2).contains(&radius)
                || !(0.01..=0.3).contains(&height)
            {
                return Err(InputError(format!(
                    "cylinder radius {radius} m, height {height} m: allowed radius 0.005..=0.2, height 0.01..=0.3"
                ))
                .into());
            }
            objects.push(TrialObject::new(shape, true).ok_or_else(|| {
                InputError(format!(
                    "cylinder r {radius} h {height}: no upright stable pose"
                ))
            })?);
        }
    }
    if objects.is_empty() {
        return Err(InputError("--radii and --heights must name at least one each".into()).into());
    }
    let title = format!(
        "single step, grasp: {} cylinders (never trained on)",
        objects.len()
    );
    run(
        SkillKind::Grasp,
        &objects,
        &args.trial,
        args,
        &title,
        config,
    )
}

/// The arms of `args` for `skill`.
fn arms_of(args: &TrialArgs, skill: SkillKind, config: &Config) -> Result<Vec<Arm>> {
    if args.arms.is_empty() {
        let mut arms = vec![
            Arm::parse("uniform", skill, config)?,
            Arm::parse("heuristic", skill, config)?,
        ];
        if skill == SkillKind::Grasp {
            arms.push(Arm::parse("learned", skill, config)?);
            arms.extend(Arm::variants_in(&args.variants, config)?);
        } else {
            // Pulls and pushes are not learned by default: the bundled model of the family.
            arms.push(Arm::parse(
                &format!("config/models/{}", skill.family()),
                skill,
                config,
            )?);
        }
        return Ok(unique(arms));
    }
    let arms = args
        .arms
        .iter()
        .map(|a| Arm::parse(a, skill, config))
        .collect::<Result<Vec<_>>>()?;
    Ok(unique(arms))
}

/// `arms` with every repeated name (two models of one variant) told apart by a number.
fn unique(mut arms: Vec<Arm>) -> Vec<Arm> {
    let mut seen: BTreeMap<String, usize> = BTreeMap::new();
    for arm in &mut arms {
        let n = seen.entry(arm.name.clone()).or_insert(0);
        *n += 1;
        if *n > 1 {
            arm.name = format!("{} #{n}", arm.name);
        }
    }
    arms
}

/// The run's sizes are in range, and so is their product (the trial list is made up front).
fn check_sizes(args: &TrialArgs, objects: usize, arms: usize) -> Result<()> {
    if args.starts == 0 || args.starts > 100_000 || !(1..=64).contains(&args.candidates) {
        return Err(InputError(format!(
            "--starts {} / --candidates {}: allowed 1..=100000 / 1..=64",
            args.starts, args.candidates
        ))
        .into());
    }
    if args.workers == Some(0) {
        return Err(InputError("--workers must be at least 1".into()).into());
    }
    // Hardening 2, finding 6: the trial list is made up front (objects × starts × arms).
    let trials = (objects as u128) * (args.starts as u128) * (arms as u128);
    if trials > MAX_TRIALS as u128 {
        return Err(InputError(format!(
            "{} objects x {} starts x {} arms = {trials} trials, allowed at most {MAX_TRIALS}",
            objects, args.starts, arms
        ))
        .into());
    }
    Ok(())
}

/// Runs every arm on every start state of `objects`, writes the results into `args.out`.
fn run<A: Serialize>(
    skill: SkillKind,
    objects: &[TrialObject],
    args: &TrialArgs,
    all_args: &A,
    title: &str,
    config: &Config,
) -> Result<Vec<ArmSummary>> {
    let arms = arms_of(args, skill, config)?;
    check_sizes(args, objects.len(), arms.len())?;
    let settings = serde_json::json!({
        "title": title,
        "skill": skill.name(),
        "objects": objects.iter().map(|o| o.shape.to_string()).collect::<Vec<_>>(),
        "starts": args.starts,
        "candidates": args.candidates,
        "seed": args.seed,
    });
    let start = match (args.resume, args.fresh) {
        (true, _) => Start::Resume,
        (false, true) => Start::Fresh,
        (false, false) => Start::New,
    };
    let journal = Journal::open(&args.out, &settings, start)?;
    let done = journal.done::<Trial>();
    let world = World::new(config, skill, Split::Test, WorldOptions::default())
        .context("setting up the trials")?;
    let registration = config.registration.clone();
    let finished: std::collections::HashSet<(&str, usize, usize)> = done
        .iter()
        .map(|t| (t.arm.as_str(), t.object, t.start))
        .collect();
    let mut todo = Vec::new();
    for j in 0..objects.len() {
        for i in 0..args.starts {
            for (a, arm) in arms.iter().enumerate() {
                if !finished.contains(&(arm.name.as_str(), j, i)) {
                    todo.push((j, i, a));
                }
            }
        }
    }
    let total = objects.len() * args.starts * arms.len();
    let progress = progress::bar("trials", total as u64, "trials");
    progress.set_position((total - todo.len()) as u64);
    let pool = TrialPool::new(workers_or_cores(args.workers))?;
    let clock = Instant::now();
    let mut journal = journal;
    let mut trials = done;
    pool.run(
        todo.len() as u64,
        || (0..arms.len()).map(|_| None).collect::<Vec<_>>(),
        |samplers, k| -> Result<Trial> {
            let (j, i, a) = todo[k as usize];
            let arm = &arms[a];
            let sampler = arm.sampler_in(&mut samplers[a])?;
            let start_id = (j * args.starts + i) as u64;
            let (start, trial) =
                objects[j].start(world.region(), args.seed, start_id, args.candidates);
            let episode = world.sampled_start(start_id, &start, &trial, sampler, &registration);
            Ok(Trial::of(
                &arm.name,
                (j, i, args.candidates),
                &objects[j].shape,
                &episode,
            ))
        },
        |_, trial| -> Result<Flow> {
            let trial = trial?;
            journal.append(&trial)?;
            trials.push(trial);
            progress::advance(&progress, 1);
            Ok(Flow::More)
        },
    )?;
    progress.finish_and_clear();
    let summaries: Vec<ArmSummary> = arms.iter().map(|a| summarise(&a.name, &trials)).collect();
    // A resumed run's wall time adds to the time the earlier runs took.
    let before = if args.resume {
        std::fs::read_to_string(args.out.join("results.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .and_then(|d| d.get("elapsed_s").and_then(serde_json::Value::as_f64))
            .unwrap_or(0.0)
    } else {
        0.0
    };
    let elapsed = before + clock.elapsed().as_secs_f64();
    write_outputs(
        &args.out, title, all_args, &arms, &summaries, config, elapsed,
    )?;
    Ok(summaries)
}

/// results.json, table.md and chart.png of a single-step run; prints the table.
fn write_outputs<A: Serialize>(
    out: &Path,
    title: &str,
    args: &A,
    arms: &[Arm],
    summaries: &[ArmSummary],
    config: &Config,
    elapsed_s: f64,
) -> Result<()> {
    let table = markdown(title, summaries);
    println!("{table}");
    let doc = serde_json::json!({
        "title": title,
        "args": args,
        "arms": arms,
        "summaries": summaries,
        "elapsed_s": elapsed_s,
        "config": config,
    });
    let results = out.join("results.json");
    std::fs::write(&results, serde_json::to_string_pretty(&doc)? + "\n")
        .with_context(|| format!("writing {}", results.display()))?;
    std::fs::write(out.join("table.md"), &table)
        .with_context(|| format!("writing {}", out.join("table.md").display()))?;
    let series: Vec<BarSeries> = summaries
        .iter()
        .map(|s| BarSeries {
            name: &s.arm,
            // A rate of no trials has no bar (its interval would span [0, 1]).
            rates: [s.planning, s.mask_placement, s.execution]
                .into_iter()
                .map(|r| (r.n > 0).then_some(r))
                .collect(),
        })
        .collect();
    let chart = out.join("chart.png");
    grouped_bars(
        &chart,
        title,
        &["(a) planning", "(b) mask placement", "(c) execution"],
        &series,
    )?;
    eprintln!(
        "wrote {}, table.md and chart.png ({elapsed_s:.0} s)",
        results.display()
    );
    Ok(())
}

/// The summary table, with 95 % intervals.
pub fn markdown(title: &str, summaries: &[ArmSummary]) -> String {
    let mut s = format!(
        "{title}\n\n| arm | starts | (a) planning | feasible share | (b) mask placement | (c) execution | sticking | (d) median pos / ori error | misses |\n|---|---:|---|---|---|---|---|---|---|\n"
    );
    for a in summaries {
        let misses: Vec<String> = a.failures.iter().map(|(k, v)| format!("{k} {v}")).collect();
        s += &format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} mm / {}° | {} |\n",
            a.arm,
            a.starts,
            a.planning.cell(),
            a.feasible_share.cell(),
            a.mask_placement.cell(),
            a.execution.cell(),
            a.sticking.cell(),
            cell(a.median_pos_error_mm, 1),
            cell(a.median_ori_error_deg, 1),
            if misses.is_empty() {
                "–".into()
            } else {
                misses.join(", ")
            },
        );
    }
    s + "\nRates are k/n with Wilson 95 % intervals; (b), (c), sticking and (d) are of the executed trials (the first feasible candidate of each start state).\n"
}
