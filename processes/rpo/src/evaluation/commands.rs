//! The `rpo problems`, `rpo eval` and `rpo demo` commands.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use iceoryx2::node::Node;
use iceoryx2::prelude::ipc;
use shared_types::cli::ConfigArgs;
use shared_types::config::Config;
use shared_types::ipc::create_node;
use shared_types::messages::{SamplerKind, WorkerKind};
use shared_types::services::ServiceNames;
use shared_types::{output, progress};

use crate::evaluation::runner::{
    EvalSettings, ProblemResult, invalid_result, run_problem, write_results,
};
use process_set::launch::{Launched, WorkerSpec, ensure_running, ensure_workers};
use process_set::plan_client::PlanClient;
use process_set::supervisor::{Supervisor, SupervisorSpec};
use process_set::world_client::WorldClient;
use shapes::cli::ObjectArgs;
use world::construct::{
    self, ConstructOptions, ConstructSettings, ConstructStats, Constructor, Replay,
};
use world::problems::{self, Entry, GenerateSettings, Problem};
use world::trials::{TrialPool, workers_or_cores};

use crate::input;

/// `rpo problems`.
#[derive(Debug, Clone, clap::Args)]
pub struct ProblemsArgs {
    /// Plan skeleton: pg, gp, pgp, or a comma list of skills (pull_right, pull_left, push_right,
    /// push_left, grasp). Repeat it for several skeletons in one file (each gets the same
    /// objects and seed, as separate runs of this command would).
    #[arg(long, default_value = "pgp")]
    pub skeleton: Vec<String>,
    /// Distinct objects, drawn from the test split (sizes never used in training, or a
    /// held-out family).
    #[arg(long, default_value_t = 20)]
    pub objects: usize,
    /// The objects (`--shapes` families, taken in turn, or `--mesh FILE`). Construction only.
    #[command(flatten)]
    pub objects_from: ObjectArgs,
    /// Problems per object.
    #[arg(long, default_value_t = 10)]
    pub per_object: usize,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output file (JSON).
    #[arg(long, default_value = "problems.json")]
    pub out: PathBuf,
    /// The old mode: start and goal drawn independently (a goal may have no solution), no
    /// witness.
    #[arg(long)]
    pub random: bool,
    /// Construction: start states tried per problem before it is given up.
    #[arg(long, default_value_t = 8)]
    pub attempts: u32,
    /// Construction: parameter draws per step before a start state is given up.
    #[arg(long, default_value_t = 12)]
    pub draws: u32,
    /// Instead of writing problems, re-run the construction of every problem of this file
    /// (from its witness seed) and report per problem whether it still reaches its goal.
    #[arg(long, value_name = "FILE", conflicts_with = "random")]
    pub replay: Option<PathBuf>,
}

/// `rpo eval`.
#[derive(Debug, Clone, clap::Args)]
pub struct EvalArgs {
    /// Problem file (from `rpo problems`, or your own in the same format).
    #[arg(long)]
    pub problems: PathBuf,
    /// Sampler kind.
    #[arg(long, value_enum, default_value_t = SamplerKind::Uniform)]
    pub sampler: SamplerKind,
    /// Planning budget per problem (s).
    #[arg(long, default_value_t = 30.0)]
    pub budget_s: f64,
    /// Candidates per problem at most (0: the config's planner.max_samples).
    #[arg(long, default_value_t = 0)]
    pub max_samples: u64,
    /// Sampler workers to have running (started if fewer are alive).
    #[arg(long, default_value_t = 1)]
    pub samplers: usize,
    /// Seed of the searches (problem i uses seed + i).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Results file (JSON), rewritten after every problem.
    #[arg(long, default_value = "results.json")]
    pub out: PathBuf,
    /// Run only the first N problems of the file.
    #[arg(long)]
    pub limit: Option<usize>,
}

