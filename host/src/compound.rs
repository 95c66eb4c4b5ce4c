//! Forward compounding (Rohling 1997), the way PLUS's volume reconstructor does it: every pixel of
//! every tracked frame is carried into the output grid and its value given to the nearest voxel
//! (or to the 8 around it, with trilinear weights); values and weights are accumulated and the
//! volume is normalised at the end (a nearest-neighbour mean keeps PLUS's integer running mean,
//! see [`running_mean`]); voxels no pixel reached are then filled from their neighbourhood.
//! Pure: frames, their `ImageToReference` matrices and the settings in; a volume out.
//!
//! A pixel's position is its row's start plus its column times the row's step (no matrix product
//! per pixel). Each thread owns a slab of the output at a time and takes, in frame order, the
//! pixels that fall in it, so every voxel sees its pixels in the same order whatever the thread
//! count: any number of threads gives the same volume (PLUS's threads race on shared voxels; ours
//! never share one). Sums are held only for the slabs being pasted; the volume keeps a byte and a
//! bit a voxel.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

use nalgebra::{Matrix4, Vector4};
use rayon::prelude::*;

use crate::plus::{Compounding, HoleFilling, Interpolation};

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
        start = start.max((left * yy + ox + 1.0).ceil() as i64);
        end = end.min((right * yy + ox - 1.0).floor() as i64);
        let stop = f.radius_stop * f.radius_stop - yy * yy;
        if stop < 0.0 {
            return [None, None];
        }
        let stop = stop.sqrt();
        start = start.max((ox - stop + 1.0).ceil() as i64);
        end = end.min((ox + stop - 1.0).floor() as i64);
        let run = |a: i64, b: i64| (a <= b && b >= 0).then(|| (a.max(0) as usize, b as usize));
        let inner = f.radius_start * f.radius_start - yy * yy;
        if inner <= 0.0 {
            return [run(start, end), None];
        }
        let inner = inner.sqrt();
        let (skip_a, skip_b) = ((ox - inner + 1.0).ceil() as i64, (ox + inner - 1.0).floor() as i64);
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

/// How pixel positions in the grid are computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Positions {
    /// Double precision.
    Double,
    /// PLUS's `Optimization="FULL"`: the pixel-to-voxel matrix in fixed point with 14 fraction
    /// bits (each entry rounded to 1/16384 voxel), positions stepped in integers, rounded half up.
    /// Over an 820-pixel row that moves a position by up to 0.025 voxel, enough to send a few
    /// percent of the pixels to another voxel than exact arithmetic would.
    Fixed14,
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
    let dims = std::array::from_fn(|a| ((hi[a] - lo[a]) / spacing[a]).round() as usize + 1);
    Some(Grid { origin: lo, spacing, dims })
}

/// Compounds every frame into `grid`: pastes, normalises (a linear mean: the weighted sum over
/// the weight, rounded; a nearest-neighbour value is already final) and marks the voxels a pixel
/// reached; a voxel none reached is 0.
///
/// The grid is cut into slabs along z. A thread takes a slab, pastes every frame's pixels that
/// fall in it, in frame order, into its own accumulation buffer, writes the slab's 8-bit values
/// and takes the next slab. So no voxel is shared between threads, and each sees its pixels in
/// the same order whatever the slabs' size: `threads` only changes how fast. Only the threads'
/// buffers hold sums (see [`slab_planes`]), never the whole grid.
pub fn compound_volume(
    grid: &Grid,
    frames: &[Frame],
    clip: &Clip,
    interpolation: Interpolation,
    compounding: Compounding,
    positions: Positions,
    threads: usize,
) -> Volume {
    let plane = grid.dims[0] * grid.dims[1];
    let threads = threads.max(1);
    let per = slab_planes(grid, interpolation, threads);
    let mut values = vec![0u8; grid.voxels()];
    let reached: Vec<AtomicU64> = (0..grid.voxels().div_ceil(64)).map(|_| AtomicU64::new(0)).collect();
    let slabs = Mutex::new(values.chunks_mut(per * plane).enumerate());
    let work = Slabs { slabs: &slabs, reached: &reached, per, plane, nz: grid.dims[2] };
    std::thread::scope(|scope| {
        for _ in 0..threads.min(grid.dims[2].div_ceil(per)) {
            scope.spawn(|| match interpolation {
                Interpolation::NearestNeighbor => work.run(
                    |slab: &mut [[u8; 2]], z0, z1| {
                        for f in frames {
                            paste_nearest(grid, f, clip, compounding, positions, z0, z1, slab);
                        }
                    },
                    |v| (v[0], v[1] > 0),
                ),
                Interpolation::Linear => work.run(
                    |slab: &mut [[f32; 2]], z0, z1| {
                        for f in frames {
                            paste_linear(grid, f, clip, compounding, z0, z1, slab);
                        }
                    },
                    |&[s, w]| match (compounding, w > 0.0) {
                        (_, false) => (0, false),
                        (Compounding::Mean, true) => ((s / w).round().clamp(0.0, 255.0) as u8, true),
                        (_, true) => (s.clamp(0.0, 255.0) as u8, true),
                    },
                ),
            });
        }
    });
    let words = reached.into_iter().map(AtomicU64::into_inner).collect();
    Volume { grid: *grid, values, hit: VoxelMask { words, len: grid.voxels() } }
}

