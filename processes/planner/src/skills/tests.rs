//! Hand-built feasible and infeasible instances of every skill.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use shared_types::messages::SkillKind;

use super::palm_from_axes as palm;
use super::transform_about as about;
use super::*;
use robot::{Arm, Joints};

fn planner() -> MotionPlanner {
    MotionPlanner::from_config(&shared_types::config::Config::default_config()).unwrap()
}

fn cuboid(dims: [f64; 3], pos: [f64; 3]) -> ObjectGeometry {
    ObjectGeometry::from_shape(
        &shared_types::ObjectShape::Cuboid { dims },
        Isometry3::translation(pos[0], pos[1], pos[2]),
    )
    .unwrap()
}

fn check_plan(mp: &MotionPlanner, plan: &SkillPlan, arm: Arm, palm_goal: &Isometry3<f64>) {
    let w = &plan.waypoints;
    assert!(w.windows(2).all(|p| p[1].t_s > p[0].t_s), "times increase");
    assert!(
        w.iter().any(|p| p.expects_contact()),
        "some waypoints hold contact"
    );
    // The last contact waypoint puts the palm at its goal.
    let last = w.iter().rev().find(|p| p.expects_contact()).unwrap();
    let q = Joints::from_column_slice(if arm == Arm::Right {
        &last.q_right
    } else {
        &last.q_left
    });
    let tip = mp.model().arm(arm).fk(&q);
    assert!(
        (tip.translation.vector - palm_goal.translation.vector).norm() < 1e-3,
        "palm reaches its goal"
    );
    let end = w.last().unwrap();
    assert!(
        (Joints::from_column_slice(&end.q_right) - mp.home().0).norm() < 1e-9,
        "ends at home"
    );
}

#[test]
fn pull_feasible_case() {
    let mp = planner();
    let obj = cuboid([0.08, 0.06, 0.05], [0.4, -0.15, 0.025]);
    let p = palm(
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 0.0],
        [0.4, -0.15, 0.05],
    );
    let t = about(
        [0.4, -0.15, 0.025],
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.3),
        [0.33, -0.1, 0.025],
    );
    let params = SkillParams {
        skill: SkillKind::PullRight,
        palm_right: Some(p),
        palm_left: None,
        transform: t,
    };
    let plan = mp
        .plan(&params, &obj, None, 0)
        .unwrap_or_else(|e| panic!("pull should be feasible: {e}"));
    let pressed = Translation3::new(0.0, 0.0, -mp.skills().press_m) * p;
    check_plan(&mp, &plan, Arm::Right, &(t * pressed));
}

#[test]
fn pull_infeasible_cases_name_their_reason() {
    let mp = planner();
    let obj = cuboid([0.08, 0.06, 0.05], [0.4, -0.15, 0.025]);
    let down = |pos: [f64; 3]| palm([0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0], pos);
    let ident = Isometry3::translation(-0.05, 0.0, 0.0);
    let case = |p: Isometry3<f64>, t: Isometry3<f64>, o: &ObjectGeometry| {
        mp.plan(
            &SkillParams {
                skill: SkillKind::PullRight,
                palm_right: Some(p),
                palm_left: None,
                transform: t,
            },
            o,
            None,
            0,
        )
        .unwrap_err()
    };
    assert_eq!(
        case(down([0.4, -0.15, 0.002]), ident, &obj).code(),
        "palm_table"
    );
    let far = cuboid([0.08, 0.06, 0.05], [0.9, -0.5, 0.025]);
    let e = case(down([0.9, -0.5, 0.05]), ident, &far);
    assert!(
        matches!(e.code(), "ik" | "joint_limit"),
        "out of reach: {e}"
    );
    let tilt = about(
        [0.4, -0.15, 0.025],
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.6),
        [0.4, -0.15, 0.025],
    );
    assert_eq!(case(down([0.4, -0.15, 0.05]), tilt, &obj).code(), "not_se2");
    let e = mp
        .plan(
            &SkillParams {
                skill: SkillKind::PullRight,
                palm_right: None,
                palm_left: None,
                transform: ident,
            },
            &obj,
            None,
            0,
        )
        .unwrap_err();
    assert_eq!(e.code(), "bad_params");
}

