//! Tracking accuracy on recordings with ground truth (simulated sessions): the paper's Table 2
//! rows for one camera alone and for both, on the pose of the ultrasound image centre, plus the
//! fused pose's achieved error against its Cramer-Rao bound and the time per frame.

use std::time::Instant;

use sonotrack_shared::calibration::Calibration;
use sonotrack_shared::metrics::{trajectory_metrics, TrajectoryMetrics, DEFAULT_TAU_MM};
use sonotrack_shared::session::msgs::{PoseStamped, TagCorners};
use sonotrack_shared::session::{topics, Session};

use crate::fuse::SampledTrajectory;
use crate::recording::{detect_session, us_captures, DetectTiming, DetectedFrames, DetectorChoice, RecordingError};
use crate::track::{image_poses, track, view_trajectory, CameraFrame, ImageSample, TrackingConfig};

/// The three estimators of Table 2 that the camera branch gives.
pub const METHODS: [&str; 3] = ["L-Cam", "R-Cam", "Dual-Cam"];

/// One session's scores.
#[derive(Clone, Debug)]
pub struct SessionScore {
    /// L-Cam, R-Cam, Dual-Cam.
    pub metrics: [TrajectoryMetrics; 3],
    /// Corner noise of the detector against the true corners, px per coordinate.
    pub corner_sigma_px: f64,
    /// Fused probe translation error, RMS (mm), and the Cramer-Rao bound's RMS at that noise.
    pub achieved_rms_mm: f64,
    pub crlb_rms_mm: f64,
    pub detect: DetectTiming,
    /// Fusion (joint solve) per fused sample, ms (median).
    pub fuse_ms: f64,
    pub invalid_images: usize,
    /// Frames found by tracking, of all frames searched.
    pub tracked_frames: usize,
    pub searched_frames: usize,
    /// Recall against the true corners: detected tags of all fully visible tags (cells >= 3 px).
    pub recall: f64,
    /// Corner error RMS against the truth (px), over detected tags.
    pub corner_rms_px: f64,
}

fn centre_poses(samples: &[ImageSample], cfg: &TrackingConfig) -> Vec<(u32, nalgebra::Isometry3<f64>)> {
    samples.iter().filter_map(|s| s.t_board_image.map(|p| (s.sequence, p * cfg.centre_offset()))).collect()
}

/// Corner noise (px per coordinate) of the detections against the truth, and recall: detected of
/// the fully visible tags whose cells are at least 3 px.
fn corner_stats(session: &Session, frames: &[Vec<CameraFrame>; 2]) -> Result<(f64, f64), RecordingError> {
    let (mut sum, mut n) = (0.0, 0usize);
    let (mut visible_tags, mut found_tags) = (0usize, 0usize);
    for (c, topic) in [topics::GT_CAM_LEFT_CORNERS, topics::GT_CAM_RIGHT_CORNERS].iter().enumerate() {
        let truth: std::collections::HashMap<u32, TagCorners> =
            session.decode::<TagCorners>(topic)?.into_iter().map(|(m, t)| (m.sequence, t)).collect();
        for f in &frames[c] {
            let Some(gt) = truth.get(&f.sequence) else { continue };
            for (k, id) in gt.ids.iter().enumerate() {
                let c = &gt.corners[8 * k..8 * k + 8];
                let side = (0..4)
                    .map(|j| ((c[2 * j] - c[(2 * j + 2) % 8]) as f64).hypot((c[2 * j + 1] - c[(2 * j + 3) % 8]) as f64))
                    .fold(f64::MAX, f64::min);
                if gt.visible[4 * k..4 * k + 4].iter().all(|&v| v == 1) && side / 8.0 >= 3.0 {
                    visible_tags += 1;
                    found_tags += f.detections.iter().any(|d| d.id == *id as u32) as usize;
                }
            }
            for d in &f.detections {
                let Some(k) = gt.ids.iter().position(|&i| i as u32 == d.id) else { continue };
                if gt.visible[4 * k..4 * k + 4].contains(&0) {
                    continue;
                }
                for j in 0..4 {
                    let (gx, gy) = (gt.corners[8 * k + 2 * j] as f64, gt.corners[8 * k + 2 * j + 1] as f64);
                    let (dx, dy) = (d.corners[j][0] - gx, d.corners[j][1] - gy);
                    // A corner several pixels off is a rejected misdetection, not noise.
                    if dx.hypot(dy) < 3.0 {
                        sum += dx * dx + dy * dy;
                        n += 2;
                    }
                }
            }
        }
    }
    Ok((if n > 0 { (sum / n as f64).sqrt() } else { f64::NAN }, found_tags as f64 / visible_tags.max(1) as f64))
}

