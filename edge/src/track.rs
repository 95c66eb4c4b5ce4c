//! Tracking over a recording: detections of every camera frame in, per-view probe poses, fused
//! probe poses and the pose of every ultrasound frame out. Pure: the caller decodes and detects,
//! and writes the results wherever it wants.
//!
//! Each ultrasound frame's pose is the fused probe trajectory interpolated on SE(3) at the
//! frame's capture time (its stamp, already corrected by the calibrated grabber latency), through
//! `T_probe_image`. It is never extrapolated more than one camera frame period past the fused
//! samples, nor interpolated across more than two missing camera frames: such a frame's pose is
//! invalid, with the reason.

use nalgebra::{Isometry3, Matrix6, Translation3, Vector6};
use sonotrack_shared::board::Board;
use sonotrack_shared::calibration::Calibration;
use sonotrack_shared::Nanos;

use crate::detect::TagDetection;
use crate::fuse::{adjoint, solve_joint, FuseOptions, ProbeEstimate, RigCamera, SampledTrajectory, ViewFrame};

/// Everything tracking needs from the calibration.
#[derive(Clone, Debug)]
pub struct TrackingConfig {
    pub rig: [RigCamera; 2],
    pub board: Board,
    pub t_probe_image: Isometry3<f64>,
    /// The image centre in the image frame, mm.
    pub image_centre_mm: [f64; 2],
    /// Nominal camera frame period.
    pub camera_period_ns: Nanos,
    /// A fused pose less certain than this (1 sigma of its translation, mm) is not trusted: a
    /// fast turn that blurred most tags away leaves a few, and a pose on a few is worse than
    /// interpolating across it.
    pub max_translation_sigma_mm: f64,
    pub fuse: FuseOptions,
}

impl TrackingConfig {
    pub fn from_calibration(cal: &Calibration, camera_fps: f64) -> Self {
        let cam = |n: &str| {
            let c = &cal.cameras[n];
            RigCamera { model: c.pinhole(), t_probe_cam: c.t_probe_cam.to_pose(), line_time_ns: c.line_time_ns, exposure_ns: c.exposure_ns }
        };
        let u = &cal.ultrasound;
        TrackingConfig {
            rig: [cam("left"), cam("right")],
            board: cal.board(),
            t_probe_image: u.t_probe_image.to_pose(),
            image_centre_mm: [
                (u.output_width as f64 - 1.0) / 2.0 * u.pixel_spacing_mm[0],
                (u.output_height as f64 - 1.0) / 2.0 * u.pixel_spacing_mm[1],
            ],
            camera_period_ns: (1e9 / camera_fps) as Nanos,
            max_translation_sigma_mm: 0.3,
            fuse: FuseOptions::default(),
        }
    }

    /// `T_image_centre`: from the image-origin pose to the image-centre pose.
    pub fn centre_offset(&self) -> Isometry3<f64> {
        Isometry3::from_parts(Translation3::new(self.image_centre_mm[0], self.image_centre_mm[1], 0.0), Default::default())
    }
}

/// One camera frame, detected.
#[derive(Clone, Debug)]
pub struct CameraFrame {
    pub camera: usize,
    pub sequence: u32,
    /// Capture time (start of exposure of row 0, latency-corrected).
    pub start: Nanos,
    pub detections: Vec<TagDetection>,
    /// Why the frame could not be searched (wrong size, undecodable), if so.
    pub error: Option<String>,
}

/// A probe pose from one view, or why there is none.
#[derive(Clone, Debug)]
pub struct ViewSample {
    pub camera: usize,
    pub sequence: u32,
    /// The frame's middle instant (mid-exposure of its middle row).
    pub t: Nanos,
    pub t_board_probe: Option<Isometry3<f64>>,
    /// Of the probe pose's right perturbation.
    pub covariance: Matrix6<f64>,
    pub tags_used: usize,
    pub reprojection_rms_px: f64,
    pub reason: String,
}

/// A fused probe pose, or why there is none.
#[derive(Clone, Debug)]
pub struct FusedSample {
    pub t: Nanos,
    pub estimate: Option<ProbeEstimate>,
    pub reason: String,
}

/// One ultrasound frame's pose.
#[derive(Clone, Debug)]
pub struct ImageSample {
    pub sequence: u32,
    pub capture: Nanos,
    pub t_board_image: Option<Isometry3<f64>>,
    pub reason: String,
}

#[derive(Clone, Debug, Default)]
pub struct TrackResult {
    pub views: [Vec<ViewSample>; 2],
    pub fused: Vec<FusedSample>,
    pub images: Vec<ImageSample>,
}

/// Poses of every ultrasound frame from a sampled probe trajectory.
pub fn image_poses(cfg: &TrackingConfig, probe: &SampledTrajectory, us: &[(u32, Nanos)]) -> Vec<ImageSample> {
    let gap = 3 * cfg.camera_period_ns + cfg.camera_period_ns / 2;
    us.iter()
        .map(|&(sequence, capture)| match probe.at(capture, gap, cfg.camera_period_ns) {
            Some(p) => ImageSample { sequence, capture, t_board_image: Some(p * cfg.t_probe_image), reason: String::new() },
            None => ImageSample {
                sequence,
                capture,
                t_board_image: None,
                reason: "no camera pose within one frame period, or a gap of more than two frames".into(),
            },
        })
        .collect()
}

