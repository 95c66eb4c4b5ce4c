//! Forward compounding (Rohling 1997), the way PLUS's volume reconstructor does it: every pixel of
//! every tracked frame is carried into the output grid and its value given to the nearest voxel
//! (or to the 8 around it, with trilinear weights). In PLUS's own arithmetic (a device set's
//! `Optimization`) each pixel is blended into each voxel's value at once, and that value is
//! final; in ours (sonotrack sessions) a trilinear voxel sums values and weights and is
//! normalised at the end, while a nearest-neighbour mean keeps PLUS's integer running mean.
//! Voxels no pixel reached are then filled from their neighbourhood. Pure: frames, their
//! `ImageToReference` matrices and the settings in; a volume out.
//!
//! The pixel loops are [`crate::splat`]'s, shared with the live volume. Each thread owns a slab
//! of the output at a time and takes, in frame order, the pixels that fall in it, so every voxel
//! sees its pixels in the same order whatever the thread count: any number of threads gives the
//! same volume (PLUS's threads race on shared voxels; ours never share one). Sums are held only
//! for the slabs being pasted; the volume keeps a byte and a bit a voxel.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

use nalgebra::{Matrix4, Vector4};
use rayon::prelude::*;

use crate::plus::{Compounding, HoleFilling, Interpolation};
use crate::splat::{
    linear_value, nearest_value, paste_linear, paste_linear_plus, paste_nearest, paste_nearest_weighted, plus_linear_value, Block,
    LinearVoxel, NearestVoxel, Planes, PlusLinearVoxel, Rows, VoxelStore,
};

/// The output lattice: voxel (i, j, k) sits at `origin + (i, j, k) * spacing` in the reference frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    pub origin: [f64; 3],
    pub spacing: [f64; 3],
    pub dims: [usize; 3],
}

impl Grid {
    pub fn voxels(&self) -> usize {
        self.dims.iter().product()
    }
}

/// The pixels taken from every frame: columns `x0..=x1`, rows `y0..=y1`, and of those only the
/// ones at least `min_value` bright (PLUS's `PixelRejectionThreshold`; 0 takes all).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clip {
    pub x0: usize,
    pub x1: usize,
    pub y0: usize,
    pub y1: usize,
    pub min_value: u16,
    /// A curvilinear probe's sector, within the rectangle.
    pub fan: Option<Fan>,
}

/// PLUS's fan mask, in pixels: the sector between two angles from the vertical (degrees, either
/// order) around `origin`, between two radii. As PLUS does, a pixel on the sector's edges is left
/// out (one pixel in from each line and arc), and a fan of two zero angles is no fan.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fan {
    pub angles_deg: [f64; 2],
    pub origin: [f64; 2],
    pub radius_start: f64,
    pub radius_stop: f64,
}

impl Clip {
    /// PLUS's clip rectangle (origin and size in pixels; size 0 takes the whole frame) on a
    /// `width x height` frame: from the first whole pixel at or after the origin to the last at
    /// or before origin + size.
    pub fn from_rectangle(origin: [i64; 2], size: [i64; 2], width: usize, height: usize) -> Clip {
        if size[0] <= 0 || size[1] <= 0 {
            return Clip { x0: 0, x1: width - 1, y0: 0, y1: height - 1, min_value: 0, fan: None };
        }
        let span = |o: i64, s: i64, n: usize| ((o.max(0) as usize).min(n - 1), ((o + s).max(0) as usize).min(n - 1));
        let (x0, x1) = span(origin[0], size[0], width);
        let (y0, y1) = span(origin[1], size[1], height);
        Clip { x0, x1, y0, y1, min_value: 0, fan: None }
    }

    /// Within the rectangle, only the fan's sector.
    pub fn with_fan(self, fan: Fan) -> Clip {
        Clip { fan: (fan.angles_deg != [0.0, 0.0]).then_some(fan), ..self }
    }

    /// The runs of columns of row `y` that are pasted (at most two: a start radius can cut the
    /// middle out of a row), as PLUS's row loop chooses them.
    pub fn runs(&self, y: usize) -> [Option<(usize, usize)>; 2] {
        if y < self.y0 || y > self.y1 {
            return [None, None];
        }
        let (mut start, mut end) = (self.x0 as i64, self.x1 as i64);
        let Some(f) = self.fan else { return [Some((self.x0, self.x1)), None] };
        let (mut left, mut right) = (f.angles_deg[0].to_radians().tan(), f.angles_deg[1].to_radians().tan());
        if left > right {
            std::mem::swap(&mut left, &mut right);
        }
        let yy = y as f64 - f.origin[1];
        let ox = f.origin[0];
        start = start.max(plus_ceil(left * yy + ox + 1.0));
        end = end.min(plus_floor(right * yy + ox - 1.0));
        let stop = f.radius_stop * f.radius_stop - yy * yy;
        if stop < 0.0 {
            return [None, None];
        }
        let stop = stop.sqrt();
        start = start.max(plus_ceil(ox - stop + 1.0));
        end = end.min(plus_floor(ox + stop - 1.0));
        // PLUS empties a row its cuts leave nothing of before its inner radius is cut out
        // (which, under a pixel wide, could otherwise put a run back).
        if start > end {
            return [None, None];
        }
        let run = |a: i64, b: i64| (a <= b && b >= 0).then(|| (a.max(0) as usize, b as usize));
        let inner = f.radius_start * f.radius_start - yy * yy;
        if inner <= 0.0 {
            return [run(start, end), None];
        }
        let inner = inner.sqrt();
        let (skip_a, skip_b) = (plus_ceil(ox - inner + 1.0), plus_floor(ox + inner - 1.0));
        if skip_a < start {
            [run(start.max(skip_b + 1), end), None]
        } else if skip_b > end {
            [run(start, end.min(skip_a - 1)), None]
        } else {
            [run(start, skip_a - 1), run(skip_b + 1, end)]
        }
    }

    /// PLUS's `PixelRejectionThreshold`: a pixel darker than it (strictly) is not pasted.
    pub fn rejecting_below(self, threshold: f64) -> Clip {
        Clip { min_value: threshold.ceil().clamp(0.0, 256.0) as u16, ..self }
    }
}

