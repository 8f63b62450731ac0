//! Client side of the world processes: reset a scene on the simulator and receive the camera's
//! cloud of it, matched by trace id, each wait with a deadline.

use std::time::Duration;

use iceoryx2::node::Node;
use iceoryx2::prelude::Service;
use nalgebra::Isometry3;
use shared_types::ipc::{Inbox, IpcError, Outbox};
use shared_types::messages::{
    CloudHeader, ContactSample, ExecuteHeader, ExecuteResultHeader, JointWaypoint, MeshWord,
    MsgHeader, Point3f, ResetRequest, ResetResult, ShapeDesc, Status,
};
use shared_types::services::ServiceNames;
use shared_types::{ObjectShape, Pose7};
use thiserror::Error;

use crate::supervisor::Liveness;

/// Failures of a world request.
#[derive(Debug, Error)]
pub enum WorldError {
    /// Transport failure or deadline.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The simulator refused or failed the request.
    #[error("simulator: {0}")]
    Simulator(String),
    /// A received message failed validation.
    #[error("invalid message from {from}: {detail}")]
    Invalid {
        /// Which process sent it.
        from: &'static str,
        /// What is wrong.
        detail: String,
    },
}

/// The settled scene and the camera's view of it.
#[derive(Debug, Clone)]
pub struct Captured {
    /// The reset's trace id (the cloud and any plan on it carry it).
    pub trace_id: u64,
    /// Object pose after settling.
    pub settled: Isometry3<f64>,
    /// How far it moved while settling (m).
    pub moved_m: f64,
    /// How far it rotated while settling (rad).
    pub rotated_rad: f64,
    /// Downsampled cloud (model input).
    pub sampled: Vec<Point3f>,
    /// Full fused cloud.
    pub full: Vec<Point3f>,
    /// Camera render + fusion time (ns).
    pub render_ns: u64,
    /// From the reset request's birth to the cloud's arrival (ns).
    pub end_to_end_ns: u64,
}

/// The simulator's report of an execution.
#[derive(Debug, Clone)]
pub struct Executed {
    /// Object pose at the start.
    pub start: Isometry3<f64>,
    /// Object pose at the end (after settling).
    pub end: Isometry3<f64>,
    /// Palm–object contact and object position per physics step.
    pub samples: Vec<ContactSample>,
    /// Largest object speed (m/s).
    pub max_object_speed_mps: f64,
}

/// Ports to the simulator and camera.
pub struct WorldClient<S: Service> {
    reset_tx: Outbox<S, [MeshWord], ResetRequest>,
    reset_rx: Inbox<S, ResetResult, ()>,
    cloud_rx: Inbox<S, [Point3f], CloudHeader>,
    exec_tx: Outbox<S, [JointWaypoint], ExecuteHeader>,
    exec_rx: Inbox<S, [ContactSample], ExecuteResultHeader>,
    timeout: Duration,
    seq: u64,
    trace_base: u64,
    scene: u64,
    liveness: Option<Liveness>,
}

impl<S: Service> WorldClient<S> {
    /// Opens the ports (subscribing before anything is sent, so no reply can be missed).
    pub fn open(
        node: &Node<S>,
        names: &ServiceNames,
        config: &shared_types::config::Config,
    ) -> Result<Self, IpcError> {
        let limits = config.port_limits();
        Ok(WorldClient {
            cloud_rx: Inbox::slice(node, &names.cloud(), &limits)?,
            reset_rx: Inbox::fixed(node, &names.reset_result(), &limits)?,
            reset_tx: Outbox::slice(node, &names.reset_request(), &limits, 1)?,
            exec_rx: Inbox::slice(node, &names.execute_result(), &limits)?,
            exec_tx: Outbox::slice(node, &names.execute_request(), &limits, 1024)?,
            timeout: config.request_timeout(),
            seq: 0,
            trace_base: ((std::process::id() as u64) << 32) ^ shared_types::clock::monotonic_ns(),
            scene: 0,
            liveness: None,
        })
    }

    /// Ends every wait at once when `liveness` reports a dead process (a supervisor's).
    pub fn watch_with(&mut self, liveness: Liveness) {
        self.liveness = Some(liveness);
    }

