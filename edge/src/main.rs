//! `sonotrack-edge`: the edge runtime on the probe holder's board.
//!
//! Offline: tracking of recorded sessions (`process`), its accuracy on a benchmark set
//! (`bench-tracking`), what a detector sees in a photo (`detect`), what a recording holds
//! (`inspect`). Live: `run`, the supervised node graph on the shared-memory bus (fed by the V4L2
//! devices or by a recording), and each node alone (`capture`, `replay`, `tracker`, `fuser`,
//! `links`, `recorder`).

mod commands;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};
use sonotrack_edge::nodes::links::LinksConfig;
use sonotrack_edge::refine::model::Precision;
use sonotrack_vision::recorded::DetectorChoice;

use commands::{bench, live, nodes, offline};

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
    /// Copy everything a damaged recording still holds (the messages of its complete chunks,
    /// its channels, schemas and attachments) into a new, finished and indexed MCAP file.
    Recover {
        /// The damaged session (.mcap).
        input: PathBuf,
        /// The recovered session to write.
        output: PathBuf,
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
        /// The scanner's US frame rate: the refinement's lag is as many frames as fit in 300 ms
        /// [default: measured from the recording's US stamps].
        #[arg(long, value_parser = frame_rate)]
        us_fps: Option<f64>,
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
        /// The US frame rate assumed only if the stream ends before its rate is measured (sets the lag).
        #[arg(long, default_value_t = 30.0, value_parser = frame_rate)]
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
        /// The supervisor's graph status file (`run` passes it): every node restart in it is
        /// reported over OpenIGTLink (STATUS, device "Graph") and the serial link.
        #[arg(long)]
        graph_status: Option<PathBuf>,
        #[command(flatten)]
        report: ReportArg,
    },
    /// The recorder node: every stream on the bus into DIR/session-NNN.mcap (camera MJPEG passed
    /// through, the calibration attached), a chunk closed at least every second, the recording
    /// continued in the next file at a size or time limit and stopped before the disk is full.
    Recorder {
        #[arg(long)]
        calibration: PathBuf,
        #[arg(long)]
        dir: PathBuf,
        /// A file ends at the chunk before it would pass this size (bytes); the next continues.
        #[arg(long, default_value_t = sonotrack_edge::nodes::recorder::DEFAULT_MAX_FILE_BYTES)]
        max_file_bytes: u64,
        /// A file's frames span at most this much log time (seconds).
        #[arg(long, default_value_t = sonotrack_edge::nodes::recorder::DEFAULT_MAX_FILE_SECONDS)]
        max_file_seconds: f64,
        /// Free space the folder's disk keeps (bytes): recording stops before it has less (and two chunks).
        #[arg(long, default_value_t = sonotrack_edge::nodes::recorder::DEFAULT_MIN_FREE_BYTES)]
        min_free_bytes: u64,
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

fn main() -> ExitCode {
    sonotrack_shared::logging::init();
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Inspect { session } => offline::inspect(session),
        Command::Recover { input, output } => offline::recover(input, output),
        Command::Detect { images, detector, json } => offline::detect(images, *detector, *json),
        Command::Process { session, out, detector, refine, precision, us_fps } => {
            offline::process(session, out, *detector, refine.as_deref(), *precision, *us_fps)
        }
        Command::RefineDataset { sessions, out, detector } => offline::refine_dataset(sessions, out, *detector),
        Command::BenchRefine { set, dir, models, limit, repeat, detector } => {
            bench::bench_refine(set, dir.as_deref(), models, *limit, *repeat, *detector)
        }
        Command::BenchTracking { set, dir, limit, detector } => bench::bench_tracking(set, dir.as_deref(), *limit, *detector),
        Command::SerialReplay { session, port, baud, speed } => live::serial_replay(session, port, *baud, speed),
        Command::Replay { session, speed, wait_subscribers, report } => {
            live::bus_replay(session, speed, *wait_subscribers, report.as_deref())
        }
        Command::BusMonitor { timeout_s, json } => live::bus_monitor(*timeout_s, *json),
        Command::Devices => live::devices(),
        Command::Tracker { camera, calibration, json, report } => nodes::tracker_node(camera, calibration, *json, report),
        Command::Fuser { calibration, report } => nodes::fuser_node(calibration, report),
        Command::Refine { calibration, models, precision, us_fps, json, report } => {
            nodes::refine_node(calibration, models, *precision, *us_fps, *json, report)
        }
        Command::Links { calibration, igtl_port, igtl_bind, no_igtl, igtl_wait_clients, serial, baud, refined, graph_status, report } => {
            nodes::links_node(
                calibration,
                LinksConfig {
                    igtl: (!*no_igtl).then(|| std::net::SocketAddr::new(*igtl_bind, *igtl_port)),
                    igtl_wait_clients: *igtl_wait_clients,
                    serial: serial.clone().map(|p| (p, *baud)),
                    refined: *refined,
                    graph_status: graph_status.clone(),
                },
                report,
            )
        }
        Command::Recorder { calibration, dir, max_file_bytes, max_file_seconds, min_free_bytes, report } => {
            let limits = sonotrack_edge::nodes::recorder::RecorderLimits {
                max_file_bytes: *max_file_bytes,
                max_file_seconds: *max_file_seconds,
                min_free_bytes: *min_free_bytes,
            };
            nodes::recorder_node(calibration, dir, limits, report)
        }
        Command::Capture { device, stream, calibration, report } => nodes::capture_node(device, stream, calibration, report),
        Command::Run(args) => live::run_graph(args),
        Command::IgtlReplay { session, port, bind, speed, wait_clients } => live::igtl_replay(session, *bind, *port, speed, *wait_clients),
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

/// A frame rate from the command line: frames per second, finite, above 0 and at most 1000.
fn frame_rate(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(fps) if fps > 0.0 && fps <= 1000.0 => Ok(fps),
        Ok(fps) => Err(format!("{fps} frames/s: expected a rate above 0 and at most 1000")),
        Err(e) => Err(format!("{text:?}: {e}")),
    }
}
