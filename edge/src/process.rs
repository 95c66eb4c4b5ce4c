//! `process`: a recording tracked (and refined) offline in one streaming pass, so that an
//! hour-long session costs the memory of a short one.
//!
//! The session's messages are read in file order one chunk at a time ([`SessionReader`]). Each
//! camera frame goes to a detector thread (one per camera for the tracking detector, which
//! carries each camera's pose forward; a pool for the detectors that search every frame alone);
//! the detections come back into the streaming stages the live graph runs ([`FusionStage`],
//! [`ImagePoseStage`], [`RefineStage`]), fed in exactly the order the whole-session
//! [`sonotrack_vision::track::track`] feeds them: camera frames by (start, camera), each fused
//! group after the US frames captured before it. That order needs only a short look-ahead
//! (the cameras' and the grabber's latencies), so every buffer here holds a fraction of a second.
//!
//! The output is the input with the tracking topics added, each new message logged at the time it
//! belongs to; a window of one second of log time merges the two in log-time order.

use std::collections::{BTreeMap, BinaryHeap, HashMap, VecDeque};
use std::path::Path;
use std::sync::mpsc::{Receiver, SyncSender};
use std::sync::{Arc, Mutex};

use indicatif::ProgressBar;
use nalgebra::Isometry3;
use sonotrack_shared::calibration::Calibration;
use sonotrack_shared::session::msgs::{
    CompressedImage, Header, Image, PoseStamped, PoseWithCovarianceStamped, RosMessage, TagCorners, TrackingQuality,
};
use sonotrack_shared::session::{topics, ChannelInfo, RawMessage, SessionError, SessionReader, SessionWriter};
use sonotrack_shared::stats::quantile_of_sorted;
use sonotrack_shared::Nanos;
use sonotrack_vision::detect::apriltag3::AprilTag3Detector;
use sonotrack_vision::detect::opencv_aruco::OpenCvArucoDetector;
use sonotrack_vision::detect::tracking::SearchMode;
use sonotrack_vision::detect::{DetectError, TagDetector};
use sonotrack_vision::recorded::{true_detections, with_view, CameraTracker, DetectorChoice, Pixels, RecordingError, CAMERAS};
use sonotrack_vision::track::{CameraFrame, FusedGroup, FusedSample, FusionStage, ImagePoseStage, ImageSample, TrackingConfig, ViewSample};

use crate::capture::FrameRateMeter;
use crate::refine::inputs::{us_input, RefineFrame, US_SIDE};
use crate::refine::merge::lag_frames;
use crate::refine::model::RefineModel;
use crate::refine::stage::{RefineStage, RefinedSample};

/// The camera frame rate assumed for a recording whose camera stamps do not tell one.
const FALLBACK_CAMERA_FPS: f64 = 30.0;

/// Log time the output holds messages back to put new ones among them in order.
const MERGE_WINDOW_NS: Nanos = 1_000_000_000;

/// Detections in flight (sent to a detector, not yet back) before the reading waits.
const IN_FLIGHT: usize = 24;

/// What processing asked for besides the files.
pub struct ProcessOptions<'m> {
    pub detector: DetectorChoice,
    /// The refinement, with the US frame rate its lag is counted in (`None`: the recording's).
    pub refine: Option<(&'m mut RefineModel, Option<f64>)>,
}

/// What a processed recording gave: the figures `process` prints.
#[derive(Debug, Default)]
pub struct ProcessSummary {
    pub camera_fps: f64,
    /// Per camera: frames, and frames with a view pose.
    pub views: [(usize, usize); 2],
    pub fused_both: usize,
    pub fused_one: usize,
    pub fused_none: usize,
    /// US frames, and those with a pose.
    pub images: (usize, usize),
    /// Camera frames that could not be decoded or searched.
    pub unreadable_frames: usize,
    /// Detection time per frame, ms (median, 90th percentile) over the frames searched.
    pub detect_ms: (f64, f64),
    pub frames_searched: usize,
    /// Per camera, frames found by tracking (the tracking detector only).
    pub tracked: [usize; 2],
    /// Why poses are invalid, with counts (image and fused).
    pub invalid: BTreeMap<String, usize>,
    pub refine: Option<RefineSummary>,
}

#[derive(Debug, Default)]
pub struct RefineSummary {
    pub us_fps: f64,
    pub refined: usize,
    pub samples: usize,
    /// Frames passed through with the camera pose (and a pose).
    pub passed: usize,
    pub lag_frames: usize,
    pub lag_ns: Nanos,
    pub frame_ms_median: f64,
    pub window_ms_median: f64,
    pub refined_windows: usize,
    pub skipped_windows: usize,
}

