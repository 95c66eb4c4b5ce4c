//! The N-wire calibration's benchmark.
//! - Speed of the segmentation on PLUS's real recordings, one thread, beside an anchor measured
//!   in the same run: the morphology PLUS's segmentation is built on (its four bar openings
//!   subtracted in turn, then the disc opening, over the same clip rectangle) done by OpenCV
//!   4.6's erode and dilate. PLUS publishes no speed of its own; its fCal device sets give the
//!   segmentation a budget of `MaxTimeSpentWithProcessingMs` per frame, printed too.
//! - Accuracy against the truth: bench v2's holders (built to tolerance) each scan sonotrack's
//!   N-wire phantom in the realistic profile; `sonotrack-calib image-to-probe --nwire` runs as a
//!   user runs it and `accuracy` judges its image plane (goal: 0.5 mm mean point error).
//!
//! `cargo bench -p sonotrack-calibration --bench nwire -- [--runs N] [--holders 71,72,73] [--scan-s S] [--profile realistic|ideal] [--out-dir DIR]`

use std::path::PathBuf;
use std::time::Instant;

use clap::Parser;
use opencv::core::{Mat, Point, Rect, Scalar, BORDER_CONSTANT, CV_8U};
use opencv::imgproc;
use opencv::prelude::*;
use sonotrack_calibration::nwire::phantom::PhantomSetup;
use sonotrack_calibration::nwire::segment::Segmenter;
use sonotrack_host::plus::TrackedSequence;
use sonotrack_shared::stats::median;

#[derive(Parser)]
#[command(about = "N-wire segmentation speed on PLUS's recordings, beside OpenCV doing PLUS's morphology")]
struct Args {
    /// Passes over every frame of each recording; the median pass is reported.
    #[arg(long, default_value_t = 5)]
    runs: usize,
    /// Holders (seeds of holders built to tolerance) whose N-wire scans are calibrated; none to
    /// measure speed only. Bench v2's by default.
    #[arg(long, value_delimiter = ',', default_values_t = [71u64, 72, 73])]
    holders: Vec<u64>,
    /// Length of each N-wire scan, s.
    #[arg(long = "scan-s", default_value_t = 30.0)]
    scan_s: f64,
    /// The scans' error sources: realistic (the phantom's registration off by what a stylus
    /// leaves, the grabber's rescaling and interlace, ...) or ideal.
    #[arg(long, value_enum, default_value = "realistic")]
    profile: sonotrack_hil_tests::realism::Profile,
    /// Where the scans and calibrations go (scans already there are reused; default
    /// bench_out/nwire_PROFILE).
    #[arg(long = "out-dir")]
    out_dir: Option<PathBuf>,
    /// Accepted for `cargo bench`.
    #[arg(long, hide = true)]
    bench: bool,
}

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../testdata/plus").join(name)
}

/// A bar of `2 half + 1` pixels through the centre at `angle` degrees (0, 45, 90, 135).
fn bar(half: i32, angle: i32) -> Mat {
    let n = 2 * half + 1;
    let mut k = Mat::new_rows_cols_with_default(n, n, CV_8U, Scalar::all(0.0)).unwrap();
    for t in -half..=half {
        let (x, y) = match angle {
            0 => (t, 0),
            45 => (t, -t),
            90 => (0, t),
            _ => (t, t),
        };
        *k.at_2d_mut::<u8>(half + y, half + x).unwrap() = 1;
    }
    k
}

/// PLUS's morphology on one frame's clip rectangle, by OpenCV.
fn opencv_morphology(frame: &Mat, roi: Rect, bars: &[Mat], disc: &Mat) -> Mat {
    let mut current = Mat::roi(frame, roi).unwrap().try_clone().unwrap();
    let anchor = Point::new(-1, -1);
    let border = imgproc::morphology_default_border_value().unwrap();
    for b in bars {
        let (mut eroded, mut opened, mut rest) = (Mat::default(), Mat::default(), Mat::default());
        imgproc::erode(&current, &mut eroded, b, anchor, 1, BORDER_CONSTANT, border).unwrap();
        imgproc::dilate(&eroded, &mut opened, b, anchor, 1, BORDER_CONSTANT, border).unwrap();
        opencv::core::subtract(&current, &opened, &mut rest, &opencv::core::no_array(), -1).unwrap();
        current = rest;
    }
    let (mut eroded, mut opened) = (Mat::default(), Mat::default());
    imgproc::erode(&current, &mut eroded, disc, anchor, 1, BORDER_CONSTANT, border).unwrap();
    imgproc::dilate(&eroded, &mut opened, disc, anchor, 1, BORDER_CONSTANT, border).unwrap();
    opened
}

