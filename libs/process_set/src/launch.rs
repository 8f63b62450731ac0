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
    /// The process exited before it was ready.
    #[error("{name} exited before it was ready ({how}){last} (see its log {log})")]
    Exited {
        /// Process name.
        name: String,
        /// How it ended.
        how: String,
        /// The last line of its log, as `: <line>` (empty if none).
        last: String,
        /// Its log file.
        log: String,
    },
    /// The process stayed silent before it was ready.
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

/// Processes this invocation started; stopped (SIGTERM, then SIGKILL after a grace period) on
/// drop, or handed to a [`crate::supervisor::Supervisor`].
#[derive(Debug, Default)]
pub struct Launched {
    children: Vec<Managed>,
    /// Where their logs are (a private folder, removed again on a clean stop).
    pub log_dir: Option<PathBuf>,
}

/// One launched process: how to start it again, and the running child.
#[derive(Debug)]
pub struct Managed {
    /// Its log name (`planner`, `sampler-uniform-0`).
    pub name: String,
    /// Binary next to `rpo`.
    pub binary: String,
    /// Its arguments besides the configuration ones.
    pub args: Vec<String>,
    /// Its log file.
    pub log: PathBuf,
    /// The running process (`None` before the first start).
    pub child: Option<Child>,
}

impl Managed {
    /// A process not started yet: `binary args…`, logging to `<log_dir>/<name>.log`.
    pub fn new(binary: &str, args: &[String], name: &str, log_dir: &Path) -> Managed {
        Managed {
            name: name.to_string(),
            binary: binary.to_string(),
            args: args.to_vec(),
            log: log_dir.join(format!("{name}.log")),
            child: None,
        }
    }

    /// Sends SIGTERM and waits up to `grace`, then SIGKILL; the child is reaped either way.
    pub fn stop(&mut self) {
        stop_children(std::slice::from_mut(self), Duration::from_secs(5));
    }

    /// The running child's pid.
    pub fn pid(&self) -> Option<u32> {
        self.child.as_ref().map(Child::id)
    }
}

/// SIGTERM to every child, then SIGKILL to those still running after `grace`; all reaped.
/// True if every child was still running when asked to stop (none had died).
pub fn stop_children(children: &mut [Managed], grace: Duration) -> bool {
    let mut all_running = true;
    for m in children.iter_mut() {
        let running = m
            .child
            .as_mut()
            .is_some_and(|c| matches!(c.try_wait(), Ok(None)));
        match &m.child {
            Some(child) if running => {
                // SAFETY: kill(2) on our own unreaped child (its pid cannot have been reused).
                unsafe {
                    libc::kill(child.id() as i32, libc::SIGTERM);
                }
            }
            _ => all_running = false,
        }
    }
    let deadline = Instant::now() + grace;
    for m in children.iter_mut() {
        let Some(child) = &mut m.child else { continue };
        loop {
            match child.try_wait() {
                Ok(Some(_)) => break,
                Ok(None) if Instant::now() < deadline => {
                    std::thread::sleep(Duration::from_millis(20))
                }
                _ => {
                    tracing::warn!("{} did not stop on SIGTERM; killing it", m.name);
                    let _ = child.kill();
                    let _ = child.wait();
                    break;
                }
            }
        }
        m.child = None;
    }
    all_running
}

