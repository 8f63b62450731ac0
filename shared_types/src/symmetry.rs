//! The rotations that map a shape onto itself. A goal is met *modulo* them: a cylinder rolled
//! about its own axis, or a prism turned by one of its own symmetries, is where it should be.
//!
//! A symmetry is kept in the object's frame ([`Symmetry::of_shape`]); a planning request carries
//! it turned into the world frame at the start ([`Symmetry::in_world`], [`SymmetryDesc`]), where
//! the planner compares its transforms with the goal's.

use std::f64::consts::{PI, TAU};

use iceoryx2::prelude::ZeroCopySend;
use nalgebra::{Isometry3, Point3, Unit, UnitQuaternion, Vector3};

use crate::ObjectShape;
use crate::validate::MessageError;

/// Most rotations a [`SymmetryDesc`] carries (a cube's 24).
pub const MAX_SYMMETRY_ROTATIONS: usize = 24;

/// Most turns about one axis that [`Symmetry::of_shape`] looks for in a mesh.
pub const MAX_MESH_FOLD: usize = 12;

/// Relative tolerance under which two edges of a cuboid count as equal (a 0.1 mm difference on a
/// 10 cm edge), so sizes from a lattice or a file compare as a person would.
const EQUAL_EDGE: f64 = 1e-3;

/// A shape's rotation symmetry, in its own frame.
#[derive(Debug, Clone, PartialEq)]
pub enum Symmetry {
    /// A finite group: every rotation listed (the identity first) maps the shape onto itself.
    Discrete(Vec<UnitQuaternion<f64>>),
    /// Any turn about `axis`; with `flip`, also the half turns about every axis perpendicular
    /// to it (a cylinder, a capsule).
    Revolution {
        /// The axis of revolution (object frame).
        axis: Unit<Vector3<f64>>,
        /// Whether the shape is the same upside down.
        flip: bool,
    },
}

impl Symmetry {
    /// No symmetry but the identity.
    pub fn none() -> Symmetry {
        Symmetry::Discrete(vec![UnitQuaternion::identity()])
    }

    /// The cyclic group of `n` turns about z, with the `n` half turns about horizontal axes
    /// (the dihedral group) if `flip`.
    pub fn about_z(n: usize, flip: bool) -> Symmetry {
        let n = n.max(1);
        let mut group: Vec<UnitQuaternion<f64>> = (0..n)
            .map(|k| UnitQuaternion::from_axis_angle(&Vector3::z_axis(), TAU * k as f64 / n as f64))
            .collect();
        if flip {
            for k in 0..n {
                let a = PI * k as f64 / n as f64;
                let axis = Unit::new_normalize(Vector3::new(a.cos(), a.sin(), 0.0));
                group.push(UnitQuaternion::from_axis_angle(&axis, PI));
            }
        }
        Symmetry::Discrete(group)
    }

    /// The three half turns about the axes (a box or an ellipsoid with three different sizes).
    pub fn half_turns() -> Symmetry {
        let mut group = vec![UnitQuaternion::identity()];
        for a in [Vector3::x_axis(), Vector3::y_axis(), Vector3::z_axis()] {
            group.push(UnitQuaternion::from_axis_angle(&a, PI));
        }
        Symmetry::Discrete(group)
    }

    /// The symmetry of a box of full extents `dims`: the three half turns about its axes, plus
    /// quarter turns about an axis whose two other edges are equal (24 rotations for a cube).
    pub fn of_cuboid(dims: &[f64; 3]) -> Symmetry {
        let equal = |a: f64, b: f64| (a - b).abs() <= EQUAL_EDGE * a.max(b);
        let axes = [Vector3::x_axis(), Vector3::y_axis(), Vector3::z_axis()];
        let mut generators: Vec<UnitQuaternion<f64>> = axes
            .iter()
            .map(|a| UnitQuaternion::from_axis_angle(a, PI))
            .collect();
        for (k, axis) in axes.iter().enumerate() {
            let (i, j) = ((k + 1) % 3, (k + 2) % 3);
            if equal(dims[i], dims[j]) {
                generators.push(UnitQuaternion::from_axis_angle(axis, PI / 2.0));
            }
        }
        Symmetry::Discrete(closure(&generators))
    }

