//! Training data: `rpo datagen` datasets read through the `dataset` library, checked against the
//! skill, turned into model records and split by object size into training and validation.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use dataset::split::{is_validation_size, size_key};
use dataset::{Dataset, Manifest, Record};
use model::Sample;
use serde::Serialize;
use shared_types::Pose7;
use shared_types::messages::SkillKind;
use thiserror::Error;

/// Why a dataset cannot be trained on; every variant names the directory.
#[derive(Debug, Error)]
pub enum DataError {
    /// The manifest is missing, unreadable, of another format version or names no known skill.
    #[error("--data {}: {source}", dir.display())]
    Manifest {
        /// The dataset directory.
        dir: PathBuf,
        /// The cause.
        #[source]
        source: dataset::ManifestError,
    },
    /// The arrays are missing, truncated or invalid.
    #[error("--data {}: {source}", dir.display())]
    Records {
        /// The dataset directory.
        dir: PathBuf,
        /// The cause.
        #[source]
        source: dataset::DatasetError,
    },
    /// The dataset holds another skill's records.
    #[error("--data {}: a {found} dataset, training {expected}", dir.display())]
    Skill {
        /// The dataset directory.
        dir: PathBuf,
        /// The skill the dataset holds.
        found: &'static str,
        /// The skill being trained.
        expected: &'static str,
    },
    /// The dataset holds no record.
    #[error("--data {}: the dataset holds no record", dir.display())]
    Empty {
        /// The dataset directory.
        dir: PathBuf,
    },
    /// Two datasets disagree in their cloud size.
    #[error("--data {}: clouds of {found} points, the other data has {expected}", dir.display())]
    PointCount {
        /// The dataset directory.
        dir: PathBuf,
        /// Its points per cloud.
        found: usize,
        /// The first dataset's.
        expected: usize,
    },
    /// Nothing is left to train on after the validation sizes were held out.
    #[error(
        "--data {}: all {records} records are of validation sizes; nothing is left to train on",
        dir.display()
    )]
    NothingToTrain {
        /// The dataset directory.
        dir: PathBuf,
        /// Records in it.
        records: usize,
    },
}

/// One dataset directory, checked: its manifest and records.
#[derive(Debug, Clone)]
pub struct Source {
    /// The directory.
    pub dir: PathBuf,
    /// Its manifest's checked fields and hash.
    pub manifest: Manifest,
    /// Its records.
    pub records: Vec<Record>,
}

impl Source {
    /// Reads `dir` and checks that it holds records of `skill`.
    pub fn read(dir: &Path, skill: SkillKind) -> Result<Source, DataError> {
        let manifest = Manifest::read(dir).map_err(|source| DataError::Manifest {
            dir: dir.to_owned(),
            source,
        })?;
        if manifest.skill != skill {
            return Err(DataError::Skill {
                dir: dir.to_owned(),
                found: manifest.skill.name(),
                expected: skill.name(),
            });
        }
        let records = Dataset::load(dir)
            .map_err(|source| DataError::Records {
                dir: dir.to_owned(),
                source,
            })?
            .records;
        if records.is_empty() {
            return Err(DataError::Empty {
                dir: dir.to_owned(),
            });
        }
        if let Some(r) = records.iter().find(|r| r.skill != skill) {
            return Err(DataError::Skill {
                dir: dir.to_owned(),
                found: r.skill.name(),
                expected: skill.name(),
            });
        }
        Ok(Source {
            dir: dir.to_owned(),
            manifest,
            records,
        })
    }

    /// Points per cloud.
    pub fn points(&self) -> usize {
        self.records.first().map_or(0, |r| r.points.len())
    }
}

/// How the records were split.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct SplitCounts {
    /// Training records.
    pub train_records: usize,
    /// Validation records.
    pub validation_records: usize,
    /// Distinct object sizes trained on.
    pub train_sizes: usize,
    /// Distinct object sizes validated on.
    pub validation_sizes: usize,
    /// Records of the training data dropped because their size is a validation size of a
    /// separate `--validation` dataset.
    pub dropped_records: usize,
    /// The rule, in words.
    pub rule: String,
}

/// Training and validation records, disjoint in object size.
#[derive(Debug, Clone, Default)]
pub struct SplitData {
    /// Records trained on.
    pub train: Vec<Sample>,
    /// Records validated on.
    pub validation: Vec<Sample>,
    /// What went where.
    pub counts: SplitCounts,
}