/// The bytes a voxel takes while it is being pasted: nearest neighbour keeps the value so far
/// (the running mean, the maximum or the latest) and how many pixels reached it (saturating at
/// 255), side by side; trilinear keeps a weighted sum and a weight, in f32.
fn accumulator_bytes(interpolation: Interpolation) -> usize {
    match interpolation {
        Interpolation::NearestNeighbor => 2,
        Interpolation::Linear => 8,
    }
}

/// Planes a slab: the threads' buffers together hold at most 1.25 bytes a voxel of the grid, so
/// that with the 8-bit volume and its 1-bit mask the memory stays within 2.5 times the volume;
/// and at least three slabs a thread, so that a sweep that crowds some slabs does not leave a core
/// idle. Thinner slabs cost time: a cell cut by a slab's edge is pasted by both slabs.
fn slab_planes(grid: &Grid, interpolation: Interpolation, threads: usize) -> usize {
    let nz = grid.dims[2];
    let by_memory = 5 * nz / (4 * threads * accumulator_bytes(interpolation));
    by_memory.min(nz.div_ceil(threads * 3)).max(1)
}

/// The accumulation buffer's bytes [`compound_volume`] needs for `grid` on `threads` threads,
/// besides the volume and its mask.
pub fn working_bytes(grid: &Grid, interpolation: Interpolation, threads: usize) -> usize {
    let threads = threads.max(1);
    let per = slab_planes(grid, interpolation, threads);
    threads.min(grid.dims[2].div_ceil(per)) * per * grid.dims[0] * grid.dims[1] * accumulator_bytes(interpolation)
}

/// The slabs still to paste, shared by the threads.
struct Slabs<'s, 'v> {
    slabs: &'s Mutex<std::iter::Enumerate<std::slice::ChunksMut<'v, u8>>>,
    reached: &'s [AtomicU64],
    per: usize,
    plane: usize,
    nz: usize,
}

