//! One full 4-view capture of a default cuboid on the table (640 × 480 and 320 × 240), and
//! farthest-point sampling of its cloud down to the model's 100 points.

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
    let overrides = [format!("camera.width_px={width}"), format!("camera.height_px={height}")];
    match Config::load(None, &overrides) {
        Ok(c) => c.camera,
        Err(e) => panic!("bundled config: {e}"),
    }
}

fn scene() -> SceneView {
    let table = (SceneState::TABLE_ID, SharedShape::cuboid(0.5, 0.6, 0.025), Pose::from_translation(Vector::new(0.5, 0.0, -0.025)));
    SceneView::new(
        ObjectShape::Cuboid { dims: [0.1, 0.06, 0.04] },
        Isometry3::new(Vector3::new(0.42, -0.03, 0.02), Vector3::new(0.0, 0.0, 0.5)),
        vec![table],
    )
}

fn bench(c: &mut Criterion) {
    let scene = scene();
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
            println!("{w}x{h} {tag}: {} points per capture, per view {:?}", capture.points.len(), capture.per_view);
            c.bench_function(&format!("capture_4_views_{w}x{h}_{tag}"), |b| {
                b.iter(|| rig.capture(black_box(&scene), black_box(1)))
            });
            if !noise {
                c.bench_function(&format!("fps_{}_to_100_{w}x{h}", capture.points.len()), |b| {
                    b.iter(|| farthest_point_sample(black_box(&capture.points), 100))
                });
            }
        }
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
