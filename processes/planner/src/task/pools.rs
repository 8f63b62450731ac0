//! The planner's side of the worker pools (`docs/architecture.md` §4): the registry of live workers, one
//! dispatcher per kind of job, and the shared result inboxes. The event loop and every task
//! run keep them up to date through the one [`WorkerPools::refresh`].

use std::time::Duration;

use iceoryx2::node::Node;
use iceoryx2::prelude::*;
use shared_types::config::Config;
use shared_types::ipc::{Inbox, IpcError, scan_nodes};
use shared_types::messages::{
    Candidate, CandidatesHeader, MAX_MODEL_POINTS, MaskedPoint, Point3f, RegisterRequestHeader,
    RegisterResult, SampleRequestHeader, SamplerKind, WorkerKind,
};
use shared_types::pool::{Dispatcher, PoolEvent, Registry, pool_limits};
use shared_types::services::ServiceNames;

/// The live workers and the jobs addressed to them.
pub struct WorkerPools<S: Service> {
    names: ServiceNames,
    /// The live workers, learnt from their hellos.
    pub registry: Registry<S>,
    /// Sampler jobs in flight.
    pub samplers: Dispatcher<S, Point3f, SampleRequestHeader>,
    /// Registration jobs in flight.
    pub registrations: Dispatcher<S, MaskedPoint, RegisterRequestHeader>,
}

/// The shared result services of both pools.
pub struct ResultInboxes<S: Service> {
    /// Candidates from every sampler worker.
    pub candidates: Inbox<S, [Candidate], CandidatesHeader>,
    /// Subgoals from every registration worker.
    pub registered: Inbox<S, RegisterResult, ()>,
}

impl<S: Service> ResultInboxes<S> {
    /// Subscribes to both result services under the configured prefix.
    pub fn open(node: &Node<S>, config: &Config) -> Result<Self, IpcError> {
        let names = ServiceNames::new(&config.ipc.service_prefix);
        let pool = pool_limits(&config.port_limits());
        Ok(ResultInboxes {
            candidates: Inbox::slice(node, &names.sampler_results(), &pool)?,
            registered: Inbox::fixed(node, &names.registration_results(), &pool)?,
        })
    }
}

impl<S: Service> WorkerPools<S> {
    /// Opens the registry (hellos) under the configured prefix; job services are opened as
    /// workers join.
    pub fn open(node: &Node<S>, config: &Config) -> Result<Self, IpcError> {
        let names = ServiceNames::new(&config.ipc.service_prefix);
        let limits = config.port_limits();
        let p = &config.planner;
        let deadline = Duration::from_secs_f64(p.job_deadline_s);
        let pool = pool_limits(&limits);
        Ok(WorkerPools {
            registry: Registry::open(
                node,
                &names,
                &limits,
                Duration::from_secs_f64(p.worker_timeout_s),
            )?,
            samplers: Dispatcher::new(
                WorkerKind::Sampler,
                ServiceNames::sampler_jobs,
                &names,
                &pool,
                MAX_MODEL_POINTS,
                deadline,
            )
            .with_max_attempts(p.job_attempts),
            registrations: Dispatcher::new(
                WorkerKind::Registration,
                ServiceNames::registration_jobs,
                &names,
                &pool,
                MAX_MODEL_POINTS,
                deadline,
            )
            .with_max_attempts(p.job_attempts),
            names,
        })
    }

    /// Reads the workers' hellos: logs joins, hands a gone worker's jobs to others, and cleans
    /// the resources of dead workers (not of those that left cleanly).
    pub fn refresh(&mut self, node: &Node<S>) -> Result<(), IpcError> {
        let mut cleanup = false;
        for e in self.registry.refresh()? {
            match e {
                PoolEvent::Joined(w) => tracing::info!(
                    "{} worker {:016x} (pid {}) joined",
                    kind_name(w.kind, w.flavour),
                    w.id,
                    w.pid
                ),
                PoolEvent::Gone(w, why) => {
                    tracing::warn!(
                        "{} worker {:016x} (pid {}) gone: {why}",
                        kind_name(w.kind, w.flavour),
                        w.id,
                        w.pid
                    );
                    self.samplers
                        .worker_departed(node, &self.registry, w.id, why);
                    self.registrations
                        .worker_departed(node, &self.registry, w.id, why);
                    cleanup |= why.needs_cleanup();
                }
            }
        }
        if cleanup {
            // A dead worker's node, ports and shared memory are removed.
            let (_, cleaned) = scan_nodes::<S>(self.names.prefix());
            if cleaned > 0 {
                tracing::info!("cleaned the resources of {cleaned} dead node(s)");
            }
        }
        Ok(())
    }

    /// Sends queued jobs to workers that joined and re-sends overdue ones, in both pools.
    pub fn maintain(&mut self, node: &Node<S>) {
        self.samplers.maintain(node, &self.registry);
        self.registrations.maintain(node, &self.registry);
    }

    /// Jobs re-sent so far, both pools together.
    pub fn resent(&self) -> u64 {
        self.samplers.resent() + self.registrations.resent()
    }

    /// Drops every outstanding job of both pools (late answers are then ignored).
    pub fn cancel_all(&mut self) {
        self.samplers.cancel_all();
        self.registrations.cancel_all();
    }
}

/// A worker's kind as logs name it, e.g. `heuristic sampler`.
fn kind_name(kind: WorkerKind, flavour: u32) -> String {
    match kind {
        WorkerKind::Registration => "registration".into(),
        WorkerKind::Sampler => format!(
            "{} sampler",
            SamplerKind::from_code(flavour).map_or("unknown", |f| f.name())
        ),
    }
}
