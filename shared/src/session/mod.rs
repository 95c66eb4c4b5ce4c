//! The session format: MCAP files in the `ros2` profile (`ros2msg` schemas, CDR messages), so
//! that rosbag2, Foxglove and the Python `mcap-ros2-support` reader open them.
//!
//! Layout (DESIGN.md): the sensor streams, ground truth under `/gt/`, the edge's estimates under
//! `/sonotrack/`, `calibration.toml` attached. Per message, MCAP's `log_time` is when the sample
//! reached the recorder, `publish_time` the device's raw stamp, and `sequence` the device's frame
//! counter (a gap is a dropped frame). `header.stamp` is the capture time: the raw stamp minus
//! the stream's latency offset from the attached calibration.
//!
//! The writer closes a chunk at least once a second of log time, so a recording cut short by a
//! crash is readable up to its last closed chunk; the reader returns every message of the
//! complete chunks before the damage and names the offset where the damage starts.

pub mod cdr;
pub mod msgs;
pub mod reader;
mod records;
pub mod summary;

pub use reader::{Messages, SessionReader};

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::Path;

use msgs::RosMessage;

use crate::Nanos;

/// Topic names of the session layout.
pub mod topics {
    pub const CAM_LEFT_COMPRESSED: &str = "/cam_left/image_raw/compressed";
    pub const CAM_RIGHT_COMPRESSED: &str = "/cam_right/image_raw/compressed";
    pub const CAM_LEFT_INFO: &str = "/cam_left/camera_info";
    pub const CAM_RIGHT_INFO: &str = "/cam_right/camera_info";
    pub const US_IMAGE: &str = "/us/image_raw";
    pub const TRACKER_PROBE_POSE: &str = "/tracker/probe_pose";
    pub const TF_STATIC: &str = "/tf_static";
    pub const VIEW_POSE_LEFT: &str = "/sonotrack/view_pose/left";
    pub const VIEW_POSE_RIGHT: &str = "/sonotrack/view_pose/right";
    pub const IMAGE_POSE: &str = "/sonotrack/image_pose";
    /// The Dual-Cam image poses of a refined recording (`/sonotrack/image_pose` is refined there).
    pub const CAMERA_IMAGE_POSE: &str = "/sonotrack/camera_image_pose";
    pub const GT_IMAGE_POSE: &str = "/gt/image_pose";
    pub const GT_PROBE_POSE: &str = "/gt/probe_pose";
    /// The true probe pose every millisecond: errors of an estimate at any instant, without
    /// interpolating the truth across the hand's tremor.
    pub const GT_PROBE_TRAJECTORY: &str = "/gt/probe_trajectory";
    pub const GT_CAM_LEFT_POSE: &str = "/gt/cam_left/pose";
    pub const GT_CAM_RIGHT_POSE: &str = "/gt/cam_right/pose";
    pub const GT_US_LABEL: &str = "/gt/us_label";
    pub const GT_CAM_LEFT_CORNERS: &str = "/gt/cam_left/tag_corners";
    pub const GT_CAM_RIGHT_CORNERS: &str = "/gt/cam_right/tag_corners";
    pub const GT_PHANTOM: &str = "/gt/phantom";
    pub const PROBE_POSE: &str = "/sonotrack/probe_pose";
    pub const IMAGE_CENTRE_POSE: &str = "/sonotrack/image_centre_pose";
    pub const TRACKING_QUALITY: &str = "/sonotrack/tracking_quality";
    /// Topics every simulated session carries.
    pub const SIMULATED: &[&str] = &[
        CAM_LEFT_COMPRESSED,
        CAM_RIGHT_COMPRESSED,
        CAM_LEFT_INFO,
        CAM_RIGHT_INFO,
        US_IMAGE,
        TRACKER_PROBE_POSE,
        TF_STATIC,
        GT_IMAGE_POSE,
        GT_PROBE_POSE,
        GT_PROBE_TRAJECTORY,
        GT_CAM_LEFT_POSE,
        GT_CAM_RIGHT_POSE,
        GT_US_LABEL,
        GT_CAM_LEFT_CORNERS,
        GT_CAM_RIGHT_CORNERS,
        GT_PHANTOM,
    ];
}

/// Name of the attached calibration file.
pub const CALIBRATION_ATTACHMENT: &str = "calibration.toml";

/// The holder's true calibration, which the simulator attaches to every session beside the one
/// the recording believes (`calibration.toml`); they differ for a holder calibrated as estimated.
pub const TRUE_CALIBRATION_ATTACHMENT: &str = "true_calibration.toml";