/// `rpo demo`.
#[derive(Debug, Clone, clap::Args)]
pub struct DemoArgs {
    /// Sampler kind (default: the learned sampler with the bundled models of config/models).
    #[arg(long, value_enum, default_value_t = SamplerKind::Learned)]
    pub sampler: SamplerKind,
    /// Planning budget (s).
    #[arg(long, default_value_t = 30.0)]
    pub budget_s: f64,
    /// Seed of the search.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Also write the result (JSON) here.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Builds every slot of one skeleton, in slot order; the built problems and the statistics.
fn construct_skeleton(
    settings: &ConstructSettings,
    source: &shapes::ObjectSource,
    skills: &[shared_types::messages::SkillKind],
    config: &Config,
) -> Result<(Vec<Problem>, ConstructStats)> {
    let constructor = Constructor::new(config, settings.options)?;
    let objects =
        construct::objects_of(source, settings.objects, settings.seed, config).map_err(input)?;
    let bar = progress::bar(
        &format!("constructing {}", problems::skeleton_name(skills)),
        (settings.objects * settings.per_object) as u64,
        "problems",
    );
    let pool = TrialPool::new(workers_or_cores(None))?;
    let built = construct::build_skeleton(&constructor, settings, skills, &objects, &pool, &bar)?;
    bar.finish_and_clear();
    Ok(built)
}

/// `rpo problems --replay FILE`: re-runs every problem's construction from its witness seed and
/// reports per problem whether it still reaches its goal; an error if any does not.
fn replay_command(file: &std::path::Path, config: &Config) -> Result<()> {
    let text = std::fs::read_to_string(file)
        .map_err(|e| input(format!("cannot read {}: {e}", file.display())))?;
    let doc: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| input(format!("{}: not JSON: {e}", file.display())))?;
    let format = doc.get("format").and_then(|f| f.as_str()).unwrap_or("none");
    if format != construct::FORMAT {
        return Err(input(format!(
            "{}: format {format:?}, but only {:?} files (made by `rpo problems` by construction) hold witnesses to replay",
            file.display(),
            construct::FORMAT
        )));
    }
    let entries =
        problems::load(&text, config).map_err(|e| input(format!("{}: {e}", file.display())))?;
    let mut valid = Vec::new();
    for e in &entries {
        match e {
            Entry::Valid(v) if v.problem.witness.is_some() => valid.push(v.as_ref().clone()),
            Entry::Valid(v) => {
                return Err(input(format!(
                    "{}: problem {} has no witness seed to replay",
                    file.display(),
                    v.problem.id
                )));
            }
            Entry::Invalid { id, reason, .. } => {
                return Err(input(format!(
                    "{}: problem {id} is invalid: {reason}",
                    file.display()
                )));
            }
        }
    }
    let mut constructor_options = ConstructOptions::default();
    if let Some(o) = doc
        .get("generator")
        .and_then(|g| g.as_array())
        .and_then(|g| g.first())
        .and_then(|g| g.get("construction"))
        .and_then(|c| c.get("options"))
    {
        let get = |k: &str, d: u32| o.get(k).and_then(|v| v.as_u64()).map_or(d, |v| v as u32);
        constructor_options = ConstructOptions {
            attempts: get("attempts", constructor_options.attempts),
            draws: get("draws", constructor_options.draws),
        };
    }
    let constructor = Constructor::new(config, constructor_options)?;
    let bar = progress::bar("replaying", valid.len() as u64, "witnesses");
    let pool = TrialPool::new(workers_or_cores(None))?;
    let verdicts = construct::replay_all(&constructor, &valid, &pool, &bar)?;
    bar.finish_and_clear();
    let mut broken = 0;
    for (v, r) in valid.iter().zip(&verdicts) {
        match r {
            Replay::Replays => println!("{}: replays", v.problem.id),
            Replay::Differs { pos_m, ori_rad } => {
                broken += 1;
                println!(
                    "{}: NO LONGER REPLAYS: reaches another goal ({:.1} mm / {:.1} deg away)",
                    v.problem.id,
                    pos_m * 1e3,
                    ori_rad.to_degrees()
                );
            }
            Replay::Fails { reason } => {
                broken += 1;
                println!("{}: NO LONGER REPLAYS: {reason}", v.problem.id);
            }
        }
    }
    println!(
        "{} of {} witnesses replay",
        valid.len() - broken,
        valid.len()
    );
    if broken > 0 {
        bail!("{broken} of {} witnesses no longer replay", valid.len());
    }
    Ok(())
}

