//! Skill parameters drawn from the privileged object model (true shape and settled pose): palm
//! contact poses on the object's faces (a cuboid's six, or the facets of any other shape's
//! hull, `crate::faces`) and the subgoal transform T.
//!
//! - Pull: palm on the top face at a random point (inset from the edges), fingers horizontal at a
//!   random yaw about the normal; T = SE(2) about the centroid to a random xy of the pull region
//!   with a yaw change in ±π/2.
//! - Push: palm on a random side face, fingers down, the contact high enough that the palm clears
//!   the table; T = a constant-curvature arc along the push direction (length 3–15 cm, turning
//!   no tighter than the Dubins radius, yaw change within ±0.5 rad).
//! - Grasp: palms at opposite points of the antipodal side faces whose normals lie closest to ±y
//!   (the right palm towards −y), fingers in the face plane anywhere from straight down to
//!   horizontal away from the robot, the contact raised along the face where the palms would
//!   not clear the table;
//!   T = a quarter turn about the grasp axis onto a neighbouring face (another stable pose; the
//!   direction that keeps the fingers from pointing up), then a yaw within ±π/6 and a shift of
//!   the centroid within ±4 cm, resting on the table.
//!
//! On a shape other than a cuboid, a pull needs a top facet within 14° of level and as large as
//! [`MIN_TOP_AREA_M2`]; a grasp takes a pair of side facets antipodal within
//! [`ANTIPODAL_DEG`] (within the friction cone of μ = 1) that reach high enough for the palms to
//! clear the table, the left contact straight across from the right one; its turn about the grasp axis puts another facet down (one whose normal is
//! across the axis), at random among those that keep the fingers down.
//!
//! Every draw is retried (up to [`PrivilegedOptions::tries`]) until each palm clears the table by
//! [`PrivilegedOptions::clearance_m`] at the start and at the goal, with its fingers not pointing up.

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use planner::skills::SkillParams;
use rand::Rng;
use robot::{PalmBox, RobotModel};
use shared_types::ObjectShape;
use shared_types::messages::SkillKind;

use crate::faces::{Face, face_point, faces_of};
use crate::start_state::sample_xy;
use shared_types::config::{Config, RegionsConfig};

/// Tunables of parameter sampling.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrivilegedOptions {
    /// Least height of a palm box above the table at the start and the goal (m).
    pub clearance_m: f64,
    /// Draws per candidate before giving up.
    pub tries: usize,
    /// Turning radius of push arcs (the planner's Dubins radius, m).
    pub push_radius_m: f64,
    /// Where pull and push subgoals may take the object.
    pub regions: RegionsConfig,
}

impl PrivilegedOptions {
    /// The configured palm clearance and tries (`[sampler]`), Dubins radius (`[skills]`) and
    /// regions.
    pub fn from_config(config: &Config) -> PrivilegedOptions {
        PrivilegedOptions {
            clearance_m: config.sampler.clearance_m,
            tries: config.sampler.tries,
            push_radius_m: config.skills.dubins_radius_m,
            regions: config.regions,
        }
    }
}

impl Default for PrivilegedOptions {
    /// The bundled configuration's.
    fn default() -> Self {
        PrivilegedOptions::from_config(&Config::default_config())
    }
}

/// Why no parameters were drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SampleFailure {
    /// No face of the needed kind (no horizontal-normal side face).
    NoFace,
    /// No draw kept the palms clear of the table (the object is too low for the palm).
    NoClearance,
    /// Every draw put a palm where the object's hull bridges a hollow or a notch (a mug's
    /// opening), off the true surface.
    OffSurface,
}

impl SampleFailure {
    /// A short stable code for histograms.
    pub fn code(self) -> &'static str {
        match self {
            SampleFailure::NoFace => "sample_no_face",
            SampleFailure::NoClearance => "sample_no_clearance",
            SampleFailure::OffSurface => "sample_off_surface",
        }
    }

    /// The code when it already fails on a start state as placed (before settling).
    pub fn start_code(self) -> &'static str {
        match self {
            SampleFailure::NoFace => "start_no_face",
            SampleFailure::NoClearance => "start_no_clearance",
            SampleFailure::OffSurface => "start_off_surface",
        }
    }
}

