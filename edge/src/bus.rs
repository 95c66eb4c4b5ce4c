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
//!
//! Every service has an event service of the same name: a publisher notifies it after each
//! send, and a node waits on all its inputs at once in a [`Wakeup`] (an iceoryx2 WaitSet), so an
//! idle node sleeps in the kernel instead of polling.
//!
//! Beside the frames: each camera's MJPEG as the camera sent it (`sonotrack/cam_left/mjpeg`, for
//! the recorder, which passes it through), and fixed-size pose samples (`sonotrack/view_pose/..`,
//! `sonotrack/probe_pose`, `sonotrack/image_pose`) through [`SamplePublisher`] and
//! [`SampleSubscriber`].
//!
//! Nodes start together and open (or create) the same services at once. They do it one at a
//! time, under a file lock: then a service found still "in creation" is one whose creator died
//! half-way (SIGKILL, power), which iceoryx2 would refuse forever (`HangsInCreation`), and it is
//! removed and made again instead of keeping every later node from starting.

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::messaging_pattern::MessagingPattern;

/// Pixel formats a frame can carry (V4L2 fourcc codes).
pub const FORMAT_GREY: u32 = u32::from_le_bytes(*b"GREY");
pub const FORMAT_MJPEG: u32 = u32::from_le_bytes(*b"MJPG");

/// Set on the last frame a source will send (replay reached the end of the recording).
pub const FLAG_END_OF_STREAM: u32 = 1;
/// The source could not make pixels of this frame (an MJPEG frame that would not decode): it is
/// sent anyway, so the gap is seen and counted, but its pixels mean nothing.
pub const FLAG_UNREADABLE: u32 = 2;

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
    /// When the frame reached the edge (the V4L2 buffer was dequeued; in a replay, when it was
    /// recorded as arriving): the recording's log time.
    pub arrival_ns: i64,
    /// CLOCK_MONOTONIC when the source wrote it into shared memory: where latency is counted from.
    pub written_ns: i64,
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
    /// The cameras' frames as they sent them (MJPEG), for the recorder.
    CamLeftMjpeg,
    CamRightMjpeg,
}

impl Stream {
    /// The pixel streams every tracker and link reads.
    pub const ALL: [Stream; 3] = [Stream::CamLeft, Stream::CamRight, Stream::Us];
    pub const MJPEG: [Stream; 2] = [Stream::CamLeftMjpeg, Stream::CamRightMjpeg];

    pub fn service_name(self) -> &'static str {
        match self {
            Stream::CamLeft => "sonotrack/cam_left",
            Stream::CamRight => "sonotrack/cam_right",
            Stream::Us => "sonotrack/us",
            Stream::CamLeftMjpeg => "sonotrack/cam_left/mjpeg",
            Stream::CamRightMjpeg => "sonotrack/cam_right/mjpeg",
        }
    }

    /// The largest frame the stream carries: 640x480 grey cameras, a B-mode frame cropped from
    /// at most 1920x1080, a 640x480 JPEG (at most as large as its luma at quality 85-95).
    pub fn max_frame_bytes(self) -> usize {
        match self {
            Stream::CamLeft | Stream::CamRight => 640 * 480,
            Stream::Us => 1920 * 1080,
            Stream::CamLeftMjpeg | Stream::CamRightMjpeg => 640 * 480,
        }
    }

    /// The camera's compressed twin of a pixel stream.
    pub fn mjpeg(self) -> Option<Stream> {
        match self {
            Stream::CamLeft => Some(Stream::CamLeftMjpeg),
            Stream::CamRight => Some(Stream::CamRightMjpeg),
            _ => None,
        }
    }
}

/// CLOCK_MONOTONIC now, ns: the edge's clock, the one V4L2 stamps buffers with.
pub fn monotonic_ns() -> i64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes the timespec it is given; CLOCK_MONOTONIC always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec * 1_000_000_000 + ts.tv_nsec
}

