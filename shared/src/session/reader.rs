//! Reading a session without holding it: what every offline command uses, so that an hour-long
//! recording (about 24 GB) costs no more memory than a 30 s one.
//!
//! [`SessionReader::open`] reads only the file's ends: the header, and the summary the writer puts
//! before the footer (channels and schemas, where each chunk is and which channels it holds,
//! where each attachment is, message counts). An attachment (`calibration.toml`) is then one seek
//! and one record. [`SessionReader::messages`] streams the messages of the topics asked for in
//! file order, one chunk in memory at a time, skipping without decompressing every chunk the
//! chunk index says holds none of them. A file without a summary (a recording cut short, or one
//! written by another tool without it) is read by a plain pass instead: the same results, every
//! chunk decompressed once at open to learn its channels and counts.
//!
//! Damage is handled as [`super::Session`] always did: a stream gives every message of the
//! complete chunks before the damage, then the error naming the offset; [`Messages::intact`]
//! turns that error into a warning, as an offline command reading "as far as it is intact" wants.

use std::collections::{BTreeMap, HashMap, HashSet, VecDeque};
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use super::msgs::RosMessage;
use super::records::{self, Record};
use super::{chunk_content, AttachmentData, ChannelInfo, RawMessage, SessionError, MAGIC, MAX_CHUNK_BYTES};
use crate::calibration::Calibration;

/// The largest record outside a chunk that a pass reads into memory (an attachment, a message
/// written outside chunks): a header claiming more is damage, not an allocation.
const MAX_RECORD_BYTES: u64 = MAX_CHUNK_BYTES + (1 << 20);

/// The largest summary section read (an hour of 4 MiB chunks indexes in about 600 KiB).
const MAX_SUMMARY_BYTES: u64 = 64 << 20;

/// Where an attachment is in the file.
#[derive(Clone, Debug)]
pub struct AttachmentEntry {
    pub name: String,
    pub media_type: String,
    pub data_size: u64,
    offset: u64,
    length: u64,
}

/// A session file opened for streaming.
#[derive(Debug)]
pub struct SessionReader {
    path: PathBuf,
    file: String,
    len: u64,
    profile: String,
    channels: BTreeMap<u16, ChannelInfo>,
    attachments: Vec<AttachmentEntry>,
    /// Messages per channel (from the summary's statistics, or counted by the plain pass).
    counts: BTreeMap<u16, u64>,
    /// Chunk start offset -> the channels it holds, from the chunk index; `None` without one.
    chunk_channels: Option<HashMap<u64, Vec<u16>>>,
    /// What the plain pass at open met, when the file has no summary.
    damage: Option<String>,
}

impl SessionReader {
    /// Opens a session: its summary when it has one, else a plain pass over it. A file that is
    /// not MCAP, or whose damage leaves nothing readable, is an error; lesser damage is kept for
    /// [`SessionReader::damage`] and met again by every stream.
    pub fn open(path: &Path) -> Result<SessionReader, SessionError> {
        let file = path.display().to_string();
        let io = |source| SessionError::Io { file: file.clone(), source };
        let mut f = File::open(path).map_err(io)?;
        let len = f.metadata().map_err(io)?.len();
        let mut head = [0u8; 8];
        let got = read_up_to(&mut f, &mut head).map_err(io)?;
        if got < MAGIC.len() || &head != MAGIC {
            return Err(if got < MAGIC.len() && MAGIC.starts_with(&head[..got]) {
                SessionError::Truncated { file, offset: got as u64, what: "file ends inside the leading magic".into() }
            } else {
                SessionError::NotMcap { file }
            });
        }
        let mut reader = SessionReader {
            path: path.to_path_buf(),
            file: file.clone(),
            len,
            profile: String::new(),
            channels: BTreeMap::new(),
            attachments: Vec::new(),
            counts: BTreeMap::new(),
            chunk_channels: None,
            damage: None,
        };
        match read_summary(&mut f, len, &file) {
            Ok(Some(summary)) => {
                reader.profile = read_profile(&mut f, &file)?;
                reader.channels = summary.channels;
                reader.attachments = summary.attachments;
                reader.counts = summary.counts;
                reader.chunk_channels = Some(summary.chunks);
                return Ok(reader);
            }
            Ok(None) => {}
            Err(why) => tracing::warn!("{file}: summary unusable ({why}); reading the file in one plain pass"),
        }
        // No summary: one pass to learn the channels, the attachments and the counts.
        let mut pass = Pass::new(BufReader::with_capacity(1 << 20, f), len, file.clone(), Wanted::Attachments);
        let mut pending: Vec<AttachmentEntry> = Vec::new();
        loop {
            match pass.next_item() {
                Some(Ok(Item::Message(m))) => *reader.counts.entry(m.channel).or_default() += 1,
                Some(Ok(Item::Attachment { entry, .. })) => pending.push(entry),
                Some(Err(e)) => {
                    let damage = matches!(e, SessionError::Truncated { .. } | SessionError::Corrupt { .. });
                    if !damage || (pass.channels.is_empty() && pending.is_empty()) {
                        return Err(e);
                    }
                    reader.damage = Some(e.to_string());
                    break;
                }
                None => break,
            }
        }
        reader.profile = pass.profile.clone();
        reader.channels = pass.channels.clone();
        reader.attachments = pending;
        Ok(reader)
    }