/// Tracks (and refines) the recording `input` into `out`; see the module docs.
pub fn process_session(
    input: &Path,
    out: &Path,
    options: ProcessOptions,
    progress: Option<&ProgressBar>,
) -> Result<ProcessSummary, RecordingError> {
    let reader = SessionReader::open(input)?;
    let file = reader.file().to_string();
    let cal = reader.calibration()?;
    let camera_fps = camera_rate_hz(&reader)?.unwrap_or_else(|| {
        tracing::warn!("{file}: camera stamps give no frame rate; assuming {FALLBACK_CAMERA_FPS} fps");
        FALLBACK_CAMERA_FPS
    });
    let cfg = TrackingConfig::from_calibration(&cal, camera_fps);
    let sources = camera_sources(&reader, options.detector)?;
    let refine = match options.refine {
        Some((model, fps)) => {
            let us_fps = match fps {
                Some(f) => f,
                None => recorded_rate_hz(&reader, topics::US_IMAGE)?.ok_or_else(|| RecordingError::Content {
                    file: file.clone(),
                    what: format!("{}: too few frames to tell the US frame rate (give --us-fps)", topics::US_IMAGE),
                })?,
            };
            let mut r = Refinement::new(model, us_fps);
            r.file = file.clone();
            Some(r)
        }
        None => None,
    };

    let channels: BTreeMap<u16, ChannelInfo> = reader.channels().clone();
    let all: Vec<&str> = channels.values().map(|c| c.topic.as_str()).collect();
    let stream = reader.messages(&all)?.intact();
    if let Some(pb) = progress {
        pb.set_length(stream.total());
    }
    let mut output = MergedOutput::new(SessionWriter::create(out)?);
    let mut attachments = Some(reader.attachments().to_vec());
    let mut track = Tracking::new(&cfg, refine);
    let mut summary = ProcessSummary { camera_fps, ..Default::default() };
    let mut detect_ms: Vec<f32> = Vec::new();

    std::thread::scope(|scope| -> Result<(), RecordingError> {
        let detectors = Detectors::start(scope, options.detector, &cal, &file)?;
        let present = sources.iter().map(|s| s.as_ref().is_some_and(|s| reader.count(s.topic) > 0)).collect();
        let mut order = FrameOrder::new(present);
        let mut camera_messages = [0usize; 2];
        for item in stream {
            let (_, raw) = item?;
            let Some(channel) = channels.get(&raw.channel) else {
                return Err(SessionError::Corrupt {
                    file: file.clone(),
                    offset: 0,
                    what: format!("message on channel {} the summary does not list", raw.channel),
                }
                .into());
            };
            let topic = channel.topic.as_str();
            if let Some(list) = attachments.take() {
                for a in list {
                    if let Some(data) = reader.attachment(&a.name)? {
                        output.writer.attach(&data.name, &data.media_type, &data.data, raw.log_time)?;
                    }
                }
            }
            let input_time = raw.log_time;
            if let Some(cam) = sources.iter().position(|s| s.as_ref().is_some_and(|s| s.topic == topic)) {
                let source = sources[cam].as_ref().expect("found");
                camera_messages[cam] += 1;
                match decode_frame(source, &raw, camera_messages[cam] - 1, &file)? {
                    Decoded::Pixels(start, px) => {
                        let key = order.dispatched(cam, start, raw.log_time);
                        detectors.send(Job { key, camera: cam, sequence: raw.sequence, start, pixels: px }, &file)?;
                    }
                    Decoded::Truth(frame) => {
                        let key = order.dispatched(cam, frame.start, raw.log_time);
                        order.returned(key, frame);
                    }
                }
            } else if topic == topics::US_IMAGE {
                let image = Image::decode(&raw.data).map_err(|source| SessionError::Decode {
                    file: file.clone(),
                    topic: topic.into(),
                    index: summary.images.0,
                    ty: Image::TYPE,
                    source,
                })?;
                summary.images.0 += 1;
                track.us_frame(raw.sequence, &image);
            }
            output.input(channel, raw);
            // Take back what the detectors finished; wait for them when too much is in flight.
            while let Some(done) = detectors.take(order.in_flight() > IN_FLIGHT) {
                note_detection(&mut summary, &mut detect_ms, &done);
                order.returned(done.key, done.frame);
            }
            for frame in order.release(Some(input_time)) {
                track.camera_frame(frame, &mut output, &mut summary);
            }
            track.advance(false, &mut output, &mut summary);
            // New messages are logged at the time of what they come from: nothing still held
            // can give one earlier than the earliest it holds.
            let held = [order.earliest(), track.earliest_held()].into_iter().flatten().min();
            output.flush_before(held.map_or(input_time, |h| h.min(input_time)) - MERGE_WINDOW_NS)?;
            if let Some(pb) = progress {
                pb.inc(1);
            }
        }
        if let Some(list) = attachments.take() {
            for a in list {
                if let Some(data) = reader.attachment(&a.name)? {
                    output.writer.attach(&data.name, &data.media_type, &data.data, 0)?;
                }
            }
        }
        for done in detectors.finish() {
            note_detection(&mut summary, &mut detect_ms, &done);
            order.returned(done.key, done.frame);
        }
        if order.in_flight() > 0 {
            return Err(RecordingError::Content {
                file: file.clone(),
                what: format!("{} camera frames never came back from their detector (a detector thread failed)", order.in_flight()),
            });
        }
        for frame in order.release(None) {
            track.camera_frame(frame, &mut output, &mut summary);
        }
        track.end(&mut output, &mut summary)?;
        Ok(())
    })?;
    output.finish()?;
    detect_ms.sort_unstable_by(f32::total_cmp);
    let ms: Vec<f64> = detect_ms.iter().map(|&m| m as f64).collect();
    summary.detect_ms = (quantile_of_sorted(&ms, 0.5), quantile_of_sorted(&ms, 0.9));
    summary.frames_searched = ms.len();
    Ok(summary)
}

fn note_detection(summary: &mut ProcessSummary, ms: &mut Vec<f32>, done: &Detected) {
    if done.frame.error.is_some() {
        summary.unreadable_frames += 1;
    } else if let Some(t) = done.ms {
        ms.push(t as f32);
    }
    summary.tracked[done.frame.camera] += done.tracked as usize;
}