/// CPU time of the calling thread, ns (`CLOCK_THREAD_CPUTIME_ID`): what a stage of a node costs,
/// apart from the other threads and the time the thread waits.
pub fn thread_cpu_ns() -> i64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes the timespec it is given; the clock exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec * 1_000_000_000 + ts.tv_nsec
}

/// The services' sizes.
#[derive(Clone, Copy, Debug)]
pub struct BusQos {
    /// Frames a subscriber may fall behind by before the oldest is overwritten.
    pub subscriber_buffer: usize,
    /// Frames a subscriber may hold in place at once.
    pub subscriber_borrowed: usize,
    /// The same for the US frames, which the links hold until their pose comes.
    pub us_subscriber_borrowed: usize,
    pub max_subscribers: usize,
}

impl Default for BusQos {
    fn default() -> Self {
        // A stream has at most 6 readers (the US frames: fuser, links, recorder, refine, a
        // monitor), each at most 12 frames (400 ms) behind: a reader that is busy (the recorder
        // closing a chunk) or not scheduled (a 2-core board with every node and a restart at
        // once) for longer than a few frame periods loses none. The links hold a US frame until
        // its pose comes: up to 6 camera periods while a tracker is being restarted, and with the
        // refinement its lag (8 frames at 30 fps) on top.
        BusQos { subscriber_buffer: 12, subscriber_borrowed: 8, us_subscriber_borrowed: 16, max_subscribers: 6 }
    }
}

impl BusQos {
    /// Frames of `stream` a subscriber may hold in place at once.
    pub fn borrowed(&self, stream: Stream) -> usize {
        match stream {
            Stream::Us => self.us_subscriber_borrowed,
            _ => self.subscriber_borrowed,
        }
    }

