//! B-mode imaging of the phantom by a linear probe.
//!
//! Speckle is a function of 3-D position: a fixed field of point scatterers (generated per
//! 1 mm cell from a hash of the cell, so it needs no storage) is seen through an anisotropic
//! Gaussian point-spread function (FWHM 0.3 mm axial, 0.6 mm lateral, 1.0 mm elevational, of the
//! amplitude response). For one image plane the scatterers within reach of the plane are weighted
//! by their elevational PSF, given the phase of their axial position, splatted onto the pixel grid
//! and convolved with the in-plane PSF (separable); the envelope is the magnitude. The same pose
//! therefore gives the same image, and the intensity correlation of two parallel planes `d` apart
//! falls as `exp(-d^2 / (2 sigma_e^2))`. Tissue echogenicity, bone shadows, posterior enhancement
//! below vessels, depth attenuation, electronic noise and log compression follow.

use nalgebra::{Isometry3, Point3, Vector3};

use crate::phantom::{Phantom, Tissue};
use crate::rng::{approx_normal, hash};

const FWHM_TO_SIGMA: f64 = 0.424_660_900_144_009_5; // 1 / (2 sqrt(2 ln 2))

/// The probe, the beam and the display.
#[derive(Clone, Debug)]
pub struct UsModel {
    pub width: usize,
    pub height: usize,
    /// mm per pixel along columns (lateral) and rows (axial).
    pub spacing: [f64; 2],
    /// Amplitude PSF full width at half maximum: axial, lateral, elevational (mm).
    pub psf_fwhm_mm: [f64; 3],
    /// Centre wavelength in tissue, mm (7.5 MHz at 1540 m/s).
    pub wavelength_mm: f64,
    /// Scatterers per mm^3.
    pub scatterers_per_cell: usize,
    /// Net attenuation after time-gain compensation, dB/cm.
    pub attenuation_db_cm: f64,
    /// Electronic noise, relative to the mean speckle amplitude.
    pub noise: f64,
    /// Seed of the scatterer field (fixed per phantom).
    pub field_seed: u64,
}

impl UsModel {
    pub fn new(width: usize, height: usize, spacing: [f64; 2], field_seed: u64) -> Self {
        UsModel {
            width,
            height,
            spacing,
            psf_fwhm_mm: [0.3, 0.6, 1.0],
            wavelength_mm: 1.54 / 7.5,
            scatterers_per_cell: 25,
            attenuation_db_cm: 1.5,
            noise: 0.02,
            field_seed,
        }
    }

    pub fn sigma_mm(&self) -> [f64; 3] {
        self.psf_fwhm_mm.map(|f| f * FWHM_TO_SIGMA)
    }

    /// Intensity correlation predicted between two parallel planes `d` mm apart.
    pub fn predicted_correlation(&self, d_mm: f64) -> f64 {
        let se = self.sigma_mm()[2];
        (-d_mm * d_mm / (2.0 * se * se)).exp()
    }
}

/// One B-mode frame and its vessel mask.
pub struct UsFrame {
    pub pixels: Vec<u8>,
    /// 255 inside a vessel lumen.
    pub mask: Vec<u8>,
    /// Envelope before log compression (for measurements).
    pub envelope: Vec<f32>,
}

/// What to image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Content {
    /// The phantom's anatomy.
    Anatomy,
    /// Uniform scattering, no attenuation or noise: the bare speckle (for measuring it).
    SpeckleOnly,
    /// A water bath (no echoes but the electronic noise), with a small bead in it when
    /// `bead` is set (board frame, mm): the target of an image-to-probe calibration.
    Water { bead: Option<[f64; 3]> },
    /// The N-wire phantom in a water bath (`crate::sweeps::NWIRE_PHANTOM_WIRES` placed at
    /// `t_board_phantom`): the target of an N-wire image-to-probe calibration.
    Wires { t_board_phantom: Isometry3<f64> },
}

/// Reverberation inside a nylon wire: echoes trailing the wire's own, each this far (mm) below
/// the one before and this much weaker, the "comet tail" wires show in water.
const WIRE_TAIL_MM: f64 = 0.45;
const WIRE_TAIL: [f64; 3] = [1.0, 0.1, 0.02];

