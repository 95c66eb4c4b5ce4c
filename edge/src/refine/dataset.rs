//! A tracked session's refinement windows as NumPy arrays, the training data of `training/`.
//!
//! The inputs are made by [`window_inputs`] and [`us_inputs`], the code the edge runs, so a
//! model trains on exactly what it will see. Ground truth is the image-centre pose in the board
//! frame: the simulator's `/gt/image_pose`, or for a real recording its optical tracker
//! (`/tracker/probe_pose`) carried into the board frame by the tracker-to-board transform that
//! best fits the Dual-Cam trajectory over the session (the tracker's own frame is arbitrary).
//!
//! Files in the output folder (shapes; `N` frames, `W` windows):
//! `us.npy` f32 `[N, 64, 64]`, `us_sequence.npy` i64 `[N]` (the frames' sequence numbers, so a
//! dropped frame is seen), `window_start.npy` i64 `[W]` (index of each window's first frame),
//! `cam_left.npy`, `cam_right.npy`, `cam_global.npy` f32 `[W, 16, 6]` (the model inputs),
//! `gt_motion.npy` f32 `[W, 15, 6]` (true frame-to-frame motion), `gt_global.npy` f32 `[W, 16, 6]`
//! (true poses relative to the window's first), `gt_residual.npy` f32 `[W, 16, 6]` (`inv(T_cam) T_true`).

use std::io::Write;
use std::path::Path;

use nalgebra::Isometry3;
use sonotrack_shared::clock::recorded_capture_times;
use sonotrack_shared::se3::mean_pose;
use sonotrack_shared::session::msgs::PoseStamped;
use sonotrack_shared::session::{topics, Session};
use sonotrack_vision::fuse::SampledTrajectory;
use sonotrack_vision::recorded::RecordingError;
use sonotrack_vision::track::TrackingConfig;

use super::inputs::{net_vector, window_inputs, RefineFrame, US_SIDE, WINDOW};
use crate::recording::us_inputs;

/// Where a session's ground truth comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TruthSource {
    /// The simulator's truth, moved by the session's mean offset from the Dual-Cam poses.
    Simulator,
    Tracker,
}

/// What was written.
#[derive(Clone, Debug)]
pub struct DatasetSummary {
    pub frames: usize,
    pub windows: usize,
    pub skipped_windows: usize,
    pub truth: TruthSource,
    /// RMS distance between the Dual-Cam and true image centres (mm): how much there is to refine.
    pub camera_error_rms_mm: f64,
}

/// Writes `a` as a little-endian NumPy `.npy` file (format 1.0).
pub fn write_npy(path: &Path, descr: &str, shape: &[usize], data: &[u8]) -> std::io::Result<()> {
    let dims = match shape {
        [n] => format!("{n},"),
        _ => shape.iter().map(|d| d.to_string()).collect::<Vec<_>>().join(", "),
    };
    let mut header = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': ({dims}), }}");
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    f.write_all(b"\x93NUMPY\x01\x00")?;
    f.write_all(&(header.len() as u16).to_le_bytes())?;
    f.write_all(header.as_bytes())?;
    f.write_all(data)?;
    f.flush()
}

/// Reads a little-endian f32 `.npy` file (C order): its shape and values.
pub fn read_npy_f32(path: &Path) -> Result<(Vec<usize>, Vec<f32>), String> {
    let name = path.display();
    let b = std::fs::read(path).map_err(|e| format!("{name}: {e}"))?;
    if b.len() < 10 || &b[..6] != b"\x93NUMPY" {
        return Err(format!("{name}: not a NumPy .npy file"));
    }
    let (hlen, start) = match b[6] {
        1 => (u16::from_le_bytes([b[8], b[9]]) as usize, 10),
        2 | 3 if b.len() >= 12 => (u32::from_le_bytes([b[8], b[9], b[10], b[11]]) as usize, 12),
        v => return Err(format!("{name}: .npy format version {v} unknown")),
    };
    let header = b.get(start..start + hlen).and_then(|h| std::str::from_utf8(h).ok()).ok_or_else(|| format!("{name}: header cut short"))?;
    if !header.contains("'descr': '<f4'") || header.contains("'fortran_order': True") {
        return Err(format!("{name}: expected little-endian float32 in C order, header {}", header.trim()));
    }
    let shape_text =
        header.split("'shape': (").nth(1).and_then(|r| r.split(')').next()).ok_or_else(|| format!("{name}: no shape in the header"))?;
    let shape: Vec<usize> = shape_text
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse().map_err(|_| format!("{name}: shape {shape_text:?}")))
        .collect::<Result<_, _>>()?;
    let data = &b[start + hlen..];
    let bytes = shape.iter().try_fold(4usize, |n, &d| n.checked_mul(d));
    if bytes != Some(data.len()) {
        let expected = bytes.map_or("more than memory can address".to_string(), |b| b.to_string());
        return Err(format!("{name}: {} bytes of data for shape {shape:?}, expected {expected}", data.len()));
    }
    Ok((shape, data.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()))
}

