//! Iterative closest point: point-to-point (a Kabsch / SVD solve per iteration) and
//! point-to-plane (a linearised small-angle 6×6 solve per iteration against target normals).
//!
//! Both register a `source` cloud onto an [`IcpTarget`] (the target cloud with its kd-tree and,
//! for point-to-plane, its normals, built once and reusable) and return the rigid transform
//! `source → target`.

use nalgebra::{
    Isometry3, Matrix3, Matrix6, Point3, Rotation3, Translation3, Unit, UnitQuaternion, Vector3,
    Vector6,
};
use thiserror::Error;

use crate::kdtree::{KdTreeError, PointTree};
use crate::normals::estimate_normals;

/// Why ICP could not run or went astray.
#[derive(Debug, Error, PartialEq)]
pub enum IcpError {
    /// The source cloud is empty.
    #[error("the source cloud is empty")]
    EmptySource,
    /// The target cloud is empty.
    #[error("the target cloud is empty")]
    EmptyTarget,
    /// A source point is NaN or infinite.
    #[error("source point {index} is not finite")]
    NonFiniteSource {
        /// Index of the offending point.
        index: usize,
    },
    /// The target's kd-tree could not be built.
    #[error("target cloud: {0}")]
    Target(#[source] KdTreeError),
    /// Point-to-plane ICP needs a target built with normals.
    #[error(
        "point-to-plane ICP needs target normals (build the target with IcpTarget::with_normals)"
    )]
    MissingNormals,
    /// An option is out of range.
    #[error("ICP option {field} is {value}, expected {expected}")]
    BadOption {
        /// The option.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The allowed range.
        expected: &'static str,
    },
    /// Too few source points found a partner within the correspondence distance.
    #[error(
        "only {got} correspondences within the maximum distance at iteration {iteration} (need 3)"
    )]
    TooFewCorrespondences {
        /// Correspondences found.
        got: usize,
        /// The iteration (0 = before the first update).
        iteration: usize,
    },
}

/// ICP stopping rules and outlier gate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IcpOptions {
    /// Iterations at most (≥ 1).
    pub max_iterations: usize,
    /// Stop when an iteration moves no source point by more than this (m, > 0).
    pub tolerance_m: f64,
    /// Pairs farther apart than this are ignored (m); `None` keeps every pair.
    pub max_correspondence_m: Option<f64>,
}

impl Default for IcpOptions {
    fn default() -> Self {
        IcpOptions {
            max_iterations: 50,
            tolerance_m: 1e-6,
            max_correspondence_m: None,
        }
    }
}

impl IcpOptions {
    fn validate(&self) -> Result<(), IcpError> {
        if self.max_iterations == 0 {
            return Err(IcpError::BadOption {
                field: "max_iterations",
                value: 0.0,
                expected: ">= 1",
            });
        }
        if !(self.tolerance_m.is_finite() && self.tolerance_m > 0.0) {
            return Err(IcpError::BadOption {
                field: "tolerance_m",
                value: self.tolerance_m,
                expected: "finite and > 0",
            });
        }
        if let Some(d) = self.max_correspondence_m
            && (d.is_nan() || d <= 0.0)
        {
            return Err(IcpError::BadOption {
                field: "max_correspondence_m",
                value: d,
                expected: "> 0",
            });
        }
        Ok(())
    }
}

/// What ICP found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IcpResult {
    /// The transform `source → target` (world points of the source map as `transform · p`).
    pub transform: Isometry3<f64>,
    /// RMS residual of the final correspondences (m): point distances for point-to-point,
    /// distances along the target normal for point-to-plane.
    pub rmse_m: f64,
    /// Iterations run.
    pub iterations: usize,
    /// Whether the last iteration moved the points less than the tolerance.
    pub converged: bool,
    /// Correspondences used in the final residual.
    pub correspondences: usize,
}

/// The target cloud of an ICP run: points, their kd-tree, optionally their normals.
pub struct IcpTarget {
    points: Vec<Point3<f64>>,
    tree: PointTree,
    normals: Option<Vec<Unit<Vector3<f64>>>>,
}

impl IcpTarget {
    /// A target for point-to-point ICP.
    pub fn new(points: &[Point3<f64>]) -> Result<Self, IcpError> {
        if points.is_empty() {
            return Err(IcpError::EmptyTarget);
        }
        Ok(IcpTarget {
            points: points.to_vec(),
            tree: PointTree::new(points).map_err(IcpError::Target)?,
            normals: None,
        })
    }

