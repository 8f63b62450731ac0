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

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::{Isometry3, Point3, Unit, UnitQuaternion, Vector3};
use planner::skills::transform_about;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use cloud::normals::pca_normal;

use crate::candidate::Draw;
use crate::object_faces::{Face, ObjectFaces};
use crate::palm_box::palm_pose;
use crate::pull_push::CONTACT_EDGE_M;
use crate::sampler::{SampleError, Sampler, SamplerKind};

/// A mask face whose normal is within this of perpendicular to the grasp axis (|cos| below it)
/// is a face the grasp can turn onto the table with a quarter turn about that axis.
const MASK_AXIS_COS: f64 = 0.3;
/// A face normal within this of the horizontal direction away from (or towards) the robot in
/// the palms' face plane (cos above it) is the far (near) face.
const FAR_FACE_COS: f64 = 0.8;
/// Points of the cloud within this of its extreme along a direction make a mask when RANSAC
/// found no face there (m).
const MASK_SLAB_M: f64 = 0.005;
/// Uniform grasps: the fingers' smallest angle from straight down (rad); draws between it and
/// horizontal.
const UNIFORM_FINGERS_RAD: f64 = PI / 3.0;

/// A last-step subgoal tilting the object by less than this needs no particular grasp axis.
const TILT_FREE_RAD: f64 = 15.0 * PI / 180.0;

/// The horizontal axis a grasp must turn the object about to achieve `rotation` (which then
/// only adds a yaw): `rotation = Rz(α) · R(h, θ)` with `h = u × z`, `u = rotation⁻¹ z`.
/// `None` when the rotation tilts the object by less than [`TILT_FREE_RAD`].
pub fn turn_axis(rotation: &UnitQuaternion<f64>) -> Option<Vector3<f64>> {
    let u = rotation.inverse() * Vector3::z();
    if u.z.clamp(-1.0, 1.0).acos() < TILT_FREE_RAD {
        return None;
    }
    u.cross(&Vector3::z()).try_normalize(1e-9)
}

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
/// plane): a quick stand-in for mask registration.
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

/// An interval `[lo, hi]`; empty when `lo > hi`.
#[derive(Debug, Clone, Copy)]
struct Span(f64, f64);

impl Span {
    /// Points `x` with `slope · x + offset ≥ 0` kept.
    fn at_least(self, slope: f64, offset: f64) -> Span {
        if slope.abs() < 1e-9 {
            return if offset >= 0.0 { self } else { Span(1.0, 0.0) };
        }
        let x = -offset / slope;
        if slope > 0.0 {
            Span(self.0.max(x), self.1)
        } else {
            Span(self.0, self.1.min(x))
        }
    }

    fn draw(self, rng: &mut ChaCha8Rng) -> Option<f64> {
        (self.0 <= self.1).then(|| {
            if self.1 - self.0 < 1e-9 {
                self.0
            } else {
                rng.random_range(self.0..=self.1)
            }
        })
    }
}

/// Where a mask turns the object: the face (if RANSAC found it) and the estimated subgoal.
struct MaskChoice<'a> {
    face: Option<&'a Face>,
    /// The outward direction of the masked side.
    normal: Vector3<f64>,
}

