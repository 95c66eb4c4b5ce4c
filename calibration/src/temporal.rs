//! Each stream's latency relative to the left camera, by correlating motion signals.
//!
//! The probe's angular velocity, expressed in the probe's own frame, is the same for everything
//! rigidly on it: the cameras' board poses and the tracker's probe poses give it with nothing
//! but the cameras' mounting rotations (the design values suffice), and its three signed
//! components make a sharp correlation peak. The B-mode image's own motion (the mean absolute
//! difference of consecutive frames, which grows as the plane moves through the speckle) is
//! compared with how far the image plane moved between the same two instants by the camera's
//! poses, by rank correlation (the two are related monotonically, not linearly). For a candidate
//! lag `d` a stream's samples at recorded time `t` are paired with the reference at `t - d`; the
//! correlation is searched over +-0.5 s in 5 ms steps, then at 1 ms around the best, and the
//! peak is placed between the 1 ms samples by a parabola. The peak's height and width say how
//! far to trust it.

use nalgebra::{DVector, Isometry3, Point3, UnitQuaternion, Vector6};
use sonotrack_shared::camera::PinholeCamera;
use sonotrack_shared::se3;
use sonotrack_shared::Nanos;

use crate::solve::levenberg_marquardt;
use crate::views::BoardView;
use crate::CalibError;

/// A signal of up to three channels sampled at irregular times (ns, increasing); scalar
/// signals use the first channel.
#[derive(Clone, Debug, Default)]
pub struct Signal {
    pub t: Vec<Nanos>,
    pub v: Vec<[f64; 3]>,
    pub channels: usize,
}

impl Signal {
    /// Linear interpolation; `None` outside the samples or across a gap over `max_gap` ns.
    fn at(&self, t: Nanos, max_gap: Nanos) -> Option<[f64; 3]> {
        let i = self.t.partition_point(|&x| x <= t);
        if i == 0 || i == self.t.len() {
            return None;
        }
        let (t0, t1) = (self.t[i - 1], self.t[i]);
        if t1 - t0 > max_gap {
            return None;
        }
        let s = (t - t0) as f64 / (t1 - t0) as f64;
        let (a, b) = (self.v[i - 1], self.v[i]);
        Some([0, 1, 2].map(|k| a[k] + s * (b[k] - a[k])))
    }

    /// Percentile of the samples' magnitude.
    fn percentile(&self, q: f64) -> f64 {
        let mut v: Vec<f64> = self.v.iter().map(|x| (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt()).collect();
        v.sort_by(f64::total_cmp);
        v.get(((v.len() as f64 - 1.0) * q).round() as usize).copied().unwrap_or(0.0)
    }
}

/// For every pose, the poses about `half_window_ns` before and after it (or `None` at the ends).
fn neighbours(poses: &[(Nanos, Isometry3<f64>)], half_window_ns: Nanos) -> impl Iterator<Item = (Nanos, usize, usize)> + '_ {
    (0..poses.len()).filter_map(move |i| {
        let t = poses[i].0;
        let a = poses.partition_point(|p| p.0 < t - half_window_ns);
        let b = poses.partition_point(|p| p.0 <= t + half_window_ns).checked_sub(1)?;
        (a < i && b > i && poses[b].0 - poses[a].0 <= 4 * half_window_ns).then_some((t, a, b))
    })
}

/// Angular velocity (deg/s) of a rigid body in the probe's frame, from the body's poses in any
/// fixed frame (`T_fixed_body`) and its mounting rotation `T_probe_body`, by differences over
/// `+-half_window_ns`.
pub fn angular_velocity(poses: &[(Nanos, Isometry3<f64>)], t_probe_body: &UnitQuaternion<f64>, half_window_ns: Nanos) -> Signal {
    let mut s = Signal { channels: 3, ..Default::default() };
    for (t, a, b) in neighbours(poses, half_window_ns) {
        let w = t_probe_body * (poses[a].1.rotation.inverse() * poses[b].1.rotation).scaled_axis();
        let k = 1.0 / ((poses[b].0 - poses[a].0) as f64 * 1e-9);
        s.t.push(t);
        s.v.push([w.x * k, w.y * k, w.z * k].map(f64::to_degrees));
    }
    s
}