/// PLUS's fan-angle detection on one frame (`EnableFanAnglesAutoDetect`): the angles of the
/// widest bright sector between `fan`'s angles, or `None` for a frame with no bright sector
/// (PLUS pastes no pixel of it). On arcs at 15, 30, 50 and 70 % of the way from the start to the
/// stop radius, sampled a pixel apart, a sector opens where at least half of the last
/// `2 * filter_radius` samples are at least `brightness_threshold` and closes where at most half
/// are; the widest over all arcs is taken, widened by 3 degrees each side and kept within `fan`.
pub fn detect_fan_angles<P: Copy + Into<f64>>(
    pixels: &[P],
    width: usize,
    height: usize,
    fan: &Fan,
    detection: &crate::plus::FanDetection,
) -> Option<[f64; 2]> {
    // PLUS truncates the origin to whole pixels and rounds sample positions half away from 0.
    let (ox, oy) = (fan.origin[0] as i64 as f64, fan.origin[1] as i64 as f64);
    let max = fan.angles_deg.map(|a| a * 0.017453292519943295);
    let n = 2 * detection.filter_radius as usize;
    let mut best: Option<(f64, f64)> = None;
    for pct in [15.0, 30.0, 50.0, 70.0] {
        let radius = fan.radius_start + (fan.radius_stop - fan.radius_start) * pct / 100.0;
        let step = 1.0 / radius;
        let count = ((max[1] - max[0]) / step) as i64;
        let samples: Vec<(f64, f64)> = (0..count.max(0))
            .filter_map(|k| {
                let angle = max[0] + k as f64 * step;
                let round = |v: f64| (v + if v >= 0.0 { 0.5 } else { -0.5 }) as i64;
                let (x, y) = (round(ox + radius * angle.sin()), round(oy + radius * angle.cos()));
                (x >= 0 && y >= 0 && (x as usize) < width && (y as usize) < height)
                    .then(|| (angle, pixels[y as usize * width + x as usize].into()))
            })
            .collect();
        let (mut open, mut lefts, mut rights) = (false, Vec::new(), Vec::new());
        for j in n..samples.len() {
            let bright = samples[j - n..j].iter().filter(|s| s.1 >= detection.brightness_threshold).count() as f64;
            if !open && bright >= n as f64 / 2.0 {
                lefts.push(samples[j - n].0);
                open = true;
            } else if open && bright <= n as f64 / 2.0 {
                rights.push(samples[j - 1].0);
                open = false;
            }
        }
        if lefts.len() > rights.len() {
            rights.push(max[1]);
        }
        // The widest sector of this arc (strictly wider than what came before), then of all.
        let mut arc = (0.0, 0.0);
        for (l, r) in lefts.iter().zip(&rights) {
            if r - l > arc.1 - arc.0 {
                arc = (*l, *r);
            }
        }
        best = match best {
            Some(b) if arc.1 - arc.0 <= b.1 - b.0 => Some(b),
            _ => Some(arc),
        };
    }
    let (left, right) = best.unwrap_or((0.0, 0.0));
    if left == 0.0 && right == 0.0 {
        return None;
    }
    let deg = |r: f64| r * 57.29577951308232;
    Some([(deg(left) + 3.0).max(fan.angles_deg[0]), (deg(right) - 3.0).min(fan.angles_deg[1])])
}

/// PLUS's floor of a double: the value first rounded to a multiple of 2^-16 (ties to even, by
/// adding 1.5 * 2^36), so that a value a hair under a whole number counts as it. The fan's edges
/// need it: tan 45 deg is 0.9999999999999999, and an exact floor moves such an edge by a pixel.
pub(crate) fn plus_floor(x: f64) -> i64 {
    const SHIFT: f64 = 103_079_215_104.0;
    (x + SHIFT) as i64 - SHIFT as i64
}

/// PLUS's ceiling, as it writes it: `-floor(-x)` with its floor.
fn plus_ceil(x: f64) -> i64 {
    -plus_floor(-x)
}

/// How pixel positions in the grid are computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Positions {
    /// Double precision.
    Double,
    /// PLUS's `Optimization="FULL"`: the pixel-to-voxel matrix in fixed point with 14 fraction
    /// bits (each entry rounded to 1/16384 voxel), positions stepped in integers, rounded half up.
    /// Over an 820-pixel row that moves a position by up to 0.025 voxel, enough to send a few
    /// percent of the pixels to another voxel than exact arithmetic would. A trilinear paste then
    /// also keeps PLUS's weights and running mean ([`crate::splat::paste_linear_plus`]).
    Fixed14,
    /// PLUS's `Optimization="PARTIAL"`: positions in doubles stepped along rows and columns,
    /// floored and rounded as PLUS does (to 2^-16 first), and PLUS's running mean in doubles.
    PlusPartial,
    /// PLUS's `Optimization="NONE"`: a matrix product per pixel, the fan tested pixel by pixel
    /// (edges not eroded), and otherwise as `PlusPartial`.
    PlusNone,
}

impl Positions {
    /// Whether a trilinear paste keeps PLUS's accumulation (all of PLUS's modes) rather than our
    /// sums.
    pub fn is_plus(self) -> bool {
        self != Positions::Double
    }
}

/// One frame to paste: `width x height` pixels, rows packed, and `T_reference_image` taking pixel
/// coordinates (column, row, 0) to millimetres in the reference frame.
#[derive(Clone, Copy, Debug)]
pub struct Frame<'a> {
    pub pixels: &'a [u8],
    pub width: usize,
    pub height: usize,
    pub t_reference_pixel: Matrix4<f64>,
}

/// The grid PLUS would choose: the axis-aligned bounds of every frame's clipped corners in the
/// reference frame, origin at the minimum, `round(range / spacing) + 1` voxels per axis.
pub fn grid_around(frames: &[Frame], clip: &Clip, spacing: [f64; 3]) -> Option<Grid> {
    grid_around_with(frames, clip, spacing, false)
}