impl Slabs<'_, '_> {
    /// Takes slabs until none is left: `paste(buffer, z0, z1)` accumulates planes `z0..z1`, and
    /// `value` turns a voxel's accumulator into its value (0 where no pixel reached it) and
    /// whether a pixel reached it.
    fn run<V: Copy + Default>(&self, paste: impl Fn(&mut [V], usize, usize), value: impl Fn(&V) -> (u8, bool)) {
        let mut buffer: Vec<V> = Vec::new();
        loop {
            let Some((k, out)) = self.slabs.lock().expect("no thread panics holding the slabs").next() else { return };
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
                    let (x, reached) = value(v);
                    *o = x;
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

/// The matrix from pixel (column, row, 0, 1) to continuous voxel index.
fn pixel_to_index(grid: &Grid, f: &Frame) -> Matrix4<f64> {
    let mut to_index = Matrix4::identity();
    for a in 0..3 {
        to_index[(a, a)] = 1.0 / grid.spacing[a];
        to_index[(a, 3)] = -grid.origin[a] / grid.spacing[a];
    }
    to_index * f.t_reference_pixel
}

/// A frame's rows in index space: row `y` starts at `origin + y * dy` and steps `dx` a pixel.
struct Rows {
    dx: [f64; 3],
    dy: [f64; 3],
    origin: [f64; 3],
}

impl Rows {
    fn new(grid: &Grid, f: &Frame) -> Rows {
        let m = pixel_to_index(grid, f);
        Rows { dx: [m[(0, 0)], m[(1, 0)], m[(2, 0)]], dy: [m[(0, 1)], m[(1, 1)], m[(2, 1)]], origin: [m[(0, 3)], m[(1, 3)], m[(2, 3)]] }
    }

    fn start(&self, y: usize) -> [f64; 3] {
        std::array::from_fn(|a| self.origin[a] + y as f64 * self.dy[a])
    }

    /// The columns of row `y` (within the clip) whose z lies in `[zl, zh)`, widened by `margin`.
    fn columns_in(&self, y: usize, clip: &Clip, zl: f64, zh: f64, margin: f64) -> Option<(usize, usize)> {
        let s = self.start(y)[2];
        let (mut xa, mut xb) = (clip.x0 as f64, clip.x1 as f64);
        if self.dx[2].abs() > 1e-12 {
            let (t0, t1) = ((zl - margin - s) / self.dx[2], (zh + margin - s) / self.dx[2]);
            xa = xa.max(t0.min(t1).floor() - 1.0);
            xb = xb.min(t0.max(t1).ceil() + 1.0);
        } else if s < zl - margin || s >= zh + margin {
            return None;
        }
        (xa <= xb).then_some((xa as usize, xb as usize))
    }
}

/// Every run of columns (row, first, last) that the clip takes and that may reach `[zl, zh)`.
fn runs_in<'a>(clip: &'a Clip, rows: &'a Rows, zl: f64, zh: f64, margin: f64) -> impl Iterator<Item = (usize, usize, usize)> + 'a {
    (clip.y0..=clip.y1).flat_map(move |y| {
        let slab = rows.columns_in(y, clip, zl, zh, margin);
        clip.runs(y).into_iter().flatten().filter_map(move |(a, b)| {
            let (ca, cb) = slab?;
            let (a, b) = (a.max(ca), b.min(cb));
            (a <= b).then_some((y, a, b))
        })
    })
}

/// `floor(x / d)` for `x < 2^16`, `1 <= d <= 255`, without a division: `(x * M) >> 32` with
/// `M = floor(2^32 / d) + 1` (checked over every case in a test).
const RECIPROCALS: [u64; 256] = {
    let mut r = [0u64; 256];
    let mut d = 1;
    while d < 256 {
        r[d] = (1u64 << 32) / d as u64 + 1;
        d += 1;
    }
    r
};

#[inline(always)]
fn divide(x: u32, d: u32) -> u32 {
    ((x as u64 * RECIPROCALS[d as usize]) >> 32) as u32
}

/// PLUS's integer running mean of 8-bit values. PLUS weighs each pixel 256 in a 16-bit
/// accumulator and brings the mean down to an integer at every step, `(v 256 + m a) / (a + 256)`,
/// which for `c` pixels so far (`a = 256 c`) is `(v + m c) / (c + 1)`; the truncations add up to
/// about a grey level over the ~36 pixels a 0.5 mm voxel takes from a 0.08 mm frame, which is why
/// a mean normalised once at the end does not match PLUS's volumes. From the 256th pixel on
/// (the accumulator full) the voxel is filtered recursively with weights 255/256 and 1/256.
#[inline(always)]
fn running_mean(voxel: &mut [u8; 2], v: u8) {
    let (m, c) = (voxel[0] as u32, voxel[1] as u32);
    if c < 255 {
        voxel[0] = divide(v as u32 + m * c, c + 1) as u8;
        voxel[1] += 1;
    } else {
        voxel[0] = (v as f64 * (1.0 / 256.0) + m as f64 * (255.0 / 256.0)) as u8;
    }
}

#[allow(clippy::too_many_arguments)]
fn paste_nearest(
    grid: &Grid,
    f: &Frame,
    clip: &Clip,
    compounding: Compounding,
    positions: Positions,
    z0: usize,
    z1: usize,
    voxels: &mut [[u8; 2]],
) {
    let rows = Rows::new(grid, f);
    // Fixed point: round(value * 2^14), ties to even, as PLUS's `fixed` takes a double.
    let fixed = |v: f64| (v * 16384.0).round_ties_even() as i64;
    let (fdx, fdy, fo) = (rows.dx.map(fixed), rows.dy.map(fixed), rows.origin.map(fixed));
    // Fixed-point positions may differ from the doubles the columns are chosen with by half a
    // 2^-14 step per row and per column stepped.
    let margin = match positions {
        Positions::Double => 1e-9,
        Positions::Fixed14 => (f.width + f.height + 2) as f64 / 32768.0,
    };
    let [nx, ny, _] = grid.dims;
    let (nx64, ny64, z0i, z1i) = (nx as i64, ny as i64, z0 as i64, z1 as i64);
    for (y, xa, xb) in runs_in(clip, &rows, z0 as f64 - 0.5, z1 as f64 - 0.5, margin) {
        let row = &f.pixels[y * f.width..(y + 1) * f.width];
        let s = rows.start(y);
        let fs = [fo[0] + y as i64 * fdy[0], fo[1] + y as i64 * fdy[1], fo[2] + y as i64 * fdy[2]];
        let mut put = |x: usize, i: i64, j: i64, k: i64| {
            if i < 0 || j < 0 || i >= nx64 || j >= ny64 || k < z0i || k >= z1i || (row[x] as u16) < clip.min_value {
                return;
            }
            let at = ((k - z0i) as usize * ny + j as usize) * nx + i as usize;
            let voxel = &mut voxels[at];
            match compounding {
                Compounding::Mean => running_mean(voxel, row[x]),
                Compounding::Maximum => {
                    voxel[0] = if voxel[1] == 0 { row[x] } else { voxel[0].max(row[x]) };
                    voxel[1] = voxel[1].saturating_add(1);
                }
                Compounding::Latest => {
                    voxel[0] = row[x];
                    voxel[1] = voxel[1].saturating_add(1);
                }
            }
        };
        match positions {
            Positions::Fixed14 => {
                let mut p = [fs[0] + xa as i64 * fdx[0], fs[1] + xa as i64 * fdx[1], fs[2] + xa as i64 * fdx[2]];
                for x in xa..=xb {
                    put(x, (p[0] + 8192) >> 14, (p[1] + 8192) >> 14, (p[2] + 8192) >> 14);
                    p = [p[0] + fdx[0], p[1] + fdx[1], p[2] + fdx[2]];
                }
            }
            Positions::Double => {
                // Rounding half up by truncation of a shifted positive number (indices > -4096).
                let r = |v: f64| (v + 4096.5) as i64 - 4096;
                for x in xa..=xb {
                    let xf = x as f64;
                    put(x, r(s[0] + xf * rows.dx[0]), r(s[1] + xf * rows.dx[1]), r(s[2] + xf * rows.dx[2]));
                }
            }
        }
    }
}

/// The voxels of one slab, `z0..z1` of the grid.
struct Slab<'a> {
    voxels: &'a mut [[f32; 2]],
    nx: usize,
    ny: usize,
    z0: i64,
    z1: i64,
}

impl Slab<'_> {
    /// Applies `put(voxel, corner)` to the eight voxels of the cell whose lowest corner is `b`,
    /// those of them in this slab and in the grid.
    #[inline(always)]
    fn cell(&mut self, b: [i64; 3], mut put: impl FnMut(&mut [f32; 2], usize)) {
        let (nx, ny) = (self.nx as i64, self.ny as i64);
        if let Some(base) = self.inner(b) {
            let plane = self.nx * self.ny;
            for (c, o) in [0, 1, self.nx, self.nx + 1, plane, plane + 1, plane + self.nx, plane + self.nx + 1].into_iter().enumerate() {
                put(&mut self.voxels[base + o], c);
            }
        } else {
            for c in 0..8 {
                let (i, j, k) = (b[0] + (c & 1) as i64, b[1] + ((c >> 1) & 1) as i64, b[2] + ((c >> 2) & 1) as i64);
                if i < 0 || j < 0 || i >= nx || j >= ny || k < self.z0 || k >= self.z1 {
                    continue;
                }
                let at = ((k - self.z0) as usize * self.ny + j as usize) * self.nx + i as usize;
                put(&mut self.voxels[at], c);
            }
        }
    }
}

impl Slab<'_> {
    /// The index of the cell's lowest corner when all eight corners are in this slab and in the grid.
    #[inline(always)]
    fn inner(&self, b: [i64; 3]) -> Option<usize> {
        let (nx, ny) = (self.nx as i64, self.ny as i64);
        (b[0] >= 0 && b[1] >= 0 && b[0] + 1 < nx && b[1] + 1 < ny && b[2] >= self.z0 && b[2] + 1 < self.z1)
            .then(|| ((b[2] - self.z0) as usize * self.ny + b[1] as usize) * self.nx + b[0] as usize)
    }