    /// A target for either ICP, its normals estimated by PCA of `k` nearest neighbours.
    pub fn with_normals(points: &[Point3<f64>], k: usize) -> Result<Self, IcpError> {
        let mut target = Self::new(points)?;
        target.normals = Some(estimate_normals(&target.points, &target.tree, k));
        Ok(target)
    }

    /// The target points.
    pub fn points(&self) -> &[Point3<f64>] {
        &self.points
    }

    /// The target's kd-tree.
    pub fn tree(&self) -> &PointTree {
        &self.tree
    }

    /// The target normals, if estimated.
    pub fn normals(&self) -> Option<&[Unit<Vector3<f64>>]> {
        self.normals.as_deref()
    }
}

/// The rigid transform that best maps `source[i]` onto `target[i]` in the least-squares sense
/// (Kabsch / Umeyama without scale, reflection-corrected). `None` for fewer than 3 pairs or
/// mismatched lengths.
pub fn kabsch(source: &[Point3<f64>], target: &[Point3<f64>]) -> Option<Isometry3<f64>> {
    if source.len() != target.len() || source.len() < 3 {
        return None;
    }
    let n = source.len() as f64;
    let cs = source.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n;
    let ct = target.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n;
    let mut h = Matrix3::zeros();
    for (s, t) in source.iter().zip(target) {
        h += (s.coords - cs) * (t.coords - ct).transpose();
    }
    let svd = h.svd(true, true);
    let (u, v_t) = (svd.u?, svd.v_t?);
    let v = v_t.transpose();
    let d = (v * u.transpose()).determinant().signum();
    let r = v * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    let t = ct - rot * cs;
    Some(Isometry3::from_parts(Translation3::from(t), rot))
}

fn check_source(source: &[Point3<f64>]) -> Result<(), IcpError> {
    if source.is_empty() {
        return Err(IcpError::EmptySource);
    }
    if let Some(index) = source.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
        return Err(IcpError::NonFiniteSource { index });
    }
    Ok(())
}

/// Largest displacement of `points` under `delta` (m).
fn max_motion(points: &[Point3<f64>], delta: &Isometry3<f64>) -> f64 {
    points
        .iter()
        .map(|p| (delta * p - p).norm())
        .fold(0.0, f64::max)
}

/// Pairs (source index, target index, squared distance) of the moved source within the gate.
fn correspond(
    moved: &[Point3<f64>],
    target: &IcpTarget,
    options: &IcpOptions,
) -> Vec<(usize, usize, f64)> {
    let gate = options
        .max_correspondence_m
        .map_or(f64::INFINITY, |d| d * d);
    moved
        .iter()
        .enumerate()
        .filter_map(|(i, p)| {
            let nb = target.tree.nearest(p)?;
            (nb.distance_sq <= gate).then_some((i, nb.index, nb.distance_sq))
        })
        .collect()
}

/// Point-to-point ICP of `source` onto `target`, starting from `initial` (source → target).
pub fn icp_point_to_point(
    source: &[Point3<f64>],
    target: &IcpTarget,
    initial: &Isometry3<f64>,
    options: &IcpOptions,
) -> Result<IcpResult, IcpError> {
    options.validate()?;
    check_source(source)?;
    let mut transform = *initial;
    let mut converged = false;
    let mut iterations = 0;
    let mut moved: Vec<Point3<f64>> = source.iter().map(|p| transform * p).collect();
    while iterations < options.max_iterations {
        let pairs = correspond(&moved, target, options);
        if pairs.len() < 3 {
            return Err(IcpError::TooFewCorrespondences {
                got: pairs.len(),
                iteration: iterations,
            });
        }
        let src: Vec<Point3<f64>> = pairs.iter().map(|&(i, _, _)| moved[i]).collect();
        let dst: Vec<Point3<f64>> = pairs.iter().map(|&(_, j, _)| target.points[j]).collect();
        let Some(delta) = kabsch(&src, &dst) else {
            break;
        };
        iterations += 1;
        transform = delta * transform;
        let motion = max_motion(&moved, &delta);
        moved.iter_mut().for_each(|p| *p = delta * *p);
        if motion < options.tolerance_m {
            converged = true;
            break;
        }
    }
    let pairs = correspond(&moved, target, options);
    let rmse_m = rms(pairs.iter().map(|&(_, _, d2)| d2));
    Ok(IcpResult {
        transform,
        rmse_m,
        iterations,
        converged,
        correspondences: pairs.len(),
    })
}

