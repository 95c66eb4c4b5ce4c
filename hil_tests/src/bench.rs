//! Benchmark sets (the file format lives in `sonotrack_shared::bench`): the simulator's view of
//! them, with each session's pattern as the simulator's own [`Pattern`].

pub use sonotrack_shared::bench::{BenchError, BenchSession, BenchSet};

use crate::motion::Pattern;

/// The simulator's pattern of a set's session (the set file was validated on load).
pub fn pattern_of(s: &BenchSession) -> Pattern {
    Pattern::ALL.into_iter().find(|p| p.name() == s.pattern).expect("BenchSet::load checks pattern names")
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn v1_covers_every_pattern_with_at_least_12_sessions_of_30_s() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("bench/v1.toml");
        let set = BenchSet::load(&path).unwrap();
        assert!(set.sessions.len() >= 12);
        assert_eq!(set.duration_s, 30.0);
        for p in Pattern::ALL {
            assert!(set.sessions.iter().filter(|s| s.pattern == p.name()).count() >= 2, "{p:?}");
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
