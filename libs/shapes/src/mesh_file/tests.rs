use std::fmt::Write as _;
use std::path::PathBuf;

use super::*;
use crate::meshes;

fn options() -> MeshOptions {
    MeshOptions {
        units: Units::M,
        scale: 1.0,
        hull: false,
        max_extent_m: 1.0,
    }
}

/// A file of `name` holding `bytes` in a fresh temporary folder (kept alive by the guard).
fn file(name: &str, bytes: &[u8]) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    std::fs::write(&path, bytes).unwrap();
    (dir, path)
}

fn obj(vertices: &[[f64; 3]], faces: &[Vec<u32>]) -> String {
    let mut s = String::from("# test mesh\no thing\n");
    for v in vertices {
        writeln!(s, "v {} {} {}", v[0], v[1], v[2]).unwrap();
    }
    for f in faces {
        let idx: Vec<String> = f.iter().map(|k| (k + 1).to_string()).collect();
        writeln!(s, "f {}", idx.join(" ")).unwrap();
    }
    s
}

fn stl_ascii(vertices: &[[f64; 3]], triangles: &[[u32; 3]]) -> String {
    let mut s = String::from("solid thing\n");
    for t in triangles {
        s.push_str("facet normal 0 0 0\nouter loop\n");
        for &k in t {
            let v = vertices[k as usize];
            writeln!(s, "vertex {} {} {}", v[0], v[1], v[2]).unwrap();
        }
        s.push_str("endloop\nendfacet\n");
    }
    s.push_str("endsolid thing\n");
    s
}

fn stl_binary(vertices: &[[f64; 3]], triangles: &[[u32; 3]]) -> Vec<u8> {
    let mut b = vec![0u8; 80];
    b.extend((triangles.len() as u32).to_le_bytes());
    for t in triangles {
        b.extend([0u8; 12]);
        for &k in t {
            for x in vertices[k as usize] {
                b.extend((x as f32).to_le_bytes());
            }
        }
        b.extend([0u8; 2]);
    }
    b
}

fn ply_ascii(vertices: &[[f64; 3]], triangles: &[[u32; 3]]) -> String {
    let mut s = format!(
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\n\
         property float z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        vertices.len(),
        triangles.len()
    );
    for v in vertices {
        writeln!(s, "{} {} {}", v[0], v[1], v[2]).unwrap();
    }
    for t in triangles {
        writeln!(s, "3 {} {} {}", t[0], t[1], t[2]).unwrap();
    }
    s
}

/// A cube of edge `e` (mm-sized numbers in tests that use `--units mm`) as quads.
fn cube(e: f64) -> (Vec<[f64; 3]>, Vec<Vec<u32>>) {
    let mut v = Vec::new();
    for x in [0.0, e] {
        for y in [0.0, e] {
            for z in [0.0, e] {
                v.push([x, y, z]);
            }
        }
    }
    // Vertex k = 4x + 2y + z; faces wound outward.
    let faces = vec![
        vec![0, 1, 3, 2],
        vec![4, 6, 7, 5],
        vec![0, 4, 5, 1],
        vec![2, 3, 7, 6],
        vec![0, 2, 6, 4],
        vec![1, 5, 7, 3],
    ];
    (v, faces)
}

fn mug() -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let profile = [
        [0.0, 0.0],
        [0.04, 0.0],
        [0.04, 0.1],
        [0.034, 0.1],
        [0.034, 0.008],
        [0.0, 0.008],
    ];
    meshes::revolve(&profile, 24)
}

fn fault(name: &str, bytes: &[u8], options: &MeshOptions) -> String {
    let (_dir, path) = file(name, bytes);
    let e = load(&path, options).unwrap_err();
    let text = e.to_string();
    assert!(text.starts_with(&path.display().to_string()), "{text}");
    assert!(!text.contains('\n'), "one line: {text}");
    text
}

#[test]
fn a_cad_cube_in_millimetres_becomes_a_centred_convex_mesh() {
    let (v, f) = cube(50.0);
    let (_dir, path) = file("cube.OBJ", obj(&v, &f).as_bytes());
    let mesh = load(
        &path,
        &MeshOptions {
            units: Units::Mm,
            ..options()
        },
    )
    .unwrap();
    assert_eq!(mesh.file_triangles, 12);
    let ObjectShape::ConvexMesh { vertices } = &mesh.shape else {
        panic!("{:?}", mesh.shape)
    };
    assert_eq!(vertices.len(), 8);
    for v in vertices {
        assert!(v.iter().all(|x| (x.abs() - 0.025).abs() < 1e-9), "{v:?}");
    }
}

