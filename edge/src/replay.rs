//! Replay: a recording's frames published into the bus services with their recorded stamps, in
//! the order they arrived and at the recorded pace (or as fast as possible), standing in for the
//! three V4L2 sources so that every node downstream runs exactly as it does live. The recording
//! is streamed (a second of it in memory), so an hour replays like a minute.
//!
//! The frame rates are the recording's: the nodes measure them from the stamps they receive, as
//! live, and the replay logs each stream's (its median frame interval, a gap in the sequence
//! counted as the frames it spans) so a session recorded at 15 fps says so.

use std::time::{Duration, Instant};

use sonotrack_shared::session::msgs::{CompressedImage, Image, RosMessage};
use sonotrack_shared::session::{topics, SessionReader};
use sonotrack_shared::Nanos;
use sonotrack_vision::recorded::RecordingError;

use crate::bus::{BusError, BusQos, FrameHeader, FramePublisher, Stream, FLAG_END_OF_STREAM, FLAG_UNREADABLE, FORMAT_GREY, FORMAT_MJPEG};
use crate::jpeg;

/// A replay that could not go on.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error(transparent)]
    Recording(#[from] RecordingError),
    #[error(transparent)]
    Session(#[from] sonotrack_shared::session::SessionError),
    #[error(transparent)]
    Bus(#[from] BusError),
    #[error("{file}: {what}")]
    Frame { file: String, what: String },
}

/// What a replay published.
#[derive(Clone, Copy, Debug, Default)]
pub struct ReplaySummary {
    /// Frames published per stream (left, right, US).
    pub frames: [u64; 3],
    /// Frames that could not be decoded, skipped (left, right, US).
    pub undecodable: [u64; 3],
    pub seconds: f64,
    /// Subscriptions to the frame streams when publishing began: fewer than were waited for
    /// means a reader was late and missed the start.
    pub subscribers: usize,
    /// Each stream's frame rate in the recording (left, right, US), 0 for fewer than two frames.
    pub fps: [f64; 3],
}

/// Sleeps until a recorded instant is due at the replay speed (`None`: never sleeps).
pub struct Pace {
    pub begun: Instant,
    first: Option<Nanos>,
    speed: Option<f64>,
}

impl Pace {
    pub fn new(speed: Option<f64>) -> Self {
        Pace { begun: Instant::now(), first: None, speed }
    }

    /// Waits until `t` (recorded ns) is due, counting from the first instant waited for.
    pub fn wait_for(&mut self, t: Nanos) {
        let first = *self.first.get_or_insert(t);
        if let Some(s) = self.speed {
            let due = Duration::from_nanos(((t - first).max(0) as f64 / s) as u64);
            if let Some(wait) = due.checked_sub(self.begun.elapsed()) {
                std::thread::sleep(wait);
            }
        }
    }
}

enum Payload {
    Jpeg(Vec<u8>),
    Grey { width: u32, height: u32, step: u32, data: Vec<u8> },
}

struct Recorded {
    stream: usize,
    log_time: Nanos,
    /// Place in the file: frames of one log time keep it.
    order: u64,
    device_sequence: u64,
    capture_ns: Nanos,
    device_ns: Nanos,
    payload: Payload,
}

impl PartialEq for Recorded {
    fn eq(&self, other: &Self) -> bool {
        (self.log_time, self.order) == (other.log_time, other.order)
    }
}
impl Eq for Recorded {}
impl PartialOrd for Recorded {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Recorded {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        // Reversed: the heap gives the earliest arrival first.
        (other.log_time, other.order).cmp(&(self.log_time, self.order))
    }
}

/// Log time a frame is held back to publish the streams in arrival order: a recorder writes
/// frames as they arrive, but chunks of different writers may interleave streams a little.
const REORDER_WINDOW_NS: Nanos = 1_000_000_000;

/// Intervals each stream's frame-rate meter keeps.
const RATE_INTERVALS: usize = 600;

/// Publishes every camera and US frame of the session `reader` streams into the bus, in arrival
/// (log time) order, one chunk of the file in memory at a time; `speed` 1.0 is the recorded
/// pace, `None` as fast as possible; first waits (at most `wait`) until the streams have
/// `subscribers` subscriptions between them. Each stream ends with an end-of-stream frame. A
/// recording cut short replays up to its damage, which is logged.
pub fn replay(
    reader: &SessionReader,
    node: &iceoryx2::prelude::Node<iceoryx2::prelude::ipc::Service>,
    qos: &BusQos,
    speed: Option<f64>,
    subscribers: usize,
    wait: Duration,
) -> Result<ReplaySummary, ReplayError> {
    let file = reader.file().to_string();
    for (k, topic) in TOPICS.iter().enumerate() {
        if reader.channel_by_topic(topic).is_some() {
            if k < 2 {
                reader.expect_type::<CompressedImage>(topic)?;
            } else {
                reader.expect_type::<Image>(topic)?;
            }
        }
    }
    let mut publishers = Stream::ALL.map(|s| FramePublisher::create(node, s, qos)).into_iter().collect::<Result<Vec<_>, _>>()?;
    let mut mjpeg = Stream::MJPEG.map(|s| FramePublisher::create(node, s, qos)).into_iter().collect::<Result<Vec<_>, _>>()?;
    let waiting = Instant::now();
    let subscribed = |p: &[FramePublisher], m: &[FramePublisher]| p.iter().chain(m).map(|p| p.subscribers()).sum::<usize>();
    while subscribed(&publishers, &mjpeg) < subscribers && waiting.elapsed() < wait {
        std::thread::sleep(Duration::from_millis(5));
    }
    let mut summary = ReplaySummary { subscribers: subscribed(&publishers, &mjpeg), ..Default::default() };
    if summary.subscribers < subscribers {
        tracing::warn!(
            "beginning with {} of the {subscribers} subscriptions waited for ({:.0} s): the late readers miss the start",
            summary.subscribers,
            wait.as_secs_f64()
        );
    }
    let mut meters: [crate::capture::FrameRateMeter; 3] = std::array::from_fn(|_| crate::capture::FrameRateMeter::new(RATE_INTERVALS));
    let mut pace = Pace::new(speed);
    // The readers wait for each stream's end: it is sent whatever stopped the replay.
    let result = publish_all(reader, &file, &mut meters, &mut pace, &mut publishers, &mut mjpeg, &mut summary);
    for p in publishers.iter_mut().chain(mjpeg.iter_mut()) {
        p.publish(FrameHeader { flags: FLAG_END_OF_STREAM, ..Default::default() }, &[])?;
    }
    result?;
    summary.fps = meters.map(|mut m| m.settle().unwrap_or(0.0));
    tracing::info!(cam_left = summary.fps[0], cam_right = summary.fps[1], us = summary.fps[2], "the recording's frame rates");
    summary.seconds = pace.begun.elapsed().as_secs_f64();
    Ok(summary)
}

const TOPICS: [&str; 3] = [topics::CAM_LEFT_COMPRESSED, topics::CAM_RIGHT_COMPRESSED, topics::US_IMAGE];

/// Every frame of the recording, in arrival order through the reorder window.
fn publish_all(
    reader: &SessionReader,
    file: &str,
    meters: &mut [crate::capture::FrameRateMeter; 3],
    pace: &mut Pace,
    publishers: &mut [FramePublisher],
    mjpeg: &mut [FramePublisher],
    summary: &mut ReplaySummary,
) -> Result<(), ReplayError> {
    let mut held: std::collections::BinaryHeap<Recorded> = std::collections::BinaryHeap::new();
    let mut counts = [0usize; 3];
    for (order, item) in reader.messages(&TOPICS)?.intact().enumerate() {
        let (stream, m) = item?;
        let decode_error = |ty: &'static str, source| sonotrack_shared::session::SessionError::Decode {
            file: file.into(),
            topic: TOPICS[stream].into(),
            index: counts[stream],
            ty,
            source,
        };
        let (capture_ns, payload) = if stream < 2 {
            let c = CompressedImage::decode(&m.data).map_err(|e| decode_error(CompressedImage::TYPE, e))?;
            (c.header.stamp, Payload::Jpeg(c.data))
        } else {
            let i = Image::decode(&m.data).map_err(|e| decode_error(Image::TYPE, e))?;
            if i.encoding != "mono8" {
                return Err(ReplayError::Frame {
                    file: file.into(),
                    what: format!("{}: {} frames, expected mono8", topics::US_IMAGE, i.encoding),
                });
            }
            if let Err(e) = sonotrack_shared::image::GrayView::new(i.width, i.height, i.step, &i.data) {
                return Err(ReplayError::Frame {
                    file: file.into(),
                    what: format!("{} message {}: {e}", topics::US_IMAGE, counts[stream]),
                });
            }
            (i.header.stamp, Payload::Grey { width: i.width, height: i.height, step: i.step, data: i.data })
        };
        counts[stream] += 1;
        meters[stream].observe(m.sequence as u64, capture_ns);
        let newest = m.log_time;
        held.push(Recorded {
            stream,
            log_time: m.log_time,
            order: order as u64,
            device_sequence: m.sequence as u64,
            capture_ns,
            device_ns: m.publish_time,
            payload,
        });
        while held.peek().is_some_and(|f| f.log_time < newest - REORDER_WINDOW_NS) {
            let f = held.pop().expect("peeked");
            publish(&f, pace, publishers, mjpeg, summary)?;
        }
    }
    while let Some(f) = held.pop() {
        publish(&f, pace, publishers, mjpeg, summary)?;
    }
    Ok(())
}

/// Publishes one frame when it is due, as the V4L2 source of its stream would.
fn publish(
    f: &Recorded,
    pace: &mut Pace,
    publishers: &mut [FramePublisher],
    mjpeg: &mut [FramePublisher],
    summary: &mut ReplaySummary,
) -> Result<(), ReplayError> {
    pace.wait_for(f.log_time);
    let header = |width: u32, height: u32, pixel_format: u32| FrameHeader {
        device_sequence: f.device_sequence,
        capture_ns: f.capture_ns,
        device_ns: f.device_ns,
        arrival_ns: f.log_time,
        width,
        height,
        stride: width,
        pixel_format,
        ..Default::default()
    };
    match &f.payload {
        Payload::Jpeg(data) => {
            // As a V4L2 camera source does: the MJPEG as sent, for the recorder; its luma
            // decoded straight into the grey stream's sample.
            mjpeg[f.stream].publish(header(0, 0, FORMAT_MJPEG), data)?;
            let Ok((w, h)) = jpeg::dimensions(data) else {
                summary.undecodable[f.stream] += 1;
                return Ok(());
            };
            let mut failed = false;
            publishers[f.stream].publish_with(header(w, h, FORMAT_GREY), (w * h) as usize, |out| {
                failed = jpeg::decode_luma_into(data, w, h, out).is_err();
                if failed {
                    FLAG_UNREADABLE
                } else {
                    0
                }
            })?;
            summary.undecodable[f.stream] += failed as u64;
        }
        Payload::Grey { width, height, step, data } => {
            let (w, h) = (*width as usize, *height as usize);
            publishers[f.stream].publish_with(header(*width, *height, FORMAT_GREY), w * h, |out| {
                for (row, dst) in out.chunks_exact_mut(w).enumerate() {
                    dst.copy_from_slice(&data[row * *step as usize..row * *step as usize + w]);
                }
                0
            })?;
        }
    }
    summary.frames[f.stream] += 1;
    Ok(())
}
