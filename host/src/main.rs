//! `sonotrack-host`: the host side, where tracked sessions become numbers and volumes.
//!
//! `reconstruct` compounds a PLUS tracked sequence with a PLUS configuration into a volume, as
//! PLUS's volume reconstructor does; `trajectory-metrics` scores one pose stream of a session
//! against another with the paper's trajectory metrics; `live` compounds an OpenIGTLink stream as
//! it comes, with its bedside web view (`--web`).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use sonotrack_host::metaimage::ReferenceSpace;
use sonotrack_shared::metrics::{pair_by_time, DEFAULT_TAU_MM};
use sonotrack_shared::session::msgs::PoseStamped;
use sonotrack_shared::session::SessionReader;

#[derive(Parser)]
#[command(name = "sonotrack-host", version, about = "sonotrack host: metrics and volumes from tracked ultrasound sessions")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The paper's trajectory metrics (MAE per component, FDR, ADR, MD, AD, HD_traj) of one
    /// PoseStamped topic against another. The estimate is interpolated at the reference's stamps
    /// (never extrapolated); both are aligned to their first frames, so they may live in
    /// different fixed frames (e.g. the optical tracker's and the board's).
    TrajectoryMetrics {
        /// The session (.mcap).
        session: PathBuf,
        /// The reference poses.
        #[arg(long, default_value = "/gt/probe_pose")]
        reference: String,
        /// The poses to score.
        #[arg(long, default_value = "/tracker/probe_pose")]
        estimate: String,
        /// Path length below which a frame is left out of ADR, mm.
        #[arg(long = "tau-mm", default_value_t = DEFAULT_TAU_MM)]
        tau_mm: f64,
        /// Widest gap between two estimates that may be interpolated across, ms.
        #[arg(long = "max-gap-ms", default_value_t = 50.0)]
        max_gap_ms: f64,
    },
    /// Compound tracked frames into a volume by forward compounding (nearest neighbour or
    /// trilinear; MEAN / MAXIMUM / LATEST; clip rectangle and fan; STICK and GAUSSIAN hole
    /// filling): a PLUS tracked sequence (.igs.mha) with the VolumeReconstruction settings of a
    /// PLUS device set, on PLUS's grid; or a sonotrack session with the edge's or the true poses,
    /// its B-mode or its segmentation masks (with an isosurface). Writes MetaImage (.mha) or NRRD:
    /// a session's board frame as 3D Slicer's RAS (as the OpenIGTLink stream declares it), a PLUS
    /// sequence's reference frame as PLUS writes it (LPS).
    Reconstruct(ReconstructArgs),
    /// Compound frames as they arrive from an OpenIGTLink server (the edge's `run` or
    /// `igtl-replay`, or PLUS): every IMAGE is placed by its own matrix into a volume that grows
    /// with the scan. SIGUSR1 writes a snapshot (DIR/snapshot-NNN.nrrd); the final volume
    /// (DIR/volume.nrrd) is written when the server closes the stream or on SIGINT/SIGTERM.
    /// With --web, the bedside view: a page any browser opens, showing the tracking, the sweep,
    /// the coverage and slices of the volume as the scan goes on, with Record and Snapshot; each
    /// slice update's latency from frame to screen is written to DIR/view-latency-ms.txt.
    Live {
        /// host:port of the OpenIGTLink server.
        #[arg(long, default_value = "127.0.0.1:18944")]
        connect: String,
        #[arg(long)]
        out: PathBuf,
        /// Voxel size, mm.
        #[arg(long, default_value_t = 0.25)]
        spacing: f64,
        #[arg(long, value_enum, default_value = "linear")]
        interpolation: InterpolationArg,
        /// A fixed grid, as PLUS's live reconstruction takes OutputOrigin (mm, the position of
        /// voxel 0 0 0 in the reference frame) with --output-extent; pixels outside it are left out.
        #[arg(long, num_args = 3, value_names = ["X", "Y", "Z"], allow_negative_numbers = true, requires = "output_extent")]
        output_origin: Option<Vec<f64>>,
        /// PLUS's OutputExtent: first and last voxel index on each axis (I0 I1 J0 J1 K0 K1).
        #[arg(long, num_args = 6, value_names = ["I0", "I1", "J0", "J1", "K0", "K1"], allow_negative_numbers = true, requires = "output_origin")]
        output_extent: Option<Vec<i64>>,
        /// Where a frame lies: the IMAGE's own matrix; the ImageToReference TRANSFORM sent
        /// with it (same timestamp); or the image pose of the same capture time from the serial
        /// pose link (`--serial`). With the last two the IMAGE gives only the pixel spacing.
        #[arg(long, value_enum, default_value = "image")]
        placement: Placement,
        /// The serial pose link's port (`sonotrack-edge run --serial`, `serial-replay`), for
        /// `--placement serial`.
        #[arg(long)]
        serial: Option<PathBuf>,
        #[arg(long, default_value_t = 115_200)]
        baud: u32,
        /// Serve the bedside view here: a page any browser opens (tracking, sweep speed,
        /// coverage, slices of the volume, Record and Snapshot buttons). Loopback unless an
        /// address is given, e.g. 0.0.0.0:8080 to serve a tablet on the unit's network. Messages:
        /// host/web/PROTOCOL.md.
        #[arg(long, num_args = 0..=1, default_missing_value = "127.0.0.1:8080", value_name = "ADDR:PORT")]
        web: Option<String>,
        /// The region of interest whose share reached the bedside view shows: two corners, mm,
        /// in the stream's reference frame. Default: the fixed grid, if one is given.
        #[arg(long, num_args = 6, value_names = ["X0", "Y0", "Z0", "X1", "Y1", "Z1"], allow_negative_numbers = true)]
        roi: Option<Vec<f64>>,
    },
    /// Score a tracked simulated session (the output of `sonotrack-edge process`, or a
    /// recording of `sonotrack-edge run`) against its ground truth with the paper's metrics: the
    /// US image centre's trajectory (MAE, FDR, ADR, MD, AD, HD_traj) and the vessels reconstructed
    /// from the simulator's masks with the edge's poses against the same with the true poses
    /// (HD_surf, Chamfer, Dice, Jaccard).
    Eval {
        /// One or more tracked sessions; with several, a summary over all of them at the end
        /// (and per-session folders under --out-dir and --report).
        #[arg(required = true)]
        sessions: Vec<PathBuf>,
        /// Voxel size, mm.
        #[arg(long, default_value_t = 0.25)]
        spacing: f64,
        /// Also write both vessel volumes (NRRD) and surfaces (STL, PLY) here.
        #[arg(long)]
        out_dir: Option<PathBuf>,
        /// Also write an HTML report with figures here (index.html).
        #[arg(long)]
        report: Option<PathBuf>,
        /// One JSON object instead of text.
        #[arg(long)]
        json: bool,
        #[arg(long, default_value_t = 2)]
        threads: usize,
    },
}

