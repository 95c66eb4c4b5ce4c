//! The rim: what the calibrations read out of a session (board views per camera, tracker poses,
//! B-mode frames), checked and named by file and topic.

use indicatif::ProgressBar;
use nalgebra::Isometry3;
use opencv::prelude::*;
use rayon::prelude::*;
use sonotrack_shared::calibration::{Calibration, CameraCalibration};
use sonotrack_shared::clock::recorded_capture_times;
use sonotrack_shared::image::GrayView;
use sonotrack_shared::session::msgs::{CompressedImage, Image, PoseStamped};
use sonotrack_shared::session::{topics, Session};
use sonotrack_shared::Nanos;
use sonotrack_vision::detect::quad::QuadDetector;
use sonotrack_vision::detect::TagDetector;
use sonotrack_vision::recorded::{detect_session, DetectorChoice, RecordingError};
use sonotrack_vision::track::CameraFrame;

use crate::corners::{refine_corners, CornerOptions};
use crate::views::{board_views, BoardView, Readout};
use crate::CalibError;

/// A camera's readout timing as the calibration states it.
pub fn readout(c: &CameraCalibration) -> Readout {
    Readout { line_time_ns: c.line_time_ns, exposure_ns: c.exposure_ns }
}

fn recording(e: RecordingError) -> CalibError {
    match e {
        RecordingError::Session(s) => CalibError::Session(s),
        RecordingError::Detector(d) => CalibError::Solve(d.to_string()),
        RecordingError::Content { file, what } => CalibError::Input { file, what },
    }
}

/// Both cameras' board views (left, right): every MJPEG frame decoded by OpenCV, searched by
/// sonotrack's own detector and its corners refined for calibration ([`crate::corners`]).
/// `cal` gives the board and the frame sizes and timing (not the intrinsics). With
/// `true_corners` the simulator's true corners are used instead (what the calibration makes of
/// perfect corners: its own error floor).
pub fn camera_views(
    session: &Session,
    cal: &Calibration,
    true_corners: bool,
    corner_opts: &CornerOptions,
    progress: Option<&ProgressBar>,
) -> Result<[Vec<BoardView>; 2], CalibError> {
    let topics = [topics::CAM_LEFT_COMPRESSED, topics::CAM_RIGHT_COMPRESSED];
    for t in topics {
        if session.channel_by_topic(t).is_none() {
            return Err(CalibError::Input { file: session.file.clone(), what: format!("no {t}: record the cameras (MJPEG)") });
        }
    }
    let board = cal.board();
    let names = ["left", "right"];
    if true_corners {
        let frames = detect_session(session, cal, DetectorChoice::Truth, progress).map_err(recording)?.frames;
        return Ok([0, 1].map(|i| board_views(&frames[i], &board, readout(&cal.cameras[names[i]]))));
    }
    QuadDetector::tag36h11().map_err(|e| CalibError::Solve(e.to_string()))?;
    let mut jobs = Vec::new();
    for (i, t) in topics.iter().enumerate() {
        for (m, img) in session.decode::<CompressedImage>(t)? {
            jobs.push((i, m.sequence, img));
        }
    }
    if let Some(pb) = progress {
        pb.set_length(jobs.len() as u64);
    }
    let file = &session.file;
    let frames: Vec<Result<CameraFrame, CalibError>> = jobs
        .par_iter()
        .map_init(
            || QuadDetector::tag36h11().expect("made once above"),
            |det, (i, seq, img)| {
                let c = &cal.cameras[names[*i]];
                let mat = opencv::imgcodecs::imdecode(&opencv::core::Vector::from_slice(&img.data), opencv::imgcodecs::IMREAD_GRAYSCALE)?;
                if let Some(pb) = progress {
                    pb.inc(1);
                }
                if mat.empty() || (mat.cols() as u32, mat.rows() as u32) != (c.width, c.height) {
                    return Err(CalibError::Input {
                        file: file.clone(),
                        what: format!(
                            "{} frame {seq}: expected a {}x{} JPEG (cameras.{}.width/height), found {}x{}",
                            topics[*i],
                            c.width,
                            c.height,
                            names[*i],
                            mat.cols(),
                            mat.rows()
                        ),
                    });
                }
                let view = GrayView::packed(c.width, c.height, mat.data_bytes()?).map_err(|e| CalibError::Solve(e.to_string()))?;
                let found = det.detect(&view).map_err(|e| CalibError::Solve(e.to_string()))?;
                let detections = refine_corners(&view, &found, corner_opts);
                Ok(CameraFrame { camera: *i, sequence: *seq, start: img.header.stamp, detections, error: None })
            },
        )
        .collect();
    let mut per: [Vec<CameraFrame>; 2] = [Vec::new(), Vec::new()];
    for f in frames {
        let f = f?;
        per[f.camera].push(f);
    }
    Ok([0, 1].map(|i| {
        per[i].sort_by_key(|f| f.start);
        board_views(&per[i], &board, readout(&cal.cameras[names[i]]))
    }))
}

