//! A dataset on disk: `data.npz` (one array per field, records along the first axis) and
//! `manifest.json` beside it; written by `rpo datagen`, read back (and validated) by
//! [`Dataset::load`].
//!
//! Arrays of `data.npz` (N records, P = points per downsampled cloud, M = full points in all):
//!
//! | name | dtype | shape | content |
//! | --- | --- | --- | --- |
//! | `points` | f32 | [N, P, 3] | downsampled start cloud (world frame) |
//! | `full_points` | f32 | [M, 3] | all full clouds, record after record |
//! | `full_offsets` | i64 | [N + 1] | record i's full cloud is `full_points[off[i]:off[i+1]]` |
//! | `mask` | u8 | [N, P] | 1 where `z(T·p) < 0.01` |
//! | `palm_right`, `palm_left` | f64 | [N, 7] | palm contact pose `x y z qx qy qz qw`, zeros if unused |
//! | `transform` | f64 | [N, 7] | subgoal T `x y z qx qy qz qw` (object_end = T · object_start) |
//! | `skill` | i32 | [N] | `SkillKind` code (1 pull_right, 2 pull_left, 3 push_right, 4 push_left, 5 grasp) |
//! | `dims` | f64 | [N, 3] | cuboid edges along the object's axes (m) |
//! | `start_pose` | f64 | [N, 7] | settled object pose at the start |
//! | `start_id` | i64 | [N] | start-state index; records with the same one share their clouds |

use std::collections::BTreeMap;
use std::io::{Read, Seek};
use std::path::Path;

use shared_types::Pose7;
use shared_types::messages::{Point3f, SkillKind};
use thiserror::Error;

use crate::npy::{NpyArray, NpyError, read_npz_entries, read_npz_only, write_npz};
use crate::record::{Record, palm_from_7, palm_to_7};

/// The arrays file inside a dataset directory.
pub const DATA_FILE: &str = "data.npz";
/// The manifest inside a dataset directory.
pub const MANIFEST_FILE: &str = "manifest.json";

/// Why a dataset could not be read or written, or is not valid.
#[derive(Debug, Error)]
pub enum DatasetError {
    /// The arrays could not be read or written.
    #[error(transparent)]
    Npy(#[from] NpyError),
    /// The manifest could not be read or parsed.
    #[error("{what}: {detail}")]
    Manifest {
        /// What was being done.
        what: String,
        /// What went wrong.
        detail: String,
    },
    /// An array has the wrong shape.
    #[error("array {name}: shape {found:?}, expected {expected}")]
    Shape {
        /// The array.
        name: &'static str,
        /// Its shape.
        found: Vec<usize>,
        /// What was expected.
        expected: String,
    },
    /// A value is out of its range (non-finite, not a unit quaternion, unknown code...).
    #[error("record {record}: {name}: {detail}")]
    Invalid {
        /// The record index.
        record: usize,
        /// The array.
        name: &'static str,
        /// What is wrong.
        detail: String,
    },
    /// The records to write disagree in their cloud size.
    #[error("record {record} has {found} points, record 0 has {expected}")]
    Ragged {
        /// The record index.
        record: usize,
        /// Its point count.
        found: usize,
        /// The first record's.
        expected: usize,
    },
}

/// Records and the manifest they were written with.
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    /// The records, in generation order.
    pub records: Vec<Record>,
    /// The manifest (`None` when the directory has none).
    pub manifest: Option<serde_json::Value>,
}

fn shape_err(name: &'static str, a: &NpyArray, expected: String) -> DatasetError {
    DatasetError::Shape {
        name,
        found: a.shape.clone(),
        expected,
    }
}

