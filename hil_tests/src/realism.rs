//! The error sources of a real scan that an ideal simulation leaves out, as named settings.
//!
//! The ideal profile renders a perfect board through sharp optics with the design calibration
//! attached (the truth, unless the holder is one built to tolerance); the realistic profile turns on, each with a magnitude taken from a datasheet, a
//! paper or a common webcam (the README cites them):
//! - [`BoardPrint`]: the board as printed (scale off per axis, each tag a little off its place)
//!   and laid down (a sheet on a table is not flat);
//! - [`Optics`]: a fixed-focus webcam (defocus over the working depth, thin-prism distortion that
//!   plumb_bob cannot model), auto-exposure stepping, glare from a glossy print, the hand's
//!   shadow, low light (analog gain, so more noise) and a lower MJPEG quality;
//! - [`Clocks`]: V4L2/USB stamp jitter, irregular frame intervals and bursts of lost frames;
//! - [`UsRealism`]: tissue compressed by the probe, lost skin contact at one end of the array,
//!   the operator's gain changes, the frame grabber's rescaling and interlaced capture.
//!
//! A holder's estimated calibration (the fifth source) is not rendered: the bench-set generator
//! attaches what `sonotrack-calib` estimated from that holder's own calibration recordings.
//! Every value is drawn from the session's (or the holder's) seed, so a file stays reproducible.

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};
use sonotrack_shared::board::Board;

use crate::rng::{hash, normal_from, unit, Rng};

/// Which error sources a session carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Profile {
    /// Everything perfect: the floor of every figure.
    Ideal,
    /// Every source on, at the magnitudes the README justifies.
    Realistic,
}

impl Profile {
    pub fn name(self) -> &'static str {
        match self {
            Profile::Ideal => "ideal",
            Profile::Realistic => "realistic",
        }
    }
}

/// The named sources, for turning one off (`--without`) or on alone (the error budget).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Source {
    /// The holder's calibration as `sonotrack-calib` estimated it (bench sets and `--calibration`).
    Calibration,
    Board,
    Optics,
    Clocks,
    Ultrasound,
}

impl Source {
    pub const ALL: [Source; 5] = [Source::Calibration, Source::Board, Source::Optics, Source::Clocks, Source::Ultrasound];
    pub fn name(self) -> &'static str {
        match self {
            Source::Calibration => "calibration",
            Source::Board => "board",
            Source::Optics => "optics",
            Source::Clocks => "clocks",
            Source::Ultrasound => "ultrasound",
        }
    }
}

/// The board as printed and laid down.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BoardPrint {
    /// Largest print scale error per axis (uniform in +-), fraction.
    pub scale_error: f64,
    /// Peak lift of the sheet off the table, mm (a smooth, per-session shape).
    pub warp_mm: f64,
    /// 1-sigma misplacement of each tag in the plane, mm.
    pub tag_position_mm: f64,
}

/// The webcam's optics, sensor and exposure control.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Optics {
    /// Fixed focus distance, mm (0: every depth sharp).
    pub focus_mm: f64,
    /// Entrance pupil diameter, mm (focal length over f-number).
    pub aperture_mm: f64,
    /// The lens's own blur (1 sigma, px) even in focus.
    pub lens_blur_px: f64,
    /// Largest thin-prism coefficient (s1, s3 of OpenCV's model), uniform in +-.
    pub prism: f64,
    /// Auto-exposure: mean seconds between steps, and the largest step (fraction).
    pub exposure_step_s: f64,
    pub exposure_step: f64,
    /// Nominal exposure, ms (the ideal profile's 10; longer in dim rooms).
    pub exposure_ms: f64,
    /// Scene light relative to the ideal's: below 1 the sensor's analog gain amplifies noise.
    pub light: f64,
    /// Specular glare of a glossy print: peak added radiance and lobe width (degrees).
    pub glare: f64,
    pub glare_lobe_deg: f64,
    /// Fraction of the light the hand's shadow takes away.
    pub shadow: f64,
    /// MJPEG quality the camera sends.
    pub jpeg_quality: i32,
}

