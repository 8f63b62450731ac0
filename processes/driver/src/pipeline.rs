//! Finding a running process set under a prefix, and launching the missing processes (the ones we
//! launch are stopped again when the [`Launched`] guard drops).

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use iceoryx2::node::Node;
use iceoryx2::prelude::ipc;
use shared_types::cli::ConfigArgs;
use shared_types::ipc::{PortLimits, scan_nodes};
use shared_types::messages::WorkerKind;
use shared_types::pool::{HEARTBEAT, Registry, WorkerInfo};
use shared_types::services::ServiceNames;
use thiserror::Error;

/// The line a process prints on stdout once all its ports are open.
pub const READY_LINE: &str = "ready";

/// Failures while finding or launching processes.
#[derive(Debug, Error)]
pub enum PipelineError {
    /// The binary is not next to `rpo`.
    #[error(
        "cannot find the {name} binary at {path} (build all binaries: cargo build --release --bins)"
    )]
    MissingBinary {
        /// Process name.
        name: String,
        /// Where it was looked for.
        path: String,
    },
    /// Spawning failed.
    #[error("cannot start {name}: {source}")]
    Spawn {
        /// Process name.
        name: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The process exited or stayed silent before it was ready.
    #[error("{name} did not become ready within {timeout:?} (see its log {log})")]
    NotReady {
        /// Process name.
        name: String,
        /// The deadline.
        timeout: Duration,
        /// Its log file.
        log: String,
    },
}

/// Processes this invocation started; stopped (SIGTERM, then SIGKILL after a grace period) on drop.
#[derive(Debug, Default)]
pub struct Launched {
    children: Vec<(String, Child)>,
    /// Where their logs are.
    pub log_dir: Option<PathBuf>,
}

impl Launched {
    /// Names of the processes this guard started.
    pub fn names(&self) -> Vec<&str> {
        self.children.iter().map(|(n, _)| n.as_str()).collect()
    }

    /// Tells the user on stderr what was started and where its logs are (nothing if nothing).
    pub fn report(&self) {
        if !self.children.is_empty() {
            eprintln!(
                "started {} (logs in {})",
                self.names().join(", "),
                self.log_dir
                    .as_ref()
                    .map_or("-".into(), |d| d.display().to_string())
            );
        }
    }

    /// Stops every process started here and waits for it.
    pub fn stop(&mut self) {
        for (_, child) in &mut self.children {
            // SAFETY: kill(2) with a pid we own; at worst it fails with ESRCH.
            unsafe {
                libc::kill(child.id() as i32, libc::SIGTERM);
            }
        }
        let deadline = Instant::now() + Duration::from_secs(5);
        for (name, child) in &mut self.children {
            loop {
                match child.try_wait() {
                    Ok(Some(_)) => break,
                    Ok(None) if Instant::now() < deadline => {
                        std::thread::sleep(Duration::from_millis(20))
                    }
                    _ => {
                        tracing::warn!("{name} did not stop on SIGTERM; killing it");
                        let _ = child.kill();
                        let _ = child.wait();
                        break;
                    }
                }
            }
        }
        self.children.clear();
    }
}

impl Drop for Launched {
    fn drop(&mut self) {
        self.stop();
    }
}

/// Directory holding the binaries (the one `rpo` runs from).
pub fn bin_dir() -> PathBuf {
    std::env::current_exe()
        .ok()
        .and_then(|p| p.parent().map(Path::to_path_buf))
        .unwrap_or_else(|| PathBuf::from("."))
}

/// Which of `processes` have an alive node under the prefix (cleaning dead nodes' resources).
pub fn running(names: &ServiceNames, processes: &[&str]) -> Vec<bool> {
    let (alive, cleaned) = scan_nodes::<ipc::Service>(&format!("{}/", names.prefix()));
    if cleaned > 0 {
        tracing::info!("removed stale resources of {cleaned} dead node(s)");
    }
    processes
        .iter()
        .map(|p| alive.iter().any(|a| a == &names.node_name(p)))
        .collect()
}

/// Starts every process of `processes` that is not already running under the prefix, with the
/// same configuration arguments, and waits until each prints its ready line.
pub fn ensure_running(
    names: &ServiceNames,
    config_args: &ConfigArgs,
    processes: &[&str],
    timeout: Duration,
) -> Result<Launched, PipelineError> {
    let mut launched = Launched::default();
    let up = running(names, processes);
    for (process, is_up) in processes.iter().zip(up) {
        if is_up {
            continue;
        }
        let log_dir = launched.log_dir.get_or_insert_with(|| {
            let d = std::env::temp_dir().join(format!("rpo-logs-{}", std::process::id()));
            let _ = std::fs::create_dir_all(&d);
            d
        });
        let child = spawn_ready(process, &[], process, config_args, log_dir, timeout)?;
        launched.children.push((process.to_string(), child));
    }
    Ok(launched)
}

