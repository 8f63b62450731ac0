//! The `planner` process: serves planning tasks (tree search over a plan skeleton with candidates
//! from the sampler workers and subgoals from the registration workers) and has the plans
//! executed by the simulator.

use std::process::ExitCode;

use clap::Parser;
use iceoryx2::prelude::ipc;
use planner::search::CheckPool;
use planner::serve::{Planner, Tasks};
use planner::skills::MotionPlanner;
use shared_types::cli::{ConfigArgs, announce_ready, process_main};
use shared_types::ipc::create_sole_node;
use shared_types::services::ServiceNames;

/// Multi-step planner: plans a skeleton of pull / push / grasp skills on the camera's cloud,
/// drawing candidates from sampler workers and subgoals from registration workers (found while
/// it runs; a dead worker's jobs go to others), then executes the plan in the simulator.
/// Tunables: the `[planner]` section of the config (`--set planner.budget_s=10`); candidates are
/// checked on `planner.check_threads` threads (0: one per core).
#[derive(Parser)]
#[command(name = "planner", version)]
struct Args {
    #[command(flatten)]
    config: ConfigArgs,
}

fn main() -> ExitCode {
    let args = Args::parse();
    process_main("planner", &args.config, |config| {
        let names = ServiceNames::new(&config.ipc.service_prefix);
        let motion = MotionPlanner::from_config(&config)?;
        let checks = CheckPool::new(config.planner.check_threads)?;
        let node = create_sole_node::<ipc::Service>(&names.node_name("planner"))?;
        let tasks = Tasks::open(&node, &config)?;
        let mut planner = Planner::open(&node, &config, motion, checks)?;
        announce_ready("planner", names.prefix());
        planner.run(&node, &tasks)?;
        Ok(())
    })
}
