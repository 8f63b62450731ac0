use iceoryx2::prelude::ZeroCopySend;

use super::MsgHeader;
use crate::pose::Pose7;
use crate::shape::{MAX_MESH_VERTICES, ObjectShape};
use crate::validate::MessageError;

/// Most bodies (table, object, robot links) a `SceneState` carries.
pub const MAX_SCENE_BODIES: usize = 48;

/// An object shape in a fixed-size, shared-memory form. See [`ObjectShape`].
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("rpo::ShapeDesc.v1")]
pub struct ShapeDesc {
    /// 1 cuboid, 2 cylinder, 3 convex mesh.
    pub kind: u32,
    /// Vertices used (convex mesh only).
    pub n_vertices: u32,
    /// Cuboid: dims (x, y, z); cylinder: (radius, height, 0).
    pub params: [f64; 3],
    /// Convex mesh vertices (object frame).
    pub vertices: [[f32; 3]; MAX_MESH_VERTICES],
}

impl Default for ShapeDesc {
    fn default() -> Self {
        ShapeDesc {
            kind: 0,
            n_vertices: 0,
            params: [0.0; 3],
            vertices: [[0.0; 3]; MAX_MESH_VERTICES],
        }
    }
}

impl ShapeDesc {
    /// Encodes a shape (meshes beyond the capacity are rejected by `ObjectShape::validate`).
    pub fn from_shape(shape: &ObjectShape) -> Self {
        let mut d = ShapeDesc::default();
        match shape {
            ObjectShape::Cuboid { dims } => {
                d.kind = 1;
                d.params = *dims;
            }
            ObjectShape::Cylinder { radius, height } => {
                d.kind = 2;
                d.params = [*radius, *height, 0.0];
            }
            ObjectShape::ConvexMesh { vertices } => {
                d.kind = 3;
                let n = vertices.len().min(MAX_MESH_VERTICES);
                d.n_vertices = n as u32;
                for (dst, src) in d.vertices.iter_mut().zip(vertices.iter().take(n)) {
                    *dst = [src[0] as f32, src[1] as f32, src[2] as f32];
                }
            }
        }
        d
    }

    /// Decodes and validates the shape.
    pub fn to_shape(&self) -> Result<ObjectShape, MessageError> {
        let shape = match self.kind {
            1 => ObjectShape::Cuboid { dims: self.params },
            2 => ObjectShape::Cylinder {
                radius: self.params[0],
                height: self.params[1],
            },
            3 => {
                let n = self.n_vertices as usize;
                if n > MAX_MESH_VERTICES {
                    return Err(MessageError::Length {
                        field: "shape.vertices",
                        got: n,
                        expected: MAX_MESH_VERTICES,
                    });
                }
                ObjectShape::ConvexMesh {
                    vertices: self.vertices[..n]
                        .iter()
                        .map(|v| [v[0] as f64, v[1] as f64, v[2] as f64])
                        .collect(),
                }
            }
            code => {
                return Err(MessageError::UnknownCode {
                    field: "shape.kind",
                    code,
                });
            }
        };
        shape.validate()?;
        Ok(shape)
    }
}

/// Primitive shape of a non-object body in the scene.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BodyShapeKind {
    /// A box; `params` are its half extents.
    Cuboid = 1,
    /// A capsule along its local z; `params` = (radius, half height of the segment, 0).
    Capsule = 2,
}

/// A non-object body (table, robot link) as the camera needs it: id, primitive shape, pose.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("rpo::BodyDesc.v1")]
pub struct BodyDesc {
    /// Segmentation id (the object is always [`SceneState::OBJECT_ID`]).
    pub body_id: u32,
    /// A [`BodyShapeKind`] code.
    pub kind: u32,
    /// Shape parameters, see [`BodyShapeKind`].
    pub params: [f64; 3],
    /// Pose of the shape's centre (world frame).
    pub pose: Pose7,
}

/// The physical truth published by the simulator after every reset or execution.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("rpo::SceneState.v1")]
pub struct SceneState {
    /// Trace and timing (trace id of the task that changed the scene).
    pub header: MsgHeader,
    /// The object's shape.
    pub object_shape: ShapeDesc,
    /// The object's pose (world frame, origin at the centroid).
    pub object_pose: Pose7,
    /// Bodies used in `bodies`.
    pub n_bodies: u32,
    /// Table and robot bodies, for occlusion and segmentation.
    pub bodies: [BodyDesc; MAX_SCENE_BODIES],
}

impl Default for SceneState {
    fn default() -> Self {
        SceneState {
            header: MsgHeader::default(),
            object_shape: ShapeDesc::default(),
            object_pose: Pose7::IDENTITY,
            n_bodies: 0,
            bodies: [BodyDesc::default(); MAX_SCENE_BODIES],
        }
    }
}

impl SceneState {
    /// Segmentation id of the manipulated object.
    pub const OBJECT_ID: u32 = 1;
    /// Segmentation id of the table.
    pub const TABLE_ID: u32 = 0;

    /// The bodies in use.
    pub fn bodies(&self) -> &[BodyDesc] {
        &self.bodies[..(self.n_bodies as usize).min(MAX_SCENE_BODIES)]
    }

    /// Checks lengths, finite numbers and shapes.
    pub fn validate(&self) -> Result<(), MessageError> {
        if self.n_bodies as usize > MAX_SCENE_BODIES {
            return Err(MessageError::Length {
                field: "scene.bodies",
                got: self.n_bodies as usize,
                expected: MAX_SCENE_BODIES,
            });
        }
        self.object_shape.to_shape()?;
        self.object_pose.validate("scene.object_pose")?;
        for b in self.bodies() {
            b.pose.validate("scene.bodies.pose")?;
            if b.params.iter().any(|v| !v.is_finite() || *v < 0.0) {
                return Err(MessageError::OutOfRange {
                    field: "scene.bodies.params",
                    detail: "must be finite and non-negative".into(),
                });
            }
            if b.kind != BodyShapeKind::Cuboid as u32 && b.kind != BodyShapeKind::Capsule as u32 {
                return Err(MessageError::UnknownCode {
                    field: "scene.bodies.kind",
                    code: b.kind,
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shape_desc_round_trip() {
        for s in [
            ObjectShape::Cuboid {
                dims: [0.1, 0.05, 0.07],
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
        ] {
            let back = ShapeDesc::from_shape(&s).to_shape().unwrap();
            match (&s, &back) {
                (
                    ObjectShape::ConvexMesh { vertices: a },
                    ObjectShape::ConvexMesh { vertices: b },
                ) => {
                    assert_eq!(a.len(), b.len())
                }
                _ => assert_eq!(s, back),
            }
        }
    }

    #[test]
    fn rejects_garbage() {
        let mut s = SceneState::default();
        assert!(s.validate().is_err(), "kind 0 shape is invalid");
        s.object_shape = ShapeDesc::from_shape(&ObjectShape::Cuboid { dims: [0.1; 3] });
        assert!(s.validate().is_ok());
        s.n_bodies = 1000;
        assert!(s.validate().is_err());
        s.n_bodies = 1;
        s.bodies[0].kind = 9;
        assert!(s.validate().is_err());
        s.bodies[0].kind = 1;
        s.bodies[0].pose.pos[0] = f64::INFINITY;
        assert!(s.validate().is_err());
    }
}
