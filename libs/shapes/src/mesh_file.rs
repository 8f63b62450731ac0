//! A user's own object from a mesh file: Wavefront OBJ (`tobj`), STL, ASCII or binary
//! (`stl_io`), or PLY (`ply-rs-bw`), scaled to metres, checked, and centred on its centre of
//! mass.
//!
//! What comes out: a convex mesh when the file's mesh is its own convex hull (to 0.1 % of the
//! volume), else a closed triangle mesh; with `hull`, the convex hull of any mesh, closed or
//! not. Every fault is one [`MeshFileError`] naming the file.

use std::collections::HashMap;
use std::io::Cursor;
use std::path::{Path, PathBuf};

use nalgebra::Point3;
use shared_types::ObjectShape;
use shared_types::shape::{MAX_MESH_TRIANGLES, MAX_MESH_VERTICES, mesh_volume_centroid};
use thiserror::Error;

use crate::mass::hull_mass;

/// Largest mesh file read (bytes): ten times a binary STL at the triangle limit.
pub const MAX_FILE_BYTES: u64 = 10 * (84 + 50 * MAX_MESH_TRIANGLES as u64);

/// Smallest object accepted: its longest bounding-box edge (m).
pub const MIN_EXTENT_M: f64 = 0.01;

/// A mesh file's format, from its extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshFormat {
    /// Wavefront OBJ.
    Obj,
    /// STL, ASCII or binary.
    Stl,
    /// PLY, ASCII or binary.
    Ply,
}

impl MeshFormat {
    /// The format of `path` by its extension (any case).
    pub fn of(path: &Path) -> Option<MeshFormat> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "obj" => Some(MeshFormat::Obj),
            "stl" => Some(MeshFormat::Stl),
            "ply" => Some(MeshFormat::Ply),
            _ => None,
        }
    }
}

/// The length unit of a mesh file's coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Units {
    /// Metres.
    #[default]
    M,
    /// Centimetres.
    Cm,
    /// Millimetres (most CAD exports).
    Mm,
    /// Inches.
    In,
}

impl Units {
    /// Metres per unit.
    pub fn metres(self) -> f64 {
        match self {
            Units::M => 1.0,
            Units::Cm => 0.01,
            Units::Mm => 0.001,
            Units::In => 0.0254,
        }
    }

    /// Its name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Units::M => "m",
            Units::Cm => "cm",
            Units::Mm => "mm",
            Units::In => "in",
        }
    }

    /// Parses `m`, `cm`, `mm` or `in`.
    pub fn parse(s: &str) -> Result<Units, String> {
        match s {
            "m" => Ok(Units::M),
            "cm" => Ok(Units::Cm),
            "mm" => Ok(Units::Mm),
            "in" | "inch" => Ok(Units::In),
            other => Err(format!("unknown unit {other:?}; units: m, cm, mm, in")),
        }
    }
}

/// How a mesh file is read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshOptions {
    /// The file's unit.
    pub units: Units,
    /// A further scale factor.
    pub scale: f64,
    /// Take the convex hull of the vertices (for a mesh that is not closed).
    pub hull: bool,
    /// Longest bounding-box edge allowed (m): the table's shorter side.
    pub max_extent_m: f64,
}

/// A loaded mesh file.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadedMesh {
    /// The file.
    pub path: PathBuf,
    /// The object, centred on its centre of mass (m).
    pub shape: ObjectShape,
    /// Triangles in the file (after polygons were split).
    pub file_triangles: usize,
    /// Distinct vertices in the file.
    pub file_vertices: usize,
}

/// Why a mesh file was refused.
#[derive(Debug, Error, PartialEq)]
#[error("{}: {fault}", path.display())]
pub struct MeshFileError {
    /// The file.
    pub path: PathBuf,
    /// What is wrong with it.
    pub fault: MeshFault,
}

