//! `sonotrack-calib`: the calibration toolkit that writes the `calibration.toml` the edge reads.
//!
//! Today it checks and prints a calibration, from a file or from the one a session carries, and
//! can write it out; estimating intrinsics, extrinsics and latencies grows here next.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use sonotrack_shared::calibration::Calibration;
use sonotrack_shared::se3::to_report_vector;
use sonotrack_shared::session::Session;

#[derive(Parser)]
#[command(name = "sonotrack-calib", version, about = "sonotrack calibration toolkit")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Validate and print a calibration: a calibration.toml, or a session (.mcap) that has one
    /// attached. Every bad field is reported with its name.
    Show {
        file: PathBuf,
        /// Also write the calibration to this file.
        #[arg(long)]
        write: Option<PathBuf>,
    },
}

fn load(file: &Path) -> Result<Calibration, String> {
    if file.extension().is_some_and(|e| e == "mcap") {
        Session::open(file).and_then(|s| s.calibration()).map_err(|e| e.to_string())
    } else {
        Calibration::load(file).map_err(|e| e.to_string())
    }
}

fn show(file: &Path, write: Option<&Path>) -> Result<(), String> {
    let cal = load(file)?;
    let b = &cal.board;
    println!("board: {}x{} {:?}, tags {} mm, gaps {} mm", b.rows, b.cols, b.family, b.tag_size_mm, b.gap_mm);
    for (name, c) in &cal.cameras {
        let v = to_report_vector(&c.t_probe_cam.to_pose());
        println!(
            "camera {name}: {}x{} f ({:.2}, {:.2}) c ({:.2}, {:.2}) k1 {:.4}; rolling shutter {} us/row; T_probe_cam xyz ({:.1}, {:.1}, {:.1}) mm rpy ({:.2}, {:.2}, {:.2}) deg",
            c.width, c.height, c.fx, c.fy, c.cx, c.cy, c.distortion[0], c.line_time_ns as f64 / 1e3, v[0], v[1], v[2], v[3], v[4], v[5]
        );
    }
    let u = &cal.ultrasound;
    let v = to_report_vector(&u.t_probe_image.to_pose());
    println!(
        "ultrasound: crop {}x{} at ({}, {}) of {}x{} -> {}x{} at {:.4} x {:.4} mm; T_probe_image xyz ({:.2}, {:.2}, {:.2}) mm rpy ({:.2}, {:.2}, {:.2}) deg",
        u.crop.width, u.crop.height, u.crop.x, u.crop.y, u.grabber_width, u.grabber_height, u.output_width, u.output_height, u.pixel_spacing_mm[0], u.pixel_spacing_mm[1], v[0], v[1], v[2], v[3], v[4], v[5]
    );
    let l = &cal.latency_ns;
    println!("latency offsets: cam_left {} ns, cam_right {} ns, us {} ns, tracker {} ns", l.cam_left, l.cam_right, l.us, l.tracker);
    if let Some(out) = write {
        let text = cal.to_toml_string().map_err(|e| e.to_string())?;
        std::fs::write(out, text).map_err(|e| format!("{}: {e}", out.display()))?;
        println!("written: {}", out.display());
    }
    Ok(())
}

fn main() -> ExitCode {
    tracing_subscriber::fmt().with_env_filter(tracing_subscriber::EnvFilter::from_default_env()).with_writer(std::io::stderr).init();
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Show { file, write } => show(file, write.as_deref()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("sonotrack-calib: {e}");
            ExitCode::FAILURE
        }
    }
}
