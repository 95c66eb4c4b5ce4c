//! The recorder node: everything on the bus into a session file in the layout of DESIGN.md. The
//! cameras' MJPEG goes in as the cameras sent it (`CompressedImage`, never re-encoded), the US
//! frames as mono8 `Image`, with each camera's `CameraInfo`, the calibration attached and the
//! poses the trackers and the fuser published. Log times are the edge's arrival times (in a
//! replay, the recording's own).
//!
//! Crash-safe: a chunk is closed at least once a second (of wall time here, and of log time by
//! the writer) and every [`CHUNK_BYTES`] of frames, so after a SIGKILL the file reads up to its
//! last second. The holder's record button (through the links node) closes the file and the
//! next press starts a new one.
//!
//! Hour-long sessions are split into parts ([`RecorderLimits`], edge.toml's `[record]`): at the
//! first chunk boundary where the next chunk would take the file past `max_file_bytes`, or where
//! the file's frames would span `max_file_seconds` of log time, the file is finished (summary and
//! footer) and the recording goes on in the next free `session-NNN.mcap` of the folder. A frame
//! and its `CameraInfo` always go into the same file, every message into exactly one, and each
//! part stands alone: `calibration.toml` attached, each camera's `CameraInfo` with every frame
//! and `/tf_static` at its start. The session writer has no MCAP metadata record, so each part
//! carries a small attachment `session.toml` ([`SESSION_ATTACHMENT`]); a user who opens one part
//! in Foxglove sees its name, and `mcap list attachments` (or any MCAP reader) gives its place:
//!
//! ```toml
//! session = "session-003.mcap"   # the recording's first file: its parts' common name
//! part = 2                       # 0 for the first file, counting up
//! previous = "session-004.mcap"  # the part before (absent in part 0)
//! ```
//!
//! The free space of the folder's file system is checked (statvfs) at every chunk close, before
//! the chunk goes to disk, and before a part is opened. When it is below the reserve
//! (`min_free_bytes` and two chunks) the recording stops before the disk is full: the file is finished
//! whole and [`RecordingStopped::DiskNearlyFull`] names the folder, the free bytes and the
//! reserve, in the log (error) and in the report's `stopped`. A write that fails (the disk full
//! all the same, a folder that cannot be written) stops the recording the same way, naming the
//! file. A stopped recorder does not exit: it keeps draining its subscriptions until the streams
//! end, so the rest of the graph goes on tracking and streaming, the supervisor restarts nothing,
//! and a record button press tries a new recording.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use serde::Serialize;
use sonotrack_shared::calibration::Calibration;
use sonotrack_shared::session::msgs::{
    CameraInfo, CompressedImage, Header, Image, PoseStamped, PoseWithCovarianceStamped, TfMessage, TrackingQuality, TransformStamped,
};
use sonotrack_shared::session::{topics, SessionError, SessionWriter, CALIBRATION_ATTACHMENT};
use sonotrack_shared::Nanos;

use super::{NodeError, Stop, IDLE_WAKE};
use crate::bus::{
    monotonic_ns, node, pose_from_parts, view_pose_service_name, BusQos, FrameSubscriber, HolderEventSample, ImagePoseSample,
    ProbePoseSample, SampleSubscriber, Stream, ViewPoseSample, Wakeup, FLAG_END_OF_STREAM, HOLDER_EVENT_SERVICE, IMAGE_POSE_SERVICE,
    PROBE_POSE_SERVICE,
};

/// Name of the attachment that tells which recording a part belongs to.
pub const SESSION_ATTACHMENT: &str = "session.toml";

/// Frame bytes after which the recorder closes a chunk itself (the writer's own limit, 4 MiB, is
/// never reached first): each close is where the free disk is looked at and where a part may
/// end, so a filling disk is seen within this much and a file ends within a chunk of its limit.
pub const CHUNK_BYTES: u64 = 1 << 20;

pub const DEFAULT_MAX_FILE_BYTES: u64 = 2 << 30;
pub const DEFAULT_MAX_FILE_SECONDS: f64 = 600.0;
pub const DEFAULT_MIN_FREE_BYTES: u64 = 256 << 20;

