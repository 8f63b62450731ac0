//! Farthest-point sampling of a cloud.

use rayon::prelude::*;
use shared_types::messages::Point3f;

/// Clouds at least this large are swept in parallel.
const PARALLEL_MIN_POINTS: usize = 32 * 1024;

/// Indices of `n` points chosen by farthest-point sampling: the first is the point farthest
/// from the centroid, each next one the point farthest from those chosen so far (ties go to the
/// lowest index, so the result is deterministic). All indices, in order, when the cloud has at
/// most `n` points. Points are expected finite.
pub fn farthest_point_indices(points: &[Point3f], n: usize) -> Vec<usize> {
    if n >= points.len() {
        return (0..points.len()).collect();
    }
    if n == 0 {
        return Vec::new();
    }
    let cloud = Soa::new(points);
    let len = points.len() as f64;
    let mean = |c: &[f32]| (c.iter().map(|v| *v as f64).sum::<f64>() / len) as f32;
    let centroid = [mean(&cloud.x), mean(&cloud.y), mean(&cloud.z)];
    let mut min_d2 = vec![f32::INFINITY; points.len()];
    let mut next = sweep(&cloud, &mut min_d2, 0, centroid);
    min_d2.fill(f32::INFINITY);
    let mut chosen = Vec::with_capacity(n);
    for _ in 0..n {
        chosen.push(next);
        // Never again, even where duplicates leave every distance at 0.
        min_d2[next] = f32::NEG_INFINITY;
        let q = [cloud.x[next], cloud.y[next], cloud.z[next]];
        next = if points.len() >= PARALLEL_MIN_POINTS {
            let chunk = points
                .len()
                .div_ceil(rayon::current_num_threads().max(1) * 4)
                .next_multiple_of(LANES);
            min_d2
                .par_chunks_mut(chunk)
                .enumerate()
                .map(|(i, d)| {
                    let at = i * chunk;
                    let part = cloud.slice(at, d.len());
                    let best = sweep(&part, d, at, q);
                    (best, d[best - at])
                })
                .reduce(|| (usize::MAX, f32::NEG_INFINITY), better)
                .0
        } else {
            sweep(&cloud, &mut min_d2, 0, q)
        };
    }
    chosen
}

/// `n` points chosen by farthest-point sampling (see [`farthest_point_indices`]); all points
/// when the cloud has at most `n`.
pub fn farthest_point_sample(points: &[Point3f], n: usize) -> Vec<Point3f> {
    farthest_point_indices(points, n)
        .into_iter()
        .map(|i| points[i])
        .collect()
}

/// Coordinates split by axis, so the sweep vectorises.
struct Soa<'a> {
    x: std::borrow::Cow<'a, [f32]>,
    y: std::borrow::Cow<'a, [f32]>,
    z: std::borrow::Cow<'a, [f32]>,
}

impl<'a> Soa<'a> {
    fn new(points: &[Point3f]) -> Soa<'static> {
        Soa {
            x: points.iter().map(|p| p.x).collect::<Vec<_>>().into(),
            y: points.iter().map(|p| p.y).collect::<Vec<_>>().into(),
            z: points.iter().map(|p| p.z).collect::<Vec<_>>().into(),
        }
    }

    fn slice(&'a self, at: usize, len: usize) -> Soa<'a> {
        Soa {
            x: (&self.x[at..at + len]).into(),
            y: (&self.y[at..at + len]).into(),
            z: (&self.z[at..at + len]).into(),
        }
    }
}

/// Width of the sweep's independent running maxima (lets the compiler use SIMD).
const LANES: usize = 8;

/// Lowers each `min_d2` to the squared distance to `q` and returns the index (plus `offset`)
/// of the largest, the lowest index on ties.
fn sweep(cloud: &Soa<'_>, min_d2: &mut [f32], offset: usize, q: [f32; 3]) -> usize {
    let mut lanes = [f32::NEG_INFINITY; LANES];
    let body = min_d2.len() / LANES * LANES;
    let (head, tail) = min_d2.split_at_mut(body);
    let chunks = head
        .chunks_exact_mut(LANES)
        .zip(cloud.x.chunks_exact(LANES))
        .zip(cloud.y.chunks_exact(LANES))
        .zip(cloud.z.chunks_exact(LANES));
    for (((d, x), y), z) in chunks {
        for j in 0..LANES {
            let (dx, dy, dz) = (x[j] - q[0], y[j] - q[1], z[j] - q[2]);
            let e = dx * dx + dy * dy + dz * dz;
            // Plain comparisons (not f32::min/max) so this compiles to packed min/max.
            let m = if e < d[j] { e } else { d[j] };
            d[j] = m;
            lanes[j] = if m > lanes[j] { m } else { lanes[j] };
        }
    }
    let mut max = lanes.iter().fold(f32::NEG_INFINITY, |a, b| a.max(*b));
    for (j, d) in tail.iter_mut().enumerate() {
        let i = body + j;
        let (dx, dy, dz) = (cloud.x[i] - q[0], cloud.y[i] - q[1], cloud.z[i] - q[2]);
        *d = d.min(dx * dx + dy * dy + dz * dz);
        max = max.max(*d);
    }
    min_d2.iter().position(|d| *d == max).unwrap_or(0) + offset
}

