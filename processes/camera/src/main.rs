//! The `camera` process: four simulated depth cameras render every published `SceneState`, the
//! object is segmented, fused and downsampled, and the `PointCloud` is published.

use std::process::ExitCode;

use camera::CameraRig;
use camera::serve::{CameraPorts, run};
use clap::Parser;
use iceoryx2::prelude::ipc;
use shared_types::cli::{ConfigArgs, announce_ready, process_main};
use shared_types::ipc::create_sole_node;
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
    process_main("camera", &args.config, |config| {
        let names = ServiceNames::new(&config.ipc.service_prefix);
        let rig = CameraRig::new(&config.camera)?;
        let node = create_sole_node::<ipc::Service>(&names.node_name("camera"))?;
        let ports = CameraPorts::open(&node, &config)?;
        announce_ready("camera", names.prefix());
        run(&ports, &rig, &config)?;
        Ok(())
    })
}
