use iceoryx2::prelude::ZeroCopySend;

use super::{FixedText, MeshWord, MsgHeader, ShapeDesc};
use crate::ObjectShape;
use crate::pose::Pose7;
use crate::validate::MessageError;

/// Ask the simulator to reset the scene with one object at a pose and let it settle: the header
/// of a message whose payload is the object's mesh (see [`ShapeDesc`]).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("rpo::ResetRequest.v2")]
pub struct ResetRequest {
    /// Trace and timing; the reply and the resulting scene carry the same trace id.
    pub header: MsgHeader,
    /// Object shape.
    pub shape: ShapeDesc,
    /// Start pose (world frame).
    pub pose: Pose7,
    /// Settle time under gravity (s); 0 keeps the pose as given.
    pub settle_s: f64,
}

impl Default for ResetRequest {
    fn default() -> Self {
        ResetRequest {
            header: MsgHeader::default(),
            shape: ShapeDesc::default(),
            pose: Pose7::IDENTITY,
            settle_s: 0.0,
        }
    }
}

impl ResetRequest {
    /// Checks shape (decoded from `payload`), pose and settle time, and returns the shape.
    pub fn validate(&self, payload: &[MeshWord]) -> Result<ObjectShape, MessageError> {
        let shape = self.shape.to_shape(payload)?;
        self.pose.validate("reset.pose")?;
        if !self.settle_s.is_finite() || !(0.0..=10.0).contains(&self.settle_s) {
            return Err(MessageError::OutOfRange {
                field: "reset.settle_s",
                detail: format!("{} s, allowed [0, 10]", self.settle_s),
            });
        }
        Ok(shape)
    }
}

/// The simulator's reply to a [`ResetRequest`].
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("rpo::ResetResult.v1")]
pub struct ResetResult {
    /// Same trace id and seq as the request.
    pub header: MsgHeader,
    /// A [`super::Status`] code.
    pub status: u32,
    /// Object pose after settling.
    pub settled_pose: Pose7,
    /// How far the object moved while settling (m).
    pub moved_m: f64,
    /// How far it rotated while settling (rad).
    pub rotated_rad: f64,
    /// Why it failed, if it did.
    pub reason: FixedText,
}
