//! The mesh-file readers (`shapes::mesh_file::parse`: OBJ, STL ASCII and binary, PLY) on
//! mutations of valid files, hostile counts and arbitrary bytes: they never panic, and a mesh
//! they accept is one the world can use as is (it validates, it has stable poses, it is centred
//! and within the size limits).

use arbitrary::Unstructured;
use shapes::mesh_file::{self, MeshFormat, MeshOptions, Units};
use shared_types::ObjectShape;

use super::{CaseError, FuzzTarget, TargetSpec, ensure};
use crate::mutate::{mutate_bytes, mutate_text, number_text};

pub(super) const SPEC: TargetSpec = TargetSpec {
    name: "mesh_files",
    about: "shapes::mesh_file::parse (OBJ, STL, PLY) on mutated files, hostile counts and bytes",
    build: || Box::new(MeshFiles::new()),
    test_cases: 3000,
};

/// Valid files of a small closed mesh (an L-shaped slab, in millimetres) in every format.
struct MeshFiles {
    obj: String,
    stl_ascii: String,
    stl_binary: Vec<u8>,
    ply: String,
}

impl MeshFiles {
    fn new() -> MeshFiles {
        let (v, t) = shapes::meshes::extrude(
            &[
                [0.0, 0.0],
                [90.0, 0.0],
                [90.0, 30.0],
                [30.0, 30.0],
                [30.0, 70.0],
                [0.0, 70.0],
            ],
            40.0,
        );
        let mut obj = String::new();
        let mut stl_ascii = String::from("solid l\n");
        let mut stl_binary = vec![0u8; 80];
        stl_binary.extend((t.len() as u32).to_le_bytes());
        let mut ply = format!(
            "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\n\
             property float z\nelement face {}\nproperty list uchar int vertex_indices\n\
             end_header\n",
            v.len(),
            t.len()
        );
        for p in &v {
            obj.push_str(&format!("v {} {} {}\n", p[0], p[1], p[2]));
            ply.push_str(&format!("{} {} {}\n", p[0], p[1], p[2]));
        }
        for f in &t {
            obj.push_str(&format!("f {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1));
            ply.push_str(&format!("3 {} {} {}\n", f[0], f[1], f[2]));
            stl_ascii.push_str("facet normal 0 0 0\nouter loop\n");
            stl_binary.extend([0u8; 12]);
            for &k in f {
                let p = v[k as usize];
                stl_ascii.push_str(&format!("vertex {} {} {}\n", p[0], p[1], p[2]));
                for x in p {
                    stl_binary.extend((x as f32).to_le_bytes());
                }
            }
            stl_ascii.push_str("endloop\nendfacet\n");
            stl_binary.extend([0u8; 2]);
        }
        stl_ascii.push_str("endsolid l\n");
        MeshFiles {
            obj,
            stl_ascii,
            stl_binary,
            ply,
        }
    }
}

impl FuzzTarget for MeshFiles {
    fn case(&mut self, u: &mut Unstructured<'_>) -> Result<(), CaseError> {
        let (format, bytes) = match u.int_in_range(0..=9u8)? {
            0 | 1 => (MeshFormat::Obj, mutate_text(u, &self.obj)?.into_bytes()),
            2 | 3 => (
                MeshFormat::Stl,
                mutate_text(u, &self.stl_ascii)?.into_bytes(),
            ),
            4 | 5 => (MeshFormat::Stl, mutate_bytes(u, &self.stl_binary)?),
            6 | 7 => (MeshFormat::Ply, mutate_text(u, &self.ply)?.into_bytes()),
            8 => {
                // A binary STL or a PLY header declaring any count over a short body.
                let count = number_text(u)?;
                if u.ratio(1, 2)? {
                    let mut b = vec![0u8; 80];
                    b.extend(u.arbitrary::<u32>()?.to_le_bytes());
                    let n = u.int_in_range(0..=400usize)?;
                    b.extend(u.bytes(n)?);
                    (MeshFormat::Stl, b)
                } else {
                    let body: String = u.arbitrary()?;
                    let text = format!(
                        "ply\nformat ascii 1.0\nelement vertex {count}\nproperty float x\n\
                         property float y\nproperty float z\nelement face {count}\n\
                         property list uchar int vertex_indices\nend_header\n{body}"
                    );
                    (MeshFormat::Ply, text.into_bytes())
                }
            }
            _ => {
                let format = *u.choose(&[MeshFormat::Obj, MeshFormat::Stl, MeshFormat::Ply])?;
                let n = u.int_in_range(0..=2000usize)?;
                (format, u.bytes(n)?.to_vec())
            }
        };
        let options = MeshOptions {
            units: *u.choose(&[Units::Mm, Units::Mm, Units::Cm, Units::M])?,
            scale: if u.ratio(15, 16)? {
                1.0
            } else {
                crate::mutate::f64_any(u)?
            },
            hull: u.ratio(1, 4)?,
            max_extent_m: 1.0,
        };
        if let Ok((shape, _, _)) = mesh_file::parse(&bytes, format, &options) {
            let valid = shape.validate();
            ensure(valid.is_ok(), || {
                format!("accepted a {format:?} mesh that does not validate: {valid:?}")
            })?;
            let poses = simulator::stable_poses(&shape);
            ensure(!poses.is_empty(), || {
                format!("accepted a {format:?} mesh with no stable pose: {shape}")
            })?;
            let e = shapes::extents(&shape);
            ensure(
                e.iter().all(|&d| d <= 1.0) && e.iter().any(|&d| d >= mesh_file::MIN_EXTENT_M),
                || format!("accepted a {format:?} mesh of extents {e:?}"),
            )?;
            if let ObjectShape::TriMesh { .. } = &shape {
                ensure(simulator::world::convex_pieces(&shape).is_some(), || {
                    format!("accepted a {format:?} mesh physics cannot decompose: {shape}")
                })?;
            }
        }
        Ok(())
    }
}
