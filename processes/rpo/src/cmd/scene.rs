//! `rpo scene`: object and scene tools.

use anyhow::Result;
use clap::Subcommand;
use rpo::input;
use rpo::shape_args::ShapeArgs;
use serde_json::json;
use shared_types::Pose7;

/// Object and scene tools.
#[derive(Subcommand)]
pub enum SceneCommand {
    /// Print an object's stable resting poses on the table as JSON, most probable first.
    StablePoses {
        #[command(flatten)]
        shape: ShapeArgs,
    },
}

/// Runs a scene command.
pub fn run(cmd: SceneCommand) -> Result<()> {
    match cmd {
        SceneCommand::StablePoses { shape } => stable_poses(&shape),
    }
}

fn stable_poses(shape: &ShapeArgs) -> Result<()> {
    let shape = shape.to_shape()?;
    let poses: Vec<_> = simulator::stable_poses(&shape)
        .into_iter()
        .map(|p| {
            let pose = Pose7::from_isometry(&p.pose);
            json!({"pos": pose.pos, "quat_xyzw": pose.quat_xyzw, "probability": p.probability})
        })
        .collect();
    if poses.is_empty() {
        return Err(input(
            "the shape has no stable resting pose (degenerate: it spans no volume to rest on)",
        ));
    }
    println!("{}", serde_json::to_string_pretty(&poses)?);
    Ok(())
}
