//! `sonotrack-calib`: the calibration toolkit that writes the `calibration.toml` the edge reads.
//!
//! Each command reads a calibration recording (and the calibration so far: a file, or the one
//! the session carries), estimates one part, prints it with its residuals, and writes the whole
//! file back with that part replaced. The order a new holder is calibrated in: `intrinsics` (a
//! board sweep), `hand-eye` (the same sweep, with the optical tracker), `image-to-probe` (a bead
//! scan), `temporal` (a scan with motion).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::{Isometry3, Point3};
use opencv::prelude::*;
use sonotrack_calibration::corners::{refine_corners, CornerOptions};
use sonotrack_calibration::handeye::{camera_to_camera, solve_hand_eye, tracker_between, StillPose};
use sonotrack_calibration::image_plane::{find_target, solve_image_plane, still_targets, TargetSighting};
use sonotrack_calibration::input::{camera_views, tracker_poses, us_frames};
use sonotrack_calibration::intrinsics::{calibrate, solve_pnp, DistortionModel, IntrinsicsOptions, IntrinsicsResult};
use sonotrack_calibration::output::{camera_info_yaml, set_intrinsics, set_t_probe_cam, write_calibration};
use sonotrack_calibration::plots;
use sonotrack_calibration::temporal::{
    angular_velocity, check_motion, estimate_image_lag, estimate_lag, image_shifts, rolling_shutter_poses, LagEstimate,
};
use sonotrack_calibration::views::{board_views, still_runs, BoardView, Readout};
use sonotrack_shared::board::Board;
use sonotrack_shared::calibration::{Calibration, TransformEntry};
use sonotrack_shared::image::GrayView;
use sonotrack_shared::se3::to_report_vector;
use sonotrack_shared::session::Session;
use sonotrack_vision::detect::quad::QuadDetector;
use sonotrack_vision::detect::TagDetector;
use sonotrack_vision::track::CameraFrame;

mod plus_commands;

#[derive(Parser)]
#[command(
    name = "sonotrack-calib",
    version,
    about = "sonotrack calibration toolkit: intrinsics, camera and image-plane extrinsics, latencies",
    long_about = "Calibrates a probe holder from recordings made with its AprilTag board and writes the calibration.toml \
the edge reads. Calibrate in this order: `intrinsics` and `hand-eye` from a board sweep (the probe held still in 20 or \
more poses over the board, the optical tracker recording), `image-to-probe` from a bead scan (or, with --nwire, an \
N-wire phantom scan as PLUS's fCal takes it), `temporal` from a scan with lively motion (or PLUS buffers of a water-tank \
bottom). `export-plus` and `import-plus` carry calibrations to and from PLUS device sets. Each command starts from --calibration (or the calibration the session carries) and writes it \
back with its part replaced."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Args)]
struct Common {
    /// The calibration recording (.mcap).
    #[arg(long)]
    session: Option<PathBuf>,
    /// The calibration so far (default: the one the session carries).
    #[arg(long)]
    calibration: Option<PathBuf>,
    /// Write the updated calibration.toml here.
    #[arg(long)]
    write: Option<PathBuf>,
    /// Write a JSON report and pictures (PNG) into this folder.
    #[arg(long = "out-dir")]
    out_dir: Option<PathBuf>,
    /// Simulated sessions only: use the simulator's true tag corners instead of detecting them
    /// (the calibration's own error floor).
    #[arg(long = "true-corners")]
    true_corners: bool,
    /// The cameras' gamma (pixel = linear^(1/gamma)), undone before corners are refined; 1 for
    /// cameras with a linear response.
    #[arg(long, default_value_t = 2.2)]
    gamma: f64,
}

