//! Measurements that hold the simulator to its physics, made without the renderer's own
//! projection code: tag corners are found again in the rendered pixels (sub-pixel edge positions,
//! OpenCV's undistortion, straight-line fits, intersections, OpenCV's projection) and compared
//! with the ground truth; speckle is correlated across parallel planes and compared with the
//! point-spread function's prediction; vessel masks are compared with the tubes' analytic cuts.

use nalgebra::{Isometry3, Point3, Vector2, Vector3};
use opencv::core::{Mat, Point2d, Point3d, TermCriteria, TermCriteria_Type, Vector};
use opencv::prelude::*;

use crate::camera::{render_frame, Exposure, Frame, ProjectedTag, SensorOptions};
use crate::phantom::Phantom;
use crate::schedule::CameraEvent;
use crate::session::World;
use crate::ultrasound::{render_us, Content, UsModel};
use sonotrack_shared::camera::PinholeCamera;
use sonotrack_shared::stats::{median, median_in_place};

/// Corner errors over a set of frames.
#[derive(Clone, Debug, Default)]
pub struct CornerCheck {
    pub corners: usize,
    pub rms_px: f64,
    pub max_px: f64,
    pub median_px: f64,
}

impl CornerCheck {
    fn from_errors(mut e: Vec<f64>) -> Self {
        if e.is_empty() {
            return CornerCheck::default();
        }
        e.sort_by(|a, b| a.total_cmp(b));
        CornerCheck {
            corners: e.len(),
            rms_px: (e.iter().map(|v| v * v).sum::<f64>() / e.len() as f64).sqrt(),
            max_px: *e.last().unwrap(),
            median_px: e[e.len() / 2],
        }
    }
}

fn opencv_camera(cam: &PinholeCamera) -> opencv::Result<(Mat, Mat)> {
    let k = Mat::from_slice_2d(&[[cam.fx, 0.0, cam.cx], [0.0, cam.fy, cam.cy], [0.0, 0.0, 1.0]])?;
    let d = Mat::from_slice(&cam.d)?.try_clone()?;
    Ok((k, d))
}

/// OpenCV's undistortion of pixel points to normalised coordinates (iterated to convergence).
fn cv_undistort(cam: &PinholeCamera, pts: &[(f64, f64)]) -> opencv::Result<Vec<(f64, f64)>> {
    let (k, d) = opencv_camera(cam)?;
    let src: Vector<Point2d> = pts.iter().map(|&(u, v)| Point2d::new(u, v)).collect();
    let mut dst = Vector::<Point2d>::new();
    let crit = TermCriteria::new(TermCriteria_Type::COUNT as i32 + TermCriteria_Type::EPS as i32, 200, 1e-14)?;
    opencv::calib3d::undistort_points_iter(&src, &mut dst, &k, &d, &opencv::core::no_array(), &opencv::core::no_array(), crit)?;
    Ok(dst.iter().map(|p| (p.x, p.y)).collect())
}

/// OpenCV's projection of normalised coordinates back to pixels.
fn cv_distort(cam: &PinholeCamera, pts: &[(f64, f64)]) -> opencv::Result<Vec<(f64, f64)>> {
    let (k, d) = opencv_camera(cam)?;
    let obj: Vector<Point3d> = pts.iter().map(|&(x, y)| Point3d::new(x, y, 1.0)).collect();
    let zero = Mat::from_slice(&[0.0f64, 0.0, 0.0])?.try_clone()?;
    let mut out = Vector::<Point2d>::new();
    opencv::calib3d::project_points_def(&obj, &zero, &zero, &k, &d, &mut out)?;
    Ok(out.iter().map(|p| (p.x, p.y)).collect())
}

/// Sub-pixel position of a dark-to-bright edge crossing a row (or column) of pixels, by area:
/// for a box-filtered step, the sum of normalised values over a window that spans the whole
/// transition equals the length of the window's bright part, which is exact to the rendering's
/// anti-aliasing. `samples` are linear intensities from dark to bright; returns the offset of the
/// edge from the first sample's centre.
fn edge_by_area(samples: &[f64]) -> Option<f64> {
    let (dark, bright) = (samples[0], *samples.last()?);
    if bright - dark < 0.2 {
        return None;
    }
    let bright_len: f64 = samples.iter().map(|v| ((v - dark) / (bright - dark)).clamp(0.0, 1.0)).sum();
    Some(samples.len() as f64 - 0.5 - bright_len)
}

