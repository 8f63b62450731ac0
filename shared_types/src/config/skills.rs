//! The config sections of the skills: `[skills]` (motion generation and feasibility) and
//! `[regions]` (where each skill starts and the grasp precondition, defined once).

use serde::{Deserialize, Serialize};

use super::ConfigError;
use super::check::{finite, positive, range};
use super::units::Degrees;
use crate::messages::SkillKind;

/// `[skills]`: how the skills turn parameters into checked joint trajectories.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SkillsConfig {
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
    /// Height the palms rise above the pre-/post-pose before and after a skill (m).
    pub depart_m: f64,
    /// How far a pulling palm presses into the object (m).
    pub press_m: f64,
    /// Total squeeze of a grasp (m), split between the palms.
    pub squeeze_m: f64,
    /// Lift height of a grasp (m).
    pub lift_m: f64,
    /// Angular step between IK waypoints while a grasp carries the object (rad).
    pub carry_ang_step_rad: f64,
    /// Largest roll/pitch of a pull or push subgoal (deg; read in radians, `.rad()`).
    pub max_tilt_deg: Degrees,
    /// Largest height change of a pull or push subgoal (m).
    pub max_dz_m: f64,
    /// Palm speed in free space (m/s).
    pub free_speed_mps: f64,
    /// Palm speed in contact (m/s).
    pub contact_speed_mps: f64,
    /// Palm speed while a grasp lets go of the object it put down (m/s): slower than
    /// `contact_speed_mps`, since an object lying on a round side rolls away from a quick
    /// release.
    pub release_speed_mps: f64,
    /// Palm angular speed (rad/s).
    pub angular_speed_rps: f64,
    /// Palm speed while a grasp carries the object (m/s).
    pub carry_speed_mps: f64,
    /// Palm angular speed while a grasp carries the object (rad/s).
    pub carry_angular_speed_rps: f64,
    /// Fraction of the joint velocity limit a trajectory may use.
    pub velocity_fraction: f64,
    /// Per waypoint of a followed palm path, the share of each joint's offset from the middle of
    /// its range that the arm's self-motion takes back (0 disables it).
    pub null_space_gain: f64,
    /// How far inside the table's edges a pulled or pushed object must stay (m).
    pub table_margin_m: f64,
    /// Largest offset of a push's line of force from the object's centroid, as a share of its
    /// half width across the push.
    pub push_max_offset: f64,
    /// Factor on the friction lever (friction × contact height) that a pulled or pushed
    /// object's leading edge must clear for it not to tip.
    pub tip_safety: f64,
    /// Turning radius of the push's Dubins path (m); heuristic push arcs turn no tighter.
    pub dubins_radius_m: f64,
    /// Step along the push's Dubins path (m).
    pub dubins_step_m: f64,
}

