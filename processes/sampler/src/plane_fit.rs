//! Plane RANSAC over a small cloud, shaped like `registration::plane` (`Plane`, `fit_plane`,
//! `segment_planes`) so the samplers switch to that module once it is available.

use nalgebra::{Matrix3, Point3, SymmetricEigen, Unit, Vector3};
use rand::Rng;

/// A plane `normal · p = offset` and the indices of the points within the inlier threshold.
#[derive(Debug, Clone, PartialEq)]
pub struct Plane {
    /// Unit normal (sign arbitrary).
    pub normal: Unit<Vector3<f64>>,
    /// Offset along the normal (m).
    pub offset: f64,
    /// Indices of the inlier points.
    pub inliers: Vec<usize>,
}

impl Plane {
    /// Signed distance of `p` from the plane (m).
    pub fn distance(&self, p: &Point3<f64>) -> f64 {
        self.normal.dot(&p.coords) - self.offset
    }
}

/// The least-squares plane through `points` (normal = the smallest principal axis); `None` for
/// fewer than three points or collinear points. `inliers` lists every point.
pub fn fit_plane(points: &[Point3<f64>]) -> Option<Plane> {
    if points.len() < 3 {
        return None;
    }
    let n = points.len() as f64;
    let c = points.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n;
    let mut cov = Matrix3::zeros();
    for p in points {
        let d = p.coords - c;
        cov += d * d.transpose();
    }
    let eig = SymmetricEigen::new(cov);
    let mut order = [0usize, 1, 2];
    order.sort_by(|a, b| eig.eigenvalues[*a].total_cmp(&eig.eigenvalues[*b]));
    if eig.eigenvalues[order[1]] <= 1e-12 * n {
        return None;
    }
    let normal = Unit::try_new(eig.eigenvectors.column(order[0]).into_owned(), 1e-9)?;
    Some(Plane {
        normal,
        offset: normal.dot(&c),
        inliers: (0..points.len()).collect(),
    })
}

/// Planes found one after another by RANSAC (`iterations` tries of three points each, inliers
/// within `threshold_m`, refined by a least-squares fit), each taking its inliers out of the
/// cloud, until fewer than `min_inliers` points would support the next one or `max_planes` are
/// found. Inlier indices refer to `points`. With `normals` (one per point, sign free), a point
/// is an inlier only if its normal is within `acos(min_cos)` of the plane's, so the points of
/// an edge are not taken by the first of its two faces.
pub fn segment_planes<R: Rng + ?Sized>(
    points: &[Point3<f64>],
    normals: Option<&[Vector3<f64>]>,
    min_cos: f64,
    threshold_m: f64,
    iterations: usize,
    min_inliers: usize,
    max_planes: usize,
    rng: &mut R,
) -> Vec<Plane> {
    let agrees =
        |i: usize, n: &Vector3<f64>| normals.is_none_or(|ns| ns[i].dot(n).abs() >= min_cos);
    let is_inlier = |i: usize, n: &Vector3<f64>, offset: f64| {
        (n.dot(&points[i].coords) - offset).abs() <= threshold_m && agrees(i, n)
    };
    let mut left: Vec<usize> = (0..points.len()).collect();
    let mut planes = Vec::new();
    while planes.len() < max_planes && left.len() >= min_inliers.max(3) {
        let mut best: Option<(Unit<Vector3<f64>>, f64, usize)> = None;
        for _ in 0..iterations {
            let a = points[left[rng.random_range(0..left.len())]];
            let b = points[left[rng.random_range(0..left.len())]];
            let c = points[left[rng.random_range(0..left.len())]];
            let Some(normal) = Unit::try_new((b - a).cross(&(c - a)), 1e-9) else {
                continue;
            };
            let offset = normal.dot(&a.coords);
            let count = left
                .iter()
                .filter(|i| is_inlier(**i, &normal, offset))
                .count();
            if best.is_none_or(|(_, _, n)| count > n) {
                best = Some((normal, offset, count));
            }
        }
        let Some((normal, offset, count)) = best else {
            break;
        };
        if count < min_inliers {
            break;
        }
        let inliers: Vec<usize> = left
            .iter()
            .copied()
            .filter(|i| is_inlier(*i, &normal, offset))
            .collect();
        let pts: Vec<Point3<f64>> = inliers.iter().map(|i| points[*i]).collect();
        // Refine on the inliers; keep the refined plane's inliers if it still has enough.
        let plane = match fit_plane(&pts) {
            Some(fit) => {
                let refined: Vec<usize> = left
                    .iter()
                    .copied()
                    .filter(|i| is_inlier(*i, &fit.normal, fit.offset))
                    .collect();
                if refined.len() >= inliers.len() {
                    Plane {
                        inliers: refined,
                        ..fit
                    }
                } else {
                    Plane {
                        normal,
                        offset,
                        inliers,
                    }
                }
            }
            None => Plane {
                normal,
                offset,
                inliers,
            },
        };
        if plane.inliers.len() < min_inliers {
            break;
        }
        left.retain(|i| !plane.inliers.contains(i));
        planes.push(plane);
    }
    planes
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn finds_the_faces_of_a_box_corner() {
        let mut pts = Vec::new();
        for i in 0..10 {
            for j in 0..10 {
                let (u, v) = (i as f64 * 0.01, j as f64 * 0.01);
                pts.push(Point3::new(u, v, 0.1));
                pts.push(Point3::new(0.2, u, v / 2.0));
            }
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let planes = segment_planes(&pts, None, 0.0, 0.005, 100, 10, 4, &mut rng);
        assert_eq!(planes.len(), 2);
        for p in &planes {
            assert!(p.inliers.len() >= 90);
            let n = p.normal.into_inner();
            assert!(
                n.z.abs() > 0.999 || n.x.abs() > 0.999,
                "{n:?} {}",
                p.inliers.len()
            );
        }
    }

    #[test]
    fn collinear_points_fit_no_plane() {
        let pts: Vec<_> = (0..5).map(|i| Point3::new(i as f64, 0.0, 0.0)).collect();
        assert!(fit_plane(&pts).is_none());
    }
}

/// Per-point normals: the smallest principal axis of each point's `k` nearest neighbours (itself
/// included); sign arbitrary, `z` where the neighbourhood spans no plane.
pub fn point_normals(points: &[Point3<f64>], k: usize) -> Vec<Vector3<f64>> {
    let mut near: Vec<(f64, usize)> = Vec::with_capacity(points.len());
    points
        .iter()
        .map(|p| {
            near.clear();
            near.extend(
                points
                    .iter()
                    .enumerate()
                    .map(|(j, q)| ((q - p).norm_squared(), j)),
            );
            let k = k.min(near.len());
            if k < near.len() {
                near.select_nth_unstable_by(k, |a, b| a.0.total_cmp(&b.0));
            }
            let pts: Vec<Point3<f64>> = near[..k].iter().map(|(_, j)| points[*j]).collect();
            fit_plane(&pts).map_or(Vector3::z(), |pl| pl.normal.into_inner())
        })
        .collect()
}
