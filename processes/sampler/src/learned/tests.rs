//! The learned sampler on models whose outputs are known: every weight zero but the heads'
//! biases, so each draw proposes the same palms relative to the centroid and the same T.

use std::path::{Path, PathBuf};
use std::time::Duration;

use candle_core::Tensor;
use model::io::{ModelInfo, save};
use model::{Cvae, LatentMode, ModelConfig, SubgoalMode};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use robot::{RobotModel, palm_from_axes};
use shared_types::Pose7;
use shared_types::messages::{Point3f, SkillKind};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use shared_types::config::Config;
use shared_types::messages::SamplerKind;

use super::grasp::{level, snapped, turned_to_clear};
use super::placement::lifted;
use super::{JobStage, Learned, LearnedError, mirror};
use crate::candidate_sampler::CandidateSampler;
use crate::context::SamplerContext;
use crate::geometry::{FaceOptions, ObjectFaces, PalmBoxes, rise_to_clear, se2_about};
use crate::job::{SampleError, SampleJob};
use crate::synthetic::{cuboid_cloud, resting_pose};
use crate::tests::configured;

const DIMS: [f64; 3] = [0.08, 0.1, 0.09];

fn cloud() -> Vec<Point3f> {
    cuboid_cloud(&DIMS, &resting_pose(&DIMS, 0.4, -0.1, 0.0), 100, 0.0, 3)
}

fn centroid(cloud: &[Point3f]) -> Point3<f64> {
    let s: Vector3<f64> = cloud.iter().map(|p| Point3::from(p).coords).sum();
    Point3::from(s / cloud.len() as f64)
}

fn config(latent: LatentMode, subgoal: SubgoalMode) -> ModelConfig {
    ModelConfig {
        num_points: 100,
        hidden: 8,
        layers: 1,
        heads: 2,
        latent_dim: 4,
        latent,
        subgoal,
        ..ModelConfig::default()
    }
}

/// The model units of a pose relative to the centroid: position / length scale, quaternion.
fn units(p: &Isometry3<f64>, scale: f32) -> Vec<f32> {
    let q = p.rotation.quaternion();
    let v = p.translation.vector / f64::from(scale);
    [v.x, v.y, v.z, q.i, q.j, q.k, q.w]
        .iter()
        .map(|x| *x as f32)
        .collect()
}

/// A model of `config` whose every draw proposes `right` and `left` (relative to the centroid)
/// and, with a T head, `t` (world frame); saved as `dir/key`.
fn constant_model(
    dir: &Path,
    key: &str,
    config: &ModelConfig,
    right: &Isometry3<f64>,
    left: &Isometry3<f64>,
    t: &Isometry3<f64>,
) -> PathBuf {
    let cvae = Cvae::new(config, 1).unwrap();
    for var in cvae.params().vars().values() {
        var.set(&var.as_tensor().zeros_like().unwrap()).unwrap();
    }
    let (palm_branch, subgoal_branch) = match config.latent {
        LatentMode::Joint => ("joint", "joint"),
        _ => ("palms", "subgoal"),
    };
    let set = |name: String, values: Vec<f32>| {
        let var = &cvae.params().vars()[&name];
        var.set(&Tensor::from_vec(values, var.shape(), var.device()).unwrap())
            .unwrap();
    };
    let s = config.length_scale_m;
    let mut palms = units(right, s);
    palms.extend(units(left, s));
    set(format!("{palm_branch}.head.palms.bias"), palms);
    set(format!("{palm_branch}.head.existence.bias"), vec![2.0, 1.0]);
    if config.subgoal == SubgoalMode::DirectT {
        set(format!("{subgoal_branch}.head.transform.bias"), units(t, s));
    }
    let stem = dir.join(key);
    save(&cvae, &ModelInfo::new(&cvae, key, 1), &stem).unwrap();
    stem
}