    pub fn file(&self) -> &str {
        &self.file
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The file's size in bytes.
    pub fn len_bytes(&self) -> u64 {
        self.len
    }

    pub fn profile(&self) -> &str {
        &self.profile
    }

    /// Whether the file's summary was read (else a plain pass found what it holds).
    pub fn has_summary(&self) -> bool {
        self.chunk_channels.is_some()
    }

    /// The damage a plain pass at open met (a file without summary that is cut short).
    pub fn damage(&self) -> Option<&str> {
        self.damage.as_deref()
    }

    pub fn channels(&self) -> &BTreeMap<u16, ChannelInfo> {
        &self.channels
    }

    pub fn channel_by_topic(&self, topic: &str) -> Option<&ChannelInfo> {
        self.channels.values().find(|c| c.topic == topic)
    }

    /// Messages on a topic (0 for a topic the session does not have).
    pub fn count(&self, topic: &str) -> u64 {
        self.channels.values().filter(|c| c.topic == topic).map(|c| self.counts.get(&c.id).copied().unwrap_or(0)).sum()
    }

    /// Messages in the whole session.
    pub fn message_count(&self) -> u64 {
        self.counts.values().sum()
    }

    pub fn attachments(&self) -> &[AttachmentEntry] {
        &self.attachments
    }

    /// Reads one attached file, by name: one seek and one record.
    pub fn attachment(&self, name: &str) -> Result<Option<AttachmentData>, SessionError> {
        let Some(entry) = self.attachments.iter().find(|a| a.name == name) else { return Ok(None) };
        let corrupt = |what: String| SessionError::Corrupt { file: self.file.clone(), offset: entry.offset, what };
        if entry.length < 9 || entry.length > MAX_RECORD_BYTES || entry.offset.saturating_add(entry.length) > self.len {
            return Err(corrupt(format!("attachment {name:?}: its index claims {} bytes at offset {}", entry.length, entry.offset)));
        }
        let mut f = File::open(&self.path).map_err(|source| SessionError::Io { file: self.file.clone(), source })?;
        let mut bytes = vec![0u8; entry.length as usize];
        f.seek(SeekFrom::Start(entry.offset))
            .and_then(|_| f.read_exact(&mut bytes))
            .map_err(|source| SessionError::Io { file: self.file.clone(), source })?;
        if bytes[0] != 0x09 {
            return Err(corrupt(format!("attachment {name:?}: its index points at a record of opcode 0x{:02x}", bytes[0])));
        }
        let own = u64::from_le_bytes(bytes[1..9].try_into().expect("8 bytes"));
        if own != entry.length - 9 {
            return Err(corrupt(format!("attachment {name:?}: its index says {} bytes, the record {own}", entry.length - 9)));
        }
        match records::parse(0x09, &bytes[9..]).map_err(|e| corrupt(format!("attachment {name:?}: {e}")))? {
            Record::Attachment { name, media_type, data } => Ok(Some(AttachmentData { name, media_type, data: data.to_vec() })),
            _ => unreachable!("opcode 0x09 parses as an attachment"),
        }
    }

    /// The attached `calibration.toml`, validated; errors name the session file and the field.
    pub fn calibration(&self) -> Result<Calibration, SessionError> {
        let a = self
            .attachment(super::CALIBRATION_ATTACHMENT)?
            .ok_or_else(|| SessionError::MissingAttachment { file: self.file.clone(), name: super::CALIBRATION_ATTACHMENT.into() })?;
        super::calibration_from_attachment(&self.file, &a)
    }

    /// The attached true calibration (simulated sessions only), validated; `None` without one.
    pub fn true_calibration(&self) -> Result<Option<Calibration>, SessionError> {
        match self.attachment(super::TRUE_CALIBRATION_ATTACHMENT)? {
            Some(a) => super::calibration_from_attachment(&self.file, &a).map(Some),
            None => Ok(None),
        }
    }

    /// Checks that `topic` is there and carries `M` in CDR, as a decoding stream needs.
    pub fn expect_type<M: RosMessage>(&self, topic: &str) -> Result<(), SessionError> {
        super::expect_type::<M>(&self.file, topic, self.channel_by_topic(topic))
    }

    /// Streams the messages of `topics` in file order; each comes with the index of its topic
    /// in `topics`. Topics the session lacks give nothing.
    pub fn messages(&self, topics: &[&str]) -> Result<Messages, SessionError> {
        let file = File::open(&self.path).map_err(|source| SessionError::Io { file: self.file.clone(), source })?;
        let wanted: Vec<String> = topics.iter().map(|t| t.to_string()).collect();
        let mut pass = Pass::new(BufReader::with_capacity(1 << 20, file), self.len, self.file.clone(), Wanted::Topics(wanted.clone()));
        if let Some(chunks) = &self.chunk_channels {
            // The summary declares every channel; a chunk stepped over may be the one declaring it.
            pass.channels = self.channels.clone();
            let ids: HashSet<u16> = self.channels.values().filter(|c| wanted.contains(&c.topic)).map(|c| c.id).collect();
            // An empty map says the chunk has no message index, not that it holds nothing.
            pass.skip = chunks.iter().filter(|(_, ch)| !ch.is_empty() && !ch.iter().any(|c| ids.contains(c))).map(|(o, _)| *o).collect();
        }
        let total = topics.iter().map(|t| self.count(t)).sum();
        Ok(Messages { pass, topics: wanted, total, given: 0, intact: false })
    }

    /// Streams one topic's messages decoded as `M`; a message that does not decode is an error
    /// naming the topic and its index.
    pub fn decode<M: RosMessage>(&self, topic: &str) -> Result<impl Iterator<Item = Result<(RawMessage, M), SessionError>>, SessionError> {
        self.expect_type::<M>(topic)?;
        let file = self.file.clone();
        let topic_name = topic.to_string();
        let mut index = 0usize;
        Ok(self.messages(&[topic])?.map(move |r| {
            let (_, raw) = r?;
            let at = index;
            index += 1;
            match M::decode(&raw.data) {
                Ok(m) => Ok((raw, m)),
                Err(source) => Err(SessionError::Decode { file: file.clone(), topic: topic_name.clone(), index: at, ty: M::TYPE, source }),
            }
        }))
    }
}

/// A stream of messages, see [`SessionReader::messages`].
pub struct Messages {
    pass: Pass<BufReader<File>>,
    topics: Vec<String>,
    total: u64,
    given: u64,
    intact: bool,
}

impl Messages {
    /// Ends the stream at damage with a warning (through `tracing`) naming the file and the
    /// offset, rather than with the error: reading a recording as far as it is intact.
    pub fn intact(mut self) -> Self {
        self.intact = true;
        self
    }

