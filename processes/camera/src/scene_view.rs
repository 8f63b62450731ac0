//! What the cameras see: the object and the other bodies, as parry shapes at world poses.

use cloud::convert::iso_to_pose;
use nalgebra::Isometry3;
use parry3d::bounding_volume::{Aabb, BoundingSphere};
use parry3d::math::Pose;
use parry3d::shape::SharedShape;
use shared_types::ObjectShape;
use shared_types::messages::{BodyShapeKind, MeshWord, SceneState};

use crate::error::CameraError;
use crate::object_caster::ObjectCaster;

/// A non-object body (table, robot link, palm): it occludes and is segmented by its id.
#[derive(Clone)]
pub struct SceneBody {
    id: u32,
    shape: SharedShape,
    pose: Pose,
    sphere: BoundingSphere,
}

impl SceneBody {
    /// A body with segmentation id `id`, its shape and world pose.
    pub fn new(id: u32, shape: SharedShape, pose: Pose) -> SceneBody {
        let sphere = shape.compute_bounding_sphere(&pose);
        SceneBody {
            id,
            shape,
            pose,
            sphere,
        }
    }

    /// Segmentation id.
    pub fn id(&self) -> u32 {
        self.id
    }

    /// Collision shape.
    pub fn shape(&self) -> &SharedShape {
        &self.shape
    }

    /// World pose of the shape.
    pub fn pose(&self) -> &Pose {
        &self.pose
    }

    /// World bounding sphere.
    pub fn bounding_sphere(&self) -> &BoundingSphere {
        &self.sphere
    }
}

impl std::fmt::Debug for SceneBody {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SceneBody")
            .field("id", &self.id)
            .field("shape", &self.shape.shape_type())
            .field("pose", &self.pose)
            .finish()
    }
}

/// The object's ray-cast geometry at its world pose.
#[derive(Clone)]
pub(crate) struct ObjectGeometry {
    /// Exact caster in the object frame.
    pub(crate) caster: ObjectCaster,
    /// World pose of the object frame.
    pub(crate) pose: Isometry3<f64>,
    pub(crate) sphere: BoundingSphere,
    pub(crate) aabb: Aabb,
}

/// The scene as the cameras see it: the object (shape and pose) and the other bodies.
#[derive(Clone)]
pub struct SceneView {
    object: ObjectShape,
    object_pose: Isometry3<f64>,
    geometry: Option<ObjectGeometry>,
    others: Vec<SceneBody>,
}

impl SceneView {
    /// A scene of `object` at `pose` (world frame, origin at the centroid) and other bodies
    /// `(segmentation id, shape, world pose)`. Other bodies should not use
    /// [`SceneState::OBJECT_ID`]. An object whose shape spans no volume (a degenerate mesh) is
    /// invisible; [`SceneView::from_scene_state`] rejects it instead.
    pub fn new(
        object: ObjectShape,
        pose: Isometry3<f64>,
        others: Vec<(u32, SharedShape, Pose)>,
    ) -> SceneView {
        let geometry = cloud::shape::parry_shape(&object)
            .zip(ObjectCaster::new(&object))
            .map(|((shape, local), caster)| {
                let world = iso_to_pose(&pose) * local;
                let sphere = shape.compute_bounding_sphere(&world);
                let aabb = shape.compute_aabb(&world);
                ObjectGeometry {
                    caster,
                    pose,
                    sphere,
                    aabb,
                }
            });
        let others = others
            .into_iter()
            .map(|(id, shape, pose)| SceneBody::new(id, shape, pose))
            .collect();
        SceneView {
            object,
            object_pose: pose,
            geometry,
            others,
        }
    }

    /// Builds the view of a received scene after validating it. Bodies: `Cuboid` params are half
    /// extents, `Capsule` params are (radius, half height) along the body's local z.
    pub fn from_scene_state(s: &SceneState, mesh: &[MeshWord]) -> Result<SceneView, CameraError> {
        let object = s.validate(mesh)?;
        if cloud::shape::parry_shape(&object).is_none() || ObjectCaster::new(&object).is_none() {
            return Err(CameraError::DegenerateObject);
        }
        let mut others = Vec::with_capacity(s.bodies().len());
        for (index, b) in s.bodies().iter().enumerate() {
            if b.body_id == SceneState::OBJECT_ID {
                return Err(CameraError::ReservedBodyId {
                    index,
                    id: b.body_id,
                });
            }
            let [p0, p1, p2] = b.params.map(|v| v as f32);
            let shape = if b.kind == BodyShapeKind::Cuboid as u32 {
                SharedShape::cuboid(p0, p1, p2)
            } else {
                // validate() admits only the two kinds.
                SharedShape::capsule_z(p1, p0)
            };
            others.push((b.body_id, shape, iso_to_pose(&b.pose.to_isometry())));
        }
        Ok(SceneView::new(object, s.object_pose.to_isometry(), others))
    }

