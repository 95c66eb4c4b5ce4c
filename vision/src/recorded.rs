//! Every camera frame of a recorded session, decoded and detected: in parallel with one detector
//! per thread, or in time order per camera with the tracking detector, or the simulator's true
//! corners. The rim between session files and the camera branch; `process` on the edge and the
//! calibration toolkit both read recordings through it. Its [`CameraTracker`], one camera's
//! frame-by-frame step, is also what the edge's live tracker node runs on frames from the bus.

use std::time::Instant;

use indicatif::ProgressBar;
use opencv::core::Vector;
use opencv::prelude::*;
use rayon::prelude::*;
use sonotrack_shared::calibration::{Calibration, CameraCalibration};
use sonotrack_shared::image::GrayView;
use sonotrack_shared::session::msgs::{CompressedImage, Image, TagCorners};
use sonotrack_shared::session::{topics, Session, SessionError};
use sonotrack_shared::stats::quantile_of_sorted;
use sonotrack_shared::Nanos;

use crate::detect::apriltag3::AprilTag3Detector;
use crate::detect::opencv_aruco::OpenCvArucoDetector;
use crate::detect::tracking::{PosePredictor, SearchMode, TrackingDetector};
use crate::detect::{DetectError, TagDetection, TagDetector};
use crate::pose::{solve_view, ViewPose, ViewPoseError, ViewPoseOptions};
use crate::track::CameraFrame;

