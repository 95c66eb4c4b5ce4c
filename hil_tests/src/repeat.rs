//! Long sessions made from a short one: a recorded or simulated session written N times back to
//! back, for the memory benchmarks and the soak test of hour-long sessions (simulating an hour
//! would take about three hours of wall time).
//!
//! Repetition `k` is the input shifted by `k` times the input's span plus one frame period, on
//! every clock the file carries: MCAP `log_time` and `publish_time` and the `header.stamp` inside
//! every CDR message (each message is decoded and re-encoded with the session format's own
//! types, so a message that does not decode is an error, never copied blind). Ground truth
//! (`/gt/...`) moves the same way, so `eval` still scores each repetition against its own
//! truth. Sequence numbers continue per channel (repetition `k` adds `k` times the channel's
//! sequence range), so a reader sees neither a gap nor a reset at a seam; gaps inside the input
//! (dropped frames) repeat as they were. Messages without a header (`/tf_static`) are written
//! once, with the first repetition; the attachments once, before everything.
//!
//! What it does not hide: the probe jumps back to where the input started at every seam, in one
//! frame period. A tracker loses the board for a frame or two there and the trajectory has a
//! jump; the repeated file is for memory and soak measurements, never for accuracy figures.
//!
//! It streams: one pass over the input to learn its spans, sequences and frame period, then one
//! stream per repetition ([`SessionReader::messages`], one chunk in memory at a time) into a
//! [`SessionWriter`] that closes a chunk at least every second. Memory does not grow with `N`.

use std::collections::BTreeMap;
use std::path::Path;

use indicatif::ProgressBar;
use sonotrack_shared::session::cdr::CdrError;
use sonotrack_shared::session::msgs::*;
use sonotrack_shared::session::{topics, RawMessage, SessionError, SessionReader, SessionWriter};
use sonotrack_shared::Nanos;

