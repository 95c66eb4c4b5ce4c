//! Accuracy of the calibration toolkit on simulated recordings of a holder built to tolerance
//! (intrinsics, mounts and image plane off the design; latency offsets wrong): the four
//! commands run in order, the result compared with the holder's truth, printed beside the goals.
//!
//! `cargo bench -p sonotrack-calibration --bench accuracy -- [--out-dir DIR] [--seed N]`

#[path = "../tests/common/mod.rs"]
mod common;

use clap::Parser;

#[derive(Parser)]
#[command(about = "Calibration accuracy on simulated recordings of a holder built to tolerance")]
struct Args {
    /// Where the sessions and results go (sessions already there are reused).
    #[arg(long = "out-dir", default_value = "bench_out/calibration")]
    out_dir: std::path::PathBuf,
    #[arg(long, default_value_t = 21)]
    seed: u64,
    /// Accepted for `cargo bench`.
    #[arg(long, hide = true)]
    bench: bool,
}

fn main() {
    let args = Args::parse();
    let dir = if args.out_dir.is_absolute() {
        args.out_dir.clone()
    } else {
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(&args.out_dir)
    };
    let s = common::sessions(&dir, &common::Scale { board_s: 42.0, target_s: 36.0, motion_s: 30.0 }, args.seed, true);
    let (est, truth, log) = common::chain(env!("CARGO_BIN_EXE_sonotrack-calib"), &s, &dir);
    print!("{log}");
    let a = sonotrack_calibration::accuracy::compare(&est, &truth);
    println!();
    for line in common::table(&a, &common::intrinsics_rms(&log)) {
        println!("{line}");
    }
    println!("sessions and results: {}", dir.display());
}
