//! An experiment's output folder: its settings (`experiment.json`) and its results so far, one
//! JSON line per finished trial (`trials.jsonl`, flushed after every line), so an interrupted
//! run keeps what it finished and `--resume` continues it.

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use serde::Serialize;
use serde::de::DeserializeOwned;
use thiserror::Error;

use shared_types::InputError;

/// Why a journal could not be opened or written.
#[derive(Debug, Error)]
pub enum JournalError {
    /// The folder cannot be used, or `--resume` does not match it.
    #[error("{0}")]
    Input(#[from] InputError),
    /// Writing a file failed.
    #[error("writing {path}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
}

/// `Err` of a write to `path` as a [`JournalError`].
fn written<T>(path: &Path, r: std::io::Result<T>) -> Result<T, JournalError> {
    r.map_err(|source| JournalError::Write {
        path: path.to_path_buf(),
        source,
    })
}

/// How a run treats the trials an output folder already holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Start {
    /// A new run: a folder that already holds trials is refused (they are never lost to a
    /// missing flag).
    New,
    /// Continue the folder's run: its trials are kept (the settings must match).
    Resume,
    /// Start over: the folder's trials are discarded.
    Fresh,
}

/// The open trial log of an output folder.
pub struct Journal {
    path: PathBuf,
    file: BufWriter<File>,
    kept: Vec<serde_json::Value>,
}

impl Journal {
    /// Opens `dir` for a run with `settings`. [`Start::Resume`]: the folder must hold a run of
    /// the same settings (an input error names the first that differs), and its trials are kept
    /// (a torn last line, from a crash mid-write, is dropped). [`Start::Fresh`]: earlier trials
    /// are discarded. [`Start::New`]: a folder with earlier trials is refused with one line
    /// naming both flags.
    pub fn open(
        dir: &Path,
        settings: &serde_json::Value,
        start: Start,
    ) -> Result<Journal, JournalError> {
        std::fs::create_dir_all(dir)
            .map_err(|e| InputError(format!("cannot create {}: {e}", dir.display())))?;
        let settings_path = dir.join("experiment.json");
        let path = dir.join("trials.jsonl");
        let mut kept = Vec::new();
        if start == Start::New {
            let earlier = std::fs::read_to_string(&path).map_or(0, |t| t.lines().count());
            if earlier > 0 {
                return Err(InputError(format!(
                    "{} holds {earlier} trials of an earlier run: pass --resume to continue it or --fresh to discard them",
                    path.display()
                ))
                .into());
            }
        }
        if start == Start::Resume {
            let text = std::fs::read_to_string(&settings_path).map_err(|e| {
                InputError(format!(
                    "--resume: cannot read {} ({e}); run without --resume first",
                    settings_path.display()
                ))
            })?;
            let before: serde_json::Value = serde_json::from_str(&text)
                .map_err(|e| InputError(format!("{}: {e}", settings_path.display())))?;
            if let Some(key) = first_difference(&before, settings) {
                return Err(InputError(format!(
                    "--resume: {} was run with another {key:?}; use the same options or a new --out",
                    dir.display()
                ))
                .into());
            }
            let text = std::fs::read_to_string(&path).unwrap_or_default();
            kept = text
                .lines()
                .filter_map(|l| serde_json::from_str(l).ok())
                .collect();
        }
        written(
            &settings_path,
            shared_types::output::write_atomic(
                &settings_path,
                format!("{settings:#}\n").as_bytes(),
            ),
        )?;
        // Rewritten with the kept lines only, so a torn line cannot precede new ones.
        let mut file = BufWriter::new(
            OpenOptions::new()
                .create(true)
                .write(true)
                .truncate(true)
                .open(&path)
                .map_err(|e| InputError(format!("cannot write {}: {e}", path.display())))?,
        );
        for v in &kept {
            written(&path, writeln!(file, "{v}"))?;
        }
        written(&path, file.flush())?;
        Ok(Journal { path, file, kept })
    }

    /// The trials kept from an earlier run, as `T` (lines that are not a `T` are left out).
    pub fn done<T: DeserializeOwned>(&self) -> Vec<T> {
        self.kept
            .iter()
            .filter_map(|v| serde_json::from_value(v.clone()).ok())
            .collect()
    }

    /// Appends one finished trial and flushes it.
    pub fn append<T: Serialize>(&mut self, trial: &T) -> Result<(), JournalError> {
        let line = serde_json::to_string(trial).map_err(std::io::Error::from);
        let r =
            line.and_then(|line| writeln!(self.file, "{line}").and_then(|()| self.file.flush()));
        written(&self.path, r)
    }
}

/// The first top-level key whose value differs between `a` and `b`.
fn first_difference(a: &serde_json::Value, b: &serde_json::Value) -> Option<String> {
    let (Some(a), Some(b)) = (a.as_object(), b.as_object()) else {
        return (a != b).then(|| "settings".to_string());
    };
    a.keys()
        .chain(b.keys())
        .find(|k| a.get(*k) != b.get(*k))
        .cloned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_resumed_journal_keeps_finished_trials_and_refuses_other_settings() {
        let dir = std::env::temp_dir().join(format!("rpo-journal-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let settings = serde_json::json!({"seed": 1, "starts": 2});
        let mut j = Journal::open(&dir, &settings, Start::New).unwrap();
        j.append(&serde_json::json!({"n": 1})).unwrap();
        j.append(&serde_json::json!({"n": 2})).unwrap();
        drop(j);
        // A crash mid-write leaves a torn line.
        let path = dir.join("trials.jsonl");
        let mut text = std::fs::read_to_string(&path).unwrap();
        text.push_str("{\"n\": 3");
        std::fs::write(&path, text).unwrap();
        let mut j = Journal::open(&dir, &settings, Start::Resume).unwrap();
        let done: Vec<serde_json::Value> = j.done();
        assert_eq!(done.len(), 2);
        j.append(&serde_json::json!({"n": 4})).unwrap();
        drop(j);
        let lines = std::fs::read_to_string(&path).unwrap();
        assert_eq!(lines.lines().count(), 3, "{lines}");
        let other = serde_json::json!({"seed": 2, "starts": 2});
        let err = Journal::open(&dir, &other, Start::Resume)
            .err()
            .unwrap()
            .to_string();
        assert!(err.contains("\"seed\""), "{err}");
        // Hardening 2, finding 2: without --resume or --fresh the trials are not emptied.
        let before = std::fs::read_to_string(&path).unwrap();
        let err = Journal::open(&dir, &other, Start::New)
            .err()
            .unwrap()
            .to_string();
        assert!(err.contains("--resume") && err.contains("--fresh"), "{err}");
        assert_eq!(std::fs::read_to_string(&path).unwrap(), before);
        // With --fresh the folder starts over.
        let j = Journal::open(&dir, &other, Start::Fresh).unwrap();
        assert!(j.done::<serde_json::Value>().is_empty());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
