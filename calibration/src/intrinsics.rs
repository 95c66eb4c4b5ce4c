//! Camera intrinsics from still board views: OpenCV's calibrateCamera (plumb_bob, or the
//! rational model), with the views chosen for coverage and tilt, views that fit badly rejected,
//! and the parameters' standard deviations.
//!
//! Focal length is only observable through views of the board at an angle, distortion only
//! through corners near the image's edges; the coverage report names the image regions and the
//! tilts a recording lacks, and a recording whose views are all alike is refused.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use opencv::core::{Mat, Point2f, Point3f, Size, TermCriteria, Vector};
use opencv::prelude::*;
use sonotrack_shared::camera::PinholeCamera;
use sonotrack_shared::stats::{median, median_in_place};

use crate::views::BoardView;
use crate::CalibError;

/// The lens model fitted.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
pub enum DistortionModel {
    /// k1 k2 p1 p2 k3 (what calibration.toml and the edge use).
    #[value(name = "plumb_bob")]
    PlumbBob,
    /// k1 k2 p1 p2 k3 k4 k5 k6 (OpenCV's rational model, for lenses plumb_bob cannot follow).
    #[value(name = "rational")]
    Rational,
}

impl DistortionModel {
    fn coefficient_count(self) -> usize {
        match self {
            DistortionModel::PlumbBob => 5,
            DistortionModel::Rational => 8,
        }
    }
}

#[derive(Clone, Copy, Debug)]
pub struct IntrinsicsOptions {
    pub model: DistortionModel,
    /// At most this many views go into the fit (chosen for tilt and coverage).
    pub max_views: usize,
    /// Fewer usable views than this is an error.
    pub min_views: usize,
    /// A view needs at least this many tags.
    pub min_tags: usize,
    /// A view whose RMS exceeds this many times the median view's is rejected.
    pub outlier_factor: f64,
}

impl Default for IntrinsicsOptions {
    fn default() -> Self {
        IntrinsicsOptions { model: DistortionModel::PlumbBob, max_views: 40, min_views: 10, min_tags: 6, outlier_factor: 3.0 }
    }
}

/// One view's part in the fit.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ViewResidual {
    pub sequence: u32,
    pub tags: usize,
    pub rms_px: f64,
    /// Angle between the board's normal and the optical axis, degrees.
    pub tilt_deg: f64,
    pub used: bool,
    /// Left out for fitting badly (rather than for adding little to the views chosen).
    pub rejected: bool,
}

/// Which parts of the image and which tilts the views cover.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Coverage {
    /// Views with corners in each cell of a 4x4 grid over the image (rows top to bottom).
    pub grid: [[usize; 4]; 4],
    pub missing_regions: Vec<String>,
    /// Largest angle between two views' board normals, degrees.
    pub tilt_spread_deg: f64,
    pub missing_tilts: Vec<String>,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct IntrinsicsResult {
    pub intrinsics: PinholeCamera,
    /// Standard deviations of fx fy cx cy and the distortion coefficients (OpenCV's order).
    pub std_dev: Vec<f64>,
    /// Corner reprojection RMS over the views used, px.
    pub rms_px: f64,
    pub views: Vec<ViewResidual>,
    pub coverage: Coverage,
    /// `T_cam_board` of every view used, in the order of `views` that are used.
    #[serde(skip)]
    pub poses: Vec<Isometry3<f64>>,
}

const REGION_ROWS: [&str; 4] = ["top", "upper middle", "lower middle", "bottom"];
const REGION_COLS: [&str; 4] = ["left", "centre-left", "centre-right", "right"];

fn to_cv(views: &[&BoardView]) -> (Vector<Vector<Point3f>>, Vector<Vector<Point2f>>) {
    let obj = views.iter().map(|v| v.board_points.iter().map(|p| Point3f::new(p.x as f32, p.y as f32, p.z as f32)).collect()).collect();
    let img = views.iter().map(|v| v.image_points.iter().map(|p| Point2f::new(p[0] as f32, p[1] as f32)).collect()).collect();
    (obj, img)
}

fn pose_of(rvec: &Mat, tvec: &Mat) -> Result<Isometry3<f64>, CalibError> {
    let r = Vector3::new(*rvec.at::<f64>(0)?, *rvec.at::<f64>(1)?, *rvec.at::<f64>(2)?);
    let t = Vector3::new(*tvec.at::<f64>(0)?, *tvec.at::<f64>(1)?, *tvec.at::<f64>(2)?);
    Ok(Isometry3::from_parts(Translation3::from(t), UnitQuaternion::from_scaled_axis(r)))
}

