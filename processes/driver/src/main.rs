//! `rpo`: the command-line driver of the pipeline.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use driver::latency::{self, Mode};
use driver::pipeline::ensure_running;
use driver::shape_args::ShapeArgs;
use driver::world_client::WorldClient;
use iceoryx2::prelude::ipc;
use serde_json::json;
use shared_types::Pose7;
use shared_types::cli::{ConfigArgs, init_tracing};
use shared_types::ipc::{create_node, scan_nodes};
use shared_types::services::ServiceNames;

#[derive(Parser)]
#[command(
    name = "rpo",
    version,
    about = "Plan and execute pointcloud-based dexterous manipulation (pull / grasp-reorient / push) with learned samplers"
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
    Scene(SceneCommand),
    /// Camera tools.
    #[command(subcommand)]
    Camera(CameraCommand),
    /// Generate a training dataset of successful skill executions (rejection sampling).
    Datagen(driver::datagen::DatagenArgs),
    /// Robot kinematics.
    #[command(subcommand)]
    Robot(RobotCommand),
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
    Bench(BenchCommand),
    /// Write planning problems on object sizes never used in training.
    Problems(driver::eval_cmd::ProblemsArgs),
    /// Plan and execute a problem file through the real processes, write the results.
    Eval(driver::eval_cmd::EvalArgs),
    /// Plan and execute one pull -> grasp -> pull problem and print each step.
    Demo(driver::eval_cmd::DemoArgs),
}

#[derive(Subcommand)]
enum SceneCommand {
    /// Print an object's stable resting poses on the table as JSON, most probable first.
    StablePoses {
        #[command(flatten)]
        shape: ShapeArgs,
    },
}

#[derive(Subcommand)]
enum CameraCommand {
    /// Reset the scene with an object at a pose, let it settle, and write the camera's cloud of it
    /// (through the real simulator and camera processes, launched if none are running).
    Capture {
        #[command(flatten)]
        shape: ShapeArgs,
        /// Start pose, e.g. '{"pos":[0.4,0,0.03],"quat_xyzw":[0,0,0,1]}'; default: the object's
        /// most probable stable pose below the camera target.
        #[arg(long, value_name = "JSON")]
        pose_json: Option<String>,
        /// Output PLY file.
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
        /// Write the full fused cloud instead of the downsampled one.
        #[arg(long)]
        full: bool,
        /// Also write the full fused cloud to this file.
        #[arg(long, value_name = "FILE")]
        out_full: Option<PathBuf>,
        /// Settle time under gravity (s); default physics.settle_s.
        #[arg(long)]
        settle_s: Option<f64>,
    },
}

#[derive(Subcommand)]
enum RobotCommand {
    /// Forward kinematics: the palm tip pose for 7 joint values (URDF chain order j1 j2 j7 j3 j4 j5 j6).
    Fk {
        /// Which arm.
        #[arg(long, value_parser = ["right", "left"])]
        arm: String,
        /// Seven joint values (rad).
        #[arg(long, num_args = 1.., allow_negative_numbers = true, required = true)]
        joints: Vec<f64>,
    },
    /// Inverse kinematics: joints that put the palm tip at a pose.
    Ik {
        /// Which arm.
        #[arg(long, value_parser = ["right", "left"])]
        arm: String,
        /// Target palm tip pose, e.g. '{"pos":[0.4,-0.15,0.1],"quat_xyzw":[0,0,0,1]}'.
        #[arg(long, value_name = "JSON")]
        pose_json: String,
        /// Seed configuration (7 values); default: the arm's home.
        #[arg(long, num_args = 1.., allow_negative_numbers = true)]
        seed_joints: Option<Vec<f64>>,
        /// Seed of the random restarts.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
}

#[derive(Subcommand)]
enum BenchCommand {
    /// One-way PointCloud latency between two processes: iceoryx2 (wait and spin) vs a Unix socket.
    Latency {
        /// Cloud sizes in points.
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "100,1000,4096,16384,65536"
        )]
        sizes: Vec<usize>,
        /// Measured messages per cell.
        #[arg(long, default_value_t = 10_000)]
        messages: u64,
        /// Unmeasured warm-up messages per cell.
        #[arg(long, default_value_t = 1_000)]
        warmup: u64,
        /// Transports to measure.
        #[arg(
            long,
            value_enum,
            value_delimiter = ',',
            default_value = "iox-wait,iox-spin,uds"
        )]
        modes: Vec<Mode>,
        /// Write the results as JSON here too.
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
    },
    /// Candidate throughput of 1, 2, ... sampler workers kept busy through the worker pool.
    Samplers {
        /// Sampler kind.
        #[arg(long, value_enum, default_value_t = shared_types::messages::SamplerKind::Uniform)]
        kind: shared_types::messages::SamplerKind,
        /// Skill asked for.
        #[arg(long, default_value = "grasp")]
        skill: String,
        /// Worker counts to measure (one run each).
        #[arg(long, value_delimiter = ',', default_value = "1,2")]
        workers: Vec<usize>,
        /// Seconds per run.
        #[arg(long, default_value_t = 5.0)]
        seconds: f64,
    },
    /// Per-hop latency and transport-vs-compute breakdown of the tasks in an `rpo eval` results file.
    Task {
        /// The results file.
        #[arg(long)]
        results: PathBuf,
    },
    /// Kinematics, IK, collision, skill feasibility and physics timings (with success rates).
    Robot {
        /// IK targets (FK of random configurations within the limits).
        #[arg(long, default_value_t = 10_000)]
        targets: usize,
        /// Random seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Write the results as JSON here too.
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
    },
    /// Physics fidelity: feasible privileged samples per skill executed within 5 mm and 3 deg of T.
    Fidelity(driver::fidelity::FidelityArgs),
    /// (internal) The sending side of `bench latency`.
    #[command(hide = true)]
    LatencyPeer {
        #[arg(long, value_enum)]
        mode: Mode,
        #[arg(long)]
        points: usize,
        #[arg(long)]
        messages: u64,
        #[arg(long)]
        endpoint: String,
    },
}

