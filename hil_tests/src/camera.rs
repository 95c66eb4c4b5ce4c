//! The cameras: the board seen through a distorted pinhole (OpenCV's plumb_bob model), with a
//! rolling shutter (each row exposed at its own time), motion blur integrated over the exposure,
//! anti-aliasing, vignetting, a slowly drifting exposure, shot and read noise, a gamma curve, and
//! the forearm and the scanning hand hiding part of the board. Ground-truth corners come from the
//! same geometry, each at the time its own row was exposed. The realistic profile adds a board
//! that is not flat nor printed to scale, a lens with distortion beyond plumb_bob and a fixed
//! focus, a lamp whose glare the glossy print reflects and under which the hand casts a shadow,
//! and less light (so more noise).

use nalgebra::{Isometry3, Matrix3, Matrix4, Point3, Vector3, Vector4};
use sonotrack_shared::camera::PinholeCamera;

use crate::phantom::{value_noise, Phantom};
use crate::realism::PrintedBoard;
use crate::rng::hash;
use crate::tags::TagBitmaps;

/// A real lens beyond the pinhole model the software calibrates: a thin-prism term (OpenCV's
/// s1, s3) that plumb_bob cannot represent, and a fixed focus.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Lens {
    /// Thin-prism coefficients `(s1, s3)`: `x_d += s1 r^2`, `y_d += s3 r^2` in normalised coordinates.
    pub prism: (f64, f64),
    /// Focus distance, mm; 0 for a lens sharp at every depth.
    pub focus_mm: f64,
    /// Entrance pupil diameter, mm.
    pub aperture_mm: f64,
    /// The lens's own blur in focus, 1 sigma, px.
    pub blur_px: f64,
}

impl Lens {
    /// Pixel of camera point `p` through the true lens.
    pub fn project(&self, cam: &PinholeCamera, p: &Point3<f64>) -> Option<(f64, f64)> {
        let (u, v) = cam.project(p)?;
        let (x, y) = (p.x / p.z, p.y / p.z);
        let r2 = x * x + y * y;
        Some((u + cam.fx * self.prism.0 * r2, v + cam.fy * self.prism.1 * r2))
    }

    /// Normalised ray of pixel `(u, v)` through the true lens.
    pub fn undistort(&self, cam: &PinholeCamera, u: f64, v: f64) -> (f64, f64) {
        let mut xy = cam.undistort(u, v);
        if self.prism != (0.0, 0.0) {
            // The prism term shifts a pixel by at most a few px and changes slowly with position:
            // each fixed-point step shrinks the error about a hundredfold.
            for _ in 0..3 {
                let r2 = xy.0 * xy.0 + xy.1 * xy.1;
                xy = cam.undistort(u - cam.fx * self.prism.0 * r2, v - cam.fy * self.prism.1 * r2);
            }
        }
        xy
    }

    /// Blur (1 sigma, px) of a point `depth_mm` in front of the camera: the lens's own, and the
    /// circle of confusion of diameter `f_px * aperture * |1/depth - 1/focus|` (a disk of
    /// diameter c has sigma c/4).
    pub fn blur_at(&self, f_px: f64, depth_mm: f64) -> f64 {
        let coc = if self.focus_mm > 0.0 && depth_mm > 0.0 {
            f_px * self.aperture_mm * (1.0 / depth_mm - 1.0 / self.focus_mm).abs()
        } else {
            0.0
        };
        (self.blur_px * self.blur_px + coc * coc / 16.0).sqrt()
    }
}

/// The room's lamp: the glossy print reflects it (glare) and the hand shades the board from it.
#[derive(Clone, Debug)]
pub struct Light {
    /// Board frame, mm (negative z: above the board).
    pub position: Point3<f64>,
    /// Peak radiance the specular reflection adds, and its lobe (1 sigma, rad).
    pub glare: f64,
    pub lobe_rad: f64,
    /// Fraction of the board's light the shadow takes, and the penumbra's half width, mm.
    pub shadow: f64,
    pub penumbra_mm: f64,
}

