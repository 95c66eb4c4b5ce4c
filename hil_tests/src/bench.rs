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

    #[test]
    fn v1_covers_every_pattern_with_at_least_12_sessions_of_30_s() {
        let path = std::env::current_dir().unwrap().join("bench/v1.toml");
        let set = BenchSet::load(&path).unwrap();
        assert!(set.sessions.len() >= 12);
        assert_eq!(set.duration_s, 30.0);
        for p in Pattern::ALL {
            assert!(set.sessions.iter().filter(|s| s.pattern == p.name()).count() >= 2, "{p:?}");
        }
    }

    #[test]
    fn v2_is_realistic_with_every_pattern_a_few_holders_and_seeds_of_its_own() {
        let dir = std::env::current_dir().unwrap();
        let v2 = BenchSet::load(&dir.join("bench/v2.toml")).unwrap();
        assert_eq!(v2.profile, "realistic");
        assert!(v2.holders.len() >= 3 && v2.sessions.iter().all(|s| s.holder.is_some()));
        assert!(v2.sessions.iter().any(|s| v2.duration_of(s) >= 120.0), "some long scans");
        for p in Pattern::ALL {
            assert!(v2.sessions.iter().filter(|s| s.pattern == p.name()).count() >= 2, "{p:?}");
        }
        // Tuning and training never see v2's seeds nor its holders.
        let others = ["bench/tune.toml", "../training/sets/train.toml"].map(|f| BenchSet::load(&dir.join(f)).unwrap());
        for o in &others {
            assert!(o.sessions.iter().all(|s| v2.sessions.iter().all(|v| v.seed != s.seed)), "{}", o.name);
            assert!(o.holders.iter().all(|h| v2.holders.iter().all(|v| v.seed != h.seed)), "{}", o.name);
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
            ("name = \"x\"\nduration_s = 30.0\nout_dir = \"o\"\nprofile = \"rough\"\n[[session]]\npattern = \"c\"\nseed = 1\n", "rough"),
            ("name = \"x\"\nduration_s = 30.0\nout_dir = \"o\"\n[[session]]\npattern = \"c\"\nseed = 1\nholder = 9\n", "holder 9"),
        ] {
            let p = dir.join("set.toml");
            std::fs::write(&p, text).unwrap();
            let e = BenchSet::load(&p).unwrap_err().to_string();
            assert!(e.contains("set.toml") && e.contains(expect), "{e}");
        }
        std::fs::remove_dir_all(&dir).ok();
    }
}
