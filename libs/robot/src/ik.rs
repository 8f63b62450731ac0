//! Inverse kinematics of one arm: damped least squares on the tip pose with joint-limit clamping,
//! random restarts, an optional null-space pull toward a preferred configuration.

use nalgebra::{Isometry3, SMatrix, Vector6};
use rand::Rng;
use thiserror::Error;

use crate::Joints;
use crate::chain::ArmChain;

/// Tuning of the IK solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkOptions {
    /// Iterations per attempt.
    pub max_iterations: usize,
    /// Random restarts after the seeded attempt fails.
    pub restarts: usize,
    /// Position tolerance (m).
    pub pos_tol_m: f64,
    /// Orientation tolerance (rad).
    pub rot_tol_rad: f64,
    /// Damping factor λ of the least-squares step.
    pub damping: f64,
    /// Gain of the null-space pull toward `preferred` (0 disables it).
    pub nullspace_gain: f64,
    /// Largest joint step per iteration (rad).
    pub max_step_rad: f64,
}

impl Default for IkOptions {
    fn default() -> Self {
        IkOptions {
            max_iterations: 80,
            restarts: 30,
            pos_tol_m: 1e-5,
            rot_tol_rad: 1e-4,
            damping: 0.01,
            nullspace_gain: 0.0,
            max_step_rad: 0.5,
        }
    }
}

/// A converged solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkSolution {
    /// The joints.
    pub q: Joints,
    /// Remaining position error (m).
    pub pos_err_m: f64,
    /// Remaining orientation error (rad).
    pub rot_err_rad: f64,
    /// Attempts used (1 = converged from the seed).
    pub attempts: usize,
}

/// Why IK failed.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum IkError {
    /// The target or seed has a NaN or infinity.
    #[error("IK target or seed is not finite")]
    NonFinite,
    /// No attempt converged.
    #[error(
        "no IK solution after {attempts} attempts (best: {pos_err_m:.4} m, {rot_err_rad:.4} rad off)"
    )]
    NoSolution {
        /// Attempts made.
        attempts: usize,
        /// Best position error reached (m).
        pos_err_m: f64,
        /// Best orientation error reached (rad).
        rot_err_rad: f64,
    },
}

/// IK for one arm chain.
#[derive(Debug, Clone)]
pub struct IkSolver<'a> {
    chain: &'a ArmChain,
    options: IkOptions,
    lower: Joints,
    upper: Joints,
}

fn pose_error(target: &Isometry3<f64>, current: &Isometry3<f64>) -> Vector6<f64> {
    let ep = target.translation.vector - current.translation.vector;
    let er = (target.rotation * current.rotation.inverse()).scaled_axis();
    Vector6::new(ep.x, ep.y, ep.z, er.x, er.y, er.z)
}

impl<'a> IkSolver<'a> {
    /// A solver for `chain`.
    pub fn new(chain: &'a ArmChain, options: IkOptions) -> Self {
        IkSolver {
            chain,
            options,
            lower: chain.lower(),
            upper: chain.upper(),
        }
    }

    /// Solves for `target` starting from `seed`, then from random configurations; `preferred`
    /// is the null-space attractor (used when `nullspace_gain` > 0).
    pub fn solve(
        &self,
        target: &Isometry3<f64>,
        seed: &Joints,
        preferred: Option<&Joints>,
        rng: &mut impl Rng,
    ) -> Result<IkSolution, IkError> {
        let finite = target.translation.vector.iter().all(|v| v.is_finite())
            && target.rotation.coords.iter().all(|v| v.is_finite())
            && seed.iter().all(|v| v.is_finite());
        if !finite {
            return Err(IkError::NonFinite);
        }
        let mut best = (f64::INFINITY, f64::INFINITY);
        let attempts = 1 + self.options.restarts;
        for attempt in 0..attempts {
            let start = if attempt == 0 {
                seed.zip_zip_map(&self.lower, &self.upper, |q, lo, hi| q.clamp(lo, hi))
            } else {
                Joints::from_fn(|k, _| rng.random_range(self.lower[k]..self.upper[k]))
            };
            match self.descend(target, start, preferred) {
                Ok(mut sol) => {
                    sol.attempts = attempt + 1;
                    return Ok(sol);
                }
                Err((p, r)) => {
                    if p + r < best.0 + best.1 {
                        best = (p, r);
                    }
                }
            }
        }
        Err(IkError::NoSolution {
            attempts,
            pos_err_m: best.0,
            rot_err_rad: best.1,
        })
    }

