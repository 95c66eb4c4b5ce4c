//! Fuzzing of every decoder sonotrack runs on bytes from outside: devices, networks and people.
//! Each [`Target`] is one decoder, its seeds real files of its format (from the repository's
//! fixtures, or made by our own writers), and a run that feeds it one input. The engine
//! ([`mutate`]) makes inputs from the seeds; `sonotrack-fuzz` runs each target in a worker
//! process it watches, so a panic, an abort (an allocation past the limit, a stack overflow) and a
//! hang are each counted and the input kept, and the run goes on.
//!
//! A target's run asserts what every decoder owes its caller beyond not crashing: an error names
//! the file it came from.

pub mod mutate;
pub mod targets;

use std::path::{Path, PathBuf};

/// One decoder under test.
pub struct Target {
    pub name: &'static str,
    /// What it decodes, for `--list` and the report.
    pub what: &'static str,
    /// Real inputs of its format: fixtures of the repository at the given root, or made by our
    /// own writers.
    pub seeds: fn(&Path) -> Vec<Vec<u8>>,
    /// Decodes one input; panics only where the decoder misbehaves.
    pub run: fn(&[u8], &Scratch),
}

/// A worker's own folder, for the decoders that read files.
pub struct Scratch {
    pub dir: PathBuf,
}

impl Scratch {
    pub fn new(dir: PathBuf) -> std::io::Result<Scratch> {
        std::fs::create_dir_all(&dir)?;
        Ok(Scratch { dir })
    }

    /// `bytes` written as `name` in the folder: its path.
    pub fn file(&self, name: &str, bytes: &[u8]) -> PathBuf {
        let p = self.dir.join(name);
        std::fs::write(&p, bytes).unwrap_or_else(|e| panic!("the fuzzer cannot write {}: {e}", p.display()));
        p
    }
}

/// Panics unless `error` names `file` (its name, at least): an error a user cannot trace to a
/// file is a bug the fuzzer reports.
pub fn assert_names(error: &dyn std::fmt::Display, file: &Path) {
    let name = file.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let text = error.to_string();
    assert!(text.contains(&name), "an error that does not name {name}: {text}");
}

/// The repository's root: the first folder holding `testdata/README.md` from `start` up.
pub fn find_repo(start: &Path) -> Option<PathBuf> {
    start.ancestors().find(|d| d.join("testdata/README.md").is_file()).map(Path::to_path_buf)
}

/// The target called `name`.
pub fn target(name: &str) -> Option<&'static Target> {
    targets::ALL.iter().find(|t| t.name == name)
}