/// Sub-pixel sample offsets: an n-rooks pattern, so edges of any direction see `samples` levels.
pub fn sample_offsets(samples: usize) -> Vec<(f64, f64, f64)> {
    let (px, pt) = match samples {
        1 => (0, 0),
        4 => (3, 1),
        16 => (5, 11),
        64 => (29, 37),
        n => panic!("unsupported sample count {n}"),
    };
    (0..samples)
        .map(|k| {
            let s = samples as f64;
            let y = ((k * px) % samples) as f64;
            let t = ((k * pt + samples / 2) % samples) as f64;
            if samples == 1 {
                (0.0, 0.0, 0.5)
            } else {
                ((k as f64 + 0.5) / s - 0.5, (y + 0.5) / s - 0.5, (t + 0.5) / s)
            }
        })
        .collect()
}

/// Normalised ray directions for every pixel and sample, computed once per camera.
pub struct RayMap {
    pub samples: usize,
    pub lens: Lens,
    offsets: Vec<(f64, f64, f64)>,
    /// `[x, y]` normalised, index `(row * width + col) * samples + k`.
    rays: Vec<[f32; 2]>,
    /// Vignetting gain per pixel.
    vignette: Vec<f32>,
}

impl RayMap {
    pub fn new(cam: &PinholeCamera, samples: usize, lens: &Lens) -> Self {
        let offsets = sample_offsets(samples);
        let (w, h) = (cam.width as usize, cam.height as usize);
        let mut rays = vec![[0f32; 2]; w * h * samples];
        let mut vignette = vec![0f32; w * h];
        let half_diag = ((w * w + h * h) as f64).sqrt() / 2.0;
        for r in 0..h {
            for c in 0..w {
                for (k, (ox, oy, _)) in offsets.iter().enumerate() {
                    let (x, y) = lens.undistort(cam, c as f64 + ox, r as f64 + oy);
                    rays[(r * w + c) * samples + k] = [x as f32, y as f32];
                }
                let rn = ((c as f64 - cam.cx).powi(2) + (r as f64 - cam.cy).powi(2)).sqrt() / half_diag;
                vignette[r * w + c] = (1.0 - 0.30 * rn * rn - 0.12 * rn.powi(4)) as f32;
            }
        }
        RayMap { samples, lens: lens.clone(), offsets, rays, vignette }
    }
}

/// The operator's hand and wrist over the probe: an ellipsoid fixed in the probe frame.
#[derive(Clone, Debug)]
pub struct Hand {
    pub centre_probe: Point3<f64>,
    pub half_axes: Vector3<f64>,
}

impl Default for Hand {
    fn default() -> Self {
        Hand { centre_probe: Point3::new(-55.0, 95.0, -105.0), half_axes: Vector3::new(30.0, 50.0, 22.0) }
    }
}

/// Everything the cameras can see.
pub struct Scene<'a> {
    pub board: &'a PrintedBoard,
    pub tags: &'a TagBitmaps,
    pub phantom: &'a Phantom,
    pub hand: Option<Hand>,
    pub light: Option<Light>,
}

const WHITE: f64 = 0.85;
const BLACK: f64 = 0.05;

/// Which occluder a ray hit.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Hit {
    Arm,
    Hand,
}

/// The forearm and the scanning hand as seen from one camera position at one instant, set up so
/// that testing a ray costs a few multiplications (everything that depends only on the ray's
/// origin is computed once per rolling-shutter row and exposure sample).
struct Occluders {
    o: Vector3<f64>,
    arm_inv_axes: (f64, f64),
    arm_o: (f64, f64),
    arm_qc: f64,
    arm_x: [f64; 2],
    /// Board -> unit-sphere frame of the hand (rotation scaled per axis), and the origin there.
    hand: Option<(Matrix3<f64>, Vector3<f64>, f64)>,
}

