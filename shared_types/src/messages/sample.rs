use iceoryx2::prelude::ZeroCopySend;

use super::MsgHeader;
use crate::pose::Pose7;
use crate::validate::MessageError;

/// Most points of a model-sized cloud (the mask of a [`Candidate`] has this many bits).
pub const MAX_MODEL_POINTS: usize = 128;

/// The skills of the plan skeletons.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SkillKind {
    /// Right palm pulls on the top face.
    PullRight = 1,
    /// Left palm pulls on the top face.
    PullLeft = 2,
    /// Right palm pushes a side face.
    PushRight = 3,
    /// Left palm pushes a side face.
    PushLeft = 4,
    /// Both palms grasp, lift, reorient, place.
    Grasp = 5,
}

impl SkillKind {
    /// All skills.
    pub const ALL: [SkillKind; 5] = [
        SkillKind::PullRight,
        SkillKind::PullLeft,
        SkillKind::PushRight,
        SkillKind::PushLeft,
        SkillKind::Grasp,
    ];

    /// Decodes a wire code.
    pub fn from_code(code: u32) -> Option<SkillKind> {
        SkillKind::ALL.into_iter().find(|s| *s as u32 == code)
    }

    /// Which palms the skill uses: `(right, left)`.
    pub fn palms(self) -> (bool, bool) {
        match self {
            SkillKind::PullRight | SkillKind::PushRight => (true, false),
            SkillKind::PullLeft | SkillKind::PushLeft => (false, true),
            SkillKind::Grasp => (true, true),
        }
    }

    /// The name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            SkillKind::PullRight => "pull_right",
            SkillKind::PullLeft => "pull_left",
            SkillKind::PushRight => "push_right",
            SkillKind::PushLeft => "push_left",
            SkillKind::Grasp => "grasp",
        }
    }

    /// Parses a name used in files and on the command line.
    pub fn from_name(name: &str) -> Option<SkillKind> {
        SkillKind::ALL.into_iter().find(|s| s.name() == name)
    }

    /// The skill without its arm (`pull`, `push`, `grasp`): one learned model serves a family,
    /// the left arm's by mirroring the right arm's in y.
    pub fn family(self) -> &'static str {
        match self {
            SkillKind::PullRight | SkillKind::PullLeft => "pull",
            SkillKind::PushRight | SkillKind::PushLeft => "push",
            SkillKind::Grasp => "grasp",
        }
    }

    /// Whether the skill moves the object with the left arm (the mirror of a right-arm skill).
    pub fn is_left(self) -> bool {
        matches!(self, SkillKind::PullLeft | SkillKind::PushLeft)
    }
}

/// User header of a `SampleRequest`; the payload is the model-sized cloud (`[Point3f]`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("rpo::SampleRequestHeader.v1")]
pub struct SampleRequestHeader {
    /// Trace and timing; `seq` identifies the job.
    pub header: MsgHeader,
    /// The worker this job is addressed to.
    pub target_worker: u64,
    /// A [`SkillKind`] code.
    pub skill: u32,
    /// Candidates wanted.
    pub n_candidates: u32,
    /// Points in the payload.
    pub n_points: u32,
    /// 1 when this is the skeleton's last step and `transform_to_go` is set.
    pub has_transform_to_go: u32,
    /// Transformation still to apply (world frame) on the last step.
    pub transform_to_go: Pose7,
    /// Seed for the worker's randomness for this job.
    pub seed: u64,
}

impl SampleRequestHeader {
    /// Checks the header against its payload.
    pub fn validate(&self, n_points: usize) -> Result<(), MessageError> {
        if SkillKind::from_code(self.skill).is_none() {
            return Err(MessageError::UnknownCode {
                field: "sample.skill",
                code: self.skill,
            });
        }
        if n_points != self.n_points as usize || n_points == 0 || n_points > MAX_MODEL_POINTS {
            return Err(MessageError::Length {
                field: "sample.points",
                got: n_points,
                expected: self.n_points as usize,
            });
        }
        if self.n_candidates == 0 || self.n_candidates > 1024 {
            return Err(MessageError::OutOfRange {
                field: "sample.n_candidates",
                detail: format!("{}, allowed 1..=1024", self.n_candidates),
            });
        }
        if self.has_transform_to_go == 1 {
            self.transform_to_go.validate("sample.transform_to_go")?;
        }
        Ok(())
    }
}

