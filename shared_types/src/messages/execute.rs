use iceoryx2::prelude::ZeroCopySend;
use nalgebra::Isometry3;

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

impl JointWaypoint {
    /// A waypoint of step `step` at `t_s` that expects no contact.
    pub fn new(t_s: f64, q_right: [f64; ARM_DOF], q_left: [f64; ARM_DOF], step: u32) -> Self {
        JointWaypoint {
            t_s,
            q_right,
            q_left,
            step,
            expect_contact: 0,
        }
    }

    /// The waypoint, expecting sticking palm–object contact or not.
    pub fn expecting_contact(self, expects: bool) -> Self {
        JointWaypoint {
            expect_contact: u32::from(expects),
            ..self
        }
    }

    /// Whether this waypoint expects sticking palm–object contact (`expect_contact` is 1).
    pub fn expects_contact(&self) -> bool {
        self.expect_contact == 1
    }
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
    /// A request to execute `n_waypoints` waypoints on scene `scene_id`, resetting the object
    /// to `reset_to` first (sent as given) or executing on the current scene (`None`).
    pub fn new(
        header: MsgHeader,
        scene_id: u64,
        n_waypoints: usize,
        reset_to: Option<Pose7>,
        settle_after_s: f64,
    ) -> Self {
        ExecuteHeader {
            header,
            scene_id,
            n_waypoints: n_waypoints as u32,
            reset_object: u32::from(reset_to.is_some()),
            object_pose: reset_to.unwrap_or_default(),
            settle_after_s,
        }
    }

    /// The object pose to reset to before executing (`reset_object` is 1), `None` to execute
    /// on the current scene.
    pub fn reset_to(&self) -> Option<Isometry3<f64>> {
        (self.reset_object == 1).then(|| self.object_pose.to_isometry())
    }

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

impl ContactSample {
    /// Whether the trajectory expected sticking contact here (`expect_contact` is 1).
    pub fn expects_contact(&self) -> bool {
        self.expect_contact == 1
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_waypoint_expects_contact_only_when_told() {
        let w = JointWaypoint::new(0.5, [0.1; ARM_DOF], [-0.1; ARM_DOF], 2);
        assert_eq!((w.t_s, w.step, w.expect_contact), (0.5, 2, 0));
        assert!(!w.expects_contact());
        let c = w.expecting_contact(true);
        assert_eq!(c.expect_contact, 1);
        assert!(c.expects_contact());
        assert!(!c.expecting_contact(false).expects_contact());
        let sample = ContactSample {
            expect_contact: 1,
            ..Default::default()
        };
        assert!(sample.expects_contact());
    }

    #[test]
    fn a_reset_pose_travels_as_given_and_reads_as_an_isometry() {
        let pose = Pose7 {
            pos: [0.4, 0.0, 0.025],
            quat_xyzw: [0.0, 0.0, 0.0, 1.0],
        };
        let h = ExecuteHeader::new(MsgHeader::default(), 7, 3, Some(pose), 0.5);
        assert_eq!((h.scene_id, h.n_waypoints, h.reset_object), (7, 3, 1));
        assert_eq!(h.object_pose, pose);
        assert_eq!(h.reset_to(), Some(pose.to_isometry()));
        let on_scene = ExecuteHeader::new(MsgHeader::default(), 7, 3, None, 0.5);
        assert_eq!(
            (on_scene.reset_object, on_scene.object_pose),
            (0, Pose7::IDENTITY)
        );
        assert_eq!(on_scene.reset_to(), None);
    }
}