#[test]
fn push_feasible_and_infeasible() {
    let mp = planner();
    let obj = cuboid([0.06, 0.06, 0.1], [0.33, -0.2, 0.05]);
    // Right palm on the object's −x face (normal −x), fingers down.
    let p = palm(
        [0.0, -1.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 0.0, -1.0],
        [0.30, -0.2, 0.06],
    );
    let t = about(
        [0.33, -0.2, 0.05],
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.2),
        [0.43, -0.17, 0.05],
    );
    let params = SkillParams {
        skill: SkillKind::PushRight,
        palm_right: Some(p),
        palm_left: None,
        transform: t,
    };
    let plan = mp
        .plan(&params, &obj, None, 0)
        .unwrap_or_else(|e| panic!("push should be feasible: {e}"));
    let pressed = Translation3::new(mp.skills().press_m, 0.0, 0.0) * p;
    check_plan(&mp, &plan, Arm::Right, &(t * pressed));
    // A palm whose lower edge is in the table.
    let low = palm(
        [0.0, -1.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 0.0, -1.0],
        [0.30, -0.2, 0.02],
    );
    let e = mp
        .plan(
            &SkillParams {
                skill: SkillKind::PushRight,
                palm_right: Some(low),
                palm_left: None,
                transform: t,
            },
            &obj,
            None,
            0,
        )
        .unwrap_err();
    assert_eq!(e.code(), "palm_table", "{e}");
}

/// Grasp palms on the ±y faces of an 8 cm box centred at (0.4, 0, 0.06), fingers pointing
/// forward (+x).
/// Issue 14 (found by the `planner_skills` fuzz target): a candidate whose subgoal (or palm)
/// lay 1e30 m away made a palm path of 1 cm steps across it: the allocation overflowed and the
/// planner panicked (1e6 m would have asked for 1e8 waypoints).
#[test]
fn a_subgoal_or_palm_beyond_any_reach_is_refused_before_a_path_is_made() {
    let mp = planner();
    let obj = cuboid([0.08, 0.06, 0.05], [0.4, -0.15, 0.025]);
    let p = palm(
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 0.0],
        [0.4, -0.15, 0.05],
    );
    let far = Isometry3::translation(1e30, 0.0, 0.0);
    let (right, left) = side_palms();
    for params in [
        SkillParams {
            skill: SkillKind::PullRight,
            palm_right: Some(p),
            palm_left: None,
            transform: far,
        },
        SkillParams {
            skill: SkillKind::PushRight,
            palm_right: Some(far * p),
            palm_left: None,
            transform: Isometry3::identity(),
        },
        SkillParams {
            skill: SkillKind::Grasp,
            palm_right: Some(right),
            palm_left: Some(left),
            transform: far,
        },
    ] {
        let e = mp.plan(&params, &obj, None, 0).unwrap_err();
        assert_eq!(e.code(), "bad_params", "{:?}: {e}", params.skill);
        assert!(e.to_string().contains("beyond 10 m"), "{e}");
    }
}

fn side_palms() -> (Isometry3<f64>, Isometry3<f64>) {
    let right = palm(
        [0.0, 0.0, 1.0],
        [0.0, -1.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.4, -0.04, 0.06],
    );
    let left = palm(
        [0.0, 0.0, -1.0],
        [0.0, 1.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.4, 0.04, 0.06],
    );
    (right, left)
}

#[test]
fn grasp_feasible_and_outside_its_region() {
    let mp = planner();
    let c = [0.4, 0.0, 0.06];
    let obj = cuboid([0.08, 0.08, 0.12], c);
    let (right, left) = side_palms();
    // Tip the box forward onto its side: 90° about the grasp axis (world y).
    let t = about(
        c,
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2),
        [0.4, 0.0, 0.04],
    );
    let params = SkillParams {
        skill: SkillKind::Grasp,
        palm_right: Some(right),
        palm_left: Some(left),
        transform: t,
    };
    let plan = mp
        .plan(&params, &obj, None, 0)
        .unwrap_or_else(|e| panic!("grasp should be feasible: {e}"));
    let squeezed = Translation3::new(0.0, mp.skills().squeeze_m / 2.0, 0.0) * right;
    check_plan(&mp, &plan, Arm::Right, &(t * squeezed));
    let c_goal = t * Point3::from(c);
    assert!((c_goal.z - 0.04).abs() < 1e-9);

    let away = cuboid([0.08, 0.08, 0.12], [0.25, 0.0, 0.06]);
    let shift = Isometry3::translation(-0.15, 0.0, 0.0);
    let params = SkillParams {
        skill: SkillKind::Grasp,
        palm_right: Some(shift * right),
        palm_left: Some(shift * left),
        transform: t,
    };
    assert_eq!(
        mp.plan(&params, &away, None, 0).unwrap_err().code(),
        "precondition"
    );
}