/// Board normal in the camera frame.
fn normal(t_cam_board: &Isometry3<f64>) -> Vector3<f64> {
    t_cam_board.rotation * Vector3::z()
}

struct Fit {
    intrinsics: PinholeCamera,
    std_dev: Vec<f64>,
    rms_px: f64,
    per_view_rms: Vec<f64>,
    poses: Vec<Isometry3<f64>>,
}

fn fit(views: &[&BoardView], width: u32, height: u32, guess: Option<&PinholeCamera>, model: DistortionModel) -> Result<Fit, CalibError> {
    let (obj, img) = to_cv(views);
    let mut k = Mat::eye(3, 3, opencv::core::CV_64F)?.to_mat()?;
    let n = model.coefficient_count();
    let mut d = Mat::zeros(1, n as i32, opencv::core::CV_64F)?.to_mat()?;
    let mut flags = 0;
    if let Some(g) = guess {
        *k.at_2d_mut::<f64>(0, 0)? = g.fx;
        *k.at_2d_mut::<f64>(1, 1)? = g.fy;
        *k.at_2d_mut::<f64>(0, 2)? = g.cx;
        *k.at_2d_mut::<f64>(1, 2)? = g.cy;
        for (i, c) in g.d.iter().enumerate() {
            *d.at_2d_mut::<f64>(0, i as i32)? = *c;
        }
        flags |= opencv::calib3d::CALIB_USE_INTRINSIC_GUESS;
    }
    if model == DistortionModel::Rational {
        flags |= opencv::calib3d::CALIB_RATIONAL_MODEL;
    }
    let (mut rvecs, mut tvecs) = (Vector::<Mat>::new(), Vector::<Mat>::new());
    let (mut std_in, mut std_ex, mut per_view) = (Mat::default(), Mat::default(), Mat::default());
    let criteria = TermCriteria::new(opencv::core::TermCriteria_COUNT + opencv::core::TermCriteria_EPS, 100, 1e-12)?;
    let rms = opencv::calib3d::calibrate_camera_extended(
        &obj,
        &img,
        Size::new(width as i32, height as i32),
        &mut k,
        &mut d,
        &mut rvecs,
        &mut tvecs,
        &mut std_in,
        &mut std_ex,
        &mut per_view,
        flags,
        criteria,
    )?;
    let dist: Vec<f64> = (0..n).map(|i| d.at::<f64>(i as i32).copied()).collect::<Result<_, _>>()?;
    let std_all: Vec<f64> = (0..std_in.rows()).map(|i| std_in.at::<f64>(i).copied()).collect::<Result<_, _>>()?;
    // OpenCV lists fx fy cx cy k1 k2 p1 p2 k3 k4 k5 k6 s1..s4 tx ty: keep the fitted ones.
    let std_dev = std_all.into_iter().take(4 + n).collect();
    let per_view_rms = (0..per_view.rows()).map(|i| per_view.at::<f64>(i).copied()).collect::<Result<_, _>>()?;
    let poses = rvecs.iter().zip(tvecs.iter()).map(|(r, t)| pose_of(&r, &t)).collect::<Result<_, _>>()?;
    Ok(Fit {
        intrinsics: PinholeCamera {
            width,
            height,
            fx: *k.at_2d::<f64>(0, 0)?,
            fy: *k.at_2d::<f64>(1, 1)?,
            cx: *k.at_2d::<f64>(0, 2)?,
            cy: *k.at_2d::<f64>(1, 2)?,
            d: [dist[0], dist[1], dist[2], dist[3], dist[4]],
            rational: (model == DistortionModel::Rational).then(|| [dist[5], dist[6], dist[7]]),
        },
        std_dev,
        rms_px: rms,
        per_view_rms,
        poses,
    })
}

/// `T_cam_board` of a view through known intrinsics (OpenCV's iterative PnP).
pub fn solve_pnp(view: &BoardView, k: &PinholeCamera) -> Result<Isometry3<f64>, CalibError> {
    let (obj, img) = to_cv(&[view]);
    let mut km = Mat::eye(3, 3, opencv::core::CV_64F)?.to_mat()?;
    *km.at_2d_mut::<f64>(0, 0)? = k.fx;
    *km.at_2d_mut::<f64>(1, 1)? = k.fy;
    *km.at_2d_mut::<f64>(0, 2)? = k.cx;
    *km.at_2d_mut::<f64>(1, 2)? = k.cy;
    let (coefficients, n) = k.coefficients();
    let d = Mat::from_slice(&coefficients[..n])?.try_clone()?;
    let (mut r, mut t) = (Mat::default(), Mat::default());
    opencv::calib3d::solve_pnp(&obj.get(0)?, &img.get(0)?, &km, &d, &mut r, &mut t, false, opencv::calib3d::SOLVEPNP_ITERATIVE)?;
    pose_of(&r, &t)
}

