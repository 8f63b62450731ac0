//! The decisions in which the two baselines differ, and what a grasp mask decision returns.

use nalgebra::{Isometry3, Point3, Vector3};
use rand_chacha::ChaCha8Rng;
use robot::PalmBox;
use shared_types::config::SamplerConfig;
use shared_types::messages::SkillKind;

use super::contact_frame::ContactFrame;
use crate::context::SamplerContext;
use crate::geometry::{Face, ObjectFaces, PalmBoxes};

/// Where a mask turns the object: the face (if RANSAC found it) and the estimated subgoal.
pub(crate) struct MaskChoice<'a> {
    /// The face, if RANSAC found one on the masked side.
    pub face: Option<&'a Face>,
    /// The outward direction of the masked side.
    pub normal: Vector3<f64>,
}

/// The decisions in which the baselines differ, called by the shared skill geometry in a fixed
/// order (so a seed gives the same candidates).
pub(crate) trait Rules {
    /// Pull: where on the top face the palm goes.
    fn pull_contact(&self, faces: &ObjectFaces, top: &Face, rng: &mut ChaCha8Rng) -> Point3<f64>;

    /// Pull: the subgoal for an object of centroid `c`.
    fn pull_subgoal(
        &self,
        config: &SamplerConfig,
        context: &SamplerContext,
        c: &Point3<f64>,
        rng: &mut ChaCha8Rng,
    ) -> Isometry3<f64>;

    /// Push: the palm on side `face` (`None`: draw again).
    fn push_palm(
        &self,
        config: &SamplerConfig,
        faces: &ObjectFaces,
        face: &Face,
        boxed: &PalmBox,
        rng: &mut ChaCha8Rng,
    ) -> Option<Isometry3<f64>>;

    /// Push: the subgoal of a push along `-normal` by `skill`'s arm.
    fn push_subgoal(
        &self,
        config: &SamplerConfig,
        context: &SamplerContext,
        skill: SkillKind,
        c: &Point3<f64>,
        normal: &Vector3<f64>,
        rng: &mut ChaCha8Rng,
    ) -> Isometry3<f64>;

    /// Grasp: the antipodal pair of this draw (`best`: the pair across the wanted axis).
    fn grasp_pair<'a>(
        &self,
        pairs: &[(&'a Face, &'a Face)],
        best: Option<(&'a Face, &'a Face)>,
        rng: &mut ChaCha8Rng,
    ) -> (&'a Face, &'a Face);

    /// Grasp: whether the mask side is the face away from the robot (for the object `faces`
    /// shows).
    fn grasp_far(&self, faces: &ObjectFaces, rng: &mut ChaCha8Rng) -> bool;

    /// Grasp: the mask side for palms on faces of normal ±`axis`.
    fn grasp_mask<'a>(
        &self,
        faces: &'a ObjectFaces,
        axis: &Vector3<f64>,
        away: &Vector3<f64>,
        far: bool,
        rng: &mut ChaCha8Rng,
    ) -> Option<MaskChoice<'a>>;

    /// Grasp: the fingers' angle from straight down towards `away` (rad; negative tilts them
    /// back towards the robot), for a grasp that turns the far face down (`far`) or the near one.
    fn grasp_fingers_angle(&self, config: &SamplerConfig, far: bool, rng: &mut ChaCha8Rng) -> f64;

    /// Grasp: the cloud points of the mask.
    fn grasp_mask_points(
        &self,
        config: &SamplerConfig,
        faces: &ObjectFaces,
        choice: &MaskChoice,
    ) -> Vec<usize>;

    /// Grasp: the contact's shift from the reference contact (along `away`, up).
    fn grasp_shift(
        &self,
        frame: &ContactFrame,
        palms: &PalmBoxes,
        config: &SamplerConfig,
        t: &Isometry3<f64>,
        rng: &mut ChaCha8Rng,
    ) -> Option<(f64, f64)>;
}