/// Stamps and transport.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Clocks {
    /// 1-sigma spread of the V4L2 stamps, ns.
    pub stamp_jitter_ns: i64,
    /// 1-sigma spread of each frame's true start around the crystal's period, ns.
    pub interval_jitter_ns: i64,
    /// Bursts of lost frames per stream: mean per minute and mean length (frames).
    pub bursts_per_min: f64,
    pub burst_frames: f64,
}

/// What a real scanner and grabber do to the B-mode video.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct UsRealism {
    /// Largest axial strain of the tissue under the probe (fraction, at the skin).
    pub compression: f64,
    /// Mean seconds between losses of contact at one end of the array, and the widest (fraction of the array).
    pub contact_loss_s: f64,
    pub contact_loss_width: f64,
    /// Mean seconds between the operator's gain changes, and the dB per step of half the
    /// level: a step moves up to this much, and the gain stays within twice it either way.
    pub gain_change_s: f64,
    pub gain_change_db: f64,
    /// The grabber's rescaling error (fraction, per axis, uniform in +-).
    pub grabber_scale: f64,
    /// Interlaced capture: odd rows are the field 1/60 s older.
    pub interlace: bool,
}

/// Every source's settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Realism {
    pub profile: Profile,
    pub board: Option<BoardPrint>,
    pub optics: Option<Optics>,
    pub clocks: Option<Clocks>,
    pub ultrasound: Option<UsRealism>,
    /// Attach the holder's estimated calibration (the caller provides it).
    pub estimated_calibration: bool,
}

impl Default for Realism {
    fn default() -> Self {
        Realism::ideal()
    }
}

impl Realism {
    pub fn ideal() -> Self {
        Realism { profile: Profile::Ideal, board: None, optics: None, clocks: None, ultrasound: None, estimated_calibration: false }
    }

    pub fn realistic() -> Self {
        Realism {
            profile: Profile::Realistic,
            board: Some(BoardPrint { scale_error: 0.002, warp_mm: 1.0, tag_position_mm: 0.08 }),
            optics: Some(Optics {
                focus_mm: 600.0,
                aperture_mm: 1.4,
                lens_blur_px: 0.45,
                prism: 0.002,
                exposure_step_s: 6.0,
                exposure_step: 0.25,
                exposure_ms: 16.0,
                light: 0.35,
                glare: 0.6,
                glare_lobe_deg: 6.0,
                shadow: 0.45,
                jpeg_quality: 70,
            }),
            clocks: Some(Clocks { stamp_jitter_ns: 1_000_000, interval_jitter_ns: 300_000, bursts_per_min: 2.0, burst_frames: 4.0 }),
            ultrasound: Some(UsRealism {
                compression: 0.06,
                contact_loss_s: 9.0,
                contact_loss_width: 0.3,
                gain_change_s: 12.0,
                gain_change_db: 4.0,
                grabber_scale: 0.004,
                interlace: true,
            }),
            estimated_calibration: true,
        }
    }

    pub fn of(profile: Profile) -> Self {
        match profile {
            Profile::Ideal => Realism::ideal(),
            Profile::Realistic => Realism::realistic(),
        }
    }

    /// The realistic settings of `sources` only (the error budget's rows).
    pub fn only(sources: &[Source]) -> Self {
        let mut r = Realism::realistic();
        for s in Source::ALL.iter().filter(|s| !sources.contains(s)) {
            r.turn_off(*s);
        }
        r
    }

    pub fn turn_off(&mut self, s: Source) {
        match s {
            Source::Calibration => self.estimated_calibration = false,
            Source::Board => self.board = None,
            Source::Optics => self.optics = None,
            Source::Clocks => self.clocks = None,
            Source::Ultrasound => self.ultrasound = None,
        }
    }