/// Point-to-plane ICP of `source` onto `target` (which must carry normals), starting from
/// `initial` (source → target). Each iteration solves the 6×6 normal equations of the residuals
/// `(p − q)·n` linearised for a small rotation about the moved source's centroid.
pub fn icp_point_to_plane(
    source: &[Point3<f64>],
    target: &IcpTarget,
    initial: &Isometry3<f64>,
    options: &IcpOptions,
) -> Result<IcpResult, IcpError> {
    options.validate()?;
    check_source(source)?;
    let normals = target.normals.as_deref().ok_or(IcpError::MissingNormals)?;
    let mut transform = *initial;
    let mut converged = false;
    let mut iterations = 0;
    let mut moved: Vec<Point3<f64>> = source.iter().map(|p| transform * p).collect();
    while iterations < options.max_iterations {
        let pairs = correspond(&moved, target, options);
        if pairs.len() < 3 {
            return Err(IcpError::TooFewCorrespondences {
                got: pairs.len(),
                iteration: iterations,
            });
        }
        let c = pairs
            .iter()
            .fold(Vector3::zeros(), |a, &(i, _, _)| a + moved[i].coords)
            / pairs.len() as f64;
        let mut ata = Matrix6::zeros();
        let mut atb = Vector6::zeros();
        for &(i, j, _) in &pairs {
            let n = normals[j].into_inner();
            let q = moved[i].coords - c;
            let r = (moved[i] - target.points[j]).dot(&n);
            let qn = q.cross(&n);
            let jac = Vector6::new(qn.x, qn.y, qn.z, n.x, n.y, n.z);
            ata += jac * jac.transpose();
            atb -= jac * r;
        }
        let Some(x) = solve6(&ata, &atb) else {
            break;
        };
        let omega = Vector3::new(x[0], x[1], x[2]);
        let t = Vector3::new(x[3], x[4], x[5]);
        // p' = R (p − c) + c + t, with R the exact rotation of the small-angle vector ω.
        let rot = UnitQuaternion::from_scaled_axis(omega);
        let delta = Translation3::from(c + t) * rot * Translation3::from(-c);
        iterations += 1;
        transform = delta * transform;
        let motion = max_motion(&moved, &delta);
        moved.iter_mut().for_each(|p| *p = delta * *p);
        if motion < options.tolerance_m {
            converged = true;
            break;
        }
    }
    let pairs = correspond(&moved, target, options);
    let rmse_m = rms(pairs
        .iter()
        .map(|&(i, j, _)| (moved[i] - target.points[j]).dot(&normals[j]).powi(2)));
    Ok(IcpResult {
        transform,
        rmse_m,
        iterations,
        converged,
        correspondences: pairs.len(),
    })
}

/// Solves the symmetric positive semi-definite system `a x = b` (Cholesky, else SVD least
/// squares); `None` if the result is not finite.
pub(crate) fn solve6(a: &Matrix6<f64>, b: &Vector6<f64>) -> Option<Vector6<f64>> {
    let x = match a.cholesky() {
        Some(ch) => ch.solve(b),
        None => a.svd(true, true).solve(b, 1e-12).ok()?,
    };
    x.iter().all(|v| v.is_finite()).then_some(x)
}

