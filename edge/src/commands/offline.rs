//! Offline commands over files: what a recording holds (`inspect`), what a detector sees in
//! photos (`detect`), tracking (and refining) a recording (`process`), and the refinement's
//! training data (`refine-dataset`).

use std::path::{Path, PathBuf};

use serde::Serialize;
use sonotrack_edge::recording::{refine_tracked, us_captures, write_tracked_refined};
use sonotrack_edge::refine::dataset::{write_dataset, TruthSource};
use sonotrack_edge::refine::inputs::refine_frames;
use sonotrack_edge::refine::model::{Precision, RefineModel};
use sonotrack_shared::image::GrayView;
use sonotrack_shared::session::summary::summarize;
use sonotrack_shared::session::Session;
use sonotrack_shared::stats::median;
use sonotrack_vision::detect::apriltag3::AprilTag3Detector;
use sonotrack_vision::detect::opencv_aruco::OpenCvArucoDetector;
use sonotrack_vision::detect::quad::QuadDetector;
use sonotrack_vision::detect::{TagDetection, TagDetector};
use sonotrack_vision::recorded::{detect_session, DetectedFrames};
use sonotrack_vision::track::{track, TrackingConfig};

use crate::commands::bar;
use crate::DetectorKind;

#[derive(Serialize)]
pub(crate) struct ImageDetections<'a> {
    image: String,
    width: u32,
    height: u32,
    detector: &'a str,
    detections: Vec<TagDetection>,
}

pub(crate) fn detect(images: &[PathBuf], kind: DetectorKind, json: bool) -> Result<bool, String> {
    use opencv::prelude::*;
    let mut detector: Box<dyn TagDetector> = match kind {
        DetectorKind::Opencv => Box::new(OpenCvArucoDetector::tag36h11().map_err(|e| e.to_string())?),
        // A single photo has no prediction: the full-frame search, and at full resolution,
        // where time matters less than the smallest tag.
        DetectorKind::Ours => Box::new(QuadDetector::full_resolution().map_err(|e| e.to_string())?),
        DetectorKind::Apriltag3 => Box::new(AprilTag3Detector::tag36h11(1.0).map_err(|e| e.to_string())?),
        DetectorKind::Truth => {
            return Err("--detector truth reads a simulated session's true corners: use it with process or bench-tracking".into())
        }
    };
    for path in images {
        let img = opencv::imgcodecs::imread(path, opencv::imgcodecs::IMREAD_GRAYSCALE).map_err(|e| format!("{}: {e}", path.display()))?;
        if img.empty() {
            return Err(format!("{}: not an image OpenCV can read (missing, unreadable or not an image format)", path.display()));
        }
        let (w, h) = (img.cols() as u32, img.rows() as u32);
        let bytes = img.data_bytes().map_err(|e| format!("{}: {e}", path.display()))?;
        let view = GrayView::new(w, h, img.mat_step().first().copied().unwrap_or(w as usize) as u32, bytes)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        let detections = detector.detect(&view).map_err(|e| format!("{}: {e}", path.display()))?;
        if json {
            let out = ImageDetections { image: path.display().to_string(), width: w, height: h, detector: detector.name(), detections };
            println!("{}", serde_json::to_string(&out).map_err(|e| e.to_string())?);
        } else {
            println!("{}: {}x{}, {} tags ({})", path.display(), w, h, detections.len(), detector.name());
            for d in &detections {
                let c: Vec<String> = d.corners.iter().map(|p| format!("({:.3} {:.3})", p[0], p[1])).collect();
                let margin = d.decision_margin.map_or("-".to_string(), |m| format!("{m:.1}"));
                println!("  id {:>3}  {}  margin {margin}", d.id, c.join(" "));
            }
        }
    }
    Ok(true)
}

