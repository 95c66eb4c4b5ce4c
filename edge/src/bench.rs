//! Tracking accuracy on recordings with ground truth (simulated sessions): the paper's Table 2
//! rows for one camera alone and for both, on the pose of the ultrasound image centre, plus the
//! fused pose's achieved error against its Cramer-Rao bound and the time per frame; and the
//! learned refinement's rows (Dual-Cam global and local, US only, US + Dual-Cam).

use std::time::Instant;

use nalgebra::{Matrix6, SMatrix, SVector, Vector6};
use sonotrack_shared::calibration::Calibration;
use sonotrack_shared::metrics::{trajectory_metrics, TrajectoryMetrics, DEFAULT_TAU_MM};
use sonotrack_shared::session::msgs::{PoseStamped, TagCorners};
use sonotrack_shared::session::{topics, Session};
use sonotrack_shared::stats::median;
use sonotrack_vision::fuse::SampledTrajectory;
use sonotrack_vision::recorded::{detect_session, DetectTiming, DetectedFrames, DetectorChoice, RecordingError};
use sonotrack_vision::track::{image_poses, track, view_trajectory, CameraFrame, ImageSample, TrackingConfig};

use crate::recording::us_captures;
use crate::refine::dataset::truth_centre;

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
    /// Every fused pose against the truth at its instant, for the covariance's calibration.
    pub pose_errors: Vec<PoseError>,
}

/// One fused pose's true error beside the covariance its fit gave.
#[derive(Clone, Copy, Debug)]
pub struct PoseError {
    /// `log(T_est^-1 T_true)`: the right perturbation of the covariance (probe axes), mm then rad.
    pub error: Vector6<f64>,
    pub fit_covariance: Matrix6<f64>,
}

/// The 95 % points of chi-square with 6 and 3 degrees of freedom.
const CHI2_95_6: f64 = 12.5916;
const CHI2_95_3: f64 = 7.8147;

fn mahalanobis2<const N: usize>(e: &SVector<f64, N>, c: &SMatrix<f64, N, N>) -> f64 {
    c.cholesky().map_or(f64::INFINITY, |ch| e.dot(&ch.solve(e)))
}

/// Of the poses, the fractions whose true error lies inside the reported 95 % ellipsoid (the
/// fit's covariance plus `model` error, mm and rad per axis): of the whole pose (6-D), of its
/// translation and of its rotation alone (3-D each).
pub fn covariance_coverage(poses: &[PoseError], model: (f64, f64)) -> [f64; 3] {
    let (mt, mr) = (model.0 * model.0, model.1 * model.1);
    let mut inside = [0usize; 3];
    for p in poses {
        let c = p.fit_covariance + Matrix6::from_diagonal(&Vector6::new(mt, mt, mt, mr, mr, mr));
        let (et, er) = (p.error.fixed_rows::<3>(0).into_owned(), p.error.fixed_rows::<3>(3).into_owned());
        inside[0] += (mahalanobis2(&p.error, &c) <= CHI2_95_6) as usize;
        inside[1] += (mahalanobis2(&et, &c.fixed_view::<3, 3>(0, 0).into_owned()) <= CHI2_95_3) as usize;
        inside[2] += (mahalanobis2(&er, &c.fixed_view::<3, 3>(3, 3).into_owned()) <= CHI2_95_3) as usize;
    }
    inside.map(|k| k as f64 / poses.len().max(1) as f64)
}

/// The model error (mm, rad) that puts 95 % of the poses' translations, and of their rotations,
/// inside their 95 % ellipsoids: what [`sonotrack_vision::fuse::FuseOptions::model_sigma`] is chosen by, on
/// sessions never scored (never on bench v2).
pub fn model_sigma_for_95(poses: &[PoseError]) -> (f64, f64) {
    // Coverage only grows with the model error: bisect each part on its own.
    let solve = |part: usize, hi: f64| {
        let (mut lo, mut hi) = (0.0, hi);
        for _ in 0..50 {
            let mid = 0.5 * (lo + hi);
            let model = if part == 1 { (mid, 0.0) } else { (0.0, mid) };
            if covariance_coverage(poses, model)[part] < 0.95 {
                lo = mid
            } else {
                hi = mid
            }
        }
        hi
    };
    (solve(1, 50.0), solve(2, 0.5))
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

    let truth_centre = truth_centre(session, &cfg)?;
    let gt_images: std::collections::HashMap<u32, nalgebra::Isometry3<f64>> =
        session.decode::<PoseStamped>(topics::GT_IMAGE_POSE)?.into_iter().map(|(m, p)| (m.sequence, p.pose * truth_centre)).collect();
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
    let mut pose_errors = Vec::new();
    for f in &result.fused {
        let Some(e) = &f.estimate else { continue };
        let Some(g) = gt_probe.at(e.t_ref, 40_000_000, 0) else { continue };
        pose_errors
            .push(PoseError { error: sonotrack_shared::se3::log(&(e.t_board_probe.inverse() * g)), fit_covariance: e.fit_covariance });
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
        pose_errors,
    })
}

