use iceoryx2::prelude::ZeroCopySend;
use nalgebra::Isometry3;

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
    /// The transformation still to apply on the last step (`has_transform_to_go` is 1), `None`
    /// on earlier steps.
    pub fn transform_to_go(&self) -> Option<Isometry3<f64>> {
        (self.has_transform_to_go == 1).then(|| self.transform_to_go.to_isometry())
    }

    /// Sets the transformation still to apply (the last step) or clears it (the identity pose).
    pub fn set_transform_to_go(&mut self, to_go: Option<&Isometry3<f64>>) {
        self.has_transform_to_go = u32::from(to_go.is_some());
        self.transform_to_go = to_go.map_or(Pose7::IDENTITY, Pose7::from_isometry);
    }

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
        match self.has_transform_to_go {
            0 => {}
            1 => self.transform_to_go.validate("sample.transform_to_go")?,
            flag => {
                return Err(MessageError::OutOfRange {
                    field: "sample.has_transform_to_go",
                    detail: format!("{flag}, allowed 0 or 1"),
                });
            }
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
    /// The subgoal transform when the candidate carries it (`has_transform` is 1); `None` when
    /// the subgoal must come from registering the mask.
    pub fn transform(&self) -> Option<Isometry3<f64>> {
        (self.has_transform == 1).then(|| self.transform.to_isometry())
    }

    /// Sets the subgoal transform, or clears it (the identity pose) for a masked candidate.
    pub fn set_transform(&mut self, transform: Option<&Isometry3<f64>>) {
        self.has_transform = u32::from(transform.is_some());
        self.transform = transform.map_or(Pose7::IDENTITY, Pose7::from_isometry);
    }

    /// Whether point `i` of the request's cloud is in the table-contact mask (false beyond the
    /// mask's capacity).
    pub fn masked(&self, i: usize) -> bool {
        self.mask.get(i).is_some_and(|m| *m != 0)
    }

    /// The mask of the first `n_points` points (at most [`MAX_MODEL_POINTS`]), one bool each.
    pub fn mask_bits(&self, n_points: usize) -> Vec<bool> {
        self.mask.iter().take(n_points).map(|m| *m != 0).collect()
    }

    /// Indices of the masked points, in increasing order.
    pub fn masked_indices(&self) -> impl Iterator<Item = usize> + '_ {
        (0..MAX_MODEL_POINTS).filter(|&i| self.mask[i] != 0)
    }

    /// Adds point `i` to the mask and counts it in `n_masked`; a point already masked, or
    /// beyond the mask's capacity, is left as it is.
    pub fn set_masked(&mut self, i: usize) {
        if let Some(m) = self.mask.get_mut(i).filter(|m| **m == 0) {
            *m = 1;
            self.n_masked += 1;
        }
    }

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
    fn a_candidate_carries_either_a_transform_or_a_mask() {
        let t = Isometry3::translation(0.1, 0.0, 0.0);
        let mut c = Candidate::default();
        assert_eq!(c.transform(), None);
        c.set_transform(Some(&t));
        assert_eq!(
            (c.has_transform, c.transform),
            (1, Pose7::from_isometry(&t))
        );
        assert_eq!(c.transform(), Some(t));
        c.set_transform(None);
        assert_eq!((c.has_transform, c.transform), (0, Pose7::IDENTITY));
        c.has_transform = 2;
        assert_eq!(c.transform(), None, "only 1 means set");
    }

    #[test]
    fn mask_accessors_read_and_count_the_mask_bytes() {
        let mut c = Candidate::default();
        for i in [3, 0, 3, 127, MAX_MODEL_POINTS, 9] {
            c.set_masked(i);
        }
        assert_eq!(
            c.n_masked, 4,
            "a repeat and an index beyond the capacity are not counted"
        );
        assert!(c.validate(MAX_MODEL_POINTS).is_ok());
        assert_eq!(c.masked_indices().collect::<Vec<_>>(), vec![0, 3, 9, 127]);
        assert!(c.masked(3) && !c.masked(4) && !c.masked(MAX_MODEL_POINTS));
        assert_eq!(c.mask_bits(5), vec![true, false, false, true, false]);
        assert_eq!(c.mask_bits(1000).len(), MAX_MODEL_POINTS);
        c.mask[4] = 7;
        assert!(c.masked(4), "any non-zero byte is set");
    }

    #[test]
    fn a_transform_to_go_flag_other_than_0_or_1_is_rejected() {
        let mut h = SampleRequestHeader {
            skill: SkillKind::Grasp as u32,
            n_candidates: 4,
            n_points: 10,
            ..Default::default()
        };
        assert!(h.validate(10).is_ok());
        h.has_transform_to_go = 2;
        let e = h.validate(10).unwrap_err().to_string();
        assert!(e.contains("sample.has_transform_to_go"), "{e}");
    }

    #[test]
    fn the_transform_to_go_is_read_only_when_flagged() {
        let t = Isometry3::translation(0.0, 0.2, 0.0);
        let mut h = SampleRequestHeader::default();
        assert_eq!(h.transform_to_go(), None);
        h.set_transform_to_go(Some(&t));
        assert_eq!(h.has_transform_to_go, 1);
        assert_eq!(h.transform_to_go(), Some(t));
        h.set_transform_to_go(None);
        assert_eq!(
            (h.has_transform_to_go, h.transform_to_go),
            (0, Pose7::IDENTITY)
        );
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
