//! The image-to-probe transform from N-wire frames, as PLUS's fCal solves it.
//!
//! In each frame the three dots of an N-wire give where the image plane cut the diagonal wire:
//! the ratio of the distances from the first dot to the middle one and to the third is the
//! fraction of the way along the diagonal between its two (imaginary) crossings with the
//! parallel wires. That point is known in the phantom's frame, hence in the probe's through the
//! tracked pose and the phantom's registration; with its pixel position it makes one equation per
//! probe axis. The image-to-probe matrix is then the affine least-squares fit of probe points to
//! pixels (scale, rotation and translation, the two pixel axes free), each probe axis fitted on
//! its own, dropping points whose residual is 3 standard deviations from the mean and fitting
//! again until none is; the third column is the unit normal of the first two, scaled to their mean
//! length. This is PLUS's linear method (`vtkPlusProbeCalibrationAlgo`), so a PLUS user gets the
//! same transform from the same points; its errors are reported as PLUS reports them (3-D: each
//! middle point's distance from its projection, mean and standard deviation of the best 95 %).
//!
//! Pixel coordinates are PLUS's: x along the row, y down the rows, pixel centres at whole numbers,
//! frames in MF orientation.

use nalgebra::{DMatrix, DVector, Matrix4, Point3, Vector3};

use super::phantom::{NWire, Phantom};
use crate::CalibError;

/// One segmented frame: three pixel positions per N-wire in the phantom's order (first wire,
/// diagonal, third wire), and where the phantom was relative to the probe.
#[derive(Clone, Debug)]
pub struct NWireFrame {
    pub points_px: Vec<[f64; 2]>,
    /// Phantom to probe (`T_probe_phantom`): the tracked probe pose and the phantom's
    /// registration, `inverse(T_reference_probe) * T_reference_phantom`.
    pub t_probe_phantom: Matrix4<f64>,
}

/// A middle-wire crossing: its pixel and where the wires put it in the probe's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MiddlePoint {
    pub pixel: [f64; 2],
    pub probe_mm: Point3<f64>,
}

/// PLUS's figures of an error list: the mean, standard deviation and largest value of the best
/// 95 % of the errors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorStatistics {
    pub mean: f64,
    pub stdev: f64,
    pub max: f64,
    pub count: usize,
}

/// An N-wire calibration.
#[derive(Clone, Debug)]
pub struct NWireCalibration {
    /// Image pixels (x, y, 0, 1) to probe mm, PLUS's `ImageToProbe`.
    pub image_to_probe: Matrix4<f64>,
    /// The lengths of its first two columns: mm per pixel along x and y.
    pub pixel_spacing_mm: [f64; 2],
    /// The angle between the image axes in the probe's frame, degrees (90 for a true image).
    pub axes_angle_deg: f64,
    /// Middle points used (frames times N-wires) and those each axis's fit dropped as outliers.
    pub points: usize,
    pub outliers: [usize; 3],
    /// 3-D reprojection error of the points the fit was made from, mm.
    pub error_3d: ErrorStatistics,
}

/// PLUS's smallest number of frames to calibrate from.
pub const MIN_FRAMES: usize = 10;
/// PLUS stops dropping outliers before fewer than this many equations remain.
const MIN_EQUATIONS: usize = 8;
/// Share of the errors PLUS's error figures keep.
const ERROR_CONFIDENCE: f64 = 0.95;

/// Where the diagonal of an N-wire crosses the lines of its two parallel wires (PLUS's
/// `IntersectPosW12` and `IntersectPosW32`), or why the N-wire has none.
pub fn diagonal_crossings(nwire: &NWire) -> Result<[Point3<f64>; 2], String> {
    let [w1, w2, w3] = &nwire.wires;
    let d1 = w1.back - w1.front;
    let d3 = w3.back - w3.front;
    if d1.cross(&d3).norm() > 1e-3 * d1.norm() * d3.norm() {
        return Err(format!("wires {} and {} are not parallel", w1.name, w3.name));
    }
    let cross = |a: &super::phantom::Wire| -> Result<Point3<f64>, String> {
        closest_point_on_first(a.front, a.back, w2.front, w2.back).ok_or_else(|| format!("wires {} and {} do not cross", a.name, w2.name))
    };
    Ok([cross(w1)?, cross(w3)?])
}