/// The bundled config with these models only (a stem or none), top-15 masks and 3 agreement
/// draws.
fn options(grasp: Option<PathBuf>, pull: Option<PathBuf>, push: Option<PathBuf>) -> Config {
    let mut config = Config::default_config();
    let stem = |p: Option<PathBuf>| p.map_or_else(String::new, |p| p.display().to_string());
    let l = &mut config.sampler.learned;
    (l.grasp, l.pull, l.push) = (stem(grasp), stem(pull), stem(push));
    (l.top_k, l.agreement_draws) = (15, 3);
    config
}

/// The learned sampler `config` describes.
fn load(config: &Config) -> Result<Learned, LearnedError> {
    Learned::new(&robot(), &config.sampler, SamplerContext::of(config))
}

fn robot() -> RobotModel {
    RobotModel::bundled().unwrap()
}

fn job(skill: SkillKind, cloud: &[Point3f], to_go: Option<Isometry3<f64>>) -> SampleJob<'_> {
    SampleJob {
        skill,
        cloud,
        n_candidates: 8,
        transform_to_go: to_go,
        seed: 4,
    }
}

/// A pull palm on the top face, fingers along +x.
fn top_palm() -> Isometry3<f64> {
    palm_from_axes(
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 0.0],
        [0.0, 0.0, DIMS[2] / 2.0],
    )
}

/// Grasp palms on the ±y faces, fingers down, raised until their boxes clear the table.
fn grasp_palms(c: &Point3<f64>) -> (Isometry3<f64>, Isometry3<f64>) {
    let boxes = PalmBoxes::of(&robot()).unwrap();
    let half = DIMS[1] / 2.0;
    let right = palm_from_axes(
        [1.0, 0.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, -1.0],
        [0.0, -half, 0.0],
    );
    let left = palm_from_axes(
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, -1.0],
        [0.0, half, 0.0],
    );
    let at_c = |p: &Isometry3<f64>| Translation3::from(c.coords) * p;
    let rise = rise_to_clear(&boxes.right, &at_c(&right), 0.006).max(rise_to_clear(
        &boxes.left,
        &at_c(&left),
        0.006,
    )) + 0.005;
    let up = Translation3::new(0.0, 0.0, rise);
    (up * right, up * left)
}

fn planar_t() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(0.05, 0.02, 0.0),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.2),
    )
}

fn close(a: &Pose7, b: &Isometry3<f64>) -> bool {
    let (dp, da) = shared_types::pose::pose_error(&a.to_isometry(), b);
    dp < 1e-5 && da < 1e-4
}

/// `a` is the proposal `b` put onto the cloud's face: moved along its normal, turned by a few
/// degrees at most, the same across the normal (up to the face fit's fraction of a degree).
fn on_face_of(a: &Pose7, b: &Isometry3<f64>) -> bool {
    let a = a.to_isometry();
    let n = b.rotation * nalgebra::Vector3::y();
    let d = a.translation.vector - b.translation.vector;
    (d - n * d.dot(&n)).norm() < 1e-4 && a.rotation.angle_to(&b.rotation) < 0.35
}

