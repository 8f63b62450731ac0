//! The `sampler` worker process: one sampler worker serving jobs addressed to it.

use std::process::ExitCode;

use clap::Parser;
use iceoryx2::prelude::ipc;
use robot::RobotModel;
use sampler::serve::{SamplerPorts, SamplerWorker};
use sampler::{SamplerContext, SetupError, new_sampler};
use shared_types::cli::{BadInput, ConfigArgs, announce_ready, process_main};
use shared_types::ipc::create_node;
use shared_types::messages::{SamplerKind, WorkerKind};
use shared_types::pool::{new_worker_id, worker_node_name};
use shared_types::pool_worker::run_worker;
use shared_types::services::ServiceNames;

/// Sampler worker: answers sample jobs addressed to its worker id with skill candidates drawn
/// from the object cloud alone. Start several for a pool; each announces itself to the planner.
#[derive(Parser)]
#[command(name = "sampler", version)]
struct Args {
    /// Which sampler this worker runs.
    #[arg(long, value_enum)]
    kind: SamplerKind,
    #[command(flatten)]
    config: ConfigArgs,
}

fn main() -> ExitCode {
    // SAFETY: the first statement of main; no other thread exists yet.
    unsafe { model::threads::one_thread_unless_set() };
    let args = Args::parse();
    let kind = args.kind;
    process_main("sampler", &args.config, |config| {
        let names = ServiceNames::new(&config.ipc.service_prefix);
        let model = RobotModel::from_urdf(&config.robot_urdf()?)?;
        if kind == SamplerKind::Learned {
            // The decoder allocates a few hundred kB per layer per job: keep freed memory.
            model::alloc::keep_freed_memory();
        }
        let context = SamplerContext::of(&config);
        let sampler = new_sampler(kind, &model, &config.sampler, context).map_err(|e| match e {
            // A model that is missing or does not fit the config is bad input: exit 2.
            SetupError::Learned(e) => anyhow::Error::new(BadInput(e.to_string())),
            e => e.into(),
        })?;
        let id = new_worker_id();
        let node = create_node::<ipc::Service>(&worker_node_name(&names, WorkerKind::Sampler, id))?;
        let worker = SamplerWorker {
            sampler: sampler.as_ref(),
        };
        let mut ports = SamplerPorts::open(&node, &names, &config.port_limits(), id, &worker)?;
        announce_ready("sampler", names.prefix());
        tracing::info!("sampler worker {id:016x} ({kind})");
        run_worker(&mut ports, &worker)?;
        Ok(())
    })
}
