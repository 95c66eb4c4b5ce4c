//! `sonotrack-edge`: the edge runtime on the probe holder's board.
//!
//! Offline: tracking of recorded sessions (`process`), its accuracy on a benchmark set
//! (`bench-tracking`), what a detector sees in a photo (`detect`), what a recording holds
//! (`inspect`). Live: `run`, the supervised node graph on the shared-memory bus (fed by the V4L2
//! devices or by a recording), and each node alone (`capture`, `replay`, `tracker`, `fuser`,
//! `links`, `recorder`).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use sonotrack_edge::bench::{covariance_coverage, median, model_sigma_for_95, score_session, PoseError, SessionScore, METHODS};
use sonotrack_edge::detect::apriltag3::AprilTag3Detector;
use sonotrack_edge::detect::opencv_aruco::OpenCvArucoDetector;
use sonotrack_edge::detect::quad::QuadDetector;
use sonotrack_edge::detect::{TagDetection, TagDetector};
use sonotrack_edge::nodes::links::LinksConfig;
use sonotrack_edge::recording::{detect_session, refine_tracked, us_captures, write_tracked_refined, DetectedFrames, DetectorChoice};
use sonotrack_edge::refine::dataset::{read_npy_f32, write_dataset, TruthSource};
use sonotrack_edge::refine::inputs::refine_frames;
use sonotrack_edge::refine::model::{Precision, RefineModel};
use sonotrack_edge::track::{track, TrackingConfig};
use sonotrack_shared::bench::BenchSet;
use sonotrack_shared::image::GrayView;
use sonotrack_shared::session::summary::summarize;
use sonotrack_shared::session::Session;