    /// The symmetry of `shape`: a cuboid's from its edges, a cylinder's revolution, and for a
    /// mesh the turns about its frame's axes (up to [`MAX_MESH_FOLD`]-fold) and the half turns
    /// about horizontal axes that map its vertices onto themselves.
    pub fn of_shape(shape: &ObjectShape) -> Symmetry {
        match shape {
            ObjectShape::Cuboid { dims } => Symmetry::of_cuboid(dims),
            ObjectShape::Cylinder { .. } => Symmetry::Revolution {
                axis: Vector3::z_axis(),
                flip: true,
            },
            ObjectShape::ConvexMesh { .. } | ObjectShape::TriMesh { .. } => {
                Symmetry::of_points(&shape.hull_vertices())
            }
        }
    }

    /// The rotations about the frame's axes that map `points` onto themselves.
    fn of_points(points: &[Point3<f64>]) -> Symmetry {
        let size = points.iter().map(|p| p.coords.norm()).fold(0.0, f64::max);
        let tolerance = 1e-6 * size;
        // Points by grid cell (of the tolerance's size): a moved point's match lies in its own
        // cell or a neighbour.
        let cell = |p: &Point3<f64>| p.coords.map(|x| (x / tolerance).floor() as i64);
        let mut grid: std::collections::HashMap<_, Vec<Point3<f64>>> =
            std::collections::HashMap::with_capacity(points.len());
        for p in points {
            grid.entry(cell(p)).or_default().push(*p);
        }
        let has_point_near = |moved: &Point3<f64>| {
            let c = cell(moved);
            (-1..=1).any(|dx| {
                (-1..=1).any(|dy| {
                    (-1..=1).any(|dz| {
                        grid.get(&(c + Vector3::new(dx, dy, dz)))
                            .is_some_and(|ps| ps.iter().any(|r| (r - moved).norm() <= tolerance))
                    })
                })
            })
        };
        let maps_onto_itself =
            |q: &UnitQuaternion<f64>| points.iter().all(|p| has_point_near(&(q * p)));
        let mut generators = Vec::new();
        let mut z_fold = 1;
        for axis in [Vector3::x_axis(), Vector3::y_axis(), Vector3::z_axis()] {
            for n in (2..=MAX_MESH_FOLD).rev() {
                let q = UnitQuaternion::from_axis_angle(&axis, TAU / n as f64);
                if maps_onto_itself(&q) {
                    generators.push(q);
                    if axis == Vector3::z_axis() {
                        z_fold = n;
                    }
                    break;
                }
            }
        }
        // Half turns about horizontal axes: through the vertices' and the edges' directions of
        // an n-fold section, which start anywhere; try those of every vertex.
        for p in points {
            let a0 = p.y.atan2(p.x);
            for k in 0..2 * z_fold {
                let a = a0 + PI * k as f64 / (2 * z_fold) as f64;
                let axis = Unit::new_normalize(Vector3::new(a.cos(), a.sin(), 0.0));
                let q = UnitQuaternion::from_axis_angle(&axis, PI);
                if maps_onto_itself(&q) {
                    generators.push(q);
                    return Symmetry::Discrete(closure(&generators));
                }
            }
        }
        Symmetry::Discrete(closure(&generators))
    }

    /// This symmetry of an object at orientation `rotation`, in the world frame: `S` becomes
    /// `R · S · R⁻¹`, an axis `a` becomes `R · a`.
    pub fn in_world(&self, rotation: &UnitQuaternion<f64>) -> Symmetry {
        match self {
            Symmetry::Discrete(group) => Symmetry::Discrete(
                group
                    .iter()
                    .map(|s| rotation * s * rotation.inverse())
                    .collect(),
            ),
            Symmetry::Revolution { axis, flip } => Symmetry::Revolution {
                axis: Unit::new_normalize(rotation * axis.into_inner()),
                flip: *flip,
            },
        }
    }

    /// The symmetry rotation nearest to `error` (the rotation from the goal orientation to the
    /// reached one): turned by it, the goal is the equivalent goal closest to what was reached.
    pub fn nearest(&self, error: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
        match self {
            Symmetry::Discrete(group) => group
                .iter()
                .copied()
                .min_by(|a, b| error.angle_to(a).total_cmp(&error.angle_to(b)))
                .unwrap_or_else(UnitQuaternion::identity),
            Symmetry::Revolution { axis, flip } => {
                let twist = twist_about(error, axis);
                if !*flip {
                    return twist;
                }
                let across = axis.cross(&Vector3::z());
                let across = if across.norm() > 1e-6 {
                    across
                } else {
                    axis.cross(&Vector3::x())
                };
                let half = UnitQuaternion::from_axis_angle(&Unit::new_normalize(across), PI);
                let flipped = twist_about(&(error * half.inverse()), axis) * half;
                if error.angle_to(&flipped) < error.angle_to(&twist) {
                    flipped
                } else {
                    twist
                }
            }
        }
    }

