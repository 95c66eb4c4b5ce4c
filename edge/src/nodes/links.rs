//! The links node: poses and frames off the edge. Every US frame is held in shared memory until
//! the fuser's pose for it arrives, then goes out over OpenIGTLink as PLUS streams tracked frames
//! (`ImageToReference` TRANSFORM and the IMAGE placed by it; `ProbeToReference` at every fused
//! pose; STATUS when tracking turns invalid or valid again; a `TrackingState` STRING after every
//! frame's pose, for the bedside view), and the pose (valid or not) over the
//! serial link when one is configured. With the refinement in the graph the poses are the refine
//! node's, a fixed lag later, frames it could not refine passed through with the camera pose.
//! Holder events from the serial link (the record button) are published on
//! `sonotrack/holder_event` for the recorder. Under `run`, every node restart the supervisor
//! records is told to both sides: a STATUS from device "Graph" (subcode: the node's restarts so
//! far) and a node-restarted message on the serial link.

use std::collections::{HashMap, VecDeque};
use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use serde::Serialize;
use sonotrack_shared::calibration::Calibration;
use sonotrack_shared::igtl;
use sonotrack_shared::wire::{EventKind, ImagePose, Message, NodeRestarted};
use sonotrack_shared::Nanos;

use super::{NodeError, Stop, IDLE_WAKE};
use crate::bus::{
    monotonic_ns, node, pose_from_parts, BusQos, FrameSubscriber, HeldFrame, HolderEventSample, ImagePoseSample, ProbePoseSample,
    SamplePublisher, SampleSubscriber, Stream, StreamStats, Wakeup, FLAG_END_OF_STREAM, HOLDER_EVENT_RECORD_BUTTON, HOLDER_EVENT_SERVICE,
    IMAGE_POSE_SERVICE, PROBE_POSE_SERVICE, REFINED_IMAGE_POSE_SERVICE,
};
use crate::supervisor::GraphStatus;
use crate::transport::igtl::{IgtlServer, IgtlStats};
use crate::transport::serial::{open_port, SerialLink};

/// Where the links go.
#[derive(Clone, Debug)]
pub struct LinksConfig {
    pub igtl: Option<SocketAddr>,
    /// Wait for this many OpenIGTLink clients before taking frames (a replay waits with it).
    pub igtl_wait_clients: usize,
    pub serial: Option<(PathBuf, u32)>,
    /// Send the refine node's poses (`sonotrack/refined_image_pose`) instead of the fuser's.
    pub refined: bool,
    /// The supervisor's graph status file, whose node restarts are reported.
    pub graph_status: Option<PathBuf>,
}

/// How often the graph status file is looked at: a restart is news for a person, not a loop.
const GRAPH_STATUS_PERIOD: Duration = Duration::from_millis(250);

/// OpenIGTLink STATUS code for a node restart: 2, "unknown error" (the protocol has no code
/// for a part that failed and was brought back).
const STATUS_NODE_RESTARTED: u16 = 2;

/// What the links sent.
#[derive(Clone, Debug, Default, Serialize)]
pub struct LinksReport {
    pub igtl_addr: Option<String>,
    pub igtl_clients: u64,
    pub igtl_messages_queued: u64,
    pub igtl_messages_skipped: u64,
    pub igtl_clients_dropped: u64,
    pub images_sent: u64,
    /// IMAGE message bytes serialised from shared memory (once, whatever the number of clients).
    pub bytes_serialised: u64,
    /// US frames whose pose did not come while the frame could be held (or came invalid).
    pub images_without_pose: u64,
    /// US frames an IMAGE cannot carry (a side over 65535 pixels) or whose rows the sample does
    /// not hold.
    pub images_unsendable: u64,
    pub serial_poses_sent: u64,
    /// Poses not sent because a write to the holder timed out (it was not reading).
    pub serial_write_timeouts: u64,
    pub serial_damaged_frames: u64,
    pub holder_events: u64,
    /// Node restarts read from the graph's status and told over the links that are up: broadcast
    /// to the OpenIGTLink clients connected then, and sent on the serial link (one whose write
    /// timed out is counted in `serial_write_timeouts` too). A restarted links node tells the
    /// earlier restarts again.
    pub node_restarts_reported: u64,
    pub us_missed: u64,
}

