//! `sonotrack-calib show`: a session's calibration comes out exactly as it went in, and a bad
//! file is an error naming the field.

use std::process::Command;

use sonotrack_hil_tests::motion::Pattern;
use sonotrack_hil_tests::rig::{true_calibration, DeviceTiming};
use sonotrack_hil_tests::schedule::SimConfig;
use sonotrack_hil_tests::session::simulate;

#[test]
fn show_extracts_validates_and_names_bad_fields() {
    let dir = std::env::temp_dir().join(format!("sonotrack-calib-show-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("s.mcap");
    simulate(&SimConfig::new(Pattern::S, 2, 0.3), &path, None).unwrap();
    let bin = env!("CARGO_BIN_EXE_sonotrack-calib");
    let written = dir.join("calibration.toml");
    let out = Command::new(bin).arg("show").arg(&path).arg("--write").arg(&written).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}{}", String::from_utf8_lossy(&out.stderr));
    assert!(text.contains("camera left: 640x480") && text.contains("camera right") && text.contains("ultrasound: crop"));
    let expected = true_calibration(&DeviceTiming::default()).to_toml_string().unwrap();
    assert_eq!(std::fs::read_to_string(&written).unwrap(), expected);

    let bad = dir.join("bad.toml");
    std::fs::write(&bad, expected.replacen("fy = 440.9", "fy = 0.0", 1)).unwrap();
    let out = Command::new(bin).arg("show").arg(&bad).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.toml") && err.contains("cameras.left.fy"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn accuracy_of_the_truth_is_zero_and_bad_input_is_named() {
    let dir = std::env::temp_dir().join(format!("sonotrack-calib-accuracy-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bin = env!("CARGO_BIN_EXE_sonotrack-calib");
    let truth = dir.join("truth.toml");
    let text = true_calibration(&DeviceTiming::default()).to_toml_string().unwrap();
    std::fs::write(&truth, &text).unwrap();
    let run = |est: &std::path::Path, t: &std::path::Path| {
        Command::new(bin).args(["accuracy", "--calibration"]).arg(est).arg("--truth").arg(t).output().unwrap()
    };
    let out = run(&truth, &truth);
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{said}");
    assert!(said.contains("left: fx +0.0000 %") && said.contains("point error mean 0.0000 mm"), "{said}");
    // Garbage, a file cut short, and a calibration missing a camera: each an error naming it.
    let garbage = dir.join("garbage.toml");
    std::fs::write(&garbage, [0xffu8, 0x00, 0x13, 0x37]).unwrap();
    let cut = dir.join("cut.toml");
    std::fs::write(&cut, &text[..text.len() / 2]).unwrap();
    let other = dir.join("other.toml");
    std::fs::write(&other, text.replace("[cameras.right]", "[cameras.third]").replace("[cameras.right.", "[cameras.third.")).unwrap();
    for (bad, named) in [(&garbage, "garbage.toml"), (&cut, "cut.toml"), (&other, "cameras.right")] {
        let out = run(bad, &truth);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && err.contains(named) && err.contains(&*bad.file_name().unwrap().to_string_lossy()),
            "{}: {err}",
            bad.display()
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
