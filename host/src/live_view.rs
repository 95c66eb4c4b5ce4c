//! `sonotrack-host live --web`: the bedside view of a scan going on. This joins the pieces:
//! [`crate::web`]'s server, [`crate::bedside`]'s messages, the live volume's slices and coverage,
//! and the Record button's [`crate::sequence_writer`]. The `live` loop hands it every frame it
//! compounds and every `TrackingState` it receives, and calls [`LiveView::tick`] several times a
//! second. No page can make it wait: the server's queues are bounded and never waited on. What it
//! does itself on the loop's thread is bounded too: the slices (at most 512 x 512 each), the
//! coverage pass (spaced to take at most 1/40 of the time), a snapshot (at most a tenth of the
//! time, and never twice within 2 s) and the recording's header (see
//! [`crate::sequence_writer`]); frames that come meanwhile wait in the loop's bounded queue.
//!
//! What it measures of itself: the latency from a frame's arrival at the host to the page having
//! drawn the slices holding it (the page says when), and the CPU time the view costs on the
//! loop's thread and on the server's.

use std::collections::VecDeque;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use nalgebra::Matrix4;

use crate::bedside::{default_point, frame_centre, frame_outline, recommended_speed_mm_s, slices_message, SweepMeter, TrackingState};
use crate::live::{Coverage, LiveVolume};
use crate::plus::Interpolation;
use crate::sequence_writer::{SequenceWriteError, TrackedSequenceWriter};
use crate::web::{thread_cpu_time, Request, WebServer};

/// Between two status messages.
const STATUS_PERIOD: Duration = Duration::from_millis(100);
/// A tracking state older than this is not shown as the tracking now.
const TRACKING_STALE: Duration = Duration::from_secs(1);
/// The shortest time between the end of a snapshot and the next (and ten times its writing).
const SNAPSHOT_GAP: Duration = Duration::from_secs(2);
/// Path points and outlines kept for a page that connects mid-scan (the page keeps as many).
const PATH_KEPT: usize = 20_000;
const OUTLINES_KEPT: usize = 3_000;
/// Slices sent whose drawing is awaited (a page that answers later is not timed).
const SENT_KEPT: usize = 64;
/// The shortest time between two slices messages (at most 20 a second).
const SLICES_PERIOD: Duration = Duration::from_millis(50);
/// How often the coverage is counted (a pass over the whole volume), at most.
const COVERAGE_PERIOD: Duration = Duration::from_millis(1000);
/// The coverage pass takes at most one part in this many of the time.
const COVERAGE_SHARE: u32 = 40;
/// One outline in this many frames: the page shows coverage, not every frame.
const OUTLINE_EVERY: u64 = 5;
/// Latencies kept for the status's figures (the report's take all).
const RECENT_LATENCIES: usize = 300;
/// Arrival intervals kept for the report's frame interval.
const RECENT_INTERVALS: usize = 4096;

/// How `live --web` was asked to run.
#[derive(Clone, Debug)]
pub struct LiveViewConfig {
    pub addr: SocketAddr,
    /// The region of interest (mm, two corners), whose share reached the view shows.
    pub roi: Option<([f64; 3], [f64; 3])>,
    /// Where recordings and snapshots go.
    pub out: PathBuf,
    pub spacing_mm: f64,
    pub interpolation: Interpolation,
}

/// The live loop's counts the status shows.
#[derive(Clone, Copy, Debug, Default)]
pub struct LoopCounts {
    pub received: u64,
    pub compounded: u64,
    pub skipped: u64,
}

/// What the view did, for `live`'s last lines and the benchmark.
#[derive(Clone, Debug, Default)]
pub struct LiveViewReport {
    pub statuses: u64,
    pub slices_sent: u64,
    /// Slices the pages were not sent because they had not drawn the last ones.
    pub slices_not_sent: u64,
    pub status_dropped: u64,
    pub pages_served: u64,
    pub clients: u64,
    /// Arrival at the host to drawn in a page, ms, every measured slices message.
    pub latencies_ms: Vec<f64>,
    /// CPU the view used: on the loop's thread and the server's, and the wall time it ran.
    pub cpu: Duration,
    pub wall: Duration,
    pub recordings: Vec<PathBuf>,
    /// Frames a recording could not hold (another size or pixel spacing than its first).
    pub frames_not_recorded: u64,
    /// Pages still connected at the end, and pages that closed.
    pub pages_at_end: usize,
    pub pages_closed: u64,
    /// The median time between two frames' arrivals, ms (the anchor of the latency).
    pub frame_interval_ms: Option<f64>,
}