/// A session file that could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    #[error("{file}: {source}")]
    Io { file: String, source: std::io::Error },
    #[error("{file}: MCAP writer: {message}")]
    Write { file: String, message: String },
    #[error("{file}: not an MCAP file (no magic at offset 0)")]
    NotMcap { file: String },
    #[error("{file}: truncated at offset {offset}: {what}")]
    Truncated { file: String, offset: u64, what: String },
    #[error("{file}: corrupt at offset {offset}: {what}")]
    Corrupt { file: String, offset: u64, what: String },
    #[error("{file}: topic {topic}: {what}")]
    Topic { file: String, topic: String, what: String },
    #[error("{file}: no {name} attached")]
    MissingAttachment { file: String, name: String },
    #[error(transparent)]
    Calibration(#[from] crate::calibration::CalibrationError),
    #[error("{file}: message {index} on {topic} does not decode as {ty}: {source}")]
    Decode { file: String, topic: String, index: usize, ty: &'static str, source: cdr::CdrError },
}

impl SessionError {
    /// The byte offset where a damaged file stops being readable.
    pub fn offset(&self) -> Option<u64> {
        match self {
            SessionError::Truncated { offset, .. } | SessionError::Corrupt { offset, .. } => Some(*offset),
            _ => None,
        }
    }
}

/// ROS 2 QoS of a recorded publisher, as rosbag2 stores it in `offered_qos_profiles`.
fn offered_qos(topic: &str) -> String {
    // history keep_last(1), reliability reliable(1), durability transient_local(1) for /tf_static
    // and volatile(2) for the rest, infinite deadlines, automatic liveliness.
    let (history, depth, durability) = if topic == topics::TF_STATIC { (1, 1, 1) } else { (1, 10, 2) };
    let inf = "\n    sec: 2147483647\n    nsec: 4294967295";
    format!(
        "- history: {history}\n  depth: {depth}\n  reliability: 1\n  durability: {durability}\n  deadline:{inf}\n  lifespan:{inf}\n  liveliness: 1\n  liveliness_lease_duration:{inf}\n  avoid_ros_namespace_conventions: false"
    )
}

fn nonneg(t: Nanos) -> u64 {
    t.max(0) as u64
}

/// Writes one session file.
pub struct SessionWriter<W: Write + Seek> {
    inner: Option<mcap::Writer<W>>,
    file: String,
    schemas: HashMap<&'static str, u16>,
    channels: HashMap<String, u16>,
    sequences: HashMap<u16, u32>,
    last_chunk_close: Option<Nanos>,
}

/// Log time between forced chunk closes: what a crash may lose at most.
pub const CHUNK_CLOSE_INTERVAL_NS: Nanos = 1_000_000_000;

impl SessionWriter<BufWriter<File>> {
    pub fn create(path: &Path) -> Result<Self, SessionError> {
        let file = path.display().to_string();
        let f = File::create(path).map_err(|source| SessionError::Io { file: file.clone(), source })?;
        Self::new(BufWriter::with_capacity(1 << 20, f), &file)
    }
}

impl<W: Write + Seek> SessionWriter<W> {
    pub fn new(w: W, name: &str) -> Result<Self, SessionError> {
        let inner = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("sonotrack ", env!("CARGO_PKG_VERSION")))
            .compression(Some(mcap::Compression::Zstd))
            .chunk_size(Some(4 << 20))
            .create(w)
            .map_err(|e| SessionError::Write { file: name.into(), message: e.to_string() })?;
        Ok(SessionWriter {
            inner: Some(inner),
            file: name.into(),
            schemas: HashMap::new(),
            channels: HashMap::new(),
            sequences: HashMap::new(),
            last_chunk_close: None,
        })
    }

    fn err(&self, e: mcap::McapError) -> SessionError {
        SessionError::Write { file: self.file.clone(), message: e.to_string() }
    }

    fn writer(&mut self) -> &mut mcap::Writer<W> {
        self.inner.as_mut().expect("writer used after finish")
    }

    fn channel<M: RosMessage>(&mut self, topic: &str) -> Result<u16, SessionError> {
        if let Some(&id) = self.channels.get(topic) {
            return Ok(id);
        }
        let schema_id = match self.schemas.get(M::TYPE) {
            Some(&id) => id,
            None => {
                let text = M::schema();
                let id = self.writer().add_schema(M::TYPE, "ros2msg", text.as_bytes()).map_err(|e| self.err(e))?;
                self.schemas.insert(M::TYPE, id);
                id
            }
        };
        let metadata: BTreeMap<String, String> = [("offered_qos_profiles".to_string(), offered_qos(topic))].into();
        let id = self.writer().add_channel(schema_id, topic, "cdr", &metadata).map_err(|e| self.err(e))?;
        self.channels.insert(topic.to_string(), id);
        Ok(id)
    }

    /// Writes a message. `sequence` is the device's frame counter; `None` counts per topic.
    pub fn write<M: RosMessage>(
        &mut self,
        topic: &str,
        msg: &M,
        log_time: Nanos,
        publish_time: Nanos,
        sequence: Option<u32>,
    ) -> Result<(), SessionError> {
        self.write_encoded::<M>(topic, &msg.encode(), log_time, publish_time, sequence)
    }

    /// Writes a message already encoded as `M`'s CDR (from [`msgs`]' borrowed encoders).
    pub fn write_encoded<M: RosMessage>(
        &mut self,
        topic: &str,
        data: &[u8],
        log_time: Nanos,
        publish_time: Nanos,
        sequence: Option<u32>,
    ) -> Result<(), SessionError> {
        let channel_id = self.channel::<M>(topic)?;
        let seq = self.sequences.entry(channel_id).or_insert(0);
        let sequence = sequence.unwrap_or(*seq);
        *seq = sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader { channel_id, sequence, log_time: nonneg(log_time), publish_time: nonneg(publish_time) };
        self.writer().write_to_known_channel(&header, data).map_err(|e| self.err(e))?;
        self.close_chunk_if_due(log_time)
    }

    /// Copies a message read from another session unchanged (its channel, schema and all).
    pub fn write_raw(&mut self, channel: &ChannelInfo, msg: &RawMessage) -> Result<(), SessionError> {
        let channel_id = match self.channels.get(&channel.topic) {
            Some(&id) => id,
            None => {
                let schema_id = if channel.schema_name.is_empty() {
                    0
                } else {
                    let (name, enc, data) = (channel.schema_name.clone(), channel.schema_encoding.clone(), channel.schema.clone());
                    self.writer().add_schema(&name, &enc, &data).map_err(|e| self.err(e))?
                };
                let (topic, enc, meta) = (channel.topic.clone(), channel.message_encoding.clone(), channel.metadata.clone());
                let id = self.writer().add_channel(schema_id, &topic, &enc, &meta).map_err(|e| self.err(e))?;
                self.channels.insert(topic, id);
                id
            }
        };
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: msg.sequence,
            log_time: nonneg(msg.log_time),
            publish_time: nonneg(msg.publish_time),
        };
        self.writer().write_to_known_channel(&header, &msg.data).map_err(|e| self.err(e))?;
        self.close_chunk_if_due(msg.log_time)
    }

    /// Closes the open chunk and hands the bytes to the OS now: a recorder calls it when a second
    /// passed without messages, so a crash loses nothing that arrived before.
    pub fn close_chunk(&mut self) -> Result<(), SessionError> {
        self.writer().flush().map_err(|e| self.err(e))
    }

    fn close_chunk_if_due(&mut self, log_time: Nanos) -> Result<(), SessionError> {
        match self.last_chunk_close {
            None => self.last_chunk_close = Some(log_time),
            Some(t) if log_time - t >= CHUNK_CLOSE_INTERVAL_NS => {
                self.writer().flush().map_err(|e| self.err(e))?;
                self.last_chunk_close = Some(log_time);
            }
            _ => {}
        }
        Ok(())
    }

    /// Attaches a file (the calibration, ground-truth parameters).
    pub fn attach(&mut self, name: &str, media_type: &str, data: &[u8], log_time: Nanos) -> Result<(), SessionError> {
        let a = mcap::Attachment {
            log_time: nonneg(log_time),
            create_time: nonneg(log_time),
            name: name.into(),
            media_type: media_type.into(),
            data: std::borrow::Cow::Borrowed(data),
        };
        self.writer().attach(&a).map_err(|e| self.err(e))
    }

    /// Writes the summary and the footer; without it the file is still readable up to its last
    /// closed chunk.
    pub fn finish(mut self) -> Result<W, SessionError> {
        let mut w = self.inner.take().expect("finish once");
        w.finish().map_err(|e| self.err(e))?;
        Ok(w.into_inner())
    }
}