impl Occluders {
    fn new(scene: &Scene, o: &Vector3<f64>, t_board_probe: &Isometry3<f64>) -> Self {
        let ph = scene.phantom;
        let inv = (1.0 / ph.arm_half_width_mm, 1.0 / ph.arm_half_height_mm);
        let arm_o = ((o.y - ph.arm_centre[1]) * inv.0, (o.z - ph.arm_centre[2]) * inv.1);
        let hand = scene.hand.as_ref().map(|hd| {
            let t_board_hand = t_board_probe * Isometry3::translation(hd.centre_probe.x, hd.centre_probe.y, hd.centre_probe.z);
            let to_hand = t_board_hand.inverse();
            let scale = Matrix3::from_diagonal(&hd.half_axes.map(|v| 1.0 / v));
            let m = scale * to_hand.rotation.to_rotation_matrix().matrix();
            let ol = scale * to_hand.transform_point(&Point3::from(*o)).coords;
            (m, ol, ol.norm_squared() - 1.0)
        });
        Occluders { o: *o, arm_inv_axes: inv, arm_qc: arm_o.0 * arm_o.0 + arm_o.1 * arm_o.1 - 1.0, arm_o, arm_x: ph.arm_x_range, hand }
    }

    /// The nearest occluder along `o + t d` (d need not be unit), as `(t, which)`.
    #[inline]
    fn first_hit(&self, d: &Vector3<f64>) -> Option<(f64, Hit)> {
        let mut best: Option<(f64, Hit)> = None;
        let (dy, dz) = (d.y * self.arm_inv_axes.0, d.z * self.arm_inv_axes.1);
        let qa = dy * dy + dz * dz;
        let qb = 2.0 * (self.arm_o.0 * dy + self.arm_o.1 * dz);
        let disc = qb * qb - 4.0 * qa * self.arm_qc;
        if disc > 0.0 && qa > 0.0 {
            let t = (-qb - disc.sqrt()) / (2.0 * qa);
            let x = self.o.x + t * d.x;
            if t > 0.0 && x >= self.arm_x[0] && x <= self.arm_x[1] {
                best = Some((t, Hit::Arm));
            }
        }
        if let Some((m, ol, qc)) = &self.hand {
            let dl = m * d;
            let qa = dl.norm_squared();
            let qb = 2.0 * ol.dot(&dl);
            let disc = qb * qb - 4.0 * qa * qc;
            if disc > 0.0 {
                let t = (-qb - disc.sqrt()) / (2.0 * qa);
                if t > 0.0 && best.is_none_or(|(bt, _)| t < bt) {
                    best = Some((t, Hit::Hand));
                }
            }
        }
        best
    }

    /// Radiance of the occluder surface hit at `t` (matte skin, lit from above).
    fn radiance(&self, scene: &Scene, hit: Hit, t: f64, d: &Vector3<f64>) -> f64 {
        let dn = d.normalize();
        match hit {
            Hit::Arm => {
                let ph = scene.phantom;
                let p = self.o + d * t;
                let n = Vector3::new(
                    0.0,
                    (p.y - ph.arm_centre[1]) * self.arm_inv_axes.0.powi(2),
                    (p.z - ph.arm_centre[2]) * self.arm_inv_axes.1.powi(2),
                )
                .normalize();
                let tex = 0.9 + 0.2 * value_noise(7, p.x / 8.0, p.y / 8.0, 0.0);
                0.50 * (0.55 + 0.45 * n.dot(&dn).abs()) * tex
            }
            Hit::Hand => {
                let (m, ol, _) = self.hand.as_ref().expect("hand hit");
                let n = (ol + m * d * t).normalize();
                0.42 * (0.5 + 0.5 * n.dot(&(m * dn).normalize()).abs())
            }
        }
    }
}

/// Radiance of the board (or the table around it) at true board point `(x, y)`.
fn board_radiance(scene: &Scene, x: f64, y: f64) -> f64 {
    let (w, h) = scene.board.nominal.extent_mm();
    let margin = 15.0;
    if x < -margin || y < -margin || x > w + margin || y > h + margin {
        return 0.28 * (0.8 + 0.4 * value_noise(3, x / 40.0, y / 6.0, 0.0));
    }
    match scene.board.cell_at(x, y) {
        Some((id, col, row)) if scene.tags.is_black(id, col, row) => BLACK,
        _ => WHITE,
    }
}

