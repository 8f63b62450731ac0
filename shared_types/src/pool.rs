//! The worker-pool protocol (`docs/architecture.md` §4).
//!
//! iceoryx2 does not load-balance, so every worker owns a job service named after its id
//! (`ServiceNames::sampler_jobs(id)`, `registration_jobs(id)`) and all workers of a kind publish
//! on one shared result service. A worker opens its job inbox first and then announces itself on
//! `workers/hello` with a [`WorkerHello`], repeated every [`HEARTBEAT`] as a heartbeat, and a
//! last one with `leaving = 1` when it stops cleanly. The dispatching side
//! ([`crate::pool::Registry`]) learns workers from those hellos, presumes a worker dead when its
//! process is gone or it has been silent too long, and re-sends its in-flight jobs elsewhere.

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::fmt::Debug;
use std::time::{Duration, Instant};

use iceoryx2::node::Node;
use iceoryx2::prelude::*;

use iceoryx2::identifiers::UniqueNodeId;

use crate::clock::monotonic_ns;
use crate::ipc::{Inbox, IpcError, Outbox, PortLimits};
use crate::messages::{
    MsgHeader, RegisterRequestHeader, SampleRequestHeader, WorkerHello, WorkerKind,
};
use crate::services::ServiceNames;
use crate::throttle::Throttle;

/// Port limits of a pool's job and result services: one subscriber each side in practice, but
/// deep buffers, because the dispatcher sends bursts (a batch of masks to register) and reads
/// results only between feasibility checks; a shallow buffer would drop (overwrite) them.
/// Workers and dispatchers must both open the pool services with these.
pub fn pool_limits(base: &PortLimits) -> PortLimits {
    PortLimits {
        max_subscribers: 2,
        subscriber_buffer: base.subscriber_buffer.max(256),
        ..*base
    }
}

/// How often a worker repeats its hello.
pub const HEARTBEAT: Duration = Duration::from_millis(250);

/// Hellos buffered per possible worker on the hello service: a dispatcher busy for a second
/// still finds every worker's latest heartbeats (four a second each) in its buffer.
pub const HELLOS_PER_WORKER: usize = 8;

/// Port limits of the hello service: every worker publishes on it, so its buffer is sized to
/// the publisher limit (the most workers there can be), not to one channel's default, so the
/// heartbeats of many workers do not overwrite each other. Workers and dispatchers both open it
/// through [`WorkerAnnouncer::open`] and [`Registry::open`], which apply these.
pub fn hello_limits(base: &PortLimits) -> PortLimits {
    PortLimits {
        subscriber_buffer: base
            .subscriber_buffer
            .max(base.max_publishers.saturating_mul(HELLOS_PER_WORKER)),
        ..*base
    }
}

/// How often [`Registry::refresh`] lists iceoryx2's nodes to find workers whose process died.
pub const NODE_SCAN: Duration = Duration::from_millis(200);

/// Most hello-reading time one [`Registry::refresh`] takes, so a flood of hellos cannot keep
/// the dispatcher from its deadlines; what is left is read on the next call.
pub const REFRESH_SLICE: Duration = Duration::from_millis(10);

/// Departed worker ids remembered (their late hellos are ignored); older ones are forgotten, so
/// a long run with many worker restarts keeps a bounded list.
pub const DEPARTED_KEPT: usize = 1024;

/// Times a job is sent at most when `planner.job_attempts` does not say otherwise.
pub const DEFAULT_JOB_ATTEMPTS: u32 = 2;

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

/// The time a worker sits idle while a job is on its way to it: from when the job was sent, or
/// when the worker was free again (its last reply sent), whichever is later, until it took the
/// job. A job already waiting when the worker became free costs only the taking; a job sent to
/// an idle worker costs its whole hop. Workers report it with each reply, so the planner can
/// tell the job's way out on its critical path from the part that overlapped the worker's work.
#[derive(Debug, Clone, Copy)]
pub struct IdleClock {
    free_since_ns: u64,
}

impl Default for IdleClock {
    fn default() -> Self {
        IdleClock::new()
    }
}

impl IdleClock {
    /// A worker free from now on.
    pub fn new() -> Self {
        IdleClock {
            free_since_ns: monotonic_ns(),
        }
    }

    /// The idle time behind a job sent at `job_sent_ns` and taken now.
    pub fn took(&self, job_sent_ns: u64) -> u64 {
        self.took_at(job_sent_ns, monotonic_ns())
    }

    fn took_at(&self, job_sent_ns: u64, now_ns: u64) -> u64 {
        now_ns.saturating_sub(job_sent_ns.max(self.free_since_ns))
    }

    /// The worker sent its reply and is free again.
    pub fn replied(&mut self) {
        self.free_since_ns = monotonic_ns();
    }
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
            hello_tx: Outbox::fixed(node, &names.worker_hello(), &hello_limits(limits))?,
            hello: WorkerHello::new(
                MsgHeader::new(worker_id, 0),
                worker_id,
                kind,
                flavour,
                std::process::id(),
            ),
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
        self.hello.set_leaving(true);
        let _ = self.announce();
    }
}

/// Whether process `pid` still runs on this machine. A zombie (exited, not yet reaped by its
/// parent) does not: `kill(pid, 0)` alone counts it as alive.
pub fn process_alive(pid: u32) -> bool {
    if pid == 0 {
        return false;
    }
    // SAFETY: kill with signal 0 only checks for existence and permission; it sends nothing.
    let r = unsafe { libc::kill(pid as libc::pid_t, 0) };
    let exists = r == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM);
    exists && !is_zombie(pid)
}

/// Whether `pid` is a zombie, from `/proc/<pid>/stat` (its state follows the parenthesised
/// command name); false where there is no such file.
fn is_zombie(pid: u32) -> bool {
    let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
        return false;
    };
    stat.rsplit_once(')')
        .and_then(|(_, rest)| rest.split_whitespace().next())
        .is_some_and(|state| state == "Z" || state == "X")
}

/// The alive iceoryx2 nodes of service kind `S` and the process owning each: iceoryx2 holds a
/// lock on each node's monitor for its process's lifetime, so a killed (or zombie) process's
/// nodes show as dead however the process ended.
pub fn alive_nodes<S: Service>() -> BTreeMap<UniqueNodeId, u32> {
    let mut nodes = BTreeMap::new();
    crate::peer::for_each_alive_node::<S>(|id, pid, _| {
        nodes.insert(*id, pid);
    });
    nodes
}

/// The process ids owning an alive iceoryx2 node of service kind `S` (see [`alive_nodes`]).
pub fn processes_with_alive_nodes<S: Service>() -> BTreeSet<u32> {
    alive_nodes::<S>().into_values().collect()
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
    /// The iceoryx2 node its first hello came from: only that node speaks for it.
    pub node: UniqueNodeId,
    /// When its last hello arrived.
    pub last_seen: Instant,
}

/// A change in the pool seen by [`Registry::refresh`].
#[derive(Debug, Clone, PartialEq)]
pub enum PoolEvent {
    /// A worker announced itself for the first time.
    Joined(WorkerInfo),
    /// A worker left cleanly, died, or went silent.
    Gone(WorkerInfo, Departure),
}

