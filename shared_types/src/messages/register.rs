use iceoryx2::prelude::ZeroCopySend;

use super::{FixedText, MsgHeader, Point3f};
use crate::pose::Pose7;
use crate::validate::MessageError;

/// A cloud point with its table-contact mask bit.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("rpo::MaskedPoint.v1")]
pub struct MaskedPoint {
    /// The point (world frame).
    pub p: Point3f,
    /// 1 if the point should end on the table.
    pub mask: u32,
}

impl MaskedPoint {
    /// A point, in the mask or not.
    pub fn new(p: Point3f, masked: bool) -> Self {
        MaskedPoint {
            p,
            mask: u32::from(masked),
        }
    }

    /// Whether the point should end on the table (`mask` is not 0).
    pub fn masked(&self) -> bool {
        self.mask != 0
    }

    /// Puts the point in the mask or takes it out.
    pub fn set_masked(&mut self, masked: bool) {
        self.mask = u32::from(masked);
    }
}

/// User header of a `RegisterRequest`; the payload is a slice of [`MaskedPoint`]s.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("rpo::RegisterRequestHeader.v1")]
pub struct RegisterRequestHeader {
    /// Trace and timing; `seq` identifies the job.
    pub header: MsgHeader,
    /// The worker this job is addressed to.
    pub target_worker: u64,
    /// Points in the payload.
    pub n_points: u32,
    /// Reserved, keep zero.
    pub reserved: u32,
}

impl RegisterRequestHeader {
    /// Checks the header against its payload.
    pub fn validate(&self, points: &[MaskedPoint]) -> Result<(), MessageError> {
        if points.len() != self.n_points as usize || points.is_empty() {
            return Err(MessageError::Length {
                field: "register.points",
                got: points.len(),
                expected: self.n_points as usize,
            });
        }
        if !points.iter().all(|p| p.p.is_finite()) {
            return Err(MessageError::NonFinite {
                field: "register.points",
            });
        }
        if !points.iter().any(MaskedPoint::masked) {
            return Err(MessageError::OutOfRange {
                field: "register.mask",
                detail: "no point is masked".into(),
            });
        }
        Ok(())
    }
}

/// The registration worker's answer: the subgoal transform that puts the masked points on the
/// table.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("rpo::RegisterResult.v4")]
pub struct RegisterResult {
    /// Same trace id and seq as the job.
    pub header: MsgHeader,
    /// The worker that answered.
    pub worker_id: u64,
    /// A [`super::Status`] code.
    pub status: u32,
    /// Reserved, keep zero.
    pub reserved: u32,
    /// The subgoal transform (world frame).
    pub transform: Pose7,
    /// Fraction of masked points within tolerance of the table after the transform.
    pub fitness: f64,
    /// RMS distance of the masked points to the table (m).
    pub rmse_m: f64,
    /// Time the worker spent computing (ns).
    pub compute_ns: u64,
    /// Time the worker sat idle while the job was on its way ([`crate::pool::IdleClock`], ns).
    pub job_idle_ns: u64,
    /// Why it failed, if it did.
    pub reason: FixedText,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn any_non_zero_mask_word_is_masked() {
        let mut m = MaskedPoint::new(Point3f::new(0.4, 0.0, 0.02), true);
        assert_eq!(m.mask, 1);
        assert!(m.masked());
        m.set_masked(false);
        assert_eq!(m.mask, 0);
        assert!(!m.masked());
        m.mask = 5;
        assert!(m.masked());
    }
}
