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

use std::f64::consts::PI;

use cloud::normals::pca_normal;
use nalgebra::{Isometry3, Point3, Unit, UnitQuaternion, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use robot::transform_about;

use crate::baseline::{Baseline, Rules};
use crate::candidate::Draw;
use crate::job::SampleError;
use crate::object_faces::{Face, ObjectFaces};
use crate::palm_box::palm_pose;

/// A mask face whose normal is within this of perpendicular to the grasp axis (|cos| below it)
/// is a face the grasp can turn onto the table with a quarter turn about that axis.
pub(crate) const MASK_AXIS_COS: f64 = 0.3;
/// A face normal within this of the horizontal direction away from (or towards) the robot in
/// the palms' face plane (cos above it) is the far (near) face.
pub(crate) const FAR_FACE_COS: f64 = 0.8;
/// Points of the cloud within this of its extreme along a direction make a mask when RANSAC
/// found no face there (m).
const MASK_SLAB_M: f64 = 0.005;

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
    face_down_of(&faces.points, &faces.centroid, normal)
}

/// [`face_down_transform`] of bare points about their centroid `c`.
pub fn face_down_of(
    points: &[Point3<f64>],
    c: &Point3<f64>,
    normal: &Vector3<f64>,
) -> Isometry3<f64> {
    let down = -Vector3::z();
    let rot = UnitQuaternion::rotation_between(normal, &down).unwrap_or_else(|| {
        // The face looks straight up: turn it over about a horizontal axis.
        let axis = Unit::try_new(normal.cross(&Vector3::x()), 1e-9).unwrap_or(Vector3::y_axis());
        UnitQuaternion::from_axis_angle(&axis, PI)
    });
    let lowest = points
        .iter()
        .map(|p| (rot * (p - c)).z)
        .fold(f64::INFINITY, f64::min);
    transform_about(c.coords.into(), rot, [c.x, c.y, -lowest])
}

/// [`face_down_transform`] for the plane fitted to the masked points (`None` if they span no
/// plane): a quick stand-in for mask registration.
pub fn mask_transform(faces: &ObjectFaces, mask: &[usize]) -> Option<Isometry3<f64>> {
    mask_transform_of(&faces.points, &faces.centroid, mask)
}

/// [`mask_transform`] of bare points about their centroid `c`.
pub fn mask_transform_of(
    points: &[Point3<f64>],
    c: &Point3<f64>,
    mask: &[usize],
) -> Option<Isometry3<f64>> {
    let pts: Vec<usize> = mask.iter().copied().filter(|i| *i < points.len()).collect();
    if pts.len() < 3 {
        return None;
    }
    let mean = pts
        .iter()
        .fold(Vector3::zeros(), |a, i| a + points[*i].coords)
        / pts.len() as f64;
    let mut n = pca_normal(points, pts.iter().copied()).into_inner();
    if n.dot(&(mean - c.coords)) < 0.0 {
        n = -n;
    }
    Some(face_down_of(points, c, &n))
}

/// An interval `[lo, hi]`; empty when `lo > hi`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Span(pub f64, pub f64);

impl Span {
    /// Points `x` with `slope · x + offset ≥ 0` kept.
    pub(crate) fn at_least(self, slope: f64, offset: f64) -> Span {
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

    pub(crate) fn draw(self, rng: &mut ChaCha8Rng) -> Option<f64> {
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
pub(crate) struct MaskChoice<'a> {
    /// The face, if RANSAC found one on the masked side.
    pub face: Option<&'a Face>,
    /// The outward direction of the masked side.
    pub normal: Vector3<f64>,
}

/// Where the contacts of a grasp may lie: the cloud's extent along `away` and up, and the
/// reference contact on the right face (at the centroid's height and position along `away`).
pub(crate) struct ContactFrame<'a> {
    /// The right palm's face.
    pub rf: &'a Face,
    /// The left palm's face.
    pub lf: &'a Face,
    /// The horizontal direction in the faces' plane pointing away from the robot.
    pub away: Vector3<f64>,
    /// The fingers' direction.
    pub fingers: Vector3<f64>,
    /// Extent of the cloud along `away` about the centroid (m).
    pub u: (f64, f64),
    /// Height range of the contacts (m).
    pub z: (f64, f64),
    /// The reference contact.
    pub p0: Point3<f64>,
}

impl ContactFrame<'_> {
    /// Both palms for a right contact at `at_r`: through the object along the right face's
    /// normal onto the left face.
    pub fn pair(&self, at_r: Point3<f64>) -> Option<(Isometry3<f64>, Isometry3<f64>)> {
        let (rf, lf) = (self.rf, self.lf);
        let cos = lf.normal.dot(&rf.normal);
        let at_l = at_r - rf.normal * ((lf.normal.dot(&at_r.coords) - lf.offset) / cos);
        Some((
            palm_pose(&rf.normal, &self.fingers, &at_r)?,
            palm_pose(&lf.normal, &self.fingers, &at_l)?,
        ))
    }

