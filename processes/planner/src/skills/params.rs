//! Skill parameters and the tunables of motion generation.

use nalgebra::Isometry3;
use shared_types::config::Config;
use shared_types::messages::{Candidate, SkillKind};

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
    /// Share of each joint's offset from mid-range taken back per followed waypoint.
    pub null_space_gain: f64,
    /// Turning radius of the push's Dubins path (m).
    pub dubins_radius_m: f64,
    /// Step along the push's Dubins path (m).
    pub dubins_step_m: f64,
    /// The table top's x and y ranges (m).
    pub table_xy_m: ((f64, f64), (f64, f64)),
    /// How far inside the table's edges a pulled or pushed object must stay (m).
    pub table_margin_m: f64,
    /// Object–table friction coefficient (the product of the two materials').
    pub table_friction: f64,
    /// Largest offset of a push's line of force from the centroid, as a share of the object's
    /// half width across the push.
    pub push_max_offset: f64,
    /// Factor on the friction lever a pulled or pushed object's leading edge must clear.
    pub tip_safety: f64,
    /// Grasp precondition: object centroid x range (m).
    pub grasp_x_m: (f64, f64),
    /// Grasp precondition: object centroid y range (m).
    pub grasp_y_m: (f64, f64),
}

impl SkillOptions {
    /// The configured skills (`[skills]`) with the grasp precondition of `[regions]`.
    pub fn from_config(config: &Config) -> SkillOptions {
        let k = &config.skills;
        let grasp = config.regions.grasp();
        SkillOptions {
            pre_pose_m: k.pre_pose_m,
            cart_step_m: k.cart_step_m,
            ang_step_rad: k.ang_step_rad,
            jump_threshold_rad: k.jump_threshold_rad,
            min_singular_value: k.min_singular_value,
            collision_margin_m: k.collision_margin_m,
            depart_m: k.depart_m,
            press_m: k.press_m,
            squeeze_m: k.squeeze_m,
            lift_m: k.lift_m,
            carry_ang_step_rad: k.carry_ang_step_rad,
            max_tilt_rad: k.max_tilt_deg.to_radians(),
            max_dz_m: k.max_dz_m,
            free_speed_mps: k.free_speed_mps,
            contact_speed_mps: k.contact_speed_mps,
            angular_speed_rps: k.angular_speed_rps,
            carry_speed_mps: k.carry_speed_mps,
            carry_angular_speed_rps: k.carry_angular_speed_rps,
            velocity_fraction: k.velocity_fraction,
            null_space_gain: k.null_space_gain,
            dubins_radius_m: k.dubins_radius_m,
            dubins_step_m: k.dubins_step_m,
            table_xy_m: {
                let t = &config.table;
                let half = [t.size_xy_m[0] / 2.0, t.size_xy_m[1] / 2.0];
                (
                    (t.center_xy_m[0] - half[0], t.center_xy_m[0] + half[0]),
                    (t.center_xy_m[1] - half[1], t.center_xy_m[1] + half[1]),
                )
            },
            table_margin_m: k.table_margin_m,
            table_friction: config.table.friction * config.object.friction,
            push_max_offset: k.push_max_offset,
            tip_safety: k.tip_safety,
            grasp_x_m: grasp.x_m,
            grasp_y_m: grasp.y_m,
        }
    }
}

impl Default for SkillOptions {
    /// The bundled configuration's skills.
    fn default() -> Self {
        SkillOptions::from_config(&Config::default_config())
    }
}

impl SkillParams {
    /// The parameters of a wire candidate with subgoal `transform` (the candidate's own when it
    /// has one, else its registered mask's): the palms `skill` uses, the others `None`.
    pub fn from_candidate(
        skill: SkillKind,
        candidate: &Candidate,
        transform: Isometry3<f64>,
    ) -> SkillParams {
        let (right, left) = skill.palms();
        SkillParams {
            skill,
            palm_right: right.then(|| candidate.palm_right.to_isometry()),
            palm_left: left.then(|| candidate.palm_left.to_isometry()),
            transform,
        }
    }
}
