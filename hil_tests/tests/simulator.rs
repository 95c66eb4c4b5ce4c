//! The simulator against its contract: the session layout read by the reference Python readers
//! and by our own reader, ground truth that matches the recorded streams, determinism, and the
//! physics checks (corner geometry, speckle decorrelation, vessel masks).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use sonotrack_hil_tests::checks;
use sonotrack_hil_tests::motion::Pattern;
use sonotrack_hil_tests::schedule::SimConfig;
use sonotrack_hil_tests::session::{schedule, simulate, World, SESSION_T0_NS};
use sonotrack_hil_tests::ultrasound::{render_us, Content};
use sonotrack_shared::session::msgs::*;
use sonotrack_shared::session::{topics, Session};

fn scratch() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sonotrack-sim-tests-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// One short session shared by the tests that only read it.
fn session_file() -> &'static Path {
    static FILE: OnceLock<PathBuf> = OnceLock::new();
    FILE.get_or_init(|| {
        let path = scratch().join("zigzag_5.mcap");
        let mut cfg = SimConfig::new(Pattern::Zigzag, 5, 2.0);
        cfg.drop_rate = 0.03;
        simulate(&cfg, &path, None).unwrap();
        path
    })
}

#[test]
fn every_topic_passes_the_reference_readers() {
    let out = Command::new("python3")
        .arg(std::env::current_dir().unwrap().join("tools/check_session.py"))
        .arg(session_file())
        .arg("--require")
        .args(topics::SIMULATED)
        .output()
        .expect("python3 runs");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}{}", String::from_utf8_lossy(&out.stderr));
    assert!(text.contains(", 0 failures"), "{text}");
    assert!(!text.contains("NOT MONOTONIC"), "{text}");
}

#[test]
fn streams_rates_drops_and_attachments() {
    let s = Session::open(session_file()).unwrap();
    let counts = s.topic_counts();
    for t in topics::SIMULATED {
        assert!(counts.get(*t).copied().unwrap_or(0) > 0, "{t}: {counts:?}");
    }
    // 2 s at 30 fps, 3 % dropped: frames are counted by sequence gaps, never hidden.
    for topic in [topics::CAM_LEFT_COMPRESSED, topics::CAM_RIGHT_COMPRESSED, topics::US_IMAGE] {
        let seqs: Vec<u32> = s.raw(topic).map(|m| m.sequence).collect();
        let expected = seqs.last().unwrap() - seqs[0] + 1;
        assert!((58..=61).contains(&(expected as usize)) || seqs[0] > 0, "{topic}: {expected}");
        assert!(seqs.windows(2).all(|w| w[1] > w[0]), "{topic} sequences increase");
        let recorded = seqs.len() as u32;
        assert!(recorded <= expected && recorded + 8 >= expected, "{topic}: {recorded} of {expected}");
    }
    let tracker = counts[topics::TRACKER_PROBE_POSE];
    assert!((220..=241).contains(&tracker), "{tracker}");
    let cal = s.calibration().unwrap();
    assert_eq!(cal.cameras["left"].width, 640);
    let gt = s.attachment("ground_truth.toml").expect("ground truth attached");
    let gt: toml::Value = toml::from_str(std::str::from_utf8(&gt.data).unwrap()).unwrap();
    assert_eq!(gt["timing"]["us_latency_ns"].as_integer(), Some(cal.latency_ns.us));
    // Camera MJPEG as real UVC cameras send it: colour JPEG, 4:2:0.
    let jpg = s.decode::<CompressedImage>(topics::CAM_LEFT_COMPRESSED).unwrap();
    assert_eq!(jpg[0].1.format, "jpeg");
    assert_eq!(&jpg[0].1.data[..2], &[0xff, 0xd8]);
    let decoded =
        opencv::imgcodecs::imdecode(&opencv::core::Vector::from_slice(&jpg[0].1.data), opencv::imgcodecs::IMREAD_UNCHANGED).unwrap();
    use opencv::prelude::*;
    assert_eq!((decoded.cols(), decoded.rows(), decoded.channels()), (640, 480, 3));
}

