//! PLUS's temporal calibration on PLUS's own water-tank recording: the tracker's lag and the
//! line found in each video frame against PLUS's baselines, and buffers that cannot calibrate
//! refused with what was wrong.
//!
//! `cargo test --release -p sonotrack-calibration --test plus_temporal -- --nocapture` shows
//! the figures.

use std::path::PathBuf;
use std::sync::OnceLock;
use std::time::Instant;

use sonotrack_calibration::plus_temporal::{plus_temporal, segment_line, ClipRect, PlusTemporalOptions};
use sonotrack_calibration::CalibError;
use sonotrack_host::plus::TrackedSequence;

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../testdata/plus").join(name)
}

fn video() -> &'static TrackedSequence {
    static V: OnceLock<TrackedSequence> = OnceLock::new();
    V.get_or_init(|| TrackedSequence::read(&data("WaterTankBottomTranslationVideoBuffer.igs.mha")).unwrap())
}

/// The tracker buffer: PLUS writes a buffer without images as `DimSize = 0 0 N`, read as N
/// frames of no pixels.
fn tracker() -> &'static TrackedSequence {
    static T: OnceLock<TrackedSequence> = OnceLock::new();
    T.get_or_init(|| {
        let sequence = TrackedSequence::read(&data("WaterTankBottomTranslationTrackerBuffer.igs.mha")).unwrap();
        assert_eq!((sequence.width, sequence.height, sequence.frames.len()), (0, 0, 5000));
        sequence
    })
}

/// An attribute of the baseline's root element, as a number.
fn baseline_attribute(file: &str, name: &str) -> f64 {
    let text = std::fs::read_to_string(data(file)).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    doc.root_element().attribute(name).unwrap_or_else(|| panic!("{file}: no {name}")).parse().unwrap()
}

#[test]
fn the_tracker_lag_is_plus_baseline_within_2_ms() {
    let (video, tracker) = (video(), tracker());
    let started = Instant::now();
    let r = plus_temporal(video, tracker, &PlusTemporalOptions::default()).unwrap();
    let took = started.elapsed();
    let baseline = "TemporalCalibrationResultsBaseline.xml";
    let plus_lag = baseline_attribute(baseline, "TrackerLagSec");
    let plus_error = baseline_attribute(baseline, "CalibrationError");
    let plus_max_error = baseline_attribute(baseline, "MaxCalibrationError");
    let diff_ms = (r.lag.tracker_lag_s - plus_lag) * 1e3;
    let lines = r.video.lines.iter().filter(|l| l.is_ok()).count();
    println!(
        "tracker lag: ours {:.7} s, PLUS {plus_lag} s, difference {diff_ms:+.3} ms (tracker signal {}inverted)",
        r.lag.tracker_lag_s,
        if r.lag.tracker_inverted { "" } else { "not " }
    );
    println!(
        "calibration error: ours {:.3}, PLUS {plus_error}; max: ours {:.3}, PLUS {plus_max_error}",
        r.lag.calibration_error, r.lag.max_calibration_error
    );
    println!(
        "video: a line in {lines} of {} frames, {} in the signal; tracker: {} samples along axis {:.3?}; lag computed in {:.3} s",
        r.video.lines.len(),
        r.video.signal.values.len(),
        r.tracker.signal.values.len(),
        r.tracker.axis.as_slice(),
        took.as_secs_f64()
    );
    assert!(diff_ms.abs() <= 2.0, "lag {:.4} s against PLUS's {plus_lag} s", r.lag.tracker_lag_s);
    // PLUS's own test allows its error figures to move by 1.
    assert!((r.lag.calibration_error - plus_error).abs() <= 1.0, "calibration error {}", r.lag.calibration_error);
    assert!((r.lag.max_calibration_error - plus_max_error).abs() <= 1.0, "max calibration error {}", r.lag.max_calibration_error);
    // What a caller plots: both normalised signals cover the video's span.
    assert_eq!(r.lag.video_normalised.values.len(), r.video.signal.values.len());
    assert!(r.lag.tracker_normalised.values.len() > r.video.signal.values.len());
    assert!(r.lag.fine.offsets_s.len() > 100 && r.lag.coarse.offsets_s.len() >= 10);
}

/// PLUS's per-frame lines: index -> (origin, direction), `None` where it found none.
fn baseline_lines() -> Vec<Option<([f64; 2], [f64; 2])>> {
    let text = std::fs::read_to_string(data("LineSegmentationResultsBaseline.xml")).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    let pair = |s: &str| -> [f64; 2] {
        let v: Vec<f64> = s.split_whitespace().map(|x| x.parse().unwrap()).collect();
        [v[0], v[1]]
    };
    let mut lines = Vec::new();
    for frame in doc.root_element().children().filter(|n| n.has_tag_name("Frame")) {
        let index: usize = frame.attribute("Index").unwrap().parse().unwrap();
        assert_eq!(index, lines.len(), "frames in order");
        lines.push(match frame.attribute("SegmentationStatus") {
            Some("OK") => {
                Some((pair(frame.attribute("LineOriginPointPx").unwrap()), pair(frame.attribute("LineDirectionVectorPx").unwrap())))
            }
            _ => None,
        });
    }
    lines
}