fn coverage(views: &[&BoardView], poses: &[Isometry3<f64>], width: u32, height: u32) -> Coverage {
    let mut grid = [[0usize; 4]; 4];
    for v in views {
        let mut counts = [[0usize; 4]; 4];
        for p in &v.image_points {
            let c = ((p[0] / width as f64 * 4.0).floor() as i64).clamp(0, 3) as usize;
            let r = ((p[1] / height as f64 * 4.0).floor() as i64).clamp(0, 3) as usize;
            counts[r][c] += 1;
        }
        for r in 0..4 {
            for c in 0..4 {
                grid[r][c] += usize::from(counts[r][c] >= 4);
            }
        }
    }
    let mut missing_regions = Vec::new();
    for r in 0..4 {
        for c in 0..4 {
            if grid[r][c] < 2 {
                missing_regions.push(format!("{} {}", REGION_ROWS[r], REGION_COLS[c]));
            }
        }
    }
    let normals: Vec<Vector3<f64>> = poses.iter().map(normal).collect();
    let mut spread: f64 = 0.0;
    for a in &normals {
        for b in &normals {
            spread = spread.max(a.angle(b).to_degrees());
        }
    }
    // Tilt directions: which way the board's normal leans from the optical axis.
    let mut missing_tilts = Vec::new();
    for (name, axis, sign) in
        [("board turned left", 0, -1.0), ("board turned right", 0, 1.0), ("board turned up", 1, -1.0), ("board turned down", 1, 1.0)]
    {
        let n = normals.iter().filter(|n| sign * (n[axis] / n.z.abs()).atan().to_degrees() > 15.0).count();
        if n < 2 {
            missing_tilts.push(format!("{name} by more than 15 degrees ({n} views)"));
        }
    }
    Coverage { grid, missing_regions, tilt_spread_deg: spread, missing_tilts }
}

/// Chooses up to `max` views, greedily farthest apart in board normal (tilt) and in where the
/// board's corners fall in the image; the first is the most frontal view.
fn select(views: &[&BoardView], normals: &[Vector3<f64>], width: u32, height: u32, max: usize) -> Vec<usize> {
    if views.len() <= max {
        return (0..views.len()).collect();
    }
    let centre = |v: &BoardView| {
        let n = v.image_points.len() as f64;
        let (sx, sy) = v.image_points.iter().fold((0.0, 0.0), |a, p| (a.0 + p[0], a.1 + p[1]));
        (sx / n / width as f64, sy / n / height as f64)
    };
    let feature: Vec<[f64; 4]> = views
        .iter()
        .zip(normals)
        .map(|(v, n)| {
            let (cx, cy) = centre(v);
            // A radian of tilt weighs like the board's centre crossing the whole image.
            [n.x / n.z.abs(), n.y / n.z.abs(), cx, cy]
        })
        .collect();
    let dist = |a: &[f64; 4], b: &[f64; 4]| a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>();
    let first =
        (0..views.len()).min_by(|&a, &b| feature[a][0].hypot(feature[a][1]).total_cmp(&feature[b][0].hypot(feature[b][1]))).unwrap();
    let mut chosen = vec![first];
    let mut nearest: Vec<f64> = feature.iter().map(|f| dist(f, &feature[first])).collect();
    while chosen.len() < max {
        let next = (0..views.len()).max_by(|&a, &b| nearest[a].total_cmp(&nearest[b])).unwrap();
        chosen.push(next);
        for i in 0..views.len() {
            nearest[i] = nearest[i].min(dist(&feature[i], &feature[next]));
        }
    }
    chosen.sort_unstable();
    chosen
}

/// A fit as the next fit's start: OpenCV takes a guess of plumb_bob's coefficients only, so a
/// rational fit starts afresh each time.
fn plumb_bob_guess(k: &PinholeCamera) -> Option<PinholeCamera> {
    k.rational.is_none().then(|| k.clone())
}

