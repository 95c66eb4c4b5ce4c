//! `sonotrack-edge inspect` on a whole session and on one cut short by a crash.

use std::process::Command;

use sonotrack_hil_tests::motion::Pattern;
use sonotrack_hil_tests::schedule::SimConfig;
use sonotrack_hil_tests::session::simulate;

#[test]
fn inspect_reports_topics_drops_and_damage() {
    let dir = std::env::temp_dir().join(format!("sonotrack-edge-inspect-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("linear.mcap");
    let mut cfg = SimConfig::new(Pattern::Linear, 12, 2.5);
    cfg.drop_rate = 0.05;
    let summary = simulate(&cfg, &path, None).unwrap();
    let bin = env!("CARGO_BIN_EXE_sonotrack-edge");

    let out = Command::new(bin).arg("inspect").arg(&path).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    let us_line = text.lines().find(|l| l.starts_with("/us/image_raw ")).expect("US topic listed");
    let dropped: u64 = us_line.split_whitespace().nth(4).unwrap().parse().unwrap();
    // Drops before the first or after the last recorded frame leave no gap to count.
    assert!(dropped <= summary.dropped[2] as u64 && dropped + 2 >= summary.dropped[2] as u64, "{us_line} vs {:?}", summary.dropped);
    assert!(text.contains("attachment calibration.toml"));

    // A recording cut short: what came before is listed, the damage is named with its offset.
    let bytes = std::fs::read(&path).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 6 / 10]).unwrap();
    let out = Command::new(bin).arg("inspect").arg(&cut).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("cut.mcap") && err.contains("truncated at offset"), "{err}");
    assert!(String::from_utf8_lossy(&out.stdout).contains("/cam_left/image_raw/compressed"));

    let out = Command::new(bin).arg("inspect").arg(dir.join("missing.mcap")).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing.mcap"));
    std::fs::remove_dir_all(&dir).ok();
}
