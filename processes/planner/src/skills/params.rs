//! Skill parameters, the palms and the subgoal of one skill instance, and the candidates that
//! become them: [`SkillCandidate::from_wire`] is the one conversion of a sampler's wire
//! [`Candidate`].

use nalgebra::Isometry3;
use robot::{Arm, skill_arm};
use shared_types::messages::{Candidate, SkillKind};

use super::verdict::Infeasible;

/// The continuous parameters of one skill instance (world frame).
#[derive(Debug, Clone, PartialEq)]
pub struct SkillParams {
    /// Which skill.
    pub skill: SkillKind,
    /// Right palm contact pose at the start (used by right-arm skills and grasp).
    pub palm_right: Option<Isometry3<f64>>,
    /// Left palm contact pose at the start (used by left-arm skills and grasp).
    pub palm_left: Option<Isometry3<f64>>,
    /// Object subgoal transform T: object_end = T · object_start.
    pub transform: Isometry3<f64>,
}

/// A sampler's candidate as the planner reads it: the palms its skill uses and its subgoal,
/// given by the sampler or to be registered from its table-contact mask.
#[derive(Debug, Clone, PartialEq)]
pub struct SkillCandidate {
    /// Which skill.
    pub skill: SkillKind,
    /// Right palm contact pose, if the skill uses it.
    pub palm_right: Option<Isometry3<f64>>,
    /// Left palm contact pose, if the skill uses it.
    pub palm_left: Option<Isometry3<f64>>,
    /// The subgoal, when the sampler gave one.
    pub transform: Option<Isometry3<f64>>,
    /// The table-contact mask, one flag per point of the job's cloud: the subgoal is
    /// registered from it when the sampler gave none.
    pub mask: Vec<bool>,
}

impl SkillCandidate {
    /// The wire candidate `c` for `skill` on a cloud of `n_points`: the palms `skill` uses (the
    /// others `None`), its subgoal if it carries one, its mask over the cloud.
    pub fn from_wire(skill: SkillKind, c: &Candidate, n_points: usize) -> SkillCandidate {
        let (right, left) = skill.palms();
        SkillCandidate {
            skill,
            palm_right: right.then(|| c.palm_right.to_isometry()),
            palm_left: left.then(|| c.palm_left.to_isometry()),
            transform: c.transform(),
            mask: c.mask_bits(n_points),
        }
    }

    /// The skill parameters of this candidate with the subgoal `transform` (its own, one
    /// registered from its mask, or a search's transformation to go).
    pub fn params(&self, transform: Isometry3<f64>) -> SkillParams {
        SkillParams {
            skill: self.skill,
            palm_right: self.palm_right,
            palm_left: self.palm_left,
            transform,
        }
    }
}

impl SkillParams {
    /// The palm of a single-arm skill, or why it is missing.
    pub(super) fn single_palm(&self) -> Result<(Arm, Isometry3<f64>), Infeasible> {
        let arm = skill_arm(self.skill)
            .ok_or_else(|| Infeasible::BadParams("not a single-arm skill".into()))?;
        let palm = match arm {
            Arm::Right => self.palm_right,
            Arm::Left => self.palm_left,
        }
        .ok_or_else(|| {
            Infeasible::BadParams(format!("{} needs a {arm:?} palm pose", self.skill.name()))
        })?;
        Ok((arm, palm))
    }
}
