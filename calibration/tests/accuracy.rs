//! The calibration toolkit on short simulated recordings of a holder built to tolerance: the
//! four commands in the order a user runs them meet the accuracy goals (the benchmark
//! `cargo bench -p sonotrack-calibration --bench accuracy` runs the same on longer ones), and
//! recordings that cannot calibrate are refused with what to record instead.

mod common;

use std::process::Command;

use sonotrack_hil_tests::motion::Pattern;
use sonotrack_hil_tests::realism::Realism;
use sonotrack_hil_tests::schedule::SimConfig;
use sonotrack_hil_tests::session::simulate;

const BIN: &str = env!("CARGO_BIN_EXE_sonotrack-calib");

fn temp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("sonotrack-calib-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn the_four_calibrations_meet_their_goals_on_a_simulated_holder() {
    let dir = temp("chain");
    let s = common::sessions(&dir, &common::Scale { board_s: 24.0, target_s: 20.0, motion_s: 20.0 }, 41, false, &Realism::ideal());
    let (est, truth, log) = common::chain(BIN, &s, &dir);
    let rms = common::intrinsics_rms(&log);
    let a = sonotrack_calibration::accuracy::compare(&est, &truth);
    let table = common::table(&a, &rms);
    println!("{log}\n{}", table.join("\n"));
    let report = format!("{log}\n{}", table.join("\n"));
    for (name, c) in &a.cameras {
        assert!(c.fx_pct.abs() <= 0.2 && c.fy_pct.abs() <= 0.2, "{name}: focal length\n{report}");
        assert!(c.hand_eye_deg <= 0.1 && c.hand_eye_mm <= 0.3, "{name}: hand-eye\n{report}");
    }
    assert!(rms.len() == 2 && rms.iter().all(|r| r.1 <= 0.15), "reprojection RMS\n{report}");
    assert!(a.image_plane_mean_mm <= 0.5, "image to probe\n{report}");
    assert!(a.latency_ms.iter().all(|e| e.abs() <= 2.0), "latency\n{report}");
    // What a user reads: camera_info YAML, the coverage and residual pictures, the lag curves.
    for f in ["cam_left.yaml", "cam_right.yaml", "coverage_left.png", "hand_eye_residuals.png", "temporal.png", "image_to_probe.json"] {
        assert!(dir.join("out").join(f).exists(), "{f}");
    }
    let yaml = std::fs::read_to_string(dir.join("out/cam_left.yaml")).unwrap();
    assert!(yaml.contains("distortion_model: plumb_bob") && yaml.contains("camera_matrix:"), "{yaml}");
    std::fs::remove_dir_all(&dir).ok();
}

fn refused(args: &[&str]) -> String {
    let out = Command::new(BIN).args(args).output().unwrap();
    assert!(!out.status.success(), "sonotrack-calib {} succeeded", args.join(" "));
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn recordings_that_cannot_calibrate_are_refused_with_what_to_record() {
    let dir = temp("refused");
    let sim = |name: &str, pattern: Pattern, seconds: f64, tilt: f64| {
        let mut cfg = SimConfig::new(pattern, 43, seconds);
        cfg.cam_fps = 15.0;
        cfg.samples = 1;
        cfg.sweep_tilt_deg = tilt;
        let p = dir.join(name);
        simulate(&cfg, &p, None).unwrap();
        p.to_string_lossy().into_owned()
    };
    // Six seconds hold the probe still five times: too few views.
    let short = sim("short.mcap", Pattern::BoardSweep, 6.0, 30.0);
    let e = refused(&["intrinsics", "--session", &short, "--camera", "left"]);
    assert!(e.contains("5 usable still views") && e.contains("at least 10 needed") && e.contains("holds the probe still"), "{e}");
    // Never tilted, only turned about the vertical and lifted: every view sees the board alike.
    let flat = sim("flat.mcap", Pattern::BoardSweep, 14.0, 0.0);
    let e = refused(&["intrinsics", "--session", &flat, "--camera", "left"]);
    assert!(e.contains("views are all alike") && e.contains("tilted"), "{e}");
    // A probe that never moves gives the latency search nothing to correlate.
    let still = sim("still.mcap", Pattern::BoardSweep, 1.0, 30.0);
    let e = refused(&["temporal", "--session", &still]);
    assert!(e.contains("hardly moved") && e.contains("rocking"), "{e}");
    // A board sweep has no bead in its B-mode frames.
    let e = refused(&["image-to-probe", "--session", &short]);
    assert!(e.contains("bead"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_folder_of_images_with_garbage_or_mixed_sizes_is_an_error_naming_the_file() {
    let dir = temp("images");
    std::fs::write(dir.join("a_garbage.png"), b"not a PNG at all").unwrap();
    let d = dir.to_string_lossy().into_owned();
    let e = refused(&["intrinsics", "--images", &d]);
    assert!(e.contains("a_garbage.png") && e.contains("not a readable image"), "{e}");
    std::fs::remove_file(dir.join("a_garbage.png")).unwrap();
    for (name, w, h) in [("b_first.png", 64, 48), ("c_second.png", 32, 32)] {
        let m = opencv::core::Mat::new_rows_cols_with_default(h, w, opencv::core::CV_8UC1, opencv::core::Scalar::all(200.0)).unwrap();
        opencv::imgcodecs::imwrite_def(dir.join(name).to_str().unwrap(), &m).unwrap();
    }
    let e = refused(&["intrinsics", "--images", &d]);
    assert!(e.contains("c_second.png") && e.contains("32x32") && e.contains("one camera mode"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}
