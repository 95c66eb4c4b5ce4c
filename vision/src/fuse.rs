//! Both views together: one least-squares problem over the probe's motion.
//!
//! The cameras are not synchronised and every row of a rolling-shutter frame has its own time,
//! so the unknown is not one pose but a short piece of trajectory: `T_board_probe(t) =
//! T_ref * exp((t - t_ref) xi)` with `xi` a constant body twist (mm/s, rad/s). Each corner is
//! predicted at the instant its own row was exposed (`start + row * line_time + exposure / 2`),
//! through its camera's calibrated `T_probe_cam`. A weak prior on `xi` (from the previous
//! solution, or rest) keeps the twist determined when one view is missing; then the other view
//! carries the pose alone and the result says so. The covariance, and with a known corner noise
//! the Cramer-Rao bound, come from the same Jacobian.

use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, Matrix6, Point3, SMatrix, SVector, Vector6};
use sonotrack_shared::board::Board;
use sonotrack_shared::camera::PinholeCamera;
use sonotrack_shared::se3;
use sonotrack_shared::Nanos;

use crate::detect::TagDetection;
use crate::pose::{solve_view, ViewPose, ViewPoseError, ViewPoseOptions};

/// One camera as the fusion needs it.
#[derive(Clone, Debug)]
pub struct RigCamera {
    pub model: PinholeCamera,
    pub t_probe_cam: Isometry3<f64>,
    pub line_time_ns: i64,
    pub exposure_ns: i64,
}

impl RigCamera {
    /// When row `v` (pixels) of a frame that started exposing at `start` was mid-exposure.
    pub fn row_time(&self, start: Nanos, v: f64) -> Nanos {
        start + (v.max(0.0) * self.line_time_ns as f64) as Nanos + self.exposure_ns / 2
    }

    /// The frame's middle instant: mid-exposure of its middle row.
    pub fn frame_time(&self, start: Nanos) -> Nanos {
        self.row_time(start, self.model.height as f64 / 2.0)
    }
}

/// One camera frame's detections.
#[derive(Clone, Debug)]
pub struct ViewFrame<'a> {
    pub camera: usize,
    /// Capture time: start of exposure of row 0.
    pub start: Nanos,
    pub detections: &'a [TagDetection],
}

/// The fused probe motion around `t_ref`.
#[derive(Clone, Debug)]
pub struct ProbeEstimate {
    pub t_ref: Nanos,
    pub t_board_probe: Isometry3<f64>,
    /// Body twist, mm/s then rad/s.
    pub velocity: Vector6<f64>,
    /// What is reported: of the pose's right perturbation (probe axes), mm^2 / rad^2, the fit's
    /// own covariance plus the model error ([`FuseOptions::model_sigma`]).
    pub covariance: Matrix6<f64>,
    /// The fit's own covariance: how well the corners pin this frame's pose down, blind to what
    /// every frame shares (the holder's calibration as estimated, the board as printed).
    pub fit_covariance: Matrix6<f64>,
    /// Tags each camera contributed (0 for a view that was missing or failed).
    pub tags_used: [usize; 2],
    pub reprojection_rms_px: f64,
    /// Predicted RMS translation error (mm) at the corner noise given to the solver, from the
    /// Cramer-Rao bound of this geometry; NaN when no noise was given.
    pub crlb_translation_mm: f64,
}