#[test]
fn a_pull_carries_the_models_palm_and_t_and_the_left_arm_is_its_mirror_image() {
    let dir = tempfile::tempdir().unwrap();
    let c = config(LatentMode::Joint, SubgoalMode::DirectT);
    let t = planar_t();
    let stem = constant_model(dir.path(), "pull", &c, &top_palm(), &top_palm(), &t);
    let learned = load(&options(None, Some(stem), None)).unwrap();
    let cloud = cloud();
    let cw = centroid(&cloud);
    let (out, timing) = learned.sample_timed(&job(SkillKind::PullRight, &cloud, None));
    let out = out.unwrap();
    assert_eq!(out.len(), 8);
    assert_eq!(timing.draws, 8, "one batch of one draw per candidate");
    assert_eq!(
        timing.stages.get(JobStage::Faces),
        Duration::ZERO,
        "a pull segments no faces"
    );
    for cand in &out {
        cand.validate(cloud.len()).unwrap();
        assert!(cand.transform().is_some());
        assert!(close(&cand.transform, &t), "{:?}", cand.transform);
        let expected = Translation3::from(cw.coords) * top_palm();
        assert!(
            on_face_of(&cand.palm_right, &expected),
            "{:?}",
            cand.palm_right
        );
        assert!(cand.score > 0.5);
    }

    // The left arm: the cloud mirrored, the right arm's model, its palm and T mirrored back.
    let left = learned
        .sample(&job(SkillKind::PullLeft, &cloud, None))
        .unwrap();
    let mirrored_c = mirror::point(&cw);
    let palm_there = Translation3::from(mirrored_c.coords) * top_palm();
    for cand in &left {
        cand.validate(cloud.len()).unwrap();
        assert!(on_face_of(&cand.palm_left, &mirror::palm(&palm_there)));
        assert!(close(&cand.transform, &mirror::transform(&t)));
        assert_eq!(cand.palm_right, Pose7::IDENTITY, "the right palm is unused");
    }
}

#[test]
fn a_last_step_fixes_t_and_a_joint_model_draws_more_to_keep_the_best_agreeing() {
    let dir = tempfile::tempdir().unwrap();
    let cloud = cloud();
    let to_go = Isometry3::from_parts(
        Translation3::new(-0.03, 0.01, 0.0),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -0.3),
    );
    for latent in [
        LatentMode::Joint,
        LatentMode::Conditional,
        LatentMode::Independent,
    ] {
        let c = config(latent, SubgoalMode::DirectT);
        // A push palm on the −y side face, fingers down.
        let (side, _) = grasp_palms(&centroid(&cloud));
        let stem = constant_model(dir.path(), "push", &c, &side, &side, &planar_t());
        let learned = load(&options(None, None, Some(stem))).unwrap();
        let (out, timing) = learned.sample_timed(&job(SkillKind::PushRight, &cloud, Some(to_go)));
        let out = out.unwrap();
        assert_eq!(out.len(), 8, "{latent:?}");
        for cand in &out {
            cand.validate(cloud.len()).unwrap();
            assert!(close(&cand.transform, &to_go), "{latent:?}");
        }
        let per = if latent == LatentMode::Joint { 3 } else { 1 };
        assert_eq!(timing.draws, 8 * per, "{latent:?}");
    }
}

#[test]
fn a_grasp_carries_both_palms_and_a_top_k_mask_or_the_models_t() {
    let dir = tempfile::tempdir().unwrap();
    let cloud = cloud();
    let cw = centroid(&cloud);
    let (right, left) = grasp_palms(&cw);
    let identity = Isometry3::identity();
    let direct = constant_model(
        dir.path(),
        "grasp",
        &config(LatentMode::Joint, SubgoalMode::DirectT),
        &right,
        &left,
        &identity,
    );
    let learned = load(&options(Some(direct), None, None)).unwrap();
    let out = learned
        .sample(&job(SkillKind::Grasp, &cloud, None))
        .unwrap();
    assert_eq!(out.len(), 8);
    for cand in &out {
        cand.validate(cloud.len()).unwrap();
        assert_eq!((cand.transform().is_some(), cand.n_masked), (true, 0));
        assert!(on_face_of(
            &cand.palm_right,
            &(Translation3::from(cw.coords) * right)
        ));
        assert!(on_face_of(
            &cand.palm_left,
            &(Translation3::from(cw.coords) * left)
        ));
    }

    // A mask model: equal logits, so the top-k are the first 15 points (here: on the far face,
    // the cloud sorted by x), snapped onto that face; no T.
    let mut cloud = cloud;
    cloud.sort_by(|a, b| b.x.total_cmp(&a.x));
    let dir = tempfile::tempdir().unwrap();
    let masked = constant_model(
        dir.path(),
        "grasp",
        &config(LatentMode::Joint, SubgoalMode::Mask),
        &right,
        &left,
        &identity,
    );
    let mut o = options(Some(masked), None, None);
    // Clearance at the mask's estimated goal (the far face turned down) is a property of the
    // palms chosen; this checks the mask's plumbing alone.
    o.sampler.clearance_m = -1.0;
    let learned = load(&o).unwrap();
    let out = learned
        .sample(&job(SkillKind::Grasp, &cloud, None))
        .unwrap();
    assert!(!out.is_empty());
    for cand in &out {
        cand.validate(cloud.len()).unwrap();
        assert_eq!((cand.transform().is_some(), cand.n_masked), (false, 15));
        // On the far face (snapped onto it: its points of highest, here equal, logit).
        let far = cloud.iter().map(|p| p.x).fold(f32::NEG_INFINITY, f32::max);
        for (p, m) in cloud.iter().zip(&cand.mask) {
            assert!(
                *m == 0 || far - p.x < 0.002,
                "{p:?} masked off the far face"
            );
        }
    }
}

