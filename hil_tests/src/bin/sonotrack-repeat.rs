//! `sonotrack-repeat`: a long session made from a short one, for memory benchmarks and soak
//! tests (see `sonotrack_hil_tests::repeat`). The probe jumps back to the start at every seam,
//! so the output is for memory and soak measurements, not for accuracy.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{ArgGroup, Parser};
use indicatif::{ProgressBar, ProgressStyle};
use sonotrack_hil_tests::repeat::{repeat, Repetitions};

/// Write a session's messages N times back to back, each repetition moved by the input's span
/// plus one frame period on every clock (log time, publish time, header.stamp, ground truth
/// alike), sequence numbers continued per channel, /tf_static and the attachments once.
/// The probe jumps back to the start at every seam (a tracker loses it for a frame or two):
/// fine for memory and soak measurements, not for accuracy.
#[derive(Parser)]
#[command(name = "sonotrack-repeat", version)]
#[command(group(ArgGroup::new("length").required(true).args(["times", "duration_s"])))]
struct Cli {
    /// The session to repeat (.mcap)
    input: PathBuf,
    /// How many times to write it
    #[arg(long)]
    times: Option<u32>,
    /// Or: as many whole repetitions as cover this many seconds
    #[arg(long)]
    duration_s: Option<f64>,
    /// The repeated session to write (.mcap)
    #[arg(long)]
    out: PathBuf,
}

fn main() -> ExitCode {
    sonotrack_shared::logging::init();
    let cli = Cli::parse();
    let reps = match (cli.times, cli.duration_s) {
        (Some(n), _) => Repetitions::Times(n),
        (None, Some(d)) if d.is_finite() && d > 0.0 => Repetitions::Covering((d * 1e9) as i64),
        (None, d) => {
            eprintln!("sonotrack-repeat: --duration-s: expected a positive number of seconds, got {d:?}");
            return ExitCode::FAILURE;
        }
    };
    let pb = ProgressBar::new(0).with_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} messages, {elapsed} ({eta} left)").unwrap().progress_chars("=> "),
    );
    match repeat(&cli.input, &cli.out, reps, Some(&pb)) {
        Ok(s) => {
            pb.finish_and_clear();
            println!(
                "{}: {} repetitions of {} ({:.3} s apart, frame period {:.3} ms), {} messages, {} attachments",
                cli.out.display(),
                s.times,
                cli.input.display(),
                s.plan.shift_ns as f64 * 1e-9,
                s.plan.frame_period_ns as f64 * 1e-6,
                s.messages_written,
                s.attachments
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            pb.abandon();
            eprintln!("sonotrack-repeat: {e}");
            ExitCode::FAILURE
        }
    }
}