/// An error in what the user gave us (exit code 2), as opposed to a failure while working (1).
#[derive(Debug)]
struct InputError(String);

impl std::fmt::Display for InputError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for InputError {}

fn input(msg: impl Into<String>) -> anyhow::Error {
    InputError(msg.into()).into()
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    init_tracing();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            if e.downcast_ref::<InputError>().is_some()
                || e.downcast_ref::<driver::eval_cmd::EvalInputError>()
                    .is_some()
                || e.downcast_ref::<driver::datagen::ArgError>().is_some()
            {
                ExitCode::from(2)
            } else {
                ExitCode::from(1)
            }
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Bench(BenchCommand::LatencyPeer {
            mode,
            points,
            messages,
            endpoint,
        }) => latency::peer(mode, points, messages, &endpoint),
        Command::Bench(BenchCommand::Latency {
            sizes,
            messages,
            warmup,
            modes,
            out,
        }) => {
            if sizes.is_empty() || sizes.iter().any(|s| *s == 0 || *s > 1 << 20) {
                return Err(input("--sizes must be between 1 and 1048576 points"));
            }
            if messages == 0 {
                return Err(input("--messages must be at least 1"));
            }
            let settings = latency::Settings {
                sizes,
                messages,
                warmup,
                modes,
            };
            eprintln!(
                "latency: {} measured + {} warm-up messages per cell",
                settings.messages, settings.warmup
            );
            let cells = latency::run(&settings)?;
            latency::print_table(&cells);
            if let Some(out) = out {
                let doc = json!({"settings": settings, "cells": cells, "ratios": latency::ratios(&cells)});
                std::fs::write(&out, serde_json::to_string_pretty(&doc)?)
                    .with_context(|| format!("writing {}", out.display()))?;
                eprintln!("wrote {}", out.display());
            }
            Ok(())
        }
        command => {
            let config = cli.config.load().map_err(|e| input(e.to_string()))?;
            run_with_config(command, &cli.config, &config)
        }
    }
}