    /// The sources that are on.
    pub fn sources(&self) -> Vec<Source> {
        let on =
            [self.estimated_calibration, self.board.is_some(), self.optics.is_some(), self.clocks.is_some(), self.ultrasound.is_some()];
        Source::ALL.into_iter().zip(on).filter_map(|(s, on)| on.then_some(s)).collect()
    }
}

/// One printed board laid on a table: where each nominal board point really is.
///
/// The nominal board frame stays the frame of every pose and of the truth: the print's scale
/// is about tag 0's outer corner, as a user who trusts the nominal board model would have it.
#[derive(Clone, Debug)]
pub struct PrintedBoard {
    pub nominal: Board,
    scale: [f64; 2],
    /// Per tag, its in-plane offset, mm.
    offsets: Vec<[f64; 2]>,
    /// Warp: the lift (mm) on a grid of `LIFT_STEP_MM` over the board (empty when flat); every
    /// ray of every sample needs it, and the modes' cosines are too slow for that.
    lift: Vec<f32>,
    lift_cols: usize,
    extent: (f64, f64),
    /// Reciprocals the per-sample lookups multiply by.
    inv_scale: [f64; 2],
    inv_pitch: f64,
    inv_cell: f64,
}

/// Spacing of the lift grid, mm: bilinear interpolation of the warp's smooth modes is good to
/// about 1e-3 mm there, and the grid (90 KB) stays in cache.
const LIFT_STEP_MM: f64 = 5.0;

impl PrintedBoard {
    /// The perfect board.
    pub fn exact(nominal: Board) -> Self {
        Self::assemble(nominal, [1.0; 2], vec![[0.0; 2]; nominal.tag_count() as usize], Vec::new(), 0)
    }

