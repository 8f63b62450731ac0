//! Supervision of the process set a command launched (`rpo eval`, `rpo demo`), in the manner of
//! a launch system's restart policy: a thread reaps every child it launched (`try_wait`, so an
//! exited process is seen within [`POLL`] and never lingers as a zombie), watches the core
//! processes it did not launch through iceoryx2's node listing, kills a worker whose heartbeat
//! stopped (a hung worker), and restarts what died after a back-off. A process that keeps dying
//! is a crash loop: the supervisor gives up on it and the run stops with one line.
//!
//! The command asks [`Supervisor::liveness`] on every wake-up of its waits, so a wait on a dead
//! core process ends at once; it then waits for [`Supervisor::await_healthy`] and retries the
//! problem once (`docs/architecture.md` §4).

use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime};

use iceoryx2::prelude::ipc;
use shared_types::cli::ConfigArgs;
use shared_types::ipc::{create_node, scan_nodes};
use shared_types::pool::{Departure, PoolEvent, Registry};
use shared_types::services::ServiceNames;

use crate::launch::{Launched, Managed, Starting, describe};

/// How often the supervisor reaps its children.
pub const POLL: Duration = Duration::from_millis(100);
/// How often it lists iceoryx2's nodes for the core processes it did not launch.
pub const NODE_SCAN: Duration = Duration::from_millis(250);
/// The first restart's delay; each restart within [`CRASH_WINDOW`] doubles it.
pub const BACKOFF: Duration = Duration::from_millis(250);
/// The longest restart delay.
pub const MAX_BACKOFF: Duration = Duration::from_secs(8);
/// Restarts of one process within this window that make a crash loop ([`CRASH_LOOP`]).
pub const CRASH_WINDOW: Duration = Duration::from_secs(60);
/// Deaths of one process within [`CRASH_WINDOW`] after which it is not restarted again.
pub const CRASH_LOOP: usize = 5;

/// How long a core process someone else launched may take to come back after it died.
pub const EXTERNAL_RETURN: Duration = Duration::from_secs(30);

/// The processes whose death interrupts a problem (workers' deaths are the pool's business).
pub const CORE: [&str; 3] = ["simulator", "camera", "planner"];

/// One death the supervisor noticed.
#[derive(Debug, Clone, PartialEq)]
pub struct Death {
    /// Which process (its log name).
    pub name: String,
    /// How it ended, e.g. `killed by signal 9`, `exit code 2`, `its node is gone`.
    pub how: String,
    /// Whether it is a core process.
    pub core: bool,
    /// When it was noticed (wall clock, for comparing with the time of a kill).
    pub noticed: SystemTime,
}

impl std::fmt::Display for Death {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} died ({})", self.name, self.how)
    }
}

#[derive(Debug, Default)]
struct State {
    /// Every death noticed, in order.
    deaths: Vec<Death>,
    /// Core deaths so far.
    core_deaths: usize,
    /// Core deaths when the current problem began.
    problem_start: usize,
    /// Processes waiting for their restart.
    restarting: usize,
    /// Why supervision gave up (a crash loop).
    fatal: Option<String>,
}

/// A handle the clients' waits ask on every wake-up: `Some(why)` once a core process died since
/// the current problem began.
pub type Liveness = Arc<dyn Fn() -> Option<String> + Send + Sync>;

/// The supervising thread and what it reports.
pub struct Supervisor {
    state: Arc<Mutex<State>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

/// What the supervisor is given to watch.
pub struct SupervisorSpec {
    /// The pipeline's names.
    pub names: ServiceNames,
    /// Configuration arguments restarted processes get.
    pub config_args: ConfigArgs,
    /// The pipeline's port limits (the hello service is opened with them).
    pub limits: shared_types::ipc::PortLimits,
    /// A launched worker silent this long is taken for hung and replaced.
    pub worker_timeout: Duration,
    /// Readiness deadline of a restarted process.
    pub ready_timeout: Duration,
}

fn lock(state: &Mutex<State>) -> MutexGuard<'_, State> {
    state.lock().unwrap_or_else(|e| e.into_inner())
}