/// A recorded stream's frame rate, measured from its first frames' sequence numbers and capture
/// stamps as the live nodes measure theirs ([`FrameRateMeter`]: the median interval, a standard
/// rate when within 2 % of one), so `process` times a recording as the graph replaying it does.
/// `None` for a topic the session lacks or whose stamps give no rate.
pub fn recorded_rate_hz(reader: &SessionReader, topic: &str) -> Result<Option<f64>, RecordingError> {
    let Some(channel) = reader.channel_by_topic(topic) else { return Ok(None) };
    let schema = channel.schema_name.clone();
    let mut meter = FrameRateMeter::new(FrameRateMeter::INTERVALS);
    let mut meter_frames = 0usize;
    for item in reader.messages(&[topic])?.intact().take(4 * FrameRateMeter::INTERVALS) {
        let (_, m) = item?;
        let (stamp, ty) = if schema == CompressedImage::TYPE {
            (CompressedImage::decode(&m.data).map(|c| c.header.stamp), CompressedImage::TYPE)
        } else {
            (Image::decode(&m.data).map(|i| i.header.stamp), Image::TYPE)
        };
        let index = meter_frames;
        meter_frames += 1;
        let stamp = stamp.map_err(|source| SessionError::Decode { file: reader.file().into(), topic: topic.into(), index, ty, source })?;
        if meter.observe(m.sequence as u64, stamp).is_some() {
            break;
        }
    }
    Ok(meter.settle())
}

/// The cameras' frame rate: the left camera's (MJPEG, else raw), else the right's.
fn camera_rate_hz(reader: &SessionReader) -> Result<Option<f64>, RecordingError> {
    for (_, compressed, raw) in CAMERAS {
        for topic in [compressed, raw] {
            if let Some(rate) = recorded_rate_hz(reader, topic)? {
                return Ok(Some(rate));
            }
        }
    }
    Ok(None)
}

/// Where one camera's frames are read from.
struct CameraSource {
    topic: &'static str,
    kind: SourceKind,
}

#[derive(Clone, Copy)]
enum SourceKind {
    Jpeg,
    Mono8,
    TrueCorners,
}

fn camera_sources(reader: &SessionReader, choice: DetectorChoice) -> Result<Vec<Option<CameraSource>>, RecordingError> {
    let content = |what: String| RecordingError::Content { file: reader.file().to_string(), what };
    (0..2)
        .map(|cam| {
            let (name, compressed, raw) = CAMERAS[cam];
            if choice == DetectorChoice::Truth {
                let topic = [topics::GT_CAM_LEFT_CORNERS, topics::GT_CAM_RIGHT_CORNERS][cam];
                reader.expect_type::<TagCorners>(topic).map_err(|_| content(format!("no {topic}: not a simulated session")))?;
                return Ok(Some(CameraSource { topic, kind: SourceKind::TrueCorners }));
            }
            if reader.channel_by_topic(compressed).is_some() {
                reader.expect_type::<CompressedImage>(compressed)?;
                Ok(Some(CameraSource { topic: compressed, kind: SourceKind::Jpeg }))
            } else if reader.channel_by_topic(raw).is_some() {
                reader.expect_type::<Image>(raw)?;
                Ok(Some(CameraSource { topic: raw, kind: SourceKind::Mono8 }))
            } else {
                Err(content(format!("no {compressed} or {raw} topic for the {name} camera")))
            }
        })
        .collect()
}

enum Decoded {
    Pixels(Nanos, Pixels),
    Truth(CameraFrame),
}

fn decode_frame(source: &CameraSource, raw: &RawMessage, index: usize, file: &str) -> Result<Decoded, RecordingError> {
    let cam = CAMERAS.iter().position(|c| c.1 == source.topic || c.2 == source.topic);
    let cam = cam.unwrap_or_else(|| if source.topic == topics::GT_CAM_LEFT_CORNERS { 0 } else { 1 });
    let decode_error = |ty: &'static str, source_error| SessionError::Decode {
        file: file.into(),
        topic: source.topic.into(),
        index,
        ty,
        source: source_error,
    };
    Ok(match source.kind {
        SourceKind::Jpeg => {
            let c = CompressedImage::decode(&raw.data).map_err(|e| decode_error(CompressedImage::TYPE, e))?;
            Decoded::Pixels(c.header.stamp, Pixels::Jpeg(c.data))
        }
        SourceKind::Mono8 => {
            let i = Image::decode(&raw.data).map_err(|e| decode_error(Image::TYPE, e))?;
            if i.encoding != "mono8" {
                return Err(RecordingError::Content {
                    file: file.into(),
                    what: format!("camera frames on {} in {:?}: only mono8 raw frames are read", source.topic, i.encoding),
                });
            }
            Decoded::Pixels(i.header.stamp, Pixels::Mono8 { width: i.width, height: i.height, step: i.step, data: i.data })
        }
        SourceKind::TrueCorners => {
            let t = TagCorners::decode(&raw.data).map_err(|e| decode_error(TagCorners::TYPE, e))?;
            let detections = true_detections(&t);
            Decoded::Truth(CameraFrame { camera: cam, sequence: raw.sequence, start: t.header.stamp, detections, error: None })
        }
    })
}

/// A camera frame for a detector.
struct Job {
    key: FrameKey,
    camera: usize,
    sequence: u32,
    start: Nanos,
    pixels: Pixels,
}

/// A frame back from a detector.
struct Detected {
    key: FrameKey,
    frame: CameraFrame,
    /// Detection time, ms (`None` for a frame not searched).
    ms: Option<f64>,
    tracked: bool,
}