    /// Messages the summary says the stream will give (for a progress bar).
    pub fn total(&self) -> u64 {
        self.total
    }

    /// Messages given so far.
    pub fn given(&self) -> u64 {
        self.given
    }

    /// Chunks decompressed so far (the chunk index lets the stream step over the rest).
    pub fn chunks_read(&self) -> u64 {
        self.pass.chunks_read
    }
}

impl Iterator for Messages {
    type Item = Result<(usize, RawMessage), SessionError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            match self.pass.next_item()? {
                Ok(Item::Message(m)) => {
                    let topic = &self.pass.channels[&m.channel].topic;
                    let Some(k) = self.topics.iter().position(|t| t == topic) else { continue };
                    self.given += 1;
                    return Some(Ok((k, m)));
                }
                Ok(Item::Attachment { .. }) => continue,
                Err(e @ (SessionError::Truncated { .. } | SessionError::Corrupt { .. })) if self.intact => {
                    tracing::warn!("damaged recording: {e}; using the {} messages of the complete chunks before it", self.given);
                    return None;
                }
                Err(e) => return Some(Err(e)),
            }
        }
    }
}

/// Whether a whole-file read is complete: every message and attachment of a session, with
/// channels and damage, as [`super::Session`] holds them.
pub(super) fn read_whole<R: Read + Seek>(input: R, len: u64, session: &mut super::Session) -> Result<(), SessionError> {
    let mut pass = Pass::new(input, len, session.file.clone(), Wanted::Everything);
    let mut result = Ok(());
    while let Some(item) = pass.next_item() {
        match item {
            Ok(Item::Message(m)) => session.messages.push(m),
            Ok(Item::Attachment { data, .. }) => session.attachments.push(data.expect("kept when everything is wanted")),
            Err(e) => {
                result = Err(e);
                break;
            }
        }
    }
    session.profile = pass.profile.clone();
    session.channels = std::mem::take(&mut pass.channels);
    result
}