/// Why a worker left the pool.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Departure {
    /// It said goodbye (clean shutdown): nothing of it is left to clean up.
    Left,
    /// Its process is gone: its iceoryx2 resources are stale.
    ProcessGone,
    /// Its heartbeat stopped; its next hello brings it back.
    Silent,
}

impl Departure {
    /// Whether the worker may have left stale iceoryx2 resources behind.
    pub fn needs_cleanup(self) -> bool {
        self != Departure::Left
    }
}

impl std::fmt::Display for Departure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Departure::Left => "left",
            Departure::ProcessGone => "process gone",
            Departure::Silent => "silent",
        })
    }
}

/// The dispatcher side: the set of live workers, learnt from their hellos.
pub struct Registry<S: Service> {
    hello_rx: Inbox<S, WorkerHello, ()>,
    workers: BTreeMap<u64, WorkerInfo>,
    departed: Departed,
    silence: Duration,
    scanned_at: Option<Instant>,
    nodes: BTreeMap<UniqueNodeId, u32>,
    refused: u64,
    refusals: Throttle,
}

/// The ids of departed workers, at most [`DEPARTED_KEPT`] of them (the oldest forgotten first).
#[derive(Debug, Default)]
struct Departed {
    ids: BTreeSet<u64>,
    order: VecDeque<u64>,
}

impl Departed {
    fn insert(&mut self, id: u64) {
        if self.ids.insert(id) {
            self.order.push_back(id);
        }
        while self.order.len() > DEPARTED_KEPT {
            if let Some(old) = self.order.pop_front() {
                self.ids.remove(&old);
            }
        }
    }

    fn contains(&self, id: &u64) -> bool {
        self.ids.contains(id)
    }
}

impl<S: Service> Registry<S> {
    /// Subscribes to the hellos; a worker silent for `silence` is presumed dead.
    pub fn open(
        node: &Node<S>,
        names: &ServiceNames,
        limits: &PortLimits,
        silence: Duration,
    ) -> Result<Self, IpcError> {
        // Opened with the same limits as the workers open it (`hello_limits`).
        Ok(Registry {
            hello_rx: Inbox::fixed(node, &names.worker_hello(), &hello_limits(limits))?,
            workers: BTreeMap::new(),
            departed: Departed::default(),
            silence: silence.max(HEARTBEAT * 2),
            scanned_at: None,
            nodes: BTreeMap::new(),
            refused: 0,
            refusals: Throttle::for_rejections(),
        })
    }

    /// The hello inbox's listener (attach it to a WaitSet to wake on joins).
    pub fn listener(&self) -> &iceoryx2::port::listener::Listener<S> {
        &self.hello_rx.listener
    }

    /// Reads pending hellos (for at most [`REFRESH_SLICE`]) and checks liveness: a worker
    /// whose process owns no alive iceoryx2 node any more, or is a zombie, is gone (checked
    /// every [`NODE_SCAN`]); one silent for longer than the silence limit is presumed gone.
    /// Returns what changed.
    pub fn refresh(&mut self) -> Result<Vec<PoolEvent>, IpcError> {
        let mut events = Vec::new();
        let started = Instant::now();
        let mut joined = false;
        while started.elapsed() < REFRESH_SLICE {
            let Some(sample) = self.hello_rx.try_receive()? else {
                break;
            };
            let (hello, from) = (*sample, sample.header().node_id());
            drop(sample);
            let Some(kind) = worker_kind(hello.kind) else {
                continue;
            };
            if self.departed.contains(&hello.worker_id) {
                continue;
            }
            if let Some(why) = self.forged(&hello, &from) {
                self.refused += 1;
                if let Some(skipped) = self.refusals.admit() {
                    tracing::warn!(
                        "ignored a hello for worker {:016x}: {why}{}",
                        hello.worker_id,
                        crate::throttle::suppressed_note(skipped)
                    );
                }
                continue;
            }
            if hello.leaving() {
                if let Some(info) = self.workers.remove(&hello.worker_id) {
                    self.departed.insert(info.id);
                    events.push(PoolEvent::Gone(info, Departure::Left));
                }
                continue;
            }
            // Liveness runs on the hello's own send time (CLOCK_MONOTONIC is system-wide), so a
            // dispatcher that was busy for a while still sees the heartbeats its buffer kept.
            let age = Duration::from_nanos(monotonic_ns().saturating_sub(hello.header.t_send_ns));
            let sent = Instant::now().checked_sub(age).unwrap_or_else(Instant::now);
            match self.workers.get_mut(&hello.worker_id) {
                Some(info) => info.last_seen = info.last_seen.max(sent),
                None => {
                    let info = WorkerInfo {
                        id: hello.worker_id,
                        kind,
                        flavour: hello.flavour,
                        pid: hello.pid,
                        node: from,
                        last_seen: sent,
                    };
                    self.workers.insert(info.id, info.clone());
                    events.push(PoolEvent::Joined(info));
                    joined = true;
                }
            }
        }
        // A worker that joined since the last scan is checked against a fresh one (its node
        // exists before its first hello), so a join never reads as a death.
        let scan = joined || self.scanned_at.is_none_or(|t| t.elapsed() >= NODE_SCAN);
        if scan && !self.workers.is_empty() {
            self.scan_nodes();
        }
        let dead: Vec<(u64, Departure)> = self
            .workers
            .values()
            .filter_map(|w| {
                let process_gone =
                    scan && (self.nodes.get(&w.node) != Some(&w.pid) || !process_alive(w.pid));
                if process_gone {
                    Some((w.id, Departure::ProcessGone))
                } else if w.last_seen.elapsed() > self.silence {
                    Some((w.id, Departure::Silent))
                } else {
                    None
                }
            })
            .collect();
        for (id, why) in dead {
            if let Some(info) = self.workers.remove(&id) {
                // A silent worker may only have been stalled: its next hello brings it back.
                if why != Departure::Silent {
                    self.departed.insert(id);
                }
                events.push(PoolEvent::Gone(info, why));
            }
        }
        Ok(events)
    }

    fn scan_nodes(&mut self) {
        self.nodes = alive_nodes::<S>();
        self.scanned_at = Some(Instant::now());
    }

    /// Why a hello sent by node `from` does not speak for the worker it names, if it does not:
    /// a known worker is heard only from the node of its first hello, and a new one only if
    /// that node belongs to the process the hello names (so no other process can be made to
    /// look like a silent worker, and be killed for it).
    fn forged(&mut self, hello: &WorkerHello, from: &UniqueNodeId) -> Option<String> {
        if let Some(info) = self.workers.get(&hello.worker_id) {
            return (info.node != *from).then(|| {
                format!(
                    "it came from node {from}, the worker's hellos come from node {}",
                    info.node
                )
            });
        }
        if hello.leaving() {
            return None; // a worker unknown here leaving: nothing to do either way
        }
        if !self.nodes.contains_key(from) {
            self.scan_nodes();
        }
        match self.nodes.get(from) {
            Some(&pid) if pid == hello.pid => None,
            Some(&pid) => Some(format!(
                "it names process {} but its node {from} belongs to process {pid}",
                hello.pid
            )),
            None => Some(format!("its node {from} is not alive")),
        }
    }

    /// Hellos ignored so far because their node did not speak for the worker they name.
    pub fn refused_hellos(&self) -> u64 {
        self.refused
    }

