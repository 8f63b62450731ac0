//! The `.npy` parser and the dataset's `.npz` reader. Sizes come from headers (the zip's local
//! and central directory, the npy dict's shape): a hostile one must neither panic nor allocate
//! more than the bytes that back it. A dataset it accepts has one record per row, each valid.

use std::io::{Cursor, Write};

use arbitrary::{Result as GenResult, Unstructured};
use dataset::npy::{NpyArray, read_npz_from};
use dataset::{Dataset, Record};
use shared_types::Pose7;
use shared_types::messages::{Point3f, SkillKind};

use super::{CaseError, FuzzTarget, TargetSpec, ensure};
use crate::mutate::{mutate_bytes, mutate_text, number_text};

pub(super) const NPY_SPEC: TargetSpec = TargetSpec {
    name: "npy",
    about: "dataset::npy::NpyArray::from_bytes on mutated arrays and hostile header dicts",
    build: || Box::new(Npy::new()),
    test_cases: 4000,
};

pub(super) const NPZ_SPEC: TargetSpec = TargetSpec {
    name: "npz",
    about: "Dataset::read_npz_records on mutated datasets, zip size fields and npy shapes",
    build: || Box::new(Npz::new()),
    test_cases: 3000,
};

/// A small valid dataset: two records of 4 points, one of them with 3 full points.
fn records() -> Vec<Record> {
    let p = |i: usize| Point3f::new(0.4 + i as f32 * 1e-3, 0.01, i as f32 * 5e-4);
    let record = |k: u64, full: usize, skill: SkillKind| Record {
        skill,
        points: (0..4).map(p).collect(),
        full_points: (0..full).map(p).collect(),
        mask: vec![true, false, true, false],
        palm_right: Some(Pose7 {
            pos: [0.3, -0.1, 0.05],
            quat_xyzw: [0.0, 0.0, 0.6, 0.8],
        }),
        palm_left: None,
        transform: Pose7::IDENTITY,
        dims: [0.05, 0.06, 0.07],
        start_pose: Pose7::IDENTITY,
        start_id: k,
    };
    vec![
        record(0, 3, SkillKind::PullRight),
        record(1, 0, SkillKind::PushRight),
    ]
}

/// The bytes of `records` as a `data.npz`.
fn npz_bytes(records: &[Record]) -> Vec<u8> {
    let dir = std::env::temp_dir().join(format!("rpo-fuzz-npz-{}", std::process::id()));
    let path = dir.join("data.npz");
    let bytes = std::fs::create_dir_all(&dir)
        .ok()
        .and_then(|_| Dataset::write_npz(&path, records).ok())
        .and_then(|_| std::fs::read(&path).ok())
        .unwrap_or_default();
    let _ = std::fs::remove_dir_all(&dir);
    bytes
}

/// An npy header dict with arbitrary dtype, order and shape text.
fn hostile_npy(u: &mut Unstructured<'_>) -> GenResult<Vec<u8>> {
    let descr = u.choose(&["<f4", "<f8", "<i4", "<i8", "|u1", ">f4", "<c16", "", "'"])?;
    let dims = u.int_in_range(0..=4u8)?;
    let mut shape = Vec::new();
    for _ in 0..dims {
        shape.push(if u.ratio(1, 2)? {
            number_text(u)?
        } else {
            u.int_in_range(0..=8u32)?.to_string()
        });
    }
    let mut dict = format!(
        "{{'descr': '{descr}', 'fortran_order': {}, 'shape': ({}), }}",
        u.choose(&["False", "True", "0", ""])?,
        shape.join(", ")
    );
    if u.ratio(1, 4)? {
        dict = mutate_text(u, &dict)?;
    }
    dict.push('\n');
    let version = *u.choose(&[1u8, 2, 3, 0, 4])?;
    let mut out = b"\x93NUMPY".to_vec();
    out.push(version);
    out.push(0);
    let len = if u.ratio(7, 8)? {
        dict.len() as u32
    } else {
        u.arbitrary()?
    };
    if version == 1 {
        out.extend_from_slice(&(len as u16).to_le_bytes());
    } else {
        out.extend_from_slice(&len.to_le_bytes());
    }
    out.extend_from_slice(dict.as_bytes());
    let data_len = u.int_in_range(0..=256usize)?;
    out.extend(std::iter::repeat_n(0u8, data_len));
    Ok(out)
}