/// The point of line (a0, a1) nearest line (b0, b1), if the two lines cross.
fn closest_point_on_first(a0: Point3<f64>, a1: Point3<f64>, b0: Point3<f64>, b1: Point3<f64>) -> Option<Point3<f64>> {
    let (u, v, w) = (a1 - a0, b1 - b0, a0 - b0);
    let (a, b, c, d, e) = (u.dot(&u), u.dot(&v), v.dot(&v), u.dot(&w), v.dot(&w));
    let det = a * c - b * b;
    if det.abs() <= 1e-12 * a * c {
        return None;
    }
    let s = (b * e - c * d) / det;
    let t = (a * e - b * d) / det;
    let (pa, pb) = (a0 + u * s, b0 + v * t);
    // PLUS accepts the crossing when the lines pass within 1e-3 mm.
    ((pa - pb).norm() <= 1e-3).then_some(pa)
}

/// Each N-wire's middle crossing of a frame, in the probe's frame.
pub fn middle_points(phantom: &Phantom, frame: &NWireFrame) -> Result<Vec<MiddlePoint>, String> {
    if frame.points_px.len() != 3 * phantom.patterns.len() {
        return Err(format!(
            "{} points, the phantom's {} N-wires need {}",
            frame.points_px.len(),
            phantom.patterns.len(),
            3 * phantom.patterns.len()
        ));
    }
    phantom
        .patterns
        .iter()
        .enumerate()
        .map(|(k, nwire)| {
            let [w12, w32] = diagonal_crossings(nwire)?;
            let [p1, p2, p3] = [0, 1, 2].map(|j| Vector3::new(frame.points_px[3 * k + j][0], frame.points_px[3 * k + j][1], 0.0));
            let across = (p3 - p1).norm();
            if across == 0.0 {
                return Err(format!("N-wire {}: its outer dots coincide", k + 1));
            }
            let alpha = (p2 - p1).norm() / across;
            let in_phantom = w12 + (w32 - w12) * alpha;
            let probe = frame.t_probe_phantom * in_phantom.to_homogeneous();
            Ok(MiddlePoint { pixel: [p2.x, p2.y], probe_mm: Point3::new(probe.x, probe.y, probe.z) })
        })
        .collect()
}

/// Fits `b ~ A x` by least squares, dropping rows whose residual is 3 standard deviations or more
/// from the mean residual and fitting again until none is (PLUS's `LSQRMinimize`). Returns the
/// solution and how many rows were dropped.
fn fit_dropping_outliers(rows: &[[f64; 3]], b: &[f64]) -> Result<(Vector3<f64>, usize), String> {
    let mut keep: Vec<usize> = (0..rows.len()).collect();
    loop {
        if keep.len() <= MIN_EQUATIONS {
            return Err(format!("{} points left after dropping outliers, more than {MIN_EQUATIONS} needed", keep.len()));
        }
        let a = DMatrix::from_fn(keep.len(), 3, |i, j| rows[keep[i]][j]);
        let bb = DVector::from_iterator(keep.len(), keep.iter().map(|&i| b[i]));
        let x = a.clone().svd(true, true).solve(&bb, 1e-12).map_err(|e| e.to_string())?;
        let x = Vector3::new(x[0], x[1], x[2]);
        let residual: Vec<f64> = keep.iter().map(|&i| Vector3::from(rows[i]).dot(&x) - b[i]).collect();
        let n = residual.len() as f64;
        let mean = residual.iter().sum::<f64>() / n;
        let stdev = (residual.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / n).sqrt();
        let before = keep.len();
        // Residuals all equal (exact data) leave nothing to drop; PLUS's strict test would drop all.
        if stdev == 0.0 {
            return Ok((x, rows.len() - before));
        }
        let kept: Vec<usize> = keep.iter().zip(&residual).filter(|(_, r)| (*r - mean).abs() < 3.0 * stdev).map(|(&i, _)| i).collect();
        if kept.len() == before {
            return Ok((x, rows.len() - before));
        }
        keep = kept;
    }
}