/// A recording under way.
struct Recording {
    writer: TrackedSequenceWriter,
}

pub struct LiveView {
    config: LiveViewConfig,
    server: WebServer,
    /// The edge's last tracking state and when it came.
    tracking: Option<(Instant, TrackingState)>,
    /// The path and outlines so far (bounded), for a page that connects mid-scan.
    path: VecDeque<[f64; 3]>,
    outlines: VecDeque<[[f64; 3]; 4]>,
    point_moved: bool,
    /// When the last snapshot was done, and how long it took.
    last_snapshot: Option<(Instant, Duration)>,
    sweep: SweepMeter,
    new_path: Vec<[f64; 3]>,
    new_outlines: Vec<[[f64; 3]; 4]>,
    frames_seen: u64,
    last_frame: Option<(usize, usize, Vec<u8>)>,
    /// The newest compounded frame's arrival.
    newest_arrival: Option<Instant>,
    /// The last arrival intervals, ms.
    intervals_ms: VecDeque<f64>,
    point: Option<[f64; 3]>,
    edge_latency_ms: VecDeque<f64>,
    recent_latency_ms: VecDeque<f64>,
    /// Slices sent: id, the newest frame's arrival in them.
    sent: VecDeque<(u64, Instant)>,
    next_slices: u64,
    slices_frames: usize,
    /// The frame count whose missed slices were last counted.
    missed_counted_at: usize,
    last_status: Option<Instant>,
    last_slices: Option<Instant>,
    last_coverage: Option<Instant>,
    coverage_period: Duration,
    coverage: Option<Coverage>,
    recording: Option<Recording>,
    snapshots: usize,
    report: LiveViewReport,
    started: Instant,
}

impl LiveView {
    pub fn start(mut config: LiveViewConfig) -> Result<Self, String> {
        // The page names where files go: a whole path means something on another screen.
        config.out = std::fs::canonicalize(&config.out).unwrap_or(config.out);
        let hello = serde_json::json!({
            "type": "hello", "version": 1, "spacing_mm": config.spacing_mm,
            "interpolation": match config.interpolation { Interpolation::Linear => "linear", Interpolation::NearestNeighbor => "nearest" },
            "roi": config.roi.map(|(a, b)| [a[0], a[1], a[2], b[0], b[1], b[2]]),
            "recording_dir": config.out.display().to_string(),
        })
        .to_string();
        let server = WebServer::bind(config.addr, hello).map_err(|e| e.to_string())?;
        Ok(LiveView {
            config,
            server,
            tracking: None,
            path: VecDeque::new(),
            outlines: VecDeque::new(),
            point_moved: false,
            last_snapshot: None,
            sweep: SweepMeter::default(),
            new_path: Vec::new(),
            new_outlines: Vec::new(),
            frames_seen: 0,
            last_frame: None,
            newest_arrival: None,
            intervals_ms: VecDeque::new(),
            point: None,
            edge_latency_ms: VecDeque::new(),
            recent_latency_ms: VecDeque::new(),
            sent: VecDeque::new(),
            next_slices: 0,
            slices_frames: 0,
            missed_counted_at: 0,
            last_status: None,
            last_slices: None,
            last_coverage: None,
            coverage_period: COVERAGE_PERIOD,
            coverage: None,
            recording: None,
            snapshots: 0,
            report: LiveViewReport::default(),
            started: Instant::now(),
        })
    }

    pub fn local_addr(&self) -> SocketAddr {
        self.server.local_addr()
    }

