//! Capture tests: geometry, segmentation, occlusion, noise, empty views.

use nalgebra::{Isometry3, Point3, Vector3};
use parry3d::math::{Pose, Vector};
use parry3d::shape::SharedShape;
use shared_types::ObjectShape;
use shared_types::config::{CameraConfig, Config};
use shared_types::messages::{Point3f, SceneState};

use super::*;
use crate::render::render_depth;

const DIMS: [f64; 3] = [0.1, 0.06, 0.04];

fn config() -> CameraConfig {
    Config::load(None, &[]).unwrap().camera
}

fn table() -> (u32, SharedShape, Pose) {
    (
        SceneState::TABLE_ID,
        SharedShape::cuboid(0.5, 0.6, 0.025),
        Pose::from_translation(Vector::new(0.5, 0.0, -0.025)),
    )
}

/// The test box resting on the table near the target, yawed 0.5 rad.
fn box_pose() -> Isometry3<f64> {
    Isometry3::new(
        Vector3::new(0.42, -0.03, DIMS[2] / 2.0),
        Vector3::new(0.0, 0.0, 0.5),
    )
}

fn box_scene(others: Vec<(u32, SharedShape, Pose)>) -> SceneView {
    let mut bodies = vec![table()];
    bodies.extend(others);
    SceneView::new(ObjectShape::Cuboid { dims: DIMS }, box_pose(), bodies)
}

fn in_box_frame(p: &Point3f) -> Vector3<f64> {
    box_pose().inverse_transform_point(&Point3::from(p)).coords
}

/// Distance from a box-frame point to the box boundary (inside or outside).
fn box_surface_distance(q: &Vector3<f64>) -> f64 {
    let h = Vector3::from(DIMS) / 2.0;
    let excess = q.abs() - h;
    if excess.iter().all(|e| *e <= 0.0) {
        -excess.max()
    } else {
        excess.map(|e| e.max(0.0)).norm()
    }
}

/// Index 0..6 of the face a surface point lies on: +x, −x, +y, −y, +z, −z.
fn face_of(q: &Vector3<f64>) -> usize {
    let h = Vector3::from(DIMS) / 2.0;
    let (axis, _) = (0..3)
        .map(|k| (k, h[k] - q[k].abs()))
        .fold(
            (0, f64::INFINITY),
            |best, c| if c.1 < best.1 { c } else { best },
        );
    2 * axis + usize::from(q[axis] < 0.0)
}

#[test]
fn box_cloud_lies_on_the_visible_faces_in_the_world_frame() {
    let rig = CameraRig::new(&config()).unwrap();
    let capture = rig.capture(&box_scene(vec![]), 0);
    assert_eq!(capture.per_view.len(), 4);
    assert_eq!(capture.per_view.iter().sum::<usize>(), capture.points.len());
    for (i, n) in capture.per_view.iter().enumerate() {
        assert!(*n > 500, "view {i} sees only {n} points");
    }
    let mut faces = [0usize; 6];
    for p in &capture.points {
        let q = in_box_frame(p);
        let d = box_surface_distance(&q);
        assert!(d.abs() < 5e-4, "point {p:?} is {d} m off the box surface");
        faces[face_of(&q)] += 1;
    }
    for (face, name) in ["+x", "-x", "+y", "-y", "+z"].iter().enumerate() {
        assert!(
            faces[face] >= 20,
            "face {name} has {} points: {faces:?}",
            faces[face]
        );
    }
    assert_eq!(faces[5], 0, "the bottom face rests on the table: {faces:?}");
    let c = capture.centroid().unwrap();
    let t = box_pose().translation.vector;
    assert!(
        ((c.x as f64 - t.x).powi(2) + (c.y as f64 - t.y).powi(2)).sqrt() < 0.02,
        "centroid {c:?}"
    );
    assert!(c.z > 0.0 && c.z < DIMS[2] as f32 + 1e-3, "centroid {c:?}");
}