#[test]
fn stamps_follow_the_devices_and_ground_truth_pairs_with_frames() {
    let s = Session::open(session_file()).unwrap();
    let cal = s.calibration().unwrap();
    let gt_img: BTreeMap<u32, i64> =
        s.decode::<PoseStamped>(topics::GT_IMAGE_POSE).unwrap().iter().map(|(m, p)| (m.sequence, p.header.stamp)).collect();
    for (m, img) in s.decode::<Image>(topics::US_IMAGE).unwrap() {
        // The grabber stamps arrival (publish_time); capture = arrival - calibrated latency.
        assert_eq!(img.header.stamp, m.publish_time - cal.latency_ns.us);
        let truth = gt_img[&m.sequence];
        assert!((img.header.stamp - truth).abs() < 4_000_000, "capture estimate within the grabber's jitter");
        assert!(m.log_time > truth + 80_000_000, "a B-mode frame reaches the recorder ~83 ms after capture");
        assert_eq!((img.width, img.height, img.encoding.as_str()), (256, 256, "mono8"));
    }
    let labels = s.decode::<Image>(topics::GT_US_LABEL).unwrap();
    assert!(labels.iter().any(|(_, l)| l.data.contains(&255)), "vessels are in view");
    let gt_cam: BTreeMap<u32, i64> =
        s.decode::<PoseStamped>(topics::GT_CAM_LEFT_POSE).unwrap().iter().map(|(m, p)| (m.sequence, p.header.stamp)).collect();
    for (m, c) in s.decode::<CompressedImage>(topics::CAM_LEFT_COMPRESSED).unwrap() {
        let start_of_exposure = gt_cam[&m.sequence];
        assert!((c.header.stamp - start_of_exposure).abs() < 1_000_000, "UVC stamps the start of exposure");
    }
    let corners = s.decode::<TagCorners>(topics::GT_CAM_RIGHT_CORNERS).unwrap();
    let visible: usize = corners[0].1.visible.iter().map(|&v| v as usize).sum();
    assert!(visible > 100 && corners[0].1.visible.contains(&0), "many corners seen, some hidden: {visible}");
    // The tracker: noisy, on its own clock, but the same motion.
    let tr = s.decode::<PoseStamped>(topics::TRACKER_PROBE_POSE).unwrap();
    assert_eq!(tr[0].1.header.frame_id, "tracker");
    assert!(tr.iter().all(|(m, p)| p.header.stamp == m.publish_time - cal.latency_ns.tracker));
    let phantom = s.decode::<TextDocument>(topics::GT_PHANTOM).unwrap();
    assert!(phantom[0].1.text.contains("radial_artery"));
}

#[test]
fn the_same_seed_gives_the_same_file() {
    let dir = scratch();
    let cfg = SimConfig::new(Pattern::Backforth, 3, 0.4);
    let (a, b) = (dir.join("a.mcap"), dir.join("b.mcap"));
    simulate(&cfg, &a, None).unwrap();
    simulate(&cfg, &b, None).unwrap();
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    let other = SimConfig::new(Pattern::Backforth, 4, 0.4);
    simulate(&other, &b, None).unwrap();
    assert_ne!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}

#[test]
fn noise_free_renders_put_every_corner_within_a_tenth_of_a_pixel() {
    let mut cfg = SimConfig::new(Pattern::S, 7, 3.0);
    cfg.samples = 64;
    let world = World::new(&cfg).unwrap();
    let sched = schedule(&world);
    for cam in 0..2 {
        let events: Vec<_> = sched.cameras[cam].iter().step_by(40).take(2).cloned().collect();
        for frozen in [true, false] {
            let c = checks::corner_projection_error(&world, &events, frozen).unwrap();
            assert!(c.corners > 150, "cam {cam}: {} corners measured", c.corners);
            assert!(c.rms_px < 0.05 && c.max_px < 0.1, "cam {cam} frozen {frozen}: {c:?}");
        }
    }
}

#[test]
fn speckle_decorrelates_with_elevational_distance_as_predicted() {
    let world = World::new(&SimConfig::new(Pattern::Linear, 2, 5.0)).unwrap();
    let bases: Vec<_> = [0.5, 2.0, 3.5].iter().map(|s| world.image_at(SESSION_T0_NS + (s * 1e9) as i64)).collect();
    let curve = checks::speckle_correlation(&world.us, &world.phantom, &bases, &[0.0, 0.25, 0.5, 0.75, 1.0, 1.5]);
    for p in &curve {
        assert!((p.measured - p.predicted).abs() < 0.05, "{p:?}");
    }
    assert!(curve[2].measured < 0.6 && curve[2].measured > 0.4, "half-correlation near 0.5 mm: {:?}", curve[2]);
    // The same pose gives the same image.
    let a = render_us(&world.us, &bases[0], &world.phantom, Content::Anatomy, 9);
    let b = render_us(&world.us, &bases[0], &world.phantom, Content::Anatomy, 9);
    assert_eq!(a.pixels, b.pixels);
}

