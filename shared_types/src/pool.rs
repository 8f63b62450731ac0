//! The worker-pool protocol (DESIGN §4).
//!
//! iceoryx2 does not load-balance, so every worker owns a job service named after its id
//! (`ServiceNames::sampler_jobs(id)`, `registration_jobs(id)`) and all workers of a kind publish
//! on one shared result service. A worker opens its job inbox first and then announces itself on
//! `workers/hello` with a [`WorkerHello`], repeated every [`HEARTBEAT`] as a heartbeat, and a
//! last one with `leaving = 1` when it stops cleanly. The dispatching side
//! ([`crate::pool::Registry`]) learns workers from those hellos, presumes a worker dead when its
//! process is gone or it has been silent too long, and re-sends its in-flight jobs elsewhere.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use iceoryx2::node::Node;
use iceoryx2::prelude::*;

use crate::clock::monotonic_ns;
use crate::ipc::{Inbox, IpcError, Outbox, PortLimits};
use crate::messages::{MsgHeader, WorkerHello, WorkerKind};
use crate::services::ServiceNames;

/// How often a worker repeats its hello.
pub const HEARTBEAT: Duration = Duration::from_millis(250);

/// A fresh worker id, unique on this machine (process id and clock).
pub fn new_worker_id() -> u64 {
    let pid = u64::from(std::process::id());
    (pid << 40) ^ (monotonic_ns() & 0xff_ffff_ffff)
}

/// Node name of a worker (so node listings show the pipeline's workers).
pub fn worker_node_name(names: &ServiceNames, kind: WorkerKind, worker_id: u64) -> String {
    let tag = match kind {
        WorkerKind::Sampler => "sampler",
        WorkerKind::Registration => "registration",
    };
    names.node_name(&format!("{tag}-{worker_id:016x}"))
}

/// The worker side: announces the worker and keeps its heartbeat.
pub struct WorkerAnnouncer<S: Service> {
    hello_tx: Outbox<S, WorkerHello, ()>,
    hello: WorkerHello,
    last: Option<Instant>,
}

impl<S: Service> WorkerAnnouncer<S> {
    /// Opens the hello service. Open the worker's job inbox before the first [`Self::beat`].
    pub fn open(
        node: &Node<S>,
        names: &ServiceNames,
        limits: &PortLimits,
        worker_id: u64,
        kind: WorkerKind,
        flavour: u32,
    ) -> Result<Self, IpcError> {
        Ok(WorkerAnnouncer {
            hello_tx: Outbox::fixed(node, &names.worker_hello(), limits)?,
            hello: WorkerHello {
                header: MsgHeader::new(worker_id, 0),
                worker_id,
                kind: kind as u32,
                flavour,
                pid: std::process::id(),
                leaving: 0,
            },
            last: None,
        })
    }

    /// The worker's id.
    pub fn id(&self) -> u64 {
        self.hello.worker_id
    }

    /// Sends the hello now.
    pub fn announce(&mut self) -> Result<(), IpcError> {
        self.hello.header.seq += 1;
        self.hello.header.stamp();
        self.hello_tx.send(self.hello)?;
        self.last = Some(Instant::now());
        Ok(())
    }

    /// Sends the hello if the last one is older than [`HEARTBEAT`]; call on every wake-up.
    pub fn beat(&mut self) -> Result<(), IpcError> {
        match self.last {
            Some(t) if t.elapsed() < HEARTBEAT => Ok(()),
            _ => self.announce(),
        }
    }

    /// Tells the dispatchers that this worker stops (best effort).
    pub fn leave(&mut self) {
        self.hello.leaving = 1;
        let _ = self.announce();
    }
}

/// Whether process `pid` still exists on this machine.
pub fn process_alive(pid: u32) -> bool {
    if pid == 0 {
        return false;
    }
    // SAFETY: kill with signal 0 only checks for existence and permission; it sends nothing.
    let r = unsafe { libc::kill(pid as libc::pid_t, 0) };
    r == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
}

/// What the dispatcher knows of one worker.
#[derive(Debug, Clone, PartialEq)]
pub struct WorkerInfo {
    /// Its id.
    pub id: u64,
    /// Its kind.
    pub kind: WorkerKind,
    /// Its flavour code.
    pub flavour: u32,
    /// Its process id.
    pub pid: u32,
    /// When its last hello arrived.
    pub last_seen: Instant,
}

/// A change in the pool seen by [`Registry::refresh`].
#[derive(Debug, Clone, PartialEq)]
pub enum PoolEvent {
    /// A worker announced itself for the first time.
    Joined(WorkerInfo),
    /// A worker left cleanly, died, or went silent.
    Gone(WorkerInfo, &'static str),
}

/// The dispatcher side: the set of live workers, learnt from their hellos.
pub struct Registry<S: Service> {
    hello_rx: Inbox<S, WorkerHello, ()>,
    workers: BTreeMap<u64, WorkerInfo>,
    gone: std::collections::BTreeSet<u64>,
    silence: Duration,
}

impl<S: Service> Registry<S> {
    /// Subscribes to the hellos; a worker silent for `silence` is presumed dead.
    pub fn open(
        node: &Node<S>,
        names: &ServiceNames,
        limits: &PortLimits,
        silence: Duration,
    ) -> Result<Self, IpcError> {
        // Hellos arrive every HEARTBEAT from every worker: buffer enough that a busy dispatcher
        // drops none that matter (a dropped heartbeat is harmless; the next one comes).
        let limits = PortLimits {
            subscriber_buffer: limits.subscriber_buffer.max(32),
            ..*limits
        };
        Ok(Registry {
            hello_rx: Inbox::fixed(node, &names.worker_hello(), &limits)?,
            workers: BTreeMap::new(),
            gone: Default::default(),
            silence: silence.max(HEARTBEAT * 2),
        })
    }