/// The learned refinement's rows of Table 2, per precision.
pub const REFINE_METHODS: [&str; 4] = ["Dual-Cam (global)", "Dual-Cam (local)", "US only", "US + Dual-Cam"];

/// One session's refinement scores for one precision.
#[derive(Clone, Debug)]
pub struct RefineScore {
    /// In [`REFINE_METHODS`] order, on every US frame with a Dual-Cam pose and a truth.
    pub metrics: [TrajectoryMetrics; 4],
    /// AD (mm) of the Dual-Cam and the refined trajectories with their first frame put at its
    /// truth: the trajectory metrics align to the first frame, so its error weighs on every later
    /// one; this is how much of the AD the rest of the trajectory makes.
    pub ad_first_true: [f64; 2],
    /// Per-frame error of the image-centre pose against the truth, not aligned: mean translation
    /// (mm) and rotation (deg) of the Dual-Cam and the refined poses, over the frames refined.
    pub per_frame_mm: [f64; 2],
    pub per_frame_deg: [f64; 2],
    /// Median per-frame cost with tract, one thread: the per-frame graphs, the window model (ms).
    pub frame_ms: f64,
    pub window_ms: f64,
    /// US frames refined, passed through, and frame-to-frame motions no window gave (filled
    /// with the Dual-Cam motion in the local rows).
    pub refined: usize,
    pub passed_through: usize,
    pub motions_filled: usize,
}

