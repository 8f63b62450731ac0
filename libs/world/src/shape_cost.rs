//! What an object's shape costs each stage (`rpo bench shapes`): a camera capture, a second of
//! physics with the object in contact, the planner's geometry of the cloud, and the first reset
//! of a mesh (its decomposition), for a cuboid, a cylinder and meshes of a few to about 2 000
//! triangles, as ratios to the cuboid measured in the same run.

use std::time::Instant;

use nalgebra::{Point3, Translation3};
use planner::skills::ObjectGeometry;
use shapes::meshes::{REFERENCE_BOTTLE, REFERENCE_MUG, reference_object};
use shared_types::ObjectShape;
use shared_types::config::Config;
use simulator::SimWorld;

/// One object's costs (medians over the repetitions, ms).
#[derive(Debug, Clone, serde::Serialize)]
pub struct ShapeCost {
    /// The object.
    pub name: String,
    /// Its triangles (0 for the analytic shapes).
    pub triangles: usize,
    /// The first reset of the shape: a mesh's decomposition, not cached yet.
    pub first_reset_ms: f64,
    /// One camera capture (four cameras, fused and downsampled).
    pub capture_ms: f64,
    /// One second of simulated time: the object dropped 1 cm settling on the table.
    pub physics_ms: f64,
    /// The planner's geometry of the downsampled cloud (its hull and sample points).
    pub geometry_ms: f64,
}

/// Why the benchmark stopped.
#[derive(Debug, thiserror::Error)]
pub enum ShapeCostError {
    /// The simulator refused an object.
    #[error("simulating {0}: {1}")]
    Sim(String, simulator::SimError),
    /// The cameras refused a scene.
    #[error("rendering {0}: {1}")]
    Camera(String, camera::CameraError),
    /// An object has no stable pose or no cloud.
    #[error("{0}: no stable pose or no cloud")]
    Degenerate(String),
}

/// The objects measured: the cuboid baseline, a cylinder, a convex prism, an L-shaped slab
/// (20 triangles), and a bottle and a mug of about 2 000 triangles.
pub fn objects() -> Vec<(String, ObjectShape)> {
    let mut v = vec![
        (
            "cuboid 80 x 60 x 50 mm".to_string(),
            ObjectShape::Cuboid {
                dims: [0.08, 0.06, 0.05],
            },
        ),
        (
            "cylinder r 30 mm, h 100 mm".to_string(),
            ObjectShape::Cylinder {
                radius: 0.03,
                height: 0.1,
            },
        ),
    ];
    let (l, lt) = shapes::meshes::extrude(
        &[
            [0.0, 0.0],
            [0.1, 0.0],
            [0.1, 0.03],
            [0.03, 0.03],
            [0.03, 0.08],
            [0.0, 0.08],
        ],
        0.05,
    );
    v.push(("L-shape".to_string(), ObjectShape::centred_trimesh(l, lt)));
    for (name, profile) in [
        ("bottle", REFERENCE_BOTTLE.as_slice()),
        ("mug", REFERENCE_MUG.as_slice()),
    ] {
        v.push((name.to_string(), reference_object(profile)));
    }
    v
}

/// Measures every object `reps` times (medians).
pub fn measure(config: &Config, reps: usize) -> Result<Vec<ShapeCost>, ShapeCostError> {
    let template = SimWorld::new(config).map_err(|e| ShapeCostError::Sim("the world".into(), e))?;
    let rig = camera::CameraRig::new(&config.camera)
        .map_err(|e| ShapeCostError::Camera("the rig".into(), e))?;
    let [x, y, _] = config.camera.target_m;
    let mut rows = Vec::new();
    for (name, shape) in objects() {
        let sim = |e| ShapeCostError::Sim(name.clone(), e);
        let rest = simulator::stable_poses(&shape)
            .first()
            .map(|p| p.pose)
            .ok_or_else(|| ShapeCostError::Degenerate(name.clone()))?;
        let pose = Translation3::new(x, y, 0.0) * rest;
        let dropped = Translation3::new(0.0, 0.0, 0.01) * pose;
        let mut world = template.clone();
        let clock = Instant::now();
        world.reset(&shape, &pose, 0.0).map_err(sim)?;
        let first_reset_ms = ms(clock);
        let (mut capture, mut physics, mut geometry) = (Vec::new(), Vec::new(), Vec::new());
        for k in 0..reps {
            let mut world = template.clone();
            let clock = Instant::now();
            world.reset(&shape, &dropped, 1.0).map_err(sim)?;
            physics.push(ms(clock));
            let (scene, mesh) = world.scene_state();
            let view = camera::SceneView::from_scene_state(&scene, &mesh)
                .map_err(|e| ShapeCostError::Camera(name.clone(), e))?;
            let clock = Instant::now();
            let frame = camera::serve::render_frame(&rig, &view, k as u64, config);
            capture.push(ms(clock));
            let points: Vec<Point3<f64>> = frame.sampled.iter().map(Point3::from).collect();
            let clock = Instant::now();
            ObjectGeometry::from_cloud(&points)
                .ok_or_else(|| ShapeCostError::Degenerate(name.clone()))?;
            geometry.push(ms(clock));
        }
        rows.push(ShapeCost {
            triangles: match &shape {
                ObjectShape::TriMesh { triangles, .. } => triangles.len(),
                _ => 0,
            },
            name,
            first_reset_ms,
            capture_ms: median(&mut capture),
            physics_ms: median(&mut physics),
            geometry_ms: median(&mut geometry),
        });
    }
    Ok(rows)
}

/// The rows as a markdown table, each cost with its ratio to the first row's (the cuboid).
pub fn table(rows: &[ShapeCost]) -> String {
    let Some(base) = rows.first() else {
        return String::new();
    };
    let ratio = |v: f64, b: f64| format!("{v:.2} ({:.2}×)", v / b.max(1e-9));
    let mut s = String::from(
        "| object | triangles | first reset ms | capture ms | 1 s of physics ms | cloud geometry ms |\n\
         |---|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} |\n",
            r.name,
            r.triangles,
            ratio(r.first_reset_ms, base.first_reset_ms),
            ratio(r.capture_ms, base.capture_ms),
            ratio(r.physics_ms, base.physics_ms),
            ratio(r.geometry_ms, base.geometry_ms),
        ));
    }
    s
}

fn ms(clock: Instant) -> f64 {
    clock.elapsed().as_secs_f64() * 1e3
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_meshes_are_near_two_thousand_triangles_and_valid() {
        for (name, shape) in objects() {
            shape.validate().unwrap_or_else(|e| panic!("{name}: {e}"));
            if let ObjectShape::TriMesh { triangles, .. } = &shape
                && name != "L-shape"
            {
                assert_eq!(triangles.len(), 2000, "{name}");
            }
        }
    }
}