/// The detector threads: one per camera for the tracking detector (each camera's frames in
/// order), a pool otherwise; none for true corners.
struct Detectors {
    inputs: Vec<SyncSender<Job>>,
    /// Per camera, the input it sends to (both the same for a pool).
    route: [usize; 2],
    results: Receiver<Detected>,
    sent: std::cell::Cell<usize>,
    back: std::cell::Cell<usize>,
}

impl Detectors {
    fn start<'scope, 'env>(
        scope: &'scope std::thread::Scope<'scope, 'env>,
        choice: DetectorChoice,
        cal: &'env Calibration,
        file: &str,
    ) -> Result<Detectors, RecordingError> {
        let (done_tx, results) = std::sync::mpsc::channel::<Detected>();
        let mut inputs = Vec::new();
        let route = match choice {
            DetectorChoice::Truth => [0, 0],
            DetectorChoice::Tracking => {
                for cam in 0..2 {
                    let c = &cal.cameras[CAMERAS[cam].0];
                    // Made here to fail before any work; each thread makes its own.
                    CameraTracker::new(cal.board(), c.pinhole())?;
                    let (tx, rx) = std::sync::mpsc::sync_channel::<Job>(IN_FLIGHT);
                    let done = done_tx.clone();
                    scope.spawn(move || {
                        let mut tracker = CameraTracker::new(cal.board(), c.pinhole()).expect("made once above");
                        for job in rx {
                            let mut frame = CameraFrame {
                                camera: job.camera,
                                sequence: job.sequence,
                                start: job.start,
                                detections: Vec::new(),
                                error: None,
                            };
                            let (mut ms, mut tracked) = (None, false);
                            with_view(&job.pixels, c, CAMERAS[cam].0, |view| match view {
                                Err(e) => {
                                    tracker.lost(job.start);
                                    frame.error = Some(e);
                                }
                                Ok(v) => match tracker.track(&v, job.start) {
                                    Ok(t) => {
                                        ms = Some(t.detect_ms);
                                        tracked = t.mode == SearchMode::Tracked;
                                        frame.detections = t.detections;
                                    }
                                    Err(e) => frame.error = Some(e.to_string()),
                                },
                            });
                            if done.send(Detected { key: job.key, frame, ms, tracked }).is_err() {
                                break;
                            }
                        }
                    });
                    inputs.push(tx);
                }
                [0, 1]
            }
            DetectorChoice::OpenCv | DetectorChoice::AprilTag3 => {
                let make = move || -> Result<Box<dyn TagDetector>, DetectError> {
                    Ok(match choice {
                        DetectorChoice::OpenCv => Box::new(OpenCvArucoDetector::tag36h11()?),
                        _ => Box::new(AprilTag3Detector::tag36h11(2.0)?),
                    })
                };
                let (tx, rx) = std::sync::mpsc::sync_channel::<Job>(IN_FLIGHT);
                let rx = Arc::new(Mutex::new(rx));
                make()?;
                for _ in 0..std::thread::available_parallelism().map_or(2, |n| n.get()) {
                    let (rx, done) = (rx.clone(), done_tx.clone());
                    scope.spawn(move || {
                        let mut detector = make().expect("made once above");
                        loop {
                            let Ok(job) = rx.lock().expect("job queue").recv() else { break };
                            let mut frame = CameraFrame {
                                camera: job.camera,
                                sequence: job.sequence,
                                start: job.start,
                                detections: Vec::new(),
                                error: None,
                            };
                            let mut ms = None;
                            let c = &cal.cameras[CAMERAS[job.camera].0];
                            with_view(&job.pixels, c, CAMERAS[job.camera].0, |view| {
                                let begun = std::time::Instant::now();
                                match view.and_then(|v| detector.detect(&v).map_err(|e| e.to_string())) {
                                    Ok(d) => {
                                        frame.detections = d;
                                        ms = Some(begun.elapsed().as_secs_f64() * 1e3);
                                    }
                                    Err(e) => frame.error = Some(e),
                                }
                            });
                            if done.send(Detected { key: job.key, frame, ms, tracked: false }).is_err() {
                                break;
                            }
                        }
                    });
                }
                inputs.push(tx);
                [0, 0]
            }
        };
        tracing::debug!("{file}: {} detector input(s)", inputs.len());
        Ok(Detectors { inputs, route, results, sent: 0.into(), back: 0.into() })
    }

    fn send(&self, job: Job, file: &str) -> Result<(), RecordingError> {
        self.sent.set(self.sent.get() + 1);
        self.inputs[self.route[job.camera]]
            .send(job)
            .map_err(|_| RecordingError::Content { file: file.into(), what: "a detector thread ended early (it failed on a frame)".into() })
    }

    /// A finished frame: waiting for one when `wait` and any is in flight.
    fn take(&self, wait: bool) -> Option<Detected> {
        let got = if wait && self.back.get() < self.sent.get() { self.results.recv().ok() } else { self.results.try_recv().ok() };
        if got.is_some() {
            self.back.set(self.back.get() + 1);
        }
        got
    }

    /// Every frame still in flight; the threads end.
    fn finish(self) -> Vec<Detected> {
        drop(self.inputs);
        let missing = self.sent.get() - self.back.get();
        self.results.iter().take(missing).collect()
    }
}

/// Puts detected frames back into (start, camera) order, each released once no frame that
/// sorts before it can still come: every camera still streaming has been read past its start. A
/// camera silent for [`CAMERA_SILENT_NS`] of log time (unplugged, or not begun) holds nothing back.
struct FrameOrder {
    /// Per camera, the start and log time of its newest frame read.
    newest: Vec<Option<(Nanos, Nanos)>>,
    /// Cameras whose frames the recording has at all.
    present: Vec<bool>,
    /// The first input's log time.
    began: Option<Nanos>,
    /// By (start, camera, ticket): a frame sent out, and back once detected.
    pending: BTreeMap<FrameKey, Option<CameraFrame>>,
    tickets: u64,
    in_flight: usize,
}