    /// How many departed workers' ids are remembered (at most [`DEPARTED_KEPT`]).
    pub fn departed_count(&self) -> usize {
        self.departed.ids.len()
    }

    /// Marks a worker dead for good; its hellos are ignored from now on.
    pub fn evict(&mut self, id: u64) -> Option<WorkerInfo> {
        self.departed.insert(id);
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

/// A job header the [`Dispatcher`] can address and number.
pub trait PoolJob: Debug + Copy + Default + ZeroCopySend + 'static {
    /// The job's sequence number (its id within the dispatcher).
    fn seq(&self) -> u64;
    /// Sets the job's sequence number.
    fn set_seq(&mut self, seq: u64);
    /// Addresses the job to a worker.
    fn set_target(&mut self, worker_id: u64);
    /// The worker the job is addressed to.
    fn target(&self) -> u64;
    /// The trace and timing header.
    fn msg_header(&self) -> &MsgHeader;
    /// Stamps the send time.
    fn stamp(&mut self);
}

impl PoolJob for SampleRequestHeader {
    fn seq(&self) -> u64 {
        self.header.seq
    }
    fn set_seq(&mut self, seq: u64) {
        self.header.seq = seq;
    }
    fn set_target(&mut self, worker_id: u64) {
        self.target_worker = worker_id;
    }
    fn target(&self) -> u64 {
        self.target_worker
    }
    fn msg_header(&self) -> &MsgHeader {
        &self.header
    }
    fn stamp(&mut self) {
        self.header.stamp();
    }
}

impl PoolJob for RegisterRequestHeader {
    fn seq(&self) -> u64 {
        self.header.seq
    }
    fn set_seq(&mut self, seq: u64) {
        self.header.seq = seq;
    }
    fn set_target(&mut self, worker_id: u64) {
        self.target_worker = worker_id;
    }
    fn target(&self) -> u64 {
        self.target_worker
    }
    fn msg_header(&self) -> &MsgHeader {
        &self.header
    }
    fn stamp(&mut self) {
        self.header.stamp();
    }
}

struct PendingJob<T, H> {
    header: H,
    payload: Vec<T>,
    flavour: Option<u32>,
    worker: Option<u64>,
    /// The nodes of the workers it was sent to: only their answers count.
    sent_to: Vec<UniqueNodeId>,
    sent_at: Instant,
    first_sent_at: Option<Instant>,
    attempts: u32,
}

/// A job the dispatcher no longer tracks because its answer arrived.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Completed {
    /// When it was last sent.
    pub sent_at: Instant,
    /// When it was first sent.
    pub first_sent_at: Instant,
    /// How many times it was sent.
    pub attempts: u32,
}

/// Why a job was given up: it was sent as often as allowed and its last worker still did not
/// answer. Such a job is likely poison (it crashes or hangs whichever worker takes it), so it is
/// not sent to the next worker.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JobFailure {
    /// Its last worker left the pool (the departure says how) without answering.
    WorkerGone(Departure),
    /// Its last worker did not answer within the job deadline.
    Deadline,
}

/// A job the dispatcher dropped, see [`Dispatcher::take_dropped`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DroppedJob {
    /// The job's seq.
    pub seq: u64,
    /// How many times it was sent.
    pub attempts: u32,
    /// What happened on its last attempt.
    pub failure: JobFailure,
}

impl std::fmt::Display for DroppedJob {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "job {} dropped after {} send(s): ",
            self.seq, self.attempts
        )?;
        match self.failure {
            JobFailure::WorkerGone(why) => write!(f, "its worker went away ({why})"),
            JobFailure::Deadline => f.write_str("its worker missed the job deadline"),
        }
    }
}

/// The dispatching side of one kind of job: addresses each job to one live worker (the least
/// loaded of the wanted flavour), keeps a copy until its answer arrives, and re-sends it to
/// another worker when its worker is gone or the deadline passes, at most
/// [`Dispatcher::with_max_attempts`] sends in all; a job that outlives them is dropped and
/// reported by [`Dispatcher::take_dropped`]. Jobs for which no worker is alive wait in a queue;
/// [`Dispatcher::starved_for`] says for how long.
pub struct Dispatcher<S: Service, T: Debug + Copy + ZeroCopySend + 'static, H: PoolJob> {
    kind: WorkerKind,
    job_service: fn(&ServiceNames, u64) -> String,
    names: ServiceNames,
    limits: PortLimits,
    initial_len: usize,
    deadline: Duration,
    outboxes: BTreeMap<u64, Outbox<S, [T], H>>,
    jobs: BTreeMap<u64, PendingJob<T, H>>,
    queue: VecDeque<u64>,
    next_seq: u64,
    resent: u64,
    starved_since: Option<Instant>,
    max_attempts: u32,
    dropped: Vec<DroppedJob>,
    refused: u64,
}