#[test]
fn a_grasp_begun_before_its_subgoal_is_known_ends_as_the_whole_plan() {
    let mp = planner();
    let c = [0.4, 0.0, 0.06];
    let obj = cuboid([0.08, 0.08, 0.12], c);
    let (right, left) = side_palms();
    let tip = |angle: f64, z: f64| {
        about(
            c,
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), angle),
            [0.4, 0.0, z],
        )
    };
    let whole = |r: Isometry3<f64>, l: Isometry3<f64>, t: Isometry3<f64>| {
        let params = SkillParams {
            skill: SkillKind::Grasp,
            palm_right: Some(r),
            palm_left: Some(l),
            transform: t,
        };
        mp.plan(&params, &obj, None, 3)
    };
    // Feasible: the same trajectory either way.
    let t = tip(std::f64::consts::FRAC_PI_2, 0.04);
    let begun = mp.begin_grasp(&right, &left, &obj, None, 3).unwrap();
    let split = mp.finish_grasp(begun.clone(), t, &obj).unwrap();
    assert_eq!(split.waypoints, whole(right, left, t).unwrap().waypoints);
    // A subgoal that puts the palms into the table: the same verdict either way.
    let buried = tip(std::f64::consts::FRAC_PI_2, -0.05);
    let e = mp.finish_grasp(begun, buried, &obj).unwrap_err();
    assert_eq!(e, whole(right, left, buried).unwrap_err());
    assert_eq!(e.code(), "palm_table");
    // Palms that start in the table fail before any subgoal is known, as the whole plan does.
    let sunk = Isometry3::translation(0.0, 0.0, -0.07);
    let e = mp
        .begin_grasp(&(sunk * right), &(sunk * left), &obj, None, 3)
        .unwrap_err();
    assert_eq!(e, whole(sunk * right, sunk * left, t).unwrap_err());
    assert_eq!(e.code(), "palm_table");
}

/// `--set skills.lift_m=…` reaches the planner: the same grasp lifts the palms to a different
/// height (and a grasp precondition set by `regions.grasp_x_m` moves with it).
#[test]
fn configured_skills_and_regions_change_what_the_planner_does() {
    use shared_types::config::Config;
    let c = [0.4, 0.0, 0.06];
    let obj = cuboid([0.08, 0.08, 0.12], c);
    let (right, left) = side_palms();
    let params = SkillParams {
        skill: SkillKind::Grasp,
        palm_right: Some(right),
        palm_left: Some(left),
        transform: about(
            c,
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2),
            [0.4, 0.0, 0.04],
        ),
    };
    let highest_tip = |overrides: &[&str]| {
        let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
        let config = Config::load(None, &overrides).unwrap();
        let mp = MotionPlanner::from_config(&config).unwrap();
        mp.plan(&params, &obj, None, 0).map(|plan| {
            // While the palms hold the object (the lift's height), not the way there.
            plan.waypoints
                .iter()
                .filter(|w| w.expects_contact())
                .map(|w| {
                    let q = Joints::from_column_slice(&w.q_right);
                    mp.model().right.fk(&q).translation.z
                })
                .fold(f64::NEG_INFINITY, f64::max)
        })
    };
    let default = highest_tip(&[]).unwrap();
    let lower = highest_tip(&["skills.lift_m=0.04", "skills.depart_m=0.04"]).unwrap();
    assert!(default - lower > 0.02, "{default} vs {lower}");
    let region = highest_tip(&["regions.grasp_x_m=[0.45, 0.5]"]).unwrap_err();
    assert_eq!(region.code(), "precondition");
}

#[test]
fn a_wrapping_joint_turned_a_full_turn_keeps_the_palm_pose_and_is_tried_once() {
    use super::wrist::WristTurns;
    let model = robot::RobotModel::bundled().unwrap();
    let chain = &model.right;
    let limit = |joint| Infeasible::JointLimit {
        arm: Arm::Right,
        waypoint: 7,
        joint,
    };
    // Only the two joints whose range exceeds a turn are retried, each once.
    assert!(WristTurns::default().retry_after(&limit(5)).is_none());
    assert!(
        WristTurns::default()
            .retry_after(&Infeasible::Ik {
                arm: Arm::Right,
                waypoint: 3
            })
            .is_none()
    );
    let once = WristTurns::default().retry_after(&limit(6)).unwrap();
    assert!(once.retry_after(&limit(6)).is_none());
    let twice = once.retry_after(&limit(4)).unwrap();
    // A configuration with j6 near its upper limit has its twin a turn below, same palm pose.
    let mut q = Joints::from_column_slice(&[0.3, -1.0, 0.5, -0.4, 0.2, 0.6, 3.5]);
    let turned = once.apply(chain, Arm::Right, q).unwrap();
    assert!((turned[6] - (3.5 - 2.0 * std::f64::consts::PI)).abs() < 1e-12);
    let (a, b) = (chain.fk(&q), chain.fk(&turned));
    assert!((a.translation.vector - b.translation.vector).norm() < 1e-9);
    assert!(a.rotation.angle_to(&b.rotation) < 1e-9);
    // The left arm's bits leave the right arm alone; a twin out of range is a joint limit.
    assert_eq!(
        WristTurns::default()
            .retry_after(&Infeasible::JointLimit {
                arm: Arm::Left,
                waypoint: 0,
                joint: 6
            })
            .unwrap()
            .apply(chain, Arm::Right, q)
            .unwrap(),
        q
    );
    q[4] = 0.0;
    assert!(matches!(
        twice.apply(chain, Arm::Right, q),
        Err(Infeasible::JointLimit { joint: 4, .. })
    ));
}

