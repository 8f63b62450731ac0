use super::*;
use nalgebra::{Point3, Translation3, UnitQuaternion};

use crate::stable_poses::stable_poses;

fn world() -> SimWorld {
    SimWorld::new(&Config::default_config()).unwrap()
}

/// A stable pose moved to (x, y) on the table.
fn on_table(pose: &Isometry3<f64>, x: f64, y: f64) -> Isometry3<f64> {
    Translation3::new(x, y, 0.0) * pose
}

fn hold(q: (ArmJoints, ArmJoints), duration_s: f64) -> Vec<JointWaypoint> {
    [0.0, duration_s]
        .map(|t_s| JointWaypoint::new(t_s, q.0, q.1, 0))
        .to_vec()
}

#[test]
fn scene_state_lists_table_and_robot() {
    let w = world();
    let (s, _) = w.scene_state();
    assert_eq!(s.n_bodies, 16, "table + body box + 2 × (6 capsules + palm)");
    assert_eq!(s.bodies()[0].body_id, SceneState::TABLE_ID);
    assert_eq!(s.bodies()[0].kind, BodyShapeKind::Cuboid as u32);
    assert!(
        (s.bodies()[0].pose.pos[2] + s.bodies()[0].params[2]).abs() < 1e-12,
        "table top at z = 0"
    );
    for (i, b) in s.bodies()[1..].iter().enumerate() {
        assert_eq!(b.body_id, 2 + i as u32);
        b.pose.validate("body").unwrap();
    }
    let capsules = s
        .bodies()
        .iter()
        .filter(|b| b.kind == BodyShapeKind::Capsule as u32)
        .count();
    assert_eq!(capsules, 12);
    // No object yet: the object fields are untouched, so the state does not validate.
    assert!(s.validate(&[]).is_err());
    let mut w = w;
    w.reset(
        &ObjectShape::Cuboid { dims: [0.05; 3] },
        &Isometry3::translation(0.4, 0.0, 0.025),
        0.0,
    )
    .unwrap();
    let (s, mesh) = w.scene_state();
    s.validate(&mesh).unwrap();
    assert!((s.object_pose.pos[0] - 0.4).abs() < 1e-6);
    // A triangle mesh travels as the scene's payload.
    let octahedron = ObjectShape::octahedron(0.0625);
    w.reset(&octahedron, &Isometry3::translation(0.4, 0.0, 0.07), 0.0)
        .unwrap();
    let (s, mesh) = w.scene_state();
    assert_eq!(mesh.len(), 6 + 8);
    assert_eq!(s.validate(&mesh).unwrap(), octahedron);
}

#[test]
fn stable_poses_stay_put_when_settled() {
    let mut w = world();
    for shape in [
        ObjectShape::Cuboid {
            dims: [0.05, 0.1, 0.15],
        },
        ObjectShape::Cylinder {
            radius: 0.03,
            height: 0.1,
        },
    ] {
        for sp in stable_poses(&shape) {
            let pose = on_table(&sp.pose, 0.4, 0.1);
            let r = w.reset(&shape, &pose, 1.0).unwrap();
            assert!(
                r.moved_m < 1e-3 && r.rotated_rad < 0.01,
                "{shape:?} from {:?}: {r:?}",
                sp.pose
            );
            assert_eq!(w.object_shape(), Some(&shape));
        }
    }
}

#[test]
fn cuboid_balanced_on_an_edge_falls_onto_a_face() {
    let mut w = world();
    let shape = ObjectShape::Cuboid {
        dims: [0.05, 0.1, 0.15],
    };
    let rot = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 30f64.to_radians());
    let lowest = shape
        .hull_vertices()
        .iter()
        .map(|v| (rot * v).z)
        .fold(f64::INFINITY, f64::min);
    let pose = Isometry3::from_parts(Translation3::new(0.4, 0.0, -lowest), rot);
    let r = w.reset(&shape, &pose, 2.0).unwrap();
    let settled = r.settled;
    let best = [
        Vector3::x(),
        Vector3::y(),
        Vector3::z(),
        -Vector3::x(),
        -Vector3::y(),
        -Vector3::z(),
    ]
    .iter()
    .map(|n| (settled.rotation * n).angle(&-Vector3::z()))
    .fold(f64::INFINITY, f64::min);
    assert!(
        best < 2f64.to_radians(),
        "no face down after settling: {best} rad off, {settled:?}"
    );
    assert!(r.rotated_rad > 0.3, "it should have tipped over: {r:?}");
    let lowest_after = shape
        .hull_vertices()
        .iter()
        .map(|v| (settled * v).z)
        .fold(f64::INFINITY, f64::min);
    assert!(
        lowest_after.abs() < 2e-3,
        "rests on the table: {lowest_after}"
    );
}

