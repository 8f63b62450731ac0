//! The uniform baseline (`docs/architecture.md` §11): palms at random points of the cloud's faces, subgoals
//! uniform over the workspace with any yaw, a random face as the grasp's table mask.

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::{Isometry3, Point3, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use robot::{PalmBox, RobotModel};
use shared_types::config::SamplerConfig;
use shared_types::messages::{Candidate, SamplerKind, SkillKind};

use super::contact_frame::ContactFrame;
use super::rules::{MaskChoice, Rules};
use super::sample::sample;
use super::setup::Setup;
use crate::candidate_sampler::CandidateSampler;
use crate::context::SamplerContext;
use crate::geometry::{
    CONTACT_EDGE_M, Face, MASK_AXIS_COS, ObjectFaces, PalmBoxes, palm_pose, planar, slab,
};
use crate::job::{SampleError, SampleJob};

/// Uniform grasps: the fingers' smallest angle from straight down (rad, negative: back towards
/// the robot); draws between it and horizontal away from the robot.
const UNIFORM_FINGERS_RAD: f64 = -PI / 6.0;

/// The uniform baseline sampler.
#[derive(Debug, Clone)]
pub struct Uniform {
    setup: Setup,
}

impl Uniform {
    /// A uniform sampler for the palms of `model`.
    pub fn new(
        model: &RobotModel,
        config: &SamplerConfig,
        context: SamplerContext,
    ) -> Result<Uniform, SampleError> {
        Ok(Uniform {
            setup: Setup::new(model, config, context)?,
        })
    }
}

impl CandidateSampler for Uniform {
    fn kind(&self) -> SamplerKind {
        SamplerKind::Uniform
    }

    fn sample(&self, job: &SampleJob) -> Result<Vec<Candidate>, SampleError> {
        sample(&self.setup, &UniformRules, job)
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
        _: &SamplerConfig,
        context: &SamplerContext,
        c: &Point3<f64>,
        rng: &mut ChaCha8Rng,
    ) -> Isometry3<f64> {
        let r = context.regions.start(SkillKind::PullRight);
        let x = rng.random_range(r.x_m.0..=r.x_m.1);
        let y = rng.random_range(r.y_m.0..=r.y_m.1);
        planar(c, rng.random_range(-PI..=PI), x, y)
    }

    /// Any point of the face, fingers tilted at random from straight down up to horizontal.
    fn push_palm(
        &self,
        _: &SamplerConfig,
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
        _: &SamplerConfig,
        context: &SamplerContext,
        skill: SkillKind,
        c: &Point3<f64>,
        _: &Vector3<f64>,
        rng: &mut ChaCha8Rng,
    ) -> Isometry3<f64> {
        let r = context.regions.start(skill);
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
    fn grasp_fingers_angle(&self, _: &SamplerConfig, _: bool, rng: &mut ChaCha8Rng) -> f64 {
        rng.random_range(UNIFORM_FINGERS_RAD..=FRAC_PI_2)
    }

    /// Every inlier of the face.
    fn grasp_mask_points(
        &self,
        _: &SamplerConfig,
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
        _: &SamplerConfig,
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
