//! The edge's shared-memory bus on iceoryx2: one publish-subscribe service per frame stream
//! (`sonotrack/cam_left`, `sonotrack/cam_right`, `sonotrack/us`), each frame a `[u8]` payload
//! with a `#[repr(C)]` [`FrameHeader`] as its user header. A frame is written once into shared
//! memory by its source and read in place by every consumer.
//!
//! Quality of service is chosen per stream, not left to defaults: a subscriber's buffer holds a
//! few frames; when a consumer is slower than the source the oldest frame is overwritten (safe
//! overflow), so capture never waits for anyone, and the consumer sees the gap in
//! [`FrameHeader::bus_sequence`] and counts it. Gaps in the device's own sequence are frames the
//! device dropped, counted apart.

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

/// Pixel formats a frame can carry (V4L2 fourcc codes).
pub const FORMAT_GREY: u32 = u32::from_le_bytes(*b"GREY");

/// Set on the last frame a source will send (replay reached the end of the recording).
pub const FLAG_END_OF_STREAM: u32 = 1;

/// What travels with every frame.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend)]
#[type_name("sonotrack::FrameHeader")]
pub struct FrameHeader {
    /// The device's frame counter: a gap is a frame the device dropped.
    pub device_sequence: u64,
    /// Counts every frame the source published: a gap is a frame this subscriber missed.
    pub bus_sequence: u64,
    /// Capture time, edge CLOCK_MONOTONIC ns (device stamp minus the calibrated latency).
    pub capture_ns: i64,
    /// The device's raw stamp.
    pub device_ns: i64,
    pub width: u32,
    pub height: u32,
    /// Bytes per row.
    pub stride: u32,
    pub pixel_format: u32,
    pub flags: u32,
    /// Payload bytes used.
    pub size: u32,
}

/// A frame stream of the edge.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stream {
    CamLeft,
    CamRight,
    Us,
}

impl Stream {
    pub const ALL: [Stream; 3] = [Stream::CamLeft, Stream::CamRight, Stream::Us];

    pub fn service_name(self) -> &'static str {
        match self {
            Stream::CamLeft => "sonotrack/cam_left",
            Stream::CamRight => "sonotrack/cam_right",
            Stream::Us => "sonotrack/us",
        }
    }

    /// The largest frame the stream carries: 640x480 grey cameras, a B-mode frame cropped from
    /// at most 1920x1080.
    pub fn max_frame_bytes(self) -> usize {
        match self {
            Stream::CamLeft | Stream::CamRight => 640 * 480,
            Stream::Us => 1920 * 1080,
        }
    }
}

/// The services' sizes.
#[derive(Clone, Copy, Debug)]
pub struct BusQos {
    /// Frames a subscriber may fall behind by before the oldest is overwritten.
    pub subscriber_buffer: usize,
    /// Frames a subscriber may hold in place at once.
    pub subscriber_borrowed: usize,
    pub max_subscribers: usize,
}

impl Default for BusQos {
    fn default() -> Self {
        // Trackers, recorder, links: up to 8 readers, each at most 4 frames (133 ms) behind.
        BusQos { subscriber_buffer: 4, subscriber_borrowed: 2, max_subscribers: 8 }
    }
}

impl BusQos {
    /// Upper bound of one stream's shared-memory data segment: every frame slot a publisher may
    /// need at once (each subscriber's buffer and borrowed frames, plus the one being written).
    pub fn footprint_bytes(&self, stream: Stream) -> usize {
        stream.max_frame_bytes() * (self.max_subscribers * (self.subscriber_buffer + self.subscriber_borrowed) + 2)
    }
}

