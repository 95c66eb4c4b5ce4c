//! The refine node on the bus against `process --refine` on the same recording: `replay` feeds
//! the frames into shared memory, two `tracker`s and the `fuser` give every US frame its
//! Dual-Cam and per-view poses, the `refine` node reads the US frames in place and refines; each
//! pose it publishes equals the one `process --refine` wrote for that frame.

use std::collections::HashMap;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use sonotrack_hil_tests::motion::Pattern;
use sonotrack_hil_tests::schedule::SimConfig;
use sonotrack_hil_tests::session::simulate;
use sonotrack_hil_tests::watchdog::{self, Watchdog};
use sonotrack_shared::session::msgs::{PoseStamped, TrackingQuality};
use sonotrack_shared::session::{topics, Session};

/// A node with its stderr in `DIR/NAME.log` (shown if the test's watchdog ends it), stdout piped.
fn spawn(bin: &str, args: &[&str], calibration: &Path, log: &Path, watchdog: &Watchdog) -> Child {
    watchdog.show_on_expiry(log);
    let stderr = std::fs::File::create(log).unwrap();
    Command::new(bin).args(args).arg("--calibration").arg(calibration).stdout(Stdio::piped()).stderr(stderr).spawn().unwrap()
}

/// Waits for `line` in a node's log, for up to a minute; fails at once if the node exits first.
fn wait_for_line(node: &mut Child, log: &Path, line: &str) {
    let until = Instant::now() + Duration::from_secs(60);
    let said = || std::fs::read_to_string(log).unwrap_or_default();
    while !said().lines().any(|l| l.starts_with(line)) {
        if let Some(status) = node.try_wait().unwrap() {
            panic!("{} exited ({status}) before saying {line:?}:\n{}", log.display(), said());
        }
        assert!(Instant::now() < until, "no {line:?} in {}", log.display());
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn refine_node_gives_the_poses_process_refine_gives() {
    let watchdog = watchdog::arm(Duration::from_secs(300)).kills_on_failure();
    let dir = std::env::temp_dir().join(format!("sonotrack-refine-node-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (input, refined) = (dir.join("c.mcap"), dir.join("c_refined.mcap"));
    simulate(&SimConfig::new(Pattern::C, 45, 3.0), &input, None).unwrap();
    let bin = env!("CARGO_BIN_EXE_sonotrack-edge");
    let models = std::env::current_dir().unwrap().join("../models");
    let out = Command::new(bin).arg("process").arg(&input).arg("--out").arg(&refined).arg("--refine").arg(&models).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));

    let log = |name: &str| dir.join(format!("{name}.log"));
    let mut trackers: Vec<Child> = ["left", "right"]
        .iter()
        .map(|cam| {
            let mut child = spawn(bin, &["tracker", "--camera", cam], &input, &log(cam), &watchdog);
            wait_for_line(&mut child, &log(cam), "listening");
            child
        })
        .collect();
    let fuser = spawn(bin, &["fuser"], &input, &log("fuser"), &watchdog);
    let models_arg = models.display().to_string();
    let refine = spawn(bin, &["refine", "--json", "--models", &models_arg], &input, &log("refine"), &watchdog);
    let replay = Command::new(bin).arg("replay").arg(&input).args(["--wait-subscribers", "4", "--speed", "1.0"]).output().unwrap();
    let said = String::from_utf8_lossy(&replay.stderr);
    assert!(replay.status.success() && !said.contains("miss the start"), "{said}");
    let refine = refine.wait_with_output().unwrap();
    let report = std::fs::read_to_string(log("refine")).unwrap();
    assert!(refine.status.success(), "{report}");
    for c in trackers.iter_mut() {
        assert!(c.wait().unwrap().success());
    }
    assert!(fuser.wait_with_output().unwrap().status.success(), "{}", std::fs::read_to_string(log("fuser")).unwrap());
    println!("{report}");
    let r: serde_json::Value = serde_json::from_str(report.lines().last().unwrap()).unwrap();
    assert_eq!(r["us_missed"], 0, "{report}");

    let s = Session::open(&refined).unwrap();
    let from_process: HashMap<i64, nalgebra::Isometry3<f64>> =
        s.decode::<PoseStamped>(topics::IMAGE_POSE).unwrap().into_iter().map(|(_, p)| (p.header.stamp, p.pose)).collect();
    let flags: HashMap<i64, bool> = s
        .decode::<TrackingQuality>(topics::TRACKING_QUALITY)
        .unwrap()
        .into_iter()
        .filter(|(_, q)| q.source == "refine")
        .map(|(_, q)| (q.header.stamp, q.valid))
        .collect();
    let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&refine.stdout).lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), s.raw(topics::US_IMAGE).count(), "every US frame refined or passed through");
    let (mut compared, mut refined_frames) = (0, 0);
    for l in &lines {
        let stamp = l["capture_ns"].as_i64().unwrap();
        assert_eq!(Some(&l["refined"].as_bool().unwrap()), flags.get(&stamp), "frame {stamp}: refined here and there");
        let Some(p) = l["t_board_image"].as_array() else {
            assert!(!from_process.contains_key(&stamp));
            continue;
        };
        let v: Vec<f64> = p.iter().map(|x| x.as_f64().unwrap()).collect();
        let q = from_process[&stamp];
        let dt = (nalgebra::Vector3::new(v[0], v[1], v[2]) - q.translation.vector).norm();
        let qv = q.rotation.coords;
        let dq = (0..4).map(|k| (v[3 + k] - qv[k]).abs()).fold(0.0, f64::max);
        assert!(dt < 1e-6 && dq < 1e-9, "frame {stamp}: {dt} mm, {dq} apart");
        compared += 1;
        refined_frames += l["refined"].as_bool().unwrap() as usize;
    }
    println!("{compared} poses equal to process --refine's, {refined_frames} of them refined");
    assert!(refined_frames > lines.len() / 2, "{refined_frames} of {}", lines.len());
    std::fs::remove_dir_all(&dir).ok();
}