/// An uncompressed zip of `(name, bytes)` entries.
fn zip_of(entries: &[(String, Vec<u8>)]) -> Vec<u8> {
    let mut zip = zip::ZipWriter::new(Cursor::new(Vec::new()));
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Stored)
        .last_modified_time(zip::DateTime::default());
    for (name, bytes) in entries {
        if zip.start_file(name.as_str(), options).is_err() || zip.write_all(bytes).is_err() {
            return Vec::new();
        }
    }
    zip.finish().map(Cursor::into_inner).unwrap_or_default()
}

/// A one-entry stored zip whose local and central headers agree on a size `claimed` the data
/// does not have (with `zip64`, the sizes sit in the zip64 extra field, so they may pass 4 GiB).
pub fn zip_claiming(name: &str, data: &[u8], claimed: u64, zip64: bool) -> Vec<u8> {
    let (size32, extra) = if zip64 {
        let mut extra = Vec::with_capacity(20);
        extra.extend_from_slice(&1u16.to_le_bytes());
        extra.extend_from_slice(&16u16.to_le_bytes());
        extra.extend_from_slice(&claimed.to_le_bytes());
        extra.extend_from_slice(&claimed.to_le_bytes());
        (u32::MAX, extra)
    } else {
        (claimed.min(u64::from(u32::MAX)) as u32, Vec::new())
    };
    let version: u16 = if zip64 { 45 } else { 20 };
    let crc = crc32(data);
    let mut out = Vec::new();
    // Local file header.
    out.extend_from_slice(&0x0403_4b50u32.to_le_bytes());
    out.extend_from_slice(&version.to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes()); // flags
    out.extend_from_slice(&0u16.to_le_bytes()); // stored
    out.extend_from_slice(&0u16.to_le_bytes()); // time
    out.extend_from_slice(&0x21u16.to_le_bytes()); // date: 1980-01-01
    out.extend_from_slice(&crc.to_le_bytes());
    out.extend_from_slice(&size32.to_le_bytes());
    out.extend_from_slice(&size32.to_le_bytes());
    out.extend_from_slice(&(name.len() as u16).to_le_bytes());
    out.extend_from_slice(&(extra.len() as u16).to_le_bytes());
    out.extend_from_slice(name.as_bytes());
    out.extend_from_slice(&extra);
    out.extend_from_slice(data);
    // Central directory.
    let cd_offset = out.len() as u32;
    out.extend_from_slice(&0x0201_4b50u32.to_le_bytes());
    out.extend_from_slice(&version.to_le_bytes()); // made by
    out.extend_from_slice(&version.to_le_bytes()); // needed
    out.extend_from_slice(&0u16.to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes());
    out.extend_from_slice(&0x21u16.to_le_bytes());
    out.extend_from_slice(&crc.to_le_bytes());
    out.extend_from_slice(&size32.to_le_bytes());
    out.extend_from_slice(&size32.to_le_bytes());
    out.extend_from_slice(&(name.len() as u16).to_le_bytes());
    out.extend_from_slice(&(extra.len() as u16).to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes()); // comment
    out.extend_from_slice(&0u16.to_le_bytes()); // disk
    out.extend_from_slice(&0u16.to_le_bytes()); // internal attributes
    out.extend_from_slice(&0u32.to_le_bytes()); // external attributes
    out.extend_from_slice(&0u32.to_le_bytes()); // local header offset
    out.extend_from_slice(name.as_bytes());
    out.extend_from_slice(&extra);
    let cd_size = out.len() as u32 - cd_offset;
    // End of central directory.
    out.extend_from_slice(&0x0605_4b50u32.to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes());
    out.extend_from_slice(&1u16.to_le_bytes());
    out.extend_from_slice(&1u16.to_le_bytes());
    out.extend_from_slice(&cd_size.to_le_bytes());
    out.extend_from_slice(&cd_offset.to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes());
    out
}