/// The face segmentation a snapped grasp runs is its own stage of the split, not part of the
/// masks' top-k time.
#[test]
fn a_grasp_times_its_face_segmentation_as_its_own_stage() {
    let dir = tempfile::tempdir().unwrap();
    let cloud = cloud();
    let (right, left) = grasp_palms(&centroid(&cloud));
    let stem = constant_model(
        dir.path(),
        "grasp",
        &config(LatentMode::Joint, SubgoalMode::DirectT),
        &right,
        &left,
        &Isometry3::identity(),
    );
    let learned = load(&options(Some(stem), None, None)).unwrap();
    let (out, t) = learned.sample_timed(&job(SkillKind::Grasp, &cloud, None));
    assert!(!out.unwrap().is_empty());
    assert!(t.stages.get(JobStage::Faces) > Duration::ZERO, "{t:?}");
}

#[test]
fn palms_proposed_under_the_table_are_put_onto_the_face_above_them() {
    let dir = tempfile::tempdir().unwrap();
    let cloud = cloud();
    // The palm 10 cm below the centroid: under the table, its normal up.
    let low = Translation3::new(0.0, 0.0, -0.1) * top_palm();
    let c = config(LatentMode::Joint, SubgoalMode::DirectT);
    let stem = constant_model(dir.path(), "pull", &c, &low, &low, &planar_t());
    let learned = load(&options(None, Some(stem), None)).unwrap();
    let (out, timing) = learned.sample_timed(&job(SkillKind::PullRight, &cloud, None));
    assert_eq!(timing.draws, 8, "no refills needed");
    let top = cloud
        .iter()
        .map(|p| p.z as f64)
        .fold(f64::NEG_INFINITY, f64::max);
    let boxes = PalmBoxes::of(&robot()).unwrap();
    for cand in out.unwrap() {
        let palm = cand.palm_right.to_isometry();
        assert!((palm.translation.z - top).abs() < 1e-6, "{palm:?}");
        assert!(boxes.right.clear(&palm, 0.006));
    }
}