impl Supervisor {
    /// Starts supervising the processes `launched` started (taken over from it) and the core
    /// processes already running under the prefix.
    pub fn start(launched: Launched, spec: SupervisorSpec) -> Supervisor {
        let state = Arc::new(Mutex::new(State::default()));
        let stop = Arc::new(AtomicBool::new(false));
        let (children, log_dir) = launched.into_managed();
        let mut watcher = Watcher {
            state: state.clone(),
            stop: stop.clone(),
            external: CORE
                .iter()
                .filter(|c| !children.iter().any(|m| m.name == **c))
                .map(|c| c.to_string())
                .collect(),
            awaiting: Vec::new(),
            children: children.into_iter().map(Slot::new).collect(),
            log_dir,
            spec,
            last_scan: None,
        };
        let thread = std::thread::Builder::new()
            .name("supervisor".into())
            .spawn(move || watcher.run())
            .ok();
        Supervisor {
            state,
            stop,
            thread,
        }
    }

    /// The check the clients' waits run: a core process died since [`Supervisor::begin_problem`].
    pub fn liveness(&self) -> Liveness {
        let state = self.state.clone();
        Arc::new(move || {
            let s = lock(&state);
            (s.core_deaths > s.problem_start).then(|| {
                s.deaths
                    .iter()
                    .rev()
                    .find(|d| d.core)
                    .map_or("a core process died".into(), |d| d.to_string())
            })
        })
    }

    /// A problem begins: deaths before now no longer interrupt it.
    pub fn begin_problem(&self) {
        let mut s = lock(&self.state);
        s.problem_start = s.core_deaths;
    }

    /// The core death that interrupted the current problem, if one did.
    pub fn interrupted(&self) -> Option<Death> {
        let s = lock(&self.state);
        (s.core_deaths > s.problem_start)
            .then(|| s.deaths.iter().rev().find(|d| d.core).cloned())
            .flatten()
    }

    /// Every death noticed so far.
    pub fn deaths(&self) -> Vec<Death> {
        lock(&self.state).deaths.clone()
    }

    /// Waits until no restart is pending (at most `timeout`); why not, if supervision gave up,
    /// the set did not recover in time or a stop arrived.
    pub fn await_healthy(&self, timeout: Duration) -> Result<(), Unhealthy> {
        let deadline = Instant::now() + timeout;
        loop {
            {
                let s = lock(&self.state);
                if let Some(f) = &s.fatal {
                    return Err(Unhealthy::CrashLoop(f.clone()));
                }
                if s.restarting == 0 {
                    return Ok(());
                }
            }
            if Instant::now() >= deadline {
                return Err(Unhealthy::NotRecovered { timeout });
            }
            shared_types::stop::sleep(POLL / 2)?;
        }
    }
}

/// Why the process set cannot run the next problem.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Unhealthy {
    /// A process kept dying: supervision gave up on it (the supervisor's one line).
    #[error("{0}")]
    CrashLoop(String),
    /// A restart did not finish in time.
    #[error("the process set did not recover within {:.0} s", timeout.as_secs_f64())]
    NotRecovered {
        /// How long it was given.
        timeout: Duration,
    },
    /// The driver was asked to stop.
    #[error(transparent)]
    Stopped(#[from] shared_types::stop::Stopped),
}

/// How long a problem waits for the process set to recover from a death before it starts.
pub const RECOVERY: Duration = Duration::from_secs(90);

impl Supervisor {
    /// Runs one problem (`run`) under supervision: when a core process dies during it, the
    /// problem is run once more after the set recovered, and if that is cut short too, its
    /// result is `failed(reason)`. `Err` with a one-line reason when the set cannot recover (a
    /// crash loop): the run must stop.
    pub fn run_problem<R>(
        &self,
        id: &str,
        mut run: impl FnMut() -> R,
        failed: impl FnOnce(String) -> R,
    ) -> Result<R, Unhealthy> {
        let mut first: Option<Death> = None;
        loop {
            self.await_healthy(RECOVERY)?;
            self.begin_problem();
            let result = run();
            let Some(death) = self.interrupted() else {
                return Ok(result);
            };
            match first {
                None => {
                    eprintln!("problem {id}: interrupted: {death}; running it once more");
                    first = Some(death);
                }
                Some(before) => {
                    return Ok(failed(format!(
                        "interrupted twice: {before}, then {death} (retried once)"
                    )));
                }
            }
        }
    }