/// Tracks a recording once and scores the refinement with each model on it: the Dual-Cam poses,
/// each branch's own motion composed into a trajectory from the first frame (the paper's local
/// setting), and the refined poses, all on the image centre against the truth.
pub fn score_refinement(
    session: &Session,
    cal: &Calibration,
    detector: DetectorChoice,
    models: &mut [&mut crate::refine::model::RefineModel],
) -> Result<Vec<RefineScore>, RecordingError> {
    let cfg = TrackingConfig::from_calibration(cal, 30.0);
    let DetectedFrames { frames, .. } = detect_session(session, cal, detector, None)?;
    let us = us_captures(session)?;
    let tracked = track(&cfg, &frames, &us);
    let truth_centre = truth_centre(session, &cfg)?;
    let gt: std::collections::HashMap<u32, nalgebra::Isometry3<f64>> =
        session.decode::<PoseStamped>(topics::GT_IMAGE_POSE)?.into_iter().map(|(m, p)| (m.sequence, p.pose * truth_centre)).collect();
    let mut out = Vec::new();
    for model in models.iter_mut() {
        let mut result = tracked.clone();
        let run = crate::recording::refine_tracked(session, &cfg, &mut result, &us, model, 30.0)?;
        // Frames scored: those with a Dual-Cam pose and a truth, in capture order.
        let samples: Vec<&crate::refine::stage::RefinedSample> = run.samples.iter().collect();
        let dual: Vec<Option<nalgebra::Isometry3<f64>>> = {
            let by_seq: std::collections::HashMap<u32, nalgebra::Isometry3<f64>> =
                run.camera_images.iter().filter_map(|i| i.t_board_image.map(|p| (i.sequence, p * cfg.centre_offset()))).collect();
            samples.iter().map(|s| by_seq.get(&s.sequence).copied()).collect()
        };
        let mut filled = 0;
        let local = |pick: fn(&crate::refine::stage::RefinedSample) -> Option<[f64; 6]>, filled: &mut usize| {
            let mut poses: Vec<Option<nalgebra::Isometry3<f64>>> = Vec::with_capacity(samples.len());
            let mut prev: Option<nalgebra::Isometry3<f64>> = None;
            for (i, s) in samples.iter().enumerate() {
                let next = match (prev, pick(s)) {
                    (Some(p), Some(m)) => Some(p * crate::refine::inputs::from_net_vector(&m)),
                    (Some(p), None) => {
                        *filled += 1;
                        match (dual[i - 1], dual[i]) {
                            (Some(a), Some(b)) => Some(p * (a.inverse() * b)),
                            _ => None,
                        }
                    }
                    (None, _) => dual[i],
                };
                poses.push(next);
                prev = next.or(dual[i]);
            }
            poses
        };
        let cam_local = local(|s| s.cam_motion, &mut filled);
        let us_local = local(|s| s.us_motion, &mut 0);
        let refined: Vec<Option<nalgebra::Isometry3<f64>>> = samples.iter().map(|s| s.t_board_centre).collect();
        let pairs = |est: &[Option<nalgebra::Isometry3<f64>>]| -> (Vec<_>, Vec<_>) {
            samples
                .iter()
                .zip(est.iter().zip(&dual))
                .filter_map(|(s, (e, d))| Some((*gt.get(&s.sequence)?, (*e)?)).filter(|_| d.is_some()))
                .unzip()
        };
        let metrics_of = |r: &[nalgebra::Isometry3<f64>], e: &[nalgebra::Isometry3<f64>]| {
            trajectory_metrics(r, e, DEFAULT_TAU_MM)
                .map_err(|e| RecordingError::Content { file: session.file.clone(), what: e.to_string() })
        };
        let mut metrics = Vec::new();
        for est in [&dual, &cam_local, &us_local, &refined] {
            let (r, e) = pairs(est);
            metrics.push(metrics_of(&r, &e)?);
        }
        let mut ad_first_true = [0.0; 2];
        for (k, est) in [&dual, &refined].into_iter().enumerate() {
            let (r, mut e) = pairs(est);
            e[0] = r[0];
            ad_first_true[k] = metrics_of(&r, &e)?.ad_mm;
        }
        let (mut sum, mut n) = ([0.0; 4], 0usize);
        for (s, d) in samples.iter().zip(&dual) {
            let (Some(g), Some(d), Some(r), true) = (gt.get(&s.sequence), d, s.t_board_centre, s.refined) else { continue };
            sum[0] += (d.translation.vector - g.translation.vector).norm();
            sum[1] += (r.translation.vector - g.translation.vector).norm();
            sum[2] += sonotrack_shared::se3::rotation_angle(&d.rotation, &g.rotation).to_degrees();
            sum[3] += sonotrack_shared::se3::rotation_angle(&r.rotation, &g.rotation).to_degrees();
            n += 1;
        }
        let mean = |k: usize| sum[k] / n.max(1) as f64;
        out.push(RefineScore {
            per_frame_mm: [mean(0), mean(1)],
            per_frame_deg: [mean(2), mean(3)],
            metrics: metrics.try_into().expect("four estimators"),
            ad_first_true,
            frame_ms: median(&run.frame_ms),
            window_ms: median(&run.window_ms),
            refined: run.samples.iter().filter(|s| s.refined).count(),
            passed_through: run.samples.iter().filter(|s| !s.refined && s.t_board_centre.is_some()).count(),
            motions_filled: filled,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Poses whose errors are drawn from the fit's covariance plus a known model error.
    fn drawn(n: usize, fit_sigma: (f64, f64), model: (f64, f64)) -> Vec<PoseError> {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut uniform = move || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        let mut normal = move || (-2.0 * uniform().ln()).sqrt() * (std::f64::consts::TAU * uniform()).cos();
        (0..n)
            .map(|_| {
                let t = fit_sigma.0.hypot(model.0);
                let r = fit_sigma.1.hypot(model.1);
                let error = Vector6::new(t * normal(), t * normal(), t * normal(), r * normal(), r * normal(), r * normal());
                let (ft, fr) = (fit_sigma.0.powi(2), fit_sigma.1.powi(2));
                PoseError { error, fit_covariance: Matrix6::from_diagonal(&Vector6::new(ft, ft, ft, fr, fr, fr)) }
            })
            .collect()
    }

    #[test]
    fn the_model_error_that_covers_95_percent_is_the_one_the_errors_were_drawn_with() {
        let poses = drawn(8000, (0.05, 2e-4), (0.6, 2e-3));
        let [c6, ct, cr] = covariance_coverage(&poses, (0.6, 2e-3));
        for c in [c6, ct, cr] {
            assert!((c - 0.95).abs() < 0.01, "coverage {c}");
        }
        // The fit alone is far too confident.
        assert!(covariance_coverage(&poses, (0.0, 0.0))[1] < 0.1);
        let (t, r) = model_sigma_for_95(&poses);
        assert!((t / 0.6 - 1.0).abs() < 0.03 && (r / 2e-3 - 1.0).abs() < 0.03, "{t} mm {r} rad");
    }
}

/// The refine node's CPU stage by stage, from its report in `run`'s JSON summary
/// ([`crate::nodes::refine::RefineStages`]), for the runtime benchmark: per US frame (us) and as
/// a share of one core over the run's `seconds`. `None` when the graph ran without the refinement.
pub fn refine_stages_line(summary: &serde_json::Value, seconds: f64) -> Option<String> {
    let report = summary["reports"].as_array()?.iter().find(|r| r[0] == "refine")?;
    let st = &report[1]["stages"];
    let frames = st["us_frames"].as_f64().filter(|&n| n > 0.0)?;
    let ms = |k: &str| st[k].as_f64().unwrap_or(f64::NAN);
    let stages = [
        ("receive", ms("receive_ms")),
        ("preprocess", ms("preprocess_ms")),
        ("us_encoder", ms("encoder_ms")),
        ("us_frame", ms("frame_graph_ms")),
        ("window inputs", ms("window_inputs_ms")),
        ("refine_window", ms("window_graph_ms")),
        ("publish", ms("publish_ms")),
        ("other (waits, loop)", ms("other_ms")),
    ];
    let share = |ms: f64| 100.0 * ms / 1e3 / seconds;
    let parts: Vec<String> = stages.iter().map(|(name, t)| format!("{name} {:.0} us ({:.2} %)", 1e3 * t / frames, share(*t))).collect();
    Some(format!(
        "refine node by stage (thread CPU per US frame, share of one core; {frames:.0} frames): {}; model load {:.0} ms ({:.2} %); thread {:.2} %, process {:.2} % (other threads {:.2} %)",
        parts.join(", "),
        ms("load_ms"),
        share(ms("load_ms")),
        share(ms("thread_ms")),
        share(ms("process_ms")),
        share(ms("process_ms") - ms("thread_ms")),
    ))
}