/// What comes in while `live` runs, from the OpenIGTLink server and the serial link.
enum Incoming {
    Message(std::time::Instant, [u8; sonotrack_shared::igtl::HEADER_SIZE], Vec<u8>),
    /// The server's stream ended (closed, or a message cut short: the reason).
    Ended(Option<String>),
    Pose(sonotrack_shared::wire::ImagePose),
    /// The serial port failed (unplugged): the reason.
    SerialFailed(String),
}

/// Messages from the server and the serial link that may wait for the loop.
const LIVE_QUEUE: usize = 512;

/// How long a frame waits for its pose from the serial link.
const POSE_PATIENCE: std::time::Duration = std::time::Duration::from_millis(500);

/// How `live` places and compounds what comes in.
struct LiveOptions<'a> {
    spacing: f64,
    interpolation: InterpolationArg,
    grid: Option<sonotrack_host::compound::Grid>,
    placement: Placement,
    serial: Option<(&'a std::path::Path, u32)>,
    view: Option<sonotrack_host::live_view::LiveViewConfig>,
}

fn live(connect: &str, out: &std::path::Path, options: LiveOptions) -> Result<(), String> {
    let LiveOptions { spacing, interpolation, grid, placement, serial, view } = options;
    use sonotrack_shared::igtl;
    use sonotrack_shared::wire::{FrameDecoder, LinkStats, Message};
    use std::io::Read;
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::{Arc, Mutex};
    if !(spacing > 0.0) {
        return Err(format!("--spacing {spacing}: a positive voxel size in mm"));
    }
    if (placement == Placement::Serial) != serial.is_some() {
        return Err("--placement serial and --serial PORT go together: the serial link gives the poses".into());
    }
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let (snap, stop) = (Arc::new(AtomicBool::new(false)), Arc::new(AtomicBool::new(false)));
    signal_hook::flag::register(signal_hook::consts::SIGUSR1, snap.clone()).map_err(|e| e.to_string())?;
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, stop.clone()).map_err(|e| e.to_string())?;
    }
    // Bound before anything else, so an address that cannot be had fails the command at once.
    let mut view = view.map(sonotrack_host::live_view::LiveView::start).transpose()?;
    if let Some(v) = &view {
        eprintln!("bedside view on http://{}/", v.local_addr());
    }
    // Bounded: a loop held up (a snapshot of a large volume being written) has messages wait
    // here up to a few seconds of a 30 frames/s stream; past that they are dropped and counted,
    // never queued without end.
    let (tx, rx) = std::sync::mpsc::sync_channel::<Incoming>(LIVE_QUEUE);
    // Messages dropped, and of them IMAGEs (frames lost), and serial poses.
    let dropped = Arc::new([(); 3].map(|_| std::sync::atomic::AtomicU64::new(0)));
    let link_stats = Arc::new(Mutex::new(LinkStats::default()));
    if let Some((path, baud)) = serial {
        let mut port = serialport::new(path.to_string_lossy(), baud)
            .timeout(std::time::Duration::from_millis(100))
            .open()
            .map_err(|e| format!("serial port {}: {e}", path.display()))?;
        let (tx, stats, name, dropped_poses) = (tx.clone(), link_stats.clone(), path.display().to_string(), dropped.clone());
        std::thread::spawn(move || {
            let (mut decoder, mut buf) = (FrameDecoder::new(), [0u8; 256]);
            loop {
                let n = match port.read(&mut buf) {
                    Ok(n) => n,
                    Err(e) if matches!(e.kind(), std::io::ErrorKind::TimedOut | std::io::ErrorKind::Interrupted) => 0,
                    Err(e) => {
                        let _ = tx.send(Incoming::SerialFailed(format!("serial port {name}: {e}")));
                        return;
                    }
                };
                for &b in &buf[..n] {
                    if let Some(Ok(Message::ImagePose(p))) = decoder.push(b) {
                        match tx.try_send(Incoming::Pose(p)) {
                            Ok(()) => {}
                            Err(std::sync::mpsc::TrySendError::Full(_)) => {
                                dropped_poses[2].fetch_add(1, Ordering::Relaxed);
                            }
                            Err(std::sync::mpsc::TrySendError::Disconnected(_)) => return,
                        }
                    }
                }
                *stats.lock().expect("the link's counters") = decoder.stats;
            }
        });
    }
    let mut stream = std::net::TcpStream::connect(connect).map_err(|e| format!("OpenIGTLink server {connect}: {e}"))?;
    eprintln!("connected to {connect}");
    // The socket is read on its own thread, so a signal is seen while the server is quiet.
    let dropped_messages = dropped.clone();
    std::thread::spawn(move || loop {
        let mut header = [0u8; igtl::HEADER_SIZE];
        if stream.read_exact(&mut header).is_err() {
            let _ = tx.send(Incoming::Ended(None));
            break;
        }
        // The stream cannot be followed past a header whose size is refused.
        let size = match igtl::checked_body_size(&header) {
            Ok(n) => n,
            Err(e) => {
                let _ = tx.send(Incoming::Ended(Some(e.to_string())));
                break;
            }
        };
        let mut body = vec![0u8; size];
        if let Err(e) = stream.read_exact(&mut body) {
            let _ = tx.send(Incoming::Ended(Some(format!("a message cut short: {e}"))));
            break;
        }
        match tx.try_send(Incoming::Message(std::time::Instant::now(), header, body)) {
            Ok(()) => {}
            Err(std::sync::mpsc::TrySendError::Full(_)) => {
                dropped_messages[0].fetch_add(1, Ordering::Relaxed);
                if header[2..14].starts_with(b"IMAGE\0") {
                    dropped_messages[1].fetch_add(1, Ordering::Relaxed);
                }
            }
            Err(std::sync::mpsc::TrySendError::Disconnected(_)) => break,
        }
    });
    let interpolation = match interpolation {
        InterpolationArg::Nn => sonotrack_host::plus::Interpolation::NearestNeighbor,
        InterpolationArg::Linear => sonotrack_host::plus::Interpolation::Linear,
    };
    let mut volume = match grid {
        Some(g) => sonotrack_host::live::LiveVolume::on_grid(g, interpolation),
        None => sonotrack_host::live::LiveVolume::new(spacing, interpolation),
    };
    let (mut lags_ms, mut skipped, mut snapshots) = (Vec::new(), 0usize, 0usize);
    let (mut pose_invalid, mut pose_missing) = (0usize, 0usize);
    let mut image_to_reference: Option<(i64, [[f64; 4]; 4])> = None;
    let mut matcher = sonotrack_host::live::PoseMatcher::<(std::time::Instant, sonotrack_shared::Nanos, igtl::ReceivedImage)>::default();
    let mut received = 0u64;
    let mut tracking_unreadable = false;
    let bar = indicatif::ProgressBar::new_spinner();
    bar.set_style(indicatif::ProgressStyle::with_template("{spinner} {msg}").unwrap());
    let write = |path: &std::path::Path, v: &sonotrack_host::live::LiveVolume| -> Result<bool, String> {
        let Some((g, values)) = v.snapshot() else { return Ok(false) };
        // The IMAGE matrices' coordinates, which OpenIGTLink declares RAS (the edge's board).
        sonotrack_host::metaimage::write_nrrd(path, g.dims, g.spacing, g.origin, ReferenceSpace::Ras, &values)
            .map_err(|e| e.to_string())?;
        Ok(true)
    };
    // A frame placed by `pose` (reference from image, mm), the pixel spacing from its own matrix.
    let with_spacing = |image: &igtl::ReceivedImage, pose: nalgebra::Matrix4<f64>| {
        let t = nalgebra::Matrix4::from_fn(|r, c| image.t_reference_pixel[r][c]);
        let (sx, sy) = (t.fixed_view::<3, 1>(0, 0).norm(), t.fixed_view::<3, 1>(0, 1).norm());
        pose * nalgebra::Matrix4::new_nonuniform_scaling(&nalgebra::Vector3::new(sx, sy, 1.0))
    };
    let mut compound_cpu = std::time::Duration::ZERO;
    let mut add = |volume: &mut sonotrack_host::live::LiveVolume,
                   view: &mut Option<sonotrack_host::live_view::LiveView>,
                   arrived: std::time::Instant,
                   stamp: sonotrack_shared::Nanos,
                   image: &igtl::ReceivedImage,
                   t| {
        let frame =
            sonotrack_host::compound::Frame { pixels: &image.pixels, width: image.width, height: image.height, t_reference_pixel: t };
        let cpu = sonotrack_host::web::thread_cpu_time();
        let added = volume.add(&frame);
        compound_cpu += sonotrack_host::web::thread_cpu_time().saturating_sub(cpu);
        match added {
            Err(e) => say(&bar, format!("an IMAGE ({}x{}) not compounded: {e}", image.width, image.height)),
            Ok(()) => {
                if let Some(Err(e)) = view.as_mut().map(|v| v.frame(arrived, stamp, &image.pixels, image.width, image.height, &t)) {
                    say(&bar, e);
                }
            }
        }
        lags_ms.push(arrived.elapsed().as_secs_f64() * 1e3);
        bar.set_message(format!("{} frames, {:.0} MiB", volume.frames, volume.bytes() as f64 / 1048576.0));
        bar.tick();
    };
    loop {
        if snap.swap(false, Ordering::Relaxed) {
            let p = out.join(format!("snapshot-{snapshots:03}.nrrd"));
            if write(&p, &volume)? {
                say(&bar, format!("snapshot {} ({} frames)", p.display(), volume.frames));
                snapshots += 1;
            }
        }
        if stop.load(Ordering::Relaxed) {
            break;
        }
        if let Some(v) = &mut view {
            let counts = sonotrack_host::live_view::LoopCounts {
                compounded: volume.frames as u64,
                // A frame dropped in the queue was received, and skipped.
                received: received + dropped[1].load(Ordering::Relaxed),
                skipped: (skipped + volume.refused) as u64 + dropped[1].load(Ordering::Relaxed),
            };
            v.tick(&volume, counts, |p| write(p, &volume));
        }
        let gave_up = matcher.give_up(std::time::Instant::now(), Some(POSE_PATIENCE)).len();
        (skipped, pose_missing) = (skipped + gave_up, pose_missing + gave_up);
        // The view's status and slices are due several times a second.
        let wait = std::time::Duration::from_millis(if view.is_some() { 10 } else { 100 });
        let (arrived, header, body) = match rx.recv_timeout(wait) {
            Ok(Incoming::Message(arrived, header, body)) => (arrived, header, body),
            Ok(Incoming::Pose(p)) => {
                for ((arrived, stamp, image), pose) in matcher.pose(p) {
                    match pose {
                        Some(pose) => add(&mut volume, &mut view, arrived, stamp, &image, with_spacing(&image, pose.to_homogeneous())),
                        None => (skipped, pose_invalid) = (skipped + 1, pose_invalid + 1),
                    }
                }
                continue;
            }
            // The volume so far is still written: nothing compounded is lost with the stream.
            Ok(Incoming::Ended(why)) => {
                if let Some(e) = why {
                    say(&bar, format!("{connect}: {e}; the stream ended there"));
                }
                break;
            }
            Ok(Incoming::SerialFailed(e)) => {
                say(&bar, format!("{e}; frames are no longer placed"));
                continue;
            }
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => continue,
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => break,
        };
        let m = match igtl::parse(&header, &body) {
            Ok(m) => m,
            Err(e) => {
                skipped += 1;
                say(&bar, format!("{connect}: {e}; message skipped"));
                continue;
            }
        };
        if m.kind == "TRANSFORM" && m.device == "ImageToReference" {
            if let Ok(t) = igtl::parse_transform(&header, &body) {
                image_to_reference = Some((m.stamp, t));
            }
            continue;
        }
        if m.kind == "STRING" && m.device == "TrackingState" {
            let state = igtl::parse_string(&header, &body).map_err(|e| e.to_string());
            if let Some(Err(e)) = view.as_mut().map(|v| state.and_then(|s| v.tracking(&s))) {
                // Said once: a sender that garbles them garbles every one.
                if !tracking_unreadable {
                    say(&bar, format!("{connect}: {e}; tracking states are not shown"));
                    tracking_unreadable = true;
                }
            }
            continue;
        }
        if m.kind != "IMAGE" {
            continue;
        }
        received += 1;
        // The edge's latency, where it shares this machine's clock (its written time is on the
        // edge's CLOCK_MONOTONIC): a value outside 0..5 s says it does not.
        if let (Some(v), Some(written)) = (&mut view, m.metadata.iter().find(|(k, _)| k == "sonotrack_written_ns")) {
            if let Ok(written) = written.1.parse::<i64>() {
                let ms = monotonic_ns().checked_sub(written).map_or(f64::NAN, |d| d as f64 * 1e-6);
                if (0.0..5000.0).contains(&ms) {
                    v.edge_latency(ms);
                }
            }
        }
        let image = match igtl::parse_image(&header, &body) {
            Ok(i) => i,
            Err(e) => {
                skipped += 1;
                say(&bar, format!("{connect}: IMAGE {}: {e}; skipped", m.device));
                continue;
            }
        };
        match placement {
            Placement::Image => {
                let t = nalgebra::Matrix4::from_fn(|r, c| image.t_reference_pixel[r][c]);
                add(&mut volume, &mut view, arrived, m.stamp, &image, t);
            }
            // The pose from the TRANSFORM of the same instant.
            Placement::Transform => match image_to_reference.filter(|(stamp, _)| *stamp == m.stamp) {
                Some((_, pose)) => add(
                    &mut volume,
                    &mut view,
                    arrived,
                    m.stamp,
                    &image,
                    with_spacing(&image, nalgebra::Matrix4::from_fn(|r, c| pose[r][c])),
                ),
                None => skipped += 1,
            },
            // Its patience runs from now, not from its arrival: a frame that waited in the queue
            // behind a snapshot has its pose right behind it there.
            Placement::Serial => match matcher.frame(std::time::Instant::now(), m.stamp, (arrived, m.stamp, image)) {
                Some(((arrived, stamp, image), Some(pose))) => {
                    add(&mut volume, &mut view, arrived, stamp, &image, with_spacing(&image, pose.to_homogeneous()))
                }
                Some((_, None)) => (skipped, pose_invalid) = (skipped + 1, pose_invalid + 1),
                None => {}
            },
        }
    }
    // What was dropped while the loop ran (not what comes while the volume is written).
    let dropped_at_end = dropped.each_ref().map(|d| d.load(Ordering::Relaxed));
    // Frames still waiting for a pose get none.
    let gave_up = matcher.give_up(std::time::Instant::now(), None).len();
    (skipped, pose_missing) = (skipped + gave_up, pose_missing + gave_up);
    bar.finish_and_clear();
    let final_path = out.join("volume.nrrd");
    let wrote = write(&final_path, &volume)?;
    lags_ms.sort_by(f64::total_cmp);
    let q = |p: f64| sonotrack_shared::stats::quantile_of_sorted(&lags_ms, p);
    println!(
        "{}: {} frames compounded ({} skipped), {} messages dropped (the compounding fell behind; {} IMAGEs, {} serial poses), {} snapshots; lag from arrival to compounded p50 {:.2} ms, p99 {:.2} ms, max {:.2} ms",
        if wrote { final_path.display().to_string() } else { "no volume (no frame came)".into() },
        volume.frames,
        skipped + volume.refused,
        dropped_at_end[0] + dropped_at_end[2],
        dropped_at_end[1],
        dropped_at_end[2],
        snapshots,
        q(0.5),
        q(0.99),
        lags_ms.last().copied().unwrap_or(f64::NAN)
    );
    if let Some(v) = view {
        let r = v.finish()?;
        // Every slices message's latency, for a closer look than p50 and p99 (the benchmark's
        // histogram).
        let log = out.join("view-latency-ms.txt");
        let text: String = r.latencies_ms.iter().map(|ms| format!("{ms:.3}\n")).collect();
        std::fs::write(&log, text).map_err(|e| format!("{}: {e}", log.display()))?;
        let mut l = r.latencies_ms.clone();
        l.sort_by(f64::total_cmp);
        let q = |p: f64| if l.is_empty() { f64::NAN } else { sonotrack_shared::stats::quantile_of_sorted(&l, p) };
        let share = |d: std::time::Duration| 100.0 * d.as_secs_f64() / r.wall.as_secs_f64().max(1e-9);
        println!(
            "bedside view: {} pages served, {} clients ({} closed, {} connected at the end); {} statuses ({} dropped), {} slices sent ({} not sent: the page was still drawing); \
             arrival to screen p50 {:.1} ms, p99 {:.1} ms over {} slices (frames arrived every {:.1} ms); view CPU {:.1} % of one core, compounding {:.1} %; {} frames left out of recordings; recordings: {}",
            r.pages_served,
            r.clients,
            r.pages_closed,
            r.pages_at_end,
            r.statuses,
            r.status_dropped,
            r.slices_sent,
            r.slices_not_sent,
            q(0.5),
            q(0.99),
            l.len(),
            r.frame_interval_ms.unwrap_or(f64::NAN),
            share(r.cpu),
            share(compound_cpu),
            r.frames_not_recorded,
            if r.recordings.is_empty() { "none".into() } else { r.recordings.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ") }
        );
    }
    if serial.is_some() {
        let s = *link_stats.lock().expect("the link's counters");
        println!(
            "serial link: {} messages, {} damaged frames ({} bytes dropped); {} frames with an invalid pose, {} with none within {} ms",
            s.messages,
            s.damaged(),
            s.bytes_discarded,
            pose_invalid,
            pose_missing,
            POSE_PATIENCE.as_millis()
        );
    }
    Ok(())
}