    /// One line on the deaths of the run, if there were any.
    pub fn summary(&self) -> Option<String> {
        let deaths = self.deaths();
        (!deaths.is_empty()).then(|| {
            let list: Vec<String> = deaths.iter().map(Death::to_string).collect();
            format!(
                "supervisor: {} death(s) during the run: {}",
                deaths.len(),
                list.join(", ")
            )
        })
    }
}

impl Drop for Supervisor {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// One launched process under supervision.
struct Slot {
    managed: Managed,
    deaths: VecDeque<Instant>,
    restart_at: Option<Instant>,
    /// Its restart, started and not yet ready (the watcher goes on watching the others).
    starting: Option<Starting>,
    given_up: bool,
}

impl Slot {
    fn new(managed: Managed) -> Slot {
        Slot {
            managed,
            deaths: VecDeque::new(),
            restart_at: None,
            starting: None,
            given_up: false,
        }
    }
}

/// The supervising thread's own state.
struct Watcher {
    state: Arc<Mutex<State>>,
    stop: Arc<AtomicBool>,
    children: Vec<Slot>,
    external: Vec<String>,
    awaiting: Vec<(String, Instant)>,
    log_dir: Option<PathBuf>,
    spec: SupervisorSpec,
    last_scan: Option<Instant>,
}

impl Watcher {
    fn run(&mut self) {
        // Its own node for the worker census (hung workers stop their heartbeats).
        let node = create_node::<ipc::Service>(
            &self
                .spec
                .names
                .node_name(&format!("rpo-supervisor-{}", std::process::id())),
        )
        .ok();
        let mut registry = node.as_ref().and_then(|n| {
            Registry::open(
                n,
                &self.spec.names,
                &self.spec.limits,
                self.spec.worker_timeout,
            )
            .ok()
        });
        while !self.stop.load(Ordering::Relaxed) {
            self.reap();
            if let Some(r) = registry.as_mut() {
                self.replace_hung(r);
            }
            self.scan_external();
            self.restart_due();
            self.poll_starting();
            std::thread::sleep(POLL);
        }
        let mut children: Vec<Managed> = self.children.drain(..).map(|s| s.managed).collect();
        let clean = crate::launch::stop_children(&mut children, Duration::from_secs(5))
            && lock(&self.state).deaths.is_empty();
        if let Some(d) = self.log_dir.take() {
            if clean {
                let _ = std::fs::remove_dir_all(d);
            } else {
                eprintln!("logs of the launched processes kept in {}", d.display());
            }
        }
    }

    fn record(&self, name: &str, how: String, core: bool) {
        let death = Death {
            name: name.to_string(),
            how,
            core,
            noticed: SystemTime::now(),
        };
        let at = death
            .noticed
            .duration_since(SystemTime::UNIX_EPOCH)
            .unwrap_or_default()
            .as_secs_f64();
        eprintln!("supervisor: {death}, noticed at unix time {at:.3}");
        let mut s = lock(&self.state);
        if core {
            s.core_deaths += 1;
        }
        s.deaths.push(death);
    }

    /// Reaps exited children and schedules their restart (or gives up on a crash loop).
    fn reap(&mut self) {
        let mut died = Vec::new();
        for (i, slot) in self.children.iter_mut().enumerate() {
            if slot.restart_at.is_some() || slot.starting.is_some() || slot.given_up {
                continue;
            }
            if let Some(child) = &mut slot.managed.child
                && let Ok(Some(status)) = child.try_wait()
            {
                died.push((i, describe(status)));
            }
        }
        for (i, how) in died {
            let name = self.children[i].managed.name.clone();
            let core = CORE.contains(&name.as_str());
            self.record(&name, how.clone(), core);
            self.schedule(i, &how);
        }
    }