#[test]
fn fast_path_agrees_with_the_full_depth_image() {
    // A body partly between view 0 and the object exercises occluder culling too.
    let rig = CameraRig::new(&config()).unwrap();
    let cam = rig.views()[0].position();
    let mid = cam
        + (Point3::from(box_pose().translation.vector) - cam) * 0.5
        + Vector3::new(0.0, 0.0, 0.03);
    let blocker = (
        7,
        SharedShape::ball(0.03),
        Pose::from_translation(Vector::new(mid.x as f32, mid.y as f32, mid.z as f32)),
    );
    let scene = box_scene(vec![blocker]);
    let capture = rig.capture(&scene, 0);
    for (i, view) in rig.views().iter().enumerate() {
        let image = render_depth(view, &scene);
        let expected = image.points_of(view, SceneState::OBJECT_ID);
        let got = capture.view_points(i);
        assert_eq!(expected.len(), got.len(), "view {i}");
        for (a, b) in expected.iter().zip(got) {
            let d = ((a.x - b.x).powi(2) + (a.y - b.y).powi(2) + (a.z - b.z).powi(2)).sqrt();
            assert!(d < 1e-5, "view {i}: {a:?} vs {b:?}");
        }
        assert!(
            image.count(SceneState::TABLE_ID) > image.count(SceneState::OBJECT_ID),
            "view {i}"
        );
    }
    assert!(
        render_depth(&rig.views()[0], &scene).count(7) > 0,
        "the blocker is seen by view 0"
    );
}

#[test]
fn a_body_between_camera_and_object_hides_it_from_that_view() {
    let rig = CameraRig::new(&config()).unwrap();
    let clear = rig.capture(&box_scene(vec![]), 0);
    // A 10 × 10 × 16 cm box on the table between view 0 and the object.
    let cam = rig.views()[0].position();
    let obj = box_pose().translation.vector;
    let between = obj
        + (cam.coords - obj)
            .component_mul(&Vector3::new(1.0, 1.0, 0.0))
            .normalize()
            * 0.15;
    let blocker = (
        2,
        SharedShape::cuboid(0.05, 0.05, 0.08),
        Pose::from_translation(Vector::new(between.x as f32, between.y as f32, 0.08)),
    );
    let hidden = rig.capture(&box_scene(vec![blocker]), 0);
    assert!(
        hidden.per_view[0] * 5 < clear.per_view[0],
        "view 0 still sees {} of {} points",
        hidden.per_view[0],
        clear.per_view[0]
    );
    // The views on the other side are unaffected.
    assert_eq!(hidden.per_view[2], clear.per_view[2]);
    assert!(hidden.points.len() < clear.points.len());
    // What remains still lies on the object.
    for p in &hidden.points {
        assert!(box_surface_distance(&in_box_frame(p)).abs() < 5e-4);
    }
}

#[test]
fn noise_moves_points_off_the_surface_reproducibly() {
    let mut cfg = config();
    cfg.noise = true;
    let rig = CameraRig::new(&cfg).unwrap();
    let scene = box_scene(vec![]);
    let a = rig.capture(&scene, 11);
    assert!(!a.is_empty());
    let sigma_max = cfg.noise_base_m + cfg.noise_quad_per_m2 * cfg.depth_max_m.powi(2);
    // The widest ray is 36.9° off axis at 640 × 480, 60° vertical FOV: range error ≤ depth error / 0.8.
    let bound = 6.0 * sigma_max / 0.79;
    let d: Vec<f64> = a
        .points
        .iter()
        .map(|p| box_surface_distance(&in_box_frame(p)).abs())
        .collect();
    let max = d.iter().cloned().fold(0.0, f64::max);
    let rms = (d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64).sqrt();
    assert!(max < bound, "max {max} beyond {bound}");
    assert!(max > 3e-3, "noise too small: max {max}");
    let sigma_min = cfg.noise_base_m;
    assert!(rms > 0.3 * sigma_min && rms < 2.0 * sigma_max, "rms {rms}");
    let off = d.iter().filter(|x| **x > 5e-4).count();
    assert!(off * 2 > d.len(), "only {off} of {} points moved", d.len());

    assert_eq!(rig.capture(&scene, 11), a, "same seeds, same cloud");
    let b = rig.capture(&scene, 12);
    assert_ne!(b.points, a.points, "frame seed must change the noise");
    cfg.seed = 99;
    let c = CameraRig::new(&cfg).unwrap().capture(&scene, 11);
    assert_ne!(c.points, a.points, "rig seed must change the noise");
}

