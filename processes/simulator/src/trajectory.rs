//! A validated two-arm joint trajectory and its linear interpolation in time.

use shared_types::messages::JointWaypoint;

use crate::SimError;
use robot::ArmJoints;

/// Longest trajectory accepted (s), as in `ExecuteHeader::validate`.
pub const MAX_TRAJECTORY_S: f64 = 600.0;

/// Waypoints checked to be non-empty, finite, with strictly increasing times.
#[derive(Debug, Clone, Copy)]
pub struct Trajectory<'a> {
    waypoints: &'a [JointWaypoint],
}

/// The arm joints at one instant, with the waypoint whose time was last reached.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrajectorySample<'a> {
    /// Right arm joints (rad).
    pub q_right: ArmJoints,
    /// Left arm joints (rad).
    pub q_left: ArmJoints,
    /// The latest waypoint at or before the instant (the first one before the start).
    pub current: &'a JointWaypoint,
}

impl<'a> Trajectory<'a> {
    /// Checks the waypoints.
    pub fn new(waypoints: &'a [JointWaypoint]) -> Result<Self, SimError> {
        let first = waypoints.first().ok_or(SimError::EmptyTrajectory)?;
        let mut prev_s = f64::NEG_INFINITY;
        for (index, w) in waypoints.iter().enumerate() {
            if !w.t_s.is_finite()
                || w.q_right
                    .iter()
                    .chain(w.q_left.iter())
                    .any(|q| !q.is_finite())
            {
                return Err(SimError::NonFiniteWaypoint { index });
            }
            if w.t_s <= prev_s {
                return Err(SimError::NonIncreasingTime {
                    index,
                    t_s: w.t_s,
                    prev_s,
                });
            }
            prev_s = w.t_s;
        }
        let duration = prev_s - first.t_s;
        if duration > MAX_TRAJECTORY_S {
            return Err(SimError::BadDuration {
                what: "trajectory duration",
                value: duration,
                max: MAX_TRAJECTORY_S,
            });
        }
        Ok(Trajectory { waypoints })
    }

    /// The waypoints.
    pub fn waypoints(&self) -> &'a [JointWaypoint] {
        self.waypoints
    }

    /// The first waypoint.
    pub fn first(&self) -> &'a JointWaypoint {
        &self.waypoints[0]
    }

    /// Time from the first to the last waypoint (s).
    pub fn duration_s(&self) -> f64 {
        self.waypoints[self.waypoints.len() - 1].t_s - self.waypoints[0].t_s
    }

    /// The joints `elapsed_s` after the first waypoint: linear between waypoints, held before the
    /// first and after the last.
    pub fn sample(&self, elapsed_s: f64) -> TrajectorySample<'a> {
        let w = self.waypoints;
        let t = w[0].t_s + elapsed_s;
        // Index of the first waypoint strictly after t.
        let next = w.partition_point(|p| p.t_s <= t);
        if next == 0 {
            return TrajectorySample {
                q_right: w[0].q_right,
                q_left: w[0].q_left,
                current: &w[0],
            };
        }
        let a = &w[next - 1];
        let Some(b) = w.get(next) else {
            return TrajectorySample {
                q_right: a.q_right,
                q_left: a.q_left,
                current: a,
            };
        };
        let s = ((t - a.t_s) / (b.t_s - a.t_s)).clamp(0.0, 1.0);
        let lerp =
            |qa: &ArmJoints, qb: &ArmJoints| std::array::from_fn(|k| qa[k] + s * (qb[k] - qa[k]));
        TrajectorySample {
            q_right: lerp(&a.q_right, &b.q_right),
            q_left: lerp(&a.q_left, &b.q_left),
            current: a,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wp(t_s: f64, q: f64, step: u32) -> JointWaypoint {
        JointWaypoint::new(t_s, [q; 7], [-q; 7], step)
    }

    #[test]
    fn interpolates_linearly_and_holds_the_ends() {
        let w = [wp(1.0, 0.0, 0), wp(2.0, 1.0, 1), wp(4.0, 0.0, 2)];
        let tr = Trajectory::new(&w).unwrap();
        assert_eq!(tr.duration_s(), 3.0);
        let s = tr.sample(0.5);
        assert!((s.q_right[3] - 0.5).abs() < 1e-12 && (s.q_left[0] + 0.5).abs() < 1e-12);
        assert_eq!(s.current.step, 0);
        let s = tr.sample(2.0);
        assert!((s.q_right[0] - 0.5).abs() < 1e-12);
        assert_eq!(s.current.step, 1);
        assert_eq!(tr.sample(-1.0).q_right, [0.0; 7]);
        let end = tr.sample(10.0);
        assert_eq!(end.q_right, [0.0; 7]);
        assert_eq!(end.current.step, 2);
    }

    #[test]
    fn rejects_empty_nan_and_unordered() {
        assert!(matches!(
            Trajectory::new(&[]),
            Err(SimError::EmptyTrajectory)
        ));
        let mut w = [wp(0.0, 0.0, 0), wp(1.0, 0.0, 0)];
        w[1].q_left[2] = f64::NAN;
        assert!(matches!(
            Trajectory::new(&w),
            Err(SimError::NonFiniteWaypoint { index: 1 })
        ));
        let w = [wp(0.0, 0.0, 0), wp(0.0, 0.0, 0)];
        let e = Trajectory::new(&w).unwrap_err();
        assert!(
            matches!(e, SimError::NonIncreasingTime { index: 1, .. }),
            "{e}"
        );
        let w = [wp(f64::INFINITY, 0.0, 0)];
        assert!(Trajectory::new(&w).is_err());
        let w = [wp(0.0, 0.0, 0), wp(1000.0, 0.0, 0)];
        assert!(matches!(
            Trajectory::new(&w),
            Err(SimError::BadDuration { .. })
        ));
    }
}
