//! One camera's view of the board: `T_board_cam` from the detected tag corners.
//!
//! Corners are undistorted to normalised coordinates; a homography from the board plane gives the
//! initial pose (with dozens of tags spread over the view the plane's two-fold ambiguity does not
//! arise, so no IPPE-style choice is needed); Levenberg-Marquardt then minimises the pixel
//! reprojection error of all corners through the distortion model, Huber-weighted, and corners
//! still far off the board's geometry are dropped with their whole tag before a final fit.
//! The covariance comes from the same Jacobian: `sigma^2 (J^T W J)^-1`, over the right
//! perturbation `T_board_cam * exp(delta)` (translation in mm along the camera's axes, then
//! rotation in rad).

use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, Matrix6, Point3, Rotation3, Translation3, UnitQuaternion, Vector6};
use sonotrack_shared::board::Board;
use sonotrack_shared::camera::PinholeCamera;
use sonotrack_shared::se3;

use crate::detect::TagDetection;

/// Tuning of the solver.
#[derive(Clone, Copy, Debug)]
pub struct ViewPoseOptions {
    /// Residuals beyond this many pixels are down-weighted (Huber).
    pub huber_px: f64,
    /// A tag with a corner further off after the first fit than 4 median corner residuals is
    /// dropped, but never for less than `reject_floor_px`, always beyond `reject_px`.
    pub reject_px: f64,
    pub reject_floor_px: f64,
    /// Fewer tags than this and the view gives no pose.
    pub min_tags: usize,
}

impl Default for ViewPoseOptions {
    fn default() -> Self {
        ViewPoseOptions { huber_px: 1.0, reject_px: 3.0, reject_floor_px: 1.0, min_tags: 3 }
    }
}

/// The board pose seen by one camera.
#[derive(Clone, Debug)]
pub struct ViewPose {
    pub t_board_cam: Isometry3<f64>,
    pub tags_used: usize,
    pub tags_rejected: usize,
    /// The tags the pose rests on (the rest were rejected).
    pub tag_ids: Vec<u32>,
    pub reprojection_rms_px: f64,
    /// Over `[translation mm (camera axes); rotation rad]` of the right perturbation.
    pub covariance: Matrix6<f64>,
}

/// Why a view gives no pose.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ViewPoseError {
    #[error("{found} board tags seen, at least {needed} needed")]
    TooFewTags { found: usize, needed: usize },
    #[error("the corners do not fit a view of the board (homography degenerate)")]
    Degenerate,
}

fn project(cam: &PinholeCamera, t_cam_board: &Isometry3<f64>, p: &Point3<f64>) -> Option<(f64, f64)> {
    cam.project(&(t_cam_board * p))
}

/// Homography (board x, y -> normalised image) by the normalised DLT, decomposed into a pose.
fn initial_pose(board_pts: &[Point3<f64>], norm: &[(f64, f64)]) -> Option<Isometry3<f64>> {
    let n = board_pts.len();
    // Condition the board coordinates (hundreds of mm) against normalised image ones (~1).
    let (mx, my) = (board_pts.iter().map(|p| p.x).sum::<f64>() / n as f64, board_pts.iter().map(|p| p.y).sum::<f64>() / n as f64);
    let s = board_pts.iter().map(|p| ((p.x - mx).powi(2) + (p.y - my).powi(2)).sqrt()).sum::<f64>() / n as f64;
    if s <= 0.0 {
        return None;
    }
    let mut a = DMatrix::<f64>::zeros(2 * n, 9);
    for (i, (p, &(u, v))) in board_pts.iter().zip(norm).enumerate() {
        let (x, y) = ((p.x - mx) / s, (p.y - my) / s);
        a.row_mut(2 * i).copy_from_slice(&[-x, -y, -1.0, 0.0, 0.0, 0.0, u * x, u * y, u]);
        a.row_mut(2 * i + 1).copy_from_slice(&[0.0, 0.0, 0.0, -x, -y, -1.0, v * x, v * y, v]);
    }
    let svd = (a.transpose() * &a).symmetric_eigen();
    let k = svd.eigenvalues.imin();
    let h = svd.eigenvectors.column(k);
    let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    // Undo the conditioning: H = Hn * T, T = [[1/s, 0, -mx/s], [0, 1/s, -my/s], [0, 0, 1]].
    let t = Matrix3::new(1.0 / s, 0.0, -mx / s, 0.0, 1.0 / s, -my / s, 0.0, 0.0, 1.0);
    let hm = hn * t;
    let (c1, c2, c3) = (hm.column(0).into_owned(), hm.column(1).into_owned(), hm.column(2).into_owned());
    let mut scale = 2.0 / (c1.norm() + c2.norm());
    // The observed corners must be in front of the camera (the board's origin need not be).
    let depth: f64 = board_pts.iter().map(|p| (hm.row(2) * nalgebra::Vector3::new(p.x, p.y, 1.0))[0]).sum();
    if depth * scale < 0.0 {
        scale = -scale;
    }
    let (r1, r2, tr) = (c1 * scale, c2 * scale, c3 * scale);
    let r = Matrix3::from_columns(&[r1, r2, r1.cross(&r2)]);
    let svd = r.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let mut rot = u * vt;
    if rot.determinant() < 0.0 {
        rot = -rot;
    }
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rot));
    Some(Isometry3::from_parts(Translation3::from(tr), q))
}

