//! A learned grasp from one draw: both palms put onto opposite faces of the cloud and levelled,
//! the mask snapped onto a face the grasp can turn down (or the draw's or the given T), the
//! pair turned about its axis and raised until both boxes clear the table.

use cloud::normals::pca_normal;
use model::Draw;
use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use robot::PalmBox;

use super::job_timing::{JobStage, JobTiming};
use super::placement::{lifted, on_surface};
use super::pose::{iso, sigmoid, transform_distance};
use super::proposal::{Proposal, Proposer};
use crate::candidate::Draw as CandidateDraw;
use crate::geometry::{CONTACT_EDGE_M, Face, MASK_AXIS_COS, ObjectFaces, mask_transform_of};

/// Grasp palms on the cloud must face each other this closely (−cos of their normals; the
/// planner refuses below 0.9).
const ANTIPODAL_MIN_COS: f64 = 0.95;

/// A grasp's palm pair: each palm's box and pose, the grasp axis (the right palm's normal) and
/// the pair's score.
struct Pair<'a> {
    boxes: [(&'a PalmBox, Isometry3<f64>); 2],
    axis: Vector3<f64>,
    score: f32,
}

/// A grasp from one draw: both palms, and the mask (or the draw's T, or the given T). The
/// palms come first: they fix the grasp axis, which a mask face must lie along.
pub(super) fn proposal(p: &Proposer, d: &Draw, timing: &mut JobTiming) -> Option<Proposal> {
    let started = timing.stages.start(JobStage::Palms);
    let pair = facing_palms(p, d);
    timing.stages.stop(started);
    let pair = pair?;
    let started = timing.stages.start(JobStage::TopK);
    let subgoal = mask_and_goal(p, d, &pair.axis);
    timing.stages.stop(started);
    let (mask, disagreement, goal) = subgoal?;
    let started = timing.stages.start(JobStage::Palms);
    let result = (|| {
        let goal = goal?;
        let palms = turned_to_clear(&pair.boxes, &pair.axis, |turned| {
            lifted(turned, &goal, p.clearance_m, p.top_z - CONTACT_EDGE_M)
        })?;
        let (pr, pl) = (palms[0], palms[1]);
        let carries_t = p.to_go.is_some() || d.transform.is_some();
        Some(Proposal {
            draw: CandidateDraw {
                palm_right: Some(pr),
                palm_left: Some(pl),
                transform: carries_t.then_some(goal),
                mask: if carries_t { Vec::new() } else { mask },
                score: pair.score,
            },
            disagreement,
        })
    })();
    timing.stages.stop(started);
    result
}

/// The draw's best-ranked palm pair pressed straight against each other, both onto a pair of
/// opposite segmented faces or neither (a curved side's RANSAC strips are no faces to lay a
/// palm on: there the palms go onto the outermost points under them), levelled; `None` when a
/// palm is missing or faces up or down, or the two do not face each other.
fn facing_palms<'a>(p: &Proposer<'a>, d: &Draw) -> Option<Pair<'a>> {
    let [right, left] = d.best_palms(p.centroid);
    let (right, left) = (right?, left?);
    let (pr, pl) = opposite(&iso(&right.pose), &iso(&left.pose));
    let normal = |p: &Isometry3<f64>| p.rotation * Vector3::y();
    let (fr, fl) = p
        .faces
        .and_then(|f| Some((on_face(&pr, f)?, on_face(&pl, f)?)))
        .filter(|(r, l)| normal(r).dot(&normal(l)) <= -ANTIPODAL_MIN_COS)
        .unwrap_or_else(|| (on_surface(&pr, p.seen), on_surface(&pl, p.seen)));
    let boxes = [(&p.palms.right, level(&fr)?), (&p.palms.left, level(&fl)?)];
    // Palms turned onto faces that are not opposite cannot squeeze the object.
    let axis = normal(&boxes[0].1);
    if axis.dot(&normal(&boxes[1].1)) > -ANTIPODAL_MIN_COS {
        return None;
    }
    Some(Pair {
        boxes,
        axis,
        score: sigmoid(0.5 * (right.logit + left.logit)),
    })
}

