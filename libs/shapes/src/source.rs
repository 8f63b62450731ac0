//! Where a run's objects come from: generated families, or the user's own mesh.

use rand::Rng;
use shared_types::ObjectShape;

use crate::Family;
use dataset::split::Split;

/// The objects of a run.
#[derive(Debug, Clone, PartialEq)]
pub enum ObjectSource {
    /// Draws of these families (each object of one of them, uniformly or in turn).
    Families(Vec<Family>),
    /// One object, every time: a mesh from the user's file. It belongs to every split.
    Mesh {
        /// What it is called in reports (`mesh:<file name>`).
        name: String,
        /// The object.
        shape: ObjectShape,
    },
}

/// Draws of a family tried for an object of the wanted split (about one in five is a test
/// object).
pub const SPLIT_DRAWS: usize = 1000;

impl ObjectSource {
    /// Cuboids only: the paper's objects, drawn from the configured sizes as they always were.
    pub fn is_cuboids(&self) -> bool {
        matches!(self, ObjectSource::Families(f) if f == &[Family::Cuboid])
    }

    /// Whether it has objects of `split`: a source of held-out families alone has no training
    /// objects.
    pub fn has(&self, split: Split) -> bool {
        match self {
            ObjectSource::Families(f) => {
                !f.is_empty() && (split != Split::Train || f.iter().any(|f| !f.held_out()))
            }
            ObjectSource::Mesh { .. } => true,
        }
    }

    /// The names in reports, comma-separated.
    pub fn describe(&self) -> String {
        match self {
            ObjectSource::Families(f) => f.iter().map(|f| f.name()).collect::<Vec<_>>().join(","),
            ObjectSource::Mesh { name, .. } => name.clone(),
        }
    }

    /// An object of `split` from the family at `index` (modulo the count) or the mesh, with the
    /// name of its family; `None` when no draw of the family falls in the split.
    pub fn draw_from<R: Rng + ?Sized>(
        &self,
        index: usize,
        split: Split,
        rng: &mut R,
    ) -> Option<(&'static str, ObjectShape)> {
        match self {
            ObjectSource::Families(families) => {
                let family = *families.get(index % families.len().max(1))?;
                (0..SPLIT_DRAWS)
                    .map(|_| family.draw(rng))
                    .find(|o| crate::split_of(o) == split)
                    .map(|o| (family.name(), o.shape))
            }
            ObjectSource::Mesh { shape, .. } => Some(("mesh", shape.clone())),
        }
    }

    /// How many families it draws from (1 for a mesh).
    pub fn len(&self) -> usize {
        match self {
            ObjectSource::Families(f) => f.len(),
            ObjectSource::Mesh { .. } => 1,
        }
    }

    /// Whether it has no family at all.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}
