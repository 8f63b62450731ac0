//! Grasp-reorient: both palms squeeze antipodal side faces, lift, rotate/move by T, place,
//! release (full SE(3) subgoal).

use nalgebra::{Isometry3, Translation3, Vector3};

use super::motion::{Infeasible, MotionPlanner, Segment, interpolate};
use super::object::ObjectGeometry;
use super::pull::along_normal;
use robot::collision::PalmContact;
use shared_types::messages::SkillKind;

fn both(
    right: Vec<Isometry3<f64>>,
    left: Vec<Isometry3<f64>>,
    object: Vec<Isometry3<f64>>,
    contact: bool,
    speed: f64,
    angular: f64,
) -> Segment {
    Segment {
        right: Some(right),
        left: Some(left),
        object,
        contact,
        palms: PalmContact {
            right: true,
            left: true,
        },
        speed_mps: speed,
        angular_speed_rps: angular,
    }
}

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
    mp: &MotionPlanner,
    right: &Isometry3<f64>,
    left: &Isometry3<f64>,
    object: &ObjectGeometry,
) -> Result<Segment, Infeasible> {
    let o = &mp.options;
    let c = object.centroid();
    if !mp.precondition_holds(SkillKind::Grasp, object) {
        return Err(Infeasible::Precondition(format!(
            "object centroid ({:.3}, {:.3}) outside the grasp region x {:?}, y {:?}",
            c.x, c.y, o.grasp_x_m, o.grasp_y_m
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
    mp.palm_table_free(robot::Arm::Right, right, "start")?;
    mp.palm_table_free(robot::Arm::Left, left, "start")?;
    let (rp, lp) = squeezed(mp, right, left);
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
    mp: &MotionPlanner,
    right: &Isometry3<f64>,
    left: &Isometry3<f64>,
) -> (Isometry3<f64>, Isometry3<f64>) {
    let half = mp.options.squeeze_m / 2.0;
    (along_normal(right, -half), along_normal(left, -half))
}

/// The rest of a grasp by the subgoal `t`: lift, move and turn by `t`, put down, release back
/// to the pre-poses; after the check of the palms' clearance of the table at the goal.
pub(super) fn carry(
    mp: &MotionPlanner,
    right: &Isometry3<f64>,
    left: &Isometry3<f64>,
    object: &ObjectGeometry,
    t: &Isometry3<f64>,
) -> Result<Vec<Segment>, Infeasible> {
    let o = &mp.options;
    let t = *t;
    super::stability::rests_stably(object, &t, o.table_margin_m / 2.0)?;
    mp.palm_table_free(robot::Arm::Right, &(t * right), "goal")?;
    mp.palm_table_free(robot::Arm::Left, &(t * left), "goal")?;
    let c = object.centroid();
    let (rp, lp) = squeezed(mp, right, left);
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
        o.contact_speed_mps,
        o.angular_speed_rps,
    );
    Ok(vec![hold, release])
}