/// The draw's mask (top-k, snapped onto a face across `axis` when the faces are known), how far
/// the draw disagrees with a given T, and the goal: the given T, the draw's, or the mask's
/// face-down estimate (`None` if the mask spans no plane). `None` when no face takes the mask.
fn mask_and_goal(
    p: &Proposer,
    d: &Draw,
    axis: &Vector3<f64>,
) -> Option<(Vec<usize>, f64, Option<Isometry3<f64>>)> {
    let mask: Vec<usize> = match (&d.mask_logits, p.faces) {
        (Some(logits), Some(faces)) => snapped(
            &model::top_k_indices(logits, p.top_k),
            logits,
            faces,
            (p.top_k, axis),
        )?,
        (Some(logits), None) => model::top_k_indices(logits, p.top_k),
        (None, _) => Vec::new(),
    };
    let disagreement = match (p.on_table, d.transform, p.to_go) {
        (Some(table), None, _) if !mask.is_empty() => {
            1.0 - mask.iter().filter(|&&i| table[i]).count() as f64 / mask.len() as f64
        }
        (_, Some(t), Some(goal)) => transform_distance(&iso(&t), &goal, p.length_scale_m),
        _ => 0.0,
    };
    let goal = match (p.to_go, d.transform) {
        (Some(t), _) => Some(t),
        (None, Some(t)) => Some(iso(&t)),
        (None, None) => mask_transform_of(p.seen, &p.c, &mask),
    };
    Some((mask, disagreement, goal))
}

/// The top-k mask `top` moved onto one face of the cloud that a grasp about `axis` can turn
/// onto the table (its normal across the axis): of those faces, the one holding most of `top`,
/// then of highest mean logit, its `k` points of highest logit (all of a smaller face). `top`
/// itself when no face is segmented across the axis at all (e.g. a cylinder's curved side). A
/// mask across an edge registers to a pose standing on that edge; one on a face the palms
/// squeeze cannot be turned down.
pub(super) fn snapped(
    top: &[usize],
    logits: &[f32],
    faces: &ObjectFaces,
    (k, axis): (usize, &Vector3<f64>),
) -> Option<Vec<usize>> {
    let across: Vec<&Face> = faces
        .faces
        .iter()
        .filter(|f| f.normal.dot(axis).abs() < MASK_AXIS_COS)
        .collect();
    if across.is_empty() {
        return Some(top.to_vec());
    }
    // Most of the top-k points, then the highest mean logit (a draw whose top-k lie on no such
    // face still prefers one of them).
    let mean = |f: &Face| {
        f.inliers.iter().map(|i| logits[*i]).sum::<f32>() / f.inliers.len().max(1) as f32
    };
    let face = across.iter().max_by(|a, b| {
        let count = |f: &Face| top.iter().filter(|i| f.inliers.contains(i)).count();
        count(a).cmp(&count(b)).then(mean(a).total_cmp(&mean(b)))
    })?;
    let mut points = face.inliers.clone();
    points.sort_by(|a, b| logits[*b].total_cmp(&logits[*a]));
    points.truncate(k);
    Some(points)
}

/// Two proposed grasp palms moved across the grasp axis (the right palm's normal) to the mean of
/// their positions there, so that they press straight against each other: palms that miss each
/// other twist the object in the grip as they squeeze.
fn opposite(right: &Isometry3<f64>, left: &Isometry3<f64>) -> (Isometry3<f64>, Isometry3<f64>) {
    let a = right.rotation * Vector3::y();
    let (r, l) = (right.translation.vector, left.translation.vector);
    let across = |v: Vector3<f64>| v - a * v.dot(&a);
    let mean = (across(r) + across(l)) / 2.0;
    let moved = |p: &Isometry3<f64>, v: Vector3<f64>| {
        Isometry3::from_parts(Translation3::from(mean + a * v.dot(&a)), p.rotation)
    };
    (moved(right, r), moved(left, l))
}

/// A proposed grasp palm is put onto a segmented side face when their normals are this close
/// (cos; about 30° off).
const FACE_SNAP_COS: f64 = 0.87;