/// Calibrates one camera from its still board views. `guess` (the holder's design values, say)
/// starts the fit; without it OpenCV starts from the views' homographies.
pub fn calibrate(
    camera: &str,
    views: &[BoardView],
    width: u32,
    height: u32,
    guess: Option<&PinholeCamera>,
    opts: &IntrinsicsOptions,
) -> Result<IntrinsicsResult, CalibError> {
    let usable: Vec<&BoardView> = views.iter().filter(|v| v.tag_ids.len() >= opts.min_tags).collect();
    if usable.len() < opts.min_views {
        return Err(CalibError::TooFewViews { camera: camera.into(), found: usable.len(), needed: opts.min_views });
    }
    // A first fit on views spread through the recording gives every view's tilt.
    let step = usable.len().div_ceil(opts.max_views);
    let sample: Vec<&BoardView> = usable.iter().step_by(step).copied().collect();
    let first = fit(&sample, width, height, guess, opts.model)?;
    let normals: Vec<Vector3<f64>> =
        usable.iter().map(|v| solve_pnp(v, &first.intrinsics).map(|p| normal(&p))).collect::<Result<_, _>>()?;
    let mut spread: f64 = 0.0;
    for a in &normals {
        for b in &normals {
            spread = spread.max(a.angle(b).to_degrees());
        }
    }
    if spread < 10.0 {
        return Err(CalibError::ViewsAlike {
            camera: camera.into(),
            what: format!("the board's tilt varies by {spread:.1} degrees over {} views, at least 10 needed", usable.len()),
        });
    }
    let mut chosen: Vec<usize> = select(&usable, &normals, width, height, opts.max_views);
    let mut rejected: Vec<usize> = Vec::new();
    let mut current = plumb_bob_guess(&first.intrinsics);
    // Tags whose corners the detector placed badly (half hidden, blurred, at a grazing angle)
    // are dropped from their views after a first fit of the chosen views.
    let mut pruned: Vec<BoardView> = usable.iter().map(|v| (*v).clone()).collect();
    {
        let subset: Vec<&BoardView> = chosen.iter().map(|&i| &pruned[i]).collect();
        let f = fit(&subset, width, height, current.as_ref().or(guess), opts.model)?;
        let residual = |v: &BoardView, pose: &Isometry3<f64>, k: usize| {
            let p = pose * v.board_points[k];
            f.intrinsics.project(&p).map_or(f64::INFINITY, |(u, w)| (u - v.image_points[k][0]).hypot(w - v.image_points[k][1]))
        };
        let mut all: Vec<f64> =
            subset.iter().zip(&f.poses).flat_map(|(v, pose)| (0..v.corner_count()).map(move |k| residual(v, pose, k))).collect();
        let limit = (opts.outlier_factor * median_in_place(&mut all)).max(0.3);
        let mut dropped = 0;
        for (&i, pose) in chosen.iter().zip(&f.poses) {
            let v = &pruned[i];
            let keep: Vec<usize> = (0..v.tag_ids.len()).filter(|&t| (0..4).all(|c| residual(v, pose, 4 * t + c) <= limit)).collect();
            dropped += v.tag_ids.len() - keep.len();
            pruned[i] = v.keep_tags(&keep);
        }
        tracing::info!(camera, dropped, limit_px = limit, "tags with a corner off the fit dropped");
        chosen.retain(|&i| pruned[i].tag_ids.len() >= opts.min_tags);
        current = plumb_bob_guess(&f.intrinsics);
    }
    let usable: Vec<&BoardView> = pruned.iter().collect();
    let result = loop {
        let subset: Vec<&BoardView> = chosen.iter().map(|&i| usable[i]).collect();
        let f = fit(&subset, width, height, current.as_ref().or(guess), opts.model)?;
        let limit = opts.outlier_factor * median(&f.per_view_rms);
        let bad: Vec<usize> = chosen.iter().zip(&f.per_view_rms).filter(|(_, &r)| r > limit).map(|(&i, _)| i).collect();
        if bad.is_empty() || chosen.len() - bad.len() < opts.min_views {
            break (f, subset);
        }
        tracing::info!(camera, rejected = bad.len(), limit_px = limit, "views fit badly; refitting without them");
        rejected.extend(&bad);
        chosen.retain(|i| !bad.contains(i));
        current = plumb_bob_guess(&f.intrinsics);
    };
    let (f, subset) = result;
    let mut residuals = Vec::new();
    let mut k = 0;
    for (i, v) in usable.iter().enumerate() {
        let used = chosen.contains(&i);
        let (rms_px, tilt_deg) = if used {
            let r = (f.per_view_rms[k], normal(&f.poses[k]).angle(&Vector3::z()).to_degrees());
            k += 1;
            r
        } else {
            (f64::NAN, normals[i].angle(&Vector3::z()).to_degrees())
        };
        residuals.push(ViewResidual {
            sequence: v.sequence,
            tags: v.tag_ids.len(),
            rms_px,
            tilt_deg,
            used,
            rejected: rejected.contains(&i),
        });
    }
    let coverage = coverage(&subset, &f.poses, width, height);
    Ok(IntrinsicsResult { intrinsics: f.intrinsics, std_dev: f.std_dev, rms_px: f.rms_px, views: residuals, coverage, poses: f.poses })
}
