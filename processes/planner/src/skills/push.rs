//! Push: one palm on a side face pushes the object along a Dubins path (SE(2) subgoal). A
//! skill of the layer above the checks: its segments, for the path follower.

use nalgebra::{Isometry3, Translation3, Vector3};

use super::checks::SkillChecks;
use super::dubins::dubins_path;
use super::object::ObjectGeometry;
use super::params::SkillParams;
use super::segment::{Segment, along_normal, interpolate, one_arm, yaw_rotation};
use super::verdict::Infeasible;

/// The segments of a push: onto the side face from the pre-pose, the push along the Dubins
/// path to the subgoal, back off to the post-pose; after the checks of the subgoal, the palm
/// (horizontal, clear of the table, on the object's centre line) and the object's way over the
/// table.
pub(super) fn segments(
    checks: &SkillChecks,
    params: &SkillParams,
    object: &ObjectGeometry,
) -> Result<Vec<Segment>, Infeasible> {
    let (arm, palm) = params.single_palm()?;
    let o = checks.skills;
    checks.check_se2(&params.transform)?;
    let t = params.transform;
    let n = palm.rotation * Vector3::y();
    if n.z.abs() > 0.3 {
        return Err(Infeasible::Precondition(format!(
            "push palm normal {n:?} is not horizontal"
        )));
    }
    checks.palm_table_free(arm, &palm, "start")?;
    checks.palm_table_free(arm, &(t * palm), "goal")?;
    checks.push_centred(object, &palm)?;

    // The object moves like a car heading along the push direction (−n), turning with the
    // configured radius, from its centroid to the subgoal's.
    let c0 = object.centroid();
    let heading = (-n.y).atan2(-n.x);
    let (_, _, dyaw) = t.rotation.euler_angles();
    let c1 = t * c0;
    let path = dubins_path(
        (c0.x, c0.y, heading),
        (c1.x, c1.y, heading + dyaw),
        o.dubins_radius_m,
    )
    .ok_or_else(|| Infeasible::Precondition("no Dubins path to the subgoal".into()))?;
    let samples = path.sample(o.dubins_step_m);
    let to_origin = Translation3::new(-c0.x, -c0.y, 0.0);
    let moved: Vec<Isometry3<f64>> = samples
        .iter()
        .map(|&(x, y, th)| Translation3::new(x, y, 0.0) * yaw_rotation(th - heading) * to_origin)
        .collect();
    // The Dubins end equals the subgoal up to numerical error; end exactly on it.
    let mut moved = moved;
    if let Some(last) = moved.last_mut() {
        *last = t;
    }

    checks.on_table(object, &moved)?;
    checks.no_tipping(object, &palm, &moved, false)?;

    let pressed = along_normal(&palm, -o.press_m);
    let pre = along_normal(&palm, o.pre_pose_m);
    let mut approach = vec![pre];
    approach.extend(interpolate(&pre, &pressed, o.cart_step_m, o.ang_step_rad));
    let k = approach.len();
    let push: Vec<Isometry3<f64>> = moved.iter().map(|m| m * pressed).collect();
    let goal = t * pressed;
    let post = along_normal(&(t * palm), o.pre_pose_m);
    let retreat = interpolate(&goal, &post, o.cart_step_m, o.ang_step_rad);
    let r = retreat.len();
    Ok(vec![
        one_arm(
            arm,
            approach,
            vec![Isometry3::identity(); k],
            false,
            o.contact_speed_mps,
            o.angular_speed_rps,
        ),
        one_arm(
            arm,
            push,
            moved,
            true,
            o.contact_speed_mps,
            o.angular_speed_rps,
        ),
        one_arm(
            arm,
            retreat,
            vec![t; r],
            false,
            o.contact_speed_mps,
            o.angular_speed_rps,
        ),
    ])
}