#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    #[error(transparent)]
    Session(#[from] SessionError),
    #[error(transparent)]
    Detector(#[from] DetectError),
    #[error("{file}: {what}")]
    Content { file: String, what: String },
}

/// Detection time per frame (ms): median and 90th percentile.
#[derive(Clone, Copy, Debug, Default)]
pub struct DetectTiming {
    pub median_ms: f64,
    pub p90_ms: f64,
    pub frames: usize,
}

/// A camera frame's pixels as recorded: MJPEG, or raw mono8.
pub enum Pixels {
    Jpeg(Vec<u8>),
    Mono8 { width: u32, height: u32, step: u32, data: Vec<u8> },
}

/// Per camera: its calibration name, its MJPEG topic and its raw topic.
pub const CAMERAS: [(&str, &str, &str); 2] =
    [("left", topics::CAM_LEFT_COMPRESSED, "/cam_left/image_raw"), ("right", topics::CAM_RIGHT_COMPRESSED, "/cam_right/image_raw")];

/// Decodes and detects every camera frame of a session. A frame that cannot be decoded or
/// whose size is not the calibration's is kept, with the reason, and searched no further.
fn camera_frames<D, F>(
    session: &Session,
    cal: &Calibration,
    make_detector: F,
    progress: Option<&ProgressBar>,
) -> Result<([Vec<CameraFrame>; 2], DetectTiming), RecordingError>
where
    D: TagDetector,
    F: Fn() -> Result<D, DetectError> + Sync,
{
    // Fail on a detector that cannot be made before any work.
    make_detector()?;
    let jobs = frame_jobs(session)?;
    if let Some(pb) = progress {
        pb.set_length(jobs.len() as u64);
    }
    let results: Vec<(CameraFrame, f64)> = jobs
        .par_iter()
        .map_init(
            || make_detector().expect("made once above"),
            |det, (cam, seq, start, px)| {
                let mut frame = CameraFrame { camera: *cam, sequence: *seq, start: *start, detections: Vec::new(), error: None };
                let mut ms = f64::NAN;
                with_view(px, &cal.cameras[CAMERAS[*cam].0], CAMERAS[*cam].0, |view| {
                    let begun = Instant::now();
                    match view.and_then(|v| det.detect(&v).map_err(|e| e.to_string())) {
                        Ok(d) => frame.detections = d,
                        Err(e) => frame.error = Some(e),
                    }
                    ms = begun.elapsed().as_secs_f64() * 1e3;
                });
                if let Some(pb) = progress {
                    pb.inc(1);
                }
                (frame, ms)
            },
        )
        .collect();
    let mut frames: [Vec<CameraFrame>; 2] = [Vec::new(), Vec::new()];
    let mut ms: Vec<f64> = Vec::new();
    for (f, t) in results {
        if f.error.is_none() {
            ms.push(t);
        }
        frames[f.camera].push(f);
    }
    for f in &mut frames {
        f.sort_by_key(|c| c.start);
    }
    Ok((frames, timing(ms)))
}

fn timing(mut ms: Vec<f64>) -> DetectTiming {
    ms.sort_unstable_by(f64::total_cmp);
    let pick = |q: f64| quantile_of_sorted(&ms, q);
    DetectTiming { median_ms: pick(0.5), p90_ms: pick(0.9), frames: ms.len() }
}

/// Decodes a recorded frame and hands its grey view (or why there is none) to `f`.
pub fn with_view(px: &Pixels, c: &CameraCalibration, name: &str, f: impl FnOnce(Result<GrayView, String>)) {
    let mat;
    let view = match px {
        Pixels::Jpeg(bytes) => {
            mat = opencv::imgcodecs::imdecode(&Vector::from_slice(bytes), opencv::imgcodecs::IMREAD_GRAYSCALE);
            match &mat {
                Ok(m) if !m.empty() => m.data_bytes().ok().and_then(|b| GrayView::packed(m.cols() as u32, m.rows() as u32, b).ok()),
                _ => None,
            }
        }
        Pixels::Mono8 { width, height, step, data } => GrayView::new(*width, *height, *step, data).ok(),
    };
    f(match view {
        None => Err("frame does not decode as an image".into()),
        Some(v) if v.width != c.width || v.height != c.height => {
            Err(format!("frame is {}x{}, the calibration says {}x{} (cameras.{name}.width/height)", v.width, v.height, c.width, c.height))
        }
        Some(v) if v.data.iter().all(|&p| p < 8) => Err("frame is black".into()),
        Some(v) => Ok(v),
    })
}

/// As [`camera_frames`] with the tracking detector: each camera's frames in time order, every
/// frame searched where the last view poses, carried forward at constant velocity, put the
/// board; a full-frame search when that fails.
fn camera_frames_tracking(session: &Session, cal: &Calibration, progress: Option<&ProgressBar>) -> Result<DetectedFrames, RecordingError> {
    let jobs = frame_jobs(session)?;
    if let Some(pb) = progress {
        pb.set_length(jobs.len() as u64);
    }
    let run = |cam: usize| -> Result<(Vec<CameraFrame>, Vec<f64>, usize), RecordingError> {
        let c = &cal.cameras[CAMERAS[cam].0];
        let mut tracker = CameraTracker::new(cal.board(), c.pinhole())?;
        let mut mine: Vec<&(usize, u32, Nanos, Pixels)> = jobs.iter().filter(|j| j.0 == cam).collect();
        mine.sort_by_key(|j| j.2);
        let (mut out, mut ms, mut tracked) = (Vec::new(), Vec::new(), 0);
        for (_, seq, start, px) in mine {
            let mut frame = CameraFrame { camera: cam, sequence: *seq, start: *start, detections: Vec::new(), error: None };
            with_view(px, c, CAMERAS[cam].0, |view| match view {
                Err(e) => {
                    tracker.lost(*start);
                    frame.error = Some(e);
                }
                Ok(v) => match tracker.track(&v, *start) {
                    Ok(t) => {
                        ms.push(t.detect_ms);
                        tracked += (t.mode == SearchMode::Tracked) as usize;
                        frame.detections = t.detections;
                    }
                    Err(e) => frame.error = Some(e.to_string()),
                },
            });
            if let Some(pb) = progress {
                pb.inc(1);
            }
            out.push(frame);
        }
        Ok((out, ms, tracked))
    };
    let (l, r) = rayon::join(|| run(0), || run(1));
    let (l, r) = (l?, r?);
    let mut ms = l.1;
    ms.extend(r.1);
    Ok(DetectedFrames { frames: [l.0, r.0], timing: timing(ms), tracked: [l.2, r.2] })
}

/// One camera's frame-by-frame tracking: the tracking detector fed with the pose carried
/// forward from its own last views. The same step runs over a recording (`process`) and as the
/// live tracker node on the bus, so both give the same poses for the same frames.
pub struct CameraTracker {
    detector: TrackingDetector,
    predictor: PosePredictor,
    board: sonotrack_shared::board::Board,
    model: sonotrack_shared::camera::PinholeCamera,
}

/// What one frame gave.
pub struct TrackedFrame {
    pub detections: Vec<TagDetection>,
    pub mode: SearchMode,
    /// Time the detection alone took, ms.
    pub detect_ms: f64,
    pub view: Result<ViewPose, ViewPoseError>,
}

impl CameraTracker {
    pub fn new(board: sonotrack_shared::board::Board, model: sonotrack_shared::camera::PinholeCamera) -> Result<Self, DetectError> {
        Ok(CameraTracker { detector: TrackingDetector::new(board, model.clone())?, predictor: PosePredictor::default(), board, model })
    }

    /// Detects the board in the frame whose exposure started at `start` and solves its view.
    pub fn track(&mut self, view: &GrayView, start: Nanos) -> Result<TrackedFrame, DetectError> {
        let prediction = self.predictor.predict(start);
        let begun = Instant::now();
        let result = self.detector.detect_tracked(view, prediction.as_ref());
        let detect_ms = begun.elapsed().as_secs_f64() * 1e3;
        let (detections, mode) = match result {
            Ok(r) => r,
            Err(e) => {
                self.predictor.update(start, None);
                return Err(e);
            }
        };
        let view = solve_view(&detections, &self.board, &self.model, &ViewPoseOptions::default());
        self.predictor.update(start, view.as_ref().ok().map(|v| v.t_board_cam));
        Ok(TrackedFrame { detections, mode, detect_ms, view })
    }

    /// A frame that could not be searched: the prediction is forgotten.
    pub fn lost(&mut self, start: Nanos) {
        self.predictor.update(start, None);
    }
}

/// Every camera frame of a recording, detected.
#[derive(Clone, Debug)]
pub struct DetectedFrames {
    /// Per camera (left, right), in time order.
    pub frames: [Vec<CameraFrame>; 2],
    pub timing: DetectTiming,
    /// Per camera, the frames found by tracking (0 for the detectors that do not track).
    pub tracked: [usize; 2],
}

/// Which detector searches a recording's frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DetectorChoice {
    /// OpenCV's aruco on every frame (in parallel).
    OpenCv,
    /// Ours: tracking from the last poses, full-frame search when lost.
    Tracking,
    /// AprilTag 3's C library at decimate 2 on every frame (in parallel).
    AprilTag3,
    /// The simulator's true corners of the fully visible tags (/gt/.../tag_corners), no
    /// detector at all: what the pose and the fusion make of perfect corners.
    Truth,
}