/// When and how one frame is exposed.
#[derive(Clone, Copy, Debug)]
pub struct Exposure {
    /// Start of exposure of row 0, seconds since the session start.
    pub start_s: f64,
    pub line_time_s: f64,
    pub exposure_s: f64,
    /// Overall brightness (exposure drift), 1 nominal.
    pub gain: f64,
}

/// Sensor options.
#[derive(Clone, Copy, Debug)]
pub struct SensorOptions {
    pub noise: bool,
    pub vignetting: bool,
    /// Electrons at full white.
    pub full_well_e: f64,
    pub read_noise_e: f64,
    /// Output = linear^(1/gamma).
    pub gamma: f64,
    /// Scene light relative to nominal: the sensor's gain makes up for less, so fewer
    /// electrons carry the same output level (more shot noise, read noise amplified).
    pub light: f64,
}

impl Default for SensorOptions {
    fn default() -> Self {
        SensorOptions { noise: true, vignetting: true, full_well_e: 3000.0, read_noise_e: 8.0, gamma: 2.2, light: 1.0 }
    }
}

impl SensorOptions {
    /// No noise, no vignetting: for measuring the geometry.
    pub fn clean() -> Self {
        SensorOptions { noise: false, vignetting: false, ..Default::default() }
    }
}

/// A rendered frame, 8-bit grey, rows packed.
pub struct Frame {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<u8>,
}

/// The hand's shadow on the board plane from a point light: the cone of rays from the light
/// that touch the hand's ellipsoid, cut by z = 0, as a conic `[x y 1] C [x y 1]^T`, negative inside.
fn shadow_conic(light: &Point3<f64>, t_board_hand: &Isometry3<f64>, half_axes: &Vector3<f64>) -> Option<Matrix3<f64>> {
    let r = t_board_hand.rotation.to_rotation_matrix();
    let m = r.matrix() * Matrix3::from_diagonal(&half_axes.map(|v| 1.0 / (v * v))) * r.matrix().transpose();
    let c = t_board_hand.translation.vector;
    let mc = -(m * c);
    let mut q = Matrix4::zeros();
    q.fixed_view_mut::<3, 3>(0, 0).copy_from(&m);
    q.fixed_view_mut::<3, 1>(0, 3).copy_from(&mc);
    q.fixed_view_mut::<1, 3>(3, 0).copy_from(&mc.transpose());
    q[(3, 3)] = c.dot(&(m * c)) - 1.0;
    let l = Vector4::new(light.x, light.y, light.z, 1.0);
    let ql = q * l;
    let lql = l.dot(&ql);
    let dir = c - light.coords;
    if lql <= 0.0 || dir.z <= 0.0 {
        return None; // the light inside the hand, or the hand not between it and the board
    }
    let cone = q * lql - ql * ql.transpose();
    let idx = [0, 1, 3];
    let conic = Matrix3::from_fn(|i, j| cone[(idx[i], idx[j])]);
    let centre = light.coords + dir * (-light.z / dir.z);
    let x = Vector3::new(centre.x, centre.y, 1.0);
    Some(if x.dot(&(conic * x)) < 0.0 { conic } else { -conic })
}

/// The box `[x0, x1, y0, y1]` around an ellipse conic, widened by `margin`: its extremes in x
/// and y from the dual conic (the tangent lines `x = const` and `y = const`).
fn conic_box(c: &Matrix3<f64>, margin: f64) -> [f64; 4] {
    let Some(dual) = c.try_inverse() else { return [f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY] };
    let span = |i: usize| {
        let (a, b, k) = (dual[(i, i)], dual[(i, 2)], dual[(2, 2)]);
        let disc = (b * b - a * k).max(0.0).sqrt();
        let (p, q) = ((b - disc) / k, (b + disc) / k);
        (p.min(q) - margin, p.max(q) + margin)
    };
    let (x, y) = (span(0), span(1));
    [x.0, x.1, y.0, y.1]
}

