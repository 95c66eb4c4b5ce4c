//! The rim between recordings and the edge's tracking: a tracked recording's poses as
//! `igtl-replay` and `serial-replay` send them (streamed), and the whole-session refinement the
//! refinement benchmark and its training data use. `process` itself streams
//! ([`crate::process`]); camera frames come out of a session through [`sonotrack_vision::recorded`].

use nalgebra::Isometry3;
use rayon::prelude::*;
use sonotrack_shared::session::msgs::{Image, PoseStamped, PoseWithCovarianceStamped, RosMessage, TrackingQuality};
use sonotrack_shared::session::{topics, RawMessage, Session, SessionError, SessionReader};
use sonotrack_shared::Nanos;
use sonotrack_vision::recorded::RecordingError;
use sonotrack_vision::track::{ImageSample, TrackResult, TrackingConfig};

use crate::refine::inputs::{refine_frames, us_input, US_SIDE};
use crate::refine::merge::lag_frames;
use crate::refine::model::RefineModel;
use crate::refine::stage::{RefineStage, RefinedSample};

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

/// How far out of capture order a topic's messages may come in the file and still be put back
/// in order: writers log a message when it is computed, which is close to its capture.
const REORDER_WINDOW_NS: Nanos = 1_000_000_000;

/// The most messages a topic's reorder buffer holds, whatever the stamps (at 30 Hz a 1 s window
/// holds 30), so that a topic whose stamps jump cannot make a stream hold the session.
const REORDER_MAX_HELD: usize = 512;

type Stamped<T> = Box<dyn Iterator<Item = Result<(Nanos, T), SessionError>>>;

/// One topic of a session, as far as it is intact, put in stamp order through a reorder window
/// of [`REORDER_WINDOW_NS`]: messages with equal stamps keep their file order. A message more
/// than the window behind one already given comes out when it arrives, with a warning naming
/// the topic (the stream's order there is then the file's, not capture order).
struct InStampOrder<T> {
    topic: &'static str,
    input: Stamped<T>,
    held: std::collections::BTreeMap<(Nanos, u64), T>,
    arrived: u64,
    newest: Nanos,
    given_up_to: Nanos,
    late: u64,
    ended: bool,
}

impl<T> InStampOrder<T> {
    /// `topic` decoded as `M`; `keep` maps a message to its stamp and what the stream needs of
    /// it, or leaves it out. A message that does not decode is an error naming the topic and
    /// the message's index in it, as [`Session::decode`] names it.
    fn open<M: RosMessage + 'static>(
        reader: &SessionReader,
        topic: &'static str,
        mut keep: impl FnMut(RawMessage, M) -> Option<(Nanos, T)> + 'static,
    ) -> Result<Self, SessionError> {
        reader.expect_type::<M>(topic)?;
        let file = reader.file().to_string();
        let mut index = 0usize;
        let input = reader.messages(&[topic])?.intact().filter_map(move |r| {
            let at = index;
            index += 1;
            let decoded = r.and_then(|(_, raw)| match M::decode(&raw.data) {
                Ok(m) => Ok((raw, m)),
                Err(source) => Err(SessionError::Decode { file: file.clone(), topic: topic.into(), index: at, ty: M::TYPE, source }),
            });
            match decoded {
                Ok((raw, m)) => keep(raw, m).map(Ok),
                Err(e) => Some(Err(e)),
            }
        });
        Ok(InStampOrder {
            topic,
            input: Box::new(input),
            held: Default::default(),
            arrived: 0,
            newest: Nanos::MIN,
            given_up_to: Nanos::MIN,
            late: 0,
            ended: false,
        })
    }

    /// Reads until the first held message is a window behind the newest (or the topic ends).
    fn fill(&mut self) -> Result<(), SessionError> {
        while !self.ended {
            if let Some((&(t, _), _)) = self.held.first_key_value() {
                if self.newest.saturating_sub(t) >= REORDER_WINDOW_NS || self.held.len() >= REORDER_MAX_HELD {
                    break;
                }
            }
            match self.input.next() {
                None => self.ended = true,
                Some(Err(e)) => {
                    self.ended = true;
                    return Err(e);
                }
                Some(Ok((t, v))) => {
                    if t < self.given_up_to {
                        self.late += 1;
                        if self.late == 1 {
                            tracing::warn!(
                                "{}: a message stamped {t} ns comes after one stamped {} ns (more than {} s apart in the file): sent out of capture order",
                                self.topic,
                                self.given_up_to,
                                REORDER_WINDOW_NS as f64 * 1e-9
                            );
                        }
                    }
                    self.newest = self.newest.max(t);
                    self.held.insert((t, self.arrived), v);
                    self.arrived += 1;
                }
            }
        }
        Ok(())
    }

    fn peek(&mut self) -> Result<Option<Nanos>, SessionError> {
        self.fill()?;
        Ok(self.held.first_key_value().map(|(k, _)| k.0))
    }

    fn pop(&mut self) -> Result<Option<(Nanos, T)>, SessionError> {
        self.fill()?;
        let first = self.held.pop_first().map(|((t, _), v)| (t, v));
        if let Some((t, _)) = &first {
            self.given_up_to = self.given_up_to.max(*t);
        }
        Ok(first)
    }
}