/// Writes generated problems.
pub fn problems_command(args: &ProblemsArgs, config: &Config) -> Result<()> {
    if let Some(file) = &args.replay {
        return replay_command(file, config);
    }
    // Hardening 2, finding 6: a slot that cannot be built tries attempts × draws times.
    if !(1..=MAX_ATTEMPTS).contains(&args.attempts) || !(1..=MAX_DRAWS).contains(&args.draws) {
        return Err(input(format!(
            "--attempts {} / --draws {}: allowed 1..={MAX_ATTEMPTS} / 1..={MAX_DRAWS}",
            args.attempts, args.draws
        )));
    }
    if args.objects == 0 || args.per_object == 0 {
        return Err(input("--objects and --per-object must be at least 1"));
    }
    if args.random && !args.objects_from.is_default() {
        return Err(input(
            "--shapes / --mesh: the --random mode draws cuboids only",
        ));
    }
    let total = args
        .skeleton
        .len()
        .saturating_mul(args.objects)
        .saturating_mul(args.per_object);
    if total > MAX_PROBLEMS {
        return Err(input(format!(
            "--skeleton x --objects x --per-object = {total} problems, allowed at most {MAX_PROBLEMS}"
        )));
    }
    // Every skeleton is checked before any is built.
    let mut skeletons = Vec::new();
    let mut names = Vec::new();
    for skeleton in &args.skeleton {
        let skills = problems::parse_skeleton(skeleton).map_err(input)?;
        let name = problems::skeleton_name(&skills);
        if names.contains(&name) {
            return Err(input(format!(
                "--skeleton {skeleton:?}: skeleton {name} is given twice (problem ids would clash)"
            )));
        }
        names.push(name.clone());
        skeletons.push((skills, name));
    }
    let source = args.objects_from.source(config)?;
    let mut generators = Vec::new();
    let mut list = Vec::new();
    for (skills, name) in &skeletons {
        if args.random {
            let settings = GenerateSettings {
                skeleton: skills.iter().map(|s| s.name().to_string()).collect(),
                objects: args.objects,
                per_object: args.per_object,
                seed: args.seed,
            };
            list.extend(problems::generate(&settings, config).map_err(input)?);
            generators.push(serde_json::to_value(settings)?);
        } else {
            let settings = ConstructSettings {
                skeleton: skills.iter().map(|s| s.name().to_string()).collect(),
                shapes: source.describe().split(',').map(str::to_string).collect(),
                objects: args.objects,
                per_object: args.per_object,
                seed: args.seed,
                options: ConstructOptions {
                    attempts: args.attempts,
                    draws: args.draws,
                },
            };
            let (built, stats) = construct_skeleton(&settings, &source, skills, config)?;
            construct::print_stats(name, &stats);
            list.extend(built);
            generators.push(serde_json::json!({"construction": settings, "stats": stats}));
        }
    }
    let doc = serde_json::json!({
        "format": if args.random { "rpo-problems/1" } else { construct::FORMAT },
        "generator": generators,
        "split_rule": dataset::split::rule_description(),
        "problems": list,
    });
    std::fs::write(&args.out, serde_json::to_string_pretty(&doc)?)
        .with_context(|| format!("writing {}", args.out.display()))?;
    eprintln!(
        "wrote {} {} problems on {} test-split objects to {}",
        list.len(),
        names.join(" + "),
        args.objects,
        args.out.display()
    );
    Ok(())
}

/// The processes and workers a run needs; starts the missing ones and supervises them (they are
/// stopped again when the supervisor drops).
fn bring_up(
    node: &iceoryx2::node::Node<ipc::Service>,
    names: &ServiceNames,
    config_args: &ConfigArgs,
    config: &Config,
    flavour: SamplerKind,
    samplers: usize,
) -> Result<Supervisor> {
    let launched = launch(node, names, config_args, config, flavour, samplers)?;
    Ok(Supervisor::start(
        launched,
        SupervisorSpec {
            names: names.clone(),
            config_args: config_args.clone(),
            limits: config.port_limits(),
            // Twice the planner's silence limit: a worker the planner merely presumes dead
            // may come back; one silent this long is stuck in a job.
            worker_timeout: Duration::from_secs_f64(2.0 * config.planner.worker_timeout_s),
            ready_timeout: Duration::from_secs(60),
        },
    ))
}