/// When a recording goes on in a new file, and how much disk it leaves free (edge.toml's
/// `[record]`, the recorder's `--max-file-bytes`, `--max-file-seconds`, `--min-free-bytes`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RecorderLimits {
    /// A file ends at the chunk boundary before it would pass this size (bytes).
    pub max_file_bytes: u64,
    /// A file's frames span at most this much log time (seconds).
    pub max_file_seconds: f64,
    /// Free space (bytes) the folder's file system keeps: recording stops while it has less
    /// than this and two chunks (what finishing the file takes) free.
    pub min_free_bytes: u64,
}

impl Default for RecorderLimits {
    fn default() -> Self {
        RecorderLimits {
            max_file_bytes: DEFAULT_MAX_FILE_BYTES,
            max_file_seconds: DEFAULT_MAX_FILE_SECONDS,
            min_free_bytes: DEFAULT_MIN_FREE_BYTES,
        }
    }
}

impl RecorderLimits {
    /// The limits, or what is wrong with them (the field, its value, what was expected).
    pub fn validated(self) -> Result<Self, String> {
        if self.max_file_bytes < 2 * CHUNK_BYTES {
            return Err(format!(
                "max_file_bytes {}: expected at least {} (two chunks of {CHUNK_BYTES} bytes)",
                self.max_file_bytes,
                2 * CHUNK_BYTES
            ));
        }
        if !(self.max_file_seconds.is_finite() && self.max_file_seconds >= 1.0) {
            return Err(format!("max_file_seconds {}: expected at least 1 second", self.max_file_seconds));
        }
        Ok(self)
    }

    fn max_file_ns(&self) -> Nanos {
        (self.max_file_seconds * 1e9) as Nanos
    }
}

/// Where the open file stands at a chunk boundary or before a frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FileState {
    /// The file's size on disk after the last chunk close.
    pub bytes_on_disk: u64,
    /// Frame bytes written since that close (uncompressed: an upper bound of what they take).
    pub pending_bytes: u64,
    /// The largest chunk this recording has put on disk so far.
    pub largest_chunk: u64,
    /// Log time from the file's first frame to the frame at hand.
    pub log_span_ns: Nanos,
    /// Frames in the file: a file never ends empty, whatever the limits.
    pub frames: u64,
}

/// Whether to close the chunk (and decide on the file) before writing the next frame.
/// (The size limit is looked at every [`CHUNK_BYTES`]: [`rotation_due`] ends a file one chunk early.)
pub fn chunk_close_due(limits: &RecorderLimits, s: &FileState) -> bool {
    s.pending_bytes >= CHUNK_BYTES || s.log_span_ns >= limits.max_file_ns()
}

/// Whether the file ends at this chunk boundary (just closed) and the recording goes on in the
/// next: the next chunk would take it past the size limit, or its frames span the time limit.
pub fn rotation_due(limits: &RecorderLimits, s: &FileState) -> bool {
    s.frames > 0
        && (s.bytes_on_disk + s.largest_chunk.max(s.pending_bytes) >= limits.max_file_bytes || s.log_span_ns >= limits.max_file_ns())
}

/// The free space below which recording stops: `min_free_bytes`, which the disk keeps once the
/// file is finished, and twice what the last chunk and the file's summary may take to finish it.
pub fn reserve_bytes(limits: &RecorderLimits, s: &FileState) -> u64 {
    limits.min_free_bytes + 2 * s.largest_chunk.max(s.pending_bytes).max(CHUNK_BYTES)
}

/// `Some(reserve)` when `free_bytes` is below it: recording must stop now.
pub fn disk_too_full(limits: &RecorderLimits, s: &FileState, free_bytes: u64) -> Option<u64> {
    let reserve = reserve_bytes(limits, s);
    (free_bytes < reserve).then_some(reserve)
}

