//! Stable resting poses of an object on the table, with their probabilities (`docs/architecture.md` §5).
//!
//! A facet of the convex hull is stable when the centre of mass projects strictly inside it. In
//! the quasi-static drop model the object first lands on a facet with the probability of the
//! solid angle it subtends from the centre of mass; landing on an unstable facet, it topples
//! over the edge its centre of mass overhangs onto the next facet, until one is stable. A
//! stable pose's probability is what flows into its facet.

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use shared_types::ObjectShape;

use crate::hull::ConvexHull;

/// One way an object can rest on the table.
#[derive(Debug, Clone, PartialEq)]
pub struct StablePose {
    /// Object pose (world frame) resting on the plane z = 0 at x = y = 0.
    pub pose: Isometry3<f64>,
    /// Probability of this pose among all stable poses.
    pub probability: f64,
}

/// Object poses resting on the table plane z = 0 (object frame origin = centroid; x = y = 0, yaw
/// arbitrary but deterministic), sorted by probability descending; probabilities sum to 1.
///
/// Cylinders are treated analytically (two caps and one side pose); cuboids and convex meshes
/// through their hull facets. An invalid shape gives an empty list.
///
/// ```
/// use shared_types::ObjectShape;
/// let poses = simulator::stable_poses(&ObjectShape::Cuboid { dims: [0.05, 0.1, 0.15] });
/// assert_eq!(poses.len(), 6);
/// ```
pub fn stable_poses(shape: &ObjectShape) -> Vec<StablePose> {
    if shape.validate().is_err() {
        return Vec::new();
    }
    let mut poses = match shape {
        ObjectShape::Cylinder { radius, height } => cylinder_poses(*radius, *height),
        ObjectShape::Cuboid { .. } | ObjectShape::ConvexMesh { .. } => {
            hull_poses(&shape.hull_vertices(), None)
        }
        // A mesh that is not convex rests on its hull, about its own centre of mass (the origin
        // of its frame), not the hull's.
        ObjectShape::TriMesh { .. } => hull_poses(&shape.hull_vertices(), Some(Point3::origin())),
    };
    let total: f64 = poses.iter().map(|p| p.probability).sum();
    if total <= 0.0 || !total.is_finite() {
        return Vec::new();
    }
    for p in &mut poses {
        p.probability /= total;
    }
    // Stable sort: ties keep the hull's (deterministic) facet order.
    poses.sort_by(|a, b| b.probability.total_cmp(&a.probability));
    poses
}

/// The rotation that turns the object-frame direction `n` onto −z (the minimal one).
fn rotation_onto_down(n: &Vector3<f64>) -> UnitQuaternion<f64> {
    let down = -Vector3::z();
    UnitQuaternion::rotation_between(n, &down)
        .unwrap_or_else(|| UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI))
}

/// The pose with rotation `rot` whose lowest vertex touches z = 0, at x = y = 0.
fn resting(rot: UnitQuaternion<f64>, vertices: &[Point3<f64>]) -> Isometry3<f64> {
    let lowest = vertices
        .iter()
        .map(|v| (rot * v).z)
        .fold(f64::INFINITY, f64::min);
    Isometry3::from_parts(Translation3::new(0.0, 0.0, -lowest), rot)
}

fn hull_poses(vertices: &[Point3<f64>], centre_of_mass: Option<Point3<f64>>) -> Vec<StablePose> {
    let Some(hull) = ConvexHull::new(vertices) else {
        return Vec::new();
    };
    let com = centre_of_mass.unwrap_or_else(|| hull.volume_centroid().1);
    let n = hull.facets.len();
    let next: Vec<Option<usize>> = (0..n).map(|f| hull.topples_to(f, &com)).collect();
    let mut landed = vec![0.0; n];
    for (f, facet) in hull.facets.iter().enumerate() {
        // Follow the topples (each lowers the centre of mass, so at most n of them).
        let mut at = f;
        for _ in 0..n {
            match next[at] {
                Some(g) => at = g,
                None => break,
            }
        }
        if next[at].is_none() && hull.projects_inside(&hull.facets[at], &com) {
            landed[at] += hull.facet_solid_angle(facet, &com);
        }
    }
    hull.facets
        .iter()
        .zip(&landed)
        .filter(|(_, p)| **p > 0.0)
        .map(|(f, &probability)| {
            let rot = rotation_onto_down(&f.normal);
            // Rest on the facet's own vertices: exact for the plane, and the hull lies above it.
            let on_facet: Vec<Point3<f64>> = f.polygon.iter().map(|&i| hull.vertices[i]).collect();
            let mut pose = resting(rot, &on_facet);
            let lowest = vertices
                .iter()
                .map(|v| (pose * v).z)
                .fold(f64::INFINITY, f64::min);
            if lowest < 0.0 {
                pose.translation.vector.z -= lowest;
            }
            StablePose { pose, probability }
        })
        .collect()
}