/// One sampled set of skill parameters.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("rpo::Candidate.v1")]
pub struct Candidate {
    /// Right palm contact pose (world frame); used when the skill uses the right palm.
    pub palm_right: Pose7,
    /// Left palm contact pose (world frame); used when the skill uses the left palm.
    pub palm_left: Pose7,
    /// 1 when `transform` is set directly (pull/push, the direct-T ablation); 0 when the
    /// subgoal must come from registering the mask.
    pub has_transform: u32,
    /// Points set in `mask`.
    pub n_masked: u32,
    /// Object subgoal transform (world frame).
    pub transform: Pose7,
    /// Per-point table-contact mask, one byte per point of the request's cloud.
    pub mask: [u8; MAX_MODEL_POINTS],
    /// Sampler's own score (higher is better; 0 if none).
    pub score: f32,
    /// Padding, keep zero.
    pub reserved: u32,
}

impl Default for Candidate {
    fn default() -> Self {
        Candidate {
            palm_right: Pose7::IDENTITY,
            palm_left: Pose7::IDENTITY,
            has_transform: 0,
            n_masked: 0,
            transform: Pose7::IDENTITY,
            mask: [0; MAX_MODEL_POINTS],
            score: 0.0,
            reserved: 0,
        }
    }
}

impl Candidate {
    /// Checks poses and the mask.
    pub fn validate(&self, n_points: usize) -> Result<(), MessageError> {
        self.palm_right.validate("candidate.palm_right")?;
        self.palm_left.validate("candidate.palm_left")?;
        if self.has_transform == 1 {
            self.transform.validate("candidate.transform")?;
        }
        let set = self.mask[..n_points.min(MAX_MODEL_POINTS)]
            .iter()
            .filter(|m| **m != 0)
            .count();
        if set != self.n_masked as usize
            || self.mask[n_points.min(MAX_MODEL_POINTS)..]
                .iter()
                .any(|m| *m != 0)
        {
            return Err(MessageError::Length {
                field: "candidate.mask",
                got: set,
                expected: self.n_masked as usize,
            });
        }
        if !self.score.is_finite() {
            return Err(MessageError::NonFinite {
                field: "candidate.score",
            });
        }
        Ok(())
    }
}

/// User header of a `Candidates` reply; the payload is a slice of [`Candidate`]s.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("rpo::CandidatesHeader.v4")]
pub struct CandidatesHeader {
    /// Same trace id and seq as the job.
    pub header: MsgHeader,
    /// The worker that answered.
    pub worker_id: u64,
    /// A [`super::Status`] code.
    pub status: u32,
    /// Candidates in the payload.
    pub n_candidates: u32,
    /// Time the worker spent computing (ns).
    pub compute_ns: u64,
    /// Time the worker sat idle while the job was on its way ([`crate::pool::IdleClock`], ns).
    pub job_idle_ns: u64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn skill_names_round_trip() {
        for s in SkillKind::ALL {
            assert_eq!(SkillKind::from_name(s.name()), Some(s));
            assert_eq!(SkillKind::from_code(s as u32), Some(s));
        }
        assert_eq!(SkillKind::from_name("fly"), None);
    }

    #[test]
    fn candidate_mask_count_is_checked() {
        let mut c = Candidate::default();
        c.mask[3] = 1;
        assert!(c.validate(100).is_err());
        c.n_masked = 1;
        assert!(c.validate(100).is_ok());
        c.mask[110] = 1;
        c.n_masked = 2;
        assert!(c.validate(100).is_err(), "mask bits beyond the cloud");
    }
}
