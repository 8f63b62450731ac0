//! Candidates of every skill and kind on synthetic cuboid clouds.

use nalgebra::{Isometry3, Point3, Vector3};
use robot::RobotModel;
use shared_types::messages::{Candidate, Point3f, SkillKind};

use shared_types::config::Config;
use shared_types::messages::SamplerKind;

use crate::synthetic::{cuboid_cloud, resting_pose};
use crate::{
    CandidateSampler, FaceOptions, ObjectFaces, PalmBoxes, SampleError, SampleJob, SamplerContext,
    new_sampler,
};

/// The sampler of `kind` as `config` tunes it.
pub(crate) fn configured(kind: SamplerKind, config: &Config) -> Box<dyn CandidateSampler> {
    new_sampler(
        kind,
        &RobotModel::bundled().unwrap(),
        &config.sampler,
        SamplerContext::of(config),
    )
    .unwrap()
}

/// The sampler of `kind` as the bundled config tunes it.
pub(crate) fn sampler(kind: SamplerKind) -> Box<dyn CandidateSampler> {
    configured(kind, &Config::default_config())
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
    for kind in SamplerKind::BASELINES {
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
    let clearance = Config::default_config().sampler.clearance_m;
    for kind in SamplerKind::BASELINES {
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
                    if let Some(t) = c.transform() {
                        assert!(b.clear(&(t * p), clearance));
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
            let t = c.transform().expect("pull and push carry their subgoal");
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
            assert!(c.transform().is_none(), "grasp subgoals come from the mask");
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
    for kind in SamplerKind::BASELINES {
        let s = sampler(kind);
        for skill in SkillKind::ALL {
            let mut j = job(skill, &cloud, 2);
            j.transform_to_go = Some(to_go);
            let out = s.sample(&j).unwrap();
            assert!(!out.is_empty(), "{kind:?} {skill:?}");
            for c in &out {
                let t = c.transform().expect("a last step carries its transform");
                assert_eq!(c.n_masked, 0);
                let (dp, da) = shared_types::pose::pose_error(&t, &to_go);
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

fn registration() -> shared_types::config::RegistrationConfig {
    shared_types::config::RegistrationConfig::default()
}

/// Every grasp mask registers to a quarter turn about the grasp axis (the palms' normal), never
/// the half turn of a top-face mask.
#[test]
fn grasp_masks_register_to_a_quarter_turn_about_the_grasp_axis() {
    for (k, yaw) in [0.0, 0.4, -0.5, 1.2].into_iter().enumerate() {
        let dims = [0.1, 0.07, 0.1];
        let pose = resting_pose(&dims, 0.4, 0.02, yaw);
        let cloud = crate::synthetic::camera_like_cloud(&dims, &pose, 100, 0.001, k as u64);
        let points: Vec<Point3<f64>> = cloud.iter().map(Point3::from).collect();
        for kind in SamplerKind::BASELINES {
            for c in sampler(kind)
                .sample(&job(SkillKind::Grasp, &cloud, 9))
                .unwrap()
            {
                let mask = c.mask_bits(cloud.len());
                let fit = cloud::table::register_to_table(&points, &mask, &registration()).unwrap();
                let (axis, angle) = fit.transform.rotation.axis_angle().unwrap();
                assert!(
                    (angle - std::f64::consts::FRAC_PI_2).abs() < 0.15,
                    "{kind:?} yaw {yaw}: {angle}"
                );
                assert!(
                    axis.dot(&normal(&c.palm_right)).abs() > 0.95,
                    "{kind:?} yaw {yaw}"
                );
                // The fingers end pointing down or level, never up.
                let fingers =
                    fit.transform.rotation * (c.palm_right.to_isometry().rotation * Vector3::z());
                assert!(fingers.z < 0.1, "{kind:?} yaw {yaw}: {fingers:?}");
            }
        }
    }
}

/// A last step's tilt picks the heuristic's pair: the faces across the tilt axis.
#[test]
fn last_step_grasps_take_the_faces_across_the_tilt_axis() {
    use nalgebra::{Translation3, UnitQuaternion};
    let dims = [0.08, 0.06, 0.09];
    let pose = resting_pose(&dims, 0.4, 0.0, 0.0);
    let cloud = crate::synthetic::camera_like_cloud(&dims, &pose, 100, 0.001, 5);
    let about = |axis: nalgebra::Unit<Vector3<f64>>, angle: f64, z: f64| {
        Translation3::new(0.4, 0.0, z)
            * UnitQuaternion::from_axis_angle(&axis, angle)
            * Translation3::new(-0.4, 0.0, -0.045)
    };
    let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.4);
    for (to_go, axis) in [
        // The far face (+x) down, then a yaw: about y.
        (
            yaw * about(Vector3::y_axis(), std::f64::consts::FRAC_PI_2, 0.04),
            Vector3::y(),
        ),
        // A side face (−y) down: about x.
        (
            about(Vector3::x_axis(), -std::f64::consts::FRAC_PI_2, 0.03),
            Vector3::x(),
        ),
        // A yaw only: the ±y pair.
        (
            Isometry3::from_parts(Translation3::identity(), yaw),
            Vector3::y(),
        ),
    ] {
        let mut j = job(SkillKind::Grasp, &cloud, 4);
        j.n_candidates = 10;
        j.transform_to_go = Some(to_go);
        let out = sampler(SamplerKind::Heuristic).sample(&j).unwrap();
        assert_eq!(out.len(), 10);
        for c in &out {
            assert!(normal(&c.palm_right).dot(&axis).abs() > 0.95, "{axis:?}");
        }
    }
}

/// Sequential RANSAC can hand a narrow face's points to a plane across an edge; the second
/// pass finds all four side faces of a tall narrow cuboid anyway.
#[test]
fn every_side_face_of_a_narrow_tall_cuboid_is_found() {
    use rand::SeedableRng;
    let dims = [0.049, 0.05, 0.115];
    for seed in 0..4 {
        let pose = resting_pose(&dims, 0.41, -0.03, 0.24);
        let cloud = crate::synthetic::camera_like_cloud(&dims, &pose, 100, 0.001, seed);
        let points: Vec<Point3<f64>> = cloud.iter().map(Point3::from).collect();
        let options = FaceOptions::of(&Config::default_config().sampler);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let faces = ObjectFaces::new(points, &options, &mut rng).unwrap();
        assert_eq!(faces.sides().len(), 4, "seed {seed}");
        assert_eq!(faces.antipodal_pairs().len(), 2, "seed {seed}");
    }
}

#[test]
fn heuristic_pulls_end_in_the_grasp_region_for_their_configured_share() {
    // A cloud far from the grasp region (more than a short pull away).
    let dims = [0.08, 0.1, 0.09];
    let far = cuboid_cloud(&dims, &resting_pose(&dims, 0.25, 0.35, 0.3), 100, 0.001, 3);
    let c = far
        .iter()
        .map(|p| Point3::from(p).coords)
        .sum::<Vector3<f64>>()
        / far.len() as f64;
    let in_grasp_region = |share: f64| {
        let mut config = Config::default_config();
        config.sampler.pull_to_grasp_share = share;
        let g = config.regions.grasp();
        let s = configured(SamplerKind::Heuristic, &config);
        let out = s.sample(&job(SkillKind::PullRight, &far, 5)).unwrap();
        let inside = out
            .iter()
            .filter(|cand| {
                let moved = cand.transform.to_isometry() * Point3::from(c);
                g.contains(moved.x, moved.y)
            })
            .count();
        (inside, out.len())
    };
    let (all, n) = in_grasp_region(1.0);
    assert_eq!(all, n, "every pull should end in the grasp region");
    let (none, _) = in_grasp_region(0.0);
    assert_eq!(
        none, 0,
        "short pulls cannot reach the grasp region from here"
    );
}