fn f32_bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// `T_image_centre` of the truth: the image centre is the same pixel for the truth and the
/// estimate, each placing it by its own pixel spacing, the truth's from the true calibration
/// where the simulator attached it (a holder calibrated as estimated is off).
pub fn truth_centre(session: &Session, cfg: &TrackingConfig) -> Result<Isometry3<f64>, RecordingError> {
    Ok(match session.true_calibration()? {
        Some(truth) => TrackingConfig::from_calibration(&truth, 30.0).centre_offset(),
        None => cfg.centre_offset(),
    })
}

/// The image-centre pose of every frame to train towards (`None` where there is none): the
/// simulator's truth moved by the session's mean calibration offset, or the tracker's poses
/// registered to the board.
pub fn truth_poses(
    session: &Session,
    cfg: &TrackingConfig,
    frames: &[RefineFrame],
) -> Result<(Vec<Option<Isometry3<f64>>>, TruthSource), RecordingError> {
    let centre = cfg.centre_offset();
    if session.channel_by_topic(topics::GT_IMAGE_POSE).is_some() {
        let true_centre = truth_centre(session, cfg)?;
        let gt: std::collections::HashMap<u32, Isometry3<f64>> =
            session.decode::<PoseStamped>(topics::GT_IMAGE_POSE)?.into_iter().map(|(m, p)| (m.sequence, p.pose * true_centre)).collect();
        let truth: Vec<Option<Isometry3<f64>>> = frames.iter().map(|f| gt.get(&f.sequence).copied()).collect();
        // The truth as the holder's calibration sees it: an error of the estimated hand-eye or
        // image-to-probe transform is one rigid offset in the probe's frame, the same in every
        // frame of every scan with that holder, which nothing the refinement sees can reveal.
        // Taught the true pose, the models learn the training holders' offsets (and make a new
        // holder's trajectories worse); taught the truth moved by the session's mean offset, they
        // learn what they can: the noise, and what of the lag varies within the session.
        let offsets: Vec<Isometry3<f64>> = frames.iter().zip(&truth).filter_map(|(f, t)| Some(t.as_ref()?.inverse() * f.dual?)).collect();
        if offsets.is_empty() {
            return Ok((truth, TruthSource::Simulator));
        }
        let offset = mean_pose(&offsets);
        return Ok((truth.into_iter().map(|t| t.map(|t| t * offset)).collect(), TruthSource::Simulator));
    }
    if session.channel_by_topic(topics::TRACKER_PROBE_POSE).is_none() {
        return Err(RecordingError::Content {
            file: session.file.clone(),
            what: format!("no ground truth to train on: neither {} nor {}", topics::GT_IMAGE_POSE, topics::TRACKER_PROBE_POSE),
        });
    }
    // The tracker's own clock drifts and restarts when re-plugged: capture times from the clock
    // fitted over the recording, not the recorder's constant offset.
    let mut msgs = session.decode::<PoseStamped>(topics::TRACKER_PROBE_POSE)?;
    msgs.sort_by_key(|(m, _)| m.log_time);
    let samples: Vec<_> = msgs.iter().map(|(m, p)| (m.publish_time, m.log_time, p.header.stamp)).collect();
    let captures = match recorded_capture_times(topics::TRACKER_PROBE_POSE, &samples) {
        Ok(fixed) => fixed.capture,
        Err(e) => return Err(RecordingError::Content { file: session.file.clone(), what: e.to_string() }),
    };
    let tracker = SampledTrajectory::new(captures.into_iter().zip(msgs).map(|(t, (_, p))| (t, p.pose)).collect());
    let image = cfg.t_probe_image * centre;
    // Tracker samples are 8 ms apart or closer; a wider gap is a lost marker.
    let at = |f: &RefineFrame| tracker.at(f.capture, 20_000_000, 0).map(|p| p * image);
    let pairs: Vec<Isometry3<f64>> = frames.iter().filter_map(|f| Some(f.dual? * at(f)?.inverse())).collect();
    if pairs.len() < WINDOW {
        return Err(RecordingError::Content {
            file: session.file.clone(),
            what: format!("only {} US frames have both a Dual-Cam and a tracker pose; need at least {WINDOW}", pairs.len()),
        });
    }
    let t_board_tracker = mean_pose(&pairs);
    Ok((frames.iter().map(|f| at(f).map(|p| t_board_tracker * p)).collect(), TruthSource::Tracker))
}

