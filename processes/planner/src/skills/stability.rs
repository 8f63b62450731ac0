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

    /// The object does not tip over an edge of its support while the palm (at `palm` on the
    /// object at its start) drags or pushes it through `moved`, checked at every waypoint. Table
    /// friction μ resists the motion at the base, which moves the centre of pressure μ · h ahead
    /// of the palm's contact (h: contact height) for a pull, whose palm presses down far harder
    /// than the object weighs, or ahead of the centroid for a push, whose palm presses sideways.
    /// That point, `tip_safety` · μ · h ahead along the motion, must stay inside the support
    /// polygon.
    ///
    /// The support is what stands on the table at that waypoint (see [`support_polygon`]), not
    /// the whole outline: a box's bottom edge reaches as far as its top, but a cylinder lying on
    /// its side stands on a line below its axis and rolls over it however it is pushed across it
    /// or pulled from above.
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
            let pivot = if pulled { a * p0 } else { a * c0 };
            let reach = support_polygon(object, &a, 0.0).map_or(0.0, |hull| {
                reach_along(&hull, (pivot.x, pivot.y), (d.x, d.y))
            });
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

/// Half width of the strip a line support stands on (m): a cylinder lying on its side, pushed
/// along its axis by a palm flat on its cap, slides; pushed a few degrees across it, it rolls.
const SUPPORT_LINE_HALF_WIDTH_M: f64 = 0.001;

/// Slope from the lowest point (tan 5°) within which a grasp subgoal's points still count as
/// standing on the table: a subgoal turned onto a facet that the turn leaves a few degrees off
/// level settles onto it, while a capsule's facets round its pole rise far more steeply.
const GOAL_TILT_SLOPE: f64 = 0.087;

/// The polygon the object stands on at pose `a` (counter-clockwise, table plane): the convex
/// hull of its points within the geometry's support band, plus `slope` times their horizontal
/// distance, of the lowest; or a strip [`SUPPORT_LINE_HALF_WIDTH_M`] wide about them when they
/// lie on a line (a cylinder on its side). `None` when they stand at a point.
fn support_polygon(
    object: &ObjectGeometry,
    a: &Isometry3<f64>,
    slope: f64,
) -> Option<Vec<(f64, f64)>> {
    let mut base = standing(object, a, object.support_band_m, slope);
    let hull = convex_hull(&mut base);
    // Sorted by x, then y: the ends of the longest chord of a near line are the first and the
    // last point.
    let (&(x0, y0), &(x1, y1)) = (base.first()?, base.last()?);
    let (ex, ey) = (x1 - x0, y1 - y0);
    let len = ex.hypot(ey);
    let off_line = |&(x, y): &(f64, f64)| ((x - x0) * ey - (y - y0) * ex).abs() / len;
    let thin =
        len > 0.0 && base.iter().map(off_line).fold(0.0, f64::max) < SUPPORT_LINE_HALF_WIDTH_M;
    if !thin {
        return hull;
    }
    if len < 2.0 * SUPPORT_LINE_HALF_WIDTH_M {
        return None;
    }
    let w = SUPPORT_LINE_HALF_WIDTH_M / len;
    let (nx, ny) = (-ey * w, ex * w);
    Some(vec![
        (x0 - nx, y0 - ny),
        (x1 - nx, y1 - ny),
        (x1 + nx, y1 + ny),
        (x0 + nx, y0 + ny),
    ])
}

/// The table-plane points of the object at pose `a` that stand on the table: within `band`,
/// plus `slope` times their horizontal distance, of the lowest point.
fn standing(object: &ObjectGeometry, a: &Isometry3<f64>, band: f64, slope: f64) -> Vec<(f64, f64)> {
    let points: Vec<Point3<f64>> = object.world_points().map(|p| a * p).collect();
    let Some(lowest) = points.iter().min_by(|p, q| p.z.total_cmp(&q.z)) else {
        return Vec::new();
    };
    points
        .iter()
        .filter(|p| {
            let run = (p.x - lowest.x).hypot(p.y - lowest.y);
            p.z <= lowest.z + band + slope * run
        })
        .map(|p| (p.x, p.y))
        .collect()
}

/// How far from `p` along the unit `d` the counter-clockwise convex polygon `hull` reaches
/// before its boundary; negative (how far outside) when `p` lies outside it.
fn reach_along(hull: &[(f64, f64)], p: (f64, f64), d: (f64, f64)) -> f64 {
    let inside = distance_inside(hull, p);
    if inside < 0.0 {
        return inside;
    }
    edge_depths(hull, p)
        .filter_map(|((nx, ny), depth)| {
            let towards = nx * d.0 + ny * d.1;
            (towards > 1e-12).then(|| depth / towards)
        })
        .fold(f64::INFINITY, f64::min)
}

/// After `t` the object rests on a face: its centroid lies over the polygon of the points it
/// stands on (those within a few mm of its lowest), at least `margin_m` inside its edges, and
/// over those within the geometry's own support band. A subgoal that stands the object on an
/// edge or a corner (a mask spanning two faces registers to such a tilt) lets it topple when
/// the palms let go.
pub(super) fn rests_stably(
    object: &ObjectGeometry,
    t: &Isometry3<f64>,
    margin_m: f64,
) -> Result<(), Infeasible> {
    let mut base = standing(object, t, SUPPORT_BAND_M, 0.0);
    let c = t * object.centroid();
    let inside = convex_hull(&mut base)
        .map(|hull| distance_inside(&hull, (c.x, c.y)))
        .unwrap_or(f64::NEG_INFINITY);
    // And over what stands on the table within the geometry's own band: a capsule on a facet
    // beside the pole of its rounded end has its centroid beyond that facet, which the ring of
    // points a few millimetres up would hide.
    let exact = support_polygon(object, t, GOAL_TILT_SLOPE)
        .map(|hull| distance_inside(&hull, (c.x, c.y)))
        .unwrap_or(f64::NEG_INFINITY);
    if inside < margin_m || exact < 0.0 {
        return Err(Infeasible::UnstableGoal {
            inside_m: inside.min(exact).max(-1.0),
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
    edge_depths(hull, p)
        .map(|(_, depth)| depth)
        .fold(f64::INFINITY, f64::min)
}

/// Per edge of the counter-clockwise convex polygon `hull` (degenerate ones skipped): its
/// outward unit normal and how far `p` lies inside its line.
fn edge_depths(hull: &[(f64, f64)], p: (f64, f64)) -> impl Iterator<Item = ((f64, f64), f64)> + '_ {
    (0..hull.len()).filter_map(move |k| {
        let (a, b) = (hull[k], hull[(k + 1) % hull.len()]);
        let (ex, ey) = (b.0 - a.0, b.1 - a.1);
        let len = (ex * ex + ey * ey).sqrt();
        (len >= 1e-12).then(|| {
            let depth = (ex * (p.1 - a.1) - ey * (p.0 - a.0)) / len;
            ((ey / len, -ex / len), depth)
        })
    })
}
