//! Mask-to-table registration (`docs/architecture.md` §9): the subgoal transform that puts an object's masked
//! points (those that must touch the table after the move) on the table plane `z = 0`.
//!
//! Input: the object cloud in the world frame and a per-point mask. Output: the world-frame
//! transform `T` that moves the object (new points = `T · p`), with the fraction of masked
//! points that end within a tolerance of the table and their RMS height.
//!
//! Method, following the original:
//!
//! 1. Seeds (initial rotations). The original pitches the cloud by ±π/2 about world y through
//!    the mask centroid. Here the pitch axis is the horizontal axis perpendicular to the
//!    horizontal part `d` of the mask's outward PCA normal (`z × d`: world y when the mask faces
//!    +x, as in the original; world y too for a mask facing up or down), so a side face at any
//!    yaw turns down with `+π/2` ([`Seed::PitchPositive`]); `−π/2`
//!    ([`Seed::PitchNegative`]) is the original's retry. Two more seeds cover masks a pitch cannot
//!    bring down: no rotation ([`Seed::Identity`], the mask already at the bottom) and the
//!    shortest rotation of the mask's outward PCA normal onto −z ([`Seed::NormalDown`], e.g. the
//!    top face, or a tilted object).
//! 2. ICP of the masked points onto the plane `z = 0` (point-to-plane: the correspondence of a
//!    point is its projection on the table, the residual its height). A plane constrains only
//!    height, roll and pitch, so each iteration solves a 3×3 linearised system for a rotation
//!    about world x and y through the masked points' centroid and a shift in z; the yaw stays
//!    that of the seed. With `icp_max_correspondence_m` set, masked points whose height deviates from
//!    the masked points' median height by more than that are left out of an iteration (robust to
//!    a few mislabelled points).
//! 3. Placement: the object's centroid keeps its x, y (as the original restores them), and the
//!    whole object (every point, masked or not) is lifted so that its lowest point is at `z = 0`:
//!    the object never sinks into the table. If the masked face ended on top, that lift leaves
//!    the masked points in the air and the fitness low.
//! 4. Every seed is tried; the best fitness wins, then the lower RMS height (differences under a
//!    micrometre count as ties, which go to the earlier seed in the order above).

use nalgebra::{Isometry3, Matrix3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use shared_types::config::RegistrationConfig;
use thiserror::Error;

use crate::normals::pca_normal;

/// Why a registration request was refused.
#[derive(Debug, Error, PartialEq)]
pub enum TableError {
    /// No points at all.
    #[error("the object cloud is empty")]
    EmptyCloud,
    /// A point is NaN or infinite.
    #[error("point {index} is not finite")]
    NonFinite {
        /// Index of the offending point.
        index: usize,
    },
    /// The mask does not have one entry per point.
    #[error("mask has {mask} entries for {points} points")]
    MaskLength {
        /// Points in the cloud.
        points: usize,
        /// Entries in the mask.
        mask: usize,
    },
    /// No point is masked.
    #[error("no point is masked")]
    NoMaskedPoints,
    /// Too few masked points to define a plane.
    #[error("only {got} masked points, need at least 3")]
    TooFewMasked {
        /// Masked points.
        got: usize,
    },
    /// An option is out of range.
    #[error("registration option {field} is {value}, expected {expected}")]
    BadOption {
        /// The option.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The allowed range.
        expected: &'static str,
    },
}

/// Checks the settings of [`register_to_table`] (`[registration]`, validated when a config is
/// loaded; this guards one built by hand).
fn validate(options: &RegistrationConfig) -> Result<(), TableError> {
    let bad = |field, value, expected| {
        Err(TableError::BadOption {
            field,
            value,
            expected,
        })
    };
    if options.icp_max_iterations == 0 {
        return bad("icp_max_iterations", 0.0, ">= 1");
    }
    if !(options.icp_tolerance_m.is_finite() && options.icp_tolerance_m > 0.0) {
        return bad("icp_tolerance_m", options.icp_tolerance_m, "finite and > 0");
    }
    if !(options.fitness_tolerance_m.is_finite() && options.fitness_tolerance_m > 0.0) {
        return bad(
            "fitness_tolerance_m",
            options.fitness_tolerance_m,
            "finite and > 0",
        );
    }
    if let Some(d) = options.icp_max_correspondence_m
        && (d.is_nan() || d <= 0.0)
    {
        return bad("icp_max_correspondence_m", d, "> 0");
    }
    Ok(())
}

/// The initial rotation a registration started from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Seed {
    /// A `+π/2` pitch: the side of the mask turns down.
    PitchPositive,
    /// A `−π/2` pitch (the original's retry when `+π/2` sinks the object).
    PitchNegative,
    /// The shortest rotation of the mask's outward normal onto −z.
    NormalDown,
    /// No rotation (the mask is already at the bottom).
    Identity,
}