    /// Resets the scene with `shape` at `pose`, lets it settle for `settle_s`, and waits for the
    /// camera's cloud of the settled scene.
    pub fn reset_and_capture(
        &mut self,
        shape: &ObjectShape,
        pose: &Pose7,
        settle_s: f64,
    ) -> Result<Captured, WorldError> {
        self.seq += 1;
        let header = MsgHeader::new(self.trace_base.wrapping_add(self.seq), self.seq);
        let (shape, mesh) = ShapeDesc::from_shape(shape);
        let request = ResetRequest {
            header,
            shape,
            pose: *pose,
            settle_s,
        };
        // Whatever comes of the reset, the scene before it is gone.
        self.scene = header.trace_id;
        self.reset_tx.send_slice(request, |_| {}, &mesh)?;
        let liveness = self.liveness.clone();
        let mut watch = || liveness.as_ref().and_then(|l| l());
        let result = self
            .reset_rx
            .wait_for_watched(self.timeout, &mut watch, |s| {
                (s.header.trace_id == header.trace_id && s.header.seq == header.seq).then_some(**s)
            })?;
        match Status::from_code(result.status) {
            Some(Status::Ok) => {}
            Some(_) => return Err(WorldError::Simulator(result.reason.as_str().to_string())),
            None => {
                return Err(WorldError::Invalid {
                    from: "simulator",
                    detail: format!("status code {}", result.status),
                });
            }
        }
        result
            .settled_pose
            .validate("reset.settled_pose")
            .map_err(|e| WorldError::Invalid {
                from: "simulator",
                detail: e.to_string(),
            })?;
        let (hdr, points) = self
            .cloud_rx
            .wait_for_watched(self.timeout, &mut watch, |s| {
                (s.user_header().header.trace_id == header.trace_id)
                    .then(|| (*s.user_header(), s.payload().to_vec()))
            })?;
        hdr.validate(&points).map_err(|e| WorldError::Invalid {
            from: "camera",
            detail: e.to_string(),
        })?;
        let end_to_end_ns = shared_types::clock::monotonic_ns().saturating_sub(header.t_origin_ns);
        let n = hdr.n_sampled as usize;
        Ok(Captured {
            trace_id: header.trace_id,
            settled: result.settled_pose.to_isometry(),
            moved_m: result.moved_m,
            rotated_rad: result.rotated_rad,
            sampled: points[..n].to_vec(),
            full: points[n..].to_vec(),
            render_ns: hdr.render_ns,
            end_to_end_ns,
        })
    }

    /// Executes a two-arm joint trajectory on the scene of this client's last reset (or after
    /// resetting the object to `reset_to`), settles for `settle_after_s`, and returns the
    /// simulator's report.
    pub fn execute(
        &mut self,
        waypoints: &[JointWaypoint],
        reset_to: Option<&Pose7>,
        settle_after_s: f64,
    ) -> Result<Executed, WorldError> {
        self.execute_on(self.scene, waypoints, reset_to, settle_after_s)
    }

    /// [`WorldClient::execute`] for the scene `scene_id` (a [`Captured::trace_id`]): the simulator
    /// refuses it when that is not its current scene.
    pub fn execute_on(
        &mut self,
        scene_id: u64,
        waypoints: &[JointWaypoint],
        reset_to: Option<&Pose7>,
        settle_after_s: f64,
    ) -> Result<Executed, WorldError> {
        self.seq += 1;
        let header = ExecuteHeader::new(
            MsgHeader::new(self.trace_base.wrapping_add(self.seq), self.seq),
            scene_id,
            waypoints.len(),
            reset_to.copied(),
            settle_after_s,
        );
        self.exec_tx
            .send_slice(header, |h| h.header.stamp(), waypoints)?;
        // The execution takes as long as the physics does: allow the trajectory's duration on top.
        let duration = waypoints.last().map(|w| w.t_s).unwrap_or(0.0) + settle_after_s;
        let timeout = self.timeout + Duration::from_secs_f64(duration.clamp(0.0, 3600.0));
        let liveness = self.liveness.clone();
        let mut watch = || liveness.as_ref().and_then(|l| l());
        let (result, samples) = self.exec_rx.wait_for_watched(timeout, &mut watch, |s| {
            let h = s.user_header();
            (h.header.trace_id == header.header.trace_id && h.header.seq == header.header.seq)
                .then(|| (*h, s.payload().to_vec()))
        })?;
        match Status::from_code(result.status) {
            Some(Status::Ok) => {}
            Some(_) => return Err(WorldError::Simulator(result.reason.as_str().to_string())),
            None => {
                return Err(WorldError::Invalid {
                    from: "simulator",
                    detail: format!("status code {}", result.status),
                });
            }
        }
        let invalid = |e: shared_types::validate::MessageError| WorldError::Invalid {
            from: "simulator",
            detail: e.to_string(),
        };
        result
            .start_pose
            .validate("execute.start_pose")
            .map_err(invalid)?;
        result
            .final_pose
            .validate("execute.final_pose")
            .map_err(invalid)?;
        if samples.len() != result.n_samples as usize {
            return Err(WorldError::Invalid {
                from: "simulator",
                detail: format!(
                    "{} contact samples, header says {}",
                    samples.len(),
                    result.n_samples
                ),
            });
        }
        Ok(Executed {
            start: result.start_pose.to_isometry(),
            end: result.final_pose.to_isometry(),
            samples,
            max_object_speed_mps: result.max_object_speed_mps,
        })
    }
}
