//! Drawn skill parameters and their wire form, [`Candidate`].

use nalgebra::Isometry3;
use shared_types::Pose7;
use shared_types::messages::{Candidate, SkillKind};

/// One draw: the palms the skill uses, the subgoal when it is known, the mask otherwise.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Draw {
    pub palm_right: Option<Isometry3<f64>>,
    pub palm_left: Option<Isometry3<f64>>,
    pub transform: Option<Isometry3<f64>>,
    pub mask: Vec<usize>,
    pub score: f32,
}

impl Draw {
    /// A single-palm draw of `skill` with a known subgoal.
    pub fn single(skill: SkillKind, palm: Isometry3<f64>, transform: Isometry3<f64>) -> Draw {
        let right = matches!(skill, SkillKind::PullRight | SkillKind::PushRight);
        Draw {
            palm_right: right.then_some(palm),
            palm_left: (!right).then_some(palm),
            transform: Some(transform),
            mask: Vec::new(),
            score: 0.0,
        }
    }

    /// The wire form for a cloud of `n_points`; an unused palm is the identity pose.
    pub fn to_candidate(&self, n_points: usize) -> Candidate {
        let pose = |p: &Option<Isometry3<f64>>| p.as_ref().map_or(Pose7::IDENTITY, Pose7::from);
        let mut c = Candidate {
            palm_right: pose(&self.palm_right),
            palm_left: pose(&self.palm_left),
            score: if self.score.is_finite() {
                self.score
            } else {
                0.0
            },
            ..Candidate::default()
        };
        c.set_transform(self.transform.as_ref());
        for &i in self.mask.iter().filter(|&&i| i < n_points) {
            c.set_masked(i);
        }
        c
    }
}