    /// Upper bound of one stream's shared-memory data segment: every frame slot a publisher may
    /// need at once (each subscriber's buffer and borrowed frames, plus the one being written).
    pub fn footprint_bytes(&self, stream: Stream) -> usize {
        stream.max_frame_bytes() * (self.max_subscribers * (self.subscriber_buffer + self.borrowed(stream)) + 2)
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

/// Held while a node opens or creates a service: the bus's services are made one at a time.
/// The kernel drops the lock when its holder dies, so a killed node never holds it.
struct CreationLock(#[allow(dead_code)] std::fs::File);

/// Where the lock lives: in iceoryx2's own root (/tmp/iceoryx2 by default), so that every process
/// that shares the bus shares the lock, whatever its TMPDIR.
fn creation_lock_path(node: &Node<ipc::Service>) -> std::path::PathBuf {
    std::path::PathBuf::from(node.config().global.root_path().to_string()).join("sonotrack-bus.lock")
}

fn creation_lock(node: &Node<ipc::Service>, service: &'static str) -> Result<CreationLock, BusError> {
    use std::os::fd::AsRawFd;
    let path = creation_lock_path(node);
    let failed = |what: String| BusError::Service { service, what };
    let open = || std::fs::OpenOptions::new().create(true).truncate(false).write(true).open(&path);
    // Another user's lock file cannot be opened for writing (nor created over, in a sticky /tmp),
    // but flock works on a descriptor opened for reading.
    let file = open()
        .or_else(|_| std::fs::File::open(&path))
        .or_else(|_| std::fs::create_dir_all(path.parent().unwrap_or(std::path::Path::new("/"))).and_then(|()| open()))
        .map_err(|e| failed(format!("creation lock {}: {e}", path.display())))?;
    // Creating a service takes microseconds: a lock held for seconds is a holder that hangs.
    let until = std::time::Instant::now() + std::time::Duration::from_secs(10);
    loop {
        // SAFETY: flock on a descriptor this function owns.
        if unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } == 0 {
            return Ok(CreationLock(file));
        }
        if std::time::Instant::now() > until {
            return Err(failed(format!("creation lock {}: held by another process for 10 s", path.display())));
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
}

/// `open_or_create` under the creation lock; a service left half-made by a dead creator
/// (`stuck`) is removed and made again.
fn open_or_create<T, E: std::fmt::Debug>(
    node: &Node<ipc::Service>,
    service: &'static str,
    pattern: iceoryx2::service::messaging_pattern::MessagingPattern,
    stuck: impl Fn(&E) -> bool,
    mut open: impl FnMut() -> Result<T, E>,
) -> Result<T, BusError> {
    let failed = |what: String| BusError::Service { service, what };
    let _lock = creation_lock(node, service)?;
    match open() {
        Err(e) if stuck(&e) => {
            tracing::warn!(
                "iceoryx2 service {service} ({pattern:?}) was left half-made by a process that died: removing it and making it again"
            );
            let name: ServiceName = service.try_into().map_err(|x| failed(format!("{x:?}")))?;
            // SAFETY: under the creation lock nobody is making this service, and a service stuck
            // in creation cannot be opened, so no process uses it.
            unsafe { node.force_remove_service(&name, pattern) }.map_err(|x| failed(format!("removing the half-made service: {x:?}")))?;
            // iceoryx2 0.10 removes nothing when the static config was never finalized, which is
            // the half-made case: that file goes by hand.
            let config = static_config_path(node, &name, pattern);
            remove_half_made_config(&config).map_err(|x| failed(format!("removing the half-made service's {}: {x}", config.display())))?;
            open().map_err(|x| failed(format!("{x:?}")))
        }
        r => r.map_err(|x| failed(format!("{x:?}"))),
    }
}

/// The file iceoryx2 keeps a service's static config in: the service dir, the global prefix,
/// the hash of the pattern and name, the static config suffix.
fn static_config_path(
    node: &Node<ipc::Service>,
    name: &ServiceName,
    pattern: iceoryx2::service::messaging_pattern::MessagingPattern,
) -> std::path::PathBuf {
    use iceoryx2::service::service_hash::ServiceHash;
    let global = &node.config().global;
    let hash = ServiceHash::new::<<ipc::Service as iceoryx2::service::Service>::ServiceNameHasher>(name, pattern);
    let file = format!("{}{}{}", global.prefix, hash.as_str(), global.service.static_config_storage_suffix);
    std::path::PathBuf::from(global.service_dir().to_string()).join(file)
}

/// Removes a static config file that iceoryx2 left unfinalized: still writable by its owner
/// (the creator died before making it read-only), empty or not, since the creator writes the
/// contents only when it finishes. A finished (read-only) one is never touched.
fn remove_half_made_config(path: &std::path::Path) -> std::io::Result<bool> {
    use std::os::unix::fs::PermissionsExt;
    match std::fs::metadata(path) {
        Ok(m) if m.permissions().mode() & 0o200 != 0 => std::fs::remove_file(path).map(|()| true),
        Ok(_) => Ok(false),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(false),
        Err(e) => Err(e),
    }
}

/// A service's companion event service (same name): publishers notify it after each send.
fn open_event(node: &Node<ipc::Service>, service: &'static str, qos: &BusQos) -> Result<EventService, BusError> {
    use iceoryx2::service::builder::event::{EventOpenError, EventOpenOrCreateError};
    let name: ServiceName = service.try_into().map_err(|x| event_err(service, &x))?;
    let stuck = |e: &EventOpenOrCreateError| matches!(e, EventOpenOrCreateError::EventOpenError(EventOpenError::HangsInCreation));
    open_or_create(node, service, MessagingPattern::Event, stuck, || {
        node.service_builder(&name).event().max_notifiers(2).max_listeners(qos.max_subscribers + 2).open_or_create()
    })
    .map_err(|e| match e {
        BusError::Service { service, what } => BusError::Service { service, what: format!("event: {what}") },
        e => e,
    })
}

type EventService = iceoryx2::service::port_factory::event::PortFactory<ipc::Service>;

fn event_err(service: &'static str, x: &dyn std::fmt::Debug) -> BusError {
    BusError::Service { service, what: format!("event: {x:?}") }
}

fn notifier(node: &Node<ipc::Service>, service: &'static str, qos: &BusQos) -> Result<Notifier<ipc::Service>, BusError> {
    open_event(node, service, qos)?.notifier_builder().create().map_err(|x| event_err(service, &x))
}

fn listener(node: &Node<ipc::Service>, service: &'static str, qos: &BusQos) -> Result<Listener<ipc::Service>, BusError> {
    open_event(node, service, qos)?.listener_builder().create().map_err(|x| event_err(service, &x))
}

/// Wakes a node when any of its inputs has something new, or when the timeout passes.
pub struct Wakeup {
    listeners: Vec<(&'static str, Listener<ipc::Service>)>,
    waitset: WaitSet<ipc::Service>,
}

impl Wakeup {
    /// Listens to the event services of `services` (pixel streams' or pose services' names).
    pub fn new(node: &Node<ipc::Service>, services: &[&'static str], qos: &BusQos) -> Result<Self, BusError> {
        let listeners = services.iter().map(|s| Ok((*s, listener(node, s, qos)?))).collect::<Result<Vec<_>, BusError>>()?;
        let waitset = WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|x| BusError::Service { service: "waitset", what: format!("{x:?}") })?;
        Ok(Wakeup { listeners, waitset })
    }

    /// Sleeps until an input is notified or `timeout` passes; consumes the notifications.
    pub fn wait(&self, timeout: std::time::Duration) -> Result<(), BusError> {
        let e = |service: &'static str, x: &dyn std::fmt::Debug| BusError::Service { service, what: format!("wait: {x:?}") };
        let mut guards = Vec::with_capacity(self.listeners.len());
        for (name, l) in &self.listeners {
            guards.push(self.waitset.attach_notification(l).map_err(|x| e(name, &x))?);
        }
        self.waitset.wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, timeout).map_err(|x| e("waitset", &x))?;
        drop(guards);
        for (name, l) in &self.listeners {
            l.try_wait(|_| {}).map_err(|x| e(name, &x))?;
        }
        Ok(())
    }
}

type FrameService = iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, [u8], FrameHeader>;

/// A publish-subscribe service left half-made by a dead creator.
fn stuck_pub_sub(e: &iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError) -> bool {
    use iceoryx2::service::builder::publish_subscribe::{PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError};
    matches!(e, PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(PublishSubscribeOpenError::HangsInCreation))
}

fn open_service(node: &Node<ipc::Service>, stream: Stream, qos: &BusQos) -> Result<FrameService, BusError> {
    let name: ServiceName = stream.service_name().try_into().map_err(|e| err(stream, e))?;
    open_or_create(node, stream.service_name(), MessagingPattern::PublishSubscribe, stuck_pub_sub, || {
        node.service_builder(&name)
            .publish_subscribe::<[u8]>()
            .user_header::<FrameHeader>()
            .enable_safe_overflow(true)
            .subscriber_max_buffer_size(qos.subscriber_buffer)
            .subscriber_max_borrowed_samples(qos.borrowed(stream))
            .history_size(0)
            .max_subscribers(qos.max_subscribers)
            .max_publishers(1)
            .open_or_create()
    })
}

/// The one source of a stream.
pub struct FramePublisher {
    stream: Stream,
    publisher: Publisher<ipc::Service, [u8], FrameHeader>,
    notifier: Notifier<ipc::Service>,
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
        let notifier = notifier(node, stream.service_name(), qos)?;
        Ok(FramePublisher { stream, publisher, notifier, next: 0, service })
    }

    /// Subscribers connected to the stream now.
    pub fn subscribers(&self) -> usize {
        self.service.dynamic_config().number_of_subscribers()
    }

    /// Publishes one frame: `write` fills the shared-memory sample in place (a decoder writes
    /// its output straight into it) and returns flags to add ([`FLAG_UNREADABLE`] when it
    /// could not); the header's `bus_sequence`, `size` and `written_ns` are set here.
    pub fn publish_with(&mut self, mut header: FrameHeader, len: usize, write: impl FnOnce(&mut [u8]) -> u32) -> Result<(), BusError> {
        if len > self.stream.max_frame_bytes() {
            return Err(BusError::TooLarge { service: self.stream.service_name(), len, max: self.stream.max_frame_bytes() });
        }
        let sample = self.publisher.loan_slice(len).map_err(|e| err(self.stream, e))?;
        let mut sample = sample;
        header.flags |= write(sample.payload_mut());
        header.bus_sequence = self.next;
        header.size = len as u32;
        header.written_ns = monotonic_ns();
        *sample.user_header_mut() = header;
        sample.send().map_err(|e| err(self.stream, e))?;
        self.notifier.notify().map_err(|e| err(self.stream, e))?;
        self.next += 1;
        Ok(())
    }

    /// Publishes a frame that is already in memory (one copy, into the sample).
    pub fn publish(&mut self, header: FrameHeader, bytes: &[u8]) -> Result<(), BusError> {
        self.publish_with(header, bytes.len(), |out| {
            out.copy_from_slice(bytes);
            0
        })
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
        let Some(held) = self.receive_held()? else { return Ok(None) };
        Ok(Some(read(held.header(), held.pixels())))
    }

    /// The next frame, kept in shared memory until the returned handle is dropped (at most
    /// [`BusQos::borrowed`] at once): for a consumer that must wait for something
    /// else (its pose) before it can use the frame.
    pub fn receive_held(&mut self) -> Result<Option<HeldFrame>, BusError> {
        let Some(sample) = self.subscriber.receive().map_err(|e| err(self.stream, e))? else { return Ok(None) };
        self.count(sample.user_header());
        Ok(Some(HeldFrame { sample }))
    }

    fn count(&mut self, h: &FrameHeader) {
        let h = *h;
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
    }
}

/// A frame held in shared memory, read in place.
pub struct HeldFrame {
    sample: iceoryx2::sample::Sample<ipc::Service, [u8], FrameHeader>,
}

impl HeldFrame {
    pub fn header(&self) -> &FrameHeader {
        self.sample.user_header()
    }

    pub fn pixels(&self) -> &[u8] {
        let p = self.sample.payload();
        &p[..(self.header().size as usize).min(p.len())]
    }

    pub fn is_end_of_stream(&self) -> bool {
        self.header().flags & FLAG_END_OF_STREAM != 0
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

/// Tags a view pose sample carries at most (a 15x15 board seen whole from 300 mm shows about 60).
pub const MAX_TAGS: usize = 128;

/// One detected tag as it travels between nodes.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("sonotrack::TagSample")]
pub struct TagSample {
    pub id: u32,
    /// Corners (x, y) px, top-left, top-right, bottom-right, bottom-left.
    pub corners: [[f64; 2]; 4],
}

/// A tracker node's result for one camera frame (`sonotrack/view_pose/left|right`): the view's
/// own probe pose and the detections the fuser solves both views from.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("sonotrack::ViewPoseSample")]
pub struct ViewPoseSample {
    pub device_sequence: u64,
    /// The frame's start of exposure and its middle instant (mid-exposure of its middle row), ns.
    pub capture_ns: i64,
    pub t_ns: i64,
    /// The camera frame's `written_ns`.
    pub written_ns: i64,
    /// 1 when the view gave a pose, 0 otherwise; FLAG_END_OF_STREAM in `flags` ends the stream.
    pub valid: u32,
    pub flags: u32,
    /// 0 when the frame could not be searched (wrong size): its detections mean nothing.
    pub searched: u32,
    pub tags_used: u32,
    pub reprojection_rms_px: f64,
    /// `T_board_probe` from this view: translation mm, rotation quaternion x y z w.
    pub translation_mm: [f64; 3],
    pub rotation_xyzw: [f64; 4],
    /// Of the probe pose's right perturbation (mm^2, rad^2), row-major.
    pub covariance: [f64; 36],
    /// Tags found (the first `detection_count` of `detections`), and those beyond the capacity.
    pub detection_count: u32,
    pub detections_dropped: u32,
    pub detections: [TagSample; MAX_TAGS],
}

impl Default for ViewPoseSample {
    fn default() -> Self {
        ViewPoseSample {
            device_sequence: 0,
            capture_ns: 0,
            t_ns: 0,
            written_ns: 0,
            valid: 0,
            flags: 0,
            searched: 0,
            tags_used: 0,
            reprojection_rms_px: f64::NAN,
            translation_mm: [0.0; 3],
            rotation_xyzw: [0.0, 0.0, 0.0, 1.0],
            covariance: [0.0; 36],
            detection_count: 0,
            detections_dropped: 0,
            detections: [TagSample::default(); MAX_TAGS],
        }
    }
}

/// The fuser's probe pose for one group of camera frames (`sonotrack/probe_pose`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("sonotrack::ProbePoseSample")]
pub struct ProbePoseSample {
    pub t_ns: i64,
    pub valid: u32,
    pub flags: u32,
    /// Tags each camera contributed.
    pub tags_used: [u32; 2],
    pub translation_sigma_mm: f64,
    /// `T_board_probe`: translation mm, rotation quaternion x y z w.
    pub translation_mm: [f64; 3],
    pub rotation_xyzw: [f64; 4],
    /// Of the pose's right perturbation (mm^2, rad^2), row-major.
    pub covariance: [f64; 36],
}

impl Default for ProbePoseSample {
    fn default() -> Self {
        ProbePoseSample {
            t_ns: 0,
            valid: 0,
            flags: 0,
            tags_used: [0; 2],
            translation_sigma_mm: f64::NAN,
            translation_mm: [0.0; 3],
            rotation_xyzw: [0.0, 0.0, 0.0, 1.0],
            covariance: [0.0; 36],
        }
    }
}

/// A probe-holder event that came in over the serial link (`sonotrack/holder_event`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend)]
#[type_name("sonotrack::HolderEventSample")]
pub struct HolderEventSample {
    pub sequence: u32,
    /// 1: the record button (start recording if stopped, stop if recording).
    pub kind: u32,
}

pub const HOLDER_EVENT_RECORD_BUTTON: u32 = 1;

/// Why a pose is invalid, in a fixed-size sample.
pub const REASON_BYTES: usize = 96;

/// One US frame's pose (`sonotrack/image_pose`): what the links send and the recorder keeps.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("sonotrack::ImagePoseSample")]
pub struct ImagePoseSample {
    pub device_sequence: u64,
    pub capture_ns: i64,
    /// The US frame's `written_ns`: latency is counted from it.
    pub written_ns: i64,
    pub valid: u32,
    pub flags: u32,
    /// `T_board_image` (image origin): translation mm, rotation quaternion x y z w.
    pub translation_mm: [f64; 3],
    pub rotation_xyzw: [f64; 4],
    /// UTF-8, zero-padded: why the pose is invalid.
    pub reason: [u8; REASON_BYTES],
}

impl Default for ImagePoseSample {
    fn default() -> Self {
        ImagePoseSample {
            device_sequence: 0,
            capture_ns: 0,
            written_ns: 0,
            valid: 0,
            flags: 0,
            translation_mm: [0.0; 3],
            rotation_xyzw: [0.0, 0.0, 0.0, 1.0],
            reason: [0; REASON_BYTES],
        }
    }
}

impl ImagePoseSample {
    pub fn set_reason(&mut self, reason: &str) {
        let mut n = reason.len().min(REASON_BYTES);
        while !reason.is_char_boundary(n) {
            n -= 1;
        }
        self.reason = [0; REASON_BYTES];
        self.reason[..n].copy_from_slice(&reason.as_bytes()[..n]);
    }
    pub fn reason(&self) -> &str {
        let n = self.reason.iter().position(|&b| b == 0).unwrap_or(REASON_BYTES);
        std::str::from_utf8(&self.reason[..n]).unwrap_or("")
    }

    /// `T_board_image`, where the sample is valid and its rotation is one.
    pub fn pose(&self) -> Option<nalgebra::Isometry3<f64>> {
        if self.valid == 1 {
            pose_from_parts(&self.translation_mm, &self.rotation_xyzw)
        } else {
            None
        }
    }

    /// Why [`Self::pose`] is `None` ("" where it is not).
    pub fn invalid_reason(&self) -> &str {
        match (self.valid == 1, self.pose().is_some()) {
            (_, true) => "",
            (true, false) => "rotation is not a unit quaternion",
            (false, false) => self.reason(),
        }
    }
}

/// Pose in the samples' plain form, and back.
pub fn pose_parts(p: &nalgebra::Isometry3<f64>) -> ([f64; 3], [f64; 4]) {
    ([p.translation.x, p.translation.y, p.translation.z], sonotrack_shared::se3::xyzw(&p.rotation))
}

/// `None` where the sample's rotation is not one (it came from another program on the bus).
pub fn pose_from_parts(t: &[f64; 3], q: &[f64; 4]) -> Option<nalgebra::Isometry3<f64>> {
    sonotrack_shared::se3::pose_from_xyzw(*t, *q).ok()
}

/// The pose service of a camera's tracker.
pub fn view_pose_service_name(camera: usize) -> &'static str {
    ["sonotrack/view_pose/left", "sonotrack/view_pose/right"][camera]
}
/// Each view's own pose of every US frame (the fuser's, for the refinement's camera branch).
pub fn view_image_pose_service_name(camera: usize) -> &'static str {
    ["sonotrack/image_pose/left", "sonotrack/image_pose/right"][camera]
}
/// Every US frame's refined pose (the refine node's); `FLAG_CAMERA_ONLY` marks a frame the
/// refinement passed through with its Dual-Cam pose.
pub const REFINED_IMAGE_POSE_SERVICE: &str = "sonotrack/refined_image_pose";
pub const FLAG_CAMERA_ONLY: u32 = 4;
pub const PROBE_POSE_SERVICE: &str = "sonotrack/probe_pose";
pub const IMAGE_POSE_SERVICE: &str = "sonotrack/image_pose";
pub const HOLDER_EVENT_SERVICE: &str = "sonotrack/holder_event";

type SampleService<T> = iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>;

fn open_sample_service<T: std::fmt::Debug + ZeroCopySend>(
    node: &Node<ipc::Service>,
    service: &'static str,
    qos: &BusQos,
) -> Result<SampleService<T>, BusError> {
    let name: ServiceName = service.try_into().map_err(|x| BusError::Service { service, what: format!("{x:?}") })?;
    open_or_create(node, service, MessagingPattern::PublishSubscribe, stuck_pub_sub, || {
        node.service_builder(&name)
            .publish_subscribe::<T>()
            .enable_safe_overflow(true)
            // Poses are small: a consumer may fall about three seconds behind (96 poses at 30 Hz) before it loses one.
            .subscriber_max_buffer_size(qos.subscriber_buffer * 8)
            .history_size(0)
            .max_subscribers(qos.max_subscribers)
            .max_publishers(1)
            .open_or_create()
    })
}

/// Publishes fixed-size samples (poses) on one service.
pub struct SamplePublisher<T: std::fmt::Debug + ZeroCopySend + 'static> {
    service_name: &'static str,
    publisher: Publisher<ipc::Service, T, ()>,
    notifier: Notifier<ipc::Service>,
    _service: SampleService<T>,
}

impl<T: std::fmt::Debug + ZeroCopySend + Copy + 'static> SamplePublisher<T> {
    pub fn create(node: &Node<ipc::Service>, service_name: &'static str, qos: &BusQos) -> Result<Self, BusError> {
        let service = open_sample_service::<T>(node, service_name, qos)?;
        let publisher =
            service.publisher_builder().create().map_err(|x| BusError::Service { service: service_name, what: format!("{x:?}") })?;
        let notifier = notifier(node, service_name, qos)?;
        Ok(SamplePublisher { service_name, publisher, notifier, _service: service })
    }

    pub fn publish(&self, sample: &T) -> Result<(), BusError> {
        let service = self.service_name;
        let e = |x: &dyn std::fmt::Debug| BusError::Service { service, what: format!("{x:?}") };
        let mut s = self.publisher.loan_uninit().map_err(|x| e(&x))?;
        s.payload_mut().write(*sample);
        // SAFETY: the payload was written on the line above.
        let s = unsafe { s.assume_init() };
        s.send().map_err(|x| e(&x))?;
        self.notifier.notify().map(|_| ()).map_err(|x| e(&x))
    }
}

/// Receives fixed-size samples from one service.
pub struct SampleSubscriber<T: std::fmt::Debug + ZeroCopySend + 'static> {
    service_name: &'static str,
    subscriber: Subscriber<ipc::Service, T, ()>,
    _service: SampleService<T>,
}