impl Common {
    fn corner_options(&self) -> CornerOptions {
        CornerOptions { gamma: self.gamma, ..Default::default() }
    }
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum CameraChoice {
    Left,
    Right,
    Both,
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
    /// How far a calibration is from a simulated holder's truth: focal lengths, principal
    /// points, hand-eye, the image plane's points and the latency offsets (relative to the left
    /// camera), the figures the toolkit's goals are stated in.
    Accuracy {
        /// The calibration to judge (calibration.toml, or a session with one attached).
        #[arg(long)]
        calibration: PathBuf,
        /// The truth: a simulated session (its true_calibration.toml attachment) or a TOML file.
        #[arg(long)]
        truth: PathBuf,
    },
    /// Camera intrinsics from still views of the board (a board sweep session, or a folder of
    /// images), by OpenCV's calibrateCamera; reports coverage, per-view RMS and parameter
    /// standard deviations, writes the camera block and ROS camera_info YAML.
    Intrinsics {
        #[command(flatten)]
        common: Common,
        /// Which camera.
        #[arg(long, value_enum, default_value = "both")]
        camera: CameraChoice,
        /// A folder of images (PNG/JPEG) of the board instead of a session (one camera).
        #[arg(long)]
        images: Option<PathBuf>,
        /// Lens model.
        #[arg(long, value_enum, default_value = "plumb_bob")]
        model: DistortionModel,
        /// At most this many views go into the fit, chosen for tilt and coverage.
        #[arg(long = "max-views", default_value_t = 40)]
        max_views: usize,
    },
    /// Camera-to-probe extrinsics of both cameras from a board sweep recorded with the optical
    /// tracker (/tracker/probe_pose): AX = ZB by OpenCV, refined jointly on reprojection error;
    /// also camera to camera and its consistency with the two.
    HandEye {
        #[command(flatten)]
        common: Common,
    },
    /// The ultrasound image plane on the probe (T_probe_image) and its pixel spacing, from a
    /// scan of a bead in water held still in many poses, with the optical tracker.
    ///
    /// With --nwire, instead: from frames of an N-wire phantom (PLUS's fCal method), the
    /// session's (--session, the probe poses from its optical tracker, the phantom's registration
    /// from its phantom_registration.xml or --phantom-registration) or PLUS sequences'
    /// (--plus-sequence, poses from their ProbeToTracker and ReferenceToTracker, the phantom's
    /// PhantomToReference from --phantom-registration or the phantom's own device set).
    ImageToProbe {
        #[command(flatten)]
        common: Common,
        /// The bead's peak brightness must reach this (0-255).
        #[arg(long = "min-peak", default_value_t = 120)]
        min_peak: u8,
        /// Calibrate with this N-wire phantom: a built-in one (fcal2, fcal3, sonotrack-n3) or a
        /// PLUS device set with a PhantomDefinition and Segmentation.
        #[arg(long)]
        nwire: Option<String>,
        /// PLUS tracked sequences of the phantom (instead of --session).
        #[arg(long = "plus-sequence", requires = "nwire")]
        plus_sequence: Vec<PathBuf>,
        /// A PLUS device set holding the phantom's registration: Phantom to Tracker for a session
        /// (default: the session's phantom_registration.xml), Phantom to Reference (or Tracker)
        /// for PLUS sequences (default: the --nwire device set's own).
        #[arg(long = "phantom-registration", requires = "nwire")]
        phantom_registration: Option<PathBuf>,
        /// With --plus-sequence and --calibration: which image the sequences' frames are (the
        /// edge's output frames, or the grabber's, whole or cut to the crop).
        #[arg(long, value_enum, default_value = "output", requires = "nwire")]
        image: PlusImageChoice,
    },
    /// Writes a calibration as a PLUS device set: CoordinateDefinitions with ImageToProbe (PLUS's
    /// pixels to probe mm) and LeftCameraToProbe / RightCameraToProbe, and a VolumeReconstruction
    /// element, so PLUS, 3D Slicer and `sonotrack-host reconstruct --plus-config` take it.
    ExportPlus {
        /// The calibration (calibration.toml, or a session with one attached).
        #[arg(long)]
        calibration: PathBuf,
        /// The device set to write.
        #[arg(long)]
        out: PathBuf,
        /// Which image PLUS's Image frame is: the edge's output frames, or the grabber's frame
        /// (whole, or cut to the crop by PLUS's clip rectangle).
        #[arg(long, value_enum, default_value = "output")]
        image: PlusImageChoice,
    },
    /// Takes a probe's ImageToProbe (and the cameras' CameraToProbe, when the device set has
    /// them) from a PLUS device set into a calibration; says how far PLUS's matrix is from a
    /// rigid plane with its pixel spacing.
    ImportPlus {
        /// The PLUS device set.
        #[arg(long = "plus-config")]
        plus_config: PathBuf,
        /// The calibration to update (calibration.toml, or a session with one attached).
        #[arg(long)]
        calibration: PathBuf,
        /// Write the updated calibration.toml here.
        #[arg(long)]
        write: Option<PathBuf>,
        /// Which image the device set's Image frame is: the edge's output frames, or the
        /// grabber's frame (whole, or cut to the crop by PLUS's clip rectangle).
        #[arg(long, value_enum, default_value = "output")]
        image: PlusImageChoice,
    },
    /// Finds an N-wire phantom's wire crossings in every B-mode frame of a PLUS sequence
    /// (.igs.mha, .mhd, .seq.nrrd) or a session (.mcap), as PLUS's fCal does; prints how many
    /// frames show the pattern and writes, to --out-dir, nwire_segmentation.json (each frame's
    /// points in the phantom's wire order, pixels, or why it has none) and nwire_frame.png.
    NwireSegment {
        /// The recording.
        sequence: PathBuf,
        /// A built-in phantom (fcal2, fcal3, sonotrack-n3) or a PLUS device set with a
        /// PhantomDefinition and Segmentation.
        #[arg(long, default_value = "fcal3")]
        phantom: String,
        #[arg(long = "out-dir")]
        out_dir: Option<PathBuf>,
        /// The frame drawn in nwire_frame.png (default: the first with the pattern).
        #[arg(long = "picture-frame")]
        picture_frame: Option<usize>,
    },
    /// Latency of the right camera, the frame grabber and the tracker relative to the left
    /// camera, by correlating motion signals (+-0.5 s, then 1 ms); writes the latency offsets:
    /// the ones the session was stamped with, corrected by what was found.
    ///
    /// With --plus-video and --plus-tracker, instead: PLUS's temporal calibration from PLUS
    /// buffers (a flat reflector such as a water-tank bottom moved along the beam): the line of
    /// the reflector in each video frame against the tracker's motion along its principal
    /// direction; prints PLUS's TrackerLagSec (positive: the tracker's stamps are late) and
    /// writes temporal.json and the aligned signals (temporal_signals.png) to --out-dir.
    Temporal {
        #[command(flatten)]
        common: Common,
        #[command(flatten)]
        plus: PlusTemporalArgs,
    },
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum PlusImageChoice {
    Output,
    Grabber,
    GrabberClipped,
}

impl PlusImageChoice {
    fn image(self) -> sonotrack_calibration::plus_device_set::PlusImage {
        use sonotrack_calibration::plus_device_set::PlusImage;
        match self {
            PlusImageChoice::Output => PlusImage::Output,
            PlusImageChoice::Grabber => PlusImage::Grabber,
            PlusImageChoice::GrabberClipped => PlusImage::GrabberClipped,
        }
    }
}

#[derive(Args)]
struct PlusTemporalArgs {
    /// A PLUS video buffer (.igs.mha, .seq.nrrd): the fixed signal.
    #[arg(long = "plus-video", requires = "plus_tracker", conflicts_with_all = ["session", "calibration", "write", "true_corners"])]
    plus_video: Option<PathBuf>,
    /// A PLUS tracker buffer: the moving signal.
    #[arg(long = "plus-tracker", requires = "plus_video")]
    plus_tracker: Option<PathBuf>,
    /// The tracker transform that moves, as PLUS names it (made from the buffer's OK transforms,
    /// e.g. ProbeToTracker and ReferenceToTracker).
    #[arg(long = "plus-transform", requires = "plus_video", default_value = "ProbeToReference")]
    plus_transform: String,
    /// Step of the fine lag search, s (PLUS's --sampling-resolution-sec).
    #[arg(long = "sampling-resolution-s", requires = "plus_video", default_value_t = 0.001)]
    sampling_resolution_s: f64,
    /// Largest lag searched either way, s (PLUS's --max-time-offset-sec).
    #[arg(long = "max-lag-s", requires = "plus_video", default_value_t = 0.5)]
    max_lag_s: f64,
    /// The region the reflector's line is searched in: origin x y (px of the MF frame).
    #[arg(long = "clip-rect-origin", num_args = 2, value_names = ["X", "Y"], requires_all = ["clip_rect_size", "plus_video"])]
    clip_rect_origin: Option<Vec<i64>>,
    /// The region's size: width height (px).
    #[arg(long = "clip-rect-size", num_args = 2, value_names = ["W", "H"], requires_all = ["clip_rect_origin", "plus_video"])]
    clip_rect_size: Option<Vec<i64>>,
}

fn bar(what: &str) -> ProgressBar {
    let pb = ProgressBar::new(0);
    pb.set_style(ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} frames ({eta} left)").unwrap().progress_chars("=> "));
    pb.set_message(what.to_string());
    pb
}

fn load(file: &Path) -> Result<Calibration, String> {
    if file.extension().is_some_and(|e| e == "mcap") {
        Session::open(file).and_then(|s| s.calibration()).map_err(|e| e.to_string())
    } else {
        Calibration::load(file).map_err(|e| e.to_string())
    }
}

/// The simulator's truth: a session's `true_calibration.toml` attachment, or a TOML file.
fn load_truth(file: &Path) -> Result<Calibration, String> {
    if !file.extension().is_some_and(|e| e == "mcap") {
        return Calibration::load(file).map_err(|e| e.to_string());
    }
    let s = Session::open(file).map_err(|e| e.to_string())?;
    s.true_calibration()
        .map_err(|e| e.to_string())?
        .ok_or_else(|| format!("{}: no true_calibration.toml attached (only simulated sessions have one)", file.display()))
}

fn accuracy_cmd(calibration: &Path, truth: &Path) -> Result<(), String> {
    let (est, t) = (load(calibration)?, load_truth(truth)?);
    let names = |c: &Calibration| c.cameras.keys().cloned().collect::<Vec<_>>();
    if names(&est) != names(&t) {
        return Err(format!(
            "{} has cameras {:?}, {} has {:?}: expected the same cameras",
            calibration.display(),
            names(&est),
            truth.display(),
            names(&t)
        ));
    }
    let a = sonotrack_calibration::accuracy::compare(&est, &t);
    for (name, c) in &a.cameras {
        println!(
            "{name}: fx {:+.4} %, fy {:+.4} %, cx {:+.3} px, cy {:+.3} px; hand-eye {:.4} deg, {:.4} mm",
            c.fx_pct, c.fy_pct, c.cx_px, c.cy_px, c.hand_eye_deg, c.hand_eye_mm
        );
    }
    println!("image to probe: point error mean {:.4} mm, max {:.4} mm", a.image_plane_mean_mm, a.image_plane_max_mm);
    println!(
        "latency (relative to cam_left): cam_right {:+.3} ms, us {:+.3} ms, tracker {:+.3} ms",
        a.latency_ms[0], a.latency_ms[1], a.latency_ms[2]
    );
    Ok(())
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

/// The session and the calibration to start from.
fn open(common: &Common) -> Result<(Session, Calibration), String> {
    let path = common.session.as_ref().ok_or("--session is required")?;
    let session = Session::open(path).map_err(|e| e.to_string())?;
    let cal = match &common.calibration {
        Some(c) => Calibration::load(c).map_err(|e| e.to_string())?,
        None => session.calibration().map_err(|e| e.to_string())?,
    };
    Ok((session, cal))
}

fn out_dir(common: &Common) -> Result<Option<&Path>, String> {
    if let Some(d) = &common.out_dir {
        std::fs::create_dir_all(d).map_err(|e| format!("{}: {e}", d.display()))?;
    }
    Ok(common.out_dir.as_deref())
}

fn finish(common: &Common, cal: &Calibration) -> Result<(), String> {
    if let Some(w) = &common.write {
        write_calibration(cal, w).map_err(|e| e.to_string())?;
        println!("written: {}", w.display());
    }
    Ok(())
}

fn write_json(dir: Option<&Path>, name: &str, value: &impl serde::Serialize) -> Result<(), String> {
    if let Some(d) = dir {
        let p = d.join(name);
        std::fs::write(&p, serde_json::to_string_pretty(value).map_err(|e| e.to_string())?).map_err(|e| format!("{}: {e}", p.display()))?;
    }
    Ok(())
}

/// The still views of each camera (the middle frame of every still run) with their runs.
fn still_views(views: &[BoardView]) -> Vec<(BoardView, i64, i64)> {
    still_runs(views, 0.5, 4).into_iter().map(|r| (views[r.middle].clone(), r.start, r.end)).collect()
}

/// Board views from a folder of images: every image is a still view.
fn image_views(dir: &Path, board: &Board, opts: &CornerOptions) -> Result<(Vec<BoardView>, u32, u32), String> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension().and_then(|e| e.to_str()).is_some_and(|e| matches!(e.to_ascii_lowercase().as_str(), "png" | "jpg" | "jpeg"))
        })
        .collect();
    files.sort();
    let mut det = QuadDetector::tag36h11().map_err(|e| e.to_string())?;
    let mut frames = Vec::new();
    let mut size = None;
    for (k, f) in files.iter().enumerate() {
        let img =
            opencv::imgcodecs::imread(f.to_string_lossy().as_ref(), opencv::imgcodecs::IMREAD_GRAYSCALE).map_err(|e| e.to_string())?;
        if img.empty() {
            return Err(format!("{}: not a readable image", f.display()));
        }
        let (w, h) = (img.cols() as u32, img.rows() as u32);
        if *size.get_or_insert((w, h)) != (w, h) {
            return Err(format!(
                "{}: {w}x{h}, the first image was {:?}: all images must come from one camera mode",
                f.display(),
                size.unwrap()
            ));
        }
        let view = GrayView::packed(w, h, img.data_bytes().map_err(|e| e.to_string())?).map_err(|e| e.to_string())?;
        let detections = refine_corners(&view, &det.detect(&view).map_err(|e| e.to_string())?, opts);
        frames.push(CameraFrame { camera: 0, sequence: 10 * k as u32, start: 0, detections, error: None });
    }
    let (w, h) = size.ok_or_else(|| format!("{}: no PNG or JPEG images", dir.display()))?;
    Ok((board_views(&frames, board, Readout::default()), w, h))
}