/// A 0.3 mm nylon wire's echo at each pixel: the peak, along the wire, of the beam's response
/// (in-plane PSF, elevational beam) to a point of it, so a wire crossing the plane obliquely
/// smears along its in-plane direction by the beam's thickness, as real wires do; and its
/// reverberation tail below it.
fn wire_echo(wires: &[(Point3<f64>, Vector3<f64>)], sigma: [f64; 3], x: f64, y: f64) -> f64 {
    let inv = sigma.map(|s| 1.0 / (s * s));
    let peak = |(a, d): &(Point3<f64>, Vector3<f64>), y: f64| {
        let p = [a.x - x, a.y - y, a.z];
        let dd: f64 = (0..3).map(|k| d[k] * d[k] * inv[k]).sum();
        let t = -(0..3).map(|k| p[k] * d[k] * inv[k]).sum::<f64>() / dd;
        let q: f64 = (0..3).map(|k| (p[k] + d[k] * t).powi(2) * inv[k]).sum();
        (-q / 2.0).exp()
    };
    wires.iter().map(|w| WIRE_TAIL.iter().enumerate().map(|(k, a)| a * peak(w, y - k as f64 * WIRE_TAIL_MM)).sum::<f64>() * 5.0).sum()
}

/// A 1 mm bead's echo: a blob the size of the bead blurred by the in-plane PSF, fading within a
/// millimetre out of the plane (the elevational beam), bright as a steel ball in water.
fn render_water(
    m: &UsModel,
    t_board_image: &Isometry3<f64>,
    bead: Option<[f64; 3]>,
    t_board_phantom: Option<&Isometry3<f64>>,
    noise_seed: u64,
) -> UsFrame {
    let (w, h) = (m.width, m.height);
    let [sa, sl, se] = m.sigma_mm();
    let radius = 0.5;
    let s_lat = (sl * sl + radius * radius / 4.0).sqrt();
    let s_ax = (sa * sa + radius * radius / 4.0).sqrt();
    let s_el = (se * se + radius * radius / 4.0).sqrt();
    let q = bead.map(|b| t_board_image.inverse() * Point3::from(b));
    let wire_radius: f64 = 0.15;
    let wire_sigma = [sl, sa, se].map(|s| (s * s + wire_radius * wire_radius).sqrt());
    let wires: Vec<(Point3<f64>, Vector3<f64>)> = t_board_phantom
        .map(|t| {
            let t_image_phantom = t_board_image.inverse() * t;
            crate::sweeps::NWIRE_PHANTOM_WIRES
                .iter()
                .map(|[a, b]| {
                    let (a, b) = (t_image_phantom * Point3::from(*a), t_image_phantom * Point3::from(*b));
                    (a, b - a)
                })
                // Wires lying in the plane would need a different peak; the scan never holds one so.
                .filter(|(_, d)| d.z.abs() > 1e-6)
                .collect()
        })
        .unwrap_or_default();
    let [sx, sy] = m.spacing;
    let mut envelope = vec![0f32; w * h];
    let mut pixels = vec![0u8; w * h];
    for r in 0..h {
        for c in 0..w {
            let i = r * w + c;
            let n_re = m.noise * approx_normal(hash(&[noise_seed, i as u64, 1]));
            let n_im = m.noise * approx_normal(hash(&[noise_seed, i as u64, 2]));
            let echo = q.map_or(0.0, |q| {
                let (dx, dy) = (c as f64 * sx - q.x, r as f64 * sy - q.y);
                8.0 * (-(dx * dx) / (2.0 * s_lat * s_lat) - dy * dy / (2.0 * s_ax * s_ax) - q.z * q.z / (2.0 * s_el * s_el)).exp()
            }) + if wires.is_empty() { 0.0 } else { wire_echo(&wires, wire_sigma, c as f64 * sx, r as f64 * sy) };
            let env = ((echo + n_re).powi(2) + n_im * n_im).sqrt();
            envelope[i] = env as f32;
            pixels[i] = log_compress(env);
        }
    }
    UsFrame { pixels, mask: vec![0; w * h], envelope }
}

fn gaussian_kernel(sigma_px: f64) -> Vec<f32> {
    let r = (3.0 * sigma_px).ceil() as i64;
    (-r..=r).map(|n| (-(n as f64).powi(2) / (2.0 * sigma_px * sigma_px)).exp() as f32).collect()
}