fn robot_command(cmd: RobotCommand, config: &shared_types::config::Config) -> Result<()> {
    use rand::SeedableRng;
    use robot::{Arm, IkOptions, IkSolver, RobotModel, joints_from_slice};
    let urdf = config.robot_urdf().map_err(|e| input(e.to_string()))?;
    let model = RobotModel::from_urdf(&urdf).map_err(|e| input(e.to_string()))?;
    let arm_of = |name: &str| {
        Arm::from_name(name)
            .ok_or_else(|| input(format!("--arm must be right or left, got {name}")))
    };
    match cmd {
        RobotCommand::Fk { arm, joints } => {
            let arm = arm_of(&arm)?;
            let q = joints_from_slice(&joints).map_err(|e| input(format!("--joints: {e}")))?;
            let pose = Pose7::from_isometry(&model.arm(arm).fk(&q));
            println!("{}", json!({"pos": pose.pos, "quat_xyzw": pose.quat_xyzw}));
        }
        RobotCommand::Ik {
            arm,
            pose_json,
            seed_joints,
            seed,
        } => {
            let arm = arm_of(&arm)?;
            let pose: Pose7 =
                serde_json::from_str(&pose_json).map_err(|e| input(format!("--pose-json: {e}")))?;
            pose.validate("--pose-json")
                .map_err(|e| input(e.to_string()))?;
            let home = match arm {
                Arm::Right => config.robot.home_right,
                Arm::Left => config.robot.home_left,
            };
            let seed_q = joints_from_slice(seed_joints.as_deref().unwrap_or(&home))
                .map_err(|e| input(format!("--seed-joints: {e}")))?;
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let chain = model.arm(arm);
            let solution = IkSolver::new(chain, IkOptions::default())
                .solve(&pose.to_isometry(), &seed_q, None, &mut rng)
                .map_err(|e| anyhow::anyhow!("{e}"))?;
            println!(
                "{}",
                json!({
                    "joints": solution.q.as_slice(),
                    "pos_error_m": solution.pos_err_m,
                    "rot_error_rad": solution.rot_err_rad,
                    "attempts": solution.attempts,
                    "min_singular_value": chain.min_singular_value(&solution.q),
                })
            );
        }
    }
    Ok(())
}

/// The most probable stable pose of `shape`, moved below the camera target.
fn default_pose(shape: &shared_types::ObjectShape, config: &shared_types::config::Config) -> Pose7 {
    let mut pose = simulator::stable_poses(shape)
        .first()
        .map(|p| Pose7::from_isometry(&p.pose))
        .unwrap_or_default();
    pose.pos[0] = config.camera.target_m[0];
    pose.pos[1] = config.camera.target_m[1];
    pose
}

