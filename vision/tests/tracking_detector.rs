//! The tracking detector on rendered frames: corners against the simulator's truth, on
//! noise-free renders and at the default noise and blur, and half-hidden tags kept out.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use sonotrack_hil_tests::camera::SensorOptions;
use sonotrack_hil_tests::motion::Pattern;
use sonotrack_hil_tests::schedule::SimConfig;
use sonotrack_hil_tests::session::{schedule, World};
use sonotrack_shared::image::GrayView;
use sonotrack_vision::detect::tracking::{SearchMode, TrackingDetector};

/// Corner errors (px) of the tracking detector over some frames of both cameras: of fully
/// visible tags, and of the reported tags that were partly hidden.
fn corner_errors(samples: usize, sensor: SensorOptions) -> (Vec<f64>, Vec<f64>, usize) {
    let mut cfg = SimConfig::new(Pattern::Zigzag, 17, 3.0);
    cfg.samples = samples;
    let world = World::new(&cfg).unwrap();
    let sched = schedule(&world);
    let (mut errors, mut hidden, mut reported) = (Vec::new(), Vec::new(), 0);
    for cam in 0..2 {
        let name = ["left", "right"][cam];
        let mut det = TrackingDetector::new(world.calibration.board(), world.calibration.cameras[name].pinhole()).unwrap();
        for e in sched.cameras[cam].iter().step_by(30).take(3) {
            let (frame, truth) = world.render_camera(e, &sensor).unwrap();
            let view = GrayView::packed(frame.width, frame.height, &frame.pixels).unwrap();
            // A prediction 1.5 mm and 0.3 deg off, as carrying the last poses forward gives.
            let t_board_cam = world.probe_at(e.exposure_start) * world.t_probe_cam[cam];
            let off = Isometry3::from_parts(
                Translation3::new(1.0, -1.0, 0.5),
                UnitQuaternion::from_scaled_axis(Vector3::new(0.3, -0.2, 0.1).normalize() * 0.3f64.to_radians()),
            );
            let (found, mode) = det.detect_tracked(&view, Some(&(t_board_cam * off))).unwrap();
            assert_eq!(mode, SearchMode::Tracked);
            for d in &found {
                let t = truth.iter().find(|t| t.id == d.id).expect("a reported tag is one the camera sees");
                reported += 1;
                let bucket = if t.visible.iter().all(|v| *v) { &mut errors } else { &mut hidden };
                for (c, g) in d.corners.iter().zip(&t.corners) {
                    bucket.push((c[0] - g.0).hypot(c[1] - g.1));
                }
            }
        }
    }
    (errors, hidden, reported)
}

fn rms(e: &[f64]) -> f64 {
    (e.iter().map(|v| v * v).sum::<f64>() / e.len() as f64).sqrt()
}

#[test]
fn noise_free_corners_within_a_tenth_of_a_pixel() {
    let (errors, hidden, reported) = corner_errors(16, SensorOptions::clean());
    println!("noise-free: {} corners, RMS {:.3} px; {} of {reported} tags partly hidden", errors.len(), rms(&errors), hidden.len() / 4);
    assert!(errors.len() > 400);
    assert!(rms(&errors) <= 0.1, "{}", rms(&errors));
}

#[test]
fn default_noise_and_blur_corners_within_a_quarter_pixel_and_half_hidden_tags_harmless() {
    let (errors, hidden, reported) = corner_errors(4, SensorOptions::default());
    let worst_hidden = hidden.iter().cloned().fold(0.0, f64::max);
    println!(
        "default noise: {} corners, RMS {:.3} px; {} of {reported} tags partly hidden, worst corner {worst_hidden:.3} px",
        errors.len(),
        rms(&errors),
        hidden.len() / 4
    );
    assert!(rms(&errors) <= 0.25, "{}", rms(&errors));
    // A tag the hand or the arm half covers mostly fails its checks; one that slips through is
    // at most a pixel or two off, which the pose's geometric check drops.
    assert!(worst_hidden < 2.0, "{hidden:?}");
}

