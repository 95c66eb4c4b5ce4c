//! `sonotrack-sim`: writes simulated sessions (with ground truth) in the edge's recording format,
//! generates benchmark sets, and measures the simulator against its own physics.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use sonotrack_hil_tests::bench::{pattern_of, BenchSet};
use sonotrack_hil_tests::checks;
use sonotrack_hil_tests::holder::{calibrate_holder, HolderPlan};
use sonotrack_hil_tests::motion::Pattern;
use sonotrack_hil_tests::preview::{plot_speckle_curve, write_preview};
use sonotrack_hil_tests::realism::{Profile, Realism, Source};
use sonotrack_hil_tests::schedule::SimConfig;
use sonotrack_hil_tests::session::{schedule, simulate, SimSummary, World};
use sonotrack_shared::calibration::Calibration;

#[derive(Parser)]
#[command(
    name = "sonotrack-sim",
    version,
    about = "Simulate camera-guided freehand ultrasound sessions with ground truth",
    long_about = "Simulates a scan of a forearm phantom with the sonotrack probe holder: two rolling-shutter \
webcams looking at the AprilTag board, a linear probe's B-mode video and an optical tracker, each with its own \
clock, latency, jitter and dropped frames. Writes one MCAP session in the edge's recording layout with ground \
truth under /gt/ and the true calibration attached.",
    args_conflicts_with_subcommands = true
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    session: SessionArgs,
}

#[derive(Args)]
struct SessionArgs {
    /// Scan pattern, or a calibration sweep (board-sweep, target-scan, nwire-scan).
    #[arg(long, value_enum, default_value = "linear")]
    pattern: Pattern,
    /// Seed: the same seed gives the same file.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Length of the session in seconds.
    #[arg(long = "duration-s", default_value_t = 30.0)]
    duration_s: f64,
    /// The session file to write.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Also write preview pictures (PNG) into this folder.
    #[arg(long)]
    preview: Option<PathBuf>,
    /// Ultrasound frame rate (the scanner's video: 30, or 10 for deep presets).
    #[arg(long = "us-fps", default_value_t = 30.0)]
    us_fps: f64,
    /// Probability that a device drops a frame.
    #[arg(long = "drop-rate", default_value_t = 0.005)]
    drop_rate: f64,
    /// Samples per camera pixel (anti-aliasing and motion blur): 1, 4, 16 or 64.
    #[arg(long, default_value_t = 4)]
    samples: usize,
    /// Render the cameras without sensor noise.
    #[arg(long = "no-noise")]
    no_noise: bool,
    /// Leave the scanning hand out of the cameras' view.
    #[arg(long = "no-hand")]
    no_hand: bool,
    /// Camera frame rate.
    #[arg(long = "cam-fps", default_value_t = 30.0)]
    cam_fps: f64,
    /// Simulate a holder built to tolerance (intrinsics, mounts and image plane off the design,
    /// from this seed); its truth is attached as true_calibration.toml. What calibration.toml
    /// holds: with the ideal profile the design (an uncalibrated holder, for `sonotrack-calib`
    /// to calibrate); with the realistic profile the --calibration given, else the truth.
    #[arg(long = "holder-seed")]
    holder_seed: Option<u64>,
    /// Make the attached latency offsets wrong by these ms (left,right,us,tracker): each stream's
    /// stamps come out that much late, for `sonotrack-calib temporal` to find.
    #[arg(long = "latency-error-ms", value_delimiter = ',', allow_hyphen_values = true)]
    latency_error_ms: Option<Vec<f64>>,
    /// The board sweep's largest tilt each way, degrees.
    #[arg(long = "sweep-tilt-deg", default_value_t = 30.0)]
    sweep_tilt_deg: f64,
    /// Re-plug the optical tracker this many seconds in: it is away for 0.3 s and its clock
    /// restarts from 0 (the recorded stamps' constant offset no longer holds).
    #[arg(long = "tracker-clock-step-s")]
    tracker_clock_step_s: Option<f64>,
    /// Error sources: `realistic` (board as printed, webcam optics, clocks, scanner and grabber,
    /// the holder's estimated calibration) or `ideal` (none: the floor of every figure).
    #[arg(long, value_enum, default_value = "realistic")]
    profile: Profile,
    /// Error sources of the profile to leave out (comma-separated).
    #[arg(long, value_enum, value_delimiter = ',')]
    without: Vec<Source>,
    /// The holder's calibration as estimated (`sonotrack-sim calibrate-holder` writes one):
    /// attached as calibration.toml. Without it the calibration source attaches the truth.
    #[arg(long)]
    calibration: Option<PathBuf>,
}

