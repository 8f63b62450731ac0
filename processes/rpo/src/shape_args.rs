//! Object shape arguments shared by the subcommands (`--shape cuboid --dims X Y Z`, ...).

use shared_types::{InputError, ObjectShape};

/// The kinds of object shape on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ShapeKind {
    /// A box of `--dims X Y Z`.
    Cuboid,
    /// A cylinder along its z axis: needs `--radius R --height H`.
    Cylinder,
}

/// `--shape` and its size arguments.
#[derive(Debug, Clone, clap::Args)]
pub struct ShapeArgs {
    /// Object shape.
    #[arg(long, value_enum, default_value = "cuboid")]
    pub shape: ShapeKind,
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
}

impl ShapeArgs {
    /// The validated shape, or why not.
    pub fn to_shape(&self) -> Result<ObjectShape, InputError> {
        let need = |what: &str| InputError::new(what);
        let shape = match self.shape {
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