/// Finds one tag's four corners in a rendered frame, seeded (only) by the true corners.
fn measure_tag(
    frame: &Frame,
    cam: &PinholeCamera,
    gamma: f64,
    tag: &ProjectedTag,
    cell_px_min: f64,
) -> opencv::Result<Option<[(f64, f64); 4]>> {
    let (w, h) = (frame.width as i64, frame.height as i64);
    let lin = |x: i64, y: i64| (frame.pixels[(y * w + x) as usize] as f64 / 255.0).powf(gamma);
    let c = tag.corners;
    let side_len = |i: usize| {
        let (a, b) = (c[i], c[(i + 1) % 4]);
        ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt()
    };
    if (0..4).map(side_len).fold(f64::MAX, f64::min) / 8.0 < cell_px_min {
        return Ok(None);
    }
    let norm_corners = cv_undistort(cam, &c)?;
    let centre = c.iter().fold((0.0, 0.0), |s, p| (s.0 + p.0 / 4.0, s.1 + p.1 / 4.0));
    let mut lines = Vec::new();
    for i in 0..4 {
        let (a, b) = (norm_corners[i], norm_corners[(i + 1) % 4]);
        // Seeds along the side, away from the corners where the other side interferes.
        let seeds: Vec<(f64, f64)> =
            (0..24).map(|k| 0.15 + 0.7 * k as f64 / 23.0).map(|s| (a.0 + (b.0 - a.0) * s, a.1 + (b.1 - a.1) * s)).collect();
        let seeds_px = cv_distort(cam, &seeds)?;
        let (pa, pb) = (c[i], c[(i + 1) % 4]);
        let mostly_vertical = (pb.1 - pa.1).abs() > (pb.0 - pa.0).abs();
        let mut profiles = Vec::new();
        for &(sx, sy) in &seeds_px {
            // Walk across the side from inside (dark border) to outside (white gap).
            let (x0, y0) = (sx.round() as i64, sy.round() as i64);
            let half = 3i64;
            let sample = |t: i64| if mostly_vertical { (x0 + t, y0) } else { (x0, y0 + t) };
            let outward = if mostly_vertical { (sx - centre.0).signum() } else { (sy - centre.1).signum() } as i64;
            let idx: Vec<(i64, i64)> = (-half..=half).map(|t| sample(t * outward)).collect();
            if idx.iter().any(|&(x, y)| x < 0 || y < 0 || x >= w || y >= h) {
                continue;
            }
            let vals: Vec<f64> = idx.iter().map(|&(x, y)| lin(x, y)).collect();
            let Some(off) = edge_by_area(&vals) else { continue };
            let along = (off - half as f64) * outward as f64;
            let p = if mostly_vertical { (x0 as f64 + along, y0 as f64) } else { (x0 as f64, y0 as f64 + along) };
            profiles.push((p, vals[0], vals[vals.len() - 1]));
        }
        // A profile whose dark or bright end differs from the side's typical levels crosses
        // something else (the hand's or the arm's silhouette): leave it out.
        let dark = median_in_place(&mut profiles.iter().map(|p| p.1).collect::<Vec<_>>());
        let bright = median_in_place(&mut profiles.iter().map(|p| p.2).collect::<Vec<_>>());
        let tol = 0.05 * (bright - dark);
        let pts: Vec<(f64, f64)> =
            profiles.iter().filter(|p| (p.1 - dark).abs() < tol && (p.2 - bright).abs() < tol).map(|p| p.0).collect();
        if pts.len() < 12 {
            return Ok(None);
        }
        lines.push(fit_line_robust(&cv_undistort(cam, &pts)?));
    }
    let mut out = [(0.0, 0.0); 4];
    let mut norm = Vec::new();
    for i in 0..4 {
        // Corner i is where side i-1 (ending at it) meets side i (starting at it).
        norm.push(intersect(&lines[(i + 3) % 4], &lines[i]));
    }
    for (k, p) in cv_distort(cam, &norm)?.into_iter().enumerate() {
        out[k] = p;
    }
    Ok(Some(out))
}

/// Total-least-squares line `(point, unit direction)`.
fn fit_line(pts: &[(f64, f64)]) -> (Vector2<f64>, Vector2<f64>) {
    let n = pts.len() as f64;
    let m = pts.iter().fold(Vector2::zeros(), |s, p| s + Vector2::new(p.0, p.1)) / n;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in pts {
        let d = Vector2::new(p.0, p.1) - m;
        sxx += d.x * d.x;
        sxy += d.x * d.y;
        syy += d.y * d.y;
    }
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    (m, Vector2::new(angle.cos(), angle.sin()))
}

/// [`fit_line`], then again without the points more than 3 median deviations off the line.
fn fit_line_robust(pts: &[(f64, f64)]) -> (Vector2<f64>, Vector2<f64>) {
    let first = fit_line(pts);
    let normal = Vector2::new(-first.1.y, first.1.x);
    let res: Vec<f64> = pts.iter().map(|p| (Vector2::new(p.0, p.1) - first.0).dot(&normal).abs()).collect();
    let mad = median(&res).max(1e-12);
    let kept: Vec<(f64, f64)> = pts.iter().zip(&res).filter(|(_, r)| **r <= 3.0 * mad).map(|(p, _)| *p).collect();
    if kept.len() >= 6 {
        fit_line(&kept)
    } else {
        first
    }
}

