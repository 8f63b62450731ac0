//! `rpo experiment multi-step` (Table I): each sampler plans and executes the same problems
//! through the real processes, one `rpo eval` run per sampler at the largest budget, with the
//! same search seed per problem. A smaller budget counts the plans found within it (the planner
//! stops at its first plan, so a run at 30 s holds the 10 s run's plans up to timing noise), and
//! the sample cap counts the plans found within that many candidates. Results per problem are
//! written by `rpo eval` after every problem; `--resume` runs only the problems a sampler has not
//! finished (with the seeds they would have had) and merges the results.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};
use shared_types::cli::ConfigArgs;
use shared_types::config::Config;
use shared_types::messages::SamplerKind;

use report::chart::{Panel, curves};
use report::stats::{Rate, cell, median};
use shared_types::InputError;

/// `rpo experiment multi-step`.
#[derive(Debug, Clone, clap::Args, Serialize)]
pub struct MultiStepArgs {
    /// Problem file (`rpo problems --skeleton pg --skeleton gp --skeleton pgp ...`).
    #[arg(long)]
    pub problems: PathBuf,
    /// Samplers to compare (repeatable; default learned, uniform and heuristic).
    #[arg(long = "sampler", value_enum)]
    pub samplers: Vec<SamplerKind>,
    /// Planning budgets (s), comma-separated; one run at the largest.
    #[arg(long, value_delimiter = ',', default_value = "10,30")]
    pub budgets: Vec<f64>,
    /// Sample cap at which success is also counted.
    #[arg(long, default_value_t = 500)]
    pub sample_cap: u64,
    /// Valid problems per skeleton, the first of each in file order.
    #[arg(long, default_value_t = 100)]
    pub per_skeleton: usize,
    /// Seed of the searches (problem i uses seed + i, for every sampler).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Sampler workers per run (`rpo eval --samplers`).
    #[arg(long, default_value_t = 1)]
    pub workers: usize,
    /// Output folder: problems.json, SAMPLER.json (per problem), results.json, table.md,
    /// time.png, samples.png.
    #[arg(long)]
    pub out: PathBuf,
    /// Continue the run in --out: finished samplers are kept, a partial one continues (their
    /// sampler, budget, seed and problems must be this run's).
    #[arg(long, conflicts_with = "fresh")]
    pub resume: bool,
    /// Start over in an --out that holds results of an earlier run (they are replaced); without
    /// --resume or --fresh such a folder is refused.
    #[arg(long)]
    pub fresh: bool,
}

/// The part of a problem's result the experiment reads (`rpo eval`'s results file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// Problem id.
    pub id: String,
    /// Skeleton short name.
    pub skeleton: String,
    /// The problem could run.
    pub valid: bool,
    /// A plan was found within the run's budget.
    pub planned: bool,
    /// Planning time (s).
    pub planning_time_s: f64,
    /// Candidates evaluated.
    pub samples: u64,
    /// The plan was executed.
    pub executed: bool,
    /// Sticking contact held in every step.
    pub sticking_contact: bool,
    /// The execution reached the goal.
    pub goal_reached: bool,
}

/// One sampler on one skeleton at one budget (or sample cap).
#[derive(Debug, Clone, Serialize)]
pub struct Cell {
    /// Plans found within the budget, of the valid problems.
    pub planning: Rate,
    /// Sticking contact in every step, of those plans executed.
    pub sticking: Rate,
    /// Goal reached, of those plans executed.
    pub goal: Rate,
    /// Median planning time of those plans (s).
    pub median_time_s: Option<f64>,
    /// Median samples of those plans.
    pub median_samples: Option<f64>,
}

impl Cell {
    /// The figures of `outcomes` counting a plan only if `within` accepts it.
    pub fn of(outcomes: &[&Outcome], within: impl Fn(&Outcome) -> bool) -> Cell {
        let valid: Vec<&&Outcome> = outcomes.iter().filter(|o| o.valid).collect();
        let found: Vec<&&Outcome> = valid
            .iter()
            .copied()
            .filter(|o| o.planned && within(o))
            .collect();
        let executed: Vec<&&Outcome> = found.iter().copied().filter(|o| o.executed).collect();
        Cell {
            planning: Rate::of(found.len(), valid.len()),
            sticking: Rate::count(executed.iter().map(|o| o.sticking_contact)),
            goal: Rate::count(executed.iter().map(|o| o.goal_reached)),
            median_time_s: median(found.iter().map(|o| o.planning_time_s)),
            median_samples: median(found.iter().map(|o| o.samples as f64)),
        }
    }
}

