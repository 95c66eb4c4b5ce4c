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
    /// A fused pose whose fit is less certain than this (1 sigma of its translation, mm) is not trusted: a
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
    us.iter().map(|&(sequence, capture)| image_sample(cfg, probe, sequence, capture)).collect()
}

/// The widest gap between two camera poses a US frame's pose is interpolated across.
fn max_gap(cfg: &TrackingConfig) -> Nanos {
    3 * cfg.camera_period_ns + cfg.camera_period_ns / 2
}

/// One US frame's pose from the probe trajectory. Past the trajectory's end it is extrapolated
/// up to a camera period, as live, where the newest frame comes before the camera pose after it.
/// Before its start it is not: nothing comes before a stream's first frames, and carrying the
/// first two poses' difference back amplifies their noise, on the frame every trajectory metric
/// aligns to.
fn image_sample(cfg: &TrackingConfig, probe: &SampledTrajectory, sequence: u32, capture: Nanos) -> ImageSample {
    let before_start = probe.samples.first().is_none_or(|s| capture < s.0);
    match probe.at(capture, max_gap(cfg), cfg.camera_period_ns).filter(|_| !before_start) {
        Some(p) => ImageSample { sequence, capture, t_board_image: Some(p * cfg.t_probe_image), reason: String::new() },
        None => ImageSample {
            sequence,
            capture,
            t_board_image: None,
            reason: if before_start && !probe.samples.is_empty() {
                "captured before the camera poses begin (nothing to interpolate from)".into()
            } else {
                "no camera pose within one frame period, or a gap of more than two frames".into()
            },
        },
    }
}

/// What fusing one group of camera frames (a left and a right frame close in time, or one alone)
/// gave: a sample per member view and the fused probe pose.
#[derive(Clone, Debug)]
pub struct FusedGroup {
    pub views: Vec<ViewSample>,
    pub fused: FusedSample,
}

/// The fusion as a streaming stage: camera frames in (each camera's in its own order, the two
/// cameras interleaved however they arrive), fused groups out as soon as they are determined.
/// A left frame is fused with the right frame nearest in time when the two lie within half a
/// period (plus a tenth); a frame whose partner is missing goes alone once the other camera has
/// moved past it, or once its own camera is `max_wait_periods` ahead (the other camera stopped:
/// a tracker that died). The same stage runs over a recording and in the live fuser node, so
/// both give the same poses for the same frames.
pub struct FusionStage {
    cfg: TrackingConfig,
    queues: [std::collections::VecDeque<CameraFrame>; 2],
    prior: Option<(Nanos, Vector6<f64>)>,
    pub max_wait_periods: i64,
}

impl FusionStage {
    pub fn new(cfg: &TrackingConfig) -> Self {
        FusionStage { cfg: cfg.clone(), queues: Default::default(), prior: None, max_wait_periods: 6 }
    }

    fn mid(&self, f: &CameraFrame) -> Nanos {
        self.cfg.rig[f.camera].frame_time(f.start)
    }

    /// Takes one camera frame; returns the groups it completed, in time order.
    pub fn push(&mut self, frame: CameraFrame) -> Vec<FusedGroup> {
        self.queues[frame.camera].push_back(frame);
        self.drain(false)
    }

    /// The cameras have ended: fuses what is left.
    pub fn finish(&mut self) -> Vec<FusedGroup> {
        self.drain(true)
    }

    fn drain(&mut self, ending: bool) -> Vec<FusedGroup> {
        let p = self.cfg.camera_period_ns;
        let tolerance = p / 2 + p / 10;
        let mut out = Vec::new();
        loop {
            let group = match (self.queues[0].front(), self.queues[1].front()) {
                (Some(l), Some(r)) => {
                    let (ml, mr) = (self.mid(l), self.mid(r));
                    if (ml - mr).abs() <= tolerance {
                        vec![self.queues[0].pop_front(), self.queues[1].pop_front()]
                    } else if ml < mr {
                        vec![self.queues[0].pop_front()]
                    } else {
                        vec![self.queues[1].pop_front()]
                    }
                }
                (Some(_), None) | (None, Some(_)) => {
                    let k = if self.queues[0].is_empty() { 1 } else { 0 };
                    let q = &self.queues[k];
                    let waited = self.mid(q.back().unwrap()) - self.mid(q.front().unwrap());
                    if ending || waited > self.max_wait_periods * p {
                        vec![self.queues[k].pop_front()]
                    } else {
                        break;
                    }
                }
                (None, None) => break,
            };
            let members: Vec<CameraFrame> = group.into_iter().flatten().collect();
            out.push(self.fuse(&members));
        }
        out
    }

