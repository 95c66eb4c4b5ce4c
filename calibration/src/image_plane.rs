//! Where the ultrasound image plane sits on the probe (`T_probe_image`) and its pixel spacing,
//! from a scan of a point target (a bead in water) imaged from many probe poses.
//!
//! The bead is found in each B-mode frame (brightest blob, intensity-weighted centroid); frames
//! where it stays put form a still pose, averaged with the tracker's `T_tracker_probe` over the
//! same span. Every still pose then says `A_i T_probe_image S (u_i, v_i, 0) = p` for the one
//! unknown bead position `p` (tracker frame) and `S = diag(sx, sy)`. Written with `a = sx r1`,
//! `b = sy r2` the equations are linear in `(a, b, t, p)`, which starts Levenberg-Marquardt on
//! the 3-D point error over a proper rotation, both spacings and `p`. The point reconstruction
//! error reported is the distance of each pose's reconstructed bead from their common position
//! (the figure PLUS's probe calibration reports).

use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3, Vector6};
use sonotrack_shared::se3;
use sonotrack_shared::Nanos;

use crate::solve::levenberg_marquardt;
use crate::CalibError;

/// The bead in one frame: its centroid (px, pixel centres at integers) and peak brightness.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TargetSighting {
    pub time: Nanos,
    pub u: f64,
    pub v: f64,
    pub peak: u8,
}

/// The brightest blob of a frame, if one is brighter than `min_peak`: the centroid of the
/// pixels above half the peak within 8 px of it, weighted by how far above half they are.
pub fn find_target(pixels: &[u8], width: usize, height: usize, min_peak: u8) -> Option<(f64, f64, u8)> {
    let (i, &peak) = pixels.iter().enumerate().max_by_key(|(_, &p)| p)?;
    if peak < min_peak {
        return None;
    }
    let (c0, r0) = ((i % width) as i64, (i / width) as i64);
    let half = peak as f64 / 2.0;
    let (mut sw, mut su, mut sv) = (0.0, 0.0, 0.0);
    for r in (r0 - 8).max(0)..=(r0 + 8).min(height as i64 - 1) {
        for c in (c0 - 8).max(0)..=(c0 + 8).min(width as i64 - 1) {
            let w = pixels[r as usize * width + c as usize] as f64 - half;
            if w > 0.0 {
                sw += w;
                su += w * c as f64;
                sv += w * r as f64;
            }
        }
    }
    (sw > 0.0).then(|| (su / sw, sv / sw, peak))
}

/// The bead held still in the image: mean position over a run of frames, and the run's span.
#[derive(Clone, Copy, Debug)]
pub struct StillTarget {
    pub start: Nanos,
    pub end: Nanos,
    pub u: f64,
    pub v: f64,
    pub frames: usize,
}

