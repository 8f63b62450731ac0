//! Object shapes as parry shapes: the one place where an object's frame convention (a
//! cylinder's axis is its z axis) meets parry's (a cylinder runs along y).

use parry3d::glamx::Quat;
use parry3d::math::{Pose, Vector};
use parry3d::shape::{SharedShape, TriMeshFlags};
use parry3d::transformation::vhacd::VHACDParameters;
use shared_types::ObjectShape;

/// The parry shape of `shape` and its pose in the object frame (non-identity only for
/// cylinders). A triangle mesh is its true surface (a parry `TriMesh`, oriented, so that points
/// inside it can be told); callers that need a convex shape take [`hull_shape`]. `None` for a
/// mesh that spans no volume.
pub fn parry_shape(shape: &ObjectShape) -> Option<(SharedShape, Pose)> {
    match shape {
        ObjectShape::Cuboid { dims } => Some((
            SharedShape::cuboid(
                dims[0] as f32 / 2.0,
                dims[1] as f32 / 2.0,
                dims[2] as f32 / 2.0,
            ),
            Pose::identity(),
        )),
        ObjectShape::Cylinder { radius, height } => Some((
            SharedShape::cylinder(*height as f32 / 2.0, *radius as f32),
            // parry's cylinder axis is y; rotate it onto the object's z axis.
            Pose::from_rotation(Quat::from_rotation_x(std::f32::consts::FRAC_PI_2)),
        )),
        ObjectShape::ConvexMesh { vertices } => {
            let pts: Vec<Vector> = parry_points(vertices);
            SharedShape::convex_hull(&pts).map(|s| (s, Pose::identity()))
        }
        ObjectShape::TriMesh {
            vertices,
            triangles,
        } => SharedShape::trimesh_with_flags(
            parry_points(vertices),
            triangles.clone(),
            TriMeshFlags::ORIENTED | TriMeshFlags::MERGE_DUPLICATE_VERTICES,
        )
        .ok()
        .map(|s| (s, Pose::identity())),
    }
}

/// A mesh's vertices as parry points (`f32`).
pub fn parry_points(vertices: &[[f64; 3]]) -> Vec<Vector> {
    vertices
        .iter()
        .map(|v| Vector::new(v[0] as f32, v[1] as f32, v[2] as f32))
        .collect()
}

/// The convex hull of `shape` as a parry shape in the object frame (a cylinder polygonised with
/// [`shared_types::shape::CYLINDER_SEGMENTS`] sides only where the shape is not already convex).
pub fn hull_shape(shape: &ObjectShape) -> Option<(SharedShape, Pose)> {
    if shape.is_convex() {
        return parry_shape(shape);
    }
    let pts: Vec<Vector> = shape
        .hull_vertices()
        .iter()
        .map(|p| Vector::new(p.x as f32, p.y as f32, p.z as f32))
        .collect();
    SharedShape::convex_hull(&pts).map(|s| (s, Pose::identity()))
}

/// Most convex pieces of the decomposition of a mesh that is not convex (V-HACD; parry's
/// defaults otherwise: concavity 0.01).
pub const MAX_CONVEX_PIECES: u32 = 32;

/// V-HACD's voxel grid (per axis). At parry's default of 64 a bottle lying on its side slid
/// 5 mm while settling (its pieces' surfaces are voxel-coarse); at 128, under 1.1 mm. It costs
/// about 2 s per mesh, hence the cache ([`DECOMPOSITIONS_KEPT`]).
pub const DECOMPOSITION_RESOLUTION: u32 = 128;

/// Triangle meshes whose decompositions are kept: a run resets the same few objects many times,
/// and every world in the process shares them.
pub const DECOMPOSITIONS_KEPT: usize = 16;

/// The decompositions of the last [`DECOMPOSITIONS_KEPT`] meshes.
static DECOMPOSITIONS: std::sync::Mutex<Vec<(ObjectShape, SharedShape)>> =
    std::sync::Mutex::new(Vec::new());

/// The convex decomposition physics collides a triangle mesh with (a compound of V-HACD's
/// pieces, each the exact hull of the mesh's part); `None` for other shapes, or when V-HACD
/// fails. parry's V-HACD panics on some degenerate meshes (an internal hull step's `unwrap`,
/// found by the mesh-file fuzzer): that panic is caught here and reads as a failure.
pub fn decomposition(shape: &ObjectShape) -> Option<SharedShape> {
    let ObjectShape::TriMesh {
        vertices,
        triangles,
    } = shape
    else {
        return None;
    };
    let lock = || DECOMPOSITIONS.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((_, c)) = lock().iter().find(|(s, _)| s == shape) {
        return Some(c.clone());
    }
    let points: Vec<Vector> = parry_points(vertices);
    let params = VHACDParameters {
        max_convex_hulls: MAX_CONVEX_PIECES,
        resolution: DECOMPOSITION_RESOLUTION,
        ..VHACDParameters::default()
    };
    let compound = std::panic::catch_unwind(|| {
        SharedShape::convex_decomposition_with_params(&points, triangles, &params)
    })
    .ok()?;
    if compound.as_compound().is_none_or(|c| c.shapes().is_empty()) {
        return None;
    }
    let mut cache = lock();
    if cache.len() >= DECOMPOSITIONS_KEPT {
        cache.remove(0);
    }
    cache.push((shape.clone(), compound.clone()));
    Some(compound)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cylinder_axis_is_object_z() {
        let shape = ObjectShape::Cylinder {
            radius: 0.03,
            height: 0.2,
        };
        let (s, local) = parry_shape(&shape).unwrap();
        let aabb = s.compute_aabb(&local);
        let ext = aabb.maxs - aabb.mins;
        assert!((ext.z - 0.2).abs() < 1e-5, "{ext:?}");
        assert!((ext.x - 0.06).abs() < 1e-5);
    }

    #[test]
    fn every_valid_shape_has_a_parry_form() {
        let shapes = [
            ObjectShape::Cuboid {
                dims: [0.05, 0.1, 0.15],
            },
            ObjectShape::Cylinder {
                radius: 0.03,
                height: 0.1,
            },
            ObjectShape::ConvexMesh {
                vertices: vec![
                    [0.0, 0.0, 0.0],
                    [0.1, 0.0, 0.0],
                    [0.0, 0.1, 0.0],
                    [0.0, 0.0, 0.1],
                ],
            },
            ObjectShape::octahedron(0.05),
        ];
        for s in &shapes {
            s.validate().unwrap();
            assert!(parry_shape(s).is_some(), "{s:?}");
            assert!(hull_shape(s).is_some(), "{s:?}");
        }
        let pieces = decomposition(&ObjectShape::octahedron(0.05)).unwrap();
        assert!(!pieces.as_compound().unwrap().shapes().is_empty());
    }
}