/// [`grid_around`], with PLUS's `RecomputeOutputSpacing`: the z spacing first stretched so that
/// a whole number of voxels spans the frames' range in z.
pub fn grid_around_with(frames: &[Frame], clip: &Clip, spacing: [f64; 3], recompute_z_spacing: bool) -> Option<Grid> {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for f in frames {
        for (x, y) in [(clip.x0, clip.y0), (clip.x0, clip.y1), (clip.x1, clip.y0), (clip.x1, clip.y1)] {
            let p = f.t_reference_pixel * Vector4::new(x as f64, y as f64, 0.0, 1.0);
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
    }
    if frames.is_empty() {
        return None;
    }
    let mut spacing = spacing;
    let whole = ((hi[2] - lo[2]) / spacing[2]).floor();
    // Frames thinner than a voxel in z keep the spacing (PLUS would divide by zero).
    if recompute_z_spacing && whole >= 1.0 {
        spacing[2] = (hi[2] - lo[2]) / whole;
    }
    let dims = std::array::from_fn(|a| ((hi[a] - lo[a]) / spacing[a]).round() as usize + 1);
    Some(Grid { origin: lo, spacing, dims })
}

/// What a paste takes besides the frames and the clip (PLUS's per-frame fans, its importance
/// mask), and whether the accumulation is kept for hole filling that weighs by it.
#[derive(Clone, Copy, Debug, Default)]
pub struct PasteOptions<'a> {
    /// Each frame's own fan, in frame order (PLUS's fan-angle detection); `None` takes the clip's.
    pub fans: Option<&'a [Option<Fan>]>,
    /// PLUS's importance mask: a byte per pixel of a frame (255 a whole pixel), with
    /// [`Compounding::ImportanceMask`].
    pub mask: Option<&'a [u8]>,
    /// Keep each voxel's accumulation (PLUS's 16-bit buffer, 256 a whole pixel) in the volume.
    pub keep_accumulation: bool,
}

/// Compounds every frame into `grid` (see [`compound_volume_with`]).
pub fn compound_volume(
    grid: &Grid,
    frames: &[Frame],
    clip: &Clip,
    interpolation: Interpolation,
    compounding: Compounding,
    positions: Positions,
    threads: usize,
) -> Volume {
    compound_volume_with(grid, frames, clip, interpolation, compounding, positions, PasteOptions::default(), threads)
}

/// Compounds every frame into `grid`: pastes, normalises (a linear mean: the weighted sum over
/// the weight, rounded; a nearest-neighbour value, and PLUS's trilinear value, is already final)
/// and marks the voxels a pixel reached; a voxel none reached is 0 (but for PLUS's trilinear
/// pixels of weight too small to count, whose value PLUS keeps).
///
/// The grid is cut into slabs along z. A thread takes a slab, pastes every frame's pixels that
/// fall in it, in frame order, into its own accumulation buffer, writes the slab's 8-bit values
/// and takes the next slab. So no voxel is shared between threads, and each sees its pixels in
/// the same order whatever the slabs' size: `threads` only changes how fast. Only the threads'
/// buffers hold sums (see `slab_planes`), never the whole grid.
#[allow(clippy::too_many_arguments)]
pub fn compound_volume_with(
    grid: &Grid,
    frames: &[Frame],
    clip: &Clip,
    interpolation: Interpolation,
    compounding: Compounding,
    positions: Positions,
    options: PasteOptions,
    threads: usize,
) -> Volume {
    let plane = grid.dims[0] * grid.dims[1];
    let threads = threads.max(1);
    let per = slab_planes(grid, interpolation, compounding, positions, threads);
    let mut values = vec![0u8; grid.voxels()];
    let mut accumulation = options.keep_accumulation.then(|| vec![0u16; grid.voxels()]);
    let reached: Vec<AtomicU64> = (0..grid.voxels().div_ceil(64)).map(|_| AtomicU64::new(0)).collect();
    let jobs: Vec<SlabOut> = match accumulation.as_mut() {
        Some(acc) => {
            values.chunks_mut(per * plane).zip(acc.chunks_mut(per * plane).map(Some)).enumerate().map(|(k, (v, a))| (k, v, a)).collect()
        }
        None => values.chunks_mut(per * plane).enumerate().map(|(k, v)| (k, v, None)).collect(),
    };
    let slabs = Mutex::new(jobs.into_iter());
    let work = Slabs { slabs: &slabs, reached: &reached, per, plane, nz: grid.dims[2] };
    let clip_of = |i: usize| options.fans.map_or(*clip, |fans| fans[i].map_or(Clip { fan: None, ..*clip }, |fan| clip.with_fan(fan)));
    let weighted = compounding == Compounding::ImportanceMask;
    std::thread::scope(|scope| {
        for _ in 0..threads.min(grid.dims[2].div_ceil(per)) {
            scope.spawn(|| match (interpolation, positions) {
                (Interpolation::NearestNeighbor, _) if weighted => work.run(
                    |voxels: &mut [PlusLinearVoxel], z0, z1| {
                        let mut slab = Slab::new(grid, voxels, z0, z1);
                        let mask = options.mask.expect("an importance mask with IMPORTANCE_MASK");
                        for (i, f) in frames.iter().enumerate() {
                            let rows = Rows::new(grid.origin, grid.spacing, f);
                            paste_nearest_weighted(&rows, f, &clip_of(i), positions, slab.planes(), mask, &mut slab);
                        }
                    },
                    |v| (v[0] as u8, v[1] != 0, v[1]),
                ),
                (Interpolation::NearestNeighbor, _) => work.run(
                    |voxels: &mut [NearestVoxel], z0, z1| {
                        let mut slab = Slab::new(grid, voxels, z0, z1);
                        for (i, f) in frames.iter().enumerate() {
                            let rows = Rows::new(grid.origin, grid.spacing, f);
                            paste_nearest(&rows, f, &clip_of(i), compounding, positions, slab.planes(), &mut slab);
                        }
                    },
                    |v| {
                        let (value, reached) = nearest_value(v);
                        // PLUS adds 256 a pixel for a mean (and, unoptimised, for any mode), and
                        // sets 256 for a maximum or latest. The count stops at 255 (65280).
                        let counted = compounding == Compounding::Mean || positions == Positions::PlusNone;
                        let acc = if counted { 256 * v[1] as u16 } else { 256 * reached as u16 };
                        (value, reached, acc)
                    },
                ),
                (Interpolation::Linear, _) if positions.is_plus() => work.run(
                    |voxels: &mut [PlusLinearVoxel], z0, z1| {
                        let mut slab = Slab::new(grid, voxels, z0, z1);
                        for (i, f) in frames.iter().enumerate() {
                            let rows = Rows::new(grid.origin, grid.spacing, f);
                            let place = (positions, slab.planes(), grid.dims);
                            paste_linear_plus(&rows, f, &clip_of(i), compounding, place, options.mask, &mut slab);
                        }
                    },
                    |v| {
                        let (value, reached) = plus_linear_value(v);
                        (value, reached, v[1])
                    },
                ),
                (Interpolation::Linear, _) => work.run(
                    |voxels: &mut [LinearVoxel], z0, z1| {
                        let mut slab = Slab::new(grid, voxels, z0, z1);
                        for (i, f) in frames.iter().enumerate() {
                            let rows = Rows::new(grid.origin, grid.spacing, f);
                            paste_linear(&rows, f, &clip_of(i), compounding, slab.planes(), options.mask, &mut slab);
                        }
                    },
                    |v| {
                        let (value, reached) = linear_value(compounding, v);
                        (value, reached, (v[1] * 256.0).round().min(65535.0) as u16)
                    },
                ),
            });
        }
    });
    let words = reached.into_iter().map(AtomicU64::into_inner).collect();
    Volume { grid: *grid, values, hit: VoxelMask { words, len: grid.voxels() }, accumulation }
}

