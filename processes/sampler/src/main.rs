//! The `sampler` worker process: one baseline sampler worker serving jobs addressed to it.

use std::process::ExitCode;

use clap::{Parser, ValueEnum};
use iceoryx2::prelude::ipc;
use robot::RobotModel;
use sampler::serve::{SamplerPorts, run};
use sampler::{Sampler, SamplerKind, SamplerOptions};
use shared_types::cli::{ConfigArgs, announce_ready, process_main};
use shared_types::ipc::create_node;
use shared_types::messages::WorkerKind;
use shared_types::pool::{new_worker_id, worker_node_name};
use shared_types::services::ServiceNames;

/// The sampler kinds a worker can run.
#[derive(Debug, Clone, Copy, ValueEnum)]
enum Kind {
    /// Uniform baseline: palms at random points of the cloud's faces (top face for pull, side
    /// faces for push, a random antipodal side pair for grasp), pull/push subgoals uniform over
    /// the workspace with any yaw, a random face of the cloud as the grasp's table mask.
    Uniform,
    /// Heuristic baseline: RANSAC faces, the antipodal pair facing the arms, palms snapped onto
    /// cloud points near face centres, short pull moves and push arcs, the grasp mask the points
    /// nearest a face the grasp can turn onto the table.
    Heuristic,
}

/// Sampler worker: answers sample jobs addressed to its worker id with skill candidates drawn
/// from the object cloud alone. Start several for a pool; each announces itself to the planner.
#[derive(Parser)]
#[command(name = "sampler", version)]
struct Args {
    /// Which baseline sampler this worker runs.
    #[arg(long, value_enum)]
    kind: Kind,
    #[command(flatten)]
    config: ConfigArgs,
}

fn main() -> ExitCode {
    let args = Args::parse();
    let kind = match args.kind {
        Kind::Uniform => SamplerKind::Uniform,
        Kind::Heuristic => SamplerKind::Heuristic,
    };
    process_main("sampler", &args.config, |config| {
        let names = ServiceNames::new(&config.ipc.service_prefix);
        let model = RobotModel::from_urdf(&config.robot_urdf()?)?;
        let sampler = Sampler::new(kind, &model, SamplerOptions::from_config(&config.sampler))?;
        let id = new_worker_id();
        let node = create_node::<ipc::Service>(&worker_node_name(&names, WorkerKind::Sampler, id))?;
        let mut ports = SamplerPorts::open(
            &node,
            &names,
            &config.port_limits(),
            id,
            kind.flavour() as u32,
        )?;
        announce_ready("sampler", names.prefix());
        tracing::info!("sampler worker {id:016x} ({})", kind.name());
        run(&mut ports, &sampler)?;
        Ok(())
    })
}