impl<S: Service, T: Debug + Copy + ZeroCopySend + 'static, H: PoolJob> Dispatcher<S, T, H> {
    /// A dispatcher of `kind` jobs on the services `job_service(names, worker_id)`, re-sending
    /// jobs unanswered after `deadline`.
    pub fn new(
        kind: WorkerKind,
        job_service: fn(&ServiceNames, u64) -> String,
        names: &ServiceNames,
        limits: &PortLimits,
        initial_len: usize,
        deadline: Duration,
    ) -> Self {
        Dispatcher {
            kind,
            job_service,
            names: names.clone(),
            limits: *limits,
            initial_len,
            deadline,
            outboxes: BTreeMap::new(),
            jobs: BTreeMap::new(),
            queue: VecDeque::new(),
            next_seq: 1,
            resent: 0,
            starved_since: None,
            max_attempts: DEFAULT_JOB_ATTEMPTS,
            dropped: Vec::new(),
            refused: 0,
        }
    }

    /// Sends a job at most `attempts` times (at least once).
    pub fn with_max_attempts(mut self, attempts: u32) -> Self {
        self.max_attempts = attempts.max(1);
        self
    }

    /// The jobs dropped since the last call, each sent as often as allowed without an answer.
    pub fn take_dropped(&mut self) -> Vec<DroppedJob> {
        std::mem::take(&mut self.dropped)
    }

    /// Drops job `seq` if it was sent as often as allowed; true if it was dropped.
    fn drop_if_spent(&mut self, seq: u64, failure: JobFailure) -> bool {
        let Some(job) = self.jobs.get(&seq) else {
            return false;
        };
        if job.attempts < self.max_attempts {
            return false;
        }
        let attempts = job.attempts;
        self.jobs.remove(&seq);
        self.queue.retain(|s| *s != seq);
        self.dropped.push(DroppedJob {
            seq,
            attempts,
            failure,
        });
        true
    }

    /// Submits a job (its seq and target are set here) for a worker of `flavour` (any if
    /// `None`); returns its seq. Sent at once if a worker is alive, else queued.
    pub fn submit(
        &mut self,
        node: &Node<S>,
        registry: &Registry<S>,
        header: H,
        payload: Vec<T>,
        flavour: Option<u32>,
    ) -> u64 {
        let seq = self.next_seq;
        self.next_seq += 1;
        let mut header = header;
        header.set_seq(seq);
        self.jobs.insert(
            seq,
            PendingJob {
                header,
                payload,
                flavour,
                worker: None,
                sent_to: Vec::new(),
                sent_at: Instant::now(),
                first_sent_at: None,
                attempts: 0,
            },
        );
        if !self.send(node, registry, seq, None) {
            self.queue.push_back(seq);
        }
        seq
    }

    /// Marks job `seq` answered by a result that node `from` sent; `None` if the job is
    /// unknown (already answered, or cancelled) or was never sent to a worker of that node (a
    /// forged or misdirected result: the job stays outstanding).
    pub fn complete(&mut self, seq: u64, from: &UniqueNodeId) -> Option<Completed> {
        if !self.jobs.get(&seq)?.sent_to.contains(from) {
            self.refused += 1;
            return None;
        }
        let job = self.jobs.remove(&seq)?;
        self.queue.retain(|s| *s != seq);
        Some(Completed {
            sent_at: job.sent_at,
            first_sent_at: job.first_sent_at.unwrap_or(job.sent_at),
            attempts: job.attempts,
        })
    }

    /// Forgets a gone worker: its in-flight jobs are re-sent to others (or queued), those sent
    /// as often as allowed are dropped.
    pub fn worker_gone(&mut self, node: &Node<S>, registry: &Registry<S>, worker_id: u64) {
        self.worker_departed(node, registry, worker_id, Departure::ProcessGone);
    }

    /// [`Dispatcher::worker_gone`], naming how the worker left (a dropped job reports it).
    pub fn worker_departed(
        &mut self,
        node: &Node<S>,
        registry: &Registry<S>,
        worker_id: u64,
        why: Departure,
    ) {
        self.outboxes.remove(&worker_id);
        let orphans: Vec<u64> = self
            .jobs
            .iter()
            .filter(|(_, j)| j.worker == Some(worker_id))
            .map(|(s, _)| *s)
            .collect();
        for seq in orphans {
            if self.drop_if_spent(seq, JobFailure::WorkerGone(why)) {
                continue;
            }
            if let Some(job) = self.jobs.get_mut(&seq) {
                job.worker = None;
            }
            self.resent += 1;
            if !self.send(node, registry, seq, Some(worker_id)) {
                self.queue.push_back(seq);
            }
        }
    }

    /// Sends queued jobs to workers that joined and re-sends overdue ones; call on every
    /// wake-up. Returns how many jobs were (re-)sent.
    pub fn maintain(&mut self, node: &Node<S>, registry: &Registry<S>) -> usize {
        let mut sent = 0;
        for _ in 0..self.queue.len() {
            let Some(seq) = self.queue.pop_front() else {
                break;
            };
            if !self.jobs.contains_key(&seq) {
                continue;
            }
            if self.send(node, registry, seq, None) {
                sent += 1;
            } else {
                self.queue.push_back(seq);
            }
        }
        let overdue: Vec<(u64, Option<u64>)> = self
            .jobs
            .iter()
            .filter(|(_, j)| j.worker.is_some() && j.sent_at.elapsed() > self.deadline)
            .map(|(s, j)| (*s, j.worker))
            .collect();
        for (seq, worker) in overdue {
            if self.drop_if_spent(seq, JobFailure::Deadline) {
                continue;
            }
            // Another worker gets it if there is one; the first answer wins either way.
            if self.send(node, registry, seq, worker) {
                self.resent += 1;
                sent += 1;
            } else if let Some(job) = self.jobs.get_mut(&seq) {
                job.sent_at = Instant::now();
            }
        }
        if self.queue.is_empty() {
            self.starved_since = None;
        } else if self.starved_since.is_none() {
            self.starved_since = Some(Instant::now());
        }
        sent
    }

    /// How long jobs have been waiting with no worker to take them (`None` if none wait).
    pub fn starved_for(&self) -> Option<Duration> {
        self.starved_since.map(|t| t.elapsed())
    }

    /// Jobs sent and not yet answered, plus queued ones.
    pub fn outstanding(&self) -> usize {
        self.jobs.len()
    }

    /// Results ignored so far because no worker the job went to sent them.
    pub fn refused_results(&self) -> u64 {
        self.refused
    }

    /// Jobs re-sent so far (deadline missed or worker gone).
    pub fn resent(&self) -> u64 {
        self.resent
    }

    /// Drops every outstanding job (their late answers are then ignored).
    pub fn cancel_all(&mut self) {
        self.jobs.clear();
        self.queue.clear();
        self.starved_since = None;
        self.dropped.clear();
    }

    /// Whether a live worker of `flavour` (any if `None`) exists.
    pub fn has_worker(&self, registry: &Registry<S>, flavour: Option<u32>) -> bool {
        registry
            .alive(self.kind)
            .any(|w| flavour.is_none_or(|f| f == w.flavour))
    }

    /// Sends job `seq` to the least loaded live worker of its flavour, avoiding `avoid` when
    /// another exists. False if there is none (or every send failed).
    fn send(
        &mut self,
        node: &Node<S>,
        registry: &Registry<S>,
        seq: u64,
        avoid: Option<u64>,
    ) -> bool {
        let Some(flavour) = self.jobs.get(&seq).map(|j| j.flavour) else {
            return false;
        };
        let mut load: BTreeMap<u64, usize> = BTreeMap::new();
        for j in self.jobs.values() {
            if let Some(w) = j.worker {
                *load.entry(w).or_insert(0) += 1;
            }
        }
        let mut candidates: Vec<(usize, u64)> = registry
            .alive(self.kind)
            .filter(|w| flavour.is_none_or(|f| f == w.flavour))
            .map(|w| (load.get(&w.id).copied().unwrap_or(0), w.id))
            .collect();
        if candidates.len() > 1 {
            candidates.retain(|(_, id)| Some(*id) != avoid);
        }
        candidates.sort_unstable();
        for (_, worker) in candidates {
            if !self.outboxes.contains_key(&worker) {
                let name = (self.job_service)(&self.names, worker);
                match Outbox::slice(node, &name, &self.limits, self.initial_len) {
                    Ok(o) => {
                        self.outboxes.insert(worker, o);
                    }
                    Err(e) => {
                        tracing::warn!("cannot reach worker {worker:016x}: {e}");
                        continue;
                    }
                }
            }
            let (Some(outbox), Some(job)) = (self.outboxes.get(&worker), self.jobs.get_mut(&seq))
            else {
                continue;
            };
            job.header.set_target(worker);
            let header = job.header;
            if outbox
                .send_slice(header, |h| h.stamp(), &job.payload)
                .is_ok()
            {
                job.worker = Some(worker);
                if let Some(node) = registry.get(worker).map(|w| w.node)
                    && !job.sent_to.contains(&node)
                {
                    job.sent_to.push(node);
                }
                job.sent_at = Instant::now();
                job.first_sent_at.get_or_insert(job.sent_at);
                job.attempts += 1;
                return true;
            }
        }
        false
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

    #[test]
    fn idle_time_counts_only_the_hop_a_free_worker_waited_for() {
        let clock = IdleClock {
            free_since_ns: 1_000,
        };
        // Sent to an idle worker at 1 500, taken at 1 530: the 30 ns hop.
        assert_eq!(clock.took_at(1_500, 1_530), 30);
        // Sent at 400 while the worker was busy, taken at 1 004: only the taking.
        assert_eq!(clock.took_at(400, 1_004), 4);
        // Clocks never give a negative wait.
        assert_eq!(clock.took_at(2_000, 1_990), 0);
    }

    fn prefix(tag: &str) -> String {
        format!(
            "rpo_test_pool_{}_{}_{}",
            tag,
            std::process::id(),
            monotonic_ns()
        )
    }

    #[test]
    fn hellos_join_and_leave() {
        let node = NodeBuilder::new().create::<local::Service>().unwrap();
        let names = ServiceNames::new(&prefix("join"));
        let limits = PortLimits::default();
        let mut registry = Registry::open(&node, &names, &limits, Duration::from_secs(5)).unwrap();
        let mut worker =
            WorkerAnnouncer::open(&node, &names, &limits, 42, WorkerKind::Sampler, 1).unwrap();
        worker.announce().unwrap();
        let events = registry.refresh().unwrap();
        assert!(matches!(&events[..], [PoolEvent::Joined(w)] if w.id == 42 && w.flavour == 1));
        assert_eq!(registry.alive(WorkerKind::Sampler).count(), 1);
        assert_eq!(registry.alive(WorkerKind::Registration).count(), 0);
        worker.announce().unwrap();
        assert!(
            registry.refresh().unwrap().is_empty(),
            "a heartbeat is no news"
        );
        worker.leave();
        let events = registry.refresh().unwrap();
        assert!(matches!(&events[..], [PoolEvent::Gone(w, Departure::Left)] if w.id == 42));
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
        assert!(matches!(&events[..], [PoolEvent::Gone(w, Departure::Silent)] if w.id == 7));
        // A stalled worker that speaks again rejoins; an evicted one does not.
        worker.announce().unwrap();
        assert!(matches!(&registry.refresh().unwrap()[..], [PoolEvent::Joined(w)] if w.id == 7));
        registry.evict(7);
        worker.announce().unwrap();
        assert!(registry.refresh().unwrap().is_empty());
        assert!(!process_alive(0));
        assert!(process_alive(std::process::id()));
    }

    #[test]
    fn jobs_of_a_gone_worker_go_to_another_and_queue_without_workers() {
        use crate::messages::Point3f;
        let node = NodeBuilder::new().create::<local::Service>().unwrap();
        let names = ServiceNames::new(&prefix("dispatch"));
        let limits = PortLimits::default();
        let mut registry = Registry::open(&node, &names, &limits, Duration::from_secs(5)).unwrap();
        let mut dispatcher = Dispatcher::<local::Service, Point3f, SampleRequestHeader>::new(
            WorkerKind::Sampler,
            ServiceNames::sampler_jobs,
            &names,
            &limits,
            8,
            Duration::from_secs(60),
        );
        // No worker: the job waits.
        let s1 = dispatcher.submit(
            &node,
            &registry,
            SampleRequestHeader::default(),
            vec![Point3f::new(1.0, 2.0, 3.0)],
            None,
        );
        assert_eq!(dispatcher.outstanding(), 1);
        dispatcher.maintain(&node, &registry);
        assert!(dispatcher.starved_for().is_some());

        let inboxes: Vec<Inbox<local::Service, [Point3f], SampleRequestHeader>> = [1u64, 2]
            .iter()
            .map(|id| Inbox::slice(&node, &names.sampler_jobs(*id), &limits).unwrap())
            .collect();
        // Announcers stay alive: a dropped publisher takes its unread samples with it.
        let mut workers: Vec<WorkerAnnouncer<local::Service>> = [1u64, 2]
            .iter()
            .map(|id| {
                WorkerAnnouncer::open(&node, &names, &limits, *id, WorkerKind::Sampler, 1).unwrap()
            })
            .collect();
        for w in &mut workers {
            w.announce().unwrap();
        }
        assert_eq!(registry.refresh().unwrap().len(), 2);
        assert_eq!(
            dispatcher.maintain(&node, &registry),
            1,
            "the queued job goes out"
        );
        assert!(dispatcher.starved_for().is_none());
        let s2 = dispatcher.submit(
            &node,
            &registry,
            SampleRequestHeader::default(),
            vec![],
            None,
        );
        // Least loaded: the two jobs went to different workers.
        let got: Vec<(u64, u64)> = inboxes
            .iter()
            .map(|rx| {
                let s = rx.try_receive().unwrap().unwrap();
                (s.user_header().target_worker, s.user_header().header.seq)
            })
            .collect();
        assert_ne!(got[0].0, got[1].0);
        // Worker 1 dies: its job is re-sent to worker 2.
        let (dead_seq, _) = got
            .iter()
            .map(|(w, s)| (*s, *w))
            .find(|(_, w)| *w == 1)
            .unwrap();
        registry.evict(1);
        dispatcher.worker_gone(&node, &registry, 1);
        let resent = inboxes[1].try_receive().unwrap().unwrap();
        assert_eq!(resent.user_header().target_worker, 2);
        assert_eq!(resent.user_header().header.seq, dead_seq);
        assert_eq!(resent.payload().len(), if dead_seq == s1 { 1 } else { 0 });
        assert_eq!(dispatcher.resent(), 1);
        assert!(dispatcher.complete(s1, node.id()).is_some());
        assert!(
            dispatcher.complete(s1, node.id()).is_none(),
            "a duplicate answer is ignored"
        );
        assert_eq!(
            dispatcher.complete(s2, node.id()).map(|c| c.attempts),
            Some(if dead_seq == s2 { 2 } else { 1 })
        );
        assert_eq!(dispatcher.outstanding(), 0);
    }

    fn raw_hello(worker_id: u64, pid: u32) -> WorkerHello {
        let mut header = MsgHeader::new(worker_id, 1);
        header.stamp();
        WorkerHello::new(header, worker_id, WorkerKind::Sampler, 1, pid)
    }

    /// Issue 14, defect 5: `kill(pid, 0)` counts an exited, unreaped child as alive, so the
    /// workers `rpo eval` launched (its own children) were only found dead by their silence.
    #[test]
    fn a_zombie_worker_process_is_gone_at_once() {
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let pid = child.id();
        // Exited but not reaped: a zombie.
        let deadline = Instant::now() + Duration::from_secs(10);
        while !is_zombie(pid) {
            assert!(Instant::now() < deadline, "the child never exited");
            std::thread::sleep(Duration::from_millis(5));
        }
        assert!(!process_alive(pid), "a zombie counts as alive");
        let node = NodeBuilder::new().create::<local::Service>().unwrap();
        let names = ServiceNames::new(&prefix("zombie"));
        let limits = PortLimits::default();
        let mut registry = Registry::open(&node, &names, &limits, Duration::from_secs(60)).unwrap();
        let tx: Outbox<local::Service, WorkerHello, ()> =
            Outbox::fixed(&node, &names.worker_hello(), &hello_limits(&limits)).unwrap();
        tx.send(raw_hello(9, pid)).unwrap();
        let events = registry.refresh().unwrap();
        // The zombie owns no node: its hello does not even join (issue 25, finding 9).
        assert!(events.is_empty(), "{events:?}");
        assert_eq!(registry.refused_hellos(), 1);
        let _ = child.wait();
    }

    /// A worker whose node is gone is gone, found by the node listing.
    #[test]
    fn a_worker_without_an_alive_node_is_gone() {
        let node = NodeBuilder::new().create::<local::Service>().unwrap();
        let names = ServiceNames::new(&prefix("nonode"));
        let limits = PortLimits::default();
        let mut registry = Registry::open(&node, &names, &limits, Duration::from_secs(60)).unwrap();
        let worker_node = NodeBuilder::new().create::<local::Service>().unwrap();
        let mut worker =
            WorkerAnnouncer::open(&worker_node, &names, &limits, 6, WorkerKind::Sampler, 1)
                .unwrap();
        let mut other =
            WorkerAnnouncer::open(&node, &names, &limits, 7, WorkerKind::Sampler, 1).unwrap();
        worker.announce().unwrap();
        other.announce().unwrap();
        assert_eq!(registry.refresh().unwrap().len(), 2);
        drop(worker);
        drop(worker_node);
        std::thread::sleep(NODE_SCAN);
        let events = registry.refresh().unwrap();
        assert!(
            events
                .iter()
                .any(|e| matches!(e, PoolEvent::Gone(w, Departure::ProcessGone) if w.id == 6)),
            "{events:?}"
        );
        assert_eq!(
            registry
                .alive(WorkerKind::Sampler)
                .map(|w| w.id)
                .collect::<Vec<_>>(),
            vec![7]
        );
    }

    /// Issue 14, defect 5: the hello buffer of 8 let the heartbeats of many workers overwrite
    /// each other; it is sized to the publisher limit now.
    #[test]
    fn the_hello_buffer_holds_a_heartbeat_of_every_possible_worker() {
        let limits = PortLimits {
            max_publishers: 40,
            ..PortLimits::default()
        };
        assert!(hello_limits(&limits).subscriber_buffer >= 40 * HELLOS_PER_WORKER);
        let node = NodeBuilder::new().create::<local::Service>().unwrap();
        let names = ServiceNames::new(&prefix("many"));
        let mut registry = Registry::open(&node, &names, &limits, Duration::from_secs(60)).unwrap();
        let mut workers: Vec<WorkerAnnouncer<local::Service>> = (1..=32u64)
            .map(|id| {
                WorkerAnnouncer::open(&node, &names, &limits, id, WorkerKind::Sampler, 1).unwrap()
            })
            .collect();
        for _ in 0..4 {
            for w in &mut workers {
                w.announce().unwrap();
            }
        }
        // A refresh reads for a bounded slice of time (on a loaded machine, only part of the
        // buffer): read until every worker is seen; a heartbeat the buffer lost never comes.
        let deadline = Instant::now() + Duration::from_secs(10);
        while registry.alive(WorkerKind::Sampler).count() < 32 && Instant::now() < deadline {
            registry.refresh().unwrap();
        }
        assert_eq!(registry.alive(WorkerKind::Sampler).count(), 32);
    }

    /// Issue 14, defect 8: the list of departed workers grew with every worker ever seen.
    #[test]
    fn the_departed_list_stays_bounded() {
        let node = NodeBuilder::new().create::<local::Service>().unwrap();
        let names = ServiceNames::new(&prefix("departed"));
        let limits = PortLimits::default();
        let mut registry = Registry::open(&node, &names, &limits, Duration::from_secs(60)).unwrap();
        for id in 0..(3 * DEPARTED_KEPT as u64) {
            registry.evict(id);
        }
        assert_eq!(registry.departed_count(), DEPARTED_KEPT);
        // The newest are the ones remembered.
        let tx: Outbox<local::Service, WorkerHello, ()> =
            Outbox::fixed(&node, &names.worker_hello(), &hello_limits(&limits)).unwrap();
        tx.send(raw_hello(3 * DEPARTED_KEPT as u64 - 1, std::process::id()))
            .unwrap();
        assert!(registry.refresh().unwrap().is_empty());
    }

    /// Issue 14, defect 5: a job was re-sent to every worker in turn; it is sent at most
    /// `max_attempts` times and then dropped with the reason.
    #[test]
    fn a_job_is_sent_at_most_max_attempts_times_then_dropped_with_its_reason() {
        use crate::messages::Point3f;
        let node = NodeBuilder::new().create::<local::Service>().unwrap();
        let names = ServiceNames::new(&prefix("poison"));
        let limits = PortLimits::default();
        let mut registry = Registry::open(&node, &names, &limits, Duration::from_secs(60)).unwrap();
        let mut dispatcher = Dispatcher::<local::Service, Point3f, SampleRequestHeader>::new(
            WorkerKind::Sampler,
            ServiceNames::sampler_jobs,
            &names,
            &limits,
            8,
            Duration::from_secs(60),
        )
        .with_max_attempts(2);
        let ids = [1u64, 2, 3];
        let inboxes: Vec<Inbox<local::Service, [Point3f], SampleRequestHeader>> = ids
            .iter()
            .map(|id| Inbox::slice(&node, &names.sampler_jobs(*id), &limits).unwrap())
            .collect();
        let mut workers: Vec<WorkerAnnouncer<local::Service>> = ids
            .iter()
            .map(|id| {
                WorkerAnnouncer::open(&node, &names, &limits, *id, WorkerKind::Sampler, 1).unwrap()
            })
            .collect();
        for w in &mut workers {
            w.announce().unwrap();
        }
        registry.refresh().unwrap();
        let seq = dispatcher.submit(
            &node,
            &registry,
            SampleRequestHeader::default(),
            vec![],
            None,
        );
        // Whichever worker takes it dies, twice.
        let mut sends = 0;
        for _ in 0..3 {
            let Some((i, target)) = inboxes.iter().enumerate().find_map(|(i, rx)| {
                rx.try_receive()
                    .unwrap()
                    .map(|s| (i, s.user_header().target_worker))
            }) else {
                break;
            };
            sends += 1;
            assert_eq!(target, ids[i]);
            registry.evict(target);
            dispatcher.worker_gone(&node, &registry, target);
        }
        assert_eq!(sends, 2, "sent at most twice");
        assert_eq!(dispatcher.outstanding(), 0);
        let dropped = dispatcher.take_dropped();
        assert_eq!(
            dropped,
            vec![DroppedJob {
                seq,
                attempts: 2,
                failure: JobFailure::WorkerGone(Departure::ProcessGone),
            }]
        );
        assert!(
            dropped[0].to_string().contains("2 send(s)"),
            "{}",
            dropped[0]
        );
        assert!(dispatcher.take_dropped().is_empty());
        assert!(
            dispatcher.complete(seq, node.id()).is_none(),
            "a late answer is ignored"
        );
    }

    #[test]
    fn a_job_missing_its_deadline_on_every_attempt_is_dropped() {
        use crate::messages::Point3f;
        let node = NodeBuilder::new().create::<local::Service>().unwrap();
        let names = ServiceNames::new(&prefix("deadline"));
        let limits = PortLimits::default();
        let mut registry = Registry::open(&node, &names, &limits, Duration::from_secs(60)).unwrap();
        let mut dispatcher = Dispatcher::<local::Service, Point3f, SampleRequestHeader>::new(
            WorkerKind::Sampler,
            ServiceNames::sampler_jobs,
            &names,
            &limits,
            8,
            Duration::from_millis(5),
        )
        .with_max_attempts(3);
        let rx: Inbox<local::Service, [Point3f], SampleRequestHeader> =
            Inbox::slice(&node, &names.sampler_jobs(1), &limits).unwrap();
        let mut worker =
            WorkerAnnouncer::open(&node, &names, &limits, 1, WorkerKind::Sampler, 1).unwrap();
        worker.announce().unwrap();
        registry.refresh().unwrap();
        let seq = dispatcher.submit(
            &node,
            &registry,
            SampleRequestHeader::default(),
            vec![],
            None,
        );
        let mut dropped = Vec::new();
        for _ in 0..10 {
            std::thread::sleep(Duration::from_millis(10));
            dispatcher.maintain(&node, &registry);
            dropped.extend(dispatcher.take_dropped());
        }
        let mut sends = 0;
        while rx.try_receive().unwrap().is_some() {
            sends += 1;
        }
        assert_eq!(sends, 3);
        assert_eq!(dropped.len(), 1);
        assert_eq!(dropped[0].seq, seq);
        assert_eq!(dropped[0].failure, JobFailure::Deadline);
    }

    /// SplitMix64: the seeded stream of the churn property test.
    struct Stream(u64);

    impl Stream {
        fn next(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^ (z >> 31)
        }

        fn below(&mut self, n: u64) -> u64 {
            self.next() % n.max(1)
        }
    }

    /// One worker of the churn test: its inbox and its hello.
    struct ChurnWorker {
        id: u64,
        inbox: Inbox<local::Service, [crate::messages::Point3f], SampleRequestHeader>,
        announcer: WorkerAnnouncer<local::Service>,
        /// Jobs read and not yet answered.
        held: std::cell::RefCell<Vec<u64>>,
    }

    /// One churn case: random joins, deaths (goodbyes and vanished processes), submissions,
    /// answers and upkeep; returns (jobs, completed once, dropped) after checking the rules.
    fn churn_case(seed: u64) -> (usize, usize, usize) {
        use crate::messages::Point3f;
        let mut rng = Stream(seed);
        let node = NodeBuilder::new().create::<local::Service>().unwrap();
        let names = ServiceNames::new(&prefix(&format!("churn{seed}")));
        let limits = PortLimits::default();
        let max_attempts = 1 + rng.below(3) as u32;
        let mut registry = Registry::open(&node, &names, &limits, Duration::from_secs(60)).unwrap();
        let mut dispatcher = Dispatcher::<local::Service, Point3f, SampleRequestHeader>::new(
            WorkerKind::Sampler,
            ServiceNames::sampler_jobs,
            &names,
            &pool_limits(&limits),
            8,
            Duration::from_secs(3600),
        )
        .with_max_attempts(max_attempts);
        let mut workers: Vec<ChurnWorker> = Vec::new();
        let mut next_id = 1u64;
        let mut submitted = BTreeSet::new();
        let mut completed: BTreeMap<u64, u32> = BTreeMap::new();
        let mut dropped: BTreeMap<u64, DroppedJob> = BTreeMap::new();
        let mut sends: BTreeMap<u64, u32> = BTreeMap::new();
        let handle_events =
            |events: Vec<PoolEvent>,
             dispatcher: &mut Dispatcher<local::Service, Point3f, SampleRequestHeader>,
             registry: &Registry<local::Service>| {
                for e in events {
                    if let PoolEvent::Gone(w, why) = e {
                        dispatcher.worker_departed(&node, registry, w.id, why);
                    }
                }
            };
        // A worker reads its inbox: every job counts as sent to it; it answers some.
        let serve = |w: &ChurnWorker,
                     answer_all: bool,
                     rng: &mut Stream,
                     dispatcher: &mut Dispatcher<local::Service, Point3f, SampleRequestHeader>,
                     sends: &mut BTreeMap<u64, u32>,
                     completed: &mut BTreeMap<u64, u32>| {
            let mut held = w.held.borrow_mut();
            while let Some(job) = w.inbox.try_receive().unwrap() {
                let h = *job.user_header();
                assert_eq!(h.target_worker, w.id, "a job reached the wrong worker");
                *sends.entry(h.header.seq).or_insert(0) += 1;
                held.push(h.header.seq);
            }
            held.retain(|seq| {
                if !answer_all && rng.below(2) == 0 {
                    return true;
                }
                if dispatcher.complete(*seq, node.id()).is_some() {
                    *completed.entry(*seq).or_insert(0) += 1;
                }
                false
            });
        };
        for _ in 0..(20 + rng.below(60)) {
            match rng.below(6) {
                0 if workers.len() < 4 => {
                    let id = next_id;
                    next_id += 1;
                    let inbox = Inbox::slice(&node, &names.sampler_jobs(id), &pool_limits(&limits))
                        .unwrap();
                    let mut announcer =
                        WorkerAnnouncer::open(&node, &names, &limits, id, WorkerKind::Sampler, 1)
                            .unwrap();
                    announcer.announce().unwrap();
                    workers.push(ChurnWorker {
                        id,
                        inbox,
                        announcer,
                        held: Default::default(),
                    });
                }
                1 if !workers.is_empty() => {
                    // A death: a goodbye, or a process gone without one. Jobs it read but did not
                    // answer are lost with it.
                    let k = rng.below(workers.len() as u64) as usize;
                    let mut w = workers.remove(k);
                    serve(
                        &w,
                        false,
                        &mut rng,
                        &mut dispatcher,
                        &mut sends,
                        &mut completed,
                    );
                    if rng.below(2) == 0 {
                        w.announcer.leave();
                    } else {
                        registry.evict(w.id);
                        dispatcher.worker_gone(&node, &registry, w.id);
                    }
                }
                2 | 3 => {
                    let seq = dispatcher.submit(
                        &node,
                        &registry,
                        SampleRequestHeader::default(),
                        vec![Point3f::new(0.0, 0.0, 0.0)],
                        None,
                    );
                    assert!(submitted.insert(seq), "seq {seq} given twice");
                }
                4 if !workers.is_empty() => {
                    let k = rng.below(workers.len() as u64) as usize;
                    serve(
                        &workers[k],
                        false,
                        &mut rng,
                        &mut dispatcher,
                        &mut sends,
                        &mut completed,
                    );
                }
                _ => {
                    let events = registry.refresh().unwrap();
                    handle_events(events, &mut dispatcher, &registry);
                    dispatcher.maintain(&node, &registry);
                }
            }
            for d in dispatcher.take_dropped() {
                assert!(dropped.insert(d.seq, d).is_none(), "{d} dropped twice");
            }
        }
        // Settle: a worker that lives answers everything left.
        if workers.is_empty() {
            let id = next_id;
            let inbox =
                Inbox::slice(&node, &names.sampler_jobs(id), &pool_limits(&limits)).unwrap();
            let mut announcer =
                WorkerAnnouncer::open(&node, &names, &limits, id, WorkerKind::Sampler, 1).unwrap();
            announcer.announce().unwrap();
            workers.push(ChurnWorker {
                id,
                inbox,
                announcer,
                held: Default::default(),
            });
        }
        for _ in 0..20 {
            let events = registry.refresh().unwrap();
            handle_events(events, &mut dispatcher, &registry);
            dispatcher.maintain(&node, &registry);
            for w in &workers {
                serve(
                    w,
                    true,
                    &mut rng,
                    &mut dispatcher,
                    &mut sends,
                    &mut completed,
                );
            }
            for d in dispatcher.take_dropped() {
                assert!(dropped.insert(d.seq, d).is_none(), "{d} dropped twice");
            }
            if dispatcher.outstanding() == 0 {
                break;
            }
        }
        assert_eq!(
            dispatcher.outstanding(),
            0,
            "seed {seed}: jobs left hanging"
        );
        for seq in &submitted {
            let done = completed.get(seq).copied().unwrap_or(0);
            let lost = dropped.get(seq);
            match (done, lost) {
                (1, None) => {}
                (0, Some(d)) => {
                    assert_eq!(d.attempts, max_attempts, "seed {seed}: {d}");
                    assert!(!d.to_string().is_empty());
                }
                _ => panic!("seed {seed}: job {seq} completed {done} time(s), dropped {lost:?}"),
            }
            let sent = sends.get(seq).copied().unwrap_or(0);
            assert!(
                sent <= max_attempts,
                "seed {seed}: job {seq} sent {sent} times, allowed {max_attempts}"
            );
        }
        (submitted.len(), completed.len(), dropped.len())
    }

    /// Issue 14: under random worker churn every job is completed exactly once or dropped with
    /// a reason after its allowed sends, and none is left hanging.
    #[test]
    fn under_worker_churn_every_job_completes_once_or_fails_with_a_reason() {
        let (mut jobs, mut done, mut dropped) = (0, 0, 0);
        for seed in 0..256 {
            let (j, c, d) = churn_case(seed);
            jobs += j;
            done += c;
            dropped += d;
        }
        // The cases exercised both endings.
        assert!(jobs > 1000, "{jobs} jobs");
        assert!(
            done > 0 && dropped > 0,
            "{done} completed, {dropped} dropped"
        );
    }

    /// Issue 25, finding 9: a hello with `leaving = 1` and a real worker's id, sent by another
    /// process, evicted that worker for good.
    #[test]
    fn a_forged_leaving_hello_does_not_evict() {
        let node = NodeBuilder::new().create::<local::Service>().unwrap();
        let forger = NodeBuilder::new().create::<local::Service>().unwrap();
        let names = ServiceNames::new(&prefix("forged_leave"));
        let limits = PortLimits::default();
        let mut registry = Registry::open(&node, &names, &limits, Duration::from_secs(5)).unwrap();
        let mut worker =
            WorkerAnnouncer::open(&node, &names, &limits, 42, WorkerKind::Sampler, 1).unwrap();
        worker.announce().unwrap();
        assert!(matches!(&registry.refresh().unwrap()[..], [PoolEvent::Joined(w)] if w.id == 42));
        let mut fake =
            WorkerAnnouncer::open(&forger, &names, &limits, 42, WorkerKind::Sampler, 1).unwrap();
        fake.leave();
        assert!(registry.refresh().unwrap().is_empty());
        assert!(
            registry.get(42).is_some(),
            "the worker is still in the pool"
        );
        assert_eq!(registry.refused_hellos(), 1);
        // Its own goodbye is honoured.
        worker.leave();
        let events = registry.refresh().unwrap();
        assert!(matches!(&events[..], [PoolEvent::Gone(w, Departure::Left)] if w.id == 42));
    }

    /// Issue 25, finding 9: a hello naming a healthy process's pid and then falling silent made
    /// the supervisor kill that process as a hung worker.
    #[test]
    fn a_hello_naming_another_process_is_refused() {
        let mut child = std::process::Command::new("sleep")
            .arg("30")
            .spawn()
            .unwrap();
        let node = NodeBuilder::new().create::<local::Service>().unwrap();
        let names = ServiceNames::new(&prefix("forged_pid"));
        let limits = PortLimits::default();
        let mut registry = Registry::open(&node, &names, &limits, Duration::from_secs(5)).unwrap();
        let mut fake =
            WorkerAnnouncer::open(&node, &names, &limits, 9, WorkerKind::Sampler, 1).unwrap();
        fake.hello.pid = child.id();
        fake.announce().unwrap();
        let events = registry.refresh().unwrap();
        let _ = child.kill();
        let _ = child.wait();
        assert!(events.is_empty(), "{events:?}");
        assert_eq!(registry.alive(WorkerKind::Sampler).count(), 0);
        assert_eq!(registry.refused_hellos(), 1);
        // The same hello naming its own process joins.
        fake.hello.pid = std::process::id();
        fake.announce().unwrap();
        assert!(matches!(&registry.refresh().unwrap()[..], [PoolEvent::Joined(w)] if w.id == 9));
    }

    /// Issue 25, finding 9: results were accepted on trace id and sequence number alone, so
    /// any process could answer a job.
    #[test]
    fn a_forged_result_from_an_unassigned_worker_is_ignored() {
        let node = NodeBuilder::new().create::<local::Service>().unwrap();
        let worker_node = NodeBuilder::new().create::<local::Service>().unwrap();
        let forger = NodeBuilder::new().create::<local::Service>().unwrap();
        let names = ServiceNames::new(&prefix("forged_result"));
        let limits = pool_limits(&PortLimits::default());
        let mut registry = Registry::open(&node, &names, &limits, Duration::from_secs(5)).unwrap();
        let jobs: Inbox<local::Service, [crate::messages::Point3f], SampleRequestHeader> =
            Inbox::slice(&worker_node, &names.sampler_jobs(1), &limits).unwrap();
        let mut worker =
            WorkerAnnouncer::open(&worker_node, &names, &limits, 1, WorkerKind::Sampler, 1)
                .unwrap();
        worker.announce().unwrap();
        assert_eq!(registry.refresh().unwrap().len(), 1);
        let mut dispatcher: Dispatcher<_, crate::messages::Point3f, SampleRequestHeader> =
            Dispatcher::new(
                WorkerKind::Sampler,
                ServiceNames::sampler_jobs,
                &names,
                &limits,
                16,
                Duration::from_secs(5),
            );
        let seq = dispatcher.submit(
            &node,
            &registry,
            SampleRequestHeader::default(),
            vec![],
            None,
        );
        assert_eq!(
            jobs.try_receive()
                .unwrap()
                .unwrap()
                .user_header()
                .header
                .seq,
            seq
        );
        // Results on one shared service, as the pools have them.
        let results: Inbox<local::Service, MsgHeader, ()> =
            Inbox::fixed(&node, &names.sampler_results(), &limits).unwrap();
        let answer = |from: &Node<local::Service>| {
            let tx: Outbox<local::Service, MsgHeader, ()> =
                Outbox::fixed(from, &names.sampler_results(), &limits).unwrap();
            tx.send(MsgHeader::new(0, seq)).unwrap();
            let got = results.try_receive().unwrap().unwrap();
            assert_eq!(got.seq, seq);
            got.header().node_id()
        };
        let forged = answer(&forger);
        assert!(dispatcher.complete(seq, &forged).is_none());
        assert_eq!(
            dispatcher.outstanding(),
            1,
            "the job still waits for its worker"
        );
        assert_eq!(dispatcher.refused_results(), 1);
        let real = answer(&worker_node);
        assert!(dispatcher.complete(seq, &real).is_some());
        assert_eq!(dispatcher.outstanding(), 0);
    }
}
