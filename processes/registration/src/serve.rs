//! The registration worker: jobs addressed to this worker in, results out on the shared result
//! service (`docs/architecture.md` §4), in the pool's one worker loop (`shared_types::pool_worker`). Generic over
//! the iceoryx2 service kind so tests run it in-process.

use std::time::Instant;

use iceoryx2::node::Node;
use iceoryx2::prelude::*;
use nalgebra::Point3;
use shared_types::Pose7;
use shared_types::ipc::{IpcError, Outbox, PortLimits};
use shared_types::messages::{
    FixedText, MaskedPoint, MsgHeader, RegisterRequestHeader, RegisterResult, Status, WorkerKind,
};
use shared_types::pool_worker::{PoolWorker, WorkerPorts};
use shared_types::services::ServiceNames;

use cloud::table::register_to_table;
use shared_types::config::RegistrationConfig;

/// The registration worker: mask-to-table registration behind the pool's job and result
/// services.
pub struct RegistrationWorker {
    /// Registration settings.
    pub options: RegistrationConfig,
}

impl<S: Service> PoolWorker<S> for RegistrationWorker {
    const KIND: WorkerKind = WorkerKind::Registration;
    type Header = RegisterRequestHeader;
    type Item = MaskedPoint;
    type Reply = RegisterResult;
    type Results = Outbox<S, RegisterResult, ()>;

    fn jobs_service(names: &ServiceNames, worker_id: u64) -> String {
        names.registration_jobs(worker_id)
    }

    fn open_results(
        node: &Node<S>,
        names: &ServiceNames,
        limits: &PortLimits,
    ) -> Result<Self::Results, IpcError> {
        Outbox::fixed(node, &names.registration_results(), limits)
    }

    fn flavour(&self) -> u32 {
        0
    }

    fn handle(
        &self,
        worker_id: u64,
        header: &RegisterRequestHeader,
        items: &[MaskedPoint],
    ) -> RegisterResult {
        handle_job(worker_id, header, items, &self.options)
    }

    fn send(
        results: &Self::Results,
        mut reply: RegisterResult,
        job_idle_ns: u64,
    ) -> Result<(), IpcError> {
        reply.job_idle_ns = job_idle_ns;
        reply.header.stamp();
        results.send(reply)
    }
}

/// One registration worker's ports.
pub type RegistrationPorts<S> = WorkerPorts<S, RegistrationWorker>;

