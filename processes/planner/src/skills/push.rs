//! Push: one palm on a side face pushes the object along a Dubins path (SE(2) subgoal).

use nalgebra::{Isometry3, Translation3, Vector3};

use super::dubins::dubins_path;
use super::motion::{Infeasible, MotionPlanner, Segment, interpolate, yaw_rotation};
use super::object::ObjectGeometry;
use super::params::SkillParams;
use super::pull::{along_normal, one_arm, single_palm};
use super::stability;

pub(super) fn segments(
    mp: &MotionPlanner,
    params: &SkillParams,
    object: &ObjectGeometry,
) -> Result<Vec<Segment>, Infeasible> {
    let (arm, palm) = single_palm(params)?;
    let o = &mp.options;
    mp.check_se2(&params.transform)?;
    let t = params.transform;
    let n = palm.rotation * Vector3::y();
    if n.z.abs() > 0.3 {
        return Err(Infeasible::Precondition(format!(
            "push palm normal {n:?} is not horizontal"
        )));
    }
    mp.palm_table_free(arm, &palm, "start")?;
    mp.palm_table_free(arm, &(t * palm), "goal")?;
    stability::push_centred(mp, object, &palm)?;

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

    stability::on_table(mp, object, &moved)?;
    stability::no_tipping(mp, object, &palm, &moved, false)?;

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
