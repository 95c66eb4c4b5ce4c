//! The cameras: the board seen through a distorted pinhole (OpenCV's plumb_bob model), with a
//! rolling shutter (each row exposed at its own time), motion blur integrated over the exposure,
//! anti-aliasing, vignetting, a slowly drifting exposure, shot and read noise, a gamma curve, and
//! the forearm and the scanning hand hiding part of the board. Ground-truth corners come from the
//! same geometry, each at the time its own row was exposed.

use nalgebra::{Isometry3, Matrix3, Point3, Vector3};
use sonotrack_shared::board::Board;
use sonotrack_shared::camera::PinholeCamera;

use crate::phantom::{value_noise, Phantom};
use crate::rng::hash;
use crate::tags::TagBitmaps;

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
    offsets: Vec<(f64, f64, f64)>,
    /// `[x, y]` normalised, index `(row * width + col) * samples + k`.
    rays: Vec<[f32; 2]>,
    /// Vignetting gain per pixel.
    vignette: Vec<f32>,
}

impl RayMap {
    pub fn new(cam: &PinholeCamera, samples: usize) -> Self {
        let offsets = sample_offsets(samples);
        let (w, h) = (cam.width as usize, cam.height as usize);
        let mut rays = vec![[0f32; 2]; w * h * samples];
        let mut vignette = vec![0f32; w * h];
        let half_diag = ((w * w + h * h) as f64).sqrt() / 2.0;
        for r in 0..h {
            for c in 0..w {
                for (k, (ox, oy, _)) in offsets.iter().enumerate() {
                    let (x, y) = cam.undistort(c as f64 + ox, r as f64 + oy);
                    rays[(r * w + c) * samples + k] = [x as f32, y as f32];
                }
                let rn = ((c as f64 - cam.cx).powi(2) + (r as f64 - cam.cy).powi(2)).sqrt() / half_diag;
                vignette[r * w + c] = (1.0 - 0.30 * rn * rn - 0.12 * rn.powi(4)) as f32;
            }
        }
        RayMap { samples, offsets, rays, vignette }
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
    pub board: Board,
    pub tags: &'a TagBitmaps,
    pub phantom: &'a Phantom,
    pub hand: Option<Hand>,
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

/// Radiance of the board (or the table around it) at board point `(x, y)`.
fn board_radiance(scene: &Scene, x: f64, y: f64) -> f64 {
    let (w, h) = scene.board.extent_mm();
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
}

impl Default for SensorOptions {
    fn default() -> Self {
        SensorOptions { noise: true, vignetting: true, full_well_e: 3000.0, read_noise_e: 8.0, gamma: 2.2 }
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
) -> Frame {
    let (w, h) = (cam.width as usize, cam.height as usize);
    let s = rays.samples;
    let mut pixels = vec![0u8; w * h];
    let mut poses: Vec<(Matrix3<f64>, Occluders)> = Vec::with_capacity(s);
    let last_row_end = exposure.start_s + h as f64 * exposure.line_time_s + exposure.exposure_s;
    let table = PoseTable::new(t_board_probe, exposure.start_s, last_row_end);
    let gamma_lut: Vec<u8> =
        (0..=GAMMA_LUT_MAX).map(|i| (255.0 * (i as f64 / GAMMA_LUT_MAX as f64).powf(1.0 / sensor.gamma)).round() as u8).collect();
    for r in 0..h {
        poses.clear();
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
            let base = (r * w + c) * s;
            for (k, (rot, occ)) in poses.iter().enumerate() {
                let [x, y] = rays.rays[base + k];
                let d = rot * Vector3::new(x as f64, y as f64, 1.0);
                let board_t = if d.z > 1e-9 { -occ.o.z / d.z } else { f64::INFINITY };
                acc += match occ.first_hit(&d) {
                    Some((t_occ, which)) if t_occ < board_t => occ.radiance(scene, which, t_occ, &d),
                    _ if board_t.is_finite() && board_t > 0.0 => board_radiance(scene, occ.o.x + board_t * d.x, occ.o.y + board_t * d.y),
                    _ => 0.2,
                };
            }
            let mut lin = acc / s as f64 * exposure.gain;
            if sensor.vignetting {
                lin *= rays.vignette[r * w + c] as f64;
            }
            if sensor.noise {
                let e = lin.max(0.0) * sensor.full_well_e;
                let n = crate::rng::approx_normal(hash(&[noise_seed, (r * w + c) as u64]));
                lin = (e + n * (e + sensor.read_noise_e * sensor.read_noise_e).sqrt()) / sensor.full_well_e;
            }
            pixels[r * w + c] = gamma_lut[(lin.clamp(0.0, 1.0) * GAMMA_LUT_MAX as f64 + 0.5) as usize];
        }
    }
    Frame { width: cam.width, height: cam.height, pixels }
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
    t_probe_cam: &Isometry3<f64>,
    t_board_probe: &dyn Fn(f64) -> Isometry3<f64>,
    scene: &Scene,
    exposure: &Exposure,
) -> Vec<ProjectedTag> {
    let mut out = Vec::new();
    for id in 0..scene.board.tag_count() {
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
                uv = cam.project(&pc).map(|uv| (uv, t_board_cam, t_board_probe_now));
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