/// Runs of at least `min_frames` consecutive sightings less than `max_shift_px` apart and no
/// more than `max_gap_ns` apart in time.
pub fn still_targets(s: &[TargetSighting], max_shift_px: f64, min_frames: usize, max_gap_ns: Nanos) -> Vec<StillTarget> {
    let mut out = Vec::new();
    let mut first = 0;
    for i in 1..=s.len() {
        let continues =
            i < s.len() && s[i].time - s[i - 1].time <= max_gap_ns && (s[i].u - s[i - 1].u).hypot(s[i].v - s[i - 1].v) < max_shift_px;
        if !continues {
            let run = &s[first..i];
            if run.len() >= min_frames {
                let n = run.len() as f64;
                out.push(StillTarget {
                    start: run[0].time,
                    end: run[run.len() - 1].time,
                    u: run.iter().map(|x| x.u).sum::<f64>() / n,
                    v: run.iter().map(|x| x.v).sum::<f64>() / n,
                    frames: run.len(),
                });
            }
            first = i;
        }
    }
    out
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct ImagePlaneResult {
    #[serde(skip)]
    pub t_probe_image: Isometry3<f64>,
    pub pixel_spacing_mm: [f64; 2],
    /// The bead in the tracker's frame, mm.
    pub target_tracker_mm: [f64; 3],
    pub poses_used: usize,
    /// Point reconstruction error over the still poses: RMS, mean and largest, mm.
    pub point_rms_mm: f64,
    pub point_mean_mm: f64,
    pub point_max_mm: f64,
}

/// One still pose: the tracker's `T_tracker_probe` and the bead's pixel position.
pub type TargetPose = (Isometry3<f64>, f64, f64);

fn linear_start(obs: &[TargetPose]) -> Option<(Isometry3<f64>, [f64; 2], Point3<f64>)> {
    let mut m = DMatrix::zeros(3 * obs.len(), 12);
    let mut y = DVector::zeros(3 * obs.len());
    for (i, (a, u, v)) in obs.iter().enumerate() {
        let r = a.rotation.to_rotation_matrix().into_inner();
        m.view_mut((3 * i, 0), (3, 3)).copy_from(&(r * *u));
        m.view_mut((3 * i, 3), (3, 3)).copy_from(&(r * *v));
        m.view_mut((3 * i, 6), (3, 3)).copy_from(&r);
        m.view_mut((3 * i, 9), (3, 3)).copy_from(&(-Matrix3::identity()));
        y.rows_mut(3 * i, 3).copy_from(&(-a.translation.vector));
    }
    let x = m.svd(true, true).solve(&y, 1e-12).ok()?;
    let a = Vector3::new(x[0], x[1], x[2]);
    let b = Vector3::new(x[3], x[4], x[5]);
    let (sx, sy) = (a.norm(), b.norm());
    let r1 = a / sx;
    let r2 = (b / sy - r1 * r1.dot(&(b / sy))).normalize();
    let rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[r1, r2, r1.cross(&r2)]));
    let t = Isometry3::from_parts(Translation3::new(x[6], x[7], x[8]), UnitQuaternion::from_rotation_matrix(&rot));
    Some((t, [sx, sy], Point3::new(x[9], x[10], x[11])))
}

fn bead_in_tracker(a: &Isometry3<f64>, t: &Isometry3<f64>, s: [f64; 2], u: f64, v: f64) -> Point3<f64> {
    a * (t * Point3::new(s[0] * u, s[1] * v, 0.0))
}

/// Worst RMS disagreement of the bead's reconstructed positions a fit may leave: a real bead scan
/// leaves 0.1-0.3 mm (tracker noise, the bead's size); several times that is not one bead.
pub const MAX_BEAD_RMS_MM: f64 = 1.0;

/// Solves `T_probe_image`, the pixel spacing and the bead's position from at least `min_poses`
/// still poses.
pub fn solve_image_plane(obs: &[TargetPose], min_poses: usize) -> Result<ImagePlaneResult, CalibError> {
    if obs.len() < min_poses {
        return Err(CalibError::NoTarget {
            what: format!(
                "the bead was held still in the image in {} poses with tracker samples, at least {min_poses} needed: scan the bead holding the probe still for about a second in each pose, the bead at its brightest, at different places in the image and with the probe turned and tilted differently",
                obs.len()
            ),
        });
    }
    if crate::handeye::turned_about_one_axis(obs.iter().map(|o| &o.0)) {
        return Err(CalibError::NoTarget {
            what: "the probe turned about one axis only between the bead's still poses: the plane's position along that axis cannot be found; tilt and turn the probe about different axes".into(),
        });
    }
    let (t0, s0, p0) = linear_start(obs).ok_or_else(|| CalibError::Solve("the bead's poses give no linear solution".into()))?;
    let unpack = |p: &DVector<f64>| {
        let xi = Vector6::from_iterator(p.rows(0, 6).iter().copied());
        (t0 * se3::exp(&xi), [s0[0] * (1.0 + p[6]), s0[1] * (1.0 + p[7])], Point3::new(p0.x + p[8], p0.y + p[9], p0.z + p[10]))
    };
    let residual = |p: &DVector<f64>| {
        let (t, s, bead) = unpack(p);
        DVector::from_iterator(
            3 * obs.len(),
            obs.iter().flat_map(|(a, u, v)| (bead_in_tracker(a, &t, s, *u, *v) - bead).iter().copied().collect::<Vec<_>>()),
        )
    };
    let (p, _) = levenberg_marquardt(DVector::zeros(11), residual, 50);
    let (t, s, bead) = unpack(&p);
    let errors: Vec<f64> = obs.iter().map(|(a, u, v)| (bead_in_tracker(a, &t, s, *u, *v) - bead).norm()).collect();
    let n = errors.len() as f64;
    let rms = (errors.iter().map(|e| e * e).sum::<f64>() / n).sqrt();
    if rms > MAX_BEAD_RMS_MM {
        return Err(CalibError::NoTarget {
            what: format!(
                "the bead's positions still disagree by {rms:.2} mm RMS after the fit (one bead leaves about 0.2 mm, at most {MAX_BEAD_RMS_MM}): the frames show something other than a single bead (an N-wire phantom? calibrate it with --nwire), or the bead moved during the scan"
            ),
        });
    }
    Ok(ImagePlaneResult {
        t_probe_image: t,
        pixel_spacing_mm: s,
        target_tracker_mm: [bead.x, bead.y, bead.z],
        poses_used: obs.len(),
        point_rms_mm: rms,
        point_mean_mm: errors.iter().sum::<f64>() / n,
        point_max_mm: errors.iter().copied().fold(0.0, f64::max),
    })
}