fn intersect(a: &(Vector2<f64>, Vector2<f64>), b: &(Vector2<f64>, Vector2<f64>)) -> (f64, f64) {
    let (p, r) = a;
    let (q, s) = b;
    let cross = r.x * s.y - r.y * s.x;
    let t = ((q.x - p.x) * s.y - (q.y - p.y) * s.x) / cross;
    let x = p + r * t;
    (x.x, x.y)
}

/// Renders camera frames without noise or vignetting and measures every well-seen tag's
/// corners against the ground truth. With `frozen`, the probe holds still during the frame.
pub fn corner_projection_error(world: &World, events: &[CameraEvent], frozen: bool) -> opencv::Result<CornerCheck> {
    let sensor = SensorOptions::clean();
    let scene = world.scene();
    let mut errors = Vec::new();
    for e in events {
        let i = e.camera;
        let t_fixed = (e.exposure_start - crate::session::SESSION_T0_NS) as f64 / crate::NS as f64;
        let moving = |t: f64| world.trajectory.pose_at(t);
        let still = |_t: f64| world.trajectory.pose_at(t_fixed);
        let probe: &(dyn Fn(f64) -> Isometry3<f64> + Sync) = if frozen { &still } else { &moving };
        let exposure = Exposure {
            start_s: t_fixed,
            line_time_s: world.calibration.cameras[["left", "right"][i]].line_time_ns as f64 / crate::NS as f64,
            exposure_s: e.exposure_ns as f64 / crate::NS as f64,
            gain: e.gain,
        };
        let frame = render_frame(&world.cameras[i], &world.rays[i], &world.t_probe_cam[i], probe, &scene, &exposure, &sensor, 1)?;
        let tags = crate::camera::project_tags(&world.cameras[i], &world.rays[i].lens, &world.t_probe_cam[i], probe, &scene, &exposure);
        for tag in tags.iter().filter(|t| t.visible.iter().all(|v| *v)) {
            let inside =
                tag.corners.iter().all(|&(u, v)| u > 8.0 && v > 8.0 && u < frame.width as f64 - 9.0 && v < frame.height as f64 - 9.0);
            if !inside {
                continue;
            }
            if let Some(found) = measure_tag(&frame, &world.cameras[i], sensor.gamma, tag, 4.5)? {
                for (f, t) in found.iter().zip(&tag.corners) {
                    errors.push(((f.0 - t.0).powi(2) + (f.1 - t.1).powi(2)).sqrt());
                }
            }
        }
    }
    Ok(CornerCheck::from_errors(errors))
}

/// One point of the speckle decorrelation curve.
#[derive(Clone, Debug)]
pub struct CorrelationPoint {
    pub elevation_mm: f64,
    pub measured: f64,
    pub predicted: f64,
}

fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma) * (x - ma);
        sbb += (y - mb) * (y - mb);
    }
    sab / (saa * sbb).sqrt()
}

/// Correlation of speckle intensity between a plane and the same plane moved `d` along its
/// normal, averaged over `bases` starting planes, against `exp(-d^2 / (2 sigma_e^2))`.
pub fn speckle_correlation(
    model: &UsModel,
    phantom: &Phantom,
    base_planes: &[Isometry3<f64>],
    distances_mm: &[f64],
) -> Vec<CorrelationPoint> {
    let margin = 12;
    let crop = |f: &[f32]| -> Vec<f64> {
        let mut v = Vec::new();
        for r in margin..model.height - margin {
            for c in margin..model.width - margin {
                let e = f[r * model.width + c] as f64;
                v.push(e * e);
            }
        }
        v
    };
    let bases: Vec<Vec<f64>> = base_planes.iter().map(|t| crop(&render_us(model, t, phantom, Content::SpeckleOnly, 0).envelope)).collect();
    distances_mm
        .iter()
        .map(|&d| {
            let mut sum = 0.0;
            for (t, base) in base_planes.iter().zip(&bases) {
                let moved = t * Isometry3::translation(0.0, 0.0, d);
                let img = crop(&render_us(model, &moved, phantom, Content::SpeckleOnly, 0).envelope);
                sum += pearson(base, &img);
            }
            CorrelationPoint { elevation_mm: d, measured: sum / base_planes.len() as f64, predicted: model.predicted_correlation(d) }
        })
        .collect()
}

/// A vessel's cut through an image: measured from the mask and predicted from the tube.
#[derive(Clone, Debug)]
pub struct MaskCheck {
    pub vessel: usize,
    pub centroid_error_mm: f64,
    pub area_mm2: f64,
    pub predicted_area_mm2: f64,
}

