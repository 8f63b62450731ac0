//! The uniform baseline (`docs/architecture.md` §11): palms at random points of the cloud's faces, subgoals
//! uniform over the workspace with any yaw, a random face as the grasp's table mask.

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::{Isometry3, Point3, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use robot::{PalmBox, RobotModel};
use shared_types::messages::{Candidate, SamplerKind, SkillKind};

use crate::CandidateSampler;
use crate::baseline::{Baseline, Rules};
use crate::grasp::{ContactFrame, MASK_AXIS_COS, MaskChoice, slab};
use crate::job::{SampleError, SampleJob};
use crate::object_faces::{Face, ObjectFaces};
use crate::options::SamplerOptions;
use crate::palm_box::{PalmBoxes, palm_pose};
use crate::pull_push::{CONTACT_EDGE_M, planar};

/// Uniform grasps: the fingers' smallest angle from straight down (rad, negative: back towards
/// the robot); draws between it and horizontal away from the robot.
const UNIFORM_FINGERS_RAD: f64 = -PI / 6.0;

/// The uniform baseline sampler.
#[derive(Debug, Clone)]
pub struct Uniform {
    base: Baseline,
}

impl Uniform {
    /// A uniform sampler for the palms of `model`.
    pub fn new(model: &RobotModel, options: SamplerOptions) -> Result<Uniform, SampleError> {
        Ok(Uniform {
            base: Baseline::new(model, options)?,
        })
    }
}

impl CandidateSampler for Uniform {
    fn kind(&self) -> SamplerKind {
        SamplerKind::Uniform
    }

    fn sample(&self, job: &SampleJob) -> Result<Vec<Candidate>, SampleError> {
        self.base.sample(&UniformRules, job)
    }
}

/// The uniform baseline's decisions.
struct UniformRules;

impl Rules for UniformRules {
    /// Any point of the top face (inset 10 %).
    fn pull_contact(&self, _: &ObjectFaces, top: &Face, rng: &mut ChaCha8Rng) -> Point3<f64> {
        top.random_point(0.9, rng)
    }

    /// Any centroid of the pull region, any yaw.
    fn pull_subgoal(
        &self,
        o: &SamplerOptions,
        c: &Point3<f64>,
        rng: &mut ChaCha8Rng,
    ) -> Isometry3<f64> {
        let r = o.regions.start(SkillKind::PullRight);
        let x = rng.random_range(r.x_m.0..=r.x_m.1);
        let y = rng.random_range(r.y_m.0..=r.y_m.1);
        planar(c, rng.random_range(-PI..=PI), x, y)
    }

    /// Any point of the face, fingers tilted at random from straight down up to horizontal.
    fn push_palm(
        &self,
        _: &SamplerOptions,
        _: &ObjectFaces,
        face: &Face,
        _: &PalmBox,
        rng: &mut ChaCha8Rng,
    ) -> Option<Isometry3<f64>> {
        let across = face.normal.cross(&Vector3::z());
        let a = rng.random_range(-PI / 2.0..=PI / 2.0);
        let at = face.random_point(0.9, rng);
        palm_pose(
            &face.normal,
            &(-Vector3::z() * a.cos() + across * a.sin()),
            &at,
        )
    }

    /// Any centroid of the arm's push region, any yaw.
    fn push_subgoal(
        &self,
        o: &SamplerOptions,
        skill: SkillKind,
        c: &Point3<f64>,
        _: &Vector3<f64>,
        rng: &mut ChaCha8Rng,
    ) -> Isometry3<f64> {
        let r = o.regions.start(skill);
        let x = rng.random_range(r.x_m.0..=r.x_m.1);
        let y = rng.random_range(r.y_m.0..=r.y_m.1);
        planar(c, rng.random_range(-PI..=PI), x, y)
    }

    /// A random antipodal pair.
    fn grasp_pair<'a>(
        &self,
        pairs: &[(&'a Face, &'a Face)],
        _: Option<(&'a Face, &'a Face)>,
        rng: &mut ChaCha8Rng,
    ) -> (&'a Face, &'a Face) {
        pairs[rng.random_range(0..pairs.len())]
    }

    /// The mask choice does not depend on it, but a coin is tossed (as it always was, so a
    /// seed keeps its candidates).
    fn grasp_far(&self, _: &ObjectFaces, rng: &mut ChaCha8Rng) -> bool {
        rng.random_bool(0.5)
    }

    /// A random side face perpendicular to the grasp axis.
    fn grasp_mask<'a>(
        &self,
        faces: &'a ObjectFaces,
        axis: &Vector3<f64>,
        _: &Vector3<f64>,
        _: bool,
        rng: &mut ChaCha8Rng,
    ) -> Option<MaskChoice<'a>> {
        let options: Vec<&Face> = faces
            .sides()
            .into_iter()
            .filter(|f| f.normal.dot(axis).abs() < MASK_AXIS_COS)
            .collect();
        if options.is_empty() {
            return None;
        }
        let face = options[rng.random_range(0..options.len())];
        Some(MaskChoice {
            face: Some(face),
            normal: face.normal,
        })
    }

    /// Between 30° towards the robot from straight down and horizontal away from it.
    fn grasp_fingers_angle(&self, _: &SamplerOptions, _: bool, rng: &mut ChaCha8Rng) -> f64 {
        rng.random_range(UNIFORM_FINGERS_RAD..=FRAC_PI_2)
    }

    /// Every inlier of the face.
    fn grasp_mask_points(
        &self,
        _: &SamplerOptions,
        faces: &ObjectFaces,
        choice: &MaskChoice,
    ) -> Vec<usize> {
        match choice.face {
            Some(face) => face.inliers.clone(),
            None => slab(faces, &choice.normal),
        }
    }

    /// A random point of the right face's extent.
    fn grasp_shift(
        &self,
        frame: &ContactFrame,
        _: &PalmBoxes,
        _: &SamplerOptions,
        _: &Isometry3<f64>,
        rng: &mut ChaCha8Rng,
    ) -> Option<(f64, f64)> {
        let e = CONTACT_EDGE_M;
        let ((u_lo, u_hi), (z_lo, z_hi), p0) = (frame.u, frame.z, frame.p0);
        Some((
            rng.random_range(u_lo + e..=(u_hi - e).max(u_lo + e)),
            rng.random_range(z_lo + e - p0.z..=(z_hi - e - p0.z).max(z_lo + e - p0.z)),
        ))
    }
}