/// Bytes free to an unprivileged writer on the file system of `dir` (statvfs).
pub fn free_bytes(dir: &Path) -> std::io::Result<u64> {
    use std::os::unix::ffi::OsStrExt;
    let c = std::ffi::CString::new(dir.as_os_str().as_bytes()).map_err(std::io::Error::other)?;
    // SAFETY: statvfs only fills the struct we own, from a NUL-terminated path.
    let mut s: libc::statvfs = unsafe { std::mem::zeroed() };
    if unsafe { libc::statvfs(c.as_ptr(), &mut s) } != 0 {
        return Err(std::io::Error::last_os_error());
    }
    Ok(s.f_bavail as u64 * s.f_frsize as u64)
}

/// Why recording stopped while the graph went on.
#[derive(Debug, thiserror::Error)]
pub enum RecordingStopped {
    #[error(
        "recording stopped, the disk is nearly full: {} has {free_bytes} bytes free, below the reserve of {reserve_bytes} bytes{}",
        dir.display(),
        file.as_deref().map(|f| format!("; {f} finished whole")).unwrap_or_default()
    )]
    DiskNearlyFull { dir: PathBuf, free_bytes: u64, reserve_bytes: u64, file: Option<String> },
    #[error("recording stopped: {}: cannot read the free space of its file system: {source}", dir.display())]
    FreeSpaceUnknown { dir: PathBuf, source: std::io::Error },
    #[error("recording stopped: {0}")]
    Write(#[from] SessionError),
}

/// What the recorder wrote.
#[derive(Clone, Debug, Default, Serialize)]
pub struct RecorderReport {
    /// Every file written, in order (the parts of a recording, then the next recording's).
    pub files: Vec<String>,
    /// Files ended by a limit and continued in the next.
    pub rotations: u64,
    /// Frames written per stream (left, right, US).
    pub frames: [u64; 3],
    /// Frames published that the recorder never saw (it fell behind), per stream.
    pub missed: [u64; 3],
    /// Frames seen while not recording (stopped, or between button presses), per stream.
    pub not_recorded: [u64; 3],
    pub poses: u64,
    /// Frame bytes serialised into the file (from shared memory, no copy before it).
    pub bytes_serialised: u64,
    /// Chunks closed by the recorder (a second, [`CHUNK_BYTES`], a part's end).
    pub chunks_closed: u64,
    /// Why recording stopped before the streams ended ([`RecordingStopped`]), if it did.
    pub stopped: Option<String>,
}

/// The first `session-NNN.mcap` in `dir` that does not exist yet.
pub fn next_file(dir: &Path) -> PathBuf {
    (0..).map(|k| dir.join(format!("session-{k:03}.mcap"))).find(|p| !p.exists()).expect("a free name")
}

fn file_name(path: &Path) -> String {
    path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()
}

/// The `session.toml` of a part.
fn session_toml(session: &str, part: u32, previous: Option<&str>) -> String {
    let mut t = format!("# One recording split into parts by size or time (sonotrack recorder)\nsession = {session:?}\npart = {part}\n");
    if let Some(p) = previous {
        t += &format!("previous = {p:?}\n");
    }
    t
}

struct Open {
    writer: SessionWriter<std::io::BufWriter<std::fs::File>>,
    path: PathBuf,
    file: String,
    /// The recording's first file (its name) and this file's part in it.
    session: String,
    part: u32,
    state: FileState,
    first_log: Option<Nanos>,
    wrote_tf: bool,
    /// When the oldest message not yet in a closed chunk was written.
    dirty_since: Option<Instant>,
}

/// The files of the recording under way and what may end them.
struct Files<'a> {
    dir: &'a Path,
    limits: RecorderLimits,
    calibration_text: String,
    out: Option<Open>,
    /// Carried over the parts: the reserve stays what the recording's chunks have needed.
    largest_chunk: u64,
}

