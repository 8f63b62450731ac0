//! `rpo camera`: clouds captured through the real simulator and camera processes.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, Result};
use clap::Subcommand;
use iceoryx2::prelude::ipc;
use process_set::launch::ensure_running;
use process_set::world_client::WorldClient;
use rpo::input;
use serde_json::json;
use shapes::cli::ShapeArgs;
use shared_types::Pose7;
use shared_types::cli::ConfigArgs;
use shared_types::config::Config;
use shared_types::ipc::create_node;
use shared_types::services::ServiceNames;

/// Camera tools.
#[derive(Subcommand)]
pub enum CameraCommand {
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
    /// Capture the start scene of `rpo demo` (its object at its start pose): the cloud the
    /// demo plans on.
    CaptureDemo {
        /// Output PLY file (the downsampled cloud).
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
        /// Also write the full fused cloud to this file.
        #[arg(long, value_name = "FILE")]
        out_full: Option<PathBuf>,
    },
}

/// What to capture and where to write it.
struct Capture {
    shape: shared_types::ObjectShape,
    pose: Pose7,
    settle_s: f64,
    out: PathBuf,
    full: bool,
    out_full: Option<PathBuf>,
}

/// Runs a camera command.
pub fn run(cmd: CameraCommand, config_args: &ConfigArgs, config: &Config) -> Result<()> {
    let capture = match cmd {
        CameraCommand::Capture {
            shape,
            pose_json,
            out,
            full,
            out_full,
            settle_s,
        } => {
            let shape = shape.to_shape(config)?;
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
            Capture {
                shape,
                pose,
                settle_s: settle_s.unwrap_or(config.physics.settle_s),
                out,
                full,
                out_full,
            }
        }
        CameraCommand::CaptureDemo { out, out_full } => {
            let demo = world::problems::demo_problem(config)?.problem;
            Capture {
                shape: demo.object,
                pose: demo.start,
                settle_s: config.physics.settle_s,
                out,
                full: false,
                out_full,
            }
        }
    };
    capture_to_ply(capture, config_args, config)
}

/// Resets the scene, lets the object settle, captures and writes the clouds, prints a summary.
fn capture_to_ply(c: Capture, config_args: &ConfigArgs, config: &Config) -> Result<()> {
    let Capture {
        shape,
        pose,
        settle_s,
        out,
        full,
        out_full,
    } = c;
    let names = ServiceNames::new(&config.ipc.service_prefix);
    if !(0.0..=10.0).contains(&settle_s) {
        return Err(input("--settle-s must be within [0, 10]"));
    }
    let mut launched = ensure_running(
        &names,
        config_args,
        &["simulator", "camera"],
        Duration::from_secs(60),
    )?;
    launched.report();
    let node =
        create_node::<ipc::Service>(&names.node_name(&format!("rpo-{}", std::process::id())))?;
    let mut client = WorldClient::open(&node, &names, config)?;
    let captured = client.reset_and_capture(&shape, &pose, settle_s)?;
    let points = if full {
        &captured.full
    } else {
        &captured.sampled
    };
    camera::write_ply(&out, points).with_context(|| format!("writing {}", out.display()))?;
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