/// A topic looked up by stamp, the stamps asked for never decreasing: what a `HashMap` by stamp
/// of the whole topic gave (the last message of a stamp), holding only the messages of the
/// reorder window. Messages with stamps never asked for are passed over.
struct AtStamp<T> {
    stream: InStampOrder<T>,
    last: Option<(Nanos, Option<T>)>,
}

impl<T> AtStamp<T> {
    fn new(stream: InStampOrder<T>) -> Self {
        AtStamp { stream, last: None }
    }

    fn at(&mut self, t: Nanos) -> Result<Option<&mut T>, SessionError> {
        if self.last.as_ref().map(|l| l.0) != Some(t) {
            let mut found = None;
            while let Some(head) = self.stream.peek()? {
                if head > t {
                    break;
                }
                let (head, v) = self.stream.pop()?.expect("peeked");
                if head == t {
                    found = Some(v);
                }
            }
            self.last = Some((t, found));
        }
        Ok(self.last.as_mut().and_then(|l| l.1.as_mut()))
    }
}

/// The tracking-quality records of one US frame's capture time (one, but for a file that
/// repeats a stamp), with what the frame's other topics hold at that time.
struct FrameGroup {
    t: Nanos,
    poses: Vec<sonotrack_shared::wire::ImagePose>,
    /// The reason of the last invalid record, as the frame's `TrackingState` names it.
    reason: Option<String>,
    /// The US frame's sequence number, and its pixels when they were asked for.
    frame: Option<(u32, Option<Image>)>,
}

/// A tracked recording's US frames with their poses, in capture order, by merging
/// `/sonotrack/tracking_quality` (source "image"), `/sonotrack/image_pose` and `/us/image_raw`,
/// each read by its own stream.
struct FramePoses {
    quality: InStampOrder<(bool, String)>,
    poses: AtStamp<Isometry3<f64>>,
    frames: AtStamp<(u32, Option<Image>)>,
}

impl FramePoses {
    fn open(reader: &SessionReader, pixels: bool) -> Result<Self, RecordingError> {
        if reader.channel_by_topic(topics::TRACKING_QUALITY).is_none() {
            return Err(RecordingError::Content {
                file: reader.file().to_string(),
                what: format!("no {}: not a tracked recording (run sonotrack-edge process first)", topics::TRACKING_QUALITY),
            });
        }
        let poses = InStampOrder::open(reader, topics::IMAGE_POSE, |_, p: PoseStamped| Some((p.header.stamp, p.pose)))?;
        let frames =
            InStampOrder::open(reader, topics::US_IMAGE, move |m, i: Image| Some((i.header.stamp, (m.sequence, pixels.then_some(i)))))?;
        let quality = InStampOrder::open(reader, topics::TRACKING_QUALITY, |_, q: TrackingQuality| {
            (q.source == "image").then_some((q.header.stamp, (q.valid, q.reason)))
        })?;
        Ok(FramePoses { quality, poses: AtStamp::new(poses), frames: AtStamp::new(frames) })
    }

