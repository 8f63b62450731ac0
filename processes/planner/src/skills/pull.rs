//! Pull: one palm on the object's top face drags it across the table (SE(2) subgoal). A skill
//! of the layer above the checks: its segments, for the path follower.

use nalgebra::Isometry3;

use super::checks::SkillChecks;
use super::object::ObjectGeometry;
use super::params::SkillParams;
use super::segment::{Segment, along_normal, interpolate, one_arm};
use super::verdict::Infeasible;

/// The segments of a pull: onto the top face from the pre-pose, the drag by the subgoal, back
/// off to the post-pose; after the checks of the subgoal, the palm's clearance of the table
/// and the object's way over the table.
pub(super) fn segments(
    checks: &SkillChecks,
    params: &SkillParams,
    object: &ObjectGeometry,
) -> Result<Vec<Segment>, Infeasible> {
    let (arm, palm) = params.single_palm()?;
    let o = checks.skills;
    checks.check_se2(&params.transform)?;
    let t = params.transform;
    checks.palm_table_free(arm, &palm, "start")?;
    checks.palm_table_free(arm, &(t * palm), "goal")?;
    let pressed = along_normal(&palm, -o.press_m);
    let pre = along_normal(&palm, o.pre_pose_m);
    let goal = t * pressed;
    let post = along_normal(&(t * palm), o.pre_pose_m);

    let mut approach = vec![pre];
    approach.extend(interpolate(&pre, &pressed, o.cart_step_m, o.ang_step_rad));
    let n = approach.len();
    let pull = interpolate(&pressed, &goal, o.cart_step_m, o.ang_step_rad);
    let moved: Vec<Isometry3<f64>> = pull.iter().map(|p| p * pressed.inverse()).collect();
    checks.on_table(object, &moved)?;
    checks.no_tipping(object, &palm, &moved, true)?;
    let retreat = interpolate(&goal, &post, o.cart_step_m, o.ang_step_rad);
    let m = retreat.len();
    Ok(vec![
        one_arm(
            arm,
            approach,
            vec![Isometry3::identity(); n],
            false,
            o.contact_speed_mps,
            o.angular_speed_rps,
        ),
        one_arm(
            arm,
            pull,
            moved,
            true,
            o.contact_speed_mps,
            o.angular_speed_rps,
        ),
        one_arm(
            arm,
            retreat,
            vec![t; m],
            false,
            o.contact_speed_mps,
            o.angular_speed_rps,
        ),
    ])
}