/// The palm pose with its y axis along `normal` and its fingers (z axis) along `fingers`
/// (projected onto the plane normal to `normal`), its tip at `at`.
pub fn palm_pose(
    normal: &Vector3<f64>,
    fingers: &Vector3<f64>,
    at: &Point3<f64>,
) -> Isometry3<f64> {
    let y = normal.normalize();
    let z = (fingers - y * fingers.dot(&y)).normalize();
    let x = y.cross(&z);
    let m = Matrix3::from_columns(&[x, y, z]);
    Isometry3::from_parts(
        Translation3::from(at.coords),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m)),
    )
}

/// A face whose normal is within this of horizontal counts as a side face (|n_z| below it).
const SIDE_NORMAL_Z: f64 = 0.3;
/// A palm whose finger axis has a z component above this points up.
const FINGERS_UP_Z: f64 = 0.05;
/// A grasp whose fingers end pointing towards the robot by more than this (the cosine) is not
/// drawn: the arm would have to reach round the object.
const FINGERS_BACK: f64 = 0.2;
/// Share of a face's half extent within which a lifted grasp contact must stay.
const LIFT_MAX_FRACTION: f64 = 0.9;
/// Extra clearance of a lifted grasp contact beyond the configured one (m).
const LIFT_MARGIN_M: f64 = 0.001;

/// Least upward normal (cos 25°) of a facet a pull's palm is put on.
pub const MIN_TOP_NORMAL_Z: f64 = 0.9;

/// Least area of a facet a pull's palm is put on (m²): a 1 × 1 cm patch.
pub const MIN_TOP_AREA_M2: f64 = 1e-4;

/// Largest |normal z| of a facet a mesh is grasped on (30° from vertical): a pair of facets
/// tilted up towards each other squeezes the object down onto the table.
pub const MESH_SIDE_NORMAL_Z: f64 = 0.5;

/// Least height a grasp facet reaches above the table (m): lower, no palm clears the table.
pub const MIN_GRASP_TOP_M: f64 = 0.03;

/// Largest angle between one grasp facet's normal and the other's reversed (deg): each then
/// lies within about 15° of the line between the contacts, well inside the friction cone of
/// μ = 1 (45°).
pub const ANTIPODAL_DEG: f64 = 30.0;

/// Farthest a palm contact drawn on a hull facet may lie from the true surface (m).
pub const CONTACT_ON_SURFACE_M: f64 = 0.002;

/// The distance from an object-frame point to a shape's true surface (m).
type SurfaceDistance = Box<dyn Fn(&Point3<f64>) -> f64>;

/// The true surface of an object that is not its own hull: a palm contact drawn on a hull
/// facet must touch it, not the air over a mug's opening or an L's notch.
struct Surface {
    distance: Option<SurfaceDistance>,
    to_object: Isometry3<f64>,
}

impl Surface {
    fn of(shape: &ObjectShape, pose: &Isometry3<f64>) -> Surface {
        let distance = match shape {
            ObjectShape::TriMesh { .. } if !shape.is_convex() => {
                shapes::meshes::distance_to_surface(shape).map(|d| Box::new(d) as SurfaceDistance)
            }
            _ => None,
        };
        Surface {
            distance,
            to_object: pose.inverse(),
        }
    }

    /// Whether the world-frame point `p` lies on the object's true surface.
    fn touches(&self, p: &Point3<f64>) -> bool {
        self.distance
            .as_ref()
            .is_none_or(|d| d(&(self.to_object * p)) <= CONTACT_ON_SURFACE_M)
    }
}

/// Draws skill parameters from the true object.
#[derive(Debug, Clone, PartialEq)]
pub struct PrivilegedSampler {
    right: PalmBox,
    left: PalmBox,
    /// Tunables.
    pub options: PrivilegedOptions,
}

impl PrivilegedSampler {
    /// A sampler for the palms of `model`; `None` if an arm has no box palm.
    pub fn new(model: &RobotModel, options: PrivilegedOptions) -> Option<PrivilegedSampler> {
        Some(PrivilegedSampler {
            right: PalmBox::of(&model.right)?,
            left: PalmBox::of(&model.left)?,
            options,
        })
    }

