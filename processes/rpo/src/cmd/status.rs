//! `rpo status` and `rpo cleanup`: which processes run under the prefix, the configured
//! process set, stale iceoryx2 resources.

use anyhow::Result;
use iceoryx2::prelude::ipc;
use serde_json::json;
use shared_types::config::Config;
use shared_types::ipc::scan_nodes;
use shared_types::services::ServiceNames;

/// The configured process set, one `name binary [args]` line each (what `scripts/launch.sh`
/// starts).
pub fn launch_plan(config: &Config) -> Result<()> {
    for p in ["simulator", "camera", "planner"] {
        println!("{p} {p}");
    }
    for i in 0..config.registration.workers {
        println!("registration-{i} registration");
    }
    for (i, kind) in config.sampler.workers.iter().enumerate() {
        println!("sampler-{kind}-{i} sampler --kind {kind}");
    }
    Ok(())
}

/// How many processes of each kind run under the configured prefix (JSON).
pub fn running(config: &Config) -> Result<()> {
    let names = ServiceNames::new(&config.ipc.service_prefix);
    let processes = ["simulator", "camera", "planner", "sampler", "registration"];
    let (alive, cleaned) = scan_nodes::<ipc::Service>(&format!("{}/", names.prefix()));
    let status: serde_json::Map<String, serde_json::Value> = processes
        .iter()
        .map(|p| {
            let n = alive
                .iter()
                .filter(|a| a.starts_with(&names.node_name(p)))
                .count();
            (p.to_string(), json!(n))
        })
        .collect();
    println!(
        "{}",
        json!({"prefix": names.prefix(), "running": status, "dead_nodes_cleaned": cleaned})
    );
    Ok(())
}

/// Removes the stale resources of dead nodes.
pub fn cleanup() -> Result<()> {
    let (_, cleaned) = scan_nodes::<ipc::Service>("");
    println!("removed stale resources of {cleaned} dead node(s)");
    Ok(())
}
