//! Single-step trials (`docs/architecture.md` §12, the paper's Fig. 4 and 5): one start state
//! of one object for one sampler. The object is placed in a stable pose in the skill's start
//! region, settled and captured by the cameras; the sampler proposes candidates in one job on
//! the 100-point cloud; each is planned on the geometry the cloud shows, and the first feasible
//! one is executed on the true object in physics. A [`Trial`] records (a) whether one was
//! feasible, (b) whether the masked points ended on the table, (c) whether the executed pose is
//! within 1 cm / 15° of the subgoal on the intended face, and (d) the executed errors.

use std::collections::BTreeMap;

use nalgebra::Isometry3;
use rand::Rng;
use serde::{Deserialize, Serialize};
use shared_types::ObjectShape;

use crate::fidelity::FidelityTolerances;
use crate::start_state::StartState;
use crate::world::{Episode, Executed, Outcome, SampledTrial, episode_rng};

/// Height below which a masked point counts as on the table after the execution (m).
pub const MASK_PLACED_M: f64 = 0.01;

/// One object of an experiment and the poses it may start in.
#[derive(Debug, Clone)]
pub struct TrialObject {
    /// The shape.
    pub shape: ObjectShape,
    /// Its bounding box (m).
    pub dims: [f64; 3],
    /// Stable resting poses at the origin and their probabilities (summing to 1).
    pub rests: Vec<(Isometry3<f64>, f64)>,
}

impl TrialObject {
    /// `shape` with its stable poses; `upright_only` keeps the poses whose object z axis stays
    /// vertical (a cylinder's caps: on its side it rolls away).
    pub fn new(shape: ObjectShape, upright_only: bool) -> Option<TrialObject> {
        let poses = simulator::stable_poses(&shape);
        let rests: Vec<(Isometry3<f64>, f64)> = poses
            .iter()
            .filter(|p| !upright_only || (p.pose.rotation * nalgebra::Vector3::z()).z.abs() > 0.99)
            .map(|p| (p.pose, p.probability))
            .collect();
        let total: f64 = rests.iter().map(|r| r.1).sum();
        if rests.is_empty() || total <= 0.0 {
            return None;
        }
        let dims = match &shape {
            ObjectShape::Cuboid { dims } => *dims,
            ObjectShape::Cylinder { radius, height } => [2.0 * radius, 2.0 * radius, *height],
            ObjectShape::ConvexMesh { .. } | ObjectShape::TriMesh { .. } => shapes::extents(&shape),
        };
        Some(TrialObject {
            rests: rests.into_iter().map(|(p, w)| (p, w / total)).collect(),
            shape,
            dims,
        })
    }

    /// Start state `start_id` of this object: a rest drawn by probability, placed in `region`;
    /// the trial's camera and job seeds follow from the same stream.
    pub fn start(
        &self,
        region: &shared_types::config::Region,
        seed: u64,
        start_id: u64,
        candidates: usize,
    ) -> (StartState, SampledTrial) {
        let mut rng = episode_rng(seed, start_id);
        let mut pick = rng.random_range(0.0..1.0);
        let mut rest = self.rests[self.rests.len() - 1].0;
        for (pose, p) in &self.rests {
            if pick < *p {
                rest = *pose;
                break;
            }
            pick -= p;
        }
        let start = StartState::placed(self.shape.clone(), self.dims, &rest, region, &mut rng);
        let trial = SampledTrial {
            frame_seed: rng.random(),
            job_seed: rng.random(),
            candidates,
            executions: 1,
        };
        (start, trial)
    }
}

/// What one trial gave (a line of `trials.jsonl`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trial {
    /// The arm's name.
    pub arm: String,
    /// Object index.
    pub object: usize,
    /// Start state index within the object.
    pub start: usize,
    /// The object, readable.
    pub shape: String,
    /// Why the start state itself was unusable (then it counts for no arm).
    pub skipped: Option<String>,
    /// Candidates asked of the sampler.
    pub asked: usize,
    /// Candidates the sampler returned.
    pub candidates: usize,
    /// Of those, feasible.
    pub feasible: usize,
    /// Index of the first feasible candidate.
    pub first_feasible: Option<usize>,
    /// Verdicts of the infeasible candidates (the planner's codes), with counts.
    pub verdicts: BTreeMap<String, usize>,
    /// A feasible candidate was found (a).
    pub planned: bool,
    /// The first feasible candidate was executed.
    pub executed: bool,
    /// Points of its mask (0 for a candidate carrying T).
    pub mask_points: usize,
    /// Its masked points ended within 1 cm of the table (b); `None` without a mask.
    pub mask_placed: Option<bool>,
    /// Final pose within 1 cm / 15° of the subgoal, on the intended face, sane (c).
    pub success: Option<bool>,
    /// Final position error (mm).
    pub pos_error_mm: Option<f64>,
    /// Final orientation error (degrees).
    pub ori_error_deg: Option<f64>,
    /// The class of a miss (`FailureClass`).
    pub failure: Option<String>,
    /// Sticking contact was judged held.
    pub sticking: Option<bool>,
    /// The object's largest speed during the execution (m/s).
    #[serde(default)]
    pub max_speed_mps: Option<f64>,
    /// The lowest height any point of the object reached (mm; below 0: into the table).
    #[serde(default)]
    pub lowest_z_mm: Option<f64>,
    /// The executed candidate's geometry, for reading why executions miss.
    #[serde(default)]
    pub geometry: Option<CandidateGeometry>,
}

