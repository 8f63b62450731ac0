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
    /// Print the object families: parameter ranges, symmetry, split (a markdown table).
    Families,
    /// Print seeded draws of object families with their stable poses as JSON.
    Draw {
        /// Families, comma-separated (`all` for every one); `rpo scene families` lists them.
        #[arg(long, default_value = "cuboids")]
        shapes: String,
        /// Objects per family.
        #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u16).range(1..=1000))]
        count: u16,
        /// Seed of the draws.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
}

/// Runs a scene command.
pub fn run(cmd: SceneCommand) -> Result<()> {
    match cmd {
        SceneCommand::StablePoses { shape } => stable_poses(&shape),
        SceneCommand::Families => {
            print!("{}", world::families::table());
            Ok(())
        }
        SceneCommand::Draw {
            shapes,
            count,
            seed,
        } => {
            let families =
                shapes::Family::parse_list(&shapes).map_err(|e| input(format!("--shapes: {e}")))?;
            let draws = world::families::draws_json(&families, count.into(), seed);
            println!("{}", serde_json::to_string_pretty(&draws)?);
            Ok(())
        }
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
