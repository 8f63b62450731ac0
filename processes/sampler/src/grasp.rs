//! Grasp: two palms on antipodal side faces; the subgoal comes from registering the mask (a
//! face of the cloud that should end on the table), or is the transformation to go on the
//! skeleton's last step.

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::{Isometry3, Unit, UnitQuaternion, Vector3};
use planner::skills::transform_about;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use registration::normals::pca_normal;

use crate::candidate::Draw;
use crate::object_faces::{Face, ObjectFaces};
use crate::palm_box::{palm_pose, rise_to_clear};
use crate::pull_push::CONTACT_EDGE_M;
use crate::sampler::{SampleError, Sampler, SamplerKind};

/// A mask face whose normal is within this of perpendicular to the grasp axis (|cos| below it)
/// is a face the grasp can turn onto the table.
const MASK_AXIS_COS: f64 = 0.3;

/// The subgoal that turns the outward `normal` of a face of the cloud to −z (the smallest
/// rotation about the centroid) and puts the lowest point on z = 0: an estimate of what
/// registering that face's points onto the table gives.
pub fn face_down_transform(faces: &ObjectFaces, normal: &Vector3<f64>) -> Isometry3<f64> {
    let down = -Vector3::z();
    let rot = UnitQuaternion::rotation_between(normal, &down).unwrap_or_else(|| {
        // The face looks straight up: turn it over about a horizontal axis.
        let axis = Unit::try_new(normal.cross(&Vector3::x()), 1e-9).unwrap_or(Vector3::y_axis());
        UnitQuaternion::from_axis_angle(&axis, PI)
    });
    let c = faces.centroid;
    let lowest = faces
        .points
        .iter()
        .map(|p| (rot * (p - c)).z)
        .fold(f64::INFINITY, f64::min);
    transform_about(c.coords.into(), rot, [c.x, c.y, -lowest])
}

/// [`face_down_transform`] for the plane fitted to the masked points (`None` if they span no
/// plane): a stand-in for mask registration in tests and quality measurements.
pub fn mask_transform(faces: &ObjectFaces, mask: &[usize]) -> Option<Isometry3<f64>> {
    let pts: Vec<usize> = mask
        .iter()
        .copied()
        .filter(|i| *i < faces.points.len())
        .collect();
    if pts.len() < 3 {
        return None;
    }
    let mean = pts
        .iter()
        .fold(Vector3::zeros(), |a, i| a + faces.points[*i].coords)
        / pts.len() as f64;
    let mut n = pca_normal(&faces.points, pts.iter().copied()).into_inner();
    if n.dot(&(mean - faces.centroid.coords)) < 0.0 {
        n = -n;
    }
    Some(face_down_transform(faces, &n))
}