/// Scans the phantom with each holder, calibrates it and prints the point error beside the
/// design's and the goal.
fn accuracy(args: &Args) {
    use sonotrack_hil_tests::{motion::Pattern, realism::Realism, schedule::SimConfig, session::simulate};
    use sonotrack_shared::calibration::Calibration;
    use sonotrack_shared::session::Session;
    let out_dir = args.out_dir.clone().unwrap_or_else(|| format!("bench_out/nwire_{}", args.profile.name()).into());
    let dir = if out_dir.is_absolute() { out_dir } else { PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..").join(out_dir) };
    std::fs::create_dir_all(&dir).unwrap();
    println!();
    println!("holder | frames | still | pattern found in still | reprojection mm | point error mean / max mm | design's mm | goal");
    println!("---|---|---|---|---|---|---|---");
    let mut errors = Vec::new();
    for &holder in &args.holders {
        let scan = dir.join(format!("nwire_h{holder}.mcap"));
        if !scan.exists() {
            let mut cfg = SimConfig::new(Pattern::NwireScan, holder * 100 + 7, args.scan_s).with_realism(Realism::of(args.profile));
            cfg.holder_seed = Some(holder);
            simulate(&cfg, &scan, None).unwrap();
        }
        let estimate = dir.join(format!("calibration_h{holder}.toml"));
        let calib = |a: &[&str]| {
            let out = std::process::Command::new(env!("CARGO_BIN_EXE_sonotrack-calib")).args(a).output().unwrap();
            assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        };
        let report = dir.join(format!("h{holder}"));
        calib(&[
            "image-to-probe",
            "--nwire",
            "sonotrack-n3",
            "--session",
            scan.to_str().unwrap(),
            "--write",
            estimate.to_str().unwrap(),
            "--out-dir",
            report.to_str().unwrap(),
        ]);
        let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(report.join("image_to_probe.json")).unwrap()).unwrap();
        let session = Session::open(&scan).unwrap();
        let truth = session.true_calibration().unwrap().unwrap();
        let design = session.calibration().unwrap();
        let a = sonotrack_calibration::accuracy::compare(&Calibration::load(&estimate).unwrap(), &truth);
        let d = sonotrack_calibration::accuracy::compare(&design, &truth);
        errors.push(a.image_plane_mean_mm);
        println!(
            "{holder} | {} | {} | {} | {:.3} | {:.3} / {:.3} | {:.2} | 0.5 ({})",
            json["frames"],
            json["frames_still"],
            json["frames_used"],
            json["reprojection_error_3d_mm"]["mean"].as_f64().unwrap_or(f64::NAN),
            a.image_plane_mean_mm,
            a.image_plane_max_mm,
            d.image_plane_mean_mm,
            if a.image_plane_mean_mm <= 0.5 { "met" } else { "not met" }
        );
    }
    if !errors.is_empty() {
        println!(
            "mean over holders: {:.3} mm (scans and calibrations in {})",
            errors.iter().sum::<f64>() / errors.len() as f64,
            dir.display()
        );
    }
}

fn main() {
    let args = Args::parse();
    opencv::core::set_num_threads(1).unwrap();
    println!("recording | frames | found | ours ms/frame | OpenCV morphology ms/frame | ours / OpenCV | PLUS's budget ms/frame");
    println!("---|---|---|---|---|---|---");
    for (name, config, budget_ms) in [
        ("SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha", "PlusDeviceSet_iCal_CalibrationOnly_VLCUS_FrameGrabber.xml", None),
        ("fCal_Test_Calibration_3NWires.igs.mha", "PlusDeviceSet_fCal_Sim_SpatialCalibration_1.2.xml", Some(70.0)),
    ] {
        let seq = TrackedSequence::read(&data(name)).unwrap();
        let setup = PhantomSetup::read(&data(config)).unwrap();
        let segmenter = Segmenter::new(&setup);
        let s = &setup.segmentation;
        let px = |mm: f64| (mm / s.approximate_spacing_mm_per_pixel + 0.5).floor() as i32;
        let bars: Vec<Mat> = [0, 45, 90, 135].iter().map(|&a| bar(px(s.morphological_opening_bar_size_mm), a)).collect();
        let r = px(s.morphological_opening_circle_radius_mm);
        let disc =
            imgproc::get_structuring_element(imgproc::MORPH_ELLIPSE, opencv::core::Size::new(2 * r + 1, 2 * r + 1), Point::new(-1, -1))
                .unwrap();
        let (w, h) = (seq.width, seq.height);
        let clip = |o: i64, size: i64, full: usize| {
            if size > 0 {
                (o.max(0) as i32, (size as i32).min(full as i32 - o.max(0) as i32))
            } else {
                (0, full as i32)
            }
        };
        let (x, cw) = clip(s.clip_origin[0], s.clip_size[0], w);
        let (y, ch) = clip(s.clip_origin[1], s.clip_size[1], h);
        let roi = Rect::new(x, y, cw, ch);
        let frames: Vec<Mat> = (0..seq.frames.len())
            .map(|k| Mat::new_rows_cols_with_data(h as i32, w as i32, seq.frame_pixels(k)).unwrap().try_clone().unwrap())
            .collect();
        let (mut ours, mut anchor, mut found) = (Vec::new(), Vec::new(), 0);
        for _ in 0..args.runs {
            let t = Instant::now();
            found = (0..seq.frames.len()).filter(|&k| segmenter.segment(seq.frame_pixels(k), w, h).pattern.is_ok()).count();
            ours.push(t.elapsed().as_secs_f64() * 1e3 / frames.len() as f64);
            let t = Instant::now();
            let sum: usize = frames.iter().map(|f| opencv_morphology(f, roi, &bars, &disc).rows() as usize).sum();
            anchor.push(t.elapsed().as_secs_f64() * 1e3 / frames.len() as f64);
            assert_eq!(sum, frames.len() * ch as usize);
        }
        let (o, a) = (median(&ours), median(&anchor));
        println!(
            "{name} ({w}x{h}) | {} | {found} | {o:.2} | {a:.2} | {:.2} | {}",
            frames.len(),
            o / a,
            budget_ms.map_or("-".to_string(), |b: f64| format!("{b:.0} ({:.0}x ours)", b / o))
        );
    }
    accuracy(&args);
}
