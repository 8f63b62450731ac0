//! A learned pull or push from one draw (in the right arm's world): its palm on the surface
//! under it, raised until its box clears the table, and its SE(2) T.

use model::Draw;
use shared_types::messages::SkillKind;

use super::job_timing::{JobStage, JobTiming};
use super::placement::{lifted, on_surface};
use super::pose::{iso, sigmoid, transform_distance};
use super::proposal::{Proposal, Proposer};
use crate::candidate::Draw as CandidateDraw;
use crate::geometry::{CONTACT_EDGE_M, se2_about};

/// A pull or push of `skill` from one draw: the best-ranked palm and the draw's T projected onto
/// SE(2) about the centroid (or the given T).
pub(super) fn proposal(
    p: &Proposer,
    d: &Draw,
    skill: SkillKind,
    timing: &mut JobTiming,
) -> Option<Proposal> {
    let started = timing.stages.start(JobStage::Palms);
    let result = (|| {
        let palm = d.best_palms(p.centroid)[0]?;
        let own = d.transform.map(|t| se2_about(&iso(&t), &p.c));
        let (t, disagreement) = match (p.to_go, own) {
            (Some(goal), Some(own)) => (goal, transform_distance(&own, &goal, p.length_scale_m)),
            (Some(goal), None) => (goal, 0.0),
            (None, Some(own)) => (own, 0.0),
            (None, None) => return None,
        };
        // The model is the right arm's; the left arm's box is its mirror image. A pull's palm
        // stays on the top face; a push's may rise along its side face.
        let boxed = (&p.palms.right, on_surface(&iso(&palm.pose), p.seen));
        let top_z = match skill {
            SkillKind::PullRight | SkillKind::PullLeft => boxed.1.translation.vector.z,
            _ => p.top_z - CONTACT_EDGE_M,
        };
        let palm_pose = lifted(&[boxed], &t, p.clearance_m, top_z)?[0];
        let mut draw = CandidateDraw::single(right_arm(skill), palm_pose, t);
        draw.score = sigmoid(palm.logit);
        Some(Proposal { draw, disagreement })
    })();
    timing.stages.stop(started);
    result
}

/// The right arm's skill of the same family.
fn right_arm(skill: SkillKind) -> SkillKind {
    match skill {
        SkillKind::PullLeft => SkillKind::PullRight,
        SkillKind::PushLeft => SkillKind::PushRight,
        s => s,
    }
}
