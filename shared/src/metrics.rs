//! Trajectory metrics exactly as the paper's appendix defines them.
//!
//! Both sequences are first aligned to their own first frames (`A_i = T_0^-1 T_i`). Then:
//! per-component MAE of the report 6-vectors (x y z mm, roll pitch yaw deg, angle differences
//! wrapped to +-180), and on the positions `p_i = trans(A_i)`: `e_i = |p^_i - p_i|`, the reference
//! path length `l_i`, FDR = e_{N-1}/l_{N-1}, ADR = mean of e_i/l_i over frames with `l_i > tau`
//! (both in %), MD = max e_i, AD = mean e_i and the Hausdorff distance between the two point sets.

use crate::se3::{to_report_vector, Pose};

/// The paper's default path-length threshold for ADR, mm.
pub const DEFAULT_TAU_MM: f64 = 10.0;

/// Metrics of an estimated trajectory against a reference.
#[derive(Clone, Debug, PartialEq)]
pub struct TrajectoryMetrics {
    /// Mean absolute error of x, y, z (mm), roll, pitch, yaw (deg).
    pub mae: [f64; 6],
    /// Final drift rate, % (NaN when the reference never moves).
    pub fdr_percent: f64,
    /// Average drift rate over frames whose path length exceeds tau, % (NaN when none does).
    pub adr_percent: f64,
    pub md_mm: f64,
    pub ad_mm: f64,
    pub hd_traj_mm: f64,
    pub frames: usize,
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum MetricsError {
    #[error("trajectory metrics need sequences of the same length: reference has {reference} poses, estimate {estimate}")]
    LengthMismatch { reference: usize, estimate: usize },
    #[error("trajectory metrics need at least one pose")]
    Empty,
}

/// Pairs every reference pose with the estimate at the same instant: the estimate is
/// interpolated on SE(3) between the two samples that bracket the reference stamp, never
/// extrapolated, and a reference sample whose bracketing estimates are more than `max_gap_ns`
/// apart is skipped. Both inputs must be sorted by time. Returns the pairs and how many
/// reference samples found no estimate.
pub fn pair_by_time(
    reference: &[(crate::Nanos, Pose)],
    estimate: &[(crate::Nanos, Pose)],
    max_gap_ns: crate::Nanos,
) -> (Vec<(Pose, Pose)>, usize) {
    let mut out = Vec::with_capacity(reference.len());
    let mut unmatched = 0;
    let mut j = 0;
    for (t, r) in reference {
        while j + 1 < estimate.len() && estimate[j + 1].0 <= *t {
            j += 1;
        }
        let pair = match (estimate.get(j), estimate.get(j + 1)) {
            (Some((ta, a)), _) if ta == t => Some(*a),
            (Some((ta, a)), Some((tb, b))) if ta <= t && t <= tb && tb - ta <= max_gap_ns => {
                Some(crate::se3::interpolate(a, *ta, b, *tb, *t))
            }
            _ => None,
        };
        match pair {
            Some(e) => out.push((*r, e)),
            None => unmatched += 1,
        }
    }
    (out, unmatched)
}

/// Aligns a sequence to its first frame: `T_0^-1 T_i`.
pub fn align_to_first(poses: &[Pose]) -> Vec<Pose> {
    match poses.first() {
        None => Vec::new(),
        Some(first) => {
            let inv = first.inverse();
            poses.iter().map(|t| inv * t).collect()
        }
    }
}

fn wrap_degrees(d: f64) -> f64 {
    let w = (d + 180.0).rem_euclid(360.0) - 180.0;
    if w == -180.0 {
        180.0
    } else {
        w
    }
}

/// All the paper's trajectory metrics of `estimate` against `reference` (frame i with frame i).
pub fn trajectory_metrics(reference: &[Pose], estimate: &[Pose], tau_mm: f64) -> Result<TrajectoryMetrics, MetricsError> {
    if reference.len() != estimate.len() {
        return Err(MetricsError::LengthMismatch { reference: reference.len(), estimate: estimate.len() });
    }
    if reference.is_empty() {
        return Err(MetricsError::Empty);
    }
    let n = reference.len();
    let r = align_to_first(reference);
    let e = align_to_first(estimate);

    let mut mae = [0.0; 6];
    for (a, b) in r.iter().zip(&e) {
        let va = to_report_vector(a);
        let vb = to_report_vector(b);
        for k in 0..6 {
            let d = vb[k] - va[k];
            mae[k] += if k < 3 { d.abs() } else { wrap_degrees(d).abs() };
        }
    }
    for m in &mut mae {
        *m /= n as f64;
    }
    let p: Vec<_> = r.iter().map(|t| t.translation.vector).collect();
    let q: Vec<_> = e.iter().map(|t| t.translation.vector).collect();
    Ok(position_metrics(mae, &p, &q, tau_mm))
}

/// The position metrics (drift rates, MD, AD, HD_traj) of aligned positions `q` against `p`
/// (frame i with frame i, at least one), with the MAE already averaged: the part of
/// [`trajectory_metrics`] a streaming caller that gathered the aligned positions shares.
pub fn position_metrics(mae: [f64; 6], p: &[nalgebra::Vector3<f64>], q: &[nalgebra::Vector3<f64>], tau_mm: f64) -> TrajectoryMetrics {
    let n = p.len();
    let err: Vec<f64> = p.iter().zip(q).map(|(a, b)| (b - a).norm()).collect();
    let mut path = vec![0.0; n];
    for i in 1..n {
        path[i] = path[i - 1] + (p[i] - p[i - 1]).norm();
    }
    let fdr = if path[n - 1] > 0.0 { err[n - 1] / path[n - 1] * 100.0 } else { f64::NAN };
    let rates: Vec<f64> = (0..n).filter(|&i| path[i] > tau_mm).map(|i| err[i] / path[i] * 100.0).collect();
    let adr = if rates.is_empty() { f64::NAN } else { rates.iter().sum::<f64>() / rates.len() as f64 };
    let md = err.iter().cloned().fold(0.0, f64::max);
    let ad = err.iter().sum::<f64>() / n as f64;
    let directed = |from: &[nalgebra::Vector3<f64>], to: &[nalgebra::Vector3<f64>]| {
        from.iter().map(|a| to.iter().map(|b| (a - b).norm_squared()).fold(f64::INFINITY, f64::min)).fold(0.0, f64::max).sqrt()
    };
    let hd = directed(p, q).max(directed(q, p));
    TrajectoryMetrics { mae, fdr_percent: fdr, adr_percent: adr, md_mm: md, ad_mm: ad, hd_traj_mm: hd, frames: n }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::se3::from_report_vector;
    use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

    fn line(n: usize, step: f64) -> Vec<Pose> {
        (0..n).map(|i| from_report_vector(&[i as f64 * step, 0.0, 0.0, 0.0, 0.0, 0.0])).collect()
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }

    #[test]
    fn identical_sequences_have_no_error() {
        let r = line(20, 2.0);
        let m = trajectory_metrics(&r, &r, DEFAULT_TAU_MM).unwrap();
        assert_eq!(m.mae, [0.0; 6]);
        assert_eq!((m.fdr_percent, m.adr_percent, m.md_mm, m.ad_mm, m.hd_traj_mm), (0.0, 0.0, 0.0, 0.0, 0.0));
    }

    #[test]
    fn a_constant_offset_is_removed_by_alignment_and_a_late_one_is_not() {
        let r = line(5, 10.0);
        let shifted: Vec<Pose> = r.iter().map(|t| Translation3::new(3.0, 4.0, 0.0) * t).collect();
        let m = trajectory_metrics(&r, &shifted, DEFAULT_TAU_MM).unwrap();
        assert!(m.ad_mm < 1e-12 && m.md_mm < 1e-12);

        // Offset (3, 4, 0) from frame 2 on: e = 0, 0, 5, 5, 5; l = 0, 10, 20, 30, 40.
        let late: Vec<Pose> = r.iter().enumerate().map(|(i, t)| if i >= 2 { Translation3::new(3.0, 4.0, 0.0) * t } else { *t }).collect();
        let m = trajectory_metrics(&r, &late, DEFAULT_TAU_MM).unwrap();
        assert!(close(m.mae[0], 9.0 / 5.0) && close(m.mae[1], 12.0 / 5.0) && m.mae[2] == 0.0);
        assert!(close(m.md_mm, 5.0) && close(m.ad_mm, 3.0));
        assert!(close(m.fdr_percent, 5.0 / 40.0 * 100.0));
        // tau = 10 excludes l = 0 and l = 10: frames 2, 3, 4.
        assert!(close(m.adr_percent, (25.0 + 5.0 / 30.0 * 100.0 + 12.5) / 3.0));
        // Estimate points (0,0),(10,0),(23,4),(33,4),(43,4) against (0..40 step 10, 0):
        // farthest estimate point from the reference is (43,4): to (40,0) is 5.
        assert!(close(m.hd_traj_mm, 5.0));
    }

    #[test]
    fn a_constant_drift() {
        // Reference moves 2 mm/frame along x; estimate drifts 0.1 mm/frame along y.
        let n = 11;
        let r = line(n, 2.0);
        let e: Vec<Pose> = (0..n).map(|i| from_report_vector(&[i as f64 * 2.0, i as f64 * 0.1, 0.0, 0.0, 0.0, 0.0])).collect();
        let m = trajectory_metrics(&r, &e, DEFAULT_TAU_MM).unwrap();
        assert!(close(m.md_mm, 1.0));
        assert!(close(m.ad_mm, 0.1 * 5.0)); // mean of 0..10 times 0.1
        assert!(close(m.fdr_percent, 5.0)); // 1.0 / 20.0
        assert!(close(m.adr_percent, 5.0)); // e_i / l_i = 0.1 i / 2 i for every i with l_i > 10
        assert!(close(m.mae[1], 0.5) && m.mae[0] < 1e-12);
        // Hausdorff: the farthest estimate point (20, 1) is 1 mm from (20, 0); the farthest
        // reference point from the estimate is (20, 0), also at 1 mm (neighbours are further).
        assert!(close(m.hd_traj_mm, 1.0));
        // tau is configurable: with tau = 15 only frames 8, 9, 10 count; still 5 %.
        let m = trajectory_metrics(&r, &e, 15.0).unwrap();
        assert!(close(m.adr_percent, 5.0));
    }

    #[test]
    fn a_rotation_about_the_image_centre() {
        // The image centre follows the same path, only the orientation differs from frame 1 on:
        // positions agree, the rotation shows up in the angle MAE alone.
        let n = 4;
        let r = line(n, 5.0);
        let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 10f64.to_radians());
        let e: Vec<Pose> =
            r.iter().enumerate().map(|(i, t)| if i == 0 { *t } else { t * Isometry3::from_parts(Translation3::identity(), rot) }).collect();
        let m = trajectory_metrics(&r, &e, DEFAULT_TAU_MM).unwrap();
        assert!(m.md_mm < 1e-12 && m.hd_traj_mm < 1e-12);
        assert!(close(m.mae[5], 10.0 * 3.0 / 4.0), "{:?}", m.mae);
        assert!(m.mae[3] < 1e-9 && m.mae[4] < 1e-9);

        // The same rotation already on frame 0 turns the whole aligned path by -10 deg about
        // frame 0: e_i = 2 l_i sin(5 deg), and the aligned rotations agree.
        let e: Vec<Pose> = r.iter().map(|t| t * Isometry3::from_parts(Translation3::identity(), rot)).collect();
        let m = trajectory_metrics(&r, &e, DEFAULT_TAU_MM).unwrap();
        let chord = 2.0 * (5f64.to_radians()).sin();
        assert!(close(m.md_mm, 15.0 * chord));
        assert!(close(m.ad_mm, (0.0 + 5.0 + 10.0 + 15.0) * chord / 4.0));
        assert!(close(m.fdr_percent, chord * 100.0));
        assert!(m.mae[5] < 1e-9);
    }