impl SkillsConfig {
    /// Checks every value; the error names the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let lengths = [
            ("skills.pre_pose_m", self.pre_pose_m, 0.5),
            ("skills.cart_step_m", self.cart_step_m, 0.1),
            ("skills.collision_margin_m", self.collision_margin_m, 0.1),
            ("skills.depart_m", self.depart_m, 0.5),
            ("skills.press_m", self.press_m, 0.02),
            ("skills.squeeze_m", self.squeeze_m, 0.05),
            ("skills.lift_m", self.lift_m, 0.5),
            ("skills.max_dz_m", self.max_dz_m, 0.1),
            ("skills.dubins_radius_m", self.dubins_radius_m, 2.0),
            ("skills.dubins_step_m", self.dubins_step_m, 0.2),
            ("skills.table_margin_m", self.table_margin_m, 0.5),
        ];
        let rates = [
            ("skills.ang_step_rad", self.ang_step_rad, 1.0),
            ("skills.jump_threshold_rad", self.jump_threshold_rad, 3.2),
            ("skills.min_singular_value", self.min_singular_value, 1.0),
            ("skills.carry_ang_step_rad", self.carry_ang_step_rad, 1.0),
            ("skills.max_tilt_deg", self.max_tilt_deg.deg(), 90.0),
            ("skills.free_speed_mps", self.free_speed_mps, 2.0),
            ("skills.contact_speed_mps", self.contact_speed_mps, 2.0),
            ("skills.release_speed_mps", self.release_speed_mps, 2.0),
            ("skills.angular_speed_rps", self.angular_speed_rps, 10.0),
            ("skills.carry_speed_mps", self.carry_speed_mps, 2.0),
            (
                "skills.carry_angular_speed_rps",
                self.carry_angular_speed_rps,
                10.0,
            ),
            ("skills.velocity_fraction", self.velocity_fraction, 1.0),
            ("skills.push_max_offset", self.push_max_offset, 1.0),
            ("skills.tip_safety", self.tip_safety, 10.0),
        ];
        for (key, v, hi) in lengths.into_iter().chain(rates) {
            positive(key, v, hi)?;
        }
        if !(0.0..=1.0).contains(&self.null_space_gain) {
            return Err(ConfigError::Range {
                key: "skills.null_space_gain".into(),
                value: self.null_space_gain.to_string(),
                allowed: "allowed [0, 1]".into(),
            });
        }
        Ok(())
    }
}

/// A region of the table: centroid x and y ranges and a yaw bound.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Region {
    /// Centroid x range (m).
    pub x_m: (f64, f64),
    /// Centroid y range (m).
    pub y_m: (f64, f64),
    /// Yaw drawn in ±this (rad).
    pub yaw_rad: f64,
}

impl Region {
    /// Whether the centroid (x, y) lies inside (bounds included).
    pub fn contains(&self, x: f64, y: f64) -> bool {
        (self.x_m.0..=self.x_m.1).contains(&x) && (self.y_m.0..=self.y_m.1).contains(&y)
    }

    /// The part of this region inside the x and y ranges (same yaw); `None` if it is empty.
    pub fn within(&self, x_m: (f64, f64), y_m: (f64, f64)) -> Option<Region> {
        let x = (self.x_m.0.max(x_m.0), self.x_m.1.min(x_m.1));
        let y = (self.y_m.0.max(y_m.0), self.y_m.1.min(y_m.1));
        (x.0 < x.1 && y.0 < y.1).then_some(Region {
            x_m: x,
            y_m: y,
            yaw_rad: self.yaw_rad,
        })
    }
}

/// `[regions]`: where each skill starts (`docs/architecture.md` §5), and the grasp precondition. The left arm's
/// push region is the right arm's mirrored in y.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegionsConfig {
    /// Pull start (and subgoal) region: centroid x range (m).
    pub pull_x_m: [f64; 2],
    /// Pull region: centroid y range (m).
    pub pull_y_m: [f64; 2],
    /// Pull starts: yaw drawn in ±this (rad).
    pub pull_yaw_rad: f64,
    /// Right-arm push start (and subgoal) region: centroid x range (m).
    pub push_x_m: [f64; 2],
    /// Right-arm push region: centroid y range (m).
    pub push_y_m: [f64; 2],
    /// Push starts: yaw drawn in ±this (rad).
    pub push_yaw_rad: f64,
    /// Grasp starts: centroid x range (m), inside the precondition.
    pub grasp_start_x_m: [f64; 2],
    /// Grasp starts: centroid y range (m).
    pub grasp_start_y_m: [f64; 2],
    /// Grasp starts: yaw drawn in ±this (rad).
    pub grasp_yaw_rad: f64,
    /// Grasp precondition: object centroid x range (m).
    pub grasp_x_m: [f64; 2],
    /// Grasp precondition: object centroid y range (m).
    pub grasp_y_m: [f64; 2],
}