pub(crate) fn inspect(path: &std::path::Path) -> Result<bool, String> {
    let report = Session::open_recovering(path).map_err(|e| e.to_string())?;
    let s = &report.session;
    println!(
        "{}: profile {:?}, {} messages on {} topics, {} attachments",
        path.display(),
        s.profile,
        s.messages.len(),
        s.channels.len(),
        s.attachments.len()
    );
    println!("{:<34} {:<44} {:>8} {:>9} {:>8} {:>10}", "topic", "schema", "messages", "rate Hz", "dropped", "span s");
    for t in summarize(s) {
        let span = (t.last_log_time - t.first_log_time) as f64 * 1e-9;
        println!("{:<34} {:<44} {:>8} {:>9.2} {:>8} {:>10.3}", t.topic, t.schema, t.messages, t.rate_hz, t.sequence_gaps, span);
    }
    for a in &s.attachments {
        println!("attachment {} ({}, {} bytes)", a.name, a.media_type, a.data.len());
    }
    match &report.damage {
        Some(e) => {
            eprintln!("damaged: {e}; the {} messages before it were read", s.messages.len());
            Ok(false)
        }
        None => Ok(true),
    }
}

pub(crate) fn recover(input: &Path, output: &Path) -> Result<bool, String> {
    // Paths that do not resolve (a missing input, an output not yet written) are not the same file.
    if let (Ok(a), Ok(b)) = (std::fs::canonicalize(input), std::fs::canonicalize(output)) {
        if a == b {
            return Err(format!("{}: the recovered session must go to another file", output.display()));
        }
    }
    let report = Session::open_recovering(input).map_err(|e| e.to_string())?;
    let s = &report.session;
    if let (Some(e), true) = (&report.damage, s.messages.is_empty() && s.attachments.is_empty()) {
        return Err(format!("nothing to recover: {e}"));
    }
    let mut w = sonotrack_shared::session::SessionWriter::create(output).map_err(|e| e.to_string())?;
    for a in &s.attachments {
        w.attach(&a.name, &a.media_type, &a.data, 0).map_err(|e| e.to_string())?;
    }
    let pb = indicatif::ProgressBar::new(s.messages.len() as u64);
    for m in &s.messages {
        let channel = &s.channels[&m.channel];
        w.write_raw(channel, m).map_err(|e| e.to_string())?;
        pb.inc(1);
    }
    pb.finish_and_clear();
    w.finish().map_err(|e| e.to_string())?;
    let damage = report.damage.as_ref().map_or("the input was whole".to_string(), |e| format!("damage: {e}"));
    println!(
        "{}: {} messages on {} topics and {} attachments recovered ({damage})",
        output.display(),
        s.messages.len(),
        s.channels.len(),
        s.attachments.len()
    );
    Ok(true)
}

pub(crate) fn refine_dataset(sessions: &[PathBuf], out: &Path, kind: DetectorKind) -> Result<bool, String> {
    for input in sessions {
        let session = Session::open_intact_part(input).map_err(|e| e.to_string())?;
        let cal = session.calibration().map_err(|e| e.to_string())?;
        let cfg = TrackingConfig::from_calibration(&cal, 30.0);
        let pb = bar("detecting");
        let DetectedFrames { frames, .. } = detect_session(&session, &cal, kind.choice(), Some(&pb)).map_err(|e| e.to_string())?;
        pb.finish_and_clear();
        let us = us_captures(&session).map_err(|e| e.to_string())?;
        let result = track(&cfg, &frames, &us);
        let stem = input.file_stem().map_or_else(|| "session".into(), |s| s.to_string_lossy().to_string());
        let dir = out.join(stem);
        let summary = write_dataset(&session, &cfg, &refine_frames(&cfg, &result, &us), &dir).map_err(|e| e.to_string())?;
        println!(
            "{}: {} frames, {} windows ({} skipped: gaps or no truth), truth from the {}; Dual-Cam image-centre error {:.3} mm RMS",
            dir.display(),
            summary.frames,
            summary.windows,
            summary.skipped_windows,
            match summary.truth {
                TruthSource::Simulator => "simulator",
                TruthSource::Tracker => "optical tracker",
            },
            summary.camera_error_rms_mm
        );
    }
    Ok(true)
}

