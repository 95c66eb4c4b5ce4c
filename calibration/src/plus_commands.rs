//! `sonotrack-calib`'s commands in PLUS's terms: N-wire segmentation and calibration (of PLUS
//! sequences and sonotrack sessions), temporal calibration from PLUS buffers, and calibrations
//! carried to and from PLUS device sets. The rim between the files and the library's pure
//! functions (`nwire`, `plus_temporal`, `plus_device_set`).

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Matrix4, Point3};
use rayon::prelude::*;
use sonotrack_calibration::input::{tracker_poses, us_frames};
use sonotrack_calibration::nwire::calibrate::{calibrate_nwire, NWireFrame};
use sonotrack_calibration::nwire::phantom::{PhantomSetup, BUILTIN};
use sonotrack_calibration::nwire::segment::Segmenter;
use sonotrack_calibration::output::write_calibration;
use sonotrack_calibration::plots;
use sonotrack_calibration::plus_device_set::{
    apply_device_set, apply_image_to_probe, plus_date, write_device_set, Applied, CoordinateDefinitions, DeviceSetOptions, ImageToProbe,
};
use sonotrack_host::plus::TrackedSequence;
use sonotrack_shared::calibration::Calibration;
use sonotrack_shared::session::Session;

use super::{bar, describe, load, out_dir, write_json, Common, PlusImageChoice, PlusTemporalArgs};

/// A PLUS matrix taken as sonotrack's image plane, and what the rigid plane leaves of it.
fn describe_plane(applied: &Applied) -> String {
    format!(
        "T_probe_image {}; pixel spacing {:.5} x {:.5} mm; shear {:.3} deg (the matrix within {:.3} mm of the rigid plane over the image)",
        describe(&applied.plane.t_probe_image),
        applied.plane.pixel_spacing_mm[0],
        applied.plane.pixel_spacing_mm[1],
        applied.plane.shear_deg,
        applied.max_deviation_mm
    )
}

pub fn export_plus_cmd(calibration: &Path, out: &Path, image: PlusImageChoice) -> Result<(), String> {
    let cal = load(calibration)?;
    let options = DeviceSetOptions { image: image.image(), ..DeviceSetOptions::new(plus_date(std::time::SystemTime::now())) };
    write_device_set(&cal, &options, out).map_err(|e| e.to_string())?;
    println!("written: {} (ImageToProbe, LeftCameraToProbe, RightCameraToProbe)", out.display());
    Ok(())
}

pub fn import_plus_cmd(plus_config: &Path, calibration: &Path, write: Option<&Path>, image: PlusImageChoice) -> Result<(), String> {
    let mut cal = load(calibration)?;
    let defs = CoordinateDefinitions::read(plus_config).map_err(|e| e.to_string())?;
    // The cameras come along only when the device set holds both (as `export-plus` writes it);
    // a probe's own PLUS calibration has its ImageToProbe alone.
    let cameras: Vec<&str> = ["left", "right"].into_iter().filter(|c| defs.camera_to_probe(c).is_ok()).collect();
    let applied = if cameras.len() == 2 {
        apply_device_set(&mut cal, &defs, image.image())
    } else {
        if let [one] = cameras[..] {
            tracing::warn!("{}: only the {one} camera's CameraToProbe is there; the cameras are left as they were", plus_config.display());
        }
        let plus = defs.image_to_probe("Image", "Probe").map_err(|e| e.to_string())?;
        apply_image_to_probe(&mut cal, &plus, image.image())
    }
    .map_err(|e| e.to_string())?;
    println!("{}{}", describe_plane(&applied), if cameras.len() == 2 { "; both cameras' CameraToProbe taken too" } else { "" });
    if let Some(w) = write {
        write_calibration(&cal, w).map_err(|e| e.to_string())?;
        println!("written: {}", w.display());
    }
    Ok(())
}

/// A B-mode frame of an N-wire recording, and the probe's pose in the frame the phantom is
/// registered to (`T_reference_probe`) when it is known and still.
struct WireFrame {
    /// Its index in the recording.
    index: usize,
    time_s: f64,
    width: usize,
    height: usize,
    pixels: Vec<u8>,
    t_reference_probe: Option<Matrix4<f64>>,
}

fn is_session(path: &Path) -> bool {
    path.extension().is_some_and(|e| e.eq_ignore_ascii_case("mcap"))
}