impl ProbeEstimate {
    pub fn both_views(&self) -> bool {
        self.tags_used[0] > 0 && self.tags_used[1] > 0
    }
    /// 1 sigma of the translation, mm (root of the reported covariance's translation trace).
    pub fn translation_sigma_mm(&self) -> f64 {
        self.covariance.fixed_view::<3, 3>(0, 0).trace().sqrt()
    }
    /// The same of the fit's own covariance: what tells a frame on a few blurred tags from a
    /// good one (the model error is the same for both).
    pub fn fit_translation_sigma_mm(&self) -> f64 {
        self.fit_covariance.fixed_view::<3, 3>(0, 0).trace().sqrt()
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FuseError {
    #[error("no view gives a pose: {0}")]
    NoView(String),
}

/// Options of the joint solve.
#[derive(Clone, Copy, Debug)]
pub struct FuseOptions {
    pub view: ViewPoseOptions,
    /// 1-sigma of the twist prior: mm/s and rad/s.
    pub velocity_sigma: (f64, f64),
    /// Corner noise (px, 1 sigma per coordinate) for the Cramer-Rao bound; `None` to skip it.
    pub corner_sigma_px: Option<f64>,
    /// Model error added to the fit's covariance, 1 sigma per probe axis: translation mm,
    /// rotation rad. The fit's covariance only knows the corner noise, which averages away over
    /// hundreds of corners; the holder's calibration as estimated and the board as printed do
    /// not, and they dominate a real scan's error.
    pub model_sigma: (f64, f64),
}

/// [`FuseOptions::model_sigma`]'s default, mm and rad: what puts 95 % of the translations, and
/// of the rotations, of realistic scans inside their 95 % ellipsoids, chosen on sessions never
/// scored (`sonotrack-edge bench-tracking --set training/sets/train_realistic.toml --limit 8`, holders 91
/// and 92, prints it: 0.375 mm, 0.063 deg), never on bench v2.
pub const MODEL_SIGMA: (f64, f64) = (MODEL_SIGMA_MM, MODEL_SIGMA_DEG * std::f64::consts::PI / 180.0);
const MODEL_SIGMA_MM: f64 = 0.375;
const MODEL_SIGMA_DEG: f64 = 0.063;

impl Default for FuseOptions {
    fn default() -> Self {
        FuseOptions { view: ViewPoseOptions::default(), velocity_sigma: (60.0, 0.6), corner_sigma_px: None, model_sigma: MODEL_SIGMA }
    }
}

/// Adjoint for right perturbations `[rho; omega]`: `T exp(d) = exp(Ad_T d) T`.
pub fn adjoint(t: &Isometry3<f64>) -> Matrix6<f64> {
    let r = *t.rotation.to_rotation_matrix().matrix();
    let p = t.translation.vector;
    let px = Matrix3::new(0.0, -p.z, p.y, p.z, 0.0, -p.x, -p.y, p.x, 0.0);
    let mut a = Matrix6::zeros();
    a.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
    a.fixed_view_mut::<3, 3>(0, 3).copy_from(&(px * r));
    a.fixed_view_mut::<3, 3>(3, 3).copy_from(&r);
    a
}

/// One view's own pose, or why it gives none.
pub type ViewResult = Result<ViewPose, ViewPoseError>;

/// Solves the probe's motion from one frame of each camera (either may be missing); also returns
/// each view's own solution, in the order of `frames`.
pub fn solve_joint(
    frames: &[ViewFrame],
    rig: &[RigCamera; 2],
    board: &Board,
    velocity_prior: Option<Vector6<f64>>,
    opts: &FuseOptions,
) -> Result<(ProbeEstimate, Vec<ViewResult>), FuseError> {
    // Each view alone first: it rejects misread tags and gives the starting pose.
    let views: Vec<ViewResult> = frames.iter().map(|f| solve_view(f.detections, board, &rig[f.camera].model, &opts.view)).collect();
    let mut obs: Vec<(usize, Nanos, Point3<f64>, (f64, f64))> = Vec::new();
    let mut tags_used = [0usize; 2];
    let mut start_pose = None;
    let mut times = Vec::new();
    for (f, v) in frames.iter().zip(&views) {
        let Ok(v) = v else { continue };
        let cam = &rig[f.camera];
        let mut seen = Vec::new();
        // Exactly the tags the single-view fit kept.
        for d in f.detections.iter().filter(|d| v.tag_ids.contains(&d.id)) {
            if seen.contains(&d.id) {
                continue;
            }
            seen.push(d.id);
            for (p, o) in board.tag_corners(d.id).unwrap().iter().zip(&d.corners) {
                obs.push((f.camera, cam.row_time(f.start, o[1]), *p, (o[0], o[1])));
            }
        }
        tags_used[f.camera] = seen.len();
        times.push(cam.frame_time(f.start));
        if start_pose.is_none() {
            start_pose = Some((cam.frame_time(f.start), v.t_board_cam * cam.t_probe_cam.inverse()));
        }
    }
    let Some((t_start, pose0)) = start_pose else {
        let why: Vec<String> = views.iter().filter_map(|v| v.as_ref().err().map(|e| e.to_string())).collect();
        return Err(FuseError::NoView(why.join("; ")));
    };
    let t_ref = times.iter().sum::<Nanos>() / times.len() as Nanos;
    let prior = velocity_prior.unwrap_or_else(Vector6::zeros);
    let mut t_ref_pose = pose0 * se3::exp(&(prior * ((t_ref - t_start) as f64 * 1e-9)));
    let mut xi = prior;
    let sig = SVector::<f64, 6>::new(
        opts.velocity_sigma.0,
        opts.velocity_sigma.0,
        opts.velocity_sigma.0,
        opts.velocity_sigma.1,
        opts.velocity_sigma.1,
        opts.velocity_sigma.1,
    );

    let t_probe_cam_inv = [rig[0].t_probe_cam.inverse(), rig[1].t_probe_cam.inverse()];
    let residuals = |pose: &Isometry3<f64>, xi: &Vector6<f64>| -> DVector<f64> {
        let n = obs.len();
        let mut r = DVector::zeros(2 * n + 6);
        for (i, (c, t, p, o)) in obs.iter().enumerate() {
            let t_board_probe = pose * se3::exp(&(xi * ((t - t_ref) as f64 * 1e-9)));
            let t_cam_board = t_probe_cam_inv[*c] * t_board_probe.inverse();
            let (u, v) = rig[*c].model.project(&(t_cam_board * p)).unwrap_or((1e4, 1e4));
            r[2 * i] = u - o.0;
            r[2 * i + 1] = v - o.1;
        }
        for k in 0..6 {
            r[2 * n + k] = (xi[k] - prior[k]) / sig[k];
        }
        r
    };
    let huber = opts.view.huber_px;
    let weights = |r: &DVector<f64>| -> DVector<f64> {
        let n = (r.len() - 6) / 2;
        DVector::from_fn(r.len(), |i, _| {
            if i >= 2 * n {
                return 1.0;
            }
            let j = i / 2 * 2;
            let e = r[j].hypot(r[j + 1]);
            if e <= huber {
                1.0
            } else {
                huber / e
            }
        })
    };
    let apply = |pose: &Isometry3<f64>, xi: &Vector6<f64>, step: &SVector<f64, 12>| {
        let d: Vector6<f64> = step.fixed_rows::<6>(0).into_owned();
        let dv: Vector6<f64> = step.fixed_rows::<6>(6).into_owned();
        (pose * se3::exp(&d), xi + dv)
    };
    let jacobian = |pose: &Isometry3<f64>, xi: &Vector6<f64>, r0: &DVector<f64>| -> DMatrix<f64> {
        let mut j = DMatrix::zeros(r0.len(), 12);
        for k in 0..12 {
            let mut step = SVector::<f64, 12>::zeros();
            let h = if k < 3 {
                1e-4
            } else if k < 6 {
                1e-7
            } else if k < 9 {
                1e-3
            } else {
                1e-6
            };
            step[k] = h;
            let (p2, x2) = apply(pose, xi, &step);
            let rk = residuals(&p2, &x2);
            j.column_mut(k).copy_from(&((rk - r0) / h));
        }
        j
    };
    let mut r = residuals(&t_ref_pose, &xi);
    let mut lambda = 1e-3;
    let cost = |r: &DVector<f64>, w: &DVector<f64>| r.iter().zip(w.iter()).map(|(a, b)| a * a * b).sum::<f64>();
    for _ in 0..25 {
        let w = weights(&r);
        let j = jacobian(&t_ref_pose, &xi, &r);
        let wj = DMatrix::from_fn(j.nrows(), 12, |i, k| j[(i, k)] * w[i]);
        let a: SMatrix<f64, 12, 12> = (j.transpose() * &wj).fixed_view::<12, 12>(0, 0).into_owned();
        let g: SVector<f64, 12> = (wj.transpose() * &r).fixed_rows::<12>(0).into_owned();
        let before = cost(&r, &w);
        let mut improved = false;
        for _ in 0..10 {
            let damped = a + SMatrix::<f64, 12, 12>::from_diagonal(&a.diagonal()) * lambda;
            let Some(step) = damped.cholesky().map(|c| c.solve(&(-g))) else {
                lambda *= 10.0;
                continue;
            };
            let (p2, x2) = apply(&t_ref_pose, &xi, &step);
            let r2 = residuals(&p2, &x2);
            if cost(&r2, &w) < before {
                t_ref_pose = p2;
                xi = x2;
                r = r2;
                lambda = (lambda * 0.3).max(1e-9);
                improved = step.norm() > 1e-9;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    let w = weights(&r);
    let j = jacobian(&t_ref_pose, &xi, &r);
    let wj = DMatrix::from_fn(j.nrows(), 12, |i, k| j[(i, k)] * w[i]);
    let info: SMatrix<f64, 12, 12> = (j.transpose() * &wj).fixed_view::<12, 12>(0, 0).into_owned();
    let n = obs.len();
    let corner_sq: f64 = (0..2 * n).map(|i| r[i] * r[i] * w[i]).sum();
    let sigma2 = corner_sq / ((2 * n) as f64 - 12.0).max(1.0);
    let inv = info.try_inverse().unwrap_or_else(|| SMatrix::from_element(f64::INFINITY));
    let fit_covariance: Matrix6<f64> = (inv * sigma2).fixed_view::<6, 6>(0, 0).into_owned();
    let (mt, mr) = (opts.model_sigma.0 * opts.model_sigma.0, opts.model_sigma.1 * opts.model_sigma.1);
    let covariance = fit_covariance + Matrix6::from_diagonal(&Vector6::new(mt, mt, mt, mr, mr, mr));
    // The bound with the true corner noise: the information of unit-weight corners scaled by it
    // (the prior on the twist is data too, kept at its own scale).
    let crlb = opts.corner_sigma_px.map_or(f64::NAN, |s| {
        let jc = j.rows(0, 2 * n);
        let mut fisher: SMatrix<f64, 12, 12> = (jc.transpose() * jc).fixed_view::<12, 12>(0, 0).into_owned() / (s * s);
        for k in 0..6 {
            fisher[(6 + k, 6 + k)] += 1.0 / (sig[k] * sig[k]);
        }
        fisher.try_inverse().map_or(f64::INFINITY, |c| c.fixed_view::<3, 3>(0, 0).trace().sqrt())
    });
    let rms = ((0..2 * n).map(|i| r[i] * r[i]).sum::<f64>() / n.max(1) as f64).sqrt();
    Ok((
        ProbeEstimate {
            t_ref,
            t_board_probe: t_ref_pose,
            velocity: xi,
            covariance,
            fit_covariance,
            tags_used,
            reprojection_rms_px: rms,
            crlb_translation_mm: crlb,
        },
        views,
    ))
}

/// A probe trajectory sampled at fused instants, queried at any time without extrapolating
/// further than `max_extrapolation_ns` past its ends, nor interpolating across a gap wider
/// than `max_gap_ns`.
#[derive(Clone, Debug, Default)]
pub struct SampledTrajectory {
    pub samples: Vec<(Nanos, Isometry3<f64>)>,
}

impl SampledTrajectory {
    pub fn new(mut samples: Vec<(Nanos, Isometry3<f64>)>) -> Self {
        samples.sort_by_key(|s| s.0);
        SampledTrajectory { samples }
    }

    pub fn at(&self, t: Nanos, max_gap_ns: Nanos, max_extrapolation_ns: Nanos) -> Option<Isometry3<f64>> {
        let s = &self.samples;
        if s.len() < 2 {
            return s.first().filter(|(t0, _)| (t - t0).abs() <= max_extrapolation_ns).map(|(_, p)| *p);
        }
        let i = s.partition_point(|(ts, _)| *ts <= t);
        let (a, b) = if i == 0 {
            if s[0].0 - t > max_extrapolation_ns {
                return None;
            }
            (0, 1)
        } else if i == s.len() {
            if t - s[i - 1].0 > max_extrapolation_ns {
                return None;
            }
            (i - 2, i - 1)
        } else {
            (i - 1, i)
        };
        let ((ta, pa), (tb, pb)) = (s[a], s[b]);
        if tb - ta > max_gap_ns {
            return None;
        }
        Some(se3::interpolate(&pa, ta, &pb, tb, t))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sonotrack_shared::se3::from_report_vector;

    #[test]
    fn adjoint_moves_a_right_perturbation_to_the_left() {
        let t = from_report_vector(&[10.0, -5.0, 30.0, 20.0, -10.0, 60.0]);
        let d = Vector6::new(0.3, -0.2, 0.1, 0.01, 0.02, -0.03);
        let left = se3::exp(&(adjoint(&t) * d)) * t;
        let right = t * se3::exp(&d);
        assert!((left.to_homogeneous() - right.to_homogeneous()).norm() < 1e-9);
    }

    #[test]
    fn sampled_trajectory_bounds() {
        let p = |x: f64| from_report_vector(&[x, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let tr = SampledTrajectory::new(vec![(100, p(1.0)), (0, p(0.0)), (300, p(3.0))]);
        assert!((tr.at(50, 150, 30).unwrap().translation.x - 0.5).abs() < 1e-12);
        assert!(tr.at(200, 150, 30).is_none(), "gap of 200 > 150");
        assert!((tr.at(320, 300, 30).unwrap().translation.x - 3.2).abs() < 1e-12);
        assert!(tr.at(340, 300, 30).is_none(), "no extrapolation past 30");
        assert!(tr.at(-40, 300, 30).is_none());
    }
}
