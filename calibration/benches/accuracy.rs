//! Accuracy of the calibration toolkit on simulated recordings of a holder built to tolerance
//! (intrinsics, mounts and image plane off the design; latency offsets wrong): the four
//! commands run in order, the result compared with the holder's truth, printed beside the goals.
//!
//! `cargo bench -p sonotrack-calibration --bench accuracy -- [--profile realistic|ideal] [--out-dir DIR] [--seed N]`

#[path = "../tests/common/mod.rs"]
mod common;

use clap::Parser;
use sonotrack_hil_tests::realism::{Profile, Realism};

#[derive(Parser)]
#[command(about = "Calibration accuracy on simulated recordings of a holder built to tolerance")]
struct Args {
    /// Where the sessions and results go (sessions already there are reused; default
    /// bench_out/calibration_PROFILE).
    #[arg(long = "out-dir")]
    out_dir: Option<std::path::PathBuf>,
    #[arg(long, default_value_t = 21)]
    seed: u64,
    /// The recordings' error sources: realistic (board as printed, webcam optics, clocks,
    /// scanner and grabber) or ideal.
    #[arg(long, value_enum, default_value = "realistic")]
    profile: Profile,
    /// Accepted for `cargo bench`.
    #[arg(long, hide = true)]
    bench: bool,
}

fn main() {
    let args = Args::parse();
    let out_dir = args.out_dir.clone().unwrap_or_else(|| format!("bench_out/calibration_{}", args.profile.name()).into());
    let dir = if out_dir.is_absolute() { out_dir } else { std::env::current_dir().unwrap().join("..").join(&out_dir) };
    let s = common::sessions(
        &dir,
        &common::Scale { board_s: 42.0, target_s: 36.0, motion_s: 30.0 },
        args.seed,
        true,
        &Realism::of(args.profile),
    );
    let (est, truth, log) = common::chain(env!("CARGO_BIN_EXE_sonotrack-calib"), &s, &dir);
    print!("{log}");
    let a = sonotrack_calibration::accuracy::compare(&est, &truth);
    println!();
    for line in common::table(&a, &common::intrinsics_rms(&log)) {
        println!("{line}");
    }
    println!("sessions and results: {}", dir.display());
}