impl Files<'_> {
    fn check_free(&self, state: &FileState, file: Option<&str>) -> Result<(), RecordingStopped> {
        let free = free_bytes(self.dir).map_err(|source| RecordingStopped::FreeSpaceUnknown { dir: self.dir.to_path_buf(), source })?;
        match disk_too_full(&self.limits, state, free) {
            Some(reserve) => Err(RecordingStopped::DiskNearlyFull {
                dir: self.dir.to_path_buf(),
                free_bytes: free,
                reserve_bytes: reserve,
                file: file.map(String::from),
            }),
            None => Ok(()),
        }
    }

    /// Opens part `part` of `session` (a new recording without one), after `previous`.
    fn open(&mut self, report: &mut RecorderReport, continues: Option<(&str, u32, &str)>) -> Result<(), RecordingStopped> {
        self.check_free(&FileState { largest_chunk: self.largest_chunk, ..Default::default() }, None)?;
        let path = next_file(self.dir);
        let file = path.display().to_string();
        let name = file_name(&path);
        let (session, part, previous) = match continues {
            Some((s, p, prev)) => (s.to_string(), p, Some(prev)),
            None => (name.clone(), 0, None),
        };
        let mut writer = SessionWriter::create(&path)?;
        let t = monotonic_ns();
        writer.attach(CALIBRATION_ATTACHMENT, "application/toml", self.calibration_text.as_bytes(), t)?;
        writer.attach(SESSION_ATTACHMENT, "application/toml", session_toml(&session, part, previous).as_bytes(), t)?;
        report.files.push(file.clone());
        tracing::info!(%file, %session, part, "recording");
        self.out = Some(Open {
            writer,
            path,
            file,
            session,
            part,
            state: FileState { largest_chunk: self.largest_chunk, ..Default::default() },
            first_log: None,
            wrote_tf: false,
            dirty_since: None,
        });
        Ok(())
    }

    /// Finishes the open file (summary, footer).
    fn finish(&mut self) -> Result<(), RecordingStopped> {
        match self.out.take() {
            Some(o) => o.writer.finish().map(drop).map_err(RecordingStopped::from),
            None => Ok(()),
        }
    }

    /// A chunk boundary: the free disk looked at first (the chunk is not on disk yet), then the
    /// chunk closed and the file ended if a limit says so.
    fn checkpoint(&mut self, report: &mut RecorderReport) -> Result<(), RecordingStopped> {
        let Some(o) = self.out.as_ref() else { return Ok(()) };
        if let Err(e) = self.check_free(&o.state, Some(&o.file)) {
            self.finish()?;
            return Err(e);
        }
        let o = self.out.as_mut().expect("open");
        o.writer.close_chunk()?;
        report.chunks_closed += 1;
        o.dirty_since = None;
        let on_disk = std::fs::metadata(&o.path).map_err(|source| SessionError::Io { file: o.file.clone(), source })?.len();
        let chunk = on_disk.saturating_sub(o.state.bytes_on_disk);
        self.largest_chunk = self.largest_chunk.max(chunk);
        o.state = FileState { bytes_on_disk: on_disk, pending_bytes: 0, largest_chunk: self.largest_chunk, ..o.state };
        if rotation_due(&self.limits, &o.state) {
            let (session, part, previous) = (o.session.clone(), o.part + 1, file_name(&o.path));
            tracing::info!(file = %o.file, bytes = on_disk, seconds = o.state.log_span_ns as f64 * 1e-9, "file at its limit, continued in the next");
            self.finish()?;
            report.rotations += 1;
            self.open(report, Some((&session, part, &previous)))?;
        }
        Ok(())
    }

    /// Recording stops (the file finished if it can be), the graph goes on: logged, reported.
    fn stop(&mut self, report: &mut RecorderReport, e: RecordingStopped) {
        if let Err(f) = self.finish() {
            tracing::error!("{f}");
        }
        tracing::error!(dir = %self.dir.display(), "{e}; tracking and streaming go on");
        report.stopped = Some(e.to_string());
    }

    /// Before a frame of `bytes` logged at `log`: the chunk closed (and the file maybe ended)
    /// first if it is due, so the frame goes whole into the file it belongs to.
    fn before_frame(&mut self, report: &mut RecorderReport, log: Nanos, bytes: u64) -> Result<(), RecordingStopped> {
        let Some(o) = self.out.as_mut() else { return Ok(()) };
        o.state.log_span_ns = o.first_log.map_or(0, |t| log - t);
        if o.state.frames > 0 && chunk_close_due(&self.limits, &FileState { pending_bytes: o.state.pending_bytes + bytes, ..o.state }) {
            self.checkpoint(report)?;
        }
        let o = self.out.as_mut().expect("open after a checkpoint that succeeded");
        o.first_log.get_or_insert(log);
        o.state.pending_bytes += bytes;
        o.state.frames += 1;
        Ok(())
    }
}