    /// A print (scale and tag placement from `print_seed`) laid down with a warp from `lay_seed`.
    pub fn new(nominal: Board, p: &BoardPrint, print_seed: u64, lay_seed: u64) -> Self {
        let mut r = Rng::new(print_seed, 0x5052_494e);
        let scale = [1.0 + r.range(-p.scale_error, p.scale_error), 1.0 + r.range(-p.scale_error, p.scale_error)];
        let offsets = (0..nominal.tag_count()).map(|_| [p.tag_position_mm * r.normal(), p.tag_position_mm * r.normal()]).collect();
        let mut w = Rng::new(lay_seed, 0x5741_5250);
        // A sheet on a table rests on it in most places and lifts in broad bumps and at curled
        // edges: the lowest modes of a plate, then scaled to the peak lift.
        let mut modes: Vec<(f64, f64, f64)> = [(1.0, 1.0), (2.0, 1.0), (1.0, 2.0), (2.0, 2.0), (3.0, 1.0)]
            .iter()
            .map(|&(m, n)| (m, n, w.range(-1.0, 1.0) / (m * n)))
            .collect();
        let extent = nominal.extent_mm();
        let shape = |modes: &[(f64, f64, f64)], x: f64, y: f64| Self::mode_sum(modes, extent, x, y);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for i in 0..=40 {
            for j in 0..=40 {
                let v = shape(&modes, extent.0 * i as f64 / 40.0, extent.1 * j as f64 / 40.0);
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
        // Resting on the table: the lowest point touches it (lift 0), the highest lifts warp_mm.
        let span = (hi - lo).max(1e-9);
        for m in &mut modes {
            m.2 *= p.warp_mm / span;
        }
        modes.push((0.0, 0.0, -lo * p.warp_mm / span));
        let cols = (extent.0 / LIFT_STEP_MM).ceil() as usize + 2;
        let rows = (extent.1 / LIFT_STEP_MM).ceil() as usize + 2;
        let lift = (0..rows * cols)
            .map(|k| Self::mode_sum(&modes, extent, (k % cols) as f64 * LIFT_STEP_MM, (k / cols) as f64 * LIFT_STEP_MM) as f32)
            .collect();
        Self::assemble(nominal, scale, offsets, lift, cols)
    }

    fn assemble(nominal: Board, scale: [f64; 2], offsets: Vec<[f64; 2]>, lift: Vec<f32>, lift_cols: usize) -> Self {
        PrintedBoard {
            extent: nominal.extent_mm(),
            inv_scale: scale.map(|s| 1.0 / s),
            inv_pitch: 1.0 / nominal.pitch_mm(),
            inv_cell: 1.0 / nominal.cell_mm(),
            nominal,
            scale,
            offsets,
            lift,
            lift_cols,
        }
    }

    fn mode_sum(modes: &[(f64, f64, f64)], extent: (f64, f64), x: f64, y: f64) -> f64 {
        use std::f64::consts::PI;
        modes.iter().map(|&(m, n, a)| if m == 0.0 { a } else { a * (PI * m * x / extent.0).cos() * (PI * n * y / extent.1).cos() }).sum()
    }

    /// How far the sheet lifts off the table at board point `(x, y)`, mm (towards the cameras).
    #[inline]
    pub fn lift_mm(&self, x: f64, y: f64) -> f64 {
        // Off the sheet the table is flat.
        if self.lift.is_empty() || !(x >= 0.0 && y >= 0.0 && x <= self.extent.0 && y <= self.extent.1) {
            return 0.0;
        }
        let (gx, gy) = (x * (1.0 / LIFT_STEP_MM), y * (1.0 / LIFT_STEP_MM));
        let (i, j) = (gx as usize, gy as usize);
        let (tx, ty) = (gx - i as f64, gy - j as f64);
        let k = j * self.lift_cols + i;
        let g = &self.lift[k..k + self.lift_cols + 2];
        let (a, b, c, d) = (g[0] as f64, g[1] as f64, g[self.lift_cols] as f64, g[self.lift_cols + 1] as f64);
        a + (b - a) * tx + (c - a) * ty + (a - b - c + d) * tx * ty
    }

    /// The print's scale per axis.
    pub fn scale(&self) -> [f64; 2] {
        self.scale
    }

    /// Where a point printed at nominal `(x, y)` of tag `id` really lies (board frame; z negative
    /// where the sheet lifts, the board's z pointing into the table).
    pub fn true_point(&self, id: u32, x: f64, y: f64) -> Point3<f64> {
        let o = self.offsets.get(id as usize).copied().unwrap_or([0.0; 2]);
        let (px, py) = ((x + o[0]) * self.scale[0], (y + o[1]) * self.scale[1]);
        Point3::new(px, py, -self.lift_mm(px, py))
    }

    /// The true corners of tag `id` (the order of `Board::tag_corners`).
    pub fn tag_corners(&self, id: u32) -> Option<[Point3<f64>; 4]> {
        self.nominal.tag_corners(id).map(|c| c.map(|p| self.true_point(id, p.x, p.y)))
    }

    /// Where a ray `o + t d` meets the sheet: the board point `(x, y)` in true coordinates.
    pub fn hit(&self, o: &Vector3<f64>, d: &Vector3<f64>) -> Option<(f64, f64, f64)> {
        if d.z <= 1e-9 {
            return None;
        }
        let mut t = -o.z / d.z;
        if !self.lift.is_empty() {
            // The lift is at most a few mm and its slope under 1 %: each fixed-point step
            // shrinks the error a hundredfold.
            for _ in 0..2 {
                let (x, y) = (o.x + t * d.x, o.y + t * d.y);
                t = (-self.lift_mm(x, y) - o.z) / d.z;
            }
        }
        (t > 0.0).then(|| (t, o.x + t * d.x, o.y + t * d.y))
    }

    /// [`Self::hit`] where the sheet's lift near the ray's hit is already known: the other
    /// samples of a pixel land within a few tenths of a millimetre of its first one, where the
    /// lift differs by thousandths.
    #[inline]
    pub fn hit_at_lift(&self, o: &Vector3<f64>, d: &Vector3<f64>, lift_mm: f64) -> Option<(f64, f64, f64)> {
        if d.z <= 1e-9 {
            return None;
        }
        let t = (-lift_mm - o.z) / d.z;
        (t > 0.0).then(|| (t, o.x + t * d.x, o.y + t * d.y))
    }

    /// Which printed cell lies at true board point `(x, y)`: the nominal board's `cell_at` of
    /// the point the printer put there.
    #[inline]
    pub fn cell_at(&self, x: f64, y: f64) -> Option<(u32, u32, u32)> {
        let b = &self.nominal;
        let (nx, ny) = (x * self.inv_scale[0], y * self.inv_scale[1]);
        // The tag whose square, with half the gap around it, holds the point; then the point
        // in that tag's own (displaced) print.
        let half_gap = 0.5 * b.gap_mm;
        let (cf, rf) = ((nx + half_gap) * self.inv_pitch, (ny + half_gap) * self.inv_pitch);
        if !(cf >= 0.0 && rf >= 0.0) {
            return None;
        }
        let (col, row) = (cf as u32, rf as u32);
        if col >= b.cols || row >= b.rows {
            return None;
        }
        let id = row * b.cols + col;
        let o = self.offsets[id as usize];
        let pitch = b.pitch_mm();
        let (u, v) = (nx - o[0] - col as f64 * pitch, ny - o[1] - row as f64 * pitch);
        if !(u >= 0.0 && v >= 0.0 && u < b.tag_size_mm && v < b.tag_size_mm) {
            return None;
        }
        Some((id, (u * self.inv_cell) as u32, (v * self.inv_cell) as u32))
    }
}

/// Times of a Poisson process of `mean_s` mean spacing over `[0, duration_s)`, from `seed`.
pub fn event_times(seed: u64, stream: u64, mean_s: f64, duration_s: f64) -> Vec<f64> {
    let mut out = Vec::new();
    if mean_s <= 0.0 {
        return out;
    }
    let mut r = Rng::new(seed, stream);
    let mut t = 0.0;
    loop {
        t += -mean_s * (1.0 - r.uniform()).max(1e-12).ln();
        if t >= duration_s {
            return out;
        }
        out.push(t);
    }
}

/// Which frames of a stream a burst takes: bursts start as a Poisson process (`per_min`) and
/// last a geometric number of frames (mean `mean_frames`).
pub fn burst_dropped(seed: u64, stream: u64, frames: usize, fps: f64, per_min: f64, mean_frames: f64) -> Vec<bool> {
    let mut out = vec![false; frames];
    if per_min <= 0.0 || frames == 0 {
        return out;
    }
    let duration = frames as f64 / fps;
    for (k, t) in event_times(seed, 0x4255_5253 ^ stream, 60.0 / per_min, duration).into_iter().enumerate() {
        let first = (t * fps) as usize;
        let u = unit(hash(&[seed, stream, k as u64, 0x4c45_4e]));
        let len = 1 + (u.max(1e-12).ln() / (1.0 - 1.0 / mean_frames.max(1.0)).max(1e-12).ln()).floor() as usize;
        for f in out.iter_mut().skip(first).take(len) {
            *f = true;
        }
    }
    out
}

/// A piecewise-constant level that steps at Poisson times by up to `step` either way
/// (multiplicative), staying within `[1 - 2 step, 1 + 2 step]`: auto-exposure, operator gain.
pub fn stepped_level(seed: u64, stream: u64, mean_s: f64, step: f64, duration_s: f64) -> Vec<(f64, f64)> {
    let mut level = 1.0;
    let mut out = vec![(0.0, 1.0)];
    for (k, t) in event_times(seed, stream, mean_s, duration_s).into_iter().enumerate() {
        let d = step * (2.0 * unit(hash(&[seed, stream, k as u64])) - 1.0);
        level = (level * (1.0 + d)).clamp(1.0 - 2.0 * step, 1.0 + 2.0 * step);
        out.push((t, level));
    }
    out
}

/// The value of a [`stepped_level`] at time `t`.
pub fn level_at(steps: &[(f64, f64)], t: f64) -> f64 {
    let i = steps.partition_point(|s| s.0 <= t);
    steps[i.saturating_sub(1)].1
}

/// Thin-prism coefficients `(s1, s3)` of one camera of a holder.
pub fn prism_of(holder_seed: u64, camera: usize, largest: f64) -> (f64, f64) {
    let h = hash(&[holder_seed, 0x5052_4953, camera as u64]);
    (largest * (2.0 * unit(h) - 1.0), largest * (2.0 * unit(h ^ 0xff) - 1.0))
}

/// Grabber rescaling `(sx, sy)` of a holder's frame grabber.
pub fn grabber_scale_of(holder_seed: u64, largest: f64) -> (f64, f64) {
    let h = hash(&[holder_seed, 0x4752_4142]);
    (1.0 + largest * (2.0 * unit(h) - 1.0), 1.0 + largest * (2.0 * unit(h ^ 0xff) - 1.0))
}

/// A standard normal drawn from coordinates.
pub fn normal_at(parts: &[u64]) -> f64 {
    normal_from(hash(parts))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_printed_board_lifts_up_to_its_warp_and_keeps_its_cells() {
        let p = BoardPrint { scale_error: 0.002, warp_mm: 1.0, tag_position_mm: 0.08 };
        let b = PrintedBoard::new(Board::default(), &p, 3, 4);
        let (ex, ey) = Board::default().extent_mm();
        let mut lifts = Vec::new();
        for i in 0..=30 {
            for j in 0..=30 {
                lifts.push(b.lift_mm(ex * i as f64 / 30.0, ey * j as f64 / 30.0));
            }
        }
        let lo = lifts.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = lifts.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        assert!(lo > -0.05 && (hi - 1.0).abs() < 0.05, "{lo} {hi}");
        // A cell's centre, printed where the tag went, reads as that cell.
        for id in [0u32, 17, 112, 224] {
            let c = Board::default().tag_corners(id).unwrap();
            let cell = Board::default().cell_mm();
            let (x, y) = (c[0].x + 2.5 * cell, c[0].y + 3.5 * cell);
            let t = b.true_point(id, x, y);
            assert_eq!(b.cell_at(t.x, t.y), Some((id, 2, 3)));
            // A ray straight down finds the lifted sheet at the same spot.
            let (_, hx, hy) = b.hit(&Vector3::new(t.x, t.y, -200.0), &Vector3::new(0.0, 0.0, 1.0)).unwrap();
            assert!((hx - t.x).abs() < 1e-9 && (hy - t.y).abs() < 1e-9);
        }
        assert!(b.scale().iter().all(|s| (s - 1.0).abs() <= 0.002));
    }

    #[test]
    fn bursts_and_steps_are_reproducible_and_bounded() {
        let a = burst_dropped(5, 1, 1800, 30.0, 2.0, 4.0);
        assert_eq!(a, burst_dropped(5, 1, 1800, 30.0, 2.0, 4.0));
        let n = a.iter().filter(|d| **d).count();
        assert!(n > 0 && n < 60, "{n}");
        let s = stepped_level(5, 2, 6.0, 0.25, 60.0);
        assert!(s.len() > 3 && s.iter().all(|x| (0.5..=1.5).contains(&x.1)));
        assert_eq!(level_at(&s, 0.0), 1.0);
        assert_eq!(level_at(&s, 59.9), s.last().unwrap().1);
    }

    #[test]
    fn only_keeps_the_named_sources() {
        assert_eq!(Realism::only(&[Source::Optics]).sources(), vec![Source::Optics]);
        assert_eq!(Realism::realistic().sources(), Source::ALL.to_vec());
        assert!(Realism::ideal().sources().is_empty());
    }
}