/// Board poses (`T_board_cam`) of a moving rolling-shutter camera, each at its view's instant.
/// A pose solved as if the frame were exposed at once is off in proportion to the camera's
/// angular velocity, which shifts the motion signal by milliseconds; here each corner is seen
/// at its own row's time, `T_board_cam(t_row) = P exp((t_row - t_view) xi)`, with the twist `xi`
/// from the neighbouring views and `P` re-solved (twice over). `poses` are the views' poses
/// solved at once, in the order of `views`.
pub fn rolling_shutter_poses(
    views: &[BoardView],
    cam: &PinholeCamera,
    line_time_ns: Nanos,
    poses: &[Isometry3<f64>],
) -> Vec<Isometry3<f64>> {
    let mut current = poses.to_vec();
    for _ in 0..2 {
        let twists: Vec<Option<Vector6<f64>>> = (0..views.len())
            .map(|k| {
                if k == 0 || k + 1 == views.len() {
                    return None;
                }
                let dt = (views[k + 1].time - views[k - 1].time) as f64;
                (dt < 0.1e9).then(|| se3::log(&(current[k - 1].inverse() * current[k + 1])) / dt)
            })
            .collect();
        current = views
            .iter()
            .enumerate()
            .map(|(k, v)| {
                let Some(xi) = twists[k] else { return current[k] };
                let mean_row = v.image_points.iter().map(|p| p[1]).sum::<f64>() / v.image_points.len() as f64;
                let start = current[k];
                let residual = |d: &DVector<f64>| {
                    let p = start * se3::exp(&Vector6::from_iterator(d.iter().copied()));
                    let mut r = Vec::with_capacity(2 * v.image_points.len());
                    for (x, o) in v.board_points.iter().zip(&v.image_points) {
                        let dt = line_time_ns as f64 * (o[1] - mean_row);
                        let t = p * se3::exp(&(xi * dt));
                        match cam.project(&(t.inverse() * x)) {
                            Some((u, w)) => r.extend([u - o[0], w - o[1]]),
                            None => r.extend([1e3, 1e3]),
                        }
                    }
                    DVector::from_vec(r)
                };
                let (d, _) = levenberg_marquardt(DVector::zeros(6), residual, 10);
                start * se3::exp(&Vector6::from_iterator(d.iter().copied()))
            })
            .collect();
    }
    current
}

/// The B-mode image's own motion: the mean absolute difference of consecutive frames, with
/// both frames' times. `frames` are (time, pixels) in time order.
pub fn frame_difference<'a>(frames: impl IntoIterator<Item = (Nanos, &'a [u8])>, max_gap_ns: Nanos) -> Vec<(Nanos, Nanos, f64)> {
    let mut s = Vec::new();
    let mut prev: Option<(Nanos, &[u8])> = None;
    for (t, px) in frames {
        if let Some((tp, pp)) = prev {
            if t - tp <= max_gap_ns && pp.len() == px.len() {
                let sum: u64 = pp.iter().zip(px).map(|(a, b)| a.abs_diff(*b) as u64).sum();
                s.push((tp, t, sum as f64 / px.len() as f64));
            }
        }
        prev = Some((t, px));
    }
    s
}

/// One stream's lag relative to the reference.
#[derive(Clone, Debug, serde::Serialize)]
pub struct LagEstimate {
    /// The stream's recorded stamps are this much later than the reference's for the same
    /// instant (add it to the stream's latency offset), ns.
    pub lag_ns: Nanos,
    /// Correlation at the peak.
    pub peak: f64,
    /// Width of the peak where the correlation is above half-way between the peak and the
    /// curve's median, ms (narrower is more certain).
    pub width_ms: f64,
    /// Sample pairs at the peak.
    pub pairs: usize,
    /// The coarse correlation curve: (lag ms, correlation).
    pub curve: Vec<(f64, f64)>,
}

