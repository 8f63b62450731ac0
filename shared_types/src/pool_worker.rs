//! The one event loop of every pool worker (sampler and registration alike): beat, receive the
//! jobs addressed to this worker, keep the idle clock, handle each job, send its reply. A worker
//! kind is one type implementing [`PoolWorker`]; the loop owns everything else, in the manner of
//! a runtime that loops over tasks which each own one step.

use std::fmt::Debug;

use iceoryx2::node::Node;
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;

use crate::ipc::{Inbox, IpcError, PortLimits, event_loop};
use crate::messages::WorkerKind;
use crate::pool::{IdleClock, PoolJob, WorkerAnnouncer, pool_limits};
use crate::services::ServiceNames;

/// One kind of pool worker: a job (header + slice payload) in, one reply out.
pub trait PoolWorker<S: Service> {
    /// What the worker announces itself as.
    const KIND: WorkerKind;
    /// The job's header.
    type Header: PoolJob;
    /// The job's payload items.
    type Item: Debug + Copy + ZeroCopySend + 'static;
    /// The reply to one job.
    type Reply;
    /// The port replies go out on (shared by every worker of the kind).
    type Results;

    /// The name of the job service of worker `worker_id`.
    fn jobs_service(names: &ServiceNames, worker_id: u64) -> String;

    /// Opens the result port.
    fn open_results(
        node: &Node<S>,
        names: &ServiceNames,
        limits: &PortLimits,
    ) -> Result<Self::Results, IpcError>;

    /// The flavour announced in the hello (the sampler kind's code; 0 where kinds have none).
    fn flavour(&self) -> u32;

    /// The reply to one job; a malformed job is answered too (with a reason), never raised.
    fn handle(&self, worker_id: u64, header: &Self::Header, items: &[Self::Item]) -> Self::Reply;

    /// Sends `reply` with the time the worker sat idle while the job was on its way.
    fn send(results: &Self::Results, reply: Self::Reply, job_idle_ns: u64) -> Result<(), IpcError>;
}

/// One pool worker's ports: its job inbox, the kind's result port, its hello and heartbeat.
pub struct WorkerPorts<S: Service, W: PoolWorker<S>> {
    worker_id: u64,
    /// Jobs addressed to this worker.
    pub jobs: Inbox<S, [W::Item], W::Header>,
    /// Replies of all workers of the kind.
    pub results: W::Results,
    /// The worker's hello and heartbeat.
    pub announcer: WorkerAnnouncer<S>,
}

impl<S: Service, W: PoolWorker<S>> WorkerPorts<S, W> {
    /// Opens the job inbox and the result port, then announces the worker (so no job sent after
    /// the hello is missed).
    pub fn open(
        node: &Node<S>,
        names: &ServiceNames,
        limits: &PortLimits,
        worker_id: u64,
        worker: &W,
    ) -> Result<Self, IpcError> {
        let pool = pool_limits(limits);
        let jobs = Inbox::slice(node, &W::jobs_service(names, worker_id), &pool)?;
        let results = W::open_results(node, names, &pool)?;
        let mut announcer =
            WorkerAnnouncer::open(node, names, limits, worker_id, W::KIND, worker.flavour())?;
        announcer.announce()?;
        Ok(WorkerPorts {
            worker_id,
            jobs,
            results,
            announcer,
        })
    }

    /// The worker's id.
    pub fn worker_id(&self) -> u64 {
        self.worker_id
    }
}

/// Serves jobs until the process is asked to stop (SIGINT / SIGTERM), then says goodbye.
pub fn run_worker<S: Service, W: PoolWorker<S>>(
    ports: &mut WorkerPorts<S, W>,
    worker: &W,
) -> Result<(), IpcError>
where
    Listener<S>: SynchronousMultiplexing,
{
    let WorkerPorts {
        worker_id,
        jobs,
        results,
        announcer,
    } = ports;
    let mut idle = IdleClock::new();
    let result = event_loop(&[&jobs.listener], || {
        announcer.beat()?;
        serve_jobs(
            *worker_id,
            jobs,
            results,
            worker,
            &mut idle,
            Some(announcer),
        )
        .map(|_| ())
    });
    announcer.leave();
    result
}

/// Answers every pending job addressed to this worker; returns how many were answered (jobs
/// for other workers are dropped unanswered).
pub fn serve_pending<S: Service, W: PoolWorker<S>>(
    ports: &WorkerPorts<S, W>,
    worker: &W,
) -> Result<usize, IpcError> {
    serve_jobs(
        ports.worker_id,
        &ports.jobs,
        &ports.results,
        worker,
        &mut IdleClock::new(),
        None,
    )
}

fn serve_jobs<S: Service, W: PoolWorker<S>>(
    worker_id: u64,
    jobs: &Inbox<S, [W::Item], W::Header>,
    results: &W::Results,
    worker: &W,
    idle: &mut IdleClock,
    mut announcer: Option<&mut WorkerAnnouncer<S>>,
) -> Result<usize, IpcError> {
    let mut served = 0;
    while let Some(sample) = jobs.try_receive()? {
        // A worker working through a queue of jobs keeps beating between them; only one stuck
        // in a single job falls silent.
        if let Some(a) = announcer.as_deref_mut() {
            a.beat()?;
        }
        let header = *sample.user_header();
        if header.target() != worker_id {
            continue;
        }
        let msg = header.msg_header();
        let job_idle_ns = idle.took(msg.t_send_ns);
        let span = tracing::debug_span!("job", kind = ?W::KIND, trace_id = msg.trace_id);
        let _enter = span.enter();
        let reply = worker.handle(worker_id, &header, sample.payload());
        drop(sample);
        W::send(results, reply, job_idle_ns)?;
        idle.replied();
        served += 1;
    }
    Ok(served)
}
