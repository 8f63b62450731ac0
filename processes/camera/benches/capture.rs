//! One full 4-view capture of a default cuboid on the table (640 × 480 and 320 × 240), and
//! farthest-point sampling of its cloud down to the model's 100 points; then the same capture
//! among 31 bodies, and one full depth image for comparison; then a capture of a bottle of
//! 2 000 triangles lying on the table (a triangle mesh is rasterised, not cast per pixel).

use std::hint::black_box;

use camera::{CameraRig, SceneView, farthest_point_sample};
use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Isometry3, Vector3};
use parry3d::math::{Pose, Vector};
use parry3d::shape::SharedShape;
use shared_types::ObjectShape;
use shared_types::config::{CameraConfig, Config};
use shared_types::messages::SceneState;

fn config(width: usize, height: usize) -> CameraConfig {
    let overrides = [
        format!("camera.width_px={width}"),
        format!("camera.height_px={height}"),
    ];
    match Config::load(None, &overrides) {
        Ok(c) => c.camera,
        Err(e) => panic!("bundled config: {e}"),
    }
}

/// The default cuboid on the table; with `arms`, 28 capsule links and 2 palm boxes reaching from
/// the robot's shoulders towards the table (a stand-in for the robot bodies of a `SceneState`).
fn scene(arms: bool) -> SceneView {
    let mut bodies = vec![(
        SceneState::TABLE_ID,
        SharedShape::cuboid(0.5, 0.6, 0.025),
        Pose::from_translation(Vector::new(0.5, 0.0, -0.025)),
    )];
    if arms {
        let mut id = 2;
        for side in [-1.0f32, 1.0] {
            let (from, to) = (
                Vector::new(0.05, 0.07 * side, 0.41),
                Vector::new(0.3, 0.3 * side, 0.15),
            );
            for k in 0..14 {
                let c = from.lerp(to, k as f32 / 13.0);
                let rot = parry3d::glamx::Quat::from_rotation_x(0.4 * k as f32);
                bodies.push((
                    id,
                    SharedShape::capsule_z(0.04, 0.03),
                    Pose::from_parts(c, rot),
                ));
                id += 1;
            }
            bodies.push((
                id,
                SharedShape::cuboid(0.035, 0.05, 0.085),
                Pose::from_translation(to + Vector::new(0.0, 0.0, 0.1)),
            ));
            id += 1;
        }
    }
    SceneView::new(
        ObjectShape::Cuboid {
            dims: [0.1, 0.06, 0.04],
        },
        Isometry3::new(Vector3::new(0.42, -0.03, 0.02), Vector3::new(0.0, 0.0, 0.5)),
        bodies,
    )
}

fn bench(c: &mut Criterion) {
    let scene = scene(false);
    for (w, h) in [(640, 480), (320, 240)] {
        for noise in [false, true] {
            let mut cfg = config(w, h);
            cfg.noise = noise;
            let rig = match CameraRig::new(&cfg) {
                Ok(r) => r,
                Err(e) => panic!("rig: {e}"),
            };
            let capture = rig.capture(&scene, 0);
            let tag = if noise { "noisy" } else { "clean" };
            println!(
                "{w}x{h} {tag}: {} points per capture, per view {:?}",
                capture.points.len(),
                capture.per_view
            );
            c.bench_function(&format!("capture_4_views_{w}x{h}_{tag}"), |b| {
                b.iter(|| rig.capture(black_box(&scene), black_box(1)))
            });
            if !noise {
                c.bench_function(
                    &format!("fps_{}_to_100_{w}x{h}", capture.points.len()),
                    |b| b.iter(|| farthest_point_sample(black_box(&capture.points), 100)),
                );
            }
        }
    }
}

fn bench_with_arms(c: &mut Criterion) {
    let scene = scene(true);
    let rig = match CameraRig::new(&config(640, 480)) {
        Ok(r) => r,
        Err(e) => panic!("rig: {e}"),
    };
    let capture = rig.capture(&scene, 0);
    println!(
        "640x480 with 31 bodies: {} points per capture, per view {:?}",
        capture.points.len(),
        capture.per_view
    );
    c.bench_function("capture_4_views_640x480_31_bodies", |b| {
        b.iter(|| rig.capture(black_box(&scene), black_box(1)))
    });
    let view = &rig.views()[0];
    c.bench_function("render_depth_full_640x480_31_bodies", |b| {
        b.iter(|| camera::render_depth(view, black_box(&scene)))
    });
}

fn bench_mesh(c: &mut Criterion) {
    let bottle = shapes::meshes::reference_object(&shapes::meshes::REFERENCE_BOTTLE);
    let table = (
        SceneState::TABLE_ID,
        SharedShape::cuboid(0.5, 0.6, 0.025),
        Pose::from_translation(Vector::new(0.5, 0.0, -0.025)),
    );
    let pose = Isometry3::new(
        Vector3::new(0.4, 0.0, 0.035),
        Vector3::new(std::f64::consts::FRAC_PI_2, 0.0, 0.3),
    );
    let scene = SceneView::new(bottle, pose, vec![table]);
    let rig = match CameraRig::new(&config(640, 480)) {
        Ok(r) => r,
        Err(e) => panic!("rig: {e}"),
    };
    let capture = rig.capture(&scene, 0);
    println!(
        "640x480 bottle: {} points per capture, per view {:?}",
        capture.points.len(),
        capture.per_view
    );
    c.bench_function("capture_4_views_640x480_bottle_2000_triangles", |b| {
        b.iter(|| rig.capture(black_box(&scene), black_box(1)))
    });
}

criterion_group!(benches, bench, bench_with_arms, bench_mesh);
criterion_main!(benches);