fn cylinder_poses(radius: f64, height: f64) -> Vec<StablePose> {
    let d = height / 2.0;
    // Solid angle of a cap disc seen from the centre.
    let cap = 2.0 * PI * (1.0 - d / (d * d + radius * radius).sqrt());
    let side = 4.0 * PI - 2.0 * cap;
    let at = |rot: UnitQuaternion<f64>, z: f64| {
        Isometry3::from_parts(Translation3::new(0.0, 0.0, z), rot)
    };
    vec![
        // Bottom cap (−z face) down.
        StablePose {
            pose: at(UnitQuaternion::identity(), d),
            probability: cap,
        },
        // Top cap down.
        StablePose {
            pose: at(UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI), d),
            probability: cap,
        },
        // On its side: the object's −y direction points down, the axis lies along world y.
        StablePose {
            pose: at(
                UnitQuaternion::from_axis_angle(&Vector3::x_axis(), FRAC_PI_2),
                radius,
            ),
            probability: side,
        },
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lowest_z(shape: &ObjectShape, pose: &Isometry3<f64>) -> f64 {
        shape
            .hull_vertices()
            .iter()
            .map(|v| (pose * v).z)
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn cuboid_has_six_poses_and_large_faces_win() {
        let shape = ObjectShape::Cuboid {
            dims: [0.05, 0.1, 0.15],
        };
        let poses = stable_poses(&shape);
        assert_eq!(poses.len(), 6);
        let sum: f64 = poses.iter().map(|p| p.probability).sum();
        assert!((sum - 1.0).abs() < 1e-12, "{sum}");
        for p in &poses {
            assert!(lowest_z(&shape, &p.pose).abs() < 1e-9, "{:?}", p.pose);
            assert_eq!(p.pose.translation.x, 0.0);
            assert_eq!(p.pose.translation.y, 0.0);
        }
        // The two most likely rest on the 0.1 × 0.15 faces (normal ±x): centroid 0.025 m up.
        for p in &poses[..2] {
            assert!((p.pose.translation.z - 0.025).abs() < 1e-12, "{:?}", p.pose);
            let down = p.pose.rotation.inverse() * -Vector3::z();
            assert!((down.x.abs() - 1.0).abs() < 1e-12, "{down:?}");
        }
        assert!(poses[0].probability > poses[2].probability);
        // Then the 0.05 × 0.15 faces, then the smallest 0.05 × 0.1 faces.
        assert!((poses[2].pose.translation.z - 0.05).abs() < 1e-12);
        assert!((poses[4].pose.translation.z - 0.075).abs() < 1e-12);
        assert!(poses[2].probability > poses[4].probability);
    }

    #[test]
    fn cube_poses_are_equally_likely() {
        let poses = stable_poses(&ObjectShape::Cuboid { dims: [0.08; 3] });
        assert_eq!(poses.len(), 6);
        assert!(
            poses
                .iter()
                .all(|p| (p.probability - 1.0 / 6.0).abs() < 1e-12)
        );
    }

    #[test]
    fn cylinder_has_two_caps_and_a_side() {
        let shape = ObjectShape::Cylinder {
            radius: 0.03,
            height: 0.1,
        };
        let poses = stable_poses(&shape);
        assert_eq!(poses.len(), 3);
        let sum: f64 = poses.iter().map(|p| p.probability).sum();
        assert!((sum - 1.0).abs() < 1e-12);
        // Tall cylinder: the side is the most likely.
        assert!((poses[0].pose.translation.z - 0.03).abs() < 1e-12);
        let axis = poses[0].pose.rotation * Vector3::z();
        assert!(
            axis.z.abs() < 1e-12,
            "side pose axis must be horizontal: {axis:?}"
        );
        for p in &poses[1..] {
            assert!((p.pose.translation.z - 0.05).abs() < 1e-12);
            assert!(((p.pose.rotation * Vector3::z()).z.abs() - 1.0).abs() < 1e-12);
            assert!((p.probability - poses[1].probability).abs() < 1e-15);
        }
        for p in &poses {
            assert!(lowest_z(&shape, &p.pose).abs() < 1e-9);
        }
        // A flat disc mostly lands on a cap.
        let disc = stable_poses(&ObjectShape::Cylinder {
            radius: 0.1,
            height: 0.02,
        });
        assert!((disc[0].pose.translation.z - 0.01).abs() < 1e-12);
    }

    #[test]
    fn convex_mesh_prism_rests_on_every_facet() {
        // Triangular prism with a right-angle section (0.12 long, 0.02 high, 0.05 deep): the
        // centroid projects inside all 5 facets (base, back wall, hypotenuse, two ends).
        let shape = ObjectShape::ConvexMesh {
            vertices: vec![
                [0.0, 0.0, 0.0],
                [0.12, 0.0, 0.0],
                [0.0, 0.0, 0.02],
                [0.0, 0.05, 0.0],
                [0.12, 0.05, 0.0],
                [0.0, 0.05, 0.02],
            ],
        };
        let poses = stable_poses(&shape);
        assert_eq!(poses.len(), 5);
        let sum: f64 = poses.iter().map(|p| p.probability).sum();
        assert!((sum - 1.0).abs() < 1e-12);
        for p in &poses {
            assert!(lowest_z(&shape, &p.pose).abs() < 1e-9);
        }
        assert!(
            poses
                .windows(2)
                .all(|w| w[0].probability >= w[1].probability)
        );
    }

    #[test]
    fn leaning_prism_has_an_unstable_facet() {
        // Parallelogram prism leaning so far that the centroid overhangs its narrow faces.
        let (w, h, lean, depth) = (0.02, 0.04, 0.1, 0.05);
        let mut vertices = Vec::new();
        for y in [0.0, depth] {
            vertices.push([0.0, y, 0.0]);
            vertices.push([w, y, 0.0]);
            vertices.push([lean, y, h]);
            vertices.push([lean + w, y, h]);
        }
        let shape = ObjectShape::ConvexMesh { vertices };
        let poses = stable_poses(&shape);
        // 6 facets; the bottom and top (width 0.02, centroid 0.05 off-centre) overhang.
        assert_eq!(poses.len(), 4, "{poses:?}");
    }

    #[test]
    fn invalid_shape_gives_no_pose() {
        assert!(
            stable_poses(&ObjectShape::Cuboid {
                dims: [0.1, -0.1, 0.1]
            })
            .is_empty()
        );
        assert!(
            stable_poses(&ObjectShape::Cylinder {
                radius: f64::NAN,
                height: 0.1
            })
            .is_empty()
        );
    }
}