/// The complex (IQ) speckle field on the image grid for plane `t_board_image`.
fn speckle_field(m: &UsModel, t_board_image: &Isometry3<f64>) -> (Vec<f32>, Vec<f32>) {
    let [sa, sl, se] = m.sigma_mm();
    let [sx, sy] = m.spacing;
    let kl = gaussian_kernel(sl / sx);
    let ka = gaussian_kernel(sa / sy);
    let (rl, ra) = (kl.len() / 2, ka.len() / 2);
    let (pw, ph) = (m.width + 2 * rl, m.height + 2 * ra);
    let mut re = vec![0f32; pw * ph];
    let mut im = vec![0f32; pw * ph];

    let reach_e = 3.0 * se;
    let t_image_board = t_board_image.inverse();
    let lo = [-(rl as f64 + 1.0) * sx, -(ra as f64 + 1.0) * sy];
    let hi = [(m.width as f64 + rl as f64) * sx, (m.height as f64 + ra as f64) * sy];
    let mut bmin = Vector3::repeat(f64::MAX);
    let mut bmax = Vector3::repeat(f64::MIN);
    for &x in &[lo[0], hi[0]] {
        for &y in &[lo[1], hi[1]] {
            for &z in &[-reach_e, reach_e] {
                let p = t_board_image * Point3::new(x, y, z);
                bmin = bmin.inf(&p.coords);
                bmax = bmax.sup(&p.coords);
            }
        }
    }
    let rot = t_image_board.rotation.to_rotation_matrix();
    let r = rot.matrix();
    let k2 = 2.0 * std::f64::consts::TAU / m.wavelength_mm;
    let half_diag = 0.87;
    let n = m.scatterers_per_cell;
    for i in bmin.x.floor() as i64..=bmax.x.floor() as i64 {
        for j in bmin.y.floor() as i64..=bmax.y.floor() as i64 {
            for k in bmin.z.floor() as i64..=bmax.z.floor() as i64 {
                let corner = Point3::new(i as f64, j as f64, k as f64);
                let c = t_image_board * (corner + Vector3::repeat(0.5));
                if c.z.abs() > reach_e + half_diag
                    || c.x < lo[0] - half_diag
                    || c.x > hi[0] + half_diag
                    || c.y < lo[1] - half_diag
                    || c.y > hi[1] + half_diag
                {
                    continue;
                }
                let c0 = t_image_board * corner;
                for s in 0..n {
                    let h = hash(&[m.field_seed, i as u64, j as u64, k as u64, s as u64]);
                    let u = Vector3::new(
                        (h & 0x1f_ffff) as f64 / 2_097_152.0,
                        (h >> 21 & 0x1f_ffff) as f64 / 2_097_152.0,
                        (h >> 42 & 0x1f_ffff) as f64 / 2_097_152.0,
                    );
                    let p = c0.coords + r * u;
                    if p.z.abs() > reach_e {
                        continue;
                    }
                    let fx = p.x / sx + rl as f64;
                    let fy = p.y / sy + ra as f64;
                    if fx < 0.0 || fy < 0.0 || fx >= (pw - 1) as f64 || fy >= (ph - 1) as f64 {
                        continue;
                    }
                    let amp = approx_normal(crate::rng::mix(h)) * (-p.z * p.z / (2.0 * se * se)).exp();
                    let (sin, cos) = fast_sin_cos(k2 * p.y);
                    let (a_re, a_im) = ((amp * cos) as f32, (amp * sin) as f32);
                    let (x0, y0) = (fx.floor() as usize, fy.floor() as usize);
                    let (wx, wy) = ((fx - x0 as f64) as f32, (fy - y0 as f64) as f32);
                    let idx = y0 * pw + x0;
                    for (o, wgt) in [(0, (1.0 - wx) * (1.0 - wy)), (1, wx * (1.0 - wy)), (pw, (1.0 - wx) * wy), (pw + 1, wx * wy)] {
                        re[idx + o] += a_re * wgt;
                        im[idx + o] += a_im * wgt;
                    }
                }
            }
        }
    }
    // Separable convolution with the in-plane PSF, cropped to the image.
    let mut tmp_re = vec![0f32; m.width * ph];
    let mut tmp_im = vec![0f32; m.width * ph];
    for y in 0..ph {
        for x in 0..m.width {
            let (mut a, mut b) = (0f32, 0f32);
            for (t, w) in kl.iter().enumerate() {
                let idx = y * pw + x + t;
                a += re[idx] * w;
                b += im[idx] * w;
            }
            tmp_re[y * m.width + x] = a;
            tmp_im[y * m.width + x] = b;
        }
    }
    let mut out_re = vec![0f32; m.width * m.height];
    let mut out_im = vec![0f32; m.width * m.height];
    for y in 0..m.height {
        for (t, w) in ka.iter().enumerate() {
            let row = (y + t) * m.width;
            for x in 0..m.width {
                out_re[y * m.width + x] += tmp_re[row + x] * w;
                out_im[y * m.width + x] += tmp_im[row + x] * w;
            }
        }
    }
    // Mean intensity of this field is density * prod(sigma sqrt(pi)) for continuous Gaussians;
    // normalising by it makes the mean speckle intensity about 1.
    let norm = (n as f64
        * (se * std::f64::consts::PI.sqrt())
        * (sl / sx * std::f64::consts::PI.sqrt())
        * (sa / sy * std::f64::consts::PI.sqrt())
        * sx
        * sy)
        .sqrt();
    let inv = (1.0 / norm) as f32;
    out_re.iter_mut().for_each(|v| *v *= inv);
    out_im.iter_mut().for_each(|v| *v *= inv);
    (out_re, out_im)
}