/// Records everything on the bus into `dir` until `stop`, rotating files and stopping before the
/// disk is full as `limits` say.
pub fn run(cal: &Calibration, dir: &Path, limits: RecorderLimits, qos: &BusQos, stop: &Stop) -> Result<RecorderReport, NodeError> {
    let limits = limits.validated().map_err(|e| NodeError::Setup(format!("recorder: {e}")))?;
    std::fs::create_dir_all(dir).map_err(|e| NodeError::Setup(format!("{}: cannot create the recording folder: {e}", dir.display())))?;
    let cfg = super::geometry_config(cal);
    let calibration_text = cal.to_toml_string()?;
    let node = node("sonotrack-recorder")?;
    let views = [0, 1].map(|k| SampleSubscriber::<ViewPoseSample>::create(&node, view_pose_service_name(k), qos));
    let [vl, vr] = views;
    let views = [vl?, vr?];
    let probe = SampleSubscriber::<ProbePoseSample>::create(&node, PROBE_POSE_SERVICE, qos)?;
    let image = SampleSubscriber::<ImagePoseSample>::create(&node, IMAGE_POSE_SERVICE, qos)?;
    let events = SampleSubscriber::<HolderEventSample>::create(&node, HOLDER_EVENT_SERVICE, qos)?;
    let mut frames = [
        FrameSubscriber::create(&node, Stream::CamLeftMjpeg, qos)?,
        FrameSubscriber::create(&node, Stream::CamRightMjpeg, qos)?,
        FrameSubscriber::create(&node, Stream::Us, qos)?,
    ];
    let wake = Wakeup::new(
        &node,
        &[
            view_pose_service_name(0),
            view_pose_service_name(1),
            PROBE_POSE_SERVICE,
            IMAGE_POSE_SERVICE,
            HOLDER_EVENT_SERVICE,
            Stream::CamLeftMjpeg.service_name(),
            Stream::CamRightMjpeg.service_name(),
            Stream::Us.service_name(),
        ],
        qos,
    )?;
    tracing::info!(dir = %dir.display(), ?limits, "recorder listening");
    let mut report = RecorderReport::default();
    // Arrival (log) time minus written time of the newest frame: log times for the poses, which
    // have no arrival of their own, on the recording's clock.
    let mut clock_offset: Option<Nanos> = None;
    let now_log = |offset: Option<Nanos>| monotonic_ns() + offset.unwrap_or(0);

    let mut files = Files { dir, limits, calibration_text, out: None, largest_chunk: 0 };
    if let Err(e) = files.open(&mut report, None) {
        files.stop(&mut report, e);
    }
    // Every write into the open file; a failure stops the recording.
    macro_rules! record {
        ($o:ident => $write:expr) => {
            if let Some($o) = files.out.as_mut() {
                let written: Result<(), SessionError> = $write;
                if let Err(e) = written {
                    files.stop(&mut report, e.into());
                }
            }
        };
    }
    let mut poses_ended = false;
    let mut frames_ended_at: Option<Instant> = None;

    while !stop.requested() {
        let mut idle = true;
        while let Some(e) = events.receive()? {
            idle = false;
            tracing::info!(sequence = e.sequence, "record button");
            let r = if files.out.is_some() { files.finish() } else { files.open(&mut report, None) };
            if let Err(e) = r {
                files.stop(&mut report, e);
            }
        }
        for (k, sub) in frames.iter_mut().enumerate() {
            while let Some(held) = sub.receive_held()? {
                idle = false;
                if held.is_end_of_stream() {
                    continue;
                }
                let h = *held.header();
                clock_offset = Some(h.arrival_ns - h.written_ns);
                if let Err(e) = files.before_frame(&mut report, h.arrival_ns, held.pixels().len() as u64) {
                    files.stop(&mut report, e);
                }
                if files.out.is_none() {
                    report.not_recorded[k] += 1;
                    continue;
                }
                record!(o => {
                    if o.wrote_tf {
                        Ok(())
                    } else {
                        o.wrote_tf = true;
                        let tf = TfMessage {
                            transforms: [
                                ("cam_left", cfg.rig[0].t_probe_cam),
                                ("cam_right", cfg.rig[1].t_probe_cam),
                                ("us_image", cfg.t_probe_image),
                            ]
                            .map(|(child, t)| TransformStamped {
                                header: Header::new(h.arrival_ns, "probe"),
                                child_frame_id: child.into(),
                                transform: t,
                            })
                            .to_vec(),
                        };
                        o.writer.write(topics::TF_STATIC, &tf, h.arrival_ns, h.arrival_ns, None)
                    }
                });
                let seq = Some(h.device_sequence as u32);
                // Serialised straight from shared memory: the one copy is the file's own.
                record!(o => if k < 2 {
                    let (frame_id, topic, info_topic) = [
                        ("cam_left", topics::CAM_LEFT_COMPRESSED, topics::CAM_LEFT_INFO),
                        ("cam_right", topics::CAM_RIGHT_COMPRESSED, topics::CAM_RIGHT_INFO),
                    ][k];
                    let data = CompressedImage::encode_borrowed(&Header::new(h.capture_ns, frame_id), "jpeg", held.pixels());
                    report.bytes_serialised += data.len() as u64;
                    report.frames[k] += 1;
                    let info = CameraInfo::from_calibration(&cal.cameras[["left", "right"][k]], frame_id, h.capture_ns);
                    o.writer
                        .write_encoded::<CompressedImage>(topic, &data, h.arrival_ns, h.device_ns, seq)
                        .and_then(|_| o.writer.write(info_topic, &info, h.arrival_ns, h.device_ns, seq))
                } else {
                    let data =
                        Image::encode_mono8(&Header::new(h.capture_ns, "us_image"), h.width, h.height, held.pixels(), h.stride as usize);
                    report.bytes_serialised += data.len() as u64;
                    report.frames[k] += 1;
                    o.writer.write_encoded::<Image>(topics::US_IMAGE, &data, h.arrival_ns, h.device_ns, seq)
                });
            }
        }
        let log = now_log(clock_offset);
        for (k, sub) in views.iter().enumerate() {
            while let Some(v) = sub.receive()? {
                idle = false;
                if v.flags & FLAG_END_OF_STREAM != 0 {
                    continue;
                }
                let topic = [topics::VIEW_POSE_LEFT, topics::VIEW_POSE_RIGHT][k];
                let mut tags = [0u16; 2];
                tags[k] = v.tags_used as u16;
                let pose = if v.valid == 1 { pose_from_parts(&v.translation_mm, &v.rotation_xyzw) } else { None };
                record!(o => {
                    let written = match pose {
                        Some(pose) => {
                            let m = PoseWithCovarianceStamped { header: Header::new(v.t_ns, "board"), pose, covariance: v.covariance };
                            o.writer.write(topic, &m, log, log, None)
                        }
                        None => Ok(()),
                    };
                    let q = quality(v.t_ns, ["left", "right"][k], pose.is_some(), if pose.is_some() { "" } else { "no view pose" }, tags);
                    report.poses += 1;
                    written.and_then(|_| o.writer.write(topics::TRACKING_QUALITY, &q, log, log, None))
                });
            }
        }
        while let Some(p) = probe.receive()? {
            idle = false;
            if p.flags & FLAG_END_OF_STREAM != 0 {
                continue;
            }
            let pose = if p.valid == 1 { pose_from_parts(&p.translation_mm, &p.rotation_xyzw) } else { None };
            let tags = [p.tags_used[0] as u16, p.tags_used[1] as u16];
            record!(o => {
                let written = match pose {
                    Some(pose) => {
                        let m = PoseWithCovarianceStamped { header: Header::new(p.t_ns, "board"), pose, covariance: p.covariance };
                        o.writer.write(topics::PROBE_POSE, &m, log, log, None)
                    }
                    None => Ok(()),
                };
                let q = quality(p.t_ns, "dual", pose.is_some(), if pose.is_some() { "" } else { "no fused pose" }, tags);
                report.poses += 1;
                written.and_then(|_| o.writer.write(topics::TRACKING_QUALITY, &q, log, log, None))
            });
        }
        while let Some(p) = image.receive()? {
            idle = false;
            if p.flags & FLAG_END_OF_STREAM != 0 {
                poses_ended = true;
                continue;
            }
            let pose = p.pose();
            record!(o => {
                let written = match pose {
                    Some(pose) => {
                        let origin = PoseStamped { header: Header::new(p.capture_ns, "board"), pose };
                        let centre = PoseStamped { header: Header::new(p.capture_ns, "board"), pose: pose * cfg.centre_offset() };
                        o.writer
                            .write(topics::IMAGE_POSE, &origin, log, log, None)
                            .and_then(|_| o.writer.write(topics::IMAGE_CENTRE_POSE, &centre, log, log, None))
                    }
                    None => Ok(()),
                };
                let q = quality(p.capture_ns, "image", pose.is_some(), p.invalid_reason(), [0, 0]);
                report.poses += 1;
                written.and_then(|_| o.writer.write(topics::TRACKING_QUALITY, &q, log, log, None))
            });
        }
        if let Some(o) = files.out.as_mut() {
            if !idle && o.dirty_since.is_none() {
                o.dirty_since = Some(Instant::now());
            }
            // At least once a second of wall time, whatever the log times say.
            if o.dirty_since.is_some_and(|t| t.elapsed() >= Duration::from_secs(1)) {
                if let Err(e) = files.checkpoint(&mut report) {
                    files.stop(&mut report, e);
                }
            }
        }
        if frames.iter().all(|f| f.stats.ended) {
            let since = *frames_ended_at.get_or_insert_with(Instant::now);
            if poses_ended || since.elapsed() > Duration::from_secs(2) {
                break;
            }
        }
        if idle {
            wake.wait(IDLE_WAKE)?;
        }
    }
    if let Err(e) = files.finish() {
        files.stop(&mut report, e);
    }
    for (k, f) in frames.iter().enumerate() {
        report.missed[k] = f.stats.missed;
    }
    Ok(report)
}