    /// Adds a cell's summed weights and weighted values to its voxels.
    #[inline(always)]
    fn add(&mut self, b: [i64; 3], weights: &[f32; 8], weighted: &[f32; 8]) {
        self.cell(b, |voxel, c| {
            voxel[0] += weighted[c];
            voxel[1] += weights[c];
        });
    }
}

/// The cell a position (index space) falls in and its eight trilinear weights, corner `c` at
/// offset `(c & 1, c >> 1 & 1, c >> 2)`.
#[inline(always)]
fn trilinear(p: [f64; 3]) -> ([i64; 3], [f32; 8]) {
    // Truncation of a shifted positive number is the floor.
    let b = p.map(|v| (v + 4096.0) as i64 - 4096);
    let f: [f32; 3] = std::array::from_fn(|a| (p[a] - b[a] as f64) as f32);
    let xy = [(1.0 - f[0]) * (1.0 - f[1]), f[0] * (1.0 - f[1]), (1.0 - f[0]) * f[1], f[0] * f[1]];
    let w = std::array::from_fn(|c| xy[c & 3] * if c < 4 { 1.0 - f[2] } else { f[2] });
    (b, w)
}

fn paste_linear(grid: &Grid, f: &Frame, clip: &Clip, compounding: Compounding, z0: usize, z1: usize, voxels: &mut [[f32; 2]]) {
    let rows = Rows::new(grid, f);
    let mut slab = Slab { voxels, nx: grid.dims[0], ny: grid.dims[1], z0: z0 as i64, z1: z1 as i64 };
    // A pixel reaches the voxels below and above it in z.
    for (y, xa, xb) in runs_in(clip, &rows, z0 as f64 - 1.0, z1 as f64, 1e-9) {
        let row = &f.pixels[y * f.width..(y + 1) * f.width];
        let s = rows.start(y);
        match compounding {
            Compounding::Mean => mean_row(&mut slab, row, xa, xb, clip.min_value, s, rows.dx),
            Compounding::Maximum | Compounding::Latest => {
                let pixels = (xa..=xb).filter(|&x| row[x] as u16 >= clip.min_value).map(|x| {
                    let xf = x as f64;
                    let (b, w) = trilinear([s[0] + xf * rows.dx[0], s[1] + xf * rows.dx[1], s[2] + xf * rows.dx[2]]);
                    (b, w, row[x] as f32)
                });
                let latest = compounding == Compounding::Latest;
                for (b, w, v) in pixels {
                    slab.cell(b, |voxel, c| {
                        if w[c] > 0.0 && (latest || voxel[1] == 0.0 || v > voxel[0]) {
                            voxel[0] = v;
                        }
                        voxel[1] += w[c];
                    });
                }
            }
        }
    }
}