/// The farther of two candidates, the lower index on ties.
fn better(a: (usize, f32), b: (usize, f32)) -> (usize, f32) {
    if b.1 > a.1 || (b.1 == a.1 && b.0 < a.0) {
        b
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn box_cloud(n: usize, seed: u64) -> Vec<Point3f> {
        // Dense, uneven samples on the surface of a 0.1 × 0.06 × 0.04 box.
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let h = [0.05f32, 0.03, 0.02];
        (0..n)
            .map(|_| {
                let mut p = [0.0f32; 3];
                for k in 0..3 {
                    p[k] = rng.random_range(-h[k]..h[k]);
                }
                let axis = rng.random_range(0..3);
                p[axis] = if rng.random_bool(0.5) {
                    h[axis]
                } else {
                    -h[axis]
                };
                // Crowd one corner so uniform subsets are uneven.
                if rng.random_bool(0.5) {
                    for k in 0..3 {
                        if k != axis {
                            p[k] = h[k] - (h[k] + p[k]) * 0.1;
                        }
                    }
                }
                Point3f::new(p[0] + 0.4, p[1], p[2] + 0.02)
            })
            .collect()
    }

    fn min_pairwise(points: &[Point3f]) -> f32 {
        let mut m = f32::INFINITY;
        for (i, a) in points.iter().enumerate() {
            for b in &points[i + 1..] {
                m = m.min(((a.x - b.x).powi(2) + (a.y - b.y).powi(2) + (a.z - b.z).powi(2)).sqrt());
            }
        }
        m
    }

    #[test]
    fn returns_n_distinct_points_deterministically() {
        let cloud = box_cloud(5000, 1);
        let idx = farthest_point_indices(&cloud, 100);
        assert_eq!(idx.len(), 100);
        let mut sorted = idx.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), 100, "indices repeat");
        assert_eq!(idx, farthest_point_indices(&cloud, 100));
        assert_eq!(
            farthest_point_sample(&cloud, 100),
            idx.iter().map(|i| cloud[*i]).collect::<Vec<_>>()
        );
    }

    #[test]
    fn spreads_better_than_a_random_subset() {
        let cloud = box_cloud(5000, 2);
        let fps = farthest_point_sample(&cloud, 100);
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let random: Vec<Point3f> = (0..100)
            .map(|_| cloud[rng.random_range(0..cloud.len())])
            .collect();
        let (a, b) = (min_pairwise(&fps), min_pairwise(&random));
        assert!(a > 3.0 * b.max(1e-6), "fps min distance {a} vs random {b}");
        assert!(a > 0.005, "fps min distance {a}");
    }

    #[test]
    fn duplicates_never_repeat_an_index() {
        let a = Point3f::new(0.0, 0.0, 0.0);
        let cloud = vec![a, a, a, Point3f::new(1.0, 0.0, 0.0), a];
        let idx = farthest_point_indices(&cloud, 4);
        let mut sorted = idx.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), 4, "{idx:?}");
        assert_eq!(idx[0], 3, "the point farthest from the centroid starts");
    }

    #[test]
    fn small_and_empty_clouds() {
        let cloud = box_cloud(10, 3);
        assert_eq!(farthest_point_sample(&cloud, 100), cloud);
        assert_eq!(farthest_point_sample(&cloud, 10), cloud);
        assert!(farthest_point_sample(&cloud, 0).is_empty());
        assert!(farthest_point_sample(&[], 5).is_empty());
    }

    #[test]
    fn parallel_sweep_matches_serial() {
        let cloud = box_cloud(PARALLEL_MIN_POINTS + 1000, 4);
        let par = farthest_point_indices(&cloud, 20);
        // Serial reference.
        let soa = Soa::new(&cloud);
        let mut d = vec![f32::INFINITY; cloud.len()];
        let mut next = par[0];
        let mut serial = Vec::new();
        for _ in 0..20 {
            serial.push(next);
            next = sweep(&soa, &mut d, 0, cloud[next].into());
        }
        assert_eq!(par, serial);
    }
}