#[derive(Subcommand)]
enum Command {
    /// Generate every session of a benchmark set (e.g. hil_tests/bench/v1.toml).
    GenerateSet {
        #[arg(long)]
        set: PathBuf,
        /// Where to write the sessions (default: the set's out_dir, relative to the set file).
        #[arg(long = "out-dir")]
        out_dir: Option<PathBuf>,
        /// Regenerate sessions that already exist.
        #[arg(long)]
        force: bool,
    },
    /// Calibrate a holder built to tolerance the way a clinic does, once: simulate its board
    /// sweep, bead scan and motion scan and run `sonotrack-calib` (intrinsics, hand-eye,
    /// image-to-probe, temporal) on them; writes DIR/calibration.toml.
    CalibrateHolder {
        #[arg(long = "holder-seed")]
        holder_seed: u64,
        #[arg(long = "out-dir")]
        out_dir: PathBuf,
        /// Error sources of the recordings (the calibration source itself does not apply).
        #[arg(long, value_enum, default_value = "realistic")]
        profile: Profile,
        /// The sonotrack-calib binary (default: beside this one).
        #[arg(long = "calib-bin")]
        calib_bin: Option<PathBuf>,
        /// Record again even where the recordings exist.
        #[arg(long)]
        force: bool,
    },
    /// Measure the simulator: corner geometry on noise-free renders, speckle decorrelation with
    /// elevational distance, vessel masks against the phantom; prints the figures.
    SelfCheck {
        /// Write the speckle correlation curve (PNG) here.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Camera frames to measure per camera.
        #[arg(long, default_value_t = 6)]
        frames: usize,
    },
}

fn progress(len: u64, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(len);
    pb.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} frames, {elapsed} ({eta} left)").unwrap().progress_chars("=> "),
    );
    pb.set_message(what.to_string());
    pb
}

fn sources(r: &Realism) -> String {
    let names: Vec<&str> = r.sources().iter().map(|s| s.name()).collect();
    if names.is_empty() {
        "none".into()
    } else {
        names.join(",")
    }
}

fn report(cfg: &SimConfig, s: &SimSummary, out: &Path) {
    let real = cfg.duration_s;
    println!(
        "{}: {} s of {} seed {} ({} profile; sources: {}): {}+{} camera frames, {} US frames, {} tracker samples; dropped L {} R {} US {} tracker {}",
        out.display(),
        real,
        cfg.pattern.name(),
        cfg.seed,
        cfg.realism.profile.name(),
        sources(&cfg.realism),
        s.camera_frames[0],
        s.camera_frames[1],
        s.us_frames,
        s.tracker_samples,
        s.dropped[0],
        s.dropped[1],
        s.dropped[2],
        s.dropped[3]
    );
    println!(
        "simulated {real:.1} s in {:.1} s wall on {} threads ({:.2} s of wall time per s of session; budget 2.0), {:.1} MB",
        s.wall_seconds,
        rayon::current_num_threads(),
        s.wall_seconds / real,
        s.file_bytes as f64 / 1e6
    );
}