    /// A frame the loop compounded: captured at `stamp_ns`, arrived at `arrived`.
    pub fn frame(
        &mut self,
        arrived: Instant,
        stamp_ns: i64,
        pixels: &[u8],
        width: usize,
        height: usize,
        t: &Matrix4<f64>,
    ) -> Result<(), String> {
        // A frame of no pixels has no place, no outline and nothing to show.
        if width == 0 || height == 0 {
            return Ok(());
        }
        let cpu = thread_cpu_time();
        self.sweep.push(stamp_ns as f64 * 1e-9, t, width, height);
        let centre = frame_centre(t, width, height);
        self.new_path.push(centre);
        keep(&mut self.path, centre, PATH_KEPT);
        if self.frames_seen.is_multiple_of(OUTLINE_EVERY) {
            let outline = frame_outline(t, width, height);
            self.new_outlines.push(outline);
            keep(&mut self.outlines, outline, OUTLINES_KEPT);
        }
        self.frames_seen += 1;
        match &mut self.last_frame {
            Some((w, h, p)) if (*w, *h) == (width, height) => p.copy_from_slice(pixels),
            last => *last = Some((width, height, pixels.to_vec())),
        }
        if let Some(last) = self.newest_arrival {
            if self.intervals_ms.len() == RECENT_INTERVALS {
                self.intervals_ms.pop_front();
            }
            self.intervals_ms.push_back(arrived.saturating_duration_since(last).as_secs_f64() * 1e3);
        }
        self.newest_arrival = Some(arrived);
        let recorded = match &mut self.recording {
            Some(r) => r.writer.push(pixels, width, height, t, stamp_ns as f64 * 1e-9),
            None => Ok(()),
        };
        self.report.cpu += thread_cpu_time().saturating_sub(cpu);
        match recorded {
            Ok(()) => Ok(()),
            // The disk failed: the scan goes on, the recording so far is kept and closed.
            Err(e @ SequenceWriteError::Io { .. }) => {
                let closed = self.stop_recording();
                let what = format!("recording stopped: {e}{}", closed.err().map_or(String::new(), |c| format!("; closing it: {c}")));
                self.server.broadcast(serde_json::json!({"type": "error", "what": what}).to_string());
                Err(what)
            }
            // A frame the recording cannot hold (another size, another pixel spacing) is left
            // out of it and counted; the rest goes on.
            // Said once (the next ones are like it), counted always.
            Err(e) => {
                self.report.frames_not_recorded += 1;
                if self.report.frames_not_recorded > 1 {
                    return Ok(());
                }
                let what = format!("a frame left out of the recording (the next such are counted): {e}");
                self.server.broadcast(serde_json::json!({"type": "error", "what": what}).to_string());
                Err(what)
            }
        }
    }

    /// The edge's `TrackingState` text.
    pub fn tracking(&mut self, text: &str) -> Result<(), String> {
        self.tracking = Some((Instant::now(), TrackingState::parse(text)?));
        Ok(())
    }

    /// The edge's latency to the host for a frame, ms (only where both share a clock).
    pub fn edge_latency(&mut self, ms: f64) {
        if self.edge_latency_ms.len() == RECENT_LATENCIES {
            self.edge_latency_ms.pop_front();
        }
        self.edge_latency_ms.push_back(ms);
    }

    fn start_recording(&mut self) -> Result<PathBuf, String> {
        if let Some(r) = &self.recording {
            return Ok(r.writer.header_path().to_path_buf());
        }
        // The stream's reference is the edge's board, which OpenIGTLink declares RAS.
        let (out, spacing, interpolation) = (&self.config.out, self.config.spacing_mm, self.config.interpolation);
        let writer =
            TrackedSequenceWriter::create(out, spacing, interpolation, crate::metaimage::ReferenceSpace::Ras).map_err(|e| e.to_string())?;
        let path = writer.header_path().to_path_buf();
        tracing::info!("recording to {}", path.display());
        self.recording = Some(Recording { writer });
        Ok(path)
    }

    fn stop_recording(&mut self) -> Result<Option<PathBuf>, String> {
        let Some(r) = self.recording.take() else { return Ok(None) };
        let frames = r.writer.frames();
        let path = match r.writer.finish() {
            Ok(path) => path,
            // Nothing came while recording: no recording rather than an empty one.
            Err(SequenceWriteError::NoFrames { .. }) => return Ok(None),
            Err(e) => return Err(e.to_string()),
        };
        tracing::info!("recorded {frames} frames to {}", path.display());
        self.report.recordings.push(path.clone());
        Ok(Some(path))
    }