/// How far the calibrated plane puts image points from where the true one does: mean and
/// largest over a grid across the image, mm (the accuracy that matters for compounding).
pub fn plane_error(est: (&Isometry3<f64>, [f64; 2]), truth: (&Isometry3<f64>, [f64; 2]), width: usize, height: usize) -> (f64, f64) {
    let mut e = Vec::new();
    for i in 0..=8 {
        for j in 0..=8 {
            let (u, v) = (i as f64 / 8.0 * (width - 1) as f64, j as f64 / 8.0 * (height - 1) as f64);
            let a = est.0 * Point3::new(est.1[0] * u, est.1[1] * v, 0.0);
            let b = truth.0 * Point3::new(truth.1[0] * u, truth.1[1] * v, 0.0);
            e.push((a - b).norm());
        }
    }
    (e.iter().sum::<f64>() / e.len() as f64, e.iter().copied().fold(0.0, f64::max))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_a_blob_to_a_tenth_of_a_pixel() {
        let (w, h) = (64, 48);
        let (cu, cv) = (30.3, 20.7);
        let px: Vec<u8> = (0..w * h)
            .map(|i| {
                let (u, v) = ((i % w) as f64, (i / w) as f64);
                (220.0 * (-((u - cu).powi(2) + (v - cv).powi(2)) / (2.0 * 1.5 * 1.5)).exp()) as u8
            })
            .collect();
        let (u, v, _) = find_target(&px, w, h, 100).unwrap();
        assert!((u - cu).abs() < 0.1 && (v - cv).abs() < 0.1, "{u} {v}");
        assert!(find_target(&vec![20u8; w * h], w, h, 100).is_none());
    }

    #[test]
    fn solves_a_plane_from_exact_poses() {
        let t = Isometry3::from_parts(Translation3::new(-18.0, -1.0, 2.0), UnitQuaternion::from_euler_angles(1.58, 0.02, -0.03));
        let s = [0.148, 0.156];
        let bead = Point3::new(40.0, -20.0, 300.0);
        let mut obs = Vec::new();
        for k in 0..12 {
            let q = UnitQuaternion::from_euler_angles(0.3 * (k as f64).sin(), 0.25 * (1.7 * k as f64).cos(), 0.5 * k as f64);
            // Spread over the image (points on one image line would leave the plane's axes unknown).
            let (u, v) = (30.0 + 17.0 * k as f64, 200.0 - 13.0 * ((7 * k) % 12) as f64);
            let in_probe = t * Point3::new(s[0] * u, s[1] * v, 0.0);
            let a = Isometry3::from_parts(Translation3::from(bead.coords - q * in_probe.coords), q);
            obs.push((a, u, v));
        }
        let r = solve_image_plane(&obs, 6).unwrap();
        assert!(r.point_rms_mm < 1e-6, "{}", r.point_rms_mm);
        let (mean, _) = plane_error((&r.t_probe_image, r.pixel_spacing_mm), (&t, s), 256, 256);
        assert!(mean < 1e-4, "{mean}");
    }
}