/// The reply to one job: validated, registered, timed. A malformed job (lengths, non-finite
/// points, no or too few masked points) is `Rejected` with a one-line reason; a registration
/// whose result is not finite is `Failed`.
pub fn handle_job(
    worker_id: u64,
    header: &RegisterRequestHeader,
    points: &[MaskedPoint],
    options: &RegistrationConfig,
) -> RegisterResult {
    let start = Instant::now();
    let mut reply = RegisterResult {
        header: MsgHeader::reply_to(&header.header),
        worker_id,
        status: Status::Ok as u32,
        reserved: 0,
        transform: Pose7::IDENTITY,
        fitness: 0.0,
        rmse_m: 0.0,
        compute_ns: 0,
        job_idle_ns: 0,
        reason: FixedText::default(),
    };
    let outcome = header
        .validate(points)
        .map_err(|e| e.to_string())
        .and_then(|()| {
            let cloud: Vec<Point3<f64>> = points.iter().map(|m| Point3::from(m.p)).collect();
            let mask: Vec<bool> = points.iter().map(MaskedPoint::masked).collect();
            register_to_table(&cloud, &mask, options).map_err(|e| e.to_string())
        });
    match outcome {
        Err(why) => {
            tracing::warn!("rejected registration job {}: {why}", header.header.seq);
            reply.status = Status::Rejected as u32;
            reply.reason = FixedText::new(&why);
        }
        Ok(fit) => {
            let pose = Pose7::from_isometry(&fit.transform);
            if pose.validate("register.transform").is_err()
                || !fit.fitness.is_finite()
                || !fit.rmse_m.is_finite()
            {
                reply.status = Status::Failed as u32;
                reply.reason = FixedText::new("registration gave a non-finite transform");
            } else {
                reply.transform = pose;
                reply.fitness = fit.fitness;
                reply.rmse_m = fit.rmse_m;
            }
        }
    }
    reply.compute_ns = start.elapsed().as_nanos() as u64;
    reply
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use super::*;
    use cloud::synthetic::cuboid_surface;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use shared_types::clock::monotonic_ns;
    use shared_types::ipc::{Inbox, Outbox};
    use shared_types::pool::{PoolEvent, Registry};
    use shared_types::pool_worker::{run_worker, serve_pending};

    fn names(tag: &str) -> ServiceNames {
        ServiceNames::new(&format!(
            "rpo_test_registration_{tag}_{}_{}",
            std::process::id(),
            monotonic_ns()
        ))
    }

    /// A 6 × 5 × 4 cm cuboid resting on the table, its +x face masked.
    fn job_points() -> Vec<MaskedPoint> {
        let dims = [0.06, 0.05, 0.04];
        cuboid_surface(dims, 100, &mut ChaCha8Rng::seed_from_u64(50))
            .iter()
            .map(|p| {
                let at = Point3::new(p.x + 0.4, p.y + 0.02, p.z + dims[2] / 2.0);
                MaskedPoint::new(at.into(), (p.x - dims[0] / 2.0).abs() < 1e-9)
            })
            .collect()
    }

    fn job(target: u64, seq: u64, n: usize) -> RegisterRequestHeader {
        RegisterRequestHeader {
            header: MsgHeader::new(77, seq),
            target_worker: target,
            n_points: n as u32,
            reserved: 0,
        }
    }

    fn check_ok(reply: &RegisterResult, points: &[MaskedPoint]) {
        assert_eq!(reply.status, Status::Ok as u32, "{}", reply.reason.as_str());
        assert!(reply.fitness > 0.99, "{reply:?}");
        let t = reply.transform.to_isometry();
        for m in points {
            let z = (t * Point3::from(m.p)).z;
            assert!(z > -1e-3);
            if m.masked() {
                assert!(z.abs() < 1e-3, "{z}");
            }
        }
    }

    /// Over local services: a job addressed to the worker gets its transform, one for another
    /// worker is ignored, and a malformed one is answered `Rejected` with a reason.
    #[test]
    fn jobs_are_answered_and_bad_jobs_rejected() {
        let node = NodeBuilder::new().create::<local::Service>().unwrap();
        let names = names("serve");
        let limits = PortLimits::default();
        let results = Inbox::<local::Service, RegisterResult, ()>::fixed(
            &node,
            &names.registration_results(),
            &shared_types::pool::pool_limits(&limits),
        )
        .unwrap();
        let mut registry = Registry::open(&node, &names, &limits, Duration::from_secs(5)).unwrap();
        let worker = RegistrationWorker {
            options: RegistrationConfig::default(),
        };
        let ports =
            RegistrationPorts::<local::Service>::open(&node, &names, &limits, 9, &worker).unwrap();
        let events = registry.refresh().unwrap();
        assert!(
            matches!(&events[..], [PoolEvent::Joined(w)] if w.id == 9 && w.kind == WorkerKind::Registration)
        );
        let jobs_tx = Outbox::<local::Service, [MaskedPoint], RegisterRequestHeader>::slice(
            &node,
            &names.registration_jobs(9),
            &shared_types::pool::pool_limits(&limits),
            128,
        )
        .unwrap();
        let points = job_points();
        jobs_tx
            .send_slice(job(9, 1, points.len()), |h| h.header.stamp(), &points)
            .unwrap();
        jobs_tx
            .send_slice(job(10, 2, points.len()), |h| h.header.stamp(), &points)
            .unwrap();
        // Length mismatch: n_points says 5.
        jobs_tx
            .send_slice(job(9, 3, 5), |h| h.header.stamp(), &points)
            .unwrap();
        let mut unmasked = points.clone();
        unmasked
            .iter_mut()
            .take(98)
            .for_each(|m| m.set_masked(false));
        unmasked[98].set_masked(true);
        unmasked[99].set_masked(true);
        jobs_tx
            .send_slice(job(9, 4, 100), |h| h.header.stamp(), &unmasked)
            .unwrap();
        assert_eq!(serve_pending(&ports, &worker).unwrap(), 3);

        let mut replies = Vec::new();
        while let Some(s) = results.try_receive().unwrap() {
            replies.push(*s);
        }
        assert_eq!(replies.len(), 3);
        assert_eq!(replies[0].header.seq, 1);
        assert_eq!(replies[0].header.trace_id, 77);
        assert_eq!(replies[0].worker_id, 9);
        check_ok(&replies[0], &points);
        assert!(replies[0].compute_ns > 0);
        for (r, seq) in [(&replies[1], 3), (&replies[2], 4)] {
            assert_eq!(r.header.seq, seq);
            assert_eq!(r.status, Status::Rejected as u32);
            assert!(!r.reason.as_str().is_empty() && !r.reason.as_str().contains('\n'));
        }
        assert!(
            replies[2].reason.as_str().contains("masked"),
            "{}",
            replies[2].reason.as_str()
        );
    }

    /// The event loop itself, in a thread with its own node: it announces the worker, answers a
    /// job, and keeps beating.
    #[test]
    fn the_event_loop_serves_a_job() {
        let names = names("loop");
        let limits = PortLimits::default();
        let node = NodeBuilder::new().create::<local::Service>().unwrap();
        let results = Inbox::<local::Service, RegisterResult, ()>::fixed(
            &node,
            &names.registration_results(),
            &shared_types::pool::pool_limits(&limits),
        )
        .unwrap();
        let mut registry = Registry::open(&node, &names, &limits, Duration::from_secs(5)).unwrap();
        let worker_names = names.clone();
        // The worker thread runs until the test process ends (the loop stops only on a signal).
        std::thread::spawn(move || {
            let node = NodeBuilder::new().create::<local::Service>().unwrap();
            let worker = RegistrationWorker {
                options: RegistrationConfig::default(),
            };
            let mut ports = RegistrationPorts::<local::Service>::open(
                &node,
                &worker_names,
                &limits,
                21,
                &worker,
            )
            .unwrap();
            let _ = run_worker(&mut ports, &worker);
        });
        let deadline = Instant::now() + Duration::from_secs(10);
        while registry.alive(WorkerKind::Registration).count() == 0 {
            assert!(
                Instant::now() < deadline,
                "the worker never announced itself"
            );
            registry.refresh().unwrap();
            std::thread::sleep(Duration::from_millis(5));
        }
        let jobs_tx = Outbox::<local::Service, [MaskedPoint], RegisterRequestHeader>::slice(
            &node,
            &names.registration_jobs(21),
            &shared_types::pool::pool_limits(&limits),
            128,
        )
        .unwrap();
        let points = job_points();
        jobs_tx
            .send_slice(job(21, 5, points.len()), |h| h.header.stamp(), &points)
            .unwrap();
        let reply = results
            .wait_for(Duration::from_secs(10), |s| Some(**s))
            .unwrap();
        assert_eq!(reply.header.seq, 5);
        check_ok(&reply, &points);
    }
}
