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
    let _kill = common::KillOnDrop::new(&[&prefix]);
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
    let pid_file = std::fs::read_to_string(run_dir.join("simulator.pid")).unwrap();
    let pid = pid_file.split_whitespace().next().unwrap().to_string();
    assert!(
        Command::new("kill")
            .args(["-KILL", &pid])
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

/// Issue 14, defect 6: `stop` killed whatever pid a pid file named (a planted file made it kill
/// an unrelated `sleep`); the run folder was predictable, world-readable and never removed; the
/// printed stop hint failed when pasted. Pid files now carry the process's start time and name,
/// checked before any signal; the folder is private and goes away on a clean stop; a dead
/// process is restarted by the set's supervisor.
#[test]
fn stop_signals_only_its_own_processes_and_a_clean_stop_removes_the_private_run_folder() {
    use std::os::unix::fs::PermissionsExt;
    let prefix = unique_prefix("launchpid");
    let _kill = common::KillOnDrop::new(&[&prefix]);
    let set = format!("ipc.service_prefix={prefix}");
    let run_dir = std::env::temp_dir().join(&prefix);
    let out = launch(
        &["--detach", "--set", &set, "--set", "physics.settle_s=0.25"],
        &run_dir,
    );
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(out.status.success(), "{stderr}");
    let mode = std::fs::metadata(&run_dir).unwrap().permissions().mode();
    assert_eq!(mode & 0o777, 0o700, "run folder mode {mode:o}");
    // The hint pastes as it is printed: the override is one quoted word.
    let hint = stderr
        .lines()
        .find_map(|l| l.strip_prefix("stop it with: "))
        .expect("a stop hint")
        .to_string();
    assert!(hint.contains("physics.settle_s=0.25"), "{hint}");
    // A pid file naming an unrelated process (an old-style bare pid, and one with a wrong
    // start time) must not make stop signal it.
    let mut victim = Command::new("sleep").arg("60").spawn().unwrap();
    std::fs::write(run_dir.join("planted.pid"), format!("{}\n", victim.id())).unwrap();
    std::fs::write(
        run_dir.join("planted2.pid"),
        format!("{} 1 sleep\n", victim.id()),
    )
    .unwrap();
    // A killed core process is restarted by the supervisor.
    let pid_of = |name: &str| {
        std::fs::read_to_string(run_dir.join(format!("{name}.pid")))
            .ok()
            .and_then(|t| t.split_whitespace().next().map(str::to_string))
    };
    let old = pid_of("planner").unwrap();
    assert!(
        Command::new("kill")
            .args(["-KILL", &old])
            .status()
            .unwrap()
            .success()
    );
    let mut restarted = false;
    for _ in 0..300 {
        std::thread::sleep(Duration::from_millis(100));
        if pid_of("planner").is_some_and(|p| p != old) && running(&prefix)["planner"] == 1 {
            restarted = true;
            break;
        }
    }
    assert!(restarted, "the planner was not restarted");
    // Stop as the hint says, through a shell.
    let bin_dir = bin("rpo").parent().unwrap().to_path_buf();
    let out = run_with_timeout(
        Command::new("bash")
            .arg("-c")
            .arg(&hint)
            .env("RPO_BIN_DIR", bin_dir)
            .env("RPO_RUN_DIR", &run_dir),
        T,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        victim.try_wait().unwrap().is_none(),
        "stop killed the unrelated process"
    );
    let _ = victim.kill();
    let _ = victim.wait();
    assert_eq!(running(&prefix)["planner"], 0);
    assert!(
        nodes_under(&prefix).is_empty(),
        "nodes left: {:?}",
        nodes_under(&prefix)
    );
    let _ = std::fs::remove_dir_all(&run_dir);

    // A clean start and stop leaves no run folder behind; a planted symlink is refused.
    let out = launch(&["--detach", "--set", &set], &run_dir);
    assert!(out.status.success());
    let out = launch(&["stop", "--set", &set], &run_dir);
    assert!(out.status.success());
    assert!(!run_dir.exists(), "the run folder outlived a clean stop");
    std::os::unix::fs::symlink(std::env::temp_dir(), &run_dir).unwrap();
    let out = launch(&["--detach", "--set", &set], &run_dir);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("is not a folder of yours"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let _ = std::fs::remove_file(&run_dir);
}

/// The pids of running processes whose command line names `prefix`.
fn processes_naming(prefix: &str) -> Vec<String> {
    let out = Command::new("pgrep").args(["-f", prefix]).output().unwrap();
    String::from_utf8_lossy(&out.stdout)
        .split_whitespace()
        .map(str::to_string)
        .collect()
}

/// A `stop` that comes while the detached supervisor restarts a killed process (in its back-off
/// or its start) leaves nothing running: the supervisor starts nothing more once told to stop,
/// and a start under way has written its pid file, so `stop` stops that process too (it once
/// left the restarted sampler running).
#[test]
fn a_stop_during_a_restart_leaves_no_process_running() {
    for (k, delay_ms) in [150u64, 300, 450].into_iter().enumerate() {
        let prefix = unique_prefix(&format!("restartstop{k}"));
        let _kill = common::KillOnDrop::new(&[&prefix]);
        let set = format!("ipc.service_prefix={prefix}");
        let run_dir = std::env::temp_dir().join(&prefix);
        let out = launch(&["--detach", "--set", &set], &run_dir);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        // The first sampler worker's pid file (named after its kind).
        let pid_file = std::fs::read_dir(&run_dir)
            .unwrap()
            .flatten()
            .map(|e| e.path())
            .find(|p| {
                let name = p.file_name().unwrap().to_string_lossy();
                name.starts_with("sampler-") && name.ends_with("-0.pid")
            })
            .map(|p| std::fs::read_to_string(p).unwrap())
            .expect("a sampler's pid file");
        let pid = pid_file.split_whitespace().next().unwrap().to_string();
        assert!(
            Command::new("kill")
                .args(["-KILL", &pid])
                .status()
                .unwrap()
                .success()
        );
        // The supervisor polls every few hundred ms and backs off 0.25 s: these stops land
        // before, in and after the restart.
        std::thread::sleep(Duration::from_millis(delay_ms));
        let out = launch(&["stop", "--set", &set], &run_dir);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        std::thread::sleep(Duration::from_millis(300));
        let left = processes_naming(&prefix);
        for p in &left {
            let _ = Command::new("kill").args(["-KILL", p]).status();
        }
        assert!(
            left.is_empty(),
            "stop after {delay_ms} ms left {left:?} running"
        );
        assert!(
            nodes_under(&prefix).is_empty(),
            "{:?}",
            nodes_under(&prefix)
        );
    }
}

/// A folder's files and their contents, for checking that nothing in it changed.
fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    files.sort();
    files
}

/// Hardening 2, finding 1 (data loss): `RPO_RUN_DIR` naming a folder the script did not make —
/// a start or a stop used to chmod it, empty its logs, delete its pid files, and `stop` removed
/// the whole folder.
#[test]
fn a_stop_or_start_on_a_foreign_folder_leaves_it_intact() {
    use std::os::unix::fs::PermissionsExt;
    let prefix = unique_prefix("foreign");
    let _kill = common::KillOnDrop::new(&[&prefix]);
    let set = format!("ipc.service_prefix={prefix}");
    let victim = std::env::temp_dir().join(format!("{prefix}-victim"));
    std::fs::create_dir_all(&victim).unwrap();
    std::fs::write(victim.join("thesis.tex"), "precious").unwrap();
    std::fs::write(victim.join("simulator.log"), "my own log").unwrap();
    std::fs::write(victim.join("notes.pid"), "12345 0 x\n").unwrap();
    std::fs::set_permissions(&victim, std::fs::Permissions::from_mode(0o755)).unwrap();
    let before = snapshot(&victim);
    for args in [vec!["stop", "--set", &set], vec!["--detach", "--set", &set]] {
        let out = launch(&args, &victim);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(
            stderr.contains("was not made by scripts/launch.sh"),
            "{args:?}: {stderr}"
        );
        assert_eq!(stderr.lines().count(), 1, "one line: {stderr}");
        assert_eq!(snapshot(&victim), before, "{args:?} changed the folder");
        let mode = std::fs::metadata(&victim).unwrap().permissions().mode();
        assert_eq!(mode & 0o777, 0o755, "{args:?} changed the folder's mode");
    }
    assert!(
        nodes_under(&prefix).is_empty(),
        "a refused start started something"
    );
    std::fs::remove_dir_all(&victim).unwrap();
}

/// Hardening 2, finding 1: a clean stop removes only what the scripts made; a file of the
/// user's in the run folder keeps the folder (and the file).
#[test]
fn a_clean_stop_removes_only_the_files_the_scripts_made() {
    let prefix = unique_prefix("ownfiles");
    let _kill = common::KillOnDrop::new(&[&prefix]);
    let set = format!("ipc.service_prefix={prefix}");
    let run_dir = std::env::temp_dir().join(&prefix);
    let only_sim = |args: &[&str]| {
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/launch.sh");
        run_with_timeout(
            Command::new("bash")
                .arg(script)
                .args(args)
                .env("RPO_BIN_DIR", bin("rpo").parent().unwrap())
                .env("RPO_RUN_DIR", &run_dir)
                .env("RPO_PROCESSES", "simulator"),
            T,
        )
    };
    let out = only_sim(&["--detach", "--set", &set]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::write(run_dir.join("mine.txt"), "keep me").unwrap();
    let out = only_sim(&["stop", "--set", &set]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let left: Vec<String> = snapshot(&run_dir).into_iter().map(|f| f.0).collect();
    assert!(left.contains(&"mine.txt".to_string()), "{left:?}");
    assert!(
        left.iter().all(|f| !f.ends_with(".pid")),
        "pid files left: {left:?}"
    );
    std::fs::remove_dir_all(&run_dir).unwrap();
}

/// Hardening 2, finding 1: the prefixes `a/b` and `a_b` read the same once slashes are replaced;
/// they used to share one run folder, so stopping one stopped the other.
#[test]
fn prefixes_that_read_alike_have_their_own_run_folders() {
    let base = unique_prefix("alike");
    let runtime = std::env::temp_dir().join(format!("{base}-runtime"));
    std::fs::create_dir_all(&runtime).unwrap();
    let slash = format!("{base}/x");
    let underscore = format!("{base}_x");
    let _kill = common::KillOnDrop::new(&[&slash, &underscore]);
    let sim = |prefix: &str, action: &[&str]| {
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/launch.sh");
        let set = format!("ipc.service_prefix={prefix}");
        run_with_timeout(
            Command::new("bash")
                .arg(script)
                .args(action)
                .args(["--set", &set])
                .env("RPO_BIN_DIR", bin("rpo").parent().unwrap())
                .env_remove("RPO_RUN_DIR")
                .env("XDG_RUNTIME_DIR", &runtime)
                .env("RPO_PROCESSES", "simulator"),
            T,
        )
    };
    for p in [&slash, &underscore] {
        let out = sim(p, &["--detach"]);
        assert!(
            out.status.success(),
            "{p}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let out = sim(&slash, &["stop"]);
    assert!(out.status.success());
    assert_eq!(running(&slash)["simulator"], 0);
    assert_eq!(
        running(&underscore)["simulator"],
        1,
        "stopping {slash} stopped {underscore}"
    );
    let out = sim(&underscore, &["stop"]);
    assert!(out.status.success());
    assert_eq!(running(&underscore)["simulator"], 0);
    let _ = std::fs::remove_dir_all(&runtime);
}

/// Hardening 2, finding 4: the training scripts cached datasets in a fixed `/tmp` folder that
/// another user could prepare; a work folder that others can write is refused before anything
/// is built or read.
#[test]
fn the_training_scripts_refuse_a_work_folder_others_can_write() {
    use std::os::unix::fs::PermissionsExt;
    let dir = std::env::temp_dir().join(unique_prefix("work"));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o777)).unwrap();
    for script in ["scripts/train_models.sh", "scripts/train_variants.sh"] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(script);
        let out = run_with_timeout(
            Command::new("bash")
                .arg(path)
                .arg(dir.join("out"))
                .args(["--work", dir.to_str().unwrap()]),
            T,
        );
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{script}: {stderr}");
        assert!(
            stderr.contains("can be written by others"),
            "{script}: {stderr}"
        );
        assert!(!dir.join("out").exists(), "{script} went on");
    }
    // A missing folder is made private.
    let fresh = dir.join("fresh");
    let out = run_with_timeout(
        Command::new("bash").arg("-c").arg(format!(
            ". {}/scripts/lib/procs.sh && private_dir {}",
            env!("CARGO_MANIFEST_DIR"),
            fresh.display()
        )),
        T,
    );
    assert!(out.status.success());
    let mode = std::fs::metadata(&fresh).unwrap().permissions().mode();
    assert_eq!(mode & 0o777, 0o700);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A test that fails with a detached set running still ends it: the tests' guard kills every
/// process started under the test's prefix, and nothing under another.
#[test]
fn the_tests_guard_ends_what_runs_under_its_prefix() {
    let prefix = unique_prefix("guard");
    let mut ours = common::spawn_ready("simulator", &prefix, &[]);
    let other = unique_prefix("guardother");
    let mut bystander = common::spawn_ready("simulator", &other, &[]);
    drop(common::KillOnDrop::new(&[&prefix]));
    let status = ours.child.wait().unwrap();
    assert!(!status.success(), "killed: {status:?}");
    assert!(
        bystander.child.try_wait().unwrap().is_none(),
        "another prefix's process runs on"
    );
}