/// Compares a frame's vessel mask with the analytic intersection of each tube with the plane.
pub fn mask_against_phantom(mask: &[u8], model: &UsModel, phantom: &Phantom, t_board_image: &Isometry3<f64>) -> Vec<MaskCheck> {
    let [sx, sy] = model.spacing;
    let t_image_board = t_board_image.inverse();
    let mut out = Vec::new();
    for (vi, v) in phantom.vessels.iter().enumerate() {
        // Where the centreline pierces the plane: bisection on the image-frame z.
        let z_at = |x: f64| (t_image_board * Point3::from(v.centre(x).0)).z;
        let (mut lo, mut hi) = (t_board_image.translation.x - 60.0, t_board_image.translation.x + 60.0);
        if z_at(lo).signum() == z_at(hi).signum() {
            continue;
        }
        for _ in 0..80 {
            let mid = 0.5 * (lo + hi);
            if z_at(mid).signum() == z_at(lo).signum() {
                lo = mid
            } else {
                hi = mid
            }
        }
        let (c, d) = v.centre(0.5 * (lo + hi));
        let p = t_image_board * Point3::from(c);
        let (col, row) = (p.x / sx, p.y / sy);
        let edge = 4.0 / sx.min(sy);
        if col < edge || row < edge || col > model.width as f64 - edge || row > model.height as f64 - edge {
            continue;
        }
        // The cut of a tube of radius r by a plane at angle theta to its axis is an ellipse of area
        // pi r^2 / |cos theta|.
        let tangent = Vector3::new(1.0, d[0], d[1]).normalize();
        let normal = t_board_image.rotation * Vector3::z();
        let predicted_area = std::f64::consts::PI * v.radius_mm.powi(2) / tangent.dot(&normal).abs();
        // The mask's connected blob around the predicted centre (a window is enough: the two
        // arteries are millimetres apart).
        let reach = (3.0 * v.radius_mm / sx.min(sy)) as i64;
        let (mut n, mut mx, mut my) = (0.0, 0.0, 0.0);
        for r in (row as i64 - reach).max(0)..=(row as i64 + reach).min(model.height as i64 - 1) {
            for c in (col as i64 - reach).max(0)..=(col as i64 + reach).min(model.width as i64 - 1) {
                if mask[(r as usize) * model.width + c as usize] == 255 {
                    n += 1.0;
                    mx += c as f64;
                    my += r as f64;
                }
            }
        }
        if n == 0.0 {
            out.push(MaskCheck { vessel: vi, centroid_error_mm: f64::INFINITY, area_mm2: 0.0, predicted_area_mm2: predicted_area });
            continue;
        }
        let (ex, ey) = ((mx / n - col) * sx, (my / n - row) * sy);
        out.push(MaskCheck {
            vessel: vi,
            centroid_error_mm: (ex * ex + ey * ey).sqrt(),
            area_mm2: n * sx * sy,
            predicted_area_mm2: predicted_area,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn area_edge_is_exact_for_a_box_filtered_step() {
        for e in [0.0, 0.1, 0.33, 0.5, 0.77] {
            // Pixels centred at 0..7, dark (0.1) left of x = 3 + e, bright (0.9) right of it.
            let edge = 3.0 + e;
            let vals: Vec<f64> = (0..7)
                .map(|i| {
                    let cover = ((i as f64 + 0.5) - edge).clamp(0.0, 1.0);
                    0.1 + 0.8 * cover
                })
                .collect();
            assert!((edge_by_area(&vals).unwrap() - edge).abs() < 1e-12);
        }
    }

    #[test]
    fn line_fit_and_intersection() {
        let a = fit_line(&[(0.0, 1.0), (1.0, 2.0), (2.0, 3.0)]);
        let b = fit_line(&[(0.0, 3.0), (1.0, 2.0), (3.0, 0.0)]);
        let (x, y) = intersect(&a, &b);
        assert!((x - 1.0).abs() < 1e-12 && (y - 2.0).abs() < 1e-12);
    }
}
#[cfg(test)]
mod opencv_round_trip {
    use super::*;
    #[test]
    fn opencv_undistort_then_project_returns_the_pixel() {
        let cal = crate::rig::true_calibration(&crate::rig::DeviceTiming::default());
        let cam = cal.cameras["left"].pinhole();
        let pts: Vec<(f64, f64)> = (0..12).flat_map(|i| (0..9).map(move |j| (i as f64 * 58.0, j as f64 * 59.0))).collect();
        let back = cv_distort(&cam, &cv_undistort(&cam, &pts).unwrap()).unwrap();
        let worst = pts.iter().zip(&back).map(|(a, b)| ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt()).fold(0.0, f64::max);
        println!("worst {worst}");
        assert!(worst < 1e-6, "{worst}");
    }
}
