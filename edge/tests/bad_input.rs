//! Frames of the wrong size, black frames and a board never seen: typed reasons and invalid
//! poses, counted, never a panic and never a pose made up.

use std::process::Command;

use sonotrack_edge::recording::us_captures;
use sonotrack_hil_tests::rig::{true_calibration, DeviceTiming};
use sonotrack_shared::session::msgs::{Header, Image, TrackingQuality};
use sonotrack_shared::session::{topics, Session, SessionWriter, CALIBRATION_ATTACHMENT};
use sonotrack_vision::recorded::{detect_session, DetectorChoice};
use sonotrack_vision::track::{track, TrackingConfig};

#[test]
fn bad_frames_give_reasons_and_invalid_poses() {
    let dir = std::env::temp_dir().join(format!("sonotrack-bad-input-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.mcap");
    let cal = true_calibration(&DeviceTiming::default());
    let mut w = SessionWriter::create(&path).unwrap();
    w.attach(CALIBRATION_ATTACHMENT, "application/toml", cal.to_toml_string().unwrap().as_bytes(), 0).unwrap();
    for k in 0..6i64 {
        let t = 1_000_000_000 + k * 33_333_333;
        // Left: a 320x240 camera where the calibration says 640x480. Right: black frames.
        w.write("/cam_left/image_raw", &Image::mono8(Header::new(t, "cam_left"), 320, 240, vec![128; 320 * 240]), t, t, Some(k as u32))
            .unwrap();
        w.write("/cam_right/image_raw", &Image::mono8(Header::new(t, "cam_right"), 640, 480, vec![0; 640 * 480]), t, t, Some(k as u32))
            .unwrap();
        w.write(topics::US_IMAGE, &Image::mono8(Header::new(t, "us_image"), 256, 256, vec![40; 256 * 256]), t, t, Some(k as u32)).unwrap();
    }
    w.finish().unwrap();

    let s = Session::open(&path).unwrap();
    let frames = detect_session(&s, &cal, DetectorChoice::Tracking, None).unwrap().frames;
    assert!(
        frames[0].iter().all(|f| f.error.as_deref().is_some_and(|e| e.contains("320x240") && e.contains("cameras.left"))),
        "{:?}",
        frames[0][0].error
    );
    assert!(frames[1].iter().all(|f| f.error.as_deref() == Some("frame is black")));
    let result = track(&TrackingConfig::from_calibration(&cal, 30.0), &frames, &us_captures(&s).unwrap());
    assert!(result.images.iter().all(|i| i.t_board_image.is_none() && !i.reason.is_empty()));
    assert!(result.fused.iter().all(|f| f.estimate.is_none()));

    // Through the command line: it finishes, says why, and writes no made-up pose.
    let out_path = dir.join("out.mcap");
    let out = Command::new(env!("CARGO_BIN_EXE_sonotrack-edge")).arg("process").arg(&path).arg("--out").arg(&out_path).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}{}", String::from_utf8_lossy(&out.stderr));
    assert!(text.contains("12 frames unreadable") && text.contains("ultrasound frames with a pose: 0 of 6"), "{text}");
    let o = Session::open(&out_path).unwrap();
    assert!(o.channel_by_topic(topics::IMAGE_POSE).is_none());
    let q = o.decode::<TrackingQuality>(topics::TRACKING_QUALITY).unwrap();
    assert!(q.iter().any(|(_, q)| q.source == "left" && q.reason.contains("320x240")));
    assert!(q.iter().filter(|(_, q)| q.source == "image").all(|(_, q)| !q.valid));
    std::fs::remove_dir_all(&dir).ok();
}
