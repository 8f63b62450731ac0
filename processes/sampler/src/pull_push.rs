//! Single-palm skills: pull (palm on the top face) and push (palm on a side face), both with an
//! SE(2) subgoal about the cloud's centroid.

use std::f64::consts::PI;

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use planner::skills::transform_about;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use shared_types::messages::SkillKind;

use crate::candidate::Draw;
use crate::object_faces::ObjectFaces;
use crate::palm_box::{PalmBox, palm_pose, rise_to_clear};

/// A contact point raised for table clearance stays this far below the face's top (m).
pub(crate) const CONTACT_EDGE_M: f64 = 0.005;
use crate::sampler::{SampleError, Sampler, SamplerKind};

/// The SE(2) subgoal turning the object by `dyaw` about its centroid `c` and moving the
/// centroid to (x, y) at the same height.
pub(crate) fn planar(c: &Point3<f64>, dyaw: f64, x: f64, y: f64) -> Isometry3<f64> {
    transform_about(
        c.coords.into(),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), dyaw),
        [x, y, c.z],
    )
}

impl Sampler {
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

    /// Pull: a palm on the top face, fingers horizontal at a random yaw; the subgoal a random
    /// xy of the pull region with a yaw change (uniform: any xy, yaw U[−π, π]; heuristic: at
    /// most [`crate::SamplerOptions::pull_max_travel_m`] away, yaw within
    /// ±[`crate::SamplerOptions::pull_max_yaw_rad`], palm snapped onto a cloud point near the
    /// face's centre).
    pub(crate) fn pull(
        &self,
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
            let at = match self.kind() {
                SamplerKind::Uniform => top.random_point(0.9, rng),
                SamplerKind::Heuristic => faces.snap(top, &top.random_point(0.5, rng)),
            };
            let yaw = rng.random_range(-PI..PI);
            let Some(palm) = palm_pose(&top.normal, &Vector3::new(yaw.cos(), yaw.sin(), 0.0), &at)
            else {
                continue;
            };
            let t = match to_go {
                Some(t) => t,
                None => self.pull_subgoal(&c, rng),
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

    fn pull_subgoal(&self, c: &Point3<f64>, rng: &mut ChaCha8Rng) -> Isometry3<f64> {
        let o = &self.options;
        let region = |rng: &mut ChaCha8Rng| {
            (
                rng.random_range(o.pull_x_m.0..=o.pull_x_m.1),
                rng.random_range(o.pull_y_m.0..=o.pull_y_m.1),
            )
        };
        match self.kind() {
            SamplerKind::Uniform => {
                let (x, y) = region(rng);
                planar(c, rng.random_range(-PI..=PI), x, y)
            }
            SamplerKind::Heuristic => {
                let dyaw = rng.random_range(-o.pull_max_yaw_rad..=o.pull_max_yaw_rad);
                let inside = |x: f64, y: f64| {
                    (o.pull_x_m.0..=o.pull_x_m.1).contains(&x)
                        && (o.pull_y_m.0..=o.pull_y_m.1).contains(&y)
                };
                // Uniform in the disc of the largest travel, kept inside the region.
                for _ in 0..32 {
                    let r = o.pull_max_travel_m * rng.random_range(0.0f64..=1.0).sqrt();
                    let a = rng.random_range(-PI..PI);
                    let (x, y) = (c.x + r * a.cos(), c.y + r * a.sin());
                    if inside(x, y) {
                        return planar(c, dyaw, x, y);
                    }
                }
                let (x, y) = region(rng);
                planar(c, dyaw, x, y)
            }
        }
    }

    /// Push: a palm on a side face, fingers down (uniform: tilted at random up to horizontal);
    /// the subgoal a random xy of the arm's push region with yaw U[−π, π] (uniform) or an arc
    /// along the push direction no tighter than the Dubins radius (heuristic, palm snapped onto
    /// a cloud point of the face).
    pub(crate) fn push(
        &self,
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
            let across = face.normal.cross(&Vector3::z());
            let (at, fingers) = match self.kind() {
                SamplerKind::Uniform => {
                    let a = rng.random_range(-PI / 2.0..=PI / 2.0);
                    (
                        face.random_point(0.9, rng),
                        -Vector3::z() * a.cos() + across * a.sin(),
                    )
                }
                SamplerKind::Heuristic => (
                    faces.snap(face, &face.random_point(0.4, rng)),
                    -Vector3::z(),
                ),
            };
            let Some(mut palm) = palm_pose(&face.normal, &fingers, &at) else {
                continue;
            };
            if self.kind() == SamplerKind::Heuristic {
                // A low object: contact higher up the face, if the face reaches that high.
                let rise = rise_to_clear(boxed, &palm, o.clearance_m);
                if rise > 0.0 && at.z + rise > face.top_z - CONTACT_EDGE_M {
                    continue;
                }
                palm.translation.vector.z += rise;
            }
            let t = match to_go {
                Some(t) => t,
                None => self.push_subgoal(skill, &c, &face.normal, rng),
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

    fn push_subgoal(
        &self,
        skill: SkillKind,
        c: &Point3<f64>,
        normal: &Vector3<f64>,
        rng: &mut ChaCha8Rng,
    ) -> Isometry3<f64> {
        let o = &self.options;
        match self.kind() {
            SamplerKind::Uniform => {
                let (y0, y1) = if skill == SkillKind::PushLeft {
                    (-o.push_y_m.1, -o.push_y_m.0)
                } else {
                    o.push_y_m
                };
                let x = rng.random_range(o.push_x_m.0..=o.push_x_m.1);
                let y = rng.random_range(y0..=y1);
                planar(c, rng.random_range(-PI..=PI), x, y)
            }
            SamplerKind::Heuristic => {
                // A constant-curvature arc heading along the push direction −n.
                let heading = (-normal.y).atan2(-normal.x);
                let length = rng.random_range(o.push_length_m.0..=o.push_length_m.1);
                let max_turn = (length / o.dubins_radius_m).min(o.push_max_yaw_rad);
                let dyaw = rng.random_range(-max_turn..=max_turn);
                let (dx, dy) = if dyaw.abs() < 1e-9 {
                    (length * heading.cos(), length * heading.sin())
                } else {
                    let rho = length / dyaw;
                    (
                        rho * ((heading + dyaw).sin() - heading.sin()),
                        rho * (heading.cos() - (heading + dyaw).cos()),
                    )
                };
                planar(c, dyaw, c.x + dx, c.y + dy)
            }
        }
    }
}