/// The frames of a PLUS sequence that have an image, each with its `ProbeTo<reference>` from
/// the frame's transforms.
fn plus_wire_frames(path: &Path, reference: &str) -> Result<Vec<WireFrame>, String> {
    let seq = TrackedSequence::read(path).map_err(|e| e.to_string())?;
    if seq.float_pixels.is_some() {
        return Err(format!("{}: float pixels: the N-wire segmentation takes 8-bit frames", path.display()));
    }
    if seq.width * seq.height == 0 {
        return Err(format!("{}: frames without images (a tracker buffer): record the ultrasound video", path.display()));
    }
    Ok(seq
        .frames
        .iter()
        .enumerate()
        .filter(|(_, f)| f.image_ok)
        .map(|(k, f)| WireFrame {
            index: k,
            time_s: f.timestamp_s,
            width: seq.width,
            height: seq.height,
            pixels: seq.frame_pixels(k).to_vec(),
            t_reference_probe: sonotrack_host::plus::resolve("Probe", reference, &[], &f.transforms),
        })
        .collect())
}

/// How far the image's centre may move between the 60 ms before a frame and the 60 ms after it
/// (mean poses, so the tracker's jitter averages out) for the probe to count as still: frames
/// taken while it moves would carry the stamps' residual latency.
const STILL_MM: f64 = 0.3;
const STILL_WINDOW_NS: i64 = 60_000_000;

/// A session's B-mode frames, each with the optical tracker's probe pose where the probe was
/// held still around it. `image_centre` is the image's centre in the probe's frame (from the
/// calibration so far: a millimetre off changes nothing here); given, the session must have the
/// tracker (its absence is an error naming the session); `None` reads the frames alone.
fn session_wire_frames(session: &Session, image_centre: Option<Point3<f64>>) -> Result<Vec<WireFrame>, String> {
    let frames = us_frames(session).map_err(|e| e.to_string())?;
    let tracker = match image_centre {
        Some(_) => Some(tracker_poses(session).map_err(|e| e.to_string())?),
        None => None,
    };
    let still_pose = |t: i64| -> Option<Matrix4<f64>> {
        let (tracker, centre) = (tracker.as_ref()?, image_centre?);
        let (lo, hi) = (tracker.partition_point(|s| s.0 < t - STILL_WINDOW_NS), tracker.partition_point(|s| s.0 <= t + STILL_WINDOW_NS));
        let near: Vec<Isometry3<f64>> = tracker[lo..hi].iter().map(|s| s.1).collect();
        if near.len() < 4 {
            return None;
        }
        let (before, after) = near.split_at(near.len() / 2);
        let mean = |poses: &[Isometry3<f64>]| sonotrack_shared::se3::mean_pose(poses);
        let moved = (mean(before) * centre - mean(after) * centre).norm();
        (moved <= STILL_MM).then(|| mean(&near).to_homogeneous())
    };
    Ok(frames
        .into_iter()
        .enumerate()
        .map(|(k, f)| WireFrame {
            index: k,
            time_s: f.time as f64 * 1e-9,
            width: f.width,
            height: f.height,
            t_reference_probe: still_pose(f.time),
            pixels: f.pixels,
        })
        .collect())
}