    /// The pose equivalent to `goal` under this (object-frame) symmetry that is nearest to
    /// `reached`; both are object poses with the origin at the centre of mass.
    pub fn nearest_pose(&self, goal: &Isometry3<f64>, reached: &Isometry3<f64>) -> Isometry3<f64> {
        let s = self.nearest(&(goal.rotation.inverse() * reached.rotation));
        Isometry3::from_parts(goal.translation, goal.rotation * s)
    }

    /// The rotation angle (rad) left between a shape turned by `error` (the rotation from the
    /// goal orientation to the reached one, in the object frame: `goal⁻¹ · reached`) and the
    /// goal, once the shape's own symmetry is taken out.
    pub fn residual_rad(&self, error: &UnitQuaternion<f64>) -> f64 {
        match self {
            Symmetry::Discrete(group) => group
                .iter()
                .map(|s| (error * s).angle())
                .fold(f64::INFINITY, f64::min),
            // Every rotation taking the axis a to E·a differs from E by a turn about a; the
            // smallest of them turns by the angle between a and E·a.
            Symmetry::Revolution { axis, flip } => {
                let turned = error * axis.into_inner();
                let angle = axis.dot(&turned).clamp(-1.0, 1.0).acos();
                if *flip { angle.min(PI - angle) } else { angle }
            }
        }
    }

    /// How a person names it: `D4 (8 rotations)`, `revolution about z, and upside down`.
    pub fn describe(&self) -> String {
        match self {
            Symmetry::Discrete(group) if group.len() == 1 => "none".into(),
            Symmetry::Discrete(group) => format!("{} rotations", group.len()),
            Symmetry::Revolution { axis, flip } => format!(
                "any turn about ({:.2}, {:.2}, {:.2}){}",
                axis.x,
                axis.y,
                axis.z,
                if *flip { ", and upside down" } else { "" }
            ),
        }
    }
}

/// The part of `q` that turns about `axis` (its swing-twist decomposition's twist): the
/// rotation about `axis` nearest to `q`.
fn twist_about(q: &UnitQuaternion<f64>, axis: &Unit<Vector3<f64>>) -> UnitQuaternion<f64> {
    let along = axis.dot(&q.imag());
    let (w, v) = (q.w, axis.into_inner() * along);
    let norm = (w * w + along * along).sqrt();
    if norm < 1e-12 {
        // A half turn about an axis across `axis`: every turn about `axis` is as near.
        return UnitQuaternion::identity();
    }
    UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        w / norm,
        v.x / norm,
        v.y / norm,
        v.z / norm,
    ))
}

/// A symmetry on the wire: the rotations of a [`Symmetry::Discrete`] (at most
/// [`MAX_SYMMETRY_ROTATIONS`]; a larger group is sent as its identity alone) or the axis of a
/// [`Symmetry::Revolution`], in the world frame of a planning request.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
pub struct SymmetryDesc {
    /// 1 discrete, 2 revolution.
    pub kind: u32,
    /// Revolution: 1 if the shape is the same upside down.
    pub flip: u32,
    /// Discrete: rotations used in `rotations`.
    pub n_rotations: u32,
    /// Reserved, keep zero.
    pub reserved: u32,
    /// Revolution: the axis (unit).
    pub axis: [f64; 3],
    /// Discrete: unit quaternions (x, y, z, w).
    pub rotations: [[f64; 4]; MAX_SYMMETRY_ROTATIONS],
}

impl Default for SymmetryDesc {
    /// No symmetry but the identity.
    fn default() -> Self {
        SymmetryDesc::from_symmetry(&Symmetry::none())
    }
}