/// Trilinear MEAN over the columns `xa..=xb` of one row that starts at `s` (index space) and steps
/// `dx` a pixel. The pixels of a row in one cell (about six of a 0.08 mm frame in a 0.5 mm cell)
/// are summed here and added to its voxels once. A cell's pixels are consecutive and every slab
/// the cell reaches takes all of them, so each voxel gets the same sums in the same order for any
/// number of threads.
fn mean_row(slab: &mut Slab, row: &[u8], xa: usize, xb: usize, min_value: u16, s: [f64; 3], dx: [f64; 3]) {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above).
        return unsafe { avx2::mean_row(slab, &row[xa..=xb], xa, min_value, s, dx) };
    }
    mean_row_portable(slab, &row[xa..=xb], xa, min_value, s, dx)
}

/// A row's pixels from column `xa` on, one at a time. Its arithmetic is the AVX2 version's, step
/// for step, so both give the same sums bit for bit.
fn mean_row_portable(slab: &mut Slab, pixels: &[u8], xa: usize, min_value: u16, s: [f64; 3], dx: [f64; 3]) {
    const NONE: [i64; 3] = [i64::MIN; 3];
    let (mut cell, mut sw, mut svw) = (NONE, [0f32; 8], [0f32; 8]);
    for (k, &value) in pixels.iter().enumerate() {
        if (value as u16) < min_value {
            continue;
        }
        let xf = (xa + k) as f64;
        let p = [s[0] + xf * dx[0], s[1] + xf * dx[1], s[2] + xf * dx[2]];
        // Truncation of a shifted positive number is the floor; the clamp keeps a position far
        // outside the grid (never pasted) from overflowing the AVX2 version's 32-bit integers.
        let b = p.map(|v| (v + 4096.0).clamp(0.0, (1u64 << 30) as f64) as i64 - 4096);
        if (b[0] ^ cell[0]) | (b[1] ^ cell[1]) | (b[2] ^ cell[2]) != 0 {
            if cell != NONE {
                slab.add(cell, &sw, &svw);
            }
            (cell, sw, svw) = (b, [0.0; 8], [0.0; 8]);
        }
        let [fx, fy, fz]: [f32; 3] = std::array::from_fn(|a| (p[a] - b[a] as f64) as f32);
        let (gx, gy, gz) = (1.0 - fx, 1.0 - fy, 1.0 - fz);
        // Corner c at offset (c & 1, c >> 1 & 1, c >> 2): its weight is wx * wy * wz.
        let wx = [gx, fx, gx, fx, gx, fx, gx, fx];
        let wy = [gy, gy, fy, fy, gy, gy, fy, fy];
        let wz = [gz, gz, gz, gz, fz, fz, fz, fz];
        let v = value as f32;
        for c in 0..8 {
            let w = wx[c] * wy[c] * wz[c];
            sw[c] += w;
            svw[c] += v * w;
        }
    }
    if cell != NONE {
        slab.add(cell, &sw, &svw);
    }
}