    fn clear(&self, boxed: &PalmBox, palm: &Isometry3<f64>) -> bool {
        let fingers_z = (palm.rotation * Vector3::z()).z;
        fingers_z <= FINGERS_UP_Z && boxed.lowest_z(palm) >= self.options.clearance_m
    }

    /// `at` on `face` (the right palm's), raised along the face (if need be) so that both
    /// palms, fingers along `fingers` and the left one on `other`, clear the table; raised by the
    /// least amount plus a random share of the room left above. `None` if the face is too low
    /// for that.
    fn lifted_clear<R: Rng + ?Sized>(
        &self,
        face: &Face,
        other: &Face,
        fingers: &Vector3<f64>,
        at: Point3<f64>,
        rng: &mut R,
    ) -> Option<Point3<f64>> {
        let right = palm_pose(&face.normal, fingers, &at);
        let left = palm_pose(&other.normal, fingers, &opposite(face, other, &at)?);
        let lowest = self.right.lowest_z(&right).min(self.left.lowest_z(&left));
        let deficit = self.options.clearance_m + LIFT_MARGIN_M - lowest;
        if deficit <= 0.0 {
            return Some(at);
        }
        let n = face.normal;
        let up = Vector3::z() - n * n.z;
        if up.norm() < 1e-6 {
            return None;
        }
        let up = up.normalize();
        // Room along `up` before the point leaves the allowed part of the face.
        let local = at - face.centre;
        let mut room = f64::INFINITY;
        for k in 0..2 {
            let along = up.dot(&face.tangents[k]);
            if along.abs() > 1e-9 {
                let limit = LIFT_MAX_FRACTION * face.half[k];
                let pos = local.dot(&face.tangents[k]);
                room = room.min(
                    if along > 0.0 {
                        limit - pos
                    } else {
                        limit + pos
                    } / along.abs(),
                );
            }
        }
        let need = deficit / up.z;
        if need.is_nan() || need > room {
            return None;
        }
        let lifted = at + up * (need + rng.random_range(0.0..=0.3) * (room - need));
        // A facet is no rectangle: the lifted contacts must still be on both facets.
        let on_both = face.polygon.is_empty()
            || (face.contains(&lifted, LIFT_MAX_FRACTION)
                && opposite(face, other, &lifted).is_some_and(|q| other.contains(&q, 1.0)));
        on_both.then_some(lifted)
    }

    /// Draws parameters of `skill` for `shape` resting at `pose`.
    pub fn sample<R: Rng + ?Sized>(
        &self,
        skill: SkillKind,
        shape: &ObjectShape,
        pose: &Isometry3<f64>,
        rng: &mut R,
    ) -> Result<SkillParams, SampleFailure> {
        let faces = faces_of(shape, pose);
        let surface = Surface::of(shape, pose);
        match skill {
            SkillKind::PullRight | SkillKind::PullLeft => {
                self.pull(skill, &faces, &surface, pose, rng)
            }
            SkillKind::PushRight | SkillKind::PushLeft => {
                self.push(skill, &faces, &surface, pose, rng)
            }
            SkillKind::Grasp => self.grasp(&faces, &surface, shape, pose, rng),
        }
    }

    fn single(
        &self,
        skill: SkillKind,
        palm: Isometry3<f64>,
        transform: Isometry3<f64>,
    ) -> SkillParams {
        let right = matches!(skill, SkillKind::PullRight | SkillKind::PushRight);
        SkillParams {
            skill,
            palm_right: right.then_some(palm),
            palm_left: (!right).then_some(palm),
            transform,
        }
    }

    fn palm_box(&self, skill: SkillKind) -> &PalmBox {
        match skill {
            SkillKind::PullRight | SkillKind::PushRight => &self.right,
            _ => &self.left,
        }
    }