fn run_with_config(
    command: Command,
    config_args: &ConfigArgs,
    config: &shared_types::config::Config,
) -> Result<()> {
    let names = ServiceNames::new(&config.ipc.service_prefix);
    match command {
        Command::Problems(args) => driver::eval_cmd::problems_command(&args, config),
        Command::Eval(args) => driver::eval_cmd::eval_command(&args, config_args, config),
        Command::Demo(args) => driver::eval_cmd::demo_command(&args, config_args, config),
        Command::Scene(SceneCommand::StablePoses { shape }) => {
            let shape = shape.to_shape().map_err(input)?;
            let poses: Vec<_> = simulator::stable_poses(&shape)
                .into_iter()
                .map(|p| {
                    let pose = Pose7::from_isometry(&p.pose);
                    json!({"pos": pose.pos, "quat_xyzw": pose.quat_xyzw, "probability": p.probability})
                })
                .collect();
            println!("{}", serde_json::to_string_pretty(&poses)?);
            Ok(())
        }
        Command::Camera(CameraCommand::Capture {
            shape,
            pose_json,
            out,
            full,
            out_full,
            settle_s,
        }) => {
            let shape = shape.to_shape().map_err(input)?;
            let pose = match pose_json {
                Some(text) => {
                    let pose: Pose7 = serde_json::from_str(&text)
                        .map_err(|e| input(format!("--pose-json: {e}")))?;
                    pose.validate("--pose-json")
                        .map_err(|e| input(e.to_string()))?;
                    pose
                }
                None => default_pose(&shape, config),
            };
            let settle_s = settle_s.unwrap_or(config.physics.settle_s);
            if !(0.0..=10.0).contains(&settle_s) {
                return Err(input("--settle-s must be within [0, 10]"));
            }
            let mut launched = ensure_running(
                &names,
                config_args,
                &["simulator", "camera"],
                Duration::from_secs(60),
            )?;
            if !launched.names().is_empty() {
                eprintln!(
                    "started {} (logs in {})",
                    launched.names().join(", "),
                    launched
                        .log_dir
                        .as_ref()
                        .map(|d| d.display().to_string())
                        .unwrap_or_default()
                );
            }
            let node = create_node::<ipc::Service>(
                &names.node_name(&format!("rpo-{}", std::process::id())),
            )?;
            let mut client = WorldClient::open(&node, &names, config)?;
            let captured = client.reset_and_capture(&shape, &pose, settle_s)?;
            let points = if full {
                &captured.full
            } else {
                &captured.sampled
            };
            camera::write_ply(&out, points)
                .with_context(|| format!("writing {}", out.display()))?;
            if let Some(path) = &out_full {
                camera::write_ply(path, &captured.full)
                    .with_context(|| format!("writing {}", path.display()))?;
            }
            let settled = Pose7::from_isometry(&captured.settled);
            println!(
                "{}",
                json!({
                    "out": out.display().to_string(),
                    "points": points.len(),
                    "full_points": captured.full.len(),
                    "settled_pose": {"pos": settled.pos, "quat_xyzw": settled.quat_xyzw},
                    "moved_m": captured.moved_m,
                    "rotated_rad": captured.rotated_rad,
                    "render_ms": captured.render_ns as f64 / 1e6,
                    "end_to_end_ms": captured.end_to_end_ns as f64 / 1e6,
                })
            );
            drop(node);
            launched.stop();
            Ok(())
        }
        Command::Robot(cmd) => robot_command(cmd, config),
        Command::Datagen(args) => driver::datagen::run(&args, config),
        Command::Bench(BenchCommand::Samplers {
            kind,
            skill,
            workers,
            seconds,
        }) => {
            let skill = shared_types::messages::SkillKind::from_name(&skill)
                .ok_or_else(|| input(format!("--skill {skill:?}: unknown skill")))?;
            if workers.is_empty() || workers.iter().any(|w| *w == 0 || *w > 16) {
                return Err(input("--workers must be between 1 and 16"));
            }
            if !(0.1..=600.0).contains(&seconds) {
                return Err(input("--seconds must be in [0.1, 600]"));
            }
            let mut rows = Vec::new();
            for w in workers {
                eprintln!("{w} {} sampler worker(s), {seconds} s ...", kind.name());
                rows.push(driver::pool_bench::sampler_throughput(
                    config_args,
                    config,
                    kind,
                    skill,
                    w,
                    seconds,
                )?);
            }
            driver::pool_bench::print_throughput(&rows);
            Ok(())
        }
        Command::Bench(BenchCommand::Task { results }) => {
            driver::pool_bench::print_task_breakdown(&results).map_err(|e| input(format!("{e:#}")))
        }
        Command::Status { launch_plan: true } => {
            for p in ["simulator", "camera", "planner"] {
                println!("{p} {p}");
            }
            for i in 0..config.registration.workers {
                println!("registration-{i} registration");
            }
            for (i, kind) in config.sampler.workers.iter().enumerate() {
                println!("sampler-{kind}-{i} sampler --kind {kind}");
            }
            Ok(())
        }
        Command::Status { launch_plan: false } => {
            let processes = ["simulator", "camera", "planner", "sampler", "registration"];
            let (alive, cleaned) = scan_nodes::<ipc::Service>(&format!("{}/", names.prefix()));
            let status: serde_json::Map<String, serde_json::Value> = processes
                .iter()
                .map(|p| {
                    let n = alive
                        .iter()
                        .filter(|a| a.starts_with(&names.node_name(p)))
                        .count();
                    (p.to_string(), json!(n))
                })
                .collect();
            println!(
                "{}",
                json!({"prefix": names.prefix(), "running": status, "dead_nodes_cleaned": cleaned})
            );
            Ok(())
        }
        Command::Cleanup => {
            let (_, cleaned) = scan_nodes::<ipc::Service>("");
            println!("removed stale resources of {cleaned} dead node(s)");
            Ok(())
        }
        Command::Bench(BenchCommand::Robot { targets, seed, out }) => {
            if targets == 0 {
                return Err(input("--targets must be at least 1"));
            }
            let rows = driver::robot_bench::run(config, targets, seed)?;
            driver::robot_bench::print(&rows);
            if let Some(out) = out {
                std::fs::write(
                    &out,
                    serde_json::to_string_pretty(
                        &json!({"targets": targets, "seed": seed, "rows": rows}),
                    )?,
                )
                .with_context(|| format!("writing {}", out.display()))?;
            }
            Ok(())
        }
        Command::Bench(BenchCommand::Fidelity(args)) => {
            driver::fidelity::run(&args, config).map(|_| ())
        }
        Command::Bench(_) => Err(anyhow::anyhow!(
            "latency benchmarks run without a pipeline configuration"
        )),
    }
}
