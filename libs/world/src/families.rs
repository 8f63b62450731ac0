//! The object families as a reader sees them: a table of each family's ranges, symmetry and
//! split, and seeded draws with their stable poses as JSON (`rpo scene families`, `rpo scene
//! draw`; `scripts/check_stable_poses.py` compares the poses with trimesh's).

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};
use shapes::{Family, Generated};
use shared_types::{ObjectShape, Pose7};

/// One line per family: name, ranges, the symmetry of its first draw from seed 0, split.
pub fn table() -> String {
    let mut out = String::from(
        "| family | parameters | symmetry (first draw) | split |\n|---|---|---|---|\n",
    );
    for family in Family::ALL {
        let first = family.draw(&mut ChaCha8Rng::seed_from_u64(0));
        out.push_str(&format!(
            "| {} | {} | {} | {} |\n",
            family.name(),
            family.ranges(),
            first.symmetry.describe(),
            if family.held_out() {
                "held out: test only"
            } else {
                "by size, as cuboids"
            }
        ));
    }
    out
}

/// `count` objects of each of `families` drawn from `seed` (each family its own stream,
/// [`Family::stream`]), with
/// their hull vertices, split and stable poses (the object-frame direction that points down,
/// the pose and its probability).
pub fn draws_json(families: &[Family], count: usize, seed: u64) -> Value {
    let objects: Vec<Value> = families
        .iter()
        .flat_map(|family| {
            let mut rng = family.stream(seed);
            (0..count)
                .map(move |_| draw_json(&family.draw(&mut rng)))
                .collect::<Vec<_>>()
        })
        .collect();
    Value::Array(objects)
}

fn draw_json(object: &Generated) -> Value {
    let poses: Vec<Value> = simulator::stable_poses(&object.shape)
        .into_iter()
        .map(|p| {
            let down = p.pose.rotation.inverse() * -Vector3::z();
            let pose = Pose7::from_isometry(&p.pose);
            json!({
                "down": [down.x, down.y, down.z],
                "pos": pose.pos,
                "quat_xyzw": pose.quat_xyzw,
                "probability": p.probability,
            })
        })
        .collect();
    let vertices: Vec<[f64; 3]> = object
        .shape
        .hull_vertices()
        .iter()
        .map(|p| [p.x, p.y, p.z])
        .collect();
    // A mesh that is not convex carries its triangles (its vertices are the mesh's).
    let triangles = match &object.shape {
        ObjectShape::TriMesh { triangles, .. } => json!(triangles),
        _ => Value::Null,
    };
    json!({
        "family": object.family.name(),
        "shape": object.shape.to_string(),
        "params": object.params.iter().map(|(k, v)| (k.to_string(), json!(v))).collect::<serde_json::Map<_, _>>(),
        "symmetry": object.symmetry.describe(),
        "split": shapes::split_of(object).name(),
        "vertices": vertices,
        "triangles": triangles,
        "stable_poses": poses,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_draw_has_stable_poses_summing_to_one() {
        let draws = draws_json(&Family::ALL, 3, 11);
        let draws = draws.as_array().unwrap();
        assert_eq!(draws.len(), 3 * Family::ALL.len());
        for d in draws {
            let poses = d["stable_poses"].as_array().unwrap();
            assert!(!poses.is_empty(), "{d}");
            let sum: f64 = poses
                .iter()
                .map(|p| p["probability"].as_f64().unwrap())
                .sum();
            assert!((sum - 1.0).abs() < 1e-9, "{}: {sum}", d["family"]);
        }
        assert_eq!(
            draws_json(&[Family::Prism], 2, 4),
            draws_json(&[Family::Prism], 2, 4)
        );
        assert!(table().lines().count() == 2 + Family::ALL.len());
    }
}
