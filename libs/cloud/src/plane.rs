//! Planes in a point cloud: RANSAC with least-squares refinement, and sequential segmentation of
//! several planes (the heuristic and uniform samplers' face finder, `docs/architecture.md` §11).
//!
//! Indices in a [`Plane`]'s inliers always refer to the slice passed in. Non-finite points are
//! never inliers.

use nalgebra::{Point3, Unit, Vector3};
use rand::Rng;
use rand::seq::index::sample;

use crate::normals::pca_normal;

/// RANSAC draws at most this many 3-point hypotheses per plane.
pub const MAX_RANSAC_ITERATIONS: usize = 1000;
/// RANSAC stops early once a better plane would have been found with this probability.
pub const RANSAC_CONFIDENCE: f64 = 0.999;

/// A plane `normal · p = offset` and the indices of the points within the threshold of it.
///
/// The normal points away from the centroid of the cloud it was fitted in (outward for a face
/// of a convex object).
#[derive(Debug, Clone, PartialEq)]
pub struct Plane {
    /// Unit normal.
    pub normal: Unit<Vector3<f64>>,
    /// Signed offset along the normal (m): points on the plane satisfy `normal · p = offset`.
    pub offset: f64,
    /// Indices (into the fitted slice) of the inlier points, ascending.
    pub inliers: Vec<usize>,
}

impl Plane {
    /// Signed distance of `p` to the plane (m), positive on the normal's side.
    pub fn signed_distance(&self, p: &Point3<f64>) -> f64 {
        self.normal.dot(&p.coords) - self.offset
    }

    /// Centroid of the plane's inliers in `points` (the slice it was fitted in); the origin for
    /// a plane without inliers.
    pub fn inlier_centroid(&self, points: &[Point3<f64>]) -> Point3<f64> {
        if self.inliers.is_empty() {
            return Point3::origin();
        }
        let sum = self
            .inliers
            .iter()
            .fold(Vector3::zeros(), |a, &i| a + points[i].coords);
        Point3::from(sum / self.inliers.len() as f64)
    }
}

fn finite(p: &Point3<f64>) -> bool {
    p.iter().all(|v| v.is_finite())
}

/// Indices of the points within `threshold_m` of `normal · p = offset`.
fn inliers_of(
    points: &[Point3<f64>],
    normal: &Vector3<f64>,
    offset: f64,
    threshold_m: f64,
) -> Vec<usize> {
    points
        .iter()
        .enumerate()
        .filter(|(_, p)| (normal.dot(&p.coords) - offset).abs() <= threshold_m)
        .map(|(i, _)| i)
        .collect()
}

/// Least-squares plane (PCA) through `indices` of `points`: (normal, offset).
fn least_squares(points: &[Point3<f64>], indices: &[usize]) -> (Unit<Vector3<f64>>, f64) {
    let normal = pca_normal(points, indices.iter().copied());
    let c = indices
        .iter()
        .fold(Vector3::zeros(), |a, &i| a + points[i].coords)
        / indices.len().max(1) as f64;
    (normal, normal.dot(&c))
}