/// This machine's CLOCK_MONOTONIC, ns: the clock the edge stamps frames on.
fn monotonic_ns() -> i64 {
    let mut t = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes one timespec through a valid pointer.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut t) };
    t.tv_sec * 1_000_000_000 + t.tv_nsec
}

/// Opens a session for streaming: its summary (a file without one, cut short, is read once
/// through, with a spinner); its frames are then read pass by pass, each with its progress bar.
fn open_session(path: &std::path::Path) -> Result<SessionReader, String> {
    let bar = indicatif::ProgressBar::new_spinner();
    bar.set_message(format!("opening {}", path.display()));
    bar.enable_steady_tick(std::time::Duration::from_millis(120));
    let s = SessionReader::open(path).map_err(|e| e.to_string());
    bar.finish_and_clear();
    if let Ok(s) = &s {
        if let Some(damage) = s.damage() {
            tracing::warn!("damaged recording: {damage}; using the complete chunks before it");
        }
    }
    s
}

fn eval(
    session: &std::path::Path,
    spacing: f64,
    out_dir: Option<&std::path::Path>,
    report: Option<&std::path::Path>,
    json: bool,
    threads: usize,
) -> Result<sonotrack_host::surface::ReconstructionMetrics, String> {
    if !(spacing > 0.0) {
        return Err(format!("--spacing {spacing}: a positive voxel size in mm"));
    }
    let s = open_session(session)?;
    let ev = sonotrack_host::evaluate::evaluate(&s, spacing, threads)?;
    if let Some(dir) = out_dir {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let g = ev.grid;
        for (name, (volume, mesh)) in [("edge", &ev.edge), ("truth", &ev.truth)] {
            let io = |p: std::path::PathBuf, r: std::io::Result<()>| r.map_err(|e| format!("{}: {e}", p.display()));
            let nrrd = dir.join(format!("vessels_{name}.nrrd"));
            sonotrack_host::metaimage::write_nrrd(&nrrd, g.dims, g.spacing, g.origin, ReferenceSpace::Ras, &volume.values)
                .map_err(|e| e.to_string())?;
            io(dir.join(format!("vessels_{name}.stl")), mesh.write_stl(&dir.join(format!("vessels_{name}.stl")), ReferenceSpace::Ras))?;
            io(dir.join(format!("vessels_{name}.ply")), mesh.write_ply(&dir.join(format!("vessels_{name}.ply")), ReferenceSpace::Ras))?;
        }
    }
    if let Some(dir) = report {
        let bmode = sonotrack_host::evaluate::bmode_volume(&s, &ev.grid, threads)?;
        let bar = indicatif::ProgressBar::new_spinner();
        bar.set_message("drawing the report");
        bar.enable_steady_tick(std::time::Duration::from_millis(120));
        let page = sonotrack_host::report::write(dir, &session.display().to_string(), &ev, &bmode)?;
        bar.finish_and_clear();
        eprintln!("report: {}", page.display());
    }
    let t = &ev.trajectory;
    let r = &ev.reconstruction;
    if json {
        let v = serde_json::json!({
            "session": session.display().to_string(),
            "frames": {"truth": ev.frames_true, "edge": ev.frames_edge},
            "trajectory": {"mae": t.mae, "fdr_percent": t.fdr_percent, "adr_percent": t.adr_percent, "md_mm": t.md_mm, "ad_mm": t.ad_mm, "hd_traj_mm": t.hd_traj_mm},
            "reconstruction": r,
        });
        println!("{v}");
        return Ok(*r);
    }
    println!(
        "{}: {} frames with true poses, {} with the edge's; grid {}x{}x{} at {spacing} mm",
        session.display(),
        ev.frames_true,
        ev.frames_edge,
        ev.grid.dims[0],
        ev.grid.dims[1],
        ev.grid.dims[2]
    );
    println!("trajectory of the image centre: MAE x {:.3} y {:.3} z {:.3} mm, roll {:.3} pitch {:.3} yaw {:.3} deg; FDR {:.2} %, ADR {:.2} %, MD {:.3} mm, AD {:.3} mm, HD_traj {:.3} mm",
        t.mae[0], t.mae[1], t.mae[2], t.mae[3], t.mae[4], t.mae[5], t.fdr_percent, t.adr_percent, t.md_mm, t.ad_mm, t.hd_traj_mm);
    println!(
        "vessels: HD_surf {:.3} mm, Chamfer {:.3} mm, Dice {:.4}, Jaccard {:.4} ({} voxels with the edge's poses, {} with the true ones)",
        r.hd_surf_mm, r.chamfer_mm, r.dice, r.jaccard, r.voxels_predicted, r.voxels_reference
    );
    Ok(*r)
}

