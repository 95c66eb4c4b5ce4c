//! The recorder node: everything on the bus into a session file in the layout of DESIGN.md. The
//! cameras' MJPEG goes in as the cameras sent it (`CompressedImage`, never re-encoded), the US
//! frames as mono8 `Image`, with each camera's `CameraInfo`, the calibration attached and the
//! poses the trackers and the fuser published. Log times are the edge's arrival times (in a
//! replay, the recording's own).
//!
//! Crash-safe: a chunk is closed at least once a second (of wall time here, and of log time by
//! the writer), so after a SIGKILL the file reads up to its last
//! second. A write that fails (disk full, a path that cannot be written) stops the node with an
//! error naming the file: a recording is never lost quietly. The holder's record button (through
//! the links node) closes the file and the next press starts a new one.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use serde::Serialize;
use sonotrack_shared::calibration::Calibration;
use sonotrack_shared::session::msgs::{
    CameraInfo, CompressedImage, Header, Image, PoseStamped, PoseWithCovarianceStamped, TfMessage, TrackingQuality, TransformStamped,
};
use sonotrack_shared::session::{topics, SessionWriter, CALIBRATION_ATTACHMENT};
use sonotrack_shared::Nanos;
use sonotrack_vision::track::TrackingConfig;

use super::{NodeError, Stop, IDLE_WAKE};
use crate::bus::{
    monotonic_ns, node, pose_from_parts, view_pose_service_name, BusQos, FrameSubscriber, HolderEventSample, ImagePoseSample,
    ProbePoseSample, SampleSubscriber, Stream, ViewPoseSample, Wakeup, FLAG_END_OF_STREAM, HOLDER_EVENT_SERVICE, IMAGE_POSE_SERVICE,
    PROBE_POSE_SERVICE,
};

/// What the recorder wrote.
#[derive(Clone, Debug, Default, Serialize)]
pub struct RecorderReport {
    pub files: Vec<String>,
    /// Frames written per stream (left, right, US).
    pub frames: [u64; 3],
    /// Frames published that the recorder never saw (it fell behind), per stream.
    pub missed: [u64; 3],
    pub poses: u64,
    /// Frame bytes serialised into the file (from shared memory, no copy before it).
    pub bytes_serialised: u64,
    /// Chunks closed by the once-a-second rule.
    pub chunks_closed: u64,
}

/// The first `session-NNN.mcap` in `dir` that does not exist yet.
pub fn next_file(dir: &Path) -> PathBuf {
    (0..).map(|k| dir.join(format!("session-{k:03}.mcap"))).find(|p| !p.exists()).expect("a free name")
}

struct Open {
    writer: SessionWriter<std::io::BufWriter<std::fs::File>>,
    file: String,
    /// When the oldest message not yet in a closed chunk was written.
    dirty_since: Option<Instant>,
}

