//! Helpers for the integration tests: find the built binaries, give each test its own service
//! prefix, run processes with a hard timeout, and list what iceoryx2 resources remain.
#![allow(dead_code)]

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, Command, Output, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use iceoryx2::prelude::*;

/// A built binary of the workspace (`cargo build --bins` puts them next to the test's deps dir).
pub fn bin(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let dir = exe
        .parent()
        .and_then(|d| d.parent())
        .expect("target profile dir");
    let path = dir.join(name);
    assert!(
        path.exists(),
        "{} not built: run `cargo build --bins` first (scripts/test.sh does)",
        path.display()
    );
    path
}

/// A service prefix no other test (or pipeline) uses.
pub fn unique_prefix(tag: &str) -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .subsec_nanos();
    format!("t_{tag}_{}_{nanos}", std::process::id())
}

/// Runs `rpo` with arguments and a hard timeout.
pub fn rpo(args: &[&str], timeout: Duration) -> Output {
    run_with_timeout(Command::new(bin("rpo")).args(args), timeout)
}

/// Runs a command to completion, killing it after `timeout`.
pub fn run_with_timeout(cmd: &mut Command, timeout: Duration) -> Output {
    let mut child = cmd
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let start = Instant::now();
    loop {
        if child.try_wait().expect("try_wait").is_some() {
            return child.wait_with_output().expect("output");
        }
        if start.elapsed() > timeout {
            let _ = child.kill();
            let out = child.wait_with_output().expect("output");
            panic!(
                "command timed out after {timeout:?}; stderr: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// A process of the pipeline, killed on drop if still running.
pub struct Proc {
    pub name: String,
    pub child: Child,
}

impl Proc {
    /// Sends SIGTERM and waits (up to 10 s) for a clean exit; returns the exit status code.
    pub fn terminate(mut self) -> Option<i32> {
        unsafe {
            libc_kill(self.child.id() as i32, 15);
        }
        let start = Instant::now();
        loop {
            if let Some(status) = self.child.try_wait().expect("try_wait") {
                return status.code();
            }
            if start.elapsed() > Duration::from_secs(10) {
                panic!("{} did not stop on SIGTERM", self.name);
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

unsafe extern "C" {
    #[link_name = "kill"]
    fn libc_kill(pid: i32, sig: i32) -> i32;
}

/// Starts a pipeline process with `--set ipc.service_prefix=<prefix>` (plus `extra` args) and
/// waits for its ready line.
pub fn spawn_ready(name: &str, prefix: &str, extra: &[&str]) -> Proc {
    let mut child = Command::new(bin(name))
        .arg("--set")
        .arg(format!("ipc.service_prefix={prefix}"))
        .args(extra)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("spawn");
    let stdout = child.stdout.take().expect("stdout");
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines() {
            let Ok(line) = line else { break };
            if line.trim() == "ready" {
                let _ = tx.send(());
            }
        }
    });
    if rx.recv_timeout(Duration::from_secs(60)).is_err() {
        let _ = child.kill();
        panic!("{name} did not become ready within 60 s");
    }
    Proc {
        name: name.to_string(),
        child,
    }
}

/// Names of the iceoryx2 services that still exist under `prefix`.
pub fn services_under(prefix: &str) -> Vec<String> {
    let mut names = Vec::new();
    let _ = ipc::Service::list(Config::global_config(), |s| {
        let name = s.static_details.name().to_string();
        if name.starts_with(prefix) {
            names.push(name);
        }
        CallbackProgression::Continue
    });
    names
}

/// Names of nodes (alive or dead) under `prefix`.
pub fn nodes_under(prefix: &str) -> Vec<String> {
    let mut names = Vec::new();
    let _ = Node::<ipc::Service>::list(Config::global_config(), |state| {
        use iceoryx2::node::NodeView;
        let name = match &state {
            NodeState::Alive(v) => v.details().as_ref().map(|d| d.name().to_string()),
            NodeState::Dead(v) => v.details().as_ref().map(|d| d.name().to_string()),
            _ => None,
        };
        if let Some(n) = name
            && n.starts_with(prefix)
        {
            names.push(n);
        }
        CallbackProgression::Continue
    });
    names
}

/// Kills, when dropped (also when a test panics), every process started with one of these
/// service prefixes (`--set ipc.service_prefix=P`): a failing test leaves nothing running. After
/// a clean stop it finds nothing.
pub struct KillOnDrop(pub Vec<String>);

impl KillOnDrop {
    /// A guard for the processes under `prefixes`.
    pub fn new(prefixes: &[&str]) -> KillOnDrop {
        KillOnDrop(
            prefixes
                .iter()
                .map(|p| format!("ipc.service_prefix={p}"))
                .collect(),
        )
    }
}

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        let Ok(entries) = std::fs::read_dir("/proc") else {
            return;
        };
        for entry in entries.flatten() {
            let name = entry.file_name().to_string_lossy().to_string();
            if name.parse::<u32>().is_err() || name == std::process::id().to_string() {
                continue;
            }
            let Ok(cmdline) = std::fs::read(entry.path().join("cmdline")) else {
                continue;
            };
            let args = String::from_utf8_lossy(&cmdline).to_string();
            if args.split('\0').any(|a| self.0.iter().any(|n| n == a)) {
                let _ = Command::new("kill").args(["-KILL", &name]).status();
            }
        }
    }
}
