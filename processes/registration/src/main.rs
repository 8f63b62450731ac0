//! The `registration` worker process: one worker that turns table-contact masks into object
//! subgoal transforms for the planner.

use std::process::ExitCode;

use clap::Parser;
use iceoryx2::prelude::ipc;
use registration::serve::{RegistrationPorts, RegistrationWorker};
use shared_types::cli::{ConfigArgs, announce_ready, process_main};
use shared_types::ipc::create_node;
use shared_types::messages::WorkerKind;
use shared_types::pool::{new_worker_id, worker_node_name};
use shared_types::pool_worker::run_worker;
use shared_types::services::ServiceNames;

/// Registration worker: answers jobs addressed to its worker id (an object cloud with a
/// per-point table-contact mask) with the subgoal transform that puts the masked points on the
/// table plane z = 0 while keeping the whole object above it, its fitness and RMS error.
///
/// One worker per process: start `registration.workers` of them for a pool (the launch script
/// does). Each opens `<prefix>/registration/<id>/jobs`, answers on
/// `<prefix>/registration/results`, and announces itself (with a heartbeat) on the worker hello
/// service. ICP limits and the fitness tolerance come from the `[registration]` config section.
/// Prints `ready` once its ports are open; stops cleanly on SIGINT / SIGTERM.
#[derive(Parser)]
#[command(name = "registration", version)]
struct Args {
    #[command(flatten)]
    config: ConfigArgs,
}

fn main() -> ExitCode {
    let args = Args::parse();
    process_main("registration", &args.config, |config| {
        let names = ServiceNames::new(&config.ipc.service_prefix);
        let options = config.registration.clone();
        let id = new_worker_id();
        let node =
            create_node::<ipc::Service>(&worker_node_name(&names, WorkerKind::Registration, id))?;
        let worker = RegistrationWorker { options };
        let mut ports = RegistrationPorts::open(&node, &names, &config.port_limits(), id, &worker)?;
        announce_ready("registration", names.prefix());
        tracing::info!("registration worker {id:016x} serving");
        run_worker(&mut ports, &worker)?;
        Ok(())
    })
}