pub fn nwire_segment_cmd(sequence: &Path, phantom: &str, out: Option<&Path>, picture: Option<usize>) -> Result<(), String> {
    let setup = PhantomSetup::named_or_file(phantom).map_err(|e| e.to_string())?;
    let frames = if is_session(sequence) {
        session_wire_frames(&Session::open(sequence).map_err(|e| e.to_string())?, None)?
    } else {
        plus_wire_frames(sequence, "Tracker")?
    };
    if let Some(k) = picture {
        if !frames.iter().any(|f| f.index == k) {
            return Err(format!("--picture-frame {k}: {} has no frame {k} with an image", sequence.display()));
        }
    }
    let segmenter = Segmenter::new(&setup);
    let started = std::time::Instant::now();
    let results: Vec<_> = frames.par_iter().map(|f| segmenter.segment(&f.pixels, f.width, f.height)).collect();
    let elapsed = started.elapsed().as_secs_f64();
    let found = results.iter().filter(|r| r.pattern.is_ok()).count();
    let crowded = results.iter().filter(|r| r.too_many_candidates).count();
    println!(
        "{}: the {} {} pattern in {found} of {} frames ({:.1} ms of wall time a frame on {} threads)",
        sequence.display(),
        setup.phantom.name,
        setup.phantom.version,
        frames.len(),
        elapsed * 1e3 / frames.len().max(1) as f64,
        rayon::current_num_threads()
    );
    if crowded > 0 {
        tracing::warn!(
            "{crowded} frames had more candidate dots than NumberOfMaximumFiducialPointCandidates ({}); only the strongest were tried",
            setup.segmentation.number_of_maximum_fiducial_point_candidates
        );
    }
    let Some(dir) = out else { return Ok(()) };
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let wires: Vec<String> = setup.phantom.patterns.iter().flat_map(|n| n.wires.iter().map(|w| w.name.clone())).collect();
    let per_frame: Vec<serde_json::Value> = frames
        .iter()
        .zip(&results)
        .map(|(f, r)| match &r.pattern {
            Ok(p) => serde_json::json!({
                "frame": f.index, "time_s": f.time_s, "found": true, "intensity": p.intensity,
                "points": p.wires.iter().flatten().map(|q| [q.x, q.y]).collect::<Vec<_>>(),
                "too_many_candidates": r.too_many_candidates,
            }),
            Err(why) => serde_json::json!({
                "frame": f.index, "time_s": f.time_s, "found": false, "why": why.to_string(),
                "too_many_candidates": r.too_many_candidates,
            }),
        })
        .collect();
    write_json(
        Some(dir),
        "nwire_segmentation.json",
        &serde_json::json!({
            "sequence": sequence.display().to_string(), "phantom": setup.phantom.name, "wires": wires, "frames": per_frame,
        }),
    )?;
    let chosen = match picture {
        Some(k) => frames.iter().position(|f| f.index == k),
        None => results.iter().position(|r| r.pattern.is_ok()).or((!frames.is_empty()).then_some(0)),
    };
    if let Some(i) = chosen {
        let (f, r) = (&frames[i], &results[i]);
        let wires: Vec<[[f64; 2]; 3]> =
            r.pattern.as_ref().map(|p| p.wires.iter().map(|n| n.map(|q| [q.x, q.y])).collect()).unwrap_or_default();
        let candidates: Vec<[f64; 2]> = r.candidates.iter().map(|c| [c.x, c.y]).collect();
        let path = dir.join("nwire_frame.png");
        plots::frame_with_points(&path, &f.pixels, f.width, f.height, &wires, &candidates)?;
        println!("written: {} (frame {})", path.display(), f.index);
    }
    Ok(())
}

/// The phantom's registration `T_reference_phantom` from a device set: the transform from
/// `Phantom` to `reference` (directly, inverted or chained, as PLUS resolves it).
fn phantom_registration(defs: &CoordinateDefinitions, reference: &str) -> Result<Matrix4<f64>, String> {
    defs.transform("Phantom", reference).map(|(m, _)| m).map_err(|e| format!("the phantom's registration: {e}"))
}

