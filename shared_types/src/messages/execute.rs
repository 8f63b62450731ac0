use iceoryx2::prelude::ZeroCopySend;

use super::{FixedText, MsgHeader};
use crate::pose::Pose7;
use crate::validate::MessageError;

/// Joints per arm (URDF chain order j1, j2, j7, j3, j4, j5, j6).
pub const ARM_DOF: usize = 7;

/// One point of a two-arm joint trajectory.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("rpo::JointWaypoint.v1")]
pub struct JointWaypoint {
    /// Time from the start of the execution (s), strictly increasing.
    pub t_s: f64,
    /// Right arm joints (rad).
    pub q_right: [f64; ARM_DOF],
    /// Left arm joints (rad).
    pub q_left: [f64; ARM_DOF],
    /// Index of the skill step this waypoint belongs to (for per-step contact reports).
    pub step: u32,
    /// 1 where this waypoint expects sticking palm–object contact.
    pub expect_contact: u32,
}

/// User header of an `ExecuteRequest`; the payload is a slice of [`JointWaypoint`]s.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("rpo::ExecuteHeader.v2")]
pub struct ExecuteHeader {
    /// Trace and timing.
    pub header: MsgHeader,
    /// The scene the trajectory was made for: the trace id of the reset that made it. The
    /// simulator refuses the request when its current scene has another id (a later reset, or
    /// none since it started), so a plan can never run on a scene it was not made for.
    pub scene_id: u64,
    /// Waypoints in the payload.
    pub n_waypoints: u32,
    /// 1: reset the object to `object_pose` before executing; 0: execute on the current scene.
    pub reset_object: u32,
    /// Object pose to reset to (when `reset_object` is 1).
    pub object_pose: Pose7,
    /// Settle time after the trajectory ends (s).
    pub settle_after_s: f64,
}

impl ExecuteHeader {
    /// Checks the header against its payload: counts, finite values, increasing times.
    pub fn validate(&self, waypoints: &[JointWaypoint]) -> Result<(), MessageError> {
        if waypoints.len() != self.n_waypoints as usize || waypoints.is_empty() {
            return Err(MessageError::Length {
                field: "execute.waypoints",
                got: waypoints.len(),
                expected: self.n_waypoints.max(1) as usize,
            });
        }
        if self.reset_object == 1 {
            self.object_pose.validate("execute.object_pose")?;
        }
        if !self.settle_after_s.is_finite() || !(0.0..=10.0).contains(&self.settle_after_s) {
            return Err(MessageError::OutOfRange {
                field: "execute.settle_after_s",
                detail: format!("{} s, allowed [0, 10]", self.settle_after_s),
            });
        }
        let mut last_t = f64::NEG_INFINITY;
        for w in waypoints {
            if !w.t_s.is_finite()
                || w.q_right
                    .iter()
                    .chain(w.q_left.iter())
                    .any(|q| !q.is_finite())
            {
                return Err(MessageError::NonFinite {
                    field: "execute.waypoints",
                });
            }
            if w.t_s <= last_t {
                return Err(MessageError::OutOfRange {
                    field: "execute.waypoints.t_s",
                    detail: "times must strictly increase".into(),
                });
            }
            last_t = w.t_s;
        }
        if last_t > 600.0 {
            return Err(MessageError::OutOfRange {
                field: "execute.waypoints.t_s",
                detail: format!("trajectory lasts {last_t} s, allowed up to 600 s"),
            });
        }
        Ok(())
    }
}

/// Palm–object contact at one physics sample of an execution.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("rpo::ContactSample.v1")]
pub struct ContactSample {
    /// Time from the start (s).
    pub t_s: f64,
    /// Normal force between the right palm and the object (N).
    pub force_right_n: f64,
    /// Normal force between the left palm and the object (N).
    pub force_left_n: f64,
    /// Object position at this time (m).
    pub object_pos: [f64; 3],
    /// Skill step index (copied from the trajectory).
    pub step: u32,
    /// 1 where the trajectory expected contact.
    pub expect_contact: u32,
}

/// User header of an `ExecuteResult`; the payload is a slice of [`ContactSample`]s.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("rpo::ExecuteResultHeader.v2")]
pub struct ExecuteResultHeader {
    /// Same trace id and seq as the request.
    pub header: MsgHeader,
    /// A [`super::Status`] code.
    pub status: u32,
    /// Samples in the payload.
    pub n_samples: u32,
    /// Object pose at the start of the execution.
    pub start_pose: Pose7,
    /// Object pose at the end (after settling).
    pub final_pose: Pose7,
    /// Largest object speed seen (m/s): a guard against tunnelling / flying off.
    pub max_object_speed_mps: f64,
    /// Lowest height any point of the object reached (m): centimetres below 0 is tunnelling.
    pub lowest_z_m: f64,
    /// Time the simulator spent on the request (ns).
    pub compute_ns: u64,
    /// Why it failed, if it did.
    pub reason: FixedText,
}
