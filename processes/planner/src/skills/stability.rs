//! Quasi-static checks that a pulled or pushed object does what the palm path assumes
//! (`docs/architecture.md` §6): it stays on the table, a push's line of force passes near the
//! object's centre (else the object turns away from the palm), and neither skill tips it over
//! under the table's friction; a grasp's subgoal leaves the object resting on a face. Checks of
//! the [`SkillChecks`] layer, below the skills.

use nalgebra::{Isometry3, Point3, Vector3};

use super::checks::SkillChecks;
use super::object::ObjectGeometry;
use super::verdict::Infeasible;

impl SkillChecks<'_> {
    /// Every waypoint's object pose keeps all of the object's points over the table top, at least
    /// `table_margin_m` inside its edges.
    pub fn on_table(
        &self,
        object: &ObjectGeometry,
        moved: &[Isometry3<f64>],
    ) -> Result<(), Infeasible> {
        let (x, y) = (self.world.table_x_m, self.world.table_y_m);
        let m = self.skills.table_margin_m;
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
    pub fn push_centred(
        &self,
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
        let allowed = self.skills.push_max_offset * (-lo).min(hi).max(0.0);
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
    pub fn no_tipping(
        &self,
        object: &ObjectGeometry,
        palm: &Isometry3<f64>,
        moved: &[Isometry3<f64>],
        pulled: bool,
    ) -> Result<(), Infeasible> {
        let c0 = object.centroid();
        let p0 = Point3::from(palm.translation.vector);
        let h = p0.z.max(0.0);
        let needed = self.skills.tip_safety * self.world.table_friction * h;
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
}

/// Points of the object within this of its lowest point at the goal are its support (m).
const SUPPORT_BAND_M: f64 = 0.003;

/// After `t` the object rests on a face: its centroid lies over the polygon of the points it
/// stands on (those within a few mm of its lowest), at least `margin_m` inside its edges. A
/// subgoal that stands the object on an edge or a corner (a mask spanning two faces registers
/// to such a tilt) lets it topple when the palms let go.
pub(super) fn rests_stably(
    object: &ObjectGeometry,
    t: &Isometry3<f64>,
    margin_m: f64,
) -> Result<(), Infeasible> {
    let points: Vec<Point3<f64>> = object.world_points().map(|p| t * p).collect();
    let lowest = points.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
    let mut base: Vec<(f64, f64)> = points
        .iter()
        .filter(|p| p.z <= lowest + SUPPORT_BAND_M)
        .map(|p| (p.x, p.y))
        .collect();
    let c = t * object.centroid();
    let inside = convex_hull(&mut base)
        .map(|hull| distance_inside(&hull, (c.x, c.y)))
        .unwrap_or(f64::NEG_INFINITY);
    if inside < margin_m {
        return Err(Infeasible::UnstableGoal {
            inside_m: inside.max(-1.0),
            margin_m,
        });
    }
    Ok(())
}

/// The convex hull of `points` counter-clockwise (Andrew's monotone chain); `None` for fewer
/// than three points not on one line.
fn convex_hull(points: &mut [(f64, f64)]) -> Option<Vec<(f64, f64)>> {
    points.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut hull: Vec<(f64, f64)> = Vec::with_capacity(points.len() + 1);
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &(f64, f64)>> = if pass == 0 {
            Box::new(points.iter())
        } else {
            Box::new(points.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    (hull.len() >= 3).then_some(hull)
}

/// How far `p` lies inside the counter-clockwise convex polygon `hull` (negative: outside).
fn distance_inside(hull: &[(f64, f64)], p: (f64, f64)) -> f64 {
    let mut inside = f64::INFINITY;
    for k in 0..hull.len() {
        let (a, b) = (hull[k], hull[(k + 1) % hull.len()]);
        let (ex, ey) = (b.0 - a.0, b.1 - a.1);
        let len = (ex * ex + ey * ey).sqrt();
        if len < 1e-12 {
            continue;
        }
        inside = inside.min((ex * (p.1 - a.1) - ey * (p.0 - a.0)) / len);
    }
    inside
}
