//! The checks of a skill instance that need no arm motion (`docs/architecture.md` §6): the
//! parameters are finite and within reach, a pull or push subgoal is planar, a palm clears the
//! table at its start and goal, the grasp precondition; the quasi-static checks of
//! `stability` are on the same [`SkillChecks`]. The layer above the segments and
//! verdicts, below the skills.

use nalgebra::Isometry3;
use robot::collision::Environment;
use robot::{Arm, RobotModel};
use shared_types::config::{Config, Region, SkillsConfig};
use shared_types::messages::SkillKind;

use super::object::ObjectGeometry;
use super::verdict::Infeasible;

/// What the skills' checks read of the world beyond `[skills]`: the table top's extent, the
/// object–table friction and the grasp precondition region. Built in one place,
/// [`SkillWorld::from_config`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SkillWorld {
    /// The table top's x range (m).
    pub table_x_m: (f64, f64),
    /// The table top's y range (m).
    pub table_y_m: (f64, f64),
    /// Object–table friction coefficient (the product of the two materials').
    pub table_friction: f64,
    /// Where a grasp may begin: the object centroid's x and y ranges (`[regions]`).
    pub grasp_region: Region,
}

impl SkillWorld {
    /// The configured table (`[table]`), materials (`[table]`, `[object]`) and grasp region
    /// (`[regions]`).
    pub fn from_config(config: &Config) -> SkillWorld {
        let t = &config.table;
        let half = [t.size_xy_m[0] / 2.0, t.size_xy_m[1] / 2.0];
        SkillWorld {
            table_x_m: (t.center_xy_m[0] - half[0], t.center_xy_m[0] + half[0]),
            table_y_m: (t.center_xy_m[1] - half[1], t.center_xy_m[1] + half[1]),
            table_friction: t.friction * config.object.friction,
            grasp_region: config.regions.grasp(),
        }
    }
}

/// The checks of one motion planner: its tunables, world, table and robot, borrowed.
#[derive(Clone, Copy)]
pub(super) struct SkillChecks<'a> {
    /// The tunables (`[skills]`).
    pub skills: &'a SkillsConfig,
    /// The table's extent and friction, the grasp region.
    pub world: &'a SkillWorld,
    /// The table as an obstacle.
    pub table: &'a Environment,
    /// The robot (for its palm geometry).
    pub model: &'a RobotModel,
}

impl SkillChecks<'_> {
    /// Whether `skill`'s precondition on the object's position holds (the grasp region for a
    /// grasp; pull and push have none).
    pub fn precondition_holds(&self, skill: SkillKind, object: &ObjectGeometry) -> bool {
        let r = &self.world.grasp_region;
        match skill {
            SkillKind::Grasp => {
                let c = object.centroid();
                c.x > r.x_m.0 && c.x < r.x_m.1 && c.y > r.y_m.0 && c.y < r.y_m.1
            }
            _ => true,
        }
    }

    /// Checks that a pull/push subgoal is planar (SE(2)).
    pub fn check_se2(&self, t: &Isometry3<f64>) -> Result<(), Infeasible> {
        let (roll, pitch, _) = t.rotation.euler_angles();
        let dz = t.translation.z;
        // Tilt of the transform = angle between its z axis and world z.
        let tilt = (t.rotation * nalgebra::Vector3::z())
            .z
            .clamp(-1.0, 1.0)
            .acos();
        if tilt >= self.skills.max_tilt_deg.rad() || dz.abs() > self.skills.max_dz_m {
            return Err(Infeasible::NotSe2 {
                roll_deg: roll.to_degrees(),
                pitch_deg: pitch.to_degrees(),
                dz_m: dz,
            });
        }
        Ok(())
    }

    /// Palm pose of `arm` checked against the table (start/goal check).
    pub fn palm_table_free(
        &self,
        arm: Arm,
        palm: &Isometry3<f64>,
        at: &'static str,
    ) -> Result<(), Infeasible> {
        // The palm box in the world, from its pose relative to the tip frame.
        let chain = self.model.arm(arm);
        let Some(g) = chain.geometry.iter().find(|g| g.is_palm) else {
            return Ok(());
        };
        let tip_in_link = chain.tip;
        let palm_box = palm * tip_in_link.inverse() * g.local;
        let env = self.table;
        let shape = match g.shape {
            robot::LinkShape::Cuboid { half_extents } => robot::collision::box_object(half_extents),
            robot::LinkShape::Capsule {
                radius,
                half_length,
            } => parry3d::shape::SharedShape::capsule_z(half_length as f32, radius as f32),
        };
        let d = parry3d::query::distance(
            &cloud::convert::iso_to_pose(&palm_box),
            shape.as_ref(),
            &cloud::convert::iso_to_pose(&env.table.1),
            env.table.0.as_ref(),
        )
        .map(|d| d.distance as f64)
        .unwrap_or(0.0);
        if d <= self.skills.collision_margin_m {
            return Err(Infeasible::PalmTable { arm, at });
        }
        Ok(())
    }
}

/// Farthest a palm or a subgoal's translation may lie from the robot's origin (m): far beyond
/// either arm's reach and the table, and short enough that a path of 1 cm steps stays small
/// (a candidate's 1e30 m subgoal overflowed the path's allocation).
pub const MAX_EXTENT_M: f64 = 10.0;

/// `pose` (a palm or a subgoal) lies within [`MAX_EXTENT_M`] of the origin.
pub(super) fn within_reach(what: &str, pose: &Isometry3<f64>) -> Result<(), Infeasible> {
    let d = pose.translation.vector.norm();
    if d <= MAX_EXTENT_M {
        Ok(())
    } else {
        Err(Infeasible::BadParams(format!(
            "{what} {d:.3e} m from the origin, beyond {MAX_EXTENT_M} m"
        )))
    }
}

/// A subgoal with a NaN or infinite component is malformed.
pub(super) fn check_finite(t: &Isometry3<f64>) -> Result<(), Infeasible> {
    if t.translation
        .vector
        .iter()
        .chain(t.rotation.coords.iter())
        .all(|v| v.is_finite())
    {
        Ok(())
    } else {
        Err(Infeasible::BadParams("transform is not finite".into()))
    }
}
