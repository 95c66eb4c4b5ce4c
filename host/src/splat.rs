//! The splatting core: how one frame's pixels are carried into voxels, for the offline
//! compounding ([`crate::compound`], a slab of a grid at a time) and the live volume
//! ([`crate::live`], bricks made on demand) alike. A [`VoxelStore`] says where a voxel's
//! accumulator lives; the pixel walks ([`visit_nearest`], [`visit_linear_plus`] and the rows of
//! [`paste_linear`]) are shared by every paste, so both volumes get the same values from the same
//! frames on the same lattice.
//!
//! A pixel's position is its row's start plus its column times the row's step (no matrix product
//! per pixel, but for PLUS's `Optimization="NONE"`, which takes one). A nearest-neighbour voxel
//! keeps PLUS's integer running mean (or the maximum or the latest value) and a pixel count; a
//! trilinear voxel keeps a weighted sum and a weight in f32, or, where PLUS's own arithmetic is
//! asked for ([`paste_linear_plus`]), PLUS's 8-bit running mean and 16-bit accumulation. A voxel
//! that is never done (the live volume's) takes the same row sums into 4 bytes instead
//! ([`RunningLinearVoxel`], through [`paste_linear_mean`]).

use nalgebra::Matrix4;

use crate::compound::{Clip, Fan, Frame, Positions};
use crate::plus::Compounding;

/// A nearest-neighbour voxel while it is pasted: the value so far and how many pixels reached it
/// (saturating at 255).
pub type NearestVoxel = [u8; 2];
/// A trilinear voxel while it is pasted: the weighted sum of its pixels and their weight.
pub type LinearVoxel = [f32; 2];
/// A trilinear voxel as PLUS keeps it: the value so far (8-bit, held in 16) and the accumulation
/// buffer's 16-bit weight, in 1/256 of a whole pixel.
pub type PlusLinearVoxel = [u16; 2];

/// A trilinear MEAN voxel in 4 bytes, for a volume whose voxels are never done (the live one):
/// the mean so far in 1/256 of a grey level and the weight (pixels) as an IEEE half float, each
/// cell's row sums ([`mean_row`]) blended in as they come. A half keeps a corner's weights of a
/// few 1e-5 pixel as well as thousands of pixels, to 1/2048 of the weight (a fixed-point weight,
/// PLUS's 1/256 of a pixel, makes the first of those 1/256 and outweighs the rest by far). Its
/// value is [`linear_value`]'s of the float sums of the same pixels but where the mean lies
/// within the running mean's rounding of a half. Once a cell's weight is under half a step of
/// the voxel's (about 250 pixels' weight for cells of 0.25), the weight stays while the mean
/// keeps blending: a recursive filter, as PLUS's full accumulation is.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RunningLinearVoxel {
    mean: u16,
    weight: u16,
}

impl RunningLinearVoxel {
    /// The voxel's value and whether a pixel reached it (weighed more than 0); 0 where none did.
    pub fn value(&self) -> (u8, bool) {
        (((self.mean as u32 + 128) >> 8).min(255) as u8, self.weight != 0)
    }
}

/// The IEEE half nearest a weight (0 or more, finite; ties up), at most the largest finite half.
#[inline(always)]
fn to_half(x: f32) -> u16 {
    let bits = x.to_bits();
    let exponent = ((bits >> 23) & 0xff) as i32 - 127 + 15;
    if exponent <= 0 {
        // Subnormal: a multiple of 2^-24 (1024 of them is the smallest normal's bit pattern).
        return (x * 16_777_216.0).round() as u16;
    }
    if exponent >= 31 {
        return 0x7bff;
    }
    let mantissa = bits & 0x7f_ffff;
    // A carry out of the mantissa steps the exponent, as it should.
    let half = ((exponent as u32) << 10 | mantissa >> 13) + ((mantissa >> 12) & 1);
    half.min(0x7bff) as u16
}

#[inline(always)]
fn from_half(h: u16) -> f32 {
    let (exponent, mantissa) = ((h >> 10) as u32, (h & 0x3ff) as u32);
    if exponent == 0 {
        mantissa as f32 * (1.0 / 16_777_216.0)
    } else {
        f32::from_bits((exponent + 112) << 23 | mantissa << 13)
    }
}

/// A trilinear voxel the row sums of MEAN ([`mean_row`]) can be added to: a cell's weighted sum
/// and weight at each of its corners.
pub trait LinearSums: Copy + Default {
    /// Whether the voxel is a [`LinearVoxel`], whose two f32 the AVX2 loop adds in place.
    const F32_PAIR: bool = false;
    fn add(&mut self, weighted: f32, weight: f32);
}

impl LinearSums for LinearVoxel {
    const F32_PAIR: bool = true;

    #[inline(always)]
    fn add(&mut self, weighted: f32, weight: f32) {
        self[0] += weighted;
        self[1] += weight;
    }
}

impl LinearSums for RunningLinearVoxel {
    #[inline(always)]
    fn add(&mut self, weighted: f32, weight: f32) {
        // A corner a pixel's cell does not weigh (its fraction 0) stays unreached, as a sum does.
        if weight <= 0.0 {
            return;
        }
        let old = from_half(self.weight);
        let total = old + weight;
        let mean = (self.mean as f32 * (1.0 / 256.0) * old + weighted) / total;
        self.mean = (mean * 256.0).round().clamp(0.0, 65535.0) as u16;
        // At least the least half: a voxel some pixel weighed is reached.
        self.weight = to_half(total).max(1);
    }
}

