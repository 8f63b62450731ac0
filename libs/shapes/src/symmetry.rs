//! The rotations that map a shape onto itself. A goal is met *modulo* them: a cylinder rolled
//! about its own axis, or a prism turned by one of its own symmetries, is where it should be.

use std::f64::consts::{PI, TAU};

use nalgebra::{Unit, UnitQuaternion, Vector3};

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
}
