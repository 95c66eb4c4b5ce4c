//! Forward compounding (Rohling 1997), the way PLUS's volume reconstructor does it: every pixel of
//! every tracked frame is carried into the output grid and its value given to the nearest voxel
//! (or to the 8 around it, with trilinear weights); values and weights are accumulated and the
//! volume is normalised at the end (a nearest-neighbour mean keeps PLUS's integer running mean);
//! voxels no pixel reached are then filled from their neighbourhood. Pure: frames, their
//! `ImageToReference` matrices and the settings in; a volume out.
//!
//! The pixel loops are [`crate::splat`]'s, shared with the live volume. Each thread owns a slab of the output at a time and takes, in frame order, the
//! pixels that fall in it, so every voxel sees its pixels in the same order whatever the thread
//! count: any number of threads gives the same volume (PLUS's threads race on shared voxels; ours
//! never share one). Sums are held only for the slabs being pasted; the volume keeps a byte and a
//! bit a voxel.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

use nalgebra::{Matrix4, Vector4};
use rayon::prelude::*;

use crate::plus::{Compounding, HoleFilling, Interpolation};
use crate::splat::{
    linear_value, nearest_value, paste_linear, paste_linear_fixed, paste_nearest, plus_linear_value, Block, LinearVoxel, NearestVoxel, Planes,
    PlusLinearVoxel, Rows, VoxelStore,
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

/// PLUS's floor of a double: the value first rounded to a multiple of 2^-16 (ties to even, by
/// adding 1.5 * 2^36), so that a value a hair under a whole number counts as it. The fan's edges
/// need it: tan 45 deg is 0.9999999999999999, and an exact floor moves such an edge by a pixel.
fn plus_floor(x: f64) -> i64 {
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
    /// also keeps PLUS's weights and running mean ([`crate::splat::paste_linear_fixed`]).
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
/// buffers hold sums (see `slab_planes`), never the whole grid.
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
    let per = slab_planes(grid, interpolation, positions, threads);
    let mut values = vec![0u8; grid.voxels()];
    let reached: Vec<AtomicU64> = (0..grid.voxels().div_ceil(64)).map(|_| AtomicU64::new(0)).collect();
    let slabs = Mutex::new(values.chunks_mut(per * plane).enumerate());
    let work = Slabs { slabs: &slabs, reached: &reached, per, plane, nz: grid.dims[2] };
    std::thread::scope(|scope| {
        for _ in 0..threads.min(grid.dims[2].div_ceil(per)) {
            scope.spawn(|| match (interpolation, positions) {
                (Interpolation::NearestNeighbor, _) => work.run(
                    |voxels: &mut [NearestVoxel], z0, z1| {
                        let mut slab = Slab::new(grid, voxels, z0, z1);
                        for f in frames {
                            let rows = Rows::new(grid.origin, grid.spacing, f);
                            paste_nearest(&rows, f, clip, compounding, positions, slab.planes(), &mut slab);
                        }
                    },
                    nearest_value,
                ),
                (Interpolation::Linear, Positions::Fixed14) => work.run(
                    |voxels: &mut [PlusLinearVoxel], z0, z1| {
                        let mut slab = Slab::new(grid, voxels, z0, z1);
                        for f in frames {
                            let rows = Rows::new(grid.origin, grid.spacing, f);
                            paste_linear_fixed(&rows, f, clip, compounding, slab.planes(), grid.dims, &mut slab);
                        }
                    },
                    plus_linear_value,
                ),
                (Interpolation::Linear, Positions::Double) => work.run(
                    |voxels: &mut [LinearVoxel], z0, z1| {
                        let mut slab = Slab::new(grid, voxels, z0, z1);
                        for f in frames {
                            paste_linear(&Rows::new(grid.origin, grid.spacing, f), f, clip, compounding, slab.planes(), &mut slab);
                        }
                    },
                    |v| linear_value(compounding, v),
                ),
            });
        }
    });
    let words = reached.into_iter().map(AtomicU64::into_inner).collect();
    Volume { grid: *grid, values, hit: VoxelMask { words, len: grid.voxels() } }
}

/// The bytes a voxel takes while it is being pasted ([`NearestVoxel`], [`LinearVoxel`],
/// [`PlusLinearVoxel`]).
fn accumulator_bytes(interpolation: Interpolation, positions: Positions) -> usize {
    match (interpolation, positions) {
        (Interpolation::NearestNeighbor, _) => std::mem::size_of::<NearestVoxel>(),
        (Interpolation::Linear, Positions::Double) => std::mem::size_of::<LinearVoxel>(),
        (Interpolation::Linear, Positions::Fixed14) => std::mem::size_of::<PlusLinearVoxel>(),
    }
}

/// Planes a slab: the threads' buffers together hold at most 1.25 bytes a voxel of the grid, so
/// that with the 8-bit volume and its 1-bit mask the memory stays within 2.5 times the volume;
/// and at least three slabs a thread, so that a sweep that crowds some slabs does not leave a core
/// idle. Thinner slabs cost time: a cell cut by a slab's edge is pasted by both slabs.
fn slab_planes(grid: &Grid, interpolation: Interpolation, positions: Positions, threads: usize) -> usize {
    let nz = grid.dims[2];
    let by_memory = 5 * nz / (4 * threads * accumulator_bytes(interpolation, positions));
    by_memory.min(nz.div_ceil(threads * 3)).max(1)
}

/// The accumulation buffer's bytes [`compound_volume`] needs for `grid` on `threads` threads,
/// besides the volume and its mask.
pub fn working_bytes(grid: &Grid, interpolation: Interpolation, positions: Positions, threads: usize) -> usize {
    let threads = threads.max(1);
    let per = slab_planes(grid, interpolation, positions, threads);
    threads.min(grid.dims[2].div_ceil(per)) * per * grid.dims[0] * grid.dims[1] * accumulator_bytes(interpolation, positions)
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

/// One slab's voxels, planes `z0..z1` of the grid: the store a thread pastes into.
pub(crate) struct Slab<'a, V> {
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
        // As PLUS: a hole no kernel fills is 0, even where a pixel of weight too small to count
        // left a value.
        let base = z0 * plane;
        for (i, &v) in out.iter().enumerate() {
            if !volume.hit.get(base + i) {
                volume.values[base + i] = v;
                filled += (v > 0) as usize;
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
        // PLUS casts each stick's value to the voxel type (truncating) before it is weighed.
        scored.push((1.0 / length, ((1.0 - w_fwd) * rvs_value + w_fwd * fwd_value).trunc()));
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
                let mut slab = Slab::new(&grid, slab, k * per, ((k + 1) * per).min(grid.dims[2]));
                for f in &frames {
                    paste_linear(&Rows::new(grid.origin, grid.spacing, f), f, &clip, Compounding::Mean, slab.planes(), &mut slab);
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
}