    fn fuse(&mut self, members: &[CameraFrame]) -> FusedGroup {
        let cfg = &self.cfg;
        let view_frames: Vec<ViewFrame> = members
            .iter()
            .filter(|f| f.error.is_none())
            .map(|f| ViewFrame { camera: f.camera, start: f.start, detections: &f.detections })
            .collect();
        let t_group = members.iter().map(|f| self.mid(f)).sum::<Nanos>() / members.len() as Nanos;
        let velocity = self.prior.filter(|(t, _)| (t_group - t).abs() < 4 * cfg.camera_period_ns).map(|(_, v)| v);
        let result = if view_frames.is_empty() { None } else { Some(solve_joint(&view_frames, &cfg.rig, &cfg.board, velocity, &cfg.fuse)) };
        // Per-view samples, whatever the fusion made of them.
        let mut views = Vec::with_capacity(members.len());
        for f in members {
            let t = self.mid(f);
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
            views.push(match (&f.error, view) {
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
            });
        }
        let fused = match result {
            Some(Ok((est, _))) if est.fit_translation_sigma_mm() > cfg.max_translation_sigma_mm => FusedSample {
                t: est.t_ref,
                estimate: None,
                reason: format!(
                    "uncertain: translation sigma {:.2} mm > {} mm ({} + {} tags)",
                    est.fit_translation_sigma_mm(),
                    cfg.max_translation_sigma_mm,
                    est.tags_used[0],
                    est.tags_used[1]
                ),
            },
            Some(Ok((est, _))) => {
                self.prior = Some((est.t_ref, est.velocity));
                let reason = if est.both_views() {
                    String::new()
                } else {
                    format!("one view only ({})", if est.tags_used[0] > 0 { "left" } else { "right" })
                };
                FusedSample { t: est.t_ref, estimate: Some(est), reason }
            }
            Some(Err(e)) => FusedSample { t: t_group, estimate: None, reason: e.to_string() },
            None => FusedSample { t: t_group, estimate: None, reason: "no usable frame".into() },
        };
        FusedGroup { views, fused }
    }
}

/// Ultrasound frame poses as a streaming stage: fused samples and US captures in, each frame's
/// pose out once nothing still to come can change it, which is what the whole recording's
/// trajectory gives it (see [`image_poses`]). A frame waits for the fused samples after its
/// capture time; since the grabber's latency (about 80 ms) exceeds the cameras' (about 40 ms),
/// they are usually in when the frame arrives. A frame the fusion leaves behind by more than
/// `max_wait_ns` of US time (both trackers stopped) is given what is known then.
pub struct ImagePoseStage {
    cfg: TrackingConfig,
    /// Recent valid fused samples, in time order.
    window: std::collections::VecDeque<(Nanos, Isometry3<f64>)>,
    pending: std::collections::VecDeque<(u32, Nanos)>,
    /// The newest fused instant, valid or not.
    progress: Option<Nanos>,
    newest_us: Option<Nanos>,
    pub max_wait_ns: Nanos,
}

impl ImagePoseStage {
    pub fn new(cfg: &TrackingConfig) -> Self {
        ImagePoseStage {
            cfg: cfg.clone(),
            window: Default::default(),
            pending: Default::default(),
            progress: None,
            newest_us: None,
            max_wait_ns: 500_000_000,
        }
    }

    fn gap(&self) -> Nanos {
        max_gap(&self.cfg)
    }

    /// Takes a fused sample (in time order); returns the frames it decided.
    pub fn push_fused(&mut self, f: &FusedSample) -> Vec<ImageSample> {
        self.push_pose(f.t, f.estimate.as_ref().map(|e| (e.t_ref, e.t_board_probe)))
    }

    /// Takes one view's sample (in time order): the stage then gives that view's own image poses.
    pub fn push_view(&mut self, v: &ViewSample) -> Vec<ImageSample> {
        self.push_pose(v.t, v.t_board_probe.map(|p| (v.t, p)))
    }

    /// A trajectory sample at `t`: its pose at its own instant, or `None` when it gave none.
    fn push_pose(&mut self, t: Nanos, pose: Option<(Nanos, Isometry3<f64>)>) -> Vec<ImageSample> {
        self.progress = Some(self.progress.map_or(t, |p| p.max(t)));
        if let Some((t_ref, p)) = pose {
            self.window.push_back((t_ref, p));
            // A second of samples before the oldest frame waiting brackets any frame still to come.
            let keep_from = self.pending.front().map_or(t_ref, |p| p.1.min(t_ref)) - 1_000_000_000;
            while self.window.len() > 2 && self.window[1].0 < keep_from {
                self.window.pop_front();
            }
        }
        self.decide(false)
    }

