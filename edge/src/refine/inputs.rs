//! What the refinement models see, built the same way for training, offline and live.
//!
//! Poses enter the networks as 6-vectors `[x, y, z (mm), rx, ry, rz (deg)]`: a translation and a
//! rotation vector, `T = (exp(r), t)`. Per frame the model gets the image-centre pose from the
//! left view alone, the right view alone and both views (Dual-Cam), each at the US frame's own
//! capture time, and the B-mode frame area-resampled to 64 x 64 in [0, 1]. A window is 16
//! consecutive US frames; a dropped US frame or a frame without a Dual-Cam pose breaks it.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use sonotrack_shared::Nanos;

use sonotrack_vision::track::{image_poses, view_trajectory, TrackResult, TrackingConfig};

/// Frames per window (the paper's 16, stride 1).
pub const WINDOW: usize = 16;
/// Side of the square B-mode input, pixels.
pub const US_SIDE: usize = 64;

/// The network 6-vector of a pose.
pub fn net_vector(t: &Isometry3<f64>) -> [f64; 6] {
    let p = t.translation.vector;
    let r = t.rotation.scaled_axis() * (180.0 / std::f64::consts::PI);
    [p.x, p.y, p.z, r.x, r.y, r.z]
}

/// The pose of a network 6-vector (the inverse of [`net_vector`]).
pub fn from_net_vector(v: &[f64; 6]) -> Isometry3<f64> {
    let r = Vector3::new(v[3], v[4], v[5]) * (std::f64::consts::PI / 180.0);
    Isometry3::from_parts(Translation3::new(v[0], v[1], v[2]), UnitQuaternion::from_scaled_axis(r))
}

/// One US frame as the refinement sees it: image-centre poses in the board frame.
#[derive(Clone, Debug)]
pub struct RefineFrame {
    pub sequence: u32,
    pub capture: Nanos,
    pub left: Option<Isometry3<f64>>,
    pub right: Option<Isometry3<f64>>,
    /// Both views (the Dual-Cam global estimate, what the residual is applied to).
    pub dual: Option<Isometry3<f64>>,
    /// Why `dual` is missing.
    pub reason: String,
}

/// Every US frame's refinement inputs from a tracked recording, in capture order.
pub fn refine_frames(cfg: &TrackingConfig, result: &TrackResult, us: &[(u32, Nanos)]) -> Vec<RefineFrame> {
    let centre = cfg.centre_offset();
    let mut us: Vec<(u32, Nanos)> = us.to_vec();
    us.sort_by_key(|u| u.1);
    let left = image_poses(cfg, &view_trajectory(&result.views[0]), &us);
    let right = image_poses(cfg, &view_trajectory(&result.views[1]), &us);
    let dual: std::collections::HashMap<u32, &sonotrack_vision::track::ImageSample> =
        result.images.iter().map(|i| (i.sequence, i)).collect();
    us.iter()
        .zip(left.iter().zip(&right))
        .map(|(&(sequence, capture), (l, r))| {
            let d = dual.get(&sequence);
            RefineFrame {
                sequence,
                capture,
                left: l.t_board_image.map(|p| p * centre),
                right: r.t_board_image.map(|p| p * centre),
                dual: d.and_then(|d| d.t_board_image).map(|p| p * centre),
                reason: d.map_or_else(|| "no Dual-Cam pose".to_string(), |d| d.reason.clone()),
            }
        })
        .collect()
}

/// The camera inputs of one window, row-major `[WINDOW][6]` each.
#[derive(Clone, Debug, PartialEq)]
pub struct WindowInputs {
    /// Left view's frame-to-frame motion `inv(T_{i-1}) T_i`, a zero vector first.
    pub cam_left: [f32; WINDOW * 6],
    pub cam_right: [f32; WINDOW * 6],
    /// Dual-Cam poses relative to the window's first frame, `inv(T_0) T_i`.
    pub cam_global: [f32; WINDOW * 6],
}

