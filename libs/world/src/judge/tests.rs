//! Hand-built feasible skills planned by the planner library and executed with physics in the
//! simulator library: the object must reach the subgoal.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use planner::skills::{MotionPlanner, ObjectGeometry, SkillParams};
use shared_types::ObjectShape;
use shared_types::config::Config;
use shared_types::messages::SkillKind;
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
