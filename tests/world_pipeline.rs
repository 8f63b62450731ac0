//! Launches the simulator and camera as real processes, resets a scene, receives the cloud over
//! iceoryx2, shuts everything down and checks that none of our iceoryx2 resources remain.

mod common;

use common::{nodes_under, services_under, spawn_ready, unique_prefix};
use iceoryx2::prelude::ipc;
use nalgebra::Point3;
use process_set::world_client::{WorldClient, WorldError};
use shared_types::config::Config;
use shared_types::ipc::create_node;
use shared_types::messages::JointWaypoint;
use shared_types::services::ServiceNames;
use shared_types::{ObjectShape, Pose7};

const SMALL_CAMERAS: [&str; 4] = [
    "--set",
    "camera.width_px=320",
    "--set",
    "camera.height_px=240",
];

/// The configuration the processes run with: the test's prefix, small cameras.
fn small_camera_config(prefix: &str) -> Config {
    Config::load(
        None,
        &[
            format!("ipc.service_prefix={prefix}"),
            "camera.width_px=320".into(),
            "camera.height_px=240".into(),
        ],
    )
    .unwrap()
}

#[test]
fn reset_scene_and_receive_its_cloud_over_iceoryx2() {
    let prefix = unique_prefix("world");
    let sim = spawn_ready("simulator", &prefix, &SMALL_CAMERAS);
    let cam = spawn_ready("camera", &prefix, &SMALL_CAMERAS);
    {
        let config = small_camera_config(&prefix);
        let names = ServiceNames::new(&prefix);
        let node = create_node::<ipc::Service>(&names.node_name("test-client")).unwrap();
        let mut client = WorldClient::open(&node, &names, &config).unwrap();

        let dims = [0.08, 0.06, 0.04];
        let shape = ObjectShape::Cuboid { dims };
        let pose = Pose7 {
            pos: [0.4, 0.02, 0.02],
            quat_xyzw: [0.0, 0.0, 0.2588190, 0.9659258],
        };
        let captured = client.reset_and_capture(&shape, &pose, 0.5).unwrap();
        assert!(
            captured.moved_m < 1e-3,
            "a box resting on a face moved {} m",
            captured.moved_m
        );
        assert_eq!(captured.sampled.len(), 100);
        assert!(
            captured.full.len() > 300,
            "only {} points",
            captured.full.len()
        );
        let inv = captured.settled.inverse();
        for p in captured.full.iter().chain(captured.sampled.iter()) {
            let local = inv * Point3::from(p);
            for k in 0..3 {
                assert!(
                    local[k].abs() <= dims[k] / 2.0 + 1e-3,
                    "point {local:?} outside the box"
                );
            }
        }

        // A second task on the same processes: a different object gets its own cloud.
        let cylinder = ObjectShape::Cylinder {
            radius: 0.03,
            height: 0.1,
        };
        let pose = Pose7 {
            pos: [0.45, -0.05, 0.05],
            quat_xyzw: [0.0, 0.0, 0.0, 1.0],
        };
        let captured = client.reset_and_capture(&cylinder, &pose, 0.5).unwrap();
        assert_eq!(captured.sampled.len(), 100);
        let c = captured.settled.translation.vector;
        for p in captured.full.iter().map(Point3::<f64>::from) {
            let r = ((p.x - c.x).powi(2) + (p.y - c.y).powi(2)).sqrt();
            assert!(
                r <= 0.031 && p.z <= 0.101,
                "point off the cylinder: r {r}, z {}",
                p.z
            );
        }

        // A bad request is answered with its reason; the processes keep serving.
        let bad = Pose7 {
            pos: [0.4, f64::NAN, 0.02],
            quat_xyzw: [0.0, 0.0, 0.0, 1.0],
        };
        match client.reset_and_capture(&shape, &bad, 0.5) {
            Err(WorldError::Simulator(reason)) => {
                assert!(reason.contains("non-finite"), "{reason}")
            }
            other => panic!("expected a rejection, got {other:?}"),
        }
        let pose = Pose7 {
            pos: [0.4, 0.0, 0.02],
            quat_xyzw: [0.0, 0.0, 0.0, 1.0],
        };
        let first = client.reset_and_capture(&shape, &pose, 0.2).unwrap();

        // Execute a trajectory over iceoryx2: arms hold at home for 0.4 s; the resting box stays.
        let hold: Vec<JointWaypoint> = [0.0, 0.4]
            .iter()
            .map(|&t_s| JointWaypoint {
                t_s,
                q_right: config.robot.home_right,
                q_left: config.robot.home_left,
                ..Default::default()
            })
            .collect();
        let executed = client.execute(&hold, None, 0.1).unwrap();
        assert!(
            executed.samples.len() >= 100,
            "one contact sample per physics step"
        );
        assert!(
            (executed.end.translation.vector - executed.start.translation.vector).norm() < 1e-3
        );
        assert!(
            executed
                .samples
                .iter()
                .all(|s| s.force_right_n < 1e-3 && s.force_left_n < 1e-3)
        );
        // A malformed trajectory (times not increasing) is refused with its reason.
        let mut bad = hold.clone();
        bad[1].t_s = 0.0;
        match client.execute(&bad, None, 0.1) {
            Err(WorldError::Simulator(reason)) => assert!(reason.contains("increase"), "{reason}"),
            other => panic!("expected a rejection, got {other:?}"),
        }
        // Issue 25, finding 8: a well-formed trajectory past a joint limit is refused over the
        // wire too, naming the joint.
        let mut past = hold.clone();
        past[1].q_right[2] = 3.5;
        past[1].t_s = 30.0;
        match client.execute(&past, None, 0.1) {
            Err(WorldError::Simulator(reason)) => {
                assert!(
                    reason.contains("outside its limits") && reason.contains("yumi_joint"),
                    "{reason}"
                )
            }
            other => panic!("expected a rejection, got {other:?}"),
        }
        // Issue 14, defect 2: a trajectory made for an earlier scene never runs on a later one.
        let second = client.reset_and_capture(&shape, &pose, 0.2).unwrap();
        assert_ne!(first.trace_id, second.trace_id);
        match client.execute_on(first.trace_id, &hold, None, 0.1) {
            Err(WorldError::Simulator(reason)) => {
                assert!(reason.contains("stale scene"), "{reason}")
            }
            other => panic!("expected a stale-scene refusal, got {other:?}"),
        }
        assert!(client.execute_on(second.trace_id, &hold, None, 0.1).is_ok());
    }
    assert_eq!(
        sim.terminate(),
        Some(0),
        "simulator exits cleanly on SIGTERM"
    );
    assert_eq!(cam.terminate(), Some(0), "camera exits cleanly on SIGTERM");
    assert_eq!(
        services_under(&prefix),
        Vec::<String>::new(),
        "iceoryx2 services left behind"
    );
    assert_eq!(
        nodes_under(&prefix),
        Vec::<String>::new(),
        "iceoryx2 nodes left behind"
    );
}

