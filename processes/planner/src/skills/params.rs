//! Skill parameters and the tunables of motion generation.

use nalgebra::Isometry3;
use shared_types::messages::SkillKind;

/// The continuous parameters of one skill instance (world frame).
#[derive(Debug, Clone, PartialEq)]
pub struct SkillParams {
    /// Which skill.
    pub skill: SkillKind,
    /// Right palm contact pose at the start (used by right-arm skills and grasp).
    pub palm_right: Option<Isometry3<f64>>,
    /// Left palm contact pose at the start (used by left-arm skills and grasp).
    pub palm_left: Option<Isometry3<f64>>,
    /// Object subgoal transform T: object_end = T · object_start.
    pub transform: Isometry3<f64>,
}

/// Tunables of motion generation and feasibility (defaults: the original implementation).
#[derive(Debug, Clone, PartialEq)]
pub struct SkillOptions {
    /// Pre-pose distance back along the palm normal (m).
    pub pre_pose_m: f64,
    /// Cartesian step between IK waypoints (m).
    pub cart_step_m: f64,
    /// Angular step between IK waypoints (rad).
    pub ang_step_rad: f64,
    /// Largest joint change between consecutive waypoints (rad).
    pub jump_threshold_rad: f64,
    /// Smallest allowed singular value of the Jacobian.
    pub min_singular_value: f64,
    /// Collision margin (m).
    pub collision_margin_m: f64,
    /// Height the palms rise above the pre-/post-pose before and after a skill, so the free-space
    /// moves to and from home clear the object (m).
    pub depart_m: f64,
    /// How far a pulling palm presses into the object (m).
    pub press_m: f64,
    /// Total squeeze of a grasp (m), split between the palms.
    pub squeeze_m: f64,
    /// Lift height of a grasp (m).
    pub lift_m: f64,
    /// Angular step between IK waypoints while a grasp carries the object (rad): the arms move
    /// linearly in joint space between waypoints, which opens the squeeze between the two palms
    /// by about 1 mm in the middle of a 0.1 rad step (force dips below 1 N, the object slips by
    /// millimetres over a quarter turn); the gap shrinks with the square of the step.
    pub carry_ang_step_rad: f64,
    /// Largest roll/pitch of a pull or push subgoal (rad).
    pub max_tilt_rad: f64,
    /// Largest height change of a pull or push subgoal (m).
    pub max_dz_m: f64,
    /// Palm speed in free space (m/s).
    pub free_speed_mps: f64,
    /// Palm speed in contact (m/s).
    pub contact_speed_mps: f64,
    /// Palm angular speed (rad/s).
    pub angular_speed_rps: f64,
    /// Palm speed while a grasp carries the object (lift, turn, place; m/s).
    pub carry_speed_mps: f64,
    /// Palm angular speed while a grasp carries the object (rad/s).
    pub carry_angular_speed_rps: f64,
    /// Fraction of the joint velocity limit a trajectory may use.
    pub velocity_fraction: f64,
    /// Turning radius of the push's Dubins path (m).
    pub dubins_radius_m: f64,
    /// Step along the push's Dubins path (m).
    pub dubins_step_m: f64,
    /// Grasp precondition: object centroid x range (m).
    pub grasp_x_m: (f64, f64),
    /// Grasp precondition: object centroid y range (m).
    pub grasp_y_m: (f64, f64),
}

impl Default for SkillOptions {
    fn default() -> Self {
        SkillOptions {
            pre_pose_m: 0.05,
            cart_step_m: 0.01,
            ang_step_rad: 0.1,
            jump_threshold_rad: 0.5,
            min_singular_value: 0.01,
            collision_margin_m: 0.003,
            depart_m: 0.08,
            press_m: 0.0015,
            squeeze_m: 0.007,
            lift_m: 0.075,
            carry_ang_step_rad: 0.025,
            max_tilt_rad: 20f64.to_radians(),
            max_dz_m: 0.005,
            free_speed_mps: 0.15,
            contact_speed_mps: 0.05,
            angular_speed_rps: 0.6,
            carry_speed_mps: 0.15,
            carry_angular_speed_rps: 0.9,
            velocity_fraction: 0.5,
            dubins_radius_m: 0.125,
            dubins_step_m: 0.015,
            grasp_x_m: (0.35, 0.45),
            grasp_y_m: (-0.1, 0.1),
        }
    }
}