fn print_intrinsics(name: &str, r: &IntrinsicsResult) {
    let k = &r.intrinsics;
    let (coefficients, n) = k.coefficients();
    let s = &r.std_dev;
    let used = r.views.iter().filter(|v| v.used).count();
    println!(
        "{name}: fx {:.3} +- {:.3}, fy {:.3} +- {:.3}, cx {:.3} +- {:.3}, cy {:.3} +- {:.3} px; {} {:?}",
        k.fx,
        s[0],
        k.fy,
        s[1],
        k.cx,
        s[2],
        k.cy,
        s[3],
        k.distortion_model(),
        coefficients[..n].iter().map(|d| format!("{d:.5}")).collect::<Vec<_>>()
    );
    let worst = r.views.iter().filter(|v| v.used).map(|v| v.rms_px).fold(0.0, f64::max);
    println!(
        "{name}: reprojection RMS {:.3} px over {used} views of {} still ones ({} rejected as fitting badly; worst view used {:.3} px); board tilts span {:.0} degrees",
        r.rms_px,
        r.views.len(),
        r.views.iter().filter(|v| v.rejected).count(),
        worst,
        r.coverage.tilt_spread_deg
    );
    for row in &r.coverage.grid {
        println!("{name}:   views per image region {:?}", row);
    }
    if !r.coverage.missing_regions.is_empty() {
        println!("{name}: few views put the board in the {}: record views that do", r.coverage.missing_regions.join(", "));
    }
    if !r.coverage.missing_tilts.is_empty() {
        println!("{name}: missing tilts: {}", r.coverage.missing_tilts.join("; "));
    }
}

