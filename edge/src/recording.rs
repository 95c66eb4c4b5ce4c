//! The rim between recordings and tracking: camera frames out of a session (decoded and detected
//! in parallel, one detector per thread), and tracking results written back as session topics.

use std::path::Path;
use std::time::Instant;

use indicatif::ProgressBar;
use nalgebra::Isometry3;
use opencv::core::Vector;
use opencv::prelude::*;
use rayon::prelude::*;
use sonotrack_shared::calibration::{Calibration, CameraCalibration};
use sonotrack_shared::image::GrayView;
use sonotrack_shared::session::msgs::{
    CompressedImage, Header, Image, PoseStamped, PoseWithCovarianceStamped, TagCorners, TrackingQuality,
};
use sonotrack_shared::session::{topics, Session, SessionError, SessionWriter};
use sonotrack_shared::Nanos;

use crate::detect::apriltag3::AprilTag3Detector;
use crate::detect::opencv_aruco::OpenCvArucoDetector;
use crate::detect::tracking::{PosePredictor, SearchMode, TrackingDetector};
use crate::detect::{DetectError, TagDetection, TagDetector};
use crate::pose::{solve_view, ViewPoseOptions};
use crate::refine::inputs::{refine_frames, us_input, US_SIDE};
use crate::refine::merge::lag_frames;
use crate::refine::model::RefineModel;
use crate::refine::stage::{RefineStage, RefinedSample};
use crate::track::{CameraFrame, ImageSample, TrackResult, TrackingConfig};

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
enum Pixels {
    Jpeg(Vec<u8>),
    Mono8 { width: u32, height: u32, step: u32, data: Vec<u8> },
}

const CAMERAS: [(&str, &str, &str); 2] =
    [("left", topics::CAM_LEFT_COMPRESSED, "/cam_left/image_raw"), ("right", topics::CAM_RIGHT_COMPRESSED, "/cam_right/image_raw")];

/// Decodes and detects every camera frame of a session. A frame that cannot be decoded or
/// whose size is not the calibration's is kept, with the reason, and searched no further.
pub fn camera_frames<D, F>(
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
    ms.sort_by(|a, b| a.total_cmp(b));
    let pick = |q: f64| ms.get(((ms.len() as f64 - 1.0) * q).round() as usize).copied().unwrap_or(f64::NAN);
    DetectTiming { median_ms: pick(0.5), p90_ms: pick(0.9), frames: ms.len() }
}