/// PLUS's error figures of a list: sorted, the best 95 % (rounded) kept.
pub fn error_statistics(errors: &[f64]) -> ErrorStatistics {
    let mut sorted = errors.to_vec();
    sorted.sort_by(f64::total_cmp);
    sorted.truncate((sorted.len() as f64 * ERROR_CONFIDENCE).round() as usize);
    if sorted.is_empty() {
        return ErrorStatistics { mean: f64::NAN, stdev: f64::NAN, max: f64::NAN, count: 0 };
    }
    let n = sorted.len() as f64;
    let mean = sorted.iter().sum::<f64>() / n;
    let stdev = (sorted.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / n).sqrt();
    ErrorStatistics { mean, stdev, max: sorted[sorted.len() - 1], count: sorted.len() }
}

/// Each middle point's distance (mm) from where `image_to_probe` puts its pixel.
pub fn reprojection_errors_3d(image_to_probe: &Matrix4<f64>, points: &[MiddlePoint]) -> Vec<f64> {
    points
        .iter()
        .map(|p| {
            let q = image_to_probe * nalgebra::Vector4::new(p.pixel[0], p.pixel[1], 0.0, 1.0);
            (Point3::new(q.x, q.y, q.z) - p.probe_mm).norm()
        })
        .collect()
}