/// How much of the lamp's light the shadow takes at board point `(x, y)`: 1 inside, 0 outside,
/// a linear ramp over the penumbra (distance to the conic by its gradient).
fn shadow_at(conic: &Matrix3<f64>, penumbra_mm: f64, x: f64, y: f64) -> f64 {
    let p = Vector3::new(x, y, 1.0);
    let cp = conic * p;
    let f = p.dot(&cp);
    let g = 2.0 * (cp.x * cp.x + cp.y * cp.y).sqrt();
    (0.5 - f / g.max(1e-12) / (2.0 * penumbra_mm)).clamp(0.0, 1.0)
}

/// Blurs a linear image in place by a blur that varies smoothly over it (`sigma` at fractions
/// of the width and height, taken on a 3x3 grid and interpolated): the image blurred at the
/// smallest and the largest sigma, mixed per pixel by where its own sigma lies between them.
fn defocus(lin: &mut [f64], w: usize, h: usize, sigma: &dyn Fn(f64, f64) -> f64) -> Result<(), opencv::Error> {
    use opencv::core::{Mat, Size, BORDER_REPLICATE};
    use opencv::prelude::MatTraitConstManual;
    let at = |k: usize| (k as f64 + 0.5) / 3.0;
    let grid: Vec<f64> = (0..9).map(|k| sigma(at(k % 3), at(k / 3))).collect();
    let lo = grid.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = grid.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    if hi < 0.05 {
        return Ok(());
    }
    let src = Mat::new_rows_cols_with_data(h as i32, w as i32, &*lin)?.clone_pointee();
    let blur = |s: f64| -> Result<Vec<f64>, opencv::Error> {
        let mut dst = Mat::default();
        opencv::imgproc::gaussian_blur(&src, &mut dst, Size::new(0, 0), s.max(0.05), s.max(0.05), BORDER_REPLICATE)?;
        Ok(dst.data_typed::<f64>()?.to_vec())
    };
    let a = blur(lo)?;
    if hi - lo < 0.05 {
        lin.copy_from_slice(&a);
        return Ok(());
    }
    let b = blur(hi)?;
    // Bilinear over the grid's cell centres (clamped outside them).
    let cell = |f: f64| {
        let x = (f * 3.0 - 0.5).clamp(0.0, 2.0);
        let i = (x as usize).min(1);
        (i, x - i as f64)
    };
    for r in 0..h {
        let (j, ty) = cell((r as f64 + 0.5) / h as f64);
        for c in 0..w {
            let (i, tx) = cell((c as f64 + 0.5) / w as f64);
            let g = |ii: usize, jj: usize| grid[jj * 3 + ii];
            let sig = (g(i, j) * (1.0 - tx) + g(i + 1, j) * tx) * (1.0 - ty) + (g(i, j + 1) * (1.0 - tx) + g(i + 1, j + 1) * tx) * ty;
            let t = ((sig - lo) / (hi - lo)).clamp(0.0, 1.0);
            let k = r * w + c;
            lin[k] = a[k] + t * (b[k] - a[k]);
        }
    }
    Ok(())
}