#[test]
fn vessel_masks_match_the_tubes_cut_by_the_image_plane() {
    let world = World::new(&SimConfig::new(Pattern::C, 8, 10.0)).unwrap();
    let sched = schedule(&world);
    let mut cuts = 0;
    for e in sched.us.iter().step_by(25) {
        let t = world.image_at(e.capture);
        let f = render_us(&world.us, &t, &world.phantom, Content::Anatomy, 0);
        for m in checks::mask_against_phantom(&f.mask, &world.us, &world.phantom, &t) {
            assert!(m.centroid_error_mm < 0.1, "{m:?}");
            assert!((m.area_mm2 / m.predicted_area_mm2 - 1.0).abs() < 0.08, "{m:?}");
            cuts += 1;
        }
    }
    assert!(cuts >= 10, "{cuts} vessel cuts checked");
}

#[test]
fn the_command_line_reports_bad_input() {
    let bin = env!("CARGO_BIN_EXE_sonotrack-sim");
    let out = Command::new(bin).args(["--pattern", "spiral", "--out", "/tmp/x.mcap"]).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("spiral"));
    let out = Command::new(bin).args(["--duration-s=-3", "--out"]).arg(scratch().join("neg.mcap")).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("duration"), "{}", String::from_utf8_lossy(&out.stderr));
    let out = Command::new(bin).args(["--out", "/proc/forbidden/x.mcap"]).output().unwrap();
    assert!(!out.status.success());
    let out = Command::new(bin).arg("--help").output().unwrap();
    assert!(String::from_utf8_lossy(&out.stdout).contains("--pattern"));
}

#[test]
fn opencv_aruco_reads_the_rendered_board_with_our_ids_and_corner_order() {
    use opencv::core::{Point2f, Vector};
    use opencv::prelude::*;
    let s = Session::open(session_file()).unwrap();
    let frames = s.decode::<CompressedImage>(topics::CAM_LEFT_COMPRESSED).unwrap();
    let truth = s.decode::<TagCorners>(topics::GT_CAM_LEFT_CORNERS).unwrap();
    let (m, jpg) = &frames[frames.len() / 2];
    let gt = &truth.iter().find(|(t, _)| t.sequence == m.sequence).unwrap().1;
    let img = opencv::imgcodecs::imdecode(&Vector::from_slice(&jpg.data), opencv::imgcodecs::IMREAD_GRAYSCALE).unwrap();
    let dict = opencv::aruco::get_predefined_dictionary(opencv::aruco::PREDEFINED_DICTIONARY_NAME::DICT_APRILTAG_36h11).unwrap();
    let mut corners = Vector::<Vector<Point2f>>::new();
    let mut ids = Vector::<i32>::new();
    let mut params = opencv::aruco::DetectorParameters::create().unwrap();
    params.set_corner_refinement_method(opencv::aruco::CORNER_REFINE_SUBPIX);
    let mut rejected = Vector::<Vector<Point2f>>::new();
    opencv::aruco::detect_markers(&img, &dict, &mut corners, &mut ids, &params, &mut rejected).unwrap();
    assert!(ids.len() >= 15, "OpenCV finds the board's tags: {}", ids.len());
    let mut errors = Vec::new();
    let mut bias = (0.0, 0.0);
    for (id, c) in ids.iter().zip(corners.iter()) {
        let k = gt.ids.iter().position(|&g| g as i32 == id).unwrap_or_else(|| panic!("tag {id} is not one the camera sees"));
        for (j, p) in c.iter().enumerate() {
            let (gx, gy) = (gt.corners[8 * k + 2 * j] as f64, gt.corners[8 * k + 2 * j + 1] as f64);
            let e = ((p.x as f64 - gx).powi(2) + (p.y as f64 - gy).powi(2)).sqrt();
            // A wrong corner order or a mirrored board would be tens of pixels off.
            assert!(e < 2.0, "tag {id} corner {j}: OpenCV {p:?} against truth ({gx}, {gy})");
            errors.push(e);
            bias.0 += p.x as f64 - gx;
            bias.1 += p.y as f64 - gy;
        }
    }
    // Same pixel-centre convention as OpenCV: no offset on average (a half-pixel slip would show).
    let n = errors.len() as f64;
    assert!((bias.0 / n).abs() < 0.1 && (bias.1 / n).abs() < 0.1, "mean offset ({}, {}) px", bias.0 / n, bias.1 / n);
    errors.sort_by(|a, b| a.total_cmp(b));
    assert!(errors[errors.len() / 2] < 0.6, "median corner error {} px", errors[errors.len() / 2]);
}