/// A channel of a session and its schema.
#[derive(Clone, Debug)]
pub struct ChannelInfo {
    pub id: u16,
    pub topic: String,
    pub message_encoding: String,
    pub schema_name: String,
    pub schema_encoding: String,
    pub schema: Vec<u8>,
    pub metadata: BTreeMap<String, String>,
}

/// One recorded message, undecoded.
#[derive(Clone, Debug)]
pub struct RawMessage {
    pub channel: u16,
    pub sequence: u32,
    pub log_time: Nanos,
    pub publish_time: Nanos,
    pub data: Vec<u8>,
}

/// An attached file.
#[derive(Clone, Debug)]
pub struct AttachmentData {
    pub name: String,
    pub media_type: String,
    pub data: Vec<u8>,
}

/// Everything read from a session file.
#[derive(Clone, Debug, Default)]
pub struct Session {
    pub file: String,
    pub profile: String,
    pub channels: BTreeMap<u16, ChannelInfo>,
    /// In file order.
    pub messages: Vec<RawMessage>,
    pub attachments: Vec<AttachmentData>,
}

/// What a damaged file still gave, and where it broke.
pub struct ReadReport {
    pub session: Session,
    pub damage: Option<SessionError>,
}

const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// The largest chunk a session reader decompresses (64 MiB): our recorder closes chunks at 4 MiB
/// or a second, and a message larger than that (a 4K colour frame is 24 MiB) has a chunk of its
/// own. A few times this (the records, their messages, a caller's decoded copies) bounds what
/// reading a chunk can take, whatever its header claims.
pub const MAX_CHUNK_BYTES: u64 = 64 << 20;