impl Sampler {
    /// Grasp palms (right palm on the face towards −y) and a mask or the given subgoal.
    ///
    /// The mask is a side face perpendicular to the grasp axis (registration turns it down
    /// with a quarter turn about that axis). Uniform: a random antipodal pair of side faces, a
    /// random such face as the mask (all its points), a random contact on the faces and fingers
    /// at a random angle between 30° towards the robot from straight down and horizontal away
    /// from it, redrawn until the palms clear the table at the start and the estimated goal.
    /// Heuristic: the pair whose normals lie closest to ±y, the face away from the robot as the
    /// mask (the points nearest its plane), fingers horizontal away from the robot tilted down
    /// by up to [`crate::SamplerOptions::grasp_max_tilt_rad`], the contact drawn where both palm
    /// boxes clear the table at the start and at the goal ([`face_down_transform`]) and the
    /// pads stay on the faces. On a last step the given subgoal replaces the mask's; the
    /// heuristic then takes the pair across the subgoal's tilt axis ([`turn_axis`]).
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
        let c = faces.centroid;
        // The heuristic's pair: on a last step that tilts the object, the faces across the axis
        // of the tilt (the palms turn the object about the line through them); else the pair
        // across ±y, where both arms reach from their sides.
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
        let heuristic = self.kind() == SamplerKind::Heuristic;
        for _ in 0..o.tries {
            let (rf, lf) = match best_pair {
                Some(pair) if heuristic => pair,
                _ => pairs[rng.random_range(0..pairs.len())],
            };
            // The horizontal direction in the palms' face plane pointing away from the robot.
            let mut away = rf.normal.cross(&Vector3::z());
            if away.dot(&Vector3::new(c.x, c.y, 0.0)) < 0.0 {
                away = -away;
            }
            let Some(away) = away.try_normalize(1e-9) else {
                continue;
            };
            // Fingers f(φ) = cos φ · down + sin φ · away; φ = π/2 is horizontal away from the
            // robot. Fingers that start lower end pointing at the robot after the quarter turn
            // and, like a near face turned down (fingers about down at the start), all but
            // never plan; the heuristic keeps the far face and fingers within a few degrees of
            // horizontal, where the arms stay clear of the body through the turn.
            let tilt = o.grasp_max_tilt_rad;
            let families = [heuristic || rng.random_bool(0.5)];
            for far in families {
                let mask = match to_go {
                    Some(_) => None,
                    None => match self.grasp_mask(faces, &rf.normal, &away, far, rng) {
                        Some(m) => Some(m),
                        None => continue,
                    },
                };
                let t = match (&to_go, &mask) {
                    (Some(t), _) => *t,
                    (None, Some(m)) => face_down_transform(faces, &m.normal),
                    (None, None) => continue,
                };
                let phi = if heuristic {
                    rng.random_range(FRAC_PI_2 - tilt..=FRAC_PI_2)
                } else {
                    rng.random_range(UNIFORM_FINGERS_RAD..=FRAC_PI_2)
                };
                let fingers = -Vector3::z() * phi.cos() + away * phi.sin();
                let Some((right, left)) =
                    self.grasp_contacts(faces, rf, lf, &away, &fingers, &t, rng)
                else {
                    continue;
                };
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
                        out.mask = match (m.face, heuristic) {
                            (Some(face), true) => faces.nearest_to_plane(face, o.mask_points),
                            (Some(face), false) => face.inliers.clone(),
                            (None, _) => slab(faces, &m.normal),
                        };
                        out.score = out.mask.len() as f32 / faces.points.len() as f32;
                    }
                    (None, None) => continue,
                }
                return Ok(out);
            }
        }
        Err(SampleError::NoClearance {
            skill: "grasp",
            tries: o.tries,
        })
    }

    /// The mask side for palms on faces of normal ±`axis`: heuristic: the far face (`far`) or
    /// the near one, a RANSAC face if there is one there, else the cloud's extreme slab;
    /// uniform: a random face perpendicular to the axis with a horizontal normal.
    fn grasp_mask<'a>(
        &self,
        faces: &'a ObjectFaces,
        axis: &Vector3<f64>,
        away: &Vector3<f64>,
        far: bool,
        rng: &mut ChaCha8Rng,
    ) -> Option<MaskChoice<'a>> {
        if self.kind() == SamplerKind::Uniform {
            let options: Vec<&Face> = faces
                .sides()
                .into_iter()
                .filter(|f| f.normal.dot(axis).abs() < MASK_AXIS_COS)
                .collect();
            if options.is_empty() {
                return None;
            }
            let face = options[rng.random_range(0..options.len())];
            return Some(MaskChoice {
                face: Some(face),
                normal: face.normal,
            });
        }
        let dir = if far { *away } else { -away };
        let face = faces
            .sides()
            .into_iter()
            .filter(|f| f.normal.dot(&dir) > FAR_FACE_COS)
            .max_by(|a, b| a.normal.dot(&dir).total_cmp(&b.normal.dot(&dir)));
        match face {
            Some(f) => Some(MaskChoice {
                face: Some(f),
                normal: f.normal,
            }),
            None => (slab(faces, &dir).len() >= 3).then_some(MaskChoice {
                face: None,
                normal: dir,
            }),
        }
    }

    /// Contact poses of both palms with `fingers`, on the faces `rf` (right) and `lf` (left):
    /// uniform: a random point of the right face's extent; heuristic: drawn within the region
    /// where both palm boxes clear the table at the start and with subgoal `t`. Both kinds keep
    /// the contact on the faces (pads inside the cloud's extent) and reject draws that do not
    /// clear.
    #[allow(clippy::too_many_arguments)]
    fn grasp_contacts(
        &self,
        faces: &ObjectFaces,
        rf: &Face,
        lf: &Face,
        away: &Vector3<f64>,
        fingers: &Vector3<f64>,
        t: &Isometry3<f64>,
        rng: &mut ChaCha8Rng,
    ) -> Option<(Isometry3<f64>, Isometry3<f64>)> {
        let (rb, lb) = (&self.palms.right, &self.palms.left);
        let cl = self.options.clearance_m;
        let c = faces.centroid;
        // The cloud's extent along `away` and up (the object rests on the table).
        let along = |p: &Point3<f64>| away.dot(&(p - c));
        let (u_lo, u_hi) = faces
            .points
            .iter()
            .map(along)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), u| {
                (a.min(u), b.max(u))
            });
        let z_hi = faces
            .points
            .iter()
            .map(|p| p.z)
            .fold(f64::NEG_INFINITY, f64::max);
        let z_lo = faces.min_z.max(0.0);
        let e = CONTACT_EDGE_M;
        let pair = |at_r: Point3<f64>| {
            // Through the object along the right face's normal onto the left face.
            let cos = lf.normal.dot(&rf.normal);
            let at_l = at_r - rf.normal * ((lf.normal.dot(&at_r.coords) - lf.offset) / cos);
            Some((
                palm_pose(&rf.normal, fingers, &at_r)?,
                palm_pose(&lf.normal, fingers, &at_l)?,
            ))
        };
        // The reference contact: the right face's plane at the centroid's height and position
        // along `away`.
        let p0 = rf.project(&Point3::new(c.x, c.y, (z_lo + z_hi) / 2.0));
        let p0 = p0 - away * along(&p0);
        let up = Vector3::z();
        let at = |ds: f64, dd: f64| rf.project(&(p0 + away * ds + up * dd));
        let (ds, dd) = if self.kind() == SamplerKind::Uniform {
            (
                rng.random_range(u_lo + e..=(u_hi - e).max(u_lo + e)),
                rng.random_range(z_lo + e - p0.z..=(z_hi - e - p0.z).max(z_lo + e - p0.z)),
            )
        } else {
            let (r0, l0) = pair(p0)?;
            // Lowest box points, linear in the contact's shift (ds along away, dd up).
            let start = rb.lowest_z(&r0).min(lb.lowest_z(&l0)) - cl - 1e-4;
            let goal = rb.lowest_z(&(t * r0)).min(lb.lowest_z(&(t * l0))) - cl - 1e-4;
            let (gs, gd) = ((t.rotation * away).z, (t.rotation * up).z);
            let d_span = Span(z_lo + e - p0.z, z_hi - e - p0.z).at_least(1.0, start);
            // The goal bound couples both shifts; the span of dd that leaves some ds.
            let s_full = Span(u_lo + e, u_hi - e);
            let best_s = gs.max(0.0) * s_full.1 + gs.min(0.0) * s_full.0;
            let d_span = d_span.at_least(gd, goal + best_s);
            let dd = d_span.draw(rng)?;
            let ds = s_full.at_least(gs, goal + gd * dd).draw(rng)?;
            (ds, dd)
        };
        let (right, left) = pair(at(ds, dd))?;
        let clear = |r: &Isometry3<f64>, l: &Isometry3<f64>| rb.clear(r, cl) && lb.clear(l, cl);
        (clear(&right, &left) && clear(&(t * right), &(t * left))).then_some((right, left))
    }
}

/// The cloud points within [`MASK_SLAB_M`] of the cloud's extreme along `dir`.
fn slab(faces: &ObjectFaces, dir: &Vector3<f64>) -> Vec<usize> {
    let top = faces
        .points
        .iter()
        .map(|p| dir.dot(&p.coords))
        .fold(f64::NEG_INFINITY, f64::max);
    (0..faces.points.len())
        .filter(|i| dir.dot(&faces.points[*i].coords) >= top - MASK_SLAB_M)
        .collect()
}