/// Tracks one recording and scores it against its ground truth.
pub fn score_session(session: &Session, cal: &Calibration, detector: DetectorChoice) -> Result<SessionScore, RecordingError> {
    let mut cfg = TrackingConfig::from_calibration(cal, 30.0);
    let DetectedFrames { frames, timing: detect, tracked } = detect_session(session, cal, detector, None)?;
    let corners = corner_stats(session, &frames)?;
    let sigma = corners.0;
    cfg.fuse.corner_sigma_px = Some(sigma);
    let us = us_captures(session)?;
    let begun = Instant::now();
    let result = track(&cfg, &frames, &us);
    let fuse_ms = begun.elapsed().as_secs_f64() * 1e3 / result.fused.len().max(1) as f64;

    let gt_images: std::collections::HashMap<u32, nalgebra::Isometry3<f64>> = session
        .decode::<PoseStamped>(topics::GT_IMAGE_POSE)?
        .into_iter()
        .map(|(m, p)| (m.sequence, p.pose * cfg.centre_offset()))
        .collect();
    let estimators = [
        image_poses(&cfg, &view_trajectory(&result.views[0]), &us),
        image_poses(&cfg, &view_trajectory(&result.views[1]), &us),
        result.images.clone(),
    ];
    let mut metrics = Vec::new();
    for est in &estimators {
        let (r, e): (Vec<_>, Vec<_>) = centre_poses(est, &cfg).into_iter().filter_map(|(s, p)| gt_images.get(&s).map(|g| (*g, p))).unzip();
        metrics.push(
            trajectory_metrics(&r, &e, DEFAULT_TAU_MM)
                .map_err(|e| RecordingError::Content { file: session.file.clone(), what: e.to_string() })?,
        );
    }
    // Fused probe poses against the truth at the same instants: the millisecond trajectory
    // where the session has it (interpolating the per-frame truth across the tremor is itself
    // off by 0.05 mm), the per-frame truth otherwise.
    let truth_topic =
        if session.channel_by_topic(topics::GT_PROBE_TRAJECTORY).is_some() { topics::GT_PROBE_TRAJECTORY } else { topics::GT_PROBE_POSE };
    let gt_probe =
        SampledTrajectory::new(session.decode::<PoseStamped>(truth_topic)?.into_iter().map(|(_, p)| (p.header.stamp, p.pose)).collect());
    let (mut err2, mut crlb2, mut n) = (0.0, 0.0, 0usize);
    for f in &result.fused {
        let Some(e) = &f.estimate else { continue };
        let Some(g) = gt_probe.at(e.t_ref, 40_000_000, 0) else { continue };
        if !e.both_views() {
            continue;
        }
        err2 += (e.t_board_probe.translation.vector - g.translation.vector).norm_squared();
        crlb2 += e.crlb_translation_mm.powi(2);
        n += 1;
    }
    let invalid_images = result.images.iter().filter(|i| i.t_board_image.is_none()).count();
    Ok(SessionScore {
        metrics: metrics.try_into().expect("three estimators"),
        corner_sigma_px: sigma,
        achieved_rms_mm: (err2 / n.max(1) as f64).sqrt(),
        crlb_rms_mm: (crlb2 / n.max(1) as f64).sqrt(),
        detect,
        fuse_ms,
        invalid_images,
        tracked_frames: tracked[0] + tracked[1],
        searched_frames: frames.iter().flatten().filter(|f| f.error.is_none()).count(),
        recall: corners.1,
        corner_rms_px: corners.0 * std::f64::consts::SQRT_2,
    })
}