/// Pearson correlation pooled over channels.
fn pearson(pairs: &[([f64; 3], [f64; 3])], channels: usize) -> f64 {
    let n = pairs.len() as f64;
    let (mut cov, mut vx, mut vy) = (0.0, 0.0, 0.0);
    for c in 0..channels {
        let mx = pairs.iter().map(|p| p.0[c]).sum::<f64>() / n;
        let my = pairs.iter().map(|p| p.1[c]).sum::<f64>() / n;
        for (x, y) in pairs {
            cov += (x[c] - mx) * (y[c] - my);
            vx += (x[c] - mx).powi(2);
            vy += (y[c] - my).powi(2);
        }
    }
    cov / (vx * vy).sqrt().max(1e-300)
}

fn ranks(v: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut r = vec![0.0; v.len()];
    for (rank, &i) in idx.iter().enumerate() {
        r[i] = rank as f64;
    }
    r
}

/// Spearman's rank correlation.
fn spearman(x: &[f64], y: &[f64]) -> f64 {
    let (rx, ry) = (ranks(x), ranks(y));
    let pairs: Vec<([f64; 3], [f64; 3])> = rx.iter().zip(&ry).map(|(a, b)| ([*a, 0.0, 0.0], [*b, 0.0, 0.0])).collect();
    pearson(&pairs, 1)
}

/// How well a stream follows the reference at one lag (ns): the correlation and its sample count.
type Score<'a> = dyn Fn(Nanos) -> (f64, usize) + 'a;

fn search(name: &str, score: &Score, range_ms: f64) -> Result<LagEstimate, CalibError> {
    let ms = 1_000_000;
    let steps = (range_ms / 5.0).round() as i64;
    let curve: Vec<(f64, f64)> = (-steps..=steps).map(|k| (5.0 * k as f64, score(5 * k * ms).0)).collect();
    let Some(&(coarse, _)) = curve.iter().filter(|c| c.1.is_finite()).max_by(|a, b| a.1.total_cmp(&b.1)) else {
        return Err(CalibError::NoMotion { stream: name.into(), what: "the stream and the cameras do not overlap in time".into() });
    };
    let fine: Vec<(i64, f64)> = (-7..=7).map(|k| coarse as i64 + k).map(|l| (l, score(l * ms).0)).collect();
    let best = (1..fine.len() - 1).max_by(|&a, &b| fine[a].1.total_cmp(&fine[b].1)).unwrap();
    let (ym, y0, yp) = (fine[best - 1].1, fine[best].1, fine[best + 1].1);
    let denom = ym - 2.0 * y0 + yp;
    let offset = if denom < 0.0 { (0.5 * (ym - yp) / denom).clamp(-0.5, 0.5) } else { 0.0 };
    let lag_ns = ((fine[best].0 as f64 + offset) * ms as f64).round() as Nanos;
    let (peak, pairs) = score(lag_ns);
    let mut sorted: Vec<f64> = curve.iter().map(|c| c.1).filter(|c| c.is_finite()).collect();
    sorted.sort_by(f64::total_cmp);
    let half = (peak + sorted[sorted.len() / 2]) / 2.0;
    let width_ms = 5.0 * curve.iter().filter(|c| (c.0 - coarse).abs() < 200.0 && c.1 > half).count() as f64;
    if peak.is_nan() || peak <= 0.3 {
        return Err(CalibError::NoMotion {
            stream: name.into(),
            what: format!(
                "its motion does not follow the cameras' (best correlation {peak:.2} at {:.0} ms): record 20 s or more rocking and sliding the probe on the skin, about once a second, with both cameras seeing the board",
                lag_ns as f64 / 1e6
            ),
        });
    }
    Ok(LagEstimate { lag_ns, peak, width_ms, pairs, curve })
}