impl SymmetryDesc {
    /// Encodes `symmetry`.
    pub fn from_symmetry(symmetry: &Symmetry) -> SymmetryDesc {
        let mut d = SymmetryDesc {
            kind: 1,
            flip: 0,
            n_rotations: 1,
            reserved: 0,
            axis: [0.0, 0.0, 1.0],
            rotations: [[0.0, 0.0, 0.0, 1.0]; MAX_SYMMETRY_ROTATIONS],
        };
        match symmetry {
            Symmetry::Discrete(group) if group.len() <= MAX_SYMMETRY_ROTATIONS => {
                d.n_rotations = group.len() as u32;
                for (slot, q) in d.rotations.iter_mut().zip(group) {
                    *slot = [q.i, q.j, q.k, q.w];
                }
            }
            Symmetry::Discrete(_) => {}
            Symmetry::Revolution { axis, flip } => {
                d.kind = 2;
                d.flip = u32::from(*flip);
                d.axis = [axis.x, axis.y, axis.z];
            }
        }
        d
    }

    /// Decodes and checks it: a known kind, unit quaternions and axis, a rotation count in range.
    pub fn to_symmetry(&self) -> Result<Symmetry, MessageError> {
        let unit = |v: &[f64]| {
            v.iter().all(|x| x.is_finite())
                && (v.iter().map(|x| x * x).sum::<f64>().sqrt() - 1.0).abs() < 1e-6
        };
        let bad = |detail: String| MessageError::OutOfRange {
            field: "symmetry",
            detail,
        };
        match self.kind {
            1 => {
                let n = self.n_rotations as usize;
                if !(1..=MAX_SYMMETRY_ROTATIONS).contains(&n) {
                    return Err(bad(format!(
                        "{n} rotations, allowed 1..={MAX_SYMMETRY_ROTATIONS}"
                    )));
                }
                let rotations = &self.rotations[..n];
                if !rotations.iter().all(|q| unit(q)) {
                    return Err(bad("a rotation is not a unit quaternion".into()));
                }
                Ok(Symmetry::Discrete(
                    rotations
                        .iter()
                        .map(|q| {
                            UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                                q[3], q[0], q[1], q[2],
                            ))
                        })
                        .collect(),
                ))
            }
            2 if unit(&self.axis) && self.flip <= 1 => Ok(Symmetry::Revolution {
                axis: Unit::new_normalize(Vector3::from(self.axis)),
                flip: self.flip == 1,
            }),
            2 => Err(bad(
                "the axis is not a unit vector or flip is not 0 or 1".into()
            )),
            k => Err(bad(format!(
                "kind {k}, allowed 1 (discrete) or 2 (revolution)"
            ))),
        }
    }
}

/// The group the `generators` make (the identity included), by multiplying until nothing new
/// appears; rotations closer than 1e-9 rad are one.
fn closure(generators: &[UnitQuaternion<f64>]) -> Vec<UnitQuaternion<f64>> {
    let mut group = vec![UnitQuaternion::identity()];
    let mut k = 0;
    while k < group.len() && group.len() <= 64 {
        let g = group[k];
        for h in generators {
            let product = g * h;
            if !group.iter().any(|q| q.angle_to(&product) < 1e-9) {
                group.push(product);
            }
        }
        k += 1;
    }
    group
}

#[cfg(test)]
mod tests {
    use super::*;

    fn deg(d: f64) -> f64 {
        d.to_radians()
    }