/// The row loop in 256-bit registers: a pixel's position in one (x, y, z and a spare lane), its
/// cell's eight corner weights in another. Multiplies and adds stay separate (no fused
/// multiply-add), as in the portable loop.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use std::arch::x86_64::*;

    use super::Slab;

    /// # Safety
    /// The CPU must have AVX2.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn mean_row(slab: &mut Slab, pixels: &[u8], xa: usize, min_value: u16, s: [f64; 3], dx: [f64; 3]) {
        let start = _mm256_setr_pd(s[0], s[1], s[2], 0.0);
        let step = _mm256_setr_pd(dx[0], dx[1], dx[2], 0.0);
        let (shift, top) = (_mm256_set1_pd(4096.0), _mm256_set1_pd((1u64 << 30) as f64));
        let shift_i = _mm_set1_epi32(4096);
        let one = _mm_set1_ps(1.0);
        // Lanes of [1 - f, f] (x, y, z, spare in each half) that make each corner's factor.
        let (ix, iy, iz) = (
            _mm256_setr_epi32(0, 4, 0, 4, 0, 4, 0, 4),
            _mm256_setr_epi32(1, 1, 5, 5, 1, 1, 5, 5),
            _mm256_setr_epi32(2, 2, 2, 2, 6, 6, 6, 6),
        );
        let mut cell = _mm_set1_epi32(i32::MIN);
        let mut open = false;
        let (mut sw, mut svw) = (_mm256_setzero_ps(), _mm256_setzero_ps());
        for (k, &value) in pixels.iter().enumerate() {
            if (value as u16) < min_value {
                continue;
            }
            let xf = _mm256_set1_pd((xa + k) as f64);
            let p = _mm256_add_pd(start, _mm256_mul_pd(xf, step));
            let shifted = _mm256_min_pd(_mm256_max_pd(_mm256_add_pd(p, shift), _mm256_setzero_pd()), top);
            let b = _mm_sub_epi32(_mm256_cvttpd_epi32(shifted), shift_i);
            // Lanes x, y, z equal (the spare lane is 0 in both once a cell is open).
            if _mm_movemask_epi8(_mm_cmpeq_epi32(b, cell)) != 0xffff {
                if open {
                    flush(slab, cell, sw, svw);
                }
                (cell, open, sw, svw) = (b, true, _mm256_setzero_ps(), _mm256_setzero_ps());
            }
            let f = _mm256_cvtpd_ps(_mm256_sub_pd(p, _mm256_cvtepi32_pd(b)));
            let gf = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_sub_ps(one, f)), f, 1);
            let w = _mm256_mul_ps(
                _mm256_mul_ps(_mm256_permutevar8x32_ps(gf, ix), _mm256_permutevar8x32_ps(gf, iy)),
                _mm256_permutevar8x32_ps(gf, iz),
            );
            sw = _mm256_add_ps(sw, w);
            svw = _mm256_add_ps(svw, _mm256_mul_ps(_mm256_set1_ps(value as f32), w));
        }
        if open {
            flush(slab, cell, sw, svw);
        }
    }

    #[inline(always)]
    unsafe fn flush(slab: &mut Slab, cell: __m128i, sw: __m256, svw: __m256) {
        let mut b = [0i32; 4];
        _mm_storeu_si128(b.as_mut_ptr().cast(), cell);
        let b = [b[0] as i64, b[1] as i64, b[2] as i64];
        if let Some(base) = slab.inner(b) {
            // A voxel is (weighted sum, weight), and corners 0 and 1 (2 and 3, ...) are
            // neighbours in x: one 128-bit add takes two voxels.
            let (lo, hi) = (_mm256_unpacklo_ps(svw, sw), _mm256_unpackhi_ps(svw, sw));
            let plane = slab.nx * slab.ny;
            let voxels = &mut slab.voxels[base..base + plane + slab.nx + 2];
            let at = voxels.as_mut_ptr().cast::<f32>();
            for (offset, add) in [
                (0, _mm256_castps256_ps128(lo)),
                (slab.nx, _mm256_castps256_ps128(hi)),
                (plane, _mm256_extractf128_ps(lo, 1)),
                (plane + slab.nx, _mm256_extractf128_ps(hi, 1)),
            ] {
                // SAFETY: voxels `offset` and `offset + 1` are inside the slice (checked by
                // `inner` and by the slicing above).
                let p = unsafe { at.add(2 * offset) };
                unsafe { _mm_storeu_ps(p, _mm_add_ps(_mm_loadu_ps(p), add)) };
            }
            return;
        }
        let (mut w, mut vw) = ([0f32; 8], [0f32; 8]);
        _mm256_storeu_ps(w.as_mut_ptr(), sw);
        _mm256_storeu_ps(vw.as_mut_ptr(), svw);
        slab.add(b, &w, &vw);
    }
}