/// `palm` turned flat onto the segmented side face whose outward normal is nearest its own (by
/// the least turn, which keeps the fingers' direction as near as it can) and moved along that
/// normal onto the face's plane; `None` when no side face is within [`FACE_SNAP_COS`]. The
/// model's normals and positions are some degrees and millimetres off: a palm that meets the
/// face at an edge, or that starts a few millimetres off it, loses the squeeze (a 7 mm squeeze
/// is gone by a 5 mm gap) and lets the object slip or drop. The plane is fitted again to the
/// face's own points (RANSAC's fit may hold a few points past its edges, some degrees off).
fn on_face(palm: &Isometry3<f64>, faces: &ObjectFaces) -> Option<Isometry3<f64>> {
    let n = palm.rotation * Vector3::y();
    let face = faces
        .sides()
        .into_iter()
        .filter(|f| f.normal.dot(&n) > FACE_SNAP_COS)
        .max_by(|a, b| a.normal.dot(&n).total_cmp(&b.normal.dot(&n)))?;
    let mut normal = pca_normal(&faces.points, face.inliers.iter().copied()).into_inner();
    if normal.dot(&face.normal) < 0.0 {
        normal = -normal;
    }
    let mean = face
        .inliers
        .iter()
        .fold(Vector3::zeros(), |a, i| a + faces.points[*i].coords)
        / face.inliers.len().max(1) as f64;
    let turn = UnitQuaternion::rotation_between(&n, &normal)?;
    let p = palm.translation.vector;
    let at = p - normal * (p - mean).dot(&normal);
    Some(Isometry3::from_parts(
        Translation3::from(at),
        turn * palm.rotation,
    ))
}

/// Turns of the palm pair about the grasp axis tried, in order, when the proposed fingers'
/// direction leaves a palm box in the table (rad): the proposal, then ever further either way.
const GRASP_TURNS_RAD: [f64; 9] = [0.0, 0.26, -0.26, 0.52, -0.52, 0.79, -0.79, 1.05, -1.05];

/// The first of the palm pair turned about the grasp axis by [`GRASP_TURNS_RAD`] (each palm
/// about its own contact; both keep facing each other) that `clear` accepts, and what it gave.
/// The model's palms come with a fingers' direction learned to some degrees; where that
/// direction leaves a box in the table at the start or the goal, a nearby one that does not
/// is the same grasp, as the baselines solve their contacts for clearance.
pub(super) fn turned_to_clear(
    palms: &[(&PalmBox, Isometry3<f64>); 2],
    axis: &Vector3<f64>,
    clear: impl Fn(&[(&PalmBox, Isometry3<f64>)]) -> Option<Vec<Isometry3<f64>>>,
) -> Option<Vec<Isometry3<f64>>> {
    let axis = Unit::new_normalize(*axis);
    GRASP_TURNS_RAD.iter().find_map(|&a| {
        let turn = UnitQuaternion::from_axis_angle(&axis, a);
        let turned =
            palms.map(|(b, p)| (b, Isometry3::from_parts(p.translation, turn * p.rotation)));
        clear(&turned)
    })
}

/// A grasp palm turned about its contact so that its normal is horizontal, by the least turn:
/// the object rests on a face, so the faces a grasp squeezes are upright, and a palm tilted by
/// a noisy face fit sweeps its pre-pose down into the table. `None` for a palm facing up or
/// down.
pub(super) fn level(palm: &Isometry3<f64>) -> Option<Isometry3<f64>> {
    let n = palm.rotation * Vector3::y();
    let flat = Vector3::new(n.x, n.y, 0.0);
    if flat.norm() < LEVEL_MIN_HORIZONTAL {
        return None;
    }
    let turn = UnitQuaternion::rotation_between(&n, &flat.normalize())?;
    Some(Isometry3::from_parts(
        palm.translation,
        turn * palm.rotation,
    ))
}

/// Least horizontal part of a grasp palm's normal before it is levelled (cos 60° off level).
const LEVEL_MIN_HORIZONTAL: f64 = 0.5;