#[test]
fn holding_at_home_leaves_the_object_alone() {
    let mut w = world();
    let shape = ObjectShape::Cuboid {
        dims: [0.06, 0.08, 0.05],
    };
    let start = stable_poses(&shape)[0].pose;
    w.reset(&shape, &on_table(&start, 0.4, 0.0), 0.5).unwrap();
    let home = w.arm_joints();
    let report = w.execute(&hold(home, 0.5), 0.0).unwrap();
    assert_eq!(report.samples.len(), 125, "0.5 s at dt = 4 ms");
    let (moved, turned) = pose_error(&report.start_pose, &report.final_pose);
    assert!(moved < 1e-3 && turned < 0.01, "{moved} m {turned} rad");
    assert!(
        report
            .samples
            .iter()
            .all(|s| s.force_right_n.abs() < 1e-6 && s.force_left_n.abs() < 1e-6)
    );
    assert!(
        report.max_object_speed_mps < 0.05,
        "{}",
        report.max_object_speed_mps
    );
    let last = report.samples.last().unwrap();
    assert!((last.t_s - 0.5).abs() < 1e-9);
    assert!((last.object_pos[0] - 0.4).abs() < 1e-3);
    assert_eq!(w.arm_joints(), home);
}

#[test]
fn palm_pressing_on_the_object_reports_a_force() {
    let mut w = world();
    let (qr, ql) = w.arm_joints();
    let model = w.link_tree().clone();
    let poses = model.link_poses(&qr, &ql);
    let palm = model.palm_link(Arm::Right);
    let collision = &model.links()[palm].collisions[0];
    let robot::LinkShape::Cuboid { half_extents: h } = collision.shape else {
        panic!("palm is a box")
    };
    // Lowest corner of the right palm box at home.
    let box_pose = poses[palm] * collision.origin;
    let mut corners = Vec::new();
    for sx in [-1.0, 1.0] {
        for sy in [-1.0, 1.0] {
            for sz in [-1.0, 1.0] {
                corners.push(box_pose * Point3::new(sx * h.x, sy * h.y, sz * h.z));
            }
        }
    }
    let low = corners
        .iter()
        .min_by(|a, b| a.z.total_cmp(&b.z))
        .copied()
        .unwrap();
    assert!(low.z > 0.01, "right palm corner at home is at {low:?}");
    // A column whose top sits 2 mm above that corner, centred under it.
    let height = low.z + 0.002;
    let shape = ObjectShape::Cuboid {
        dims: [0.04, 0.04, height],
    };
    w.reset(
        &shape,
        &Isometry3::translation(low.x, low.y, height / 2.0),
        0.0,
    )
    .unwrap();
    let report = w.execute(&hold((qr, ql), 0.3), 0.0).unwrap();
    let max_right = report
        .samples
        .iter()
        .map(|s| s.force_right_n)
        .fold(0.0, f64::max);
    let max_left = report
        .samples
        .iter()
        .map(|s| s.force_left_n)
        .fold(0.0, f64::max);
    assert!(max_right > 0.05, "right palm force {max_right} N");
    assert!(max_left < 1e-6, "left palm force {max_left} N");
}

#[test]
fn a_trajectory_starts_where_the_arms_are_and_ends_where_it_ends() {
    let mut w = world();
    w.reset(
        &ObjectShape::Cuboid { dims: [0.05; 3] },
        &Isometry3::translation(0.45, 0.0, 0.025),
        0.2,
    )
    .unwrap();
    let (q0, ql) = w.arm_joints();
    let mut qr = q0;
    qr[0] += 0.3; // swing the right arm outwards (away from the object at y = 0)
    let mut qr_end = qr;
    qr_end[0] += 0.2;
    let jump = vec![
        JointWaypoint::new(0.0, qr, ql, 0),
        JointWaypoint::new(0.2, qr_end, ql, 1),
    ];
    let e = w.execute(&jump, 0.1).unwrap_err();
    assert!(
        matches!(e, SimError::UnsafeMotion { index: 0, .. }) && e.to_string().contains("starts"),
        "{e}"
    );
    assert_eq!(
        w.arm_joints(),
        (q0, ql),
        "a refused trajectory moves nothing"
    );
    let traj = vec![
        JointWaypoint::new(0.0, q0, ql, 0),
        JointWaypoint::new(0.1, qr, ql, 0),
        JointWaypoint::new(0.2, qr_end, ql, 1).expecting_contact(true),
    ];
    let r = w.execute(&traj, 0.1).unwrap();
    assert_eq!(w.arm_joints(), (qr_end, ql));
    assert_eq!(r.samples.len(), 75);
    assert_eq!(r.samples[0].step, 0);
    assert_eq!(r.samples.last().unwrap().step, 1);
    assert!(r.samples.last().unwrap().expects_contact());
    // The scene reports the arm where it ended.
    let (s, _) = w.scene_state();
    let model = w.link_tree();
    let palm = model.palm_link(Arm::Right);
    let expected = model.link_poses(&qr_end, &ql)[palm] * model.links()[palm].collisions[0].origin;
    let found = s
        .bodies()
        .iter()
        .any(|b| pose_error(&b.pose.to_isometry(), &expected).0 < 1e-9);
    assert!(found, "the right palm box is reported at its final pose");
}

