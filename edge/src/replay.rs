//! Replay: a recording's frames published into the bus services with their recorded stamps, in
//! the order they arrived and at the recorded pace (or as fast as possible), standing in for the
//! three V4L2 sources so that every node downstream runs exactly as it does live.

use std::time::{Duration, Instant};

use sonotrack_shared::session::msgs::{CompressedImage, Image};
use sonotrack_shared::session::{topics, Session};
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
    device_sequence: u64,
    capture_ns: Nanos,
    device_ns: Nanos,
    payload: Payload,
}

/// Publishes every camera and US frame of `session` into the bus; `speed` 1.0 is the recorded
/// pace, `None` as fast as possible; first waits (at most `wait`) until the streams have
/// `subscribers` subscriptions between them. Each stream ends with an end-of-stream frame.
pub fn replay(
    session: &Session,
    node: &iceoryx2::prelude::Node<iceoryx2::prelude::ipc::Service>,
    qos: &BusQos,
    speed: Option<f64>,
    subscribers: usize,
    wait: Duration,
) -> Result<ReplaySummary, ReplayError> {
    let mut frames: Vec<Recorded> = Vec::new();
    for (k, topic) in [topics::CAM_LEFT_COMPRESSED, topics::CAM_RIGHT_COMPRESSED].iter().enumerate() {
        for (m, c) in session.decode::<CompressedImage>(topic)? {
            frames.push(Recorded {
                stream: k,
                log_time: m.log_time as Nanos,
                device_sequence: m.sequence as u64,
                capture_ns: c.header.stamp,
                device_ns: m.publish_time as Nanos,
                payload: Payload::Jpeg(c.data),
            });
        }
    }
    for (index, (m, i)) in session.decode::<Image>(topics::US_IMAGE)?.into_iter().enumerate() {
        if i.encoding != "mono8" {
            return Err(ReplayError::Frame {
                file: session.file.clone(),
                what: format!("{}: {} frames, expected mono8", topics::US_IMAGE, i.encoding),
            });
        }
        if let Err(e) = sonotrack_shared::image::GrayView::new(i.width, i.height, i.step, &i.data) {
            return Err(ReplayError::Frame { file: session.file.clone(), what: format!("{} message {index}: {e}", topics::US_IMAGE) });
        }
        frames.push(Recorded {
            stream: 2,
            log_time: m.log_time as Nanos,
            device_sequence: m.sequence as u64,
            capture_ns: i.header.stamp,
            device_ns: m.publish_time as Nanos,
            payload: Payload::Grey { width: i.width, height: i.height, step: i.step, data: i.data },
        });
    }
    frames.sort_by_key(|f| f.log_time);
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
    let mut pace = Pace::new(speed);
    for f in &frames {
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
                    continue;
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
    }
    for p in publishers.iter_mut().chain(mjpeg.iter_mut()) {
        p.publish(FrameHeader { flags: FLAG_END_OF_STREAM, ..Default::default() }, &[])?;
    }
    summary.seconds = pace.begun.elapsed().as_secs_f64();
    Ok(summary)
}