/// A slab's part of the output: its index, its values and (when kept) its accumulation.
type SlabOut<'v> = (usize, &'v mut [u8], Option<&'v mut [u16]>);

/// The bytes a voxel takes while it is being pasted ([`NearestVoxel`], [`LinearVoxel`],
/// [`PlusLinearVoxel`]); the live volume's voxels take the same for good
/// ([`crate::live::LiveVolume::bytes_per_voxel`]).
pub fn accumulator_bytes(interpolation: Interpolation, compounding: Compounding, positions: Positions) -> usize {
    match (interpolation, positions) {
        // The importance mask's weights need 16 bits.
        (Interpolation::NearestNeighbor, _) if compounding == Compounding::ImportanceMask => std::mem::size_of::<PlusLinearVoxel>(),
        (Interpolation::NearestNeighbor, _) => std::mem::size_of::<NearestVoxel>(),
        (Interpolation::Linear, Positions::Double) => std::mem::size_of::<LinearVoxel>(),
        (Interpolation::Linear, _) => std::mem::size_of::<PlusLinearVoxel>(),
    }
}

/// Planes a slab: the threads' buffers together hold at most 1.25 bytes a voxel of the grid, so
/// that with the 8-bit volume and its 1-bit mask the memory stays within 2.5 times the volume;
/// and at least three slabs a thread, so that a sweep that crowds some slabs does not leave a core
/// idle. Thinner slabs cost time: a cell cut by a slab's edge is pasted by both slabs.
fn slab_planes(grid: &Grid, interpolation: Interpolation, compounding: Compounding, positions: Positions, threads: usize) -> usize {
    let nz = grid.dims[2];
    let by_memory = 5 * nz / (4 * threads * accumulator_bytes(interpolation, compounding, positions));
    by_memory.min(nz.div_ceil(threads * 3)).max(1)
}

/// The accumulation buffer's bytes [`compound_volume`] needs for `grid` on `threads` threads,
/// besides the volume and its mask.
pub fn working_bytes(grid: &Grid, interpolation: Interpolation, compounding: Compounding, positions: Positions, threads: usize) -> usize {
    let threads = threads.max(1);
    let per = slab_planes(grid, interpolation, compounding, positions, threads);
    threads.min(grid.dims[2].div_ceil(per)) * per * grid.dims[0] * grid.dims[1] * accumulator_bytes(interpolation, compounding, positions)
}

/// The slabs still to paste, shared by the threads.
struct Slabs<'s, 'v> {
    slabs: &'s Mutex<std::vec::IntoIter<SlabOut<'v>>>,
    reached: &'s [AtomicU64],
    per: usize,
    plane: usize,
    nz: usize,
}

impl Slabs<'_, '_> {
    /// Takes slabs until none is left: `paste(buffer, z0, z1)` accumulates planes `z0..z1`, and
    /// `value` turns a voxel's accumulator into its value (0 where no pixel reached it), whether
    /// a pixel reached it, and its accumulation.
    fn run<V: Copy + Default>(&self, paste: impl Fn(&mut [V], usize, usize), value: impl Fn(&V) -> (u8, bool, u16)) {
        let mut buffer: Vec<V> = Vec::new();
        loop {
            let Some((k, out, mut acc)) = self.slabs.lock().expect("no thread panics holding the slabs").next() else { return };
            let (z0, z1) = (k * self.per, ((k + 1) * self.per).min(self.nz));
            if buffer.is_empty() {
                buffer = vec![V::default(); self.per * self.plane];
            }
            let slab = &mut buffer[..out.len()];
            // Zeros written, not only allocated: a fresh allocation reads as the kernel's shared
            // zero page, and a first read-modify-write then faults twice, the second fault
            // flushing every core's TLB (half the time of a trilinear paste on a 33 M-voxel grid
            // when the whole grid was one buffer).
            slab.fill(V::default());
            paste(slab, z0, z1);
            // A word of the mask at a time: its 64 voxels' values and bits.
            let base = z0 * self.plane;
            let mut i = 0;
            while i < out.len() {
                let (word_at, first_bit) = ((base + i) / 64, (base + i) % 64);
                let n = (64 - first_bit).min(out.len() - i);
                let mut word = 0u64;
                for (j, (o, v)) in out[i..i + n].iter_mut().zip(&slab[i..i + n]).enumerate() {
                    let (x, reached, weight) = value(v);
                    *o = x;
                    if let Some(a) = acc.as_deref_mut() {
                        a[i + j] = weight;
                    }
                    word |= (reached as u64) << (first_bit + j);
                }
                if word != 0 {
                    self.reached[word_at].fetch_or(word, Ordering::Relaxed);
                }
                i += n;
            }
        }
    }
}

/// One slab's voxels, planes `z0..z1` of the grid: the store a thread pastes into.
pub struct Slab<'a, V> {
    pub voxels: &'a mut [V],
    pub nx: usize,
    pub ny: usize,
    pub z0: i64,
    pub z1: i64,
}

impl<'a, V> Slab<'a, V> {
    /// Planes `z0..z1` of `grid`, held in `voxels`.
    pub fn new(grid: &Grid, voxels: &'a mut [V], z0: usize, z1: usize) -> Self {
        Slab { voxels, nx: grid.dims[0], ny: grid.dims[1], z0: z0 as i64, z1: z1 as i64 }
    }

    /// The planes a paste into this slab is for.
    pub fn planes(&self) -> Planes {
        Some((self.z0, self.z1))
    }
}