/// Images the plane `t_board_image` (origin at pixel (0,0), x along columns, y along rows).
pub fn render_us(m: &UsModel, t_board_image: &Isometry3<f64>, phantom: &Phantom, content: Content, noise_seed: u64) -> UsFrame {
    match content {
        Content::Water { bead } => return render_water(m, t_board_image, bead, None, noise_seed),
        Content::Wires { t_board_phantom } => return render_water(m, t_board_image, None, Some(&t_board_phantom), noise_seed),
        Content::Anatomy | Content::SpeckleOnly => {}
    }
    let (re, im) = speckle_field(m, t_board_image);
    let (w, h) = (m.width, m.height);
    let mut envelope = vec![0f32; w * h];
    let mut mask = vec![0u8; w * h];
    let mut pixels = vec![0u8; w * h];
    if content == Content::SpeckleOnly {
        for i in 0..w * h {
            envelope[i] = (re[i] * re[i] + im[i] * im[i]).sqrt();
            pixels[i] = log_compress(envelope[i] as f64 * 0.55);
        }
        return UsFrame { pixels, mask, envelope };
    }
    let [sx, sy] = m.spacing;
    for c in 0..w {
        let mut shadow = 1.0f64;
        let mut enhance = 1.0f64;
        let mut in_bone = false;
        for r in 0..h {
            let i = r * w + c;
            let p = t_board_image * Point3::new(c as f64 * sx, r as f64 * sy, 0.0);
            let tissue = phantom.tissue(&p);
            let mut echo = phantom.echogenicity(&p, tissue);
            match tissue {
                Tissue::Lumen(_) => {
                    mask[i] = 255;
                    enhance = 1.3;
                }
                Tissue::BoneSurface | Tissue::BoneInterior => in_bone = true,
                _ => {}
            }
            if in_bone && tissue != Tissue::BoneSurface {
                // Bone reflects nearly all of the beam: almost nothing comes back from below it.
                shadow *= 0.75;
            }
            if !matches!(tissue, Tissue::Lumen(_)) {
                echo *= enhance;
                enhance = 1.0 + (enhance - 1.0) * 0.985;
            }
            let depth_cm = r as f64 * sy / 10.0;
            let atten = 10f64.powf(-m.attenuation_db_cm * depth_cm / 20.0);
            let n_re = m.noise * approx_normal(hash(&[noise_seed, i as u64, 1]));
            let n_im = m.noise * approx_normal(hash(&[noise_seed, i as u64, 2]));
            let gain = echo * shadow.max(0.02) * atten;
            let e_re = re[i] as f64 * gain + n_re;
            let e_im = im[i] as f64 * gain + n_im;
            let env = (e_re * e_re + e_im * e_im).sqrt();
            envelope[i] = env as f32;
            pixels[i] = log_compress(env);
        }
    }
    UsFrame { pixels, mask, envelope }
}

/// What a real scanner, its operator and the frame grabber do to one B-mode frame after it is
/// formed (the realistic profile): each field at its value for this frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct UsArtefacts {
    /// Axial strain at the skin (fraction), fading with depth over 10 mm: tissue pressed by the probe.
    pub compression: f64,
    /// Lost skin contact: the side (`true` for the first columns) and the share of the array.
    pub contact_lost: Option<(bool, f64)>,
    /// The operator's gain relative to the start, dB.
    pub gain_db: f64,
    /// The grabber's rescaling per axis (1 exact).
    pub scale: (f64, f64),
    /// Interlaced capture: the two fields are 1/60 s apart, the even one half a field after the
    /// frame's capture time and the odd one half a field before it (so the frame's content is,
    /// on average, at its capture time). The shift of the image from the odd field to the even
    /// one, px.
    pub interlace_shift_px: Option<(f64, f64)>,
}

