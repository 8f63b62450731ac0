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

impl WorkerHello {
    /// The hello of a worker that is (still) there.
    pub fn new(
        header: MsgHeader,
        worker_id: u64,
        kind: WorkerKind,
        flavour: u32,
        pid: u32,
    ) -> Self {
        WorkerHello {
            header,
            worker_id,
            kind: kind as u32,
            flavour,
            pid,
            leaving: 0,
        }
    }

    /// Whether the worker is leaving (`leaving` is 1).
    pub fn leaving(&self) -> bool {
        self.leaving == 1
    }

    /// Marks the worker as leaving, or as staying.
    pub fn set_leaving(&mut self, leaving: bool) {
        self.leaving = u32::from(leaving);
    }
}

/// What kind of sampler a sampler worker runs: the one list of kinds, used on command lines
/// (`--kind`, `--sampler`), in config (`sampler.workers`), on the wire (`WorkerHello::flavour`,
/// `PlanRequest::sampler_flavour`) and by the launch tools. Adding a kind is one variant here
/// and one type implementing the sampler crate's `CandidateSampler`.
#[repr(u32)]
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    serde::Serialize,
    serde::Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "snake_case")]
pub enum SamplerKind {
    /// Uniform baseline: palms at random points of the cloud's faces (top face for pull, side
    /// faces for push, a random antipodal side pair for grasp), pull/push subgoals uniform over
    /// the workspace with any yaw, a random face of the cloud as the grasp's table mask.
    Uniform = 1,
    /// Heuristic baseline: RANSAC faces, the antipodal pair facing the arms, palms snapped onto
    /// cloud points near face centres, short pull moves and push arcs, the grasp mask the points
    /// nearest a face the grasp can turn onto the table.
    Heuristic = 2,
    /// Learned: the CVAE decoders of `[sampler.learned]` (one model per skill family; the left
    /// arm's pull and push mirror the right arm's model in y), K latent draws per job.
    Learned = 3,
}

impl SamplerKind {
    /// Every kind.
    pub const ALL: [SamplerKind; 3] = [
        SamplerKind::Uniform,
        SamplerKind::Heuristic,
        SamplerKind::Learned,
    ];

    /// The two baselines, which need no trained model.
    pub const BASELINES: [SamplerKind; 2] = [SamplerKind::Uniform, SamplerKind::Heuristic];

    /// Decodes a wire code.
    pub fn from_code(code: u32) -> Option<SamplerKind> {
        SamplerKind::ALL.into_iter().find(|f| *f as u32 == code)
    }

    /// The name used on command lines and in files.
    pub fn name(self) -> &'static str {
        match self {
            SamplerKind::Uniform => "uniform",
            SamplerKind::Heuristic => "heuristic",
            SamplerKind::Learned => "learned",
        }
    }

    /// Parses a name.
    pub fn from_name(name: &str) -> Option<SamplerKind> {
        SamplerKind::ALL.into_iter().find(|f| f.name() == name)
    }

    /// The names of every kind, for messages: `uniform, heuristic, learned`.
    pub fn names() -> String {
        SamplerKind::ALL.map(SamplerKind::name).join(", ")
    }
}

impl std::fmt::Display for SamplerKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_hello_says_leaving_only_when_marked() {
        let mut h = WorkerHello::new(MsgHeader::default(), 4, WorkerKind::Registration, 0, 99);
        assert_eq!(
            (h.worker_id, h.kind, h.pid),
            (4, WorkerKind::Registration as u32, 99)
        );
        assert!(!h.leaving());
        h.set_leaving(true);
        assert_eq!(h.leaving, 1);
        assert!(h.leaving());
        h.leaving = 2;
        assert!(!h.leaving(), "only 1 means leaving");
    }

    #[test]
    fn every_kind_round_trips_through_its_name_code_and_serde_form() {
        for k in SamplerKind::ALL {
            assert_eq!(SamplerKind::from_name(k.name()), Some(k));
            assert_eq!(SamplerKind::from_code(k as u32), Some(k));
            let v = <SamplerKind as clap::ValueEnum>::from_str(k.name(), false).unwrap();
            assert_eq!(v, k);
        }
        assert_eq!(SamplerKind::from_code(0), None);
        assert_eq!(SamplerKind::from_name("learnt"), None);
    }
}