    /// The hello inbox's listener (attach it to a WaitSet to wake on joins).
    pub fn listener(&self) -> &iceoryx2::port::listener::Listener<S> {
        &self.hello_rx.listener
    }

    /// Reads pending hellos and checks liveness; returns what changed.
    pub fn refresh(&mut self) -> Result<Vec<PoolEvent>, IpcError> {
        let mut events = Vec::new();
        while let Some(sample) = self.hello_rx.try_receive()? {
            let hello = *sample;
            let Some(kind) = worker_kind(hello.kind) else {
                continue;
            };
            if self.gone.contains(&hello.worker_id) {
                continue;
            }
            if hello.leaving == 1 {
                if let Some(info) = self.workers.remove(&hello.worker_id) {
                    self.gone.insert(info.id);
                    events.push(PoolEvent::Gone(info, "left"));
                }
                continue;
            }
            let now = Instant::now();
            match self.workers.get_mut(&hello.worker_id) {
                Some(info) => info.last_seen = now,
                None => {
                    let info = WorkerInfo {
                        id: hello.worker_id,
                        kind,
                        flavour: hello.flavour,
                        pid: hello.pid,
                        last_seen: now,
                    };
                    self.workers.insert(info.id, info.clone());
                    events.push(PoolEvent::Joined(info));
                }
            }
        }
        let dead: Vec<(u64, &'static str)> = self
            .workers
            .values()
            .filter_map(|w| {
                if !process_alive(w.pid) {
                    Some((w.id, "process gone"))
                } else if w.last_seen.elapsed() > self.silence {
                    Some((w.id, "silent"))
                } else {
                    None
                }
            })
            .collect();
        for (id, why) in dead {
            if let Some(info) = self.workers.remove(&id) {
                self.gone.insert(id);
                events.push(PoolEvent::Gone(info, why));
            }
        }
        Ok(events)
    }

    /// Marks a worker dead (e.g. it missed a job deadline); its hellos are ignored from now on.
    pub fn evict(&mut self, id: u64) -> Option<WorkerInfo> {
        self.gone.insert(id);
        self.workers.remove(&id)
    }

    /// The live workers of `kind`.
    pub fn alive(&self, kind: WorkerKind) -> impl Iterator<Item = &WorkerInfo> {
        self.workers.values().filter(move |w| w.kind == kind)
    }

    /// One live worker by id.
    pub fn get(&self, id: u64) -> Option<&WorkerInfo> {
        self.workers.get(&id)
    }
}

fn worker_kind(code: u32) -> Option<WorkerKind> {
    match code {
        1 => Some(WorkerKind::Sampler),
        2 => Some(WorkerKind::Registration),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn prefix(tag: &str) -> String {
        format!("rpo_test_pool_{}_{}_{}", tag, std::process::id(), monotonic_ns())
    }

    #[test]
    fn hellos_join_and_leave() {
        let node = NodeBuilder::new().create::<local::Service>().unwrap();
        let names = ServiceNames::new(&prefix("join"));
        let limits = PortLimits::default();
        let mut registry =
            Registry::open(&node, &names, &limits, Duration::from_secs(5)).unwrap();
        let mut worker =
            WorkerAnnouncer::open(&node, &names, &limits, 42, WorkerKind::Sampler, 1).unwrap();
        worker.announce().unwrap();
        let events = registry.refresh().unwrap();
        assert!(matches!(&events[..], [PoolEvent::Joined(w)] if w.id == 42 && w.flavour == 1));
        assert_eq!(registry.alive(WorkerKind::Sampler).count(), 1);
        assert_eq!(registry.alive(WorkerKind::Registration).count(), 0);
        worker.announce().unwrap();
        assert!(registry.refresh().unwrap().is_empty(), "a heartbeat is no news");
        worker.leave();
        let events = registry.refresh().unwrap();
        assert!(matches!(&events[..], [PoolEvent::Gone(w, "left")] if w.id == 42));
        assert_eq!(registry.alive(WorkerKind::Sampler).count(), 0);
    }

    #[test]
    fn a_silent_or_vanished_worker_is_gone() {
        let node = NodeBuilder::new().create::<local::Service>().unwrap();
        let names = ServiceNames::new(&prefix("silent"));
        let limits = PortLimits::default();
        let mut registry =
            Registry::open(&node, &names, &limits, Duration::from_millis(10)).unwrap();
        let mut worker =
            WorkerAnnouncer::open(&node, &names, &limits, 7, WorkerKind::Registration, 0).unwrap();
        worker.announce().unwrap();
        assert_eq!(registry.refresh().unwrap().len(), 1);
        std::thread::sleep(HEARTBEAT * 2 + Duration::from_millis(50));
        let events = registry.refresh().unwrap();
        assert!(matches!(&events[..], [PoolEvent::Gone(w, "silent")] if w.id == 7));
        // Late heartbeats of an evicted worker do not bring it back.
        worker.announce().unwrap();
        assert!(registry.refresh().unwrap().is_empty());
        assert!(!process_alive(0));
        assert!(process_alive(std::process::id()));
    }
}
