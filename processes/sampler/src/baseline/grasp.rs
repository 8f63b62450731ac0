//! Grasp: two palms on antipodal side faces; the subgoal comes from registering the mask (a
//! face of the cloud that should end on the table), or is the transformation to go on the
//! skeleton's last step.
//!
//! The palm box reaches about 5 cm to either side of the contact across the fingers and 3 cm
//! beyond it along them, so where the contact may sit is decided by the table at the start and
//! at the goal: with the fingers horizontal (pointing away from the robot) the contact must be
//! high on the faces, and after the quarter turn that brings the far face down the fingers
//! point down, so the contact must lie towards the robot on the faces. Every draw solves these
//! two bounds (the box's lowest point moves linearly with the contact) instead of hoping for a
//! random point to clear.

use nalgebra::{Isometry3, Vector3};
use rand_chacha::ChaCha8Rng;

use super::contact_frame::ContactFrame;
use super::rules::Rules;
use super::setup::Setup;
use crate::candidate::Draw;
use crate::geometry::{Face, ObjectFaces, face_down_transform, turn_axis};
use crate::job::SampleError;

/// Grasp palms (right palm on the face towards −y) and a mask or the given subgoal.
///
/// The mask is a side face perpendicular to the grasp axis (registration turns it down
/// with a quarter turn about that axis): [`Rules::grasp_mask`]. The pair of faces
/// ([`Rules::grasp_pair`]) on a last step that tilts the object is the one across the axis
/// of the tilt ([`turn_axis`]), else the one across ±y. Fingers point between straight down
/// and horizontal away from the robot ([`Rules::grasp_fingers_angle`]); the contact
/// ([`Rules::grasp_shift`]) keeps both palm boxes clear of the table at the start and at
/// the goal (the mask's estimated subgoal, [`face_down_transform`], or the given one) and
/// the pads on the faces.
pub(super) fn grasp<R: Rules>(
    setup: &Setup,
    rules: &R,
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
    let o = &setup.config;
    let c = faces.centroid;
    let axis = to_go
        .as_ref()
        .and_then(|t| turn_axis(&t.rotation))
        .unwrap_or(Vector3::y());
    let best_pair = pairs
        .iter()
        .max_by(|a, b| {
            a.0.normal
                .dot(&axis)
                .abs()
                .total_cmp(&b.0.normal.dot(&axis).abs())
        })
        .copied();
    for _ in 0..o.tries {
        let (rf, lf) = rules.grasp_pair(&pairs, best_pair, rng);
        // The horizontal direction in the palms' face plane pointing away from the robot.
        let mut away = rf.normal.cross(&Vector3::z());
        if away.dot(&Vector3::new(c.x, c.y, 0.0)) < 0.0 {
            away = -away;
        }
        let Some(away) = away.try_normalize(1e-9) else {
            continue;
        };
        if let Some(draw) = grasp_draw(setup, rules, faces, (rf, lf), &away, to_go, rng) {
            return Ok(draw);
        }
    }
    Err(SampleError::NoClearance {
        skill: "grasp",
        tries: o.tries,
    })
}

/// One grasp draw on the pair `(rf, lf)`: the mask (unless the subgoal is given), the
/// fingers and the contacts; `None` when the draw fails.
fn grasp_draw<R: Rules>(
    setup: &Setup,
    rules: &R,
    faces: &ObjectFaces,
    (rf, lf): (&Face, &Face),
    away: &Vector3<f64>,
    to_go: Option<Isometry3<f64>>,
    rng: &mut ChaCha8Rng,
) -> Option<Draw> {
    // Fingers f(φ) = cos φ · down + sin φ · away; φ = π/2 is horizontal away from the
    // robot. Turning the far face down leaves fingers that started about horizontal
    // pointing down; turning the near face down leaves fingers that started about down
    // pointing away (the only grasp of an object too low for a horizontal palm).
    let far = rules.grasp_far(faces, rng);
    let mask = match to_go {
        Some(_) => None,
        None => Some(rules.grasp_mask(faces, &rf.normal, away, far, rng)?),
    };
    let t = match (&to_go, &mask) {
        (Some(t), _) => *t,
        (None, Some(m)) => face_down_transform(faces, &m.normal),
        (None, None) => return None,
    };
    let phi = rules.grasp_fingers_angle(&setup.config, far, rng);
    let fingers = -Vector3::z() * phi.cos() + away * phi.sin();
    let frame = ContactFrame::new(faces, rf, lf, away, &fingers);
    let (right, left) = grasp_contacts(setup, rules, &frame, &t, rng)?;
    let mut out = Draw {
        palm_right: Some(right),
        palm_left: Some(left),
        transform: None,
        mask: Vec::new(),
        score: 0.0,
    };
    match (to_go, mask) {
        (Some(t), _) => out.transform = Some(t),
        (None, Some(m)) => {
            out.mask = rules.grasp_mask_points(&setup.config, faces, &m);
            out.score = out.mask.len() as f32 / faces.points.len() as f32;
        }
        (None, None) => return None,
    }
    Some(out)
}

/// Contact poses of both palms: the shift drawn by [`Rules::grasp_shift`]; draws whose
/// palm boxes do not clear the table at the start and with subgoal `t` are rejected.
fn grasp_contacts<R: Rules>(
    setup: &Setup,
    rules: &R,
    frame: &ContactFrame,
    t: &Isometry3<f64>,
    rng: &mut ChaCha8Rng,
) -> Option<(Isometry3<f64>, Isometry3<f64>)> {
    let (rb, lb) = (&setup.palms.right, &setup.palms.left);
    let cl = setup.config.clearance_m;
    let (ds, dd) = rules.grasp_shift(frame, &setup.palms, &setup.config, t, rng)?;
    let (right, left) = frame.pair(frame.at(ds, dd))?;
    let clear = |r: &Isometry3<f64>, l: &Isometry3<f64>| rb.clear(r, cl) && lb.clear(l, cl);
    (clear(&right, &left) && clear(&(t * right), &(t * left))).then_some((right, left))
}