/// With no prediction, the quad search finds the board in rendered frames at the default noise
/// and blur, at least as often as AprilTag 3 does on the same frames, with sub-pixel corners.
#[test]
fn full_frame_search_finds_what_apriltag_3_finds() {
    use sonotrack_vision::detect::apriltag3::AprilTag3Detector;
    use sonotrack_vision::detect::TagDetector;
    let mut cfg = SimConfig::new(Pattern::S, 23, 3.0);
    cfg.samples = 4;
    let world = World::new(&cfg).unwrap();
    let sched = schedule(&world);
    let mut at3 = AprilTag3Detector::tag36h11(2.0).unwrap();
    let (mut visible, mut ours_found, mut at3_found, mut errors) = (0, 0, 0, Vec::new());
    for cam in 0..2 {
        let name = ["left", "right"][cam];
        let mut det = TrackingDetector::new(world.calibration.board(), world.calibration.cameras[name].pinhole()).unwrap();
        for e in sched.cameras[cam].iter().step_by(20).take(4) {
            let (frame, truth) = world.render_camera(e, &SensorOptions::default()).unwrap();
            let view = GrayView::packed(frame.width, frame.height, &frame.pixels).unwrap();
            let (ours, mode) = det.detect_tracked(&view, None).unwrap();
            assert_eq!(mode, SearchMode::FullFrame);
            let theirs = at3.detect(&view).unwrap();
            for t in truth.iter().filter(|t| t.visible.iter().all(|v| *v)) {
                let side = (0..4).map(|k| (t.corners[k].0 - t.corners[(k + 1) % 4].0).hypot(t.corners[k].1 - t.corners[(k + 1) % 4].1));
                if side.fold(f64::MAX, f64::min) / 8.0 < 3.0 {
                    continue;
                }
                visible += 1;
                at3_found += theirs.iter().any(|d| d.id == t.id) as usize;
                if let Some(d) = ours.iter().find(|d| d.id == t.id) {
                    ours_found += 1;
                    for (c, g) in d.corners.iter().zip(&t.corners) {
                        errors.push((c[0] - g.0).hypot(c[1] - g.1));
                    }
                }
            }
            for d in &ours {
                assert!(truth.iter().any(|t| t.id == d.id), "tag {} is not in view", d.id);
            }
        }
    }
    println!("full frame: ours {ours_found}, AprilTag 3 {at3_found} of {visible} tags; corner RMS {:.3} px", rms(&errors));
    assert!(visible > 150);
    assert!(ours_found >= at3_found, "ours {ours_found}, AprilTag 3 {at3_found} of {visible}");
    assert!(rms(&errors) <= 0.25, "{}", rms(&errors));
}

/// Tracking from a prediction on realistic renders (defocus, glare, the hand's shadow, a warped
/// and misprinted board): the tags that do not verify near their prediction are searched for
/// afresh, so tracking finds at least what AprilTag 3 finds in the whole frame.
#[test]
fn tracking_on_realistic_frames_finds_what_apriltag_3_finds() {
    use sonotrack_hil_tests::realism::Realism;
    use sonotrack_vision::detect::apriltag3::AprilTag3Detector;
    use sonotrack_vision::detect::TagDetector;
    let mut cfg = SimConfig::new(Pattern::C, 31, 4.0).with_realism(Realism::realistic());
    cfg.samples = 4;
    let world = World::new(&cfg).unwrap();
    let sched = schedule(&world);
    let sensor = world.sensor();
    let mut at3 = AprilTag3Detector::tag36h11(2.0).unwrap();
    let (mut visible, mut ours_found, mut at3_found, mut errors) = (0, 0, 0, Vec::new());
    for cam in 0..2 {
        let name = ["left", "right"][cam];
        let mut det = TrackingDetector::new(world.calibration.board(), world.calibration.cameras[name].pinhole()).unwrap();
        for e in sched.cameras[cam].iter().step_by(15).take(8) {
            let (frame, truth) = world.render_camera(e, &sensor).unwrap();
            let view = GrayView::packed(frame.width, frame.height, &frame.pixels).unwrap();
            let t_board_cam = world.probe_at(e.exposure_start) * world.t_probe_cam[cam];
            let off = Isometry3::from_parts(
                Translation3::new(1.0, -1.0, 0.5),
                UnitQuaternion::from_scaled_axis(Vector3::new(0.3, -0.2, 0.1).normalize() * 0.3f64.to_radians()),
            );
            let (ours, mode) = det.detect_tracked(&view, Some(&(t_board_cam * off))).unwrap();
            assert_eq!(mode, SearchMode::Tracked);
            let theirs = at3.detect(&view).unwrap();
            for t in truth.iter().filter(|t| t.visible.iter().all(|v| *v)) {
                let side = (0..4).map(|k| (t.corners[k].0 - t.corners[(k + 1) % 4].0).hypot(t.corners[k].1 - t.corners[(k + 1) % 4].1));
                if side.fold(f64::MAX, f64::min) / 8.0 < 3.0 {
                    continue;
                }
                visible += 1;
                at3_found += theirs.iter().any(|d| d.id == t.id) as usize;
                if let Some(d) = ours.iter().find(|d| d.id == t.id) {
                    ours_found += 1;
                    for (c, g) in d.corners.iter().zip(&t.corners) {
                        errors.push((c[0] - g.0).hypot(c[1] - g.1));
                    }
                }
            }
        }
    }
    println!("realistic, tracked: ours {ours_found}, AprilTag 3 {at3_found} of {visible} tags; corner RMS {:.3} px", rms(&errors));
    assert!(visible > 300);
    assert!(ours_found >= at3_found, "ours {ours_found}, AprilTag 3 {at3_found} of {visible}");
    assert!(rms(&errors) <= 0.35, "{}", rms(&errors));
}