fn intrinsics_cmd(
    common: &Common,
    camera: CameraChoice,
    images: Option<&Path>,
    model: DistortionModel,
    max_views: usize,
) -> Result<(), String> {
    let opts = IntrinsicsOptions { model, max_views, ..Default::default() };
    let dir = out_dir(common)?;
    if let Some(images) = images {
        let base = match &common.calibration {
            Some(c) => Some(Calibration::load(c).map_err(|e| e.to_string())?),
            None => None,
        };
        let board = base.as_ref().map_or_else(Board::default, |c| c.board());
        let (views, w, h) = image_views(images, &board, &common.corner_options())?;
        let name = match camera {
            CameraChoice::Right => "right",
            _ => "left",
        };
        let r = calibrate(name, &views, w, h, None, &opts).map_err(|e| e.to_string())?;
        print_intrinsics(name, &r);
        write_outputs(common, dir, name, &r, base)?;
        return Ok(());
    }
    let (session, cal) = open(common)?;
    let pb = bar("detecting the board");
    let views = camera_views(&session, &cal, common.true_corners, &common.corner_options(), Some(&pb)).map_err(|e| e.to_string())?;
    pb.finish_and_clear();
    let mut cal_out = cal.clone();
    for (i, name) in ["left", "right"].iter().enumerate() {
        if (camera == CameraChoice::Left && i == 1) || (camera == CameraChoice::Right && i == 0) {
            continue;
        }
        let still: Vec<BoardView> = still_views(&views[i]).into_iter().map(|s| s.0).collect();
        tracing::info!(camera = name, frames = views[i].len(), still = still.len(), "board views");
        let c = &cal.cameras[*name];
        let guess = c.pinhole();
        let r = calibrate(name, &still, c.width, c.height, Some(&guess), &opts).map_err(|e| e.to_string())?;
        print_intrinsics(name, &r);
        if model == DistortionModel::PlumbBob {
            set_intrinsics(&mut cal_out, name, &r.intrinsics).map_err(|e| e.to_string())?;
        }
        write_outputs(common, dir, name, &r, None)?;
    }
    if model == DistortionModel::PlumbBob {
        finish(common, &cal_out)?;
    } else if common.write.is_some() {
        return Err(
            "--write: calibration.toml holds plumb_bob intrinsics only; the rational fit goes to --out-dir as camera_info YAML".into()
        );
    }
    Ok(())
}