/// The plane with the most inliers within `threshold_m` (m) of `points`, by RANSAC over random
/// 3-point hypotheses (at most [`MAX_RANSAC_ITERATIONS`], fewer once [`RANSAC_CONFIDENCE`] is
/// reached), refined by least squares on its inliers (the inlier set is recomputed after the
/// refinement). `None` if fewer than 3 finite points, all collinear, or `threshold_m` is not
/// positive.
///
/// ```
/// use nalgebra::Point3;
/// use rand::SeedableRng;
/// let points: Vec<Point3<f64>> = (0..100)
///     .map(|i| Point3::new((i % 10) as f64 * 0.01, (i / 10) as f64 * 0.01, 0.2))
///     .collect();
/// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
/// let plane = cloud::plane::fit_plane(&points, 0.005, &mut rng).unwrap();
/// assert_eq!(plane.inliers.len(), 100);
/// assert!((plane.normal.z.abs() - 1.0).abs() < 1e-9);
/// ```
pub fn fit_plane(points: &[Point3<f64>], threshold_m: f64, rng: &mut impl Rng) -> Option<Plane> {
    if threshold_m.is_nan() || threshold_m <= 0.0 {
        return None;
    }
    let candidates: Vec<usize> = (0..points.len()).filter(|&i| finite(&points[i])).collect();
    if candidates.len() < 3 {
        return None;
    }
    let mut best: Option<(Vector3<f64>, f64, usize)> = None;
    let mut needed = MAX_RANSAC_ITERATIONS;
    let mut draw = 0;
    while draw < needed {
        draw += 1;
        let pick = sample(rng, candidates.len(), 3);
        let [a, b, c] = [0, 1, 2].map(|k| points[candidates[pick.index(k)]]);
        let Some(normal) = Unit::try_new((b - a).cross(&(c - a)), 1e-12) else {
            continue;
        };
        let offset = normal.dot(&a.coords);
        let count = candidates
            .iter()
            .filter(|&&i| (normal.dot(&points[i].coords) - offset).abs() <= threshold_m)
            .count();
        if best.is_none_or(|(_, _, n)| count > n) {
            best = Some((normal.into_inner(), offset, count));
            let w = count as f64 / candidates.len() as f64;
            let miss = 1.0 - w.powi(3);
            needed = if miss <= f64::EPSILON {
                draw
            } else {
                let k = (1.0 - RANSAC_CONFIDENCE).ln() / miss.ln();
                (k.ceil() as usize).clamp(draw, MAX_RANSAC_ITERATIONS)
            };
        }
    }
    let (normal, offset, _) = best?;
    let mut inliers = inliers_of(points, &normal, offset, threshold_m);
    let (mut normal, mut offset) = least_squares(points, &inliers);
    // A refinement may gain or lose a few boundary points; a second pass settles them.
    for _ in 0..2 {
        let again = inliers_of(points, &normal, offset, threshold_m);
        if again == inliers || again.len() < 3 {
            break;
        }
        inliers = again;
        (normal, offset) = least_squares(points, &inliers);
    }
    // Orient away from the cloud's centroid.
    let centroid = candidates
        .iter()
        .fold(Vector3::zeros(), |a, &i| a + points[i].coords)
        / candidates.len() as f64;
    if normal.dot(&centroid) > offset {
        normal = -normal;
        offset = -offset;
    }
    Some(Plane {
        normal,
        offset,
        inliers,
    })
}