/// Where pasted pixels accumulate: one accumulator a voxel, addressed by its integer index on the
/// lattice the frame was put on ([`Rows::new`]).
pub trait VoxelStore {
    type Voxel;
    /// The voxel at index `i`, `None` when this store does not hold it.
    fn voxel(&mut self, i: [i64; 3]) -> Option<&mut Self::Voxel>;
    /// The cell whose lowest corner is `b` when its eight voxels lie in one block of this store.
    fn block(&mut self, b: [i64; 3]) -> Option<Block<'_, Self::Voxel>>;
}

/// Voxels stored x fastest, then y, then z: the cell's lowest corner at `at`, its neighbour in y
/// `row` further on, in z `plane` further on.
pub struct Block<'a, V> {
    pub voxels: &'a mut [V],
    pub at: usize,
    pub row: usize,
    pub plane: usize,
}

/// Applies `put(voxel, corner)` to those of the eight voxels of the cell at `b` that the store
/// holds, corner `c` at offset `(c & 1, c >> 1 & 1, c >> 2)`.
#[inline(always)]
pub(crate) fn cell<S: VoxelStore>(store: &mut S, b: [i64; 3], mut put: impl FnMut(&mut S::Voxel, usize)) {
    if let Some(Block { voxels, at, row, plane }) = store.block(b) {
        for (c, o) in [0, 1, row, row + 1, plane, plane + 1, plane + row, plane + row + 1].into_iter().enumerate() {
            put(&mut voxels[at + o], c);
        }
        return;
    }
    for c in 0..8 {
        let corner =
            [b[0].wrapping_add((c & 1) as i64), b[1].wrapping_add(((c >> 1) & 1) as i64), b[2].wrapping_add(((c >> 2) & 1) as i64)];
        if let Some(v) = store.voxel(corner) {
            put(v, c);
        }
    }
}

/// Adds a cell's summed weights and weighted values to its voxels.
#[inline(always)]
fn add_cell<V: LinearSums>(store: &mut impl VoxelStore<Voxel = V>, b: [i64; 3], weights: &[f32; 8], weighted: &[f32; 8]) {
    cell(store, b, |voxel, c| voxel.add(weighted[c], weights[c]));
}

/// A nearest-neighbour voxel's value and whether a pixel reached it.
pub fn nearest_value(v: &NearestVoxel) -> (u8, bool) {
    (v[0], v[1] > 0)
}

/// A trilinear voxel's value (MEAN: the weighted sum over the weight, rounded; MAXIMUM and
/// LATEST keep the value itself) and whether a pixel reached it; 0 where none did.
pub fn linear_value(compounding: Compounding, &[s, w]: &LinearVoxel) -> (u8, bool) {
    match (compounding, w > 0.0) {
        (_, false) => (0, false),
        (Compounding::Mean | Compounding::ImportanceMask, true) => ((s / w).round().clamp(0.0, 255.0) as u8, true),
        (_, true) => (s.clamp(0.0, 255.0) as u8, true),
    }
}

/// A PLUS trilinear voxel's value, and whether it counts as reached: PLUS's rule, a non-zero
/// accumulation. A voxel only ever touched by weights under 1/512 has a value and no weight.
pub fn plus_linear_value(v: &PlusLinearVoxel) -> (u8, bool) {
    (v[0] as u8, v[1] != 0)
}

/// A frame's rows in index space: row `y` starts at `origin + y * dy` and steps `dx` a pixel.
pub struct Rows {
    dx: [f64; 3],
    dy: [f64; 3],
    origin: [f64; 3],
}

impl Rows {
    /// Pixel (x, y)'s position as PLUS's double paths compute it: the row's start plus the
    /// column's step (`PARTIAL`), or the matrix's product with the pixel, term by term (`NONE`).
    #[inline(always)]
    fn plus_position(&self, positions: Positions, x: usize, y: usize) -> [f64; 3] {
        let (xf, yf) = (x as f64, y as f64);
        match positions {
            Positions::PlusNone => std::array::from_fn(|a| self.dx[a] * xf + self.dy[a] * yf + 0.0 + self.origin[a]),
            _ => std::array::from_fn(|a| self.origin[a] + yf * self.dy[a] + xf * self.dx[a]),
        }
    }

