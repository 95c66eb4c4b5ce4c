//! Offline commands over files: what a recording holds (`inspect`), what a detector sees in
//! photos (`detect`), tracking (and refining) a recording (`process`), and the refinement's
//! training data (`refine-dataset`).

use std::path::{Path, PathBuf};

use serde::Serialize;
use sonotrack_edge::process::{process_session, ProcessOptions};
use sonotrack_edge::recording::us_captures;
use sonotrack_edge::refine::dataset::{write_dataset, TruthSource};
use sonotrack_edge::refine::inputs::refine_frames;
use sonotrack_edge::refine::model::{Precision, RefineModel};
use sonotrack_shared::image::GrayView;
use sonotrack_shared::session::Session;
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
    use sonotrack_shared::session::summary::TopicStats;
    use sonotrack_shared::session::SessionReader;
    let reader = SessionReader::open(path).map_err(|e| e.to_string())?;
    let topics: Vec<&str> =
        reader.channels().values().map(|c| c.topic.as_str()).collect::<std::collections::BTreeSet<_>>().into_iter().collect();
    let mut stats: Vec<TopicStats> = topics.iter().map(|_| TopicStats::default()).collect();
    let pb = indicatif::ProgressBar::new(reader.message_count());
    pb.set_style(
        indicatif::ProgressStyle::with_template("reading [{bar:40}] {pos}/{len} messages ({eta} left)").unwrap().progress_chars("=> "),
    );
    let (mut read, mut damage) = (0usize, None);
    for r in reader.messages(&topics).map_err(|e| e.to_string())? {
        match r {
            Ok((k, m)) => {
                stats[k].push(&m);
                read += 1;
                pb.inc(1);
            }
            Err(e) => {
                damage = Some(e);
                break;
            }
        }
    }
    pb.finish_and_clear();
    println!(
        "{}: profile {:?}, {} messages on {} topics, {} attachments",
        path.display(),
        reader.profile(),
        read,
        reader.channels().len(),
        reader.attachments().len()
    );
    println!("{:<34} {:<44} {:>8} {:>9} {:>8} {:>10}", "topic", "schema", "messages", "rate Hz", "dropped", "span s");
    for (topic, t) in topics.iter().zip(&stats) {
        let schema = reader.channel_by_topic(topic).map_or("", |c| c.schema_name.as_str());
        let t = t.summary(topic, schema);
        let span = (t.last_log_time - t.first_log_time) as f64 * 1e-9;
        println!("{:<34} {:<44} {:>8} {:>9.2} {:>8} {:>10.3}", topic, schema, t.messages, t.rate_hz, t.sequence_gaps, span);
    }
    for a in reader.attachments() {
        println!("attachment {} ({}, {} bytes)", a.name, a.media_type, a.data_size);
    }
    match damage {
        Some(e) => {
            eprintln!("damaged: {e}; the {read} messages before it were read");
            Ok(false)
        }
        None => Ok(true),
    }
}

pub(crate) fn recover(input: &Path, output: &Path) -> Result<bool, String> {
    use sonotrack_shared::session::SessionReader;
    // Paths that do not resolve (a missing input, an output not yet written) are not the same file.
    if let (Ok(a), Ok(b)) = (std::fs::canonicalize(input), std::fs::canonicalize(output)) {
        if a == b {
            return Err(format!("{}: the recovered session must go to another file", output.display()));
        }
    }
    // A file that gives nothing at all (not MCAP, damaged before its first chunk) is an error here.
    let reader = SessionReader::open(input).map_err(|e| e.to_string())?;
    if let (Some(e), true) = (reader.damage(), reader.message_count() == 0 && reader.attachments().is_empty()) {
        return Err(format!("nothing to recover: {e}"));
    }
    let mut w = sonotrack_shared::session::SessionWriter::create(output).map_err(|e| e.to_string())?;
    // Attachments first (the calibration where a reader looks for it), each read on its own.
    for entry in reader.attachments() {
        if let Some(a) = reader.attachment(&entry.name).map_err(|e| e.to_string())? {
            w.attach(&a.name, &a.media_type, &a.data, 0).map_err(|e| e.to_string())?;
        }
    }
    let topics: Vec<&str> =
        reader.channels().values().map(|c| c.topic.as_str()).collect::<std::collections::BTreeSet<_>>().into_iter().collect();
    let pb = indicatif::ProgressBar::new(reader.message_count());
    pb.set_style(
        indicatif::ProgressStyle::with_template("copying [{bar:40}] {pos}/{len} messages ({eta} left)").unwrap().progress_chars("=> "),
    );
    let (mut copied, mut damage) = (0usize, None);
    for r in reader.messages(&topics).map_err(|e| e.to_string())? {
        match r {
            Ok((_, m)) => {
                w.write_raw(&reader.channels()[&m.channel], &m).map_err(|e| e.to_string())?;
                copied += 1;
                pb.inc(1);
            }
            Err(e) => {
                damage = Some(e);
                break;
            }
        }
    }
    pb.finish_and_clear();
    w.finish().map_err(|e| e.to_string())?;
    let damage = damage.map_or("the input was whole".to_string(), |e| format!("damage: {e}"));
    println!(
        "{}: {} messages on {} topics and {} attachments recovered ({damage})",
        output.display(),
        copied,
        reader.channels().len(),
        reader.attachments().len()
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
    us_fps: Option<f64>,
) -> Result<bool, String> {
    let mut model = match refine {
        Some(dir) => Some(RefineModel::load(dir, precision).map_err(|e| e.to_string())?),
        None => None,
    };
    let options = ProcessOptions { detector: kind.choice(), refine: model.as_mut().map(|m| (m, us_fps)) };
    let pb = bar("processing");
    let s = process_session(input, out, options, Some(&pb)).map_err(|e| e.to_string())?;
    pb.finish_and_clear();
    let views: Vec<String> = s.views.iter().zip(["left", "right"]).map(|(v, n)| format!("{n} {}/{}", v.1, v.0)).collect();
    println!(
        "{}: view poses {}; fused {} with both views, {} with one, {} without; {} frames unreadable",
        out.display(),
        views.join(", "),
        s.fused_both,
        s.fused_one,
        s.fused_none,
        s.unreadable_frames
    );
    println!(
        "ultrasound frames with a pose: {} of {}; cameras at {:.2} fps (from the recording); detection {:.2} ms median, {:.2} ms p90 per frame; {} of {} frames found by tracking",
        s.images.1,
        s.images.0,
        s.camera_fps,
        s.detect_ms.0,
        s.detect_ms.1,
        s.tracked[0] + s.tracked[1],
        s.frames_searched
    );
    for (r, n) in &s.invalid {
        println!("  invalid ({n}): {r}");
    }
    if let Some(r) = &s.refine {
        println!(
            "refined ({}): {} of {} US frames, {} passed through with the camera pose; US at {:.2} fps; lag {} frames ({:.0} ms); per frame {:.2} ms frame graphs + {:.2} ms window (medians, tract, one thread)",
            precision.name(),
            r.refined,
            r.samples,
            r.passed,
            r.us_fps,
            r.lag_frames,
            r.lag_ns as f64 / 1e6,
            r.frame_ms_median,
            r.window_ms_median
        );
    }
    Ok(true)
}
