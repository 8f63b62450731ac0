//! Registration timings: kd-tree build and query, ICP on 1 000 points (point-to-point and
//! point-to-plane), mask-to-table registration of a 100-point object cloud. Seeded inputs.

use std::hint::black_box;
use std::time::Duration;

use cloud::icp::{IcpOptions, IcpTarget, icp_point_to_plane, icp_point_to_point};
use cloud::kdtree::PointTree;
use cloud::synthetic::cuboid_surface;
use cloud::table::register_to_table;
use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use shared_types::config::RegistrationConfig;

const DIMS: [f64; 3] = [0.12, 0.08, 0.05];

fn offset() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(0.02, -0.015, 0.01),
        UnitQuaternion::from_euler_angles(3f64.to_radians(), -2f64.to_radians(), 4f64.to_radians()),
    )
}

fn kdtree(c: &mut Criterion) {
    let points = cuboid_surface(DIMS, 1000, &mut ChaCha8Rng::seed_from_u64(1));
    c.bench_function("kdtree build 1k", |b| {
        b.iter(|| PointTree::new(black_box(&points)).unwrap())
    });
    let tree = PointTree::new(&points).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let queries: Vec<Point3<f64>> = (0..1024)
        .map(|_| {
            Point3::new(
                rng.random_range(-0.07..0.07),
                rng.random_range(-0.05..0.05),
                rng.random_range(-0.03..0.03),
            )
        })
        .collect();
    let mut i = 0;
    c.bench_function("kdtree nearest (1k points)", |b| {
        b.iter(|| {
            i = (i + 1) & 1023;
            tree.nearest(black_box(&queries[i]))
        })
    });
}

fn icp(c: &mut Criterion) {
    let target_pts = cuboid_surface(DIMS, 1000, &mut ChaCha8Rng::seed_from_u64(3));
    let source: Vec<Point3<f64>> = target_pts.iter().map(|p| offset().inverse() * p).collect();
    let target = IcpTarget::with_normals(&target_pts, 10).unwrap();
    let options = IcpOptions {
        max_iterations: 100,
        ..Default::default()
    };
    let id = Isometry3::identity();
    c.bench_function("icp point-to-point 1k", |b| {
        b.iter(|| icp_point_to_point(black_box(&source), &target, &id, &options).unwrap())
    });
    c.bench_function("icp point-to-plane 1k", |b| {
        b.iter(|| icp_point_to_plane(black_box(&source), &target, &id, &options).unwrap())
    });
    c.bench_function("icp target with normals 1k (k = 10)", |b| {
        b.iter(|| IcpTarget::with_normals(black_box(&target_pts), 10).unwrap())
    });
}

fn table(c: &mut Criterion) {
    let dims = [0.09, 0.06, 0.045];
    let cloud: Vec<Point3<f64>> = cuboid_surface(dims, 100, &mut ChaCha8Rng::seed_from_u64(4))
        .iter()
        .map(|p| Point3::new(p.x + 0.42, p.y, p.z + dims[2] / 2.0))
        .collect();
    let mask: Vec<bool> = cloud
        .iter()
        .map(|p| p.x > 0.42 + dims[0] / 2.0 - 1e-9)
        .collect();
    let options = RegistrationConfig::default();
    c.bench_function("mask-to-table 100 points", |b| {
        b.iter(|| register_to_table(black_box(&cloud), &mask, &options).unwrap())
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    targets = kdtree, icp, table
}
criterion_main!(benches);
