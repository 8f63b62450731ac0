use nalgebra::{Point3, UnitQuaternion};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use shared_types::ObjectShape;

use super::*;
use crate::mass::hull_mass;

fn draws(family: Family, n: usize, seed: u64) -> Vec<Generated> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n).map(|_| family.draw(&mut rng)).collect()
}

#[test]
fn every_family_draws_valid_shapes_centred_on_their_centre_of_mass() {
    for family in Family::ALL {
        for object in draws(family, 40, 1) {
            object
                .shape
                .validate()
                .unwrap_or_else(|e| panic!("{family:?} {:?}: {e}", object.params));
            let e = extents(&object.shape);
            assert!(
                e.iter().all(|&d| (0.02..=0.31).contains(&d)),
                "{family:?} extents {e:?}"
            );
            if let ObjectShape::ConvexMesh { vertices } = &object.shape {
                let points: Vec<Point3<f64>> = vertices
                    .iter()
                    .map(|v| Point3::new(v[0], v[1], v[2]))
                    .collect();
                let (_, centre) = hull_mass(&points).unwrap();
                assert!(centre.coords.norm() < 1e-6, "{family:?} centre {centre}");
            }
        }
    }
}

#[test]
fn the_same_seed_draws_the_same_objects() {
    for family in Family::ALL {
        assert_eq!(draws(family, 5, 7), draws(family, 5, 7));
        assert_ne!(draws(family, 5, 7), draws(family, 5, 8), "{family:?}");
    }
}

#[test]
fn a_held_out_family_stays_out_of_every_training_split() {
    let held_out: Vec<Family> = Family::ALL.into_iter().filter(|f| f.held_out()).collect();
    assert!(!held_out.is_empty());
    for family in held_out {
        for object in draws(family, 200, 3) {
            assert_eq!(split_of(&object), Split::Test, "{family:?}");
        }
    }
    // The other families split by size: both splits occur, mostly training.
    for family in Family::ALL.into_iter().filter(|f| !f.held_out()) {
        let objects = draws(family, 400, 4);
        let test = objects
            .iter()
            .filter(|o| split_of(o) == Split::Test)
            .count();
        assert!(
            (20..200).contains(&test),
            "{family:?}: {test} of 400 test objects"
        );
    }
}

#[test]
fn symmetries_map_each_mesh_onto_itself() {
    for family in Family::ALL {
        for object in draws(family, 10, 5) {
            let points = object.shape.hull_vertices();
            let turns: Vec<UnitQuaternion<f64>> = match &object.symmetry {
                Symmetry::Discrete(group) => group.clone(),
                // A round mesh has the turns of its segments.
                Symmetry::Revolution { axis, flip } => {
                    let mut turns: Vec<UnitQuaternion<f64>> = (0..family::ROUND_SEGMENTS)
                        .map(|k| {
                            let a =
                                std::f64::consts::TAU * k as f64 / family::ROUND_SEGMENTS as f64;
                            UnitQuaternion::from_axis_angle(axis, a)
                        })
                        .collect();
                    if *flip {
                        let across = axis.cross(&nalgebra::Vector3::z()).try_normalize(1e-9);
                        let across = across.unwrap_or_else(nalgebra::Vector3::x);
                        turns.push(UnitQuaternion::from_axis_angle(
                            &nalgebra::Unit::new_normalize(across),
                            std::f64::consts::PI,
                        ));
                    }
                    turns
                }
            };
            if family == Family::Cylinder {
                continue; // an analytic cylinder, its hull sampled at other segments
            }
            for s in turns {
                for p in &points {
                    let q = s * p;
                    let nearest = points
                        .iter()
                        .map(|r| (r - q).norm())
                        .fold(f64::INFINITY, f64::min);
                    assert!(
                        nearest < 1e-6,
                        "{family:?} {:?}: {s:?} moves {p} off the mesh",
                        object.params
                    );
                }
            }
        }
    }
}

#[test]
fn family_lists_parse_by_either_name_and_refuse_unknown_ones() {
    assert_eq!(
        Family::parse_list("cuboids, prism,frustum,random_hulls").unwrap(),
        vec![
            Family::Cuboid,
            Family::Prism,
            Family::Frustum,
            Family::RandomHull
        ]
    );
    assert_eq!(Family::parse_list("all").unwrap(), Family::ALL.to_vec());
    let e = Family::parse_list("cuboids,spheres").unwrap_err();
    assert!(
        e.to_string().contains("\"spheres\"") && e.to_string().contains("prisms"),
        "{e}"
    );
    assert!(matches!(
        Family::parse_list(" , "),
        Err(FamilyError::Empty { .. })
    ));
}
