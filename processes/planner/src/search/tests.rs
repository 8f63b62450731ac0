//! The search on hand-built clouds and candidates.

use super::*;

use crate::skills::{SkillCandidate, palm_from_axes, transform_about};
use rand::SeedableRng;
use shared_types::config::Config;

fn planner() -> MotionPlanner {
    MotionPlanner::from_config(&Config::default_config()).unwrap()
}

/// Surface points of an axis-aligned box resting on the table at (x, y).
fn box_cloud(x: f64, y: f64, d: [f64; 3]) -> Vec<Point3<f64>> {
    let mut pts = Vec::new();
    let n = 5;
    for i in 0..=n {
        for j in 0..=n {
            let u = i as f64 / n as f64 - 0.5;
            let v = j as f64 / n as f64 - 0.5;
            for s in [-0.5, 0.5] {
                pts.push(Point3::new(s * d[0], u * d[1], v * d[2]));
                pts.push(Point3::new(u * d[0], s * d[1], v * d[2]));
                pts.push(Point3::new(u * d[0], v * d[1], s * d[2]));
            }
        }
    }
    pts.iter()
        .map(|p| Point3::new(p.x + x, p.y + y, p.z + d[2] / 2.0))
        .collect()
}

fn tolerance() -> GoalTolerance {
    GoalTolerance {
        pos_m: 0.02,
        ori_rad: 15f64.to_radians(),
    }
}

fn top_palm(c: Point3<f64>, h: f64) -> Isometry3<f64> {
    // Palm on the top face: normal up, fingers along +x.
    palm_from_axes(
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 0.0],
        [c.x, c.y, h],
    )
}

#[test]
fn one_step_pull_reaches_the_goal_with_the_transformation_to_go() {
    let planner = planner();
    let d = [0.06, 0.08, 0.05];
    let cloud = box_cloud(0.4, -0.15, d);
    let c = centroid(&cloud);
    let goal = transform_about(
        [c.x, c.y, c.z],
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.3),
        [c.x + 0.05, c.y + 0.03, c.z],
    );
    let mut search =
        Search::new(&planner, &[SkillKind::PullRight], cloud, goal, tolerance()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let job = search.next_job(&mut rng).unwrap();
    assert_eq!(job.step, 0);
    let to_go = job.transform_to_go.unwrap();
    assert!((to_go.translation.vector - goal.translation.vector).norm() < 1e-9);
    let candidate = SkillCandidate {
        skill: SkillKind::PullRight,
        palm_right: Some(top_palm(c, d[2])),
        palm_left: None,
        transform: None,
        mask: vec![],
    };
    let e = search.evaluate(&job, &candidate);
    assert!(matches!(e, Evaluation::Goal(_)), "{e:?}");
    let plan = search.solution().unwrap();
    assert_eq!(plan.len(), 1);
    let (pos, ori) = search.solution_error().unwrap();
    assert!(pos < 1e-9 && ori < 1e-9);
    let wps = concatenate(&plan, 0.1);
    assert!(wps.windows(2).all(|w| w[1].t_s > w[0].t_s));
    assert!(search.next_job(&mut rng).is_none(), "done");
}

#[test]
fn infeasible_candidates_are_rejected_with_their_reason_and_grow_nothing() {
    let planner = planner();
    let d = [0.06, 0.08, 0.05];
    let cloud = box_cloud(0.4, -0.15, d);
    let c = centroid(&cloud);
    let mut search = Search::new(
        &planner,
        &[SkillKind::PullRight, SkillKind::Grasp],
        cloud,
        Isometry3::identity(),
        tolerance(),
    )
    .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let job = search.next_job(&mut rng).unwrap();
    assert_eq!(job.step, 0);
    assert!(job.transform_to_go.is_none(), "not the last step");
    // Palm inside the table.
    let bad = SkillCandidate {
        skill: SkillKind::PullRight,
        palm_right: Some(top_palm(c, -0.05)),
        palm_left: None,
        transform: Some(Isometry3::translation(0.02, 0.0, 0.0)),
        mask: vec![],
    };
    let e = search.evaluate(&job, &bad);
    assert!(matches!(e, Evaluation::Rejected(_)), "{e:?}");
    assert_eq!(search.nodes(), 1);
    // A mask-only candidate needs registration first.
    let masked = SkillCandidate {
        skill: SkillKind::PullRight,
        palm_right: Some(top_palm(c, d[2])),
        palm_left: None,
        transform: None,
        mask: vec![true; 3],
    };
    assert!(matches!(
        search.evaluate(&job, &masked),
        Evaluation::NeedsRegistration(_)
    ));
    // A feasible pull that leaves the object outside the grasp region grows nothing.
    let short = SkillCandidate {
        transform: Some(Isometry3::translation(0.03, 0.02, 0.0)),
        mask: vec![],
        ..masked
    };
    assert_eq!(
        search.evaluate(&job, &short),
        Evaluation::Rejected("next_precondition")
    );
    // A good pull into the grasp region becomes a child in the grasp buffer.
    let good = SkillCandidate {
        transform: Some(Isometry3::translation(0.0, 0.1, 0.0)),
        ..short
    };
    assert!(matches!(search.evaluate(&job, &good), Evaluation::Child(1)));
    assert_eq!(search.samples(), 4);
}