    /// Answers the pages, and sends a status and slices when they are due. `snapshot` writes
    /// the volume so far where `live` writes its snapshots, and names the file.
    pub fn tick(&mut self, volume: &LiveVolume, counts: LoopCounts, mut snapshot: impl FnMut(&Path) -> Result<bool, String>) {
        let cpu = thread_cpu_time();
        let now = Instant::now();
        // A page that connected mid-scan is sent the path so far (made once for all that came
        // since the last tick) and the slices as they are.
        let new_pages = self.server.new_pages();
        if !new_pages.is_empty() {
            if !self.path.is_empty() {
                let history = serde_json::json!({"type": "path", "path": self.path, "outlines": self.outlines}).to_string();
                for page in new_pages {
                    self.server.send_to(page, history.clone());
                }
            }
            self.point_moved = true;
        }
        for r in self.server.requests() {
            match r {
                Request::Drawn { id, at } => {
                    if let Some(&(_, arrived)) = self.sent.iter().find(|s| s.0 == id) {
                        let ms = at.saturating_duration_since(arrived).as_secs_f64() * 1e3;
                        self.report.latencies_ms.push(ms);
                        if self.recent_latency_ms.len() == RECENT_LATENCIES {
                            self.recent_latency_ms.pop_front();
                        }
                        self.recent_latency_ms.push_back(ms);
                    }
                }
                Request::Pick(p) => {
                    self.point = Some(p);
                    self.point_moved = true;
                }
                Request::Record(true) => {
                    if let Err(e) = self.start_recording() {
                        self.server.broadcast(serde_json::json!({"type": "error", "what": e}).to_string());
                    }
                }
                Request::Record(false) => {
                    if let Err(e) = self.stop_recording() {
                        self.server.broadcast(serde_json::json!({"type": "error", "what": e}).to_string());
                    }
                }
                // Writing the volume holds the loop for as long as it takes: one at a time, and
                // not again within SNAPSHOT_GAP of the last.
                Request::Snapshot { client } if self.last_snapshot.is_some_and(|(done, took)| now - done < SNAPSHOT_GAP.max(took * 10)) => {
                    let what = format!("a snapshot was written less than {} s ago: try again", SNAPSHOT_GAP.as_secs());
                    self.server.send_to(client, serde_json::json!({"type": "error", "what": what}).to_string());
                }
                Request::Snapshot { client } => {
                    let begun = Instant::now();
                    let path = (self.snapshots..)
                        .map(|k| self.config.out.join(format!("view-snapshot-{k:03}.nrrd")))
                        .find(|p| !p.exists())
                        .expect("a free snapshot number");
                    let answer = match snapshot(&path) {
                        Ok(true) => {
                            self.snapshots += 1;
                            serde_json::json!({"type": "snapshot", "path": path.display().to_string()})
                        }
                        Ok(false) => serde_json::json!({"type": "error", "what": "no snapshot: no frame has been compounded yet"}),
                        Err(e) => serde_json::json!({"type": "error", "what": format!("snapshot {}: {e}", path.display())}),
                    };
                    // The next waits at least ten times as long as this one took, from its end.
                    self.last_snapshot = Some((Instant::now(), begun.elapsed()));
                    self.server.send_to(client, answer.to_string());
                }
            }
        }
        if self.last_coverage.is_none_or(|t| now - t >= self.coverage_period) && volume.frames > 0 {
            let begun = Instant::now();
            self.coverage = Some(volume.coverage(self.config.roi));
            // The pass grows with the volume: it is spaced so that it never takes more than
            // 1/COVERAGE_SHARE of the time, however long the scan.
            self.coverage_period = COVERAGE_PERIOD.max(begun.elapsed() * COVERAGE_SHARE);
            self.last_coverage = Some(now);
        }
        if self.last_status.is_none_or(|t| now - t >= STATUS_PERIOD) {
            let status = self.status(counts);
            self.server.broadcast(status);
            self.report.statuses += 1;
            self.last_status = Some(now);
        }
        let fresh = volume.frames > self.slices_frames || self.point_moved;
        if fresh && self.last_slices.is_none_or(|t| now - t >= SLICES_PERIOD) {
            let ready = self.server.ready();
            // A page still drawing misses these frames' slices: counted once for them.
            if self.missed_counted_at != volume.frames {
                self.report.slices_not_sent += self.server.busy() as u64;
                self.missed_counted_at = volume.frames;
            }
            if !ready.is_empty() {
                let point = match self.point {
                    Some(p) => p,
                    None => default_point(volume).unwrap_or_default(),
                };
                let id = self.next_slices;
                let bmode = self.last_frame.as_ref().map(|(w, h, p)| (*w, *h, &p[..]));
                match (slices_message(id, volume, point, bmode), self.newest_arrival) {
                    (Ok(Some(text)), Some(arrived)) => {
                        self.report.slices_sent += self.server.send_slices(id, text, &ready) as u64;
                        // Timed only when they hold a new frame: slices sent for a moved point
                        // or a new page hold none, and their frame's arrival says nothing.
                        if volume.frames > self.slices_frames {
                            if self.sent.len() == SENT_KEPT {
                                self.sent.pop_front();
                            }
                            self.sent.push_back((id, arrived));
                        }
                        self.next_slices += 1;
                        self.slices_frames = volume.frames;
                        self.point_moved = false;
                        self.last_slices = Some(now);
                    }
                    (Ok(_), _) => {}
                    // Logged, and these frames' slices skipped; the scan goes on.
                    (Err(e), _) => {
                        tracing::warn!("bedside view: slices not made: {e}");
                        self.slices_frames = volume.frames;
                    }
                }
            }
        }
        self.report.cpu += thread_cpu_time().saturating_sub(cpu);
    }

