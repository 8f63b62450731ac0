//! The planner process's event loop: keeps the camera's latest clouds, learns sampler and
//! registration workers from their hellos, and serves planning tasks one at a time — a
//! [`crate::task::TaskRun`] of the tree search fed by the worker pools, then the plan's
//! execution in the simulator. Generic over the iceoryx2 service kind.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use iceoryx2::identifiers::UniqueNodeId;
use iceoryx2::node::Node;
use iceoryx2::prelude::*;
use nalgebra::Point3;
use shared_types::Pose7;
use shared_types::clock::monotonic_ns;
use shared_types::config::Config;
use shared_types::ipc::{Inbox, IpcError, Outbox};
use shared_types::messages::{
    CloudHeader, ContactSample, ExecuteHeader, ExecuteResultHeader, FixedText, JointWaypoint,
    MsgHeader, PlanRequest, PlanResultHeader, PlanStep, Point3f, SkillKind, Status,
};
use shared_types::peer::Peer;
use shared_types::services::ServiceNames;
use shared_types::throttle::{Throttle, suppressed_note};
use thiserror::Error;

use crate::search::{CheckPool, PlannedStep, concatenate};
use crate::skills::MotionPlanner;
use crate::task::{
    ResultInboxes, TASK_TICK, TaskEnd, TaskError, TaskPorts, TaskReport, TaskRun, TaskSettings,
    WorkerPools,
};

