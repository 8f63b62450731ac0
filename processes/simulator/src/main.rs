//! The `simulator` process: owns the physical truth (rapier world), serves scene resets and
//! trajectory executions, publishes `SceneState`.

use std::process::ExitCode;

use clap::Parser;
use iceoryx2::prelude::ipc;
use shared_types::cli::{ConfigArgs, announce_ready, process_main};
use shared_types::ipc::create_sole_node;
use shared_types::services::ServiceNames;
use simulator::SimWorld;
use simulator::serve::{SimulatorPorts, run};

/// Physics simulator of the table, the object and the two-arm robot.
#[derive(Parser)]
#[command(name = "simulator", version)]
struct Args {
    #[command(flatten)]
    config: ConfigArgs,
}

fn main() -> ExitCode {
    let args = Args::parse();
    process_main("simulator", &args.config, |config| {
        let names = ServiceNames::new(&config.ipc.service_prefix);
        let mut world = SimWorld::new(&config)?;
        let node = create_sole_node::<ipc::Service>(&names.node_name("simulator"))?;
        let ports = SimulatorPorts::open(&node, &config)?;
        announce_ready("simulator", names.prefix());
        run(&ports, &mut world)?;
        Ok(())
    })
}