#[test]
fn pushes_off_centre_off_the_table_or_tipping_and_tipping_pulls_are_infeasible() {
    let mp = planner();
    let push = |obj: &ObjectGeometry, at: [f64; 3], to: [f64; 3]| {
        // Right palm on the −x face, fingers down, pushing along +x.
        let p = palm([0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0], at);
        let c = obj.centroid();
        let t = about([c.x, c.y, c.z], UnitQuaternion::identity(), to);
        mp.plan(
            &SkillParams {
                skill: SkillKind::PushRight,
                palm_right: Some(p),
                palm_left: None,
                transform: t,
            },
            obj,
            None,
            0,
        )
    };
    let obj = cuboid([0.06, 0.10, 0.1], [0.30, -0.2, 0.05]);
    assert!(push(&obj, [0.27, -0.2, 0.06], [0.38, -0.2, 0.05]).is_ok());
    // 3 cm off the centre line of a 10 cm wide face: the box would turn away from the palm.
    let e = push(&obj, [0.27, -0.23, 0.06], [0.38, -0.2, 0.05]).unwrap_err();
    assert_eq!(e.code(), "push_off_centre", "{e}");
    // Pushed over the table's far edge (x = 1.0 m).
    let far = cuboid([0.06, 0.10, 0.1], [0.90, -0.2, 0.05]);
    let e = push(&far, [0.87, -0.2, 0.06], [0.99, -0.2, 0.05]).unwrap_err();
    assert_eq!(e.code(), "off_table", "{e}");
    // A 3 cm deep, 14 cm tall box pushed near its top: friction 0.2 × 0.12 m beats 1.5 cm.
    let tall = cuboid([0.03, 0.10, 0.14], [0.30, -0.2, 0.07]);
    let e = push(&tall, [0.285, -0.2, 0.12], [0.38, -0.2, 0.07]).unwrap_err();
    assert_eq!(e.code(), "tips", "{e}");
    // Pulled along its 3 cm depth by a palm on its 14 cm high top, the same box tips; along
    // its 10 cm width it slides.
    let pull = |to: [f64; 3]| {
        let p = palm(
            [1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.0, -1.0, 0.0],
            [0.30, -0.2, 0.14],
        );
        mp.plan(
            &SkillParams {
                skill: SkillKind::PullRight,
                palm_right: Some(p),
                palm_left: None,
                transform: about([0.30, -0.2, 0.07], UnitQuaternion::identity(), to),
            },
            &tall,
            None,
            0,
        )
    };
    let e = pull([0.40, -0.2, 0.07]).unwrap_err();
    assert_eq!(e.code(), "tips", "{e}");
    let slid = pull([0.30, -0.1, 0.07]);
    assert!(
        slid.as_ref().map_or_else(|e| e.code() != "tips", |_| true),
        "{slid:?}"
    );
}