/// Failures of the event loop itself (bad tasks are answered, not raised).
#[derive(Debug, Error)]
pub enum ServeError {
    /// Transport failure.
    #[error(transparent)]
    Ipc(#[from] IpcError),
}

/// Gap between consecutive steps of an executed plan (s).
const STEP_GAP_S: f64 = 0.1;
/// Settle time after the last step before the final pose is read (s).
const SETTLE_AFTER_S: f64 = 0.5;
/// Clouds kept for tasks that arrive after their cloud.
const CLOUD_CACHE: usize = 8;

struct StoredCloud {
    trace_id: u64,
    points: Vec<Point3<f64>>,
    hop_ns: u64,
}

/// The inbox of planning tasks (kept apart from [`Planner`] so the event loop can wait on it
/// while the planner works).
pub struct Tasks<S: Service> {
    rx: Inbox<S, PlanRequest, ()>,
    cloud_rx: Inbox<S, [Point3f], CloudHeader>,
}

impl<S: Service> Tasks<S> {
    /// Subscribes to planning tasks.
    pub fn open(node: &Node<S>, config: &Config) -> Result<Self, IpcError> {
        let names = ServiceNames::new(&config.ipc.service_prefix);
        let limits = config.port_limits();
        Ok(Tasks {
            rx: Inbox::fixed(node, &names.plan_request(), &limits)?,
            cloud_rx: Inbox::slice(node, &names.cloud(), &limits)?,
        })
    }
}

/// The planner's ports, pools and state.
pub struct Planner<S: Service> {
    config: Config,
    motion: MotionPlanner,
    checks: CheckPool,
    result_tx: Outbox<S, [ContactSample], PlanResultHeader>,
    results: ResultInboxes<S>,
    exec_tx: Outbox<S, [JointWaypoint], ExecuteHeader>,
    exec_rx: Inbox<S, [ContactSample], ExecuteResultHeader>,
    pools: WorkerPools<S>,
    clouds: VecDeque<StoredCloud>,
    exec_seq: u64,
    camera: Peer<S>,
    simulator: Peer<S>,
    rejected_clouds: Throttle,
    rejected_tasks: Throttle,
}

impl<S: Service> Planner<S>
where
    iceoryx2::port::listener::Listener<S>: SynchronousMultiplexing,
{
    /// Opens every port under the configured prefix; tasks check candidates with `motion` on
    /// the threads of `checks`.
    pub fn open(
        node: &Node<S>,
        config: &Config,
        motion: MotionPlanner,
        checks: CheckPool,
    ) -> Result<Self, IpcError> {
        let names = ServiceNames::new(&config.ipc.service_prefix);
        let limits = config.port_limits();
        Ok(Planner {
            result_tx: Outbox::slice(node, &names.plan_result(), &limits, 4096)?,
            results: ResultInboxes::open(node, config)?,
            exec_tx: Outbox::slice(node, &names.execute_request(), &limits, 4096)?,
            exec_rx: Inbox::slice(node, &names.execute_result(), &limits)?,
            pools: WorkerPools::open(node, config)?,
            config: config.clone(),
            motion,
            checks,
            clouds: VecDeque::new(),
            exec_seq: 0,
            camera: Peer::new(names.node_name("camera")),
            simulator: Peer::new(names.node_name("simulator")),
            rejected_clouds: Throttle::for_rejections(),
            rejected_tasks: Throttle::for_rejections(),
        })
    }

    /// Serves tasks until the process is asked to stop (SIGINT / SIGTERM).
    pub fn run(&mut self, node: &Node<S>, tasks: &Tasks<S>) -> Result<(), ServeError> {
        shared_types::ipc::event_loop(&[&tasks.rx.listener, &tasks.cloud_rx.listener], || {
            self.on_wake(node, tasks)
        })
    }

    /// Handles whatever is pending: pool changes, clouds, tasks.
    pub fn on_wake(&mut self, node: &Node<S>, tasks: &Tasks<S>) -> Result<(), ServeError> {
        self.pools.refresh(node)?;
        self.store_clouds(tasks)?;
        while let Some(sample) = tasks.rx.try_receive()? {
            let request = *sample;
            drop(sample);
            let span = tracing::info_span!("task", trace_id = request.header.trace_id);
            let _enter = span.enter();
            let (header, contacts) = self.run_task(node, tasks, &request);
            self.result_tx.send_with(
                contacts.len(),
                header,
                |h| h.header.stamp(),
                |i| contacts[i],
            )?;
            self.pools.refresh(node)?;
        }
        Ok(())
    }

    fn store_clouds(&mut self, tasks: &Tasks<S>) -> Result<(), IpcError> {
        receive_clouds(
            &tasks.cloud_rx,
            &mut self.camera,
            &mut self.clouds,
            &mut self.rejected_clouds,
        )
    }

    /// The cloud of `trace_id`, waiting for it up to the request deadline.
    fn cloud_for(
        &mut self,
        tasks: &Tasks<S>,
        trace_id: u64,
    ) -> Result<(Vec<Point3<f64>>, u64), TaskError> {
        let deadline = Instant::now() + self.config.request_timeout();
        loop {
            self.store_clouds(tasks)?;
            if let Some(c) = self.clouds.iter().rev().find(|c| c.trace_id == trace_id) {
                return Ok((c.points.clone(), c.hop_ns));
            }
            if shared_types::stop::requested() {
                return Err(TaskError::Interrupted);
            }
            let now = Instant::now();
            if now >= deadline {
                return Err(TaskError::NoCloud {
                    trace_id,
                    timeout_s: self.config.ipc.request_timeout_s,
                });
            }
            let _ = tasks
                .cloud_rx
                .listener
                .timed_wait(|_| {}, (deadline - now).min(TASK_TICK));
        }
    }

    /// Plans (and executes) one task; always returns an answer.
    fn run_task(
        &mut self,
        node: &Node<S>,
        tasks: &Tasks<S>,
        request: &PlanRequest,
    ) -> (PlanResultHeader, Vec<ContactSample>) {
        let mut out = PlanResultHeader {
            header: MsgHeader::reply_to(&request.header),
            status: Status::Ok as u32,
            ..Default::default()
        };
        let answer = |mut out: PlanResultHeader, status: Status, why: &str| {
            out.status = status as u32;
            out.reason = FixedText::new(why);
            (out, Vec::new())
        };
        let fail = |out: PlanResultHeader, status: Status, why: &dyn std::fmt::Display| {
            let why = why.to_string();
            tracing::warn!("task {:#x}: {why}", out.header.trace_id);
            answer(out, status, &why)
        };
        if let Err(e) = request.validate() {
            // Malformed requests are answered every time but logged a few times a window.
            if let Some(skipped) = self.rejected_tasks.admit() {
                tracing::warn!(
                    "rejected task {:#x}: {e}{}",
                    out.header.trace_id,
                    suppressed_note(skipped)
                );
            }
            return answer(out, Status::Rejected, &e.to_string());
        }
        let started = Instant::now();
        let (cloud, hop_ns) = match self.cloud_for(tasks, request.header.trace_id) {
            Ok(c) => c,
            Err(e) => return fail(out, Status::Failed, &e),
        };
        out.timings.cloud_hop_ns = hop_ns;
        let skeleton = match request.skills() {
            Ok(s) => s,
            Err(e) => return fail(out, Status::Rejected, &e),
        };
        let report = self.plan(node, tasks, request, &skeleton, cloud, started);
        out.timings.planning_ns = started.elapsed().as_nanos() as u64;
        let mut dropped = None;
        let end = report.and_then(|r| {
            out.samples = r.samples;
            out.nodes = r.nodes as u64;
            r.counters.write_to(&mut out.timings);
            dropped = r.counters.first_dropped.clone();
            r.end
        });
        // A task that ends without a plan names the poison jobs it dropped, if any.
        let stopped = |stop: &dyn std::fmt::Display| match &dropped {
            Some(first) => format!(
                "{stop}; {} job(s) dropped as poison, the first: {first}",
                out.timings.dropped_jobs
            ),
            None => stop.to_string(),
        };
        let steps = match end {
            Ok(TaskEnd::Solved(steps)) => steps,
            Ok(TaskEnd::Stopped(stop)) if stop.status() == Status::Ok => {
                out.reason = FixedText::new(&stopped(&stop));
                return (out, Vec::new());
            }
            Ok(TaskEnd::Stopped(stop)) => {
                let why = stopped(&stop);
                return fail(out, stop.status(), &why);
            }
            Err(e) => return fail(out, Status::Failed, &e),
        };
        write_steps(&mut out, &steps);
        tracing::info!(
            "planned {} step(s) in {:.2} s with {} samples",
            steps.len(),
            started.elapsed().as_secs_f64(),
            out.samples
        );
        if request.execute != 1 {
            return (out, Vec::new());
        }
        let waypoints = concatenate(&steps, STEP_GAP_S);
        match self.execute(request, &waypoints, &mut out) {
            Ok(contacts) => (out, contacts),
            Err(why) => {
                out.reason = FixedText::new(&why.to_string());
                tracing::warn!("execution failed: {why}");
                (out, Vec::new())
            }
        }
    }

    /// The tree search of one task over the worker pools, its budget counted from `started`.
    fn plan(
        &mut self,
        node: &Node<S>,
        tasks: &Tasks<S>,
        request: &PlanRequest,
        skeleton: &[SkillKind],
        cloud: Vec<Point3<f64>>,
        started: Instant,
    ) -> Result<TaskReport, TaskError> {
        let settings = TaskSettings::new(&self.config.planner, request);
        let Planner {
            motion,
            checks,
            pools,
            results,
            clouds,
            camera,
            rejected_clouds,
            ..
        } = self;
        let ports = TaskPorts {
            node,
            pools,
            results,
            checks,
        };
        // A cloud of another scene after the task's own: the scene was reset, the driver gave up
        // on the task (the simulator would refuse its plan as a stale scene anyway).
        let trace_id = request.header.trace_id;
        let mut abandoned = || {
            receive_clouds(&tasks.cloud_rx, camera, clouds, rejected_clouds).ok()?;
            superseding_scene(clouds, trace_id)
        };
        Ok(
            TaskRun::new(ports, motion, skeleton, cloud, settings, started)?
                .abandoned_when(&mut abandoned)
                .run(),
        )
    }

    /// Sends the plan to the simulator and fills in its report.
    fn execute(
        &mut self,
        request: &PlanRequest,
        waypoints: &[JointWaypoint],
        out: &mut PlanResultHeader,
    ) -> Result<Vec<ContactSample>, TaskError> {
        self.exec_seq += 1;
        let header = execute_header(request, self.exec_seq, waypoints.len());
        let clock = Instant::now();
        self.exec_tx
            .send_slice(header, |h| h.header.stamp(), waypoints)?;
        let duration = waypoints.last().map_or(0.0, |w| w.t_s) + SETTLE_AFTER_S;
        let timeout = self.config.request_timeout() + Duration::from_secs_f64(duration);
        let simulator = &mut self.simulator;
        let (result, contacts) = self
            .exec_rx
            .wait_for(timeout, |s| {
                let h = s.user_header();
                let ours = h.header.trace_id == header.header.trace_id
                    && h.header.seq == header.header.seq;
                // A result with the right numbers from another node is a forgery: ignored.
                (ours && from_peer(simulator, &s.header().node_id(), "execute result"))
                    .then(|| (*h, s.payload().to_vec()))
            })
            .map_err(TaskError::SimulatorSilent)?;
        out.timings.execute_round_trip_ns = clock.elapsed().as_nanos() as u64;
        out.timings.execute_compute_ns = result.compute_ns;
        if result.status != Status::Ok as u32 {
            return Err(TaskError::SimulatorFailed {
                reason: result.reason.as_str().to_string(),
            });
        }
        if contacts.len() != result.n_samples as usize {
            return Err(TaskError::ContactCountMismatch);
        }
        out.set_executed(true);
        out.start_pose = result.start_pose;
        out.final_pose = result.final_pose;
        out.max_object_speed_mps = result.max_object_speed_mps;
        out.lowest_z_m = result.lowest_z_m;
        out.n_contacts = contacts.len() as u32;
        Ok(contacts)
    }
}

/// Reads the clouds waiting in `rx` into `clouds` (the newest [`CLOUD_CACHE`] kept), logging
/// rejected ones a few times per window.
fn receive_clouds<S: Service>(
    rx: &Inbox<S, [Point3f], CloudHeader>,
    camera: &mut Peer<S>,
    clouds: &mut VecDeque<StoredCloud>,
    rejected: &mut Throttle,
) -> Result<(), IpcError> {
    while let Some(sample) = rx.try_receive()? {
        let header = *sample.user_header();
        let hop_ns = monotonic_ns().saturating_sub(header.header.t_send_ns);
        let checked = camera
            .accepts(&sample.header().node_id())
            .and_then(|()| header.validate(sample.payload()).map_err(|e| e.to_string()));
        if let Err(e) = checked {
            if let Some(skipped) = rejected.admit() {
                tracing::warn!("rejected cloud: {e}{}", suppressed_note(skipped));
            }
            continue;
        }
        let n = header.n_sampled as usize;
        let points = sample.payload()[..n].iter().map(Point3::from).collect();
        clouds.push_back(StoredCloud {
            trace_id: header.header.trace_id,
            points,
            hop_ns,
        });
        while clouds.len() > CLOUD_CACHE {
            clouds.pop_front();
        }
    }
    Ok(())
}

/// Whether `from` is `peer`'s node; a message from another is logged and ignored.
fn from_peer<S: Service>(peer: &mut Peer<S>, from: &UniqueNodeId, what: &str) -> bool {
    match peer.accepts(from) {
        Ok(()) => true,
        Err(why) => {
            tracing::warn!("ignored an {what}: {why}");
            false
        }
    }
}

/// The scene that replaced the one of trace `trace_id`, if the newest cloud is of another scene
/// (every reset, and every execution, is followed by a cloud of the scene it leaves).
fn superseding_scene(clouds: &VecDeque<StoredCloud>, trace_id: u64) -> Option<u64> {
    clouds.back().map(|c| c.trace_id).filter(|t| *t != trace_id)
}

/// The execute request of `request`'s plan: it may run only on the scene the task's cloud was
/// taken of (the scene id is the task's trace id, the reset's), never on a later one.
fn execute_header(request: &PlanRequest, seq: u64, n_waypoints: usize) -> ExecuteHeader {
    let header = MsgHeader {
        seq,
        ..MsgHeader::reply_to(&request.header)
    };
    ExecuteHeader::new(
        header,
        request.header.trace_id,
        n_waypoints,
        None,
        SETTLE_AFTER_S,
    )
}

/// Fills in the plan result's steps from a found plan.
fn write_steps(out: &mut PlanResultHeader, steps: &[PlannedStep]) {
    out.set_planned(true);
    out.n_steps = steps.len() as u32;
    let pose = |p: &Option<nalgebra::Isometry3<f64>>| {
        p.as_ref().map_or(Pose7::IDENTITY, Pose7::from_isometry)
    };
    for (slot, s) in out.steps.iter_mut().zip(steps) {
        *slot = PlanStep {
            skill: s.params.skill as u32,
            n_waypoints: s.plan.waypoints.len() as u32,
            palm_right: pose(&s.params.palm_right),
            palm_left: pose(&s.params.palm_left),
            transform: Pose7::from_isometry(&s.params.transform),
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plan_is_executed_only_on_the_scene_its_task_was_asked_for() {
        let request = PlanRequest {
            header: MsgHeader::new(0xabc, 3),
            ..Default::default()
        };
        let header = execute_header(&request, 7, 12);
        assert_eq!(
            header.scene_id, 0xabc,
            "the scene id is the task's trace id"
        );
        assert_eq!(header.header.trace_id, 0xabc);
        assert_eq!(header.header.seq, 7);
        assert_eq!(header.n_waypoints, 12);
        assert!(
            header.reset_to().is_none(),
            "executed on the scene as it is"
        );
    }

    fn stored(trace_id: u64) -> StoredCloud {
        StoredCloud {
            trace_id,
            points: Vec::new(),
            hop_ns: 0,
        }
    }

    #[test]
    fn a_task_is_abandoned_once_a_cloud_of_another_scene_came_after_its_own() {
        let mut clouds: VecDeque<StoredCloud> = [stored(1), stored(2)].into();
        assert_eq!(
            superseding_scene(&clouds, 2),
            None,
            "its cloud is the newest"
        );
        clouds.push_back(stored(2));
        assert_eq!(
            superseding_scene(&clouds, 2),
            None,
            "an execution on its scene is not a new scene"
        );
        clouds.push_back(stored(3));
        assert_eq!(
            superseding_scene(&clouds, 2),
            Some(3),
            "scene 3 was reset since"
        );
    }
}