impl Session {
    /// Reads a whole session; any damage is an error.
    pub fn open(path: &Path) -> Result<Session, SessionError> {
        let report = Self::open_recovering(path)?;
        match report.damage {
            Some(e) => Err(e),
            None => Ok(report.session),
        }
    }

    /// Reads what can be read: every message of the complete chunks before any damage.
    pub fn open_recovering(path: &Path) -> Result<ReadReport, SessionError> {
        let file = path.display().to_string();
        let io = |source| SessionError::Io { file: file.clone(), source };
        let f = File::open(path).map_err(io)?;
        let len = f.metadata().map_err(io)?.len();
        Ok(Self::read_from(std::io::BufReader::with_capacity(1 << 20, f), len, &file))
    }

    /// Reads a session as far as it is intact, as every offline command does: a recording cut
    /// short (a crash, power lost, a full disk) gives every message of its complete chunks, with
    /// a warning (through `tracing`) naming the file and the offset of the damage. A file that
    /// gave nothing is the damage's error.
    pub fn open_intact_part(path: &Path) -> Result<Session, SessionError> {
        let report = Self::open_recovering(path)?;
        match report.damage {
            Some(e) if report.session.messages.is_empty() && report.session.attachments.is_empty() => Err(e),
            Some(e) => {
                tracing::warn!(
                    "damaged recording: {e}; using the {} messages of the complete chunks before it",
                    report.session.messages.len()
                );
                Ok(report.session)
            }
            None => Ok(report.session),
        }
    }

    /// As [`Session::open_recovering`], on bytes in memory; `file` names them in errors.
    pub fn read_recovering(bytes: &[u8], file: &str) -> ReadReport {
        Self::read_from(std::io::Cursor::new(bytes), bytes.len() as u64, file)
    }

    fn read_from<R: std::io::Read + Seek>(mut input: R, len: u64, file: &str) -> ReadReport {
        let mut session = Session { file: file.to_string(), ..Default::default() };
        let mut head = [0u8; 8];
        let got = (len as usize).min(8);
        let magic = input.read_exact(&mut head[..got]).map_err(|source| SessionError::Io { file: file.into(), source });
        let damage = match magic {
            Err(e) => Some(e),
            Ok(()) if got < MAGIC.len() && MAGIC.starts_with(&head[..got]) => {
                Some(SessionError::Truncated { file: file.into(), offset: got as u64, what: "file ends inside the leading magic".into() })
            }
            Ok(()) if &head != MAGIC => Some(SessionError::NotMcap { file: file.into() }),
            Ok(()) => reader::read_whole(input, len, &mut session).err(),
        };
        ReadReport { session, damage }
    }

    pub fn channel_by_topic(&self, topic: &str) -> Option<&ChannelInfo> {
        self.channels.values().find(|c| c.topic == topic)
    }

    /// Topics with their message counts, sorted by name.
    pub fn topic_counts(&self) -> BTreeMap<String, usize> {
        let mut counts: BTreeMap<String, usize> = self.channels.values().map(|c| (c.topic.clone(), 0)).collect();
        for m in &self.messages {
            if let Some(c) = self.channels.get(&m.channel) {
                *counts.get_mut(&c.topic).unwrap() += 1;
            }
        }
        counts
    }