type FrameKey = (Nanos, usize, u64);

/// Log time a camera may send nothing before the other's frames go on without it.
const CAMERA_SILENT_NS: Nanos = 2_000_000_000;

impl FrameOrder {
    fn new(present: Vec<bool>) -> Self {
        FrameOrder { newest: vec![None; present.len()], present, began: None, pending: BTreeMap::new(), tickets: 0, in_flight: 0 }
    }

    /// A frame read; its key comes back with it.
    fn dispatched(&mut self, camera: usize, start: Nanos, log_time: Nanos) -> FrameKey {
        let newest = self.newest[camera].map_or(start, |(n, _)| n.max(start));
        self.newest[camera] = Some((newest, log_time));
        self.tickets += 1;
        let key = (start, camera, self.tickets);
        self.pending.insert(key, None);
        self.in_flight += 1;
        key
    }

    fn returned(&mut self, key: FrameKey, frame: CameraFrame) {
        if let Some(slot) = self.pending.get_mut(&key).filter(|s| s.is_none()) {
            *slot = Some(frame);
            self.in_flight -= 1;
        }
    }

    fn in_flight(&self) -> usize {
        self.in_flight
    }

    /// The earliest start still held.
    fn earliest(&self) -> Option<Nanos> {
        self.pending.keys().next().map(|k| k.0)
    }

    /// The frames now in order, at input log time `now` (`None`: the input has ended).
    fn release(&mut self, now: Option<Nanos>) -> Vec<CameraFrame> {
        if let (Some(t), None) = (now, self.began) {
            self.began = Some(t);
        }
        let horizon = now.map(|now| {
            (0..self.newest.len())
                .filter(|&c| self.present[c])
                .filter(|&c| now - self.newest[c].map_or(self.began.unwrap_or(now), |n| n.1) <= CAMERA_SILENT_NS)
                .map(|c| self.newest[c].map_or(Nanos::MIN, |n| n.0))
                .min()
        });
        let mut out = Vec::new();
        while let Some(mut entry) = self.pending.first_entry() {
            let ready = entry.get().is_some() && horizon.is_none_or(|h| h.is_none_or(|h| entry.key().0 <= h));
            if !ready {
                break;
            }
            out.push(entry.get_mut().take().expect("ready"));
            entry.remove();
        }
        out
    }
}

/// The streaming stages of tracking (and refinement), fed as [`sonotrack_vision::track::track`]
/// feeds them.
struct Tracking<'m> {
    cfg: TrackingConfig,
    fusion: FusionStage,
    images: ImagePoseStage,
    /// Fused groups waiting for the US frames captured before them.
    groups: VecDeque<FusedGroup>,
    /// US frames (sequence, capture) not yet given to the image stages, in capture order.
    us: VecDeque<(u32, Nanos)>,
    newest_us: Option<Nanos>,
    refine: Option<Refinement<'m>>,
}

impl<'m> Tracking<'m> {
    fn new(cfg: &TrackingConfig, refine: Option<Refinement<'m>>) -> Self {
        Tracking {
            cfg: cfg.clone(),
            fusion: FusionStage::new(cfg),
            images: ImagePoseStage::new(cfg),
            groups: VecDeque::new(),
            us: VecDeque::new(),
            newest_us: None,
            refine: refine.map(|r| r.with_views(cfg)),
        }
    }

    /// The earliest time of what the stages still hold and will log messages at.
    fn earliest_held(&self) -> Option<Nanos> {
        let refine = self.refine.as_ref().and_then(|r| r.order.front().map(|o| o.1));
        [self.groups.front().map(|g| g.fused.t), self.us.front().map(|u| u.1), refine].into_iter().flatten().min()
    }

    fn us_frame(&mut self, sequence: u32, image: &Image) {
        let capture = image.header.stamp;
        self.us.push_back((sequence, capture));
        self.newest_us = Some(self.newest_us.map_or(capture, |n| n.max(capture)));
        if let Some(r) = &mut self.refine {
            r.us_frame(sequence, image);
        }
    }

    fn camera_frame(&mut self, frame: CameraFrame, out: &mut MergedOutput, summary: &mut ProcessSummary) {
        for g in self.fusion.push(frame) {
            self.groups.push_back(g);
        }
        self.advance(false, out, summary);
    }

    /// Gives the image stages every group whose earlier US frames are all in (all, `ending`).
    fn advance(&mut self, ending: bool, out: &mut MergedOutput, summary: &mut ProcessSummary) {
        while let Some(g) = self.groups.front() {
            // The grabber stopped (or never began): a group waits at most two seconds for it.
            let newest_group = self.groups.back().map_or(g.fused.t, |b| b.fused.t);
            let us_past = self.newest_us.is_some_and(|n| n > g.fused.t);
            if !(ending || us_past || newest_group - g.fused.t > 2_000_000_000) {
                break;
            }
            let g = self.groups.pop_front().expect("front");
            while let Some(&(s, t)) = self.us.front().filter(|u| u.1 <= g.fused.t) {
                self.us.pop_front();
                let decided = self.images.push_us(s, t);
                self.images_decided(decided, out, summary);
                if let Some(r) = &mut self.refine {
                    r.push_us(s, t);
                }
            }
            let decided = self.images.push_fused(&g.fused);
            self.images_decided(decided, out, summary);
            if let Some(r) = &mut self.refine {
                r.push_views(&g.views);
            }
            for v in &g.views {
                write_view(out, v, summary);
            }
            write_fused(out, &g.fused, summary);
        }
    }

