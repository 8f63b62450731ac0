//! NumPy's `.npy` format (version 1.0, little-endian, C order) and `.npz` archives of them (a
//! zip with one `NAME.npy` entry per array, stored uncompressed), written and read without
//! NumPy: `np.load("data.npz")` opens what [`write_npz`] writes.
//!
//! An `.npy` file is the magic `\x93NUMPY`, the version `1 0`, a little-endian `u16` header
//! length, an ASCII Python dict literal `{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), }`
//! padded with spaces and ended by `\n` so the data starts at a multiple of 64 bytes, then the
//! raw little-endian values.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Read, Seek, SeekFrom, Write};
use std::path::Path;

use thiserror::Error;

/// The element types used in datasets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dtype {
    /// `<f4`.
    F32,
    /// `<f8`.
    F64,
    /// `<i4`.
    I32,
    /// `<i8`.
    I64,
    /// `|u1`.
    U8,
}

impl Dtype {
    /// NumPy's type string.
    pub fn descr(self) -> &'static str {
        match self {
            Dtype::F32 => "<f4",
            Dtype::F64 => "<f8",
            Dtype::I32 => "<i4",
            Dtype::I64 => "<i8",
            Dtype::U8 => "|u1",
        }
    }

    /// Bytes per element.
    pub fn size(self) -> usize {
        match self {
            Dtype::F32 | Dtype::I32 => 4,
            Dtype::F64 | Dtype::I64 => 8,
            Dtype::U8 => 1,
        }
    }

    fn from_descr(descr: &str) -> Option<Dtype> {
        Some(match descr {
            "<f4" => Dtype::F32,
            "<f8" => Dtype::F64,
            "<i4" => Dtype::I32,
            "<i8" => Dtype::I64,
            "|u1" | "<u1" | "u1" => Dtype::U8,
            _ => return None,
        })
    }
}

/// Why an `.npy` / `.npz` could not be read or written.
#[derive(Debug, Error)]
pub enum NpyError {
    /// An I/O failure.
    #[error("{what}: {source}")]
    Io {
        /// What was being done.
        what: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A zip failure.
    #[error("{what}: {source}")]
    Zip {
        /// What was being done.
        what: String,
        /// The cause.
        #[source]
        source: zip::result::ZipError,
    },
    /// The bytes are not an `.npy` this reader handles.
    #[error("array {name}: {detail}")]
    Format {
        /// The array's name.
        name: String,
        /// What is wrong.
        detail: String,
    },
    /// The array exists but has another element type.
    #[error("array {name}: dtype {found}, expected {expected}")]
    Dtype {
        /// The array's name.
        name: String,
        /// Its type string.
        found: &'static str,
        /// The wanted one.
        expected: &'static str,
    },
    /// An array the caller needs is missing.
    #[error("array {0} is missing")]
    Missing(String),
}

/// An element type with a NumPy counterpart.
pub trait Element: Copy {
    /// Its dtype.
    const DTYPE: Dtype;
    /// Appends its little-endian bytes.
    fn put(self, out: &mut Vec<u8>);
    /// Reads it from little-endian bytes of length `DTYPE.size()`.
    fn get(bytes: &[u8]) -> Self;
}

macro_rules! element {
    ($t:ty, $d:expr) => {
        impl Element for $t {
            const DTYPE: Dtype = $d;
            fn put(self, out: &mut Vec<u8>) {
                out.extend_from_slice(&self.to_le_bytes());
            }
            fn get(bytes: &[u8]) -> Self {
                let mut b = [0u8; std::mem::size_of::<$t>()];
                b.copy_from_slice(bytes);
                <$t>::from_le_bytes(b)
            }
        }
    };
}
element!(f32, Dtype::F32);
element!(f64, Dtype::F64);
element!(i32, Dtype::I32);
element!(i64, Dtype::I64);
element!(u8, Dtype::U8);

/// An n-dimensional array in C order: its type, shape and raw little-endian bytes.
#[derive(Debug, Clone, PartialEq)]
pub struct NpyArray {
    /// Element type.
    pub dtype: Dtype,
    /// Shape (empty for a scalar).
    pub shape: Vec<usize>,
    /// `shape.product() * dtype.size()` bytes.
    pub data: Vec<u8>,
}

impl NpyArray {
    /// An array of `values` with `shape`; `None` if the counts disagree.
    pub fn new<T: Element>(shape: &[usize], values: &[T]) -> Option<NpyArray> {
        if shape.iter().product::<usize>() != values.len() {
            return None;
        }
        let mut data = Vec::with_capacity(values.len() * T::DTYPE.size());
        for v in values {
            v.put(&mut data);
        }
        Some(NpyArray {
            dtype: T::DTYPE,
            shape: shape.to_vec(),
            data,
        })
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        self.shape.iter().product()
    }