fn write_outputs(common: &Common, dir: Option<&Path>, name: &str, r: &IntrinsicsResult, base: Option<Calibration>) -> Result<(), String> {
    if let Some(d) = dir {
        let yaml = d.join(format!("cam_{name}.yaml"));
        std::fs::write(&yaml, camera_info_yaml(&format!("cam_{name}"), &r.intrinsics)).map_err(|e| format!("{}: {e}", yaml.display()))?;
        println!("written: {}", yaml.display());
        write_json(dir, &format!("intrinsics_{name}.json"), r)?;
        plots::coverage_grid(&d.join(format!("coverage_{name}.png")), name, &r.coverage)?;
    }
    if let Some(mut cal) = base {
        set_intrinsics(&mut cal, name, &r.intrinsics).map_err(|e| e.to_string())?;
        finish(common, &cal)?;
    } else if common.session.is_none() && common.write.is_some() {
        return Err("--write with --images needs --calibration (the file whose camera block is replaced)".into());
    }
    Ok(())
}

/// Every still pose of each camera with the board's pose through the calibration's intrinsics.
fn still_poses(views: &[Vec<BoardView>; 2], cal: &Calibration) -> Result<[Vec<StillPose>; 2], String> {
    let mut out: [Vec<StillPose>; 2] = [Vec::new(), Vec::new()];
    for (i, name) in ["left", "right"].iter().enumerate() {
        let k = cal.cameras[*name].pinhole();
        for (view, start, end) in still_views(&views[i]) {
            if view.tag_ids.len() < 6 {
                continue;
            }
            let t_cam_board = solve_pnp(&view, &k).map_err(|e| e.to_string())?;
            out[i].push(StillPose { start, end, view, t_cam_board });
        }
    }
    Ok(out)
}

