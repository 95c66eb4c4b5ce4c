//! `sonotrack-edge process` end to end on a simulated session: the written file passes the
//! reference readers, every ultrasound frame gets a pose or a reason, and the camera branch's
//! poses agree with ground truth (the small version of `bench-tracking`).

use std::path::Path;
use std::process::Command;

use sonotrack_edge::bench::score_session;
use sonotrack_edge::process::recorded_rate_hz;
use sonotrack_hil_tests::motion::Pattern;
use sonotrack_hil_tests::schedule::SimConfig;
use sonotrack_hil_tests::session::simulate;
use sonotrack_shared::session::msgs::{PoseStamped, PoseWithCovarianceStamped, TrackingQuality};
use sonotrack_shared::session::{topics, Session, SessionReader};
use sonotrack_vision::recorded::{detect_session, DetectorChoice};
use sonotrack_vision::track::{track, TrackingConfig};

#[test]
fn process_writes_poses_for_every_ultrasound_frame_and_they_are_accurate() {
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(300));
    let dir = std::env::temp_dir().join(format!("sonotrack-process-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let input = dir.join("c.mcap");
    let output = dir.join("c_tracked.mcap");
    let mut cfg = SimConfig::new(Pattern::C, 41, 4.0);
    cfg.drop_rate = 0.02;
    simulate(&cfg, &input, None).unwrap();
    let bin = env!("CARGO_BIN_EXE_sonotrack-edge");
    let out = Command::new(bin).arg("process").arg(&input).arg("--out").arg(&output).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}{}", String::from_utf8_lossy(&out.stderr));

    let check = Command::new("python3")
        .arg(std::env::current_dir().unwrap().join("../hil_tests/tools/check_session.py"))
        .arg(&output)
        .arg("--require")
        .args([
            topics::VIEW_POSE_LEFT,
            topics::VIEW_POSE_RIGHT,
            topics::IMAGE_POSE,
            topics::IMAGE_CENTRE_POSE,
            topics::PROBE_POSE,
            topics::TRACKING_QUALITY,
            topics::US_IMAGE,
        ])
        .output()
        .unwrap();
    assert!(check.status.success(), "{}", String::from_utf8_lossy(&check.stdout));

    let s = Session::open(&output).unwrap();
    let us = s.raw(topics::US_IMAGE).count();
    let images = s.decode::<PoseStamped>(topics::IMAGE_POSE).unwrap();
    let quality = s.decode::<TrackingQuality>(topics::TRACKING_QUALITY).unwrap();
    let image_quality: Vec<_> = quality.iter().filter(|(_, q)| q.source == "image").collect();
    assert_eq!(image_quality.len(), us, "one quality record per ultrasound frame");
    assert_eq!(images.len(), image_quality.iter().filter(|(_, q)| q.valid).count());
    assert!(images.len() + 3 >= us, "{} of {us} frames have a pose", images.len());
    assert!(image_quality.iter().all(|(_, q)| q.valid || !q.reason.is_empty()), "an invalid pose says why");
    // The input is all still there.
    let input_session = Session::open(&input).unwrap();
    assert_eq!(
        s.messages.len() - input_session.messages.len(),
        images.len() * 2
            + quality.len()
            + s.raw(topics::PROBE_POSE).count()
            + s.raw(topics::VIEW_POSE_LEFT).count()
            + s.raw(topics::VIEW_POSE_RIGHT).count()
    );

    serial_replay_sends_every_frame(&output, us, images.len());
    the_streamed_poses_are_the_whole_session_tracking(&input, &s);

    let cal = s.calibration().unwrap();
    let score = score_session(&input_session, &cal, DetectorChoice::Tracking).unwrap();
    let [left, right, dual] = &score.metrics;
    println!(
        "L AD {:.3} MD {:.3}, R AD {:.3} MD {:.3}, Dual AD {:.3} MD {:.3}; achieved {:.3} mm, CRLB {:.3} mm",
        left.ad_mm, left.md_mm, right.ad_mm, right.md_mm, dual.ad_mm, dual.md_mm, score.achieved_rms_mm, score.crlb_rms_mm
    );
    assert!(dual.ad_mm < 0.5 && dual.md_mm < 1.5, "{dual:?}");
    assert!(dual.ad_mm < left.ad_mm && dual.ad_mm < right.ad_mm, "both views beat either one");
    // The bound is computed and below what the detected corners achieve (their errors are not
    // the white noise the bound assumes).
    assert!(score.crlb_rms_mm > 0.0 && score.crlb_rms_mm < score.achieved_rms_mm, "{} vs {}", score.achieved_rms_mm, score.crlb_rms_mm);
    // On the true corners what is left is the fusion's own model error (tremor within the two
    // unsynchronised frames, the auto-exposure the calibration does not know): measured 0.029 mm
    // on bench sessions, below the detected corners' figure.
    let perfect = score_session(&input_session, &cal, DetectorChoice::Truth).unwrap();
    println!("on the true corners: Dual AD {:.3} mm, achieved {:.3} mm", perfect.metrics[2].ad_mm, perfect.achieved_rms_mm);
    assert!(perfect.achieved_rms_mm < 0.05 && perfect.achieved_rms_mm < score.achieved_rms_mm, "{}", perfect.achieved_rms_mm);
    std::fs::remove_dir_all(&dir).ok();
}