impl Sampler {
    /// Grasp palms (right palm on the face towards −y) and a mask or the given subgoal.
    ///
    /// Uniform: a random antipodal pair of side faces, a random point, fingers at a random
    /// angle in the face plane (never up); the mask = the points of a random face.
    /// Heuristic: the pair whose normals lie closest to ±y, the palm snapped onto a cloud point
    /// near the face centre, fingers horizontal away from the robot tilted down by up to
    /// [`crate::SamplerOptions::grasp_max_tilt_rad`]; the mask = the points nearest a face the
    /// grasp can turn onto the table, chosen so the palms clear the table and keep their fingers
    /// down at the estimated goal ([`face_down_transform`]).
    pub(crate) fn grasp(
        &self,
        faces: &ObjectFaces,
        to_go: Option<Isometry3<f64>>,
        rng: &mut ChaCha8Rng,
    ) -> Result<Draw, SampleError> {
        let pairs = faces.antipodal_pairs();
        if pairs.is_empty() {
            return Err(SampleError::NoFace {
                skill: "grasp",
                what: "antipodal side faces",
            });
        }
        let o = &self.options;
        let (rb, lb) = (&self.palms.right, &self.palms.left);
        let c = faces.centroid;
        let best_pair = pairs
            .iter()
            .max_by(|a, b| a.0.normal.y.abs().total_cmp(&b.0.normal.y.abs()))
            .copied();
        for _ in 0..o.tries {
            let (rf, lf) = match (self.kind(), best_pair) {
                (SamplerKind::Heuristic, Some(pair)) => pair,
                _ => pairs[rng.random_range(0..pairs.len())],
            };
            let at_r = match self.kind() {
                SamplerKind::Uniform => rf.random_point(0.9, rng),
                SamplerKind::Heuristic => faces.snap(rf, &rf.random_point(0.5, rng)),
            };
            // Through the object along the right face's normal onto the left face.
            let cos = lf.normal.dot(&rf.normal);
            let at_l = at_r - rf.normal * ((lf.normal.dot(&at_r.coords) - lf.offset) / cos);
            let mut away = rf.normal.cross(&Vector3::z());
            if away.dot(&(c.coords - Vector3::new(0.0, 0.0, c.z))) < 0.0 {
                away = -away;
            }
            let a = match self.kind() {
                SamplerKind::Uniform => rng.random_range(-FRAC_PI_2..=FRAC_PI_2),
                SamplerKind::Heuristic => {
                    rng.random_range(FRAC_PI_2 - o.grasp_max_tilt_rad..=FRAC_PI_2)
                }
            };
            let fingers = -Vector3::z() * a.cos() + away * a.sin();
            let (Some(mut right), Some(mut left)) = (
                palm_pose(&rf.normal, &fingers, &at_r),
                palm_pose(&lf.normal, &fingers, &at_l),
            ) else {
                continue;
            };
            let cl = o.clearance_m;
            if self.kind() == SamplerKind::Heuristic {
                // A low object: both contacts higher up the faces, if the faces reach that high.
                let rise = rise_to_clear(rb, &right, cl).max(rise_to_clear(lb, &left, cl));
                if rise > 0.0 && at_r.z.max(at_l.z) + rise > rf.top_z.min(lf.top_z) - CONTACT_EDGE_M
                {
                    continue;
                }
                right.translation.vector.z += rise;
                left.translation.vector.z += rise;
            }
            if !(rb.clear(&right, cl) && lb.clear(&left, cl)) {
                continue;
            }
            let goal_clear =
                |t: &Isometry3<f64>| rb.clear(&(t * right), cl) && lb.clear(&(t * left), cl);
            let mut draw = Draw {
                palm_right: Some(right),
                palm_left: Some(left),
                transform: None,
                mask: Vec::new(),
                score: 0.0,
            };
            if let Some(t) = to_go {
                if goal_clear(&t) {
                    draw.transform = Some(t);
                    return Ok(draw);
                }
                continue;
            }
            match self.kind() {
                SamplerKind::Uniform => {
                    // Any face; palms that would end under the table once it is down are
                    // drawn again.
                    let face = &faces.faces[rng.random_range(0..faces.faces.len())];
                    if !goal_clear(&face_down_transform(faces, &face.normal)) {
                        continue;
                    }
                    draw.mask = face.inliers.clone();
                    return Ok(draw);
                }
                SamplerKind::Heuristic => {
                    let axis = rf.normal;
                    let mut options: Vec<&Face> = faces
                        .faces
                        .iter()
                        .filter(|f| f.normal.dot(&axis).abs() < MASK_AXIS_COS)
                        .filter(|f| goal_clear(&face_down_transform(faces, &f.normal)))
                        .collect();
                    if options.is_empty() {
                        continue;
                    }
                    let face = options.swap_remove(rng.random_range(0..options.len()));
                    draw.mask = faces.nearest_to_plane(face, o.mask_points);
                    draw.score = face.inliers.len() as f32 / faces.points.len() as f32;
                    return Ok(draw);
                }
            }
        }
        Err(SampleError::NoClearance {
            skill: "grasp",
            tries: o.tries,
        })
    }
}