/// Why a window cannot be refined.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum WindowGap {
    #[error("US frame {sequence} has no Dual-Cam pose ({reason})")]
    NoCameraPose { sequence: u32, reason: String },
    #[error("US frames dropped between {after} and {next}")]
    DroppedFrames { after: u32, next: u32 },
}

/// The camera inputs of the window `frames` (exactly [`WINDOW`] consecutive US frames). A view
/// without its own pose at a frame stands in with the Dual-Cam pose there: both see the same
/// probe, and one view missing a few frames should not throw the window away.
pub fn window_inputs(frames: &[RefineFrame]) -> Result<WindowInputs, WindowGap> {
    assert_eq!(frames.len(), WINDOW, "a window is {WINDOW} frames");
    window_gap(frames)?;
    let dual: Vec<Isometry3<f64>> = frames.iter().map(|f| f.dual.expect("checked")).collect();
    let mut out = WindowInputs { cam_left: [0.0; WINDOW * 6], cam_right: [0.0; WINDOW * 6], cam_global: [0.0; WINDOW * 6] };
    for (view, dst) in [(0, &mut out.cam_left), (1, &mut out.cam_right)] {
        let pose = |f: &RefineFrame, d: &Isometry3<f64>| if view == 0 { f.left.unwrap_or(*d) } else { f.right.unwrap_or(*d) };
        for i in 1..WINDOW {
            let v = net_vector(&(pose(&frames[i - 1], &dual[i - 1]).inverse() * pose(&frames[i], &dual[i])));
            for k in 0..6 {
                dst[6 * i + k] = v[k] as f32;
            }
        }
    }
    let first_inv = dual[0].inverse();
    for (i, d) in dual.iter().enumerate() {
        let v = net_vector(&(first_inv * d));
        for k in 0..6 {
            out.cam_global[6 * i + k] = v[k] as f32;
        }
    }
    Ok(out)
}

/// The window ending at the last of `real` (1 to [`WINDOW`] consecutive refinable frames, the
/// first of them where the stream, or a run of refinable frames after a gap, began): the first
/// frame repeated in front, as if the probe had rested there before the stream began. The repeats
/// count back in sequence so the window reads as consecutive frames. This is what lets the
/// first frames of a stream be refined within the lag; training builds the same windows.
pub fn rested_window(real: &[RefineFrame]) -> Vec<RefineFrame> {
    assert!((1..=WINDOW).contains(&real.len()), "1 to {WINDOW} frames");
    let rest = WINDOW - real.len();
    let first = &real[0];
    (0..rest)
        .map(|k| RefineFrame { sequence: first.sequence.wrapping_sub((rest - k) as u32), ..first.clone() })
        .chain(real.iter().cloned())
        .collect()
}

/// Whether a window of frames can be refined at all (consecutive, all with a Dual-Cam pose).
pub fn window_gap(frames: &[RefineFrame]) -> Result<(), WindowGap> {
    for (i, f) in frames.iter().enumerate() {
        if f.dual.is_none() {
            return Err(WindowGap::NoCameraPose { sequence: f.sequence, reason: f.reason.clone() });
        }
        if i > 0 && f.sequence != frames[i - 1].sequence.wrapping_add(1) {
            return Err(WindowGap::DroppedFrames { after: frames[i - 1].sequence, next: f.sequence });
        }
    }
    Ok(())
}

