//! `sonotrack-edge`: the edge runtime on the probe holder's board.
//!
//! Today it inspects recordings (what the edge wrote, or the simulator): topics, rates, the frames
//! each device lost, and how much of a damaged file is still readable; and it shows what a tag
//! detector finds in any photo or frame. Pose tracking, the live runtime and the links grow here
//! next (see the open issues).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};
use serde::Serialize;
use sonotrack_edge::detect::opencv_aruco::OpenCvArucoDetector;
use sonotrack_edge::detect::{TagDetection, TagDetector};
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
        #[arg(long, value_enum, default_value = "opencv")]
        detector: DetectorKind,
        /// One JSON object per image instead of text.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Clone, Copy, ValueEnum)]
enum DetectorKind {
    /// OpenCV 4.6's aruco module, DICT_APRILTAG_36h11, sub-pixel corners.
    Opencv,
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
    };
    for path in images {
        let img = opencv::imgcodecs::imread(path, opencv::imgcodecs::IMREAD_GRAYSCALE).map_err(|e| format!("{}: {e}", path.display()))?;
        if img.empty() {
            return Err(format!("{}: not an image OpenCV can read (missing, unreadable or not an image format)", path.display()));
        }
        let (w, h) = (img.cols() as u32, img.rows() as u32);
        let bytes = img.data_bytes().map_err(|e| format!("{}: {e}", path.display()))?;
        let view = GrayView::new(w, h, img.mat_step().get(0).copied().unwrap_or(w as usize) as u32, bytes)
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

fn main() -> ExitCode {
    tracing_subscriber::fmt().with_env_filter(tracing_subscriber::EnvFilter::from_default_env()).with_writer(std::io::stderr).init();
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Inspect { session } => inspect(session),
        Command::Detect { images, detector, json } => detect(images, *detector, *json),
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