enum Wanted {
    /// Messages of these topics (attachment records are stepped over).
    Topics(Vec<String>),
    /// Every message, and where each attachment is.
    Attachments,
    /// Every message and every attachment's data.
    Everything,
}

enum Item {
    Message(RawMessage),
    Attachment { entry: AttachmentEntry, data: Option<AttachmentData> },
}

/// One pass over a file's records, in order, one record (one chunk) in memory at a time.
struct Pass<R: Read + Seek> {
    input: R,
    len: u64,
    file: String,
    pos: u64,
    /// Where the input is (`None`: not known, seek to the record).
    at: Option<u64>,
    wanted: Wanted,
    /// Chunk offsets the chunk index says hold none of the wanted channels.
    skip: HashSet<u64>,
    profile: String,
    schemas: HashMap<u16, (String, String, Vec<u8>)>,
    channels: BTreeMap<u16, ChannelInfo>,
    queue: VecDeque<Item>,
    body: Vec<u8>,
    chunks_read: u64,
    done: bool,
}

impl<R: Read + Seek> Pass<R> {
    fn new(input: R, len: u64, file: String, wanted: Wanted) -> Self {
        Pass {
            input,
            len,
            file,
            pos: MAGIC.len() as u64,
            at: None,
            wanted,
            skip: HashSet::new(),
            profile: String::new(),
            schemas: HashMap::new(),
            channels: BTreeMap::new(),
            queue: VecDeque::new(),
            body: Vec::new(),
            chunks_read: 0,
            done: false,
        }
    }

    fn next_item(&mut self) -> Option<Result<Item, SessionError>> {
        loop {
            if let Some(item) = self.queue.pop_front() {
                return Some(Ok(item));
            }
            if self.done {
                return None;
            }
            if let Err(e) = self.step() {
                self.done = true;
                self.queue.clear();
                return Some(Err(e));
            }
        }
    }

    fn io(&self, source: std::io::Error) -> SessionError {
        SessionError::Io { file: self.file.clone(), source }
    }