/// A frame's pixels with its rows packed, as an IMAGE carries them: the sample itself when it
/// has no padding, else a copy; `None` when an IMAGE cannot carry the frame (a side over
/// 65535) or the sample is shorter than its rows.
fn packed_rows(pixels: &[u8], width: u32, height: u32, stride: u32) -> Option<std::borrow::Cow<'_, [u8]>> {
    if width > u16::MAX as u32 || height > u16::MAX as u32 {
        return None;
    }
    let view = sonotrack_shared::image::GrayView::new(width, height, stride, pixels).ok()?;
    let (w, h) = (width as usize, height as usize);
    if stride == width {
        return Some(std::borrow::Cow::Borrowed(&pixels[..w * h]));
    }
    Some(std::borrow::Cow::Owned((0..height).flat_map(|y| view.row(y)).copied().collect()))
}

/// The name under which the written time of a frame travels in an IMAGE's metadata: a client
/// measures the edge's latency from it (both on the edge's CLOCK_MONOTONIC).
pub const WRITTEN_NS_KEY: &str = "sonotrack_written_ns";

/// The device name of the STRING each US frame's pose is followed by: the tracking as the
/// operator's view shows it (a JSON object, see [`tracking_state`]).
pub const TRACKING_STATE_DEVICE: &str = "TrackingState";

/// What a `TrackingState` says of one US frame (see [`TrackingState::text`]).
#[derive(Clone, Debug, PartialEq)]
pub struct TrackingState<'a> {
    /// Whether the frame has a pose, and why not.
    pub valid: bool,
    pub reason: Option<&'a str>,
    /// The tags each camera gave the last probe pose, and its 1-sigma translation uncertainty.
    pub tags: Option<[u32; 2]>,
    pub sigma_mm: Option<f64>,
    /// US frames so far: received, dropped (missed on the bus or by the device), without a pose.
    pub us_received: u64,
    pub us_dropped: u64,
    pub images_without_pose: u64,
}

impl TrackingState<'_> {
    /// `{"valid", "reason", "tags": [left, right], "sigma_mm", "us_received", "us_dropped",
    /// "images_without_pose"}`; unknown values null.
    pub fn text(&self) -> String {
        serde_json::json!({
            "valid": self.valid,
            "reason": self.reason.filter(|_| !self.valid),
            "tags": self.tags,
            "sigma_mm": self.sigma_mm.filter(|s| s.is_finite()),
            "us_received": self.us_received,
            "us_dropped": self.us_dropped,
            "images_without_pose": self.images_without_pose,
        })
        .to_string()
    }
}

fn tracking_state(pose: &ImagePoseSample, probe: Option<&ProbePoseSample>, us: &StreamStats, without_pose: u64) -> String {
    TrackingState {
        valid: pose.pose().is_some(),
        reason: Some(pose.invalid_reason()),
        tags: probe.map(|p| p.tags_used),
        sigma_mm: probe.map(|p| p.translation_sigma_mm),
        us_received: us.received,
        us_dropped: us.missed + us.device_dropped,
        images_without_pose: without_pose,
    }
    .text()
}

