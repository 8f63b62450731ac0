//! The `camera` process: four simulated depth cameras render every published `SceneState`, the
//! object is segmented, fused and downsampled, and the `PointCloud` is published.

use std::process::ExitCode;

use camera::CameraRig;
use camera::serve::{CameraPorts, run};
use clap::Parser;
use iceoryx2::prelude::ipc;
use shared_types::cli::{ConfigArgs, init_tracing};
use shared_types::ipc::create_node;
use shared_types::services::ServiceNames;

/// Simulated RGB-D cameras with segmentation and fusion into one object cloud.
#[derive(Parser)]
#[command(name = "camera", version)]
struct Args {
    #[command(flatten)]
    config: ConfigArgs,
}

fn main() -> ExitCode {
    let args = Args::parse();
    init_tracing();
    let config = match args.config.load() {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let names = ServiceNames::new(&config.ipc.service_prefix);
    let result = (|| -> anyhow::Result<()> {
        let rig = CameraRig::new(&config.camera)?;
        let node = create_node::<ipc::Service>(&names.node_name("camera"))?;
        let ports = CameraPorts::open(&node, &config)?;
        println!("ready");
        tracing::info!("camera ready under prefix {:?}", names.prefix());
        run(&ports, &rig, &config)?;
        tracing::info!("camera stopping");
        Ok(())
    })();
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}
