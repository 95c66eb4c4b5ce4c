//! Frame rates come from the frames, never a constant: a session whose cameras ran at 15 fps
//! (as a calibration sweep's do), replayed through `run`'s whole graph, is tracked and fused at
//! 15 fps, while its US stream (30 fps) sets the refinement's lag; each node says what it
//! measured in its report.

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::Duration;

use sonotrack_hil_tests::motion::Pattern;
use sonotrack_hil_tests::schedule::SimConfig;
use sonotrack_hil_tests::session::simulate;

fn report<'a>(summary: &'a serde_json::Value, node: &str) -> &'a serde_json::Value {
    let all = summary["reports"].as_array().expect("the run's summary lists its nodes' reports");
    &all.iter().find(|r| r[0] == node).unwrap_or_else(|| panic!("no {node} report in {summary}"))[1]
}

#[test]
fn a_15_fps_session_is_tracked_and_fused_at_15_fps() {
    let _watchdog = sonotrack_hil_tests::watchdog::arm(Duration::from_secs(300)).kills_on_failure();
    let dir: PathBuf = std::env::temp_dir().join(format!("sonotrack-frame-rate-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let input = dir.join("s15.mcap");
    let mut config = SimConfig::new(Pattern::Linear, 21, 4.0);
    config.cam_fps = 15.0;
    simulate(&config, &input, None).unwrap();

    let models = std::env::current_dir().unwrap().join("../models");
    let out = Command::new(env!("CARGO_BIN_EXE_sonotrack-edge"))
        .args(["run", "--replay"])
        .arg(&input)
        .args(["--speed", "1.0", "--refine"])
        .arg(&models)
        .arg("--run-dir")
        .arg(dir.join("nodes"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "run failed: {said}");
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();

    for tracker in ["tracker-left", "tracker-right"] {
        let r = report(&summary, tracker);
        assert_eq!(r["camera_fps"].as_f64(), Some(15.0), "{tracker}: {r}");
    }
    let fuser = report(&summary, "fuser");
    assert_eq!(fuser["camera_fps"].as_f64(), Some(15.0), "{fuser}");
    assert_eq!(fuser["camera_fps_measured"], true, "{fuser}");
    // Fused at 15 fps the two free-running cameras pair up: most groups hold both views (at a
    // 30 fps pairing tolerance of 20 ms, frames up to 33 ms apart would go alone).
    let (both, one) = (fuser["fused_both"].as_u64().unwrap(), fuser["fused_one"].as_u64().unwrap());
    assert!(both > 3 * one, "fused from both views {both}, from one {one}");
    assert!(fuser["image_poses_valid"].as_u64().unwrap() > 80, "{fuser}");

    let refine = report(&summary, "refine");
    assert_eq!(refine["us_fps"].as_f64(), Some(30.0), "{refine}");
    assert_eq!(refine["lag_frames"].as_u64(), Some(8), "{refine}");
    assert!(refine["refined"].as_u64().unwrap() > 80, "{refine}");
    // The stage timings add up to no more than the thread's CPU.
    let st = &refine["stages"];
    let parts: f64 = [
        "load_ms",
        "receive_ms",
        "preprocess_ms",
        "encoder_ms",
        "frame_graph_ms",
        "window_inputs_ms",
        "window_graph_ms",
        "publish_ms",
        "other_ms",
    ]
    .iter()
    .map(|k| st[k].as_f64().unwrap_or_else(|| panic!("no {k} in {st}")))
    .sum();
    let thread = st["thread_ms"].as_f64().unwrap();
    assert!(st["encoder_ms"].as_f64().unwrap() > 0.0 && (parts - thread).abs() <= 0.01 * thread + 0.5, "{st}");
    std::fs::remove_dir_all(&dir).ok();
}