/// `process` streams the recording; its image and probe poses must be exactly what tracking
/// the whole session at once (detections of every frame, then [`track`]) gives.
fn the_streamed_poses_are_the_whole_session_tracking(input: &Path, processed: &Session) {
    let session = Session::open(input).unwrap();
    let cal = session.calibration().unwrap();
    let fps = recorded_rate_hz(&SessionReader::open(input).unwrap(), topics::CAM_LEFT_COMPRESSED).unwrap().unwrap();
    // 30 fps give or take the crystal; the meter may name it 29.97 (NTSC), as the live nodes do.
    assert!((fps - 30.0).abs() < 0.05, "the simulator's cameras run at 30 fps, measured {fps}");
    let cfg = TrackingConfig::from_calibration(&cal, fps);
    let detected = detect_session(&session, &cal, DetectorChoice::Tracking, None).unwrap();
    let us = sonotrack_edge::recording::us_captures(&session).unwrap();
    let whole = track(&cfg, &detected.frames, &us);
    let streamed: Vec<_> = processed.decode::<PoseStamped>(topics::IMAGE_POSE).unwrap().into_iter().map(|(_, p)| p).collect();
    let batch: Vec<_> = whole.images.iter().filter_map(|i| i.t_board_image.map(|p| (i.capture, p))).collect();
    assert_eq!(streamed.len(), batch.len());
    for (s, (t, p)) in streamed.iter().zip(&batch) {
        assert_eq!(s.header.stamp, *t);
        let d = s.pose.inverse() * p;
        assert!(d.translation.vector.norm() < 1e-9 && d.rotation.angle() < 1e-9, "image pose at {t}: {d}");
    }
    let fused = processed.decode::<PoseWithCovarianceStamped>(topics::PROBE_POSE).unwrap();
    let batch_fused: Vec<_> = whole.fused.iter().filter_map(|f| f.estimate.as_ref().map(|e| (f.t, e.t_board_probe))).collect();
    assert_eq!(fused.len(), batch_fused.len());
    for ((_, s), (t, p)) in fused.iter().zip(&batch_fused) {
        // Through the file's quaternion: equal to rounding.
        let d = s.pose.inverse() * p;
        assert!(s.header.stamp == *t && d.translation.vector.norm() < 1e-9 && d.rotation.angle() < 1e-9, "fused pose at {t}: {d}");
    }
    // New messages are merged into the input in log-time order.
    let times: Vec<i64> = processed.messages.iter().map(|m| m.log_time).collect();
    assert!(times.windows(2).all(|w| w[0] <= w[1]), "the processed file is in log-time order");
}

/// `serial-replay` of the tracked file into one end of a pseudo-terminal pair: every US frame's
/// pose arrives on the other, the valid ones as many as the file has image poses.
fn serial_replay_sends_every_frame(tracked: &Path, us_frames: usize, valid_frames: usize) {
    use serialport::SerialPort;
    use sonotrack_shared::wire::{FrameDecoder, Message};
    let (mut master, slave) = serialport::TTYPort::pair().expect("a pseudo-terminal pair");
    master.set_timeout(std::time::Duration::from_millis(50)).unwrap();
    let port = slave.name().expect("the pty's path");
    let bin = env!("CARGO_BIN_EXE_sonotrack-edge");
    let mut child = Command::new(bin).arg("serial-replay").arg(tracked).args(["--port", &port, "--speed", "max"]).spawn().unwrap();
    let mut decoder = FrameDecoder::new();
    let (mut poses, mut valid) = (0, 0);
    let mut buf = [0u8; 4096];
    let begun = std::time::Instant::now();
    while begun.elapsed() < std::time::Duration::from_secs(30) {
        let n = std::io::Read::read(&mut master, &mut buf).unwrap_or(0);
        for &b in &buf[..n] {
            if let Some(Ok(Message::ImagePose(p))) = decoder.push(b) {
                poses += 1;
                valid += usize::from(p.valid);
            }
        }
        if n == 0 && child.try_wait().unwrap().is_some() {
            break;
        }
    }
    assert!(child.wait().unwrap().success());
    assert_eq!((poses, valid), (us_frames, valid_frames));
    assert_eq!(decoder.stats.damaged(), 0);
}

#[test]
fn process_reports_a_session_without_cameras() {
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(300));
    let dir = std::env::temp_dir().join(format!("sonotrack-process-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bin = env!("CARGO_BIN_EXE_sonotrack-edge");
    let talker = std::env::current_dir().unwrap().join("../testdata/rosbag2/talker.mcap");
    let out = Command::new(bin).arg("process").arg(&talker).arg("--out").arg(dir.join("x.mcap")).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("calibration.toml"), "{}", String::from_utf8_lossy(&out.stderr));
    // Nothing tracked in it to send, and a speed that is not one.
    let out = Command::new(bin).arg("serial-replay").arg(&talker).args(["--port", "/dev/null"]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("talker.mcap") && err.contains("not a tracked recording"), "{err}");
    let out = Command::new(bin).arg("serial-replay").arg(&talker).args(["--port", "/dev/null", "--speed", "fast"]).output().unwrap();
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("--speed fast"));
    std::fs::remove_dir_all(&dir).ok();
}
