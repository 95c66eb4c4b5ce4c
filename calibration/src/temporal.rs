//! Each stream's latency relative to the left camera, by correlating motion signals.
//!
//! The probe's angular velocity, expressed in the probe's own frame, is the same for everything
//! rigidly on it: the cameras' board poses and the tracker's probe poses give it with nothing
//! but the cameras' mounting rotations (the design values suffice), and its three signed
//! components make a sharp correlation peak. The B-mode image's own motion is the shift of its
//! content along the array from one frame to the next (phase correlation: the speckle moves
//! with the tissue), compared with how far the cameras' poses say a point at the image centre
//! moved along the array between the same two instants; both are signed and follow the hand's
//! tremor, so the peak is a few tens of ms wide. (The shift down the beam is left out: the beam
//! runs close to the cameras' viewing axes, along which a camera's pose is least certain, and
//! on the simulated sessions its errors moved the peak by 7 ms.) For a candidate lag `d` a stream's samples at recorded time `t`
//! are paired with the reference at `t - d`; the correlation is searched over +-0.5 s in 5 ms
//! steps, then at 1 ms around the best, and the peak is placed between the 1 ms samples by a
//! parabola. The peak's height and width say how far to trust it.

use nalgebra::{DVector, Isometry3, Point3, UnitQuaternion, Vector6};
use sonotrack_shared::camera::PinholeCamera;
use sonotrack_shared::se3;
use sonotrack_shared::Nanos;

use crate::input::UsFrame;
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
        if v.is_empty() {
            return 0.0;
        }
        sonotrack_shared::stats::quantile_in_place(&mut v, q)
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
/// velocity, which shifts the motion signal by milliseconds; here each corner is seen at its
/// own row's time, `T_board_cam(t_row) = P exp((t_row - t_view) xi)`, and each view's pose `P`
/// and twist `xi` are solved together from its own corners: a hand's tremor (7-12 Hz) changes
/// the twist within a frame period, so the neighbouring views' poses cannot give it. The
/// neighbours' mean twist (none for a view without both neighbours) is the start and a prior:
/// views whose corners span few rows say little about the twist. `poses` are the views' poses
/// solved at once, in the order of `views`.
pub fn rolling_shutter_poses(
    views: &[BoardView],
    cam: &PinholeCamera,
    line_time_ns: Nanos,
    poses: &[Isometry3<f64>],
) -> Vec<Isometry3<f64>> {
    // The prior's spread: a hand's rocking and tremor stay within about 0.3 rad/s and 50 mm/s
    // of the neighbours' mean; one pixel of reprojection weighs as much as that deviation.
    let (sigma_mm_s, sigma_rad_s) = (50.0, 0.3);
    let prior_w =
        Vector6::new(1.0 / sigma_mm_s, 1.0 / sigma_mm_s, 1.0 / sigma_mm_s, 1.0 / sigma_rad_s, 1.0 / sigma_rad_s, 1.0 / sigma_rad_s);
    let line_s = line_time_ns as f64 * 1e-9;
    views
        .iter()
        .enumerate()
        .map(|(k, v)| {
            let neighbours = k > 0 && k + 1 < views.len() && views[k + 1].time - views[k - 1].time < 100_000_000;
            let xi0 = if neighbours {
                se3::log(&(poses[k - 1].inverse() * poses[k + 1])) / ((views[k + 1].time - views[k - 1].time) as f64 * 1e-9)
            } else {
                Vector6::zeros()
            };
            let mean_row = v.image_points.iter().map(|p| p[1]).sum::<f64>() / v.image_points.len() as f64;
            let start = poses[k];
            let residual = |d: &DVector<f64>| {
                let p = start * se3::exp(&Vector6::from_iterator(d.iter().take(6).copied()));
                let xi = Vector6::from_iterator(d.iter().skip(6).copied());
                let mut r = Vec::with_capacity(2 * v.image_points.len() + 6);
                for (x, o) in v.board_points.iter().zip(&v.image_points) {
                    let t = p * se3::exp(&(xi * (line_s * (o[1] - mean_row))));
                    match cam.project(&(t.inverse() * x)) {
                        Some((u, w)) => r.extend([u - o[0], w - o[1]]),
                        None => r.extend([1e3, 1e3]),
                    }
                }
                r.extend((xi - xi0).component_mul(&prior_w).iter().copied());
                DVector::from_vec(r)
            };
            let init = DVector::from_iterator(12, std::iter::repeat_n(0.0, 6).chain(xi0.iter().copied()));
            let (d, _) = levenberg_marquardt(init, residual, 15);
            start * se3::exp(&Vector6::from_iterator(d.iter().take(6).copied()))
        })
        .collect()
}

/// The B-mode image's content moving between two frames.
#[derive(Clone, Copy, Debug)]
pub struct ImageShift {
    pub from: Nanos,
    pub to: Nanos,
    /// Where the content of `from` is in `to`, relative to where it was: pixels, +x along the
    /// rows (image x), +y down the columns (image y).
    pub shift_px: [f64; 2],
}

