//! Single-palm skills: pull (palm on the top face) and push (palm on a side face), both with an
//! SE(2) subgoal about the cloud's centroid.

use nalgebra::{Isometry3, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use shared_types::messages::SkillKind;

use super::rules::Rules;
use super::setup::Setup;
use crate::candidate::Draw;
use crate::geometry::{ObjectFaces, palm_pose};
use crate::job::SampleError;

/// Pull: a palm on the top face (where: [`Rules::pull_contact`]), fingers horizontal at a
/// random yaw; the subgoal by [`Rules::pull_subgoal`] unless it is the transformation to go.
pub(super) fn pull<R: Rules>(
    setup: &Setup,
    rules: &R,
    skill: SkillKind,
    faces: &ObjectFaces,
    to_go: Option<Isometry3<f64>>,
    rng: &mut ChaCha8Rng,
) -> Result<Draw, SampleError> {
    let top = faces.top().ok_or(SampleError::NoFace {
        skill: skill.name(),
        what: "top face",
    })?;
    let o = &setup.config;
    let boxed = setup.palm_box(skill);
    let c = faces.centroid;
    for _ in 0..o.tries {
        let at = rules.pull_contact(faces, top, rng);
        let yaw = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
        let Some(palm) = palm_pose(&top.normal, &Vector3::new(yaw.cos(), yaw.sin(), 0.0), &at)
        else {
            continue;
        };
        let t = match to_go {
            Some(t) => t,
            None => rules.pull_subgoal(o, &setup.context, &c, rng),
        };
        if setup.clear_both(boxed, &palm, &t) {
            let mut draw = Draw::single(skill, palm, t);
            draw.score = top.inliers.len() as f32 / faces.points.len() as f32;
            return Ok(draw);
        }
    }
    Err(SampleError::NoClearance {
        skill: skill.name(),
        tries: o.tries,
    })
}

/// Push: a palm on a random side face ([`Rules::push_palm`]); the subgoal by
/// [`Rules::push_subgoal`] unless it is the transformation to go.
pub(super) fn push<R: Rules>(
    setup: &Setup,
    rules: &R,
    skill: SkillKind,
    faces: &ObjectFaces,
    to_go: Option<Isometry3<f64>>,
    rng: &mut ChaCha8Rng,
) -> Result<Draw, SampleError> {
    let sides = faces.sides();
    if sides.is_empty() {
        return Err(SampleError::NoFace {
            skill: skill.name(),
            what: "side face",
        });
    }
    let o = &setup.config;
    let boxed = setup.palm_box(skill);
    let c = faces.centroid;
    for _ in 0..o.tries {
        let face = sides[rng.random_range(0..sides.len())];
        let Some(palm) = rules.push_palm(o, faces, face, boxed, rng) else {
            continue;
        };
        let t = match to_go {
            Some(t) => t,
            None => rules.push_subgoal(o, &setup.context, skill, &c, &face.normal, rng),
        };
        if setup.clear_both(boxed, &palm, &t) {
            let mut draw = Draw::single(skill, palm, t);
            draw.score = face.inliers.len() as f32 / faces.points.len() as f32;
            return Ok(draw);
        }
    }
    Err(SampleError::NoClearance {
        skill: skill.name(),
        tries: o.tries,
    })
}
