//! The heuristic baseline (`docs/architecture.md` §11): RANSAC faces, the antipodal pair facing the arms, palms
//! snapped onto cloud points near face centres, short pull moves and push arcs, the grasp mask
//! the points nearest the face the grasp turns onto the table.

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::{Isometry3, Point3, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use robot::{PalmBox, RobotModel};
use shared_types::config::SamplerConfig;
use shared_types::messages::{Candidate, SamplerKind, SkillKind};

use super::contact_frame::{ContactFrame, Span};
use super::rules::{MaskChoice, Rules};
use super::sample::sample;
use super::setup::Setup;
use crate::candidate_sampler::CandidateSampler;
use crate::context::SamplerContext;
use crate::geometry::{
    CONTACT_EDGE_M, Face, ObjectFaces, PalmBoxes, palm_pose, planar, push_arc, rise_to_clear, slab,
};
use crate::job::{SampleError, SampleJob};

/// A face normal within this of the horizontal direction away from (or towards) the robot in
/// the palms' face plane (cos above it) is the far (near) face.
const FAR_FACE_COS: f64 = 0.8;

/// Heuristic grasps of objects at least this high turn the far face down; lower ones the near
/// face (a horizontal palm needs its contact 5.75 cm up, high on the face at the start).
const FAR_GRASP_MIN_HEIGHT_M: f64 = 0.07;

/// The heuristic baseline sampler.
#[derive(Debug, Clone)]
pub struct Heuristic {
    setup: Setup,
}

impl Heuristic {
    /// A heuristic sampler for the palms of `model`.
    pub fn new(
        model: &RobotModel,
        config: &SamplerConfig,
        context: SamplerContext,
    ) -> Result<Heuristic, SampleError> {
        Ok(Heuristic {
            setup: Setup::new(model, config, context)?,
        })
    }
}

impl CandidateSampler for Heuristic {
    fn kind(&self) -> SamplerKind {
        SamplerKind::Heuristic
    }

    fn sample(&self, job: &SampleJob) -> Result<Vec<Candidate>, SampleError> {
        sample(&self.setup, &HeuristicRules, job)
    }
}

/// The heuristic baseline's decisions.
struct HeuristicRules;

impl Rules for HeuristicRules {
    /// A cloud point near the middle of the top face.
    fn pull_contact(&self, faces: &ObjectFaces, top: &Face, rng: &mut ChaCha8Rng) -> Point3<f64> {
        faces.snap(top, &top.random_point(0.5, rng))
    }

    /// At most [`SamplerConfig::pull_max_travel_m`] away (uniform in that disc, kept inside
    /// the pull region), or, for a share [`SamplerConfig::pull_to_grasp_share`] of the draws,
    /// anywhere in the grasp precondition region (a pull before a grasp must end there); yaw
    /// within ±[`SamplerConfig::pull_max_yaw_deg`].
    fn pull_subgoal(
        &self,
        o: &SamplerConfig,
        context: &SamplerContext,
        c: &Point3<f64>,
        rng: &mut ChaCha8Rng,
    ) -> Isometry3<f64> {
        let region = context.regions.start(SkillKind::PullRight);
        let max_yaw = o.pull_max_yaw_deg.rad();
        let dyaw = rng.random_range(-max_yaw..=max_yaw);
        if rng.random_bool(o.pull_to_grasp_share) {
            let grasp = context.regions.grasp();
            let x = rng.random_range(grasp.x_m.0..=grasp.x_m.1);
            let y = rng.random_range(grasp.y_m.0..=grasp.y_m.1);
            return planar(c, dyaw, x, y);
        }
        for _ in 0..32 {
            let r = o.pull_max_travel_m * rng.random_range(0.0f64..=1.0).sqrt();
            let a = rng.random_range(-PI..PI);
            let (x, y) = (c.x + r * a.cos(), c.y + r * a.sin());
            if region.contains(x, y) {
                return planar(c, dyaw, x, y);
            }
        }
        let x = rng.random_range(region.x_m.0..=region.x_m.1);
        let y = rng.random_range(region.y_m.0..=region.y_m.1);
        planar(c, dyaw, x, y)
    }

    /// A cloud point of the face, fingers down; on a low object the contact rises until the
    /// palm box clears the table, if the face reaches that high.
    fn push_palm(
        &self,
        o: &SamplerConfig,
        faces: &ObjectFaces,
        face: &Face,
        boxed: &PalmBox,
        rng: &mut ChaCha8Rng,
    ) -> Option<Isometry3<f64>> {
        let at = faces.snap(face, &face.random_point(0.4, rng));
        let mut palm = palm_pose(&face.normal, &-Vector3::z(), &at)?;
        let rise = rise_to_clear(boxed, &palm, o.clearance_m);
        if rise > 0.0 && at.z + rise > face.top_z - CONTACT_EDGE_M {
            return None;
        }
        palm.translation.vector.z += rise;
        Some(palm)
    }

    /// A constant-curvature arc heading along the push direction −n ([`push_arc`]), no tighter
    /// than the Dubins radius.
    fn push_subgoal(
        &self,
        o: &SamplerConfig,
        context: &SamplerContext,
        _: SkillKind,
        c: &Point3<f64>,
        normal: &Vector3<f64>,
        rng: &mut ChaCha8Rng,
    ) -> Isometry3<f64> {
        let [shortest, longest] = o.push_length_m;
        let length = rng.random_range(shortest..=longest);
        let max_turn = (length / context.dubins_radius_m).min(o.push_max_yaw_rad);
        let dyaw = rng.random_range(-max_turn..=max_turn);
        let (dx, dy) = push_arc(normal, length, dyaw);
        planar(c, dyaw, c.x + dx, c.y + dy)
    }

    /// The pair across the wanted axis (±y, or a last step's tilt axis).
    fn grasp_pair<'a>(
        &self,
        pairs: &[(&'a Face, &'a Face)],
        best: Option<(&'a Face, &'a Face)>,
        rng: &mut ChaCha8Rng,
    ) -> (&'a Face, &'a Face) {
        best.unwrap_or_else(|| pairs[rng.random_range(0..pairs.len())])
    }

    /// For an object at least [`FAR_GRASP_MIN_HEIGHT_M`] high, the face away from the robot
    /// (fingers about horizontal at the start, down at the goal) or the near one (fingers about
    /// down at the start, away at the goal) at even odds, so that either can end on the table;
    /// below, the near one: the only grasp a low object has.
    fn grasp_far(&self, faces: &ObjectFaces, rng: &mut ChaCha8Rng) -> bool {
        let top = faces
            .points
            .iter()
            .map(|p| p.z)
            .fold(f64::NEG_INFINITY, f64::max);
        top - faces.min_z.max(0.0) >= FAR_GRASP_MIN_HEIGHT_M && rng.random_bool(0.5)
    }

    /// The far (or near) face, a RANSAC face if there is one there, else the cloud's extreme
    /// slab.
    fn grasp_mask<'a>(
        &self,
        faces: &'a ObjectFaces,
        _: &Vector3<f64>,
        away: &Vector3<f64>,
        far: bool,
        _: &mut ChaCha8Rng,
    ) -> Option<MaskChoice<'a>> {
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

    /// Horizontal away from the robot, tilted down by up to
    /// [`SamplerConfig::grasp_max_tilt_deg`]: beyond about 10° the elbows and wrists run into
    /// the body and their limits during the turn.
    fn grasp_fingers_angle(&self, o: &SamplerConfig, far: bool, rng: &mut ChaCha8Rng) -> f64 {
        let max_tilt = o.grasp_max_tilt_deg.rad();
        if far {
            rng.random_range(FRAC_PI_2 - max_tilt..=FRAC_PI_2)
        } else {
            rng.random_range(-max_tilt..=0.0)
        }
    }

    /// The [`SamplerConfig::mask_points`] points nearest the face's plane.
    fn grasp_mask_points(
        &self,
        o: &SamplerConfig,
        faces: &ObjectFaces,
        choice: &MaskChoice,
    ) -> Vec<usize> {
        match choice.face {
            Some(face) => faces.nearest_to_plane(face, o.mask_points),
            None => slab(faces, &choice.normal),
        }
    }

    /// Drawn within the region where both palm boxes clear the table at the start and with
    /// subgoal `t`: the boxes' lowest points move linearly with the contact's shift (ds along
    /// `away`, dd up), so both bounds are solved instead of hoping for a random point to clear.
    fn grasp_shift(
        &self,
        frame: &ContactFrame,
        palms: &PalmBoxes,
        o: &SamplerConfig,
        t: &Isometry3<f64>,
        rng: &mut ChaCha8Rng,
    ) -> Option<(f64, f64)> {
        let (rb, lb) = (&palms.right, &palms.left);
        let cl = o.clearance_m;
        let e = CONTACT_EDGE_M;
        let ((u_lo, u_hi), (z_lo, z_hi), p0) = (frame.u, frame.z, frame.p0);
        let (r0, l0) = frame.pair(p0)?;
        let start = rb.lowest_z(&r0).min(lb.lowest_z(&l0)) - cl - 1e-4;
        let goal = rb.lowest_z(&(t * r0)).min(lb.lowest_z(&(t * l0))) - cl - 1e-4;
        let (gs, gd) = ((t.rotation * frame.away).z, (t.rotation * Vector3::z()).z);
        let d_span = Span(z_lo + e - p0.z, z_hi - e - p0.z).at_least(1.0, start);
        // The goal bound couples both shifts; the span of dd that leaves some ds.
        let s_full = Span(u_lo + e, u_hi - e);
        let best_s = gs.max(0.0) * s_full.1 + gs.min(0.0) * s_full.0;
        let d_span = d_span.at_least(gd, goal + best_s);
        let dd = d_span.draw(rng)?;
        let ds = s_full.at_least(gs, goal + gd * dd).draw(rng)?;
        Some((ds, dd))
    }
}