pub fn run(cal: &Calibration, config: &LinksConfig, qos: &BusQos, stop: &Stop) -> Result<LinksReport, NodeError> {
    let node = node("sonotrack-links")?;
    let events_out = SamplePublisher::<HolderEventSample>::create(&node, HOLDER_EVENT_SERVICE, qos)?;
    let pose_service = if config.refined { REFINED_IMAGE_POSE_SERVICE } else { IMAGE_POSE_SERVICE };
    let image_poses = SampleSubscriber::<ImagePoseSample>::create(&node, pose_service, qos)?;
    let probe_poses = SampleSubscriber::<ProbePoseSample>::create(&node, PROBE_POSE_SERVICE, qos)?;
    let server = match config.igtl {
        Some(addr) => Some(IgtlServer::bind(addr).map_err(|e| NodeError::Setup(e.to_string()))?),
        None => None,
    };
    if let Some(s) = &server {
        eprintln!("OpenIGTLink on {}", s.local_addr());
        while s.clients() < config.igtl_wait_clients && !stop.requested() {
            std::thread::sleep(Duration::from_millis(10));
        }
    }
    let mut us = FrameSubscriber::create(&node, Stream::Us, qos)?;
    let wake = Wakeup::new(&node, &[pose_service, PROBE_POSE_SERVICE, Stream::Us.service_name()], qos)?;
    let mut serial = match &config.serial {
        Some((path, baud)) => Some(SerialLink::new(
            open_port(path, *baud, Duration::from_millis(1)).map_err(|e| NodeError::Setup(e.to_string()))?,
            path.display().to_string(),
        )),
        None => None,
    };
    let mut report = LinksReport { igtl_addr: server.as_ref().map(|s| s.local_addr().to_string()), ..Default::default() };
    tracing::info!(igtl = ?report.igtl_addr, serial = ?config.serial, "links listening");
    let spacing = cal.ultrasound.pixel_spacing_mm;
    let mut held: VecDeque<HeldFrame> = VecDeque::new();
    let mut poses: HashMap<Nanos, ImagePoseSample> = HashMap::new();
    let mut message_id = 0u32;
    let mut next_id = || {
        message_id = message_id.wrapping_add(1);
        message_id
    };
    let mut was_valid: Option<bool> = None;
    let mut last_probe: Option<ProbePoseSample> = None;
    let mut poses_ended = false;
    let mut us_ended_at: Option<Instant> = None;
    let mut restarts_seen = std::collections::BTreeMap::new();
    let mut status_looked_at: Option<Instant> = None;
    let mut status_unreadable = false;
    while !stop.requested() {
        let mut idle = true;
        if let Some(path) = config.graph_status.as_deref().filter(|_| status_looked_at.is_none_or(|t| t.elapsed() >= GRAPH_STATUS_PERIOD)) {
            status_looked_at = Some(Instant::now());
            match GraphStatus::read(path) {
                Ok(status) => {
                    status_unreadable = false;
                    for (name, n, death) in status.new_restarts(&mut restarts_seen) {
                        let text = format!("{name} died ({death}) and was restarted ({n} restart{} so far)", if n == 1 { "" } else { "s" });
                        tracing::warn!("{text}");
                        if let Some(s) = &server {
                            s.broadcast(igtl::status_with_subcode(
                                "Graph",
                                monotonic_ns(),
                                next_id(),
                                STATUS_NODE_RESTARTED,
                                n as i64,
                                "NodeRestarted",
                                &text,
                            ));
                        }
                        if let Some(link) = &mut serial {
                            match link.send(&Message::NodeRestarted(NodeRestarted::new(&name, n))) {
                                Ok(()) => {}
                                Err(e) if e.is_write_timeout() => report.serial_write_timeouts += 1,
                                Err(e) => return Err(NodeError::Setup(e.to_string())),
                            }
                        }
                        report.node_restarts_reported += 1;
                    }
                }
                Err(e) if !status_unreadable => {
                    tracing::warn!("{e}; node restarts are not reported until it can be read");
                    status_unreadable = true;
                }
                Err(_) => {}
            }
        }
        while let Some(p) = probe_poses.receive()? {
            idle = false;
            let pose =
                if p.flags & FLAG_END_OF_STREAM == 0 && p.valid == 1 { pose_from_parts(&p.translation_mm, &p.rotation_xyzw) } else { None };
            if let (Some(s), Some(pose)) = (&server, pose) {
                s.broadcast(igtl::transform("ProbeToReference", p.t_ns, next_id(), &pose));
            }
            if p.flags & FLAG_END_OF_STREAM == 0 {
                last_probe = Some(p);
            }
        }
        while let Some(p) = image_poses.receive()? {
            idle = false;
            if p.flags & FLAG_END_OF_STREAM != 0 {
                poses_ended = true;
                continue;
            }
            let pose = p.pose();
            let valid = pose.is_some();
            if was_valid != Some(valid) {
                if let Some(s) = &server {
                    let (code, name) = if valid { (1, "OK") } else { (13, "TrackingInvalid") };
                    let text = if valid { "tracking" } else { p.invalid_reason() };
                    s.broadcast(igtl::status("Tracking", p.capture_ns, next_id(), code, name, text));
                }
                was_valid = Some(valid);
            }
            if let Some(s) = &server {
                let state = tracking_state(&p, last_probe.as_ref(), &us.stats, report.images_without_pose);
                s.broadcast(igtl::string(TRACKING_STATE_DEVICE, p.capture_ns, next_id(), &state));
            }
            if let Some(link) = &mut serial {
                match link.send_pose(&ImagePose::new(p.device_sequence as u32, p.capture_ns, pose.as_ref())) {
                    Ok(()) => report.serial_poses_sent += 1,
                    // The holder not reading for a while costs the poses that did not fit (the
                    // next frame's delimiter resynchronises it), not the node.
                    Err(e) if e.is_write_timeout() => {
                        if report.serial_write_timeouts == 0 {
                            tracing::warn!("{e}; poses are dropped (and counted) while the holder does not read");
                        }
                        report.serial_write_timeouts += 1;
                    }
                    Err(e) => return Err(NodeError::Setup(e.to_string())),
                }
            }
            poses.insert(p.capture_ns, p);
        }
        loop {
            // A frame whose pose is this late gives its place to the next.
            if held.len() >= qos.borrowed(Stream::Us) {
                held.pop_front();
                report.images_without_pose += 1;
            }
            let Some(frame) = us.receive_held()? else { break };
            idle = false;
            if !frame.is_end_of_stream() {
                held.push_back(frame);
            }
        }
        // Frames whose pose is in go out, in order.
        while let Some(frame) = held.front() {
            let h = *frame.header();
            let Some(p) = poses.remove(&h.capture_ns) else { break };
            if let Some(pose) = p.pose() {
                let pixels = packed_rows(frame.pixels(), h.width, h.height, h.stride);
                if let (Some(s), Some(pixels)) = (&server, &pixels) {
                    let image = igtl::ImageFrame { width: h.width as u16, height: h.height as u16, pixels, spacing_mm: spacing };
                    let written = h.written_ns.to_string();
                    s.broadcast(igtl::transform("ImageToReference", h.capture_ns, next_id(), &pose));
                    // The frame's one copy: serialised from shared memory into the message all clients share.
                    let message =
                        igtl::image_with_metadata("Image_Reference", h.capture_ns, next_id(), &image, &pose, &[(WRITTEN_NS_KEY, &written)]);
                    report.bytes_serialised += message.len() as u64;
                    s.broadcast(message);
                    report.images_sent += 1;
                } else if server.is_some() {
                    report.images_unsendable += 1;
                }
            } else {
                report.images_without_pose += 1;
            }
            held.pop_front();
        }
        // Poses of frames already gone are not kept.
        if let Some(oldest) = held.front().map(|f| f.header().capture_ns) {
            poses.retain(|t, _| *t >= oldest);
        } else if poses.len() > 64 {
            poses.clear();
        }
        if let Some(link) = &mut serial {
            for e in link.events().map_err(|e| NodeError::Setup(e.to_string()))? {
                let EventKind::RecordButton = e.kind;
                events_out.publish(&HolderEventSample { sequence: e.sequence, kind: HOLDER_EVENT_RECORD_BUTTON })?;
                report.holder_events += 1;
            }
        }
        if us.stats.ended {
            let since = *us_ended_at.get_or_insert_with(Instant::now);
            if poses_ended || since.elapsed() > Duration::from_secs(2) {
                break;
            }
        }
        if idle {
            wake.wait(IDLE_WAKE)?;
        }
    }
    report.images_without_pose += held.len() as u64;
    report.us_missed = us.stats.missed;
    if let Some(s) = &server {
        s.flush(Duration::from_secs(2));
        let IgtlStats { clients_accepted, clients_dropped, messages_skipped, messages_queued } = s.stats();
        (report.igtl_clients, report.igtl_clients_dropped, report.igtl_messages_skipped, report.igtl_messages_queued) =
            (clients_accepted, clients_dropped, messages_skipped, messages_queued);
    }
    if let Some(link) = &serial {
        report.serial_damaged_frames = link.stats().damaged() as u64;
    }
    Ok(report)
}