#[test]
fn a_mug_reads_the_same_from_obj_stl_and_ply() {
    let (v, t) = mug();
    let faces: Vec<Vec<u32>> = t.iter().map(|t| t.to_vec()).collect();
    let files = [
        file("mug.obj", obj(&v, &faces).as_bytes()),
        file("mug.stl", stl_ascii(&v, &t).as_bytes()),
        file("mug_bin.stl", &stl_binary(&v, &t)),
        file("mug.ply", ply_ascii(&v, &t).as_bytes()),
    ];
    let (volume, _) = mesh_volume_centroid(&v, &t);
    for (_dir, path) in &files {
        let mesh = load(path, &options()).unwrap_or_else(|e| panic!("{e}"));
        let ObjectShape::TriMesh {
            vertices,
            triangles,
        } = &mesh.shape
        else {
            panic!("{}: {:?}", path.display(), mesh.shape)
        };
        assert_eq!(triangles.len(), t.len(), "{}", path.display());
        let (got, centre) = mesh_volume_centroid(vertices, triangles);
        assert!((got - volume).abs() < 1e-3 * volume, "{}", path.display());
        assert!(centre.coords.norm() < 1e-6, "{}", path.display());
    }
}

#[test]
fn an_inside_out_mesh_is_turned_outward() {
    let (v, t) = mug();
    let flipped: Vec<[u32; 3]> = t.iter().map(|t| [t[0], t[2], t[1]]).collect();
    let (_dir, path) = file("mug.stl", stl_ascii(&v, &flipped).as_bytes());
    let mesh = load(&path, &options()).unwrap();
    let ObjectShape::TriMesh {
        vertices,
        triangles,
    } = &mesh.shape
    else {
        panic!()
    };
    assert!(mesh_volume_centroid(vertices, triangles).0 > 0.0);
}

#[test]
fn every_bad_file_gets_one_line_naming_it_and_the_fault() {
    let o = options();
    assert!(fault("empty.stl", b"", &o).contains("not a valid STL"));
    assert!(fault("empty.obj", b"", &o).contains("no triangles"));
    let (v, t) = mug();
    let good = stl_binary(&v, &t);
    let cut = fault("cut.stl", &good[..good.len() / 2], &o);
    assert!(cut.contains("not a valid STL"), "{cut}");
    let garbage: Vec<u8> = (0..5000u32)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
        .collect();
    for name in ["junk.ply", "junk.obj", "junk.stl"] {
        fault(name, &garbage, &o);
    }
    let mut nan = v.clone();
    nan[3][1] = f64::NAN;
    let text = fault("nan.stl", &stl_binary(&nan, &t), &o);
    assert!(text.contains("non-finite"), "{text}");
    let flat: Vec<[f64; 3]> = v.iter().map(|p| [p[0], p[1], 0.0]).collect();
    let text = fault(
        "flat.obj",
        obj(&flat, &[vec![0, 1, 2], vec![0, 2, 3]]).as_bytes(),
        &o,
    );
    assert!(text.contains("zero volume"), "{text}");
    let open = fault("open.stl", stl_ascii(&v, &t[1..]).as_bytes(), &o);
    assert!(
        open.contains("not watertight") && open.contains("--hull"),
        "{open}"
    );
    // The same open mesh with --hull is its hull.
    let (_dir, path) = file("open.stl", stl_ascii(&v, &t[1..]).as_bytes());
    let hulled = load(&path, &MeshOptions { hull: true, ..o }).unwrap();
    assert!(matches!(hulled.shape, ObjectShape::ConvexMesh { .. }));
    let big = fault(
        "mug.stl",
        stl_ascii(&v, &t).as_bytes(),
        &MeshOptions { scale: 20.0, ..o },
    );
    assert!(big.contains("larger than the table"), "{big}");
    let small = fault(
        "mug.stl",
        stl_ascii(&v, &t).as_bytes(),
        &MeshOptions {
            units: Units::Mm,
            ..o
        },
    );
    assert!(small.contains("smaller than"), "{small}");
    assert!(fault("mug.step", b"solid", &o).contains("unknown mesh format"));
    let bad_index = fault("bad.obj", obj(&v, &[vec![0, 1, 999]]).as_bytes(), &o);
    assert!(!bad_index.is_empty());
}

#[test]
fn a_mesh_over_the_triangle_limit_is_refused() {
    // A revolved profile of many rings: each ring adds 2 × segments triangles.
    let rings = MAX_MESH_TRIANGLES / (2 * 64) + 2;
    let mut profile = vec![[0.0, 0.0]];
    profile.extend((0..rings).map(|i| [0.05, i as f64 * 0.001]));
    profile.push([0.0, rings as f64 * 0.001]);
    let (v, t) = meshes::revolve(&profile, 64);
    assert!(t.len() > MAX_MESH_TRIANGLES);
    let text = fault("dense.stl", &stl_binary(&v, &t), &options());
    assert!(text.contains("more than the limit"), "{text}");
}
