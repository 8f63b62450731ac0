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

/// What kind of sampler a sampler worker is (its `WorkerHello::flavour`).
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SamplerFlavour {
    /// Uniform baseline (DESIGN §11).
    Uniform = 1,
    /// Heuristic baseline: RANSAC planes, antipodal pairs (DESIGN §11).
    Heuristic = 2,
    /// A learned model.
    Learned = 3,
}

impl SamplerFlavour {
    /// All flavours.
    pub const ALL: [SamplerFlavour; 3] = [
        SamplerFlavour::Uniform,
        SamplerFlavour::Heuristic,
        SamplerFlavour::Learned,
    ];

    /// Decodes a wire code.
    pub fn from_code(code: u32) -> Option<SamplerFlavour> {
        SamplerFlavour::ALL.into_iter().find(|f| *f as u32 == code)
    }

    /// The name used on command lines and in files.
    pub fn name(self) -> &'static str {
        match self {
            SamplerFlavour::Uniform => "uniform",
            SamplerFlavour::Heuristic => "heuristic",
            SamplerFlavour::Learned => "learned",
        }
    }

    /// Parses a name.
    pub fn from_name(name: &str) -> Option<SamplerFlavour> {
        SamplerFlavour::ALL.into_iter().find(|f| f.name() == name)
    }
}