    #[test]
    fn angle_errors_wrap() {
        let r = vec![from_report_vector(&[0.0; 6]), from_report_vector(&[0.0, 0.0, 0.0, 0.0, 0.0, 179.0])];
        let e = vec![from_report_vector(&[0.0; 6]), from_report_vector(&[0.0, 0.0, 0.0, 0.0, 0.0, -179.0])];
        let m = trajectory_metrics(&r, &e, DEFAULT_TAU_MM).unwrap();
        assert!(close(m.mae[5], 1.0), "{:?}", m.mae);
    }

    #[test]
    fn pairing_interpolates_and_never_extrapolates() {
        let est: Vec<(i64, Pose)> = (0..5).map(|i| (i * 100, from_report_vector(&[i as f64 * 10.0, 0.0, 0.0, 0.0, 0.0, 0.0]))).collect();
        let reference: Vec<(i64, Pose)> = [-50, 0, 150, 400, 450].iter().map(|&t| (t, Pose::identity())).collect();
        let (pairs, unmatched) = pair_by_time(&reference, &est, 1000);
        assert_eq!(unmatched, 2); // before the first and after the last estimate
        assert_eq!(pairs.len(), 3);
        assert!((pairs[1].1.translation.x - 15.0).abs() < 1e-12);
        assert!((pairs[2].1.translation.x - 40.0).abs() < 1e-12);
        // A gap wider than allowed is not bridged.
        let sparse = vec![est[0], est[4]];
        let (pairs, unmatched) = pair_by_time(&reference[2..3], &sparse, 100);
        assert!(pairs.is_empty() && unmatched == 1);
    }

    #[test]
    fn bad_input() {
        assert_eq!(
            trajectory_metrics(&line(3, 1.0), &line(2, 1.0), 10.0).unwrap_err(),
            MetricsError::LengthMismatch { reference: 3, estimate: 2 }
        );
        assert_eq!(trajectory_metrics(&[], &[], 10.0).unwrap_err(), MetricsError::Empty);
        let m = trajectory_metrics(&line(3, 0.0), &line(3, 0.0), 10.0).unwrap();
        assert!(m.fdr_percent.is_nan() && m.adr_percent.is_nan());
    }
}