    fn status(&mut self, counts: LoopCounts) -> String {
        let median = |v: &VecDeque<f64>| -> Option<f64> {
            let mut s: Vec<f64> = v.iter().copied().collect();
            s.sort_by(f64::total_cmp);
            (!s.is_empty()).then(|| sonotrack_shared::stats::quantile_of_sorted(&s, 0.5))
        };
        let p99 = |v: &VecDeque<f64>| -> Option<f64> {
            let mut s: Vec<f64> = v.iter().copied().collect();
            s.sort_by(f64::total_cmp);
            (!s.is_empty()).then(|| sonotrack_shared::stats::quantile_of_sorted(&s, 0.99))
        };
        let rate = self.sweep.frame_rate_hz();
        let speed = self.sweep.speed_mm_s();
        let range = rate.map(|r| recommended_speed_mm_s(r, self.config.spacing_mm, self.config.interpolation));
        // A state older than a second says nothing of tracking now (the edge stopped sending).
        let stale = self.tracking.as_ref().filter(|(at, _)| at.elapsed() > TRACKING_STALE).map(|(at, _)| at.elapsed());
        let t = self.tracking.as_ref().map(|(_, t)| t);
        let fresh_t = t.filter(|_| stale.is_none());
        let recording = self.recording.as_ref().map(|r| (r.writer.header_path().display().to_string(), r.writer.frames()));
        let status = serde_json::json!({
            "type": "status",
            "host_ms": self.started.elapsed().as_secs_f64() * 1e3,
            "tracking": {
                "known": t.is_some(),
                "valid": fresh_t.map(|t| t.valid),
                "cameras": fresh_t.and_then(|t| t.tags).map(|tags| tags.map(|n| serde_json::json!({"tags": n}))),
                "sigma_mm": fresh_t.and_then(|t| t.sigma_mm),
                "reason": match stale {
                    Some(age) => Some(format!("no tracking state from the edge for {:.1} s", age.as_secs_f64())),
                    None => t.and_then(|t| t.reason.clone()),
                },
            },
            "frames": {
                "received": counts.received, "compounded": counts.compounded, "skipped": counts.skipped,
                "edge_dropped": t.map(|t| t.us_dropped.saturating_add(t.images_without_pose)),
                "view_dropped": self.report.slices_not_sent + self.server.stats().status_dropped,
            },
            "latency_ms": {
                "edge_to_host_p50": median(&self.edge_latency_ms),
                "arrival_to_screen_p50": median(&self.recent_latency_ms),
                "arrival_to_screen_p99": p99(&self.recent_latency_ms),
            },
            "frame_rate_hz": rate,
            "sweep": {
                "speed_mm_s": speed,
                "recommended_mm_s": range,
                "too_fast": matches!((speed, range), (Some(s), Some([_, fast])) if s > fast),
            },
            "coverage": {
                "roi_reached": self.coverage.and_then(|c| c.roi_share()),
                "voxels_reached": self.coverage.map(|c| c.reached),
            },
            "recording": {"on": recording.is_some(), "path": recording.as_ref().map(|r| &r.0), "frames": recording.as_ref().map_or(0, |r| r.1)},
            "path": std::mem::take(&mut self.new_path),
            "outlines": std::mem::take(&mut self.new_outlines),
        });
        status.to_string()
    }