fn run_session(a: &SessionArgs) -> Result<(), String> {
    let out = a.out.as_ref().ok_or("--out FILE.mcap is required (or use a subcommand; see --help)")?;
    let mut cfg = SimConfig::new(a.pattern, a.seed, a.duration_s);
    cfg.us_fps = a.us_fps;
    cfg.drop_rate = a.drop_rate;
    cfg.samples = a.samples;
    cfg.sensor_noise = !a.no_noise;
    cfg.hand = !a.no_hand;
    cfg.cam_fps = a.cam_fps;
    cfg.holder_seed = a.holder_seed;
    if let Some(v) = &a.latency_error_ms {
        cfg.latency_error_ms = v
            .as_slice()
            .try_into()
            .map_err(|_| format!("--latency-error-ms: expected 4 values (left,right,us,tracker), found {}", v.len()))?;
    }
    cfg.sweep_tilt_deg = a.sweep_tilt_deg;
    if let Some(at) = a.tracker_clock_step_s {
        if !(at > 0.0 && at < a.duration_s) {
            return Err(format!("--tracker-clock-step-s {at}: expected a time within the session, 0 < s < {}", a.duration_s));
        }
        cfg.tracker_clock_step_at_s = Some(at);
    }
    if a.calibration.is_some() && a.holder_seed.is_none() {
        return Err("--calibration FILE is a holder's estimate: give that holder's --holder-seed too".into());
    }
    let mut realism = Realism::of(a.profile);
    for w in &a.without {
        realism.turn_off(*w);
    }
    if realism.estimated_calibration {
        match &a.calibration {
            Some(p) => cfg.attach_calibration = Some(Calibration::load(p).map_err(|e| e.to_string())?),
            None => {
                tracing::warn!(
                    "no --calibration given: the holder's true calibration is attached (sonotrack-sim calibrate-holder estimates one)"
                );
                realism.turn_off(Source::Calibration);
                cfg.attach_truth = true;
            }
        }
    } else if a.calibration.is_some() {
        return Err(match a.profile {
            Profile::Ideal => "--calibration FILE: the ideal profile attaches the design calibration; use --profile realistic".into(),
            Profile::Realistic => "--calibration FILE needs the calibration source (it is in --without)".into(),
        });
    } else if a.profile == Profile::Realistic {
        cfg.attach_truth = true;
    }
    cfg = cfg.with_realism(realism);
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let pb = progress(0, &format!("{} seed {}", cfg.pattern.name(), cfg.seed));
    let summary = simulate(&cfg, out, Some(&pb)).map_err(|e| e.to_string())?;
    pb.finish_and_clear();
    report(&cfg, &summary, out);
    if let Some(dir) = &a.preview {
        let world = World::new(&cfg).map_err(|e| e.to_string())?;
        let sched = schedule(&world);
        for p in write_preview(&world, &sched, dir).map_err(|e| e.to_string())? {
            println!("preview: {}", p.display());
        }
    }
    Ok(())
}

/// The calibration tool beside this binary (they are built into one folder).
fn calib_beside_me() -> Result<PathBuf, String> {
    let me = std::env::current_exe().map_err(|e| format!("cannot find this binary's folder: {e}"))?;
    let bin = me.with_file_name("sonotrack-calib");
    if bin.exists() {
        Ok(bin)
    } else {
        Err(format!("{}: missing; build it (cargo build --release -p sonotrack-calibration) or pass --calib-bin", bin.display()))
    }
}

fn holder(seed: u64, dir: &Path, profile: Profile, calib_bin: Option<&Path>, force: bool) -> Result<Calibration, String> {
    let bin = match calib_bin {
        Some(b) => b.to_path_buf(),
        None => calib_beside_me()?,
    };
    let mut realism = Realism::of(profile);
    realism.turn_off(Source::Calibration);
    let plan = HolderPlan::clinic(seed, realism);
    let pb = progress(0, &format!("holder {seed}"));
    let result = calibrate_holder(&plan, dir, &bin, force, Some(&pb)).map_err(|e| e.to_string());
    pb.finish_and_clear();
    let cal = result?;
    println!("holder {seed}: {}", dir.join("calibration.toml").display());
    Ok(cal)
}

fn generate_set(set_path: &Path, out_dir: Option<&Path>, force: bool) -> Result<(), String> {
    let set = BenchSet::load(set_path).map_err(|e| e.to_string())?;
    let dir = out_dir.map_or_else(|| set.default_dir(set_path), Path::to_path_buf);
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let total = std::time::Instant::now();
    let profile = if set.profile == "realistic" { Profile::Realistic } else { Profile::Ideal };
    let mut holders = std::collections::BTreeMap::new();
    if profile == Profile::Realistic {
        for h in &set.holders {
            holders.insert(h.seed, holder(h.seed, &dir.join(format!("holders/h{}", h.seed)), profile, None, force)?);
        }
    }
    for (s, path) in set.sessions.iter().zip(set.paths(&dir)) {
        if path.exists() && !force {
            println!("{}: exists (use --force to regenerate)", path.display());
            continue;
        }
        let mut cfg = SimConfig::new(pattern_of(s), s.seed, set.duration_of(s)).with_realism(Realism::of(profile));
        cfg.holder_seed = s.holder;
        if profile == Profile::Realistic {
            match s.holder.and_then(|h| holders.get(&h)) {
                Some(c) => cfg.attach_calibration = Some(c.clone()),
                None => {
                    // The design holder has no calibration recordings: a perfect calibration.
                    let mut r = cfg.realism.clone();
                    r.turn_off(Source::Calibration);
                    cfg = cfg.with_realism(r);
                    cfg.attach_truth = true;
                }
            }
        }
        let pb = progress(0, &format!("{} {} seed {}", set.name, s.pattern, s.seed));
        // Write next to the target and rename, so an interrupted run leaves no half file behind.
        let tmp = path.with_extension("mcap.partial");
        let summary = simulate(&cfg, &tmp, Some(&pb)).map_err(|e| e.to_string())?;
        std::fs::rename(&tmp, &path).map_err(|e| format!("{}: {e}", path.display()))?;
        pb.finish_and_clear();
        report(&cfg, &summary, &path);
    }
    println!(
        "benchmark set {} ({} sessions) in {} after {:.0} s",
        set.name,
        set.sessions.len(),
        dir.display(),
        total.elapsed().as_secs_f64()
    );
    Ok(())
}