/// A compounded volume: 8-bit values and which voxels any pixel reached.
pub struct Volume {
    pub grid: Grid,
    pub values: Vec<u8>,
    pub hit: VoxelMask,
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
/// before it): the kernels are tried in order until one gives a value; a hole none can fill
/// stays 0. Returns how many holes were filled. The kernels read reached voxels only, so a hole
/// is filled in place, a few planes at a time, without a copy of the volume.
pub fn fill_holes(volume: &mut Volume, kernels: &[HoleFilling]) -> usize {
    let [nx, ny, nz] = volume.grid.dims;
    let plane = nx * ny;
    let at = |x: i64, y: i64, z: i64| (z as usize * ny + y as usize) * nx + x as usize;
    let inside = |x: i64, y: i64, z: i64| x >= 0 && y >= 0 && z >= 0 && x < nx as i64 && y < ny as i64 && z < nz as i64;
    // Each Gaussian kernel's weights, as PLUS tabulates them (in single precision).
    let weights: Vec<Vec<f32>> = kernels
        .iter()
        .map(|k| match *k {
            HoleFilling::Gaussian { size, stdev, .. } => {
                let range = (size - 1) as f32 / 2.0;
                let divisor = stdev * stdev * 2.0;
                let term = (2.0 * std::f32::consts::PI).powf(1.5) * stdev.powi(3);
                let n = size as usize;
                (0..n * n * n)
                    .map(|i| {
                        let (x, y, z) =
                            ((i % n) as f64 - range as f64, ((i / n) % n) as f64 - range as f64, (i / (n * n)) as f64 - range as f64);
                        let e = -(x * x / divisor as f64 + y * y / divisor as f64 + z * z / divisor as f64);
                        (1.0f32 / term) * e.exp() as f32
                    })
                    .collect()
            }
            HoleFilling::Stick { .. } => Vec::new(),
        })
        .collect();
    let batch = 8;
    let mut filled_planes = vec![0u8; batch.min(nz) * plane];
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
                        value = match *kernel {
                            HoleFilling::Stick { length_limit, sticks_to_use } => {
                                stick(pasted, here, length_limit, sticks_to_use, &at, &inside)
                            }
                            HoleFilling::Gaussian { size, min_ratio, .. } => {
                                gaussian(pasted, here, size, min_ratio, &weights[k], &at, &inside)
                            }
                        };
                        if value.is_some() {
                            break;
                        }
                    }
                    plane[y * nx + x] = value.unwrap_or(0);
                }
            }
        });
        let base = z0 * plane;
        for (i, &v) in out.iter().enumerate() {
            if !volume.hit.get(base + i) && v > 0 {
                volume.values[base + i] = v;
                filled += 1;
            }
        }
    }
    filled
}

fn gaussian(
    volume: &Volume,
    (x, y, z): (i64, i64, i64),
    size: i32,
    min_ratio: f32,
    kernel: &[f32],
    at: &impl Fn(i64, i64, i64) -> usize,
    inside: &impl Fn(i64, i64, i64) -> bool,
) -> Option<u8> {
    let r = ((size - 1) / 2) as i64;
    let n = size as i64;
    let (mut sum, mut weight, mut known) = (0.0f64, 0.0f64, 0usize);
    for c in z - r..=z + r {
        for b in y - r..=y + r {
            for a in x - r..=x + r {
                if !inside(a, b, c) || !volume.hit.get(at(a, b, c)) {
                    continue;
                }
                let w = kernel[(n * n * (c - z + r) + n * (b - y + r) + (a - x + r)) as usize] as f64;
                sum += volume.values[at(a, b, c)] as f64 * w;
                weight += w;
                known += 1;
            }
        }
    }
    (weight != 0.0 && known as f64 / (n * n * n) as f64 > min_ratio as f64).then(|| (sum / weight) as u8)
}