/// The limit a cell counts plans within.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum Limit {
    /// A planning budget (s).
    Seconds(f64),
    /// A sample cap.
    Samples(u64),
}

impl Limit {
    fn admits(&self, o: &Outcome) -> bool {
        match *self {
            Limit::Seconds(s) => o.planning_time_s <= s,
            Limit::Samples(n) => o.samples <= n,
        }
    }

    fn label(&self) -> String {
        match self {
            Limit::Seconds(s) => format!("{s} s"),
            Limit::Samples(n) => format!("{n} samples"),
        }
    }
}

/// Runs `rpo experiment multi-step`.
pub fn run(args: &MultiStepArgs, config_args: &ConfigArgs, config: &Config) -> Result<()> {
    let samplers = if args.samplers.is_empty() {
        vec![
            SamplerKind::Learned,
            SamplerKind::Uniform,
            SamplerKind::Heuristic,
        ]
    } else {
        args.samplers.clone()
    };
    if args.budgets.is_empty()
        || args
            .budgets
            .iter()
            .any(|b| !(b.is_finite() && *b > 0.0 && *b <= 86_400.0))
    {
        return Err(InputError(format!(
            "--budgets {:?}: each in (0, 86400] s",
            args.budgets
        ))
        .into());
    }
    if args.per_skeleton == 0 {
        return Err(InputError("--per-skeleton must be at least 1".into()).into());
    }
    let budget = args.budgets.iter().copied().fold(0.0, f64::max);
    std::fs::create_dir_all(&args.out)
        .map_err(|e| InputError(format!("cannot create {}: {e}", args.out.display())))?;
    if !args.resume && !args.fresh {
        let earlier = samplers
            .iter()
            .map(|k| args.out.join(format!("{}.json", k.name())))
            .find(|p| p.exists());
        if let Some(p) = earlier {
            return Err(InputError(format!(
                "{} holds results of an earlier run: pass --resume to continue it or --fresh to replace them",
                p.display()
            ))
            .into());
        }
    }
    let (problems, ids) = select_problems(args, config)?;
    let clock = Instant::now();
    let mut all = BTreeMap::new();
    for kind in &samplers {
        let outcomes = run_sampler(args, config_args, *kind, &problems, &ids, budget)?;
        all.insert(kind.name().to_string(), outcomes);
    }
    let elapsed = clock.elapsed().as_secs_f64();
    let mut limits: Vec<Limit> = args.budgets.iter().map(|&b| Limit::Seconds(b)).collect();
    limits.push(Limit::Samples(args.sample_cap));
    write_outputs(args, &all, &limits, budget, config, elapsed)
}

/// Writes the first `--per-skeleton` valid problems of each skeleton to `OUT/problems.json`;
/// that file and its problem ids, in order.
fn select_problems(args: &MultiStepArgs, config: &Config) -> Result<(PathBuf, Vec<String>)> {
    let text = std::fs::read_to_string(&args.problems)
        .map_err(|e| InputError(format!("cannot read {}: {e}", args.problems.display())))?;
    let entries = world::problems::load(&text, config)
        .map_err(|e| InputError(format!("{}: {e}", args.problems.display())))?;
    let mut doc: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| InputError(format!("{}: {e}", args.problems.display())))?;
    let mut per: BTreeMap<String, usize> = BTreeMap::new();
    let mut keep = std::collections::HashSet::new();
    for e in &entries {
        if let world::problems::Entry::Valid(p) = e {
            let n = per.entry(p.skeleton_name.clone()).or_insert(0);
            if *n < args.per_skeleton && keep.insert(p.problem.id.clone()) {
                *n += 1;
            }
        }
    }
    if keep.is_empty() {
        return Err(InputError(format!("{}: no valid problem", args.problems.display())).into());
    }
    let list = doc
        .get_mut("problems")
        .and_then(|p| p.as_array_mut())
        .ok_or_else(|| InputError(format!("{}: no \"problems\" list", args.problems.display())))?;
    let mut seen = std::collections::HashSet::new();
    list.retain(|p| {
        let id = p.get("id").and_then(|i| i.as_str()).unwrap_or_default();
        keep.contains(id) && seen.insert(id.to_string())
    });
    let ids: Vec<String> = list
        .iter()
        .filter_map(|p| p.get("id").and_then(|i| i.as_str()).map(str::to_string))
        .collect();
    let path = args.out.join("problems.json");
    shared_types::output::refuse_clobber("--out", &path, &[("--problems", &args.problems)])?;
    shared_types::output::write_atomic(
        &path,
        (serde_json::to_string_pretty(&doc)? + "\n").as_bytes(),
    )
    .with_context(|| format!("writing {}", path.display()))?;
    let counts: Vec<String> = per.iter().map(|(k, v)| format!("{k} {v}")).collect();
    eprintln!(
        "multi-step: {} problems ({})",
        keep.len(),
        counts.join(", ")
    );
    Ok((path, ids))
}