    fn images_decided(&mut self, decided: Vec<ImageSample>, out: &mut MergedOutput, summary: &mut ProcessSummary) {
        for i in decided {
            match &mut self.refine {
                Some(r) => {
                    if let Some(p) = i.t_board_image {
                        out.add(i.capture, New::CameraImage(PoseStamped { header: Header::new(i.capture, "board"), pose: p }));
                    }
                    r.push_dual(i);
                }
                None => write_image(out, &self.cfg, &i, summary),
            }
        }
        if let Some(r) = &mut self.refine {
            for s in r.refine_ready() {
                write_refined(out, &self.cfg, r, &s, summary);
            }
        }
    }

    fn end(&mut self, out: &mut MergedOutput, summary: &mut ProcessSummary) -> Result<(), RecordingError> {
        for g in self.fusion.finish() {
            self.groups.push_back(g);
        }
        self.advance(true, out, summary);
        while let Some((s, t)) = self.us.pop_front() {
            let decided = self.images.push_us(s, t);
            self.images_decided(decided, out, summary);
            if let Some(r) = &mut self.refine {
                r.push_us(s, t);
            }
        }
        let decided = self.images.finish();
        self.images_decided(decided, out, summary);
        if let Some(r) = &mut self.refine {
            r.finish_views();
            for s in r.refine_ready() {
                write_refined(out, &self.cfg, r, &s, summary);
            }
            for s in r.finish() {
                write_refined(out, &self.cfg, r, &s, summary);
            }
            if let Some(e) = r.failure.take() {
                return Err(e);
            }
            summary.refine = Some(r.summary());
        }
        Ok(())
    }
}

/// The refinement's streaming side: each view's own image poses, the Dual-Cam ones, each US
/// frame's input, joined per frame into the [`RefineStage`].
struct Refinement<'m> {
    stage: RefineStage<'m>,
    us_fps: f64,
    period: Nanos,
    views: Option<[ImagePoseStage; 2]>,
    /// Per US frame: the left, right and Dual-Cam image samples as they are decided.
    joined: BTreeMap<u32, [Option<ImageSample>; 3]>,
    /// US frames in capture order, waiting for their three samples.
    order: VecDeque<(u32, Nanos)>,
    inputs: HashMap<u32, Vec<f32>>,
    centre: Isometry3<f64>,
    file: String,
    samples: usize,
    refined: usize,
    passed: usize,
    failure: Option<RecordingError>,
}

impl<'m> Refinement<'m> {
    fn new(model: &'m mut RefineModel, us_fps: f64) -> Self {
        let period = (1e9 / us_fps) as Nanos;
        Refinement {
            stage: RefineStage::new(model, lag_frames(period)),
            us_fps,
            period,
            views: None,
            joined: BTreeMap::new(),
            order: VecDeque::new(),
            inputs: HashMap::new(),
            centre: Isometry3::identity(),
            file: String::new(),
            samples: 0,
            refined: 0,
            passed: 0,
            failure: None,
        }
    }

    fn with_views(mut self, cfg: &TrackingConfig) -> Self {
        self.views = Some([ImagePoseStage::new(cfg), ImagePoseStage::new(cfg)]);
        self.centre = cfg.centre_offset();
        self
    }

    fn us_frame(&mut self, sequence: u32, i: &Image) {
        let (w, h, step) = (i.width as usize, i.height as usize, i.step as usize);
        let readable = i.encoding == "mono8" && w >= US_SIDE && h >= US_SIDE && i.data.len() >= (h - 1) * step + w;
        if readable {
            let rows: Vec<u8> = (0..h).flat_map(|y| &i.data[y * step..y * step + w]).copied().collect();
            self.inputs.insert(sequence, us_input(&rows, w, h));
        }
    }

    fn push_us(&mut self, sequence: u32, capture: Nanos) {
        self.order.push_back((sequence, capture));
        let views = self.views.as_mut().expect("views");
        for (k, stage) in views.iter_mut().enumerate() {
            for d in stage.push_us(sequence, capture) {
                let seq = d.sequence;
                self.joined.entry(seq).or_default()[k] = Some(d);
            }
        }
    }

    fn push_views(&mut self, views: &[ViewSample]) {
        let stages = self.views.as_mut().expect("views");
        for v in views {
            for d in stages[v.camera].push_view(v) {
                let seq = d.sequence;
                self.joined.entry(seq).or_default()[v.camera] = Some(d);
            }
        }
    }

    fn finish_views(&mut self) {
        let stages = self.views.as_mut().expect("views");
        for (k, stage) in stages.iter_mut().enumerate() {
            for d in stage.finish() {
                let seq = d.sequence;
                self.joined.entry(seq).or_default()[k] = Some(d);
            }
        }
    }

    fn push_dual(&mut self, i: ImageSample) {
        let seq = i.sequence;
        self.joined.entry(seq).or_default()[2] = Some(i);
    }