#[test]
fn a_masked_grasp_is_checked_up_to_its_squeeze_before_it_is_registered() {
    let planner = planner();
    let d = [0.08, 0.08, 0.12];
    let cloud = box_cloud(0.4, 0.0, d);
    let n = cloud.len();
    let mut search = Search::new(
        &planner,
        &[SkillKind::Grasp, SkillKind::PullRight],
        cloud,
        Isometry3::identity(),
        tolerance(),
    )
    .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let job = search.next_job(&mut rng).unwrap();
    assert!(job.transform_to_go.is_none());
    // Palms on the ±y faces, fingers forward (+x).
    let right = palm_from_axes(
        [0.0, 0.0, 1.0],
        [0.0, -1.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.4, -0.04, 0.06],
    );
    let left = palm_from_axes(
        [0.0, 0.0, -1.0],
        [0.0, 1.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.4, 0.04, 0.06],
    );
    let mut mask = vec![false; n];
    mask[..10].fill(true);
    // Palms sunk into the table fail before any registration.
    let sunk = Isometry3::translation(0.0, 0.0, -0.07);
    let low = SkillCandidate {
        skill: SkillKind::Grasp,
        palm_right: Some(sunk * right),
        palm_left: Some(sunk * left),
        transform: None,
        mask: mask.clone(),
    };
    assert_eq!(
        search.evaluate(&job, &low),
        Evaluation::Rejected("palm_table")
    );
    // Good palms wait for their subgoal; a failed registration grows nothing.
    let good = SkillCandidate {
        skill: SkillKind::Grasp,
        palm_right: Some(right),
        palm_left: Some(left),
        transform: None,
        mask,
    };
    let Evaluation::NeedsRegistration(pending) = search.evaluate(&job, &good) else {
        panic!("the grasp's start is feasible");
    };
    search.registration_failed(&job);
    assert_eq!(search.rejections()[&(0, "registration_failed")], 1);
    // Registered: tip the box forward onto its side, about the grasp axis.
    let tip = transform_about(
        [0.4, 0.0, 0.06],
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2),
        [0.4, 0.0, 0.04],
    );
    assert_eq!(
        search.evaluate_registered(&job, pending, tip),
        Evaluation::Child(1)
    );
    assert_eq!(search.buffer_sizes(), "1/1");
    assert_eq!(
        search.samples(),
        2,
        "one per candidate: registrations add none"
    );
}