impl Dataset {
    /// The arrays of `records` (see the module table), in file order.
    pub fn arrays(records: &[Record]) -> Result<Vec<(&'static str, NpyArray)>, DatasetError> {
        let n = records.len();
        let p = records.first().map_or(0, |r| r.points.len());
        for (i, r) in records.iter().enumerate() {
            for len in [r.points.len(), r.mask.len()] {
                if len != p {
                    return Err(DatasetError::Ragged {
                        record: i,
                        found: len,
                        expected: p,
                    });
                }
            }
        }
        let xyz = |pts: &[Point3f], out: &mut Vec<f32>| {
            for q in pts {
                out.extend_from_slice(&<[f32; 3]>::from(*q));
            }
        };
        let mut points = Vec::with_capacity(n * p * 3);
        let mut full = Vec::new();
        let mut offsets = Vec::with_capacity(n + 1);
        offsets.push(0i64);
        let mut mask = Vec::with_capacity(n * p);
        let (mut pr, mut pl, mut tr, mut sp) = (vec![], vec![], vec![], vec![]);
        let mut dims = Vec::with_capacity(n * 3);
        let mut skill = Vec::with_capacity(n);
        let mut start_id = Vec::with_capacity(n);
        for r in records {
            xyz(&r.points, &mut points);
            xyz(&r.full_points, &mut full);
            offsets.push((full.len() / 3) as i64);
            mask.extend(r.mask.iter().map(|m| *m as u8));
            pr.extend_from_slice(&palm_to_7(&r.palm_right));
            pl.extend_from_slice(&palm_to_7(&r.palm_left));
            tr.extend_from_slice(&<[f64; 7]>::from(r.transform));
            sp.extend_from_slice(&<[f64; 7]>::from(r.start_pose));
            dims.extend_from_slice(&r.dims);
            skill.push(r.skill as i32);
            start_id.push(r.start_id as i64);
        }
        let m = full.len() / 3;
        // Counts match their shapes by construction; a mismatch is reported, not written.
        fn array<T: super::npy::Element>(
            name: &'static str,
            shape: &[usize],
            values: &[T],
        ) -> Result<(&'static str, NpyArray), DatasetError> {
            NpyArray::new(shape, values)
                .map(|a| (name, a))
                .ok_or_else(|| DatasetError::Shape {
                    name,
                    found: vec![values.len()],
                    expected: format!("{shape:?}"),
                })
        }
        Ok(vec![
            array("points", &[n, p, 3], &points)?,
            array("full_points", &[m, 3], &full)?,
            array("full_offsets", &[n + 1], &offsets)?,
            array("mask", &[n, p], &mask)?,
            array("palm_right", &[n, 7], &pr)?,
            array("palm_left", &[n, 7], &pl)?,
            array("transform", &[n, 7], &tr)?,
            array("skill", &[n], &skill)?,
            array("dims", &[n, 3], &dims)?,
            array("start_pose", &[n, 7], &sp)?,
            array("start_id", &[n], &start_id)?,
        ])
    }

    /// Writes `records` as an `.npz` at `path`.
    pub fn write_npz(path: &Path, records: &[Record]) -> Result<(), DatasetError> {
        let arrays = Dataset::arrays(records)?;
        let refs: Vec<(&str, &NpyArray)> = arrays.iter().map(|(n, a)| (*n, a)).collect();
        write_npz(path, &refs)?;
        Ok(())
    }

    /// Writes `data.npz` and `manifest.json` (if any) into `dir`.
    pub fn save(&self, dir: &Path) -> Result<(), DatasetError> {
        Dataset::write_npz(&dir.join(DATA_FILE), &self.records)?;
        if let Some(m) = &self.manifest {
            let path = dir.join(MANIFEST_FILE);
            let text = serde_json::to_string_pretty(m).map_err(|e| DatasetError::Manifest {
                what: format!("encoding {}", path.display()),
                detail: e.to_string(),
            })?;
            std::fs::write(&path, text + "\n").map_err(|e| DatasetError::Manifest {
                what: format!("writing {}", path.display()),
                detail: e.to_string(),
            })?;
        }
        Ok(())
    }

    /// Reads `dir/data.npz` (and `dir/manifest.json` when present) and validates every record.
    pub fn load(dir: &Path) -> Result<Dataset, DatasetError> {
        let records = Dataset::load_npz(&dir.join(DATA_FILE))?;
        let path = dir.join(MANIFEST_FILE);
        let manifest = match std::fs::read_to_string(&path) {
            Ok(text) => Some(
                serde_json::from_str(&text).map_err(|e| DatasetError::Manifest {
                    what: format!("parsing {}", path.display()),
                    detail: e.to_string(),
                })?,
            ),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
            Err(e) => {
                return Err(DatasetError::Manifest {
                    what: format!("reading {}", path.display()),
                    detail: e.to_string(),
                });
            }
        };
        Ok(Dataset { records, manifest })
    }

    /// Reads and validates the records of one `.npz`.
    pub fn load_npz(path: &Path) -> Result<Vec<Record>, DatasetError> {
        Dataset::records_of(read_npz_only(path, Some(&NpzArrays::NAMES))?)
    }

    /// Reads and validates the records of an `.npz` from a reader (`what` names it in errors).
    pub fn read_npz_records<R: Read + Seek>(
        reader: R,
        what: &str,
    ) -> Result<Vec<Record>, DatasetError> {
        Dataset::records_of(read_npz_entries(reader, what, Some(&NpzArrays::NAMES))?)
    }

