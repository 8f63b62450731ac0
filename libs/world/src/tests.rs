//! Unit tests of data generation: trajectory trimming, parameter sampling and one generator run.

use nalgebra::{Isometry3, Point3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use shared_types::config::Config;
use shared_types::messages::{JointWaypoint, SkillKind};

use crate::privileged::{PrivilegedOptions, PrivilegedSampler};
use crate::start_state::StartState;
use crate::world::{random_subset, trim_to_contact};
use dataset::record::Record;
use dataset::split::Split;

#[test]
fn trimming_keeps_the_contact_part_with_lead_and_tail() {
    let w: Vec<JointWaypoint> = (0..20)
        .map(|i| {
            JointWaypoint::new(i as f64 * 0.2, [0.0; 7], [0.0; 7], 0)
                .expecting_contact((8..=12).contains(&i))
        })
        .collect();
    let t = trim_to_contact(&w, 0.5, 0.3);
    assert_eq!(t.first().unwrap().t_s, w[5].t_s);
    assert_eq!(t.last().unwrap().t_s, w[14].t_s);
    assert_eq!(trim_to_contact(&w, 10.0, 10.0).len(), 20);
    let free: Vec<JointWaypoint> = w.iter().map(|p| p.expecting_contact(false)).collect();
    assert_eq!(trim_to_contact(&free, 0.5, 0.5).len(), 20);
}

/// Signed distance of a world point to the surface of a cuboid at `pose` (positive outside).
fn box_distance(dims: &[f64; 3], pose: &Isometry3<f64>, p: &Point3<f64>) -> f64 {
    let l = pose.inverse() * p;
    let q = Vector3::new(
        l.x.abs() - dims[0] / 2.0,
        l.y.abs() - dims[1] / 2.0,
        l.z.abs() - dims[2] / 2.0,
    );
    let outside = q.map(|v| v.max(0.0)).norm();
    outside + q.max().min(0.0)
}

#[test]
fn sampled_palms_sit_on_the_faces_with_the_normal_out_and_clear_the_table() {
    let config = Config::default_config();
    let model = robot::RobotModel::bundled().unwrap();
    let sampler = PrivilegedSampler::new(&model, PrivilegedOptions::default()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for skill in SkillKind::ALL {
        let mut drawn = 0;
        for _ in 0..200 {
            let region = config.regions.start(skill);
            let s = StartState::sample(&region, Split::Train, &config.object, &mut rng).unwrap();
            let Ok(p) = sampler.sample(skill, &s.shape, &s.pose, &mut rng) else {
                continue;
            };
            drawn += 1;
            let (uses_r, uses_l) = Record::expected_palms(skill);
            assert_eq!(
                (p.palm_right.is_some(), p.palm_left.is_some()),
                (uses_r, uses_l)
            );
            for palm in [p.palm_right, p.palm_left].into_iter().flatten() {
                let tip = Point3::from(palm.translation.vector);
                let d = box_distance(&s.dims, &s.pose, &tip);
                assert!(d.abs() < 1e-9, "{skill:?}: palm {d} m off the surface");
                // The palm's y axis is the outward normal: a step along it leaves the box.
                let n = palm.rotation * Vector3::y();
                assert!((box_distance(&s.dims, &s.pose, &(tip + n * 0.005)) - 0.005).abs() < 1e-9);
                let fingers = palm.rotation * Vector3::z();
                assert!(fingers.z <= 0.05, "{skill:?}: fingers up");
                if skill != SkillKind::Grasp {
                    let c = p.transform * Point3::from(s.pose.translation.vector);
                    assert!((c.z - s.pose.translation.z).abs() < 1e-12, "SE(2) subgoal");
                }
            }
            if skill == SkillKind::Grasp {
                // The goal rests on the table, on another face.
                let goal = p.transform * s.pose;
                let down = |iso: &Isometry3<f64>| iso.rotation.inverse() * -Vector3::z();
                assert!(down(&goal).dot(&down(&s.pose)) < 0.1);
                let lowest = shared_types::ObjectShape::Cuboid { dims: s.dims }
                    .hull_vertices()
                    .iter()
                    .map(|v| (goal * v).z)
                    .fold(f64::INFINITY, f64::min);
                assert!(lowest.abs() < 1e-9, "grasp goal floats at {lowest}");
            }
        }
        assert!(drawn > 20, "{skill:?}: only {drawn} draws");
    }
}

#[test]
fn random_subsets_are_seeded_ordered_and_without_repeats() {
    let v: Vec<u32> = (0..1000).collect();
    let a = random_subset(&v, 100, 5);
    assert_eq!(a.len(), 100);
    assert!(a.windows(2).all(|w| w[0] < w[1]), "in order, no repeats");
    assert_eq!(a, random_subset(&v, 100, 5));
    assert_ne!(a, random_subset(&v, 100, 6));
    assert_eq!(random_subset(&v, 2000, 5), v);
}

#[test]
fn palm_contacts_on_a_mug_lie_on_its_true_surface_never_over_its_opening() {
    let config = Config::default_config();
    let model = robot::RobotModel::bundled().unwrap();
    let sampler = PrivilegedSampler::new(&model, PrivilegedOptions::default()).unwrap();
    let objects = shapes::source::ObjectSource::Families(vec![shapes::Family::Mug]);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let (mut drawn, mut off_surface) = (0, 0);
    for skill in [SkillKind::PullRight, SkillKind::PushRight, SkillKind::Grasp] {
        for _ in 0..60 {
            let region = config.regions.start(skill);
            let Some(s) =
                StartState::sample_of(&objects, &region, Split::Test, &config.object, &mut rng)
            else {
                continue;
            };
            let distance = shapes::meshes::distance_to_surface(&s.shape).unwrap();
            match sampler.sample(skill, &s.shape, &s.pose, &mut rng) {
                Ok(p) => {
                    drawn += 1;
                    for palm in [p.palm_right, p.palm_left].into_iter().flatten() {
                        let tip = s.pose.inverse() * Point3::from(palm.translation.vector);
                        let d = distance(&tip);
                        assert!(d <= 0.002, "{skill:?}: palm {d} m off the mug's surface");
                    }
                }
                Err(e) => off_surface += usize::from(e.code() == "sample_off_surface"),
            }
        }
    }
    assert!(drawn > 30, "only {drawn} draws");
    // An upright mug's top facet is mostly its opening: some pulls find no rim to press.
    assert!(off_surface > 0, "no draw was refused over the opening");
}
