//! Palm placement shared by every learned skill: a proposal moved onto the cloud's surface under
//! it, and raised until its box clears the table.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use robot::PalmBox;

use crate::geometry::rise_to_clear;

/// A proposed palm is turned flat onto the face under it when their normals are this close (cos).
const FACE_FIT_COS: f64 = 0.94;

/// Points of the cloud this close to a palm's contact point across its normal decide where its
/// face is (m).
const SURFACE_RADIUS_M: f64 = 0.025;

/// `palm` moved along its normal (its y axis, the face's outward normal) onto the outermost
/// cloud points near its contact point in that direction: a proposal's position is a few
/// millimetres off, and a palm that starts inside the object squeezes or presses it by that much
/// more than the skill means to (one outside does not touch it).
pub(super) fn on_surface(palm: &Isometry3<f64>, seen: &[Point3<f64>]) -> Isometry3<f64> {
    let n = palm.rotation * Vector3::y();
    let at = palm.translation.vector;
    let near: Vec<usize> = (0..seen.len())
        .filter(|&i| {
            let d = seen[i].coords - at;
            (d - n * d.dot(&n)).norm() <= SURFACE_RADIUS_M
        })
        .collect();
    // The palm turned flat onto the face the nearby points span, when they span one close to
    // the proposed normal (the model's normals are some degrees off; a tilted palm meets the
    // face at an edge).
    let mut palm = *palm;
    if near.len() >= 5 {
        let mut face = cloud::normals::pca_normal(seen, near.iter().copied()).into_inner();
        if face.dot(&n) < 0.0 {
            face = -face;
        }
        if face.dot(&n) > FACE_FIT_COS
            && let Some(turn) = UnitQuaternion::rotation_between(&n, &face)
        {
            palm = Isometry3::from_parts(palm.translation, turn * palm.rotation);
        }
    }
    let n = palm.rotation * Vector3::y();
    let support = near
        .iter()
        .map(|&i| seen[i].coords.dot(&n))
        .fold(f64::NEG_INFINITY, f64::max);
    if !support.is_finite() {
        return palm;
    }
    let shift = support - palm.translation.vector.dot(&n);
    Translation3::from(n * shift) * palm
}

/// Steps of the rise ladder that lifts learned contacts clear of the table (m).
const RISE_STEP_M: f64 = 0.005;

/// Most rises [`lifted`] tries (0.5 m in [`RISE_STEP_M`] steps): an object's face is never
/// higher, and a cloud far up (a top at 1e30 m) would otherwise keep it rising for ever.
const MAX_RISE_STEPS: usize = 100;

/// The palms raised along z by the least rise (the start's need, then steps of [`RISE_STEP_M`])
/// that keeps every box clear of the table at the start and after `goal`, with every contact
/// at most `top_z` high (still on the object's face); `None` if no rise does. Like the
/// baselines, which solve the contact height for clearance, this corrects a proposal's height
/// by the table it would otherwise hit.
pub(super) fn lifted(
    palms: &[(&PalmBox, Isometry3<f64>)],
    goal: &Isometry3<f64>,
    clearance_m: f64,
    top_z: f64,
) -> Option<Vec<Isometry3<f64>>> {
    let need = palms
        .iter()
        .map(|(b, p)| rise_to_clear(b, p, clearance_m))
        .fold(0.0, f64::max);
    let mut rise = need;
    for _ in 0..MAX_RISE_STEPS {
        let up = Translation3::new(0.0, 0.0, rise);
        let moved: Vec<Isometry3<f64>> = palms.iter().map(|(_, p)| up * p).collect();
        if moved.iter().any(|p| p.translation.vector.z > top_z) {
            return None;
        }
        let clear = palms
            .iter()
            .zip(&moved)
            .all(|((b, _), p)| b.clear(p, clearance_m) && b.clear(&(goal * p), clearance_m));
        if clear {
            return Some(moved);
        }
        rise += RISE_STEP_M;
    }
    None
}