    /// `f`'s rows on the lattice whose voxel (i, j, k) sits at `origin + (i, j, k) * spacing`.
    pub fn new(origin: [f64; 3], spacing: [f64; 3], f: &Frame) -> Rows {
        let m = pixel_to_index(origin, spacing, f);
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

/// The matrix from pixel (column, row, 0, 1) to continuous voxel index.
pub fn pixel_to_index(origin: [f64; 3], spacing: [f64; 3], f: &Frame) -> Matrix4<f64> {
    let mut to_index = Matrix4::identity();
    for a in 0..3 {
        to_index[(a, a)] = 1.0 / spacing[a];
        to_index[(a, 3)] = -origin[a] / spacing[a];
    }
    to_index * f.t_reference_pixel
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

/// The planes `z0..z1` of the lattice a paste is for (the rest of the frame is skipped by whole
/// runs of columns); `None` takes the whole frame.
pub type Planes = Option<(i64, i64)>;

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
fn running_mean(voxel: &mut NearestVoxel, v: u8) {
    let (m, c) = (voxel[0] as u32, voxel[1] as u32);
    if c < 255 {
        // At most 255 + 255 * 254: no overflow to check in the hottest loop.
        voxel[0] = divide((v as u32).wrapping_add(m.wrapping_mul(c)), c + 1) as u8;
        voxel[1] = voxel[1].wrapping_add(1);
    } else {
        voxel[0] = (v as f64 * (1.0 / 256.0) + m as f64 * (255.0 / 256.0)) as u8;
    }
}

/// Pastes the clip's pixels of `f` (its `rows` on the store's lattice) that fall in `planes` into
/// the voxel nearest each: positions rounded half up, as PLUS rounds them.
pub fn paste_nearest(
    rows: &Rows,
    f: &Frame,
    clip: &Clip,
    compounding: Compounding,
    positions: Positions,
    planes: Planes,
    store: &mut impl VoxelStore<Voxel = NearestVoxel>,
) {
    let bright = |v: u8| v as u16 >= clip.min_value;
    visit_nearest(rows, f.pixels, (f.width, f.height), clip, positions, planes, bright, |_, _, v, i| {
        let Some(voxel) = store.voxel(i) else { return };
        match compounding {
            Compounding::Mean | Compounding::ImportanceMask => running_mean(voxel, v),
            Compounding::Maximum => {
                voxel[0] = if voxel[1] == 0 { v } else { voxel[0].max(v) };
                voxel[1] = voxel[1].saturating_add(1);
            }
            Compounding::Latest => {
                voxel[0] = v;
                voxel[1] = voxel[1].saturating_add(1);
            }
        }
    });
}

/// PLUS's nearest-neighbour IMPORTANCE_MASK: each voxel's integer running mean weighted by the
/// mask bytes of its pixels (`mask`, one a pixel of the frame), the weights summed in the
/// accumulation (a [`PlusLinearVoxel`]); a pixel whose mask byte is 0 is left out. Past 65279
/// the voxel is filtered recursively with weights 255/256 and 1/256, as PLUS does (whatever the
/// mask byte).
///
/// PLUS's own loop leaves the rest of a row at its first 0 in the mask and reads the frame's
/// pixels shifted from then on (its mask pointer stops advancing); here each pixel takes its
/// own mask byte.
pub fn paste_nearest_weighted(
    rows: &Rows,
    f: &Frame,
    clip: &Clip,
    positions: Positions,
    planes: Planes,
    mask: &[u8],
    store: &mut impl VoxelStore<Voxel = PlusLinearVoxel>,
) {
    let bright = |v: u8| v as u16 >= clip.min_value;
    visit_nearest(rows, f.pixels, (f.width, f.height), clip, positions, planes, bright, |x, y, v, i| {
        let (v, k) = (v as u32, mask[y * f.width + x] as u32);
        let Some(voxel) = store.voxel(i) else { return };
        let (out, acc) = (voxel[0] as u32, voxel[1] as u32);
        // As PLUS: a full voxel is filtered whatever the pixel's mask byte; otherwise a 0 leaves
        // the pixel out.
        if acc <= 65279 {
            if k == 0 {
                return;
            }
            let total = acc + k;
            voxel[0] = ((v * k + out * acc) / total) as u16;
            voxel[1] = total.min(65535) as u16;
        } else {
            voxel[0] = (v as f64 * (1.0 / 256.0) + out as f64 * (255.0 / 256.0)) as u16;
        }
    });
}

/// Calls `put(column, row, value, voxel index)` for each pixel of a `size` (width, height) frame
/// of `pixels` that the clip takes, that falls in `planes` and whose value is `bright` enough, its
/// index its position rounded half up (in fixed point or in doubles).
#[allow(clippy::too_many_arguments)]
pub(crate) fn visit_nearest<P: Copy>(
    rows: &Rows,
    pixels: &[P],
    size: (usize, usize),
    clip: &Clip,
    positions: Positions,
    planes: Planes,
    bright: impl Fn(P) -> bool,
    mut put: impl FnMut(usize, usize, P, [i64; 3]),
) {
    let (fdx, fdy, fo) = (rows.dx.map(fixed14), rows.dy.map(fixed14), rows.origin.map(fixed14));
    // Fixed-point positions may differ from the doubles the columns are chosen with by half a
    // 2^-14 step per row and per column stepped.
    let margin = position_margin(positions, size);
    let (zl, zh) = planes.map_or((f64::NEG_INFINITY, f64::INFINITY), |(z0, z1)| (z0 as f64 - 0.5, z1 as f64 - 0.5));
    let (clip, pixel_fan) = fan_of(clip, positions);
    for (y, xa, xb) in runs_in(&clip, rows, zl, zh, margin) {
        let s = rows.start(y);
        let row = &pixels[y * size.0..(y + 1) * size.0];
        // Positions far outside any grid (a wild matrix) wrap to indices the store refuses, as
        // C's arithmetic would; only in range does arithmetic place a pixel.
        let fs: [i64; 3] = std::array::from_fn(|a| fo[a].wrapping_add((y as i64).wrapping_mul(fdy[a])));
        let mut take = |x: usize, i: [i64; 3]| {
            let v = row[x];
            if bright(v) && pixel_fan.is_none_or(|fan| fan.takes(x, y)) {
                put(x, y, v, i);
            }
        };
        match positions {
            Positions::Fixed14 => {
                let mut p: [i64; 3] = std::array::from_fn(|a| fs[a].wrapping_add((xa as i64).wrapping_mul(fdx[a])));
                for x in xa..=xb {
                    take(x, p.map(|q| q.wrapping_add(8192) >> 14));
                    p = std::array::from_fn(|a| p[a].wrapping_add(fdx[a]));
                }
            }
            Positions::Double => {
                // Rounding half up by truncation of a shifted positive number (indices > -4096).
                let r = |v: f64| ((v + 4096.5) as i64).wrapping_sub(4096);
                for x in xa..=xb {
                    let xf = x as f64;
                    take(x, [r(s[0] + xf * rows.dx[0]), r(s[1] + xf * rows.dx[1]), r(s[2] + xf * rows.dx[2])]);
                }
            }
            Positions::PlusPartial | Positions::PlusNone => {
                for x in xa..=xb {
                    take(x, rows.plus_position(positions, x, y).map(plus_round));
                }
            }
        }
    }
}

/// How far positions computed another way may be from the doubles the columns are chosen with:
/// half a 2^-14 step per row and per column stepped in fixed point; PLUS's snap to 2^-16 before
/// its floor and round in doubles (a value 2^-17 under a whole number counts as it).
fn position_margin(positions: Positions, (width, height): (usize, usize)) -> f64 {
    match positions {
        Positions::Fixed14 => (width + height + 2) as f64 / 32768.0,
        Positions::PlusPartial | Positions::PlusNone => 1.0 / 32768.0,
        Positions::Double => 1e-9,
    }
}

/// The clip whose rows a paste walks, and the fan a pixel is tested against on its own (PLUS's
/// `Optimization="NONE"` tests each pixel, its edges not eroded; the others cut rows).
fn fan_of(clip: &Clip, positions: Positions) -> (Clip, Option<Fan>) {
    match positions {
        Positions::PlusNone => (Clip { fan: None, ..*clip }, clip.fan),
        _ => (*clip, None),
    }
}

impl Fan {
    /// PLUS's per-pixel fan test (`Optimization="NONE"`): pixel (x, y) lies between the two edge
    /// lines (by the ratio of its offsets from the origin) and between the two radii, edges
    /// included. On the origin's row only the origin's own pixel passes the line test (PLUS
    /// divides 0 by 0 there, and no comparison with NaN rejects; the rest of the row is
    /// infinitely far out).
    fn takes(&self, x: usize, y: usize) -> bool {
        let (mut left, mut right) = (self.angles_deg[0].to_radians().tan(), self.angles_deg[1].to_radians().tan());
        if left > right {
            std::mem::swap(&mut left, &mut right);
        }
        let (dx, dy) = (x as f64 - self.origin[0], y as f64 - self.origin[1]);
        if dy < 0.0 || dx / dy < left || dx / dy > right {
            return false;
        }
        let d2 = dx * dx + dy * dy;
        !(d2 < self.radius_start * self.radius_start || d2 > self.radius_stop * self.radius_stop)
    }
}

/// PLUS's round of a double (`igsioMath::Round`): half up, after the value is rounded to a
/// multiple of 2^-16 (by adding 1.5 * 2^36 + 0.5).
#[inline(always)]
pub(crate) fn plus_round(x: f64) -> i64 {
    (x + 103_079_215_104.5) as i64 - 103_079_215_104
}

/// PLUS's `fixed` from a double: round(value * 2^14), ties to even. For a pixel-to-voxel matrix,
/// whose entries of a wild frame may not fit PLUS's 32 bits (such a frame then lands nowhere
/// rather than wrapping into the grid).
#[inline(always)]
fn fixed14(v: f64) -> i64 {
    (v * 16384.0).round_ties_even() as i64
}

/// [`fixed14`] of a blend's quotient (0 to 256), the way PLUS converts: 1.5 * 2^38 added puts the
/// sum's last bit at 2^-14, and the sum's low 32 bits are the result (an addition, where a
/// rounding instruction may be a library call on a baseline x86-64).
#[inline(always)]
pub(crate) fn fixed14_quotient(v: f64) -> i64 {
    ((v + 412_316_860_416.0).to_bits() as u32 as i32) as i64
}

/// Pastes the clip's pixels of `f` that reach the planes of `place` (positions, planes, the
/// whole grid's dims) as PLUS's trilinear paste does, bit for bit. With `Optimization="FULL"`
/// (`Positions::Fixed14`) positions are 14-bit fixed point, stepped in integers, and weights
/// 14-bit products rounded half up; with PARTIAL and NONE they are doubles. A pixel any of whose
/// eight voxels lies outside `dims` (the whole grid, not the store's part of it) is dropped
/// whole, and a weight of 0 leaves its voxel alone. MEAN blends each pixel into each voxel's value
/// at once, rounded, weighing what is there by its accumulation; MAXIMUM and LATEST take a pixel
/// only where its weight is at least 1/8, and keep its weight, not a sum; IMPORTANCE_MASK weighs
/// each pixel by its byte of `mask` as well. PLUS writes no division at the end: the value is final.
pub fn paste_linear_plus(
    rows: &Rows,
    f: &Frame,
    clip: &Clip,
    compounding: Compounding,
    place: (Positions, Planes, [usize; 3]),
    mask: Option<&[u8]>,
    store: &mut impl VoxelStore<Voxel = PlusLinearVoxel>,
) {
    let bright = |x: usize, y: usize| f.pixels[y * f.width + x] as u16 >= clip.min_value;
    visit_linear_plus(rows, (f.width, f.height), clip, place, bright, |x, y, spot| {
        let (value, importance) = (f.pixels[y * f.width + x], mask.map_or(255, |m| m[y * f.width + x]));
        match spot {
            Spot::Fixed(b, w) => cell(store, b, |voxel, c| {
                if w[c] != 0 {
                    plus_update(voxel, w[c], value, importance, compounding);
                }
            }),
            Spot::Double(b, w) => cell(store, b, |voxel, c| {
                if w[c] != 0.0 {
                    plus_update_double(voxel, w[c], value, importance, compounding);
                }
            }),
        }
    });
}

/// A pixel's cell in PLUS's trilinear paste: its lowest voxel and its eight weights, 14-bit fixed
/// point (`FULL`) or doubles (`PARTIAL`, `NONE`); corner c at offset (c & 1, c >> 1 & 1, c >> 2).
#[derive(Clone, Copy, Debug)]
pub(crate) enum Spot {
    Fixed([i64; 3], [i64; 8]),
    Double([i64; 3], [f64; 8]),
}

/// Calls `put(column, row, cell)` for each pixel of a `size` frame that the clip takes, that
/// reaches the planes of `place` and is `bright` enough, and whose eight voxels all lie in the
/// grid of `place` (PLUS drops a pixel whole otherwise); in PLUS's row and column order.
pub(crate) fn visit_linear_plus(
    rows: &Rows,
    size: (usize, usize),
    clip: &Clip,
    (positions, planes, dims): (Positions, Planes, [usize; 3]),
    bright: impl Fn(usize, usize) -> bool,
    mut put: impl FnMut(usize, usize, Spot),
) {
    let (fdx, fdy, fo) = (rows.dx.map(fixed14), rows.dy.map(fixed14), rows.origin.map(fixed14));
    let margin = position_margin(positions, size);
    let (zl, zh) = planes.map_or((f64::NEG_INFINITY, f64::INFINITY), |(z0, z1)| (z0 as f64 - 1.0, z1 as f64));
    let top = dims.map(|d| d as i64 - 1);
    let (clip, pixel_fan) = fan_of(clip, positions);
    for (y, xa, xb) in runs_in(&clip, rows, zl, zh, margin) {
        // As in `visit_nearest`: a wild matrix's positions wrap to cells the grid check refuses.
        let mut p: [i64; 3] =
            std::array::from_fn(|a| fo[a].wrapping_add((y as i64).wrapping_mul(fdy[a])).wrapping_add((xa as i64).wrapping_mul(fdx[a])));
        for x in xa..=xb {
            if bright(x, y) && pixel_fan.is_none_or(|fan| fan.takes(x, y)) {
                let spot = match positions {
                    Positions::Fixed14 => fixed_cell(p, top),
                    _ => double_cell(rows.plus_position(positions, x, y), top),
                };
                if let Some(spot) = spot {
                    put(x, y, spot);
                }
            }
            p = std::array::from_fn(|a| p[a].wrapping_add(fdx[a]));
        }
    }
}

/// The cell of fixed-point position `p` and its 14-bit weights (products rounded half up, the
/// y-z product first, as PLUS), or `None` when a voxel of it is outside `0..=top`. The upper
/// neighbour is the voxel itself where the position is whole: a frame on the last plane is
/// still pasted.
#[inline(always)]
fn fixed_cell(p: [i64; 3], top: [i64; 3]) -> Option<Spot> {
    let b = p.map(|q| q >> 14);
    let f = p.map(|q| q & 16383);
    if (0..3).any(|a| b[a] < 0 || b[a] + (f[a] != 0) as i64 > top[a]) {
        return None;
    }
    let m = |a: i64, b: i64| (a * b + 8192) >> 14;
    let g = f.map(|q| 16384 - q);
    let (gy_gz, gy_fz, fy_gz, fy_fz) = (m(g[1], g[2]), m(g[1], f[2]), m(f[1], g[2]), m(f[1], f[2]));
    Some(Spot::Fixed(
        b,
        [m(g[0], gy_gz), m(f[0], gy_gz), m(g[0], fy_gz), m(f[0], fy_gz), m(g[0], gy_fz), m(f[0], gy_fz), m(g[0], fy_fz), m(f[0], fy_fz)],
    ))
}

/// The cell of double position `p` and its weights, PLUS's way (`PARTIAL`, `NONE`): the position
/// floored after PLUS's snap to 2^-16, so that a fraction a hair below 0 is possible and weighs,
/// as in PLUS.
#[inline(always)]
fn double_cell(p: [f64; 3], top: [i64; 3]) -> Option<Spot> {
    let b = p.map(crate::compound::plus_floor);
    let f: [f64; 3] = std::array::from_fn(|a| p[a] - b[a] as f64);
    if (0..3).any(|a| b[a] < 0 || b[a] + (f[a] != 0.0) as i64 > top[a]) {
        return None;
    }
    let g = f.map(|q| 1.0 - q);
    let (gy_gz, gy_fz, fy_gz, fy_fz) = (g[1] * g[2], g[1] * f[2], f[1] * g[2], f[1] * f[2]);
    Some(Spot::Double(b, [g[0] * gy_gz, f[0] * gy_gz, g[0] * fy_gz, f[0] * fy_gz, g[0] * gy_fz, f[0] * gy_fz, g[0] * fy_fz, f[0] * fy_fz]))
}

/// [`plus_update`] in doubles, as PLUS's PARTIAL and NONE paths do it: the value rounded by
/// PLUS's round, the weight kept in 1/256 of a pixel and rounded when stored.
#[inline(always)]
fn plus_update_double(voxel: &mut PlusLinearVoxel, w: f64, value: u8, importance: u8, compounding: Compounding) {
    let (out, acc, v, k) = (voxel[0] as f64, voxel[1] as f64, value as f64, importance as f64);
    let weight = match compounding {
        Compounding::Mean => {
            let old = acc / 256.0;
            let total = w + old;
            voxel[0] = plus_round((w * v + old * out) / total) as u16;
            total * 256.0
        }
        Compounding::Maximum if w >= 0.125 && v > out => {
            voxel[0] = value as u16;
            w * 256.0
        }
        Compounding::Latest if w >= 0.125 => {
            voxel[0] = value as u16;
            w * 256.0
        }
        Compounding::ImportanceMask if importance > 0 => {
            let total = k * w + acc;
            voxel[0] = plus_round((v * k * w + out * acc) / total) as u16;
            total
        }
        Compounding::Maximum | Compounding::Latest | Compounding::ImportanceMask => acc,
    };
    voxel[1] = if weight < 65535.0 { plus_round(weight) as u16 } else { 65535 };
}

/// One voxel's update by a pixel of `value` at raw 14-bit weight `w` (PLUS's arithmetic: the
/// accumulation read as a fixed-point weight of acc/256, the blend rounded to 2^-14 ties to even
/// and then to an integer half up, the new weight rounded half up and held at 65535). Under
/// IMPORTANCE_MASK the pixel weighs `importance * w` and the accumulation counts in the mask's
/// units; PLUS divides the two parts of the blend separately there (so that its 32-bit
/// arithmetic does not overflow), and so does this.
#[inline(always)]
fn plus_update(voxel: &mut PlusLinearVoxel, w: i64, value: u8, importance: u8, compounding: Compounding) {
    let (out, acc, v, k) = (voxel[0] as i64, voxel[1] as i64, value as i64, importance as i64);
    let weight = match compounding {
        Compounding::Mean => {
            let old = acc * 64;
            let total = w + old;
            let q = fixed14_quotient((w * v + old * out) as f64 / total as f64);
            voxel[0] = ((q + 8192) >> 14) as u16;
            total * 256
        }
        Compounding::Maximum if w >= 2048 && v > out => {
            voxel[0] = value as u16;
            w * 256
        }
        Compounding::Latest if w >= 2048 => {
            voxel[0] = value as u16;
            w * 256
        }
        Compounding::ImportanceMask if k > 0 => {
            let total = k * w + (acc << 14);
            let new = fixed14_quotient((v * k * w) as f64 / total as f64);
            let old = fixed14_quotient((acc << 14) as f64 / total as f64) * out;
            voxel[0] = ((new + old + 8192) >> 14) as u16;
            total
        }
        Compounding::Maximum | Compounding::Latest | Compounding::ImportanceMask => acc << 14,
    };
    voxel[1] = if weight < 65535 << 14 { ((weight + 8192) >> 14) as u16 } else { 65535 };
}

/// The lowest index a paste places correctly: positions are floored and rounded by truncating
/// them shifted by this much.
pub const LOWEST_INDEX: i64 = -4096;

/// The cell a position (index space) falls in and its eight trilinear weights, corner `c` at
/// offset `(c & 1, c >> 1 & 1, c >> 2)`.
#[inline(always)]
fn trilinear(p: [f64; 3]) -> ([i64; 3], [f32; 8]) {
    // Truncation of a shifted positive number is the floor.
    let b = p.map(|v| ((v + 4096.0) as i64).wrapping_sub(4096));
    let f: [f32; 3] = std::array::from_fn(|a| (p[a] - b[a] as f64) as f32);
    let xy = [(1.0 - f[0]) * (1.0 - f[1]), f[0] * (1.0 - f[1]), (1.0 - f[0]) * f[1], f[0] * f[1]];
    let w = std::array::from_fn(|c| xy[c & 3] * if c < 4 { 1.0 - f[2] } else { f[2] });
    (b, w)
}

/// Pastes the clip's pixels of `f` (its `rows` on the store's lattice) that reach `planes` into
/// the eight voxels around each, with trilinear weights.
/// IMPORTANCE_MASK weighs each pixel's weights by its byte of `mask` (over 255).
pub fn paste_linear(
    rows: &Rows,
    f: &Frame,
    clip: &Clip,
    compounding: Compounding,
    planes: Planes,
    mask: Option<&[u8]>,
    store: &mut impl VoxelStore<Voxel = LinearVoxel>,
) {
    if compounding == Compounding::Mean {
        return paste_linear_mean(rows, f, clip, planes, store);
    }
    // A pixel reaches the voxels below and above it in z.
    let (zl, zh) = planes.map_or((f64::NEG_INFINITY, f64::INFINITY), |(z0, z1)| (z0 as f64 - 1.0, z1 as f64));
    for (y, xa, xb) in runs_in(clip, rows, zl, zh, 1e-9) {
        let row = &f.pixels[y * f.width..(y + 1) * f.width];
        let s = rows.start(y);
        match compounding {
            Compounding::Mean => unreachable!("pasted by the row sums above"),
            Compounding::ImportanceMask => {
                let weights = mask.map(|m| &m[y * f.width..(y + 1) * f.width]);
                for x in xa..=xb {
                    let k = weights.map_or(1.0, |m| m[x] as f32 / 255.0);
                    if (row[x] as u16) < clip.min_value || k == 0.0 {
                        continue;
                    }
                    let xf = x as f64;
                    let (b, w) = trilinear([s[0] + xf * rows.dx[0], s[1] + xf * rows.dx[1], s[2] + xf * rows.dx[2]]);
                    let v = row[x] as f32;
                    cell(store, b, |voxel, c| {
                        voxel[0] += v * w[c] * k;
                        voxel[1] += w[c] * k;
                    });
                }
            }
            Compounding::Maximum | Compounding::Latest => {
                let pixels = (xa..=xb).filter(|&x| row[x] as u16 >= clip.min_value).map(|x| {
                    let xf = x as f64;
                    let (b, w) = trilinear([s[0] + xf * rows.dx[0], s[1] + xf * rows.dx[1], s[2] + xf * rows.dx[2]]);
                    (b, w, row[x] as f32)
                });
                let latest = compounding == Compounding::Latest;
                for (b, w, v) in pixels {
                    cell(store, b, |voxel, c| {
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

/// [`paste_linear`]'s MEAN into any voxel that takes row sums: the same pixels, the same cells'
/// sums in the same order, whether they are added to float sums ([`LinearVoxel`]) or blended
/// into a running mean ([`RunningLinearVoxel`]).
pub fn paste_linear_mean<V: LinearSums>(rows: &Rows, f: &Frame, clip: &Clip, planes: Planes, store: &mut impl VoxelStore<Voxel = V>) {
    // A pixel reaches the voxels below and above it in z.
    let (zl, zh) = planes.map_or((f64::NEG_INFINITY, f64::INFINITY), |(z0, z1)| (z0 as f64 - 1.0, z1 as f64));
    for (y, xa, xb) in runs_in(clip, rows, zl, zh, 1e-9) {
        let row = &f.pixels[y * f.width..(y + 1) * f.width];
        mean_row(store, row, xa, xb, clip.min_value, rows.start(y), rows.dx);
    }
}

/// Trilinear MEAN over the columns `xa..=xb` of one row that starts at `s` (index space) and steps
/// `dx` a pixel. The pixels of a row in one cell (about six of a 0.08 mm frame in a 0.5 mm cell)
/// are summed here and added to its voxels once. A cell's pixels are consecutive and every paste
/// that reaches the cell takes all of them, so each voxel gets the same sums in the same order
/// however the lattice is cut into slabs or bricks.
fn mean_row<V: LinearSums>(
    store: &mut impl VoxelStore<Voxel = V>,
    row: &[u8],
    xa: usize,
    xb: usize,
    min_value: u16,
    s: [f64; 3],
    dx: [f64; 3],
) {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above).
        return unsafe { avx2::mean_row(store, &row[xa..=xb], xa, min_value, s, dx) };
    }
    mean_row_portable(store, &row[xa..=xb], xa, min_value, s, dx)
}

/// A row's pixels from column `xa` on, one at a time. Its arithmetic is the AVX2 version's, step
/// for step, so both give the same sums bit for bit.
fn mean_row_portable<V: LinearSums>(
    store: &mut impl VoxelStore<Voxel = V>,
    pixels: &[u8],
    xa: usize,
    min_value: u16,
    s: [f64; 3],
    dx: [f64; 3],
) {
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
                add_cell(store, cell, &sw, &svw);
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
        add_cell(store, cell, &sw, &svw);
    }
}

/// The row loop in 256-bit registers: a pixel's position in one (x, y, z and a spare lane), its
/// cell's eight corner weights in another. Multiplies and adds stay separate (no fused
/// multiply-add), as in the portable loop.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use std::arch::x86_64::*;

    use super::{add_cell, LinearSums, VoxelStore};

    /// # Safety
    /// The CPU must have AVX2.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn mean_row<V: LinearSums>(
        store: &mut impl VoxelStore<Voxel = V>,
        pixels: &[u8],
        xa: usize,
        min_value: u16,
        s: [f64; 3],
        dx: [f64; 3],
    ) {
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
                    flush(store, cell, sw, svw);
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
            flush(store, cell, sw, svw);
        }
    }

    #[inline(always)]
    unsafe fn flush<V: LinearSums>(store: &mut impl VoxelStore<Voxel = V>, cell: __m128i, sw: __m256, svw: __m256) {
        let mut b = [0i32; 4];
        _mm_storeu_si128(b.as_mut_ptr().cast(), cell);
        let b = [b[0] as i64, b[1] as i64, b[2] as i64];
        // Only a voxel of two f32 (`LinearVoxel`, by `F32_PAIR`) is added to in place; others
        // blend the cell's sums in one corner at a time.
        let in_place = V::F32_PAIR && std::mem::size_of::<V>() == 8;
        if let Some(block) = in_place.then(|| store.block(b)).flatten() {
            // A voxel is (weighted sum, weight), and corners 0 and 1 (2 and 3, ...) are
            // neighbours in x: one 128-bit add takes two voxels.
            let (lo, hi) = (_mm256_unpacklo_ps(svw, sw), _mm256_unpackhi_ps(svw, sw));
            let (row, plane) = (block.row, block.plane);
            let voxels = &mut block.voxels[block.at..block.at + plane + row + 2];
            let at = voxels.as_mut_ptr().cast::<f32>();
            for (offset, add) in [
                (0, _mm256_castps256_ps128(lo)),
                (row, _mm256_castps256_ps128(hi)),
                (plane, _mm256_extractf128_ps(lo, 1)),
                (plane + row, _mm256_extractf128_ps(hi, 1)),
            ] {
                // SAFETY: voxels `offset` and `offset + 1` are inside the slice (checked by the
                // slicing above), and a voxel is two f32 (`in_place`).
                let p = unsafe { at.add(2 * offset) };
                unsafe { _mm_storeu_ps(p, _mm_add_ps(_mm_loadu_ps(p), add)) };
            }
            return;
        }
        let (mut w, mut vw) = ([0f32; 8], [0f32; 8]);
        _mm256_storeu_ps(w.as_mut_ptr(), sw);
        _mm256_storeu_ps(vw.as_mut_ptr(), svw);
        add_cell(store, b, &w, &vw);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compound::Slab;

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
    fn the_importance_mask_blend_divides_its_two_parts_apart_as_plus_does() {
        // PLUS's fixed-point IMPORTANCE_MASK: new = RNE14(v k w / total), old = RNE14(acc 2^14 /
        // total) * out, value (new + old) rounded half up; not the one division (v k w + out acc
        // 2^14) / total, which rounds otherwise for some voxels.
        let rne14 = |x: f64| (x * 16384.0).round_ties_even() as i64;
        let mut lcg = 99u64;
        let mut next = |n: u64| {
            lcg = lcg.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (lcg >> 33) % n
        };
        let mut differ = 0;
        for _ in 0..20_000 {
            let (acc, out) = (next(65535) as u16 + 1, next(256) as u16);
            let (w, v, k) = (next(16384) as i64 + 1, next(256) as u8, next(255) as u8 + 1);
            let mut voxel: PlusLinearVoxel = [out, acc];
            plus_update(&mut voxel, w, v, k, Compounding::ImportanceMask);
            let (a, total) = ((acc as i64) << 14, k as i64 * w + ((acc as i64) << 14));
            let two = rne14((v as i64 * k as i64 * w) as f64 / total as f64) + rne14(a as f64 / total as f64) * out as i64;
            let one = rne14((v as i64 * k as i64 * w + out as i64 * a) as f64 / total as f64);
            assert_eq!(voxel[0] as i64, (two + 8192) >> 14, "acc {acc} out {out} w {w} v {v} k {k}");
            assert_eq!(voxel[1] as i64, if total < 65535 << 14 { (total + 8192) >> 14 } else { 65535 });
            differ += ((two + 8192) >> 14 != (one + 8192) >> 14) as usize;
        }
        assert!(differ > 0, "no case where the one division would round otherwise");
        // A mask byte of 0 leaves the voxel as it was.
        let mut voxel: PlusLinearVoxel = [90, 512];
        plus_update(&mut voxel, 8000, 10, 0, Compounding::ImportanceMask);
        assert_eq!(voxel, [90, 512]);
    }

    #[test]
    fn a_weight_s_half_is_the_nearest_half_to_it() {
        // Every finite non-negative half comes back as itself, and a value between two halves
        // goes to the nearer (the upper at a tie).
        for h in 0..0x7bffu16 {
            let (a, b) = (from_half(h), from_half(h + 1));
            assert!(a < b, "{h:#x}");
            assert_eq!(to_half(a), h, "{a}");
            let mid = a + (b - a) / 2.0;
            assert_eq!(to_half(mid), h + 1, "{mid}");
            assert_eq!(to_half(a + (b - a) * 0.25), h, "{a}");
        }
        assert_eq!((from_half(0x3c00), from_half(0x7bff), to_half(1e9)), (1.0, 65504.0, 0x7bff));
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