    fn schedule(&mut self, i: usize, how: &str) {
        let slot = &mut self.children[i];
        let now = Instant::now();
        slot.deaths.push_back(now);
        while slot
            .deaths
            .front()
            .is_some_and(|t| now.duration_since(*t) > CRASH_WINDOW)
        {
            slot.deaths.pop_front();
        }
        let mut s = lock(&self.state);
        if slot.deaths.len() >= CRASH_LOOP {
            slot.given_up = true;
            let log = self.log_dir.as_ref().map_or(String::new(), |d| {
                format!(
                    "; see {}",
                    d.join(format!("{}.log", slot.managed.name)).display()
                )
            });
            s.fatal.get_or_insert(format!(
                "{} is in a crash loop: it died {} times within {:.0} s (last: {how}){log}",
                slot.managed.name,
                slot.deaths.len(),
                CRASH_WINDOW.as_secs_f64()
            ));
            return;
        }
        let backoff = BACKOFF
            .saturating_mul(1 << (slot.deaths.len() - 1).min(6))
            .min(MAX_BACKOFF);
        slot.restart_at = Some(now + backoff);
        s.restarting += 1;
    }

    /// Starts the restarts that are due; they are watched for readiness by
    /// [`Watcher::poll_starting`], so a death elsewhere during a slow start is still noticed
    /// within [`POLL`].
    fn restart_due(&mut self) {
        let now = Instant::now();
        for i in 0..self.children.len() {
            let due = self.children[i].restart_at.is_some_and(|t| t <= now);
            if !due || self.stop.load(Ordering::Relaxed) {
                continue;
            }
            let result = Starting::begin(
                &self.children[i].managed,
                &self.spec.config_args,
                self.spec.ready_timeout,
            );
            let slot = &mut self.children[i];
            slot.restart_at = None;
            match result {
                Ok(starting) => slot.starting = Some(starting),
                Err(e) => self.restart_failed(i, &e.to_string()),
            }
        }
    }

    /// Takes the restarts that became ready (or failed) since the last look.
    fn poll_starting(&mut self) {
        for i in 0..self.children.len() {
            let slot = &mut self.children[i];
            let Some(done) = slot.starting.as_mut().and_then(|s| s.poll(Duration::ZERO)) else {
                continue;
            };
            slot.starting = None;
            match done {
                Ok(child) => {
                    eprintln!(
                        "supervisor: {} restarted (pid {})",
                        slot.managed.name,
                        child.id()
                    );
                    slot.managed.child = Some(child);
                    lock(&self.state).restarting -= 1;
                }
                Err(e) => self.restart_failed(i, &e.to_string()),
            }
        }
    }

    fn restart_failed(&mut self, i: usize, why: &str) {
        let name = self.children[i].managed.name.clone();
        lock(&self.state).restarting -= 1;
        self.record(
            &name,
            format!("restart failed: {why}"),
            CORE.contains(&name.as_str()),
        );
        self.schedule(i, "its restart failed");
    }

    /// Kills a launched worker whose heartbeat stopped (it hangs); its restart follows.
    fn replace_hung(&mut self, registry: &mut Registry<ipc::Service>) {
        let Ok(events) = registry.refresh() else {
            return;
        };
        for e in events {
            if let PoolEvent::Gone(w, Departure::Silent) = e
                && let Some(slot) = self.children.iter_mut().find(|s| {
                    s.restart_at.is_none() && s.starting.is_none() && s.managed.pid() == Some(w.pid)
                })
                && let Some(child) = &mut slot.managed.child
            {
                eprintln!(
                    "supervisor: {} (pid {}) stopped its heartbeat; replacing it",
                    slot.managed.name, w.pid
                );
                let _ = child.kill();
            }
        }
    }

