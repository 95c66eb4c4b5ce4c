//! Benchmark sets: a named list of recordings (scan pattern, seed, duration) that every accuracy
//! benchmark reads, so figures from different parts of the system are measured on the same data.
//! The simulator generates them; the benchmarks only read them.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BenchSession {
    /// Scan pattern name (`linear`, `c`, `s`, `zigzag`, `backforth`).
    pub pattern: String,
    pub seed: u64,
    /// The holder (by its seed, listed under `[[holder]]`) the session is scanned with; its
    /// estimated calibration is attached. None: the design holder.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub holder: Option<u64>,
    /// This session's length, s, when it differs from the set's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
}

/// A probe holder built to tolerance, calibrated once from its own calibration recordings.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BenchHolder {
    pub seed: u64,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BenchSet {
    pub name: String,
    pub duration_s: f64,
    /// Where the sessions live, relative to the set file.
    pub out_dir: String,
    /// The simulator's profile: `ideal` (the floor) or `realistic`.
    #[serde(default = "ideal")]
    pub profile: String,
    #[serde(default, rename = "holder")]
    pub holders: Vec<BenchHolder>,
    #[serde(rename = "session")]
    pub sessions: Vec<BenchSession>,
}

fn ideal() -> String {
    "ideal".into()
}

#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error("{file}: {source}")]
    Io { file: String, source: std::io::Error },
    #[error("{file}: {message}")]
    Parse { file: String, message: String },
}

/// The scan patterns a set may name.
pub const PATTERNS: [&str; 5] = ["linear", "c", "s", "zigzag", "backforth"];

/// The simulator profiles a set may name.
pub const PROFILES: [&str; 2] = ["ideal", "realistic"];

impl BenchSet {
    pub fn load(path: &Path) -> Result<Self, BenchError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| BenchError::Io { file: file.clone(), source })?;
        let set: BenchSet = toml::from_str(&text).map_err(|e| BenchError::Parse { file: file.clone(), message: e.to_string() })?;
        let bad = |message: String| Err(BenchError::Parse { file: file.clone(), message });
        if set.sessions.is_empty() {
            return bad("no [[session]] entries".into());
        }
        if set.duration_s.is_nan() || set.duration_s <= 0.0 {
            return bad(format!("duration_s = {}: expected > 0", set.duration_s));
        }
        if !PROFILES.contains(&set.profile.as_str()) {
            return bad(format!("profile {:?}: expected one of {PROFILES:?}", set.profile));
        }
        let mut seen = std::collections::HashSet::new();
        for s in &set.sessions {
            if let Some(h) = s.holder.filter(|h| !set.holders.iter().any(|x| x.seed == *h)) {
                return bad(format!("session {} seed {}: holder {h} is not listed under [[holder]]", s.pattern, s.seed));
            }
            if let Some(d) = s.duration_s.filter(|d| d.is_nan() || *d <= 0.0) {
                return bad(format!("session {} seed {}: duration_s = {d}: expected > 0", s.pattern, s.seed));
            }
            if !PATTERNS.contains(&s.pattern.as_str()) {
                return bad(format!("session pattern {:?}: expected one of {PATTERNS:?}", s.pattern));
            }
            if !seen.insert((s.pattern.clone(), s.seed)) {
                return bad(format!("session {} seed {} is listed twice", s.pattern, s.seed));
            }
        }
        Ok(set)
    }

    /// A session's length, s.
    pub fn duration_of(&self, s: &BenchSession) -> f64 {
        s.duration_s.unwrap_or(self.duration_s)
    }

    /// File name of a session of the set.
    pub fn file_name(s: &BenchSession) -> String {
        format!("{}_{}.mcap", s.pattern, s.seed)
    }

    /// The folder of the set's sessions: `out_dir` relative to the set file.
    pub fn default_dir(&self, set_file: &Path) -> PathBuf {
        set_file.parent().unwrap_or(Path::new(".")).join(&self.out_dir)
    }

    /// Paths of every session under `dir`.
    pub fn paths(&self, dir: &Path) -> Vec<PathBuf> {
        self.sessions.iter().map(|s| dir.join(Self::file_name(s))).collect()
    }
}