/// Decodes a recorded frame and hands its grey view (or why there is none) to `f`.
fn with_view(px: &Pixels, c: &CameraCalibration, name: &str, f: impl FnOnce(Result<GrayView, String>)) {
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
pub fn camera_frames_tracking(
    session: &Session,
    cal: &Calibration,
    progress: Option<&ProgressBar>,
) -> Result<DetectedFrames, RecordingError> {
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
    pub view: Result<crate::pose::ViewPose, crate::pose::ViewPoseError>,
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

/// Every camera frame with the simulator's true corners of its fully visible tags.
fn true_corner_frames(session: &Session) -> Result<DetectedFrames, RecordingError> {
    let mut frames: [Vec<CameraFrame>; 2] = [Vec::new(), Vec::new()];
    for (cam, topic) in [topics::GT_CAM_LEFT_CORNERS, topics::GT_CAM_RIGHT_CORNERS].iter().enumerate() {
        if session.channel_by_topic(topic).is_none() {
            return Err(RecordingError::Content { file: session.file.clone(), what: format!("no {topic}: not a simulated session") });
        }
        for (m, t) in session.decode::<TagCorners>(topic)? {
            let detections = (0..t.ids.len())
                .filter(|&k| t.visible[4 * k..4 * k + 4].iter().all(|&v| v == 1))
                .map(|k| TagDetection {
                    id: t.ids[k] as u32,
                    corners: std::array::from_fn(|j| [t.corners[8 * k + 2 * j] as f64, t.corners[8 * k + 2 * j + 1] as f64]),
                    decision_margin: None,
                })
                .collect();
            frames[cam].push(CameraFrame { camera: cam, sequence: m.sequence, start: t.header.stamp, detections, error: None });
        }
        frames[cam].sort_by_key(|f| f.start);
    }
    Ok(DetectedFrames { frames, timing: DetectTiming::default(), tracked: [0, 0] })
}

/// Every ultrasound frame's (sequence, capture time).
pub fn us_captures(session: &Session) -> Result<Vec<(u32, Nanos)>, RecordingError> {
    let mut v: Vec<_> = session.decode::<Image>(topics::US_IMAGE)?.into_iter().map(|(m, i)| (m.sequence, i.header.stamp)).collect();
    v.sort_by_key(|x| x.1);
    Ok(v)
}

/// Every readable US frame's refinement input ([`us_input`]), by sequence. A frame that is not
/// mono8 or is smaller than the input is left out (its windows pass the camera pose through).
pub fn us_inputs(session: &Session) -> Result<std::collections::HashMap<u32, Vec<f32>>, RecordingError> {
    let images = session.decode::<Image>(topics::US_IMAGE)?;
    Ok(images
        .into_par_iter()
        .filter(|(_, i)| i.encoding == "mono8" && i.width as usize >= US_SIDE && i.height as usize >= US_SIDE)
        .filter(|(_, i)| i.data.len() >= (i.height as usize - 1) * i.step as usize + i.width as usize)
        .map(|(m, i)| {
            let (w, h, step) = (i.width as usize, i.height as usize, i.step as usize);
            let rows: Vec<u8> = (0..h).flat_map(|y| &i.data[y * step..y * step + w]).copied().collect();
            (m.sequence, us_input(&rows, w, h))
        })
        .collect())
}

/// What refining a tracked recording gave, beside the refined poses that replace its image poses.
pub struct RefineRun {
    pub samples: Vec<RefinedSample>,
    /// The Dual-Cam image poses before refinement.
    pub camera_images: Vec<ImageSample>,
    pub lag_frames: usize,
    pub lag_ns: Nanos,
    /// Per frame: the per-frame graphs (encoder and frame context), and the window model (one
    /// window per frame), ms each.
    pub frame_ms: Vec<f64>,
    pub window_ms: Vec<f64>,
    pub refined_windows: usize,
    pub skipped_windows: usize,
}

/// Refines a tracked recording with `model`, as the refine node would have live: the stage fed
/// in capture order, the lag from the nominal US frame rate. `result.images` become the refined poses.
pub fn refine_tracked(
    session: &Session,
    cfg: &TrackingConfig,
    result: &mut TrackResult,
    us: &[(u32, Nanos)],
    model: &mut RefineModel,
    us_fps: f64,
) -> Result<RefineRun, RecordingError> {
    let frames = refine_frames(cfg, result, us);
    let inputs = us_inputs(session)?;
    let period = (1e9 / us_fps) as Nanos;
    let lag = lag_frames(period);
    let err = |e: crate::refine::model::RefineError| RecordingError::Content { file: session.file.clone(), what: e.to_string() };
    let mut stage = RefineStage::new(model, lag);
    let mut samples = Vec::with_capacity(frames.len());
    for f in frames {
        let input = inputs.get(&f.sequence).map(|v| v.as_slice());
        samples.extend(stage.push(f, input).map_err(err)?);
    }
    samples.extend(stage.finish());
    let (refined_windows, skipped_windows) = (stage.refined_windows, stage.skipped_windows);
    let (frame_ms, window_ms) = stage.timing();
    let camera_images = std::mem::take(&mut result.images);
    let back = cfg.centre_offset().inverse();
    result.images = samples
        .iter()
        .map(|s| ImageSample {
            sequence: s.sequence,
            capture: s.capture,
            t_board_image: s.t_board_centre.map(|p| p * back),
            reason: if s.t_board_centre.is_some() { String::new() } else { s.reason.clone() },
        })
        .collect();
    Ok(RefineRun {
        samples,
        camera_images,
        lag_frames: lag,
        lag_ns: lag as Nanos * period,
        frame_ms,
        window_ms,
        refined_windows,
        skipped_windows,
    })
}

fn covariance36(c: &nalgebra::Matrix6<f64>) -> [f64; 36] {
    let mut out = [0.0; 36];
    for r in 0..6 {
        for k in 0..6 {
            out[6 * r + k] = c[(r, k)];
        }
    }
    out
}

/// Writes the input session with the tracking results added.
pub fn write_tracked(input: &Session, cfg: &TrackingConfig, result: &TrackResult, out: &Path) -> Result<(), RecordingError> {
    write_tracked_refined(input, cfg, result, None, out)
}

/// [`write_tracked`] for a refined result: `/sonotrack/image_pose` holds the refined poses, the
/// Dual-Cam ones move to `/sonotrack/camera_image_pose`, and a `refine` tracking-quality record
/// per US frame says whether it was refined (with the lag) or passed through, and why.
pub fn write_tracked_refined(
    input: &Session,
    cfg: &TrackingConfig,
    result: &TrackResult,
    refine: Option<&RefineRun>,
    out: &Path,
) -> Result<(), RecordingError> {
    let mut w = SessionWriter::create(out)?;
    for a in &input.attachments {
        w.attach(&a.name, &a.media_type, &a.data, input.messages.first().map_or(0, |m| m.log_time))?;
    }
    // New messages are logged when they could have been computed: with the frame they come from.
    enum New {
        View(usize, PoseWithCovarianceStamped),
        Probe(PoseWithCovarianceStamped),
        Image(PoseStamped, PoseStamped),
        CameraImage(PoseStamped),
        Quality(TrackingQuality),
    }
    let mut added: Vec<(Nanos, New)> = Vec::new();
    let quality = |t: Nanos, source: &str, valid: bool, reason: &str, tags: [usize; 2], rms: f64, cov: f64, crlb: f64| TrackingQuality {
        header: Header::new(t, "board"),
        source: source.into(),
        valid,
        reason: reason.into(),
        tags_left: tags[0] as u16,
        tags_right: tags[1] as u16,
        reprojection_rms_px: rms,
        covariance_trace: cov,
        crlb_translation_mm: crlb,
    };
    for (c, views) in result.views.iter().enumerate() {
        for v in views {
            let mut tags = [0, 0];
            tags[c] = v.tags_used;
            let name = ["left", "right"][c];
            if let Some(p) = v.t_board_probe {
                added.push((
                    v.t,
                    New::View(
                        c,
                        PoseWithCovarianceStamped { header: Header::new(v.t, "board"), pose: p, covariance: covariance36(&v.covariance) },
                    ),
                ));
            }
            added.push((
                v.t,
                New::Quality(quality(
                    v.t,
                    name,
                    v.t_board_probe.is_some(),
                    &v.reason,
                    tags,
                    v.reprojection_rms_px,
                    v.covariance.trace(),
                    f64::NAN,
                )),
            ));
        }
    }
    for f in &result.fused {
        match &f.estimate {
            Some(e) => {
                added.push((
                    f.t,
                    New::Probe(PoseWithCovarianceStamped {
                        header: Header::new(f.t, "board"),
                        pose: e.t_board_probe,
                        covariance: covariance36(&e.covariance),
                    }),
                ));
                added.push((
                    f.t,
                    New::Quality(quality(
                        f.t,
                        "dual",
                        true,
                        &f.reason,
                        e.tags_used,
                        e.reprojection_rms_px,
                        e.covariance.trace(),
                        e.crlb_translation_mm,
                    )),
                ));
            }
            None => added.push((f.t, New::Quality(quality(f.t, "dual", false, &f.reason, [0, 0], f64::NAN, f64::NAN, f64::NAN)))),
        }
    }
    let centre = cfg.centre_offset();
    for i in &result.images {
        match i.t_board_image {
            Some(p) => {
                let origin = PoseStamped { header: Header::new(i.capture, "board"), pose: p };
                let centre_pose: Isometry3<f64> = p * centre;
                added.push((i.capture, New::Image(origin, PoseStamped { header: Header::new(i.capture, "board"), pose: centre_pose })));
                added.push((i.capture, New::Quality(quality(i.capture, "image", true, "", [0, 0], f64::NAN, f64::NAN, f64::NAN))));
            }
            None => {
                added.push((i.capture, New::Quality(quality(i.capture, "image", false, &i.reason, [0, 0], f64::NAN, f64::NAN, f64::NAN))))
            }
        }
    }
    if let Some(r) = refine {
        for i in &r.camera_images {
            if let Some(p) = i.t_board_image {
                added.push((i.capture, New::CameraImage(PoseStamped { header: Header::new(i.capture, "board"), pose: p })));
            }
        }
        let lag = format!("lag {} frames ({:.0} ms)", r.lag_frames, r.lag_ns as f64 / 1e6);
        for s in &r.samples {
            let reason = if s.refined { format!("refined, {lag}") } else { format!("{}, {lag}", s.reason) };
            added.push((s.capture, New::Quality(quality(s.capture, "refine", s.refined, &reason, [0, 0], f64::NAN, f64::NAN, f64::NAN))));
        }
    }
    added.sort_by_key(|a| a.0);
    let mut k = 0;
    let write_new = |w: &mut SessionWriter<_>, (t, n): &(Nanos, New)| -> Result<(), SessionError> {
        match n {
            New::View(c, m) => w.write([topics::VIEW_POSE_LEFT, topics::VIEW_POSE_RIGHT][*c], m, *t, *t, None),
            New::Probe(m) => w.write(topics::PROBE_POSE, m, *t, *t, None),
            New::Image(o, c) => {
                w.write(topics::IMAGE_POSE, o, *t, *t, None)?;
                w.write(topics::IMAGE_CENTRE_POSE, c, *t, *t, None)
            }
            New::CameraImage(m) => w.write(topics::CAMERA_IMAGE_POSE, m, *t, *t, None),
            New::Quality(q) => w.write(topics::TRACKING_QUALITY, q, *t, *t, None),
        }
    };
    let mut inputs: Vec<&sonotrack_shared::session::RawMessage> = input.messages.iter().collect();
    inputs.sort_by_key(|m| m.log_time);
    for m in inputs {
        while k < added.len() && added[k].0 <= m.log_time {
            write_new(&mut w, &added[k])?;
            k += 1;
        }
        w.write_raw(&input.channels[&m.channel], m)?;
    }
    for a in &added[k..] {
        write_new(&mut w, a)?;
    }
    w.finish()?;
    Ok(())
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

/// Every US frame's pose in a tracked recording (what `process` wrote), in capture order, as the
/// serial link carries it: valid with `T_board_image` where `/sonotrack/image_pose` has one,
/// invalid where the tracking quality says the frame has none.
pub fn image_pose_stream(session: &Session) -> Result<Vec<sonotrack_shared::wire::ImagePose>, RecordingError> {
    use sonotrack_shared::wire::ImagePose;
    if session.channel_by_topic(topics::TRACKING_QUALITY).is_none() {
        return Err(RecordingError::Content {
            file: session.file.clone(),
            what: format!("no {}: not a tracked recording (run sonotrack-edge process first)", topics::TRACKING_QUALITY),
        });
    }
    let poses: std::collections::HashMap<Nanos, Isometry3<f64>> =
        session.decode::<PoseStamped>(topics::IMAGE_POSE)?.into_iter().map(|(_, p)| (p.header.stamp, p.pose)).collect();
    let sequence: std::collections::HashMap<Nanos, u32> = us_captures(session)?.into_iter().map(|(s, t)| (t, s)).collect();
    let mut out: Vec<ImagePose> = session
        .decode::<TrackingQuality>(topics::TRACKING_QUALITY)?
        .into_iter()
        .filter(|(_, q)| q.source == "image")
        .map(|(_, q)| {
            let t = q.header.stamp;
            let pose = if q.valid { poses.get(&t) } else { None };
            ImagePose::new(sequence.get(&t).copied().unwrap_or(0), t, pose)
        })
        .collect();
    out.sort_by_key(|p| p.capture_ns);
    Ok(out)
}

/// A tracked recording (what `process` wrote) as the OpenIGTLink stream the live edge sends, in
/// capture order: `ProbeToReference` at every fused probe pose; for every US frame with a pose,
/// `ImageToReference` and the frame itself as an IMAGE placed by it (as PLUS streams tracked
/// frames); a STATUS whenever the frames' validity changes (with the reason when they turn
/// invalid). Returns (capture time, encoded message) pairs.
pub fn igtl_stream(session: &Session) -> Result<Vec<(Nanos, Vec<u8>)>, RecordingError> {
    use sonotrack_shared::igtl;
    let cal = session.calibration()?;
    let poses = image_pose_stream(session)?;
    let reasons: std::collections::HashMap<Nanos, String> = session
        .decode::<TrackingQuality>(topics::TRACKING_QUALITY)?
        .into_iter()
        .filter(|(_, q)| q.source == "image" && !q.valid)
        .map(|(_, q)| (q.header.stamp, q.reason))
        .collect();
    let frames: std::collections::HashMap<Nanos, Image> =
        session.decode::<Image>(topics::US_IMAGE)?.into_iter().map(|(_, i)| (i.header.stamp, i)).collect();
    let spacing = cal.ultrasound.pixel_spacing_mm;
    let mut out: Vec<(Nanos, Vec<u8>)> = Vec::new();
    let mut id = 0u32;
    let mut next_id = || {
        id += 1;
        id
    };
    for (_, p) in session.decode::<PoseWithCovarianceStamped>(topics::PROBE_POSE)? {
        out.push((p.header.stamp, igtl::transform("ProbeToReference", p.header.stamp, next_id(), &p.pose)));
    }
    let mut was_valid = None;
    for p in &poses {
        let t = p.capture_ns;
        let valid = p.valid;
        if was_valid != Some(valid) {
            let (code, name, text) = if valid {
                (1, "OK", "tracking".to_string())
            } else {
                (13, "TrackingInvalid", reasons.get(&t).cloned().unwrap_or_default())
            };
            out.push((t, igtl::status("Tracking", t, next_id(), code, name, &text)));
            was_valid = Some(valid);
        }
        let (Some(pose), Some(frame)) = (p.t_board_image(), frames.get(&t)) else { continue };
        if frame.encoding != "mono8" || frame.step != frame.width {
            return Err(RecordingError::Content {
                file: session.file.clone(),
                what: format!("{} at {t}: {} with step {}, expected packed mono8", topics::US_IMAGE, frame.encoding, frame.step),
            });
        }
        out.push((t, igtl::transform("ImageToReference", t, next_id(), &pose)));
        let image = igtl::ImageFrame { width: frame.width as u16, height: frame.height as u16, pixels: &frame.data, spacing_mm: spacing };
        out.push((t, igtl::image("Image_Reference", t, next_id(), &image, &pose)));
    }
    out.sort_by_key(|m| m.0);
    Ok(out)
}
