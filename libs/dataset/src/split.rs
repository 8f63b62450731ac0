//! The train/test split by object size: disjoint by construction, stable across runs, configs
//! and machines.
//!
//! Rule: every cuboid edge lives on a lattice of [`LATTICE_M`] (5 mm): edge `e` has index
//! `k = round(e / 0.005)`. A size is the sorted triple of its indices `k0 ≤ k1 ≤ k2`; it is a
//! **test** size iff `splitmix64((k0 | (k1 << 16) | (k2 << 32)) ^ SALT) % 5 == 0` (about one
//! size in five; [`splitmix64`] is the SplitMix64 finaliser, [`SALT`] a fixed constant), otherwise a **train** size. The rule ignores the edge order (a box is the same box in
//! any orientation) and depends on no config value, so every tool that draws or judges sizes
//! (data generation, training, evaluation) agrees on it.
//!
//! ```
//! use dataset::split::{Split, is_test_size, split_of};
//! let dims = [0.05, 0.1, 0.15];
//! assert_eq!(is_test_size(&dims), split_of(&dims) == Split::Test);
//! // The order of the edges does not matter.
//! assert_eq!(is_test_size(&dims), is_test_size(&[0.15, 0.05, 0.1]));
//! ```

use rand::Rng;
use serde::Serialize;

/// The size lattice (m): every generated edge is a multiple of it.
pub const LATTICE_M: f64 = 0.005;

/// One size in `MODULUS` is a test size.
pub const MODULUS: u64 = 5;

/// Salt of the hash (fixed forever; changing it reshuffles the split).
pub const SALT: u64 = 0x7270_6f5f_7370_6c74; // "rpo_splt"

/// Salt of the validation hold-out among train sizes (fixed forever, like [`SALT`]).
pub const VALIDATION_SALT: u64 = 0x7270_6f5f_7661_6c69; // "rpo_vali"

/// Which part of the size space.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Split {
    /// Sizes for training (about 4 in 5).
    Train,
    /// Sizes never seen in training (about 1 in 5).
    Test,
}

impl Split {
    /// The name used on the command line and in manifests.
    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Test => "test",
        }
    }
}

/// The split rule in words, as written into manifests.
pub fn rule_description() -> String {
    format!(
        "edges quantised to k = round(edge_m / {LATTICE_M}); sorted k0 <= k1 <= k2; test iff \
         splitmix64((k0 | (k1 << 16) | (k2 << 32)) ^ {SALT:#018x}) % {MODULUS} == 0 \
         (splitmix64(x): z = x + 0x9e3779b97f4a7c15; z = (z ^ z >> 30) * 0xbf58476d1ce4e5b9; \
         z = (z ^ z >> 27) * 0x94d049bb133111eb; z ^ z >> 31, all mod 2^64), else train"
    )
}

/// The lattice index of an edge length.
pub fn lattice_index(edge_m: f64) -> u64 {
    (edge_m / LATTICE_M).round().max(0.0) as u64
}

/// The sorted lattice indices of a size.
pub fn size_key(dims: &[f64; 3]) -> [u64; 3] {
    let mut k = dims.map(lattice_index);
    k.sort_unstable();
    k
}

/// SplitMix64's finaliser: a fixed, well-mixed 64-bit hash.
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The 64-bit key of a size: its sorted lattice indices packed 16 bits each.
fn packed_key(dims: &[f64; 3]) -> u64 {
    let [a, b, c] = size_key(dims);
    (a & 0xffff) | ((b & 0xffff) << 16) | ((c & 0xffff) << 32)
}

/// Whether a cuboid of `dims` (any order, metres) is a test size.
pub fn is_test_size(dims: &[f64; 3]) -> bool {
    splitmix64(packed_key(dims) ^ SALT).is_multiple_of(MODULUS)
}

/// Whether a cuboid of `dims` is held out of training for validation: every test size, and
/// the train sizes whose `splitmix64(key ^ VALIDATION_SALT) % MODULUS == 0` (about one in five).
/// Training validates on object sizes it never trains on without touching the test sizes'
/// role: a model is never fitted to a size it is evaluated on.
pub fn is_validation_size(dims: &[f64; 3]) -> bool {
    is_test_size(dims) || splitmix64(packed_key(dims) ^ VALIDATION_SALT).is_multiple_of(MODULUS)
}

/// The split `dims` belongs to.
pub fn split_of(dims: &[f64; 3]) -> Split {
    if is_test_size(dims) {
        Split::Test
    } else {
        Split::Train
    }
}

/// The lattice edges within `[min_edge_m, max_edge_m]` (inclusive, up to rounding).
pub fn lattice_edges(min_edge_m: f64, max_edge_m: f64) -> Vec<f64> {
    let lo = (min_edge_m / LATTICE_M - 1e-9).ceil().max(1.0) as u64;
    let hi = (max_edge_m / LATTICE_M + 1e-9).floor() as u64;
    (lo..=hi).map(|k| k as f64 * LATTICE_M).collect()
}

/// Draws a size of `split`: each edge uniform on the lattice in `[min_edge_m, max_edge_m]`,
/// redrawn until the size belongs to `split`. `None` when the range holds no lattice edge or no
/// size of that split.
pub fn sample_size<R: Rng + ?Sized>(
    split: Split,
    min_edge_m: f64,
    max_edge_m: f64,
    rng: &mut R,
) -> Option<[f64; 3]> {
    let edges = lattice_edges(min_edge_m, max_edge_m);
    if edges.is_empty() {
        return None;
    }
    // A test size is one in five on average; 10 000 draws missing one means the range is too
    // small to hold any (checked exactly below).
    for _ in 0..10_000 {
        let dims = [0, 1, 2].map(|_| edges[rng.random_range(0..edges.len())]);
        if split_of(&dims) == split {
            return Some(dims);
        }
    }
    let sizes = sizes_of(split, min_edge_m, max_edge_m);
    if sizes.is_empty() {
        return None;
    }
    let mut dims = sizes[rng.random_range(0..sizes.len())];
    // Random edge order, like the draws above.
    for i in (1..3).rev() {
        dims.swap(i, rng.random_range(0..=i));
    }
    Some(dims)
}

/// Every size (sorted triple, ascending) of `split` within the edge range.
pub fn sizes_of(split: Split, min_edge_m: f64, max_edge_m: f64) -> Vec<[f64; 3]> {
    let edges = lattice_edges(min_edge_m, max_edge_m);
    let mut out = Vec::new();
    for (i, a) in edges.iter().enumerate() {
        for (j, b) in edges.iter().enumerate().skip(i) {
            for c in edges.iter().skip(j) {
                let dims = [*a, *b, *c];
                if split_of(&dims) == split {
                    out.push(dims);
                }
            }
        }
    }
    out
}
