//! The sampler worker: jobs addressed to this worker in, candidates out on the shared result
//! service, in the pool's one worker loop (`shared_types::pool_worker`). Generic over the
//! iceoryx2 service kind so tests run it in-process.

use std::time::Instant;

use iceoryx2::node::Node;
use iceoryx2::prelude::*;
use shared_types::ipc::{IpcError, Outbox, PortLimits};
use shared_types::messages::{
    Candidate, CandidatesHeader, MsgHeader, Point3f, SampleRequestHeader, SkillKind, Status,
    WorkerKind,
};
use shared_types::pool_worker::{PoolWorker, WorkerPorts};
use shared_types::services::ServiceNames;

use crate::candidate_sampler::CandidateSampler;
use crate::job::SampleJob;

/// Initial room of the result publisher's slices (candidates).
const RESULT_INITIAL_LEN: usize = 64;

/// The sampler worker: a [`CandidateSampler`] behind the pool's job and result services.
pub struct SamplerWorker<'a> {
    /// The sampler that answers the jobs.
    pub sampler: &'a dyn CandidateSampler,
}

impl<S: Service> PoolWorker<S> for SamplerWorker<'_> {
    const KIND: WorkerKind = WorkerKind::Sampler;
    type Header = SampleRequestHeader;
    type Item = Point3f;
    type Reply = (CandidatesHeader, Vec<Candidate>);
    type Results = Outbox<S, [Candidate], CandidatesHeader>;

    fn jobs_service(names: &ServiceNames, worker_id: u64) -> String {
        names.sampler_jobs(worker_id)
    }

    fn open_results(
        node: &Node<S>,
        names: &ServiceNames,
        limits: &PortLimits,
    ) -> Result<Self::Results, IpcError> {
        Outbox::slice(node, &names.sampler_results(), limits, RESULT_INITIAL_LEN)
    }

    fn flavour(&self) -> u32 {
        self.sampler.kind() as u32
    }

    fn handle(
        &self,
        worker_id: u64,
        header: &SampleRequestHeader,
        items: &[Point3f],
    ) -> Self::Reply {
        handle_job(self.sampler, worker_id, header, items)
    }

    fn send(
        results: &Self::Results,
        (mut reply, candidates): Self::Reply,
        job_idle_ns: u64,
    ) -> Result<(), IpcError> {
        reply.job_idle_ns = job_idle_ns;
        results.send_with(
            candidates.len(),
            reply,
            |h| h.header.stamp(),
            |i| candidates[i],
        )
    }
}

/// One sampler worker's ports.
pub type SamplerPorts<'a, S> = WorkerPorts<S, SamplerWorker<'a>>;

/// The reply to one job: validated, sampled, timed. A malformed job is `Rejected`, a job whose
/// cloud shows nothing to sample on `Failed`; both with no candidates.
pub fn handle_job(
    sampler: &dyn CandidateSampler,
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
        sampler.sample(&SampleJob {
            skill,
            cloud: points,
            n_candidates: header.n_candidates as usize,
            transform_to_go: header.transform_to_go(),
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
    if let Some(i) = points.iter().position(|p| !p.is_finite()) {
        return Err(format!("sample.points[{i}] is not finite"));
    }
    SkillKind::from_code(header.skill).ok_or_else(|| format!("unknown skill {}", header.skill))
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use nalgebra::Isometry3;
    use shared_types::clock::monotonic_ns;
    use shared_types::messages::SamplerKind;
    use shared_types::pool::{PoolEvent, Registry};

    use super::*;
    use crate::synthetic::{cuboid_cloud, resting_pose};
    use shared_types::ipc::Inbox;
    use shared_types::pool_worker::serve_pending;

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
        let sampler = crate::tests::sampler(SamplerKind::Heuristic);
        let worker = SamplerWorker {
            sampler: sampler.as_ref(),
        };
        let ports = SamplerPorts::open(&node, &names, &limits, 42, &worker).unwrap();
        let events = registry.refresh().unwrap();
        assert!(matches!(&events[..], [PoolEvent::Joined(w)] if w.id == 42
                && w.flavour == SamplerKind::Heuristic as u32));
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
        assert_eq!(serve_pending(&ports, &worker).unwrap(), 2);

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
            assert!(c.transform().is_some());
        }
        // The same job and seed, served directly, gives the same candidates.
        let (_, again) = handle_job(sampler.as_ref(), 42, &request(42, 1, &cloud), &cloud);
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
        let sampler = crate::tests::sampler(SamplerKind::Uniform);
        let sampler = sampler.as_ref();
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
        to_go.set_transform_to_go(Some(&Isometry3::identity()));
        to_go.transform_to_go.quat_xyzw = [0.0, 0.0, 0.0, 3.0];
        cases.push((to_go, cloud.clone()));
        for (header, points) in cases {
            let (reply, candidates) = handle_job(sampler, 1, &header, &points);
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
        let (reply, candidates) = handle_job(sampler, 1, &header, &flat);
        assert_eq!(reply.status, Status::Failed as u32);
        assert!(candidates.is_empty());
    }
}