    /// Notices the death of core processes someone else launched (their node is no longer
    /// alive) and waits for their launcher to bring them back (each launcher restarts its own
    /// children, so two never start the same process); one not back within
    /// [`EXTERNAL_RETURN`] stops the run.
    fn scan_external(&mut self) {
        if (self.external.is_empty() && self.awaiting.is_empty())
            || self.last_scan.is_some_and(|t| t.elapsed() < NODE_SCAN)
        {
            return;
        }
        self.last_scan = Some(Instant::now());
        let names = &self.spec.names;
        let (alive, _) = scan_nodes::<ipc::Service>(&format!("{}/", names.prefix()));
        let is_alive = |p: &str| alive.iter().any(|a| *a == names.node_name(p));
        let gone: Vec<String> = self
            .external
            .iter()
            .filter(|p| !is_alive(p))
            .cloned()
            .collect();
        let back: Vec<String> = self
            .awaiting
            .iter()
            .filter(|(p, _)| is_alive(p))
            .map(|(p, _)| p.clone())
            .collect();
        for name in gone {
            self.external.retain(|p| *p != name);
            self.record(&name, "its node is gone".into(), true);
            self.awaiting.push((name, Instant::now()));
            lock(&self.state).restarting += 1;
        }
        for name in back {
            self.awaiting.retain(|(p, _)| *p != name);
            eprintln!("supervisor: {name} is back");
            self.external.push(name);
            lock(&self.state).restarting -= 1;
        }
        if let Some((name, _)) = self
            .awaiting
            .iter()
            .find(|(_, t)| t.elapsed() > EXTERNAL_RETURN)
        {
            let mut s = lock(&self.state);
            s.fatal.get_or_insert(format!(
                "{name} (not launched by this command) died and was not restarted within {:.0} s",
                EXTERNAL_RETURN.as_secs_f64()
            ));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A watcher of one launched planner that has not been started (nothing is spawned).
    fn watcher() -> Watcher {
        let config = shared_types::config::Config::default_config();
        let dir = std::env::temp_dir();
        Watcher {
            state: Arc::new(Mutex::new(State::default())),
            stop: Arc::new(AtomicBool::new(false)),
            children: vec![Slot::new(Managed::new("planner", &[], "planner", &dir))],
            external: Vec::new(),
            awaiting: Vec::new(),
            log_dir: None,
            spec: SupervisorSpec {
                names: ServiceNames::new("rpo-test-crash-loop"),
                config_args: ConfigArgs::default(),
                limits: config.port_limits(),
                worker_timeout: Duration::from_secs(3),
                ready_timeout: Duration::from_secs(5),
            },
            last_scan: None,
        }
    }

    #[test]
    fn five_deaths_within_a_minute_are_a_crash_loop_that_stops_the_run() {
        let mut w = watcher();
        let mut delays = Vec::new();
        for deaths in 1..CRASH_LOOP {
            w.schedule(0, "exit code 1");
            let due = w.children[0].restart_at.take();
            let due = due.unwrap_or_else(|| panic!("death {deaths}: no restart scheduled"));
            delays.push(due.saturating_duration_since(Instant::now()));
            // What a restart does once it is due.
            lock(&w.state).restarting -= 1;
            assert!(
                lock(&w.state).fatal.is_none(),
                "{deaths} deaths are no crash loop"
            );
        }
        assert!(
            delays.windows(2).all(|d| d[1] > d[0]),
            "the back-off grows: {delays:?}"
        );
        w.schedule(0, "exit code 1");
        assert!(w.children[0].given_up);
        assert!(w.children[0].restart_at.is_none(), "no sixth start");
        let supervisor = Supervisor {
            state: w.state.clone(),
            stop: w.stop.clone(),
            thread: None,
        };
        let line = supervisor
            .await_healthy(Duration::from_secs(1))
            .unwrap_err();
        let text = line.to_string();
        assert!(
            text.contains("planner is in a crash loop: it died 5 times within 60 s"),
            "{text}"
        );
        // The run stops: no further problem is run.
        let ran = std::cell::Cell::new(false);
        let r = supervisor.run_problem("p", || ran.set(true), |_| ());
        assert_eq!(r, Err(line));
        assert!(!ran.get());
    }
}