/// Up to `max_planes` planes found one after another: each [`fit_plane`] on the points not yet
/// claimed, its inliers then removed. Stops early when a plane has fewer than `min_inliers`
/// inliers (that plane is not returned) or too few points remain. Inlier indices refer to
/// `points`; a point belongs to at most one plane, and normals point away from the centroid of
/// the whole cloud.
pub fn segment_planes(
    points: &[Point3<f64>],
    threshold_m: f64,
    min_inliers: usize,
    max_planes: usize,
    rng: &mut impl Rng,
) -> Vec<Plane> {
    let finite_idx: Vec<usize> = (0..points.len()).filter(|&i| finite(&points[i])).collect();
    let centroid = finite_idx
        .iter()
        .fold(Vector3::zeros(), |a, &i| a + points[i].coords)
        / finite_idx.len().max(1) as f64;
    let mut remaining = finite_idx;
    let mut planes = Vec::new();
    while planes.len() < max_planes && remaining.len() >= min_inliers.max(3) {
        let subset: Vec<Point3<f64>> = remaining.iter().map(|&i| points[i]).collect();
        let Some(mut plane) = fit_plane(&subset, threshold_m, rng) else {
            break;
        };
        if plane.inliers.len() < min_inliers.max(1) {
            break;
        }
        let mut claimed = vec![false; remaining.len()];
        for &k in &plane.inliers {
            claimed[k] = true;
        }
        plane.inliers = plane.inliers.iter().map(|&k| remaining[k]).collect();
        if plane.normal.dot(&centroid) > plane.offset {
            plane.normal = -plane.normal;
            plane.offset = -plane.offset;
        }
        remaining = remaining
            .iter()
            .zip(&claimed)
            .filter(|(_, c)| !**c)
            .map(|(&i, _)| i)
            .collect();
        planes.push(plane);
    }
    planes
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::cuboid_surface;
    use nalgebra::{Isometry3, Translation3, UnitQuaternion};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn fit_plane_finds_a_noisy_plane_among_outliers() {
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let normal = Unit::new_normalize(Vector3::new(0.2, -0.3, 1.0));
        let offset = 0.05;
        let (u, v) = {
            let u = normal.cross(&Vector3::x()).normalize();
            (u, normal.cross(&u))
        };
        let mut points: Vec<Point3<f64>> = (0..300)
            .map(|_| {
                let (a, b) = (rng.random_range(-0.1..0.1), rng.random_range(-0.1..0.1));
                let e = rng.random_range(-0.001..0.001);
                Point3::from(normal.into_inner() * (offset + e) + u * a + v * b)
            })
            .collect();
        for _ in 0..100 {
            points.push(Point3::new(
                rng.random_range(-0.1..0.1),
                rng.random_range(-0.1..0.1),
                rng.random_range(0.1..0.3),
            ));
        }
        let plane = fit_plane(&points, 0.003, &mut rng).unwrap();
        assert!(plane.normal.dot(&normal).abs() > 0.9999, "{plane:?}");
        assert!((plane.offset.abs() - offset).abs() < 5e-4);
        let true_inliers = plane.inliers.iter().filter(|&&i| i < 300).count();
        assert_eq!(true_inliers, 300);
        assert!(plane.inliers.len() < 310, "{}", plane.inliers.len());
        for &i in &plane.inliers {
            assert!(plane.signed_distance(&points[i]).abs() <= 0.003);
        }
    }

    #[test]
    fn fit_plane_is_reproducible_with_the_same_seed() {
        let pts = cuboid_surface([0.1, 0.1, 0.1], 300, &mut ChaCha8Rng::seed_from_u64(1));
        let a = fit_plane(&pts, 0.005, &mut ChaCha8Rng::seed_from_u64(2));
        let b = fit_plane(&pts, 0.005, &mut ChaCha8Rng::seed_from_u64(2));
        assert_eq!(a, b);
    }

    #[test]
    fn degenerate_inputs_give_none() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let line: Vec<Point3<f64>> = (0..10).map(|i| Point3::new(i as f64, 0.0, 0.0)).collect();
        assert!(fit_plane(&line, 0.01, &mut rng).is_none());
        assert!(fit_plane(&line[..2], 0.01, &mut rng).is_none());
        let nan = [Point3::new(f64::NAN, 0.0, 0.0); 5];
        assert!(fit_plane(&nan, 0.01, &mut rng).is_none());
        let pts = cuboid_surface([0.1, 0.1, 0.1], 50, &mut rng);
        assert!(fit_plane(&pts, 0.0, &mut rng).is_none());
        assert!(segment_planes(&[], 0.005, 10, 6, &mut rng).is_empty());
    }

    /// Sequential RANSAC finds the six faces of a posed cuboid, each with an outward normal along
    /// a box axis and disjoint inlier sets.
    #[test]
    fn segment_planes_finds_the_six_faces_of_a_cuboid() {
        let dims = [0.12, 0.08, 0.06];
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let pose = Isometry3::from_parts(
            Translation3::new(0.4, -0.05, 0.03),
            UnitQuaternion::from_euler_angles(0.0, 0.0, 0.6),
        );
        let pts: Vec<Point3<f64>> = cuboid_surface(dims, 1500, &mut rng)
            .iter()
            .map(|p| pose * p)
            .collect();
        let planes = segment_planes(&pts, 0.002, 40, 10, &mut rng);
        assert_eq!(
            planes.len(),
            6,
            "{:?}",
            planes.iter().map(|p| p.inliers.len()).collect::<Vec<_>>()
        );
        let mut seen = vec![false; pts.len()];
        let mut axes = Vec::new();
        for plane in &planes {
            for &i in &plane.inliers {
                assert!(!seen[i], "point {i} in two planes");
                seen[i] = true;
            }
            let local = pose.rotation.inverse() * plane.normal.into_inner();
            let axis = local.iamax();
            assert!(local[axis].abs() > 0.999, "{local}");
            // Outward: the face centre lies along the normal from the box centre.
            let c = plane.inlier_centroid(&pts);
            assert!(
                plane
                    .normal
                    .dot(&(c - Point3::from(pose.translation.vector)))
                    > 0.0
            );
            axes.push((axis, local[axis] > 0.0));
        }
        axes.sort();
        axes.dedup();
        assert_eq!(axes.len(), 6);
        assert!(segment_planes(&pts, 0.002, 40, 2, &mut rng).len() == 2);
    }
}
