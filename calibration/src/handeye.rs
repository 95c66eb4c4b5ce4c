//! Where each camera sits on the probe, and where the cameras sit relative to each other.
//!
//! Hand-eye: at every still pose the optical tracker gives `A = T_tracker_probe`, a camera gives
//! `B = T_cam_board`, and `A X B = Z` with the unknowns `X = T_probe_cam` (per camera) and
//! `Z = T_tracker_board` (the same for both). OpenCV's calibrateRobotWorldHandEye (Shah) solves
//! it per camera; Levenberg-Marquardt then refines both cameras' `X` and a shared `Z` on the
//! pixel reprojection error of every board corner, the quantity the detector actually measures.
//! Camera to camera comes from both cameras' board poses at the same still poses, independently
//! of the tracker, and is compared with what the two hand-eye results imply.

use nalgebra::{DVector, Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3, Vector6};
use opencv::core::{Mat, Vector};
use opencv::prelude::*;
use sonotrack_shared::camera::PinholeCamera;
use sonotrack_shared::se3;
use sonotrack_shared::Nanos;

use crate::solve::levenberg_marquardt;
use crate::views::BoardView;
use crate::CalibError;

/// One camera held still: its board view, the board's pose in it, and the run's time span.
#[derive(Clone, Debug)]
pub struct StillPose {
    pub start: Nanos,
    pub end: Nanos,
    pub view: BoardView,
    pub t_cam_board: Isometry3<f64>,
}

/// The tracker's mean pose over the middle 60 % of `[start, end]` (the still part, whatever the
/// residual clock offset), and how many samples it averages; `None` below 4 samples.
pub fn tracker_between(tracker: &[(Nanos, Isometry3<f64>)], start: Nanos, end: Nanos) -> Option<(Isometry3<f64>, usize)> {
    let margin = (end - start) / 5;
    let (a, b) = (start + margin, end - margin);
    let lo = tracker.partition_point(|s| s.0 < a);
    let hi = tracker.partition_point(|s| s.0 <= b);
    let inside: Vec<Isometry3<f64>> = tracker[lo..hi].iter().map(|s| s.1).collect();
    (inside.len() >= 4).then(|| (se3::mean_pose(&inside), inside.len()))
}

/// Whether consecutive poses only ever turned about one axis (within about 17 degrees), which
/// leaves the translation along that axis unobservable in hand-eye and plane calibrations.
pub fn turned_about_one_axis<'a>(poses: impl Iterator<Item = &'a Isometry3<f64>>) -> bool {
    let poses: Vec<&Isometry3<f64>> = poses.collect();
    let axes: Vec<Vector3<f64>> = poses
        .windows(2)
        .map(|w| (w[0].inverse() * w[1]).rotation.scaled_axis())
        .filter(|a| a.norm() > 0.05)
        .map(|a| a.normalize())
        .collect();
    let spread = axes.iter().flat_map(|a| axes.iter().map(move |b| a.cross(b).norm())).fold(0.0, f64::max);
    spread < 0.3
}

/// Pixel residuals of one camera: RMS, median, 95th percentile and largest, px.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct ResidualStats {
    pub corners: usize,
    pub rms_px: f64,
    pub median_px: f64,
    pub p95_px: f64,
    pub max_px: f64,
    /// Every corner's residual, px (for the histogram).
    #[serde(skip)]
    pub all_px: Vec<f64>,
}