/// The results of an `rpo eval` file, whether that run finished, and its settings
/// (`config.eval`).
fn read_results(path: &Path) -> Result<(Vec<Outcome>, bool, serde_json::Value)> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let doc: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
    let complete = doc
        .pointer("/config/complete")
        .and_then(|c| c.as_bool())
        .unwrap_or(false);
    let results = doc
        .get("results")
        .cloned()
        .map(serde_json::from_value::<Vec<Outcome>>)
        .transpose()
        .with_context(|| format!("reading the results of {}", path.display()))?
        .unwrap_or_default();
    let eval = doc.pointer("/config/eval").cloned().unwrap_or_default();
    Ok((results, complete, eval))
}

/// The results an earlier run of `kind` left in `path`, checked to belong to this run: the same
/// sampler, budget and seed, and its problems the first of `ids`, in order (so the rest keep
/// the seeds they would have had). An input error names what differs.
fn kept_results(
    path: &Path,
    kind: SamplerKind,
    budget: f64,
    seed: u64,
    ids: &[String],
) -> Result<(Vec<Outcome>, bool)> {
    let (done, complete, eval) = read_results(path)?;
    let differs = |what: &str| {
        InputError(format!(
            "--resume: {} was run with another {what}; use the same options or a new --out",
            path.display()
        ))
    };
    if eval.get("sampler").and_then(|v| v.as_str()) != Some(kind.name()) {
        return Err(differs("sampler").into());
    }
    if eval.get("budget_s").and_then(|v| v.as_f64()) != Some(budget) {
        return Err(differs("budget").into());
    }
    if eval.get("seed").and_then(|v| v.as_u64()) != Some(seed) {
        return Err(differs("seed").into());
    }
    let same_problems = done.len() <= ids.len()
        && done.iter().zip(ids).all(|(o, id)| &o.id == id)
        && (!complete || done.len() == ids.len());
    if !same_problems {
        return Err(differs("problem list").into());
    }
    Ok((done, complete))
}