pub fn run(cal: &Calibration, dir: &Path, qos: &BusQos, stop: &Stop) -> Result<RecorderReport, NodeError> {
    std::fs::create_dir_all(dir).map_err(|e| NodeError::Setup(format!("{}: cannot create the recording folder: {e}", dir.display())))?;
    let cfg = TrackingConfig::from_calibration(cal, 30.0);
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
    tracing::info!(dir = %dir.display(), "recorder listening");
    let mut report = RecorderReport::default();
    // Arrival (log) time minus written time of the newest frame: log times for the poses, which
    // have no arrival of their own, on the recording's clock.
    let mut clock_offset: Option<Nanos> = None;
    let now_log = |offset: Option<Nanos>| monotonic_ns() + offset.unwrap_or(0);

    let open = |report: &mut RecorderReport| -> Result<Open, NodeError> {
        let path = next_file(dir);
        let file = path.display().to_string();
        let mut writer = SessionWriter::create(&path)?;
        let t = monotonic_ns();
        writer.attach(CALIBRATION_ATTACHMENT, "application/toml", calibration_text.as_bytes(), t)?;
        report.files.push(file.clone());
        tracing::info!(%file, "recording");
        Ok(Open { writer, file, dirty_since: None })
    };
    let mut out = Some(open(&mut report)?);
    let mut wrote_tf = false;
    let mut poses_ended = false;
    let mut frames_ended_at: Option<Instant> = None;
    let fail = |file: &str, e: sonotrack_shared::session::SessionError| NodeError::Setup(format!("recording stopped: {file}: {e}"));

    while !stop.requested() {
        let mut idle = true;
        while let Some(e) = events.receive()? {
            idle = false;
            tracing::info!(sequence = e.sequence, "record button");
            match out.take() {
                Some(o) => {
                    o.writer.finish().map_err(|e| fail(&o.file, e))?;
                    wrote_tf = false;
                }
                None => out = Some(open(&mut report)?),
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
                let Some(o) = out.as_mut() else { continue };
                if !wrote_tf {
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
                    o.writer.write(topics::TF_STATIC, &tf, h.arrival_ns, h.arrival_ns, None).map_err(|e| fail(&o.file, e))?;
                    wrote_tf = true;
                }
                let seq = Some(h.device_sequence as u32);
                // Serialised straight from shared memory: the one copy is the file's own.
                let written = if k < 2 {
                    let (frame_id, topic, info_topic) = [
                        ("cam_left", topics::CAM_LEFT_COMPRESSED, topics::CAM_LEFT_INFO),
                        ("cam_right", topics::CAM_RIGHT_COMPRESSED, topics::CAM_RIGHT_INFO),
                    ][k];
                    let data = CompressedImage::encode_borrowed(&Header::new(h.capture_ns, frame_id), "jpeg", held.pixels());
                    report.bytes_serialised += data.len() as u64;
                    let info = CameraInfo::from_calibration(&cal.cameras[["left", "right"][k]], frame_id, h.capture_ns);
                    o.writer
                        .write_encoded::<CompressedImage>(topic, &data, h.arrival_ns, h.device_ns, seq)
                        .and_then(|_| o.writer.write(info_topic, &info, h.arrival_ns, h.device_ns, seq))
                } else {
                    let data =
                        Image::encode_mono8(&Header::new(h.capture_ns, "us_image"), h.width, h.height, held.pixels(), h.stride as usize);
                    report.bytes_serialised += data.len() as u64;
                    o.writer.write_encoded::<Image>(topics::US_IMAGE, &data, h.arrival_ns, h.device_ns, seq)
                };
                written.map_err(|e| fail(&o.file, e))?;
                report.frames[k] += 1;
            }
        }
        let log = now_log(clock_offset);
        for (k, sub) in views.iter().enumerate() {
            while let Some(v) = sub.receive()? {
                idle = false;
                let (Some(o), true) = (out.as_mut(), v.flags & FLAG_END_OF_STREAM == 0) else { continue };
                let topic = [topics::VIEW_POSE_LEFT, topics::VIEW_POSE_RIGHT][k];
                let mut tags = [0u16; 2];
                tags[k] = v.tags_used as u16;
                let pose = if v.valid == 1 { pose_from_parts(&v.translation_mm, &v.rotation_xyzw) } else { None };
                if let Some(pose) = pose {
                    let m = PoseWithCovarianceStamped { header: Header::new(v.t_ns, "board"), pose, covariance: v.covariance };
                    o.writer.write(topic, &m, log, log, None).map_err(|e| fail(&o.file, e))?;
                }
                let q = quality(v.t_ns, ["left", "right"][k], pose.is_some(), if pose.is_some() { "" } else { "no view pose" }, tags);
                o.writer.write(topics::TRACKING_QUALITY, &q, log, log, None).map_err(|e| fail(&o.file, e))?;
                report.poses += 1;
            }
        }
        while let Some(p) = probe.receive()? {
            idle = false;
            let (Some(o), true) = (out.as_mut(), p.flags & FLAG_END_OF_STREAM == 0) else { continue };
            let pose = if p.valid == 1 { pose_from_parts(&p.translation_mm, &p.rotation_xyzw) } else { None };
            if let Some(pose) = pose {
                let m = PoseWithCovarianceStamped { header: Header::new(p.t_ns, "board"), pose, covariance: p.covariance };
                o.writer.write(topics::PROBE_POSE, &m, log, log, None).map_err(|e| fail(&o.file, e))?;
            }
            let tags = [p.tags_used[0] as u16, p.tags_used[1] as u16];
            let q = quality(p.t_ns, "dual", pose.is_some(), if pose.is_some() { "" } else { "no fused pose" }, tags);
            o.writer.write(topics::TRACKING_QUALITY, &q, log, log, None).map_err(|e| fail(&o.file, e))?;
            report.poses += 1;
        }
        while let Some(p) = image.receive()? {
            idle = false;
            if p.flags & FLAG_END_OF_STREAM != 0 {
                poses_ended = true;
                continue;
            }
            let Some(o) = out.as_mut() else { continue };
            let pose = p.pose();
            if let Some(pose) = pose {
                let origin = PoseStamped { header: Header::new(p.capture_ns, "board"), pose };
                let centre = PoseStamped { header: Header::new(p.capture_ns, "board"), pose: pose * cfg.centre_offset() };
                o.writer.write(topics::IMAGE_POSE, &origin, log, log, None).map_err(|e| fail(&o.file, e))?;
                o.writer.write(topics::IMAGE_CENTRE_POSE, &centre, log, log, None).map_err(|e| fail(&o.file, e))?;
            }
            let q = quality(p.capture_ns, "image", pose.is_some(), p.invalid_reason(), [0, 0]);
            o.writer.write(topics::TRACKING_QUALITY, &q, log, log, None).map_err(|e| fail(&o.file, e))?;
            report.poses += 1;
        }
        if let Some(o) = out.as_mut() {
            if !idle && o.dirty_since.is_none() {
                o.dirty_since = Some(Instant::now());
            }
            // At least once a second of wall time, whatever the log times say.
            if o.dirty_since.is_some_and(|t| t.elapsed() >= Duration::from_secs(1)) {
                o.writer.close_chunk().map_err(|e| fail(&o.file, e))?;
                o.dirty_since = None;
                report.chunks_closed += 1;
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
    if let Some(o) = out.take() {
        o.writer.finish().map_err(|e| fail(&o.file, e))?;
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
