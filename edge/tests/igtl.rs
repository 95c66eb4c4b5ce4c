//! `sonotrack-edge igtl-replay` against real OpenIGTLink clients: pyigtl's decoder reading every
//! message (each header's CRC-64 checked with crcmod), pyigtl's OpenIGTLinkClient as an
//! application uses it, and a third client that connects and never reads: the stream must reach
//! the other two whole, with the right matrices and pixels, and not wait for the third.

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Command, Stdio};

use sonotrack_hil_tests::motion::Pattern;
use sonotrack_hil_tests::schedule::SimConfig;
use sonotrack_hil_tests::session::simulate;
use sonotrack_shared::session::msgs::{Image, PoseStamped, PoseWithCovarianceStamped};
use sonotrack_shared::session::{topics, Session};

fn client_script() -> PathBuf {
    std::env::current_dir().unwrap().join("tests/support/igtl_client.py")
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn igtl_replay_serves_tracked_frames_to_pyigtl_and_a_stalled_client_does_not_hold_it() {
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(300));
    let dir = std::env::temp_dir().join(format!("sonotrack-igtl-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (input, tracked) = (dir.join("s.mcap"), dir.join("s_tracked.mcap"));
    simulate(&SimConfig::new(Pattern::S, 12, 3.0), &input, None).unwrap();
    let bin = env!("CARGO_BIN_EXE_sonotrack-edge");
    let out = Command::new(bin).arg("process").arg(&input).arg("--out").arg(&tracked).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));

    let mut server = Command::new(bin)
        .arg("igtl-replay")
        .arg(&tracked)
        .args(["--port", "0", "--speed", "max", "--wait-clients", "3"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = BufReader::new(server.stderr.take().unwrap());
    let mut first = String::new();
    stderr.read_line(&mut first).unwrap();
    // "OpenIGTLink on 127.0.0.1:PORT: N messages to send"
    let addr = first.split_whitespace().nth(2).expect(&first).trim_end_matches(':').to_string();
    let port = addr.rsplit(':').next().unwrap().to_string();
    let python = |args: &[&str]| {
        Command::new("python3").arg(client_script()).args(args).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap()
    };
    let raw = python(&["raw", "127.0.0.1", &port]);
    let app = python(&["client", "127.0.0.1", &port, "Image_Reference"]);
    let _stalled = std::net::TcpStream::connect(&addr).unwrap();

    let raw = raw.wait_with_output().unwrap();
    assert!(raw.status.success(), "{}", String::from_utf8_lossy(&raw.stderr));
    let app = app.wait_with_output().unwrap();
    assert!(app.status.success(), "{}", String::from_utf8_lossy(&app.stderr));
    let served = server.wait_with_output().unwrap();
    assert!(served.status.success());
    println!("{}", String::from_utf8_lossy(&served.stdout));

    // What the tracked file says the stream must be.
    let s = Session::open(&tracked).unwrap();
    let cal = s.calibration().unwrap();
    let [sx, sy] = cal.ultrasound.pixel_spacing_mm;
    let poses: Vec<(i64, nalgebra::Isometry3<f64>)> = {
        let mut v: Vec<_> =
            s.decode::<PoseStamped>(topics::IMAGE_POSE).unwrap().into_iter().map(|(_, p)| (p.header.stamp, p.pose)).collect();
        v.sort_by_key(|p| p.0);
        v
    };
    let frames: std::collections::HashMap<i64, Image> =
        s.decode::<Image>(topics::US_IMAGE).unwrap().into_iter().map(|(_, i)| (i.header.stamp, i)).collect();
    let probe_poses = s.decode::<PoseWithCovarianceStamped>(topics::PROBE_POSE).unwrap().len();

    let messages: Vec<serde_json::Value> =
        String::from_utf8_lossy(&raw.stdout).lines().map(|l| serde_json::from_str(l).expect(l)).collect();
    assert!(messages.iter().all(|m| m["crc_ok"] == true), "every CRC-64 checks");
    let of = |kind: &str, device: &str| -> Vec<&serde_json::Value> {
        messages.iter().filter(|m| m["type"] == kind && m["device"] == device).collect()
    };
    let images = of("IMAGE", "Image_Reference");
    let image_transforms = of("TRANSFORM", "ImageToReference");
    assert_eq!(images.len(), poses.len(), "an IMAGE for every US frame with a pose");
    assert_eq!(image_transforms.len(), poses.len());
    assert_eq!(of("TRANSFORM", "ProbeToReference").len(), probe_poses);
    let status = of("STATUS", "Tracking");
    // A status first and at every change: OK if the first US frame has a pose (the first frames
    // can come before the camera poses begin, and have none), and OK once tracking runs.
    let first_has_pose = poses.first().map(|p| p.0) == frames.keys().min().copied();
    let first = if first_has_pose { (Some(1), Some("OK")) } else { (Some(13), Some("TrackingInvalid")) };
    assert_eq!((status[0]["code"].as_u64(), status[0]["name"].as_str()), first);
    assert!(status.iter().any(|s| s["name"] == "OK"), "{status:?}");
    // A TrackingState after every frame's pose, valid for exactly the frames sent, with the
    // fused pose's tags and uncertainty once there is one.
    let states: Vec<serde_json::Value> =
        of("STRING", "TrackingState").iter().map(|m| serde_json::from_str(m["string"].as_str().unwrap()).unwrap()).collect();
    assert!(states.len() >= images.len() && states.len() <= frames.len(), "{} states", states.len());
    assert_eq!(states.iter().filter(|s| s["valid"] == true).count(), images.len());
    let last = states.last().unwrap();
    assert!(last["tags"].as_array().unwrap().iter().any(|n| n.as_u64().unwrap() > 0) && last["sigma_mm"].as_f64().unwrap() > 0.0, "{last}");

    for ((t, pose), (img, tf)) in poses.iter().zip(images.iter().zip(&image_transforms)) {
        assert!(close(img["timestamp"].as_f64().unwrap(), *t as f64 * 1e-9, 1e-6));
        let frame = &frames[t];
        let sum: i64 = frame.data.iter().map(|&v| v as i64).sum();
        assert_eq!(img["pixel_sum"].as_i64(), Some(sum), "pixels at {t}");
        assert_eq!(img["shape"], serde_json::json!([1, frame.height, frame.width]));
        let first_row: Vec<i64> = frame.data[..frame.width as usize].iter().map(|&v| v as i64).collect();
        assert_eq!(img["first_row"], serde_json::json!(first_row));
        let r = pose.rotation.to_rotation_matrix();
        let m = |v: &serde_json::Value, i: usize, j: usize| v[i][j].as_f64().unwrap();
        for i in 0..3 {
            // The image's columns and rows at their spacing, and its origin at pixel (0, 0).
            assert!(close(m(&img["ijk_to_world"], i, 0), r[(i, 0)] * sx, 1e-5));
            assert!(close(m(&img["ijk_to_world"], i, 1), r[(i, 1)] * sy, 1e-5));
            assert!(close(m(&img["ijk_to_world"], i, 3), pose.translation.vector[i], 2e-3));
            for j in 0..3 {
                assert!(close(m(&tf["matrix"], i, j), r[(i, j)], 1e-6));
            }
            assert!(close(m(&tf["matrix"], i, 3), pose.translation.vector[i], 1e-3));
        }
    }
    // The application client ends holding the last frame.
    let last: serde_json::Value = serde_json::from_slice(&app.stdout).unwrap();
    assert_eq!(last["pixel_sum"], images.last().unwrap()["pixel_sum"], "{last}");
    assert_eq!(last["ijk_to_world"], images.last().unwrap()["ijk_to_world"]);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn igtl_replay_names_what_it_cannot_serve() {
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(300));
    let bin = env!("CARGO_BIN_EXE_sonotrack-edge");
    let talker = std::env::current_dir().unwrap().join("../testdata/rosbag2/talker.mcap");
    let out = Command::new(bin).arg("igtl-replay").arg(&talker).args(["--port", "0"]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("talker.mcap"), "{err}");
    // A port already taken.
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = taken.local_addr().unwrap().port().to_string();
    let dir = std::env::temp_dir().join(format!("sonotrack-igtl-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let input = dir.join("x.mcap");
    simulate(&SimConfig::new(Pattern::Linear, 3, 1.0), &input, None).unwrap();
    let tracked = dir.join("x_tracked.mcap");
    assert!(Command::new(bin).arg("process").arg(&input).arg("--out").arg(&tracked).output().unwrap().status.success());
    let out = Command::new(bin).arg("igtl-replay").arg(&tracked).args(["--port", &port]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains(&port), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}