/// Renders one camera frame. `t_board_probe` gives the probe pose at a time in seconds.
#[allow(clippy::too_many_arguments)]
pub fn render_frame(
    cam: &PinholeCamera,
    rays: &RayMap,
    t_probe_cam: &Isometry3<f64>,
    t_board_probe: &(dyn Fn(f64) -> Isometry3<f64> + Sync),
    scene: &Scene,
    exposure: &Exposure,
    sensor: &SensorOptions,
    noise_seed: u64,
) -> Result<Frame, opencv::Error> {
    let (w, h) = (cam.width as usize, cam.height as usize);
    let s = rays.samples;
    let mut lin_img = vec![0f64; w * h];
    let mut poses: Vec<(Matrix3<f64>, Occluders)> = Vec::with_capacity(s);
    let last_row_end = exposure.start_s + h as f64 * exposure.line_time_s + exposure.exposure_s;
    let table = PoseTable::new(t_board_probe, exposure.start_s, last_row_end);
    let mid = table.at((exposure.start_s + last_row_end) / 2.0);
    let shadow = match (&scene.light, &scene.hand) {
        (Some(l), Some(hd)) if l.shadow > 0.0 => {
            let t_board_hand = mid * Isometry3::translation(hd.centre_probe.x, hd.centre_probe.y, hd.centre_probe.z);
            shadow_conic(&l.position, &t_board_hand, &hd.half_axes).map(|c| (c, conic_box(&c, l.penumbra_mm), l))
        }
        _ => None,
    };
    let gamma_lut: Vec<u8> =
        (0..=GAMMA_LUT_MAX).map(|i| (255.0 * (i as f64 / GAMMA_LUT_MAX as f64).powf(1.0 / sensor.gamma)).round() as u8).collect();
    let lit = scene.light.is_some();
    let glare_cos2 = scene.light.as_ref().map_or(1.0, |l| (4.0 * l.lobe_rad).min(1.5).cos().powi(2));
    for r in 0..h {
        poses.clear();
        let mut row_lift = None;
        let jitter = crate::rng::unit(hash(&[noise_seed, 0x524f57, r as u64])) / s as f64;
        for &(_, _, tau) in &rays.offsets {
            let t = exposure.start_s + r as f64 * exposure.line_time_s + exposure.exposure_s * (tau - 0.5 / s as f64 + jitter);
            let t_board_probe_now = table.at(t);
            let t_board_cam = t_board_probe_now * t_probe_cam;
            let o = t_board_cam.translation.vector;
            poses.push((*t_board_cam.rotation.to_rotation_matrix().matrix(), Occluders::new(scene, &o, &t_board_probe_now)));
        }
        for c in 0..w {
            let mut acc = 0.0;
            // What of `acc` the board gave, and the first board point a sample hit (the lamp's
            // glare and shadow vary slowly enough to take once per pixel).
            let (mut acc_board, mut n_board, mut first_board) = (0.0, 0usize, None);
            let mut lift = None;
            let base = (r * w + c) * s;
            for (k, (rot, occ)) in poses.iter().enumerate() {
                let [x, y] = rays.rays[base + k];
                let d = rot * Vector3::new(x as f64, y as f64, 1.0);
                let board = match lift {
                    Some(l) => scene.board.hit_at_lift(&occ.o, &d, l),
                    None => {
                        // One fixed-point step from the neighbouring pixel's lift (half a
                        // millimetre away on the board) lands on the sheet; a row's first
                        // pixel takes the full search.
                        let near = match row_lift {
                            Some(l) => scene.board.hit_at_lift(&occ.o, &d, l),
                            None => scene.board.hit(&occ.o, &d),
                        };
                        lift = near.map(|(_, bx, by)| scene.board.lift_mm(bx, by));
                        row_lift = lift.or(row_lift);
                        lift.and_then(|l| scene.board.hit_at_lift(&occ.o, &d, l))
                    }
                };
                acc += match occ.first_hit(&d) {
                    Some((t_occ, which)) if board.is_none_or(|b| t_occ < b.0) => occ.radiance(scene, which, t_occ, &d),
                    _ => match board {
                        Some((_, bx, by)) => {
                            let v = board_radiance(scene, bx, by);
                            if lit {
                                acc_board += v;
                                n_board += 1;
                                if first_board.is_none() {
                                    first_board = Some((bx, by, k));
                                }
                            }
                            v
                        }
                        None => 0.2,
                    },
                };
            }
            if let (Some(light), Some((bx, by, k))) = (&scene.light, first_board) {
                if let Some((conic, bbox, l)) = &shadow {
                    if bx > bbox[0] && bx < bbox[1] && by > bbox[2] && by < bbox[3] {
                        acc -= acc_board * l.shadow * shadow_at(conic, l.penumbra_mm, bx, by);
                    }
                }
                if light.glare > 0.0 {
                    let o = poses[k].1.o;
                    let p = Vector3::new(bx, by, -lift.unwrap_or(0.0));
                    let v = p - o;
                    let mirrored = Vector3::new(v.x, v.y, -v.z);
                    let to_lamp = light.position.coords - p;
                    // Within 4 lobe widths only (beyond, the lobe is under 1e-3 of its peak);
                    // the test needs no square root. angle^2 / 2 is 1 - cos over the lobe.
                    let dot = mirrored.dot(&to_lamp);
                    let norms = mirrored.norm_squared() * to_lamp.norm_squared();
                    if dot > 0.0 && dot * dot > glare_cos2 * norms {
                        let off = 1.0 - dot / norms.sqrt();
                        acc += n_board as f64 * light.glare * (-off / (light.lobe_rad * light.lobe_rad)).exp();
                    }
                }
            }
            let mut lin = acc / s as f64 * exposure.gain;
            if sensor.vignetting {
                lin *= rays.vignette[r * w + c] as f64;
            }
            lin_img[r * w + c] = lin;
        }
    }
    if rays.lens.focus_mm > 0.0 || rays.lens.blur_px > 0.0 {
        let depth_at = |fx: f64, fy: f64| -> f64 {
            let (x, y) = rays.lens.undistort(cam, fx * w as f64, fy * h as f64);
            let t_board_cam = mid * t_probe_cam;
            let d = t_board_cam.rotation * Vector3::new(x, y, 1.0);
            // The ray's camera z is 1, so its parameter at the board is the depth.
            scene.board.hit(&t_board_cam.translation.vector, &d).map_or(rays.lens.focus_mm, |b| b.0)
        };
        defocus(&mut lin_img, w, h, &|fx, fy| rays.lens.blur_at(cam.fx, depth_at(fx, fy)))?;
    }
    let mut pixels = vec![0u8; w * h];
    let well = sensor.full_well_e * sensor.light;
    for (i, (px, &l)) in pixels.iter_mut().zip(&lin_img).enumerate() {
        let mut lin = l;
        if sensor.noise {
            let e = lin.max(0.0) * well;
            let n = crate::rng::approx_normal(hash(&[noise_seed, i as u64]));
            lin = (e + n * (e + sensor.read_noise_e * sensor.read_noise_e).sqrt()) / well;
        }
        *px = gamma_lut[(lin.clamp(0.0, 1.0) * GAMMA_LUT_MAX as f64 + 0.5) as usize];
    }
    Ok(Frame { width: cam.width, height: cam.height, pixels })
}

