//! Benchmark sets: a named list of sessions (pattern, seed, duration) that every accuracy
//! benchmark reads, so numbers from different issues are measured on the same recordings.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::motion::Pattern;

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BenchSession {
    pub pattern: Pattern,
    pub seed: u64,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BenchSet {
    pub name: String,
    pub duration_s: f64,
    /// Where `generate-set` writes the sessions when no --out-dir is given (relative to the set file).
    pub out_dir: String,
    #[serde(rename = "session")]
    pub sessions: Vec<BenchSession>,
}

#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error("{file}: {source}")]
    Io { file: String, source: std::io::Error },
    #[error("{file}: {message}")]
    Parse { file: String, message: String },
}

impl BenchSet {
    pub fn load(path: &Path) -> Result<Self, BenchError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| BenchError::Io { file: file.clone(), source })?;
        let set: BenchSet = toml::from_str(&text).map_err(|e| BenchError::Parse { file: file.clone(), message: e.to_string() })?;
        if set.sessions.is_empty() {
            return Err(BenchError::Parse { file, message: "no [[session]] entries".into() });
        }
        if set.duration_s.is_nan() || set.duration_s <= 0.0 {
            return Err(BenchError::Parse { file, message: format!("duration_s = {}: expected > 0", set.duration_s) });
        }
        let mut seen = std::collections::HashSet::new();
        for s in &set.sessions {
            if !seen.insert((s.pattern, s.seed)) {
                return Err(BenchError::Parse { file, message: format!("session {} seed {} is listed twice", s.pattern.name(), s.seed) });
            }
        }
        Ok(set)
    }

    /// File name of a session of the set.
    pub fn file_name(s: &BenchSession) -> String {
        format!("{}_{}.mcap", s.pattern.name(), s.seed)
    }

    /// Paths of every session under `dir`.
    pub fn paths(&self, dir: &Path) -> Vec<PathBuf> {
        self.sessions.iter().map(|s| dir.join(Self::file_name(s))).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn v1_covers_every_pattern_with_at_least_12_sessions_of_30_s() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("bench/v1.toml");
        let set = BenchSet::load(&path).unwrap();
        assert!(set.sessions.len() >= 12);
        assert_eq!(set.duration_s, 30.0);
        for p in Pattern::ALL {
            assert!(set.sessions.iter().filter(|s| s.pattern == p).count() >= 2, "{p:?}");
        }
    }

    #[test]
    fn bad_sets_are_errors_naming_the_file() {
        let dir = std::env::temp_dir().join(format!("sonotrack-bench-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for (text, expect) in [
            ("name = \"x\"\nduration_s = 30.0\nout_dir = \"o\"\n", "session"),
            ("name = \"x\"\nduration_s = 30.0\nout_dir = \"o\"\n[[session]]\npattern = \"spiral\"\nseed = 1\n", "spiral"),
            ("name = \"x\"\nduration_s = 30.0\nout_dir = \"o\"\n[[session]]\npattern = \"c\"\nseed = 1\n[[session]]\npattern = \"c\"\nseed = 1\n", "twice"),
        ] {
            let p = dir.join("set.toml");
            std::fs::write(&p, text).unwrap();
            let e = BenchSet::load(&p).unwrap_err().to_string();
            assert!(e.contains("set.toml") && e.contains(expect), "{e}");
        }
        std::fs::remove_dir_all(&dir).ok();
    }
}
