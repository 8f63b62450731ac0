//! The verdict of a skill's check (`docs/architecture.md` §6): the first check that failed.
//! The bottom layer of the skills, with `segment`: every other stage returns these.

use robot::Arm;
use robot::collision::Collision;
use thiserror::Error;

/// Why a skill instance is infeasible: the first failed check.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Infeasible {
    /// A palm touches the table at the start or goal contact pose.
    #[error("{arm:?} palm collides with the table at the {at} pose")]
    PalmTable {
        /// The arm.
        arm: Arm,
        /// "start" or "goal".
        at: &'static str,
    },
    /// No IK solution for a waypoint.
    #[error("{arm:?} arm: no IK solution at waypoint {waypoint}")]
    Ik {
        /// The arm.
        arm: Arm,
        /// Waypoint index.
        waypoint: usize,
    },
    /// The waypoint is reachable only outside the joint limits.
    #[error("{arm:?} arm: waypoint {waypoint} needs joint {joint} outside its limits")]
    JointLimit {
        /// The arm.
        arm: Arm,
        /// Waypoint index.
        waypoint: usize,
        /// Joint index (chain order).
        joint: usize,
    },
    /// Consecutive waypoints differ too much in a joint.
    #[error("{arm:?} arm: joint {joint} jumps {jump_rad:.3} rad at waypoint {waypoint}")]
    JointJump {
        /// The arm.
        arm: Arm,
        /// Waypoint index.
        waypoint: usize,
        /// Joint index.
        joint: usize,
        /// The jump (rad).
        jump_rad: f64,
    },
    /// The arm passes near a singularity.
    #[error("{arm:?} arm: near-singular (sigma_min {sigma:.4}) at waypoint {waypoint}")]
    Singularity {
        /// The arm.
        arm: Arm,
        /// Waypoint index.
        waypoint: usize,
        /// Smallest singular value.
        sigma: f64,
    },
    /// The robot collides.
    #[error("collision at waypoint {waypoint}: {collision}")]
    Collision {
        /// Waypoint index.
        waypoint: usize,
        /// What collided.
        collision: Collision,
    },
    /// A pulled or pushed object would leave the table top.
    #[error(
        "the object leaves the table at waypoint {waypoint} (a point at x {x_m:.3}, y {y_m:.3} m)"
    )]
    OffTable {
        /// Waypoint index of the skill's contact path.
        waypoint: usize,
        /// The point's x (m).
        x_m: f64,
        /// The point's y (m).
        y_m: f64,
    },
    /// A push's line of force passes too far from the object's centroid: it would turn away.
    #[error("push contact {offset_m:.3} m off the object's centre line (at most {allowed_m:.3} m)")]
    PushOffCentre {
        /// Distance of the line of force from the centroid (m).
        offset_m: f64,
        /// The largest allowed (m).
        allowed_m: f64,
    },
    /// The pulled or pushed object would tip over its leading edge under table friction.
    #[error(
        "the object tips at waypoint {waypoint}: its leading edge is {reach_m:.3} m ahead, {needed_m:.3} m needed"
    )]
    Tips {
        /// Waypoint index of the skill's contact path.
        waypoint: usize,
        /// How far ahead of the pivot the leading edge lies (m).
        reach_m: f64,
        /// How far it must (m).
        needed_m: f64,
    },
    /// The subgoal leaves the object standing on an edge or corner, not resting on a face.
    #[error(
        "the object would not rest at the subgoal: its centroid is {inside_m:.3} m inside its support ({margin_m:.3} m needed)"
    )]
    UnstableGoal {
        /// How far inside the support polygon the centroid lies (m; negative: outside).
        inside_m: f64,
        /// The margin asked (m).
        margin_m: f64,
    },
    /// A skill precondition does not hold.
    #[error("precondition: {0}")]
    Precondition(String),
    /// A pull/push subgoal is not a planar motion.
    #[error(
        "subgoal is not SE(2): roll {roll_deg:.1} deg, pitch {pitch_deg:.1} deg, dz {dz_m:.4} m"
    )]
    NotSe2 {
        /// Roll (deg).
        roll_deg: f64,
        /// Pitch (deg).
        pitch_deg: f64,
        /// Height change (m).
        dz_m: f64,
    },
    /// The parameters are malformed (missing palm, NaN).
    #[error("bad skill parameters: {0}")]
    BadParams(String),
}

impl Infeasible {
    /// A short stable code for histograms and files.
    pub fn code(&self) -> &'static str {
        match self {
            Infeasible::PalmTable { .. } => "palm_table",
            Infeasible::Ik { .. } => "ik",
            Infeasible::JointLimit { .. } => "joint_limit",
            Infeasible::JointJump { .. } => "joint_jump",
            Infeasible::Singularity { .. } => "singularity",
            Infeasible::Collision { .. } => "collision",
            Infeasible::OffTable { .. } => "off_table",
            Infeasible::PushOffCentre { .. } => "push_off_centre",
            Infeasible::Tips { .. } => "tips",
            Infeasible::UnstableGoal { .. } => "unstable_goal",
            Infeasible::Precondition(_) => "precondition",
            Infeasible::NotSe2 { .. } => "not_se2",
            Infeasible::BadParams(_) => "bad_params",
        }
    }
}