#[test]
fn contacts_a_little_too_low_are_raised_along_the_faces_until_the_boxes_clear() {
    let dir = tempfile::tempdir().unwrap();
    let cloud = cloud();
    let cw = centroid(&cloud);
    let (right, left) = grasp_palms(&cw);
    let down = Translation3::new(0.0, 0.0, -0.02);
    let stem = constant_model(
        dir.path(),
        "grasp",
        &config(LatentMode::Joint, SubgoalMode::DirectT),
        &(down * right),
        &(down * left),
        &Isometry3::identity(),
    );
    let learned = load(&options(Some(stem), None, None)).unwrap();
    let boxes = PalmBoxes::of(&robot()).unwrap();
    let at = Translation3::from(cw.coords);
    assert!(
        !boxes.right.clear(&(at * down * right), 0.006),
        "starts under the table"
    );
    let out = learned
        .sample(&job(SkillKind::Grasp, &cloud, None))
        .unwrap();
    assert_eq!(out.len(), 8);
    for cand in &out {
        let (r, l) = (cand.palm_right.to_isometry(), cand.palm_left.to_isometry());
        assert!(boxes.right.clear(&r, 0.006) && boxes.left.clear(&l, 0.006));
        // Raised straight up, by the same amount for both palms, by at most the 2 cm lowered
        // (up to the face fit's fraction of a degree, which the palms are turned flat onto).
        let rise = r.translation.vector.z - (at * down * right).translation.vector.z;
        assert!(rise > 0.0 && rise <= 0.02 + 1e-4, "{rise}");
        let l_rise = l.translation.vector.z - (at * down * left).translation.vector.z;
        assert!((rise - l_rise).abs() < 1e-4, "{rise} {l_rise}");
        assert!(r.rotation.angle_to(&right.rotation) < 2f64.to_radians());
    }
}

#[test]
fn the_same_seed_gives_the_same_candidates_and_bad_jobs_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let c = config(LatentMode::Joint, SubgoalMode::DirectT);
    let cloud = cloud();
    // Random weights: the draws differ with the latent.
    let cvae = Cvae::new(&c, 7).unwrap();
    let stem = dir.path().join("pull");
    save(&cvae, &ModelInfo::new(&cvae, "pull", 7), &stem).unwrap();
    let mut o = options(None, Some(stem), None);
    o.sampler.clearance_m = -1.0;
    let learned = load(&o).unwrap();
    let a = learned.sample(&job(SkillKind::PullRight, &cloud, None));
    let b = learned.sample(&job(SkillKind::PullRight, &cloud, None));
    assert_eq!(a, b);
    let e = learned
        .sample(&job(SkillKind::Grasp, &cloud, None))
        .unwrap_err();
    assert!(e.to_string().contains("sampler.learned.grasp"), "{e}");
    let short = &cloud[..50];
    let e = learned
        .sample(&job(SkillKind::PullRight, short, None))
        .unwrap_err();
    assert!(matches!(e, SampleError::BadCloud(_)), "{e}");
    let mut nan = cloud.clone();
    nan[3].x = f32::NAN;
    assert!(
        learned
            .sample(&job(SkillKind::PullRight, &nan, None))
            .is_err()
    );
}

#[test]
fn a_model_that_does_not_fit_is_refused_naming_the_key_the_file_and_the_mismatch() {
    let dir = tempfile::tempdir().unwrap();
    let direct = config(LatentMode::Joint, SubgoalMode::DirectT);
    let t = planar_t();
    let pull = constant_model(dir.path(), "pull", &direct, &top_palm(), &top_palm(), &t);
    let refuse = |o: Config| {
        let e = load(&o).unwrap_err().to_string();
        assert!(!e.contains('\n'), "{e}");
        e
    };
    // A pull model configured as the grasp model: skill mismatch.
    let e = refuse(options(Some(pull.clone()), None, None));
    assert!(
        e.contains("sampler.learned.grasp") && e.contains("pull.json") && e.contains("skill"),
        "{e}"
    );
    // Another point count.
    let mut o = options(None, Some(pull.clone()), None);
    o.camera.downsample_points = 64;
    let e = refuse(o);
    assert!(e.contains("num_points"), "{e}");
    // A mask model cannot serve push.
    let mask = constant_model(
        dir.path(),
        "push",
        &config(LatentMode::Joint, SubgoalMode::Mask),
        &top_palm(),
        &top_palm(),
        &t,
    );
    let e = refuse(options(None, None, Some(mask)));
    assert!(e.contains("direct_t") && e.contains("push.json"), "{e}");
    // Missing and truncated files.
    let e = refuse(options(None, Some(dir.path().join("none")), None));
    assert!(e.contains("none.json"), "{e}");
    let weights = dir.path().join("pull.safetensors");
    let bytes = std::fs::read(&weights).unwrap();
    std::fs::write(&weights, &bytes[..bytes.len() / 2]).unwrap();
    let e = refuse(options(None, Some(pull), None));
    assert!(e.contains("pull.safetensors"), "{e}");
    assert!(matches!(
        load(&options(None, None, None)),
        Err(LearnedError::NoModel)
    ));
}