impl Seed {
    /// All seeds in the order they are tried (and ties are broken).
    pub const ALL: [Seed; 4] = [
        Seed::PitchPositive,
        Seed::PitchNegative,
        Seed::NormalDown,
        Seed::Identity,
    ];

    /// The sign of the pitch seed: `+1`, `−1`, or `0` for the seeds that are not a pitch.
    pub fn pitch_sign(self) -> f64 {
        match self {
            Seed::PitchPositive => 1.0,
            Seed::PitchNegative => -1.0,
            Seed::NormalDown | Seed::Identity => 0.0,
        }
    }
}

/// The result of [`register_to_table`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TableFit {
    /// The subgoal transform (world frame): the object moves as `p ↦ transform · p`.
    pub transform: Isometry3<f64>,
    /// Fraction of masked points within `fitness_tolerance_m` of `z = 0` after the transform.
    pub fitness: f64,
    /// RMS height of the masked points after the transform (m).
    pub rmse_m: f64,
    /// The seed the kept solution started from.
    pub seed: Seed,
    /// ICP iterations of the kept solution.
    pub iterations: usize,
    /// Whether its ICP converged within the iteration limit.
    pub converged: bool,
}

/// Solves the subgoal transform that puts the masked points of `points` on the table `z = 0`
/// while keeping the whole object at or above it; see the [module docs](self) for the method.
///
/// ```
/// use nalgebra::Point3;
/// use rand::SeedableRng;
/// use cloud::synthetic::cuboid_surface;
/// use cloud::table::register_to_table;
/// use shared_types::config::RegistrationConfig;
/// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
/// // A 6 cm cube resting on the table; mask its +x face.
/// let cloud: Vec<Point3<f64>> = cuboid_surface([0.06; 3], 100, &mut rng)
///     .iter()
///     .map(|p| Point3::new(p.x + 0.4, p.y, p.z + 0.03))
///     .collect();
/// let mask: Vec<bool> = cloud.iter().map(|p| p.x > 0.4299).collect();
/// let fit = register_to_table(&cloud, &mask, &RegistrationConfig::default()).unwrap();
/// for (p, m) in cloud.iter().zip(&mask) {
///     let z = (fit.transform * p).z;
///     assert!(z > -1e-3);
///     if *m {
///         assert!(z.abs() < 1e-3);
///     }
/// }
/// ```
pub fn register_to_table(
    points: &[Point3<f64>],
    mask: &[bool],
    options: &RegistrationConfig,
) -> Result<TableFit, TableError> {
    validate(options)?;
    if points.is_empty() {
        return Err(TableError::EmptyCloud);
    }
    if mask.len() != points.len() {
        return Err(TableError::MaskLength {
            points: points.len(),
            mask: mask.len(),
        });
    }
    if let Some(index) = points.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
        return Err(TableError::NonFinite { index });
    }
    let masked: Vec<usize> = (0..points.len()).filter(|&i| mask[i]).collect();
    match masked.len() {
        0 => return Err(TableError::NoMaskedPoints),
        n @ 1..3 => return Err(TableError::TooFewMasked { got: n }),
        _ => {}
    }
    let centroid = mean(points.iter().copied());
    let mask_centroid = mean(masked.iter().map(|&i| points[i]));
    let mut best: Option<TableFit> = None;
    for seed in Seed::ALL {
        let r0 = seed_rotation(seed, points, &masked, &centroid, &mask_centroid);
        let fit = refine(points, &masked, &centroid, r0, seed, options);
        let better = match &best {
            None => true,
            Some(b) => {
                fit.fitness > b.fitness + 1e-12
                    || ((fit.fitness - b.fitness).abs() <= 1e-12 && fit.rmse_m < b.rmse_m - 1e-6)
            }
        };
        if better {
            best = Some(fit);
        }
    }
    // Seed::ALL is not empty, so a fit exists.
    best.ok_or(TableError::NoMaskedPoints)
}