    /// Reads the next record, queueing what it gives.
    fn step(&mut self) -> Result<(), SessionError> {
        let pos = self.pos;
        let truncated = |what: String| SessionError::Truncated { file: self.file.clone(), offset: pos, what };
        let corrupt = |what: String| SessionError::Corrupt { file: self.file.clone(), offset: pos, what };
        if pos == self.len {
            return Err(truncated("file ends without a footer (recording not finished)".into()));
        }
        if pos + 9 > self.len {
            return Err(truncated(format!("{} bytes left, a record header needs 9", self.len - pos)));
        }
        let mut head = [0u8; 9];
        match self.at {
            Some(at) if at == pos => {}
            // Relative: a buffered reader keeps what it holds when the step lands in it.
            Some(at) => self.input.seek_relative(pos as i64 - at as i64).map_err(|e| self.io(e))?,
            None => {
                self.input.seek(SeekFrom::Start(pos)).map_err(|e| self.io(e))?;
            }
        }
        self.at = None;
        self.input.read_exact(&mut head).map_err(|e| self.io(e))?;
        self.at = Some(pos + 9);
        let opcode = head[0];
        let len = u64::from_le_bytes(head[1..9].try_into().expect("8 bytes"));
        let body_start = pos + 9;
        if len > self.len - body_start {
            return Err(truncated(format!("record opcode 0x{opcode:02x} of {len} bytes, only {} left", self.len - body_start)));
        }
        self.pos = body_start + len;
        let step_over = match opcode {
            0x06 => self.skip.contains(&pos),
            0x09 => matches!(self.wanted, Wanted::Topics(_)),
            // Message indexes, chunk indexes, metadata: nothing a reader of messages needs.
            0x07 | 0x08 | 0x0c | 0x0d | 0x0e => true,
            _ => false,
        };
        if step_over {
            return Ok(());
        }
        if len > MAX_RECORD_BYTES {
            return Err(corrupt(format!("record opcode 0x{opcode:02x} of {len} bytes: at most {MAX_RECORD_BYTES} are read")));
        }
        let mut body = std::mem::take(&mut self.body);
        body.resize(len as usize, 0);
        self.at = None;
        let read = self.input.read_exact(&mut body).map_err(|e| self.io(e));
        if read.is_ok() {
            self.at = Some(body_start + len);
        }
        let result = read.and_then(|_| self.take_record(opcode, &body, pos, body_start + len));
        self.body = body;
        result
    }

    fn take_record(&mut self, opcode: u8, body: &[u8], pos: u64, end: u64) -> Result<(), SessionError> {
        let corrupt = |what: String| SessionError::Corrupt { file: self.file.clone(), offset: pos, what };
        let record = records::parse(opcode, body).map_err(|e| corrupt(format!("record opcode 0x{opcode:02x}: {e}")))?;
        let mut messages = Vec::new();
        let mut pending_channels = Vec::new();
        match record {
            Record::Chunk { uncompressed_size, uncompressed_crc, compression, records } => {
                // A chunk counts only when all of it decodes (and its CRC matches).
                let content = chunk_content(uncompressed_size, uncompressed_crc, &compression, records)
                    .map_err(|what| corrupt(format!("chunk: {what}")))?;
                self.chunks_read += 1;
                let mut at = 0;
                while at < content.len() {
                    let rest = &content[at..];
                    let (opcode, len) = match rest.get(..9) {
                        Some(h) => (h[0], u64::from_le_bytes(h[1..9].try_into().expect("8 bytes"))),
                        None => return Err(corrupt(format!("chunk: a record header cut short at byte {at} of {}", content.len()))),
                    };
                    if len > (rest.len() - 9) as u64 {
                        return Err(corrupt(format!(
                            "chunk: record opcode 0x{opcode:02x} of {len} bytes at byte {at}, only {} left",
                            rest.len() - 9
                        )));
                    }
                    match records::parse(opcode, &rest[9..9 + len as usize])
                        .map_err(|e| corrupt(format!("chunk: record opcode 0x{opcode:02x} at byte {at}: {e}")))?
                    {
                        Record::Message { channel_id, sequence, log_time, publish_time, data } => {
                            messages.push((channel_id, sequence, log_time, publish_time, data))
                        }
                        Record::Schema { id, name, encoding, data } => {
                            self.schemas.insert(id, (name, encoding, data.to_vec()));
                        }
                        Record::Channel(c) => pending_channels.push(c),
                        _ => {}
                    }
                    at += 9 + len as usize;
                }
                self.register(pending_channels);
                self.queue_messages(messages, pos)
            }
            Record::Message { channel_id, sequence, log_time, publish_time, data } => {
                self.queue_messages(vec![(channel_id, sequence, log_time, publish_time, data)], pos)
            }
            Record::Schema { id, name, encoding, data } => {
                self.schemas.insert(id, (name, encoding, data.to_vec()));
                Ok(())
            }
            Record::Channel(c) => {
                self.register(vec![c]);
                Ok(())
            }
            Record::Header { profile } => {
                self.profile = profile;
                Ok(())
            }
            Record::Attachment { name, media_type, data } => {
                let entry = AttachmentEntry {
                    name: name.clone(),
                    media_type: media_type.clone(),
                    data_size: data.len() as u64,
                    offset: pos,
                    length: end - pos,
                };
                let data = matches!(self.wanted, Wanted::Everything).then(|| AttachmentData { name, media_type, data: data.to_vec() });
                self.queue.push_back(Item::Attachment { entry, data });
                Ok(())
            }
            Record::Footer => {
                let truncated =
                    SessionError::Truncated { file: self.file.clone(), offset: end, what: "file ends inside the trailing magic".into() };
                if self.len < end + MAGIC.len() as u64 {
                    return Err(truncated);
                }
                let mut tail = [0u8; 8];
                self.at = None;
                self.input.read_exact(&mut tail).map_err(|e| self.io(e))?;
                if &tail != MAGIC {
                    return Err(SessionError::Corrupt {
                        file: self.file.clone(),
                        offset: end,
                        what: "footer is not followed by the MCAP magic".into(),
                    });
                }
                self.done = true;
                Ok(())
            }
            Record::ChunkIndex { .. } | Record::AttachmentIndex { .. } | Record::Statistics { .. } | Record::DataEnd | Record::Other => {
                Ok(())
            }
        }
    }

