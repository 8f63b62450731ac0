//! Hand-built feasible skills planned by the planner library and executed with physics in the
//! simulator library: the object must reach the subgoal.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use planner::skills::{MotionPlanner, ObjectGeometry, SkillParams};
use shared_types::ObjectShape;
use shared_types::config::Config;
use shared_types::messages::SkillKind;
use shared_types::symmetry::Symmetry;
use simulator::SimWorld;

use super::*;
use planner::skills::palm_from_axes as palm;
use planner::skills::transform_about as about;

fn run(dims: [f64; 3], c: [f64; 3], params: SkillParams) -> ExecutionOutcome {
    let config = Config::default_config();
    let mp = MotionPlanner::from_config(&config).unwrap();
    let shape = ObjectShape::Cuboid { dims };
    let start = Isometry3::translation(c[0], c[1], c[2]);
    let object = ObjectGeometry::from_shape(&shape, start).unwrap();
    let plan = mp
        .plan(&params, &object, None, 0)
        .unwrap_or_else(|e| panic!("feasible: {e}"));
    let mut world = SimWorld::new(&config).unwrap();
    let settled = world.reset(&shape, &start, 0.3).unwrap().settled;
    let report = world.execute(&plan.waypoints, 0.5).unwrap();
    let out = judge(
        &settled,
        &report,
        &params.transform,
        &[params.skill],
        &Tolerances::default(),
        &Symmetry::of_shape(&shape),
    );
    eprintln!(
        "{:?}: pos {:.4} m, ori {:.4} rad, face {}, steps {:?}, speed {:.3}",
        params.skill,
        out.pos_error_m,
        out.ori_error_rad,
        out.on_intended_face,
        out.steps,
        out.max_speed_mps
    );
    out
}

#[test]
fn planned_pull_reaches_its_subgoal() {
    let c = [0.4, -0.15, 0.025];
    let p = palm(
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 0.0],
        [0.4, -0.15, 0.05],
    );
    let t = about(
        c,
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.3),
        [0.33, -0.1, 0.025],
    );
    let out = run(
        [0.08, 0.06, 0.05],
        c,
        SkillParams {
            skill: SkillKind::PullRight,
            palm_right: Some(p),
            palm_left: None,
            transform: t,
        },
    );
    assert!(out.sane);
    assert!(
        out.pos_error_m < 0.005 && out.ori_error_rad < 3f64.to_radians(),
        "{out:?}"
    );
    assert!(out.sticking && out.on_intended_face);
}

#[test]
fn planned_push_reaches_its_subgoal() {
    let c = [0.33, -0.2, 0.05];
    let p = palm(
        [0.0, -1.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 0.0, -1.0],
        [0.30, -0.2, 0.06],
    );
    let t = about(
        c,
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.2),
        [0.43, -0.17, 0.05],
    );
    let out = run(
        [0.06, 0.06, 0.1],
        c,
        SkillParams {
            skill: SkillKind::PushRight,
            palm_right: Some(p),
            palm_left: None,
            transform: t,
        },
    );
    assert!(out.sane);
    assert!(
        out.pos_error_m < 0.005 && out.ori_error_rad < 3f64.to_radians(),
        "{out:?}"
    );
    assert!(out.sticking && out.on_intended_face, "{out:?}");
}

#[test]
fn planned_grasp_reaches_its_subgoal() {
    let c = [0.4, 0.0, 0.06];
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
    let t = about(
        c,
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2),
        [0.4, 0.0, 0.04],
    );
    let out = run(
        [0.08, 0.08, 0.12],
        c,
        SkillParams {
            skill: SkillKind::Grasp,
            palm_right: Some(right),
            palm_left: Some(left),
            transform: t,
        },
    );
    assert!(out.sane);
    assert!(
        out.pos_error_m < 0.005 && out.ori_error_rad < 3f64.to_radians(),
        "{out:?}"
    );
    assert!(out.sticking && out.on_intended_face);
}

/// Issue 21: a small roll about a cylinder's axis was judged `toppled`; goals are met modulo
/// the shape's symmetry, and a quarter turn of a box counts only when its dims allow it.
#[test]
fn a_rolled_cylinder_is_at_its_goal_and_a_turned_box_only_when_square() {
    let lying = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
    let start = Isometry3::from_parts(nalgebra::Translation3::new(0.4, 0.0, 0.03), lying);
    // Rolled by 40 degrees about its own axis (world y, lying) and pushed 1 cm along x.
    let roll = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 40f64.to_radians());
    let end = Isometry3::from_parts(nalgebra::Translation3::new(0.41, 0.0, 0.03), roll * lying);
    let report = ExecutionReport {
        start_pose: start,
        final_pose: end,
        samples: Vec::new(),
        max_object_speed_mps: 0.05,
        lowest_z_m: 0.0,
    };
    let intended = Isometry3::translation(0.01, 0.0, 0.0);
    let tol = Tolerances::default();
    let (pos_tol, ori_tol) = (0.01, 15f64.to_radians());
    let cylinder = Symmetry::of_shape(&ObjectShape::Cylinder {
        radius: 0.03,
        height: 0.1,
    });
    let out = judge(
        &start,
        &report,
        &intended,
        &[SkillKind::PullRight],
        &tol,
        &cylinder,
    );
    assert!(out.ori_error_rad < 1e-9 && out.on_intended_face, "{out:?}");
    assert_eq!(out.failure(pos_tol, ori_tol), None);
    let none = judge(
        &start,
        &report,
        &intended,
        &[SkillKind::PullRight],
        &tol,
        &Symmetry::none(),
    );
    assert!((none.ori_error_rad - 40f64.to_radians()).abs() < 1e-9);
    assert!(none.failure(pos_tol, ori_tol).is_some());

    // A box standing upright, turned a quarter about the vertical.
    let upright = Isometry3::translation(0.4, 0.0, 0.05);
    let quarter = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2);
    let turned = ExecutionReport {
        final_pose: Isometry3::from_parts(upright.translation, quarter),
        start_pose: upright,
        ..report
    };
    let identity = Isometry3::identity();
    for (dims, at_goal) in [([0.06, 0.06, 0.1], true), ([0.05, 0.08, 0.1], false)] {
        let box_symmetry = Symmetry::of_shape(&ObjectShape::Cuboid { dims });
        let out = judge(
            &upright,
            &turned,
            &identity,
            &[SkillKind::PullRight],
            &tol,
            &box_symmetry,
        );
        assert_eq!(
            out.failure(pos_tol, ori_tol).is_none(),
            at_goal,
            "{dims:?}: {out:?}"
        );
    }
}