    fn next_group(&mut self) -> Result<Option<FrameGroup>, RecordingError> {
        use sonotrack_shared::wire::ImagePose;
        let Some((t, first)) = self.quality.pop()? else { return Ok(None) };
        let mut records = vec![first];
        while self.quality.peek()? == Some(t) {
            records.push(self.quality.pop()?.expect("peeked").1);
        }
        let pose = if records.iter().any(|r| r.0) { self.poses.at(t)?.copied() } else { None };
        let frame = self.frames.at(t)?.map(|f| (f.0, f.1.take()));
        let sequence = frame.as_ref().map_or(0, |f| f.0);
        let poses = records.iter().map(|r| ImagePose::new(sequence, t, if r.0 { pose.as_ref() } else { None })).collect();
        let reason = records.into_iter().rev().find(|r| !r.0).map(|r| r.1);
        Ok(Some(FrameGroup { t, poses, reason, frame }))
    }
}

/// Every US frame's pose in a tracked recording (what `process` wrote), in capture order, as the
/// serial link carries it: valid with `T_board_image` where `/sonotrack/image_pose` has one,
/// invalid where the tracking quality says the frame has none. Streamed: the session is read as
/// far as it is intact, a reorder window at a time ([`REORDER_WINDOW_NS`]).
pub fn image_pose_stream(reader: &SessionReader) -> Result<ImagePoses, RecordingError> {
    Ok(ImagePoses { frames: FramePoses::open(reader, false)?, ready: Default::default(), failed: false })
}

/// The stream of [`image_pose_stream`].
pub struct ImagePoses {
    frames: FramePoses,
    ready: std::collections::VecDeque<sonotrack_shared::wire::ImagePose>,
    failed: bool,
}

impl Iterator for ImagePoses {
    type Item = Result<sonotrack_shared::wire::ImagePose, RecordingError>;

    fn next(&mut self) -> Option<Self::Item> {
        while self.ready.is_empty() && !self.failed {
            match self.frames.next_group() {
                Ok(Some(g)) => self.ready.extend(g.poses),
                Ok(None) => return None,
                Err(e) => {
                    self.failed = true;
                    return Some(Err(e));
                }
            }
        }
        self.ready.pop_front().map(Ok)
    }
}

/// A tracked recording (what `process` wrote) as the OpenIGTLink stream the live edge sends, in
/// capture order: `ProbeToReference` at every fused probe pose; for every US frame with a pose,
/// `ImageToReference` and the frame itself as an IMAGE placed by it (as PLUS streams tracked
/// frames); a STATUS whenever the frames' validity changes (with the reason when they turn
/// invalid); after every US frame's pose a `TrackingState` STRING, as the links node sends it
/// (the tags and uncertainty of the last fused pose at or before the frame). Gives (capture
/// time, encoded message) pairs, streamed: five streams over the file (the US frames, their
/// poses, the probe poses and the tracking quality twice) merged by capture time, each holding
/// a reorder window ([`REORDER_WINDOW_NS`]). Message ids count the probe poses first, in file
/// order, then the frames' messages, as when the whole session was read.
pub fn igtl_stream(reader: &SessionReader) -> Result<IgtlStream, RecordingError> {
    let cal = reader.calibration()?;
    let frames = FramePoses::open(reader, true)?;
    let mut id = 0u32;
    let probes = InStampOrder::open(reader, topics::PROBE_POSE, move |_, p: PoseWithCovarianceStamped| {
        id += 1;
        let sigma = (p.covariance[0] + p.covariance[7] + p.covariance[14]).sqrt();
        Some((p.header.stamp, (id, p.pose, sigma)))
    })?;
    let tags = InStampOrder::open(reader, topics::TRACKING_QUALITY, |_, q: TrackingQuality| {
        (q.source == "dual" && q.valid).then_some((q.header.stamp, [q.tags_left as u32, q.tags_right as u32]))
    })?;
    Ok(IgtlStream {
        file: reader.file().to_string(),
        spacing: cal.ultrasound.pixel_spacing_mm,
        frames,
        next_frame: None,
        probes,
        tags: AtStamp::new(tags),
        probe: None,
        next_id: reader.count(topics::PROBE_POSE) as u32,
        was_valid: None,
        received: 0,
        dropped: 0,
        without_pose: 0,
        last_sequence: None,
        ready: Default::default(),
        failed: false,
    })
}

