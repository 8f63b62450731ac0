//! `rpo`: the command-line driver of the pipeline. A thin dispatcher: each command lives in
//! `cmd/` or in the driver library, and bad input of any kind ends with exit code 2.

mod cmd;

use std::process::ExitCode;

use anyhow::Result;
use clap::{Parser, Subcommand};
use rpo::datagen::DatagenArgs;
use rpo::evaluation::commands::{self as evaluation, DemoArgs, EvalArgs, ProblemsArgs};
use rpo::{input, is_input};
use shared_types::cli::{ConfigArgs, init_tracing};
use shared_types::config::Config;

#[derive(Parser)]
#[command(
    name = "rpo",
    version,
    about = "Plan and execute pointcloud-based dexterous manipulation (pull / grasp-reorient / push) \
             from an object's segmented cloud, with sampler workers (uniform, heuristic, learned) inside a \
             sampling-based planner, executed in a physics simulator"
)]
struct Cli {
    #[command(flatten)]
    config: ConfigArgs,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Object and scene tools.
    #[command(subcommand)]
    Scene(cmd::scene::SceneCommand),
    /// Camera tools.
    #[command(subcommand)]
    Camera(cmd::camera::CameraCommand),
    /// Generate a training dataset of successful skill executions (rejection sampling).
    Datagen(DatagenArgs),
    /// Train a learned sampler on a dataset: MODEL.safetensors, MODEL.json, MODEL.png.
    Train(training::TrainArgs),
    /// Robot kinematics.
    #[command(subcommand)]
    Robot(cmd::robot::RobotCommand),
    /// Show which processes of the pipeline (under the configured prefix) are running.
    Status {
        /// Instead, print the configured process set, one `name binary [args]` line each (what
        /// scripts/launch.sh starts: simulator, camera, planner, `registration.workers`
        /// registration workers, one sampler per `sampler.workers` entry).
        #[arg(long)]
        launch_plan: bool,
    },
    /// Remove stale iceoryx2 resources left by dead processes.
    Cleanup,
    /// Benchmarks.
    #[command(subcommand)]
    Bench(cmd::bench::BenchCommand),
    /// Write planning problems on object sizes never used in training.
    Problems(ProblemsArgs),
    /// Plan and execute a problem file through the real processes, write the results.
    Eval(EvalArgs),
    /// Plan and execute one pull -> grasp -> pull problem and print each step.
    Demo(DemoArgs),
    /// Many small planning requests against a running set (scripts/launch.sh --detach): leaks
    /// and slow failures; scripts/soak.sh reports the processes' memory around it.
    Soak(rpo::soak::SoakArgs),
    /// The paper's experiments: single-step ablations, multi-step planning, cylinders.
    #[command(subcommand)]
    Experiment(rpo::experiment::ExperimentCommand),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if matches!(cli.command, Command::Experiment(_)) {
        // An experiment's worker threads share the cores: each runs the model on its own.
        // SAFETY: no other thread exists yet (argument parsing is single-threaded).
        unsafe { model::threads::one_thread_unless_set() };
    }
    init_tracing();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", rpo::one_line(&e));
            ExitCode::from(if is_input(&e) { 2 } else { 1 })
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    let args = &cli.config;
    let load = || args.load().map_err(|e| input(e.to_string()));
    match cli.command {
        Command::Bench(b) => {
            let config = if b.needs_config() {
                Some(load()?)
            } else {
                None
            };
            cmd::bench::run(b, args, config.as_ref())
        }
        command => run_with_config(command, args, &load()?),
    }
}

fn run_with_config(command: Command, args: &ConfigArgs, config: &Config) -> Result<()> {
    match command {
        Command::Scene(c) => cmd::scene::run(c, config),
        Command::Camera(c) => cmd::camera::run(c, args, config),
        Command::Datagen(a) => rpo::datagen::run(&a, config),
        Command::Train(a) => Ok(training::run(&a)?),
        Command::Robot(c) => cmd::robot::run(c, config),
        Command::Status { launch_plan: true } => cmd::status::launch_plan(config),
        Command::Status { launch_plan: false } => cmd::status::running(config),
        Command::Cleanup => cmd::status::cleanup(),
        Command::Bench(b) => cmd::bench::run(b, args, Some(config)),
        Command::Problems(a) => evaluation::problems_command(&a, config),
        Command::Eval(a) => evaluation::eval_command(&a, args, config),
        Command::Demo(a) => evaluation::demo_command(&a, args, config),
        Command::Experiment(c) => rpo::experiment::run(&c, args, config),
        Command::Soak(a) => rpo::soak::run(&a, config),
    }
}
