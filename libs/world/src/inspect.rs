//! `rpo scene inspect`: what the world makes of one object: its size, mass properties, the
//! convex pieces physics uses, its symmetry, its stable poses, and the cameras' cloud of it
//! resting in its most probable pose.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use nalgebra::Isometry3;
use shared_types::ObjectShape;
use shared_types::config::Config;
use shared_types::shape::mesh_volume_centroid;
use shared_types::symmetry::Symmetry;
use simulator::SimWorld;
use thiserror::Error;

/// Why an inspection stopped.
#[derive(Debug, Error)]
pub enum InspectError {
    /// The simulator refused the object.
    #[error("simulating the object: {0}")]
    Sim(#[from] simulator::SimError),
    /// The cameras refused the scene.
    #[error("rendering the object: {0}")]
    Camera(#[from] camera::CameraError),
    /// The object has no stable pose.
    #[error("the object has no stable resting pose")]
    NoRest,
    /// The asked pose is not there.
    #[error("--rest {asked}: the object has {count} stable poses (0..{count})")]
    NoSuchRest {
        /// The pose asked for.
        asked: usize,
        /// The poses there are.
        count: usize,
    },
    /// The cloud could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

/// Stable poses listed one by one (the most probable).
pub const LISTED_POSES: usize = 12;

/// The report of `shape` as text; with `cloud_out = (file, k)`, the cameras' downsampled cloud
/// of it resting (settled by physics) in its `k`-th stable pose (0: the most probable) below the
/// camera target is written there.
pub fn inspect(
    shape: &ObjectShape,
    cloud_out: Option<(&Path, usize)>,
    config: &Config,
) -> Result<String, InspectError> {
    let mut r = String::new();
    let e = shapes::extents(shape);
    let _ = writeln!(r, "object: {shape}");
    let _ = writeln!(
        r,
        "size: {:.1} x {:.1} x {:.1} mm (bounding box in its frame)",
        e[0] * 1e3,
        e[1] * 1e3,
        e[2] * 1e3
    );
    let points = shape.hull_vertices();
    let hull = shapes::mass::hull_mass(&points);
    let volume = match shape {
        ObjectShape::TriMesh {
            vertices,
            triangles,
        } => mesh_volume_centroid(vertices, triangles).0,
        ObjectShape::Cuboid { dims } => dims.iter().product(),
        ObjectShape::Cylinder { radius, height } => std::f64::consts::PI * radius * radius * height,
        ObjectShape::ConvexMesh { .. } => hull.map_or(0.0, |h| h.0),
    };
    let mass = config.object.mass_kg;
    let _ = writeln!(
        r,
        "volume: {:.1} cm³ ({:.0} % of its convex hull); mass {mass:.3} kg (config), density \
         {:.0} kg/m³",
        volume * 1e6,
        100.0 * volume / hull.map_or(volume, |h| h.0).max(1e-15),
        mass / volume.max(1e-15)
    );
    if let Some((collider, local)) = simulator::world::object_collider_shape(shape) {
        let props = simulator::world::mesh_mass_properties(shape, 1.0)
            .unwrap_or_else(|| collider.mass_properties(1.0));
        let scale = mass / (props.mass() as f64).max(1e-15);
        let inertia = props.principal_inertia();
        let com = local * props.local_com;
        let _ = writeln!(
            r,
            "physics: {} convex piece(s) collide; centre of mass ({:.2}, {:.2}, {:.2}) mm, principal \
             inertia {:.3e} {:.3e} {:.3e} kg·m²",
            simulator::world::convex_pieces(shape).unwrap_or(0),
            com.x * 1e3,
            com.y * 1e3,
            com.z * 1e3,
            inertia.x as f64 * scale,
            inertia.y as f64 * scale,
            inertia.z as f64 * scale
        );
    }
    let _ = writeln!(r, "symmetry: {}", Symmetry::of_shape(shape).describe());
    let poses = simulator::stable_poses(shape);
    if poses.is_empty() {
        return Err(InspectError::NoRest);
    }
    let _ = writeln!(r, "stable poses ({}):", poses.len());
    for (k, p) in poses.iter().enumerate().take(LISTED_POSES) {
        let down = p.pose.rotation.inverse() * -nalgebra::Vector3::z();
        let _ = writeln!(
            r,
            "  {k:>2}: probability {:.3}, centre of mass {:.1} mm above the table, resting face \
             normal ({:+.2}, {:+.2}, {:+.2}) in the object frame",
            p.probability,
            p.pose.translation.z * 1e3,
            down.x,
            down.y,
            down.z
        );
    }
    if poses.len() > LISTED_POSES {
        let rest: f64 = poses[LISTED_POSES..].iter().map(|p| p.probability).sum();
        let _ = writeln!(
            r,
            "  … {} more, {rest:.3} probability together",
            poses.len() - LISTED_POSES
        );
    }
    if let Some((path, k)) = cloud_out {
        let rest = poses.get(k).ok_or(InspectError::NoSuchRest {
            asked: k,
            count: poses.len(),
        })?;
        let line = capture(shape, &rest.pose, path, config)?;
        let _ = writeln!(r, "{line}");
    }
    Ok(r)
}

/// Settles `shape` from `rest` below the camera target, renders it, writes the downsampled
/// cloud to `path`; a line saying what was written.
fn capture(
    shape: &ObjectShape,
    rest: &Isometry3<f64>,
    path: &Path,
    config: &Config,
) -> Result<String, InspectError> {
    let mut world = SimWorld::new(config)?;
    let [x, y, _] = config.camera.target_m;
    let pose = nalgebra::Translation3::new(x, y, 0.0) * rest;
    let report = world.reset(shape, &pose, config.physics.settle_s)?;
    let (scene, mesh) = world.scene_state();
    let view = camera::SceneView::from_scene_state(&scene, &mesh)?;
    let rig = camera::CameraRig::new(&config.camera)?;
    let frame = camera::serve::render_frame(&rig, &view, 0, config);
    camera::write_ply(path, &frame.sampled).map_err(|source| InspectError::Write {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(format!(
        "cloud: {} points ({} in the fused cloud) written to {}; the object moved {:.1} mm and \
         turned {:.1}° while settling",
        frame.sampled.len(),
        frame.full.len(),
        path.display(),
        report.moved_m * 1e3,
        report.rotated_rad.to_degrees()
    ))
}
