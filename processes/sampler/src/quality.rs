//! Sampling quality: the fraction of candidates the planner's motion check finds feasible, on
//! synthetic cuboid clouds in each skill's start region (DESIGN §5).

use std::collections::BTreeMap;
use std::f64::consts::{FRAC_PI_2, FRAC_PI_6};

use nalgebra::Point3;
use planner::skills::{MotionPlanner, ObjectGeometry};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use shared_types::messages::SkillKind;

use crate::synthetic::{cuboid_cloud, resting_pose};
use crate::{ObjectFaces, SampleJob, Sampler, mask_transform, skill_params};

/// Start region of `skill`: centroid x, y ranges and the yaw bound (DESIGN §5; grasp starts cut
/// to the grasp precondition).
pub fn start_region(skill: SkillKind) -> ((f64, f64), (f64, f64), f64) {
    match skill {
        SkillKind::PullRight | SkillKind::PullLeft => ((0.2, 0.55), (-0.4, 0.4), FRAC_PI_2),
        SkillKind::PushRight => ((0.2, 0.4), (-0.4, 0.0), FRAC_PI_2),
        SkillKind::PushLeft => ((0.2, 0.4), (0.0, 0.4), FRAC_PI_2),
        SkillKind::Grasp => ((0.375, 0.45), (-0.05, 0.05), FRAC_PI_6),
    }
}

/// What a feasibility measurement found.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FeasibilityReport {
    /// Objects (clouds) sampled on.
    pub objects: usize,
    /// Candidates asked for.
    pub asked: usize,
    /// Candidates returned.
    pub returned: usize,
    /// Candidates the motion check accepted.
    pub feasible: usize,
    /// Why the others failed: the sampler's error or the planner's verdict code, with counts.
    pub failures: BTreeMap<String, usize>,
}

impl FeasibilityReport {
    /// Feasible candidates per candidate asked for.
    pub fn fraction(&self) -> f64 {
        self.feasible as f64 / self.asked.max(1) as f64
    }
}

/// Samples `per_object` candidates of `skill` on `objects` random cuboids (edges U[0.03, 0.15]
/// m, 100 points, 1 mm noise) in the skill's start region and plans each; grasp subgoals come
/// from [`mask_transform`] in place of registration. Seeded.
pub fn measure_feasibility(
    sampler: &Sampler,
    planner: &MotionPlanner,
    skill: SkillKind,
    objects: usize,
    per_object: usize,
    seed: u64,
) -> FeasibilityReport {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut report = FeasibilityReport {
        objects,
        asked: objects * per_object,
        ..Default::default()
    };
    let fail = |r: &mut FeasibilityReport, code: String, n: usize| {
        *r.failures.entry(code).or_insert(0) += n;
    };
    let (xr, yr, yaw) = start_region(skill);
    for k in 0..objects {
        let dims = [0; 3].map(|_| rng.random_range(0.03..=0.15));
        let pose = resting_pose(
            &dims,
            rng.random_range(xr.0..=xr.1),
            rng.random_range(yr.0..=yr.1),
            rng.random_range(-yaw..=yaw),
        );
        let cloud = cuboid_cloud(&dims, &pose, 100, 0.001, seed ^ k as u64);
        let points: Vec<Point3<f64>> = cloud
            .iter()
            .map(|p| Point3::new(p.x as f64, p.y as f64, p.z as f64))
            .collect();
        let Some(geometry) = ObjectGeometry::from_cloud(&points) else {
            fail(&mut report, "degenerate_cloud".into(), per_object);
            continue;
        };
        let job = SampleJob {
            skill,
            cloud: &cloud,
            n_candidates: per_object,
            transform_to_go: None,
            seed: rng.random(),
        };
        let candidates = match sampler.sample(&job) {
            Ok(c) => c,
            Err(e) => {
                fail(&mut report, format!("sampler: {e}"), per_object);
                continue;
            }
        };
        report.returned += candidates.len();
        if candidates.len() < per_object {
            fail(
                &mut report,
                "sampler: too few".into(),
                per_object - candidates.len(),
            );
        }
        let faces = ObjectFaces::new(points.clone(), &sampler.options.face_options(), &mut rng);
        for c in &candidates {
            let t = if c.has_transform == 1 {
                Some(c.transform.to_isometry())
            } else {
                let mask: Vec<usize> = (0..cloud.len()).filter(|i| c.mask[*i] != 0).collect();
                faces.as_ref().and_then(|f| mask_transform(f, &mask))
            };
            let Some(t) = t else {
                fail(&mut report, "mask_spans_no_plane".into(), 1);
                continue;
            };
            match planner.plan(&skill_params(skill, c, t), &geometry, None, 0) {
                Ok(_) => report.feasible += 1,
                Err(e) => fail(&mut report, e.code().into(), 1),
            }
        }
    }
    report
}