impl ResidualStats {
    fn of(mut r: Vec<f64>) -> Self {
        r.sort_by(f64::total_cmp);
        let n = r.len();
        if n == 0 {
            return ResidualStats::default();
        }
        let pick = |q: f64| sonotrack_shared::stats::quantile_of_sorted(&r, q);
        ResidualStats {
            corners: n,
            rms_px: (r.iter().map(|x| x * x).sum::<f64>() / n as f64).sqrt(),
            median_px: pick(0.5),
            p95_px: pick(0.95),
            max_px: r[n - 1],
            all_px: r,
        }
    }
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct HandEyeResult {
    #[serde(skip)]
    pub t_probe_cam: [Isometry3<f64>; 2],
    #[serde(skip)]
    pub t_tracker_board: Isometry3<f64>,
    /// OpenCV's per-camera solutions before the joint refinement.
    #[serde(skip)]
    pub closed_form: [Isometry3<f64>; 2],
    /// Still poses used per camera.
    pub poses_used: [usize; 2],
    pub residuals: [ResidualStats; 2],
    /// The closed form's corner residuals, for comparison.
    pub closed_form_residuals: [ResidualStats; 2],
}

fn to_cv(poses: impl Iterator<Item = Isometry3<f64>>) -> Result<(Vector<Mat>, Vector<Mat>), CalibError> {
    let (mut rs, mut ts) = (Vector::<Mat>::new(), Vector::<Mat>::new());
    for p in poses {
        let m = p.rotation.to_rotation_matrix().into_inner();
        let rows: Vec<[f64; 3]> = (0..3).map(|i| [m[(i, 0)], m[(i, 1)], m[(i, 2)]]).collect();
        rs.push(Mat::from_slice_2d(&rows)?);
        let t = p.translation.vector;
        ts.push(Mat::from_slice_2d(&[[t.x], [t.y], [t.z]])?);
    }
    Ok((rs, ts))
}

fn from_cv(r: &Mat, t: &Mat) -> Result<Isometry3<f64>, CalibError> {
    let m = Matrix3::from_fn(|i, j| *r.at_2d::<f64>(i as i32, j as i32).expect("3x3"));
    let rot = UnitQuaternion::from_matrix(&m);
    let tv = Vector3::new(*t.at::<f64>(0)?, *t.at::<f64>(1)?, *t.at::<f64>(2)?);
    Ok(Isometry3::from_parts(Translation3::from(tv), rot))
}

/// The closed form for one camera: `(T_probe_cam, T_tracker_board)`.
fn closed_form(pairs: &[(Isometry3<f64>, StillPose)]) -> Result<(Isometry3<f64>, Isometry3<f64>), CalibError> {
    let (r_w2c, t_w2c) = to_cv(pairs.iter().map(|p| p.1.t_cam_board))?;
    let (r_b2g, t_b2g) = to_cv(pairs.iter().map(|p| p.0.inverse()))?;
    let (mut r_b2w, mut t_b2w, mut r_g2c, mut t_g2c) = (Mat::default(), Mat::default(), Mat::default(), Mat::default());
    opencv::calib3d::calibrate_robot_world_hand_eye(
        &r_w2c,
        &t_w2c,
        &r_b2g,
        &t_b2g,
        &mut r_b2w,
        &mut t_b2w,
        &mut r_g2c,
        &mut t_g2c,
        opencv::calib3d::RobotWorldHandEyeCalibrationMethod::CALIB_ROBOT_WORLD_HAND_EYE_SHAH,
    )?;
    // base2world maps tracker points into the board frame; gripper2cam probe points into the camera.
    Ok((from_cv(&r_g2c, &t_g2c)?.inverse(), from_cv(&r_b2w, &t_b2w)?.inverse()))
}

/// Corner residuals (px, x then y) of one still pose through `X` and `Z`.
fn residuals_into(out: &mut Vec<f64>, cam: &PinholeCamera, a: &Isometry3<f64>, x: &Isometry3<f64>, z: &Isometry3<f64>, v: &BoardView) {
    let t_cam_board = x.inverse() * a.inverse() * z;
    for (p, o) in v.board_points.iter().zip(&v.image_points) {
        match cam.project(&(t_cam_board * p)) {
            Some((u, w)) => out.extend([u - o[0], w - o[1]]),
            None => out.extend([1e3, 1e3]),
        }
    }
}

fn stats(cam: &PinholeCamera, pairs: &[(Isometry3<f64>, StillPose)], x: &Isometry3<f64>, z: &Isometry3<f64>) -> ResidualStats {
    let mut r = Vec::new();
    for (a, s) in pairs {
        residuals_into(&mut r, cam, a, x, z, &s.view);
    }
    ResidualStats::of(r.chunks(2).map(|c| c[0].hypot(c[1])).collect())
}

/// Drops the tags with a corner further off the fit than 4 median corner residuals (at least
/// 0.5 px): half-hidden or badly detected tags would pull the refinement.
fn prune(cam: &PinholeCamera, pairs: &mut [(Isometry3<f64>, StillPose)], x: &Isometry3<f64>, z: &Isometry3<f64>) -> usize {
    let limit = (4.0 * stats(cam, pairs, x, z).median_px).max(0.5);
    let mut dropped = 0;
    for (a, s) in pairs.iter_mut() {
        let mut r = Vec::new();
        residuals_into(&mut r, cam, a, x, z, &s.view);
        let v = &s.view;
        let keep: Vec<usize> =
            (0..v.tag_ids.len()).filter(|&t| (0..4).all(|c| r[8 * t + 2 * c].hypot(r[8 * t + 2 * c + 1]) <= limit)).collect();
        dropped += v.tag_ids.len() - keep.len();
        s.view = v.keep_tags(&keep);
    }
    dropped
}

/// Solves both cameras' `T_probe_cam` and the tracker's `T_tracker_board` from the still poses
/// of each camera and the tracker's samples. At least `min_poses` still poses per camera with
/// tracker samples are needed.
pub fn solve_hand_eye(
    cameras: [&PinholeCamera; 2],
    still: [&[StillPose]; 2],
    tracker: &[(Nanos, Isometry3<f64>)],
    min_poses: usize,
) -> Result<HandEyeResult, CalibError> {
    let names = ["left", "right"];
    let mut pairs: [Vec<(Isometry3<f64>, StillPose)>; 2] = [Vec::new(), Vec::new()];
    for c in 0..2 {
        for s in still[c] {
            if let Some((a, _)) = tracker_between(tracker, s.start, s.end) {
                pairs[c].push((a, s.clone()));
            }
        }
        if pairs[c].len() < min_poses {
            return Err(CalibError::TooFewViews { camera: names[c].into(), found: pairs[c].len(), needed: min_poses });
        }
        if turned_about_one_axis(pairs[c].iter().map(|p| &p.0)) {
            return Err(CalibError::ViewsAlike {
                camera: names[c].into(),
                what: "the probe turned about a single axis between the still poses".into(),
            });
        }
    }
    let (x0l, z0l) = closed_form(&pairs[0])?;
    let (x0r, z0r) = closed_form(&pairs[1])?;
    let closed = [x0l, x0r];
    let z0 = se3::mean_pose(&[z0l, z0r]);
    let closed_stats = [stats(cameras[0], &pairs[0], &x0l, &z0l), stats(cameras[1], &pairs[1], &x0r, &z0r)];

    let unpack = |p: &DVector<f64>| {
        let v = |k: usize| Vector6::from_iterator(p.rows(6 * k, 6).iter().copied());
        (x0l * se3::exp(&v(0)), x0r * se3::exp(&v(1)), se3::exp(&v(2)) * z0)
    };
    let refine = |pairs: &[Vec<(Isometry3<f64>, StillPose)>; 2], start: DVector<f64>| {
        let residual = |p: &DVector<f64>| {
            let (xl, xr, z) = unpack(p);
            let mut r = Vec::new();
            for (c, x) in [(0, xl), (1, xr)] {
                for (a, s) in &pairs[c] {
                    residuals_into(&mut r, cameras[c], a, &x, &z, &s.view);
                }
            }
            DVector::from_vec(r)
        };
        levenberg_marquardt(start, residual, 30).0
    };
    let p = refine(&pairs, DVector::zeros(18));
    let (xl, xr, z) = unpack(&p);
    let dropped = prune(cameras[0], &mut pairs[0], &xl, &z) + prune(cameras[1], &mut pairs[1], &xr, &z);
    tracing::info!(dropped, "tags off the hand-eye fit dropped");
    let p = refine(&pairs, p);
    let (xl, xr, z) = unpack(&p);
    Ok(HandEyeResult {
        t_probe_cam: [xl, xr],
        t_tracker_board: z,
        closed_form: closed,
        poses_used: [pairs[0].len(), pairs[1].len()],
        residuals: [stats(cameras[0], &pairs[0], &xl, &z), stats(cameras[1], &pairs[1], &xr, &z)],
        closed_form_residuals: closed_stats,
    })
}

/// `T_cam_left_cam_right` from the two cameras' board poses at shared still poses.
#[derive(Clone, Debug, serde::Serialize)]
pub struct CameraToCamera {
    #[serde(skip)]
    pub t_left_right: Isometry3<f64>,
    pub pairs: usize,
    /// RMS spread of the per-pose estimates about the mean: degrees, mm.
    pub spread_deg: f64,
    pub spread_mm: f64,
    /// Difference from what the hand-eye results give (`X_left^-1 X_right`): degrees, mm.
    pub vs_hand_eye_deg: Option<f64>,
    pub vs_hand_eye_mm: Option<f64>,
}

pub fn camera_to_camera(left: &[StillPose], right: &[StillPose], hand_eye: Option<&HandEyeResult>) -> Result<CameraToCamera, CalibError> {
    let mut estimates = Vec::new();
    for l in left {
        // The same still pose: the two runs overlap in time.
        if let Some(r) = right.iter().find(|r| r.start < l.end && l.start < r.end) {
            estimates.push(l.t_cam_board * r.t_cam_board.inverse());
        }
    }
    if estimates.len() < 3 {
        return Err(CalibError::TooFewViews { camera: "left and right together".into(), found: estimates.len(), needed: 3 });
    }
    let mean = se3::mean_pose(&estimates);
    let n = estimates.len() as f64;
    let spread_deg = (estimates.iter().map(|e| e.rotation.angle_to(&mean.rotation).to_degrees().powi(2)).sum::<f64>() / n).sqrt();
    let spread_mm = (estimates.iter().map(|e| (e.translation.vector - mean.translation.vector).norm_squared()).sum::<f64>() / n).sqrt();
    let implied = hand_eye.map(|h| h.t_probe_cam[0].inverse() * h.t_probe_cam[1]);
    Ok(CameraToCamera {
        t_left_right: mean,
        pairs: estimates.len(),
        spread_deg,
        spread_mm,
        vs_hand_eye_deg: implied.map(|i| i.rotation.angle_to(&mean.rotation).to_degrees()),
        vs_hand_eye_mm: implied.map(|i| (i.translation.vector - mean.translation.vector).norm()),
    })
}

/// Rotation (degrees) and translation (mm) between two transforms.
pub fn pose_error(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    (a.rotation.angle_to(&b.rotation).to_degrees(), (a.translation.vector - b.translation.vector).norm())
}
