use iceoryx2::prelude::ZeroCopySend;

use super::MsgHeader;
use crate::pose::Pose7;
use crate::shape::{MAX_MESH_TRIANGLES, MAX_MESH_VERTICES, ObjectShape};
use crate::validate::MessageError;

/// Most bodies (table, object, robot links) a `SceneState` carries.
pub const MAX_SCENE_BODIES: usize = 48;

/// An object shape's fixed part: its kind and sizes. A mesh's vertices and triangles follow the
/// message's header as its payload, a slice of [`MeshWord`]: first `n_vertices` vertices, then
/// `n_triangles` triangles. See [`ObjectShape`].
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("rpo::ShapeDesc.v2")]
pub struct ShapeDesc {
    /// 1 cuboid, 2 cylinder, 3 convex mesh, 4 triangle mesh.
    pub kind: u32,
    /// Vertices in the payload (meshes only).
    pub n_vertices: u32,
    /// Triangles in the payload after the vertices (triangle meshes only).
    pub n_triangles: u32,
    /// Cuboid: dims (x, y, z); cylinder: (radius, height, 0).
    pub params: [f64; 3],
}

/// One element of a shape's payload: a vertex (three `f32` bit patterns, object frame, m) or a
/// triangle (three vertex indices).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend)]
#[type_name("rpo::MeshWord.v1")]
pub struct MeshWord(pub [u32; 3]);

impl MeshWord {
    /// A vertex.
    pub fn vertex(v: &[f64; 3]) -> Self {
        MeshWord(v.map(|x| (x as f32).to_bits()))
    }

    /// A triangle.
    pub fn triangle(t: &[u32; 3]) -> Self {
        MeshWord(*t)
    }

    /// The word read as a vertex.
    pub fn as_vertex(&self) -> [f64; 3] {
        self.0.map(|b| f32::from_bits(b) as f64)
    }
}

impl ShapeDesc {
    /// The fixed part of `shape` and its payload (empty for cuboids and cylinders).
    pub fn from_shape(shape: &ObjectShape) -> (Self, Vec<MeshWord>) {
        let mut d = ShapeDesc::default();
        let mut words = Vec::new();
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
                d.n_vertices = vertices.len() as u32;
                words.extend(vertices.iter().map(MeshWord::vertex));
            }
            ObjectShape::TriMesh {
                vertices,
                triangles,
            } => {
                d.kind = 4;
                d.n_vertices = vertices.len() as u32;
                d.n_triangles = triangles.len() as u32;
                words.extend(vertices.iter().map(MeshWord::vertex));
                words.extend(triangles.iter().map(MeshWord::triangle));
            }
        }
        (d, words)
    }

    /// Payload words a shape of this description carries.
    pub fn payload_len(&self) -> usize {
        match self.kind {
            3 => self.n_vertices as usize,
            4 => self.n_vertices as usize + self.n_triangles as usize,
            _ => 0,
        }
    }

    /// Decodes the shape from this description and its payload, and validates it.
    pub fn to_shape(&self, payload: &[MeshWord]) -> Result<ObjectShape, MessageError> {
        if matches!(self.kind, 3 | 4) {
            let (nv, nt) = (self.n_vertices as usize, self.n_triangles as usize);
            if nv > MAX_MESH_VERTICES || nt > MAX_MESH_TRIANGLES {
                return Err(MessageError::OutOfRange {
                    field: "shape.n_vertices",
                    detail: format!(
                        "{nv} vertices and {nt} triangles, allowed up to {MAX_MESH_VERTICES} \
                         and {MAX_MESH_TRIANGLES}"
                    ),
                });
            }
        }
        if payload.len() < self.payload_len() {
            return Err(MessageError::Length {
                field: "shape.payload",
                got: payload.len(),
                expected: self.payload_len(),
            });
        }
        let nv = self.n_vertices as usize;
        let vertices = || payload[..nv].iter().map(MeshWord::as_vertex).collect();
        let shape = match self.kind {
            1 => ObjectShape::Cuboid { dims: self.params },
            2 => ObjectShape::Cylinder {
                radius: self.params[0],
                height: self.params[1],
            },
            3 => ObjectShape::ConvexMesh {
                vertices: vertices(),
            },
            4 => ObjectShape::TriMesh {
                vertices: vertices(),
                triangles: payload[nv..self.payload_len()]
                    .iter()
                    .map(|w| w.0)
                    .collect(),
            },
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

/// The physical truth published by the simulator after every reset or execution: the header of
/// a message whose payload is the object's mesh (see [`ShapeDesc`]).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("rpo::SceneState.v2")]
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

    /// Checks lengths, finite numbers and the shape (decoded from `payload`), and returns the
    /// shape.
    pub fn validate(&self, payload: &[MeshWord]) -> Result<ObjectShape, MessageError> {
        if self.n_bodies as usize > MAX_SCENE_BODIES {
            return Err(MessageError::Length {
                field: "scene.bodies",
                got: self.n_bodies as usize,
                expected: MAX_SCENE_BODIES,
            });
        }
        let shape = self.object_shape.to_shape(payload)?;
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
        Ok(shape)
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
                    [0.125, 0.0, 0.0],
                    [0.0, 0.125, 0.0],
                    [0.0, 0.0, 0.125],
                ],
            },
            ObjectShape::octahedron(0.0625),
        ] {
            let (desc, words) = ShapeDesc::from_shape(&s);
            assert_eq!(words.len(), desc.payload_len());
            // These coordinates are exact in f32, so the round trip is exact.
            assert_eq!(desc.to_shape(&words).unwrap(), s);
            if !words.is_empty() {
                let short = desc.to_shape(&words[..words.len() - 1]).unwrap_err();
                assert!(short.to_string().contains("shape.payload"), "{short}");
            }
        }
    }

    #[test]
    fn rejects_garbage() {
        let mut s = SceneState::default();
        assert!(s.validate(&[]).is_err(), "kind 0 shape is invalid");
        s.object_shape = ShapeDesc::from_shape(&ObjectShape::Cuboid { dims: [0.1; 3] }).0;
        assert!(s.validate(&[]).is_ok());
        s.n_bodies = 1000;
        assert!(s.validate(&[]).is_err());
        s.n_bodies = 1;
        s.bodies[0].kind = 9;
        assert!(s.validate(&[]).is_err());
        s.bodies[0].kind = 1;
        s.bodies[0].pose.pos[0] = f64::INFINITY;
        assert!(s.validate(&[]).is_err());
        let (mesh, _) = ShapeDesc::from_shape(&ObjectShape::octahedron(0.05));
        s.object_shape = mesh;
        s.bodies[0].pose.pos[0] = 0.0;
        assert!(s.validate(&[]).is_err(), "a mesh without its payload");
    }
}