/// The probe pose over one frame's exposure, sampled every 0.25 ms and interpolated on SE(3):
/// thousands of rows and samples per frame need a pose, and the closed-form trajectory is costly.
/// Over 0.25 ms even tremor (7-12 Hz) moves the probe along a line to within 1e-5 mm.
struct PoseTable {
    t0: f64,
    step: f64,
    poses: Vec<Isometry3<f64>>,
}

impl PoseTable {
    const STEP_S: f64 = 0.000_25;

    fn new(f: &(dyn Fn(f64) -> Isometry3<f64> + Sync), t0: f64, t1: f64) -> Self {
        let n = ((t1 - t0) / Self::STEP_S).ceil() as usize + 2;
        PoseTable { t0, step: Self::STEP_S, poses: (0..n).map(|i| f(t0 + i as f64 * Self::STEP_S)).collect() }
    }

    fn at(&self, t: f64) -> Isometry3<f64> {
        let x = ((t - self.t0) / self.step).max(0.0);
        let i = (x as usize).min(self.poses.len() - 2);
        sonotrack_shared::se3::interpolate_fraction(&self.poses[i], &self.poses[i + 1], x - i as f64)
    }
}

/// Entries of the gamma table: fine enough that no 8-bit output level is skipped.
const GAMMA_LUT_MAX: usize = 1 << 16;

/// One tag's corners as a camera saw them: pixels (centres at integers) and visibility.
#[derive(Clone, Debug, PartialEq)]
pub struct ProjectedTag {
    pub id: u32,
    pub corners: [(f64, f64); 4],
    pub visible: [bool; 4],
}