/// Issue 21: a mesh read from a problem file's JSON goes over the wire to the simulator, which
/// rests it on its facet, and to the camera, whose cloud lies on it.
#[test]
fn a_mesh_from_a_file_goes_over_the_wire_to_the_simulator_and_the_camera() {
    let prefix = unique_prefix("mesh");
    let sim = spawn_ready("simulator", &prefix, &SMALL_CAMERAS);
    let cam = spawn_ready("camera", &prefix, &SMALL_CAMERAS);
    {
        let config = small_camera_config(&prefix);
        let names = ServiceNames::new(&prefix);
        let node = create_node::<ipc::Service>(&names.node_name("test-client")).unwrap();
        let mut client = WorldClient::open(&node, &names, &config).unwrap();
        // A hexagonal prism, as a problems file carries it.
        let (r, h) = (0.04, 0.09);
        let vertices: Vec<[f64; 3]> = [-h / 2.0, h / 2.0]
            .iter()
            .flat_map(|&z| {
                (0..6).map(move |k| {
                    let a = std::f64::consts::TAU * k as f64 / 6.0;
                    [r * a.cos(), r * a.sin(), z]
                })
            })
            .collect();
        let text = serde_json::json!({"shape": "convex_mesh", "vertices": vertices}).to_string();
        let shape: ObjectShape = serde_json::from_str(&text).unwrap();
        let pose = Pose7 {
            pos: [0.42, 0.0, h / 2.0],
            quat_xyzw: [0.0, 0.0, 0.0, 1.0],
        };
        let captured = client.reset_and_capture(&shape, &pose, 0.5).unwrap();
        assert!(
            captured.moved_m < 1e-3 && captured.rotated_rad < 1e-2,
            "a prism standing on its cap moved {} m, turned {} rad",
            captured.moved_m,
            captured.rotated_rad
        );
        assert!(
            captured.full.len() > 300,
            "only {} points",
            captured.full.len()
        );
        let inv = captured.settled.inverse();
        // Inside the prism (its hexagon's inscribed radius bounds it across its faces) and on
        // its surface: on a cap, or on a side.
        let inscribed = r * (std::f64::consts::PI / 6.0).cos();
        for p in captured.full.iter().map(Point3::<f64>::from) {
            let l = inv * p;
            let across = (0..6)
                .map(|k| {
                    let a = std::f64::consts::TAU * (k as f64 + 0.5) / 6.0;
                    l.x * a.cos() + l.y * a.sin()
                })
                .fold(f64::NEG_INFINITY, f64::max);
            assert!(
                across <= inscribed + 1e-3 && l.z.abs() <= h / 2.0 + 1e-3,
                "{l} off the prism"
            );
            let on_surface =
                (l.z.abs() - h / 2.0).abs() < 2e-3 || (across - inscribed).abs() < 2e-3;
            assert!(on_surface, "{l} inside the prism, not on its surface");
        }
    }
    assert_eq!(
        sim.terminate(),
        Some(0),
        "simulator exits cleanly on SIGTERM"
    );
    assert_eq!(cam.terminate(), Some(0), "camera exits cleanly on SIGTERM");
}

