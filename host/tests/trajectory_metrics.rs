//! `sonotrack-host trajectory-metrics`: the optical tracker scored against ground truth.

use std::process::Command;

use sonotrack_hil_tests::motion::Pattern;
use sonotrack_hil_tests::schedule::SimConfig;
use sonotrack_hil_tests::session::simulate;

#[test]
fn the_tracker_agrees_with_ground_truth_to_its_noise() {
    let dir = std::env::temp_dir().join(format!("sonotrack-host-metrics-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("c.mcap");
    simulate(&SimConfig::new(Pattern::C, 21, 3.0), &path, None).unwrap();
    let bin = env!("CARGO_BIN_EXE_sonotrack-host");
    let out = Command::new(bin).arg("trajectory-metrics").arg(&path).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}{}", String::from_utf8_lossy(&out.stderr));
    let values: Vec<f64> = text.lines().last().unwrap().split_whitespace().filter(|w| *w != "|").map(|w| w.parse().unwrap()).collect();
    let (md, ad) = (values[8], values[9]);
    // 0.15 mm of tracker noise per axis: about 0.25 mm of mean error, a few tenths at worst.
    assert!(ad > 0.1 && ad < 0.6 && md < 1.5, "{text}");

    let out = Command::new(bin).args(["trajectory-metrics", "--estimate", "/no/such"]).arg(&path).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("/no/such"));
    std::fs::remove_dir_all(&dir).ok();
}