#[test]
fn an_object_out_of_view_gives_an_empty_cloud() {
    let rig = CameraRig::new(&config()).unwrap();
    for pos in [
        Vector3::new(5.0, 5.0, 0.02),
        Vector3::new(0.4, 0.0, -3.0),
        Vector3::new(0.4, 0.0, 2.5),
    ] {
        let scene = SceneView::new(
            ObjectShape::Cuboid { dims: DIMS },
            Isometry3::translation(pos.x, pos.y, pos.z),
            vec![table()],
        );
        let capture = rig.capture(&scene, 0);
        assert!(
            capture.is_empty(),
            "object at {pos} seen: {:?}",
            capture.per_view
        );
        assert_eq!(capture.per_view, vec![0; 4]);
        assert!(rig.downsample(&capture.points).is_empty());
    }
    // Right behind camera 0 (its box reaches behind the image plane: the full-window path).
    let behind = rig.views()[0].position() - rig.views()[0].forward() * 0.2;
    let scene = SceneView::new(
        ObjectShape::Cuboid { dims: DIMS },
        Isometry3::translation(behind.x, behind.y, behind.z),
        vec![],
    );
    assert_eq!(rig.capture(&scene, 0).per_view[0], 0);
    // A degenerate object is invisible.
    let flat = ObjectShape::ConvexMesh {
        vertices: vec![[0.0; 3], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.1, 0.1, 0.0]],
    };
    assert!(
        rig.capture(&SceneView::new(flat, box_pose(), vec![]), 0)
            .is_empty()
    );
}

#[test]
fn a_cylinder_cloud_lies_on_its_surface() {
    let (radius, height) = (0.03, 0.08);
    let pose = Isometry3::new(
        Vector3::new(0.38, 0.02, height / 2.0),
        Vector3::new(0.0, 0.0, 0.3),
    );
    let scene = SceneView::new(
        ObjectShape::Cylinder { radius, height },
        pose,
        vec![table()],
    );
    let mut cfg = config();
    cfg.width_px = 320;
    cfg.height_px = 240;
    let capture = CameraRig::new(&cfg).unwrap().capture(&scene, 0);
    assert!(capture.points.len() > 1000, "{}", capture.points.len());
    let mut top = 0;
    for p in &capture.points {
        let q = pose.inverse_transform_point(&Point3::from(p));
        let r = (q.x * q.x + q.y * q.y).sqrt();
        let d = (r - radius).abs().min((q.z.abs() - height / 2.0).abs());
        assert!(
            d < 5e-4 && r < radius + 5e-4 && q.z.abs() < height / 2.0 + 5e-4,
            "{q:?}"
        );
        assert!(
            !((q.z + height / 2.0).abs() < 5e-4 && r < radius - 1e-3),
            "bottom face seen: {q:?}"
        );
        if (q.z - height / 2.0).abs() < 5e-4 {
            top += 1;
        }
    }
    assert!(top > 100, "top face points: {top}");
}

#[test]
fn scene_state_round_trip_renders_the_same() {
    use shared_types::Pose7;
    use shared_types::messages::{BodyDesc, BodyShapeKind, ShapeDesc};
    let mut s = SceneState {
        object_shape: ShapeDesc::from_shape(&ObjectShape::Cuboid { dims: DIMS }).0,
        object_pose: Pose7::from_isometry(&box_pose()),
        n_bodies: 1,
        ..SceneState::default()
    };
    s.bodies[0] = BodyDesc {
        body_id: SceneState::TABLE_ID,
        kind: BodyShapeKind::Cuboid as u32,
        params: [0.5, 0.6, 0.025],
        pose: Pose7 {
            pos: [0.5, 0.0, -0.025],
            quat_xyzw: [0.0, 0.0, 0.0, 1.0],
        },
    };
    let rig = CameraRig::new(&config()).unwrap();
    let from_msg = rig.capture(&SceneView::from_scene_state(&s, &[]).unwrap(), 0);
    let direct = rig.capture(&box_scene(vec![]), 0);
    assert_eq!(from_msg.per_view, direct.per_view);
}

#[test]
fn rejects_unusable_configs() {
    let mut cfg = config();
    cfg.views.clear();
    assert!(matches!(
        CameraRig::new(&cfg),
        Err(CameraError::Config {
            key: "camera.views",
            ..
        })
    ));
    let mut cfg = config();
    cfg.noise_base_m = -1.0;
    assert!(CameraRig::new(&cfg).is_err());
    let mut cfg = config();
    cfg.width_px = 0;
    assert!(CameraRig::new(&cfg).is_err());
}