#[test]
fn se2_projection_keeps_the_yaw_and_the_centroid_height() {
    let c = Point3::new(0.4, -0.1, 0.045);
    let tilted = Isometry3::from_parts(
        Translation3::new(0.02, 0.03, 0.004),
        UnitQuaternion::from_euler_angles(0.05, -0.04, 0.6),
    );
    let p = se2_about(&tilted, &c);
    assert!((p * c).z - c.z < 1e-12);
    let (roll, pitch, _) = p.rotation.euler_angles();
    assert!(roll.abs() < 1e-12 && pitch.abs() < 1e-12);
    assert!(((p * c).x - (tilted * c).x).abs() < 1e-12);
    let planar = planar_t();
    let q = se2_about(&planar, &c);
    assert!((q.to_homogeneous() - planar.to_homogeneous()).norm() < 1e-9);
}

#[test]
fn the_models_and_the_fallback_come_from_the_config() {
    let bundled = Config::default_config();
    let l = &bundled.sampler.learned;
    // The bundled models, found from the checkout's root whatever the current directory: the
    // grasp's by default, the pull's and push's when configured.
    let stem = |c: &Config, skill| c.sampler.learned.stem(skill);
    assert_eq!(
        (
            stem(&bundled, SkillKind::PullRight),
            stem(&bundled, SkillKind::PushLeft)
        ),
        (None, None)
    );
    let c = Config::load(
        None,
        &[
            "sampler.learned.pull=\"config/models/pull\"".into(),
            "sampler.learned.push=\"config/models/push\"".into(),
        ],
    )
    .unwrap();
    for (stem, name) in [
        (stem(&bundled, SkillKind::Grasp), "grasp"),
        (stem(&c, SkillKind::PullLeft), "pull"),
        (stem(&c, SkillKind::PushRight), "push"),
    ] {
        let stem = stem.unwrap();
        assert!(
            stem.ends_with(Path::new("config/models").join(name)),
            "{stem:?}"
        );
        assert!(stem.with_extension("json").exists(), "{stem:?}");
    }
    assert_eq!(
        (l.top_k, SamplerContext::of(&bundled).cloud_points),
        (15, 100)
    );
    let c = Config::load(
        None,
        &[
            "sampler.learned.grasp=\"m/g.safetensors\"".into(),
            "sampler.learned.push=\"\"".into(),
        ],
    )
    .unwrap();
    assert_eq!(
        stem(&c, SkillKind::Grasp).as_deref(),
        Some(Path::new("m/g"))
    );
    assert_eq!(stem(&c, SkillKind::PushRight), None);
    let e = Config::load(None, &["sampler.learned.top_k=0".into()]).unwrap_err();
    assert!(e.to_string().contains("sampler.learned.top_k"), "{e}");
    assert_eq!(l.fallback_kind(), Some(SamplerKind::Heuristic));
    let none = Config::load(None, &["sampler.learned.fallback=\"\"".into()]).unwrap();
    assert_eq!(none.sampler.learned.fallback_kind(), None);
    let e = Config::load(None, &["sampler.learned.fallback=\"learned\"".into()]).unwrap_err();
    assert!(e.to_string().contains("sampler.learned.fallback"), "{e}");
}

