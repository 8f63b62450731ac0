//! Candidates of every skill and kind on synthetic cuboid clouds.

use nalgebra::{Isometry3, Vector3};
use planner::robot::RobotModel;
use shared_types::messages::{Candidate, Point3f, SkillKind};

use crate::synthetic::{cuboid_cloud, resting_pose};
use crate::{PalmBoxes, SampleError, SampleJob, Sampler, SamplerKind, SamplerOptions};

fn sampler(kind: SamplerKind) -> Sampler {
    Sampler::new(
        kind,
        &RobotModel::bundled().unwrap(),
        SamplerOptions::default(),
    )
    .unwrap()
}

fn cloud() -> Vec<Point3f> {
    let dims = [0.08, 0.1, 0.09];
    cuboid_cloud(&dims, &resting_pose(&dims, 0.4, 0.0, 0.3), 100, 0.001, 3)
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

fn normal(pose: &shared_types::Pose7) -> Vector3<f64> {
    pose.to_isometry().rotation * Vector3::y()
}

#[test]
fn the_same_seed_gives_the_same_candidates() {
    let cloud = cloud();
    for kind in SamplerKind::ALL {
        let s = sampler(kind);
        for skill in SkillKind::ALL {
            let a = s.sample(&job(skill, &cloud, 5)).unwrap();
            let b = s.sample(&job(skill, &cloud, 5)).unwrap();
            let c = s.sample(&job(skill, &cloud, 6)).unwrap();
            assert_eq!(a, b, "{kind:?} {skill:?}");
            assert_ne!(a, c, "{kind:?} {skill:?}: another seed, other candidates");
        }
    }
}

#[test]
fn candidates_validate_and_keep_the_palms_off_the_table() {
    let cloud = cloud();
    let palms = PalmBoxes::of(&RobotModel::bundled().unwrap()).unwrap();
    let clearance = SamplerOptions::default().clearance_m;
    for kind in SamplerKind::ALL {
        let s = sampler(kind);
        for skill in SkillKind::ALL {
            let out = s.sample(&job(skill, &cloud, 1)).unwrap();
            // Uniform grasps may run out of draws (palms under the table at the goal).
            if kind == SamplerKind::Heuristic || skill != SkillKind::Grasp {
                assert_eq!(out.len(), 12, "{kind:?} {skill:?}");
            } else {
                assert!(!out.is_empty());
            }
            for c in &out {
                c.validate(cloud.len()).unwrap();
                let used: Vec<_> = match skill {
                    SkillKind::PullRight | SkillKind::PushRight => {
                        vec![(&palms.right, &c.palm_right)]
                    }
                    SkillKind::PullLeft | SkillKind::PushLeft => vec![(&palms.left, &c.palm_left)],
                    SkillKind::Grasp => {
                        vec![(&palms.right, &c.palm_right), (&palms.left, &c.palm_left)]
                    }
                };
                for (b, p) in used {
                    let p = p.to_isometry();
                    assert!(b.clear(&p, clearance), "{kind:?} {skill:?} start");
                    if c.has_transform == 1 {
                        assert!(b.clear(&(c.transform.to_isometry() * p), clearance));
                    }
                }
                check_skill_shape(kind, skill, c);
            }
        }
    }
}

fn check_skill_shape(kind: SamplerKind, skill: SkillKind, c: &Candidate) {
    match skill {
        SkillKind::PullRight | SkillKind::PullLeft | SkillKind::PushRight | SkillKind::PushLeft => {
            assert_eq!(c.has_transform, 1);
            let t = c.transform.to_isometry();
            assert!(
                t.translation.z.abs() < 1e-3,
                "SE(2): dz {}",
                t.translation.z
            );
            assert!((t.rotation * Vector3::z()).z > 0.999, "SE(2): no tilt");
            let palm = if matches!(skill, SkillKind::PullRight | SkillKind::PushRight) {
                &c.palm_right
            } else {
                &c.palm_left
            };
            let n = normal(palm);
            if matches!(skill, SkillKind::PullRight | SkillKind::PullLeft) {
                assert!(n.z > 0.9, "pull palm on the top face: {n:?}");
            } else {
                assert!(n.z.abs() < 0.3, "push palm on a side face: {n:?}");
            }
        }
        SkillKind::Grasp => {
            assert_eq!(c.has_transform, 0, "grasp subgoals come from the mask");
            assert!(c.n_masked >= 3);
            if kind == SamplerKind::Heuristic {
                assert_eq!(c.n_masked, 15);
            }
            let (nr, nl) = (normal(&c.palm_right), normal(&c.palm_left));
            assert!(nr.dot(&nl) < -0.9, "antipodal palms");
            assert!(nr.y < nl.y, "the right palm on the face towards -y");
            assert!(nr.z.abs() < 0.3);
        }
    }
}

#[test]
fn the_last_step_samples_palms_only_and_carries_the_transform_to_go() {
    let cloud = cloud();
    let to_go = Isometry3::new(Vector3::new(0.05, -0.02, 0.0), Vector3::new(0.0, 0.0, 0.4));
    for kind in SamplerKind::ALL {
        let s = sampler(kind);
        for skill in SkillKind::ALL {
            let mut j = job(skill, &cloud, 2);
            j.transform_to_go = Some(to_go);
            let out = s.sample(&j).unwrap();
            assert!(!out.is_empty(), "{kind:?} {skill:?}");
            for c in &out {
                assert_eq!(c.has_transform, 1);
                assert_eq!(c.n_masked, 0);
                let (dp, da) = shared_types::pose::pose_error(&c.transform.to_isometry(), &to_go);
                assert!(dp < 1e-12 && da < 1e-9);
            }
        }
    }
}

#[test]
fn bad_clouds_are_errors() {
    let s = sampler(SamplerKind::Heuristic);
    let empty: Vec<Point3f> = Vec::new();
    assert!(matches!(
        s.sample(&job(SkillKind::Grasp, &empty, 1)),
        Err(SampleError::BadCloud(_))
    ));
    let mut nan = cloud();
    nan[4].y = f32::NAN;
    assert!(matches!(
        s.sample(&job(SkillKind::PullRight, &nan, 1)),
        Err(SampleError::BadCloud(_))
    ));
    // A flat patch has no side faces to push or grasp.
    let flat: Vec<Point3f> = (0..64)
        .map(|i| Point3f::new(0.4 + (i % 8) as f32 * 0.01, (i / 8) as f32 * 0.01, 0.05))
        .collect();
    assert!(matches!(
        s.sample(&job(SkillKind::Grasp, &flat, 1)),
        Err(SampleError::NoFace { .. })
    ));
}

#[test]
fn heuristic_candidates_are_often_feasible() {
    use planner::collision::Environment;
    use planner::robot::Joints;
    use planner::skills::{MotionPlanner, SkillOptions};
    let config = shared_types::config::Config::default_config();
    let t = &config.table;
    let planner = MotionPlanner::new(
        RobotModel::bundled().unwrap(),
        Environment::with_table(t.center_xy_m, t.size_xy_m, t.thickness_m),
        (
            Joints::from_column_slice(&config.robot.home_right),
            Joints::from_column_slice(&config.robot.home_left),
        ),
        SkillOptions::default(),
    );
    let s = sampler(SamplerKind::Heuristic);
    for skill in [SkillKind::PullRight, SkillKind::PushRight] {
        let m = crate::quality::Measurement::new(&planner, Default::default());
        let region = crate::quality::start_region(skill);
        let r = m.run(&s, skill, &region, 4, 6, false, 11);
        assert!(r.feasible > 0, "{skill:?}: {r:?}");
    }
}