/// `eval` over several sessions: each as alone, then the medians and ranges, and the issue's
/// goals (Dice at least 0.90, HD_surf at most 1.0 mm) counted.
fn eval_all(
    sessions: &[PathBuf],
    spacing: f64,
    out_dir: Option<&std::path::Path>,
    report: Option<&std::path::Path>,
    json: bool,
    threads: usize,
) -> Result<(), String> {
    let sub = |dir: Option<&std::path::Path>, s: &std::path::Path| -> Option<PathBuf> {
        dir.map(|d| if sessions.len() > 1 { d.join(s.file_stem().unwrap_or_default()) } else { d.to_path_buf() })
    };
    let mut all = Vec::new();
    for s in sessions {
        all.push(eval(s, spacing, sub(out_dir, s).as_deref(), sub(report, s).as_deref(), json, threads)?);
    }
    if all.len() > 1 && !json {
        let stat = |f: &dyn Fn(&sonotrack_host::surface::ReconstructionMetrics) -> f64| {
            let mut v: Vec<f64> = all.iter().map(f).collect();
            v.sort_by(f64::total_cmp);
            (sonotrack_shared::stats::quantile_of_sorted(&v, 0.5), v[0], v[v.len() - 1])
        };
        println!("\nover {} sessions (median, min, max):", all.len());
        for (name, (m, lo, hi)) in [
            ("Dice", stat(&|r| r.dice)),
            ("Jaccard", stat(&|r| r.jaccard)),
            ("HD_surf mm", stat(&|r| r.hd_surf_mm)),
            ("Chamfer mm", stat(&|r| r.chamfer_mm)),
        ] {
            println!("  {name:<11} {m:.4}  {lo:.4}  {hi:.4}");
        }
        let n = all.len();
        println!(
            "  Dice >= 0.90 in {} of {n}; HD_surf <= 1.0 mm in {} of {n}",
            all.iter().filter(|r| r.dice >= 0.90).count(),
            all.iter().filter(|r| r.hd_surf_mm <= 1.0).count()
        );
    }
    Ok(())
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Placement {
    Image,
    Transform,
    Serial,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum Poses {
    Edge,
    Gt,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum InterpolationArg {
    Nn,
    Linear,
}

#[derive(clap::Args)]
struct ReconstructArgs {
    /// The PLUS device-set XML (CoordinateDefinitions and VolumeReconstruction).
    #[arg(long, requires = "sequence", conflicts_with = "session")]
    plus_config: Option<PathBuf>,
    /// The PLUS tracked sequence (.igs.mha).
    #[arg(long, requires = "plus_config")]
    sequence: Option<PathBuf>,
    /// The importance mask (8-bit grey PNG of the frames' size) for CompoundingMode="IMPORTANCE_MASK",
    /// in place of the device set's ImportanceMaskFilename (as PLUS's VolumeReconstructor takes it).
    #[arg(long, requires = "plus_config")]
    importance_mask_file: Option<PathBuf>,
    /// Or a sonotrack session (.mcap): its US frames with the edge's or the true poses.
    #[arg(long, requires = "spacing")]
    session: Option<PathBuf>,
    /// With --session: the edge's poses (/sonotrack/image_pose) or the simulator's truth.
    #[arg(long, value_enum, default_value = "edge")]
    poses: Poses,
    /// With --session: the voxel size, mm (never changed behind your back).
    #[arg(long)]
    spacing: Option<f64>,
    /// With --session: nearest neighbour or trilinear.
    #[arg(long, value_enum, default_value = "linear")]
    interpolation: InterpolationArg,
    /// With --session: fill holes with PLUS's STICK kernel (length limit 9 voxels).
    #[arg(long)]
    fill_holes: bool,
    /// With --session: compound segmentation masks instead of the B-mode: `gt` (the
    /// simulator's /gt/us_label) or a folder of NNNNNN.png (8-bit, 255 inside, named by the
    /// US frame's sequence number).
    #[arg(long)]
    labels: Option<String>,
    /// Also write the isosurface at half the mask level (127.5) as STL (.stl) or PLY (.ply).
    #[arg(long)]
    surface: Option<PathBuf>,
    /// .mha (MetaImage) or .nrrd.
    #[arg(long)]
    out: PathBuf,
    /// Threads (the volume is the same for any number).
    #[arg(long, default_value_t = 2)]
    threads: usize,
}

fn reconstruct(a: &ReconstructArgs) -> Result<(), String> {
    use sonotrack_host::plus::{HoleFilling, Interpolation, PlusConfig, TrackedSequence};
    let begun = std::time::Instant::now();
    // PLUS's reference frame is written as PLUS writes it (LPS physical); a session's board is RAS.
    let (r, read_s, space) = match (a.plus_config.as_deref(), a.sequence.as_deref(), a.session.as_deref()) {
        (Some(config), Some(sequence), None) => {
            let mut config = PlusConfig::read(config).map_err(|e| e.to_string())?;
            if let Some(mask) = &a.importance_mask_file {
                config.reconstruction.importance_mask = Some(mask.clone());
            }
            let seq = TrackedSequence::read(sequence).map_err(|e| e.to_string())?;
            if seq.width * seq.height == 0 {
                return Err(format!("{}: frames without images (a tracker buffer): nothing to reconstruct", sequence.display()));
            }
            let read_s = begun.elapsed().as_secs_f64();
            let space = seq.reference_space.unwrap_or(ReferenceSpace::Lps);
            (sonotrack_host::reconstruct::reconstruct(&seq, &config, a.threads).map_err(|e| e.to_string())?, read_s, space)
        }
        (None, None, Some(session)) => {
            use sonotrack_host::session::{FrameBounds, FrameStream, PoseSource, StreamCompounder};
            use sonotrack_shared::session::topics;
            let spacing = a.spacing.filter(|s| *s > 0.0).ok_or("--spacing: a positive voxel size in mm")?;
            let s = open_session(session)?;
            let source = match a.poses {
                Poses::Edge => PoseSource::Edge,
                Poses::Gt => PoseSource::GroundTruth,
            };
            let image_topic = if a.labels.as_deref() == Some("gt") { topics::GT_US_LABEL } else { topics::US_IMAGE };
            let masks = a.labels.as_deref().filter(|l| *l != "gt").map(std::path::Path::new);
            let mask_of = |dir: &std::path::Path, sequence: u32| dir.join(format!("{sequence:06}.png"));
            let e = |x: sonotrack_shared::session::SessionError| x.to_string();
            // The first pass: the frames' extent (the grid), from their poses.
            let (mut bounds, mut without_pose, mut missing) = (FrameBounds::default(), 0usize, 0usize);
            for f in FrameStream::new(&s, image_topic, &[source], "reconstruct: the frames' extent").map_err(e)? {
                let f = f.map_err(e)?;
                match &f.poses[0] {
                    None => without_pose += 1,
                    // A frame without its mask is left out, as one without a pose.
                    Some(_) if masks.is_some_and(|d| std::fs::File::open(mask_of(d, f.sequence)).is_err()) => missing += 1,
                    Some((_, m)) => bounds.add(f.width, f.height, m),
                }
            }
            if let Some(dir) = a.labels.as_deref().filter(|l| *l != "gt") {
                if bounds.frames() == 0 {
                    return Err(format!("{dir}: no mask for any US frame (expected NNNNNN.png by sequence number)"));
                }
                eprintln!("{dir}: masks for {} frames, {} frames without one left out", bounds.frames(), missing);
            }
            let grid = bounds.grid([spacing; 3]).ok_or_else(|| format!("{}: no frames to compound", session.display()))?;
            let interpolation = match a.interpolation {
                InterpolationArg::Nn => Interpolation::NearestNeighbor,
                InterpolationArg::Linear => Interpolation::Linear,
            };
            let read_s = begun.elapsed().as_secs_f64();
            // The second pass: the frames pasted as they come.
            let mut volume = StreamCompounder::new(grid, interpolation, a.threads)?;
            for f in FrameStream::new(&s, image_topic, &[source], "reconstruct: compounding").map_err(e)? {
                let f = f.map_err(e)?;
                let Some((_, m)) = &f.poses[0] else { continue };
                match masks {
                    Some(dir) => {
                        let mask =
                            sonotrack_host::session::read_mask(&mask_of(dir, f.sequence), f.width, f.height).map_err(|e| e.to_string())?;
                        if let Some(mask) = mask {
                            volume.add(&mask, f.width, f.height, *m);
                        }
                    }
                    None => volume.add(&f.pixels, f.width, f.height, *m),
                }
            }
            let frames_used = volume.frames();
            let mut volume = volume.finish();
            let voxels_hit = volume.hit.count();
            let holes_filled = match a.fill_holes {
                true => sonotrack_host::compound::fill_holes(&mut volume, &[HoleFilling::Stick { length_limit: 9, sticks_to_use: 1 }]),
                false => 0,
            };
            let r = sonotrack_host::reconstruct::Reconstruction {
                grid,
                values: volume.values,
                float_values: None,
                reached: volume.hit,
                frames_used,
                frames_skipped: without_pose + missing,
                voxels_hit,
                holes_filled,
            };
            (r, read_s, ReferenceSpace::Ras)
        }
        _ => return Err("reconstruct: give --plus-config and --sequence, or --session and --spacing".into()),
    };
    let out = a.out.as_path();
    let s = begun.elapsed().as_secs_f64() - read_s;
    let g = r.grid;
    match (out.extension().and_then(|e| e.to_str()), &r.float_values) {
        (Some("nrrd"), None) => sonotrack_host::metaimage::write_nrrd(out, g.dims, g.spacing, g.origin, space, &r.values),
        (Some("nrrd"), Some(_)) => return Err(format!("{}: a float volume is written as .mha", out.display())),
        (_, Some(floats)) => sonotrack_host::metaimage::MetaImage::write_float_volume(out, g.dims, g.spacing, g.origin, space, floats),
        (_, None) => sonotrack_host::metaimage::MetaImage::write_volume_in(out, g.dims, g.spacing, g.origin, space, &r.values),
    }
    .map_err(|e| e.to_string())?;
    if let Some(path) = a.surface.as_deref() {
        let values: Vec<f32> = match &r.float_values {
            Some(floats) => floats.clone(),
            None => r.values.iter().map(|&v| v as f32).collect(),
        };
        // Only where frames reached (or holes were filled): a gap is not a border.
        let known = sonotrack_host::compound::VoxelMask::from_fn(values.len(), |i| r.reached.get(i) || values[i] > 0.0);
        let mesh = sonotrack_host::surface::isosurface(&g, &values, 127.5, Some(&known));
        match path.extension().and_then(|e| e.to_str()) {
            Some("ply") => mesh.write_ply(path, space),
            _ => mesh.write_stl(path, space),
        }
        .map_err(|e| format!("{}: {e}", path.display()))?;
        println!("{}: {} triangles", path.display(), mesh.triangles.len());
    }
    println!(
        "{}: {} frames ({} left out: no valid pose or image), {}x{}x{} voxels at {:?} mm, origin {:.4?}; {} voxels reached, {} holes filled; read {:.2} s, compounded {:.3} s",
        out.display(),
        r.frames_used,
        r.frames_skipped,
        g.dims[0],
        g.dims[1],
        g.dims[2],
        g.spacing,
        g.origin,
        r.voxels_hit,
        r.holes_filled,
        read_s,
        s
    );
    Ok(())
}

/// A pose topic streamed as (stamp, pose), as far as the recording is intact.
fn pose_stream(s: &SessionReader, topic: &str) -> Result<impl Iterator<Item = Result<(i64, nalgebra::Isometry3<f64>), String>>, String> {
    let poses = sonotrack_host::session::intact_messages::<PoseStamped>(s, topic).map_err(|e| e.to_string())?;
    Ok(poses.map(|r| r.map(|(_, p)| (p.header.stamp, p.pose)).map_err(|e| e.to_string())))
}

/// A pose topic whole, sorted by stamp: for topics whose stamps are out of file order.
fn poses(s: &SessionReader, topic: &str) -> Result<Vec<(i64, nalgebra::Isometry3<f64>)>, String> {
    let mut v = pose_stream(s, topic)?.collect::<Result<Vec<_>, String>>()?;
    v.sort_by_key(|p| p.0);
    Ok(v)
}

/// [`pair_by_time`] over two streams read side by side, each in stamp order: the estimates around
/// the reference's stamp are all that is held. `None` when a stream turns out not to be in stamp
/// order (then both are read whole and sorted).
fn pair_streams(
    s: &SessionReader,
    reference: &str,
    estimate: &str,
    max_gap_ns: i64,
    pairs: &mut sonotrack_host::evaluate::TrajectoryPairs,
) -> Result<Option<usize>, String> {
    let bar = sonotrack_host::session::pass_bar(s.count(reference), "trajectory-metrics: pairing");
    let mut est = pose_stream(s, estimate)?;
    let mut last_estimate = i64::MIN;
    let mut next_estimate = || -> Result<Option<Option<(i64, nalgebra::Isometry3<f64>)>>, String> {
        match est.next().transpose()? {
            Some(p) if p.0 < last_estimate => Ok(None),
            Some(p) => {
                last_estimate = p.0;
                Ok(Some(Some(p)))
            }
            None => Ok(Some(None)),
        }
    };
    let (mut a, mut b) = (None, None);
    for slot in [&mut a, &mut b] {
        match next_estimate()? {
            Some(p) => *slot = p,
            None => return Ok(None),
        }
    }
    let (mut unmatched, mut last_reference) = (0, i64::MIN);
    for r in pose_stream(s, reference)? {
        let (t, r) = r?;
        bar.inc(1);
        if t < last_reference {
            return Ok(None);
        }
        last_reference = t;
        while let Some(next) = b.filter(|(tb, _)| *tb <= t) {
            a = Some(next);
            b = match next_estimate()? {
                Some(p) => p,
                None => return Ok(None),
            };
        }
        let pair = match (a, b) {
            (Some((ta, pa)), _) if ta == t => Some(pa),
            (Some((ta, pa)), Some((tb, pb))) if ta <= t && t <= tb && tb - ta <= max_gap_ns => {
                Some(sonotrack_shared::se3::interpolate(&pa, ta, &pb, tb, t))
            }
            _ => None,
        };
        match pair {
            Some(e) => pairs.push(&r, &e),
            None => unmatched += 1,
        }
    }
    bar.finish_and_clear();
    Ok(Some(unmatched))
}

fn trajectory(session: &std::path::Path, reference: &str, estimate: &str, tau_mm: f64, max_gap_ms: f64) -> Result<(), String> {
    let s = SessionReader::open(session).map_err(|e| e.to_string())?;
    let max_gap_ns = (max_gap_ms * 1e6) as i64;
    let mut pairs = sonotrack_host::evaluate::TrajectoryPairs::default();
    let unmatched = match pair_streams(&s, reference, estimate, max_gap_ns, &mut pairs)? {
        Some(n) => n,
        None => {
            tracing::info!("{}: stamps out of file order; reading {reference} and {estimate} whole", session.display());
            let (r, e) = (poses(&s, reference)?, poses(&s, estimate)?);
            let (found, unmatched) = pair_by_time(&r, &e, max_gap_ns);
            pairs = sonotrack_host::evaluate::TrajectoryPairs::default();
            for (r, e) in &found {
                pairs.push(r, e);
            }
            unmatched
        }
    };
    let m = pairs.metrics(tau_mm).map_err(|e| format!("{}: {e}", session.display()))?;
    println!("{estimate} against {reference}: {} frames ({unmatched} reference frames without an estimate around them)", m.frames);
    println!(
        "{:>8} {:>8} {:>8} {:>8} {:>8} {:>8} | {:>8} {:>8} {:>8} {:>8} {:>8}",
        "x mm", "y mm", "z mm", "roll", "pitch", "yaw", "FDR %", "ADR %", "MD mm", "AD mm", "HD mm"
    );
    let a = m.mae;
    println!(
        "{:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>8.3} | {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>8.3}",
        a[0], a[1], a[2], a[3], a[4], a[5], m.fdr_percent, m.adr_percent, m.md_mm, m.ad_mm, m.hd_traj_mm
    );
    Ok(())
}

fn main() -> ExitCode {
    sonotrack_shared::logging::init();
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::TrajectoryMetrics { session, reference, estimate, tau_mm, max_gap_ms } => {
            trajectory(session, reference, estimate, *tau_mm, *max_gap_ms)
        }
        Command::Live { connect, out, spacing, interpolation, output_origin, output_extent, placement, serial, baud, web, roi } => {
            let grid = match (output_origin, output_extent) {
                (Some(o), Some(e)) => {
                    sonotrack_host::live::plus_output_grid([o[0], o[1], o[2]], [e[0], e[1], e[2], e[3], e[4], e[5]], [*spacing; 3])
                        .map(Some)
                }
                _ => Ok(None),
            };
            let view = |grid: Option<sonotrack_host::compound::Grid>| -> Result<_, String> {
                let Some(addr) = web else {
                    return match roi {
                        Some(_) => Err("--roi is shown by the bedside view: give --web too".into()),
                        None => Ok(None),
                    };
                };
                let addr: std::net::SocketAddr =
                    addr.parse().map_err(|e| format!("--web {addr}: {e}; expected an address and port, e.g. 127.0.0.1:8080"))?;
                let roi = match (roi, grid) {
                    (Some(r), _) if r.iter().all(|v| v.abs() <= 1e4) => Some(([r[0], r[1], r[2]], [r[3], r[4], r[5]])),
                    (Some(r), _) => return Err(format!("--roi {r:?}: six numbers within 10 m of the board, mm")),
                    // The fixed grid's first and last voxel centres.
                    (None, Some(g)) => Some((g.origin, std::array::from_fn(|a| g.origin[a] + (g.dims[a] - 1) as f64 * g.spacing[a]))),
                    (None, None) => None,
                };
                let interpolation = match interpolation {
                    InterpolationArg::Nn => sonotrack_host::plus::Interpolation::NearestNeighbor,
                    InterpolationArg::Linear => sonotrack_host::plus::Interpolation::Linear,
                };
                Ok(Some(sonotrack_host::live_view::LiveViewConfig { addr, roi, out: out.clone(), spacing_mm: *spacing, interpolation }))
            };
            grid.map_err(|e| format!("live: {e}")).and_then(|grid| {
                let view = view(grid)?;
                let serial = serial.as_deref().map(|p| (p, *baud));
                live(
                    connect,
                    out,
                    LiveOptions { spacing: *spacing, interpolation: *interpolation, grid, placement: *placement, serial, view },
                )
            })
        }
        Command::Eval { sessions, spacing, out_dir, report, json, threads } => {
            eval_all(sessions, *spacing, out_dir.as_deref(), report.as_deref(), *json, *threads)
        }
        Command::Reconstruct(args) => reconstruct(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("sonotrack-host: {e}");
            ExitCode::FAILURE
        }
    }
}

/// A line for the user above the progress spinner; on stderr as it is when the spinner is hidden
/// (stderr not a terminal: a log, journald, a pipe), where indicatif would drop it.
fn say(bar: &indicatif::ProgressBar, line: String) {
    if bar.is_hidden() {
        eprintln!("{line}");
    } else {
        bar.println(line);
    }
}