/// The stream of [`igtl_stream`].
pub struct IgtlStream {
    file: String,
    spacing: [f64; 2],
    frames: FramePoses,
    next_frame: Option<FrameGroup>,
    probes: InStampOrder<(u32, Isometry3<f64>, f64)>,
    tags: AtStamp<[u32; 2]>,
    /// The last fused probe pose sent: its tags per camera and 1-sigma translation.
    probe: Option<([u32; 2], f64)>,
    next_id: u32,
    was_valid: Option<bool>,
    received: u64,
    dropped: u64,
    without_pose: u64,
    last_sequence: Option<u32>,
    ready: std::collections::VecDeque<(Nanos, Vec<u8>)>,
    failed: bool,
}

impl IgtlStream {
    /// US frames' poses sent so far (the frames' messages given), for a progress bar.
    pub fn frames_sent(&self) -> u64 {
        self.received
    }

    fn id(&mut self) -> u32 {
        self.next_id += 1;
        self.next_id
    }

    /// Queues the next message(s) in capture order: a probe pose at or before the next frame
    /// goes first. `false` when both streams have ended.
    fn advance(&mut self) -> Result<bool, RecordingError> {
        use sonotrack_shared::igtl;
        if self.next_frame.is_none() {
            self.next_frame = self.frames.next_group()?;
        }
        let frame_t = self.next_frame.as_ref().map(|g| g.t);
        if let Some(tp) = self.probes.peek()? {
            if frame_t.is_none_or(|tf| tp <= tf) {
                let (t, (id, pose, sigma)) = self.probes.pop()?.expect("peeked");
                let tags = self.tags.at(t)?.copied().unwrap_or_default();
                self.probe = Some((tags, sigma));
                self.ready.push_back((t, igtl::transform("ProbeToReference", t, id, &pose)));
                return Ok(true);
            }
        }
        let Some(mut group) = self.next_frame.take() else { return Ok(false) };
        let t = group.t;
        let reason = group.reason.take();
        let (sequence, pixels) = match group.frame.take() {
            Some((s, p)) => (Some(s), p),
            None => (None, None),
        };
        for p in &group.poses {
            let valid = p.t_board_image().is_some();
            if let Some(sequence) = sequence {
                self.dropped += self.last_sequence.map_or(0, |l| sequence.saturating_sub(l).saturating_sub(1) as u64);
                self.last_sequence = Some(sequence);
            }
            self.received += 1;
            self.without_pose += !valid as u64;
            let state = crate::nodes::links::TrackingState {
                valid,
                reason: reason.as_deref(),
                tags: self.probe.map(|f| f.0),
                sigma_mm: self.probe.map(|f| f.1),
                us_received: self.received,
                us_dropped: self.dropped,
                images_without_pose: self.without_pose,
            }
            .text();
            if self.was_valid != Some(valid) {
                let (code, name, text) =
                    if valid { (1, "OK", "tracking".to_string()) } else { (13, "TrackingInvalid", reason.clone().unwrap_or_default()) };
                let id = self.id();
                self.ready.push_back((t, igtl::status("Tracking", t, id, code, name, &text)));
                self.was_valid = Some(valid);
            }
            let (Some(pose), Some(frame)) = (p.t_board_image(), pixels.as_ref()) else {
                let id = self.id();
                self.ready.push_back((t, igtl::string(crate::nodes::links::TRACKING_STATE_DEVICE, t, id, &state)));
                continue;
            };
            if frame.encoding != "mono8" || frame.step != frame.width {
                return Err(RecordingError::Content {
                    file: self.file.clone(),
                    what: format!("{} at {t}: {} with step {}, expected packed mono8", topics::US_IMAGE, frame.encoding, frame.step),
                });
            }
            let id = self.id();
            self.ready.push_back((t, igtl::transform("ImageToReference", t, id, &pose)));
            let image =
                igtl::ImageFrame { width: frame.width as u16, height: frame.height as u16, pixels: &frame.data, spacing_mm: self.spacing };
            let id = self.id();
            self.ready.push_back((t, igtl::image("Image_Reference", t, id, &image, &pose)));
            let id = self.id();
            self.ready.push_back((t, igtl::string(crate::nodes::links::TRACKING_STATE_DEVICE, t, id, &state)));
        }
        Ok(true)
    }
}

