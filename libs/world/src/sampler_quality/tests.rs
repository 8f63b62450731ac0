//! The baselines' candidates checked by the planner's motion planning: they must often be
//! feasible (these tests need the planner, which the sampler library does not depend on).

use nalgebra::Vector3;
use planner::skills::{MotionPlanner, ObjectGeometry, SkillCandidate};
use robot::RobotModel;
use sampler::synthetic::resting_pose;
use sampler::{CandidateSampler, SampleJob, SamplerContext};
use shared_types::config::Config;
use shared_types::messages::{Point3f, SamplerKind, SkillKind};

fn sampler(kind: SamplerKind) -> Box<dyn CandidateSampler> {
    let config = Config::default_config();
    sampler::new_sampler(
        kind,
        &RobotModel::bundled().unwrap(),
        &config.sampler,
        SamplerContext::of(&config),
    )
    .unwrap()
}

fn job(skill: SkillKind, cloud: &[Point3f], seed: u64) -> SampleJob<'_> {
    SampleJob {
        skill,
        cloud,
        n_candidates: 12,
        transform_to_go: None,
        seed,
    }
}

fn registration() -> shared_types::config::RegistrationConfig {
    shared_types::config::RegistrationConfig::default()
}

#[test]
fn heuristic_candidates_are_often_feasible() {
    let planner = motion_planner();
    let s = sampler(SamplerKind::Heuristic);
    for skill in [SkillKind::PullRight, SkillKind::PushRight] {
        let m = crate::sampler_quality::Measurement::new(&planner, Default::default());
        let region = Config::default_config().regions.start(skill);
        let r = m.run(s.as_ref(), skill, &region, 4, 6, false, 11);
        assert!(r.feasible > 0, "{skill:?}: {r:?}");
    }
}

fn motion_planner() -> MotionPlanner {
    MotionPlanner::from_config(&Config::default_config()).unwrap()
}

/// Feasible grasps of `kind` out of `n` on an 8 × 6 × 9 cm cuboid at (0.4, 0), subgoals
/// registered from the masks.
fn feasible_grasps(kind: SamplerKind, yaw: f64, n: usize, seed: u64) -> usize {
    use nalgebra::Point3;
    let dims = [0.08, 0.06, 0.09];
    let cloud = sampler::synthetic::camera_like_cloud(
        &dims,
        &resting_pose(&dims, 0.4, 0.0, yaw),
        100,
        0.001,
        5,
    );
    let points: Vec<Point3<f64>> = cloud.iter().map(Point3::from).collect();
    let geometry = ObjectGeometry::from_cloud(&points).unwrap();
    let mp = motion_planner();
    let mut j = job(SkillKind::Grasp, &cloud, seed);
    j.n_candidates = n;
    sampler(kind)
        .sample(&j)
        .unwrap()
        .iter()
        .filter(|c| {
            let mask = c.mask_bits(cloud.len());
            let fit = cloud::table::register_to_table(&points, &mask, &registration());
            let t = fit.unwrap().transform;
            mp.plan(
                &SkillCandidate::from_wire(SkillKind::Grasp, c, cloud.len()).params(t),
                &geometry,
                None,
                0,
            )
            .is_ok()
        })
        .count()
}

/// Guards the grasp contacts solved for table clearance with fingers near horizontal (before,
/// about 1 in 50 heuristic grasps planned).
#[test]
fn heuristic_grasps_on_a_graspable_cuboid_mostly_plan() {
    // Measured with these seeds: 7, 7 and 2 of 20. Half the draws turn the near face down
    // (fingers about down at the start), which on this 9 cm box rarely plans; the far half plans
    // about as often as when every draw turned the far face (17, 11, 8 of 20). Yaws near ±0.3
    // plan less often: the elbows meet the body.
    for (yaw, least) in [(0.0, 5), (0.15, 5), (-0.5, 1)] {
        let ok = feasible_grasps(SamplerKind::Heuristic, yaw, 20, 3);
        assert!(ok >= least, "yaw {yaw}: {ok} of 20");
    }
}

#[test]
fn uniform_grasps_on_a_graspable_cuboid_sometimes_plan() {
    let ok = feasible_grasps(SamplerKind::Uniform, 0.0, 20, 3);
    assert!(ok >= 2, "{ok} of 20");
}

/// On a last step with a quarter turn onto the far face to go, the heuristic's palms plan.
#[test]
fn last_step_grasps_carry_the_transform_to_go_and_plan() {
    use nalgebra::{Point3, Translation3, UnitQuaternion};
    let dims = [0.08, 0.06, 0.09];
    let pose = resting_pose(&dims, 0.4, 0.0, 0.0);
    let cloud = sampler::synthetic::camera_like_cloud(&dims, &pose, 100, 0.001, 5);
    let points: Vec<Point3<f64>> = cloud.iter().map(Point3::from).collect();
    // +x (the far face) down: a quarter turn about +y; the object then stands 8 cm tall.
    let rot = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2);
    let to_go = Translation3::new(0.4, 0.0, 0.04) * rot * Translation3::new(-0.4, 0.0, -0.045);
    let mut j = job(SkillKind::Grasp, &cloud, 4);
    j.n_candidates = 10;
    j.transform_to_go = Some(to_go);
    let out = sampler(SamplerKind::Heuristic).sample(&j).unwrap();
    assert_eq!(out.len(), 10);
    let geometry = ObjectGeometry::from_cloud(&points).unwrap();
    let mp = motion_planner();
    let ok = out
        .iter()
        .filter(|c| {
            c.transform().is_some()
                && mp
                    .plan(
                        &SkillCandidate::from_wire(SkillKind::Grasp, c, cloud.len()).params(to_go),
                        &geometry,
                        None,
                        0,
                    )
                    .is_ok()
        })
        .count();
    assert!(ok >= 4, "{ok} of 10");
}
