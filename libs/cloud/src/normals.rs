//! Surface normals of a point cloud by principal component analysis of each point's k nearest
//! neighbours (the eigenvector of the smallest covariance eigenvalue).

use nalgebra::{Matrix3, Point3, Unit, Vector3};

use crate::kdtree::PointTree;

/// Neighbours per normal when the caller has no better choice.
pub const DEFAULT_NORMAL_NEIGHBOURS: usize = 10;

/// The PCA normal of the points with indices `neighbours` (unoriented: its sign is arbitrary).
/// Fewer than 3 points, or all on a line, give the least-spread direction of what is there
/// (for fewer than 2 points: +z).
pub fn pca_normal(
    points: &[Point3<f64>],
    neighbours: impl IntoIterator<Item = usize>,
) -> Unit<Vector3<f64>> {
    let mut sum = Vector3::zeros();
    let mut outer = Matrix3::zeros();
    let mut n = 0usize;
    for i in neighbours {
        let p = points[i].coords;
        sum += p;
        outer += p * p.transpose();
        n += 1;
    }
    if n < 2 {
        return Vector3::z_axis();
    }
    let mean = sum / n as f64;
    let cov = outer / n as f64 - mean * mean.transpose();
    smallest_eigenvector(&cov)
}

/// The unit eigenvector of the smallest eigenvalue of a symmetric 3×3 matrix.
pub(crate) fn smallest_eigenvector(m: &Matrix3<f64>) -> Unit<Vector3<f64>> {
    let eig = m.symmetric_eigen();
    let k = eig.eigenvalues.imin();
    let v = eig.eigenvectors.column(k).into_owned();
    Unit::try_new(v, 1e-12).unwrap_or_else(Vector3::z_axis)
}

/// One unoriented normal per point of `points` (the cloud `tree` was built from), from its `k`
/// nearest neighbours (itself included).
pub fn estimate_normals(
    points: &[Point3<f64>],
    tree: &PointTree,
    k: usize,
) -> Vec<Unit<Vector3<f64>>> {
    points
        .iter()
        .map(|p| {
            pca_normal(
                points,
                tree.nearest_k(p, k.max(3)).into_iter().map(|n| n.index),
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::cuboid_surface;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn cuboid_face_normals_point_along_the_face_axis() {
        let dims = [0.2, 0.15, 0.1];
        let pts = cuboid_surface(dims, 3000, &mut ChaCha8Rng::seed_from_u64(9));
        let tree = PointTree::new(&pts).unwrap();
        let normals = estimate_normals(&pts, &tree, DEFAULT_NORMAL_NEIGHBOURS);
        // Points well inside a face (away from edges) have the face's normal.
        let mut checked = 0;
        for (p, n) in pts.iter().zip(&normals) {
            let axis = (0..3)
                .find(|&k| (p[k].abs() - dims[k] / 2.0).abs() < 1e-12)
                .unwrap();
            let interior = (0..3)
                .filter(|&k| k != axis)
                .all(|k| p[k].abs() < dims[k] / 2.0 - 0.03);
            if interior {
                assert!(n[axis].abs() > 0.99, "{p} {n:?}");
                checked += 1;
            }
        }
        assert!(checked > 500);
    }

    #[test]
    fn degenerate_neighbourhoods_give_a_unit_vector() {
        let pts = [Point3::origin(), Point3::new(1.0, 0.0, 0.0)];
        assert!((pca_normal(&pts, [0]).norm() - 1.0).abs() < 1e-12);
        let n = pca_normal(&pts, [0, 1]);
        assert!(n.x.abs() < 1e-9);
    }
}
