//! The planner's feasibility check on what a sampler may send and a camera may see: the convex
//! hull of an arbitrary finite cloud, and any finite skill parameters (palms near the object or
//! far off, subgoals small or huge). It never panics nor hangs, and a plan it accepts has finite,
//! strictly timed waypoints.

use arbitrary::{Result as GenResult, Unstructured};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use planner::skills::{MotionPlanner, ObjectGeometry, SkillParams};
use shared_types::config::Config;
use shared_types::messages::SkillKind;

use super::samplers::{cloud, random_rotation};
use super::{CaseError, FuzzTarget, TargetSpec, ensure};
use crate::mutate::f64_finite;

pub(super) const SPEC: TargetSpec = TargetSpec {
    name: "planner_skills",
    about: "MotionPlanner::plan on the hull of arbitrary finite clouds and any finite skill parameters",
    build: || Box::new(Skills::new()),
    test_cases: 500,
};

struct Skills {
    motion: Option<MotionPlanner>,
}

impl Skills {
    fn new() -> Self {
        Skills {
            motion: MotionPlanner::from_config(&Config::default_config()).ok(),
        }
    }
}

/// A pose near `centre` (a few cm, any orientation), sometimes anywhere finite.
fn pose_near(u: &mut Unstructured<'_>, centre: &Vector3<f64>) -> GenResult<Isometry3<f64>> {
    let offset = if u.ratio(7, 8)? {
        Vector3::new(
            f64::from(u.int_in_range(-80..=80i32)?) / 1000.0,
            f64::from(u.int_in_range(-80..=80i32)?) / 1000.0,
            f64::from(u.int_in_range(-80..=80i32)?) / 1000.0,
        )
    } else {
        Vector3::new(f64_finite(u)?, f64_finite(u)?, f64_finite(u)?)
    };
    Ok(Isometry3::from_parts(
        Translation3::from(centre + offset),
        random_rotation(u)?,
    ))
}

/// A subgoal: mostly a small planar move (SE(2)), sometimes any finite rigid transform.
fn subgoal(u: &mut Unstructured<'_>) -> GenResult<Isometry3<f64>> {
    let t = if u.ratio(3, 4)? {
        Translation3::new(
            f64::from(u.int_in_range(-200..=200i32)?) / 1000.0,
            f64::from(u.int_in_range(-200..=200i32)?) / 1000.0,
            f64::from(u.int_in_range(-5..=5i32)?) / 1000.0,
        )
    } else {
        Translation3::new(f64_finite(u)?, f64_finite(u)?, f64_finite(u)?)
    };
    let rotation = if u.ratio(3, 4)? {
        let yaw = f64::from(u.int_in_range(-314..=314i32)?) / 100.0;
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
    } else {
        random_rotation(u)?
    };
    Ok(Isometry3::from_parts(t, rotation))
}

impl FuzzTarget for Skills {
    fn case(&mut self, u: &mut Unstructured<'_>) -> Result<(), CaseError> {
        let Some(motion) = &self.motion else {
            return Err(CaseError::Violation(
                "the motion planner could not be built".into(),
            ));
        };
        let points: Vec<Point3<f64>> = cloud(u)?.iter().map(Point3::from).collect();
        let Some(object) = ObjectGeometry::from_cloud(&points) else {
            return Ok(());
        };
        let centre =
            points.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / points.len().max(1) as f64;
        let skill = *u.choose(&SkillKind::ALL)?;
        let (right, left) = skill.palms();
        let params = SkillParams {
            skill,
            palm_right: if right {
                Some(pose_near(u, &centre)?)
            } else {
                None
            },
            palm_left: if left {
                Some(pose_near(u, &centre)?)
            } else {
                None
            },
            transform: subgoal(u)?,
        };
        if let Ok(plan) = motion.plan(&params, &object, None, 0) {
            let finite = plan.waypoints.iter().all(|w| {
                w.t_s.is_finite()
                    && w.q_right
                        .iter()
                        .chain(w.q_left.iter())
                        .all(|q| q.is_finite())
            });
            let timed = plan.waypoints.windows(2).all(|w| w[0].t_s < w[1].t_s);
            ensure(!plan.waypoints.is_empty() && finite && timed, || {
                format!("{skill:?}: accepted a plan with bad waypoints")
            })?;
        }
        Ok(())
    }
}