    /// The object's shape.
    pub fn object(&self) -> &ObjectShape {
        &self.object
    }

    /// The object's world pose.
    pub fn object_pose(&self) -> &Isometry3<f64> {
        &self.object_pose
    }

    /// The other bodies.
    pub fn bodies(&self) -> &[SceneBody] {
        &self.others
    }

    pub(crate) fn object_geometry(&self) -> Option<&ObjectGeometry> {
        self.geometry.as_ref()
    }

    /// The object's world bounding sphere, if it has geometry.
    pub fn object_bounding_sphere(&self) -> Option<BoundingSphere> {
        self.geometry.as_ref().map(|g| g.sphere)
    }
}

impl std::fmt::Debug for SceneView {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SceneView")
            .field("object", &self.object)
            .field("object_pose", &self.object_pose)
            .field("others", &self.others)
            .finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::Pose7;
    use shared_types::messages::{BodyDesc, ShapeDesc};

    fn scene_state() -> SceneState {
        let mut s = SceneState {
            object_shape: ShapeDesc::from_shape(&ObjectShape::Cuboid {
                dims: [0.1, 0.06, 0.04],
            })
            .0,
            object_pose: Pose7 {
                pos: [0.4, 0.0, 0.02],
                quat_xyzw: [0.0, 0.0, 0.0, 1.0],
            },
            n_bodies: 2,
            ..SceneState::default()
        };
        s.bodies[0] = BodyDesc {
            body_id: SceneState::TABLE_ID,
            kind: BodyShapeKind::Cuboid as u32,
            params: [0.5, 0.6, 0.025],
            pose: Pose7 {
                pos: [0.5, 0.0, -0.025],
                quat_xyzw: [0.0, 0.0, 0.0, 1.0],
            },
        };
        s.bodies[1] = BodyDesc {
            body_id: 2,
            kind: BodyShapeKind::Capsule as u32,
            params: [0.03, 0.1, 0.0],
            pose: Pose7 {
                pos: [0.1, 0.2, 0.3],
                quat_xyzw: [0.0, 0.0, 0.0, 1.0],
            },
        };
        s
    }

    #[test]
    fn builds_bodies_from_a_scene_state() {
        let view = SceneView::from_scene_state(&scene_state(), &[]).unwrap();
        assert_eq!(view.bodies().len(), 2);
        let table = view.bodies()[0]
            .shape()
            .compute_aabb(view.bodies()[0].pose());
        assert!((table.maxs.z - 0.0).abs() < 1e-6 && (table.mins.z + 0.05).abs() < 1e-6);
        assert!((table.maxs.x - 1.0).abs() < 1e-6);
        // Capsule along local z: radius 0.03, half height 0.1.
        let cap = view.bodies()[1]
            .shape()
            .compute_aabb(view.bodies()[1].pose());
        assert!((cap.maxs.z - 0.43).abs() < 1e-6, "{cap:?}");
        assert!((cap.maxs.x - 0.13).abs() < 1e-6, "{cap:?}");
        assert!((view.object_pose().translation.vector.x - 0.4).abs() < 1e-12);
    }

    #[test]
    fn rejects_invalid_scenes() {
        let mut s = scene_state();
        s.bodies[1].body_id = SceneState::OBJECT_ID;
        assert!(matches!(
            SceneView::from_scene_state(&s, &[]),
            Err(CameraError::ReservedBodyId { index: 1, .. })
        ));
        let mut s = scene_state();
        s.object_pose.pos[0] = f64::NAN;
        assert!(matches!(
            SceneView::from_scene_state(&s, &[]),
            Err(CameraError::Scene(_))
        ));
        let mut s = scene_state();
        s.bodies[0].kind = 7;
        assert!(SceneView::from_scene_state(&s, &[]).is_err());
    }
}