/// Worker processes to keep running: `count` of `binary args…` recognised by their hellos'
/// kind and flavour.
#[derive(Debug, Clone, PartialEq)]
pub struct WorkerSpec {
    /// Binary next to `rpo`.
    pub binary: &'static str,
    /// Its arguments besides the configuration ones.
    pub args: Vec<String>,
    /// The kind its hellos announce.
    pub kind: WorkerKind,
    /// The flavour its hellos announce (`None`: any).
    pub flavour: Option<u32>,
    /// How many must be alive.
    pub count: usize,
}

/// The workers announcing themselves under the prefix (listens for two heartbeats).
pub fn census(
    node: &Node<ipc::Service>,
    names: &ServiceNames,
    limits: &PortLimits,
) -> Vec<WorkerInfo> {
    let Ok(mut registry) = Registry::open(node, names, limits, Duration::from_secs(5)) else {
        return Vec::new();
    };
    std::thread::sleep(HEARTBEAT * 2 + Duration::from_millis(50));
    let _ = registry.refresh();
    let mut all: Vec<WorkerInfo> = registry.alive(WorkerKind::Sampler).cloned().collect();
    all.extend(registry.alive(WorkerKind::Registration).cloned());
    all
}

/// Starts the workers of `specs` that are missing (beyond the ones alive) and adds them to
/// `launched`.
pub fn ensure_workers(
    node: &Node<ipc::Service>,
    names: &ServiceNames,
    limits: &PortLimits,
    config_args: &ConfigArgs,
    specs: &[WorkerSpec],
    timeout: Duration,
    launched: &mut Launched,
) -> Result<(), PipelineError> {
    let alive = census(node, names, limits);
    for spec in specs {
        let have = alive
            .iter()
            .filter(|w| w.kind == spec.kind && spec.flavour.is_none_or(|f| f == w.flavour))
            .count();
        for i in have..spec.count {
            let log_dir = launched.log_dir.get_or_insert_with(|| {
                let d = std::env::temp_dir().join(format!("rpo-logs-{}", std::process::id()));
                let _ = std::fs::create_dir_all(&d);
                d
            });
            let tag = spec.args.last().map_or(String::new(), |a| format!("-{a}"));
            let log_name = format!("{}{tag}-{i}", spec.binary);
            let child = spawn_ready(
                spec.binary,
                &spec.args,
                &log_name,
                config_args,
                log_dir,
                timeout,
            )?;
            launched.children.push((log_name, child));
        }
    }
    Ok(())
}

/// Has the child sent SIGTERM when the spawning thread ends, so a killed `rpo` (whose `Drop`
/// never runs) does not leave its launched processes behind.
#[cfg(target_os = "linux")]
fn stop_with_parent(command: &mut Command) {
    use std::os::unix::process::CommandExt;
    // SAFETY: prctl is async-signal-safe and touches no memory of the parent.
    unsafe {
        command.pre_exec(|| {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
}

#[cfg(not(target_os = "linux"))]
fn stop_with_parent(_command: &mut Command) {}

fn spawn_ready(
    process: &str,
    args: &[String],
    log_name: &str,
    config_args: &ConfigArgs,
    log_dir: &Path,
    timeout: Duration,
) -> Result<Child, PipelineError> {
    let path = bin_dir().join(process);
    if !path.exists() {
        return Err(PipelineError::MissingBinary {
            name: process.into(),
            path: path.display().to_string(),
        });
    }
    let log = log_dir.join(format!("{log_name}.log"));
    let log_file = std::fs::File::create(&log).map_err(|source| PipelineError::Spawn {
        name: process.into(),
        source,
    })?;
    let mut command = Command::new(&path);
    command
        .args(args)
        .args(config_args.to_args())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::from(log_file));
    stop_with_parent(&mut command);
    let mut child = command.spawn().map_err(|source| PipelineError::Spawn {
        name: process.into(),
        source,
    })?;
    let stdout = child.stdout.take();
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        if let Some(out) = stdout {
            for line in BufReader::new(out).lines() {
                let Ok(line) = line else { break };
                if line.trim() == READY_LINE {
                    let _ = tx.send(());
                }
            }
        }
    });
    match rx.recv_timeout(timeout) {
        Ok(()) => Ok(child),
        Err(_) => {
            let _ = child.kill();
            let _ = child.wait();
            Err(PipelineError::NotReady {
                name: process.into(),
                timeout,
                log: log.display().to_string(),
            })
        }
    }
}
