//! Writing a command's outputs without losing data. A file is written to a fresh temporary
//! sibling (created exclusively under a random name, so no existing file is touched) and renamed
//! over its target, so a reader sees the old file or the new one, never a torn one; and an
//! output that is one of the command's own inputs is refused before anything is written.

use std::io::Write;
use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};

use crate::InputError;

/// The folder `path` is written in (`.` for a bare file name).
fn folder_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// A fresh temporary file beside `path` (mode 0644 less the umask, as a plainly created file).
fn sibling(path: &Path) -> std::io::Result<tempfile::NamedTempFile> {
    tempfile::Builder::new()
        .prefix(".rpo-")
        .suffix(".partial")
        .permissions(std::fs::Permissions::from_mode(0o644))
        .tempfile_in(folder_of(path))
}

/// Writes `bytes` to `path` through a temporary sibling renamed over it.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut tmp = sibling(path)?;
    tmp.write_all(bytes)?;
    tmp.as_file().sync_all()?;
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

/// Whether `path` could be written, found without touching it or any other existing file: a
/// temporary sibling is created and removed.
pub fn check_writable(path: &Path) -> std::io::Result<()> {
    sibling(path).map(drop)
}

/// Whether `a` and `b` name the same file: the same inode when both exist, else the same
/// canonical folder and name.
pub fn same_file(a: &Path, b: &Path) -> bool {
    if let (Ok(ma), Ok(mb)) = (std::fs::metadata(a), std::fs::metadata(b)) {
        return ma.dev() == mb.dev() && ma.ino() == mb.ino();
    }
    let canonical = |p: &Path| {
        let name = p.file_name()?.to_owned();
        Some(folder_of(p).canonicalize().ok()?.join(name))
    };
    matches!((canonical(a), canonical(b)), (Some(x), Some(y)) if x == y)
}

/// An input error if output `output` (given as `flag`) is one of the command's `inputs`
/// (`(flag, path)`).
pub fn refuse_clobber(
    flag: &str,
    output: &Path,
    inputs: &[(&str, &Path)],
) -> Result<(), InputError> {
    match inputs.iter().find(|(_, input)| same_file(output, input)) {
        Some((input_flag, _)) => Err(InputError(format!(
            "{flag} {} is the file {input_flag} reads; write the output elsewhere",
            output.display()
        ))),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("rpo-output-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn an_atomic_write_replaces_the_file_and_leaves_no_sibling() {
        let d = dir("atomic");
        let p = d.join("results.json");
        std::fs::write(&p, "old").unwrap();
        write_atomic(&p, b"new").unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "new");
        let names: Vec<_> = std::fs::read_dir(&d).unwrap().collect();
        assert_eq!(names.len(), 1, "{names:?}");
        let mode = std::fs::metadata(&p).unwrap().permissions().mode();
        assert_eq!(mode & 0o600, 0o600);
        std::fs::remove_dir_all(&d).unwrap();
    }

    /// Hardening 2, finding 3: checking that `out` can be written emptied `out.partial`.
    #[test]
    fn checking_writability_touches_no_existing_file() {
        let d = dir("writable");
        let p = d.join("results.json");
        std::fs::write(d.join("results.json.partial"), "someone's file").unwrap();
        check_writable(&p).unwrap();
        assert_eq!(
            std::fs::read_to_string(d.join("results.json.partial")).unwrap(),
            "someone's file"
        );
        assert!(!p.exists());
        assert!(check_writable(&d.join("no-such-folder/x.json")).is_err());
        std::fs::remove_dir_all(&d).unwrap();
    }

    /// Hardening 2, finding 3: `rpo eval --out P --problems P` replaced the problem file.
    #[test]
    fn an_output_that_is_an_input_is_refused_however_it_is_spelled() {
        let d = dir("clobber");
        let p = d.join("problems.json");
        std::fs::write(&p, "{}").unwrap();
        let dotted = d.join(".").join("problems.json");
        let err = refuse_clobber("--out", &dotted, &[("--problems", &p)]).unwrap_err();
        assert!(err.to_string().contains("--problems"), "{err}");
        let fresh = d.join("results.json");
        assert!(refuse_clobber("--out", &fresh, &[("--problems", &p)]).is_ok());
        assert!(same_file(&fresh, &d.join("./results.json")));
        std::fs::remove_dir_all(&d).unwrap();
    }
}
