//! The sampler worker's ports and event loop: jobs addressed to this worker in, candidates out
//! on the shared result service. Generic over the iceoryx2 service kind so tests run it
//! in-process.

use std::time::Instant;

use iceoryx2::node::Node;
use iceoryx2::prelude::*;
use nalgebra::Isometry3;
use shared_types::ipc::{Inbox, IpcError, Outbox, PortLimits, event_loop};
use shared_types::messages::{
    Candidate, CandidatesHeader, MsgHeader, Point3f, SampleRequestHeader, SkillKind, Status,
    WorkerKind,
};
use shared_types::pool::WorkerAnnouncer;
use shared_types::services::ServiceNames;
use thiserror::Error;

use crate::{SampleJob, Sampler};

/// Initial room of the result publisher's slices (candidates).
const RESULT_INITIAL_LEN: usize = 64;

/// Failures of the event loop itself (bad jobs are answered, not raised).
#[derive(Debug, Error)]
pub enum ServeError {
    /// Transport failure.
    #[error(transparent)]
    Ipc(#[from] IpcError),
}

/// One sampler worker's ports.
pub struct SamplerPorts<S: Service> {
    worker_id: u64,
    /// Jobs addressed to this worker.
    pub jobs: Inbox<S, [Point3f], SampleRequestHeader>,
    /// Candidates of all sampler workers.
    pub results: Outbox<S, [Candidate], CandidatesHeader>,
    /// The worker's hello and heartbeat.
    pub announcer: WorkerAnnouncer<S>,
}

impl<S: Service> SamplerPorts<S> {
    /// Opens the job inbox and the result outbox, then announces the worker (so no job sent
    /// after the hello is missed).
    pub fn open(
        node: &Node<S>,
        names: &ServiceNames,
        limits: &PortLimits,
        worker_id: u64,
        flavour: u32,
    ) -> Result<Self, IpcError> {
        let jobs = Inbox::slice(node, &names.sampler_jobs(worker_id), limits)?;
        let results = Outbox::slice(node, &names.sampler_results(), limits, RESULT_INITIAL_LEN)?;
        let mut announcer =
            WorkerAnnouncer::open(node, names, limits, worker_id, WorkerKind::Sampler, flavour)?;
        announcer.announce()?;
        Ok(SamplerPorts {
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
pub fn run<S: Service>(ports: &mut SamplerPorts<S>, sampler: &Sampler) -> Result<(), ServeError>
where
    iceoryx2::port::listener::Listener<S>: SynchronousMultiplexing,
{
    let SamplerPorts {
        worker_id,
        jobs,
        results,
        announcer,
    } = ports;
    let result = event_loop(&[&jobs.listener], || {
        announcer.beat()?;
        serve_jobs(*worker_id, jobs, results, sampler).map(|_| ())
    });
    announcer.leave();
    result
}

/// Answers every pending job addressed to this worker; returns how many were answered.
pub fn serve_pending<S: Service>(
    ports: &SamplerPorts<S>,
    sampler: &Sampler,
) -> Result<usize, ServeError> {
    serve_jobs(ports.worker_id, &ports.jobs, &ports.results, sampler)
}

fn serve_jobs<S: Service>(
    worker_id: u64,
    jobs: &Inbox<S, [Point3f], SampleRequestHeader>,
    results: &Outbox<S, [Candidate], CandidatesHeader>,
    sampler: &Sampler,
) -> Result<usize, ServeError> {
    let mut served = 0;
    while let Some(sample) = jobs.try_receive()? {
        let header = *sample.user_header();
        if header.target_worker != worker_id {
            continue;
        }
        let span = tracing::debug_span!("sample", trace_id = header.header.trace_id);
        let _enter = span.enter();
        let (reply, candidates) = handle_job(sampler, worker_id, &header, sample.payload());
        drop(sample);
        results.send_with(
            candidates.len(),
            reply,
            |h| h.header.stamp(),
            |i| candidates[i],
        )?;
        served += 1;
    }
    Ok(served)
}

/// The reply to one job: validated, sampled, timed. A malformed job is `Rejected`, a job whose
/// cloud shows nothing to sample on `Failed`; both with no candidates.
pub fn handle_job(
    sampler: &Sampler,
    worker_id: u64,
    header: &SampleRequestHeader,
    points: &[Point3f],
) -> (CandidatesHeader, Vec<Candidate>) {
    let start = Instant::now();
    let mut reply = CandidatesHeader {
        header: MsgHeader::reply_to(&header.header),
        worker_id,
        status: Status::Ok as u32,
        n_candidates: 0,
        compute_ns: 0,
    };
    let outcome = validate(header, points).map(|skill| {
        let transform_to_go: Option<Isometry3<f64>> =
            (header.has_transform_to_go == 1).then(|| header.transform_to_go.to_isometry());
        sampler.sample(&SampleJob {
            skill,
            cloud: points,
            n_candidates: header.n_candidates as usize,
            transform_to_go,
            seed: header.seed,
        })
    });
    let candidates = match outcome {
        Err(why) => {
            tracing::warn!("rejected sample job {}: {why}", header.header.seq);
            reply.status = Status::Rejected as u32;
            Vec::new()
        }
        Ok(Err(e)) => {
            tracing::debug!("sample job {} gave no candidates: {e}", header.header.seq);
            reply.status = Status::Failed as u32;
            Vec::new()
        }
        Ok(Ok(candidates)) => candidates
            .into_iter()
            .filter(|c| match c.validate(points.len()) {
                Ok(()) => true,
                Err(e) => {
                    tracing::warn!("dropped an invalid candidate: {e}");
                    false
                }
            })
            .collect(),
    };
    reply.n_candidates = candidates.len() as u32;
    reply.compute_ns = start.elapsed().as_nanos() as u64;
    (reply, candidates)
}

fn validate(header: &SampleRequestHeader, points: &[Point3f]) -> Result<SkillKind, String> {
    header.validate(points.len()).map_err(|e| e.to_string())?;
    if header.has_transform_to_go > 1 {
        return Err(format!(
            "sample.has_transform_to_go is {}, allowed 0 or 1",
            header.has_transform_to_go
        ));
    }
    if let Some(i) = points.iter().position(|p| !p.is_finite()) {
        return Err(format!("sample.points[{i}] is not finite"));
    }
    SkillKind::from_code(header.skill).ok_or_else(|| format!("unknown skill {}", header.skill))
}
