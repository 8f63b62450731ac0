//! Pull: one palm on the object's top face drags it across the table (SE(2) subgoal).

use nalgebra::{Isometry3, Translation3, Vector3};

use super::motion::{Infeasible, MotionPlanner, Segment, interpolate};
use super::object::ObjectGeometry;
use super::params::SkillParams;
use super::skill_arm;
use robot::Arm;
use robot::collision::PalmContact;

/// The palm pose moved `d` metres along its own y axis (the face normal).
pub(super) fn along_normal(palm: &Isometry3<f64>, d: f64) -> Isometry3<f64> {
    let n = palm.rotation * Vector3::y();
    Translation3::from(n * d) * palm
}

/// Which palms are active for a single-arm skill.
pub(super) fn contact_for(arm: Arm) -> PalmContact {
    PalmContact {
        right: arm == Arm::Right,
        left: arm == Arm::Left,
    }
}

/// The palm of a single-arm skill, or why it is missing.
pub(super) fn single_palm(params: &SkillParams) -> Result<(Arm, Isometry3<f64>), Infeasible> {
    let arm = skill_arm(params.skill)
        .ok_or_else(|| Infeasible::BadParams("not a single-arm skill".into()))?;
    let palm = match arm {
        Arm::Right => params.palm_right,
        Arm::Left => params.palm_left,
    }
    .ok_or_else(|| {
        Infeasible::BadParams(format!("{} needs a {arm:?} palm pose", params.skill.name()))
    })?;
    Ok((arm, palm))
}

/// One-arm segment with the other arm holding still.
pub(super) fn one_arm(
    arm: Arm,
    path: Vec<Isometry3<f64>>,
    object: Vec<Isometry3<f64>>,
    contact: bool,
    speed: f64,
    angular: f64,
) -> Segment {
    let (right, left) = match arm {
        Arm::Right => (Some(path), None),
        Arm::Left => (None, Some(path)),
    };
    Segment {
        right,
        left,
        object,
        contact,
        palms: contact_for(arm),
        speed_mps: speed,
        angular_speed_rps: angular,
    }
}

pub(super) fn segments(
    mp: &MotionPlanner,
    params: &SkillParams,
    object: &ObjectGeometry,
) -> Result<Vec<Segment>, Infeasible> {
    let (arm, palm) = single_palm(params)?;
    let o = &mp.options;
    mp.check_se2(&params.transform)?;
    let t = params.transform;
    mp.palm_table_free(arm, &palm, "start")?;
    mp.palm_table_free(arm, &(t * palm), "goal")?;
    let pressed = along_normal(&palm, -o.press_m);
    let pre = along_normal(&palm, o.pre_pose_m);
    let goal = t * pressed;
    let post = along_normal(&(t * palm), o.pre_pose_m);

    let mut approach = vec![pre];
    approach.extend(interpolate(&pre, &pressed, o.cart_step_m, o.ang_step_rad));
    let n = approach.len();
    let pull = interpolate(&pressed, &goal, o.cart_step_m, o.ang_step_rad);
    let moved: Vec<Isometry3<f64>> = pull.iter().map(|p| p * pressed.inverse()).collect();
    super::stability::on_table(mp, object, &moved)?;
    super::stability::no_tipping(mp, object, &palm, &moved, true)?;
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