impl Iterator for IgtlStream {
    type Item = Result<(Nanos, Vec<u8>), RecordingError>;

    fn next(&mut self) -> Option<Self::Item> {
        while self.ready.is_empty() && !self.failed {
            match self.advance() {
                Ok(true) => {}
                Ok(false) => return None,
                Err(e) => {
                    self.failed = true;
                    return Some(Err(e));
                }
            }
        }
        self.ready.pop_front().map(Ok)
    }
}

/// The whole-file functions the streams replaced, kept to check the streams give what they gave.
#[cfg(test)]
mod whole_file {
    use super::*;

    /// Every US frame's pose in a tracked recording (what `process` wrote), in capture order, as the
    /// serial link carries it: valid with `T_board_image` where `/sonotrack/image_pose` has one,
    /// invalid where the tracking quality says the frame has none.
    pub(super) fn image_pose_stream(session: &Session) -> Result<Vec<sonotrack_shared::wire::ImagePose>, RecordingError> {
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
    /// invalid); after every US frame's pose a `TrackingState` STRING, as the links node sends it
    /// (the tags and uncertainty of the last fused pose at or before the frame). Returns (capture
    /// time, encoded message) pairs.
    pub(super) fn igtl_stream(session: &Session) -> Result<Vec<(Nanos, Vec<u8>)>, RecordingError> {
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
        // The fused poses' tags per camera and 1-sigma translation, by time, for TrackingState.
        let mut fused: Vec<(Nanos, [u32; 2], f64)> = Vec::new();
        for (_, p) in session.decode::<PoseWithCovarianceStamped>(topics::PROBE_POSE)? {
            out.push((p.header.stamp, igtl::transform("ProbeToReference", p.header.stamp, next_id(), &p.pose)));
            let sigma = (p.covariance[0] + p.covariance[7] + p.covariance[14]).sqrt();
            fused.push((p.header.stamp, [0, 0], sigma));
        }
        let tags: std::collections::HashMap<Nanos, [u32; 2]> = session
            .decode::<TrackingQuality>(topics::TRACKING_QUALITY)?
            .into_iter()
            .filter(|(_, q)| q.source == "dual" && q.valid)
            .map(|(_, q)| (q.header.stamp, [q.tags_left as u32, q.tags_right as u32]))
            .collect();
        for f in &mut fused {
            f.1 = tags.get(&f.0).copied().unwrap_or_default();
        }
        fused.sort_by_key(|f| f.0);
        // The US frames' device counter: a gap is a dropped frame.
        let mut sequences: Vec<(Nanos, u32)> =
            session.decode::<Image>(topics::US_IMAGE)?.into_iter().map(|(m, i)| (i.header.stamp, m.sequence)).collect();
        sequences.sort_by_key(|s| s.0);
        let (mut was_valid, mut received, mut dropped, mut without_pose, mut last_sequence) = (None, 0u64, 0u64, 0u64, None::<u32>);
        for p in &poses {
            let t = p.capture_ns;
            let valid = p.t_board_image().is_some();
            if let Ok(k) = sequences.binary_search_by_key(&t, |s| s.0) {
                let sequence = sequences[k].1;
                dropped += last_sequence.map_or(0, |l| sequence.saturating_sub(l).saturating_sub(1) as u64);
                last_sequence = Some(sequence);
            }
            received += 1;
            without_pose += !valid as u64;
            let probe = fused.partition_point(|f| f.0 <= t).checked_sub(1).map(|k| fused[k]);
            let state = crate::nodes::links::TrackingState {
                valid,
                reason: reasons.get(&t).map(|r| r.as_str()),
                tags: probe.map(|f| f.1),
                sigma_mm: probe.map(|f| f.2),
                us_received: received,
                us_dropped: dropped,
                images_without_pose: without_pose,
            };
            if was_valid != Some(valid) {
                let (code, name, text) = if valid {
                    (1, "OK", "tracking".to_string())
                } else {
                    (13, "TrackingInvalid", reasons.get(&t).cloned().unwrap_or_default())
                };
                out.push((t, igtl::status("Tracking", t, next_id(), code, name, &text)));
                was_valid = Some(valid);
            }
            let (Some(pose), Some(frame)) = (p.t_board_image(), frames.get(&t)) else {
                out.push((t, igtl::string(crate::nodes::links::TRACKING_STATE_DEVICE, t, next_id(), &state.text())));
                continue;
            };
            if frame.encoding != "mono8" || frame.step != frame.width {
                return Err(RecordingError::Content {
                    file: session.file.clone(),
                    what: format!("{} at {t}: {} with step {}, expected packed mono8", topics::US_IMAGE, frame.encoding, frame.step),
                });
            }
            out.push((t, igtl::transform("ImageToReference", t, next_id(), &pose)));
            let image =
                igtl::ImageFrame { width: frame.width as u16, height: frame.height as u16, pixels: &frame.data, spacing_mm: spacing };
            out.push((t, igtl::image("Image_Reference", t, next_id(), &image, &pose)));
            out.push((t, igtl::string(crate::nodes::links::TRACKING_STATE_DEVICE, t, next_id(), &state.text())));
        }
        // Stable: a frame's messages keep their order (its TrackingState after its IMAGE).
        out.sort_by_key(|m| m.0);
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sonotrack_hil_tests::motion::Pattern;
    use sonotrack_hil_tests::schedule::SimConfig;
    use sonotrack_shared::session::msgs::Header;
    use sonotrack_shared::session::SessionWriter;
    use std::path::Path;

    /// A simulated recording with tracking topics written as a tracker that lags would write
    /// them: poses logged 0.3-0.7 s after their capture, some frames' records swapped in the
    /// file, a frame with two quality records, runs of frames without a pose and of fused poses
    /// lost. The streams must still give exactly what reading the whole file gave.
    fn tracked_recording(dir: &Path) -> std::path::PathBuf {
        let raw = dir.join("raw.mcap");
        sonotrack_hil_tests::session::simulate(&SimConfig::new(Pattern::S, 31, 3.0), &raw, None).unwrap();
        let input = Session::open(&raw).unwrap();
        let mut added: Vec<(Nanos, Box<dyn Fn(&mut SessionWriter<std::io::BufWriter<std::fs::File>>) -> Result<(), SessionError>>)> =
            Vec::new();
        let quality = |t: Nanos, source: &str, valid: bool, reason: &str, tags: [u16; 2]| TrackingQuality {
            header: Header::new(t, "board"),
            source: source.into(),
            valid,
            reason: reason.into(),
            tags_left: tags[0],
            tags_right: tags[1],
            reprojection_rms_px: 0.3,
            covariance_trace: 0.01,
            crlb_translation_mm: 0.1,
        };
        for (k, (_, p)) in input.decode::<PoseStamped>(topics::GT_PROBE_POSE).unwrap().into_iter().enumerate() {
            let t = p.header.stamp;
            let lost = (20..35).contains(&(k % 60));
            let q = quality(t, "dual", !lost, if lost { "no tags" } else { "" }, [k as u16 % 7, 3]);
            if !lost {
                let mut covariance = [0.0; 36];
                covariance[0] = 0.01 * (1 + k % 5) as f64;
                covariance[7] = 0.02;
                covariance[14] = 0.03;
                let m = PoseWithCovarianceStamped { header: Header::new(t, "board"), pose: p.pose, covariance };
                added.push((t + 700_000_000, Box::new(move |w| w.write(topics::PROBE_POSE, &m, t + 700_000_000, t, None))));
            }
            added.push((t + 650_000_000, Box::new(move |w| w.write(topics::TRACKING_QUALITY, &q, t + 650_000_000, t, None))));
        }
        for (k, (_, i)) in input.decode::<Image>(topics::US_IMAGE).unwrap().into_iter().enumerate() {
            let t = i.header.stamp;
            // Every 10th frame logged before the one captured before it.
            let log = t + 300_000_000 - if k % 10 == 5 { 80_000_000 } else { 0 };
            let valid = !(15..25).contains(&(k % 40));
            if valid {
                let pose = Isometry3::new(
                    nalgebra::Vector3::new(k as f64, 2.0 * k as f64, 30.0),
                    nalgebra::Vector3::new(0.01 * k as f64, 0.2, 0.0),
                );
                let m = PoseStamped { header: Header::new(t, "board"), pose };
                added.push((log, Box::new(move |w| w.write(topics::IMAGE_POSE, &m, log, t, None))));
            }
            let q = quality(t, "image", valid, if valid { "" } else { "no fused pose near the frame" }, [0, 0]);
            added.push((log, Box::new(move |w| w.write(topics::TRACKING_QUALITY, &q, log, t, None))));
            if k == 7 {
                let again = quality(t, "image", false, "a second record", [0, 0]);
                added.push((log + 1, Box::new(move |w| w.write(topics::TRACKING_QUALITY, &again, log + 1, t, None))));
            }
        }
        added.sort_by_key(|a| a.0);
        let path = dir.join("tracked.mcap");
        let mut w = SessionWriter::create(&path).unwrap();
        for a in &input.attachments {
            w.attach(&a.name, &a.media_type, &a.data, 0).unwrap();
        }
        let mut k = 0;
        for m in &input.messages {
            while k < added.len() && added[k].0 <= m.log_time {
                (added[k].1)(&mut w).unwrap();
                k += 1;
            }
            w.write_raw(&input.channels[&m.channel], m).unwrap();
        }
        for a in &added[k..] {
            (a.1)(&mut w).unwrap();
        }
        w.finish().unwrap();
        path
    }

    #[test]
    fn streamed_igtl_and_serial_streams_are_the_whole_file_ones() {
        let dir = std::env::temp_dir().join(format!("sonotrack-recording-streams-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = tracked_recording(&dir);
        let bytes = std::fs::read(&path).unwrap();
        // And cut short: no summary, a plain pass, the damage ending every stream.
        let cut = dir.join("cut.mcap");
        std::fs::write(&cut, &bytes[..bytes.len() * 7 / 10]).unwrap();
        for file in [&path, &cut] {
            let session = Session::open_intact_part(file).unwrap();
            let reader = SessionReader::open(file).unwrap();
            assert_eq!(reader.has_summary(), file == &path);
            let before = whole_file::igtl_stream(&session).unwrap();
            let streamed: Vec<(Nanos, Vec<u8>)> = igtl_stream(&reader).unwrap().collect::<Result<_, _>>().unwrap();
            let kinds = |v: &[(Nanos, Vec<u8>)]| {
                let mut n = std::collections::BTreeMap::<String, usize>::new();
                for m in v {
                    *n.entry(format!(
                        "{} {}",
                        String::from_utf8_lossy(&m.1[2..14]).trim_end_matches('\0'),
                        String::from_utf8_lossy(&m.1[14..34]).trim_end_matches('\0')
                    ))
                    .or_default() += 1;
                }
                n
            };
            assert_eq!(kinds(&streamed), kinds(&before), "{}", file.display());
            assert_eq!(streamed.len(), before.len(), "{}", file.display());
            for (k, (a, b)) in streamed.iter().zip(&before).enumerate() {
                assert!(a == b, "{}: message {k} of {}: at {} ns, expected at {} ns", file.display(), before.len(), a.0, b.0);
            }
            let images = streamed.iter().filter(|m| m.1[2..14].starts_with(b"IMAGE")).count();
            let statuses = streamed.iter().filter(|m| m.1[2..14].starts_with(b"STATUS")).count();
            assert!(images > 20 && statuses >= 3, "{images} images, {statuses} statuses");
            let poses: Vec<_> = image_pose_stream(&reader).unwrap().collect::<Result<_, _>>().unwrap();
            assert_eq!(poses, whole_file::image_pose_stream(&session).unwrap());
        }
        // Not tracked: named, as before.
        let raw = SessionReader::open(&dir.join("raw.mcap")).unwrap();
        let e = image_pose_stream(&raw).err().unwrap().to_string();
        assert!(e.contains("raw.mcap") && e.contains("not a tracked recording"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