/// One sampler's outcomes: run (or continued) with `rpo eval` at `budget` into `OUT/KIND.json`.
fn run_sampler(
    args: &MultiStepArgs,
    config_args: &ConfigArgs,
    kind: SamplerKind,
    problems: &Path,
    ids: &[String],
    budget: f64,
) -> Result<Vec<Outcome>> {
    let out = args.out.join(format!("{}.json", kind.name()));
    let (done, complete) = if args.resume && out.exists() {
        kept_results(&out, kind, budget, args.seed, ids)?
    } else {
        (Vec::new(), false)
    };
    if complete {
        eprintln!(
            "multi-step {}: kept the finished run in {}",
            kind.name(),
            out.display()
        );
        return Ok(done);
    }
    let (rest, seed) = if done.is_empty() {
        (problems.to_path_buf(), args.seed)
    } else {
        // The problems after the finished prefix, with the seeds they would have had.
        let text = std::fs::read_to_string(problems)?;
        let mut doc: serde_json::Value = serde_json::from_str(&text)?;
        if let Some(list) = doc.get_mut("problems").and_then(|p| p.as_array_mut()) {
            list.drain(..done.len().min(list.len()));
        }
        let rest = args.out.join(format!("{}.rest-problems.json", kind.name()));
        std::fs::write(&rest, serde_json::to_string(&doc)?)?;
        (rest, args.seed + done.len() as u64)
    };
    let part = if done.is_empty() {
        out.clone()
    } else {
        args.out.join(format!("{}.part.json", kind.name()))
    };
    eprintln!(
        "multi-step {}: rpo eval at {budget} s{}",
        kind.name(),
        if done.is_empty() {
            String::new()
        } else {
            format!(", continuing after {} problems", done.len())
        }
    );
    let exe = std::env::current_exe().context("finding the rpo binary")?;
    let status = Command::new(exe)
        .args(config_args.to_args())
        .arg("eval")
        .arg("--problems")
        .arg(&rest)
        .args(["--sampler", kind.name()])
        .args(["--budget-s", &budget.to_string()])
        .args(["--seed", &seed.to_string()])
        .args(["--samplers", &args.workers.to_string()])
        .arg("--out")
        .arg(&part)
        .status()
        .context("starting rpo eval")?;
    if !status.success() {
        bail!(
            "rpo eval --sampler {} ended with {status}; its finished problems are in {} (rerun with --resume)",
            kind.name(),
            part.display()
        );
    }
    if done.is_empty() {
        return Ok(read_results(&out)?.0);
    }
    let (more, _, _) = read_results(&part)?;
    let mut merged = done;
    merged.extend(more);
    let mut doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&part)?)?;
    doc["results"] = serde_json::to_value(&merged)?;
    doc["summary"] = serde_json::Value::Null;
    doc["config"]["complete"] = serde_json::Value::Bool(true);
    // The merged file describes the whole run (the continuation ran on the rest, seeded on).
    doc["config"]["eval"]["seed"] = serde_json::Value::from(args.seed);
    doc["config"]["problems"] = serde_json::Value::from(problems.display().to_string());
    std::fs::write(&out, serde_json::to_string_pretty(&doc)? + "\n")
        .with_context(|| format!("writing {}", out.display()))?;
    let _ = std::fs::remove_file(&part);
    let _ = std::fs::remove_file(&rest);
    Ok(merged)
}

/// The cells of every sampler and skeleton at every limit.
pub type Table = BTreeMap<String, BTreeMap<String, Vec<(Limit, Cell)>>>;

/// The table of `all` (sampler → outcomes) at `limits`.
pub fn table(all: &BTreeMap<String, Vec<Outcome>>, limits: &[Limit]) -> Table {
    let mut t = Table::new();
    for (sampler, outcomes) in all {
        let mut skeletons: BTreeMap<String, Vec<&Outcome>> = BTreeMap::new();
        for o in outcomes {
            skeletons.entry(o.skeleton.clone()).or_default().push(o);
        }
        for (skeleton, os) in skeletons {
            let cells = limits
                .iter()
                .map(|l| (*l, Cell::of(&os, |o| l.admits(o))))
                .collect();
            t.entry(skeleton)
                .or_default()
                .insert(sampler.clone(), cells);
        }
    }
    t
}

/// The success curve of `outcomes` of one skeleton against a limit `x` on `points` values up to
/// `x_max`.
pub fn success_curve(
    outcomes: &[&Outcome],
    x_max: f64,
    points: usize,
    limit: impl Fn(f64) -> Limit,
) -> Vec<(f64, f64)> {
    let valid = outcomes.iter().filter(|o| o.valid).count().max(1) as f64;
    (0..=points)
        .map(|i| {
            let x = x_max * i as f64 / points as f64;
            let l = limit(x);
            let found = outcomes
                .iter()
                .filter(|o| o.valid && o.planned && l.admits(o))
                .count();
            (x, found as f64 / valid)
        })
        .collect()
}