    #[test]
    fn a_cuboid_turned_a_quarter_about_z_is_at_its_goal_only_with_a_square_section() {
        let quarter = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), PI / 2.0);
        let half = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), PI);
        let square = Symmetry::of_cuboid(&[0.06, 0.06, 0.12]);
        let oblong = Symmetry::of_cuboid(&[0.05, 0.08, 0.12]);
        assert!(square.residual_rad(&quarter) < 1e-9);
        assert!((oblong.residual_rad(&quarter) - PI / 2.0).abs() < 1e-9);
        assert!(oblong.residual_rad(&half) < 1e-9, "half turns always");
        assert_eq!(oblong, Symmetry::half_turns());
        match Symmetry::of_cuboid(&[0.07; 3]) {
            Symmetry::Discrete(g) => assert_eq!(g.len(), 24),
            other => panic!("{other:?}"),
        }
        match square {
            Symmetry::Discrete(g) => assert_eq!(g.len(), 8),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_cylinder_rolled_about_its_axis_is_at_its_goal() {
        let cylinder = Symmetry::Revolution {
            axis: Vector3::z_axis(),
            flip: true,
        };
        let roll = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), deg(73.0));
        assert!(cylinder.residual_rad(&roll) < 1e-9);
        let upside_down = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI);
        assert!(cylinder.residual_rad(&upside_down) < 1e-9);
        let tilt = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), deg(20.0));
        assert!((cylinder.residual_rad(&(roll * tilt)) - deg(20.0)).abs() < 1e-9);
        let cup = Symmetry::Revolution {
            axis: Vector3::z_axis(),
            flip: false,
        };
        assert!((cup.residual_rad(&upside_down) - PI).abs() < 1e-9);
    }

    #[test]
    fn a_prism_turned_by_its_own_symmetry_is_at_its_goal() {
        let hexagon = Symmetry::about_z(6, true);
        let sixth = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), TAU / 6.0);
        assert!(hexagon.residual_rad(&sixth) < 1e-9);
        let tenth = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), deg(36.0));
        assert!((hexagon.residual_rad(&tenth) - deg(24.0)).abs() < 1e-9);
        assert!(Symmetry::none().residual_rad(&sixth) > 1.0);
        assert_eq!(Symmetry::about_z(5, false).describe(), "5 rotations");
    }

    #[test]
    fn a_mesh_prism_has_the_dihedral_group_and_a_random_mesh_none() {
        for n in [3usize, 5, 6, 8] {
            let (r, h) = (0.05, 0.1);
            let mut vertices = Vec::new();
            for z in [-h / 2.0, h / 2.0] {
                for k in 0..n {
                    let a = TAU * k as f64 / n as f64 + 0.3;
                    vertices.push([r * a.cos(), r * a.sin(), z]);
                }
            }
            match Symmetry::of_shape(&ObjectShape::ConvexMesh { vertices }) {
                Symmetry::Discrete(g) => assert_eq!(g.len(), 2 * n, "{n}-gon prism"),
                other => panic!("{other:?}"),
            }
        }
        let lopsided = ObjectShape::ConvexMesh {
            vertices: vec![
                [0.0, 0.0, 0.0],
                [0.1, 0.0, 0.0],
                [0.0, 0.07, 0.0],
                [0.01, 0.02, 0.05],
            ],
        };
        assert_eq!(Symmetry::of_shape(&lopsided), Symmetry::none());
    }

    #[test]
    fn the_nearest_symmetry_takes_out_what_the_shape_cannot_show() {
        let cylinder = Symmetry::Revolution {
            axis: Vector3::z_axis(),
            flip: true,
        };
        let roll = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), deg(40.0));
        let tilt = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), deg(10.0));
        let flip = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), PI);
        for e in [roll, tilt * roll, roll * flip * tilt, flip] {
            let s = cylinder.nearest(&e);
            assert!(
                (e.angle_to(&s) - cylinder.residual_rad(&e)).abs() < 1e-9,
                "{e:?}"
            );
        }
        let hexagon = Symmetry::about_z(6, true);
        let e = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), deg(50.0));
        assert!((hexagon.nearest(&e).angle() - deg(60.0)).abs() < 1e-9);
    }

    #[test]
    fn a_symmetry_turned_into_the_world_and_sent_is_the_same_group() {
        let lying = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI / 2.0);
        let world = Symmetry::about_z(4, true).in_world(&lying);
        let back = SymmetryDesc::from_symmetry(&world).to_symmetry().unwrap();
        // A quarter turn about the world y axis (the prism's axis, lying) is in it.
        let quarter = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), PI / 2.0);
        assert!(back.residual_rad(&quarter) < 1e-9);
        let cylinder = Symmetry::Revolution {
            axis: Vector3::z_axis(),
            flip: true,
        }
        .in_world(&lying);
        let back = SymmetryDesc::from_symmetry(&cylinder)
            .to_symmetry()
            .unwrap();
        let roll = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 1.0);
        assert!(back.residual_rad(&roll) < 1e-9);
        let mut bad = SymmetryDesc::from_symmetry(&world);
        bad.rotations[1][0] = f64::NAN;
        assert!(bad.to_symmetry().is_err());
        bad.kind = 7;
        assert!(
            bad.to_symmetry()
                .unwrap_err()
                .to_string()
                .contains("kind 7")
        );
        assert_eq!(
            SymmetryDesc::default().to_symmetry().unwrap(),
            Symmetry::none()
        );
    }
}