pub(crate) fn process(
    input: &Path,
    out: &Path,
    kind: DetectorKind,
    refine: Option<&Path>,
    precision: Precision,
    us_fps: f64,
) -> Result<bool, String> {
    let session = Session::open_intact_part(input).map_err(|e| e.to_string())?;
    let cal = session.calibration().map_err(|e| e.to_string())?;
    let cfg = TrackingConfig::from_calibration(&cal, 30.0);
    let pb = bar("detecting");
    let DetectedFrames { frames, timing, tracked } = detect_session(&session, &cal, kind.choice(), Some(&pb)).map_err(|e| e.to_string())?;
    pb.finish_and_clear();
    let us = us_captures(&session).map_err(|e| e.to_string())?;
    let mut result = track(&cfg, &frames, &us);
    let refined = match refine {
        Some(dir) => {
            let mut model = RefineModel::load(dir, precision).map_err(|e| e.to_string())?;
            Some(refine_tracked(&session, &cfg, &mut result, &us, &mut model, us_fps).map_err(|e| e.to_string())?)
        }
        None => None,
    };
    write_tracked_refined(&session, &cfg, &result, refined.as_ref(), out).map_err(|e| e.to_string())?;
    let bad_frames: usize = frames.iter().flatten().filter(|f| f.error.is_some()).count();
    let views: Vec<String> = result
        .views
        .iter()
        .zip(["left", "right"])
        .map(|(v, n)| format!("{n} {}/{}", v.iter().filter(|s| s.t_board_probe.is_some()).count(), v.len()))
        .collect();
    let fused_both = result.fused.iter().filter(|f| f.estimate.as_ref().is_some_and(|e| e.both_views())).count();
    let fused_one = result.fused.iter().filter(|f| f.estimate.as_ref().is_some_and(|e| !e.both_views())).count();
    let images_ok = result.images.iter().filter(|i| i.t_board_image.is_some()).count();
    println!(
        "{}: view poses {}; fused {} with both views, {} with one, {} without; {} frames unreadable",
        out.display(),
        views.join(", "),
        fused_both,
        fused_one,
        result.fused.len() - fused_both - fused_one,
        bad_frames
    );
    println!(
        "ultrasound frames with a pose: {images_ok} of {}; detection {:.2} ms median, {:.2} ms p90 per frame; {} of {} frames found by tracking",
        result.images.len(),
        timing.median_ms,
        timing.p90_ms,
        tracked[0] + tracked[1],
        timing.frames
    );
    let mut reasons: std::collections::BTreeMap<&str, usize> = Default::default();
    for r in result
        .images
        .iter()
        .filter(|i| i.t_board_image.is_none())
        .map(|i| i.reason.as_str())
        .chain(result.fused.iter().filter(|f| f.estimate.is_none()).map(|f| f.reason.as_str()))
    {
        *reasons.entry(r).or_default() += 1;
    }
    for (r, n) in reasons {
        println!("  invalid ({n}): {r}");
    }
    if let Some(r) = &refined {
        let passed: Vec<&str> = r.samples.iter().filter(|s| !s.refined && s.t_board_centre.is_some()).map(|s| s.reason.as_str()).collect();
        println!(
            "refined ({}): {} of {} US frames, {} passed through with the camera pose; lag {} frames ({:.0} ms); per frame {:.2} ms frame graphs + {:.2} ms window (medians, tract, one thread)",
            precision.name(),
            r.samples.iter().filter(|s| s.refined).count(),
            r.samples.len(),
            passed.len(),
            r.lag_frames,
            r.lag_ns as f64 / 1e6,
            median(&r.frame_ms),
            median(&r.window_ms)
        );
    }
    Ok(true)
}