    /// Whether it has no element.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The values, if the element type is `T` (`name` is for the error).
    pub fn values<T: Element>(&self, name: &str) -> Result<Vec<T>, NpyError> {
        if self.dtype != T::DTYPE {
            return Err(NpyError::Dtype {
                name: name.to_string(),
                found: self.dtype.descr(),
                expected: T::DTYPE.descr(),
            });
        }
        Ok(self
            .data
            .chunks_exact(T::DTYPE.size())
            .map(T::get)
            .collect())
    }

    /// The `.npy` header (magic, version, length, padded dict).
    pub fn header(&self) -> Vec<u8> {
        let shape = match self.shape.len() {
            1 => format!("({},)", self.shape[0]),
            _ => format!(
                "({})",
                self.shape
                    .iter()
                    .map(|d| d.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        };
        let mut dict = format!(
            "{{'descr': '{}', 'fortran_order': False, 'shape': {shape}, }}",
            self.dtype.descr()
        );
        // magic (6) + version (2) + length (2) + dict + '\n', to a multiple of 64.
        let unpadded = 10 + dict.len() + 1;
        dict.push_str(&" ".repeat(unpadded.next_multiple_of(64) - unpadded));
        dict.push('\n');
        let mut out = Vec::with_capacity(10 + dict.len());
        out.extend_from_slice(b"\x93NUMPY\x01\x00");
        out.extend_from_slice(&(dict.len() as u16).to_le_bytes());
        out.extend_from_slice(dict.as_bytes());
        out
    }

    /// Writes the whole `.npy` file.
    pub fn write_to<W: Write>(&self, w: &mut W) -> std::io::Result<()> {
        w.write_all(&self.header())?;
        w.write_all(&self.data)
    }

    /// The whole `.npy` file as bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = self.header();
        out.extend_from_slice(&self.data);
        out
    }

    /// Parses an `.npy` file (`name` is for errors). Versions 1.0–3.0, C order, the dtypes of
    /// [`Dtype`].
    pub fn from_bytes(name: &str, bytes: &[u8]) -> Result<NpyArray, NpyError> {
        let bad = |detail: String| NpyError::Format {
            name: name.to_string(),
            detail,
        };
        if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
            return Err(bad("not an .npy file (bad magic)".into()));
        }
        let (len, start) = match bytes[6] {
            1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
            2 | 3 if bytes.len() >= 12 => (
                u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
                12,
            ),
            v => return Err(bad(format!("unsupported .npy version {v}"))),
        };
        let header = bytes
            .get(start..start + len)
            .ok_or_else(|| bad("truncated header".into()))?;
        let header = std::str::from_utf8(header).map_err(|_| bad("header is not text".into()))?;
        let descr = dict_value(header, "descr")
            .and_then(|v| v.strip_prefix('\'')?.split('\'').next())
            .ok_or_else(|| bad(format!("no descr in header {header:?}")))?;
        let dtype =
            Dtype::from_descr(descr).ok_or_else(|| bad(format!("unsupported dtype {descr}")))?;
        let fortran = dict_value(header, "fortran_order")
            .ok_or_else(|| bad("no fortran_order in header".into()))?;
        if fortran.starts_with("True") {
            return Err(bad("Fortran order is not supported".into()));
        }
        let shape_text = dict_value(header, "shape")
            .and_then(|v| v.strip_prefix('('))
            .and_then(|v| v.split(')').next())
            .ok_or_else(|| bad("no shape in header".into()))?;
        let shape = shape_text
            .split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(|s| s.trim_end_matches('L').parse::<usize>())
            .collect::<Result<Vec<_>, _>>()
            .map_err(|_| bad(format!("bad shape ({shape_text})")))?;
        let count = shape
            .iter()
            .try_fold(1usize, |a, d| a.checked_mul(*d))
            .ok_or_else(|| bad("shape overflows".into()))?;
        let data = &bytes[start + len..];
        if Some(data.len()) != count.checked_mul(dtype.size()) {
            return Err(bad(format!(
                "{} data bytes for shape {shape:?} of {descr}",
                data.len()
            )));
        }
        Ok(NpyArray {
            dtype,
            shape,
            data: data.to_vec(),
        })
    }
}

/// The text after `'key':` in a header dict.
fn dict_value<'a>(header: &'a str, key: &str) -> Option<&'a str> {
    let at = header.find(&format!("'{key}'"))?;
    let rest = &header[at + key.len() + 2..];
    Some(rest.trim_start().strip_prefix(':')?.trim_start())
}