    fn register(&mut self, pending: Vec<records::Channel>) {
        for c in pending {
            let (schema_name, schema_encoding, schema) = self.schemas.get(&c.schema_id).cloned().unwrap_or_default();
            self.channels.entry(c.id).or_insert(ChannelInfo {
                id: c.id,
                topic: c.topic,
                message_encoding: c.message_encoding,
                schema_name,
                schema_encoding,
                schema,
                metadata: c.metadata,
            });
        }
    }

    fn queue_messages(&mut self, messages: Vec<(u16, u32, u64, u64, &[u8])>, pos: u64) -> Result<(), SessionError> {
        for (channel, sequence, log_time, publish_time, data) in messages {
            let Some(c) = self.channels.get(&channel) else {
                return Err(SessionError::Corrupt {
                    file: self.file.clone(),
                    offset: pos,
                    what: format!("message on unknown channel {channel}"),
                });
            };
            if let Wanted::Topics(topics) = &self.wanted {
                if !topics.contains(&c.topic) {
                    continue;
                }
            }
            self.queue.push_back(Item::Message(RawMessage {
                channel,
                sequence,
                log_time: log_time as crate::Nanos,
                publish_time: publish_time as crate::Nanos,
                data: data.to_vec(),
            }));
        }
        Ok(())
    }
}

/// What a file's summary section says.
struct Summary {
    channels: BTreeMap<u16, ChannelInfo>,
    attachments: Vec<AttachmentEntry>,
    counts: BTreeMap<u16, u64>,
    chunks: HashMap<u64, Vec<u16>>,
}