/// Starts the processes and workers a run needs that are not running yet.
fn launch(
    node: &iceoryx2::node::Node<ipc::Service>,
    names: &ServiceNames,
    config_args: &ConfigArgs,
    config: &Config,
    flavour: SamplerKind,
    samplers: usize,
) -> Result<Launched> {
    let timeout = Duration::from_secs(60);
    let mut launched = ensure_running(
        names,
        config_args,
        &["simulator", "camera", "planner"],
        timeout,
    )?;
    let specs = [
        WorkerSpec {
            binary: "registration",
            args: vec![],
            kind: WorkerKind::Registration,
            flavour: None,
            count: config.registration.workers.max(1),
        },
        WorkerSpec {
            binary: "sampler",
            args: vec!["--kind".into(), flavour.name().into()],
            kind: WorkerKind::Sampler,
            flavour: Some(flavour as u32),
            count: samplers.max(1),
        },
    ];
    ensure_workers(
        node,
        names,
        &config.port_limits(),
        config_args,
        &specs,
        timeout,
        &mut launched,
    )?;
    launched.report();
    Ok(launched)
}

/// A planning budget of `--budget-s`, checked before anything starts.
fn check_budget(budget_s: f64) -> Result<()> {
    if budget_s.is_finite() && budget_s > 0.0 && budget_s <= 86_400.0 {
        Ok(())
    } else {
        Err(input(format!("--budget-s {budget_s}: allowed (0, 86400]")))
    }
}

/// `--samplers` workers fit the pool: every worker publishes hellos on one service, which takes
/// at most `ipc.max_publishers`.
fn check_pool_size(samplers: usize, config: &Config) -> Result<()> {
    let room = config
        .ipc
        .max_publishers
        .saturating_sub(config.registration.workers.max(1));
    if (1..=room).contains(&samplers) {
        Ok(())
    } else {
        Err(input(format!(
            "--samplers {samplers}: allowed 1..={room} (ipc.max_publishers {} less {} registration worker(s))",
            config.ipc.max_publishers,
            config.registration.workers.max(1)
        )))
    }
}

/// The world's and the planner's clients, their waits ended by any death `supervisor` sees.
fn clients(
    node: &Node<ipc::Service>,
    names: &ServiceNames,
    config: &Config,
    supervisor: &Supervisor,
) -> Result<(WorldClient<ipc::Service>, PlanClient<ipc::Service>)> {
    let mut world = WorldClient::open(node, names, config)?;
    let mut planner = PlanClient::open(node, names, config)?;
    world.watch_with(supervisor.liveness());
    planner.watch_with(supervisor.liveness());
    Ok((world, planner))
}

/// Most start states a problem slot tries before it is given up (`--attempts`).
pub const MAX_ATTEMPTS: u32 = 1000;

/// Most parameter draws per step of one start state (`--draws`).
pub const MAX_DRAWS: u32 = 10_000;

/// Most problems one `rpo problems` run writes (skeletons × objects × per object).
pub const MAX_PROBLEMS: usize = 100_000;