/// What is wrong with a mesh file.
#[derive(Debug, Error, PartialEq)]
pub enum MeshFault {
    /// It could not be read.
    #[error("cannot read it: {0}")]
    Read(String),
    /// Its extension names no known format.
    #[error("unknown mesh format (extensions: .obj, .stl, .ply)")]
    UnknownFormat,
    /// It is larger than any mesh within the limits.
    #[error("{bytes} bytes, more than the {max} a mesh within the limits needs")]
    FileTooLarge {
        /// Its size.
        bytes: u64,
        /// The limit.
        max: u64,
    },
    /// It does not parse.
    #[error("not a valid {format} file: {detail}")]
    Parse {
        /// The format tried.
        format: &'static str,
        /// The parser's words.
        detail: String,
    },
    /// It holds no triangle.
    #[error("holds no triangles")]
    Empty,
    /// A coordinate is NaN or infinite.
    #[error("vertex {index} has a non-finite coordinate")]
    NonFinite {
        /// The vertex.
        index: usize,
    },
    /// A face indexes a vertex that is not there.
    #[error("a face uses vertex {index}, but there are {count}")]
    BadIndex {
        /// The index.
        index: usize,
        /// The vertices there are.
        count: usize,
    },
    /// More triangles than the limit.
    #[error("{count} triangles, more than the limit of {max}")]
    TooManyTriangles {
        /// Triangles in the file.
        count: usize,
        /// The limit.
        max: usize,
    },
    /// The vertices lie on a plane or a line.
    #[error("zero volume: its vertices lie on a plane")]
    Flat,
    /// Not closed; `--hull` takes its convex hull instead.
    #[error("not watertight ({detail}); pass --hull to use its convex hull")]
    NotWatertight {
        /// Where.
        detail: String,
    },
    /// Too large once scaled.
    #[error("{extent_m:.3} m across once scaled, larger than the table ({max_m:.3} m)")]
    TooLarge {
        /// The longest bounding-box edge.
        extent_m: f64,
        /// The limit.
        max_m: f64,
    },
    /// Too small once scaled.
    #[error(
        "{extent_m:.4} m across once scaled, smaller than {MIN_EXTENT_M} m (is the unit right? \
         --units mm, cm, in)"
    )]
    TooSmall {
        /// The longest bounding-box edge.
        extent_m: f64,
    },
    /// The scale is not a positive number.
    #[error("scale {0} is not a positive finite number")]
    BadScale(f64),
    /// Physics cannot split it into convex pieces.
    #[error(
        "physics cannot split it into convex pieces (V-HACD failed); pass --hull to use its convex hull"
    )]
    NoDecomposition,
    /// The checked shape was still refused.
    #[error("{0}")]
    Shape(String),
}

/// Reads, scales, checks and centres the mesh in `path`.
pub fn load(path: &Path, options: &MeshOptions) -> Result<LoadedMesh, MeshFileError> {
    let fail = |fault| MeshFileError {
        path: path.to_path_buf(),
        fault,
    };
    let format = MeshFormat::of(path).ok_or_else(|| fail(MeshFault::UnknownFormat))?;
    let bytes = read_capped(path).map_err(fail)?;
    parse(&bytes, format, options)
        .map(|(shape, file_vertices, file_triangles)| LoadedMesh {
            path: path.to_path_buf(),
            shape,
            file_triangles,
            file_vertices,
        })
        .map_err(fail)
}

/// The file's bytes, refusing one past [`MAX_FILE_BYTES`].
fn read_capped(path: &Path) -> Result<Vec<u8>, MeshFault> {
    use std::io::Read;
    let file = std::fs::File::open(path).map_err(|e| MeshFault::Read(e.to_string()))?;
    let mut bytes = Vec::new();
    file.take(MAX_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| MeshFault::Read(e.to_string()))?;
    if bytes.len() as u64 > MAX_FILE_BYTES {
        return Err(MeshFault::FileTooLarge {
            bytes: std::fs::metadata(path).map_or(bytes.len() as u64, |m| m.len()),
            max: MAX_FILE_BYTES,
        });
    }
    Ok(bytes)
}