#[test]
fn a_node_whose_sampler_never_finds_a_candidate_stops_being_sampled() {
    let planner = planner();
    let d = [0.06, 0.08, 0.05];
    let cloud = box_cloud(0.4, -0.15, d);
    let c = centroid(&cloud);
    let skeleton = [SkillKind::PullRight, SkillKind::Grasp];
    let mut search = Search::new(
        &planner,
        &skeleton,
        cloud.clone(),
        Isometry3::identity(),
        tolerance(),
    )
    .unwrap()
    .with_barren_after(2);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let job = search.next_job(&mut rng).unwrap();
    search.sampler_answered(0);
    let pull = SkillCandidate {
        skill: SkillKind::PullRight,
        palm_right: Some(top_palm(c, d[2])),
        palm_left: None,
        transform: Some(Isometry3::translation(0.0, 0.1, 0.0)),
        mask: vec![],
    };
    assert!(matches!(search.evaluate(&job, &pull), Evaluation::Child(1)));
    // The child's grasp sampler comes back empty twice: it leaves its buffer.
    assert!(!search.sampler_failed(1));
    assert_eq!(search.buffer_sizes(), "1/1");
    assert!(search.sampler_failed(1));
    assert_eq!(search.buffer_sizes(), "1/0");
    assert_eq!(search.barren(), 1);
    for _ in 0..20 {
        assert_eq!(search.next_job(&mut rng).unwrap().node, 0);
    }
    // The root once had candidates: failures never make it barren.
    for _ in 0..5 {
        assert!(!search.sampler_failed(0));
    }
    assert!(!search.exhausted());
    assert_eq!(search.rejections()[&(1, "sampler_failed")], 2);
    assert_eq!(search.rejections()[&(0, "sampler_failed")], 5);
    assert_eq!(search.samples(), 8, "1 pull + 7 failed jobs");

    // A root that never gets a candidate exhausts the search.
    let mut search = Search::new(
        &planner,
        &skeleton,
        cloud,
        Isometry3::identity(),
        tolerance(),
    )
    .unwrap()
    .with_barren_after(3);
    for _ in 0..2 {
        assert!(!search.sampler_failed(0));
        assert!(!search.exhausted());
    }
    assert!(search.sampler_failed(0));
    assert!(search.exhausted());
    assert!(search.next_job(&mut rng).is_none());
}

#[test]
fn se2_projection_keeps_yaw_and_centroid_motion() {
    let c = Point3::new(0.4, 0.1, 0.03);
    let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.4);
    let tilt = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.05);
    let t = transform_about([c.x, c.y, c.z], yaw * tilt, [0.45, 0.0, 0.035]);
    let p = project_se2(&t, &c);
    let moved = p * c;
    assert!((moved - Point3::new(0.45, 0.0, 0.03)).norm() < 1e-9);
    assert!(p.rotation.angle_to(&yaw) < 1e-9);
}

/// What a batch left in the search: every evaluation, the tree (each node's total transform and
/// the step that made it), the buffers, the counts.
type BatchOutcome = (Vec<Evaluation>, Vec<String>, String, String, u64);

fn outcome(search: &Search, evaluations: Vec<Evaluation>) -> BatchOutcome {
    let tree = search
        .nodes
        .iter()
        .map(|n| format!("{:?} {:?} {:?}", n.parent, n.total, n.via))
        .collect();
    (
        evaluations,
        tree,
        search.buffer_sizes(),
        format!("{:?}", search.rejections()),
        search.samples(),
    )
}