    /// Takes a US frame (sequence, capture time), in capture order.
    pub fn push_us(&mut self, sequence: u32, capture: Nanos) -> Vec<ImageSample> {
        self.pending.push_back((sequence, capture));
        self.newest_us = Some(self.newest_us.map_or(capture, |n| n.max(capture)));
        self.decide(false)
    }

    /// The streams have ended: decides every waiting frame.
    pub fn finish(&mut self) -> Vec<ImageSample> {
        self.decide(true)
    }

    fn decide(&mut self, ending: bool) -> Vec<ImageSample> {
        let mut out = Vec::new();
        while let Some(&(sequence, capture)) = self.pending.front() {
            let after = self.window.iter().filter(|(t, _)| *t > capture).count();
            let first_after = self.window.iter().find(|(t, _)| *t > capture).map(|(t, _)| *t);
            let before = self.window.iter().rev().find(|(t, _)| *t <= capture).map(|(t, _)| *t);
            // The sample the next valid one would be interpolated from.
            let anchor = before.or(first_after).unwrap_or(capture);
            let passed = self.progress.is_some_and(|p| p > anchor + self.gap());
            let stalled = self.newest_us.is_some_and(|n| n - capture > self.max_wait_ns);
            let sample = if ending || stalled || after >= 2 || (after == 1 && before.is_some()) {
                image_sample(&self.cfg, &SampledTrajectory { samples: self.window.iter().copied().collect() }, sequence, capture)
            } else if passed {
                // The next valid sample, whenever it comes, is too far to interpolate towards.
                image_sample(&self.cfg, &SampledTrajectory::default(), sequence, capture)
            } else {
                break;
            };
            self.pending.pop_front();
            out.push(sample);
        }
        out
    }
}

/// Tracks a whole recording. `frames` are each camera's frames in time order; `us` the
/// ultrasound frames' (sequence, capture time). The streaming stages, fed in time order.
pub fn track(cfg: &TrackingConfig, frames: &[Vec<CameraFrame>; 2], us: &[(u32, Nanos)]) -> TrackResult {
    let mut out = TrackResult::default();
    let mut fusion = FusionStage::new(cfg);
    let mut groups = Vec::new();
    let mut arrivals: Vec<&CameraFrame> = frames.iter().flatten().collect();
    arrivals.sort_by_key(|f| (f.start, f.camera));
    for f in arrivals {
        groups.extend(fusion.push(f.clone()));
    }
    groups.extend(fusion.finish());
    let mut images = ImagePoseStage::new(cfg);
    let mut us: Vec<(u32, Nanos)> = us.to_vec();
    us.sort_by_key(|u| u.1);
    let mut next_us = us.iter().peekable();
    for g in groups {
        // US frames in before the fused samples that come after them, as they arrive live.
        while let Some(&&(s, t)) = next_us.peek().filter(|u| u.1 <= g.fused.t) {
            out.images.extend(images.push_us(s, t));
            next_us.next();
        }
        out.images.extend(images.push_fused(&g.fused));
        for v in g.views {
            out.views[v.camera].push(v);
        }
        out.fused.push(g.fused);
    }
    for &(s, t) in next_us {
        out.images.extend(images.push_us(s, t));
    }
    out.images.extend(images.finish());
    out
}

/// The probe trajectory of one view alone (the L-Cam / R-Cam baselines).
pub fn view_trajectory(samples: &[ViewSample]) -> SampledTrajectory {
    SampledTrajectory::new(samples.iter().filter_map(|s| s.t_board_probe.map(|p| (s.t, p))).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_us_frame_before_the_camera_poses_has_none_and_says_why() {
        let cal = sonotrack_hil_tests::rig::true_calibration(&Default::default());
        let cfg = TrackingConfig::from_calibration(&cal, 30.0);
        let p = cfg.camera_period_ns;
        let probe =
            SampledTrajectory::new((0..4).map(|k| (1_000 * p + k * p, Isometry3::from(Translation3::new(k as f64, 0.0, 0.0)))).collect());
        let us = [(0, 1_000 * p - p / 2), (1, 1_000 * p + p / 2), (2, 1_003 * p + p / 2)];
        let out = image_poses(&cfg, &probe, &us);
        assert!(out[0].t_board_image.is_none() && out[0].reason.contains("before the camera poses begin"), "{:?}", out[0].reason);
        assert!(out[1].t_board_image.is_some());
        // Past the end, extrapolated up to a period, as live.
        assert!(out[2].t_board_image.is_some());
    }
}