impl<V> VoxelStore for Slab<'_, V> {
    type Voxel = V;

    #[inline(always)]
    fn voxel(&mut self, [i, j, k]: [i64; 3]) -> Option<&mut V> {
        if i < 0 || j < 0 || i >= self.nx as i64 || j >= self.ny as i64 || k < self.z0 || k >= self.z1 {
            return None;
        }
        // In range (checked above): the index cannot overflow, and is computed without checks.
        let at = ((k - self.z0) as usize).wrapping_mul(self.ny).wrapping_add(j as usize).wrapping_mul(self.nx).wrapping_add(i as usize);
        Some(&mut self.voxels[at])
    }

    #[inline(always)]
    fn block(&mut self, b: [i64; 3]) -> Option<Block<'_, V>> {
        let (nx, ny) = (self.nx as i64, self.ny as i64);
        let inner = b[0] >= 0 && b[1] >= 0 && b[0] < nx - 1 && b[1] < ny - 1 && b[2] >= self.z0 && b[2] < self.z1 - 1;
        inner.then(|| Block {
            at: ((b[2] - self.z0) as usize * self.ny + b[1] as usize) * self.nx + b[0] as usize,
            row: self.nx,
            plane: self.nx * self.ny,
            voxels: &mut *self.voxels,
        })
    }
}

/// A compounded volume: its values (8-bit, or float from float frames) and which voxels any pixel
/// reached (and, when asked for, each voxel's accumulation).
pub struct Volume<V = u8> {
    pub grid: Grid,
    pub values: Vec<V>,
    pub hit: VoxelMask,
    pub accumulation: Option<Vec<u16>>,
}

/// A voxel value hole filling can compute with: 8-bit or float, as PLUS's volumes are.
pub trait Sample: Copy + Default + Send + Sync {
    fn to_f64(self) -> f64;
    /// PLUS's cast of a computed value to the voxel type: truncation for 8-bit (saturating at
    /// the ends), the nearest float for float.
    fn from_f64(v: f64) -> Self;
    fn is_zero(self) -> bool;
}

impl Sample for u8 {
    fn to_f64(self) -> f64 {
        self as f64
    }
    fn from_f64(v: f64) -> Self {
        v as u8
    }
    fn is_zero(self) -> bool {
        self == 0
    }
}

impl Sample for f32 {
    fn to_f64(self) -> f64 {
        self as f64
    }
    fn from_f64(v: f64) -> Self {
        v as f32
    }
    fn is_zero(self) -> bool {
        self == 0.0
    }
}

/// One bit a voxel, in the volume's order (x fastest).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct VoxelMask {
    words: Vec<u64>,
    len: usize,
}

impl VoxelMask {
    pub fn from_fn(len: usize, mut set: impl FnMut(usize) -> bool) -> VoxelMask {
        let mut words = vec![0u64; len.div_ceil(64)];
        for i in (0..len).filter(|&i| set(i)) {
            words[i / 64] |= 1 << (i % 64);
        }
        VoxelMask { words, len }
    }

    #[inline]
    pub fn get(&self, i: usize) -> bool {
        assert!(i < self.len, "voxel {i} of {}", self.len);
        self.words[i / 64] >> (i % 64) & 1 == 1
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// How many voxels are set.
    pub fn count(&self) -> usize {
        self.words.iter().map(|w| w.count_ones() as usize).sum()
    }
}

/// The 13 line directions a stick may take through a hole.
const STICKS: [[i64; 3]; 13] = [
    [1, 0, 0],
    [0, 1, 0],
    [0, 0, 1],
    [1, 1, 0],
    [1, 0, 1],
    [0, 1, 1],
    [1, -1, 0],
    [1, 0, -1],
    [0, 1, -1],
    [1, 1, 1],
    [-1, 1, 1],
    [1, -1, 1],
    [-1, -1, 1],
];

/// Fills the voxels no pixel reached, each from the volume as pasted (never from a voxel filled
/// before it): the kernels are tried in order until one gives a value; a hole none can fill is
/// 0. Returns how many holes were filled. The kernels read reached voxels only, so a hole is
/// filled in place, a few planes at a time, without a copy of the volume. Each kernel does its
/// arithmetic as PLUS's does (single-precision kernels, double sums over x, then y, then z
/// innermost, a truncating cast), so the filled volume is PLUS's to the bit.
/// [`HoleFilling::GaussianAccumulation`] needs the volume's accumulation
/// ([`PasteOptions::keep_accumulation`]).
pub fn fill_holes<V: Sample>(volume: &mut Volume<V>, kernels: &[HoleFilling]) -> usize {
    let [nx, ny, nz] = volume.grid.dims;
    let plane = nx * ny;
    let at = |x: i64, y: i64, z: i64| (z as usize * ny + y as usize) * nx + x as usize;
    let inside = |x: i64, y: i64, z: i64| x >= 0 && y >= 0 && z >= 0 && x < nx as i64 && y < ny as i64 && z < nz as i64;
    let tables: Vec<Vec<f32>> = kernels.iter().map(kernel_table).collect();
    let batch = 8;
    let mut filled_planes = vec![V::default(); batch.min(nz) * plane];
    let mut filled = 0;
    for z0 in (0..nz).step_by(batch) {
        let z1 = (z0 + batch).min(nz);
        let out = &mut filled_planes[..(z1 - z0) * plane];
        let pasted = &*volume;
        out.par_chunks_mut(plane).enumerate().for_each(|(dz, plane)| {
            let z = z0 + dz;
            for y in 0..ny {
                for x in 0..nx {
                    let here = (x as i64, y as i64, z as i64);
                    if pasted.hit.get(at(here.0, here.1, here.2)) {
                        continue;
                    }
                    let mut value = None;
                    for (k, kernel) in kernels.iter().enumerate() {
                        let cube = Cube { volume: pasted, here, at: &at, inside: &inside };
                        value = match *kernel {
                            HoleFilling::Stick { length_limit, sticks_to_use } => {
                                stick(pasted, here, length_limit, sticks_to_use, &at, &inside)
                            }
                            HoleFilling::Gaussian { size, min_ratio, .. } | HoleFilling::DistanceWeightInverse { size, min_ratio } => {
                                cube.weighted(size, min_ratio, &tables[k], None)
                            }
                            HoleFilling::GaussianAccumulation { size, min_ratio, .. } => {
                                let acc = pasted.accumulation.as_deref().expect("GAUSSIAN_ACCUMULATION needs the accumulation kept");
                                cube.weighted(size, min_ratio, &tables[k], Some(acc))
                            }
                            HoleFilling::NearestNeighbor { size, min_ratio } => cube.nearest(size, min_ratio),
                        };
                        if value.is_some() {
                            break;
                        }
                    }
                    plane[y * nx + x] = value.unwrap_or_default();
                }
            }
        });
        // As PLUS: a hole no kernel fills is 0, even where a pixel of weight too small to count
        // left a value.
        let base = z0 * plane;
        for (i, &v) in out.iter().enumerate() {
            if !volume.hit.get(base + i) {
                volume.values[base + i] = v;
                filled += !v.is_zero() as usize;
            }
        }
    }
    filled
}

/// A kernel's weights over its cube, x fastest, as PLUS tabulates them in single precision: a
/// Gaussian (`exp` in double, its factor in float) or the inverse distance (0 at the centre).
fn kernel_table(kernel: &HoleFilling) -> Vec<f32> {
    let (size, stdev) = match *kernel {
        HoleFilling::Gaussian { size, stdev, .. } | HoleFilling::GaussianAccumulation { size, stdev, .. } => (size, Some(stdev)),
        HoleFilling::DistanceWeightInverse { size, .. } => (size, None),
        HoleFilling::NearestNeighbor { .. } | HoleFilling::Stick { .. } => return Vec::new(),
    };
    let n = size as usize;
    let range = (size - 1) as f32 / 2.0;
    let offsets = |i: usize| [(i % n) as f32 - range, ((i / n) % n) as f32 - range, (i / (n * n)) as f32 - range];
    match stdev {
        Some(stdev) => {
            let divisor = stdev * stdev * 2.0;
            let term = ((2.0 * std::f64::consts::PI).powf(1.5) * (stdev as f64).powf(3.0)) as f32;
            (0..n * n * n)
                .map(|i| {
                    let [x, y, z] = offsets(i).map(|d| d as f64);
                    let e = -(x * x / divisor as f64 + y * y / divisor as f64 + z * z / divisor as f64);
                    ((1.0f32 / term) as f64 * e.exp()) as f32
                })
                .collect()
        }
        None => (0..n * n * n)
            .map(|i| {
                let [x, y, z] = offsets(i);
                let distance = (x * x + y * y + z * z).sqrt();
                if distance != 0.0 {
                    (1.0f32 / distance).abs()
                } else {
                    0.0
                }
            })
            .collect(),
    }
}

/// The cube of reached voxels around a hole.
struct Cube<'a, V, A, I> {
    volume: &'a Volume<V>,
    here: (i64, i64, i64),
    at: &'a A,
    inside: &'a I,
}

