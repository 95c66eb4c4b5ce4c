//! The calibrate-then-scan pipeline on the realistic profile, small enough for CI: a holder
//! built to tolerance is calibrated once from its own realistic calibration recordings (board
//! sweep, bead scan, motion scan, each command run as a user runs it); a realistic scan made
//! with that holder carries the estimated calibration; it is tracked, refined and evaluated.
//! The asserts are the figures measured on this run's seeds with a margin (README, "Realistic
//! sessions"), so a change that makes the realistic pipeline worse fails here.

use std::path::{Path, PathBuf};
use std::process::Command;

use sonotrack_calibration::accuracy::compare;
use sonotrack_edge::bench::{covariance_coverage, score_session};
use sonotrack_hil_tests::holder::{calibrate_holder, HolderPlan};
use sonotrack_hil_tests::motion::Pattern;
use sonotrack_hil_tests::realism::{Realism, Source};
use sonotrack_hil_tests::schedule::SimConfig;
use sonotrack_hil_tests::session::{simulate, TRUE_CALIBRATION_ATTACHMENT};
use sonotrack_shared::calibration::Calibration;
use sonotrack_shared::session::Session;
use sonotrack_vision::fuse::FuseOptions;
use sonotrack_vision::recorded::DetectorChoice;

/// Another package's binary: built into the same folder as this package's (cargo builds every
/// workspace binary before it runs the workspace's tests).
fn sibling(name: &str) -> PathBuf {
    Path::new(env!("CARGO_BIN_EXE_sonotrack-calib")).with_file_name(name)
}

fn run(bin: &Path, args: &[&str]) -> String {
    let out = Command::new(bin).args(args).output().unwrap();
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "{} {}: {text}", bin.display(), args.join(" "));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn a_realistic_scan_with_its_holder_s_estimated_calibration_tracks_refines_and_evaluates() {
    let dir = std::env::temp_dir().join(format!("sonotrack-realistic-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut recordings = Realism::realistic();
    recordings.turn_off(Source::Calibration);
    let plan = HolderPlan { board_s: 24.0, target_s: 20.0, motion_s: 20.0, ..HolderPlan::clinic(43, recordings) };
    let est = calibrate_holder(&plan, &dir.join("holder"), Path::new(env!("CARGO_BIN_EXE_sonotrack-calib")), false, None).unwrap();
    let sweep = Session::open(&dir.join("holder/board_sweep.mcap")).unwrap();
    let text = String::from_utf8(sweep.attachment(TRUE_CALIBRATION_ATTACHMENT).unwrap().data.clone()).unwrap();
    let truth = Calibration::from_toml_str(&text, TRUE_CALIBRATION_ATTACHMENT).unwrap();
    let a = compare(&est, &truth);
    println!("holder 43 calibrated from realistic recordings: {a:?}");

    let scan = dir.join("scan.mcap");
    let mut cfg = SimConfig::new(Pattern::S, 3301, 10.0).with_realism(Realism::realistic());
    cfg.holder_seed = Some(43);
    cfg.attach_calibration = Some(est.clone());
    simulate(&cfg, &scan, None).unwrap();
    let session = Session::open(&scan).unwrap();
    assert_eq!(session.calibration().unwrap(), est, "the scan carries the holder's estimated calibration");
    let score = score_session(&session, &est, DetectorChoice::Tracking).unwrap();
    let dual = &score.metrics[2];
    println!("Dual-Cam on the realistic scan: AD {:.3} mm, MD {:.3} mm, recall {:.3}", dual.ad_mm, dual.md_mm, score.recall);
    let coverage = covariance_coverage(&score.pose_errors, FuseOptions::default().model_sigma);
    let fit_alone = covariance_coverage(&score.pose_errors, (0.0, 0.0));
    println!(
        "covariance on the realistic scan: of {} fused poses, inside the reported 95 % ellipsoid {:.3} (translation {:.3}, rotation {:.3}); the fit's alone {:.3}",
        score.pose_errors.len(),
        coverage[0],
        coverage[1],
        coverage[2],
        fit_alone[0]
    );

    let refined = dir.join("scan_refined.mcap");
    let models = std::env::current_dir().unwrap().join("../models");
    let text = run(
        &sibling("sonotrack-edge"),
        &["process", &scan.to_string_lossy(), "--out", &refined.to_string_lossy(), "--refine", &models.to_string_lossy()],
    );
    assert!(text.contains("refined (f32):"), "{text}");
    let eval = |file: &Path| -> serde_json::Value {
        let json = run(&sibling("sonotrack-host"), &["eval", &file.to_string_lossy(), "--json"]);
        serde_json::from_str(json.lines().last().unwrap()).unwrap()
    };
    let v = eval(&refined);
    println!("eval of the refined scan: {v}");
    let ad = v["trajectory"]["ad_mm"].as_f64().unwrap();
    // The cameras' poses alone, evaluated the same way.
    let tracked = dir.join("scan_tracked.mcap");
    run(&sibling("sonotrack-edge"), &["process", &scan.to_string_lossy(), "--out", &tracked.to_string_lossy()]);
    let cam = eval(&tracked);
    println!("eval of the cameras' poses: {cam}");
    let cam_ad = cam["trajectory"]["ad_mm"].as_f64().unwrap();
    let dice = v["reconstruction"]["dice"].as_f64().unwrap();

    // Measured on these seeds (README): fx/fy within 0.075 %, hand-eye 0.28/0.34 deg and
    // 0.34/0.20 mm, image plane 0.11 mm, latency -1.9/+2.4/+5.2 ms; Dual-Cam AD 0.238 mm, MD
    // 0.830 mm, recall 0.993; 1.000 of the 300 fused poses inside their reported 95 % ellipsoid
    // (the fit's covariance alone: 0.000); refined AD 0.196 mm against the cameras' 0.236 mm
    // (host eval), Dice 0.59, HD_surf 1.03 mm. The limits leave room for another CPU's float
    // rounding, not for a change that makes the pipeline worse.
    for (name, c) in &a.cameras {
        assert!(c.fx_pct.abs() < 0.3 && c.fy_pct.abs() < 0.3, "{name}: {c:?}");
        assert!(c.hand_eye_deg < 0.6 && c.hand_eye_mm < 0.7, "{name}: {c:?}");
    }
    assert!(a.image_plane_mean_mm < 0.25, "{a:?}");
    for (l, limit) in a.latency_ms.iter().zip([4.0, 5.0, 8.0]) {
        assert!(l.abs() < limit, "{a:?}");
    }
    assert!(dual.ad_mm < 0.5 && dual.md_mm < 1.5, "{dual:?}");
    assert!(score.recall > 0.95, "recall {}", score.recall);
    assert!(coverage[0] > 0.85 && fit_alone[0] < 0.2, "covariance coverage {coverage:?}, the fit's alone {fit_alone:?}");
    assert!(ad < cam_ad, "the refinement must win on the realistic scan: AD {ad} against the cameras' {cam_ad}");
    assert!(dice > 0.45 && v["reconstruction"]["hd_surf_mm"].as_f64().unwrap() < 1.5, "{v}");
    std::fs::remove_dir_all(&dir).ok();
}
