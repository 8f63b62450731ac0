//! Single-palm skills: pull (palm on the top face) and push (palm on a side face), both with an
//! SE(2) subgoal about the cloud's centroid.

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use robot::{PalmBox, transform_about};
use shared_types::messages::SkillKind;

use crate::baseline::{Baseline, Rules};
use crate::candidate::Draw;
use crate::job::SampleError;
use crate::object_faces::ObjectFaces;
use crate::palm_box::palm_pose;

/// A contact point raised for table clearance stays this far below the face's top (m).
pub(crate) const CONTACT_EDGE_M: f64 = 0.005;

/// The SE(2) subgoal turning the object by `dyaw` about its centroid `c` and moving the
/// centroid to (x, y) at the same height.
pub(crate) fn planar(c: &Point3<f64>, dyaw: f64, x: f64, y: f64) -> Isometry3<f64> {
    transform_about(
        c.coords.into(),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), dyaw),
        [x, y, c.z],
    )
}

impl Baseline {
    pub(crate) fn palm_box(&self, skill: SkillKind) -> &PalmBox {
        match skill {
            SkillKind::PullRight | SkillKind::PushRight | SkillKind::Grasp => &self.palms.right,
            SkillKind::PullLeft | SkillKind::PushLeft => &self.palms.left,
        }
    }

    fn clear_both(&self, boxed: &PalmBox, palm: &Isometry3<f64>, t: &Isometry3<f64>) -> bool {
        let c = self.options.clearance_m;
        boxed.clear(palm, c) && boxed.clear(&(t * palm), c)
    }

    /// Pull: a palm on the top face (where: [`Rules::pull_contact`]), fingers horizontal at a
    /// random yaw; the subgoal by [`Rules::pull_subgoal`] unless it is the transformation to go.
    pub(crate) fn pull<R: Rules>(
        &self,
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
        let o = &self.options;
        let boxed = self.palm_box(skill);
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
                None => rules.pull_subgoal(o, &c, rng),
            };
            if self.clear_both(boxed, &palm, &t) {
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
    pub(crate) fn push<R: Rules>(
        &self,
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
        let o = &self.options;
        let boxed = self.palm_box(skill);
        let c = faces.centroid;
        for _ in 0..o.tries {
            let face = sides[rng.random_range(0..sides.len())];
            let Some(palm) = rules.push_palm(o, faces, face, boxed, rng) else {
                continue;
            };
            let t = match to_go {
                Some(t) => t,
                None => rules.push_subgoal(o, skill, &c, &face.normal, rng),
            };
            if self.clear_both(boxed, &palm, &t) {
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
}