fn stick(
    volume: &Volume,
    (x, y, z): (i64, i64, i64),
    limit: i32,
    sticks_to_use: usize,
    at: &impl Fn(i64, i64, i64) -> usize,
    inside: &impl Fn(i64, i64, i64) -> bool,
) -> Option<u8> {
    // The nearest reached voxel along `d`, at most `max_steps` away: (steps, value).
    let walk = |d: &[i64; 3], sign: i64, max_steps: i32| -> Option<(i32, f64)> {
        (1..=max_steps).find_map(|j| {
            let (a, b, c) = (x + sign * d[0] * j as i64, y + sign * d[1] * j as i64, z + sign * d[2] * j as i64);
            if !inside(a, b, c) {
                return Some(None);
            }
            let i = at(a, b, c);
            volume.hit.get(i).then(|| Some((j, volume.values[i] as f64)))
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
        scored.push((1.0 / length, (1.0 - w_fwd) * rvs_value + w_fwd * fwd_value));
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
    (weight > 0.0).then(|| (sum / weight) as u8)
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
                for f in &frames {
                    paste_linear(&grid, f, &clip, Compounding::Mean, k * per, ((k + 1) * per).min(grid.dims[2]), slab);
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
            let m = pixel_to_index(&grid, f);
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

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_avx2_row_loop_gives_the_portable_sums_bit_for_bit() {
        if !std::is_x86_feature_detected!("avx2") {
            eprintln!("no AVX2 here: nothing to compare");
            return;
        }
        let (nx, ny, nz) = (23usize, 17usize, 12usize);
        let pixels: Vec<u8> = (0..400).map(|i| (i * 89 % 256) as u8).collect();
        let mut lcg = 12345u64;
        let mut uniform = move || {
            lcg = lcg.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (lcg >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut portable, mut avx2) = (vec![[0f32; 2]; nx * ny * nz], vec![[0f32; 2]; nx * ny * nz]);
        for row in 0..300 {
            // Rows that start outside the grid, cross its faces and cut the slab's bounds.
            let s = [uniform() * 30.0 - 5.0, uniform() * 24.0 - 4.0, uniform() * 16.0 - 2.0];
            let dx = [uniform() * 0.3 - 0.15, uniform() * 0.3 - 0.15, uniform() * 0.1 - 0.05];
            let (xa, min_value) = (row % 7, (row % 3 * 40) as u16);
            for (voxels, simd) in [(&mut portable, false), (&mut avx2, true)] {
                let mut slab = Slab { voxels: &mut voxels[2 * nx * ny..], nx, ny, z0: 2, z1: nz as i64 };
                if simd {
                    // SAFETY: AVX2 was detected above.
                    unsafe { avx2::mean_row(&mut slab, &pixels[xa..], xa, min_value, s, dx) };
                } else {
                    mean_row_portable(&mut slab, &pixels[xa..], xa, min_value, s, dx);
                }
            }
        }
        let reached = portable.iter().filter(|v| v[1] > 0.0).count();
        assert!(reached > 500, "{reached} voxels reached");
        assert!(portable.iter().zip(&avx2).all(|(a, b)| a[0].to_bits() == b[0].to_bits() && a[1].to_bits() == b[1].to_bits()));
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
        let mut volume = Volume { grid, values: values.clone(), hit: VoxelMask::from_fn(125, |i| i != 62) };
        assert_eq!(fill_holes(&mut volume, &kernel), 1);
        assert!((100..=110).contains(&volume.values[62]), "{}", volume.values[62]);
        assert_eq!(volume.values.iter().enumerate().filter(|&(i, v)| *v != values[i]).count(), 1, "only the hole changes");
        // Too few known voxels around: left a hole.
        let mut sparse = Volume { grid, values, hit: VoxelMask::from_fn(125, |i| i % 5 == 0 && i != 62) };
        assert_eq!(fill_holes(&mut sparse, &kernel), 0);
        assert_eq!(sparse.values[62], 0);
    }

    #[test]
    fn the_reciprocal_division_is_exact_for_every_running_mean_step() {
        for d in 1..=255u32 {
            for x in 0..=(255 + 255 * 254) {
                assert_eq!(divide(x, d), x / d, "{x} / {d}");
            }
        }
    }

    #[test]
    fn the_running_mean_is_plus_integer_arithmetic() {
        // PLUS: acc 0 -> 256 -> 512 ...; value (v 256 + m acc) / (acc + 256), truncated.
        let mut voxel = [0u8; 2];
        let (mut pm, mut acc) = (0u32, 0u32);
        for v in [200u8, 13, 77, 255, 0, 91, 91, 90].iter().cycle().take(300) {
            running_mean(&mut voxel, *v);
            if acc <= 65279 {
                let newa = acc + 256;
                pm = (*v as u32 * 256 + pm * acc) / newa;
                acc = newa.min(65535);
            } else {
                pm = (*v as f64 / 256.0 + pm as f64 * 255.0 / 256.0) as u32;
            }
            assert_eq!(voxel[0] as u32, pm);
        }
    }
}