/// A bus operation that failed, naming the service.
#[derive(Debug, thiserror::Error)]
pub enum BusError {
    #[error("iceoryx2 service {service}: {what}")]
    Service { service: &'static str, what: String },
    #[error("iceoryx2 service {service}: a {len}-byte frame exceeds the service's {max} bytes")]
    TooLarge { service: &'static str, len: usize, max: usize },
}

fn err(stream: Stream, e: impl std::fmt::Debug) -> BusError {
    BusError::Service { service: stream.service_name(), what: format!("{e:?}") }
}

type FrameService = iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, [u8], FrameHeader>;

fn open_service(node: &Node<ipc::Service>, stream: Stream, qos: &BusQos) -> Result<FrameService, BusError> {
    let name: ServiceName = stream.service_name().try_into().map_err(|e| err(stream, e))?;
    node.service_builder(&name)
        .publish_subscribe::<[u8]>()
        .user_header::<FrameHeader>()
        .enable_safe_overflow(true)
        .subscriber_max_buffer_size(qos.subscriber_buffer)
        .subscriber_max_borrowed_samples(qos.subscriber_borrowed)
        .history_size(0)
        .max_subscribers(qos.max_subscribers)
        .max_publishers(1)
        .open_or_create()
        .map_err(|e| err(stream, e))
}

/// The one source of a stream.
pub struct FramePublisher {
    stream: Stream,
    publisher: Publisher<ipc::Service, [u8], FrameHeader>,
    next: u64,
    service: FrameService,
}

impl FramePublisher {
    pub fn create(node: &Node<ipc::Service>, stream: Stream, qos: &BusQos) -> Result<Self, BusError> {
        let service = open_service(node, stream, qos)?;
        let publisher = service
            .publisher_builder()
            .initial_max_slice_len(stream.max_frame_bytes())
            .max_loaned_samples(2)
            .create()
            .map_err(|e| err(stream, e))?;
        Ok(FramePublisher { stream, publisher, next: 0, service })
    }

    /// Subscribers connected to the stream now.
    pub fn subscribers(&self) -> usize {
        self.service.dynamic_config().number_of_subscribers()
    }

    /// Publishes one frame: `write` fills the shared-memory sample in place (a decoder writes
    /// its output straight into it); the header's `bus_sequence` and `size` are set here.
    pub fn publish_with(&mut self, mut header: FrameHeader, len: usize, write: impl FnOnce(&mut [u8])) -> Result<(), BusError> {
        if len > self.stream.max_frame_bytes() {
            return Err(BusError::TooLarge { service: self.stream.service_name(), len, max: self.stream.max_frame_bytes() });
        }
        let sample = self.publisher.loan_slice(len).map_err(|e| err(self.stream, e))?;
        let mut sample = sample;
        write(sample.payload_mut());
        header.bus_sequence = self.next;
        header.size = len as u32;
        *sample.user_header_mut() = header;
        sample.send().map_err(|e| err(self.stream, e))?;
        self.next += 1;
        Ok(())
    }

    /// Publishes a frame that is already in memory (one copy, into the sample).
    pub fn publish(&mut self, header: FrameHeader, bytes: &[u8]) -> Result<(), BusError> {
        self.publish_with(header, bytes.len(), |out| out.copy_from_slice(bytes))
    }
}

/// What a subscriber has seen.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StreamStats {
    pub received: u64,
    /// Frames published that this subscriber never saw (it was too slow: overwritten).
    pub missed: u64,
    /// Frames the device itself dropped (gaps in its sequence).
    pub device_dropped: u64,
    pub ended: bool,
}

/// One consumer of a stream.
pub struct FrameSubscriber {
    stream: Stream,
    subscriber: Subscriber<ipc::Service, [u8], FrameHeader>,
    last: Option<FrameHeader>,
    pub stats: StreamStats,
    _service: FrameService,
}

impl FrameSubscriber {
    pub fn create(node: &Node<ipc::Service>, stream: Stream, qos: &BusQos) -> Result<Self, BusError> {
        let service = open_service(node, stream, qos)?;
        let subscriber = service.subscriber_builder().create().map_err(|e| err(stream, e))?;
        Ok(FrameSubscriber { stream, subscriber, last: None, stats: StreamStats::default(), _service: service })
    }

    pub fn stream(&self) -> Stream {
        self.stream
    }