/// The zip (IEEE) CRC-32 of `data`.
fn crc32(data: &[u8]) -> u32 {
    let mut crc = u32::MAX;
    for &b in data {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 == 1 {
                (crc >> 1) ^ 0xedb8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

struct Npy {
    base: Vec<u8>,
}

impl Npy {
    fn new() -> Self {
        let values: Vec<f32> = (0..12).map(|i| i as f32 * 0.5).collect();
        let base = NpyArray::new(&[4, 3], &values)
            .map(|a| a.to_bytes())
            .unwrap_or_default();
        Npy { base }
    }
}

impl FuzzTarget for Npy {
    fn case(&mut self, u: &mut Unstructured<'_>) -> Result<(), CaseError> {
        let bytes = match u.int_in_range(0..=2u8)? {
            0 => mutate_bytes(u, &self.base)?,
            1 => hostile_npy(u)?,
            _ => u.arbitrary::<Vec<u8>>()?,
        };
        if let Ok(array) = NpyArray::from_bytes("fuzz", &bytes) {
            let count: Option<usize> = array
                .shape
                .iter()
                .try_fold(1usize, |a, d| a.checked_mul(*d));
            ensure(
                count.and_then(|c| c.checked_mul(array.dtype.size())) == Some(array.data.len()),
                || {
                    format!(
                        "accepted shape {:?} with {} bytes",
                        array.shape,
                        array.data.len()
                    )
                },
            )?;
        }
        Ok(())
    }
}

struct Npz {
    base: Vec<u8>,
    /// The base dataset's arrays, each as `(NAME.npy, bytes)`.
    entries: Vec<(String, Vec<u8>)>,
}

impl Npz {
    fn new() -> Self {
        let base = npz_bytes(&records());
        let entries = read_npz_from(Cursor::new(&base), "base")
            .map(|arrays| {
                arrays
                    .into_iter()
                    .map(|(name, a)| (format!("{name}.npy"), a.to_bytes()))
                    .collect()
            })
            .unwrap_or_default();
        Npz { base, entries }
    }
}

impl FuzzTarget for Npz {
    fn case(&mut self, u: &mut Unstructured<'_>) -> Result<(), CaseError> {
        let bytes = match u.int_in_range(0..=3u8)? {
            // Headers that agree with each other on a size the bytes do not have.
            1 if u.ratio(1, 2)? => {
                let (name, data) = u.choose(&self.entries)?;
                let claimed = match u.int_in_range(0..=3u8)? {
                    0 => u64::from(u32::MAX),
                    1 => 1 << u.int_in_range(20..=62u32)?,
                    2 => data.len() as u64 + u64::from(u.int_in_range(1..=64u8)?),
                    _ => u.arbitrary()?,
                };
                zip_claiming(name, data, claimed, u.ratio(1, 2)?)
            }
            // The zip's own headers: sizes, offsets, counts.
            0 | 1 => mutate_bytes(u, &self.base)?,
            // Valid zip, one array changed or replaced by a hostile header.
            2 => {
                let mut entries = self.entries.clone();
                if !entries.is_empty() {
                    let k = u.choose_index(entries.len())?;
                    entries[k].1 = if u.ratio(1, 2)? {
                        mutate_bytes(u, &entries[k].1)?
                    } else {
                        hostile_npy(u)?
                    };
                    if u.ratio(1, 8)? {
                        entries.remove(u.choose_index(entries.len())?);
                    }
                }
                zip_of(&entries)
            }
            _ => u.arbitrary::<Vec<u8>>()?,
        };
        // Hardening 2, finding 5: the arrays read never hold more than the archive (entries
        // sharing their bytes, or many of them, once fanned a 1 MB file out to 308 MiB).
        if let Ok(arrays) = read_npz_from(Cursor::new(&bytes), "fuzz.npz") {
            let held: usize = arrays.values().map(|a| a.data.len()).sum();
            ensure(held <= bytes.len(), || {
                format!(
                    "{} arrays of {held} bytes from a {}-byte archive",
                    arrays.len(),
                    bytes.len()
                )
            })?;
        }
        if let Ok(records) = Dataset::read_npz_records(Cursor::new(&bytes), "fuzz.npz") {
            ensure(
                records.iter().all(|r| {
                    r.points.len() == r.mask.len()
                        && r.points.iter().all(Point3f::is_finite)
                        && r.full_points.iter().all(Point3f::is_finite)
                        && r.transform.validate("t").is_ok()
                }),
                || "accepted a record that does not hold together".into(),
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Issue 14: the reader reserved what a zip entry's headers claimed (4 GiB, or past
    /// `isize::MAX` through zip64) before reading the few bytes that were there. Under the fuzz
    /// allocator a reservation above 256 MiB aborts, so this fails without the bound.
    #[test]
    fn a_zip_entry_claiming_more_than_the_archive_holds_is_not_reserved() {
        let array = NpyArray::new(&[2], &[1.0f32, 2.0]).map(|a| a.to_bytes());
        let data = array.unwrap_or_default();
        for (claimed, zip64) in [
            (u64::from(u32::MAX), false),
            (1 << 40, true),
            (1 << 62, true),
        ] {
            let bytes = zip_claiming("points.npy", &data, claimed, zip64);
            // Read fails or succeeds, but neither panics nor reserves the claim.
            let _ = read_npz_from(Cursor::new(&bytes), "hostile.npz");
        }
        let honest = zip_claiming("points.npy", &data, data.len() as u64, false);
        let arrays = read_npz_from(Cursor::new(&honest), "honest.npz").unwrap();
        assert_eq!(arrays["points"].shape, vec![2]);
    }
}