fn self_check(out: Option<&Path>, frames: usize) -> Result<(), String> {
    let mut cfg = SimConfig::new(Pattern::S, 7, 10.0);
    cfg.samples = 64;
    let world = World::new(&cfg).map_err(|e| e.to_string())?;
    let sched = schedule(&world);
    println!("corner projection error, noise-free renders ({} samples/pixel), tags with cells >= 4.5 px:", cfg.samples);
    println!("  {:<6} {:<8} {:>8} {:>10} {:>10} {:>10}", "camera", "motion", "corners", "median px", "rms px", "max px");
    for (i, name) in ["left", "right"].iter().enumerate() {
        let step = (sched.cameras[i].len() / frames.max(1)).max(1);
        let events: Vec<_> = sched.cameras[i].iter().step_by(step).take(frames).cloned().collect();
        for frozen in [true, false] {
            let c = checks::corner_projection_error(&world, &events, frozen).map_err(|e| e.to_string())?;
            println!(
                "  {:<6} {:<8} {:>8} {:>10.3} {:>10.3} {:>10.3}",
                name,
                if frozen { "still" } else { "moving" },
                c.corners,
                c.median_px,
                c.rms_px,
                c.max_px
            );
        }
    }
    let bases: Vec<_> =
        [0.5, 3.0, 5.5, 8.0].iter().map(|s| world.image_at(sonotrack_hil_tests::session::SESSION_T0_NS + (s * 1e9) as i64)).collect();
    let distances: Vec<f64> = (0..=12).map(|k| k as f64 * 0.125).collect();
    let curve = checks::speckle_correlation(&world.us, &world.phantom, &bases, &distances);
    println!(
        "speckle intensity correlation against elevational distance (PSF elevational FWHM {} mm, {} base planes):",
        world.us.psf_fwhm_mm[2],
        bases.len()
    );
    println!("  {:>8} {:>10} {:>10} {:>8}", "d mm", "measured", "predicted", "diff");
    for p in &curve {
        println!("  {:>8.3} {:>10.3} {:>10.3} {:>+8.3}", p.elevation_mm, p.measured, p.predicted, p.measured - p.predicted);
    }
    let mut mask_rows = Vec::new();
    for e in sched.us.iter().step_by(15) {
        let t = world.image_at(e.capture);
        let f =
            sonotrack_hil_tests::ultrasound::render_us(&world.us, &t, &world.phantom, sonotrack_hil_tests::ultrasound::Content::Anatomy, 0);
        mask_rows.extend(checks::mask_against_phantom(&f.mask, &world.us, &world.phantom, &t));
    }
    let worst_c = mask_rows.iter().map(|m| m.centroid_error_mm).fold(0.0, f64::max);
    let worst_a = mask_rows.iter().map(|m| (m.area_mm2 / m.predicted_area_mm2 - 1.0).abs()).fold(0.0, f64::max);
    println!(
        "vessel masks against the phantom's tubes: {} cuts, worst centroid error {:.3} mm, worst area error {:.1} %",
        mask_rows.len(),
        worst_c,
        100.0 * worst_a
    );
    if let Some(dir) = out {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let path = dir.join("speckle_correlation.png");
        plot_speckle_curve(&curve, &path)?;
        println!("plot: {}", path.display());
    }
    Ok(())
}

fn main() -> ExitCode {
    sonotrack_shared::logging::init();
    let cli = Cli::parse();
    let result = match &cli.command {
        None => run_session(&cli.session),
        Some(Command::GenerateSet { set, out_dir, force }) => generate_set(set, out_dir.as_deref(), *force),
        Some(Command::SelfCheck { out, frames }) => self_check(out.as_deref(), *frames),
        Some(Command::CalibrateHolder { holder_seed, out_dir, profile, calib_bin, force }) => {
            holder(*holder_seed, out_dir, *profile, calib_bin.as_deref(), *force).map(|_| ())
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("sonotrack-sim: {e}");
            ExitCode::FAILURE
        }
    }
}