/// The lag of `stream` against `reference` (both angular velocities, or any signals of the
/// same channels) within `+-range_ms`.
pub fn estimate_lag(name: &str, reference: &Signal, stream: &Signal, range_ms: f64, max_gap_ns: Nanos) -> Result<LagEstimate, CalibError> {
    let score = |lag: Nanos| {
        let pairs: Vec<([f64; 3], [f64; 3])> =
            stream.t.iter().zip(&stream.v).filter_map(|(t, y)| reference.at(t - lag, max_gap_ns).map(|x| (x, *y))).collect();
        if pairs.len() < 10 {
            return (f64::NAN, pairs.len());
        }
        (pearson(&pairs, reference.channels.min(stream.channels).max(1)), pairs.len())
    };
    search(name, &score, range_ms)
}

/// The B-mode stream's lag: each frame pair's difference against how far the image plane moved
/// between the two instants (shifted by the candidate lag) by `T_board_image` from the cameras
/// (`poses`, interpolated), for `points` on the image plane.
pub fn estimate_image_lag(
    poses: &[(Nanos, Isometry3<f64>)],
    points: &[Point3<f64>],
    differences: &[(Nanos, Nanos, f64)],
    range_ms: f64,
    max_gap_ns: Nanos,
) -> Result<LagEstimate, CalibError> {
    let pose_at = |t: Nanos| {
        let i = poses.partition_point(|p| p.0 <= t);
        if i == 0 || i == poses.len() || poses[i].0 - poses[i - 1].0 > max_gap_ns {
            return None;
        }
        Some(sonotrack_shared::se3::interpolate(&poses[i - 1].1, poses[i - 1].0, &poses[i].1, poses[i].0, t))
    };
    let score = |lag: Nanos| {
        let (mut x, mut y) = (Vec::new(), Vec::new());
        for &(ta, tb, d) in differences {
            if let (Some(a), Some(b)) = (pose_at(ta - lag), pose_at(tb - lag)) {
                x.push(points.iter().map(|p| (a * p - b * p).norm()).sum::<f64>() / points.len() as f64);
                y.push(d);
            }
        }
        if x.len() < 10 {
            return (f64::NAN, x.len());
        }
        (spearman(&x, &y), x.len())
    };
    search("us", &score, range_ms)
}

/// Refuses a reference signal without enough motion to correlate.
pub fn check_motion(name: &str, s: &Signal, unit: &str, min_p90: f64) -> Result<(), CalibError> {
    let p90 = s.percentile(0.9);
    if s.t.len() < 30 || p90 < min_p90 {
        return Err(CalibError::NoMotion {
            stream: name.into(),
            what: format!(
                "the probe hardly moved ({} samples, 90th percentile {p90:.2} {unit}, at least {min_p90} needed): record 20 s or more rocking and sliding the probe on the skin, about once a second by some 10 degrees, with both cameras seeing the board",
                s.t.len()
            ),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_a_lag_between_two_samplings_of_one_motion() {
        let motion = |t: f64| [(1.3 * t).sin() * 5.0 + (7.7 * t).sin(), 0.5 * (3.1 * t + 1.0).sin(), (2.3 * t).cos()];
        let reference =
            Signal { t: (0..600).map(|i| i * 33_333_333).collect(), v: (0..600).map(|i| motion(i as f64 / 30.0)).collect(), channels: 3 };
        // The stream's stamps are 37.4 ms late.
        let late = 37_400_000;
        let stream = Signal {
            t: (0..2400).map(|i| i * 8_333_333 + late).collect(),
            v: (0..2400).map(|i| motion(i as f64 * 8_333_333e-9)).collect(),
            channels: 3,
        };
        let e = estimate_lag("test", &reference, &stream, 500.0, 100_000_000).unwrap();
        assert!((e.lag_ns - late).abs() < 1_000_000, "{}", e.lag_ns);
        assert!(e.peak > 0.99);
        let flat = Signal { t: reference.t.clone(), v: vec![[0.1, 0.0, 0.0]; 600], channels: 3 };
        assert!(check_motion("cam", &flat, "deg/s", 2.0).is_err());
    }
}
