//! The simulator's event loop: serves reset and execute requests and publishes the scene after
//! each. Generic over the iceoryx2 service kind so tests can run it in-process.

use iceoryx2::node::Node;
use iceoryx2::prelude::*;
use shared_types::Pose7;
use shared_types::config::Config;
use shared_types::ipc::{Inbox, IpcError, Outbox};
use shared_types::messages::{
    ContactSample, ExecuteHeader, ExecuteResultHeader, FixedText, JointWaypoint, MsgHeader,
    ResetRequest, ResetResult, SceneState, Status,
};
use shared_types::services::ServiceNames;
use thiserror::Error;

use crate::SimWorld;

/// Failures of the event loop itself (bad requests are answered, not raised).
#[derive(Debug, Error)]
pub enum ServeError {
    /// Transport failure.
    #[error(transparent)]
    Ipc(#[from] IpcError),
}

/// The simulator's ports.
pub struct SimulatorPorts<S: Service> {
    reset_rx: Inbox<S, ResetRequest, ()>,
    reset_tx: Outbox<S, ResetResult, ()>,
    exec_rx: Inbox<S, [JointWaypoint], ExecuteHeader>,
    exec_tx: Outbox<S, [ContactSample], ExecuteResultHeader>,
    scene_tx: Outbox<S, SceneState, ()>,
}

impl<S: Service> SimulatorPorts<S> {
    /// Opens every port under the configured prefix.
    pub fn open(node: &Node<S>, config: &Config) -> Result<Self, IpcError> {
        let names = ServiceNames::new(&config.ipc.service_prefix);
        let limits = config.port_limits();
        Ok(SimulatorPorts {
            scene_tx: Outbox::fixed(node, &names.scene(), &limits)?,
            reset_tx: Outbox::fixed(node, &names.reset_result(), &limits)?,
            exec_tx: Outbox::slice(node, &names.execute_result(), &limits, 1024)?,
            reset_rx: Inbox::fixed(node, &names.reset_request(), &limits)?,
            exec_rx: Inbox::slice(node, &names.execute_request(), &limits)?,
        })
    }
}

/// Serves requests until the process is asked to stop (SIGINT / SIGTERM).
pub fn run<S: Service>(ports: &SimulatorPorts<S>, world: &mut SimWorld) -> Result<(), ServeError>
where
    iceoryx2::port::listener::Listener<S>: SynchronousMultiplexing,
{
    shared_types::ipc::event_loop(&[&ports.reset_rx.listener, &ports.exec_rx.listener], || {
        serve_pending(ports, world)
    })
}

fn serve_pending<S: Service>(
    ports: &SimulatorPorts<S>,
    world: &mut SimWorld,
) -> Result<(), ServeError> {
    while let Some(request) = ports.reset_rx.try_receive()? {
        let request = *request;
        let span = tracing::debug_span!("reset", trace_id = request.header.trace_id);
        let _enter = span.enter();
        let reply = handle_reset(world, &request);
        ports.reset_tx.send(reply)?;
        if reply.status == Status::Ok as u32 {
            publish_scene(ports, world, &request.header)?;
        }
    }
    while let Some(sample) = ports.exec_rx.try_receive()? {
        let header = *sample.user_header();
        let span = tracing::debug_span!("execute", trace_id = header.header.trace_id);
        let _enter = span.enter();
        let clock = std::time::Instant::now();
        let (mut result, samples) = handle_execute(world, &header, sample.payload());
        result.compute_ns = clock.elapsed().as_nanos() as u64;
        drop(sample);
        ports
            .exec_tx
            .send_with(samples.len(), result, |h| h.header.stamp(), |i| samples[i])?;
        if result.status == Status::Ok as u32 {
            publish_scene(ports, world, &header.header)?;
        }
    }
    Ok(())
}

fn publish_scene<S: Service>(
    ports: &SimulatorPorts<S>,
    world: &SimWorld,
    cause: &MsgHeader,
) -> Result<(), IpcError> {
    let mut scene = SceneState::default();
    world.fill_scene_state(&mut scene);
    scene.header = MsgHeader::reply_to(cause);
    ports.scene_tx.send(scene)
}

fn handle_reset(world: &mut SimWorld, request: &ResetRequest) -> ResetResult {
    let mut reply = ResetResult {
        header: MsgHeader::reply_to(&request.header),
        status: Status::Ok as u32,
        settled_pose: Pose7::IDENTITY,
        moved_m: 0.0,
        rotated_rad: 0.0,
        reason: FixedText::default(),
    };
    if let Err(e) = request.validate() {
        tracing::warn!("rejected reset request: {e}");
        reply.status = Status::Rejected as u32;
        reply.reason = FixedText::new(&e.to_string());
        return reply;
    }
    let shape = match request.shape.to_shape() {
        Ok(s) => s,
        Err(e) => {
            reply.status = Status::Rejected as u32;
            reply.reason = FixedText::new(&e.to_string());
            return reply;
        }
    };
    match world.reset(&shape, &request.pose.to_isometry(), request.settle_s) {
        Ok(report) => {
            reply.settled_pose = Pose7::from_isometry(&report.settled);
            reply.moved_m = report.moved_m;
            reply.rotated_rad = report.rotated_rad;
        }
        Err(e) => {
            tracing::warn!("reset failed: {e}");
            reply.status = Status::Failed as u32;
            reply.reason = FixedText::new(&e.to_string());
        }
    }
    reply.header.stamp();
    reply
}

fn handle_execute(
    world: &mut SimWorld,
    header: &ExecuteHeader,
    waypoints: &[JointWaypoint],
) -> (ExecuteResultHeader, Vec<ContactSample>) {
    let mut result = ExecuteResultHeader {
        header: MsgHeader::reply_to(&header.header),
        ..Default::default()
    };
    let fail = |mut r: ExecuteResultHeader, status: Status, why: String| {
        tracing::warn!(
            "execute request {}: {why}",
            if status == Status::Rejected {
                "rejected"
            } else {
                "failed"
            }
        );
        r.status = status as u32;
        r.reason = FixedText::new(&why);
        (r, Vec::new())
    };
    if let Err(e) = header.validate(waypoints) {
        return fail(result, Status::Rejected, e.to_string());
    }
    if header.reset_object == 1 {
        let Some(shape) = world.object_shape().cloned() else {
            return fail(
                result,
                Status::Rejected,
                "reset_object set but no object in the scene".into(),
            );
        };
        if let Err(e) = world.reset(&shape, &header.object_pose.to_isometry(), 0.0) {
            return fail(result, Status::Failed, e.to_string());
        }
    }
    match world.execute(waypoints, header.settle_after_s) {
        Ok(report) => {
            result.status = Status::Ok as u32;
            result.n_samples = report.samples.len() as u32;
            result.start_pose = Pose7::from_isometry(&report.start_pose);
            result.final_pose = Pose7::from_isometry(&report.final_pose);
            result.max_object_speed_mps = report.max_object_speed_mps;
            result.lowest_z_m = report.lowest_z_m;
            (result, report.samples)
        }
        Err(e) => fail(result, Status::Failed, e.to_string()),
    }
}