/// The object in `bytes` of `format`, with the file's distinct vertices and triangles.
pub fn parse(
    bytes: &[u8],
    format: MeshFormat,
    options: &MeshOptions,
) -> Result<(ObjectShape, usize, usize), MeshFault> {
    let factor = options.units.metres() * options.scale;
    if !(factor.is_finite() && factor > 0.0) {
        return Err(MeshFault::BadScale(options.scale));
    }
    let (vertices, triangles) = match format {
        MeshFormat::Obj => read_obj(bytes)?,
        MeshFormat::Stl => read_stl(bytes)?,
        MeshFormat::Ply => read_ply(bytes)?,
    };
    if triangles.is_empty() {
        return Err(MeshFault::Empty);
    }
    if triangles.len() > MAX_MESH_TRIANGLES {
        return Err(MeshFault::TooManyTriangles {
            count: triangles.len(),
            max: MAX_MESH_TRIANGLES,
        });
    }
    if let Some(index) = vertices
        .iter()
        .position(|v| v.iter().any(|x| !x.is_finite()))
    {
        return Err(MeshFault::NonFinite { index });
    }
    let (vertices, triangles) = merge_duplicates(&vertices, &triangles);
    let vertices: Vec<[f64; 3]> = vertices.iter().map(|v| v.map(|x| x * factor)).collect();
    let (file_vertices, file_triangles) = (vertices.len(), triangles.len());
    check_extent(&vertices, options.max_extent_m)?;
    let points: Vec<Point3<f64>> = vertices.iter().map(|v| Point3::from(*v)).collect();
    let Some((hull_volume, hull_centre)) = hull_mass(&points).filter(|(v, _)| *v > 1e-12) else {
        return Err(MeshFault::Flat);
    };
    let shape = if options.hull {
        convex(&points, hull_centre)?
    } else {
        let (volume, triangles) = closed_outward(&vertices, triangles)?;
        if volume >= 0.999 * hull_volume {
            convex(&points, hull_centre)?
        } else {
            ObjectShape::centred_trimesh(vertices, triangles)
        }
    };
    shape
        .validate()
        .map_err(|e| MeshFault::Shape(e.to_string()))?;
    // Decomposed now (and cached for the run), so that a mesh physics cannot use is refused
    // here, naming the file.
    if !shape.is_convex() && cloud::shape::decomposition(&shape).is_none() {
        return Err(MeshFault::NoDecomposition);
    }
    Ok((shape, file_vertices, file_triangles))
}

/// The convex mesh of the hull of `points`, its centre of mass `centre` at the origin.
fn convex(points: &[Point3<f64>], centre: Point3<f64>) -> Result<ObjectShape, MeshFault> {
    let pts: Vec<parry3d::math::Vector> = points
        .iter()
        .map(|p| parry3d::math::Vector::new(p.x as f32, p.y as f32, p.z as f32))
        .collect();
    let (hull, _) = parry3d::transformation::try_convex_hull(&pts).map_err(|_| MeshFault::Flat)?;
    // The hull's own vertices, in f64 from the file's (parry's hull is in f32).
    let mut vertices: Vec<[f64; 3]> = hull
        .iter()
        .filter_map(|h| {
            points
                .iter()
                .min_by(|a, b| {
                    let d = |p: &Point3<f64>| {
                        (p.x as f32 - h.x).powi(2)
                            + (p.y as f32 - h.y).powi(2)
                            + (p.z as f32 - h.z).powi(2)
                    };
                    d(a).total_cmp(&d(b))
                })
                .map(|p| [p.x - centre.x, p.y - centre.y, p.z - centre.z])
        })
        .collect();
    vertices.dedup();
    if vertices.len() > MAX_MESH_VERTICES {
        return Err(MeshFault::Shape(format!(
            "its hull has {} vertices, more than the limit of {MAX_MESH_VERTICES}",
            vertices.len()
        )));
    }
    Ok(ObjectShape::ConvexMesh { vertices })
}

/// Refuses a mesh larger than the table or smaller than [`MIN_EXTENT_M`].
fn check_extent(vertices: &[[f64; 3]], max_m: f64) -> Result<(), MeshFault> {
    let extent_m = (0..3)
        .map(|k| {
            let (lo, hi) = vertices
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |a, v| {
                    (a.0.min(v[k]), a.1.max(v[k]))
                });
            hi - lo
        })
        .fold(0.0, f64::max);
    if extent_m > max_m {
        Err(MeshFault::TooLarge { extent_m, max_m })
    } else if extent_m < MIN_EXTENT_M {
        Err(MeshFault::TooSmall { extent_m })
    } else {
        Ok(())
    }
}