/// Runs a problem file.
pub fn eval_command(args: &EvalArgs, config_args: &ConfigArgs, config: &Config) -> Result<()> {
    let flavour = args.sampler;
    check_budget(args.budget_s)?;
    check_pool_size(args.samplers, config)?;
    let entries = load_entries(args, config)?;
    let names = ServiceNames::new(&config.ipc.service_prefix);
    let node =
        create_node::<ipc::Service>(&names.node_name(&format!("rpo-eval-{}", std::process::id())))?;
    let supervisor = bring_up(&node, &names, config_args, config, flavour, args.samplers)?;
    let (mut world, mut planner) = clients(&node, &names, config, &supervisor)?;
    let settings = EvalSettings {
        sampler: flavour,
        budget_s: args.budget_s,
        max_samples: args.max_samples,
        seed: args.seed,
        settle_s: config.physics.settle_s,
    };
    let progress = progress::bar("eval", entries.len() as u64, "problems");
    let problems_path = args.problems.display().to_string();
    let save = |results: &[ProblemResult], complete: bool| {
        write_results(
            &args.out,
            &settings,
            &problems_path,
            config,
            results,
            complete,
        )
    };
    let mut results: Vec<ProblemResult> = Vec::new();
    let (mut planned, mut ran) = (0usize, 0usize);
    for (i, entry) in entries.iter().enumerate() {
        let result = match entry {
            Entry::Valid(p) => {
                ran += 1;
                supervisor
                    .run_problem(
                        &p.problem.id,
                        || {
                            let seed = args.seed.wrapping_add(i as u64);
                            run_problem(&mut world, &mut planner, p, &settings, seed, config)
                        },
                        |why| ProblemResult::failed(&p.problem.id, &p.skeleton_name, why),
                    )
                    .map_err(|why| why.to_string())
            }
            Entry::Invalid { .. } => match invalid_result(entry) {
                Some(r) => Ok(r),
                None => continue,
            },
        };
        // A stop keeps the finished problems' results; the interrupted one has none.
        let stopped = shared_types::stop::check().map_err(|s| s.to_string());
        let result = match result.and_then(|r| stopped.map(|()| r)) {
            Ok(r) => r,
            Err(why) => {
                progress.abandon();
                save(&results, false)?;
                bail!(
                    "stopped after {} of {} problems: {why} (their results are in {})",
                    results.len(),
                    entries.len(),
                    args.out.display()
                );
            }
        };
        planned += result.planned as usize;
        if progress.is_hidden() {
            // No terminal (logs, CI): one line per problem instead of the bar.
            print_problem_line(i, entries.len(), &result);
        }
        results.push(result);
        progress.set_message(format!("planned {planned}/{ran}"));
        progress.inc(1);
        save(&results, false)?;
    }
    progress.finish();
    save(&results, true)?;
    if let Some(line) = supervisor.summary() {
        eprintln!("{line}");
    }
    print_summary(&results);
    eprintln!("wrote {}", args.out.display());
    Ok(())
}

/// The problems of `--problems`, the first `--limit` of them; at least one.
fn load_entries(args: &EvalArgs, config: &Config) -> Result<Vec<Entry>> {
    let text = std::fs::read_to_string(&args.problems)
        .map_err(|e| input(format!("cannot read {}: {e}", args.problems.display())))?;
    let mut entries = problems::load(&text, config)
        .map_err(|e| input(format!("{}: {e}", args.problems.display())))?;
    if let Some(n) = args.limit {
        entries.truncate(n);
    }
    if entries.is_empty() {
        return Err(input(format!(
            "{} holds no problem",
            args.problems.display()
        )));
    }
    if let Some(Entry::Invalid { id, reason, .. }) = entries.first()
        && entries.iter().all(|e| matches!(e, Entry::Invalid { .. }))
    {
        return Err(input(format!(
            "{}: none of its {} problem(s) is valid (the first, {id:?}: {reason})",
            args.problems.display(),
            entries.len()
        )));
    }
    check_writable(&args.out, &args.problems)?;
    Ok(entries)
}

/// Whether the results file can be written and is not the problem file, found before any
/// process starts (no existing file is touched).
fn check_writable(out: &std::path::Path, problems: &std::path::Path) -> Result<()> {
    output::refuse_clobber("--out", out, &[("--problems", problems)])?;
    output::check_writable(out)
        .map_err(|e| input(format!("--out {}: cannot write there: {e}", out.display())))
}

/// The line of problem `i` of `total` (on stderr), when no progress bar is shown.
fn print_problem_line(i: usize, total: usize, result: &ProblemResult) {
    eprintln!(
        "[{}/{}] {} {}: planned {} in {:.1} s, {} samples{}",
        i + 1,
        total,
        result.id,
        result.skeleton,
        result.planned,
        result.planning_time_s,
        result.samples,
        result
            .reason
            .as_ref()
            .map_or(String::new(), |r| format!(" ({r})"))
    );
}

