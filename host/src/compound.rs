//! Forward compounding (Rohling 1997), the way PLUS's volume reconstructor does it: every pixel of
//! every tracked frame is carried into the output grid and its value given to the nearest voxel
//! (or to the 8 around it, with trilinear weights); values and weights are accumulated and the
//! volume is normalised at the end (a nearest-neighbour mean keeps PLUS's integer running mean,
//! see [`running_mean`]); voxels no pixel reached are then filled from their neighbourhood. Pure: frames, their `ImageToReference` matrices and the settings in; a volume out.
//!
//! Pixel positions are stepped along each row (one addition per pixel, no matrix product). Each
//! thread owns a slab of the output and takes, in frame order, the pixels that fall in it, so
//! every voxel sees its pixels in the same order whatever the thread count: any number of
//! threads gives the same volume (PLUS's threads race on shared voxels; ours never share one).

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

/// The pixels taken from every frame: columns `x0..=x1`, rows `y0..=y1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Clip {
    pub x0: usize,
    pub x1: usize,
    pub y0: usize,
    pub y1: usize,
}

impl Clip {
    /// PLUS's clip rectangle (origin and size in pixels; size 0 takes the whole frame) on a
    /// `width x height` frame: from the first whole pixel at or after the origin to the last at
    /// or before origin + size.
    pub fn from_rectangle(origin: [i64; 2], size: [i64; 2], width: usize, height: usize) -> Clip {
        if size[0] <= 0 || size[1] <= 0 {
            return Clip { x0: 0, x1: width - 1, y0: 0, y1: height - 1 };
        }
        let span = |o: i64, s: i64, n: usize| ((o.max(0) as usize).min(n - 1), ((o + s).max(0) as usize).min(n - 1));
        let (x0, x1) = span(origin[0], size[0], width);
        let (y0, y1) = span(origin[1], size[1], height);
        Clip { x0, x1, y0, y1 }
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

/// What the pasting accumulated, before normalisation (8 bytes a voxel).
pub struct Accumulated {
    pub grid: Grid,
    /// Nearest neighbour: the integer sum of values (MEAN), or the value (MAXIMUM, LATEST).
    /// Linear: the weighted sum.
    sums: Vec<f32>,
    /// How many pixels (nearest neighbour) or how much weight (linear) reached each voxel.
    weights: Vec<f32>,
}

/// Pastes every frame into `grid`. `threads` only changes how fast: the work is split by slabs of
/// the output along z, each slab taking every frame's pixels that fall in it, in frame order.
pub fn paste(
    grid: &Grid,
    frames: &[Frame],
    clip: &Clip,
    interpolation: Interpolation,
    compounding: Compounding,
    positions: Positions,
    threads: usize,
) -> Accumulated {
    let plane = grid.dims[0] * grid.dims[1];
    let slabs = threads.max(1) * 4;
    let per = grid.dims[2].div_ceil(slabs).max(1);
    let mut sums = vec![0f32; grid.voxels()];
    let mut weights = vec![0f32; grid.voxels()];
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads.max(1)).build().expect("a thread pool");
    pool.install(|| {
        sums.par_chunks_mut(per * plane).zip(weights.par_chunks_mut(per * plane)).enumerate().for_each(|(slab, (s, w))| {
            let z0 = slab * per;
            let z1 = (z0 + per).min(grid.dims[2]);
            for f in frames {
                paste_frame_into(grid, f, clip, interpolation, compounding, positions, z0, z1, s, w);
            }
        });
    });
    Accumulated { grid: *grid, sums, weights }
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

#[allow(clippy::too_many_arguments)]
fn paste_frame_into(
    grid: &Grid,
    f: &Frame,
    clip: &Clip,
    interpolation: Interpolation,
    compounding: Compounding,
    positions: Positions,
    z0: usize,
    z1: usize,
    sums: &mut [f32],
    weights: &mut [f32],
) {
    let m = pixel_to_index(grid, f);
    let dx = [m[(0, 0)], m[(1, 0)], m[(2, 0)]];
    let dy = [m[(0, 1)], m[(1, 1)], m[(2, 1)]];
    let o = [m[(0, 3)], m[(1, 3)], m[(2, 3)]];
    // Fixed point: round(value * 2^14), ties to even, as PLUS's `fixed` takes a double.
    let fixed = |v: f64| (v * 16384.0).round_ties_even() as i64;
    let (fdx, fdy, fo) = (dx.map(fixed), dy.map(fixed), o.map(fixed));
    let [nx, ny, _] = grid.dims;
    let plane = nx * ny;
    let (zl, zh) = (z0 as f64 - 0.5, z1 as f64 - 0.5);
    for y in clip.y0..=clip.y1 {
        let start = [o[0] + y as f64 * dy[0], o[1] + y as f64 * dy[1], o[2] + y as f64 * dy[2]];
        // The columns whose z falls in this slab (z is linear along the row).
        let (mut xa, mut xb) = (clip.x0 as f64, clip.x1 as f64);
        // Linear reaches a voxel further; fixed-point positions may differ from these doubles by
        // half a 2^-14 step per row and per column stepped.
        let margin = if interpolation == Interpolation::Linear { 1.0 } else { 0.0 }
            + match positions {
                Positions::Double => 1e-9,
                Positions::Fixed14 => (f.width + f.height + 2) as f64 / 32768.0,
            };
        if dx[2].abs() > 1e-12 {
            let (t0, t1) = ((zl - margin - start[2]) / dx[2], (zh + margin - start[2]) / dx[2]);
            xa = xa.max(t0.min(t1).floor() - 1.0);
            xb = xb.min(t0.max(t1).ceil() + 1.0);
        } else if start[2] < zl - margin || start[2] >= zh + margin {
            continue;
        }
        if xa > xb {
            continue;
        }
        let row = &f.pixels[y * f.width..(y + 1) * f.width];
        for x in xa as usize..=xb as usize {
            let v = row[x] as f64;
            let p = [start[0] + x as f64 * dx[0], start[1] + x as f64 * dx[1], start[2] + x as f64 * dx[2]];
            match interpolation {
                Interpolation::NearestNeighbor => {
                    let (i, j, k) = match positions {
                        Positions::Double => ((p[0] + 0.5).floor(), (p[1] + 0.5).floor(), (p[2] + 0.5).floor()),
                        Positions::Fixed14 => {
                            let r = |a: usize| ((fo[a] + y as i64 * fdy[a] + x as i64 * fdx[a] + (1 << 13)) >> 14) as f64;
                            (r(0), r(1), r(2))
                        }
                    };
                    if i < 0.0 || j < 0.0 || k < z0 as f64 || i >= nx as f64 || j >= ny as f64 || k >= z1 as f64 {
                        continue;
                    }
                    let at = (k as usize - z0) * plane + j as usize * nx + i as usize;
                    if compounding == Compounding::Mean {
                        running_mean(&mut sums[at], &mut weights[at], v);
                    } else {
                        accumulate(compounding, &mut sums[at], &mut weights[at], v, 1.0);
                    }
                }
                Interpolation::Linear => {
                    let base = [p[0].floor(), p[1].floor(), p[2].floor()];
                    let fr = [p[0] - base[0], p[1] - base[1], p[2] - base[2]];
                    for c in 0..8 {
                        let off = [(c & 1) as f64, ((c >> 1) & 1) as f64, ((c >> 2) & 1) as f64];
                        let (i, j, k) = (base[0] + off[0], base[1] + off[1], base[2] + off[2]);
                        if i < 0.0 || j < 0.0 || k < z0 as f64 || i >= nx as f64 || j >= ny as f64 || k >= z1 as f64 {
                            continue;
                        }
                        let w = (0..3).map(|a| if off[a] == 1.0 { fr[a] } else { 1.0 - fr[a] }).product::<f64>();
                        if w <= 0.0 {
                            continue;
                        }
                        let at = (k as usize - z0) * plane + j as usize * nx + i as usize;
                        accumulate(compounding, &mut sums[at], &mut weights[at], v, w);
                    }
                }
            }
        }
    }
}

/// PLUS's integer running mean of 8-bit values: each pixel weighs 256 in a 16-bit accumulator,
/// the mean is brought down to an integer at every step (the truncations add up to about a grey
/// level over the ~36 pixels a 0.5 mm voxel takes from a 0.08 mm frame, which is why a mean
/// normalised once at the end does not match PLUS's volumes); past 255 pixels the voxel is
/// filtered recursively with weights 255/256 and 1/256.
fn running_mean(value: &mut f32, acc: &mut f32, v: f64) {
    const MULTIPLIER: u32 = 256;
    const THRESHOLD: u32 = 65279;
    let (out, a) = (*value as u32, *acc as u32);
    if a <= THRESHOLD {
        let newa = a + MULTIPLIER;
        *value = ((v as u32 * MULTIPLIER + out * a) / newa) as f32;
        *acc = newa.min(65535) as f32;
    } else {
        *value = (v * (1.0 / 256.0) + out as f64 * (255.0 / 256.0)) as u8 as f32;
    }
}

fn accumulate(compounding: Compounding, sum: &mut f32, weight: &mut f32, v: f64, w: f64) {
    let (v, w) = (v as f32, w as f32);
    match compounding {
        Compounding::Mean => {
            *sum += v * w;
            *weight += w;
        }
        Compounding::Maximum => {
            if *weight == 0.0 || v > *sum {
                *sum = v;
            }
            *weight += w;
        }
        Compounding::Latest => {
            *sum = v;
            *weight += w;
        }
    }
}

/// A compounded volume: 8-bit values and which voxels any pixel reached.
pub struct Volume {
    pub grid: Grid,
    pub values: Vec<u8>,
    pub hit: Vec<bool>,
}

impl Accumulated {
    /// Normalises (a linear mean: the weighted sum over the weight, rounded; a nearest-neighbour
    /// mean is already its running value); a voxel no pixel reached is 0.
    pub fn normalise(&self, interpolation: Interpolation, compounding: Compounding) -> Volume {
        let values = self
            .sums
            .iter()
            .zip(&self.weights)
            .map(|(&s, &w)| match (interpolation, compounding, w > 0.0) {
                (_, _, false) => 0,
                (Interpolation::Linear, Compounding::Mean, true) => (s / w).round().clamp(0.0, 255.0) as u8,
                (_, _, true) => s.clamp(0.0, 255.0) as u8,
            })
            .collect();
        Volume { grid: self.grid, values, hit: self.weights.iter().map(|&w| w > 0.0).collect() }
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
/// stays 0.
pub fn fill_holes(volume: &Volume, kernels: &[HoleFilling]) -> Vec<u8> {
    let [nx, ny, nz] = volume.grid.dims;
    let at = |x: i64, y: i64, z: i64| (z as usize * ny + y as usize) * nx + x as usize;
    let inside = |x: i64, y: i64, z: i64| x >= 0 && y >= 0 && z >= 0 && x < nx as i64 && y < ny as i64 && z < nz as i64;
    let mut out = volume.values.clone();
    out.par_chunks_mut(nx * ny).enumerate().for_each(|(z, plane)| {
        for y in 0..ny {
            for x in 0..nx {
                let here = (x as i64, y as i64, z as i64);
                if volume.hit[at(here.0, here.1, here.2)] {
                    continue;
                }
                let mut filled = None;
                for k in kernels {
                    let HoleFilling::Stick { length_limit, sticks_to_use } = *k;
                    filled = stick(volume, here, length_limit, sticks_to_use, &at, &inside);
                    if filled.is_some() {
                        break;
                    }
                }
                plane[y * nx + x] = filled.unwrap_or(0);
            }
        }
    });
    out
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
            volume.hit[i].then(|| Some((j, volume.values[i] as f64)))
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