    fn descend(
        &self,
        target: &Isometry3<f64>,
        mut q: Joints,
        preferred: Option<&Joints>,
    ) -> Result<IkSolution, (f64, f64)> {
        let o = &self.options;
        let lambda2 = o.damping * o.damping;
        let mut last = (f64::INFINITY, f64::INFINITY);
        // Give up on an attempt that stops making progress, so a restart comes sooner.
        let mut best = f64::INFINITY;
        let mut stalled = 0;
        for _ in 0..o.max_iterations {
            let (tip, jac) = self.chain.fk_jacobian(&q);
            let mut e = pose_error(target, &tip);
            let (ep, er) = (e.fixed_rows::<3>(0).norm(), e.fixed_rows::<3>(3).norm());
            last = (ep, er);
            if ep < o.pos_tol_m && er < o.rot_tol_rad {
                return Ok(IkSolution {
                    q,
                    pos_err_m: ep,
                    rot_err_rad: er,
                    attempts: 0,
                });
            }
            let score = ep + 0.1 * er;
            if score < best * 0.99 {
                best = score;
                stalled = 0;
            } else {
                stalled += 1;
                if stalled > 12 {
                    break;
                }
            }
            // Keep each linearised step small where the error is large.
            if ep > 0.1 {
                e.fixed_rows_mut::<3>(0).scale_mut(0.1 / ep);
            }
            if er > 0.5 {
                e.fixed_rows_mut::<3>(3).scale_mut(0.5 / er);
            }
            let a = jac * jac.transpose() + SMatrix::<f64, 6, 6>::identity() * lambda2;
            let Some(chol) = a.cholesky() else { break };
            let mut dq = jac.transpose() * chol.solve(&e);
            // The null-space pull shapes the posture on the way; near the target it is switched
            // off so it cannot stall the final convergence against clamped joints.
            if o.nullspace_gain > 0.0
                && (ep > 1e-3 || er > 1e-2)
                && let Some(p) = preferred
            {
                let pull = (p - q) * o.nullspace_gain;
                let proj = jac.transpose() * chol.solve(&(jac * pull));
                dq += pull - proj;
            }
            let step = dq.amax();
            if step > o.max_step_rad {
                dq *= o.max_step_rad / step;
            }
            q = (q + dq).zip_zip_map(&self.lower, &self.upper, |v, lo, hi| v.clamp(lo, hi));
        }
        Err(last)
    }
}

/// Joints of `q` wrapped into limits where a ±2π shift brings them inside (no-op otherwise).
pub fn wrap_into_limits(chain: &ArmChain, q: &Joints) -> Joints {
    Joints::from_fn(|k, _| {
        let (lo, hi) = (chain.joints[k].lower, chain.joints[k].upper);
        let mut v = q[k];
        for shift in [-std::f64::consts::TAU, std::f64::consts::TAU] {
            if (v < lo || v > hi) && (v + shift >= lo && v + shift <= hi) {
                v += shift;
            }
        }
        v
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Arm, DOF, RobotModel};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn ik_of_fk_recovers_the_pose() {
        let m = RobotModel::bundled().unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for arm in [Arm::Right, Arm::Left] {
            let chain = m.arm(arm);
            let solver = IkSolver::new(chain, IkOptions::default());
            let lo = chain.lower();
            let hi = chain.upper();
            for _ in 0..50 {
                let q = Joints::from_fn(|k, _| rng.random_range(lo[k] * 0.9..hi[k] * 0.9));
                let target = chain.fk(&q);
                let seed = Joints::from_fn(|k, _| rng.random_range(lo[k]..hi[k]));
                let sol = solver.solve(&target, &seed, None, &mut rng).unwrap();
                let got = chain.fk(&sol.q);
                assert!(
                    (got.translation.vector - target.translation.vector).norm() < 1e-4,
                    "0.1 mm"
                );
                assert!(got.rotation.angle_to(&target.rotation) < 1e-3, "0.001 rad");
                assert!(chain.limit_violation(&sol.q).is_none());
            }
        }
    }

    #[test]
    fn unreachable_and_nan_targets_fail_cleanly() {
        let m = RobotModel::bundled().unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let options = IkOptions {
            restarts: 3,
            ..IkOptions::default()
        };
        let solver = IkSolver::new(&m.right, options);
        let far = Isometry3::translation(3.0, 0.0, 0.5);
        assert!(matches!(
            solver.solve(&far, &Joints::zeros(), None, &mut rng),
            Err(IkError::NoSolution { .. })
        ));
        let nan = Isometry3::translation(f64::NAN, 0.0, 0.5);
        assert_eq!(
            solver.solve(&nan, &Joints::zeros(), None, &mut rng),
            Err(IkError::NonFinite)
        );
    }

    #[test]
    fn the_null_space_self_motion_keeps_the_palm_and_centres_the_joints() {
        let m = RobotModel::bundled().unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for arm in [Arm::Right, Arm::Left] {
            let chain = m.arm(arm);
            let (lo, hi) = (chain.lower(), chain.upper());
            let mid = (lo + hi) * 0.5;
            let half = (hi - lo) * 0.5;
            // The measure the pull descends: squared offsets from mid-range over the half ranges.
            let offset = |q: &Joints| {
                (0..DOF)
                    .map(|k| (q[k] - mid[k]).powi(2) / half[k])
                    .sum::<f64>()
            };
            for _ in 0..50 {
                // Near the limits, where the pull is strongest.
                let q = Joints::from_fn(|k, _| {
                    let s: f64 =
                        rng.random_range(0.6..0.95) * if rng.random() { 1.0 } else { -1.0 };
                    mid[k] + s * half[k]
                });
                let moved = chain.centred_in_null_space(&q, 0.05);
                let (a, b) = (chain.fk(&q), chain.fk(&moved));
                // First order: the tip moves by a sliver of the joint motion.
                let dq = (moved - q).norm();
                assert!(dq > 1e-4, "no self-motion");
                assert!((a.translation.vector - b.translation.vector).norm() < 0.05 * dq);
                assert!(offset(&moved) < offset(&q), "joints not nearer the middle");
            }
        }
    }
}