/// Tracks a whole recording. `frames` are each camera's frames in time order; `us` the
/// ultrasound frames' (sequence, capture time).
pub fn track(cfg: &TrackingConfig, frames: &[Vec<CameraFrame>; 2], us: &[(u32, Nanos)]) -> TrackResult {
    let mut out = TrackResult::default();
    // Pair each left frame with the right frame nearest in time (within a period); right frames
    // nobody took are fused alone.
    let mid = |c: usize, f: &CameraFrame| cfg.rig[c].frame_time(f.start);
    let mut right_taken = vec![false; frames[1].len()];
    let mut groups: Vec<(Option<usize>, Option<usize>)> = Vec::new();
    for (i, l) in frames[0].iter().enumerate() {
        let tl = mid(0, l);
        let j = frames[1].iter().enumerate().filter(|(j, _)| !right_taken[*j]).min_by_key(|(_, r)| (mid(1, r) - tl).abs()).map(|(j, _)| j);
        let j = j.filter(|&j| (mid(1, &frames[1][j]) - tl).abs() <= cfg.camera_period_ns / 2 + cfg.camera_period_ns / 10);
        if let Some(j) = j {
            right_taken[j] = true;
        }
        groups.push((Some(i), j));
    }
    for (j, taken) in right_taken.iter().enumerate() {
        if !taken {
            groups.push((None, Some(j)));
        }
    }
    groups.sort_by_key(|g| match g {
        (Some(i), _) => mid(0, &frames[0][*i]),
        (None, Some(j)) => mid(1, &frames[1][*j]),
        _ => 0,
    });

    let mut prior: Option<(Nanos, Vector6<f64>)> = None;
    for (li, ri) in groups {
        let members: Vec<&CameraFrame> = [li.map(|i| &frames[0][i]), ri.map(|j| &frames[1][j])].into_iter().flatten().collect();
        let view_frames: Vec<ViewFrame> = members
            .iter()
            .filter(|f| f.error.is_none())
            .map(|f| ViewFrame { camera: f.camera, start: f.start, detections: &f.detections })
            .collect();
        let t_group = members.iter().map(|f| mid(f.camera, f)).sum::<Nanos>() / members.len() as Nanos;
        let velocity = prior.filter(|(t, _)| (t_group - t).abs() < 4 * cfg.camera_period_ns).map(|(_, v)| v);
        let result = if view_frames.is_empty() { None } else { Some(solve_joint(&view_frames, &cfg.rig, &cfg.board, velocity, &cfg.fuse)) };
        // Per-view samples, whatever the fusion made of them.
        for f in &members {
            let t = mid(f.camera, f);
            let view = result
                .as_ref()
                .and_then(|r| r.as_ref().ok())
                .and_then(|(_, views)| view_frames.iter().position(|v| v.camera == f.camera).and_then(|k| views.get(k).cloned()));
            let failed = |reason: String| ViewSample {
                camera: f.camera,
                sequence: f.sequence,
                t,
                t_board_probe: None,
                covariance: Matrix6::zeros(),
                tags_used: 0,
                reprojection_rms_px: f64::NAN,
                reason,
            };
            let sample = match (&f.error, view) {
                (Some(e), _) => failed(e.clone()),
                (None, Some(Ok(v))) => {
                    let t_probe_cam = cfg.rig[f.camera].t_probe_cam;
                    let ad = adjoint(&t_probe_cam);
                    ViewSample {
                        camera: f.camera,
                        sequence: f.sequence,
                        t,
                        t_board_probe: Some(v.t_board_cam * t_probe_cam.inverse()),
                        covariance: ad * v.covariance * ad.transpose(),
                        tags_used: v.tags_used,
                        reprojection_rms_px: v.reprojection_rms_px,
                        reason: String::new(),
                    }
                }
                (None, Some(Err(e))) => failed(e.to_string()),
                (None, None) => failed("no view pose".into()),
            };
            out.views[f.camera].push(sample);
        }
        match result {
            Some(Ok((est, _))) if est.translation_sigma_mm() > cfg.max_translation_sigma_mm => out.fused.push(FusedSample {
                t: est.t_ref,
                estimate: None,
                reason: format!(
                    "uncertain: translation sigma {:.2} mm > {} mm ({} + {} tags)",
                    est.translation_sigma_mm(),
                    cfg.max_translation_sigma_mm,
                    est.tags_used[0],
                    est.tags_used[1]
                ),
            }),
            Some(Ok((est, _))) => {
                prior = Some((est.t_ref, est.velocity));
                let reason = if est.both_views() {
                    String::new()
                } else {
                    format!("one view only ({})", if est.tags_used[0] > 0 { "left" } else { "right" })
                };
                out.fused.push(FusedSample { t: est.t_ref, estimate: Some(est), reason });
            }
            Some(Err(e)) => out.fused.push(FusedSample { t: t_group, estimate: None, reason: e.to_string() }),
            None => out.fused.push(FusedSample { t: t_group, estimate: None, reason: "no usable frame".into() }),
        }
    }
    let fused = SampledTrajectory::new(out.fused.iter().filter_map(|f| f.estimate.as_ref().map(|e| (e.t_ref, e.t_board_probe))).collect());
    out.images = image_poses(cfg, &fused, us);
    out
}

/// The probe trajectory of one view alone (the L-Cam / R-Cam baselines).
pub fn view_trajectory(samples: &[ViewSample]) -> SampledTrajectory {
    SampledTrajectory::new(samples.iter().filter_map(|s| s.t_board_probe.map(|p| (s.t, p))).collect())
}