/// Writes the dataset of one tracked session into `out` (created).
pub fn write_dataset(
    session: &Session,
    cfg: &TrackingConfig,
    frames: &[RefineFrame],
    out: &Path,
) -> Result<DatasetSummary, RecordingError> {
    let io = |e: std::io::Error| RecordingError::Content { file: out.display().to_string(), what: e.to_string() };
    std::fs::create_dir_all(out).map_err(io)?;
    let (truth, source) = truth_poses(session, cfg, frames)?;
    let inputs = us_inputs(session)?;
    let mut us = Vec::with_capacity(frames.len() * US_SIDE * US_SIDE);
    let mut readable = Vec::with_capacity(frames.len());
    for f in frames {
        match inputs.get(&f.sequence) {
            Some(u) => us.extend_from_slice(u),
            None => us.extend(std::iter::repeat_n(0.0, US_SIDE * US_SIDE)),
        }
        readable.push(inputs.contains_key(&f.sequence));
    }
    let (mut starts, mut left, mut right, mut global) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut gt_motion, mut gt_global, mut gt_residual) = (Vec::new(), Vec::new(), Vec::new());
    let mut skipped = 0;
    for s in 0..frames.len().saturating_sub(WINDOW - 1) {
        let w = &frames[s..s + WINDOW];
        let (Ok(inputs), Some(g)) = (window_inputs(w), truth[s..s + WINDOW].iter().copied().collect::<Option<Vec<_>>>()) else {
            skipped += 1;
            continue;
        };
        if !readable[s..s + WINDOW].iter().all(|&r| r) {
            skipped += 1;
            continue;
        }
        starts.push(s as i64);
        left.extend_from_slice(&inputs.cam_left);
        right.extend_from_slice(&inputs.cam_right);
        global.extend_from_slice(&inputs.cam_global);
        for i in 0..WINDOW {
            if i > 0 {
                gt_motion.extend(net_vector(&(g[i - 1].inverse() * g[i])).map(|x| x as f32));
            }
            gt_global.extend(net_vector(&(g[0].inverse() * g[i])).map(|x| x as f32));
            gt_residual.extend(net_vector(&(w[i].dual.expect("window checked").inverse() * g[i])).map(|x| x as f32));
        }
    }
    let n = frames.len();
    let wn = starts.len();
    write_npy(&out.join("us.npy"), "<f4", &[n, US_SIDE, US_SIDE], &f32_bytes(&us)).map_err(io)?;
    let sequences: Vec<u8> = frames.iter().flat_map(|f| (f.sequence as i64).to_le_bytes()).collect();
    write_npy(&out.join("us_sequence.npy"), "<i8", &[n], &sequences).map_err(io)?;
    write_npy(&out.join("window_start.npy"), "<i8", &[wn], &starts.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>())
        .map_err(io)?;
    for (name, v, len) in [
        ("cam_left", &left, WINDOW),
        ("cam_right", &right, WINDOW),
        ("cam_global", &global, WINDOW),
        ("gt_motion", &gt_motion, WINDOW - 1),
        ("gt_global", &gt_global, WINDOW),
        ("gt_residual", &gt_residual, WINDOW),
    ] {
        write_npy(&out.join(format!("{name}.npy")), "<f4", &[wn, len, 6], &f32_bytes(v)).map_err(io)?;
    }
    let errs: Vec<f64> = frames
        .iter()
        .zip(&truth)
        .filter_map(|(f, g)| Some((f.dual?.translation.vector - g.as_ref()?.translation.vector).norm_squared()))
        .collect();
    Ok(DatasetSummary {
        frames: n,
        windows: wn,
        skipped_windows: skipped,
        truth: source,
        camera_error_rms_mm: (errs.iter().sum::<f64>() / errs.len().max(1) as f64).sqrt(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn npy_header_is_aligned_and_names_the_shape() {
        let dir = std::env::temp_dir().join(format!("sonotrack-npy-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("a.npy");
        write_npy(&p, "<f4", &[2, 3], &f32_bytes(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0])).unwrap();
        let b = std::fs::read(&p).unwrap();
        let hlen = u16::from_le_bytes([b[8], b[9]]) as usize;
        assert_eq!((10 + hlen) % 64, 0);
        let header = std::str::from_utf8(&b[10..10 + hlen]).unwrap();
        assert!(header.contains("'shape': (2, 3)") && header.ends_with('\n'), "{header}");
        assert_eq!(b.len(), 10 + hlen + 24);
        assert_eq!(read_npy_f32(&p).unwrap(), (vec![2, 3], vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]));
        std::fs::write(&p, &b[..b.len() - 4]).unwrap();
        assert!(read_npy_f32(&p).unwrap_err().contains("20 bytes of data for shape [2, 3], expected 24"));
        std::fs::write(&p, b"garbage, not an array").unwrap();
        assert!(read_npy_f32(&p).unwrap_err().contains("not a NumPy .npy file"));
        write_npy(&p, "<i8", &[1], &7i64.to_le_bytes()).unwrap();
        assert!(read_npy_f32(&p).unwrap_err().contains("expected little-endian float32"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