#[test]
fn a_mask_across_an_edge_is_moved_onto_a_face_the_grasp_can_turn_down() {
    let cloud: Vec<Point3<f64>> = cloud().iter().map(Point3::from).collect();
    let options = FaceOptions::of(&Config::default_config().sampler);
    let faces = ObjectFaces::new(cloud, &options, &mut ChaCha8Rng::seed_from_u64(1)).unwrap();
    let top_face = faces.top().unwrap().clone();
    let side = faces.faces.iter().find(|f| f.is_side()).unwrap().clone();
    // A grasp about the axis across both (perpendicular to the top's and the side's normals)
    // can turn either down.
    let axis = top_face.normal.cross(&side.normal).normalize();
    let top: Vec<usize> = side.inliers[..10]
        .iter()
        .chain(&top_face.inliers[..5])
        .copied()
        .collect();
    let mut logits = vec![0.0f32; 100];
    for (rank, i) in side.inliers.iter().enumerate() {
        logits[*i] = 10.0 - rank as f32 * 0.01;
    }
    let mask = snapped(&top, &logits, &faces, (15, &axis)).unwrap();
    assert_eq!(mask.len(), 15.min(side.inliers.len()));
    assert!(mask.iter().all(|i| side.inliers.contains(i)), "{mask:?}");
    // The face's points of highest logit, best first.
    assert_eq!(mask[..3], side.inliers[..3]);
    // About the side face's own normal, that face is squeezed and cannot go down: the mask
    // moves onto the top, the one face across that axis holding its points.
    let mask = snapped(&top, &logits, &faces, (15, &side.normal)).unwrap();
    assert!(
        mask.iter().all(|i| top_face.inliers.contains(i)),
        "{mask:?}"
    );
}

#[test]
fn skills_without_a_model_are_served_by_the_fallback_baseline() {
    let dir = tempfile::tempdir().unwrap();
    let cloud = cloud();
    let (right, left) = grasp_palms(&centroid(&cloud));
    let grasp = constant_model(
        dir.path(),
        "grasp",
        &config(LatentMode::Joint, SubgoalMode::DirectT),
        &right,
        &left,
        &Isometry3::identity(),
    );
    let pull = job(SkillKind::PullRight, &cloud, None);
    let mut o = options(Some(grasp), None, None);
    o.sampler.learned.fallback = String::new();
    let alone = configured(SamplerKind::Learned, &o);
    let e = alone.sample(&pull).unwrap_err();
    assert!(e.to_string().contains("sampler.learned.pull"), "{e}");
    o.sampler.learned.fallback = "heuristic".into();
    let learned = configured(SamplerKind::Learned, &o);
    let heuristic = configured(SamplerKind::Heuristic, &o);
    let out = learned.sample(&pull).unwrap();
    assert!(!out.is_empty());
    assert_eq!(out, heuristic.sample(&pull).unwrap());
    // The skill with a model is still the model's.
    let grasp = learned
        .sample(&job(SkillKind::Grasp, &cloud, None))
        .unwrap();
    assert!(grasp.iter().all(|c| c.transform().is_some()));
}

#[test]
fn grasp_palms_are_levelled_and_turned_about_the_axis_until_they_clear() {
    // A palm whose normal dips 20° below horizontal is turned level about its contact.
    let dip = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 20f64.to_radians());
    let palm = Isometry3::from_parts(Translation3::new(0.4, -0.05, 0.03), dip);
    let flat = level(&palm).unwrap();
    assert!((flat.rotation * Vector3::y()).z.abs() < 1e-9);
    assert_eq!(flat.translation, palm.translation);
    // One facing straight down is not a grasp palm.
    let down = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -std::f64::consts::FRAC_PI_2);
    assert!(level(&Isometry3::from_parts(palm.translation, down)).is_none());
    // The pair turns about the grasp axis until the check accepts it; both keep their contacts
    // and keep facing each other.
    let boxes = PalmBoxes::of(&robot()).unwrap();
    let (r, l) = grasp_palms(&Point3::new(0.4, 0.0, 0.05));
    let axis = r.rotation * Vector3::y();
    let pair = [(&boxes.right, r), (&boxes.left, l)];
    let tries = std::cell::Cell::new(0);
    let out = turned_to_clear(&pair, &axis, |turned| {
        tries.set(tries.get() + 1);
        (tries.get() == 4).then(|| turned.iter().map(|(_, p)| *p).collect())
    })
    .unwrap();
    assert_eq!(tries.get(), 4);
    assert_eq!(out[0].translation, r.translation);
    let n = |p: &Isometry3<f64>| p.rotation * Vector3::y();
    assert!(
        (n(&out[0]) - n(&r)).norm() < 1e-9,
        "the normal is the axis of the turn"
    );
    assert!(n(&out[0]).dot(&n(&out[1])) < -0.99);
    assert!(out[0].rotation.angle_to(&r.rotation) > 0.4);
    assert!(turned_to_clear(&pair, &axis, |_| None).is_none());
}

