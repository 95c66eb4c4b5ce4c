//! The calibration chain on simulated sessions of one holder built to tolerance: a board sweep
//! (intrinsics, hand-eye), a bead scan (image to probe) and a scan with wrong latency offsets
//! (temporal), each command run as a user runs it, the result compared with the truth.

use std::path::{Path, PathBuf};
use std::process::Command;

use sonotrack_calibration::accuracy::Accuracy;
use sonotrack_hil_tests::holder::HolderPlan;
use sonotrack_hil_tests::realism::{Realism, Source};
use sonotrack_hil_tests::session::{simulate, TRUE_CALIBRATION_ATTACHMENT};
use sonotrack_shared::calibration::Calibration;
use sonotrack_shared::session::Session;

/// Lengths of the three recordings, s.
pub struct Scale {
    pub board_s: f64,
    pub target_s: f64,
    pub motion_s: f64,
}

pub const HOLDER_SEED: u64 = 5;

/// Writes the three sessions into `dir` (kept if they exist and `reuse`), rendered with the
/// error sources of `realism` (its calibration source does not apply: this is the calibration).
pub fn sessions(dir: &Path, scale: &Scale, seed: u64, reuse: bool, realism: &Realism) -> [PathBuf; 3] {
    std::fs::create_dir_all(dir).unwrap();
    let mut realism = realism.clone();
    realism.turn_off(Source::Calibration);
    let plan =
        HolderPlan { holder_seed: HOLDER_SEED, seed, board_s: scale.board_s, target_s: scale.target_s, motion_s: scale.motion_s, realism };
    let mut out = Vec::new();
    for (name, cfg) in plan.configs() {
        let path = dir.join(format!("{name}.mcap"));
        if !(reuse && path.exists()) {
            simulate(&cfg, &path, None).unwrap();
        }
        out.push(path);
    }
    out.try_into().unwrap()
}

/// Runs `sonotrack-calib` with `args`; its stdout, or a panic with everything it said.
pub fn calib(bin: &str, args: &[&str]) -> String {
    let out = Command::new(bin).args(args).output().unwrap();
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "sonotrack-calib {}: {text}", args.join(" "));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The four commands in order, each starting from the last one's file; the final calibration,
/// the truth and everything the commands printed.
pub fn chain(bin: &str, s: &[PathBuf; 3], dir: &Path) -> (Calibration, Calibration, String) {
    let p = |n: &str| dir.join(n).to_string_lossy().into_owned();
    let (board, target, motion) = (s[0].to_string_lossy(), s[1].to_string_lossy(), s[2].to_string_lossy());
    let out = p("out");
    let mut log = String::new();
    log += &calib(bin, &["intrinsics", "--session", &board, "--write", &p("1_intrinsics.toml"), "--out-dir", &out]);
    log += &calib(
        bin,
        &["hand-eye", "--session", &board, "--calibration", &p("1_intrinsics.toml"), "--write", &p("2_hand_eye.toml"), "--out-dir", &out],
    );
    log += &calib(
        bin,
        &["image-to-probe", "--session", &target, "--calibration", &p("2_hand_eye.toml"), "--write", &p("3_image.toml"), "--out-dir", &out],
    );
    log += &calib(
        bin,
        &["temporal", "--session", &motion, "--calibration", &p("3_image.toml"), "--write", &p("4_temporal.toml"), "--out-dir", &out],
    );
    let est = Calibration::load(&dir.join("4_temporal.toml")).unwrap();
    let session = Session::open(&s[0]).unwrap();
    let text = String::from_utf8(session.attachment(TRUE_CALIBRATION_ATTACHMENT).unwrap().data.clone()).unwrap();
    let truth = Calibration::from_toml_str(&text, TRUE_CALIBRATION_ATTACHMENT).unwrap();
    (est, truth, log)
}

/// The accuracy table, one line per figure, with the goal beside each.
pub fn table(a: &Accuracy, rms: &[(String, f64)]) -> Vec<String> {
    let mut lines = vec![format!("{:<34} {:>10} {:>10}  goal", "figure", "left", "right")];
    let cam =
        |f: &dyn Fn(&sonotrack_calibration::accuracy::CameraErrors) -> f64| -> Vec<f64> { a.cameras.iter().map(|c| f(&c.1)).collect() };
    for (name, v, goal) in [
        ("fx error (%)", cam(&|c| c.fx_pct), "|e| <= 0.2"),
        ("fy error (%)", cam(&|c| c.fy_pct), "|e| <= 0.2"),
        ("cx error (px)", cam(&|c| c.cx_px), ""),
        ("cy error (px)", cam(&|c| c.cy_px), ""),
        ("reprojection RMS (px)", rms.iter().map(|r| r.1).collect(), "<= 0.15"),
        ("hand-eye rotation error (deg)", cam(&|c| c.hand_eye_deg), "<= 0.1"),
        ("hand-eye translation error (mm)", cam(&|c| c.hand_eye_mm), "<= 0.3"),
    ] {
        lines.push(format!("{name:<34} {:>10.4} {:>10.4}  {goal}", v[0], v[1]));
    }
    lines.push(format!(
        "{:<34} {:>10.4} {:>10}  <= 0.5 (max {:.4})",
        "image-to-probe point error (mm)", a.image_plane_mean_mm, "", a.image_plane_max_mm
    ));
    for (name, v) in [
        ("latency error cam_right (ms)", a.latency_ms[0]),
        ("latency error us (ms)", a.latency_ms[1]),
        ("latency error tracker (ms)", a.latency_ms[2]),
    ] {
        lines.push(format!("{name:<34} {v:>10.3} {:>10}  |e| <= 2", ""));
    }
    lines
}

/// The reprojection RMS each camera's intrinsics printed.
pub fn intrinsics_rms(log: &str) -> Vec<(String, f64)> {
    log.lines()
        .filter_map(|l| {
            let (name, rest) = l.split_once(": reprojection RMS ")?;
            Some((name.to_string(), rest.split_whitespace().next()?.parse().ok()?))
        })
        .collect()
}
