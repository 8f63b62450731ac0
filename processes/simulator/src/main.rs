//! The `simulator` process: owns the physical truth (rapier world), serves scene resets and
//! trajectory executions, publishes `SceneState`.

use std::process::ExitCode;

use clap::Parser;
use iceoryx2::prelude::ipc;
use shared_types::cli::{ConfigArgs, init_tracing};
use shared_types::ipc::create_node;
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
        let mut world = SimWorld::new(&config)?;
        let node = create_node::<ipc::Service>(&names.node_name("simulator"))?;
        let ports = SimulatorPorts::open(&node, &config)?;
        println!("ready");
        tracing::info!("simulator ready under prefix {:?}", names.prefix());
        run(&ports, &mut world)?;
        tracing::info!("simulator stopping");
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