    /// The raw messages of one topic, in file order.
    pub fn raw(&self, topic: &str) -> impl Iterator<Item = &RawMessage> {
        let ids: Vec<u16> = self.channels.values().filter(|c| c.topic == topic).map(|c| c.id).collect();
        self.messages.iter().filter(move |m| ids.contains(&m.channel))
    }

    /// Decodes every message of a topic as `M`; a missing topic, a schema of another type or a
    /// message that does not decode is an error naming the topic and the message.
    pub fn decode<M: RosMessage>(&self, topic: &str) -> Result<Vec<(&RawMessage, M)>, SessionError> {
        expect_type::<M>(&self.file, topic, self.channel_by_topic(topic))?;
        self.raw(topic)
            .enumerate()
            .map(|(index, m)| {
                M::decode(&m.data).map(|d| (m, d)).map_err(|source| SessionError::Decode {
                    file: self.file.clone(),
                    topic: topic.into(),
                    index,
                    ty: M::TYPE,
                    source,
                })
            })
            .collect()
    }

    pub fn attachment(&self, name: &str) -> Option<&AttachmentData> {
        self.attachments.iter().find(|a| a.name == name)
    }

    /// The attached `calibration.toml`, validated; errors name the session file and the field.
    pub fn calibration(&self) -> Result<crate::calibration::Calibration, SessionError> {
        let a = self
            .attachment(CALIBRATION_ATTACHMENT)
            .ok_or_else(|| SessionError::MissingAttachment { file: self.file.clone(), name: CALIBRATION_ATTACHMENT.into() })?;
        calibration_from_attachment(&self.file, a)
    }

    /// The attached true calibration (simulated sessions only), validated; `None` without one.
    pub fn true_calibration(&self) -> Result<Option<crate::calibration::Calibration>, SessionError> {
        self.attachment(TRUE_CALIBRATION_ATTACHMENT).map(|a| calibration_from_attachment(&self.file, a)).transpose()
    }
}

/// Checks that `channel` (the one of `topic`, if any) carries `M` in CDR.
fn expect_type<M: RosMessage>(file: &str, topic: &str, channel: Option<&ChannelInfo>) -> Result<(), SessionError> {
    let channel = channel.ok_or_else(|| SessionError::Topic {
        file: file.into(),
        topic: topic.into(),
        what: "no such topic in the session".into(),
    })?;
    if channel.schema_name != M::TYPE || channel.message_encoding != "cdr" {
        return Err(SessionError::Topic {
            file: file.into(),
            topic: topic.into(),
            what: format!("expected {} in cdr, found {} in {}", M::TYPE, channel.schema_name, channel.message_encoding),
        });
    }
    Ok(())
}

/// An attached calibration file, validated; errors name the session file, the attachment and
/// the field.
fn calibration_from_attachment(file: &str, a: &AttachmentData) -> Result<crate::calibration::Calibration, SessionError> {
    let origin = format!("{file}:{}", a.name);
    let text = std::str::from_utf8(&a.data)
        .map_err(|_| crate::calibration::CalibrationError::Syntax { file: origin.clone(), message: "not UTF-8".into() })?;
    Ok(crate::calibration::Calibration::from_toml_str(text, &origin)?)
}

/// A chunk's records, decompressed (at most what it claims, and the claim at most
/// [`MAX_CHUNK_BYTES`]) and checked against its CRC.
fn chunk_content<'a>(claimed: u64, crc: u32, compression: &str, data: &'a [u8]) -> Result<std::borrow::Cow<'a, [u8]>, String> {
    use std::io::Read;
    if claimed > MAX_CHUNK_BYTES {
        return Err(format!("{claimed} bytes uncompressed claimed: at most {MAX_CHUNK_BYTES} are read"));
    }
    let content: std::borrow::Cow<[u8]> = match compression {
        "" => std::borrow::Cow::Borrowed(data),
        "zstd" => {
            let mut out = Vec::new();
            zstd::stream::read::Decoder::new(data)
                .and_then(|d| d.take(claimed + 1).read_to_end(&mut out))
                .map_err(|e| format!("zstd: {e}"))?;
            std::borrow::Cow::Owned(out)
        }
        other => return Err(format!("compression {other:?}: only zstd and none are read")),
    };
    if content.len() as u64 != claimed {
        return Err(format!("{} bytes of records, the chunk claims {claimed}", content.len()));
    }
    if crc != 0 && crc32fast::hash(&content) != crc {
        return Err("CRC of the records does not match".into());
    }
    Ok(content)
}

#[cfg(test)]
mod tests;