    fn pull<R: Rng + ?Sized>(
        &self,
        skill: SkillKind,
        faces: &[Face],
        surface: &Surface,
        pose: &Isometry3<f64>,
        rng: &mut R,
    ) -> Result<SkillParams, SampleFailure> {
        let top = faces
            .iter()
            .max_by(|a, b| a.normal.z.total_cmp(&b.normal.z))
            .ok_or(SampleFailure::NoFace)?;
        if !top.polygon.is_empty()
            && (top.normal.z < MIN_TOP_NORMAL_Z || top.area < MIN_TOP_AREA_M2)
        {
            return Err(SampleFailure::NoFace);
        }
        let region = self.options.regions.start(skill);
        let c = Point3::from(pose.translation.vector);
        let boxed = self.palm_box(skill);
        let mut off_surface = 0;
        for _ in 0..self.options.tries {
            let at = face_point(top, 0.5, rng);
            if !surface.touches(&at) {
                off_surface += 1;
                continue;
            }
            let yaw = rng.random_range(-PI..PI);
            let palm = palm_pose(&top.normal, &Vector3::new(yaw.cos(), yaw.sin(), 0.0), &at);
            let (x, y) = sample_xy(&region, rng);
            let dyaw = rng.random_range(-FRAC_PI_2..=FRAC_PI_2);
            let t = about(
                &c,
                &UnitQuaternion::from_axis_angle(&Vector3::z_axis(), dyaw),
                &Point3::new(x, y, c.z),
            );
            if self.clear(boxed, &palm) && self.clear(boxed, &(t * palm)) {
                return Ok(self.single(skill, palm, t));
            }
        }
        Err(self.exhausted(off_surface))
    }

    fn push<R: Rng + ?Sized>(
        &self,
        skill: SkillKind,
        faces: &[Face],
        surface: &Surface,
        pose: &Isometry3<f64>,
        rng: &mut R,
    ) -> Result<SkillParams, SampleFailure> {
        let sides: Vec<&Face> = faces
            .iter()
            .filter(|f| f.normal.z.abs() < SIDE_NORMAL_Z)
            .collect();
        if sides.is_empty() {
            return Err(SampleFailure::NoFace);
        }
        let c0 = Point3::from(pose.translation.vector);
        let boxed = self.palm_box(skill);
        let mut off_surface = 0;
        for _ in 0..self.options.tries {
            let face = sides[rng.random_range(0..sides.len())];
            let at = face_point(face, 0.4, rng);
            if !surface.touches(&at) {
                off_surface += 1;
                continue;
            }
            let palm = palm_pose(&face.normal, &-Vector3::z(), &at);
            // An arc along the push direction −n.
            let length = rng.random_range(0.03..=0.15);
            let max_turn = (length / self.options.push_radius_m).min(0.5);
            let dyaw = rng.random_range(-max_turn..=max_turn);
            let (dx, dy) = sampler::push_arc(&face.normal, length, dyaw);
            let t = about(
                &c0,
                &UnitQuaternion::from_axis_angle(&Vector3::z_axis(), dyaw),
                &Point3::new(c0.x + dx, c0.y + dy, c0.z),
            );
            if self.clear(boxed, &palm) && self.clear(boxed, &(t * palm)) {
                return Ok(self.single(skill, palm, t));
            }
        }
        Err(self.exhausted(off_surface))
    }

    fn grasp<R: Rng + ?Sized>(
        &self,
        faces: &[Face],
        surface: &Surface,
        shape: &ObjectShape,
        pose: &Isometry3<f64>,
        rng: &mut R,
    ) -> Result<SkillParams, SampleFailure> {
        let vertices: Vec<Point3<f64>> = shape.hull_vertices();
        let grasped = Grasped {
            faces,
            vertices: &vertices,
            pose,
            surface,
        };
        // A cuboid's pair is fixed; on another shape each try draws a pair of facets.
        let cuboid = matches!(shape, ObjectShape::Cuboid { .. });
        let fixed = if cuboid {
            Some(cuboid_pair(faces).ok_or(SampleFailure::NoFace)?)
        } else {
            None
        };
        let mut off_surface = 0;
        for _ in 0..self.options.tries {
            let pair = match fixed {
                Some(pair) => pair,
                None => antipodal_pair(faces, rng).ok_or(SampleFailure::NoFace)?,
            };
            match self.try_grasp(&grasped, pair, rng) {
                Ok(params) => return Ok(params),
                Err(Missed::OffSurface) => off_surface += 1,
                Err(Missed::Clearance) => {}
            }
        }
        Err(self.exhausted(off_surface))
    }