impl Launched {
    /// Names of the processes this guard started.
    pub fn names(&self) -> Vec<&str> {
        self.children.iter().map(|m| m.name.as_str()).collect()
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

    /// Stops every process started here and waits for it; the log folder is removed when
    /// every process was still running (kept, to be read, when one had died).
    pub fn stop(&mut self) {
        let clean = stop_children(&mut self.children, Duration::from_secs(5));
        self.children.clear();
        if clean && let Some(d) = self.log_dir.take() {
            let _ = std::fs::remove_dir_all(d);
        }
    }

    /// Hands the children and the log folder over (to a supervisor); nothing is stopped.
    pub fn into_managed(mut self) -> (Vec<Managed>, Option<PathBuf>) {
        (std::mem::take(&mut self.children), self.log_dir.take())
    }

    fn log_dir(&mut self) -> Result<PathBuf, PipelineError> {
        if let Some(d) = &self.log_dir {
            return Ok(d.clone());
        }
        let d = log_dir()?;
        self.log_dir = Some(d.clone());
        Ok(d)
    }
}

impl Drop for Launched {
    fn drop(&mut self) {
        self.stop();
    }
}

/// A fresh private folder for launch logs: `rpo-logs-<pid>-<n>` under the temporary directory,
/// created with mode 0700 by one `mkdir` (which fails on anything already there, a planted
/// symlink included, so another name is tried).
pub fn log_dir() -> Result<PathBuf, PipelineError> {
    use std::os::unix::fs::DirBuilderExt;
    let base = std::env::temp_dir();
    let mut last = None;
    for attempt in 0..64u64 {
        let tag = shared_types::clock::monotonic_ns() ^ (attempt << 48);
        let d = base.join(format!("rpo-logs-{}-{tag:x}", std::process::id()));
        match std::fs::DirBuilder::new().mode(0o700).create(&d) {
            Ok(()) => return Ok(d),
            Err(e) => last = Some(e),
        }
    }
    Err(PipelineError::Spawn {
        name: "log folder".into(),
        source: last.unwrap_or_else(|| std::io::Error::other("no name left")),
    })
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
        let log_dir = launched.log_dir()?;
        let mut managed = Managed::new(process, &[], process, &log_dir);
        managed.child = Some(spawn_managed(&managed, config_args, timeout)?);
        launched.children.push(managed);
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
            let log_dir = launched.log_dir()?;
            let tag = spec.args.last().map_or(String::new(), |a| format!("-{a}"));
            let log_name = format!("{}{tag}-{i}", spec.binary);
            let mut managed = Managed::new(spec.binary, &spec.args, &log_name, &log_dir);
            managed.child = Some(spawn_managed(&managed, config_args, timeout)?);
            launched.children.push(managed);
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

/// Starts `managed` (appending to its log) and waits until it prints its ready line.
pub fn spawn_managed(
    managed: &Managed,
    config_args: &ConfigArgs,
    timeout: Duration,
) -> Result<Child, PipelineError> {
    let mut starting = Starting::begin(managed, config_args, timeout)?;
    loop {
        if let Some(done) = starting.poll(Duration::from_millis(50)) {
            return done;
        }
    }
}

/// A process started and not yet ready: [`Starting::poll`] until it prints its ready line,
/// exits, or outlives its readiness deadline. Lets a supervisor go on watching the others while
/// one restarts.
pub struct Starting {
    child: Option<Child>,
    ready: mpsc::Receiver<()>,
    deadline: Instant,
    timeout: Duration,
    name: String,
    log: PathBuf,
}

impl Starting {
    /// Spawns `managed` (appending to its log); a thread reads its stdout for the ready line.
    pub fn begin(
        managed: &Managed,
        config_args: &ConfigArgs,
        timeout: Duration,
    ) -> Result<Starting, PipelineError> {
        let process = managed.binary.as_str();
        let path = bin_dir().join(process);
        if !path.exists() {
            return Err(PipelineError::MissingBinary {
                name: process.into(),
                path: path.display().to_string(),
            });
        }
        let log = &managed.log;
        let log_file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(log)
            .map_err(|source| PipelineError::Spawn {
                name: process.into(),
                source,
            })?;
        let mut command = Command::new(&path);
        command
            .args(&managed.args)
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
        let (tx, ready) = mpsc::channel();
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
        Ok(Starting {
            child: Some(child),
            ready,
            deadline: Instant::now() + timeout,
            timeout,
            name: process.into(),
            log: log.clone(),
        })
    }

    /// Waits up to `wait` for the ready line: `Some(Ok(child))` once it came, `Some(Err(_))`
    /// once the process exited first (a worker whose model file is missing stops at start with
    /// one line and exit code 2; its last log line is in the error) or its deadline passed (it
    /// is then killed), `None` while it is still starting. Call it again after `Some` and it
    /// answers `None`.
    pub fn poll(&mut self, wait: Duration) -> Option<Result<Child, PipelineError>> {
        let mut child = self.child.take()?;
        match self.ready.recv_timeout(wait) {
            Ok(()) => return Some(Ok(child)),
            // Its stdout closed: it is exiting (or never prints the line); no busy wait.
            Err(mpsc::RecvTimeoutError::Disconnected) => std::thread::sleep(wait),
            Err(mpsc::RecvTimeoutError::Timeout) => {}
        }
        if let Ok(Some(status)) = child.try_wait() {
            let last = std::fs::read_to_string(&self.log)
                .ok()
                .and_then(|t| {
                    t.lines()
                        .rev()
                        .find(|l| !l.trim().is_empty())
                        .map(str::to_string)
                })
                .map_or(String::new(), |l| format!(": {}", l.trim()));
            return Some(Err(PipelineError::Exited {
                name: self.name.clone(),
                how: describe(status),
                last,
                log: self.log.display().to_string(),
            }));
        }
        if Instant::now() >= self.deadline || shared_types::stop::requested() {
            let _ = child.kill();
            let _ = child.wait();
            return Some(Err(PipelineError::NotReady {
                name: self.name.clone(),
                timeout: self.timeout,
                log: self.log.display().to_string(),
            }));
        }
        self.child = Some(child);
        None
    }
}

impl Drop for Starting {
    fn drop(&mut self) {
        // A start given up half-way leaves no process behind.
        if let Some(child) = &mut self.child {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// How a process ended, as a person reads it (`exit code 2`, `killed by signal 9`).
pub fn describe(status: std::process::ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (status.code(), status.signal()) {
        (Some(c), _) => format!("exit code {c}"),
        (_, Some(s)) => format!("killed by signal {s}"),
        _ => "ended".into(),
    }
}
