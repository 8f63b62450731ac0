//! Synthetic object clouds for tests, examples and benchmarks: points on the faces of a cuboid
//! that the cameras see (all but the one on the table).

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use shared_types::messages::Point3f;

/// An axis-aligned cuboid of `dims` resting on the table at centroid (x, y), turned by `yaw`.
pub fn resting_pose(dims: &[f64; 3], x: f64, y: f64, yaw: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(x, y, dims[2] / 2.0),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
    )
}

/// `n` points spread uniformly (by area) over the faces of the cuboid `dims` at `pose` whose
/// outward normal does not point down, with Gaussian-like noise of about `noise_m` along each
/// axis; seeded.
pub fn cuboid_cloud(
    dims: &[f64; 3],
    pose: &Isometry3<f64>,
    n: usize,
    noise_m: f64,
    seed: u64,
) -> Vec<Point3f> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut faces = Vec::new();
    for axis in 0..3 {
        for sign in [1.0, -1.0] {
            let mut local = Vector3::zeros();
            local[axis] = sign;
            if (pose.rotation * local).z < -0.5 {
                continue;
            }
            let (i, j) = ((axis + 1) % 3, (axis + 2) % 3);
            faces.push((axis, sign, i, j, dims[i] * dims[j]));
        }
    }
    let total: f64 = faces.iter().map(|f| f.4).sum();
    (0..n)
        .map(|_| {
            let mut pick = rng.random_range(0.0..total);
            let mut face = faces[faces.len() - 1];
            for f in &faces {
                if pick < f.4 {
                    face = *f;
                    break;
                }
                pick -= f.4;
            }
            let (axis, sign, i, j, _) = face;
            let mut p = Point3::origin();
            p[axis] = sign * dims[axis] / 2.0;
            p[i] = rng.random_range(-0.5..=0.5) * dims[i];
            p[j] = rng.random_range(-0.5..=0.5) * dims[j];
            let mut w = pose * p;
            if noise_m > 0.0 {
                for k in 0..3 {
                    // Sum of uniforms: cheap, bounded, close to Gaussian.
                    let u: f64 = (0..4).map(|_| rng.random_range(-1.0..=1.0)).sum::<f64>();
                    w[k] += u * noise_m * (3.0f64 / 4.0).sqrt();
                }
            }
            Point3f::from(w)
        })
        .collect()
}

/// A cloud like the cameras give: `dense` points on the visible faces of the cuboid (all but
/// the bottom), farthest-point sampled down to `n` (even spacing, edges and small faces
/// covered), with noise as in [`cuboid_cloud`]; seeded.
pub fn camera_like_cloud(
    dims: &[f64; 3],
    pose: &Isometry3<f64>,
    n: usize,
    noise_m: f64,
    seed: u64,
) -> Vec<Point3f> {
    let dense = cuboid_cloud(dims, pose, (20 * n).max(1), noise_m, seed);
    farthest_point_sample(&dense, n)
}

/// `n` points of `points` chosen greedily, each the farthest from those already chosen
/// (starting from the first point).
pub fn farthest_point_sample(points: &[Point3f], n: usize) -> Vec<Point3f> {
    if points.len() <= n {
        return points.to_vec();
    }
    let d2 = |a: &Point3f, b: &Point3f| {
        let (dx, dy, dz) = (a.x - b.x, a.y - b.y, a.z - b.z);
        dx * dx + dy * dy + dz * dz
    };
    let mut nearest = vec![f32::INFINITY; points.len()];
    let mut out = Vec::with_capacity(n);
    let mut next = 0;
    for _ in 0..n {
        let chosen = points[next];
        out.push(chosen);
        let mut far = (0, -1.0f32);
        for (i, p) in points.iter().enumerate() {
            nearest[i] = nearest[i].min(d2(p, &chosen));
            if nearest[i] > far.1 {
                far = (i, nearest[i]);
            }
        }
        next = far.0;
    }
    out
}