    /// One draw of a grasp on the pair of faces `(rf, lf)` (right palm on `rf`).
    fn try_grasp<R: Rng + ?Sized>(
        &self,
        g: &Grasped,
        (rf, lf): (&Face, &Face),
        rng: &mut R,
    ) -> Result<SkillParams, Missed> {
        let c = Point3::from(g.pose.translation.vector);
        let axis = nalgebra::Unit::new_normalize(rf.normal);
        // The horizontal direction in the face plane pointing away from the robot.
        let mut away = rf.normal.cross(&Vector3::z()).normalize();
        if away.dot(&c.coords) < 0.0 {
            away = -away;
        }
        // Fingers in the face plane from π/6 back towards the robot past straight down
        // (a = 0) to horizontal away from it (a = π/2): a low object is reachable only with
        // the fingers about down, where the palm ends 3 cm below its tip, and a quarter turn
        // then leaves fingers that were tilted away pointing up, those tilted back level.
        let a = rng.random_range(-PI / 6.0..=FRAC_PI_2);
        let fingers = -Vector3::z() * a.cos() + away * a.sin();
        let at_r = face_point(rf, 0.8, rng);
        let at_r = self
            .lifted_clear(rf, lf, &fingers, at_r, rng)
            .ok_or(Missed::Clearance)?;
        let at_l = opposite(rf, lf, &at_r).ok_or(Missed::Clearance)?;
        if !(g.surface.touches(&at_r) && g.surface.touches(&at_l)) {
            return Err(Missed::OffSurface);
        }
        let right = palm_pose(&rf.normal, &fingers, &at_r);
        let left = palm_pose(&lf.normal, &fingers, &at_l);
        // A quarter turn about the grasp axis onto a neighbouring face: of the two, one that
        // leaves the fingers neither up nor pointing back at the robot (the arm cannot reach
        // round the object), either at random when both do.
        let turned = |theta: f64| UnitQuaternion::from_axis_angle(&axis, theta) * fingers;
        let ok = |theta: f64| {
            let f = turned(theta);
            f.z <= FINGERS_UP_Z && f.dot(&away) >= -FINGERS_BACK
        };
        let theta = if rf.polygon.is_empty() {
            match (ok(FRAC_PI_2), ok(-FRAC_PI_2)) {
                (true, true) => [FRAC_PI_2, -FRAC_PI_2][rng.random_range(0..2)],
                (true, false) => FRAC_PI_2,
                (false, true) => -FRAC_PI_2,
                (false, false) => return Err(Missed::Clearance),
            }
        } else {
            let turns: Vec<f64> = turns_onto_a_facet(g.faces, &axis)
                .into_iter()
                .filter(|t| ok(*t))
                .collect();
            if turns.is_empty() {
                return Err(Missed::Clearance);
            }
            turns[rng.random_range(0..turns.len())]
        };
        let yaw = rng.random_range(-PI / 6.0..=PI / 6.0);
        let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
            * UnitQuaternion::from_axis_angle(&axis, theta);
        let new_rot = rot * g.pose.rotation;
        let lowest = g
            .vertices
            .iter()
            .map(|v| (new_rot * v).z)
            .fold(f64::INFINITY, f64::min);
        let target = Point3::new(
            c.x + rng.random_range(-0.04..=0.04),
            c.y + rng.random_range(-0.04..=0.04),
            -lowest,
        );
        let t = about(&c, &rot, &target);
        [(&self.right, &right), (&self.left, &left)]
            .iter()
            .all(|(b, p)| self.clear(b, p) && self.clear(b, &(t * *p)))
            .then_some(SkillParams {
                skill: SkillKind::Grasp,
                palm_right: Some(right),
                palm_left: Some(left),
                transform: t,
            })
            .ok_or(Missed::Clearance)
    }

