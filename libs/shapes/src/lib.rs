//! Object families for a general-purpose world: cuboids and cylinders as before, and prisms,
//! frusta, pyramids, ellipsoids, capsules and random convex hulls, L- and T-shaped slabs, bottles
//! and mugs (the last four not convex), each drawn from a seed with stated parameter ranges,
//! centred on its centre of mass, with its symmetry.
//!
//! - [`Family`]: the families, their names (`--shapes cuboids,prisms`), ranges and draws.
//! - [`Symmetry`]: the rotations that map a shape onto itself; goals are met modulo them.
//! - [`cli`]: the command-line form (`--shapes`, `--mesh FILE`, `--shape`).
//! - [`split_of`]: which split an object belongs to. Held-out families ([`Family::held_out`])
//!   are test objects only; the others split by size with the dataset's rule.
#![warn(missing_docs)]

pub mod cli;
pub mod family;
pub mod mass;
pub mod mesh_file;
pub mod meshes;
pub mod source;

pub use family::{Family, FamilyError, Generated};
pub use shared_types::symmetry::Symmetry;
pub use source::ObjectSource;

use dataset::split::Split;
use shared_types::ObjectShape;

/// Full extents (m) of a shape's bounding box in its own frame.
pub fn extents(shape: &ObjectShape) -> [f64; 3] {
    let points = shape.hull_vertices();
    std::array::from_fn(|k| {
        let (lo, hi) = points
            .iter()
            .map(|p| p[k])
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            });
        hi - lo
    })
}

/// The split of a drawn object: a held-out family is all test; the others split by the sizes of
/// their bounding boxes, with the rule cuboids have always used (`dataset::split`).
pub fn split_of(object: &Generated) -> Split {
    if object.family.held_out() {
        Split::Test
    } else {
        dataset::split::split_of(&extents(&object.shape))
    }
}

#[cfg(test)]
mod tests;