/// Applies `a` to a formed frame: the geometric ones (compression, grabber scale, interlace)
/// resample the image bilinearly and the mask by nearest pixel; contact loss and gain act on
/// the log-compressed levels, as they do on the scanner's display.
pub fn apply_artefacts(f: &mut UsFrame, a: &UsArtefacts, width: usize, height: usize, spacing: [f64; 2], noise_seed: u64) {
    let depth_l_mm = 10.0;
    let warps = a.compression != 0.0 || a.scale != (1.0, 1.0) || a.interlace_shift_px.is_some();
    if warps {
        let src = std::mem::take(&mut f.pixels);
        let src_mask = std::mem::take(&mut f.mask);
        let mut pixels = vec![0u8; width * height];
        let mut mask = vec![0u8; width * height];
        for r in 0..height {
            for c in 0..width {
                let (mut x, mut y) = (c as f64 * a.scale.0, r as f64 * a.scale.1);
                // Tissue at depth y' shows at y' - u(y'), u the compression's displacement; to
                // first order the pixel at y shows the tissue at y + u(y).
                let y_mm = y * spacing[1];
                y += a.compression * depth_l_mm * (1.0 - (-y_mm / depth_l_mm).exp()) / spacing[1];
                if let Some((dx, dy)) = a.interlace_shift_px {
                    let half = if r % 2 == 1 { 0.5 } else { -0.5 };
                    x += half * dx;
                    y += half * dy;
                }
                let (x0, y0) = (x.floor(), y.floor());
                let (tx, ty) = (x - x0, y - y0);
                let at = |xx: f64, yy: f64| {
                    let (xi, yi) = (xx.clamp(0.0, width as f64 - 1.0) as usize, yy.clamp(0.0, height as f64 - 1.0) as usize);
                    src[yi * width + xi] as f64
                };
                let v = (at(x0, y0) * (1.0 - tx) + at(x0 + 1.0, y0) * tx) * (1.0 - ty)
                    + (at(x0, y0 + 1.0) * (1.0 - tx) + at(x0 + 1.0, y0 + 1.0) * tx) * ty;
                let inside = x >= -0.5 && y >= -0.5 && x <= width as f64 - 0.5 && y <= height as f64 - 0.5;
                let i = r * width + c;
                pixels[i] = if inside { v.round().clamp(0.0, 255.0) as u8 } else { 0 };
                let (xn, yn) = (x.round().clamp(0.0, width as f64 - 1.0) as usize, y.round().clamp(0.0, height as f64 - 1.0) as usize);
                mask[i] = if inside { src_mask[yn * width + xn] } else { 0 };
            }
        }
        f.pixels = pixels;
        f.mask = mask;
    }
    let offset = 255.0 * a.gain_db / 45.0;
    for r in 0..height {
        for c in 0..width {
            let i = r * width + c;
            let mut v = f.pixels[i] as f64 + offset;
            if let Some((first, share)) = a.contact_lost {
                // Columns off the skin see only a faint ringing near the face, over a soft edge.
                let from_side = if first { c as f64 } else { (width - 1 - c) as f64 } / width as f64;
                let lost = ((share - from_side) / 0.04).clamp(0.0, 1.0);
                let ring = 18.0 * (-(r as f64 * spacing[1]) / 2.0).exp() * (1.0 + 0.3 * approx_normal(hash(&[noise_seed, i as u64, 7])));
                v = v * (1.0 - lost) + ring.max(0.0) * lost;
            }
            f.pixels[i] = v.round().clamp(0.0, 255.0) as u8;
        }
    }
}

/// 45 dB of dynamic range onto 0..255, mean muscle at about 100.
fn log_compress(env: f64) -> u8 {
    let db = 20.0 * env.max(1e-6).log10();
    (255.0 * (db + 24.0) / 45.0 + 0.5).clamp(0.0, 255.0) as u8
}

/// `sin_cos` to about 1e-7 for any argument: range reduction to [-pi/4, pi/4] and short Taylor
/// series. The phase of every scatterer needs one, and libm's exact one dominated the frame time.
#[inline]
fn fast_sin_cos(x: f64) -> (f64, f64) {
    use std::f64::consts::FRAC_PI_2;
    let q = (x / FRAC_PI_2).round();
    let r = x - q * FRAC_PI_2;
    let r2 = r * r;
    let s = r * (1.0 - r2 / 6.0 * (1.0 - r2 / 20.0 * (1.0 - r2 / 42.0 * (1.0 - r2 / 72.0))));
    let c = 1.0 - r2 / 2.0 * (1.0 - r2 / 12.0 * (1.0 - r2 / 30.0 * (1.0 - r2 / 56.0)));
    match (q as i64).rem_euclid(4) {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_sin_cos_is_accurate() {
        for i in -2000..2000 {
            let x = i as f64 * 0.0731;
            let (s, c) = fast_sin_cos(x);
            assert!((s - x.sin()).abs() < 1e-7 && (c - x.cos()).abs() < 1e-7, "{x}");
        }
    }
}