/// results.json, table.md, time.png and samples.png; prints the table.
fn write_outputs(
    args: &MultiStepArgs,
    all: &BTreeMap<String, Vec<Outcome>>,
    limits: &[Limit],
    budget: f64,
    config: &Config,
    elapsed_s: f64,
) -> Result<()> {
    let t = table(all, limits);
    let md = markdown(&t, limits);
    println!("{md}");
    let doc = serde_json::json!({
        "args": args,
        "table": t,
        "elapsed_s": elapsed_s,
        "config": config,
    });
    std::fs::write(
        args.out.join("results.json"),
        serde_json::to_string_pretty(&doc)? + "\n",
    )?;
    std::fs::write(args.out.join("table.md"), &md)?;
    let names: Vec<&str> = all.keys().map(String::as_str).collect();
    let max_samples = all
        .values()
        .flatten()
        .filter(|o| o.planned)
        .map(|o| o.samples)
        .max()
        .unwrap_or(args.sample_cap)
        .max(1) as f64;
    let skeletons: Vec<String> = t.keys().cloned().collect();
    let panels = |x_max: f64, limit: &dyn Fn(f64) -> Limit| -> Vec<Panel> {
        skeletons
            .iter()
            .map(|s| Panel {
                title: s.to_uppercase(),
                curves: all
                    .values()
                    .map(|os| {
                        let mine: Vec<&Outcome> = os.iter().filter(|o| &o.skeleton == s).collect();
                        success_curve(&mine, x_max, 200, limit)
                    })
                    .collect(),
            })
            .collect()
    };
    curves(
        &args.out.join("time.png"),
        "planning time (s)",
        budget,
        &names,
        &panels(budget, &Limit::Seconds),
    )?;
    curves(
        &args.out.join("samples.png"),
        "samples",
        max_samples,
        &names,
        &panels(max_samples, &|x| Limit::Samples(x as u64)),
    )?;
    eprintln!(
        "wrote {}/results.json, table.md, time.png and samples.png ({elapsed_s:.0} s)",
        args.out.display()
    );
    Ok(())
}

/// The table as markdown, with 95 % intervals.
pub fn markdown(t: &Table, limits: &[Limit]) -> String {
    let mut s = String::from(
        "| skeleton | sampler | limit | planning | sticking | goal reached | median time (s) | median samples |\n|---|---|---|---|---|---|---:|---:|\n",
    );
    for (skeleton, samplers) in t {
        for (sampler, cells) in samplers {
            for (limit, c) in cells {
                if !limits.contains(limit) {
                    continue;
                }
                s += &format!(
                    "| {} | {sampler} | {} | {} | {} | {} | {} | {} |\n",
                    skeleton.to_uppercase(),
                    limit.label(),
                    c.planning.cell(),
                    c.sticking.cell(),
                    c.goal.cell(),
                    cell(c.median_time_s, 2),
                    cell(c.median_samples, 0),
                );
            }
        }
    }
    s + "\nPlanning is of the valid problems; sticking and goal reached are of the plans found within the limit and executed; 95 % Wilson intervals.\n"
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outcome(skeleton: &str, planned: bool, t: f64, samples: u64) -> Outcome {
        Outcome {
            id: format!("{skeleton}-{t}"),
            skeleton: skeleton.into(),
            valid: true,
            planned,
            planning_time_s: t,
            samples,
            executed: planned,
            sticking_contact: planned,
            goal_reached: planned && t < 20.0,
        }
    }

    #[test]
    fn smaller_budgets_and_caps_count_only_the_plans_within_them() {
        let os = vec![
            outcome("pg", true, 2.0, 100),
            outcome("pg", true, 12.0, 900),
            outcome("pg", true, 25.0, 400),
            outcome("pg", false, 30.0, 5000),
        ];
        let all = BTreeMap::from([("uniform".to_string(), os)]);
        let limits = [
            Limit::Seconds(10.0),
            Limit::Seconds(30.0),
            Limit::Samples(500),
        ];
        let t = table(&all, &limits);
        let cells = &t["pg"]["uniform"];
        assert_eq!(cells[0].1.planning.k, 1);
        assert_eq!(cells[1].1.planning.k, 3);
        assert_eq!(cells[2].1.planning.k, 2);
        assert_eq!(cells[1].1.planning.n, 4);
        // Goal reached is of the plans within the limit: the 25 s plan missed its goal.
        assert_eq!((cells[1].1.goal.k, cells[1].1.goal.n), (2, 3));
        assert_eq!(cells[0].1.median_samples, Some(100.0));
        let mine: Vec<&Outcome> = all["uniform"].iter().collect();
        let curve = success_curve(&mine, 30.0, 3, Limit::Seconds);
        assert_eq!(
            curve,
            vec![(0.0, 0.0), (10.0, 0.25), (20.0, 0.5), (30.0, 0.75)]
        );
        let md = markdown(&t, &limits);
        assert!(md.contains("| PG | uniform | 10 s | 0.25"), "{md}");
    }
}
