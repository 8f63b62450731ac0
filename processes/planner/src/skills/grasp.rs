//! Grasp-reorient: both palms squeeze antipodal side faces, lift, rotate/move by T, place,
//! release (full SE(3) subgoal). A skill of the layer above the checks: its segments, for the
//! path follower.

use nalgebra::{Isometry3, Translation3, Vector3};
use shared_types::messages::SkillKind;

use super::checks::SkillChecks;
use super::object::ObjectGeometry;
use super::segment::{Segment, along_normal, both, interpolate};
use super::stability::rests_stably;
use super::verdict::Infeasible;

/// Palm paths for both palms through a sequence of object transforms (palms rigidly attached).
fn attached(
    transforms: &[Isometry3<f64>],
    right: &Isometry3<f64>,
    left: &Isometry3<f64>,
) -> (Vec<Isometry3<f64>>, Vec<Isometry3<f64>>) {
    (
        transforms.iter().map(|t| t * right).collect(),
        transforms.iter().map(|t| t * left).collect(),
    )
}

/// Object transforms from `a` to `b`: the centroid `c` moves on a straight line while the
/// object turns about it.
fn object_path(
    a: &Isometry3<f64>,
    b: &Isometry3<f64>,
    c: &nalgebra::Point3<f64>,
    lin: f64,
    ang: f64,
) -> Vec<Isometry3<f64>> {
    let ca = a * c;
    let cb = b * c;
    let d = (cb - ca).norm();
    let r = a.rotation.angle_to(&b.rotation);
    let n = ((d / lin).ceil().max((r / ang).ceil()).max(1.0)) as usize;
    (1..=n)
        .map(|i| {
            let s = i as f64 / n as f64;
            let rot = a.rotation.slerp(&b.rotation, s);
            let centre = ca.coords.lerp(&cb.coords, s);
            // rot · (p − c) + centre
            Translation3::from(centre) * rot * Translation3::from(-c.coords)
        })
        .collect()
}

/// The approach of a grasp, which does not depend on its subgoal: both palms from their
/// pre-poses onto the faces and into the squeeze, after the checks of the grasp region, the
/// antipodal normals and the palms' clearance of the table at the start.
pub(super) fn approach(
    checks: &SkillChecks,
    right: &Isometry3<f64>,
    left: &Isometry3<f64>,
    object: &ObjectGeometry,
) -> Result<Segment, Infeasible> {
    let o = checks.skills;
    let c = object.centroid();
    if !checks.precondition_holds(SkillKind::Grasp, object) {
        let region = &checks.world.grasp_region;
        return Err(Infeasible::Precondition(format!(
            "object centroid ({:.3}, {:.3}) outside the grasp region x {:?}, y {:?}",
            c.x, c.y, region.x_m, region.y_m
        )));
    }
    let nr = right.rotation * Vector3::y();
    let nl = left.rotation * Vector3::y();
    if nr.dot(&nl) > -0.9 {
        return Err(Infeasible::Precondition(format!(
            "palm normals are not antipodal (cos {:.2})",
            nr.dot(&nl)
        )));
    }
    checks.palm_table_free(robot::Arm::Right, right, "start")?;
    checks.palm_table_free(robot::Arm::Left, left, "start")?;
    let (rp, lp) = squeezed(checks, right, left);
    let (rpre, lpre) = (
        along_normal(right, o.pre_pose_m),
        along_normal(left, o.pre_pose_m),
    );
    let (lin, ang) = (o.cart_step_m, o.ang_step_rad);
    let mut ar = vec![rpre];
    ar.extend(interpolate(&rpre, &rp, lin, ang));
    let mut al = vec![lpre];
    al.extend(interpolate(&lpre, &lp, lin, ang));
    let n = ar.len().max(al.len());
    ar.resize(n, rp);
    al.resize(n, lp);
    Ok(both(
        ar,
        al,
        vec![Isometry3::identity(); n],
        false,
        o.contact_speed_mps,
        o.angular_speed_rps,
    ))
}

/// The palm poses of the squeeze: each palm pushed into its face by half the squeeze.
fn squeezed(
    checks: &SkillChecks,
    right: &Isometry3<f64>,
    left: &Isometry3<f64>,
) -> (Isometry3<f64>, Isometry3<f64>) {
    let half = checks.skills.squeeze_m / 2.0;
    (along_normal(right, -half), along_normal(left, -half))
}

/// The rest of a grasp by the subgoal `t`: lift, move and turn by `t`, put down, release back
/// to the pre-poses; after the check of the palms' clearance of the table at the goal.
pub(super) fn carry(
    checks: &SkillChecks,
    right: &Isometry3<f64>,
    left: &Isometry3<f64>,
    object: &ObjectGeometry,
    t: &Isometry3<f64>,
) -> Result<Vec<Segment>, Infeasible> {
    let o = checks.skills;
    let t = *t;
    rests_stably(object, &t, o.table_margin_m / 2.0)?;
    checks.palm_table_free(robot::Arm::Right, &(t * right), "goal")?;
    checks.palm_table_free(robot::Arm::Left, &(t * left), "goal")?;
    let c = object.centroid();
    let (rp, lp) = squeezed(checks, right, left);
    let (lin, ang) = (o.cart_step_m, o.ang_step_rad);
    let lift = Isometry3::translation(0.0, 0.0, o.lift_m);
    let carry_ang = o.carry_ang_step_rad;
    let up = object_path(&Isometry3::identity(), &lift, &c, lin, carry_ang);
    let turn = object_path(&lift, &(lift * t), &c, lin, carry_ang);
    let down = object_path(&(lift * t), &t, &c, lin, carry_ang);
    let mut carry: Vec<Isometry3<f64>> = up;
    carry.extend(turn);
    carry.extend(down);
    let (cr, cl) = attached(&carry, &rp, &lp);
    let hold = both(
        cr,
        cl,
        carry,
        true,
        o.carry_speed_mps,
        o.carry_angular_speed_rps,
    );

    let (gr, gl) = (t * rp, t * lp);
    let (pr, pl) = (
        along_normal(&(t * right), o.pre_pose_m),
        along_normal(&(t * left), o.pre_pose_m),
    );
    let mut rr = interpolate(&gr, &pr, lin, ang);
    let mut rl = interpolate(&gl, &pl, lin, ang);
    let m = rr.len().max(rl.len());
    rr.resize(m, pr);
    rl.resize(m, pl);
    let release = both(
        rr,
        rl,
        vec![t; m],
        false,
        o.release_speed_mps,
        o.angular_speed_rps,
    );
    Ok(vec![hold, release])
}