struct Fit {
    t_board_cam: Isometry3<f64>,
    residuals: Vec<f64>,
    jtwj: Matrix6<f64>,
    weighted_sq: f64,
}

/// Levenberg-Marquardt with Huber weights (IRLS) on the right perturbation of `T_board_cam`.
fn refine(cam: &PinholeCamera, pts: &[Point3<f64>], obs: &[(f64, f64)], start: Isometry3<f64>, huber: f64) -> Fit {
    let n = pts.len();
    let eval = |t_board_cam: &Isometry3<f64>| -> Vec<f64> {
        let t_cam_board = t_board_cam.inverse();
        let mut r = Vec::with_capacity(2 * n);
        for (p, o) in pts.iter().zip(obs) {
            match project(cam, &t_cam_board, p) {
                Some((u, v)) => {
                    r.push(u - o.0);
                    r.push(v - o.1);
                }
                None => {
                    r.push(1e3);
                    r.push(1e3);
                }
            }
        }
        r
    };
    let weights = |r: &[f64]| -> Vec<f64> {
        r.chunks(2)
            .flat_map(|c| {
                let e = (c[0] * c[0] + c[1] * c[1]).sqrt();
                let w = if e <= huber { 1.0 } else { huber / e };
                [w, w]
            })
            .collect()
    };
    let mut t = start;
    let mut r = eval(&t);
    let mut lambda = 1e-3;
    let cost = |r: &[f64], w: &[f64]| r.iter().zip(w).map(|(a, b)| a * a * b).sum::<f64>();
    let mut jtwj = Matrix6::zeros();
    for _ in 0..30 {
        let w = weights(&r);
        let mut j = DMatrix::<f64>::zeros(2 * n, 6);
        for k in 0..6 {
            let mut d = Vector6::zeros();
            d[k] = 1e-6;
            let rk = eval(&(t * se3::exp(&d)));
            for i in 0..2 * n {
                j[(i, k)] = (rk[i] - r[i]) / 1e-6;
            }
        }
        let wj = DMatrix::from_fn(2 * n, 6, |i, k| j[(i, k)] * w[i]);
        let a: Matrix6<f64> = (j.transpose() * &wj).fixed_view::<6, 6>(0, 0).into_owned();
        let g: Vector6<f64> = (wj.transpose() * DVector::from_vec(r.clone())).fixed_view::<6, 1>(0, 0).into_owned();
        jtwj = a;
        let before = cost(&r, &w);
        let mut improved = false;
        for _ in 0..10 {
            let damped = a + Matrix6::from_diagonal(&a.diagonal()) * lambda;
            let Some(step) = damped.cholesky().map(|c| c.solve(&(-g))) else {
                lambda *= 10.0;
                continue;
            };
            let cand = t * se3::exp(&step);
            let rc = eval(&cand);
            if cost(&rc, &w) < before {
                t = cand;
                r = rc;
                lambda = (lambda * 0.3).max(1e-9);
                improved = true;
                if step.norm() < 1e-10 {
                    break;
                }
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    let w = weights(&r);
    Fit { t_board_cam: t, weighted_sq: cost(&r, &w), residuals: r, jtwj }
}

/// One tag seen: its id, its corners on the board, where they were found in the image.
type TagObservation = (u32, [Point3<f64>; 4], [(f64, f64); 4]);

/// Solves `T_board_cam` from one view's detections.
pub fn solve_view(
    detections: &[TagDetection],
    board: &Board,
    cam: &PinholeCamera,
    opts: &ViewPoseOptions,
) -> Result<ViewPose, ViewPoseError> {
    let mut tags: Vec<TagObservation> = Vec::new();
    for d in detections {
        if let Some(c3) = board.tag_corners(d.id) {
            if tags.iter().all(|t| t.0 != d.id) {
                tags.push((d.id, c3, d.corners.map(|p| (p[0], p[1]))));
            }
        }
    }
    if tags.len() < opts.min_tags {
        return Err(ViewPoseError::TooFewTags { found: tags.len(), needed: opts.min_tags });
    }
    let flatten = |tags: &[TagObservation]| -> (Vec<Point3<f64>>, Vec<(f64, f64)>) {
        (tags.iter().flat_map(|t| t.1).collect(), tags.iter().flat_map(|t| t.2).collect())
    };
    let (pts, obs) = flatten(&tags);
    let norm: Vec<(f64, f64)> = obs.iter().map(|&(u, v)| cam.undistort(u, v)).collect();
    let start = initial_pose(&pts, &norm).ok_or(ViewPoseError::Degenerate)?.inverse();
    let first = refine(cam, &pts, &obs, start, opts.huber_px);
    // Drop whole tags with a corner far off the fitted board (a misread or a half-hidden tag),
    // "far" relative to how well the detector's corners fit in general.
    let before = tags.len();
    let mut corner_res: Vec<f64> = first.residuals.chunks(2).map(|r| r[0].hypot(r[1])).collect();
    let reject = (4.0 * sonotrack_shared::stats::median_in_place(&mut corner_res)).clamp(opts.reject_floor_px, opts.reject_px);
    let kept: Vec<_> = tags
        .iter()
        .enumerate()
        .filter(|(i, _)| (0..4).all(|k| first.residuals[8 * i + 2 * k].hypot(first.residuals[8 * i + 2 * k + 1]) <= reject))
        .map(|(_, t)| *t)
        .collect();
    if kept.len() < opts.min_tags {
        return Err(ViewPoseError::TooFewTags { found: kept.len(), needed: opts.min_tags });
    }
    let (pts, obs) = flatten(&kept);
    let fit = if kept.len() == before { first } else { refine(cam, &pts, &obs, first.t_board_cam, opts.huber_px) };
    let dof = (fit.residuals.len() as f64 - 6.0).max(1.0);
    let sigma2 = fit.weighted_sq / dof;
    let covariance = fit.jtwj.try_inverse().map(|m| m * sigma2).unwrap_or_else(|| Matrix6::from_element(f64::INFINITY));
    let rms = (fit.residuals.iter().map(|r| r * r).sum::<f64>() / (fit.residuals.len() as f64 / 2.0)).sqrt();
    Ok(ViewPose {
        t_board_cam: fit.t_board_cam,
        tags_used: kept.len(),
        tags_rejected: before - kept.len(),
        tag_ids: kept.iter().map(|t| t.0).collect(),
        reprojection_rms_px: rms,
        covariance,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use sonotrack_shared::se3::{from_report_vector, rotation_angle};

    fn cam() -> PinholeCamera {
        PinholeCamera {
            width: 640,
            height: 480,
            fx: 441.7,
            fy: 440.9,
            cx: 322.4,
            cy: 238.1,
            d: [-0.3, 0.1, 0.0006, -0.0004, -0.01],
            rational: None,
        }
    }

    /// Projects the board's tags through a known pose (synthetic detections).
    fn synthetic(t_board_cam: &Isometry3<f64>, noise: f64) -> Vec<TagDetection> {
        let board = Board::default();
        let c = cam();
        let t_cam_board = t_board_cam.inverse();
        let mut out = Vec::new();
        let mut k = 0u32;
        for id in 0..board.tag_count() {
            let corners = board.tag_corners(id).unwrap();
            let px: Vec<_> = corners.iter().filter_map(|p| project(&c, &t_cam_board, p)).collect();
            if px.len() == 4 && px.iter().all(|&(u, v)| u > 5.0 && v > 5.0 && u < 634.0 && v < 474.0) {
                let mut det = [[0.0; 2]; 4];
                for (j, (u, v)) in px.iter().enumerate() {
                    k = k.wrapping_mul(1103515245).wrapping_add(12345);
                    let n1 = ((k >> 8) as f64 / (1u32 << 24) as f64 - 0.5) * noise;
                    k = k.wrapping_mul(1103515245).wrapping_add(12345);
                    let n2 = ((k >> 8) as f64 / (1u32 << 24) as f64 - 0.5) * noise;
                    det[j] = [u + n1, v + n2];
                }
                out.push(TagDetection { id, corners: det, decision_margin: None });
            }
        }
        out
    }

    #[test]
    fn recovers_a_known_pose_and_drops_a_misplaced_tag() {
        let truth = from_report_vector(&[300.0, 420.0, -230.0, 8.0, 12.0, 95.0]);
        let mut dets = synthetic(&truth, 0.2);
        assert!(dets.len() > 20, "{}", dets.len());
        // One tag reported 15 px off (a misread) must not pull the pose.
        for p in &mut dets[3].corners {
            p[0] += 15.0;
        }
        let v = solve_view(&dets, &Board::default(), &cam(), &ViewPoseOptions::default()).unwrap();
        assert_eq!(v.tags_rejected, 1);
        let dt = (v.t_board_cam.translation.vector - truth.translation.vector).norm();
        let dr = rotation_angle(&v.t_board_cam.rotation, &truth.rotation).to_degrees();
        assert!(dt < 0.3 && dr < 0.05, "dt {dt} mm, dr {dr} deg");
        assert!(v.reprojection_rms_px < 0.2, "{}", v.reprojection_rms_px);
        // The covariance is consistent with the noise: sub-millimetre, positive definite.
        assert!(v.covariance.trace() > 0.0 && v.covariance.fixed_view::<3, 3>(0, 0).trace().sqrt() < 1.0);
    }

    #[test]
    fn the_board_origin_may_lie_behind_the_camera() {
        // Near the far corner, looking away from tag 0: the homography's sign must come from the
        // observed corners, not from the origin.
        let truth = Isometry3::face_towards(&Point3::new(40.0, 40.0, -90.0), &Point3::new(330.0, 330.0, 0.0), &nalgebra::Vector3::z());
        assert!((truth.inverse() * Point3::origin()).z < 0.0);
        let dets = synthetic(&truth, 0.1);
        assert!(dets.len() > 10);
        let v = solve_view(&dets, &Board::default(), &cam(), &ViewPoseOptions::default()).unwrap();
        assert!((v.t_board_cam.translation.vector - truth.translation.vector).norm() < 0.5, "{v:?}");
    }

    #[test]
    fn too_few_tags_is_an_error() {
        let truth = from_report_vector(&[300.0, 420.0, -230.0, 8.0, 12.0, 95.0]);
        let dets = synthetic(&truth, 0.0);
        let e = solve_view(&dets[..1], &Board::default(), &cam(), &ViewPoseOptions::default()).unwrap_err();
        assert_eq!(e, ViewPoseError::TooFewTags { found: 1, needed: 3 });
        let unknown = vec![TagDetection { id: 400, corners: [[0.0; 2]; 4], decision_margin: None }];
        assert!(solve_view(&unknown, &Board::default(), &cam(), &ViewPoseOptions::default()).is_err());
    }
}
