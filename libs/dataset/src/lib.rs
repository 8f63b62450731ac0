//! The dataset of successful skill executions (`docs/architecture.md` §7): one
//! [`Record`] per execution, stored as numpy-readable `data.npz` with a `manifest.json` beside
//! it, and the rule that splits object sizes into train and test ([`split`]). Depends on
//! `shared_types` only, so a training tool reads data without the world, the camera or the
//! planner.
//!
//! ```no_run
//! let data = dataset::Dataset::load(std::path::Path::new("data/grasp")).unwrap();
//! let manifest = dataset::Manifest::read(std::path::Path::new("data/grasp")).unwrap();
//! println!("{} {} records", manifest.skill, data.records.len());
//! ```
#![warn(missing_docs)]

mod dataset;
mod manifest;
pub mod npy;
pub mod record;
pub mod split;

pub use dataset::{DATA_FILE, Dataset, DatasetError, MANIFEST_FILE};
pub use manifest::{FORMAT, Manifest, ManifestError};
pub use record::Record;
pub use split::Split;

#[cfg(test)]
mod tests;