/// The image-to-probe transform from segmented N-wire frames.
pub fn calibrate_nwire(phantom: &Phantom, frames: &[NWireFrame]) -> Result<NWireCalibration, CalibError> {
    if frames.len() < MIN_FRAMES {
        return Err(CalibError::NoTarget {
            what: format!(
                "{} frames with the phantom's wires found, at least {MIN_FRAMES} needed: scan the phantom from more positions",
                frames.len()
            ),
        });
    }
    let points: Vec<MiddlePoint> = frames
        .iter()
        .enumerate()
        .map(|(k, f)| middle_points(phantom, f).map_err(|e| CalibError::Solve(format!("frame {k}: {e}"))))
        .collect::<Result<Vec<_>, _>>()?
        .into_iter()
        .flatten()
        .collect();
    let rows: Vec<[f64; 3]> = points.iter().map(|p| [p.pixel[0], p.pixel[1], 1.0]).collect();
    let mut m = Matrix4::identity();
    let mut outliers = [0; 3];
    for axis in 0..3 {
        let b: Vec<f64> = points.iter().map(|p| p.probe_mm[axis]).collect();
        let (x, dropped) =
            fit_dropping_outliers(&rows, &b).map_err(|e| CalibError::Solve(format!("image-to-probe, probe axis {axis}: {e}")))?;
        m[(axis, 0)] = x[0];
        m[(axis, 1)] = x[1];
        m[(axis, 2)] = 0.0;
        m[(axis, 3)] = x[2];
        outliers[axis] = dropped;
    }
    let ex: Vector3<f64> = m.fixed_view::<3, 1>(0, 0).into();
    let ey: Vector3<f64> = m.fixed_view::<3, 1>(0, 1).into();
    if ex.cross(&ey).norm() == 0.0 {
        return Err(CalibError::Solve("image-to-probe: the image axes came out parallel: the frames do not span the image".into()));
    }
    crate::plus_device_set::complete_z_column(&mut m);
    let axes_angle_deg = (ex.dot(&ey) / (ex.norm() * ey.norm())).clamp(-1.0, 1.0).acos().to_degrees();
    let error_3d = error_statistics(&reprojection_errors_3d(&m, &points));
    Ok(NWireCalibration {
        image_to_probe: m,
        pixel_spacing_mm: [ex.norm(), ey.norm()],
        axes_angle_deg,
        points: points.len(),
        outliers,
        error_3d,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nwire::phantom::PhantomSetup;

    /// Frames of a known image-to-probe seen from known probe poses give it back, and the
    /// middle crossings land on the diagonal wire.
    #[test]
    fn synthetic_frames_give_the_transform_back() {
        let phantom = PhantomSetup::named_or_file("fcal2").unwrap().phantom;
        let truth = {
            let r = nalgebra::Rotation3::from_euler_angles(0.1, -0.05, 0.2);
            let mut m = Matrix4::identity();
            m.fixed_view_mut::<3, 1>(0, 0).copy_from(&(r * Vector3::x() * 0.08));
            m.fixed_view_mut::<3, 1>(0, 1).copy_from(&(r * Vector3::y() * 0.09));
            m.fixed_view_mut::<3, 1>(0, 2).copy_from(&(r * Vector3::z() * 0.085));
            m.fixed_view_mut::<3, 1>(0, 3).copy_from(&Vector3::new(5.0, -20.0, 3.0));
            m
        };
        let mut frames = Vec::new();
        for k in 0..30 {
            let t = k as f64 / 29.0;
            // The image plane (probe's x-y) placed across the wires, moving along them.
            let pose = nalgebra::Isometry3::from_parts(
                nalgebra::Translation3::new(10.0 + 6.0 * t, 8.0 + 25.0 * t, 30.0 - 4.0 * t),
                nalgebra::UnitQuaternion::from_euler_angles(std::f64::consts::FRAC_PI_2 + 0.1 * (t - 0.5), 0.05 * t, 0.0),
            );
            let t_phantom_probe = pose.to_homogeneous();
            let t_probe_phantom = t_phantom_probe.try_inverse().unwrap();
            let image_to_phantom = t_phantom_probe * truth;
            let plane_normal = image_to_phantom.fixed_view::<3, 1>(0, 2).normalize();
            let plane_point = Point3::from(image_to_phantom.fixed_view::<3, 1>(0, 3).into_owned());
            let phantom_to_image = image_to_phantom.try_inverse().unwrap();
            let mut points_px = Vec::new();
            for nwire in &phantom.patterns {
                for w in &nwire.wires {
                    let d = w.back - w.front;
                    let s = (plane_point - w.front).dot(&plane_normal) / d.dot(&plane_normal);
                    let hit = phantom_to_image * (w.front + d * s).to_homogeneous();
                    points_px.push([hit.x, hit.y]);
                }
            }
            frames.push(NWireFrame { points_px, t_probe_phantom });
        }
        let cal = calibrate_nwire(&phantom, &frames).unwrap();
        assert!((cal.image_to_probe - truth).abs().max() < 1e-6, "{}\n{}", cal.image_to_probe, truth);
        assert!(cal.error_3d.mean < 1e-6, "{:?}", cal.error_3d);
        assert!((cal.pixel_spacing_mm[1] - 0.09).abs() < 1e-9);
        // Ten frames are needed, as PLUS asks.
        assert!(matches!(calibrate_nwire(&phantom, &frames[..9]), Err(CalibError::NoTarget { .. })));
    }

    #[test]
    fn outliers_are_dropped_as_plus_drops_them() {
        let rows: Vec<[f64; 3]> = (0..40).map(|i| [i as f64, (i * 7 % 11) as f64, 1.0]).collect();
        let mut b: Vec<f64> = rows.iter().map(|r| 0.5 * r[0] - 0.25 * r[1] + 3.0 + 0.01 * ((r[0] * 1.7).sin())).collect();
        b[17] += 5.0;
        let (x, dropped) = fit_dropping_outliers(&rows, &b).unwrap();
        assert_eq!(dropped, 1);
        assert!((x - Vector3::new(0.5, -0.25, 3.0)).norm() < 0.01, "{x}");
    }
}