    /// Refines the US frames, in capture order, whose three samples are all in.
    fn refine_ready(&mut self) -> Vec<RefinedSample> {
        let mut out = Vec::new();
        while let Some(&(sequence, capture)) = self.order.front() {
            let complete = self.joined.get(&sequence).is_some_and(|j| j.iter().all(|s| s.is_some()));
            if !complete {
                break;
            }
            self.order.pop_front();
            let [l, r, d] = self.joined.remove(&sequence).expect("complete").map(|s| s.expect("complete"));
            let frame = RefineFrame {
                sequence,
                capture,
                left: l.t_board_image.map(|p| p * self.centre),
                right: r.t_board_image.map(|p| p * self.centre),
                dual: d.t_board_image.map(|p| p * self.centre),
                reason: d.reason.clone(),
            };
            let input = self.inputs.remove(&sequence);
            match self.stage.push(frame, input.as_deref()) {
                Ok(samples) => out.extend(samples),
                Err(e) => {
                    if self.failure.is_none() {
                        self.failure = Some(RecordingError::Content { file: self.file.clone(), what: e.to_string() });
                    }
                }
            }
        }
        out
    }

    fn finish(&mut self) -> Vec<RefinedSample> {
        self.stage.finish()
    }

    fn lag(&self) -> String {
        let lag = self.stage.lag();
        format!("lag {lag} frames ({:.0} ms)", (lag as Nanos * self.period) as f64 / 1e6)
    }

    fn summary(&self) -> RefineSummary {
        let (frame_ms, window_ms) = self.stage.timing();
        let lag = self.stage.lag();
        RefineSummary {
            us_fps: self.us_fps,
            refined: self.refined,
            samples: self.samples,
            passed: self.passed,
            lag_frames: lag,
            lag_ns: lag as Nanos * self.period,
            frame_ms_median: sonotrack_shared::stats::median(&frame_ms),
            window_ms_median: sonotrack_shared::stats::median(&window_ms),
            refined_windows: self.stage.refined_windows,
            skipped_windows: self.stage.skipped_windows,
        }
    }
}

fn covariance36(c: &nalgebra::Matrix6<f64>) -> [f64; 36] {
    std::array::from_fn(|k| c[(k / 6, k % 6)])
}

#[allow(clippy::too_many_arguments)]
fn quality(t: Nanos, source: &str, valid: bool, reason: &str, tags: [usize; 2], rms: f64, cov: f64, crlb: f64) -> TrackingQuality {
    TrackingQuality {
        header: Header::new(t, "board"),
        source: source.into(),
        valid,
        reason: reason.into(),
        tags_left: tags[0] as u16,
        tags_right: tags[1] as u16,
        reprojection_rms_px: rms,
        covariance_trace: cov,
        crlb_translation_mm: crlb,
    }
}

fn write_view(out: &mut MergedOutput, v: &ViewSample, summary: &mut ProcessSummary) {
    let c = v.camera;
    let mut tags = [0, 0];
    tags[c] = v.tags_used;
    summary.views[c].0 += 1;
    if let Some(p) = v.t_board_probe {
        summary.views[c].1 += 1;
        let m = PoseWithCovarianceStamped { header: Header::new(v.t, "board"), pose: p, covariance: covariance36(&v.covariance) };
        out.add(v.t, New::View(c, m));
    }
    let name = ["left", "right"][c];
    let q = quality(v.t, name, v.t_board_probe.is_some(), &v.reason, tags, v.reprojection_rms_px, v.covariance.trace(), f64::NAN);
    out.add(v.t, New::Quality(q));
}

fn write_fused(out: &mut MergedOutput, f: &FusedSample, summary: &mut ProcessSummary) {
    match &f.estimate {
        Some(e) => {
            if e.both_views() {
                summary.fused_both += 1;
            } else {
                summary.fused_one += 1;
            }
            let m = PoseWithCovarianceStamped {
                header: Header::new(f.t, "board"),
                pose: e.t_board_probe,
                covariance: covariance36(&e.covariance),
            };
            out.add(f.t, New::Probe(m));
            let q = quality(f.t, "dual", true, &f.reason, e.tags_used, e.reprojection_rms_px, e.covariance.trace(), e.crlb_translation_mm);
            out.add(f.t, New::Quality(q));
        }
        None => {
            summary.fused_none += 1;
            *summary.invalid.entry(f.reason.clone()).or_default() += 1;
            out.add(f.t, New::Quality(quality(f.t, "dual", false, &f.reason, [0, 0], f64::NAN, f64::NAN, f64::NAN)));
        }
    }
}

fn write_image(out: &mut MergedOutput, cfg: &TrackingConfig, i: &ImageSample, summary: &mut ProcessSummary) {
    let t = i.capture;
    match i.t_board_image {
        Some(p) => {
            summary.images.1 += 1;
            let origin = PoseStamped { header: Header::new(t, "board"), pose: p };
            let centre = PoseStamped { header: Header::new(t, "board"), pose: p * cfg.centre_offset() };
            out.add(t, New::Image(origin, centre));
            out.add(t, New::Quality(quality(t, "image", true, "", [0, 0], f64::NAN, f64::NAN, f64::NAN)));
        }
        None => {
            *summary.invalid.entry(i.reason.clone()).or_default() += 1;
            out.add(t, New::Quality(quality(t, "image", false, &i.reason, [0, 0], f64::NAN, f64::NAN, f64::NAN)));
        }
    }
}

/// A refined frame: its image pose (refined, or the camera's passed through) and whether and why.
fn write_refined(out: &mut MergedOutput, cfg: &TrackingConfig, r: &mut Refinement, s: &RefinedSample, summary: &mut ProcessSummary) {
    let back = cfg.centre_offset().inverse();
    let image = ImageSample {
        sequence: s.sequence,
        capture: s.capture,
        t_board_image: s.t_board_centre.map(|p| p * back),
        reason: if s.t_board_centre.is_some() { String::new() } else { s.reason.clone() },
    };
    write_image(out, cfg, &image, summary);
    r.samples += 1;
    r.refined += s.refined as usize;
    r.passed += (!s.refined && s.t_board_centre.is_some()) as usize;
    let lag = r.lag();
    let reason = if s.refined { format!("refined, {lag}") } else { format!("{}, {lag}", s.reason) };
    out.add(s.capture, New::Quality(quality(s.capture, "refine", s.refined, &reason, [0, 0], f64::NAN, f64::NAN, f64::NAN)));
}

