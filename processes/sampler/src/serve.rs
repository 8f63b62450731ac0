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
use shared_types::pool::{IdleClock, WorkerAnnouncer};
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
        let pool = shared_types::pool::pool_limits(limits);
        let jobs = Inbox::slice(node, &names.sampler_jobs(worker_id), &pool)?;
        let results = Outbox::slice(node, &names.sampler_results(), &pool, RESULT_INITIAL_LEN)?;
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
    let mut idle = IdleClock::new();
    let result = event_loop(&[&jobs.listener], || {
        announcer.beat()?;
        serve_jobs(*worker_id, jobs, results, sampler, &mut idle).map(|_| ())
    });
    announcer.leave();
    result
}

/// Answers every pending job addressed to this worker; returns how many were answered.
pub fn serve_pending<S: Service>(
    ports: &SamplerPorts<S>,
    sampler: &Sampler,
) -> Result<usize, ServeError> {
    serve_jobs(
        ports.worker_id,
        &ports.jobs,
        &ports.results,
        sampler,
        &mut IdleClock::new(),
    )
}

fn serve_jobs<S: Service>(
    worker_id: u64,
    jobs: &Inbox<S, [Point3f], SampleRequestHeader>,
    results: &Outbox<S, [Candidate], CandidatesHeader>,
    sampler: &Sampler,
    idle: &mut IdleClock,
) -> Result<usize, ServeError> {
    let mut served = 0;
    while let Some(sample) = jobs.try_receive()? {
        let header = *sample.user_header();
        if header.target_worker != worker_id {
            continue;
        }
        let job_idle_ns = idle.took(header.header.t_send_ns);
        let span = tracing::debug_span!("sample", trace_id = header.header.trace_id);
        let _enter = span.enter();
        let (mut reply, candidates) = handle_job(sampler, worker_id, &header, sample.payload());
        drop(sample);
        reply.job_idle_ns = job_idle_ns;
        results.send_with(
            candidates.len(),
            reply,
            |h| h.header.stamp(),
            |i| candidates[i],
        )?;
        idle.replied();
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
        job_idle_ns: 0,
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

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use robot::RobotModel;
    use shared_types::clock::monotonic_ns;
    use shared_types::messages::SamplerFlavour;
    use shared_types::pool::{PoolEvent, Registry};

    use super::*;
    use crate::synthetic::{cuboid_cloud, resting_pose};
    use crate::{SamplerKind, SamplerOptions};

    type Client = (
        Outbox<local::Service, [Point3f], SampleRequestHeader>,
        Inbox<local::Service, [Candidate], CandidatesHeader>,
    );

    fn setup(tag: &str) -> (Node<local::Service>, ServiceNames, PortLimits) {
        let node = NodeBuilder::new().create::<local::Service>().unwrap();
        let prefix = format!(
            "rpo_test_sampler_{tag}_{}_{}",
            std::process::id(),
            monotonic_ns()
        );
        (node, ServiceNames::new(&prefix), PortLimits::default())
    }

    fn client(
        node: &Node<local::Service>,
        names: &ServiceNames,
        limits: &PortLimits,
        id: u64,
    ) -> Client {
        (
            Outbox::slice(
                node,
                &names.sampler_jobs(id),
                &shared_types::pool::pool_limits(limits),
                128,
            )
            .unwrap(),
            Inbox::slice(
                node,
                &names.sampler_results(),
                &shared_types::pool::pool_limits(limits),
            )
            .unwrap(),
        )
    }

    fn request(target: u64, seq: u64, cloud: &[Point3f]) -> SampleRequestHeader {
        SampleRequestHeader {
            header: MsgHeader::new(77, seq),
            target_worker: target,
            skill: SkillKind::PushRight as u32,
            n_candidates: 8,
            n_points: cloud.len() as u32,
            seed: 3,
            ..Default::default()
        }
    }

    #[test]
    fn a_job_is_answered_and_a_bad_one_rejected() {
        let (node, names, limits) = setup("serve");
        let mut registry = Registry::open(&node, &names, &limits, Duration::from_secs(5)).unwrap();
        let sampler = Sampler::new(
            SamplerKind::Heuristic,
            &RobotModel::bundled().unwrap(),
            SamplerOptions::default(),
        )
        .unwrap();
        let flavour = SamplerKind::Heuristic.flavour() as u32;
        let ports = SamplerPorts::open(&node, &names, &limits, 42, flavour).unwrap();
        let events = registry.refresh().unwrap();
        assert!(matches!(&events[..], [PoolEvent::Joined(w)] if w.id == 42
                && w.flavour == SamplerFlavour::Heuristic as u32));
        let (jobs_tx, results_rx) = client(&node, &names, &limits, 42);
        let dims = [0.08, 0.1, 0.09];
        let cloud = cuboid_cloud(&dims, &resting_pose(&dims, 0.3, -0.2, 0.2), 100, 0.001, 1);

        // A good job, one for another worker (ignored), a malformed one.
        jobs_tx
            .send_slice(request(42, 1, &cloud), |h| h.header.stamp(), &cloud)
            .unwrap();
        jobs_tx
            .send_slice(request(7, 2, &cloud), |h| h.header.stamp(), &cloud)
            .unwrap();
        let mut bad = request(42, 3, &cloud);
        bad.n_points = 5;
        jobs_tx
            .send_slice(bad, |h| h.header.stamp(), &cloud)
            .unwrap();
        assert_eq!(serve_pending(&ports, &sampler).unwrap(), 2);

        let (reply, candidates) = results_rx
            .wait_for(Duration::from_secs(1), |s| {
                Some((*s.user_header(), s.payload().to_vec()))
            })
            .unwrap();
        assert_eq!(reply.header.trace_id, 77);
        assert_eq!(reply.header.seq, 1);
        assert_eq!(reply.worker_id, 42);
        assert_eq!(reply.status, Status::Ok as u32);
        assert_eq!(reply.n_candidates as usize, candidates.len());
        assert_eq!(candidates.len(), 8);
        assert!(reply.compute_ns > 0);
        assert!(reply.header.t_send_ns >= reply.header.t_origin_ns);
        for c in &candidates {
            c.validate(cloud.len()).unwrap();
            assert_eq!(c.has_transform, 1);
        }
        // The same job and seed, served directly, gives the same candidates.
        let (_, again) = handle_job(&sampler, 42, &request(42, 1, &cloud), &cloud);
        assert_eq!(again, candidates);

        let (reply, n) = results_rx
            .wait_for(Duration::from_secs(1), |s| {
                Some((*s.user_header(), s.payload().len()))
            })
            .unwrap();
        assert_eq!(reply.header.seq, 3);
        assert_eq!(reply.status, Status::Rejected as u32);
        assert_eq!((reply.n_candidates, n), (0, 0));
        assert!(
            results_rx.try_receive().unwrap().is_none(),
            "nothing for worker 7's job"
        );
    }

    #[test]
    fn malformed_headers_are_rejected_not_panicked_on() {
        let sampler = Sampler::new(
            SamplerKind::Uniform,
            &RobotModel::bundled().unwrap(),
            SamplerOptions::default(),
        )
        .unwrap();
        let dims = [0.08, 0.1, 0.09];
        let cloud = cuboid_cloud(&dims, &resting_pose(&dims, 0.4, 0.0, 0.0), 100, 0.0, 1);
        let good = request(1, 1, &cloud);
        let mut nan = cloud.clone();
        nan[0].z = f32::INFINITY;
        let mut cases = vec![
            (SampleRequestHeader { skill: 99, ..good }, cloud.clone()),
            (
                SampleRequestHeader {
                    n_candidates: 0,
                    ..good
                },
                cloud.clone(),
            ),
            (
                SampleRequestHeader {
                    n_candidates: 5000,
                    ..good
                },
                cloud.clone(),
            ),
            (good, nan),
            (
                SampleRequestHeader {
                    n_points: 0,
                    ..good
                },
                Vec::new(),
            ),
        ];
        let mut to_go = good;
        to_go.has_transform_to_go = 1;
        to_go.transform_to_go.quat_xyzw = [0.0, 0.0, 0.0, 3.0];
        cases.push((to_go, cloud.clone()));
        for (header, points) in cases {
            let (reply, candidates) = handle_job(&sampler, 1, &header, &points);
            assert_eq!(reply.status, Status::Rejected as u32, "{header:?}");
            assert!(candidates.is_empty());
        }
        // A valid job on a cloud with nothing to grasp fails, with a reply.
        let flat: Vec<Point3f> = (0..64)
            .map(|i| Point3f::new(0.4 + (i % 8) as f32 * 0.01, (i / 8) as f32 * 0.01, 0.05))
            .collect();
        let header = SampleRequestHeader {
            skill: SkillKind::Grasp as u32,
            n_points: flat.len() as u32,
            ..good
        };
        let (reply, candidates) = handle_job(&sampler, 1, &header, &flat);
        assert_eq!(reply.status, Status::Failed as u32);
        assert!(candidates.is_empty());
    }
}