/// Issue 14 (found by the `sampler_learned` fuzz target): a palm that no rise clears, under a
/// face top far up (a cloud at 1e30 m), kept `lifted` rising in 5 mm steps for ever and the
/// worker hung on the job.
#[test]
fn a_rise_that_never_clears_gives_up_instead_of_rising_for_ever() {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let boxes = PalmBoxes::of(&robot()).unwrap();
        let palm = top_palm();
        // The goal sinks every raised palm far under the table.
        let goal = Isometry3::translation(0.0, 0.0, -1e6);
        let _ = tx.send(lifted(&[(&boxes.right, palm)], &goal, 0.006, 1e30));
    });
    let out = rx
        .recv_timeout(std::time::Duration::from_secs(20))
        .expect("lifted did not return within 20 s");
    assert!(out.is_none());
}

#[test]
fn grasp_palms_proposed_a_little_off_are_put_flat_onto_the_side_faces() {
    let dir = tempfile::tempdir().unwrap();
    let cloud = cloud();
    let cw = centroid(&cloud);
    let (right, left) = grasp_palms(&cw);
    // Each palm turned 25° about the vertical at its contact and 6 mm out from its face: the
    // model's normals and positions are that far off at worst.
    let off = |p: &Isometry3<f64>| {
        let n = p.rotation * Vector3::y();
        Isometry3::from_parts(
            Translation3::from(p.translation.vector + n * 0.006),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.44) * p.rotation,
        )
    };
    let stem = constant_model(
        dir.path(),
        "grasp",
        &config(LatentMode::Joint, SubgoalMode::DirectT),
        &off(&right),
        &off(&left),
        &Isometry3::identity(),
    );
    let sample = |snap: bool| {
        let mut o = options(Some(stem.clone()), None, None);
        o.sampler.learned.snap_to_faces = snap;
        let learned = load(&o).unwrap();
        learned
            .sample(&job(SkillKind::Grasp, &cloud, None))
            .unwrap()
    };
    // The box's ±y faces (the cloud is exact: no noise).
    let centre_y = resting_pose(&DIMS, 0.4, -0.1, 0.0).translation.y;
    let half = DIMS[1] / 2.0;
    let flat_on_face = |p: &Pose7| {
        let p = p.to_isometry();
        let n = p.rotation * Vector3::y();
        let side = n.y.signum();
        n.y.abs() > 1f64.to_radians().cos()
            && (p.translation.y - (centre_y + side * half)).abs() < 0.001
    };
    let snapped = sample(true);
    assert_eq!(snapped.len(), 8);
    for cand in &snapped {
        assert!(flat_on_face(&cand.palm_right), "{:?}", cand.palm_right);
        assert!(flat_on_face(&cand.palm_left), "{:?}", cand.palm_left);
    }
    // Unsnapped, the palms keep the model's turn: they meet their faces at an edge.
    for cand in &sample(false) {
        assert!(!flat_on_face(&cand.palm_right) && !flat_on_face(&cand.palm_left));
    }
}