fn mean(points: impl Iterator<Item = Point3<f64>>) -> Point3<f64> {
    let (sum, n) = points.fold((Vector3::zeros(), 0usize), |(s, n), p| {
        (s + p.coords, n + 1)
    });
    Point3::from(sum / n.max(1) as f64)
}

/// The mask's outward unit normal (PCA of the masked points, turned away from the centroid).
fn outward_normal(
    points: &[Point3<f64>],
    masked: &[usize],
    centroid: &Point3<f64>,
    mask_centroid: &Point3<f64>,
) -> Vector3<f64> {
    let n = pca_normal(points, masked.iter().copied()).into_inner();
    if n.dot(&(mask_centroid - centroid)) < 0.0 {
        -n
    } else {
        n
    }
}

/// The horizontal axis about which a `+π/2` turn brings the mask's side down: perpendicular to
/// the horizontal part of the mask's outward normal; world y (the original's axis) for a mask
/// facing up or down.
fn pitch_axis(normal: &Vector3<f64>) -> Unit<Vector3<f64>> {
    if normal.xy().norm() < 0.1 {
        return Vector3::y_axis();
    }
    Unit::new_normalize(Vector3::z().cross(&Vector3::new(normal.x, normal.y, 0.0)))
}

fn seed_rotation(
    seed: Seed,
    points: &[Point3<f64>],
    masked: &[usize],
    centroid: &Point3<f64>,
    mask_centroid: &Point3<f64>,
) -> UnitQuaternion<f64> {
    let half_pi = std::f64::consts::FRAC_PI_2;
    let n = outward_normal(points, masked, centroid, mask_centroid);
    let axis = pitch_axis(&n);
    match seed {
        Seed::PitchPositive => UnitQuaternion::from_axis_angle(&axis, half_pi),
        Seed::PitchNegative => UnitQuaternion::from_axis_angle(&axis, -half_pi),
        Seed::Identity => UnitQuaternion::identity(),
        Seed::NormalDown => UnitQuaternion::rotation_between(&n, &-Vector3::z())
            // n is (anti)parallel to +z: half a turn about the pitch axis.
            .unwrap_or_else(|| UnitQuaternion::from_axis_angle(&axis, std::f64::consts::PI)),
    }
}

/// Height of the median of `values` (which it reorders).
fn median(values: &mut [f64]) -> f64 {
    let mid = values.len() / 2;
    let (_, m, _) = values.select_nth_unstable_by(mid, f64::total_cmp);
    *m
}

/// ICP of the masked points (rotated by `r0`) onto `z = 0`, then placement and scoring.
fn refine(
    points: &[Point3<f64>],
    masked: &[usize],
    centroid: &Point3<f64>,
    r0: UnitQuaternion<f64>,
    seed: Seed,
    options: &RegistrationConfig,
) -> TableFit {
    // Rotation about the origin: translation is decided at placement, so only R matters here.
    let mut moved: Vec<Point3<f64>> = masked.iter().map(|&i| r0 * points[i]).collect();
    let mut rotation = r0;
    let mut iterations = 0;
    let mut converged = false;
    let mut heights = Vec::with_capacity(moved.len());
    while iterations < options.icp_max_iterations {
        heights.clear();
        heights.extend(moved.iter().map(|p| p.z));
        let reference = median(&mut heights);
        let gate = options.icp_max_correspondence_m.unwrap_or(f64::INFINITY);
        let used: Vec<&Point3<f64>> = moved
            .iter()
            .filter(|p| (p.z - reference).abs() <= gate)
            .collect();
        let used = if used.len() < 3 {
            moved.iter().collect()
        } else {
            used
        };
        let c = mean(used.iter().map(|p| **p));
        let mut ata = Matrix3::zeros();
        let mut atb = Vector3::zeros();
        for p in &used {
            let q = *p - c;
            // z of (ω × q) for ω = (ωx, ωy, 0) is ωx·q_y − ωy·q_x; plus the shift tz.
            let j = Vector3::new(q.y, -q.x, 1.0);
            ata += j * j.transpose();
            atb -= j * p.z;
        }
        let Some(x) = ata
            .svd(true, true)
            .solve(&atb, 1e-12)
            .ok()
            .filter(|x| x.iter().all(|v| v.is_finite()))
        else {
            break;
        };
        let tilt = UnitQuaternion::from_scaled_axis(Vector3::new(x[0], x[1], 0.0));
        let delta = Translation3::new(c.x, c.y, c.z + x[2]) * tilt * Translation3::from(-c.coords);
        iterations += 1;
        rotation = tilt * rotation;
        let mut motion: f64 = 0.0;
        for p in moved.iter_mut() {
            let q = delta * *p;
            motion = motion.max((q - *p).norm());
            *p = q;
        }
        if motion < options.icp_tolerance_m {
            converged = true;
            break;
        }
    }
    let transform = place(points, centroid, rotation);
    let mut placed = 0usize;
    let mut sum_sq = 0.0;
    for &i in masked {
        let z = (transform * points[i]).z;
        sum_sq += z * z;
        if z.abs() <= options.fitness_tolerance_m {
            placed += 1;
        }
    }
    TableFit {
        transform,
        fitness: placed as f64 / masked.len() as f64,
        rmse_m: (sum_sq / masked.len() as f64).sqrt(),
        seed,
        iterations,
        converged,
    }
}