impl RegionsConfig {
    /// Where `skill` starts.
    pub fn start(&self, skill: SkillKind) -> Region {
        let pair = |v: [f64; 2]| (v[0], v[1]);
        match skill {
            SkillKind::PullRight | SkillKind::PullLeft => Region {
                x_m: pair(self.pull_x_m),
                y_m: pair(self.pull_y_m),
                yaw_rad: self.pull_yaw_rad,
            },
            SkillKind::PushRight => Region {
                x_m: pair(self.push_x_m),
                y_m: pair(self.push_y_m),
                yaw_rad: self.push_yaw_rad,
            },
            SkillKind::PushLeft => Region {
                x_m: pair(self.push_x_m),
                y_m: (-self.push_y_m[1], -self.push_y_m[0]),
                yaw_rad: self.push_yaw_rad,
            },
            SkillKind::Grasp => Region {
                x_m: pair(self.grasp_start_x_m),
                y_m: pair(self.grasp_start_y_m),
                yaw_rad: self.grasp_yaw_rad,
            },
        }
    }

    /// The grasp precondition: where a grasp may begin (any yaw).
    pub fn grasp(&self) -> Region {
        Region {
            x_m: (self.grasp_x_m[0], self.grasp_x_m[1]),
            y_m: (self.grasp_y_m[0], self.grasp_y_m[1]),
            yaw_rad: std::f64::consts::PI,
        }
    }

    /// Checks every range is finite, ordered and on a 2 m table, and the yaws in [0, π].
    pub fn validate(&self) -> Result<(), ConfigError> {
        let ranges = [
            ("regions.pull_x_m", self.pull_x_m),
            ("regions.pull_y_m", self.pull_y_m),
            ("regions.push_x_m", self.push_x_m),
            ("regions.push_y_m", self.push_y_m),
            ("regions.grasp_start_x_m", self.grasp_start_x_m),
            ("regions.grasp_start_y_m", self.grasp_start_y_m),
            ("regions.grasp_x_m", self.grasp_x_m),
            ("regions.grasp_y_m", self.grasp_y_m),
        ];
        for (key, [lo, hi]) in ranges {
            finite(key, &[lo, hi])?;
            if !(lo < hi && lo >= -2.0 && hi <= 2.0) {
                return Err(ConfigError::Range {
                    key: key.into(),
                    value: format!("[{lo}, {hi}]"),
                    allowed: "lo < hi within [-2, 2] m".into(),
                });
            }
        }
        for (key, v) in [
            ("regions.pull_yaw_rad", self.pull_yaw_rad),
            ("regions.push_yaw_rad", self.push_yaw_rad),
            ("regions.grasp_yaw_rad", self.grasp_yaw_rad),
        ] {
            finite(key, &[v])?;
            range(key, v, 0.0, std::f64::consts::PI)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_6};

    /// Start yaws are kept in radians: `30f64.to_radians()` is one ulp below `FRAC_PI_6`, and
    /// that ulp changed every grasp dataset when the regions moved into the config.
    #[test]
    fn the_bundled_regions_keep_the_exact_start_yaws() {
        let r = Config::default_config().regions;
        assert_eq!(
            r.start(SkillKind::Grasp).yaw_rad.to_bits(),
            FRAC_PI_6.to_bits()
        );
        assert_eq!(
            r.start(SkillKind::PullLeft).yaw_rad.to_bits(),
            FRAC_PI_2.to_bits()
        );
        assert_eq!(
            r.start(SkillKind::PushRight).yaw_rad.to_bits(),
            FRAC_PI_2.to_bits()
        );
        assert_ne!(30f64.to_radians().to_bits(), FRAC_PI_6.to_bits());
    }

    #[test]
    fn the_left_push_region_mirrors_the_right_one_and_bad_ranges_are_refused() {
        let mut r = Config::default_config().regions;
        let (right, left) = (r.start(SkillKind::PushRight), r.start(SkillKind::PushLeft));
        assert_eq!(left.y_m, (-right.y_m.1, -right.y_m.0));
        r.pull_x_m = [0.5, 0.2];
        let e = r.validate().unwrap_err().to_string();
        assert!(e.contains("regions.pull_x_m"), "{e}");
    }
}