/// `T_tracker_probe` samples of the optical tracker (stamps on the edge's clock), in time order.
pub fn tracker_poses(session: &Session) -> Result<Vec<(Nanos, Isometry3<f64>)>, CalibError> {
    if session.channel_by_topic(topics::TRACKER_PROBE_POSE).is_none() {
        return Err(CalibError::Input {
            file: session.file.clone(),
            what: format!("no {}: record the optical tracker's probe pose alongside", topics::TRACKER_PROBE_POSE),
        });
    }
    // The tracker stamps on its own drifting clock, and restarts it when re-plugged: its capture
    // times come from the clock fitted over the recording, not the recorder's constant offset.
    let mut msgs = session.decode::<PoseStamped>(topics::TRACKER_PROBE_POSE)?;
    if msgs.is_empty() {
        return Ok(Vec::new());
    }
    msgs.sort_by_key(|(m, _)| m.log_time);
    let samples: Vec<_> = msgs.iter().map(|(m, p)| (m.publish_time, m.log_time, p.header.stamp)).collect();
    let fixed = recorded_capture_times(topics::TRACKER_PROBE_POSE, &samples)
        .map_err(|e| CalibError::Input { file: session.file.clone(), what: e.to_string() })?;
    let mut v: Vec<_> = fixed.capture.into_iter().zip(msgs).map(|(t, (_, p))| (t, p.pose)).collect();
    v.sort_by_key(|p| p.0);
    Ok(v)
}

/// One B-mode frame.
pub struct UsFrame {
    pub sequence: u32,
    /// Capture time (latency-corrected stamp), ns.
    pub time: Nanos,
    pub width: usize,
    pub height: usize,
    pub pixels: Vec<u8>,
}

/// Every B-mode frame (mono8), in time order.
pub fn us_frames(session: &Session) -> Result<Vec<UsFrame>, CalibError> {
    if session.channel_by_topic(topics::US_IMAGE).is_none() {
        return Err(CalibError::Input { file: session.file.clone(), what: format!("no {}: record the frame grabber", topics::US_IMAGE) });
    }
    let mut out = Vec::new();
    for (m, img) in session.decode::<Image>(topics::US_IMAGE)? {
        let (w, h, step) = (img.width as usize, img.height as usize, img.step as usize);
        if img.encoding != "mono8" || step < w || img.data.len() < step * h {
            return Err(CalibError::Input {
                file: session.file.clone(),
                what: format!(
                    "{} frame {}: expected mono8 {w}x{h} with step {step}, found {} ({} bytes)",
                    topics::US_IMAGE,
                    m.sequence,
                    img.encoding,
                    img.data.len()
                ),
            });
        }
        let pixels = (0..h).flat_map(|r| img.data[r * step..r * step + w].iter().copied()).collect();
        out.push(UsFrame { sequence: m.sequence, time: img.header.stamp, width: w, height: h, pixels });
    }
    out.sort_by_key(|f| f.time);
    Ok(out)
}