#[test]
fn bad_requests_are_errors_not_panics() {
    let mut w = world();
    let home = w.arm_joints();
    assert!(matches!(
        w.execute(&hold(home, 0.1), 0.0),
        Err(SimError::NoObject)
    ));
    w.reset(
        &ObjectShape::Cuboid { dims: [0.05; 3] },
        &Isometry3::translation(0.4, 0.0, 0.025),
        0.0,
    )
    .unwrap();
    assert!(matches!(
        w.execute(&[], 0.0),
        Err(SimError::EmptyTrajectory)
    ));
    let mut nan = hold(home, 0.1);
    nan[1].q_right[3] = f64::NAN;
    let e = w.execute(&nan, 0.0).unwrap_err();
    assert!(matches!(e, SimError::NonFiniteWaypoint { index: 1 }), "{e}");
    let mut back = hold(home, 0.1);
    back[1].t_s = -1.0;
    assert!(matches!(
        w.execute(&back, 0.0),
        Err(SimError::NonIncreasingTime { .. })
    ));
    assert!(matches!(
        w.execute(&hold(home, 0.1), f64::NAN),
        Err(SimError::BadDuration { .. })
    ));
    assert!(matches!(
        w.execute(&hold(home, 0.1), -1.0),
        Err(SimError::BadDuration { .. })
    ));

    let mut p = Isometry3::translation(0.4, 0.0, 0.1);
    p.translation.vector.y = f64::NAN;
    let e = w
        .reset(&ObjectShape::Cuboid { dims: [0.05; 3] }, &p, 0.0)
        .unwrap_err();
    assert!(matches!(e, SimError::NonFinite { .. }), "{e}");
    let e = w
        .reset(
            &ObjectShape::Cuboid {
                dims: [0.05, 0.0, 0.1],
            },
            &Isometry3::identity(),
            0.0,
        )
        .unwrap_err();
    assert!(matches!(e, SimError::InvalidShape { .. }), "{e}");
    let e = w
        .reset(
            &ObjectShape::Cuboid { dims: [0.05; 3] },
            &Isometry3::identity(),
            1e6,
        )
        .unwrap_err();
    assert!(e.to_string().contains("settle"), "{e}");
    for e in [e, SimError::EmptyTrajectory] {
        assert!(!e.to_string().contains('\n'));
    }
    // The failed requests left the earlier object in place.
    assert!(w.object_pose().is_some());
}

#[test]
fn reset_replaces_the_object() {
    let mut w = world();
    w.reset(
        &ObjectShape::Cuboid { dims: [0.05; 3] },
        &Isometry3::translation(0.4, 0.0, 0.025),
        0.1,
    )
    .unwrap();
    let cyl = ObjectShape::Cylinder {
        radius: 0.03,
        height: 0.08,
    };
    w.reset(&cyl, &Isometry3::translation(0.3, 0.2, 0.04), 0.1)
        .unwrap();
    assert_eq!(w.object_shape(), Some(&cyl));
    let p = w.object_pose().unwrap();
    assert!(
        (p.translation.vector - Vector3::new(0.3, 0.2, 0.04)).norm() < 1e-3,
        "{p:?}"
    );
    // Only one dynamic body remains.
    assert_eq!(
        w.physics
            .bodies
            .iter()
            .filter(|(_, b)| b.is_dynamic())
            .count(),
        1
    );
}

#[test]
fn falling_object_lands_on_the_table() {
    let mut w = world();
    let shape = ObjectShape::ConvexMesh {
        vertices: vec![
            [-0.03, -0.03, -0.02],
            [0.03, -0.03, -0.02],
            [0.0, 0.04, -0.02],
            [0.0, 0.0, 0.04],
        ],
    };
    let r = w
        .reset(&shape, &Isometry3::translation(0.4, -0.1, 0.1), 1.0)
        .unwrap();
    let lowest = shape
        .hull_vertices()
        .iter()
        .map(|v| (r.settled * v).z)
        .fold(f64::INFINITY, f64::min);
    assert!(lowest.abs() < 2e-3, "lowest vertex at {lowest}");
    assert!(r.moved_m > 0.05);
}

