use iceoryx2::prelude::ZeroCopySend;

use super::MsgHeader;

/// What a worker does.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WorkerKind {
    /// A sampler worker (candidates for skills).
    Sampler = 1,
    /// A registration worker (masks to subgoals).
    Registration = 2,
}

/// Announcement a worker publishes when it starts (and periodically as a heartbeat).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("rpo::WorkerHello.v1")]
pub struct WorkerHello {
    /// Trace and timing.
    pub header: MsgHeader,
    /// Unique worker id; its job service is named after it.
    pub worker_id: u64,
    /// A [`WorkerKind`] code.
    pub kind: u32,
    /// Sampler flavour code (0 for registration workers).
    pub flavour: u32,
    /// OS process id.
    pub pid: u32,
    /// 1 when the worker is leaving (clean shutdown).
    pub leaving: u32,
}