/// A fixed job's candidates checked on 1, 2 and 4 threads grow the same children in the same
/// order and count the same rejections: the checks run in parallel, the tree grows in order.
#[test]
fn a_job_checked_on_any_number_of_threads_grows_the_same_children_in_the_same_order() {
    let planner = planner();
    let d = [0.06, 0.08, 0.05];
    let cloud = box_cloud(0.4, -0.15, d);
    let c = centroid(&cloud);
    let pull = |palm: Isometry3<f64>, t: Option<Isometry3<f64>>, mask: Vec<bool>| {
        Ok(SkillCandidate {
            skill: SkillKind::PullRight,
            palm_right: Some(palm),
            palm_left: None,
            transform: t,
            mask,
        })
    };
    let mut candidates = Vec::new();
    for dy in [0.08, 0.1, 0.12, 0.14] {
        for dx in [-0.02, 0.0, 0.02] {
            let t = Isometry3::translation(dx, dy, 0.0);
            candidates.push(pull(top_palm(c, d[2]), Some(t), vec![]));
        }
    }
    let tilted = Isometry3::rotation(Vector3::x() * 0.5);
    candidates.insert(
        2,
        pull(
            top_palm(c, -0.05),
            Some(Isometry3::translation(0.0, 0.1, 0.0)),
            vec![],
        ),
    );
    candidates.insert(5, pull(top_palm(c, d[2]), Some(tilted), vec![]));
    candidates.insert(7, Err("bad_candidate"));
    candidates.insert(9, pull(top_palm(c, d[2]), None, vec![true; 3]));
    candidates.push(pull(top_palm(c, d[2]), None, vec![]));

    let run = |threads: usize| {
        let pool = CheckPool::new(threads).unwrap();
        assert_eq!(pool.threads(), threads);
        let mut search = Search::new(
            &planner,
            &[SkillKind::PullRight, SkillKind::Grasp],
            cloud.clone(),
            Isometry3::identity(),
            tolerance(),
        )
        .unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let job = search.next_job(&mut rng).unwrap();
        let mut evaluations = search.evaluate_batch(&pool, &job, &candidates, || true);
        // The masked candidate's subgoal comes back registered, twice over (one fails later).
        let registered: Vec<Registered> = evaluations
            .iter()
            .filter_map(|e| match e {
                Evaluation::NeedsRegistration(p) => Some(p.clone()),
                _ => None,
            })
            .flat_map(|p| {
                [
                    (
                        job.clone(),
                        p.clone(),
                        Isometry3::translation(0.0, 0.11, 0.0),
                    ),
                    (job.clone(), p, Isometry3::translation(0.0, 0.0, 0.05)),
                ]
            })
            .collect();
        assert_eq!(registered.len(), 2);
        evaluations.extend(search.evaluate_registered_batch(&pool, registered, || true));
        outcome(&search, evaluations)
    };
    let one = run(1);
    let (evaluations, _, buffers, rejections, samples) = &one;
    assert_eq!(evaluations.len(), candidates.len() + 2);
    let children = evaluations
        .iter()
        .filter(|e| matches!(e, Evaluation::Child(_)))
        .count();
    assert!(children >= 2, "{evaluations:?}");
    assert_eq!(buffers, &format!("1/{children}"));
    for code in ["palm_table", "not_se2", "bad_candidate", "no_subgoal"] {
        assert!(rejections.contains(code), "{code}: {rejections}");
    }
    assert_eq!(*samples, candidates.len() as u64);
    assert_eq!(run(2), one);
    assert_eq!(run(4), one);
}

/// Issue 21: goals are met modulo the object's symmetry, in the goal test and in the
/// transformation to go.
#[test]
fn a_goal_turned_by_the_objects_symmetry_is_met_and_sampled_towards() {
    let planner = planner();
    // A box standing on a square section: a quarter turn about world z maps it onto itself.
    let d = [0.06, 0.06, 0.1];
    let cloud = box_cloud(0.4, -0.15, d);
    let c = centroid(&cloud);
    let quarter = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2);
    let goal = transform_about([c.x, c.y, c.z], quarter, [c.x + 0.05, c.y, c.z]);
    let shift = Isometry3::translation(0.05, 0.0, 0.0);
    let plain = Search::new(
        &planner,
        &[SkillKind::PullRight],
        cloud.clone(),
        goal,
        tolerance(),
    )
    .unwrap();
    let (_, ori) = plain.goal_error(&shift);
    assert!(
        (ori - std::f64::consts::FRAC_PI_2).abs() < 1e-9,
        "without symmetry: {ori}"
    );

    let square = Symmetry::of_cuboid(&d);
    let symmetric = Search::new(
        &planner,
        &[SkillKind::PullRight],
        cloud.clone(),
        goal,
        tolerance(),
    )
    .unwrap()
    .with_symmetry(square.in_world(&UnitQuaternion::identity()));
    let (pos, ori) = symmetric.goal_error(&shift);
    assert!(
        pos < 1e-9 && ori < 1e-9,
        "a pure shift meets it: {pos} m, {ori} rad"
    );
    // The last step is sampled towards the nearest equivalent goal: a shift, no turn.
    let job = symmetric
        .next_job(&mut ChaCha8Rng::seed_from_u64(1))
        .unwrap();
    let to_go = job.transform_to_go.unwrap();
    assert!(to_go.rotation.angle() < 1e-9, "{to_go}");
    assert!((to_go.translation.vector - Vector3::new(0.05, 0.0, 0.0)).norm() < 1e-9);

    // An oblong box is not at a goal a quarter turn away.
    let oblong = Search::new(&planner, &[SkillKind::PullRight], cloud, goal, tolerance())
        .unwrap()
        .with_symmetry(Symmetry::of_cuboid(&[0.05, 0.08, 0.1]));
    assert!(oblong.goal_error(&shift).1 > 1.0);
}