fn describe(t: &Isometry3<f64>) -> String {
    let v = to_report_vector(t);
    format!("xyz ({:.2}, {:.2}, {:.2}) mm rpy ({:.3}, {:.3}, {:.3}) deg", v[0], v[1], v[2], v[3], v[4], v[5])
}

fn hand_eye_cmd(common: &Common) -> Result<(), String> {
    let (session, cal) = open(common)?;
    let dir = out_dir(common)?;
    let tracker = tracker_poses(&session).map_err(|e| e.to_string())?;
    let pb = bar("detecting the board");
    let views = camera_views(&session, &cal, common.true_corners, &common.corner_options(), Some(&pb)).map_err(|e| e.to_string())?;
    pb.finish_and_clear();
    let still = still_poses(&views, &cal)?;
    let cams = [cal.cameras["left"].pinhole(), cal.cameras["right"].pinhole()];
    let r = solve_hand_eye([&cams[0], &cams[1]], [&still[0], &still[1]], &tracker, 8).map_err(|e| e.to_string())?;
    let mut out = cal.clone();
    for (i, name) in ["left", "right"].iter().enumerate() {
        let s = &r.residuals[i];
        let c = &r.closed_form_residuals[i];
        println!("{name}: T_probe_cam {} from {} still poses", describe(&r.t_probe_cam[i]), r.poses_used[i]);
        println!(
            "{name}: corner residuals RMS {:.3} px, median {:.3}, p95 {:.3}, max {:.3} over {} corners (OpenCV's closed form alone: RMS {:.3} px)",
            s.rms_px, s.median_px, s.p95_px, s.max_px, s.corners, c.rms_px
        );
        set_t_probe_cam(&mut out, name, &r.t_probe_cam[i]);
    }
    println!("T_tracker_board {}", describe(&r.t_tracker_board));
    let cc = camera_to_camera(&still[0], &still[1], Some(&r)).map_err(|e| e.to_string())?;
    println!(
        "camera to camera: T_cam_left_cam_right {} from {} shared still poses (spread {:.3} deg, {:.3} mm RMS); differs from the hand-eye results' by {:.3} deg, {:.3} mm",
        describe(&cc.t_left_right),
        cc.pairs,
        cc.spread_deg,
        cc.spread_mm,
        cc.vs_hand_eye_deg.unwrap_or(f64::NAN),
        cc.vs_hand_eye_mm.unwrap_or(f64::NAN)
    );
    if let Some(d) = dir {
        write_json(
            dir,
            "hand_eye.json",
            &serde_json::json!({
                "left": { "T_probe_cam": TransformEntry::from_pose(&r.t_probe_cam[0]) },
                "right": { "T_probe_cam": TransformEntry::from_pose(&r.t_probe_cam[1]) },
                "T_tracker_board": TransformEntry::from_pose(&r.t_tracker_board),
                "result": &r,
                "camera_to_camera": { "T_cam_left_cam_right": TransformEntry::from_pose(&cc.t_left_right), "stats": &cc },
            }),
        )?;
        plots::residual_histogram(
            &d.join("hand_eye_residuals.png"),
            "hand-eye: corner reprojection residuals after the joint refinement",
            &[("left", &r.residuals[0].all_px), ("right", &r.residuals[1].all_px)],
        )?;
    }
    finish(common, &out)
}