/// The transform with rotation `rotation` that keeps the centroid's x, y and rests the lowest
/// point of the object on `z = 0`.
fn place(
    points: &[Point3<f64>],
    centroid: &Point3<f64>,
    rotation: UnitQuaternion<f64>,
) -> Isometry3<f64> {
    let rc = rotation * centroid;
    let lowest = points
        .iter()
        .map(|p| (rotation * p).z)
        .fold(f64::INFINITY, f64::min);
    Isometry3::from_parts(
        Translation3::new(centroid.x - rc.x, centroid.y - rc.y, -lowest),
        rotation,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::cuboid_surface;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    const DIMS: [f64; 3] = [0.09, 0.06, 0.045];

    /// A cuboid resting on the table at (x, y) with `yaw`, and its local points.
    fn resting_cuboid(yaw: f64, n: usize, seed: u64) -> (Isometry3<f64>, Vec<Point3<f64>>) {
        let local = cuboid_surface(DIMS, n, &mut ChaCha8Rng::seed_from_u64(seed));
        let pose = Isometry3::from_parts(
            Translation3::new(0.42, 0.03, DIMS[2] / 2.0),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
        );
        (pose, local)
    }

    /// Points of the face with outward local normal `±axis`.
    fn face_mask(local: &[Point3<f64>], axis: usize, positive: bool) -> Vec<bool> {
        let h = DIMS[axis] / 2.0;
        local
            .iter()
            .map(|p| (p[axis] - if positive { h } else { -h }).abs() < 1e-9)
            .collect()
    }

    fn check_on_table(cloud: &[Point3<f64>], mask: &[bool], fit: &TableFit) {
        for (p, m) in cloud.iter().zip(mask) {
            let z = (fit.transform * p).z;
            assert!(z >= -1e-3, "point sank to z = {z}");
            if *m {
                assert!(z.abs() < 1e-3, "masked point at z = {z}, {fit:?}");
            }
        }
        assert_eq!(fit.fitness, 1.0);
        assert!(fit.rmse_m < 1e-3);
        // The centroid keeps its x, y.
        let c = mean(cloud.iter().copied());
        let moved = fit.transform * c;
        assert!((moved.xy() - c.xy()).norm() < 1e-9, "{c} -> {moved}");
    }

    /// Mask-to-table registration puts the masked points of a cuboid's side face on z = 0 within
    /// 1 mm and keeps every point above -1 mm (each of the four side faces).
    #[test]
    fn a_cuboid_side_face_lands_on_the_table() {
        let (pose, local) = resting_cuboid(0.0, 100, 31);
        let cloud: Vec<Point3<f64>> = local.iter().map(|p| pose * p).collect();
        for (axis, positive) in [(0, true), (0, false), (1, true), (1, false)] {
            let mask = face_mask(&local, axis, positive);
            assert!(mask.iter().filter(|m| **m).count() >= 3);
            let fit = register_to_table(&cloud, &mask, &RegistrationConfig::default()).unwrap();
            check_on_table(&cloud, &mask, &fit);
            // A quarter turn about a horizontal axis.
            let (axis_w, angle) = fit.transform.rotation.axis_angle().unwrap();
            assert!(
                (angle - std::f64::consts::FRAC_PI_2).abs() < 1e-3,
                "{angle}"
            );
            assert!(axis_w.z.abs() < 1e-3);
            assert!(fit.converged);
        }
    }

    /// The original's retry: the +x face comes down with +π/2, the −x face needs −π/2.
    #[test]
    fn the_pitch_sign_follows_the_side_of_the_mask() {
        let (pose, local) = resting_cuboid(0.0, 100, 32);
        let cloud: Vec<Point3<f64>> = local.iter().map(|p| pose * p).collect();
        let plus = register_to_table(
            &cloud,
            &face_mask(&local, 0, true),
            &RegistrationConfig::default(),
        )
        .unwrap();
        let minus = register_to_table(
            &cloud,
            &face_mask(&local, 0, false),
            &RegistrationConfig::default(),
        )
        .unwrap();
        assert_eq!(plus.seed, Seed::PitchPositive);
        assert_eq!(
            minus.seed,
            Seed::PitchPositive,
            "z × d follows the mask's side"
        );
        assert_eq!(plus.seed.pitch_sign(), 1.0);
        // With only the original ±π/2-about-world-y seeds, −x needs the negative sign: the
        // rotations agree.
        let about_y = |s: f64| {
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), s * std::f64::consts::FRAC_PI_2)
        };
        assert!(plus.transform.rotation.angle_to(&about_y(1.0)) < 1e-3);
        assert!(minus.transform.rotation.angle_to(&about_y(-1.0)) < 1e-3);
    }

    #[test]
    fn the_bottom_face_gives_an_identity_transform() {
        let (pose, local) = resting_cuboid(0.3, 100, 33);
        let cloud: Vec<Point3<f64>> = local.iter().map(|p| pose * p).collect();
        let mask = face_mask(&local, 2, false);
        let fit = register_to_table(&cloud, &mask, &RegistrationConfig::default()).unwrap();
        check_on_table(&cloud, &mask, &fit);
        assert!(fit.transform.rotation.angle() < 1e-6, "{fit:?}");
        assert!(fit.transform.translation.vector.norm() < 1e-6, "{fit:?}");
    }

    #[test]
    fn the_top_face_flips_the_object() {
        let (pose, local) = resting_cuboid(0.0, 100, 34);
        let cloud: Vec<Point3<f64>> = local.iter().map(|p| pose * p).collect();
        let mask = face_mask(&local, 2, true);
        let fit = register_to_table(&cloud, &mask, &RegistrationConfig::default()).unwrap();
        check_on_table(&cloud, &mask, &fit);
        assert!((fit.transform.rotation.angle() - std::f64::consts::PI).abs() < 1e-3);
        // Half a turn about world y (a flip between palms on the ±y faces).
        let axis = fit.transform.rotation.axis().unwrap();
        assert!(axis.y.abs() > 0.999, "{axis:?}");
    }

    #[test]
    fn a_side_face_at_an_arbitrary_yaw_lands_on_the_table() {
        for (k, yaw) in [0.7f64, -2.2, 1.3].into_iter().enumerate() {
            let (pose, local) = resting_cuboid(yaw, 100, 35 + k as u64);
            let cloud: Vec<Point3<f64>> = local.iter().map(|p| pose * p).collect();
            for (axis, positive) in [(0, true), (1, false)] {
                let mask = face_mask(&local, axis, positive);
                let fit = register_to_table(&cloud, &mask, &RegistrationConfig::default()).unwrap();
                check_on_table(&cloud, &mask, &fit);
                // The face's outward normal now points down.
                let mut n = Vector3::zeros();
                n[axis] = if positive { 1.0 } else { -1.0 };
                let down = fit.transform.rotation * (pose.rotation * n);
                assert!(down.z < -0.9999, "yaw {yaw}: {down}");
            }
        }
    }

    #[test]
    fn a_tilted_object_is_levelled() {
        let local = cuboid_surface(DIMS, 200, &mut ChaCha8Rng::seed_from_u64(40));
        let pose = Isometry3::from_parts(
            Translation3::new(0.4, 0.0, 0.1),
            UnitQuaternion::from_euler_angles(0.3, -0.2, 0.5),
        );
        let cloud: Vec<Point3<f64>> = local.iter().map(|p| pose * p).collect();
        let mask = face_mask(&local, 1, true);
        let fit = register_to_table(&cloud, &mask, &RegistrationConfig::default()).unwrap();
        check_on_table(&cloud, &mask, &fit);
    }

    #[test]
    fn noise_and_a_few_mislabelled_points_are_tolerated() {
        let (pose, local) = resting_cuboid(0.4, 100, 41);
        let mut rng = ChaCha8Rng::seed_from_u64(42);
        let cloud: Vec<Point3<f64>> = local
            .iter()
            .map(|p| {
                pose * p
                    + Vector3::new(
                        rng.random_range(-1e-3..1e-3),
                        rng.random_range(-1e-3..1e-3),
                        rng.random_range(-1e-3..1e-3),
                    )
            })
            .collect();
        let mut mask = face_mask(&local, 0, true);
        let face = mask.iter().filter(|m| **m).count();
        // Two points of the top face wrongly masked.
        let top = face_mask(&local, 2, true);
        let mut wrong = 0;
        for i in 0..mask.len() {
            if top[i] && !mask[i] && wrong < 2 {
                mask[i] = true;
                wrong += 1;
            }
        }
        let options = RegistrationConfig {
            icp_max_correspondence_m: Some(0.01),
            ..Default::default()
        };
        let fit = register_to_table(&cloud, &mask, &options).unwrap();
        let placed = (fit.fitness * (face + 2) as f64).round() as usize;
        assert!(placed >= face, "{fit:?}");
        for p in &cloud {
            assert!((fit.transform * p).z >= -1e-9);
        }
    }

    #[test]
    fn bad_requests_are_refused() {
        let (pose, local) = resting_cuboid(0.0, 50, 43);
        let cloud: Vec<Point3<f64>> = local.iter().map(|p| pose * p).collect();
        let mask = face_mask(&local, 0, true);
        let o = RegistrationConfig::default();
        assert_eq!(register_to_table(&[], &[], &o), Err(TableError::EmptyCloud));
        assert_eq!(
            register_to_table(&cloud, &mask[1..], &o),
            Err(TableError::MaskLength {
                points: 50,
                mask: 49
            })
        );
        let mut nan = cloud.clone();
        nan[7].z = f64::NAN;
        assert_eq!(
            register_to_table(&nan, &mask, &o),
            Err(TableError::NonFinite { index: 7 })
        );
        assert_eq!(
            register_to_table(&cloud, &[false; 50], &o),
            Err(TableError::NoMaskedPoints)
        );
        let mut two = vec![false; 50];
        two[0] = true;
        two[1] = true;
        assert_eq!(
            register_to_table(&cloud, &two, &o),
            Err(TableError::TooFewMasked { got: 2 })
        );
        let bad = RegistrationConfig {
            fitness_tolerance_m: -1.0,
            ..o.clone()
        };
        assert!(matches!(
            register_to_table(&cloud, &mask, &bad),
            Err(TableError::BadOption { .. })
        ));
        // Every message is one line.
        for e in [TableError::EmptyCloud, TableError::TooFewMasked { got: 2 }] {
            assert!(!e.to_string().contains('\n'));
        }
    }

    #[test]
    fn collinear_masked_points_still_give_a_placement() {
        let cloud: Vec<Point3<f64>> = (0..10)
            .map(|i| Point3::new(0.4 + i as f64 * 0.01, 0.0, 0.02))
            .chain([Point3::new(0.45, 0.0, 0.06)])
            .collect();
        let mut mask = vec![true; 10];
        mask.push(false);
        let fit = register_to_table(&cloud, &mask, &RegistrationConfig::default()).unwrap();
        assert!(
            fit.transform
                .translation
                .vector
                .iter()
                .all(|v| v.is_finite())
        );
        for p in &cloud {
            assert!((fit.transform * p).z >= -1e-9);
        }
    }
}