#[test]
fn the_lines_are_plus_baseline() {
    let video = video();
    let clip = Some(ClipRect { origin: [225, 40], size: [350, 510] });
    let baseline = baseline_lines();
    assert_eq!(baseline.len(), video.frames.len());
    let (mut distances, mut angles, mut status_mismatches) = (Vec::new(), Vec::new(), 0);
    for (k, plus) in baseline.iter().enumerate() {
        let ours = segment_line(video.frame_pixels(k), video.width, video.height, clip);
        match (ours, plus) {
            (Ok(line), Some((origin, direction))) => {
                // PLUS's measure: the distance of its origin from our line, the angle between
                // the directions.
                let d = [origin[0] - line.origin_px[0], origin[1] - line.origin_px[1]];
                distances.push((d[0] * line.direction_px[1] - d[1] * line.direction_px[0]).abs());
                let cos = line.direction_px[0] * direction[0] + line.direction_px[1] * direction[1];
                angles.push(cos.clamp(-1.0, 1.0).acos().to_degrees());
            }
            (Err(_), None) => {}
            (ours, plus) => {
                status_mismatches += 1;
                println!("frame {k}: ours {ours:?}, PLUS {plus:?}");
            }
        }
    }
    let sorted = |v: &[f64]| {
        let mut s = v.to_vec();
        s.sort_by(f64::total_cmp);
        s
    };
    let (d, a) = (sorted(&distances), sorted(&angles));
    let q = |s: &[f64], p: f64| s[((s.len() - 1) as f64 * p).round() as usize];
    let within = distances.iter().zip(&angles).filter(|(&d, &a)| d <= 1.0 && a <= 1.0).count();
    println!(
        "lines against PLUS on {} frames: status mismatches {status_mismatches}; origin distance px median {:.3}, 95% {:.3}, max {:.3}; \
         angle deg median {:.3}, 95% {:.3}, max {:.3}; {within} frames within 1 px and 1 deg",
        baseline.len(),
        q(&d, 0.5),
        q(&d, 0.95),
        q(&d, 1.0),
        q(&a, 0.5),
        q(&a, 0.95),
        q(&a, 1.0)
    );
    // Measured: every frame has a line, as in PLUS; origin distance median 0.13 px, 95% 0.71,
    // max 5.9; angle median 0.11 deg, 95% 1.0, max 3.9; 189 of 201 frames within 1 px and 1 deg.
    // The rest are frames whose echo bends, where PLUS's random RANSAC (about 40 pairs drawn)
    // settled on a smaller consensus than the largest, which we find by trying every pair.
    assert_eq!(status_mismatches, 0);
    // PLUS's own test allows 10 px (and 3 for the angle, which it takes in radians).
    assert!(q(&d, 1.0) <= 10.0 && q(&a, 1.0) <= 5.0);
    assert!(q(&d, 0.5) <= 0.25 && q(&a, 0.5) <= 0.25, "median");
    assert!(q(&d, 0.95) <= 1.5 && q(&a, 0.95) <= 2.0, "95th percentile");
    assert!(within * 10 >= baseline.len() * 9, "{within} frames within 1 px and 1 deg");
}

#[test]
fn a_tracker_without_the_transform_is_refused() {
    let options = PlusTemporalOptions { probe_to_reference: "ProbeToPhantom".into(), ..PlusTemporalOptions::default() };
    let e = plus_temporal(video(), tracker(), &options).unwrap_err();
    println!("{e}");
    match e {
        CalibError::Input { file, what } => {
            assert!(file.ends_with("WaterTankBottomTranslationTrackerBuffer.igs.mha"), "{file}");
            assert!(what.contains("ProbeToPhantom") && what.contains("ReferenceToTracker"), "{what}");
        }
        e => panic!("{e}"),
    }
}

#[test]
fn a_video_without_a_line_is_refused() {
    let mut blank = video().clone();
    blank.pixels.iter_mut().for_each(|p| *p = 0);
    let e = plus_temporal(&blank, tracker(), &PlusTemporalOptions::default()).unwrap_err();
    println!("{e}");
    match e {
        CalibError::Input { file, what } => {
            assert!(file.ends_with("WaterTankBottomTranslationVideoBuffer.igs.mha"), "{file}");
            assert!(what.contains("a line of the bottom in 0 of 201 frames") && what.contains("peak"), "{what}");
        }
        e => panic!("{e}"),
    }
}

#[test]
fn a_still_probe_is_refused() {
    let mut still = tracker().clone();
    let first = still.frames[0].transforms.clone();
    still.frames.iter_mut().for_each(|f| f.transforms = first.clone());
    let e = plus_temporal(video(), &still, &PlusTemporalOptions::default()).unwrap_err();
    println!("{e}");
    match e {
        CalibError::NoMotion { stream, what } => {
            assert!(stream.ends_with("WaterTankBottomTranslationTrackerBuffer.igs.mha"), "{stream}");
            assert!(what.contains("moved 0.0 mm"), "{what}");
        }
        e => panic!("{e}"),
    }
}