#[test]
fn a_cylinder_lying_on_its_side_rolls_when_pushed_across_its_axis_and_slides_along_it() {
    let mp = planner();
    let (radius, length) = (0.035, 0.12);
    let lying = |axis: Vector3<f64>| {
        let r = UnitQuaternion::rotation_between(&Vector3::z(), &axis).unwrap();
        ObjectGeometry::from_shape(
            &shared_types::ObjectShape::Cylinder {
                radius,
                height: length,
            },
            Isometry3::from_parts(Translation3::new(0.30, -0.2, radius), r),
        )
        .unwrap()
    };
    let push = |obj: &ObjectGeometry, at: [f64; 3]| {
        // Right palm facing −x, fingers down, pushing 8 cm along +x.
        let p = palm([0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0], at);
        let c = obj.centroid();
        let t = about(
            [c.x, c.y, c.z],
            UnitQuaternion::identity(),
            [0.38, -0.2, c.z],
        );
        mp.plan(
            &SkillParams {
                skill: SkillKind::PushRight,
                palm_right: Some(p),
                palm_left: None,
                transform: t,
            },
            obj,
            None,
            0,
        )
    };
    // Axis along y: the push runs across the line it stands on, at its axis or above.
    let across = lying(Vector3::y());
    for h in [0.5, 0.75] {
        let e = push(&across, [0.30 - radius, -0.2, 2.0 * radius * h]).unwrap_err();
        assert_eq!(e.code(), "tips", "at {h} of its height: {e}");
    }
    // Axis along x: the palm on its cap pushes along the line, which the support reaches along.
    let along = lying(Vector3::x());
    let slid = push(&along, [0.30 - length / 2.0, -0.2, radius]);
    assert!(
        slid.as_ref().map_or_else(|e| e.code() != "tips", |_| true),
        "{:?}",
        slid.err()
    );
    // A palm on top, a few millimetres off the axis, pulling along it: it rolls.
    let p = palm(
        [1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, -1.0, 0.0],
        [0.30, -0.197, 2.0 * radius],
    );
    let pulled = mp.plan(
        &SkillParams {
            skill: SkillKind::PullRight,
            palm_right: Some(p),
            palm_left: None,
            transform: about(
                [0.30, -0.2, radius],
                UnitQuaternion::identity(),
                [0.38, -0.2, radius],
            ),
        },
        &along,
        None,
        0,
    );
    assert_eq!(pulled.err().map(|e| e.code()), Some("tips"));
}

#[test]
fn a_grasp_subgoal_that_stands_the_object_on_an_edge_is_infeasible() {
    let mp = planner();
    let c = [0.4, 0.0, 0.06];
    let obj = cuboid([0.08, 0.08, 0.12], c);
    let (right, left) = side_palms();
    let grasp = |angle: f64| SkillParams {
        skill: SkillKind::Grasp,
        palm_right: Some(right),
        palm_left: Some(left),
        transform: about(
            c,
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), angle),
            [0.4, 0.0, 0.06],
        ),
    };
    // A 45° turn about the grasp axis leaves the box on an edge.
    let e = mp
        .plan(&grasp(std::f64::consts::FRAC_PI_4), &obj, None, 0)
        .unwrap_err();
    assert_eq!(e.code(), "unstable_goal", "{e}");
    // A quarter turn puts it on a face: not refused for stability (whatever else it meets).
    let quarter = mp.plan(&grasp(std::f64::consts::FRAC_PI_2), &obj, None, 0);
    assert!(
        quarter
            .as_ref()
            .map_or_else(|e| e.code() != "unstable_goal", |_| true),
        "{quarter:?}"
    );
}

#[test]
fn a_grasp_subgoal_that_stands_a_capsule_on_its_round_end_is_infeasible() {
    let mp = planner();
    // A capsule of 4 cm radius and a 10 cm straight part, polygonised every 15°, standing on its
    // pole: the ring 15° up stands 1.4 mm above the pole, inside the few millimetres a cloud's
    // support allows, but a round end rests on one point.
    let (radius, half) = (0.04, 0.05);
    let mut vertices = vec![[0.0, 0.0, -half - radius], [0.0, 0.0, half + radius]];
    for ring in 1..12 {
        let polar = (ring as f64 * 15.0).to_radians();
        let z = -radius * polar.cos();
        let shift = if ring < 6 { -half } else { half };
        for k in 0..12 {
            let a = (k as f64 * 30.0).to_radians();
            let (x, y) = (
                radius * polar.sin() * a.cos(),
                radius * polar.sin() * a.sin(),
            );
            vertices.push([x, y, z + shift]);
            if ring == 6 {
                vertices.push([x, y, z - half]);
            }
        }
    }
    let shape = shared_types::ObjectShape::ConvexMesh { vertices };
    let c = [0.4, 0.0, half + radius];
    let capsule =
        ObjectGeometry::from_shape(&shape, Isometry3::translation(c[0], c[1], c[2])).unwrap();
    let (right, left) = side_palms();
    let params = SkillParams {
        skill: SkillKind::Grasp,
        palm_right: Some(right),
        palm_left: Some(left),
        transform: about(c, UnitQuaternion::identity(), c),
    };
    let e = mp.plan(&params, &capsule, None, 0).unwrap_err();
    assert_eq!(e.code(), "unstable_goal", "{e}");
}