/// Guards the cylinder collider choice (`object_collider_shape`): on parry's round cylinder alone
/// a cylinder resting on its side rolled about 13 cm in 2 s by itself; on a polygonal prism alone
/// the caps drifted (parry reads only 4 vertices of a polygonal face) and thin sides rocked.
#[test]
fn regression_cylinders_at_rest_do_not_roll() {
    let mut w = world();
    for radius in [0.015, 0.03, 0.075] {
        for height in [0.03, 0.15] {
            let shape = ObjectShape::Cylinder { radius, height };
            for sp in stable_poses(&shape) {
                let r = w
                    .reset(&shape, &on_table(&sp.pose, 0.4, -0.1), 2.0)
                    .unwrap();
                assert!(
                    r.moved_m < 1e-3 && r.rotated_rad < 0.01,
                    "r = {radius}, h = {height}, {:?}: {r:?}",
                    sp.pose
                );
            }
        }
    }
}

/// A cloned world (fresh or mid-run) steps exactly like the original: the data generator copies
/// one template world per start state instead of parsing the URDF each time, and its datasets
/// must not depend on that.
#[test]
fn a_cloned_world_steps_exactly_like_the_original() {
    let config = Config::default_config();
    let template = SimWorld::new(&config).unwrap();
    let shape = ObjectShape::Cuboid {
        dims: [0.05, 0.08, 0.04],
    };
    let pose = Isometry3::from_parts(
        Translation3::new(0.4, -0.05, 0.03),
        UnitQuaternion::from_euler_angles(0.2, 0.1, 0.7),
    );
    let (qr, ql) = template.arm_joints();
    let mut moved = qr;
    moved[0] += 0.3;
    let traj = vec![
        JointWaypoint::new(0.0, qr, ql, 0),
        JointWaypoint::new(0.4, moved, ql, 0),
    ];
    let run = |w: &mut SimWorld| {
        let settled = w.reset(&shape, &pose, 0.3).unwrap();
        (settled, w.execute(&traj, 0.1).unwrap())
    };
    let mut fresh = SimWorld::new(&config).unwrap();
    let expected = run(&mut fresh);
    let mut copy = template.clone();
    assert_eq!(run(&mut copy), expected, "clone of a new world");
    // A clone of a world that already ran continues exactly like it.
    let mut a = SimWorld::new(&config).unwrap();
    a.reset(&shape, &pose, 0.2).unwrap();
    let mut b = a.clone();
    assert_eq!(
        a.execute(&traj, 0.2).unwrap(),
        b.execute(&traj, 0.2).unwrap(),
        "clone of a world mid-run"
    );
}

/// A cylinder lying on its side and rolled about its axis: its lowest point is still its radius
/// below its centre (the compound's AABB put it up to 0.41 r lower, read as sinking into the
/// table); a box's is its half-extents projected.
#[test]
fn the_lowest_point_of_a_rolled_cylinder_is_its_radius_below_its_axis() {
    let (r, h) = (0.035, 0.1);
    let (shape, local) = object_collider_shape(&ObjectShape::Cylinder {
        radius: r,
        height: h,
    })
    .unwrap();
    for roll in [0.0, 0.3, std::f64::consts::FRAC_PI_4, 1.0] {
        // On its side (axis along y), rolled about that axis, its axis 0.2 m up.
        let pose = Isometry3::from_parts(
            Translation3::new(0.4, 0.0, 0.2),
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), roll)
                * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
        );
        let at = iso_to_pose(&pose) * local;
        let low = lowest_z(&*shape, &at);
        // The round part reaches r below the axis; the circumscribed prism no lower than its
        // corner radius.
        let prism_corner = r / (std::f64::consts::PI / cylinder_collider_segments(r) as f64).cos();
        assert!(
            low <= 0.2 - r + 1e-6 && low >= 0.2 - prism_corner - 1e-6,
            "roll {roll}: lowest {low}"
        );
        let aabb = shape.compute_aabb(&at).mins.z as f64;
        if roll == std::f64::consts::FRAC_PI_4 {
            assert!(aabb < low - 0.01, "the AABB is loose here: {aabb} vs {low}");
        }
    }
    let (cube, local) = object_collider_shape(&ObjectShape::Cuboid {
        dims: [0.1, 0.1, 0.1],
    })
    .unwrap();
    let tilted = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, 0.3),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_4),
    );
    let low = lowest_z(&*cube, &(iso_to_pose(&tilted) * local));
    assert!((low - (0.3 - 0.05 * 2f64.sqrt())).abs() < 1e-5, "{low}");
}