/// A message the processing adds.
enum New {
    View(usize, PoseWithCovarianceStamped),
    Probe(PoseWithCovarianceStamped),
    Image(PoseStamped, PoseStamped),
    CameraImage(PoseStamped),
    Quality(TrackingQuality),
}

enum Pending {
    Input(ChannelInfo, RawMessage),
    New(New),
}

/// One entry of the merge: by time, a new message before an input one of the same time, then in
/// the order they came.
struct Entry {
    time: Nanos,
    input: bool,
    order: u64,
    what: Pending,
}

impl PartialEq for Entry {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == std::cmp::Ordering::Equal
    }
}
impl Eq for Entry {}
impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Entry {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        // Reversed: the heap gives the earliest first.
        (other.time, other.input, other.order).cmp(&(self.time, self.input, self.order))
    }
}

/// The output session: input and new messages merged in log-time order within a window.
struct MergedOutput {
    writer: SessionWriter<std::io::BufWriter<std::fs::File>>,
    heap: BinaryHeap<Entry>,
    order: u64,
}

impl MergedOutput {
    fn new(writer: SessionWriter<std::io::BufWriter<std::fs::File>>) -> Self {
        MergedOutput { writer, heap: BinaryHeap::new(), order: 0 }
    }

    fn push(&mut self, time: Nanos, input: bool, what: Pending) {
        self.order += 1;
        self.heap.push(Entry { time, input, order: self.order, what });
    }

    fn input(&mut self, channel: &ChannelInfo, m: RawMessage) {
        self.push(m.log_time, true, Pending::Input(channel.clone(), m));
    }

    fn add(&mut self, t: Nanos, n: New) {
        self.push(t, false, Pending::New(n));
    }

    /// Writes everything logged before `t`.
    fn flush_before(&mut self, t: Nanos) -> Result<(), SessionError> {
        while self.heap.peek().is_some_and(|e| e.time < t) {
            let e = self.heap.pop().expect("peeked");
            self.write(e)?;
        }
        Ok(())
    }

    fn write(&mut self, e: Entry) -> Result<(), SessionError> {
        let (w, t) = (&mut self.writer, e.time);
        match e.what {
            Pending::Input(channel, m) => w.write_raw(&channel, &m),
            Pending::New(New::View(c, m)) => w.write([topics::VIEW_POSE_LEFT, topics::VIEW_POSE_RIGHT][c], &m, t, t, None),
            Pending::New(New::Probe(m)) => w.write(topics::PROBE_POSE, &m, t, t, None),
            Pending::New(New::Image(o, c)) => {
                w.write(topics::IMAGE_POSE, &o, t, t, None)?;
                w.write(topics::IMAGE_CENTRE_POSE, &c, t, t, None)
            }
            Pending::New(New::CameraImage(m)) => w.write(topics::CAMERA_IMAGE_POSE, &m, t, t, None),
            Pending::New(New::Quality(q)) => w.write(topics::TRACKING_QUALITY, &q, t, t, None),
        }
    }

    fn finish(mut self) -> Result<(), SessionError> {
        self.flush_before(Nanos::MAX)?;
        self.writer.finish().map(|_| ())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(camera: usize, start: Nanos) -> CameraFrame {
        CameraFrame { camera, sequence: 0, start, detections: Vec::new(), error: None }
    }

    #[test]
    fn frames_come_out_by_start_and_a_silent_camera_holds_nothing_back() {
        const MS: Nanos = 1_000_000;
        let mut order = FrameOrder::new(vec![true, true]);
        // Left at 0 and 33 ms, right at 10 ms, back out of order; equal starts do not collide.
        let l0 = order.dispatched(0, 0, 40 * MS);
        let r0 = order.dispatched(1, 10 * MS, 50 * MS);
        let l1 = order.dispatched(0, 33 * MS, 73 * MS);
        let l1b = order.dispatched(0, 33 * MS, 74 * MS);
        order.returned(l1, frame(0, 33 * MS));
        order.returned(r0, frame(1, 10 * MS));
        assert!(order.release(Some(80 * MS)).is_empty(), "the first frame is not back");
        order.returned(l0, frame(0, 0));
        let out: Vec<_> = order.release(Some(80 * MS)).iter().map(|f| (f.camera, f.start)).collect();
        // Up to the right camera's newest start: 33 ms waits for what the right sends next.
        assert_eq!(out, [(0, 0), (1, 10 * MS)]);
        order.returned(l1b, frame(0, 33 * MS));
        assert_eq!(order.in_flight(), 0);
        // The right camera goes quiet: after two seconds the left goes on alone.
        let l2 = order.dispatched(0, 1_000 * MS, 1_040 * MS);
        order.returned(l2, frame(0, 1_000 * MS));
        assert!(order.release(Some(1_040 * MS)).is_empty());
        assert_eq!(order.release(Some(2_100 * MS)).len(), 3);
        // The end releases everything back.
        let l3 = order.dispatched(0, 2_200 * MS, 2_240 * MS);
        order.returned(l3, frame(0, 2_200 * MS));
        assert_eq!(order.release(None).len(), 1);
        assert_eq!(order.earliest(), None);
    }
}