fn image_to_probe_cmd(common: &Common, min_peak: u8) -> Result<(), String> {
    let (session, cal) = open(common)?;
    let tracker = tracker_poses(&session).map_err(|e| e.to_string())?;
    let frames = us_frames(&session).map_err(|e| e.to_string())?;
    let sightings: Vec<TargetSighting> = frames
        .iter()
        .filter_map(|f| find_target(&f.pixels, f.width, f.height, min_peak).map(|(u, v, peak)| TargetSighting { time: f.time, u, v, peak }))
        .collect();
    let still = still_targets(&sightings, 0.3, 5, 100_000_000);
    let obs: Vec<(Isometry3<f64>, f64, f64)> =
        still.iter().filter_map(|s| tracker_between(&tracker, s.start, s.end).map(|(a, _)| (a, s.u, s.v))).collect();
    println!(
        "bead seen in {} of {} frames; {} still poses, {} with tracker samples",
        sightings.len(),
        frames.len(),
        still.len(),
        obs.len()
    );
    let r = solve_image_plane(&obs, 8).map_err(|e| e.to_string())?;
    println!("T_probe_image {}; pixel spacing {:.5} x {:.5} mm", describe(&r.t_probe_image), r.pixel_spacing_mm[0], r.pixel_spacing_mm[1]);
    println!(
        "point reconstruction error over {} still poses: RMS {:.3} mm, mean {:.3}, max {:.3}",
        r.poses_used, r.point_rms_mm, r.point_mean_mm, r.point_max_mm
    );
    let dir = out_dir(common)?;
    write_json(
        dir,
        "image_to_probe.json",
        &serde_json::json!({ "T_probe_image": TransformEntry::from_pose(&r.t_probe_image), "result": &r }),
    )?;
    let mut out = cal.clone();
    out.ultrasound.t_probe_image = TransformEntry::from_pose(&r.t_probe_image);
    out.ultrasound.pixel_spacing_mm = r.pixel_spacing_mm;
    finish(common, &out)
}