impl<T: std::fmt::Debug + ZeroCopySend + Copy + 'static> SampleSubscriber<T> {
    pub fn create(node: &Node<ipc::Service>, service_name: &'static str, qos: &BusQos) -> Result<Self, BusError> {
        let service = open_sample_service::<T>(node, service_name, qos)?;
        let subscriber =
            service.subscriber_builder().create().map_err(|x| BusError::Service { service: service_name, what: format!("{x:?}") })?;
        Ok(SampleSubscriber { service_name, subscriber, _service: service })
    }

    /// The next sample, if one is waiting.
    pub fn receive(&self) -> Result<Option<T>, BusError> {
        match self.subscriber.receive() {
            Ok(s) => Ok(s.map(|s| *s.payload())),
            Err(x) => Err(BusError::Service { service: self.service_name, what: format!("{x:?}") }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_service_left_half_made_by_a_dead_creator_is_made_again() {
        use std::os::unix::fs::PermissionsExt;
        const SERVICE: &str = "sonotrack/test/half_made";
        let node = node("sonotrack-test-half-made").unwrap();
        let qos = BusQos::default();
        let name: ServiceName = SERVICE.try_into().unwrap();
        let path = static_config_path(&node, &name, MessagingPattern::Event);
        // The file is where iceoryx2 keeps it: made, finalized, and gone with its last user.
        let made = open_event(&node, SERVICE, &qos).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains(&format!("service_name = \"{SERVICE}\"")), "{}: {text}", path.display());
        drop(made);
        assert!(!path.exists(), "the last user's drop removes the service");
        // The service as iceoryx2 leaves it when its creator dies before finishing: the static
        // config made (writable) but its contents never written.
        std::fs::write(&path, b"").unwrap();
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o600)).unwrap();

        let again = open_event(&node, SERVICE, &qos).expect("made again");
        assert_eq!(std::fs::metadata(&path).unwrap().permissions().mode() & 0o777, 0o400, "finalized");
        // It works: a notifier reaches a listener.
        let listener = again.listener_builder().create().unwrap();
        again.notifier_builder().create().unwrap().notify().unwrap();
        let mut heard = 0;
        listener.try_wait(|_| heard += 1).unwrap();
        assert_eq!(heard, 1);
    }
}