    /// The validated records of an `.npz`'s arrays.
    fn records_of(arrays: BTreeMap<String, NpyArray>) -> Result<Vec<Record>, DatasetError> {
        let arrays = NpzArrays::take(arrays)?;
        let (n, p, m) = arrays.shapes()?;
        let columns = NpzColumns::read(&arrays)?;
        if columns.offsets.first() != Some(&0) || columns.offsets.last() != Some(&(m as i64)) {
            return Err(DatasetError::Invalid {
                record: 0,
                name: "full_offsets",
                detail: format!("must run from 0 to {m}, got {:?}", columns.offsets),
            });
        }
        (0..n).map(|i| columns.record(i, p)).collect()
    }
}

/// The arrays of a `data.npz`, one per field (shapes not yet checked).
struct NpzArrays {
    points: NpyArray,
    full_points: NpyArray,
    full_offsets: NpyArray,
    mask: NpyArray,
    palm_right: NpyArray,
    palm_left: NpyArray,
    transform: NpyArray,
    skill: NpyArray,
    dims: NpyArray,
    start_pose: NpyArray,
    start_id: NpyArray,
}

impl NpzArrays {
    /// The arrays a dataset is read from (no other entry of an archive is read).
    const NAMES: [&'static str; 11] = [
        "points",
        "full_points",
        "full_offsets",
        "mask",
        "palm_right",
        "palm_left",
        "transform",
        "skill",
        "dims",
        "start_pose",
        "start_id",
    ];

    /// Takes every field's array out of `arrays`; the first missing one is the error.
    fn take(mut arrays: BTreeMap<String, NpyArray>) -> Result<NpzArrays, DatasetError> {
        let mut take = |name: &'static str| {
            arrays
                .remove(name)
                .ok_or_else(|| DatasetError::Npy(NpyError::Missing(name.into())))
        };
        Ok(NpzArrays {
            points: take("points")?,
            full_points: take("full_points")?,
            full_offsets: take("full_offsets")?,
            mask: take("mask")?,
            palm_right: take("palm_right")?,
            palm_left: take("palm_left")?,
            transform: take("transform")?,
            skill: take("skill")?,
            dims: take("dims")?,
            start_pose: take("start_pose")?,
            start_id: take("start_id")?,
        })
    }

    /// Checks the shapes agree: `(N, P, M)` (records, points per downsampled cloud, full
    /// points in all).
    fn shapes(&self) -> Result<(usize, usize, usize), DatasetError> {
        let points = &self.points;
        if points.shape.len() != 3 || points.shape[2] != 3 {
            return Err(shape_err("points", points, "[N, P, 3]".into()));
        }
        let (n, p) = (points.shape[0], points.shape[1]);
        let expect = |name: &'static str, a: &NpyArray, shape: &[usize]| {
            if a.shape != shape {
                Err(shape_err(name, a, format!("{shape:?}")))
            } else {
                Ok(())
            }
        };
        expect("mask", &self.mask, &[n, p])?;
        for (name, a) in [
            ("palm_right", &self.palm_right),
            ("palm_left", &self.palm_left),
            ("transform", &self.transform),
            ("start_pose", &self.start_pose),
        ] {
            expect(name, a, &[n, 7])?;
        }
        expect("skill", &self.skill, &[n])?;
        expect("dims", &self.dims, &[n, 3])?;
        expect("start_id", &self.start_id, &[n])?;
        expect("full_offsets", &self.full_offsets, &[n + 1])?;
        let full_points = &self.full_points;
        if full_points.shape.len() != 2 || full_points.shape[1] != 3 {
            return Err(shape_err("full_points", full_points, "[M, 3]".into()));
        }
        Ok((n, p, full_points.shape[0]))
    }
}

/// The values of a `data.npz`'s arrays, flat, each of its field's element type.
struct NpzColumns {
    points: Vec<f32>,
    full_points: Vec<f32>,
    offsets: Vec<i64>,
    mask: Vec<u8>,
    palm_right: Vec<f64>,
    palm_left: Vec<f64>,
    transform: Vec<f64>,
    skill: Vec<i32>,
    dims: Vec<f64>,
    start_pose: Vec<f64>,
    start_id: Vec<i64>,
}

impl NpzColumns {
    /// The values of `a`'s arrays; the first of the wrong element type is the error.
    fn read(a: &NpzArrays) -> Result<NpzColumns, DatasetError> {
        Ok(NpzColumns {
            points: a.points.values::<f32>("points")?,
            full_points: a.full_points.values::<f32>("full_points")?,
            offsets: a.full_offsets.values::<i64>("full_offsets")?,
            mask: a.mask.values::<u8>("mask")?,
            palm_right: a.palm_right.values::<f64>("palm_right")?,
            palm_left: a.palm_left.values::<f64>("palm_left")?,
            transform: a.transform.values::<f64>("transform")?,
            skill: a.skill.values::<i32>("skill")?,
            dims: a.dims.values::<f64>("dims")?,
            start_pose: a.start_pose.values::<f64>("start_pose")?,
            start_id: a.start_id.values::<i64>("start_id")?,
        })
    }