impl<V: Sample, A: Fn(i64, i64, i64) -> usize, I: Fn(i64, i64, i64) -> bool> Cube<'_, V, A, I> {
    /// The reached voxels of the `size`^3 cube weighted by `kernel` (times their accumulation
    /// when given): their weighted mean, truncated, if the weight is not 0 and more than
    /// `min_ratio` of the cube is reached.
    fn weighted(&self, size: i32, min_ratio: f32, kernel: &[f32], accumulation: Option<&[u16]>) -> Option<V> {
        let (x, y, z) = self.here;
        let (r, n) = (((size - 1) / 2) as i64, size as i64);
        let (mut sum, mut weight, mut known) = (0.0f64, 0.0f64, 0usize);
        for a in x - r..=x + r {
            for b in y - r..=y + r {
                for c in z - r..=z + r {
                    if !(self.inside)(a, b, c) || !self.volume.hit.get((self.at)(a, b, c)) {
                        continue;
                    }
                    let i = (self.at)(a, b, c);
                    let k = kernel[(n * n * (c - z + r) + n * (b - y + r) + (a - x + r)) as usize];
                    let w = match accumulation {
                        Some(acc) => (acc[i] as f32 * k) as f64,
                        None => k as f64,
                    };
                    sum += self.volume.values[i].to_f64() * w;
                    weight += w;
                    known += 1;
                }
            }
        }
        (weight != 0.0 && known as f64 / (n * n * n) as f64 > min_ratio as f64).then(|| V::from_f64(sum / weight))
    }

    /// The mean of the reached voxels of the smallest cube (edge 3, 5 ... `size`) that has any,
    /// truncated, if they are more than `min_ratio` of the `size`^3 cube.
    fn nearest(&self, size: i32, min_ratio: f32) -> Option<V> {
        let (x, y, z) = self.here;
        for r in 1..=((size - 1) / 2) as i64 {
            let (mut sum, mut known) = (0.0f64, 0usize);
            for a in x - r..=x + r {
                for b in y - r..=y + r {
                    for c in z - r..=z + r {
                        if (self.inside)(a, b, c) && self.volume.hit.get((self.at)(a, b, c)) {
                            sum += self.volume.values[(self.at)(a, b, c)].to_f64();
                            known += 1;
                        }
                    }
                }
            }
            if known > 0 {
                let n = size as f64;
                return (known as f64 / (n * n * n) > min_ratio as f64).then(|| V::from_f64(sum / known as f64));
            }
        }
        None
    }
}

