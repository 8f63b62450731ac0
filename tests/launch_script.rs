//! `scripts/launch.sh`: starts the process set detached, reports it running, stops it; after a
//! crash (SIGKILL) the next launch works with no manual cleanup.

mod common;

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use common::{bin, nodes_under, rpo, run_with_timeout, services_under, unique_prefix};

const T: Duration = Duration::from_secs(120);

fn launch(args: &[&str], run_dir: &Path) -> std::process::Output {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/launch.sh");
    let bin_dir = bin("rpo").parent().unwrap().to_path_buf();
    run_with_timeout(
        Command::new("bash")
            .arg(script)
            .args(args)
            .env("RPO_BIN_DIR", bin_dir)
            .env("RPO_RUN_DIR", run_dir),
        T,
    )
}

fn add_sampler(args: &[&str], run_dir: &Path) -> std::process::Output {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/add_sampler.sh");
    let bin_dir = bin("rpo").parent().unwrap().to_path_buf();
    run_with_timeout(
        Command::new("bash")
            .arg(script)
            .args(args)
            .env("RPO_BIN_DIR", bin_dir)
            .env("RPO_RUN_DIR", run_dir),
        T,
    )
}

fn running(prefix: &str) -> serde_json::Value {
    let out = rpo(
        &["--set", &format!("ipc.service_prefix={prefix}"), "status"],
        T,
    );
    assert!(out.status.success());
    serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()["running"].clone()
}

#[test]
fn launch_stop_and_relaunch_after_a_crash() {
    let prefix = unique_prefix("launch");
    let set = format!("ipc.service_prefix={prefix}");
    let run_dir = std::env::temp_dir().join(&prefix);

    let out = launch(&["--detach", "--set", &set], &run_dir);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    for p in [
        "simulator",
        "camera",
        "planner",
        "registration-0",
        "sampler-uniform-0",
    ] {
        assert!(stderr.contains(&format!("{p} ready")), "{p}: {stderr}");
    }
    assert!(run_dir.join("simulator.log").exists());
    let up = running(&prefix);
    for p in ["simulator", "camera", "planner", "registration", "sampler"] {
        assert_eq!(up[p], 1, "{p}: {up}");
    }

    // More samplers join the running set.
    let out = add_sampler(&["heuristic", "2", "--set", &set], &run_dir);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(running(&prefix)["sampler"], 3);
    let out = add_sampler(&["fancy", "--set", &set], &run_dir);
    assert_eq!(out.status.code(), Some(2), "unknown kind");

    // A second launch under the same prefix refuses instead of doubling the processes.
    let out = launch(&["--detach", "--set", &set], &run_dir);
    assert_eq!(out.status.code(), Some(1));

    // Crash the simulator: its node is dead, its resources stale.
    let pid = std::fs::read_to_string(run_dir.join("simulator.pid")).unwrap();
    assert!(
        Command::new("kill")
            .args(["-KILL", pid.trim()])
            .status()
            .unwrap()
            .success()
    );
    std::thread::sleep(Duration::from_millis(200));
    let out = launch(&["stop", "--set", &set], &run_dir);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    // Relaunch with no manual cleanup.
    let out = launch(&["--detach", "--set", &set], &run_dir);
    assert!(
        out.status.success(),
        "relaunch after a crash: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(running(&prefix)["simulator"], 1);
    let out = launch(&["stop", "--set", &set], &run_dir);
    assert!(out.status.success());
    let up = running(&prefix);
    for p in ["simulator", "camera", "planner", "registration", "sampler"] {
        assert_eq!(up[p], 0, "{p}: {up}");
    }
    assert!(
        services_under(&prefix).is_empty(),
        "services left: {:?}",
        services_under(&prefix)
    );
    assert!(
        nodes_under(&prefix).is_empty(),
        "nodes left: {:?}",
        nodes_under(&prefix)
    );
    let _ = std::fs::remove_dir_all(&run_dir);
}