/// The summary of a whole file: `None` when the file has none (no footer, or a footer saying
/// so), an error when it has one that cannot be trusted (the caller falls back to a plain pass).
fn read_summary(f: &mut File, len: u64, file: &str) -> Result<Option<Summary>, String> {
    const FOOTER: u64 = 9 + 20;
    if len < 8 + FOOTER + 8 {
        return Ok(None);
    }
    let footer_at = len - 8 - FOOTER;
    let mut tail = [0u8; (FOOTER + 8) as usize];
    f.seek(SeekFrom::Start(footer_at)).and_then(|_| f.read_exact(&mut tail)).map_err(|e| e.to_string())?;
    if &tail[FOOTER as usize..] != MAGIC || tail[0] != 0x02 || u64::from_le_bytes(tail[1..9].try_into().expect("8")) != 20 {
        return Ok(None);
    }
    let summary_start = u64::from_le_bytes(tail[9..17].try_into().expect("8"));
    let summary_crc = u32::from_le_bytes(tail[25..29].try_into().expect("4"));
    if summary_start == 0 {
        return Ok(None);
    }
    if summary_start < 8 || summary_start > footer_at || footer_at - summary_start > MAX_SUMMARY_BYTES {
        return Err(format!("footer: summary at offset {summary_start} of {len} bytes"));
    }
    let mut bytes = vec![0u8; (footer_at - summary_start) as usize];
    f.seek(SeekFrom::Start(summary_start)).and_then(|_| f.read_exact(&mut bytes)).map_err(|e| e.to_string())?;
    if summary_crc != 0 {
        let mut h = crc32fast::Hasher::new();
        h.update(&bytes);
        h.update(&tail[..25]);
        if h.finalize() != summary_crc {
            return Err("summary CRC does not match".into());
        }
    }
    let mut schemas: HashMap<u16, (String, String, Vec<u8>)> = HashMap::new();
    let mut channels = Vec::new();
    let mut summary = Summary { channels: BTreeMap::new(), attachments: Vec::new(), counts: BTreeMap::new(), chunks: HashMap::new() };
    let mut statistics = false;
    let mut at = 0usize;
    while at < bytes.len() {
        let rest = &bytes[at..];
        if rest.len() < 9 {
            return Err(format!("summary: a record header cut short at byte {at}"));
        }
        let (opcode, n) = (rest[0], u64::from_le_bytes(rest[1..9].try_into().expect("8")));
        if n > (rest.len() - 9) as u64 {
            return Err(format!("summary: record opcode 0x{opcode:02x} of {n} bytes at byte {at}, only {} left", rest.len() - 9));
        }
        match records::parse(opcode, &rest[9..9 + n as usize]).map_err(|e| format!("summary: {e}"))? {
            Record::Schema { id, name, encoding, data } => {
                schemas.insert(id, (name, encoding, data.to_vec()));
            }
            Record::Channel(c) => channels.push(c),
            Record::ChunkIndex { chunk_start_offset, chunk_length, channels } => {
                if chunk_start_offset.saturating_add(chunk_length) > summary_start {
                    return Err(format!("summary: a chunk of {chunk_length} bytes at offset {chunk_start_offset} runs past the data"));
                }
                summary.chunks.insert(chunk_start_offset, channels);
            }
            Record::AttachmentIndex { offset, length, data_size, name, media_type } => {
                summary.attachments.push(AttachmentEntry { name, media_type, data_size, offset, length })
            }
            Record::Statistics { channel_message_counts } => {
                summary.counts = channel_message_counts;
                statistics = true;
            }
            _ => {}
        }
        at += 9 + n as usize;
    }
    for c in channels {
        let (schema_name, schema_encoding, schema) = schemas.get(&c.schema_id).cloned().unwrap_or_default();
        summary.channels.insert(
            c.id,
            ChannelInfo {
                id: c.id,
                topic: c.topic,
                message_encoding: c.message_encoding,
                schema_name,
                schema_encoding,
                schema,
                metadata: c.metadata,
            },
        );
    }
    if summary.chunks.is_empty() && summary.counts.values().any(|&n| n > 0) {
        return Err("summary: messages counted but no chunk index".into());
    }
    // A summary that leaves out the channels or the counts cannot say what the file holds.
    if !summary.chunks.is_empty() && (summary.channels.is_empty() || !statistics) {
        return Err("summary: chunk indexes without the channels or the statistics".into());
    }
    tracing::debug!(
        "{file}: summary of {} channels, {} chunks, {} attachments",
        summary.channels.len(),
        summary.chunks.len(),
        summary.attachments.len()
    );
    Ok(Some(summary))
}

/// The profile of the header record right after the magic.
fn read_profile(f: &mut File, file: &str) -> Result<String, SessionError> {
    let corrupt = |what: String| SessionError::Corrupt { file: file.into(), offset: 8, what };
    let mut head = [0u8; 9];
    f.seek(SeekFrom::Start(8)).and_then(|_| f.read_exact(&mut head)).map_err(|source| SessionError::Io { file: file.into(), source })?;
    let n = u64::from_le_bytes(head[1..9].try_into().expect("8"));
    if head[0] != 0x01 || n > 1 << 20 {
        return Err(corrupt(format!("the first record is opcode 0x{:02x} of {n} bytes, not a header", head[0])));
    }
    let mut body = vec![0u8; n as usize];
    f.read_exact(&mut body).map_err(|source| SessionError::Io { file: file.into(), source })?;
    match records::parse(0x01, &body).map_err(|e| corrupt(format!("header: {e}")))? {
        Record::Header { profile } => Ok(profile),
        _ => unreachable!("opcode 0x01 parses as a header"),
    }
}

fn read_up_to(f: &mut File, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut got = 0;
    while got < buf.len() {
        match f.read(&mut buf[got..])? {
            0 => break,
            n => got += n,
        }
    }
    Ok(got)
}