    /// The next frame, read in place by `read` (no copy out of shared memory); `None` when no
    /// frame is waiting.
    pub fn receive<R>(&mut self, read: impl FnOnce(&FrameHeader, &[u8]) -> R) -> Result<Option<R>, BusError> {
        let Some(sample) = self.subscriber.receive().map_err(|e| err(self.stream, e))? else { return Ok(None) };
        let h = *sample.user_header();
        if let Some(last) = self.last {
            self.stats.missed += h.bus_sequence.saturating_sub(last.bus_sequence + 1);
            if h.flags & FLAG_END_OF_STREAM == 0 {
                self.stats.device_dropped += h.device_sequence.saturating_sub(last.device_sequence + 1);
            }
        } else {
            self.stats.missed += h.bus_sequence;
        }
        if h.flags & FLAG_END_OF_STREAM != 0 {
            self.stats.ended = true;
        } else {
            self.stats.received += 1;
            self.last = Some(h);
        }
        let payload = sample.payload();
        Ok(Some(read(&h, &payload[..(h.size as usize).min(payload.len())])))
    }
}

/// This process's iceoryx2 node, named for what it does.
pub fn node(name: &str) -> Result<Node<ipc::Service>, BusError> {
    // iceoryx2's own notices (no config file: its defaults are ours) are not the user's concern.
    set_log_level(LogLevel::Error);
    let node_name: NodeName = name.try_into().map_err(|e| BusError::Service { service: "node", what: format!("{name}: {e:?}") })?;
    NodeBuilder::new()
        .name(&node_name)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| BusError::Service { service: "node", what: format!("{name}: {e:?}") })
}

/// Removes the resources of nodes that died without cleaning up (a killed process): run at start.
pub fn clean_up_dead_nodes() -> usize {
    set_log_level(LogLevel::Error);
    let mut cleaned = 0;
    let config = iceoryx2::config::Config::global_config();
    let _ = Node::<ipc::Service>::list(config, |state| {
        if let NodeState::Dead(dead) = state {
            if dead.try_remove_stale_resources().is_ok() {
                cleaned += 1;
            }
        }
        CallbackProgression::Continue
    });
    cleaned
}

/// A tracker node's view of the board, one per camera frame (`sonotrack/view_pose/left|right`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("sonotrack::ViewPoseSample")]
pub struct ViewPoseSample {
    pub device_sequence: u64,
    /// The frame's start of exposure and its middle instant (mid-exposure of its middle row), ns.
    pub capture_ns: i64,
    pub t_ns: i64,
    /// 1 when the view gave a pose, 0 otherwise; FLAG_END_OF_STREAM in `flags` ends the stream.
    pub valid: u32,
    pub flags: u32,
    pub tags_used: u32,
    pub reprojection_rms_px: f64,
    /// `T_board_probe` from this view: translation mm, rotation quaternion x y z w.
    pub translation_mm: [f64; 3],
    pub rotation_xyzw: [f64; 4],
}

/// The pose service of a camera's tracker.
pub fn view_pose_service_name(camera: usize) -> &'static str {
    ["sonotrack/view_pose/left", "sonotrack/view_pose/right"][camera]
}

/// Publishes a tracker's view poses.
pub struct ViewPosePublisher {
    publisher: Publisher<ipc::Service, ViewPoseSample, ()>,
    _service: iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, ViewPoseSample, ()>,
}

impl ViewPosePublisher {
    pub fn create(node: &Node<ipc::Service>, camera: usize, qos: &BusQos) -> Result<Self, BusError> {
        let service_name = view_pose_service_name(camera);
        let e = |x: &dyn std::fmt::Debug| BusError::Service { service: service_name, what: format!("{x:?}") };
        let name: ServiceName = service_name.try_into().map_err(|x| e(&x))?;
        let service = node
            .service_builder(&name)
            .publish_subscribe::<ViewPoseSample>()
            .enable_safe_overflow(true)
            .subscriber_max_buffer_size(qos.subscriber_buffer * 4)
            .max_subscribers(qos.max_subscribers)
            .max_publishers(1)
            .open_or_create()
            .map_err(|x| e(&x))?;
        let publisher = service.publisher_builder().create().map_err(|x| e(&x))?;
        Ok(ViewPosePublisher { publisher, _service: service })
    }

    pub fn publish(&self, sample: ViewPoseSample) -> Result<(), BusError> {
        self.publisher.send_copy(sample).map(|_| ()).map_err(|x| BusError::Service { service: "view_pose", what: format!("{x:?}") })
    }
}