/// Where an executed candidate put its palms and how far it meant to turn the object.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CandidateGeometry {
    /// Rotation angle of the subgoal T (degrees).
    pub turn_deg: f64,
    /// Height of the palms' mean contact over the object's height at the start (0 bottom, 1
    /// top).
    pub contact_height: f64,
    /// Horizontal distance of the palms' mean contact from the object's centre (mm).
    pub contact_offset_mm: f64,
    /// Angle of the first palm's fingers from straight down (degrees).
    pub fingers_deg: f64,
    /// Angle of the first palm's normal from the world's y axis (degrees; 0 or 180 for palms
    /// pressing from the robot's sides).
    pub normal_from_y_deg: f64,
    /// Largest angle between a palm's normal and the object's face under it (degrees; the
    /// face whose normal is nearest the palm's).
    pub palm_face_deg: f64,
    /// The palms' separation along the first palm's normal less the object's width there
    /// (mm; negative: they start inside the object by that much in all).
    pub gap_mm: f64,
}

impl CandidateGeometry {
    /// The geometry of `e`'s palms (`None` without any palm).
    fn of(e: &Executed) -> Option<CandidateGeometry> {
        let palms: Vec<_> = [e.params.palm_right, e.params.palm_left]
            .into_iter()
            .flatten()
            .collect();
        if palms.is_empty() {
            return None;
        }
        let mean = palms
            .iter()
            .map(|p| p.translation.vector)
            .sum::<nalgebra::Vector3<f64>>()
            / palms.len() as f64;
        let c = e.start_pose.translation.vector;
        let r = e.start_pose.rotation.to_rotation_matrix();
        let height: f64 = (0..3).map(|i| r[(2, i)].abs() * e.dims[i]).sum();
        // The object's axis nearest a palm's normal (the face under it), and |cos| of the angle.
        let nearest_axis = |p: &Isometry3<f64>| {
            let n = p.rotation * nalgebra::Vector3::y();
            (0..3)
                .map(|i| (i, r.matrix().column(i).dot(&n).abs()))
                .fold((0, 0.0), |m, x| if x.1 > m.1 { x } else { m })
        };
        let bottom = c.z - height / 2.0;
        Some(CandidateGeometry {
            turn_deg: e.params.transform.rotation.angle().to_degrees(),
            contact_height: (mean.z - bottom) / height.max(1e-9),
            contact_offset_mm: (mean - c).xy().norm() * 1e3,
            fingers_deg: (palms[0].rotation * nalgebra::Vector3::z())
                .angle(&-nalgebra::Vector3::z())
                .to_degrees(),
            normal_from_y_deg: (palms[0].rotation * nalgebra::Vector3::y())
                .angle(&nalgebra::Vector3::y())
                .to_degrees(),
            palm_face_deg: palms
                .iter()
                .map(|p| nearest_axis(p).1.min(1.0).acos().to_degrees())
                .fold(0.0, f64::max),
            gap_mm: match palms[..] {
                [a, b] => {
                    let n = a.rotation * nalgebra::Vector3::y();
                    let along = (a.translation.vector - b.translation.vector).dot(&n).abs();
                    (along - e.dims[nearest_axis(&a).0]) * 1e3
                }
                _ => f64::NAN,
            },
        })
    }
}

impl Trial {
    /// The trial's record of `episode`.
    pub fn of(
        arm: &str,
        (object, start, asked): (usize, usize, usize),
        shape: &ObjectShape,
        episode: &Episode,
    ) -> Trial {
        let tol = FidelityTolerances::default();
        let mut verdicts = BTreeMap::new();
        let mut feasible = 0;
        let mut first_feasible = None;
        for (i, o) in episode.outcomes.iter().enumerate() {
            let code = match o {
                Outcome::Rejected(code) => *code,
                Outcome::Accepted(_) => "exec_within",
            };
            if code == "feasible" || code.starts_with("exec_") {
                feasible += 1;
                first_feasible.get_or_insert(i);
            } else {
                *verdicts.entry(code.to_string()).or_insert(0) += 1;
            }
        }
        let e = episode.executions.first();
        let miss = e.and_then(|e| e.outcome.failure(tol.pos_m, tol.ori_rad));
        let mask_placed = e.filter(|e| !e.mask_points.is_empty()).map(|e| {
            e.mask_points
                .iter()
                .all(|p| (e.outcome.achieved * p).z < MASK_PLACED_M)
        });
        let skipped = episode
            .start_rejection
            .filter(|c| c.starts_with("start_"))
            .map(str::to_string);
        Trial {
            arm: arm.to_string(),
            object,
            start,
            shape: shape.to_string(),
            skipped,
            asked,
            candidates: episode.outcomes.len(),
            feasible,
            first_feasible,
            verdicts,
            planned: first_feasible.is_some(),
            executed: e.is_some(),
            mask_points: e.map_or(0, |e| e.mask_points.len()),
            mask_placed,
            success: e.map(|e| miss.is_none() && e.outcome.on_intended_face),
            pos_error_mm: e.map(|e| e.outcome.pos_error_m * 1e3),
            ori_error_deg: e.map(|e| e.outcome.ori_error_rad.to_degrees()),
            failure: miss.map(|f| f.name().to_string()),
            sticking: e.map(|e| e.outcome.sticking),
            max_speed_mps: e.map(|e| e.outcome.max_speed_mps),
            lowest_z_mm: e.map(|e| e.outcome.lowest_z_m * 1e3),
            geometry: e.and_then(CandidateGeometry::of),
        }
    }
}