fn temporal_cmd(common: &Common) -> Result<(), String> {
    let (session, cal) = open(common)?;
    let pb = bar("detecting the board");
    let views = camera_views(&session, &cal, common.true_corners, &common.corner_options(), Some(&pb)).map_err(|e| e.to_string())?;
    pb.finish_and_clear();
    let window = 34_000_000;
    let gap = 150_000_000;
    // Board poses per frame: T_board_cam through the calibration's intrinsics.
    let mut cam_poses: [Vec<(i64, Isometry3<f64>)>; 2] = [Vec::new(), Vec::new()];
    for (i, name) in ["left", "right"].iter().enumerate() {
        let c = &cal.cameras[*name];
        let k = c.pinhole();
        let used: Vec<BoardView> = views[i].iter().filter(|v| v.tag_ids.len() >= 6).cloned().collect();
        let at_once: Vec<Isometry3<f64>> =
            used.iter().map(|v| solve_pnp(v, &k).map(|p| p.inverse())).collect::<Result<_, _>>().map_err(|e| e.to_string())?;
        let poses = rolling_shutter_poses(&used, &c.pinhole(), c.line_time_ns, &at_once);
        cam_poses[i] = used.iter().map(|v| v.time).zip(poses).collect();
    }
    let mount = |n: &str| cal.cameras[n].t_probe_cam.to_pose().rotation;
    let reference = angular_velocity(&cam_poses[0], &mount("left"), window);
    check_motion("cam_left", &reference, "deg/s", 2.0).map_err(|e| e.to_string())?;
    let mut lags: Vec<(&str, LagEstimate)> = Vec::new();
    let right = angular_velocity(&cam_poses[1], &mount("right"), window);
    lags.push(("cam_right", estimate_lag("cam_right", &reference, &right, 500.0, gap).map_err(|e| e.to_string())?));
    if let Ok(tracker) = tracker_poses(&session) {
        let tracker_velocity = angular_velocity(&tracker, &nalgebra::UnitQuaternion::identity(), window);
        lags.push(("tracker", estimate_lag("tracker", &reference, &tracker_velocity, 500.0, gap).map_err(|e| e.to_string())?));
    }
    if let Ok(frames) = us_frames(&session) {
        let u = &cal.ultrasound;
        let t_cam_image = cal.cameras["left"].t_probe_cam.to_pose().inverse() * u.t_probe_image.to_pose();
        let centre = Point3::new(
            (u.output_width as f64 - 1.0) / 2.0 * u.pixel_spacing_mm[0],
            (u.output_height as f64 - 1.0) / 2.0 * u.pixel_spacing_mm[1],
            0.0,
        );
        let shifts = image_shifts(&frames, 100_000_000).map_err(|e| e.to_string())?;
        let moving = shifts.iter().filter(|s| s.shift_px[0].abs() >= 0.2).count();
        if moving < 30 {
            return Err(format!(
                "us: the B-mode image's content hardly moves along the array ({moving} of {} frame pairs shifted by 0.2 px or more): record with the probe on the skin, rocking it side to side along the array and sliding it",
                shifts.len()
            ));
        }
        lags.push((
            "us",
            estimate_image_lag(&cam_poses[0], &t_cam_image, &centre, u.pixel_spacing_mm[0], &shifts, 500.0, gap)
                .map_err(|e| e.to_string())?,
        ));
    }
    // The lags are residuals of the offsets the recording was stamped with.
    let recorded = session.calibration().map_err(|e| e.to_string())?.latency_ns;
    let mut out = cal.clone();
    out.latency_ns = recorded;
    println!("reference: cam_left ({} poses); offsets relative to its clock:", cam_poses[0].len());
    for (name, e) in &lags {
        let l = &mut out.latency_ns;
        let slot = match *name {
            "cam_right" => &mut l.cam_right,
            "tracker" => &mut l.tracker,
            _ => &mut l.us,
        };
        let before = *slot;
        *slot += e.lag_ns;
        println!(
            "{name}: stamps {:+.1} ms late (correlation {:.3}, peak {:.0} ms wide, {} pairs); offset {} -> {} ns",
            e.lag_ns as f64 / 1e6,
            e.peak,
            e.width_ms,
            e.pairs,
            before,
            *slot
        );
    }
    let dir = out_dir(common)?;
    if let Some(d) = dir {
        let refs: Vec<(&str, &LagEstimate)> = lags.iter().map(|(n, e)| (*n, e)).collect();
        plots::lag_curves(&d.join("temporal.png"), &refs)?;
        write_json(dir, "temporal.json", &lags.iter().map(|(n, e)| (n.to_string(), e)).collect::<std::collections::BTreeMap<_, _>>())?;
    }
    finish(common, &out)
}

fn main() -> ExitCode {
    sonotrack_shared::logging::init();
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Show { file, write } => show(file, write.as_deref()),
        Command::Accuracy { calibration, truth } => accuracy_cmd(calibration, truth),
        Command::Intrinsics { common, camera, images, model, max_views } => {
            intrinsics_cmd(common, *camera, images.as_deref(), *model, *max_views)
        }
        Command::HandEye { common } => hand_eye_cmd(common),
        Command::ImageToProbe { common, nwire: Some(phantom), plus_sequence, phantom_registration, image, .. } => {
            plus_commands::nwire_image_to_probe_cmd(common, phantom, plus_sequence, phantom_registration.as_deref(), *image)
        }
        Command::ImageToProbe { common, min_peak, .. } => image_to_probe_cmd(common, *min_peak),
        Command::ExportPlus { calibration, out, image } => plus_commands::export_plus_cmd(calibration, out, *image),
        Command::ImportPlus { plus_config, calibration, write, image } => {
            plus_commands::import_plus_cmd(plus_config, calibration, write.as_deref(), *image)
        }
        Command::NwireSegment { sequence, phantom, out_dir, picture_frame } => {
            plus_commands::nwire_segment_cmd(sequence, phantom, out_dir.as_deref(), *picture_frame)
        }
        Command::Temporal { common, plus } if plus.plus_video.is_some() => plus_commands::plus_temporal_cmd(common, plus),
        Command::Temporal { common, .. } => temporal_cmd(common),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("sonotrack-calib: {e}");
            ExitCode::FAILURE
        }
    }
}