fn quality(t: Nanos, source: &str, valid: bool, reason: &str, tags: [u16; 2]) -> TrackingQuality {
    TrackingQuality {
        header: Header::new(t, "board"),
        source: source.into(),
        valid,
        reason: reason.into(),
        tags_left: tags[0],
        tags_right: tags[1],
        reprojection_rms_px: f64::NAN,
        covariance_trace: f64::NAN,
        crlb_translation_mm: f64::NAN,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MIB: u64 = 1 << 20;

    fn limits(max_file_bytes: u64, max_file_seconds: f64, min_free_bytes: u64) -> RecorderLimits {
        RecorderLimits { max_file_bytes, max_file_seconds, min_free_bytes }.validated().unwrap()
    }

    #[test]
    fn a_chunk_closes_at_its_size_or_at_the_time_limit() {
        let l = limits(8 * MIB, 60.0, 0);
        let s = FileState { bytes_on_disk: 3 * MIB, pending_bytes: CHUNK_BYTES - 1, frames: 10, ..Default::default() };
        assert!(!chunk_close_due(&l, &s));
        assert!(chunk_close_due(&l, &FileState { pending_bytes: CHUNK_BYTES, ..s }));
        assert!(!chunk_close_due(&l, &FileState { log_span_ns: 59_999_999_999, ..s }));
        assert!(chunk_close_due(&l, &FileState { log_span_ns: 60_000_000_000, ..s }));
    }

    #[test]
    fn a_file_ends_before_its_next_chunk_would_pass_the_size_limit_or_at_the_time_limit() {
        let l = limits(8 * MIB, 60.0, 0);
        let s = FileState { bytes_on_disk: 6 * MIB, largest_chunk: MIB, frames: 10, ..Default::default() };
        assert!(!rotation_due(&l, &s), "7 MiB after the next chunk: room for it");
        assert!(rotation_due(&l, &FileState { bytes_on_disk: 7 * MIB, ..s }), "the next chunk would make it 8 MiB");
        assert!(rotation_due(&l, &FileState { bytes_on_disk: 9 * MIB, ..s }), "already past (one frame larger than a file)");
        assert!(!rotation_due(&l, &FileState { log_span_ns: 59_999_999_999, ..s }));
        assert!(rotation_due(&l, &FileState { log_span_ns: 60_000_000_000, ..s }));
        // Never an empty file, whatever the limits say.
        assert!(!rotation_due(&l, &FileState { bytes_on_disk: 9 * MIB, log_span_ns: 61_000_000_000, frames: 0, ..s }));
    }

    #[test]
    fn recording_stops_below_the_minimum_free_and_two_chunks() {
        // The minimum the disk keeps, and two chunks to finish the file.
        let l = limits(8 * MIB, 60.0, 256 * MIB);
        let s = FileState { largest_chunk: MIB, pending_bytes: MIB / 2, ..Default::default() };
        assert_eq!(reserve_bytes(&l, &s), 258 * MIB);
        assert_eq!(disk_too_full(&l, &s, 258 * MIB - 1), Some(258 * MIB));
        assert_eq!(disk_too_full(&l, &s, 258 * MIB), None);
        // Two of the largest chunk seen, or of the open one when it is larger.
        let l = limits(8 * MIB, 60.0, MIB);
        assert_eq!(reserve_bytes(&l, &FileState { largest_chunk: 3 * MIB, ..s }), 7 * MIB);
        assert_eq!(reserve_bytes(&l, &FileState { pending_bytes: 5 * MIB, ..s }), 11 * MIB);
        // Never less than two of the recorder's own chunks: what it writes between two looks.
        let l = limits(8 * MIB, 60.0, 0);
        assert_eq!(reserve_bytes(&l, &FileState::default()), 2 * CHUNK_BYTES);
        assert_eq!(disk_too_full(&l, &FileState::default(), 2 * CHUNK_BYTES - 1), Some(2 * CHUNK_BYTES));
        assert_eq!(disk_too_full(&l, &FileState::default(), u64::MAX), None);
    }

    #[test]
    fn limits_that_cannot_work_are_named() {
        let bad = [
            (RecorderLimits { max_file_bytes: MIB, ..Default::default() }, "max_file_bytes"),
            (RecorderLimits { max_file_seconds: 0.5, ..Default::default() }, "max_file_seconds"),
            (RecorderLimits { max_file_seconds: f64::NAN, ..Default::default() }, "max_file_seconds"),
        ];
        for (l, field) in bad {
            let e = l.validated().unwrap_err();
            assert!(e.starts_with(field) && e.contains("expected"), "{e}");
        }
        assert_eq!(RecorderLimits::default().validated().unwrap().max_file_bytes, 2 << 30);
    }

    #[test]
    fn the_free_space_of_a_real_folder_and_a_missing_one_named() {
        let here = free_bytes(&std::env::temp_dir()).unwrap();
        assert!(here > 0);
        let e = free_bytes(Path::new("/no/such/folder")).unwrap_err();
        assert_eq!(e.kind(), std::io::ErrorKind::NotFound, "{e}");
        let stop = RecordingStopped::DiskNearlyFull {
            dir: "/rec".into(),
            free_bytes: 10,
            reserve_bytes: 20,
            file: Some("/rec/session-004.mcap".into()),
        };
        let text = stop.to_string();
        for part in ["/rec has 10 bytes free", "reserve of 20 bytes", "session-004.mcap finished whole", "nearly full"] {
            assert!(text.contains(part), "{text}");
        }
    }

    #[test]
    fn a_parts_session_toml_names_its_session_part_and_previous() {
        let first: toml::Table = toml::from_str(&session_toml("session-003.mcap", 0, None)).unwrap();
        assert_eq!(first["session"].as_str(), Some("session-003.mcap"));
        assert_eq!(first["part"].as_integer(), Some(0));
        assert!(!first.contains_key("previous"));
        let third: toml::Table = toml::from_str(&session_toml("session-003.mcap", 2, Some("session-004.mcap"))).unwrap();
        assert_eq!(third["part"].as_integer(), Some(2));
        assert_eq!(third["previous"].as_str(), Some("session-004.mcap"));
    }
}
