//! Seeded synthetic clouds for tests and benchmarks (cuboid surfaces), so every crate that tests
//! against registration draws the same kind of input.

use nalgebra::Point3;
use rand::Rng;

/// `n` points drawn uniformly (by area) on the surface of a cuboid of extents `dims` (m) centred
/// at the origin, axis-aligned.
pub fn cuboid_surface(dims: [f64; 3], n: usize, rng: &mut impl Rng) -> Vec<Point3<f64>> {
    let h = [dims[0] / 2.0, dims[1] / 2.0, dims[2] / 2.0];
    // Face pairs by their normal axis, weighted by area.
    let areas = [dims[1] * dims[2], dims[0] * dims[2], dims[0] * dims[1]];
    let total: f64 = areas.iter().sum();
    (0..n)
        .map(|_| {
            let mut pick = rng.random_range(0.0..total);
            let mut axis = 2;
            for (k, a) in areas.iter().enumerate() {
                if pick < *a {
                    axis = k;
                    break;
                }
                pick -= a;
            }
            let mut p = [0.0; 3];
            for (k, v) in p.iter_mut().enumerate() {
                *v = if k == axis {
                    if rng.random_bool(0.5) { h[k] } else { -h[k] }
                } else {
                    rng.random_range(-h[k]..=h[k])
                };
            }
            Point3::new(p[0], p[1], p[2])
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn points_lie_on_the_surface() {
        let dims = [0.1, 0.06, 0.04];
        let pts = cuboid_surface(dims, 2000, &mut ChaCha8Rng::seed_from_u64(5));
        assert_eq!(pts.len(), 2000);
        for p in &pts {
            let on_face = (0..3).any(|k| (p[k].abs() - dims[k] / 2.0).abs() < 1e-12);
            let inside = (0..3).all(|k| p[k].abs() <= dims[k] / 2.0 + 1e-12);
            assert!(on_face && inside, "{p}");
        }
    }
}