/// A mug (a cup open at the top: not convex) from an STL file, in millimetres, through the
/// wire: the simulator settles it upright on its decomposition, and the cameras see into the
/// cup, so they cast the true mesh, not its hull.
#[test]
fn a_mug_from_an_stl_file_goes_over_the_wire_and_the_cameras_see_into_it() {
    use shapes::mesh_file::{MeshOptions, Units};
    let (r, h, wall, bottom) = (40.0, 90.0, 5.0, 8.0);
    let (vertices, triangles) = shapes::meshes::revolve(
        &[
            [0.0, 0.0],
            [r, 0.0],
            [r, h],
            [r - wall, h],
            [r - wall, bottom],
            [0.0, bottom],
        ],
        32,
    );
    let mut stl = String::from("solid mug\n");
    for t in &triangles {
        stl.push_str("facet normal 0 0 0\nouter loop\n");
        for &k in t {
            let v = vertices[k as usize];
            stl.push_str(&format!("vertex {} {} {}\n", v[0], v[1], v[2]));
        }
        stl.push_str("endloop\nendfacet\n");
    }
    stl.push_str("endsolid mug\n");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mug.stl");
    std::fs::write(&path, stl).unwrap();
    let options = MeshOptions {
        units: Units::Mm,
        scale: 1.0,
        hull: false,
        max_extent_m: 1.0,
    };
    let mesh = shapes::mesh_file::load(&path, &options).unwrap();
    assert!(matches!(mesh.shape, ObjectShape::TriMesh { .. }));
    let stable = simulator::stable_poses(&mesh.shape);
    let upright = stable
        .iter()
        .find(|p| (p.pose.rotation * nalgebra::Vector3::z()).z > 0.99)
        .expect("a mug stands on its bottom");

    let prefix = unique_prefix("mug");
    let sim = spawn_ready("simulator", &prefix, &SMALL_CAMERAS);
    let cam = spawn_ready("camera", &prefix, &SMALL_CAMERAS);
    {
        let config = small_camera_config(&prefix);
        let names = ServiceNames::new(&prefix);
        let node = create_node::<ipc::Service>(&names.node_name("test-client")).unwrap();
        let mut client = WorldClient::open(&node, &names, &config).unwrap();
        let mut pose = Pose7::from_isometry(&upright.pose);
        pose.pos[0] = config.camera.target_m[0];
        pose.pos[1] = config.camera.target_m[1];
        let captured = client.reset_and_capture(&mesh.shape, &pose, 0.5).unwrap();
        assert!(
            captured.moved_m < 2e-3 && captured.rotated_rad < 2e-2,
            "an upright mug moved {} m, turned {} rad while settling",
            captured.moved_m,
            captured.rotated_rad
        );
        let inv = captured.settled.inverse();
        let surface = shapes::meshes::distance_to_surface(&mesh.shape).unwrap();
        let (mut inside_cup, mut far) = (0, 0);
        let bottom_z = -mesh_centre_height(&mesh.shape) + bottom * 1e-3;
        for p in captured.full.iter().map(Point3::<f64>::from) {
            let l = inv * p;
            if surface(&l) > 2e-3 {
                far += 1;
            }
            // On the inner wall or the inner bottom: nearer the axis than the wall's middle,
            // above the base, below the rim.
            let radial = (l.x * l.x + l.y * l.y).sqrt();
            let rim_z = bottom_z - bottom * 1e-3 + h * 1e-3;
            if radial < (r - wall / 2.0) * 1e-3 && l.z > bottom_z - 1e-3 && l.z < rim_z - 1e-3 {
                inside_cup += 1;
            }
        }
        assert_eq!(far, 0, "points off the mug's surface");
        assert!(
            inside_cup > 20,
            "only {inside_cup} of {} points inside the cup",
            captured.full.len()
        );
    }
    assert_eq!(sim.terminate(), Some(0));
    assert_eq!(cam.terminate(), Some(0));
}

/// How far below the frame's origin (the centre of mass) a mesh's lowest vertex lies.
fn mesh_centre_height(shape: &ObjectShape) -> f64 {
    -shape
        .hull_vertices()
        .iter()
        .map(|p| p.z)
        .fold(f64::INFINITY, f64::min)
}