/// A session that could not be repeated.
#[derive(Debug, thiserror::Error)]
pub enum RepeatError {
    #[error(transparent)]
    Session(#[from] SessionError),
    #[error("{file}: topic {topic}: schema {schema:?} is not one the session format knows (msgs.rs); its stamps cannot be shifted")]
    UnknownType { file: String, topic: String, schema: String },
    #[error("{file}: message {index} on {topic} does not decode as {ty}: {source}")]
    Decode { file: String, topic: String, index: u64, ty: &'static str, source: CdrError },
    #[error("{file}: no camera or ultrasound frames (at least two on {wanted}) to take the frame period from")]
    NoFramePeriod { file: String, wanted: String },
    #[error("{file}: no messages to repeat")]
    Empty { file: String },
    #[error("repetitions: expected at least 1, got {0}")]
    NoRepetitions(u32),
}

/// How a message type's stamps are moved.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    /// A `std_msgs/Header` first: the stamp moves with every repetition.
    Stamped,
    /// No header of its own (`tf2_msgs/TFMessage`): written once, with the first repetition.
    Once,
}

fn kind_of(schema: &str) -> Option<Kind> {
    Some(match schema {
        PoseStamped::TYPE
        | PoseWithCovarianceStamped::TYPE
        | Image::TYPE
        | CompressedImage::TYPE
        | CameraInfo::TYPE
        | TagCorners::TYPE
        | TrackingQuality::TYPE
        | TextDocument::TYPE => Kind::Stamped,
        TfMessage::TYPE => Kind::Once,
        _ => return None,
    })
}

/// Message types whose first field is a `std_msgs/Header`.
trait Stamped: RosMessage {
    fn header_mut(&mut self) -> &mut Header;
}

macro_rules! stamped {
    ($($t:ty),*) => {$(impl Stamped for $t { fn header_mut(&mut self) -> &mut Header { &mut self.header } })*};
}
stamped!(PoseStamped, PoseWithCovarianceStamped, Image, CompressedImage, CameraInfo, TagCorners, TrackingQuality, TextDocument);

/// Decodes `data` as `M`, moves its stamp by `dt` and encodes it again; also gives the new stamp.
fn shift_as<M: Stamped>(data: &[u8], dt: Nanos) -> Result<(Vec<u8>, Nanos), (&'static str, CdrError)> {
    let mut m = M::decode(data).map_err(|e| (M::TYPE, e))?;
    let h = m.header_mut();
    h.stamp += dt;
    let stamp = h.stamp;
    Ok((m.encode(), stamp))
}

/// A message of schema `schema` with its `header.stamp` moved by `dt`: the new CDR bytes and the
/// new stamp. `Ok(None)` for a type without a header, an error for a type the format does not
/// know or a message that does not decode.
fn shifted(schema: &str, data: &[u8], dt: Nanos) -> Result<Option<(Vec<u8>, Nanos)>, (&'static str, CdrError)> {
    let r = match schema {
        PoseStamped::TYPE => shift_as::<PoseStamped>(data, dt),
        PoseWithCovarianceStamped::TYPE => shift_as::<PoseWithCovarianceStamped>(data, dt),
        Image::TYPE => shift_as::<Image>(data, dt),
        CompressedImage::TYPE => shift_as::<CompressedImage>(data, dt),
        CameraInfo::TYPE => shift_as::<CameraInfo>(data, dt),
        TagCorners::TYPE => shift_as::<TagCorners>(data, dt),
        TrackingQuality::TYPE => shift_as::<TrackingQuality>(data, dt),
        TextDocument::TYPE => shift_as::<TextDocument>(data, dt),
        TfMessage::TYPE => {
            TfMessage::decode(data).map_err(|e| (TfMessage::TYPE, e))?;
            return Ok(None);
        }
        _ => unreachable!("kind_of checked the schema first"),
    };
    r.map(Some)
}

/// The `header.stamp` of a message of schema `schema` (`None` for a type without a header or
/// one the session format does not know); for checks of a repeated file.
pub fn header_stamp(schema: &str, data: &[u8]) -> Result<Option<Nanos>, CdrError> {
    match kind_of(schema) {
        Some(Kind::Stamped) => shifted(schema, data, 0).map(|r| r.map(|(_, s)| s)).map_err(|(_, e)| e),
        _ => Ok(None),
    }
}

/// Earliest and latest of one clock.
#[derive(Clone, Copy, Debug)]
struct Range {
    min: Nanos,
    max: Nanos,
}

impl Range {
    fn add(r: &mut Option<Range>, t: Nanos) {
        match r {
            None => *r = Some(Range { min: t, max: t }),
            Some(r) => {
                r.min = r.min.min(t);
                r.max = r.max.max(t);
            }
        }
    }
    fn span(r: Option<Range>) -> Nanos {
        r.map(|r| r.max - r.min).unwrap_or(0)
    }
}

/// What one pass over the input learnt: how far each repetition moves and how each channel's
/// sequence numbers continue.
#[derive(Clone, Debug)]
pub struct RepeatPlan {
    /// The longest of the input's spans: first to last `log_time`, `publish_time` or
    /// `header.stamp` within one topic (one device's clock).
    pub span_ns: Nanos,
    /// The camera's frame period (median stamp interval), or the US frame's without cameras.
    pub frame_period_ns: Nanos,
    /// How far repetition `k` is moved: `k * shift_ns`, `shift_ns = span_ns + frame_period_ns`.
    pub shift_ns: Nanos,
    /// Per topic, what repetition `k` adds to a sequence number: `k` times the range in the input.
    pub sequence_step: BTreeMap<String, u32>,
    /// The input's first `log_time` (the attachments are written at it).
    pub start_log_time: Nanos,
    /// Messages in the input.
    pub messages: u64,
    /// Messages of types without a header, written once.
    pub once_messages: u64,
}

impl RepeatPlan {
    /// Repetitions that cover at least `duration_ns` (at least one).
    pub fn times_for(&self, duration_ns: Nanos) -> u32 {
        let n = (duration_ns + self.shift_ns - 1) / self.shift_ns.max(1);
        n.clamp(1, u32::MAX as i64) as u32
    }

