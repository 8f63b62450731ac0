//! Nearest-neighbour queries over a point cloud: a thin, nalgebra-speaking wrapper of kiddo's
//! immutable kd-tree with the squared Euclidean metric.

use std::num::NonZeroUsize;

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::Point3;
use thiserror::Error;

/// Why a [`PointTree`] could not be built.
#[derive(Debug, Error, PartialEq)]
pub enum KdTreeError {
    /// A coordinate is NaN or infinite.
    #[error("point {index} is not finite")]
    NonFinite {
        /// Index of the offending point.
        index: usize,
    },
    /// The cloud holds more points than the tree can index.
    #[error("{len} points exceed the kd-tree's capacity")]
    TooLarge {
        /// Points given.
        len: usize,
    },
    /// kiddo refused the input.
    #[error("kd-tree construction failed: {detail}")]
    Construction {
        /// kiddo's reason.
        detail: String,
    },
}

/// A neighbour found by a query: its index in the cloud the tree was built from and its squared
/// distance to the query point (m²).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Neighbour {
    /// Index into the cloud.
    pub index: usize,
    /// Squared distance (m²).
    pub distance_sq: f64,
}

/// An immutable kd-tree over a cloud of 3-D points; items are the points' indices.
///
/// ```
/// use nalgebra::Point3;
/// use cloud::kdtree::PointTree;
/// let cloud = [Point3::new(0.0, 0.0, 0.0), Point3::new(1.0, 0.0, 0.0)];
/// let tree = PointTree::new(&cloud).unwrap();
/// assert_eq!(tree.nearest(&Point3::new(0.9, 0.1, 0.0)).unwrap().index, 1);
/// ```
pub struct PointTree {
    tree: Option<ImmutableKdTree<f64, 3>>,
    len: usize,
}

impl PointTree {
    /// Builds the tree over `points` (an empty cloud gives a tree that finds nothing).
    pub fn new(points: &[Point3<f64>]) -> Result<Self, KdTreeError> {
        if let Some(index) = points.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
            return Err(KdTreeError::NonFinite { index });
        }
        if points.len() >= u32::MAX as usize {
            return Err(KdTreeError::TooLarge { len: points.len() });
        }
        if points.is_empty() {
            return Ok(PointTree { tree: None, len: 0 });
        }
        let coords: Vec<[f64; 3]> = points.iter().map(|p| [p.x, p.y, p.z]).collect();
        let tree =
            ImmutableKdTree::new_from_slice(&coords).map_err(|e| KdTreeError::Construction {
                detail: format!("{e:?}"),
            })?;
        Ok(PointTree {
            tree: Some(tree),
            len: points.len(),
        })
    }

    /// Points in the tree.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the tree is empty.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The nearest point to `query`, `None` for an empty tree.
    pub fn nearest(&self, query: &Point3<f64>) -> Option<Neighbour> {
        let tree = self.tree.as_ref()?;
        let found = tree
            .query(&[query.x, query.y, query.z])
            .nearest_one::<SquaredEuclidean<f64>>()
            .execute();
        Some(Neighbour {
            index: found.item as usize,
            distance_sq: found.distance,
        })
    }

    /// The `k` nearest points to `query`, nearest first (fewer if the tree is smaller).
    pub fn nearest_k(&self, query: &Point3<f64>, k: usize) -> Vec<Neighbour> {
        let (Some(tree), Some(k)) = (self.tree.as_ref(), NonZeroUsize::new(k)) else {
            return Vec::new();
        };
        tree.query(&[query.x, query.y, query.z])
            .nearest_n::<SquaredEuclidean<f64>>(k)
            .execute()
            .into_iter()
            .map(|r| Neighbour {
                index: r.item as usize,
                distance_sq: r.distance,
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn cloud(n: usize, seed: u64) -> Vec<Point3<f64>> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| {
                Point3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                )
            })
            .collect()
    }

    fn brute(points: &[Point3<f64>], q: &Point3<f64>) -> (usize, f64) {
        points
            .iter()
            .enumerate()
            .map(|(i, p)| (i, (p - q).norm_squared()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap()
    }

    #[test]
    fn nearest_matches_brute_force() {
        let points = cloud(1000, 1);
        let tree = PointTree::new(&points).unwrap();
        assert_eq!(tree.len(), 1000);
        for q in cloud(200, 2) {
            let got = tree.nearest(&q).unwrap();
            let (i, d) = brute(&points, &q);
            assert_eq!(got.index, i);
            assert!((got.distance_sq - d).abs() < 1e-12);
        }
    }

    #[test]
    fn nearest_k_is_sorted_and_exact() {
        let points = cloud(500, 3);
        let tree = PointTree::new(&points).unwrap();
        let q = Point3::new(0.1, -0.2, 0.3);
        let got = tree.nearest_k(&q, 8);
        assert_eq!(got.len(), 8);
        let mut all: Vec<f64> = points.iter().map(|p| (p - q).norm_squared()).collect();
        all.sort_by(f64::total_cmp);
        for (g, d) in got.iter().zip(&all) {
            assert!((g.distance_sq - d).abs() < 1e-12);
        }
        assert_eq!(tree.nearest_k(&q, 0).len(), 0);
        assert_eq!(
            PointTree::new(&points[..3]).unwrap().nearest_k(&q, 8).len(),
            3
        );
    }

    #[test]
    fn empty_and_non_finite_clouds() {
        let tree = PointTree::new(&[]).unwrap();
        assert!(tree.is_empty());
        assert!(tree.nearest(&Point3::origin()).is_none());
        let bad = [Point3::origin(), Point3::new(f64::NAN, 0.0, 0.0)];
        assert_eq!(
            PointTree::new(&bad).err(),
            Some(KdTreeError::NonFinite { index: 1 })
        );
    }
}