    /// Record `i` (of `p` points per downsampled cloud), validated.
    fn record(&self, i: usize, p: usize) -> Result<Record, DatasetError> {
        let (a, b) = (self.offsets[i], self.offsets[i + 1]);
        if a > b {
            return Err(invalid(i, "full_offsets", format!("decreases ({a} > {b})")));
        }
        let m = self.full_points.len() / 3;
        if a < 0 || b as u64 > m as u64 {
            return Err(invalid(
                i,
                "full_offsets",
                format!("{a}..{b} runs outside the {m} full points"),
            ));
        }
        let full = &self.full_points[a as usize * 3..b as usize * 3];
        let pts = &self.points[i * p * 3..(i + 1) * p * 3];
        for (name, v) in [("points", pts), ("full_points", full)] {
            if v.iter().any(|x| !x.is_finite()) {
                return Err(invalid(i, name, "non-finite coordinate".into()));
            }
        }
        let kind = SkillKind::from_code(self.skill[i] as u32)
            .filter(|_| self.skill[i] > 0)
            .ok_or_else(|| invalid(i, "skill", format!("unknown code {}", self.skill[i])))?;
        let mk = &self.mask[i * p..(i + 1) * p];
        if let Some(v) = mk.iter().find(|v| **v > 1) {
            return Err(invalid(i, "mask", format!("value {v} is not 0 or 1")));
        }
        let d = [self.dims[i * 3], self.dims[i * 3 + 1], self.dims[i * 3 + 2]];
        if d.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
            return Err(invalid(
                i,
                "dims",
                format!("{d:?} must be finite and positive"),
            ));
        }
        let t = valid_pose(i, "transform", &seven(&self.transform, i))?;
        let start = valid_pose(i, "start_pose", &seven(&self.start_pose, i))?;
        let (uses_r, uses_l) = Record::expected_palms(kind);
        let pr = valid_palm(i, kind, "palm_right", seven(&self.palm_right, i), uses_r)?;
        let pl = valid_palm(i, kind, "palm_left", seven(&self.palm_left, i), uses_l)?;
        if self.start_id[i] < 0 {
            return Err(invalid(
                i,
                "start_id",
                format!("{} is negative", self.start_id[i]),
            ));
        }
        Ok(Record {
            skill: kind,
            points: cloud(pts),
            full_points: cloud(full),
            mask: mk.iter().map(|v| *v == 1).collect(),
            palm_right: pr,
            palm_left: pl,
            transform: t,
            dims: d,
            start_pose: start,
            start_id: self.start_id[i] as u64,
        })
    }
}

/// Record `record`'s field `name` is invalid.
fn invalid(record: usize, name: &'static str, detail: String) -> DatasetError {
    DatasetError::Invalid {
        record,
        name,
        detail,
    }
}

/// Record `i`'s row of an `[N, 7]` array.
fn seven(v: &[f64], i: usize) -> [f64; 7] {
    let mut out = [0.0; 7];
    out.copy_from_slice(&v[i * 7..(i + 1) * 7]);
    out
}

/// A cloud from flat `x y z` coordinates.
fn cloud(v: &[f32]) -> Vec<Point3f> {
    v.chunks_exact(3)
        .map(|c| Point3f::new(c[0], c[1], c[2]))
        .collect()
}

/// Record `record`'s pose `name`, validated.
fn valid_pose(record: usize, name: &'static str, v: &[f64; 7]) -> Result<Pose7, DatasetError> {
    let pose = Pose7::from(*v);
    pose.validate(name)
        .map(|_| pose)
        .map_err(|e| invalid(record, name, e.to_string()))
}

/// Record `record`'s palm `name`: zeros exactly when the skill `kind` does not use it (`used`).
fn valid_palm(
    record: usize,
    kind: SkillKind,
    name: &'static str,
    v: [f64; 7],
    used: bool,
) -> Result<Option<Pose7>, DatasetError> {
    match palm_from_7(&v) {
        None if !used => Ok(None),
        None => Err(invalid(
            record,
            name,
            format!("{} needs this palm", kind.name()),
        )),
        Some(_) if !used => Err(invalid(
            record,
            name,
            format!("{} does not use this palm; expected zeros", kind.name()),
        )),
        Some(_) => valid_pose(record, name, &v).map(Some),
    }
}