/// Writes `arrays` as `NAME.npy` entries of an uncompressed zip at `path` (fixed timestamps, so
/// equal arrays give equal bytes).
pub fn write_npz(path: &Path, arrays: &[(&str, &NpyArray)]) -> Result<(), NpyError> {
    let io = |what: String| move |source| NpyError::Io { what, source };
    let zerr = |what: String| move |source| NpyError::Zip { what, source };
    let file = File::create(path).map_err(io(format!("creating {}", path.display())))?;
    let mut zip = zip::ZipWriter::new(BufWriter::new(file));
    for (name, array) in arrays {
        let size = array.header().len() + array.data.len();
        let options = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Stored)
            .last_modified_time(zip::DateTime::default())
            .unix_permissions(0o644)
            .large_file(size as u64 >= u32::MAX as u64);
        let entry = format!("{name}.npy");
        zip.start_file(entry.as_str(), options)
            .map_err(zerr(format!("adding {entry} to {}", path.display())))?;
        array
            .write_to(&mut zip)
            .map_err(io(format!("writing {entry} to {}", path.display())))?;
    }
    let mut inner = zip
        .finish()
        .map_err(zerr(format!("finishing {}", path.display())))?;
    inner
        .flush()
        .map_err(io(format!("writing {}", path.display())))
}

/// Reads every `NAME.npy` entry of the `.npz` at `path`.
pub fn read_npz(path: &Path) -> Result<BTreeMap<String, NpyArray>, NpyError> {
    read_npz_only(path, None)
}

/// Reads the `NAME.npy` entries of the `.npz` at `path` whose names are in `wanted` (all of
/// them when `None`); other entries are not read.
pub fn read_npz_only(
    path: &Path,
    wanted: Option<&[&str]>,
) -> Result<BTreeMap<String, NpyArray>, NpyError> {
    let file = File::open(path).map_err(|source| NpyError::Io {
        what: format!("opening {}", path.display()),
        source,
    })?;
    read_npz_entries(file, &path.display().to_string(), wanted)
}

/// Reads every `NAME.npy` entry of an `.npz` from a reader (`what` names it in errors).
pub fn read_npz_from<R: Read + Seek>(
    reader: R,
    what: &str,
) -> Result<BTreeMap<String, NpyArray>, NpyError> {
    read_npz_entries(reader, what, None)
}

/// Reads the wanted `NAME.npy` entries. An archive cannot make the reader hold more than its own
/// size: two entries of one name, or entries whose data overlap (many directory entries can point
/// at the same bytes), are refused, and the arrays read may not together exceed the archive's
/// length.
pub fn read_npz_entries<R: Read + Seek>(
    mut reader: R,
    what: &str,
    wanted: Option<&[&str]>,
) -> Result<BTreeMap<String, NpyArray>, NpyError> {
    let zerr = |source| NpyError::Zip {
        what: format!("reading {what}"),
        source,
    };
    let refuse = |name: &str, detail: String| NpyError::Format {
        name: name.to_string(),
        detail,
    };
    // An entry's size is its headers' claim; the archive's length bounds what it can hold.
    let archive_len = reader
        .seek(SeekFrom::End(0))
        .and_then(|len| reader.seek(SeekFrom::Start(0)).map(|_| len))
        .map_err(|source| NpyError::Io {
            what: format!("reading {what}"),
            source,
        })?;
    let mut zip = zip::ZipArchive::new(reader).map_err(zerr)?;
    let mut out = BTreeMap::new();
    // (start, end) of every entry read, in the archive.
    let mut spans: Vec<(u64, u64)> = Vec::new();
    let mut budget = archive_len;
    for i in 0..zip.len() {
        let entry = zip.by_index(i).map_err(zerr)?;
        let full = entry.name().map_err(zerr)?.into_owned();
        let Some(name) = full.strip_suffix(".npy").map(str::to_string) else {
            continue;
        };
        if wanted.is_some_and(|w| !w.contains(&name.as_str())) {
            continue;
        }
        if out.contains_key(&name) {
            return Err(refuse(
                &name,
                format!("{what} holds two entries of this name"),
            ));
        }
        let start = entry.header_start();
        let end = start.saturating_add(entry.compressed_size());
        if spans
            .iter()
            .any(|&(s, e)| start < e && s < end.max(start + 1))
        {
            return Err(refuse(
                &name,
                format!("its data in {what} overlap another entry's"),
            ));
        }
        spans.push((start, end));
        let mut bytes = Vec::with_capacity(entry.size().min(budget) as usize);
        // One byte past the budget tells an entry that would exceed it.
        entry
            .take(budget + 1)
            .read_to_end(&mut bytes)
            .map_err(|source| NpyError::Io {
                what: format!("reading {name}.npy in {what}"),
                source,
            })?;
        if bytes.len() as u64 > budget {
            return Err(refuse(
                &name,
                format!("the arrays of {what} hold more than its {archive_len} bytes"),
            ));
        }
        budget -= bytes.len() as u64;
        let array = NpyArray::from_bytes(&name, &bytes)?;
        out.insert(name, array);
    }
    Ok(out)
}
