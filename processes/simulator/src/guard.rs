//! What the simulator checks of a trajectory before it moves the robot. A robot controller never
//! runs an unchecked trajectory, and the execute service takes requests from any process of the
//! user (`docs/threat-model.md`): the planner's own checks are not enough.
//!
//! Every waypoint must have its joints inside their limits, every segment between two waypoints
//! must keep each joint under its velocity limit, the arms may touch neither the robot's body nor
//! each other anywhere along the way (checked at the waypoints and between them, at most
//! [`CHECK_STEP_RAD`] apart), and the first waypoint must be where the arms are.
//!
//! Contact with the table and the object is left to the physics: touching them is what skills do.

use robot::collision::CollisionChecker;
use robot::{Arm, ArmJoints, DOF, Joints, RobotModel};
use shared_types::messages::JointWaypoint;

use crate::{SimError, Trajectory};

/// Largest joint step between two self-collision checks along a segment (rad); the planner's
/// joint-space lines use the same spacing.
pub const CHECK_STEP_RAD: f64 = 0.05;

/// How far a trajectory's first waypoint may be from the arms' current joints (rad).
pub const START_TOLERANCE_RAD: f64 = 1e-3;

/// Relative slack on the velocity limits, for waypoint times rounded on the way.
const SPEED_SLACK: f64 = 1e-6;

/// The robot's limits and self-collision geometry.
pub struct MotionGuard {
    model: RobotModel,
    checker: CollisionChecker,
}

impl MotionGuard {
    /// A guard for `model`; self-collision means touching (no margin).
    pub fn new(model: RobotModel) -> MotionGuard {
        let checker = CollisionChecker::new(&model, 0.0);
        MotionGuard { model, checker }
    }

    /// Joint limits, joint speeds and self-collision of every waypoint and segment.
    pub fn check(&self, trajectory: &Trajectory) -> Result<(), SimError> {
        let w = trajectory.waypoints();
        for (index, p) in w.iter().enumerate() {
            self.check_limits(index, p)?;
        }
        self.check_pose(0, &w[0].q_right, &w[0].q_left)?;
        for (index, pair) in w.windows(2).enumerate() {
            let (a, b) = (&pair[0], &pair[1]);
            self.check_speeds(index + 1, a, b)?;
            let step = max_step(&a.q_right, &b.q_right).max(max_step(&a.q_left, &b.q_left));
            let n = ((step / CHECK_STEP_RAD).ceil() as usize).max(1);
            for i in 1..=n {
                let s = i as f64 / n as f64;
                let lerp = |qa: &ArmJoints, qb: &ArmJoints| {
                    std::array::from_fn(|k| qa[k] + s * (qb[k] - qa[k]))
                };
                self.check_pose(
                    index + 1,
                    &lerp(&a.q_right, &b.q_right),
                    &lerp(&a.q_left, &b.q_left),
                )?;
            }
        }
        Ok(())
    }

    /// The first waypoint is where the arms are (`at`): the arms never jump.
    pub fn check_start(
        &self,
        trajectory: &Trajectory,
        at: &(ArmJoints, ArmJoints),
    ) -> Result<(), SimError> {
        let first = trajectory.first();
        for (arm, wanted, now) in [
            (Arm::Right, &first.q_right, &at.0),
            (Arm::Left, &first.q_left, &at.1),
        ] {
            if let Some(k) = (0..DOF).find(|&k| (wanted[k] - now[k]).abs() > START_TOLERANCE_RAD) {
                return Err(unsafe_at(
                    0,
                    format!(
                        "it starts with {} at {:.4} rad but the arm is at {:.4} rad: a \
                         trajectory starts where the arms are",
                        arm.joint_name(k),
                        wanted[k],
                        now[k]
                    ),
                ));
            }
        }
        Ok(())
    }

    fn check_limits(&self, index: usize, p: &JointWaypoint) -> Result<(), SimError> {
        for (arm, q) in [(Arm::Right, &p.q_right), (Arm::Left, &p.q_left)] {
            let chain = self.model.arm(arm);
            if let Some(k) = chain.limit_violation(&Joints::from_column_slice(q)) {
                return Err(unsafe_at(
                    index,
                    format!(
                        "{} = {:.4} rad is outside its limits [{}, {}] rad",
                        arm.joint_name(k),
                        q[k],
                        chain.lower()[k],
                        chain.upper()[k]
                    ),
                ));
            }
        }
        Ok(())
    }

    fn check_speeds(
        &self,
        index: usize,
        a: &JointWaypoint,
        b: &JointWaypoint,
    ) -> Result<(), SimError> {
        let dt = b.t_s - a.t_s;
        for (arm, qa, qb) in [
            (Arm::Right, &a.q_right, &b.q_right),
            (Arm::Left, &a.q_left, &b.q_left),
        ] {
            let limits = self.model.arm(arm).velocity_limits();
            for k in 0..DOF {
                let speed = (qb[k] - qa[k]).abs() / dt;
                if speed > limits[k] * (1.0 + SPEED_SLACK) {
                    return Err(unsafe_at(
                        index,
                        format!(
                            "{} moves at {speed:.3} rad/s, over its limit of {:.3} rad/s",
                            arm.joint_name(k),
                            limits[k]
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    fn check_pose(
        &self,
        index: usize,
        q_right: &ArmJoints,
        q_left: &ArmJoints,
    ) -> Result<(), SimError> {
        self.checker
            .self_collision(
                &Joints::from_column_slice(q_right),
                &Joints::from_column_slice(q_left),
            )
            .map_err(|c| unsafe_at(index, format!("the robot hits itself: {c}")))
    }
}

fn max_step(a: &ArmJoints, b: &ArmJoints) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (y - x).abs())
        .fold(0.0, f64::max)
}

fn unsafe_at(index: usize, why: String) -> SimError {
    SimError::UnsafeMotion { index, why }
}