fn print_summary(results: &[ProblemResult]) {
    print!("{}", super::summary_table::summary_table(results));
}

/// Plans and executes the default PGP problem, printing each step.
pub fn demo_command(args: &DemoArgs, config_args: &ConfigArgs, config: &Config) -> Result<()> {
    let flavour = args.sampler;
    check_budget(args.budget_s)?;
    let problem = world::problems::demo_problem(config)?;
    let p = &problem.problem;
    println!(
        "demo: {} from ({:.2}, {:.2}) to ({:.2}, {:.2}) onto another face, skeleton {}",
        p.object,
        p.start.pos[0],
        p.start.pos[1],
        p.goal.pos[0],
        p.goal.pos[1],
        p.skeleton.join(" -> ")
    );
    let names = ServiceNames::new(&config.ipc.service_prefix);
    let node =
        create_node::<ipc::Service>(&names.node_name(&format!("rpo-demo-{}", std::process::id())))?;
    let clock = Instant::now();
    let supervisor = bring_up(&node, &names, config_args, config, flavour, 1)?;
    println!(
        "pipeline up in {:.1} s; planning with the {} sampler (budget {:.0} s)...",
        clock.elapsed().as_secs_f64(),
        flavour.name(),
        args.budget_s
    );
    let (mut world, mut planner) = clients(&node, &names, config, &supervisor)?;
    let settings = EvalSettings {
        sampler: flavour,
        budget_s: args.budget_s,
        max_samples: 0,
        seed: args.seed,
        settle_s: config.physics.settle_s,
    };
    let result = supervisor
        .run_problem(
            &p.id,
            || {
                run_problem(
                    &mut world,
                    &mut planner,
                    &problem,
                    &settings,
                    args.seed,
                    config,
                )
            },
            |why| ProblemResult::failed(&p.id, &problem.skeleton_name, why),
        )
        .map_err(|why| anyhow::anyhow!("demo stopped: {why}"))?;
    if result.planned {
        println!(
            "planned in {:.2} s with {} samples ({} sampler jobs, {} registrations):",
            result.planning_time_s,
            result.samples,
            result.timings.sampler_jobs,
            result.timings.registration_jobs
        );
    }
    print_demo_steps(p.start.pos, &result);
    if result.executed {
        print_demo_execution(&result);
    }
    if let Some(out) = &args.out {
        std::fs::write(out, serde_json::to_string_pretty(&result)?)
            .with_context(|| format!("writing {}", out.display()))?;
    }
    match &result.reason {
        None => {
            println!("demo succeeded");
            Ok(())
        }
        Some(r) => bail!("demo failed: {r}"),
    }
}

/// Prints each planned step of the demo with how its subgoal moves the object's centroid
/// (from the nominal start position `start_pos` on).
fn print_demo_steps(start_pos: [f64; 3], result: &ProblemResult) {
    let mut centroid = nalgebra::Point3::from(nalgebra::Vector3::from(start_pos));
    for (i, s) in result.steps.iter().enumerate() {
        let t = s.transform.to_isometry();
        let (_, _, yaw) = t.rotation.euler_angles();
        let moved = t * centroid;
        let d = moved - centroid;
        centroid = moved;
        println!(
            "  step {}: {:<10} centroid {:+.3} {:+.3} {:+.3} m, turn {:.0} deg (yaw {:+.0}), sticking contact {}",
            i + 1,
            s.skill,
            d.x,
            d.y,
            d.z,
            t.rotation.angle().to_degrees(),
            yaw.to_degrees(),
            s.sticking.map_or("-".into(), |b| if b {
                "held".to_string()
            } else {
                "lost".to_string()
            })
        );
    }
}

/// Prints how far from the goal the executed demo left the object.
fn print_demo_execution(result: &ProblemResult) {
    println!(
        "executed: object ended {:.1} mm / {:.1} deg from the goal; sticking contact {}",
        result.pos_error_m.unwrap_or(f64::NAN) * 1e3,
        result.ori_error_rad.unwrap_or(f64::NAN).to_degrees(),
        if result.sticking_contact {
            "held in every step"
        } else {
            "lost"
        }
    );
}
