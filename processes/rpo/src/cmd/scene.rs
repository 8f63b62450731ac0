//! `rpo scene`: object and scene tools.

use anyhow::Result;
use clap::Subcommand;
use rpo::input;
use serde_json::json;
use shapes::cli::ShapeArgs;
use shared_types::Pose7;
use shared_types::config::Config;

/// Object and scene tools.
#[derive(Subcommand)]
pub enum SceneCommand {
    /// Print an object's stable resting poses on the table as JSON, most probable first.
    StablePoses {
        #[command(flatten)]
        shape: ShapeArgs,
    },
    /// Inspect an object (your own `--mesh FILE`, or a `--shape`): size, mass properties, the
    /// convex pieces physics uses, symmetry, stable poses with their probabilities; with --out,
    /// the cameras' cloud of it resting in its most probable pose, as PLY.
    Inspect {
        #[command(flatten)]
        shape: ShapeArgs,
        /// Write the cameras' (downsampled) cloud here (PLY).
        #[arg(long, value_name = "FILE")]
        out: Option<std::path::PathBuf>,
        /// The stable pose the cloud is taken in (its number in the list; 0 is the most
        /// probable).
        #[arg(long, default_value_t = 0)]
        rest: usize,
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
pub fn run(cmd: SceneCommand, config: &Config) -> Result<()> {
    match cmd {
        SceneCommand::StablePoses { shape } => stable_poses(&shape, config),
        SceneCommand::Inspect { shape, out, rest } => {
            let shape = shape.to_shape(config)?;
            let report = world::inspect::inspect(&shape, out.as_deref().map(|o| (o, rest)), config)
                .map_err(|e| match e {
                    world::inspect::InspectError::NoSuchRest { .. } => input(e),
                    e => e.into(),
                })?;
            print!("{report}");
            Ok(())
        }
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

fn stable_poses(shape: &ShapeArgs, config: &Config) -> Result<()> {
    let shape = shape.to_shape(config)?;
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