/// Splits `data` by object size: with `validation`, that dataset validates and the training
/// records of its sizes are dropped; without, the sizes of [`is_validation_size`] validate.
pub fn split(data: &Source, validation: Option<&Source>) -> Result<SplitData, DataError> {
    let mut out = SplitData::default();
    let mut train_sizes = BTreeSet::new();
    let mut validation_sizes = BTreeSet::new();
    match validation {
        Some(v) => {
            if v.points() != data.points() {
                return Err(DataError::PointCount {
                    dir: v.dir.clone(),
                    found: v.points(),
                    expected: data.points(),
                });
            }
            for r in &v.records {
                validation_sizes.insert(size_key(&r.dims));
                out.validation.push(sample_of(r));
            }
            for r in &data.records {
                if validation_sizes.contains(&size_key(&r.dims)) {
                    out.counts.dropped_records += 1;
                } else {
                    train_sizes.insert(size_key(&r.dims));
                    out.train.push(sample_of(r));
                }
            }
            out.counts.rule = format!(
                "validation: the records of {}; training: the other sizes",
                v.dir.display()
            );
        }
        None => {
            for r in &data.records {
                if is_validation_size(&r.dims) {
                    validation_sizes.insert(size_key(&r.dims));
                    out.validation.push(sample_of(r));
                } else {
                    train_sizes.insert(size_key(&r.dims));
                    out.train.push(sample_of(r));
                }
            }
            out.counts.rule = "validation: object sizes of dataset::split::is_validation_size \
                               (every test size and a fixed fifth of the train sizes)"
                .into();
        }
    }
    if out.train.is_empty() {
        return Err(DataError::NothingToTrain {
            dir: data.dir.clone(),
            records: data.records.len(),
        });
    }
    out.counts.train_records = out.train.len();
    out.counts.validation_records = out.validation.len();
    out.counts.train_sizes = train_sizes.len();
    out.counts.validation_sizes = validation_sizes.len();
    Ok(out)
}

/// A pose as the model's seven f32s.
fn pose7(p: &Pose7) -> model::Pose7 {
    <[f64; 7]>::from(*p).map(|v| v as f32)
}

/// A record as the model sees it (an unused palm is all zeros).
pub fn sample_of(r: &Record) -> Sample {
    Sample {
        points: r.points.iter().map(|&p| <[f32; 3]>::from(p)).collect(),
        mask: r.mask.clone(),
        palm_right: r.palm_right.as_ref().map_or([0.0; 7], pose7),
        palm_left: r.palm_left.as_ref().map_or([0.0; 7], pose7),
        transform: pose7(&r.transform),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::messages::Point3f;

    fn record(dims: [f64; 3], skill: SkillKind) -> Record {
        Record {
            skill,
            points: vec![Point3f::new(0.4, 0.0, 0.02); 4],
            full_points: vec![Point3f::new(0.4, 0.0, 0.02); 4],
            mask: vec![true, false, false, true],
            palm_right: Some(Pose7 {
                pos: [0.4, -0.03, 0.02],
                quat_xyzw: [0.0, 0.0, 0.0, 1.0],
            }),
            palm_left: None,
            transform: Pose7::IDENTITY,
            dims,
            start_pose: Pose7::IDENTITY,
            start_id: 0,
        }
    }

    fn source(records: Vec<Record>) -> Source {
        Source {
            dir: PathBuf::from("d"),
            manifest: Manifest {
                skill: SkillKind::PullRight,
                split: "train".into(),
                seed: 0,
                hash: "0".into(),
            },
            records,
        }
    }

    #[test]
    fn records_of_one_size_land_on_one_side_and_validation_sizes_are_never_trained_on() {
        let sizes: Vec<[f64; 3]> = (6..30).map(|k| [0.005 * k as f64, 0.05, 0.08]).collect();
        let mut records = Vec::new();
        for d in &sizes {
            for _ in 0..3 {
                records.push(record(*d, SkillKind::PullRight));
            }
        }
        let data = source(records);
        let s = split(&data, None).unwrap();
        let held = sizes.iter().filter(|d| is_validation_size(d)).count();
        assert!(held > 0 && held < sizes.len());
        assert_eq!(s.counts.validation_records, 3 * held);
        assert_eq!(s.counts.validation_sizes, held);
        assert_eq!(s.counts.train_sizes, sizes.len() - held);
        assert_eq!(s.train.len() + s.validation.len(), data.records.len());
        // A separate validation dataset: its sizes are dropped from training.
        let v = source(vec![record(sizes[0], SkillKind::PullRight)]);
        let s = split(&data, Some(&v)).unwrap();
        assert_eq!((s.validation.len(), s.counts.dropped_records), (1, 3));
    }

    #[test]
    fn a_record_becomes_a_sample_with_zeros_for_the_unused_palm() {
        let s = sample_of(&record([0.05; 3], SkillKind::PullRight));
        assert_eq!(s.palm_left, [0.0; 7]);
        assert_eq!(s.palm_right[1], -0.03);
        assert_eq!(s.transform, [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
        assert_eq!(s.mask, vec![true, false, false, true]);
        s.validate(4).unwrap();
    }

    #[test]
    fn only_validation_sizes_leave_nothing_to_train_on() {
        let size = (6..60)
            .map(|k| [0.005 * k as f64, 0.05, 0.08])
            .find(is_validation_size)
            .unwrap();
        let data = source(vec![record(size, SkillKind::PullRight)]);
        let e = split(&data, None).unwrap_err().to_string();
        assert!(e.contains("nothing is left to train on"), "{e}");
    }
}