    /// Closes a recording under way and says what the view did.
    pub fn finish(mut self) -> Result<LiveViewReport, String> {
        self.stop_recording()?;
        let stats = self.server.stats();
        let mut report = std::mem::take(&mut self.report);
        (report.status_dropped, report.pages_served, report.clients) = (stats.status_dropped, stats.pages_served, stats.clients_accepted);
        (report.pages_at_end, report.pages_closed) = (self.server.connected(), stats.clients_closed);
        report.cpu += self.server.cpu_time();
        report.wall = self.started.elapsed();
        let mut intervals: Vec<f64> = self.intervals_ms.iter().copied().collect();
        intervals.sort_by(f64::total_cmp);
        report.frame_interval_ms = (!intervals.is_empty()).then(|| sonotrack_shared::stats::quantile_of_sorted(&intervals, 0.5));
        Ok(report)
    }
}

/// Appends `item`, dropping the oldest beyond `kept`.
fn keep<T>(list: &mut VecDeque<T>, item: T, kept: usize) {
    if list.len() == kept {
        list.pop_front();
    }
    list.push_back(item);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compound::Frame;

    /// A page: a WebSocket client of the view, reading its messages as JSON.
    struct Page(tungstenite::WebSocket<std::net::TcpStream>);

    impl Page {
        fn open(view: &LiveView) -> Page {
            let stream = std::net::TcpStream::connect(view.local_addr()).unwrap();
            stream.set_read_timeout(Some(Duration::from_millis(50))).unwrap();
            let (ws, _) = tungstenite::client(format!("ws://{}/ws", view.local_addr()), stream).unwrap();
            Page(ws)
        }

        fn send(&mut self, v: serde_json::Value) {
            self.0.send(tungstenite::Message::text(v.to_string())).unwrap();
        }

        /// Ticks the view until a message of `kind` comes that `wanted` takes.
        fn until(
            &mut self,
            view: &mut LiveView,
            volume: &LiveVolume,
            kind: &str,
            wanted: impl Fn(&serde_json::Value) -> bool,
        ) -> serde_json::Value {
            let begun = Instant::now();
            loop {
                assert!(begun.elapsed() < Duration::from_secs(10), "no {kind} message as wanted");
                view.tick(volume, LoopCounts::default(), |p| {
                    std::fs::write(p, b"a volume").map_err(|e| e.to_string())?;
                    Ok(true)
                });
                match self.0.read() {
                    Ok(tungstenite::Message::Text(t)) => {
                        let v: serde_json::Value = serde_json::from_str(t.as_str()).unwrap();
                        if v["type"] == kind && wanted(&v) {
                            return v;
                        }
                    }
                    Ok(_) => {}
                    Err(tungstenite::Error::Io(e)) if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => {
                    }
                    Err(e) => panic!("{e}"),
                }
            }
        }
    }

    fn plane_at(y_mm: f64) -> Matrix4<f64> {
        // Columns along x, rows down z, the slice axis (as an IMAGE's matrix has it) along y.
        let mut m = Matrix4::zeros();
        (m[(0, 0)], m[(2, 1)], m[(1, 2)], m[(1, 3)], m[(3, 3)]) = (0.2, -0.2, 1.0, y_mm, 1.0);
        m
    }

    #[test]
    fn the_view_answers_its_pages_as_its_protocol_says() {
        let out = std::env::temp_dir().join(format!("sonotrack-live-view-{}", std::process::id()));
        std::fs::remove_dir_all(&out).ok();
        std::fs::create_dir_all(&out).unwrap();
        let config = LiveViewConfig {
            addr: "127.0.0.1:0".parse().unwrap(),
            roi: Some(([0.0, 0.0, -8.0], [10.0, 2.0, 0.0])),
            out: out.clone(),
            spacing_mm: 0.5,
            interpolation: Interpolation::Linear,
        };
        let mut view = LiveView::start(config).unwrap();
        let mut volume = LiveVolume::new(0.5, Interpolation::Linear);
        let mut page = Page::open(&view);
        let pixels = vec![100u8; 60 * 40];
        let t0 = Instant::now();
        let add = |view: &mut LiveView, volume: &mut LiveVolume, k: i64| {
            let m = plane_at(0.1 * k as f64);
            volume.add(&Frame { pixels: &pixels, width: 60, height: 40, t_reference_pixel: m }).unwrap();
            view.frame(t0, k * 33_333_333, &pixels, 60, 40, &m).unwrap();
        };
        // A frame of no pixels is nothing to show, not an error that ends the view.
        view.frame(t0, 0, &[], 0, 0, &Matrix4::identity()).unwrap();
        for k in 0..20 {
            add(&mut view, &mut volume, k);
        }
        let state = r#"{"valid":true,"reason":null,"tags":[7,0],"sigma_mm":0.4,"us_dropped":2,"images_without_pose":1}"#;
        // Slices (drawn at once: the next come only then), the tracking, the coverage.
        let first = page.until(&mut view, &volume, "slices", |_| true);
        page.send(serde_json::json!({"type": "drawn", "id": first["id"]}));
        // Said just now: a state is shown for a second.
        view.tracking(state).unwrap();
        let status = page.until(&mut view, &volume, "status", |s| s["tracking"]["known"] == true);
        assert_eq!(status["tracking"]["cameras"], serde_json::json!([{"tags": 7}, {"tags": 0}]));
        assert_eq!((status["tracking"]["valid"].as_bool(), status["frames"]["edge_dropped"].as_u64()), (Some(true), Some(3)));
        let share = page.until(&mut view, &volume, "status", |s| s["coverage"]["roi_reached"].is_number());
        assert!(share["coverage"]["roi_reached"].as_f64().unwrap() > 0.0);
        // Slices again through a picked point, though no frame came since.
        page.send(serde_json::json!({"type": "pick", "point": [3.0, 1.0, -2.0]}));
        page.until(&mut view, &volume, "slices", |s| s["point"] == serde_json::json!([3.0, 1.0, -2.0]));
        // A page that comes mid-scan is sent the path so far.
        let mut late = Page::open(&view);
        let path = late.until(&mut view, &volume, "path", |_| true);
        assert_eq!((path["path"].as_array().unwrap().len(), path["outlines"].as_array().unwrap().len()), (20, 4));
        // One snapshot at a time: a second at once is refused, named.
        page.send(serde_json::json!({"type": "snapshot"}));
        let snap = page.until(&mut view, &volume, "snapshot", |_| true);
        assert!(snap["path"].as_str().unwrap().ends_with("view-snapshot-000.nrrd"));
        page.send(serde_json::json!({"type": "snapshot"}));
        let refused = page.until(&mut view, &volume, "error", |_| true);
        assert!(refused["what"].as_str().unwrap().contains("less than 2 s ago"), "{refused}");
        // Record: the frames after the button, a PLUS sequence on Stop.
        page.send(serde_json::json!({"type": "record", "on": true}));
        page.until(&mut view, &volume, "status", |s| s["recording"]["on"] == true);
        for k in 20..26 {
            add(&mut view, &mut volume, k);
        }
        page.send(serde_json::json!({"type": "record", "on": false}));
        page.until(&mut view, &volume, "status", |s| s["recording"]["on"] == false);
        // The edge gone quiet: its last word is not shown as the tracking now.
        let stale =
            page.until(&mut view, &volume, "status", |s| s["tracking"]["reason"].as_str().is_some_and(|r| r.contains("no tracking state")));
        assert!(stale["tracking"]["valid"].is_null() && stale["tracking"]["cameras"].is_null());
        let report = view.finish().unwrap();
        assert_eq!(report.recordings, [std::fs::canonicalize(&out).unwrap().join("recording-000.igs.mhd")]);
        assert_eq!(crate::plus::TrackedSequence::read(&report.recordings[0]).unwrap().frames.len(), 6);
        assert!(report.latencies_ms.len() == 1 && report.pages_at_end == 2, "{:?} {}", report.latencies_ms, report.pages_at_end);
        std::fs::remove_dir_all(&out).ok();
    }
}