/// A B-mode frame (8-bit, rows packed) area-resampled to `US_SIDE x US_SIDE` in [0, 1]: each
/// output pixel is the mean of the input pixels it covers, so speckle averages rather than aliases.
pub fn us_input(pixels: &[u8], width: usize, height: usize) -> Vec<f32> {
    assert!(width >= US_SIDE && height >= US_SIDE && pixels.len() >= width * height, "B-mode frame at least {US_SIDE} x {US_SIDE}");
    let edges = |n: usize| (0..=US_SIDE).map(|i| i * n / US_SIDE).collect::<Vec<_>>();
    let (xs, ys) = (edges(width), edges(height));
    let mut out = vec![0f32; US_SIDE * US_SIDE];
    for oy in 0..US_SIDE {
        for ox in 0..US_SIDE {
            let mut sum = 0u32;
            for y in ys[oy]..ys[oy + 1] {
                sum += pixels[y * width + xs[ox]..y * width + xs[ox + 1]].iter().map(|&p| p as u32).sum::<u32>();
            }
            let n = ((ys[oy + 1] - ys[oy]) * (xs[ox + 1] - xs[ox])) as f32;
            out[oy * US_SIDE + ox] = sum as f32 / (255.0 * n);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(sequence: u32, x: f64) -> RefineFrame {
        let p = Isometry3::from_parts(Translation3::new(x, 1.0, 2.0), UnitQuaternion::from_euler_angles(0.01 * x, 0.0, 0.02));
        RefineFrame { sequence, capture: sequence as i64 * 33_000_000, left: Some(p), right: None, dual: Some(p), reason: String::new() }
    }

    #[test]
    fn net_vector_round_trips() {
        let p = Isometry3::from_parts(Translation3::new(3.0, -2.0, 40.0), UnitQuaternion::from_euler_angles(0.3, -0.2, 1.1));
        let q = from_net_vector(&net_vector(&p));
        assert!((p.inverse() * q).translation.vector.norm() < 1e-12 && (p.inverse() * q).rotation.angle() < 1e-12);
    }

    #[test]
    fn window_inputs_are_relative_motions_and_a_gap_breaks_the_window() {
        let frames: Vec<RefineFrame> = (0..WINDOW as u32).map(|i| frame(100 + i, i as f64 * 0.5)).collect();
        let w = window_inputs(&frames).unwrap();
        assert_eq!(&w.cam_left[..6], &[0.0; 6]);
        // The right view stood in with the Dual-Cam pose: the same motion.
        assert_eq!(w.cam_left, w.cam_right);
        assert!((w.cam_global[6 * 15] - 7.5).abs() < 0.05, "{}", w.cam_global[6 * 15]);
        let mut dropped = frames.clone();
        for f in &mut dropped[8..] {
            f.sequence += 1;
        }
        assert_eq!(window_inputs(&dropped), Err(WindowGap::DroppedFrames { after: 107, next: 109 }));
        let mut lost = frames;
        lost[3].dual = None;
        assert!(matches!(window_inputs(&lost), Err(WindowGap::NoCameraPose { sequence: 103, .. })));
    }

    #[test]
    fn a_rested_window_repeats_the_first_frame_without_motion() {
        let real: Vec<RefineFrame> = (0..5u32).map(|i| frame(100 + i, i as f64 * 0.5)).collect();
        let frames = rested_window(&real);
        assert_eq!(frames.iter().map(|f| f.sequence).collect::<Vec<_>>(), (89..105).collect::<Vec<u32>>());
        let w = window_inputs(&frames).unwrap();
        let full = window_inputs(&(0..WINDOW as u32).map(|i| frame(100 + i, i as f64 * 0.5)).collect::<Vec<_>>()).unwrap();
        // Rested: no motion, the first frame's pose; then the stream's own motions and poses.
        assert!(w.cam_left[..6 * 12].iter().chain(&w.cam_global[..6 * 12]).all(|&v| v == 0.0));
        assert_eq!(&w.cam_left[6 * 12..], &full.cam_left[6..6 * 5]);
        assert_eq!(&w.cam_global[6 * 11..], &full.cam_global[..6 * 5]);
        assert_eq!(rested_window(&(0..16u32).map(|i| frame(i, 0.0)).collect::<Vec<_>>()).len(), WINDOW);
    }

    #[test]
    fn us_input_averages_areas() {
        let px: Vec<u8> = (0..256 * 256).map(|i| if (i / 256) < 128 { 255 } else { 0 }).collect();
        let v = us_input(&px, 256, 256);
        assert_eq!(v.len(), US_SIDE * US_SIDE);
        assert_eq!(v[0], 1.0);
        assert_eq!(v[US_SIDE * US_SIDE - 1], 0.0);
    }
}