/// Checks that every edge borders exactly two triangles wound against each other, and turns
/// an inside-out mesh outward; its volume and triangles.
fn closed_outward(
    vertices: &[[f64; 3]],
    mut triangles: Vec<[u32; 3]>,
) -> Result<(f64, Vec<[u32; 3]>), MeshFault> {
    let mut edges: HashMap<(u32, u32), usize> = HashMap::with_capacity(3 * triangles.len());
    for (i, t) in triangles.iter().enumerate() {
        for k in 0..3 {
            let edge = (t[k], t[(k + 1) % 3]);
            if edges.insert(edge, i).is_some() {
                return Err(MeshFault::NotWatertight {
                    detail: format!(
                        "edge {}-{} is used twice the same way: faces overlap or are wound \
                         inconsistently",
                        edge.0, edge.1
                    ),
                });
            }
        }
    }
    if let Some((a, b)) = edges.keys().find(|(a, b)| !edges.contains_key(&(*b, *a))) {
        return Err(MeshFault::NotWatertight {
            detail: format!("edge {a}-{b} borders one face only"),
        });
    }
    let (mut volume, _) = mesh_volume_centroid(vertices, &triangles);
    if volume < 0.0 {
        for t in &mut triangles {
            t.swap(1, 2);
        }
        volume = -volume;
    }
    Ok((volume, triangles))
}

/// Drops triangles that repeat a vertex and merges vertices at the same position (formats that
/// store each face's corners apart, or split vertices by normal); the kept vertices in order.
fn merge_duplicates(
    vertices: &[[f64; 3]],
    triangles: &[[u32; 3]],
) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let mut index: HashMap<[u64; 3], u32> = HashMap::with_capacity(vertices.len());
    let mut kept = Vec::with_capacity(vertices.len());
    let remap: Vec<u32> = vertices
        .iter()
        .map(|v| {
            *index
                .entry(v.map(|x| (x + 0.0).to_bits()))
                .or_insert_with(|| {
                    kept.push(*v);
                    kept.len() as u32 - 1
                })
        })
        .collect();
    // Vertices no triangle uses are dropped too: they would widen the hull.
    let mut used = vec![false; kept.len()];
    let mut out = Vec::with_capacity(triangles.len());
    for t in triangles {
        let t = t.map(|k| remap[k as usize]);
        if t[0] != t[1] && t[1] != t[2] && t[0] != t[2] {
            t.iter().for_each(|&k| used[k as usize] = true);
            out.push(t);
        }
    }
    let mut renumber = vec![u32::MAX; kept.len()];
    let mut compact = Vec::with_capacity(kept.len());
    for (k, v) in kept.iter().enumerate() {
        if used[k] {
            renumber[k] = compact.len() as u32;
            compact.push(*v);
        }
    }
    let out = out
        .iter()
        .map(|t| t.map(|k| renumber[k as usize]))
        .collect();
    (compact, out)
}

/// Checks that every index of `faces` is below `count`.
fn check_indices(faces: &[[u32; 3]], count: usize) -> Result<(), MeshFault> {
    match faces.iter().flatten().find(|&&k| k as usize >= count) {
        Some(&k) => Err(MeshFault::BadIndex {
            index: k as usize,
            count,
        }),
        None => Ok(()),
    }
}

/// A parser's message on one line.
fn one_line(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

type RawMesh = (Vec<[f64; 3]>, Vec<[u32; 3]>);

fn read_obj(bytes: &[u8]) -> Result<RawMesh, MeshFault> {
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: false,
        ignore_points: true,
        ignore_lines: true,
    };
    let (models, _) = tobj::load_obj_buf(&mut Cursor::new(bytes), &options, |_| {
        // Materials do not matter here.
        Err(tobj::LoadError::OpenFileFailed)
    })
    .map_err(|e| MeshFault::Parse {
        format: "OBJ",
        detail: e.to_string(),
    })?;
    let (mut vertices, mut triangles) = (Vec::new(), Vec::new());
    for m in &models {
        let base = vertices.len();
        let mesh = &m.mesh;
        let count = mesh.positions.len() / 3;
        vertices.extend(
            mesh.positions
                .chunks_exact(3)
                .map(|p| [p[0] as f64, p[1] as f64, p[2] as f64]),
        );
        let faces: Vec<[u32; 3]> = mesh
            .indices
            .chunks_exact(3)
            .map(|t| [t[0], t[1], t[2]])
            .collect();
        check_indices(&faces, count)?;
        triangles.extend(faces.iter().map(|t| t.map(|k| k + base as u32)));
    }
    Ok((vertices, triangles))
}

