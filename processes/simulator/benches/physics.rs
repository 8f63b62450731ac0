//! Physics timings: one reset with 1 s of settling, and one 2 s execution holding the arms at
//! home over a resting object (default config, dt = 4 ms).

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Isometry3;
use shared_types::ObjectShape;
use shared_types::config::Config;
use shared_types::messages::JointWaypoint;
use simulator::{SimWorld, stable_poses};

fn physics(c: &mut Criterion) {
    let config = Config::default_config();
    let shape = ObjectShape::Cuboid {
        dims: [0.05, 0.1, 0.15],
    };
    let rest = stable_poses(&shape)[0].pose;
    let pose = Isometry3::translation(0.4, 0.0, 0.0) * rest;
    let mut world = SimWorld::new(&config).expect("default config builds a world");

    let mut group = c.benchmark_group("physics");
    group.sample_size(20);
    group.bench_function("reset_settle_1s", |b| {
        b.iter(|| world.reset(&shape, &pose, 1.0).expect("reset"));
    });

    world.reset(&shape, &pose, 0.5).expect("reset");
    let (q_right, q_left) = world.arm_joints();
    let hold: Vec<JointWaypoint> = [0.0, 2.0]
        .map(|t_s| JointWaypoint::new(t_s, q_right, q_left, 0))
        .to_vec();
    group.bench_function("execute_hold_2s", |b| {
        b.iter(|| world.execute(&hold, 0.0).expect("execute"));
    });
    group.finish();
}

criterion_group!(benches, physics);
criterion_main!(benches);