fn stick<V: Sample>(
    volume: &Volume<V>,
    (x, y, z): (i64, i64, i64),
    limit: i32,
    sticks_to_use: usize,
    at: &impl Fn(i64, i64, i64) -> usize,
    inside: &impl Fn(i64, i64, i64) -> bool,
) -> Option<V> {
    // The nearest reached voxel along `d`, at most `max_steps` away: (steps, value).
    let walk = |d: &[i64; 3], sign: i64, max_steps: i32| -> Option<(i32, f64)> {
        (1..=max_steps).find_map(|j| {
            let (a, b, c) = (x + sign * d[0] * j as i64, y + sign * d[1] * j as i64, z + sign * d[2] * j as i64);
            if !inside(a, b, c) {
                return Some(None);
            }
            let i = at(a, b, c);
            volume.hit.get(i).then(|| Some((j, volume.values[i].to_f64())))
        })?
    };
    let mut scored: Vec<(f64, f64)> = Vec::with_capacity(STICKS.len());
    for d in &STICKS {
        // A stick spans at most `limit` voxels, the hole included.
        let Some((fwd, fwd_value)) = walk(d, 1, limit - 1) else { continue };
        let Some((rvs, rvs_value)) = walk(d, -1, limit - 1 - fwd) else { continue };
        let total = (fwd + rvs + 1) as f64;
        let w_fwd = (rvs + 1) as f64 / total;
        let length = total * ((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) as f64).sqrt();
        // PLUS casts each stick's value to the voxel type (truncating) before it is weighed.
        scored.push((1.0 / length, V::from_f64((1.0 - w_fwd) * rvs_value + w_fwd * fwd_value).to_f64()));
    }
    // The best-scoring sticks (all of those tied), until enough are used.
    let (mut used, mut sum, mut weight) = (0, 0.0, 0.0);
    while used < sticks_to_use {
        let best = scored.iter().map(|s| s.0).fold(0.0, f64::max);
        if best == 0.0 {
            break;
        }
        for s in scored.iter_mut().filter(|s| s.0 == best) {
            sum += s.1 * s.0;
            weight += s.0;
            used += 1;
            s.0 = 0.0;
        }
    }
    (weight > 0.0).then(|| V::from_f64(sum / weight))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trilinear_sums_match_pixel_by_pixel_pasting_for_any_thread_count() {
        // Frames tilted through the grid, 0.3 mm pixels on a 1 mm grid: several pixels a cell,
        // cells cut by the slabs' boundaries.
        let (w, h) = (60usize, 40usize);
        let pixels: Vec<u8> = (0..w * h).map(|i| (i * 37 % 251) as u8).collect();
        let frames: Vec<Frame> = (0..9)
            .map(|k| {
                let r = nalgebra::Rotation3::from_euler_angles(0.4, 0.15 * k as f64, 0.3).to_homogeneous();
                let mut m = r * Matrix4::new_nonuniform_scaling(&nalgebra::Vector3::new(0.3, 0.3, 1.0));
                m[(0, 3)] = 0.7 * k as f64;
                m[(2, 3)] = 0.45 * k as f64;
                Frame { pixels: &pixels, width: w, height: h, t_reference_pixel: m }
            })
            .collect();
        let clip = Clip::from_rectangle([0, 0], [0, 0], w, h);
        let grid = grid_around(&frames, &clip, [1.0; 3]).unwrap();
        let plane = grid.dims[0] * grid.dims[1];
        // The sums of slabs of `per` planes, side by side.
        let sums = |per: usize| {
            let mut voxels = vec![[0f32; 2]; grid.voxels()];
            for (k, slab) in voxels.chunks_mut(per * plane).enumerate() {
                let mut slab = Slab::new(&grid, slab, k * per, ((k + 1) * per).min(grid.dims[2]));
                for f in &frames {
                    paste_linear(&Rows::new(grid.origin, grid.spacing, f), f, &clip, Compounding::Mean, slab.planes(), None, &mut slab);
                }
            }
            voxels
        };
        let one = sums(grid.dims[2]);
        for per in [1, 2, 3, 5] {
            assert!(sums(per) == one, "slabs of {per} planes give other sums than one slab");
        }
        let volume = |threads| compound_volume(&grid, &frames, &clip, Interpolation::Linear, Compounding::Mean, Positions::Double, threads);
        let single = volume(1);
        for threads in [2, 3, 5] {
            let v = volume(threads);
            assert!(v.values == single.values && v.hit == single.hit, "{threads} threads give another volume than 1");
        }
        assert_eq!(single.hit.count(), one.iter().filter(|v| v[1] > 0.0).count());
        // Every pixel's eight weights added one by one, in f64.
        let mut reference = vec![[0f64; 2]; grid.voxels()];
        let [nx, ny, nz] = grid.dims;
        for f in &frames {
            let m = crate::splat::pixel_to_index(grid.origin, grid.spacing, f);
            for y in 0..h {
                for x in 0..w {
                    let p = m * nalgebra::Vector4::new(x as f64, y as f64, 0.0, 1.0);
                    let b = [p[0].floor(), p[1].floor(), p[2].floor()];
                    for c in 0..8 {
                        let o = [(c & 1) as f64, ((c >> 1) & 1) as f64, (c >> 2) as f64];
                        let weight: f64 = (0..3).map(|a| if o[a] == 1.0 { p[a] - b[a] } else { 1.0 - (p[a] - b[a]) }).product();
                        let (i, j, k) = (b[0] + o[0], b[1] + o[1], b[2] + o[2]);
                        if i >= 0.0 && j >= 0.0 && k >= 0.0 && (i as usize) < nx && (j as usize) < ny && (k as usize) < nz {
                            let at = (k as usize * ny + j as usize) * nx + i as usize;
                            reference[at][0] += weight * pixels[y * w + x] as f64;
                            reference[at][1] += weight;
                        }
                    }
                }
            }
        }
        let reached = reference.iter().filter(|r| r[1] > 0.0).count();
        assert!(reached > 1000, "{reached}");
        for (got, want) in one.iter().zip(&reference) {
            for k in 0..2 {
                assert!((got[k] as f64 - want[k]).abs() <= 1e-4 * (1.0 + want[k].abs()), "{got:?} against {want:?}");
            }
        }
    }

    #[test]
    fn pixels_darker_than_the_rejection_threshold_are_not_pasted() {
        // Left half 5, right half 200; 1 mm pixels on a 1 mm grid.
        let pixels: Vec<u8> = (0..8 * 4).map(|i| if i % 8 < 4 { 5 } else { 200 }).collect();
        let frame = Frame { pixels: &pixels, width: 8, height: 4, t_reference_pixel: Matrix4::identity() };
        let clip = Clip::from_rectangle([0, 0], [0, 0], 8, 4);
        let grid = grid_around(&[frame], &clip, [1.0; 3]).unwrap();
        for interpolation in [Interpolation::NearestNeighbor, Interpolation::Linear] {
            let all = compound_volume(&grid, &[frame], &clip, interpolation, Compounding::Mean, Positions::Double, 1);
            let bright =
                compound_volume(&grid, &[frame], &clip.rejecting_below(10.0), interpolation, Compounding::Mean, Positions::Double, 1);
            assert_eq!(all.hit.count(), 32, "{interpolation:?}");
            assert_eq!(bright.hit.count(), 16, "{interpolation:?}: only the bright half");
            assert!(bright.values.iter().enumerate().all(|(i, v)| !bright.hit.get(i) || *v == 200));
        }
    }

    #[test]
    fn a_fan_takes_its_sector_eroded_by_a_pixel_and_a_start_radius_cuts_rows() {
        let clip = Clip::from_rectangle([0, 0], [0, 0], 200, 200).with_fan(Fan {
            angles_deg: [30.0, -30.0],
            origin: [100.0, 0.0],
            radius_start: 40.0,
            radius_stop: 150.0,
        });
        let taken = |x: usize, y: usize| clip.runs(y).iter().flatten().any(|&(a, b)| a <= x && x <= b);
        assert!(taken(100, 100), "the middle of the sector");
        assert!(!taken(100, 20), "inside the start radius");
        assert!(taken(82, 36) && !taken(100, 36) && taken(118, 36), "a row the start radius cuts in two");
        assert!(!taken(40, 60), "outside the 30-degree line");
        assert!(!taken(100, 151) && taken(100, 148), "the stop radius, less its edge pixel");
        // On the sector's edge line (x = 100 + tan 30 * y) the last pixel in is left out.
        let y = 90;
        let edge = 100.0 + (30f64).to_radians().tan() * y as f64;
        assert!(!taken(edge.floor() as usize, y) && taken(edge.floor() as usize - 1, y));
        assert_eq!(
            Clip::from_rectangle([0, 0], [0, 0], 10, 10)
                .with_fan(Fan { angles_deg: [0.0, 0.0], origin: [0.0; 2], radius_start: 0.0, radius_stop: 1.0 })
                .fan,
            None
        );
    }

    #[test]
    fn nearest_and_inverse_distance_kernels_weigh_as_plus_does() {
        let grid = Grid { origin: [0.0; 3], spacing: [1.0; 3], dims: [5, 5, 5] };
        let at = |x: usize, y: usize, z: usize| (z * 5 + y) * 5 + x;
        let mut values = vec![0u8; 125];
        values[at(2, 2, 3)] = 100; // 1 voxel from the hole at the centre
        values[at(2, 2, 0)] = 40; // 2 voxels from it
        let known = [at(2, 2, 3), at(2, 2, 0)];
        let fill = |kernel: HoleFilling| {
            let mut v = Volume { grid, values: values.clone(), hit: VoxelMask::from_fn(125, |i| known.contains(&i)), accumulation: None };
            fill_holes(&mut v, &[kernel]);
            v.values[at(2, 2, 2)]
        };
        // The smallest cube with a known voxel is the 3-cube: 100 alone, 1 of 27 known (0.037).
        assert_eq!(fill(HoleFilling::NearestNeighbor { size: 5, min_ratio: 0.001 }), 100);
        // The ratio is over the whole 5-cube (1 of 125): under 0.01, no fill.
        assert_eq!(fill(HoleFilling::NearestNeighbor { size: 5, min_ratio: 0.01 }), 0);
        // Weights 1/1 and 1/2: (100 + 20) / 1.5.
        assert_eq!(fill(HoleFilling::DistanceWeightInverse { size: 5, min_ratio: 0.01 }), 80);
        // A 3-cube does not reach the voxel 2 away.
        assert_eq!(fill(HoleFilling::DistanceWeightInverse { size: 3, min_ratio: 0.01 }), 100);
        // Weighted by the accumulation as well: the far voxel counts 7 times as much.
        let mut acc = vec![0u16; 125];
        acc[at(2, 2, 3)] = 256;
        acc[at(2, 2, 0)] = 7 * 256;
        let mut v = Volume { grid, values: values.clone(), hit: VoxelMask::from_fn(125, |i| known.contains(&i)), accumulation: Some(acc) };
        fill_holes(&mut v, &[HoleFilling::GaussianAccumulation { size: 5, stdev: 100.0, min_ratio: 0.01 }]);
        // A very wide Gaussian is flat: (100 * 1 + 40 * 7) / 8 = 47.5, truncated.
        assert_eq!(v.values[at(2, 2, 2)], 47);
    }

    #[test]
    fn a_fan_is_found_around_the_bright_sector_of_a_frame() {
        // A sector from -30 to 20 degrees (from the image's y axis, toward +x) around (200, 0).
        let (w, h) = (400usize, 300usize);
        let pixels: Vec<u8> = (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f64 - 200.0, (i / w) as f64);
                let angle = x.atan2(y).to_degrees();
                if (-30.0..=20.0).contains(&angle) && x.hypot(y) < 290.0 {
                    200
                } else {
                    10
                }
            })
            .collect();
        let fan = Fan { angles_deg: [-45.0, 45.0], origin: [200.0, 0.0], radius_start: 20.0, radius_stop: 280.0 };
        let detection = crate::plus::FanDetection { brightness_threshold: 30.0, filter_radius: 10 };
        let [a0, a1] = detect_fan_angles(&pixels, w, h, &fan, &detection).expect("a sector");
        // PLUS's moving window opens and closes half a window late, ten samples each side: at the
        // innermost arc (59 px) that is 9.7 degrees, less its 3-degree margin.
        assert!((-37.0..-29.0).contains(&a0) && (19.0..27.0).contains(&a1), "{a0} {a1}");
        // A sector bright from edge to edge of the configured angles, less the margin.
        let narrow = Fan { angles_deg: [-10.0, 10.0], ..fan };
        let [b0, b1] = detect_fan_angles(&pixels, w, h, &narrow, &detection).expect("a sector");
        assert!((b0 + 7.0).abs() < 1e-9 && (b1 - 7.0).abs() < 1e-9, "{b0} {b1}");
        assert_eq!(detect_fan_angles(&vec![10u8; w * h], w, h, &fan, &detection), None);
    }

    #[test]
    fn a_gaussian_kernel_fills_a_hole_from_enough_known_neighbours() {
        let grid = Grid { origin: [0.0; 3], spacing: [1.0; 3], dims: [5, 5, 5] };
        let values: Vec<u8> = (0..125)
            .map(|i| {
                if i == 62 {
                    0
                } else if i % 2 == 0 {
                    100
                } else {
                    110
                }
            })
            .collect();
        let kernel = [HoleFilling::Gaussian { size: 3, stdev: 1.0, min_ratio: 0.5 }];
        // The centre is the hole.
        let mut volume = Volume { grid, values: values.clone(), hit: VoxelMask::from_fn(125, |i| i != 62), accumulation: None };
        assert_eq!(fill_holes(&mut volume, &kernel), 1);
        assert!((100..=110).contains(&volume.values[62]), "{}", volume.values[62]);
        assert_eq!(volume.values.iter().enumerate().filter(|&(i, v)| *v != values[i]).count(), 1, "only the hole changes");
        // Too few known voxels around: left a hole.
        let mut sparse = Volume { grid, values, hit: VoxelMask::from_fn(125, |i| i % 5 == 0 && i != 62), accumulation: None };
        assert_eq!(fill_holes(&mut sparse, &kernel), 0);
        assert_eq!(sparse.values[62], 0);
    }
}