    /// The failure after every try missed: off the surface when every one of them was.
    fn exhausted(&self, off_surface: usize) -> SampleFailure {
        if off_surface >= self.options.tries {
            SampleFailure::OffSurface
        } else {
            SampleFailure::NoClearance
        }
    }
}

/// Why one draw missed.
enum Missed {
    /// A palm would not clear the table, or no turn suits the fingers.
    Clearance,
    /// A contact lies off the true surface.
    OffSurface,
}

/// What a grasp draw reads of the object: its faces, hull vertices (object frame), pose and
/// true surface.
struct Grasped<'a> {
    faces: &'a [Face],
    vertices: &'a [Point3<f64>],
    pose: &'a Isometry3<f64>,
    surface: &'a Surface,
}

/// The cuboid's antipodal side faces the two palms face: the pair whose normals lie closest to
/// ±y (the right palm on the face towards −y). The other pair would need a palm on the face
/// beyond the object, out of this robot's reach.
fn cuboid_pair(faces: &[Face]) -> Option<(&Face, &Face)> {
    let mut pair: Option<(&Face, &Face)> = None;
    for axis in 0..3 {
        let two: Vec<&Face> = faces.iter().filter(|f| f.axis == axis).collect();
        if let [a, b] = two[..] {
            let better = pair.is_none_or(|(r, _)| a.normal.y.abs() > r.normal.y.abs());
            if a.normal.z.abs() < SIDE_NORMAL_Z && better {
                pair = Some(if a.normal.y <= b.normal.y {
                    (a, b)
                } else {
                    (b, a)
                });
            }
        }
    }
    pair
}

/// A pair of side facets antipodal within [`ANTIPODAL_DEG`], the right one facing −y within 45°
/// (the robot reaches those), drawn at random among all such pairs.
fn antipodal_pair<'a, R: Rng + ?Sized>(
    faces: &'a [Face],
    rng: &mut R,
) -> Option<(&'a Face, &'a Face)> {
    let cos = ANTIPODAL_DEG.to_radians().cos();
    let side = |f: &Face| f.normal.z.abs() < SIDE_NORMAL_Z;
    let pairs: Vec<(&Face, &Face)> = faces
        .iter()
        .filter(|r| side(r) && r.normal.y <= -std::f64::consts::FRAC_1_SQRT_2)
        .flat_map(|r| {
            faces
                .iter()
                .filter(move |l| side(l) && r.normal.dot(&l.normal) <= -cos)
                .map(move |l| (r, l))
        })
        .collect();
    (!pairs.is_empty()).then(|| pairs[rng.random_range(0..pairs.len())])
}

/// The left contact of a right contact `at` on `face`: straight across onto `other` (for a
/// cuboid's parallel faces, the offset between their centres).
fn opposite(face: &Face, other: &Face, at: &Point3<f64>) -> Option<Point3<f64>> {
    if face.polygon.is_empty() {
        Some(at + (other.centre - face.centre))
    } else {
        face.across(at, other)
    }
}

/// The turns about `axis` (horizontal) that put a facet down: those of the facets whose
/// normals lie across the axis, other than the one down now, within three quarters of a turn.
fn turns_onto_a_facet(faces: &[Face], axis: &nalgebra::Unit<Vector3<f64>>) -> Vec<f64> {
    let down = -Vector3::z();
    faces
        .iter()
        .filter(|f| f.normal.dot(axis).abs() < 0.05 && f.normal.dot(&down) < 0.99)
        .map(|f| {
            let n = (f.normal - axis.into_inner() * f.normal.dot(axis)).normalize();
            // The signed angle about the axis from n to down.
            n.cross(&down).dot(axis).atan2(n.dot(&down))
        })
        .filter(|t| t.abs() <= 0.75 * PI && t.abs() >= PI / 12.0)
        .collect()
}

/// The world transform turning by `rot` about `c` and moving `c` to `c_new`.
pub fn about(c: &Point3<f64>, rot: &UnitQuaternion<f64>, c_new: &Point3<f64>) -> Isometry3<f64> {
    Translation3::from(c_new.coords) * rot * Translation3::from(-c.coords)
}