fn read_stl(bytes: &[u8]) -> Result<RawMesh, MeshFault> {
    let mesh = stl_io::read_stl(&mut Cursor::new(bytes)).map_err(|e| MeshFault::Parse {
        format: "STL",
        detail: one_line(&e.to_string()),
    })?;
    let vertices: Vec<[f64; 3]> = mesh
        .vertices
        .iter()
        .map(|v| v.0.map(|x| x as f64))
        .collect();
    let mut triangles = Vec::with_capacity(mesh.faces.len());
    for f in &mesh.faces {
        if let Some(&k) = f.vertices.iter().find(|&&k| k >= vertices.len()) {
            return Err(MeshFault::BadIndex {
                index: k,
                count: vertices.len(),
            });
        }
        triangles.push(f.vertices.map(|k| k as u32));
    }
    Ok((vertices, triangles))
}

fn read_ply(bytes: &[u8]) -> Result<RawMesh, MeshFault> {
    use ply_rs_bw::ply::Property;
    let parser = ply_rs_bw::parser::Parser::<ply_rs_bw::ply::DefaultElement>::new();
    let ply = parser
        .read_ply(&mut Cursor::new(bytes))
        .map_err(|e| MeshFault::Parse {
            format: "PLY",
            detail: one_line(&e.to_string()),
        })?;
    let bad = |detail: String| MeshFault::Parse {
        format: "PLY",
        detail,
    };
    let scalar = |p: &Property| -> Option<f64> {
        Some(match p {
            Property::Float(x) => *x as f64,
            Property::Double(x) => *x,
            Property::Char(x) => *x as f64,
            Property::UChar(x) => *x as f64,
            Property::Short(x) => *x as f64,
            Property::UShort(x) => *x as f64,
            Property::Int(x) => *x as f64,
            Property::UInt(x) => *x as f64,
            _ => return None,
        })
    };
    let list = |p: &Property| -> Option<Vec<i64>> {
        Some(match p {
            Property::ListChar(v) => v.iter().map(|&x| x as i64).collect(),
            Property::ListUChar(v) => v.iter().map(|&x| x as i64).collect(),
            Property::ListShort(v) => v.iter().map(|&x| x as i64).collect(),
            Property::ListUShort(v) => v.iter().map(|&x| x as i64).collect(),
            Property::ListInt(v) => v.iter().map(|&x| x as i64).collect(),
            Property::ListUInt(v) => v.iter().map(|&x| x as i64).collect(),
            _ => return None,
        })
    };
    let empty = Vec::new();
    let vertex_elements = ply.payload.get("vertex").unwrap_or(&empty);
    let mut vertices = Vec::with_capacity(vertex_elements.len());
    for (i, v) in vertex_elements.iter().enumerate() {
        let mut xyz = [0.0; 3];
        for (k, name) in ["x", "y", "z"].iter().enumerate() {
            xyz[k] = v
                .get(*name)
                .and_then(scalar)
                .ok_or_else(|| bad(format!("vertex {i} has no numeric {name}")))?;
        }
        vertices.push(xyz);
    }
    let mut triangles = Vec::new();
    for (i, f) in ply.payload.get("face").unwrap_or(&empty).iter().enumerate() {
        let corners = f
            .get("vertex_indices")
            .or_else(|| f.get("vertex_index"))
            .and_then(list)
            .ok_or_else(|| bad(format!("face {i} has no vertex_indices list")))?;
        if let Some(&k) = corners
            .iter()
            .find(|&&k| k < 0 || k as usize >= vertices.len())
        {
            return Err(MeshFault::BadIndex {
                index: k.max(0) as usize,
                count: vertices.len(),
            });
        }
        // A polygon becomes a fan of triangles.
        for k in 1..corners.len().saturating_sub(1) {
            triangles.push([corners[0] as u32, corners[k] as u32, corners[k + 1] as u32]);
            if triangles.len() > MAX_MESH_TRIANGLES {
                return Err(MeshFault::TooManyTriangles {
                    count: triangles.len(),
                    max: MAX_MESH_TRIANGLES,
                });
            }
        }
    }
    Ok((vertices, triangles))
}

#[cfg(test)]
mod tests;
