//! Object arguments shared by the subcommands: one shape (`--shape cuboid --dims X Y Z`, ...,
//! or `--mesh FILE`), or the objects of a run (`--shapes FAMILY,...` or `--mesh FILE`).

use std::path::PathBuf;

use crate::mesh_file::{self, MeshOptions, Units};
use crate::{Family, ObjectSource};
use shared_types::config::Config;
use shared_types::{InputError, ObjectShape};

/// `--mesh FILE` and how to read it.
#[derive(Debug, Clone, clap::Args)]
pub struct MeshArgs {
    /// The object from a mesh file of your own: OBJ, STL (ASCII or binary) or PLY. It must be
    /// closed (watertight) unless --hull is given; it is centred on its centre of mass.
    #[arg(long, value_name = "FILE")]
    pub mesh: Option<PathBuf>,
    /// The mesh file's length unit: m, cm, mm or in.
    #[arg(long, default_value = "m", value_parser = Units::parse)]
    pub units: Units,
    /// A scale applied to the mesh after its unit.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub scale: f64,
    /// Use the convex hull of the mesh's vertices (for a mesh that is not closed).
    #[arg(long)]
    pub hull: bool,
}

impl MeshArgs {
    /// The loaded mesh, if one is given; an input error naming the file and the fault if it is
    /// refused.
    pub fn load(&self, config: &Config) -> Result<Option<mesh_file::LoadedMesh>, InputError> {
        let Some(path) = &self.mesh else {
            return Ok(None);
        };
        let [w, d] = config.table.size_xy_m;
        let options = MeshOptions {
            units: self.units,
            scale: self.scale,
            hull: self.hull,
            max_extent_m: w.min(d),
        };
        mesh_file::load(path, &options)
            .map(Some)
            .map_err(|e| InputError::new(e.to_string()))
    }
}

/// `--shapes FAMILY,...` or `--mesh FILE`: the objects of a run.
#[derive(Debug, Clone, clap::Args)]
pub struct ObjectArgs {
    /// Object families, comma-separated (`rpo scene families` lists them; `all` for every one)
    /// [default: cuboids].
    #[arg(long)]
    pub shapes: Option<String>,
    /// The user's own mesh instead of families.
    #[command(flatten)]
    pub mesh: MeshArgs,
}

/// Written next to a run's results as the objects it took: the families (cuboids by default),
/// or the mesh file and how it was read.
impl serde::Serialize for ObjectArgs {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(None)?;
        match &self.mesh.mesh {
            None => m.serialize_entry("shapes", self.shapes.as_deref().unwrap_or("cuboids"))?,
            Some(path) => {
                m.serialize_entry("mesh", &path.display().to_string())?;
                m.serialize_entry("units", self.mesh.units.name())?;
                m.serialize_entry("scale", &self.mesh.scale)?;
                m.serialize_entry("hull", &self.mesh.hull)?;
            }
        }
        m.end()
    }
}

impl ObjectArgs {
    /// Cuboids: the paper's objects.
    pub fn cuboids() -> ObjectArgs {
        ObjectArgs {
            shapes: None,
            mesh: MeshArgs {
                mesh: None,
                units: Units::M,
                scale: 1.0,
                hull: false,
            },
        }
    }

    /// Whether the run takes the default objects (cuboids).
    pub fn is_default(&self) -> bool {
        self.shapes.is_none() && self.mesh.mesh.is_none()
    }

    /// Where the objects come from, or why the arguments are refused.
    pub fn source(&self, config: &Config) -> Result<ObjectSource, InputError> {
        if self.mesh.mesh.is_some() && self.shapes.is_some() {
            return Err(InputError::new(
                "--mesh and --shapes: give one (a mesh file is one object, families draw many)",
            ));
        }
        if let Some(mesh) = self.mesh.load(config)? {
            let file = mesh.path.file_name().map_or_else(
                || mesh.path.display().to_string(),
                |f| f.to_string_lossy().into(),
            );
            return Ok(ObjectSource::Mesh {
                name: format!("mesh:{file}"),
                shape: mesh.shape,
            });
        }
        let list = self.shapes.as_deref().unwrap_or("cuboids");
        Family::parse_list(list)
            .map(ObjectSource::Families)
            .map_err(|e| InputError::new(format!("--shapes: {e}")))
    }
}

/// The kinds of object shape on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ShapeKind {
    /// A box of `--dims X Y Z`.
    Cuboid,
    /// A cylinder along its z axis: needs `--radius R --height H`.
    Cylinder,
}

/// `--shape` and its size arguments, or `--mesh FILE`.
#[derive(Debug, Clone, clap::Args)]
pub struct ShapeArgs {
    /// Object shape [default: cuboid].
    #[arg(long, value_enum)]
    pub shape: Option<ShapeKind>,
    /// Cuboid full extents along its x, y, z axes (m).
    #[arg(long, num_args = 3, value_names = ["X", "Y", "Z"], allow_negative_numbers = true,
          default_values_t = [0.1, 0.06, 0.05])]
    pub dims: Vec<f64>,
    /// Cylinder radius (m).
    #[arg(long, allow_negative_numbers = true)]
    pub radius: Option<f64>,
    /// Cylinder height (m).
    #[arg(long, allow_negative_numbers = true)]
    pub height: Option<f64>,
    /// The user's own mesh instead of `--shape`.
    #[command(flatten)]
    pub mesh: MeshArgs,
}

impl ShapeArgs {
    /// The validated shape, or why not.
    pub fn to_shape(&self, config: &Config) -> Result<ObjectShape, InputError> {
        let need = |what: &str| InputError::new(what);
        if self.mesh.mesh.is_some() && self.shape.is_some() {
            return Err(need("--mesh and --shape: give one"));
        }
        if let Some(mesh) = self.mesh.load(config)? {
            return Ok(mesh.shape);
        }
        let shape = match self.shape.unwrap_or(ShapeKind::Cuboid) {
            ShapeKind::Cuboid => {
                let [x, y, z] = self.dims[..] else {
                    return Err(need("--dims needs three values X Y Z"));
                };
                ObjectShape::Cuboid { dims: [x, y, z] }
            }
            ShapeKind::Cylinder => ObjectShape::Cylinder {
                radius: self
                    .radius
                    .ok_or_else(|| need("--shape cylinder needs --radius R"))?,
                height: self
                    .height
                    .ok_or_else(|| need("--shape cylinder needs --height H"))?,
            },
        };
        shape
            .validate()
            .map_err(|e| InputError::new(e.to_string()))?;
        Ok(shape)
    }
}