    /// The right contact shifted by `ds` along `away` and `dd` up from the reference one.
    pub fn at(&self, ds: f64, dd: f64) -> Point3<f64> {
        self.rf
            .project(&(self.p0 + self.away * ds + Vector3::z() * dd))
    }
}

impl Baseline {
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
    pub(crate) fn grasp<R: Rules>(
        &self,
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
        let o = &self.options;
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
            if let Some(draw) = self.grasp_draw(rules, faces, (rf, lf), &away, to_go, rng) {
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
        &self,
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
        let phi = rules.grasp_fingers_angle(&self.options, far, rng);
        let fingers = -Vector3::z() * phi.cos() + away * phi.sin();
        let frame = self.contact_frame(faces, rf, lf, away, &fingers);
        let (right, left) = self.grasp_contacts(rules, &frame, &t, rng)?;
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
                out.mask = rules.grasp_mask_points(&self.options, faces, &m);
                out.score = out.mask.len() as f32 / faces.points.len() as f32;
            }
            (None, None) => return None,
        }
        Some(out)
    }

    /// The contact frame of palms on `rf` (right) and `lf` (left) with `fingers`.
    fn contact_frame<'a>(
        &self,
        faces: &ObjectFaces,
        rf: &'a Face,
        lf: &'a Face,
        away: &Vector3<f64>,
        fingers: &Vector3<f64>,
    ) -> ContactFrame<'a> {
        let c = faces.centroid;
        // The cloud's extent along `away` and up (the object rests on the table).
        let along = |p: &Point3<f64>| away.dot(&(p - c));
        let u = faces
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
        let p0 = rf.project(&Point3::new(c.x, c.y, (z_lo + z_hi) / 2.0));
        let p0 = p0 - away * along(&p0);
        ContactFrame {
            rf,
            lf,
            away: *away,
            fingers: *fingers,
            u,
            z: (z_lo, z_hi),
            p0,
        }
    }

    /// Contact poses of both palms: the shift drawn by [`Rules::grasp_shift`]; draws whose
    /// palm boxes do not clear the table at the start and with subgoal `t` are rejected.
    fn grasp_contacts<R: Rules>(
        &self,
        rules: &R,
        frame: &ContactFrame,
        t: &Isometry3<f64>,
        rng: &mut ChaCha8Rng,
    ) -> Option<(Isometry3<f64>, Isometry3<f64>)> {
        let (rb, lb) = (&self.palms.right, &self.palms.left);
        let cl = self.options.clearance_m;
        let (ds, dd) = rules.grasp_shift(frame, &self.palms, &self.options, t, rng)?;
        let (right, left) = frame.pair(frame.at(ds, dd))?;
        let clear = |r: &Isometry3<f64>, l: &Isometry3<f64>| rb.clear(r, cl) && lb.clear(l, cl);
        (clear(&right, &left) && clear(&(t * right), &(t * left))).then_some((right, left))
    }
}

/// The cloud points within [`MASK_SLAB_M`] of the cloud's extreme along `dir`.
pub(crate) fn slab(faces: &ObjectFaces, dir: &Vector3<f64>) -> Vec<usize> {
    let top = faces
        .points
        .iter()
        .map(|p| dir.dot(&p.coords))
        .fold(f64::NEG_INFINITY, f64::max);
    (0..faces.points.len())
        .filter(|i| dir.dot(&faces.points[*i].coords) >= top - MASK_SLAB_M)
        .collect()
}
