//! Depth noise: Gaussian along each ray, `sigma = base + quad · depth²`, reproducible.
//!
//! Every image row of every view draws from its own generator, seeded from the rig seed, the
//! frame seed, the view index and the row, so the noise does not depend on how rows are spread
//! over threads.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// The depth noise model of a camera rig.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthNoise {
    base_m: f64,
    quad_per_m2: f64,
    seed: u64,
}

impl DepthNoise {
    /// Noise with `sigma = base_m + quad_per_m2 · depth²`, seeded by `seed`.
    pub fn new(base_m: f64, quad_per_m2: f64, seed: u64) -> DepthNoise {
        DepthNoise {
            base_m,
            quad_per_m2,
            seed,
        }
    }

    /// Standard deviation (m) of the depth noise at `depth_m`.
    pub fn sigma_m(&self, depth_m: f64) -> f64 {
        self.base_m + self.quad_per_m2 * depth_m * depth_m
    }

    /// The noise of one view in one frame.
    pub fn for_view(&self, frame_seed: u64, view_index: usize) -> ViewNoise {
        ViewNoise {
            noise: *self,
            view_seed: splitmix64(
                splitmix64(splitmix64(self.seed) ^ frame_seed) ^ view_index as u64,
            ),
        }
    }
}

/// The noise of one view in one frame: hands out a generator per image row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewNoise {
    noise: DepthNoise,
    view_seed: u64,
}

impl ViewNoise {
    /// The generator of image row `row`.
    pub fn row(&self, row: usize) -> RowNoise {
        RowNoise {
            base_m: self.noise.base_m as f32,
            quad_per_m2: self.noise.quad_per_m2 as f32,
            rng: ChaCha8Rng::seed_from_u64(splitmix64(self.view_seed ^ splitmix64(row as u64))),
        }
    }
}

/// The noise generator of one image row.
#[derive(Debug, Clone)]
pub struct RowNoise {
    base_m: f32,
    quad_per_m2: f32,
    rng: ChaCha8Rng,
}

impl RowNoise {
    /// A measured depth for the true depth `depth_m`.
    #[inline]
    pub fn perturb(&mut self, depth_m: f32) -> f32 {
        let n: f32 = self.rng.sample(StandardNormal);
        depth_m + (self.base_m + self.quad_per_m2 * depth_m * depth_m) * n
    }
}

/// SplitMix64's finaliser: spreads nearby seeds over the whole 64-bit range.
fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_are_reproducible_and_distinct() {
        let noise = DepthNoise::new(0.0025, 0.00025, 7);
        let draw = |frame: u64, view: usize, row: usize| {
            let mut r = noise.for_view(frame, view).row(row);
            (0..4).map(|_| r.perturb(0.8)).collect::<Vec<_>>()
        };
        assert_eq!(draw(1, 0, 5), draw(1, 0, 5));
        assert_ne!(draw(1, 0, 5), draw(2, 0, 5));
        assert_ne!(draw(1, 0, 5), draw(1, 1, 5));
        assert_ne!(draw(1, 0, 5), draw(1, 0, 6));
        assert_ne!(draw(1, 0, 5), {
            let mut r = DepthNoise::new(0.0025, 0.00025, 8).for_view(1, 0).row(5);
            (0..4).map(|_| r.perturb(0.8)).collect::<Vec<_>>()
        });
    }

    #[test]
    fn spread_matches_sigma() {
        let noise = DepthNoise::new(0.002, 0.001, 3);
        let sigma = noise.sigma_m(0.9);
        let mut r = noise.for_view(0, 0).row(0);
        let n = 20_000;
        let d: Vec<f64> = (0..n).map(|_| r.perturb(0.9) as f64 - 0.9).collect();
        let mean = d.iter().sum::<f64>() / n as f64;
        let sd = (d.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n as f64).sqrt();
        assert!(mean.abs() < 4.0 * sigma / (n as f64).sqrt(), "mean {mean}");
        assert!((sd / sigma - 1.0).abs() < 0.03, "sd {sd} vs sigma {sigma}");
    }
}
