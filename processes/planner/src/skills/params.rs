//! Skill parameters: the palms and the subgoal of one skill instance.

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

impl SkillParams {
    /// The parameters of a wire candidate with subgoal `transform` (the candidate's own when it
    /// has one, else its registered mask's): the palms `skill` uses, the others `None`.
    pub fn from_candidate(
        skill: SkillKind,
        candidate: &Candidate,
        transform: Isometry3<f64>,
    ) -> SkillParams {
        let (right, left) = skill.palms();
        SkillParams {
            skill,
            palm_right: right.then(|| candidate.palm_right.to_isometry()),
            palm_left: left.then(|| candidate.palm_left.to_isometry()),
            transform,
        }
    }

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