/// Where every tag corner appears in a rolling-shutter frame: each corner at the mid-exposure of
/// the row it lands on (found by fixed-point iteration on the row), hidden when the forearm or
/// the hand is in the way or when it falls outside the image.
pub fn project_tags(
    cam: &PinholeCamera,
    lens: &Lens,
    t_probe_cam: &Isometry3<f64>,
    t_board_probe: &dyn Fn(f64) -> Isometry3<f64>,
    scene: &Scene,
    exposure: &Exposure,
) -> Vec<ProjectedTag> {
    let mut out = Vec::new();
    for id in 0..scene.board.nominal.tag_count() {
        let corners3 = scene.board.tag_corners(id).expect("id on board");
        let mut corners = [(0.0, 0.0); 4];
        let mut visible = [false; 4];
        let mut in_front = 0;
        for (k, p) in corners3.iter().enumerate() {
            let mut row = cam.height as f64 / 2.0;
            let mut uv = None;
            for _ in 0..6 {
                let t = exposure.start_s + row * exposure.line_time_s + exposure.exposure_s / 2.0;
                let t_board_probe_now = t_board_probe(t);
                let t_board_cam = t_board_probe_now * t_probe_cam;
                let pc = t_board_cam.inverse_transform_point(p);
                uv = lens.project(cam, &pc).map(|uv| (uv, t_board_cam, t_board_probe_now));
                match uv {
                    Some(((_, v), _, _)) => row = v.clamp(0.0, cam.height as f64 - 1.0),
                    None => break,
                }
            }
            let Some(((u, v), t_board_cam, t_board_probe_now)) = uv else { continue };
            // Points far outside the field of view can fold back through the distortion model.
            let pc = t_board_cam.inverse_transform_point(p);
            let (xn, yn) = (pc.x / pc.z, pc.y / pc.z);
            if xn * xn + yn * yn > 2.5 {
                continue;
            }
            in_front += 1;
            corners[k] = (u, v);
            let inside = u >= -0.5 && v >= -0.5 && u <= cam.width as f64 - 0.5 && v <= cam.height as f64 - 0.5;
            let o = t_board_cam.translation.vector;
            let d = p.coords - o;
            let hidden = Occluders::new(scene, &o, &t_board_probe_now).first_hit(&d).is_some_and(|(t, _)| t < 1.0 - 1e-9);
            visible[k] = inside && !hidden;
        }
        let any_inside =
            corners.iter().any(|&(u, v)| u >= -0.5 && v >= -0.5 && u <= cam.width as f64 - 0.5 && v <= cam.height as f64 - 0.5);
        if in_front == 4 && any_inside {
            out.push(ProjectedTag { id, corners, visible });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_ball_under_a_lamp_casts_the_cone_s_circle() {
        // A 10 mm ball 900 mm below the lamp and 100 mm above the board: the tangent cone's
        // half angle is asin(10 / 900), so the shadow's radius is 1000 tan of it.
        let lamp = Point3::new(0.0, 0.0, -1000.0);
        let ball = Isometry3::translation(0.0, 0.0, -100.0);
        let c = shadow_conic(&lamp, &ball, &Vector3::new(10.0, 10.0, 10.0)).unwrap();
        let radius = 1000.0 * (10.0f64 / 900.0).asin().tan();
        assert_eq!(shadow_at(&c, 1.0, 0.0, 0.0), 1.0);
        assert!((shadow_at(&c, 1.0, radius, 0.0) - 0.5).abs() < 0.02, "{}", shadow_at(&c, 1.0, radius, 0.0));
        assert_eq!(shadow_at(&c, 1.0, 0.0, radius + 1.5), 0.0);
        let b = conic_box(&c, 2.0);
        for (got, want) in b.iter().zip([-radius - 2.0, radius + 2.0, -radius - 2.0, radius + 2.0]) {
            assert!((got - want).abs() < 1e-6, "{b:?} {radius}");
        }
    }

    #[test]
    fn sample_patterns_are_n_rooks() {
        for s in [4, 16, 64] {
            let o = sample_offsets(s);
            let mut ys: Vec<i64> = o.iter().map(|p| ((p.1 + 0.5) * s as f64 - 0.5).round() as i64).collect();
            ys.sort();
            assert_eq!(ys, (0..s as i64).collect::<Vec<_>>());
            let mut ts: Vec<i64> = o.iter().map(|p| (p.2 * s as f64 - 0.5).round() as i64).collect();
            ts.sort();
            assert_eq!(ts, (0..s as i64).collect::<Vec<_>>());
        }
    }
}
