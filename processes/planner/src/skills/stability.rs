//! Quasi-static checks that a pulled or pushed object does what the palm path assumes
//! (`docs/architecture.md` §6): it stays on the table, a push's line of force passes near the
//! object's centre (else the object turns away from the palm), and neither skill tips it over
//! under the table's friction.

use nalgebra::{Isometry3, Point3, Vector3};

use super::motion::{Infeasible, MotionPlanner};
use super::object::ObjectGeometry;

/// Every waypoint's object pose keeps all of the object's points over the table top, at least
/// `table_margin_m` inside its edges.
pub(super) fn on_table(
    mp: &MotionPlanner,
    object: &ObjectGeometry,
    moved: &[Isometry3<f64>],
) -> Result<(), Infeasible> {
    let o = &mp.options;
    let (x, y) = o.table_xy_m;
    let m = o.table_margin_m;
    for (waypoint, t) in moved.iter().enumerate() {
        for p in object.world_points() {
            let q = t * p;
            if q.x < x.0 + m || q.x > x.1 - m || q.y < y.0 + m || q.y > y.1 - m {
                return Err(Infeasible::OffTable {
                    waypoint,
                    x_m: q.x,
                    y_m: q.y,
                });
            }
        }
    }
    Ok(())
}

/// A push with the palm at `palm` (its y axis the face's outward normal): the line of force
/// through the contact must pass within `push_max_offset` of the object's half width (across the
/// push) of its centroid.
pub(super) fn push_centred(
    mp: &MotionPlanner,
    object: &ObjectGeometry,
    palm: &Isometry3<f64>,
) -> Result<(), Infeasible> {
    let n = palm.rotation * Vector3::y();
    let across = Vector3::new(-n.y, n.x, 0.0);
    if across.norm() < 1e-9 {
        return Ok(());
    }
    let across = across.normalize();
    let c = object.centroid();
    let (lo, hi) = object
        .world_points()
        .map(|p| (p - c).dot(&across))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    let offset = (Point3::from(palm.translation.vector) - c).dot(&across);
    let allowed = mp.options.push_max_offset * (-lo).min(hi).max(0.0);
    if offset.abs() > allowed {
        return Err(Infeasible::PushOffCentre {
            offset_m: offset.abs(),
            allowed_m: allowed,
        });
    }
    Ok(())
}

/// The object does not tip over its leading edge while the palm (at `palm` on the object at
/// its start) drags or pushes it through `moved`. Table friction μ resists the motion at the
/// base. A pulling palm presses down far harder than the object weighs, so the object tips
/// once the leading edge lies nearer than μ · h ahead of the contact (h: contact height); a
/// pushing palm presses sideways, so the weight at the centroid must reach further than μ · h
/// ahead. `tip_safety` scales μ · h.
pub(super) fn no_tipping(
    mp: &MotionPlanner,
    object: &ObjectGeometry,
    palm: &Isometry3<f64>,
    moved: &[Isometry3<f64>],
    pulled: bool,
) -> Result<(), Infeasible> {
    let o = &mp.options;
    let c0 = object.centroid();
    let p0 = Point3::from(palm.translation.vector);
    let h = p0.z.max(0.0);
    let needed = o.tip_safety * o.table_friction * h;
    for (waypoint, pair) in moved.windows(2).enumerate() {
        let (a, b) = (pair[0], pair[1]);
        let step = b * c0 - a * c0;
        let step = Vector3::new(step.x, step.y, 0.0);
        if step.norm() < 1e-4 {
            continue;
        }
        let d = step.normalize();
        let lead = object
            .world_points()
            .map(|p| (a * p).coords.dot(&d))
            .fold(f64::NEG_INFINITY, f64::max);
        let pivot = if pulled { a * p0 } else { a * c0 };
        let reach = lead - pivot.coords.dot(&d);
        if reach < needed {
            return Err(Infeasible::Tips {
                waypoint: waypoint + 1,
                reach_m: reach,
                needed_m: needed,
            });
        }
    }
    Ok(())
}