    /// Messages a file of `times` repetitions holds.
    pub fn messages_for(&self, times: u32) -> u64 {
        (self.messages - self.once_messages) * times as u64 + self.once_messages
    }
}

/// Topics the frame period is taken from, in order of preference.
const FRAME_TOPICS: &[&str] = &[topics::CAM_LEFT_COMPRESSED, "/cam_left/image_raw", topics::CAM_RIGHT_COMPRESSED, topics::US_IMAGE];

fn all_topics(reader: &SessionReader) -> Vec<String> {
    let mut t: Vec<String> = Vec::new();
    for c in reader.channels().values() {
        if !t.contains(&c.topic) {
            t.push(c.topic.clone());
        }
    }
    t
}

/// One pass over the input: every message decoded (so a file that cannot be repeated fails
/// before anything is written), its clocks' spans, each channel's sequence range, the frame period.
pub fn plan(reader: &SessionReader, progress: Option<&ProgressBar>) -> Result<RepeatPlan, RepeatError> {
    let file = reader.file().to_string();
    let topic_names = all_topics(reader);
    let names: Vec<&str> = topic_names.iter().map(String::as_str).collect();
    let schemas: Vec<String> =
        names.iter().map(|t| reader.channel_by_topic(t).map(|c| c.schema_name.clone()).unwrap_or_default()).collect();
    let kinds: Vec<Kind> = names
        .iter()
        .zip(&schemas)
        .map(|(t, s)| kind_of(s).ok_or_else(|| RepeatError::UnknownType { file: file.clone(), topic: t.to_string(), schema: s.clone() }))
        .collect::<Result<_, _>>()?;
    // Per topic: each topic is one device's clock (the publish times of two devices are apart
    // by their clocks' offsets), so a span is taken within a topic, never across them.
    let mut ranges: Vec<[Option<Range>; 3]> = vec![[None; 3]; names.len()];
    let mut log = None;
    let mut seqs: Vec<Option<(u32, u32)>> = vec![None; names.len()];
    let mut counts = vec![0u64; names.len()];
    let frame_topic = FRAME_TOPICS.iter().find_map(|t| names.iter().position(|n| n == t));
    let mut frame_stamps: Vec<Nanos> = Vec::new();
    let (mut messages, mut once_messages) = (0u64, 0u64);
    for item in reader.messages(&names)? {
        let (k, m) = item?;
        Range::add(&mut log, m.log_time);
        Range::add(&mut ranges[k][0], m.log_time);
        Range::add(&mut ranges[k][1], m.publish_time);
        let decoded = shifted(&schemas[k], &m.data, 0).map_err(|(ty, source)| RepeatError::Decode {
            file: file.clone(),
            topic: names[k].to_string(),
            index: counts[k],
            ty,
            source,
        })?;
        if let Some((_, s)) = decoded {
            Range::add(&mut ranges[k][2], s);
            if Some(k) == frame_topic {
                frame_stamps.push(s);
            }
        }
        seqs[k] = Some(match seqs[k] {
            None => (m.sequence, m.sequence),
            Some((lo, hi)) => (lo.min(m.sequence), hi.max(m.sequence)),
        });
        counts[k] += 1;
        messages += 1;
        if kinds[k] == Kind::Once {
            once_messages += 1;
        }
        if let Some(pb) = progress {
            pb.inc(1);
        }
    }
    if messages == 0 {
        return Err(RepeatError::Empty { file });
    }
    let mut intervals: Vec<Nanos> = frame_stamps.windows(2).map(|w| w[1] - w[0]).filter(|d| *d > 0).collect();
    if intervals.is_empty() {
        return Err(RepeatError::NoFramePeriod { file, wanted: FRAME_TOPICS.join(", ") });
    }
    intervals.sort_unstable();
    let frame_period_ns = intervals[intervals.len() / 2];
    let span_ns = ranges.iter().flatten().map(|r| Range::span(*r)).max().unwrap_or(0);
    let sequence_step =
        names.iter().zip(&seqs).map(|(t, s)| (t.to_string(), s.map(|(lo, hi)| hi.wrapping_sub(lo).wrapping_add(1)).unwrap_or(0))).collect();
    let start_log_time = log.map(|r| r.min).unwrap_or(0);
    Ok(RepeatPlan { span_ns, frame_period_ns, start_log_time, shift_ns: span_ns + frame_period_ns, sequence_step, messages, once_messages })
}

/// What [`repeat`] wrote.
#[derive(Clone, Debug)]
pub struct RepeatSummary {
    pub plan: RepeatPlan,
    pub times: u32,
    pub messages_written: u64,
    pub attachments: usize,
}

/// How many repetitions to write.
#[derive(Clone, Copy, Debug)]
pub enum Repetitions {
    Times(u32),
    /// Enough to cover this much time (ns), whole repetitions.
    Covering(Nanos),
}

/// Writes `input`'s messages into `out` as many times as `reps` asks, back to back (module docs).
/// `progress`, when given, gets its length set and counts messages: the planning pass, then
/// every repetition.
pub fn repeat(input: &Path, out: &Path, reps: Repetitions, progress: Option<&ProgressBar>) -> Result<RepeatSummary, RepeatError> {
    let reader = SessionReader::open(input)?;
    if let Some(pb) = progress {
        pb.set_length(reader.message_count());
        pb.set_position(0);
        pb.set_message("planning");
    }
    let plan = plan(&reader, progress)?;
    let times = match reps {
        Repetitions::Times(0) => return Err(RepeatError::NoRepetitions(0)),
        Repetitions::Times(n) => n,
        Repetitions::Covering(d) => plan.times_for(d),
    };
    tracing::info!(
        "{}: span {:.3} s, frame period {:.3} ms, {} repetitions {:.3} s apart",
        reader.file(),
        plan.span_ns as f64 * 1e-9,
        plan.frame_period_ns as f64 * 1e-6,
        times,
        plan.shift_ns as f64 * 1e-9
    );
    if let Some(pb) = progress {
        pb.set_length(plan.messages + plan.messages_for(times));
    }

    let mut wr = SessionWriter::create(out)?;
    for entry in reader.attachments() {
        if let Some(a) = reader.attachment(&entry.name)? {
            // The attachment's own log time is not in the index; the session's start stands in.
            wr.attach(&a.name, &a.media_type, &a.data, plan.start_log_time)?;
        }
    }
    let topic_names = all_topics(&reader);
    let names: Vec<&str> = topic_names.iter().map(String::as_str).collect();
    let channels: Vec<_> = names.iter().map(|t| reader.channel_by_topic(t).expect("topics come from the channels").clone()).collect();
    let kinds: Vec<Kind> = channels.iter().map(|c| kind_of(&c.schema_name).expect("plan checked every schema")).collect();
    let steps: Vec<u32> = names.iter().map(|t| plan.sequence_step[*t]).collect();
    let mut written = 0u64;
    for k in 0..times {
        if let Some(pb) = progress {
            pb.set_message(format!("repetition {}/{times}", k + 1));
        }
        let dt = plan.shift_ns * k as i64;
        let mut index = vec![0u64; names.len()];
        for item in reader.messages(&names)? {
            let (t, m) = item?;
            let at = index[t];
            index[t] += 1;
            if kinds[t] == Kind::Once && k > 0 {
                continue;
            }
            let data = match shifted(&channels[t].schema_name, &m.data, dt) {
                Ok(Some((bytes, _))) => bytes,
                Ok(None) => m.data,
                Err((ty, source)) => {
                    return Err(RepeatError::Decode { file: reader.file().to_string(), topic: names[t].to_string(), index: at, ty, source })
                }
            };
            let msg = RawMessage {
                channel: channels[t].id,
                sequence: m.sequence.wrapping_add(steps[t].wrapping_mul(k)),
                log_time: m.log_time + dt,
                publish_time: m.publish_time + dt,
                data,
            };
            wr.write_raw(&channels[t], &msg)?;
            written += 1;
            if let Some(pb) = progress {
                pb.inc(1);
            }
        }
    }
    wr.finish()?;
    Ok(RepeatSummary { plan, times, messages_written: written, attachments: reader.attachments().len() })
}