fn rms(squares: impl Iterator<Item = f64>) -> f64 {
    let (sum, n) = squares.fold((0.0, 0usize), |(s, n), d2| (s + d2, n + 1));
    if n == 0 { 0.0 } else { (sum / n as f64).sqrt() }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::cuboid_surface;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    const DIMS: [f64; 3] = [0.12, 0.08, 0.05];

    fn known_transform() -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(0.02, -0.015, 0.01),
            UnitQuaternion::from_euler_angles(
                3f64.to_radians(),
                -2f64.to_radians(),
                4f64.to_radians(),
            ),
        )
    }

    /// Translation (m) and rotation (deg) between two transforms.
    fn error(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
        let d = a.inverse() * b;
        (d.translation.vector.norm(), d.rotation.angle().to_degrees())
    }

    /// ICP recovers a known transform of a 1 000-point cuboid cloud within 0.5 mm / 0.1°.
    #[test]
    fn icp_recovers_a_known_transform_of_1000_points() {
        let target_pts = cuboid_surface(DIMS, 1000, &mut ChaCha8Rng::seed_from_u64(11));
        let truth = known_transform();
        let source: Vec<Point3<f64>> = target_pts.iter().map(|p| truth.inverse() * p).collect();
        let target = IcpTarget::with_normals(&target_pts, 10).unwrap();
        let options = IcpOptions {
            max_iterations: 100,
            ..Default::default()
        };
        for (name, result) in [
            (
                "point-to-point",
                icp_point_to_point(&source, &target, &Isometry3::identity(), &options).unwrap(),
            ),
            (
                "point-to-plane",
                icp_point_to_plane(&source, &target, &Isometry3::identity(), &options).unwrap(),
            ),
        ] {
            let (dt, dr) = error(&result.transform, &truth);
            assert!(
                dt < 0.5e-3 && dr < 0.1,
                "{name}: {dt} m, {dr} deg, {result:?}"
            );
            assert!(result.converged, "{name}: {result:?}");
            assert!(result.rmse_m < 1e-4, "{name}: {result:?}");
            assert_eq!(result.correspondences, 1000);
        }
    }

    #[test]
    fn point_to_plane_registers_an_independent_sample_of_the_same_surface() {
        let target_pts = cuboid_surface(DIMS, 2000, &mut ChaCha8Rng::seed_from_u64(12));
        let truth = known_transform();
        let source: Vec<Point3<f64>> =
            cuboid_surface(DIMS, 1000, &mut ChaCha8Rng::seed_from_u64(13))
                .iter()
                .map(|p| truth.inverse() * p)
                .collect();
        let target = IcpTarget::with_normals(&target_pts, 10).unwrap();
        let options = IcpOptions {
            max_iterations: 100,
            max_correspondence_m: Some(0.03),
            ..Default::default()
        };
        let result =
            icp_point_to_plane(&source, &target, &Isometry3::identity(), &options).unwrap();
        let (dt, dr) = error(&result.transform, &truth);
        assert!(dt < 1e-3 && dr < 0.3, "{dt} m, {dr} deg, {result:?}");
    }

    #[test]
    fn kabsch_is_exact_on_noise_free_pairs_and_rejects_too_few() {
        let pts = cuboid_surface(DIMS, 50, &mut ChaCha8Rng::seed_from_u64(14));
        let truth = known_transform();
        let moved: Vec<Point3<f64>> = pts.iter().map(|p| truth * p).collect();
        let (dt, dr) = error(&kabsch(&pts, &moved).unwrap(), &truth);
        assert!(dt < 1e-12 && dr < 1e-9);
        assert!(kabsch(&pts[..2], &moved[..2]).is_none());
        assert!(kabsch(&pts[..5], &moved[..4]).is_none());
    }

    #[test]
    fn bad_inputs_are_errors() {
        let pts = cuboid_surface(DIMS, 100, &mut ChaCha8Rng::seed_from_u64(15));
        let id = Isometry3::identity();
        let o = IcpOptions::default();
        assert!(matches!(IcpTarget::new(&[]), Err(IcpError::EmptyTarget)));
        let plain = IcpTarget::new(&pts).unwrap();
        assert_eq!(
            icp_point_to_plane(&pts, &plain, &id, &o).err(),
            Some(IcpError::MissingNormals)
        );
        assert_eq!(
            icp_point_to_point(&[], &plain, &id, &o).err(),
            Some(IcpError::EmptySource)
        );
        let mut bad = pts.clone();
        bad[3].y = f64::NAN;
        assert_eq!(
            icp_point_to_point(&bad, &plain, &id, &o).err(),
            Some(IcpError::NonFiniteSource { index: 3 })
        );
        let zero = IcpOptions {
            max_iterations: 0,
            ..o
        };
        assert!(matches!(
            icp_point_to_point(&pts, &plain, &id, &zero),
            Err(IcpError::BadOption { .. })
        ));
        let far: Vec<Point3<f64>> = pts
            .iter()
            .map(|p| p + Vector3::new(1.0, 0.0, 0.0))
            .collect();
        let gated = IcpOptions {
            max_correspondence_m: Some(0.01),
            ..o
        };
        assert_eq!(
            icp_point_to_point(&far, &plain, &id, &gated).err(),
            Some(IcpError::TooFewCorrespondences {
                got: 0,
                iteration: 0
            })
        );
    }
}
