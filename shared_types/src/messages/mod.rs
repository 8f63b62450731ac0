//! The zero-copy messages of the pipeline (`docs/architecture.md` §3). All are `#[repr(C)]`, self-contained
//! (no pointers), with an explicit versioned type name. Variable-size data travels as a slice
//! payload beside a fixed-size user header.

mod cloud;
mod execute;
mod header;
mod plan;
mod register;
mod reset;
mod sample;
mod scene;
mod text;
mod worker;

pub use cloud::{CloudHeader, Point3f};
pub use execute::{ARM_DOF, ContactSample, ExecuteHeader, ExecuteResultHeader, JointWaypoint};
pub use header::MsgHeader;
pub use plan::{MAX_PLAN_STEPS, PlanBudget, PlanRequest, PlanResultHeader, PlanStep, PlanTimings};
pub use register::{MaskedPoint, RegisterRequestHeader, RegisterResult};
pub use reset::{ResetRequest, ResetResult};
pub use sample::{Candidate, CandidatesHeader, MAX_MODEL_POINTS, SampleRequestHeader, SkillKind};
pub use scene::{BodyDesc, BodyShapeKind, MAX_SCENE_BODIES, MeshWord, SceneState, ShapeDesc};
pub use text::FixedText;
pub use worker::{SamplerKind, WorkerHello, WorkerKind};

/// Outcome code carried by every reply.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// The request was served.
    Ok = 0,
    /// The request was malformed; the reply's text says why.
    Rejected = 1,
    /// The request was valid but the work failed; the reply's text says why.
    Failed = 2,
}

impl Status {
    /// Decodes a wire code.
    pub fn from_code(code: u32) -> Option<Status> {
        match code {
            0 => Some(Status::Ok),
            1 => Some(Status::Rejected),
            2 => Some(Status::Failed),
            _ => None,
        }
    }
}