pub fn nwire_image_to_probe_cmd(
    common: &Common,
    phantom: &str,
    plus_sequences: &[PathBuf],
    registration: Option<&Path>,
    image: PlusImageChoice,
) -> Result<(), String> {
    let setup = PhantomSetup::named_or_file(phantom).map_err(|e| e.to_string())?;
    let builtin = BUILTIN.iter().any(|(n, _)| n.eq_ignore_ascii_case(phantom));
    // The calibration whose image plane is replaced: --calibration, or the session's.
    let (base, frames, t_reference_phantom) = match (&common.session, plus_sequences.is_empty()) {
        (Some(path), true) => {
            let session = Session::open(path).map_err(|e| e.to_string())?;
            let base = match &common.calibration {
                Some(c) => Calibration::load(c).map_err(|e| e.to_string())?,
                None => session.calibration().map_err(|e| e.to_string())?,
            };
            let u = &base.ultrasound;
            // A session's poses are the optical tracker's: the registration must be to it.
            let defs = match registration {
                Some(r) => CoordinateDefinitions::read(r).map_err(|e| format!("the phantom's registration: {e}"))?,
                None => {
                    let a = session.attachment("phantom_registration.xml").ok_or_else(|| {
                        format!("{}: no phantom_registration.xml attached: give the phantom's registration to the tracker with --phantom-registration", path.display())
                    })?;
                    let name = format!("{} (phantom_registration.xml)", path.display());
                    CoordinateDefinitions::parse(&String::from_utf8_lossy(&a.data), &name).map_err(|e| e.to_string())?
                }
            };
            let t = phantom_registration(&defs, "Tracker")?;
            let centre = u.t_probe_image.to_pose()
                * Point3::new(
                    u.output_width as f64 / 2.0 * u.pixel_spacing_mm[0],
                    u.output_height as f64 / 2.0 * u.pixel_spacing_mm[1],
                    0.0,
                );
            let frames = session_wire_frames(&session, Some(centre))?;
            if let Some(f) = frames.iter().find(|f| (f.width, f.height) != (u.output_width as usize, u.output_height as usize)) {
                return Err(format!(
                    "{}: frame {} is {} x {}, the calibration's output image {} x {}: calibrate with the calibration the session was recorded with",
                    path.display(), f.index, f.width, f.height, u.output_width, u.output_height
                ));
            }
            (Some(base), frames, t)
        }
        (None, false) => {
            // PLUS keeps the registration in the phantom's own device set.
            let file = match (registration, builtin) {
                (Some(r), _) => r.to_path_buf(),
                (None, false) => PathBuf::from(phantom),
                (None, true) => {
                    return Err(format!(
                        "--nwire {phantom} is a built-in phantom: give its registration to the sequences' reference with --phantom-registration"
                    ))
                }
            };
            let defs = CoordinateDefinitions::read(&file).map_err(|e| format!("the phantom's registration: {e}"))?;
            let reference = if defs.transform("Phantom", "Reference").is_ok() { "Reference" } else { "Tracker" };
            let t = phantom_registration(&defs, reference)?;
            let frames: Vec<WireFrame> = plus_sequences
                .iter()
                .map(|p| plus_wire_frames(p, reference))
                .collect::<Result<Vec<_>, _>>()?
                .into_iter()
                .flatten()
                .collect();
            let base = common.calibration.as_ref().map(|c| Calibration::load(c).map_err(|e| e.to_string())).transpose()?;
            if base.is_none() && common.write.is_some() {
                return Err("--write needs --calibration with --plus-sequence: PLUS sequences carry no calibration to update".into());
            }
            (base, frames, t)
        }
        _ => return Err("give either --session or --plus-sequence".into()),
    };
    let segmenter = Segmenter::new(&setup);
    let pb = bar("segmenting the wires");
    pb.set_length(frames.len() as u64);
    let segmented: Vec<Option<NWireFrame>> = frames
        .par_iter()
        .map(|f| {
            pb.inc(1);
            let pose = f.t_reference_probe?;
            let found = segmenter.segment(&f.pixels, f.width, f.height).pattern.ok()?;
            let points_px = found.wires.iter().flatten().map(|q| [q.x, q.y]).collect();
            Some(NWireFrame { points_px, t_probe_phantom: pose.try_inverse()? * t_reference_phantom })
        })
        .collect();
    pb.finish_and_clear();
    let posed = frames.iter().filter(|f| f.t_reference_probe.is_some()).count();
    let used: Vec<NWireFrame> = segmented.into_iter().flatten().collect();
    println!("{} frames, {posed} with a still probe pose, the pattern found in {} of those", frames.len(), used.len());
    let cal = calibrate_nwire(&setup.phantom, &used).map_err(|e| e.to_string())?;
    println!("ImageToProbe (PLUS's form, pixels to probe mm):");
    for r in 0..4 {
        let row: Vec<String> = (0..4).map(|c| format!("{:>12.6}", cal.image_to_probe[(r, c)])).collect();
        println!("  {}", row.join(" "));
    }
    println!(
        "3-D reprojection error over {} middle points (best 95 %): mean {:.3} mm, stdev {:.3}, max {:.3}; outliers per axis {:?}; image axes at {:.3} deg",
        cal.points, cal.error_3d.mean, cal.error_3d.stdev, cal.error_3d.max, cal.outliers, cal.axes_angle_deg
    );
    let dir = out_dir(common)?;
    let mut report = serde_json::json!({
        "ImageToProbe": (0..4).map(|r| (0..4).map(|c| cal.image_to_probe[(r, c)]).collect::<Vec<_>>()).collect::<Vec<_>>(),
        "frames": frames.len(), "frames_still": posed, "frames_used": used.len(),
        "reprojection_error_3d_mm": { "mean": cal.error_3d.mean, "stdev": cal.error_3d.stdev, "max": cal.error_3d.max },
    });
    if let Some(mut out) = base {
        // A session's frames are the output image; a PLUS sequence's are the image --image says.
        let image = if common.session.is_some() { PlusImageChoice::Output } else { image };
        let plus = ImageToProbe {
            file: "N-wire calibration".into(),
            matrix: cal.image_to_probe,
            plane: sonotrack_calibration::plus_device_set::ImagePlane::split(&cal.image_to_probe)
                .map_err(|e| format!("image-to-probe: {e}"))?,
            error_mm: Some(cal.error_3d.mean),
            date: None,
            line: None,
        };
        let applied = apply_image_to_probe(&mut out, &plus, image.image()).map_err(|e| e.to_string())?;
        println!("{}", describe_plane(&applied));
        report["T_probe_image"] =
            serde_json::to_value(sonotrack_shared::calibration::TransformEntry::from_pose(&applied.plane.t_probe_image))
                .map_err(|e| e.to_string())?;
        report["pixel_spacing_mm"] = serde_json::json!(applied.plane.pixel_spacing_mm);
        super::finish(common, &out)?;
    }
    write_json(dir, "image_to_probe.json", &report)
}