/// The in-plane shift of each frame's content from the previous frame's, by OpenCV's
/// Hanning-windowed phase correlation with its sub-pixel peak. `frames` are in time order;
/// pairs further apart than `max_gap_ns` or of different sizes are skipped.
pub fn image_shifts(frames: &[UsFrame], max_gap_ns: Nanos) -> Result<Vec<ImageShift>, CalibError> {
    use opencv::core::{Mat, Size, CV_64F};
    use opencv::prelude::*;
    let as_f64 = |f: &UsFrame| -> Result<Mat, CalibError> {
        let rows: Vec<&[u8]> = f.pixels.chunks_exact(f.width).collect();
        let mut m = Mat::default();
        Mat::from_slice_2d(&rows)?.convert_to(&mut m, CV_64F, 1.0, 0.0)?;
        Ok(m)
    };
    if let Some(f) = frames.iter().find(|f| f.width < 16 || f.height < 16 || f.pixels.len() != f.width * f.height) {
        return Err(CalibError::Input {
            file: format!("B-mode frame {}", f.sequence),
            what: format!(
                "{}x{} with {} bytes: expected at least 16x16 pixels, one byte each, to measure how its content moves",
                f.width,
                f.height,
                f.pixels.len()
            ),
        });
    }
    let mut out = Vec::new();
    let mut window: Option<(Size, Mat)> = None;
    let mut prev: Option<(&UsFrame, Mat)> = None;
    for f in frames {
        let m = as_f64(f)?;
        if let Some((p, pm)) = &prev {
            if f.time - p.time <= max_gap_ns && (p.width, p.height) == (f.width, f.height) {
                let size = Size::new(f.width as i32, f.height as i32);
                if window.as_ref().is_none_or(|w| w.0 != size) {
                    let mut w = Mat::default();
                    opencv::imgproc::create_hanning_window(&mut w, size, CV_64F)?;
                    window = Some((size, w));
                }
                let d = opencv::imgproc::phase_correlate(pm, &m, &window.as_ref().unwrap().1, None)?;
                out.push(ImageShift { from: p.time, to: f.time, shift_px: [d.x, d.y] });
            }
        }
        prev = Some((f, m));
    }
    Ok(out)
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
    let mut finite: Vec<f64> = curve.iter().map(|c| c.1).filter(|c| c.is_finite()).collect();
    let half = (peak + sonotrack_shared::stats::median_in_place(&mut finite)) / 2.0;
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

/// The B-mode stream's lag: each frame pair's content shift along the array (image x) against
/// where the cameras' poses (`T_board_cam`, interpolated at the pair's instants shifted by the
/// candidate lag) move a tissue point that was at `centre_mm` (image frame) in the first
/// frame, in pixels of `spacing_x_mm` (mm per pixel along the array); `t_cam_image` places the image plane on the camera.
pub fn estimate_image_lag(
    poses: &[(Nanos, Isometry3<f64>)],
    t_cam_image: &Isometry3<f64>,
    centre_mm: &Point3<f64>,
    spacing_x_mm: f64,
    shifts: &[ImageShift],
    range_ms: f64,
    max_gap_ns: Nanos,
) -> Result<LagEstimate, CalibError> {
    let image_at = |t: Nanos| {
        let i = poses.partition_point(|p| p.0 <= t);
        if i == 0 || i == poses.len() || poses[i].0 - poses[i - 1].0 > max_gap_ns {
            return None;
        }
        Some(se3::interpolate(&poses[i - 1].1, poses[i - 1].0, &poses[i].1, poses[i].0, t) * t_cam_image)
    };
    let score = |lag: Nanos| {
        let pairs: Vec<([f64; 3], [f64; 3])> = shifts
            .iter()
            .filter_map(|s| {
                let (a, b) = (image_at(s.from - lag)?, image_at(s.to - lag)?);
                let moved = b.inverse_transform_point(&(a * centre_mm)) - centre_mm;
                Some(([moved.x / spacing_x_mm, 0.0, 0.0], [s.shift_px[0], 0.0, 0.0]))
            })
            .collect();
        if pairs.len() < 10 {
            return (f64::NAN, pairs.len());
        }
        (pearson(&pairs, 1), pairs.len())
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

    #[test]
    fn image_shifts_follow_the_content() {
        // Speckle-like texture: the second frame's content is the first's moved 3 px along x
        // (right) and 2 px up.
        let (w, h) = (96usize, 80usize);
        let texture = |x: i64, y: i64| {
            let v = (x.wrapping_mul(73_856_093) ^ y.wrapping_mul(19_349_663)).rem_euclid(1 << 16) as f64;
            (40.0 + 0.003 * v) as u8
        };
        let frame = |time: Nanos, dx: i64, dy: i64| UsFrame {
            sequence: 0,
            time,
            width: w,
            height: h,
            pixels: (0..h as i64).flat_map(|y| (0..w as i64).map(move |x| texture(x - dx, y - dy))).collect(),
        };
        let frames = [frame(0, 0, 0), frame(33_000_000, 3, -2), frame(300_000_000, 0, 0)];
        let s = image_shifts(&frames, 100_000_000).unwrap();
        // The third frame is too long after the second to pair.
        assert_eq!(s.len(), 1);
        assert!((s[0].shift_px[0] - 3.0).abs() < 0.2 && (s[0].shift_px[1] + 2.0).abs() < 0.2, "{:?}", s[0].shift_px);
        // A frame too small to correlate, or whose pixels are not its size, is refused by name.
        let mut tiny = frame(0, 0, 0);
        (tiny.width, tiny.height, tiny.pixels, tiny.sequence) = (0, 0, vec![], 7);
        let e = image_shifts(&[tiny], 100_000_000).unwrap_err().to_string();
        assert!(e.contains("B-mode frame 7") && e.contains("0x0"), "{e}");
        let mut short = frame(0, 0, 0);
        short.pixels.truncate(100);
        assert!(image_shifts(&[short], 100_000_000).is_err());
    }
}