#[derive(Parser)]
#[command(name = "sonotrack-edge", version, about = "sonotrack edge runtime")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Summarise a session recording: per topic the message count, rate, first and last log
    /// time and dropped frames; a damaged file is read up to its last complete chunk.
    Inspect {
        /// The session (.mcap).
        session: PathBuf,
    },
    /// Print the tags a detector finds in images (any format OpenCV reads): id, the four
    /// corners (x y, pixel centres at integers, top-left, top-right, bottom-right, bottom-left
    /// of the tag) and the decision margin where the detector reports one.
    Detect {
        #[arg(required = true)]
        images: Vec<PathBuf>,
        #[arg(long, value_enum, default_value = "ours")]
        detector: DetectorKind,
        /// One JSON object per image instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Track a recorded session offline: detect the board in every camera frame, solve each
    /// view's pose and the joint dual-camera pose, give every ultrasound frame its pose, and
    /// write the input plus /sonotrack/view_pose/{left,right}, /sonotrack/probe_pose,
    /// /sonotrack/image_pose, /sonotrack/image_centre_pose and /sonotrack/tracking_quality.
    ///
    /// With `--refine DIR` the learned refinement (models in DIR, e.g. models/) runs after
    /// tracking, as the refine node would live: /sonotrack/image_pose and image_centre_pose are
    /// then the refined poses, the Dual-Cam ones are kept on /sonotrack/camera_image_pose, and a
    /// `refine` tracking-quality record per US frame says refined or passed through (and why),
    /// with the declared lag.
    Process {
        session: PathBuf,
        #[arg(long)]
        out: PathBuf,
        #[arg(long, value_enum, default_value = "ours")]
        detector: DetectorKind,
        /// Folder of the refinement models (us_encoder.<precision>.onnx, refine_window.<precision>.onnx).
        #[arg(long)]
        refine: Option<PathBuf>,
        #[arg(long, value_enum, default_value = "f32")]
        precision: Precision,
        /// The scanner's nominal US frame rate: the refinement's lag is as many frames as fit in 300 ms.
        #[arg(long, default_value_t = 30.0)]
        us_fps: f64,
    },
    /// Write the training data of the learned refinement (training/): track each session and
    /// write its 16-frame windows (stride 1) as NumPy arrays into OUT/<session name>/. Ground
    /// truth is /gt/image_pose (simulated) or the optical tracker's /tracker/probe_pose.
    RefineDataset {
        #[arg(required = true)]
        sessions: Vec<PathBuf>,
        #[arg(long)]
        out: PathBuf,
        #[arg(long, value_enum, default_value = "ours")]
        detector: DetectorKind,
    },
    /// Stream a tracked recording's US image poses (the output of `process`) over a serial port
    /// at the recorded pace, as the live edge would, in the serial pose link's framing (COBS,
    /// CRC-32); prints the probe holder's events that come back and the link's damage counts.
    SerialReplay {
        session: PathBuf,
        /// The port (e.g. /dev/ttyACM0 or /dev/serial/by-id/...).
        #[arg(long)]
        port: PathBuf,
        #[arg(long, default_value_t = 115_200)]
        baud: u32,
        /// Replay speed: 1.0 is the recorded pace, `max` as fast as the port takes it.
        #[arg(long, default_value = "1.0")]
        speed: String,
    },
    /// Serve a tracked recording (the output of `process`) over OpenIGTLink at the recorded pace,
    /// as the live edge does: ProbeToReference, ImageToReference and each US frame as an IMAGE
    /// placed by it (connect 3D Slicer's OpenIGTLinkIF, or any client), STATUS when tracking turns
    /// invalid or valid again. Prints what each client was sent and missed.
    IgtlReplay {
        session: PathBuf,
        #[arg(long, default_value_t = sonotrack_shared::igtl::DEFAULT_PORT)]
        port: u16,
        /// Address to listen on: loopback unless the stream is meant for other machines.
        #[arg(long, default_value = "127.0.0.1")]
        bind: std::net::IpAddr,
        /// Replay speed: 1.0 is the recorded pace, `max` as fast as the clients take it.
        #[arg(long, default_value = "1.0")]
        speed: String,
        /// Wait for this many clients before streaming.
        #[arg(long, default_value_t = 0)]
        wait_clients: usize,
    },
    /// Publish a recording's camera and US frames into the shared-memory bus services
    /// (sonotrack/cam_left, sonotrack/cam_right, sonotrack/us) in arrival order with their
    /// recorded stamps, standing in for the V4L2 sources.
    Replay {
        session: PathBuf,
        /// 1.0 is the recorded pace, `max` as fast as possible.
        #[arg(long, default_value = "1.0")]
        speed: String,
        /// Wait (up to 10 s) until the streams have this many subscriptions between them.
        #[arg(long, default_value_t = 0)]
        wait_subscribers: usize,
        /// Also write what was published as JSON to this file.
        #[arg(long)]
        report: Option<PathBuf>,
    },
    /// Subscribe to the bus's frame streams and report, per stream, the frames received (read
    /// in place), those this subscriber missed and those the device dropped, until every stream
    /// ends or the timeout passes.
    BusMonitor {
        #[arg(long, default_value_t = 60.0)]
        timeout_s: f64,
        /// One JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
    /// The tracker node of one camera: reads its frames from the bus in place, tracks the board
    /// (the same step as `process`), publishes each frame's view pose and detections on
    /// sonotrack/view_pose/<camera>; ends with the stream.
    Tracker {
        #[arg(long, value_parser = ["left", "right"])]
        camera: String,
        /// calibration.toml, or a session whose attached calibration to use.
        #[arg(long)]
        calibration: PathBuf,
        /// Also print every view pose as a JSON line.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        report: ReportArg,
    },
    /// The refine node: the US frames, the fuser's Dual-Cam and per-view poses of each in; every
    /// US frame's refined pose out on sonotrack/refined_image_pose, a fixed lag later (frames it
    /// cannot refine pass through with the camera pose, flagged); ends with the streams.
    Refine {
        /// calibration.toml, or a session whose attached calibration to use.
        #[arg(long)]
        calibration: PathBuf,
        /// Folder of the refinement models.
        #[arg(long, default_value = "models")]
        models: PathBuf,
        #[arg(long, value_enum, default_value = "f32")]
        precision: Precision,
        /// The scanner's nominal US frame rate (sets the lag).
        #[arg(long, default_value_t = 30.0)]
        us_fps: f64,
        /// Also print every refined pose as a JSON line.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        report: ReportArg,
    },
    /// The fuser node: both trackers' detections and the US frames in; the joint dual-camera
    /// probe pose (sonotrack/probe_pose) and every US frame's pose (sonotrack/image_pose) out.
    Fuser {
        #[arg(long)]
        calibration: PathBuf,
        #[command(flatten)]
        report: ReportArg,
    },
    /// The links node: US frames and their poses over OpenIGTLink (and the serial pose link when
    /// --serial is given); the holder's events from the serial link onto the bus.
    Links {
        #[arg(long)]
        calibration: PathBuf,
        #[arg(long, default_value_t = sonotrack_shared::igtl::DEFAULT_PORT)]
        igtl_port: u16,
        /// Loopback unless the stream is meant for other machines.
        #[arg(long, default_value = "127.0.0.1")]
        igtl_bind: std::net::IpAddr,
        /// No OpenIGTLink server.
        #[arg(long)]
        no_igtl: bool,
        /// Take no frames until this many OpenIGTLink clients are connected.
        #[arg(long, default_value_t = 0)]
        igtl_wait_clients: usize,
        /// Serial port of the pose link (e.g. /dev/ttyACM0).
        #[arg(long)]
        serial: Option<PathBuf>,
        #[arg(long, default_value_t = 115_200)]
        baud: u32,
        /// Send the refine node's poses (sonotrack/refined_image_pose) instead of the fuser's.
        #[arg(long)]
        refined: bool,
        #[command(flatten)]
        report: ReportArg,
    },
    /// The recorder node: every stream on the bus into DIR/session-NNN.mcap (camera MJPEG passed
    /// through, the calibration attached), a chunk closed at least every second.
    Recorder {
        #[arg(long)]
        calibration: PathBuf,
        #[arg(long)]
        dir: PathBuf,
        #[command(flatten)]
        report: ReportArg,
    },
    /// The capture node of one V4L2 device: its frames into the stream's bus service, stamped
    /// from the driver's buffers; reopens the device when it fails.
    Capture {
        /// The device (/dev/videoN or /dev/v4l/by-id/...).
        #[arg(long)]
        device: PathBuf,
        #[arg(long, value_parser = ["cam_left", "cam_right", "us"])]
        stream: String,
        #[arg(long)]
        calibration: PathBuf,
        #[command(flatten)]
        report: ReportArg,
    },
    /// The whole edge: every node as its own process, supervised (a node that dies is restarted;
    /// SIGINT/SIGTERM stop them all). Live devices from --config, or a recording with --replay
    /// (its attached calibration unless --config names one). Prints the run's summary as JSON.
    Run(RunArgs),
    /// List the V4L2 devices here (/dev/video*): the card, every mode it offers, and the mode the
    /// edge would take as a tracking camera and as a frame grabber (or why it cannot).
    Devices,
    /// The learned refinement on a benchmark set: the paper's Table 2 rows Dual-Cam (global),
    /// Dual-Cam (local: the camera branch alone), US only and US + Dual-Cam, for the f32 and the
    /// int8 models, with model sizes and the per-frame cost with tract (one thread: the per-frame
    /// graphs plus one window) beside onnxruntime's on the same models and stored inputs
    /// (models/testdata), measured in the same run.
    BenchRefine {
        /// The benchmark set (v2: realistic sessions; v1: the ideal-world floor).
        #[arg(long, default_value = "hil_tests/bench/v2.toml")]
        set: PathBuf,
        /// Folder of the set's sessions (default: the set's out_dir).
        #[arg(long)]
        dir: Option<PathBuf>,
        /// The models folder.
        #[arg(long, default_value = "models")]
        models: PathBuf,
        /// Only the first N sessions.
        #[arg(long)]
        limit: Option<usize>,
        /// Timing repetitions on the stored inputs (medians are printed).
        #[arg(long, default_value_t = 200)]
        repeat: usize,
        #[arg(long, value_enum, default_value = "ours")]
        detector: DetectorKind,
    },
    /// The paper's Table 2 rows (L-Cam, R-Cam, Dual-Cam) per pattern and overall on a benchmark
    /// set of simulated sessions, with the fused pose's error against its Cramer-Rao bound and
    /// the time per frame.
    BenchTracking {
        /// The benchmark set (v2: realistic sessions; v1: the ideal-world floor).
        #[arg(long, default_value = "hil_tests/bench/v2.toml")]
        set: PathBuf,
        /// Folder of the set's sessions (default: the set's out_dir).
        #[arg(long)]
        dir: Option<PathBuf>,
        /// Only the first N sessions.
        #[arg(long)]
        limit: Option<usize>,
        #[arg(long, value_enum, default_value = "ours")]
        detector: DetectorKind,
    },
}

#[derive(clap::Args)]
struct RunArgs {
    /// edge.toml: devices, calibration, OpenIGTLink, serial link, recording folder.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Feed the graph from this recording instead of the devices.
    #[arg(long)]
    replay: Option<PathBuf>,
    /// With --replay: 1.0 is the recorded pace, `max` as fast as possible.
    #[arg(long, default_value = "1.0")]
    speed: String,
    /// Record into this folder (overrides the config's [record] dir).
    #[arg(long)]
    record: Option<PathBuf>,
    /// OpenIGTLink port (overrides the config; 0 picks a free one, printed at start).
    #[arg(long)]
    igtl_port: Option<u16>,
    /// Take no frames until this many OpenIGTLink clients are connected (a replay waits).
    #[arg(long)]
    igtl_wait_clients: Option<usize>,
    /// Serial port of the pose link (overrides the config).
    #[arg(long)]
    serial: Option<PathBuf>,
    /// Run the learned refinement with the models in DIR (overrides the config's [refine]): the
    /// links then send the refined poses, a fixed lag (at most 300 ms) later.
    #[arg(long, value_name = "DIR")]
    refine: Option<PathBuf>,
    /// Where the nodes' reports go (default: a folder under the system's temp dir).
    #[arg(long)]
    run_dir: Option<PathBuf>,
    /// Also write the summary to this file.
    #[arg(long)]
    report: Option<PathBuf>,
}

#[derive(clap::Args)]
struct ReportArg {
    /// Write what the node did, as JSON, to this file when it ends.
    #[arg(long)]
    report: Option<PathBuf>,
}

/// Prints a node's report and writes it where asked.
fn finish_node<T: Serialize>(report: &ReportArg, what: &T) -> Result<bool, String> {
    let mut value = serde_json::to_value(what).map_err(|e| e.to_string())?;
    value["cpu_s"] = sonotrack_edge::supervisor::cpu_seconds().into();
    let json = value.to_string();
    eprintln!("{json}");
    if let Some(p) = &report.report {
        std::fs::write(p, &json).map_err(|e| format!("{}: {e}", p.display()))?;
    }
    Ok(true)
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum DetectorKind {
    /// Ours: tracks the board from the previous poses, our quad search over the whole frame
    /// when lost; on single images, the quad search at full resolution.
    Ours,
    /// OpenCV 4.6's aruco module, DICT_APRILTAG_36h11, sub-pixel corners.
    Opencv,
    /// AprilTag 3's C library, tag36h11, decimate 2 (1 on single images).
    Apriltag3,
    /// No detector: a simulated session's true corners (process and bench-tracking only), to
    /// see what the pose and the fusion alone make of perfect corners.
    Truth,
}

impl DetectorKind {
    fn choice(self) -> DetectorChoice {
        match self {
            DetectorKind::Ours => DetectorChoice::Tracking,
            DetectorKind::Opencv => DetectorChoice::OpenCv,
            DetectorKind::Apriltag3 => DetectorChoice::AprilTag3,
            DetectorKind::Truth => DetectorChoice::Truth,
        }
    }
}

#[derive(Serialize)]
struct ImageDetections<'a> {
    image: String,
    width: u32,
    height: u32,
    detector: &'a str,
    detections: Vec<TagDetection>,
}

fn detect(images: &[PathBuf], kind: DetectorKind, json: bool) -> Result<bool, String> {
    use opencv::prelude::*;
    let mut detector: Box<dyn TagDetector> = match kind {
        DetectorKind::Opencv => Box::new(OpenCvArucoDetector::tag36h11().map_err(|e| e.to_string())?),
        // A single photo has no prediction: the full-frame search, and at full resolution,
        // where time matters less than the smallest tag.
        DetectorKind::Ours => Box::new(QuadDetector::full_resolution().map_err(|e| e.to_string())?),
        DetectorKind::Apriltag3 => Box::new(AprilTag3Detector::tag36h11(1.0).map_err(|e| e.to_string())?),
        DetectorKind::Truth => {
            return Err("--detector truth reads a simulated session's true corners: use it with process or bench-tracking".into())
        }
    };
    for path in images {
        let img = opencv::imgcodecs::imread(path, opencv::imgcodecs::IMREAD_GRAYSCALE).map_err(|e| format!("{}: {e}", path.display()))?;
        if img.empty() {
            return Err(format!("{}: not an image OpenCV can read (missing, unreadable or not an image format)", path.display()));
        }
        let (w, h) = (img.cols() as u32, img.rows() as u32);
        let bytes = img.data_bytes().map_err(|e| format!("{}: {e}", path.display()))?;
        let view = GrayView::new(w, h, img.mat_step().first().copied().unwrap_or(w as usize) as u32, bytes)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        let detections = detector.detect(&view).map_err(|e| format!("{}: {e}", path.display()))?;
        if json {
            let out = ImageDetections { image: path.display().to_string(), width: w, height: h, detector: detector.name(), detections };
            println!("{}", serde_json::to_string(&out).map_err(|e| e.to_string())?);
        } else {
            println!("{}: {}x{}, {} tags ({})", path.display(), w, h, detections.len(), detector.name());
            for d in &detections {
                let c: Vec<String> = d.corners.iter().map(|p| format!("({:.3} {:.3})", p[0], p[1])).collect();
                let margin = d.decision_margin.map_or("-".to_string(), |m| format!("{m:.1}"));
                println!("  id {:>3}  {}  margin {margin}", d.id, c.join(" "));
            }
        }
    }
    Ok(true)
}

fn inspect(path: &std::path::Path) -> Result<bool, String> {
    let report = Session::open_recovering(path).map_err(|e| e.to_string())?;
    let s = &report.session;
    println!(
        "{}: profile {:?}, {} messages on {} topics, {} attachments",
        path.display(),
        s.profile,
        s.messages.len(),
        s.channels.len(),
        s.attachments.len()
    );
    println!("{:<34} {:<44} {:>8} {:>9} {:>8} {:>10}", "topic", "schema", "messages", "rate Hz", "dropped", "span s");
    for t in summarize(s) {
        let span = (t.last_log_time - t.first_log_time) as f64 * 1e-9;
        println!("{:<34} {:<44} {:>8} {:>9.2} {:>8} {:>10.3}", t.topic, t.schema, t.messages, t.rate_hz, t.sequence_gaps, span);
    }
    for a in &s.attachments {
        println!("attachment {} ({}, {} bytes)", a.name, a.media_type, a.data.len());
    }
    match &report.damage {
        Some(e) => {
            eprintln!("damaged: {e}; the {} messages before it were read", s.messages.len());
            Ok(false)
        }
        None => Ok(true),
    }
}

fn bar(what: &str) -> ProgressBar {
    let pb = ProgressBar::new(0);
    pb.set_style(ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} frames ({eta} left)").unwrap().progress_chars("=> "));
    pb.set_message(what.to_string());
    pb
}

/// `--speed`: a factor on the recorded pace, or `None` for as fast as possible.
fn parse_speed(speed: &str) -> Result<Option<f64>, String> {
    match speed {
        "max" => Ok(None),
        s => match s.parse::<f64>() {
            Ok(v) if v > 0.0 && v.is_finite() => Ok(Some(v)),
            _ => Err(format!("--speed {s}: expected a positive number or max")),
        },
    }
}

fn tracker_node(camera: &str, calibration: &Path, json: bool, report: &ReportArg) -> Result<bool, String> {
    use sonotrack_edge::nodes::{load_calibration, tracker, Stop};
    let cal = load_calibration(calibration).map_err(|e| e.to_string())?;
    let stop = Stop::on_signals().map_err(|e| e.to_string())?;
    let k = if camera == "left" { 0 } else { 1 };
    eprintln!("listening on {}", [sonotrack_edge::bus::Stream::CamLeft, sonotrack_edge::bus::Stream::CamRight][k].service_name());
    let r = tracker::run(k, &cal, &sonotrack_edge::bus::BusQos::default(), &stop, |s| {
        if json {
            println!(
                "{}",
                serde_json::json!({"sequence": s.device_sequence, "t": s.t_ns, "valid": s.valid == 1, "tags": s.tags_used, "translation_mm": s.translation_mm, "rotation_xyzw": s.rotation_xyzw})
            );
        }
    })
    .map_err(|e| e.to_string())?;
    eprintln!(
        "{}: {} frames, {} missed, {} dropped by the device",
        [sonotrack_edge::bus::Stream::CamLeft, sonotrack_edge::bus::Stream::CamRight][k].service_name(),
        r.frames,
        r.missed,
        r.device_dropped
    );
    finish_node(report, &r)
}

fn fuser_node(calibration: &Path, report: &ReportArg) -> Result<bool, String> {
    use sonotrack_edge::nodes::{fuser, load_calibration, Stop};
    let cal = load_calibration(calibration).map_err(|e| e.to_string())?;
    let stop = Stop::on_signals().map_err(|e| e.to_string())?;
    let r = fuser::run(&cal, &sonotrack_edge::bus::BusQos::default(), &stop).map_err(|e| e.to_string())?;
    finish_node(report, &r)
}

fn refine_node(
    calibration: &Path,
    models: &Path,
    precision: Precision,
    us_fps: f64,
    json: bool,
    report: &ReportArg,
) -> Result<bool, String> {
    use sonotrack_edge::nodes::{load_calibration, refine, Stop};
    let cal = load_calibration(calibration).map_err(|e| e.to_string())?;
    let stop = Stop::on_signals().map_err(|e| e.to_string())?;
    let centre_back = TrackingConfig::from_calibration(&cal, 30.0).centre_offset().inverse();
    let r = refine::run(&cal, models, precision, us_fps, &sonotrack_edge::bus::BusQos::default(), &stop, |s| {
        if json {
            let pose = s.t_board_centre.map(|p| {
                let p = p * centre_back;
                let q = p.rotation.coords;
                [p.translation.x, p.translation.y, p.translation.z, q.x, q.y, q.z, q.w]
            });
            println!("{}", serde_json::json!({"sequence": s.sequence, "capture_ns": s.capture, "refined": s.refined, "t_board_image": pose, "reason": s.reason}));
        }
    })
    .map_err(|e| e.to_string())?;
    finish_node(report, &r)
}

fn links_node(calibration: &Path, config: LinksConfig, report: &ReportArg) -> Result<bool, String> {
    use sonotrack_edge::nodes::links;
    use sonotrack_edge::nodes::{load_calibration, Stop};
    let cal = load_calibration(calibration).map_err(|e| e.to_string())?;
    let stop = Stop::on_signals().map_err(|e| e.to_string())?;
    let r = links::run(&cal, &config, &sonotrack_edge::bus::BusQos::default(), &stop).map_err(|e| e.to_string())?;
    finish_node(report, &r)
}

fn recorder_node(calibration: &Path, dir: &Path, report: &ReportArg) -> Result<bool, String> {
    use sonotrack_edge::nodes::{load_calibration, recorder, Stop};
    let cal = load_calibration(calibration).map_err(|e| e.to_string())?;
    let stop = Stop::on_signals().map_err(|e| e.to_string())?;
    let r = recorder::run(&cal, dir, &sonotrack_edge::bus::BusQos::default(), &stop).map_err(|e| e.to_string())?;
    finish_node(report, &r)
}

fn capture_node(device: &Path, stream: &str, calibration: &Path, report: &ReportArg) -> Result<bool, String> {
    use sonotrack_edge::bus::Stream;
    use sonotrack_edge::nodes::capture::{self, CaptureConfig};
    use sonotrack_edge::nodes::{load_calibration, Stop};
    let cal = load_calibration(calibration).map_err(|e| e.to_string())?;
    let stop = Stop::on_signals().map_err(|e| e.to_string())?;
    let stream = match stream {
        "cam_left" => Stream::CamLeft,
        "cam_right" => Stream::CamRight,
        _ => Stream::Us,
    };
    let config = CaptureConfig { device: device.to_path_buf(), stream };
    let r = capture::run(&config, &cal, &sonotrack_edge::bus::BusQos::default(), &stop).map_err(|e| e.to_string())?;
    finish_node(report, &r)
}

fn run_graph(args: &RunArgs) -> Result<bool, String> {
    use sonotrack_edge::bus::{clean_up_dead_nodes, BusQos, Stream};
    use sonotrack_edge::nodes::Stop;
    use sonotrack_edge::supervisor::{graph, supervise, EdgeConfig, RecordConfig, RefineConfig, SerialConfig, Source};
    let RunArgs { config, replay, speed, record, igtl_port, igtl_wait_clients, serial, refine, run_dir, report } = args;
    let (config, replay, record, serial, run_dir, report) =
        (config.as_deref(), replay.as_deref(), record.as_deref(), serial.as_deref(), run_dir.as_deref(), report.as_deref());
    let (igtl_port, igtl_wait_clients) = (*igtl_port, *igtl_wait_clients);
    parse_speed(speed)?;
    let mut cfg = match config {
        Some(p) => EdgeConfig::load(p).map_err(|e| e.to_string())?,
        None => EdgeConfig::default(),
    };
    if let Some(dir) = record {
        cfg.record = Some(RecordConfig { dir: dir.to_path_buf() });
    }
    if let Some(port) = igtl_port {
        cfg.igtl.port = port;
    }
    if let Some(n) = igtl_wait_clients {
        cfg.igtl.wait_clients = n;
    }
    if let Some(port) = serial {
        cfg.serial = Some(SerialConfig { port: port.to_path_buf(), baud: cfg.serial.as_ref().map_or(115_200, |s| s.baud) });
    }
    if let Some(models) = refine {
        let c = cfg.refine.take().unwrap_or_default();
        cfg.refine = Some(RefineConfig { models: models.clone(), ..c });
    }
    // A model that cannot load would only show as a refine node dying over and over.
    if let Some(r) = &cfg.refine {
        let precision = if r.precision == "int8" { Precision::Int8 } else { Precision::F32 };
        RefineModel::load(&r.models, precision).map_err(|e| format!("run: the refinement: {e}"))?;
    }
    let calibration: PathBuf = match (&cfg.calibration, replay) {
        (Some(c), _) => c.clone(),
        (None, Some(r)) => r.to_path_buf(),
        (None, None) => return Err("run: give --replay SESSION.mcap, or --config edge.toml with a calibration".into()),
    };
    let devices = cfg.devices.clone();
    let source = match (replay, &devices) {
        (Some(session), _) => Source::Replay { session, speed },
        (None, Some(d)) => Source::Devices(d),
        (None, None) => return Err("run: the config has no [devices] and no --replay was given".into()),
    };
    let run_dir =
        run_dir.map(Path::to_path_buf).unwrap_or_else(|| std::env::temp_dir().join(format!("sonotrack-run-{}", std::process::id())));
    std::fs::create_dir_all(&run_dir).map_err(|e| format!("{}: {e}", run_dir.display()))?;
    // The nodes read the calibration from a file of its own, not each from the whole recording.
    let calibration = if calibration.extension().is_some_and(|e| e == "mcap") {
        let cal = sonotrack_edge::nodes::load_calibration(&calibration).map_err(|e| e.to_string())?;
        let path = run_dir.join("calibration.toml");
        std::fs::write(&path, cal.to_toml_string().map_err(|e| e.to_string())?).map_err(|e| format!("{}: {e}", path.display()))?;
        path
    } else {
        calibration
    };
    let nodes = graph(source, &calibration, &cfg);
    let cleaned = clean_up_dead_nodes();
    let qos = BusQos::default();
    let footprint: usize = Stream::ALL.iter().chain(Stream::MJPEG.iter()).map(|s| qos.footprint_bytes(*s)).sum();
    eprintln!(
        "bus: 5 frame services, shared memory up to {:.1} MiB for frames; {cleaned} dead nodes cleaned up; {} nodes",
        footprint as f64 / (1 << 20) as f64,
        nodes.len()
    );
    let stop = Stop::on_signals().map_err(|e| e.to_string())?;
    let mut summary = supervise(nodes, &run_dir, &stop).map_err(|e| e.to_string())?;
    let mut value = serde_json::to_value(&summary).map_err(|e| e.to_string())?;
    value["shared_memory_frame_bytes"] = footprint.into();
    let json = serde_json::to_string_pretty(&value).map_err(|e| e.to_string())?;
    println!("{json}");
    if let Some(p) = report {
        std::fs::write(p, &json).map_err(|e| format!("{}: {e}", p.display()))?;
    }
    summary.reports.clear();
    Ok(summary.failed.is_empty())
}

fn devices() -> Result<bool, String> {
    use sonotrack_edge::capture::{choose_mode, video_devices, Role, V4l2Device};
    let found = video_devices();
    if found.is_empty() {
        println!("no V4L2 devices (/dev/video*)");
    }
    for path in found {
        let name = path.display().to_string();
        match V4l2Device::open(&path).and_then(|d| Ok((d.card()?, d.modes()?))) {
            Err(e) => println!("{e}"),
            Ok((card, modes)) => {
                println!("{name}: {card}, {} modes", modes.len());
                for role in [Role::Camera, Role::Grabber] {
                    match choose_mode(&name, role, &modes) {
                        Ok(m) => println!("  as {role:?}: {m}"),
                        Err(e) => println!("  as {role:?}: {e}"),
                    }
                }
            }
        }
    }
    Ok(true)
}

fn bus_replay(input: &Path, speed: &str, wait_subscribers: usize, report_to: Option<&Path>) -> Result<bool, String> {
    use sonotrack_edge::bus::{clean_up_dead_nodes, node, BusQos, Stream};
    let speed = parse_speed(speed)?;
    // A recording cut short (a crash, a full disk) replays up to its damage, which is named.
    let report = Session::open_recovering(input).map_err(|e| e.to_string())?;
    if let Some(damage) = &report.damage {
        eprintln!("{}: damaged ({damage}); replaying the complete part before it", input.display());
    }
    let session = report.session;
    let cleaned = clean_up_dead_nodes();
    let qos = BusQos::default();
    let footprint: usize = Stream::ALL.iter().chain(Stream::MJPEG.iter()).map(|s| qos.footprint_bytes(*s)).sum();
    eprintln!("bus: 5 frame services, shared memory up to {:.1} MiB; {cleaned} dead nodes cleaned up", footprint as f64 / (1 << 20) as f64);
    let node = node("sonotrack-replay").map_err(|e| e.to_string())?;
    let s = sonotrack_edge::replay::replay(&session, &node, &qos, speed, wait_subscribers, std::time::Duration::from_secs(10))
        .map_err(|e| e.to_string())?;
    println!(
        "{}: published {} left, {} right, {} US frames in {:.1} s ({} undecodable skipped)",
        input.display(),
        s.frames[0],
        s.frames[1],
        s.frames[2],
        s.seconds,
        s.undecodable.iter().sum::<u64>()
    );
    if let Some(p) = report_to {
        let json = serde_json::json!({"frames": s.frames, "undecodable": s.undecodable, "seconds": s.seconds, "cpu_s": sonotrack_edge::supervisor::cpu_seconds()});
        std::fs::write(p, json.to_string()).map_err(|e| format!("{}: {e}", p.display()))?;
    }
    Ok(true)
}

fn bus_monitor(timeout_s: f64, json: bool) -> Result<bool, String> {
    use sonotrack_edge::bus::{node, BusQos, FrameSubscriber, Stream, Wakeup};
    let node = node("sonotrack-bus-monitor").map_err(|e| e.to_string())?;
    let qos = BusQos::default();
    let wake = Wakeup::new(&node, &Stream::ALL.map(|s| s.service_name()), &qos).map_err(|e| e.to_string())?;
    let mut subs: Vec<FrameSubscriber> =
        Stream::ALL.iter().map(|s| FrameSubscriber::create(&node, *s, &qos)).collect::<Result<_, _>>().map_err(|e| e.to_string())?;
    eprintln!("listening on {}", Stream::ALL.map(|s| s.service_name()).join(", "));
    // FNV-1a over every pixel, so a test can check the bytes read in place are the ones sent.
    let mut checksums = [0xcbf2_9ce4_8422_2325u64; 3];
    let begun = std::time::Instant::now();
    while begun.elapsed().as_secs_f64() < timeout_s && !subs.iter().all(|s| s.stats.ended) {
        let mut idle = true;
        for (k, sub) in subs.iter_mut().enumerate() {
            while let Some(()) = sub
                .receive(|_, pixels| {
                    for &b in pixels {
                        checksums[k] = (checksums[k] ^ b as u64).wrapping_mul(0x100_0000_01b3);
                    }
                })
                .map_err(|e| e.to_string())?
            {
                idle = false;
            }
        }
        if idle {
            wake.wait(sonotrack_edge::nodes::IDLE_WAKE).map_err(|e| e.to_string())?;
        }
    }
    let report: Vec<serde_json::Value> = subs
        .iter()
        .zip(checksums)
        .map(|(s, c)| {
            serde_json::json!({
                "service": s.stream().service_name(),
                "received": s.stats.received,
                "missed": s.stats.missed,
                "device_dropped": s.stats.device_dropped,
                "ended": s.stats.ended,
                "checksum": format!("{c:016x}"),
            })
        })
        .collect();
    if json {
        println!("{}", serde_json::Value::Array(report));
    } else {
        for r in &report {
            println!(
                "{}: {} frames, {} missed, {} dropped by the device{}",
                r["service"].as_str().unwrap_or(""),
                r["received"],
                r["missed"],
                r["device_dropped"],
                if r["ended"] == true { "" } else { ", not ended" }
            );
        }
    }
    Ok(subs.iter().all(|s| s.stats.ended))
}

fn igtl_replay(input: &Path, bind: std::net::IpAddr, port: u16, speed: &str, wait_clients: usize) -> Result<bool, String> {
    use sonotrack_edge::links::igtl::IgtlServer;
    let speed = parse_speed(speed)?;
    let session = Session::open(input).map_err(|e| e.to_string())?;
    let messages = sonotrack_edge::recording::igtl_stream(&session).map_err(|e| e.to_string())?;
    let server = IgtlServer::bind(std::net::SocketAddr::new(bind, port)).map_err(|e| e.to_string())?;
    eprintln!("OpenIGTLink on {}: {} messages to send", server.local_addr(), messages.len());
    while server.clients() < wait_clients {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let pb = bar("serving");
    pb.set_length(messages.len() as u64);
    let mut pace = sonotrack_edge::replay::Pace::new(speed);
    for (t, m) in messages {
        pace.wait_for(t);
        match speed {
            Some(_) => server.broadcast(m),
            // As fast as the clients that keep up take it.
            None => server.offer(m, std::time::Duration::from_millis(200)),
        }
        pb.inc(1);
    }
    server.flush(std::time::Duration::from_secs(10));
    pb.finish_and_clear();
    let s = server.stats();
    println!(
        "{}: {} clients; {} messages queued to them, {} skipped (a client too slow), {} clients dropped; {:.1} s",
        server.local_addr(),
        s.clients_accepted,
        s.messages_queued,
        s.messages_skipped,
        s.clients_dropped,
        pace.begun.elapsed().as_secs_f64()
    );
    Ok(true)
}

fn serial_replay(input: &Path, port: &Path, baud: u32, speed: &str) -> Result<bool, String> {
    use sonotrack_edge::links::serial::{open_port, SerialLink};
    let speed = parse_speed(speed)?;
    let session = Session::open(input).map_err(|e| e.to_string())?;
    let poses = sonotrack_edge::recording::image_pose_stream(&session).map_err(|e| e.to_string())?;
    let mut link =
        SerialLink::new(open_port(port, baud, std::time::Duration::from_millis(1)).map_err(|e| e.to_string())?, port.display().to_string());
    let pb = bar("sending");
    pb.set_length(poses.len() as u64);
    let mut pace = sonotrack_edge::replay::Pace::new(speed);
    let mut events = 0;
    for p in &poses {
        pace.wait_for(p.capture_ns);
        link.send_pose(p).map_err(|e| e.to_string())?;
        for e in link.events().map_err(|e| e.to_string())? {
            events += 1;
            pb.println(format!(
                "holder event {} (#{})",
                match e.kind {
                    sonotrack_shared::wire::EventKind::RecordButton => "record button",
                },
                e.sequence
            ));
        }
        pb.inc(1);
    }
    pb.finish_and_clear();
    let valid = poses.iter().filter(|p| p.valid).count();
    let stats = link.stats();
    println!(
        "{}: sent {} US frame poses ({} valid, {} invalid) in {:.1} s; {} holder events; {} damaged frames received ({} bytes dropped)",
        port.display(),
        poses.len(),
        valid,
        poses.len() - valid,
        pace.begun.elapsed().as_secs_f64(),
        events,
        stats.damaged(),
        stats.bytes_discarded
    );
    Ok(true)
}

fn refine_dataset(sessions: &[PathBuf], out: &Path, kind: DetectorKind) -> Result<bool, String> {
    for input in sessions {
        let session = Session::open(input).map_err(|e| e.to_string())?;
        let cal = session.calibration().map_err(|e| e.to_string())?;
        let cfg = TrackingConfig::from_calibration(&cal, 30.0);
        let pb = bar("detecting");
        let DetectedFrames { frames, .. } = detect_session(&session, &cal, kind.choice(), Some(&pb)).map_err(|e| e.to_string())?;
        pb.finish_and_clear();
        let us = us_captures(&session).map_err(|e| e.to_string())?;
        let result = track(&cfg, &frames, &us);
        let stem = input.file_stem().map_or_else(|| "session".into(), |s| s.to_string_lossy().to_string());
        let dir = out.join(stem);
        let summary = write_dataset(&session, &cfg, &refine_frames(&cfg, &result, &us), &dir).map_err(|e| e.to_string())?;
        println!(
            "{}: {} frames, {} windows ({} skipped: gaps or no truth), truth from the {}; Dual-Cam image-centre error {:.3} mm RMS",
            dir.display(),
            summary.frames,
            summary.windows,
            summary.skipped_windows,
            match summary.truth {
                TruthSource::Simulator => "simulator",
                TruthSource::Tracker => "optical tracker",
            },
            summary.camera_error_rms_mm
        );
    }
    Ok(true)
}

fn process(input: &Path, out: &Path, kind: DetectorKind, refine: Option<&Path>, precision: Precision, us_fps: f64) -> Result<bool, String> {
    let session = Session::open(input).map_err(|e| e.to_string())?;
    let cal = session.calibration().map_err(|e| e.to_string())?;
    let cfg = TrackingConfig::from_calibration(&cal, 30.0);
    let pb = bar("detecting");
    let DetectedFrames { frames, timing, tracked } = detect_session(&session, &cal, kind.choice(), Some(&pb)).map_err(|e| e.to_string())?;
    pb.finish_and_clear();
    let us = us_captures(&session).map_err(|e| e.to_string())?;
    let mut result = track(&cfg, &frames, &us);
    let refined = match refine {
        Some(dir) => {
            let mut model = RefineModel::load(dir, precision).map_err(|e| e.to_string())?;
            Some(refine_tracked(&session, &cfg, &mut result, &us, &mut model, us_fps).map_err(|e| e.to_string())?)
        }
        None => None,
    };
    write_tracked_refined(&session, &cfg, &result, refined.as_ref(), out).map_err(|e| e.to_string())?;
    let bad_frames: usize = frames.iter().flatten().filter(|f| f.error.is_some()).count();
    let views: Vec<String> = result
        .views
        .iter()
        .zip(["left", "right"])
        .map(|(v, n)| format!("{n} {}/{}", v.iter().filter(|s| s.t_board_probe.is_some()).count(), v.len()))
        .collect();
    let fused_both = result.fused.iter().filter(|f| f.estimate.as_ref().is_some_and(|e| e.both_views())).count();
    let fused_one = result.fused.iter().filter(|f| f.estimate.as_ref().is_some_and(|e| !e.both_views())).count();
    let images_ok = result.images.iter().filter(|i| i.t_board_image.is_some()).count();
    println!(
        "{}: view poses {}; fused {} with both views, {} with one, {} without; {} frames unreadable",
        out.display(),
        views.join(", "),
        fused_both,
        fused_one,
        result.fused.len() - fused_both - fused_one,
        bad_frames
    );
    println!(
        "ultrasound frames with a pose: {images_ok} of {}; detection {:.2} ms median, {:.2} ms p90 per frame; {} of {} frames found by tracking",
        result.images.len(),
        timing.median_ms,
        timing.p90_ms,
        tracked[0] + tracked[1],
        timing.frames
    );
    let mut reasons: std::collections::BTreeMap<&str, usize> = Default::default();
    for r in result
        .images
        .iter()
        .filter(|i| i.t_board_image.is_none())
        .map(|i| i.reason.as_str())
        .chain(result.fused.iter().filter(|f| f.estimate.is_none()).map(|f| f.reason.as_str()))
    {
        *reasons.entry(r).or_default() += 1;
    }
    for (r, n) in reasons {
        println!("  invalid ({n}): {r}");
    }
    if let Some(r) = &refined {
        let passed: Vec<&str> = r.samples.iter().filter(|s| !s.refined && s.t_board_centre.is_some()).map(|s| s.reason.as_str()).collect();
        println!(
            "refined ({}): {} of {} US frames, {} passed through with the camera pose; lag {} frames ({:.0} ms); per frame {:.2} ms frame graphs + {:.2} ms window (medians, tract, one thread)",
            precision.name(),
            r.samples.iter().filter(|s| s.refined).count(),
            r.samples.len(),
            passed.len(),
            r.lag_frames,
            r.lag_ns as f64 / 1e6,
            median(&r.frame_ms),
            median(&r.window_ms)
        );
    }
    Ok(true)
}

/// Median time (ms) of tract on the stored input vectors of one precision: the per-frame graphs
/// (encoder and frame context), the window model.
fn tract_timing(model: &mut RefineModel, vectors: &Path, repeat: usize) -> Result<(f64, f64), String> {
    let load = |n: &str| read_npy_f32(&vectors.join(format!("{n}.npy"))).map(|(_, v)| v);
    let us = load("us_encoder.us")?;
    let tokens3 = load("us_frame.tokens")?;
    let features = load("refine_window.us_features")?;
    let cam = |n: &str| -> Result<[f32; 96], String> {
        load(&format!("refine_window.{n}"))?.try_into().map_err(|_| format!("{n}: not [1, 16, 6]"))
    };
    let inputs = sonotrack_edge::refine::inputs::WindowInputs {
        cam_left: cam("cam_left")?,
        cam_right: cam("cam_right")?,
        cam_global: cam("cam_global")?,
    };
    let time = |f: &mut dyn FnMut() -> Result<(), String>| -> Result<f64, String> {
        for _ in 0..20 {
            f()?;
        }
        let mut t = Vec::with_capacity(repeat);
        for _ in 0..repeat {
            let begun = std::time::Instant::now();
            f()?;
            t.push(begun.elapsed().as_secs_f64() * 1e3);
        }
        Ok(median(&t))
    };
    let enc = time(&mut || model.encode(&us).map(|_| ()).map_err(|e| e.to_string()))?;
    let frame = time(&mut || model.frame_features(&tokens3).map(|_| ()).map_err(|e| e.to_string()))?;
    let win = time(&mut || model.window(&features, &inputs).map(|_| ()).map_err(|e| e.to_string()))?;
    Ok((enc + frame, win))
}

/// onnxruntime's median time (ms) on the same files and inputs, through its Python API.
fn ort_timing(models: &Path, precision: Precision, repeat: usize) -> Result<(f64, f64), String> {
    // The checkout the models sit in first (a binary built elsewhere still times them), then the one it was built from.
    let tool = "hil_tests/tools/onnxruntime_run.py";
    let candidates = [models.join("..").join(tool), Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(tool)];
    let script = candidates.iter().find(|p| p.exists()).ok_or_else(|| {
        format!("onnxruntime timing needs {tool}: found neither {} nor {}", candidates[0].display(), candidates[1].display())
    })?;
    let vectors = models.join("testdata");
    let [enc, frame, win] = sonotrack_edge::refine::model::model_files(models, precision);
    let run = |model: &Path, inputs: &[&str], prefix: &str| -> Result<f64, String> {
        let mut cmd = std::process::Command::new("python3");
        cmd.arg(&script).arg("time").arg(model).arg(repeat.to_string());
        for i in inputs {
            cmd.arg(format!("{i}={}", vectors.join(format!("{prefix}.{i}.npy")).display()));
        }
        let out = cmd.output().map_err(|e| format!("python3: {e}"))?;
        if !out.status.success() {
            return Err(format!("onnxruntime on {}: {}", model.display(), String::from_utf8_lossy(&out.stderr).trim()));
        }
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).map_err(|e| format!("onnxruntime timing output: {e}"))?;
        v["median_ms"].as_f64().ok_or_else(|| "onnxruntime timing output without median_ms".to_string())
    };
    Ok((
        run(&enc, &["us"], "us_encoder")? + run(&frame, &["tokens"], "us_frame")?,
        run(&win, &["us_features", "cam_left", "cam_right", "cam_global"], "refine_window")?,
    ))
}

fn bench_refine(
    set_path: &Path,
    dir: Option<&Path>,
    models: &Path,
    limit: Option<usize>,
    repeat: usize,
    kind: DetectorKind,
) -> Result<bool, String> {
    use sonotrack_edge::bench::{score_refinement, RefineScore, REFINE_METHODS};
    let precisions = [Precision::F32, Precision::Int8];
    let mut loaded = Vec::new();
    for p in precisions {
        loaded.push(RefineModel::load(models, p).map_err(|e| e.to_string())?);
    }
    let (set, scores): (BenchSet, Vec<Vec<RefineScore>>) = for_each_bench_session(set_path, dir, limit, |_, session, cal| {
        let mut refs: Vec<&mut RefineModel> = loaded.iter_mut().collect();
        score_refinement(session, cal, kind.choice(), &mut refs).map_err(|e| e.to_string())
    })?;
    let n = scores.len() as f64;
    println!(
        "benchmark set {} ({} sessions, {} s each), models {}, image-centre pose against ground truth (means over sessions; every US frame with a Dual-Cam pose)",
        set.name,
        scores.len(),
        set.duration_s,
        models.display()
    );
    println!(
        "{:<26} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} | {:>6} {:>6} {:>6} {:>6} {:>6}",
        "method", "x mm", "y mm", "z mm", "roll", "pitch", "yaw", "FDR%", "ADR%", "MD", "AD", "HD"
    );
    let mut ad = vec![[0.0; 4]; precisions.len()];
    for (pi, p) in precisions.iter().enumerate() {
        for (k, method) in REFINE_METHODS.iter().enumerate() {
            if k == 0 && pi > 0 {
                continue;
            }
            let mean = |f: &dyn Fn(&sonotrack_shared::metrics::TrajectoryMetrics) -> f64| {
                scores.iter().map(|s| f(&s[pi].metrics[k])).sum::<f64>() / n
            };
            ad[pi][k] = mean(&|m| m.ad_mm);
            let label = if k == 0 { method.to_string() } else { format!("{method} {}", p.name()) };
            println!(
                "{:<26} {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>6.3} | {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>6.3}",
                label,
                mean(&|m| m.mae[0]),
                mean(&|m| m.mae[1]),
                mean(&|m| m.mae[2]),
                mean(&|m| m.mae[3]),
                mean(&|m| m.mae[4]),
                mean(&|m| m.mae[5]),
                mean(&|m| m.fdr_percent),
                mean(&|m| m.adr_percent),
                mean(&|m| m.md_mm),
                ad[pi][k],
                mean(&|m| m.hd_traj_mm)
            );
        }
    }
    ad[1][0] = ad[0][0];
    for (pi, p) in precisions.iter().enumerate() {
        let mean = |f: &dyn Fn(&RefineScore) -> f64| scores.iter().map(|s| f(&s[pi])).sum::<f64>() / n;
        let (d, r) = (mean(&|s| s.ad_first_true[0]), mean(&|s| s.ad_first_true[1]));
        println!(
            "{:<5} AD with each trajectory's first frame at its truth (the metrics align to it, so its error weighs on every later frame): Dual-Cam {d:.3}, US + Dual-Cam {r:.3} ({:.3}x)",
            p.name(),
            r / d
        );
    }
    for (pi, p) in precisions.iter().enumerate() {
        let mean = |f: &dyn Fn(&RefineScore) -> f64| scores.iter().map(|s| f(&s[pi])).sum::<f64>() / n;
        let (dt, rt) = (mean(&|s| s.per_frame_mm[0]), mean(&|s| s.per_frame_mm[1]));
        let (dr, rr) = (mean(&|s| s.per_frame_deg[0]), mean(&|s| s.per_frame_deg[1]));
        println!(
            "{:<5} per-frame image-centre error on the refined frames, not aligned: Dual-Cam {dt:.4} mm {dr:.4} deg, US + Dual-Cam {rt:.4} mm ({:.3}x) {rr:.4} deg ({:.3}x)",
            p.name(),
            rt / dt,
            rr / dr
        );
    }
    let refined: usize = scores.iter().map(|s| s[0].refined).sum();
    let passed: usize = scores.iter().map(|s| s[0].passed_through).sum();
    let filled: usize = scores.iter().map(|s| s[0].motions_filled).sum();
    println!("US frames refined {refined}, passed through with the camera pose {passed}; frame-to-frame motions no window gave (Dual-Cam motion in the local rows) {filled}");
    let vectors = models.join("testdata");
    let mut per_frame = Vec::new();
    for (pi, p) in precisions.iter().enumerate() {
        let m = &mut loaded[pi];
        let (te, tw) = tract_timing(m, &vectors, repeat)?;
        let run_enc = median(&scores.iter().map(|s| s[pi].frame_ms).collect::<Vec<_>>());
        let run_win = median(&scores.iter().map(|s| s[pi].window_ms).collect::<Vec<_>>());
        let ort = ort_timing(models, *p, repeat);
        let size_mb = m.size_bytes as f64 / 1e6;
        match ort {
            Ok((oe, ow)) => println!(
                "{:<5} model {size_mb:.2} MB; per frame, tract one thread: frame graphs {te:.3} + window {tw:.3} = {:.3} ms (in the set's runs {:.3} ms); onnxruntime one thread {oe:.3} + {ow:.3} = {:.3} ms; tract/onnxruntime {:.2}x",
                p.name(),
                te + tw,
                run_enc + run_win,
                oe + ow,
                (te + tw) / (oe + ow)
            ),
            Err(e) => println!("{:<5} model {size_mb:.2} MB; per frame, tract one thread: frame graphs {te:.3} + window {tw:.3} = {:.3} ms; onnxruntime: {e}", p.name(), te + tw),
        }
        per_frame.push(te + tw);
    }
    let goal = |ok: bool| if ok { "met" } else { "NOT met" };
    let r32 = ad[0][3] / ad[0][0];
    let r8 = ad[1][3] / ad[0][0];
    let d8 = ad[1][3] / ad[0][3] - 1.0;
    println!(
        "goal US + Dual-Cam AD <= 0.80x Dual-Cam (global): f32 {r32:.3}x ({}), int8 {r8:.3}x ({})",
        goal(r32 <= 0.80),
        goal(r8 <= 0.80)
    );
    println!("goal int8 AD within 5 % of f32: {:+.1} % ({})", d8 * 100.0, goal(d8.abs() <= 0.05));
    println!("goal default (f32) model <= 3 ms per frame with tract on one core: {:.3} ms ({})", per_frame[0], goal(per_frame[0] <= 3.0));
    Ok(true)
}

/// Opens each session of a benchmark set in turn (the first `limit`) with a progress bar, and
/// gives it and its calibration to `score`; a session not generated yet says how to make it.
fn for_each_bench_session<T>(
    set_path: &Path,
    dir: Option<&Path>,
    limit: Option<usize>,
    mut score: impl FnMut(&sonotrack_shared::bench::BenchSession, &Session, &sonotrack_shared::calibration::Calibration) -> Result<T, String>,
) -> Result<(BenchSet, Vec<T>), String> {
    let set = BenchSet::load(set_path).map_err(|e| e.to_string())?;
    let dir = dir.map_or_else(|| set.default_dir(set_path), Path::to_path_buf);
    let sessions: Vec<_> = set.sessions.iter().zip(set.paths(&dir)).take(limit.unwrap_or(usize::MAX)).collect();
    let pb = ProgressBar::new(sessions.len() as u64);
    pb.set_style(ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} sessions ({eta} left)").unwrap().progress_chars("=> "));
    let mut out = Vec::new();
    for (s, path) in sessions {
        pb.set_message(format!("{} {}", s.pattern, s.seed));
        if !path.exists() {
            return Err(format!(
                "{}: missing; generate the set first: sonotrack-sim generate-set --set {}",
                path.display(),
                set_path.display()
            ));
        }
        let session = Session::open(&path).map_err(|e| e.to_string())?;
        let cal = session.calibration().map_err(|e| e.to_string())?;
        out.push(score(s, &session, &cal)?);
        pb.inc(1);
    }
    pb.finish_and_clear();
    Ok((set, out))
}

fn bench_tracking(set_path: &Path, dir: Option<&Path>, limit: Option<usize>, kind: DetectorKind) -> Result<bool, String> {
    let (set, scores): (BenchSet, Vec<(String, SessionScore)>) = for_each_bench_session(set_path, dir, limit, |s, session, cal| {
        Ok((s.pattern.clone(), score_session(session, cal, kind.choice()).map_err(|e| e.to_string())?))
    })?;
    let name = match kind {
        DetectorKind::Ours => "ours (tracking)",
        DetectorKind::Opencv => "opencv",
        DetectorKind::Apriltag3 => "apriltag3 (decimate 2)",
        DetectorKind::Truth => "none: true corners",
    };
    let seconds: f64 = set.sessions.iter().take(scores.len()).map(|s| set.duration_of(s)).sum();
    println!(
        "benchmark set {} ({} sessions, {:.0} s in all), detector {name}, image-centre pose against ground truth",
        set.name,
        scores.len(),
        seconds
    );
    println!(
        "{:<10} {:<9} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} | {:>6} {:>6} {:>6} {:>6} {:>6}",
        "pattern", "method", "x mm", "y mm", "z mm", "roll", "pitch", "yaw", "FDR%", "ADR%", "MD", "AD", "HD"
    );
    // Each pattern once, in the set's order (a set may list a pattern again further down).
    let mut groups: Vec<String> = Vec::new();
    for (p, _) in &scores {
        if !groups.contains(p) {
            groups.push(p.clone());
        }
    }
    groups.push("overall".into());
    for g in &groups {
        let sel: Vec<&SessionScore> = scores.iter().filter(|(p, _)| g == "overall" || p == g).map(|(_, s)| s).collect();
        let n = sel.len() as f64;
        for (k, method) in METHODS.iter().enumerate() {
            let mean =
                |f: &dyn Fn(&sonotrack_shared::metrics::TrajectoryMetrics) -> f64| sel.iter().map(|s| f(&s.metrics[k])).sum::<f64>() / n;
            let mae: Vec<f64> = (0..6).map(|c| mean(&|m| m.mae[c])).collect();
            println!(
                "{:<10} {:<9} {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>6.3} | {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>6.3}",
                g,
                method,
                mae[0],
                mae[1],
                mae[2],
                mae[3],
                mae[4],
                mae[5],
                mean(&|m| m.fdr_percent),
                mean(&|m| m.adr_percent),
                mean(&|m| m.md_mm),
                mean(&|m| m.ad_mm),
                mean(&|m| m.hd_traj_mm)
            );
        }
        let achieved = (sel.iter().map(|s| s.achieved_rms_mm.powi(2)).sum::<f64>() / n).sqrt();
        let crlb = (sel.iter().map(|s| s.crlb_rms_mm.powi(2)).sum::<f64>() / n).sqrt();
        let sigma = sel.iter().map(|s| s.corner_sigma_px).sum::<f64>() / n;
        let det = sel.iter().map(|s| s.detect.median_ms).sum::<f64>() / n;
        let det90 = sel.iter().map(|s| s.detect.p90_ms).sum::<f64>() / n;
        let fuse = sel.iter().map(|s| s.fuse_ms).sum::<f64>() / n;
        let invalid: usize = sel.iter().map(|s| s.invalid_images).sum();
        let worst_md = sel.iter().map(|s| s.metrics[2].md_mm).fold(0.0, f64::max);
        let recall = sel.iter().map(|s| s.recall).sum::<f64>() / n;
        let corner_rms = (sel.iter().map(|s| s.corner_rms_px.powi(2)).sum::<f64>() / n).sqrt();
        let tracked: usize = sel.iter().map(|s| s.tracked_frames).sum();
        let searched: usize = sel.iter().map(|s| s.searched_frames).sum();
        println!("{:<10} detector: recall {:.3}, corner RMS {:.3} px, {tracked} of {searched} frames tracked", g, recall, corner_rms);
        println!(
            "{:<10} Dual-Cam worst session MD {:.3} mm; probe translation RMS {:.3} mm, CRLB {:.3} mm at corner noise {:.3} px: achieved/CRLB {:.2}; detection {:.2} ms median ({:.2} p90) per frame, joint solve {:.2} ms; {} US frames without a pose",
            g, worst_md, achieved, crlb, sigma, achieved / crlb, det, det90, fuse, invalid
        );
        let poses: Vec<PoseError> = sel.iter().flat_map(|s| s.pose_errors.iter().copied()).collect();
        let model = sonotrack_edge::fuse::FuseOptions::default().model_sigma;
        let [c6, ct, cr] = covariance_coverage(&poses, model);
        let [f6, ft, fr] = covariance_coverage(&poses, (0.0, 0.0));
        let tuned = model_sigma_for_95(&poses);
        println!(
            "{:<10} covariance: of {} fused poses, inside their reported 95 % ellipsoid: pose {:.3}, translation {:.3}, rotation {:.3} (goal 0.90-0.99: {}); the fit's alone: {:.3}, {:.3}, {:.3}; model error {:.3} mm, {:.3} deg (the edge's: {:.3} mm, {:.3} deg) would put 95 % of translations and of rotations inside",
            g,
            poses.len(),
            c6,
            ct,
            cr,
            if (0.90..=0.99).contains(&c6) { "met" } else { "NOT met" },
            f6,
            ft,
            fr,
            tuned.0,
            tuned.1.to_degrees(),
            model.0,
            model.1.to_degrees()
        );
    }
    Ok(true)
}

fn main() -> ExitCode {
    tracing_subscriber::fmt().with_env_filter(tracing_subscriber::EnvFilter::from_default_env()).with_writer(std::io::stderr).init();
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Inspect { session } => inspect(session),
        Command::Detect { images, detector, json } => detect(images, *detector, *json),
        Command::Process { session, out, detector, refine, precision, us_fps } => {
            process(session, out, *detector, refine.as_deref(), *precision, *us_fps)
        }
        Command::RefineDataset { sessions, out, detector } => refine_dataset(sessions, out, *detector),
        Command::BenchRefine { set, dir, models, limit, repeat, detector } => {
            bench_refine(set, dir.as_deref(), models, *limit, *repeat, *detector)
        }
        Command::BenchTracking { set, dir, limit, detector } => bench_tracking(set, dir.as_deref(), *limit, *detector),
        Command::SerialReplay { session, port, baud, speed } => serial_replay(session, port, *baud, speed),
        Command::Replay { session, speed, wait_subscribers, report } => bus_replay(session, speed, *wait_subscribers, report.as_deref()),
        Command::BusMonitor { timeout_s, json } => bus_monitor(*timeout_s, *json),
        Command::Devices => devices(),
        Command::Tracker { camera, calibration, json, report } => tracker_node(camera, calibration, *json, report),
        Command::Fuser { calibration, report } => fuser_node(calibration, report),
        Command::Refine { calibration, models, precision, us_fps, json, report } => {
            refine_node(calibration, models, *precision, *us_fps, *json, report)
        }
        Command::Links { calibration, igtl_port, igtl_bind, no_igtl, igtl_wait_clients, serial, baud, refined, report } => links_node(
            calibration,
            LinksConfig {
                igtl: (!*no_igtl).then(|| std::net::SocketAddr::new(*igtl_bind, *igtl_port)),
                igtl_wait_clients: *igtl_wait_clients,
                serial: serial.clone().map(|p| (p, *baud)),
                refined: *refined,
            },
            report,
        ),
        Command::Recorder { calibration, dir, report } => recorder_node(calibration, dir, report),
        Command::Capture { device, stream, calibration, report } => capture_node(device, stream, calibration, report),
        Command::Run(args) => run_graph(args),
        Command::IgtlReplay { session, port, bind, speed, wait_clients } => igtl_replay(session, *bind, *port, speed, *wait_clients),
    };
    match result {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(2),
        Err(e) => {
            eprintln!("sonotrack-edge: {e}");
            ExitCode::FAILURE
        }
    }
}