pub fn plus_temporal_cmd(common: &Common, plus: &PlusTemporalArgs) -> Result<(), String> {
    use sonotrack_calibration::plus_temporal::{plus_temporal, ClipRect, PlusTemporalOptions, PositionSignal};
    let (Some(video), Some(tracker)) = (&plus.plus_video, &plus.plus_tracker) else {
        return Err("--plus-video and --plus-tracker go together".into());
    };
    let read = |p: &Path| TrackedSequence::read(p).map_err(|e| e.to_string());
    let clip = match (&plus.clip_rect_origin, &plus.clip_rect_size) {
        (Some(o), Some(s)) => Some(ClipRect { origin: [o[0], o[1]], size: [s[0], s[1]] }),
        _ => None,
    };
    let options = PlusTemporalOptions {
        sampling_resolution_s: plus.sampling_resolution_s,
        max_lag_s: plus.max_lag_s,
        clip,
        probe_to_reference: plus.plus_transform.clone(),
    };
    let (video, tracker) = (read(video)?, read(tracker)?);
    let t = plus_temporal(&video, &tracker, &options).map_err(|e| e.to_string())?;
    let lines = t.video.lines.iter().filter(|l| l.is_ok()).count();
    println!("video: the reflector's line in {lines} of {} frames; tracker: {} poses", t.video.lines.len(), t.tracker.signal.times_s.len());
    println!(
        "TrackerLagSec {:+.6} s ({:+.1} ms: the tracker's stamps are {}); CalibrationError {:.4}, MaxCalibrationError {:.4} (PLUS's figures)",
        t.lag.tracker_lag_s,
        t.lag.tracker_lag_s * 1e3,
        if t.lag.tracker_lag_s >= 0.0 { "late" } else { "early" },
        t.lag.calibration_error,
        t.lag.max_calibration_error
    );
    let dir = out_dir(common)?;
    write_json(
        dir,
        "temporal.json",
        &serde_json::json!({
            "TrackerLagSec": t.lag.tracker_lag_s,
            "CalibrationError": t.lag.calibration_error,
            "MaxCalibrationError": t.lag.max_calibration_error,
            "video_frames_with_line": lines,
            "video_frames": t.video.lines.len(),
        }),
    )?;
    if let Some(d) = dir {
        let series = |s: &PositionSignal, shift: f64| -> Vec<(f64, f64)> {
            s.times_s.iter().zip(&s.values).map(|(&t, &v)| (t - shift, v)).collect()
        };
        let path = d.join("temporal_signals.png");
        plots::aligned_signals(
            &path,
            &format!("PLUS temporal calibration: tracker lag {:+.1} ms", t.lag.tracker_lag_s * 1e3),
            &[
                ("video: reflector depth", series(&t.lag.video_normalised, 0.0)),
                ("tracker: motion, its lag removed", series(&t.lag.tracker_normalised, t.lag.tracker_lag_s)),
            ],
        )?;
        println!("written: {}", path.display());
    }
    Ok(())
}