/// Detects every camera frame of a session with the chosen detector.
pub fn detect_session(
    session: &Session,
    cal: &Calibration,
    choice: DetectorChoice,
    progress: Option<&ProgressBar>,
) -> Result<DetectedFrames, RecordingError> {
    match choice {
        DetectorChoice::OpenCv => camera_frames(session, cal, OpenCvArucoDetector::tag36h11, progress)
            .map(|(frames, timing)| DetectedFrames { frames, timing, tracked: [0, 0] }),
        DetectorChoice::Tracking => camera_frames_tracking(session, cal, progress),
        DetectorChoice::AprilTag3 => camera_frames(session, cal, || AprilTag3Detector::tag36h11(2.0), progress)
            .map(|(frames, timing)| DetectedFrames { frames, timing, tracked: [0, 0] }),
        DetectorChoice::Truth => true_corner_frames(session),
    }
}

/// The simulator's true corners of a frame's fully visible tags, as detections.
pub fn true_detections(t: &TagCorners) -> Vec<TagDetection> {
    (0..t.ids.len())
        .filter(|&k| t.visible[4 * k..4 * k + 4].iter().all(|&v| v == 1))
        .map(|k| TagDetection {
            id: t.ids[k] as u32,
            corners: std::array::from_fn(|j| [t.corners[8 * k + 2 * j] as f64, t.corners[8 * k + 2 * j + 1] as f64]),
            decision_margin: None,
        })
        .collect()
}

/// Every camera frame with the simulator's true corners of its fully visible tags.
fn true_corner_frames(session: &Session) -> Result<DetectedFrames, RecordingError> {
    let mut frames: [Vec<CameraFrame>; 2] = [Vec::new(), Vec::new()];
    for (cam, topic) in [topics::GT_CAM_LEFT_CORNERS, topics::GT_CAM_RIGHT_CORNERS].iter().enumerate() {
        if session.channel_by_topic(topic).is_none() {
            return Err(RecordingError::Content { file: session.file.clone(), what: format!("no {topic}: not a simulated session") });
        }
        for (m, t) in session.decode::<TagCorners>(topic)? {
            let detections = true_detections(&t);
            frames[cam].push(CameraFrame { camera: cam, sequence: m.sequence, start: t.header.stamp, detections, error: None });
        }
        frames[cam].sort_by_key(|f| f.start);
    }
    Ok(DetectedFrames { frames, timing: DetectTiming::default(), tracked: [0, 0] })
}

/// Every camera frame of a session, with its camera, sequence and capture time.
fn frame_jobs(session: &Session) -> Result<Vec<(usize, u32, Nanos, Pixels)>, RecordingError> {
    let mut jobs: Vec<(usize, u32, Nanos, Pixels)> = Vec::new();
    for (cam, (_, compressed, raw)) in CAMERAS.iter().enumerate() {
        if session.channel_by_topic(compressed).is_some() {
            for (m, c) in session.decode::<CompressedImage>(compressed)? {
                jobs.push((cam, m.sequence, c.header.stamp, Pixels::Jpeg(c.data)));
            }
        } else if session.channel_by_topic(raw).is_some() {
            for (m, i) in session.decode::<Image>(raw)? {
                if i.encoding != "mono8" {
                    return Err(RecordingError::Content {
                        file: session.file.clone(),
                        what: format!("camera frames on {raw} in {:?}: only mono8 raw frames are read", i.encoding),
                    });
                }
                jobs.push((
                    cam,
                    m.sequence,
                    i.header.stamp,
                    Pixels::Mono8 { width: i.width, height: i.height, step: i.step, data: i.data },
                ));
            }
        } else {
            return Err(RecordingError::Content {
                file: session.file.clone(),
                what: format!("no {compressed} or {raw} topic for the {} camera", CAMERAS[cam].0),
            });
        }
    }
    Ok(jobs)
}
