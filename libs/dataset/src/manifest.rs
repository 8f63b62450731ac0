//! `manifest.json`: what a dataset holds and how it was made. `rpo datagen` writes the whole
//! story (config, arguments, rejection counts); readers check the few fields they rely on.

use std::path::{Path, PathBuf};

use serde::Deserialize;
use shared_types::messages::SkillKind;
use thiserror::Error;

use crate::dataset::MANIFEST_FILE;

/// The format tag of datasets this library reads and writes.
pub const FORMAT: &str = "rpo-datagen/1";

/// Why a manifest could not be used.
#[derive(Debug, Error)]
pub enum ManifestError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The manifest's path.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The file is not the JSON a manifest is.
    #[error("{path}: not a dataset manifest: {source}")]
    Json {
        /// The manifest's path.
        path: PathBuf,
        /// The cause.
        #[source]
        source: serde_json::Error,
    },
    /// The manifest is of another format version.
    #[error("{path}: format {found:?}, this build reads {FORMAT:?} (regenerate the dataset)")]
    Format {
        /// The manifest's path.
        path: PathBuf,
        /// The format it names.
        found: String,
    },
    /// The manifest names an unknown skill.
    #[error("{path}: unknown skill {skill:?}")]
    Skill {
        /// The manifest's path.
        path: PathBuf,
        /// The skill it names.
        skill: String,
    },
}

#[derive(Deserialize)]
struct Raw {
    format: String,
    skill: String,
    split: String,
    seed: u64,
}

/// The fields of a manifest a reader relies on, and a hash of the whole file.
#[derive(Debug, Clone, PartialEq)]
pub struct Manifest {
    /// The skill of every record.
    pub skill: SkillKind,
    /// The split of object sizes the records were drawn from (`train`, `test`, `all`).
    pub split: String,
    /// The generation seed.
    pub seed: u64,
    /// FNV-1a (64 bit) of the manifest's bytes, as 16 hex digits: names the dataset in what is
    /// made from it.
    pub hash: String,
}

impl Manifest {
    /// Reads `dir/manifest.json` and checks its format version and skill.
    pub fn read(dir: &Path) -> Result<Manifest, ManifestError> {
        let path = dir.join(MANIFEST_FILE);
        let bytes = std::fs::read(&path).map_err(|source| ManifestError::Io {
            path: path.clone(),
            source,
        })?;
        let raw: Raw = serde_json::from_slice(&bytes).map_err(|source| ManifestError::Json {
            path: path.clone(),
            source,
        })?;
        if raw.format != FORMAT {
            return Err(ManifestError::Format {
                path,
                found: raw.format,
            });
        }
        let skill = SkillKind::from_name(&raw.skill).ok_or_else(|| ManifestError::Skill {
            path: path.clone(),
            skill: raw.skill.clone(),
        })?;
        Ok(Manifest {
            skill,
            split: raw.split,
            seed: raw.seed,
            hash: format!("{:016x}", fnv1a(&bytes)),
        })
    }
}

/// FNV-1a, 64 bit.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir_with(tag: &str, text: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("rpo_manifest_{tag}_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join(MANIFEST_FILE), text).unwrap();
        dir
    }

    #[test]
    fn a_manifest_is_read_and_hashed() {
        let text = r#"{"format":"rpo-datagen/1","skill":"grasp","split":"train","seed":3,"x":1}"#;
        let dir = dir_with("ok", text);
        let m = Manifest::read(&dir).unwrap();
        assert_eq!(
            (m.skill, m.split.as_str(), m.seed),
            (SkillKind::Grasp, "train", 3)
        );
        assert_eq!(m.hash, format!("{:016x}", fnv1a(text.as_bytes())));
        assert_eq!(fnv1a(b""), 0xcbf2_9ce4_8422_2325);
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn another_format_a_bad_skill_or_no_file_is_refused_with_the_path() {
        let other = dir_with(
            "fmt",
            r#"{"format":"rpo-datagen/0","skill":"grasp","split":"train","seed":3}"#,
        );
        let e = Manifest::read(&other).unwrap_err().to_string();
        assert!(
            e.contains("rpo-datagen/0") && e.contains("manifest.json"),
            "{e}"
        );
        let skill = dir_with(
            "skill",
            r#"{"format":"rpo-datagen/1","skill":"fly","split":"train","seed":3}"#,
        );
        assert!(matches!(
            Manifest::read(&skill),
            Err(ManifestError::Skill { .. })
        ));
        let junk = dir_with("junk", "not json");
        assert!(matches!(
            Manifest::read(&junk),
            Err(ManifestError::Json { .. })
        ));
        let missing = std::env::temp_dir().join("rpo_manifest_none_here");
        assert!(matches!(
            Manifest::read(&missing),
            Err(ManifestError::Io { .. })
        ));
        for d in [other, skill, junk] {
            std::fs::remove_dir_all(d).unwrap();
        }
    }
}
