//! Where the contacts of a grasp may lie on its pair of faces, and the intervals its contact
//! shift is drawn from.

use nalgebra::{Isometry3, Point3, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::geometry::{Face, ObjectFaces, palm_pose};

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

impl<'a> ContactFrame<'a> {
    /// The contact frame of palms on `rf` (right) and `lf` (left) with `fingers`.
    pub fn new(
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

    /// A uniform point of the interval (its one point if it is a point); `None` if empty.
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
