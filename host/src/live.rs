//! A volume that grows as frames arrive: the live compounding of `sonotrack-host live`. The grid
//! is a fixed lattice (voxel centres at integer multiples of the spacing in the reference frame)
//! stored as 16^3-voxel bricks made when a frame first reaches them, so no extent is needed in
//! advance and memory follows the region actually scanned. The pixels are pasted by
//! [`crate::splat`]'s loops, the offline compounding's, so a live volume is the offline one of the
//! same frames on the same lattice. Pure: frames in, snapshots out.
//!
//! A live voxel is never done (the probe may come back to it at any time), so its accumulator is
//! what the volume keeps, at the offline engine's bytes a voxel: nearest neighbour PLUS's 8-bit
//! running mean and pixel count, the offline accumulator itself (2 bytes); trilinear the offline
//! row sums of each cell blended into a 16-bit mean and a 16-bit weight
//! ([`RunningLinearVoxel`], 4 bytes, the size of PLUS's trilinear accumulator), where the offline
//! slabs hold float sums (8 bytes) only while they are pasted. So nearest neighbour is the
//! offline volume byte for byte, and trilinear the same pixels' same sums, within a grey level.
//!
//! With PLUS's `OutputOrigin` and `OutputExtent` ([`LiveVolume::on_grid`]) the grid is given
//! instead, as PLUS's live reconstruction takes it: one array over that extent, pixels outside it
//! left out, every snapshot that whole grid.
//!
//! [`PoseMatcher`] pairs frames with the poses of the serial link, which come on another line.

use std::collections::{HashMap, VecDeque};
use std::time::{Duration, Instant};

use nalgebra::{Isometry3, Vector4};
use sonotrack_shared::wire::ImagePose;
use sonotrack_shared::Nanos;

use crate::compound::{Clip, Frame, Grid, Positions, Slab};
use crate::plus::{Compounding, Interpolation};
use crate::splat::{
    nearest_value, paste_linear_mean, paste_nearest, pixel_to_index, Block, NearestVoxel, Rows, RunningLinearVoxel, VoxelStore,
    LOWEST_INDEX,
};

/// Pairs each frame with the serial link's pose of its capture time. The frames (OpenIGTLink
/// IMAGEs) and the poses come over two lines, each in order but either before the other, so a
/// frame waits for its pose a while and a pose is kept a while for its frame.
pub struct PoseMatcher<T> {
    poses: VecDeque<ImagePose>,
    waiting: VecDeque<(Instant, Nanos, T)>,
}

/// Poses kept for frames still to come (about 30 s of 30 frames/s).
const POSES_KEPT: usize = 1024;
/// Capture times this close are the same frame's: an OpenIGTLink time stamp has 2^-32 s steps.
const SAME_FRAME_NS: Nanos = 1_000;

impl<T> Default for PoseMatcher<T> {
    fn default() -> Self {
        PoseMatcher { poses: VecDeque::new(), waiting: VecDeque::new() }
    }
}

impl<T> PoseMatcher<T> {
    /// A frame captured at `stamp`, come at `arrived`: with its pose if that has come already
    /// (`None` inside when the edge marked the pose invalid), else `None` and it waits.
    pub fn frame(&mut self, arrived: Instant, stamp: Nanos, frame: T) -> Option<(T, Option<Isometry3<f64>>)> {
        match self.poses.iter().rev().find(|p| (p.capture_ns - stamp).abs() <= SAME_FRAME_NS) {
            Some(p) => Some((frame, p.t_board_image())),
            None => {
                self.waiting.push_back((arrived, stamp, frame));
                None
            }
        }
    }

    /// A pose from the link: the frames that waited for it, with it.
    pub fn pose(&mut self, pose: ImagePose) -> Vec<(T, Option<Isometry3<f64>>)> {
        let mut placed = Vec::new();
        let mut k = 0;
        while k < self.waiting.len() {
            if (self.waiting[k].1 - pose.capture_ns).abs() <= SAME_FRAME_NS {
                let (_, _, frame) = self.waiting.remove(k).expect("k is in range");
                placed.push((frame, pose.t_board_image()));
            } else {
                k += 1;
            }
        }
        if self.poses.len() == POSES_KEPT {
            self.poses.pop_front();
        }
        self.poses.push_back(pose);
        placed
    }

    /// The frames that have waited longer than `patience` by `now` (all of them with `None`):
    /// no pose will come for them.
    pub fn give_up(&mut self, now: Instant, patience: Option<Duration>) -> Vec<T> {
        let mut out = Vec::new();
        while let Some((arrived, _, _)) = self.waiting.front() {
            if patience.is_some_and(|p| now.duration_since(*arrived) <= p) {
                break;
            }
            out.push(self.waiting.pop_front().expect("a front").2);
        }
        out
    }
}

/// Voxels a brick's edge.
const BRICK: i64 = 16;
const BRICK_VOXELS: usize = (BRICK * BRICK * BRICK) as usize;
/// How far (voxels, each axis) a frame may lie from the first frame's brick: the paste loops
/// place indices down to [`LOWEST_INDEX`] correctly (at 0.3 mm voxels, 1.2 m).
const REACH: i64 = -LOWEST_INDEX - 2 * BRICK;

/// Bricks of accumulators, made when a paste first reaches them, keyed by brick index.
struct Bricks<V> {
    index: HashMap<[i64; 3], usize>,
    bricks: Vec<Box<[V]>>,
    /// The brick last reached: consecutive pixels mostly stay in it.
    last: Option<([i64; 3], usize)>,
}

impl<V: Copy + Default> Bricks<V> {
    fn new() -> Self {
        Bricks { index: HashMap::new(), bricks: Vec::new(), last: None }
    }

    fn brick(&mut self, key: [i64; 3]) -> &mut [V] {
        let k = match self.last {
            Some((last, k)) if last == key => k,
            _ => {
                let made = self.bricks.len();
                let k = *self.index.entry(key).or_insert(made);
                if k == made {
                    self.bricks.push(vec![V::default(); BRICK_VOXELS].into_boxed_slice());
                }
                self.last = Some((key, k));
                k
            }
        };
        &mut self.bricks[k]
    }

    /// The volume on the smallest box of bricks holding every brick, each voxel through `value`;
    /// the box's lowest voxel index.
    fn snapshot(&self, value: impl Fn(&V) -> (u8, bool)) -> Option<([i64; 3], [usize; 3], Vec<u8>)> {
        let lo = self.index.keys().fold([i64::MAX; 3], |a, k| std::array::from_fn(|i| a[i].min(k[i])));
        let hi = self.index.keys().fold([i64::MIN; 3], |a, k| std::array::from_fn(|i| a[i].max(k[i])));
        if self.index.is_empty() {
            return None;
        }
        let dims: [usize; 3] = std::array::from_fn(|i| ((hi[i] - lo[i] + 1) * BRICK) as usize);
        let mut out = vec![0u8; dims[0] * dims[1] * dims[2]];
        let n = BRICK as usize;
        for (key, &k) in &self.index {
            let base: [usize; 3] = std::array::from_fn(|i| ((key[i] - lo[i]) * BRICK) as usize);
            for (z, plane) in self.bricks[k].chunks_exact(n * n).enumerate() {
                for (y, row) in plane.chunks_exact(n).enumerate() {
                    let at = ((base[2] + z) * dims[1] + base[1] + y) * dims[0] + base[0];
                    for (o, v) in out[at..at + n].iter_mut().zip(row) {
                        *o = value(v).0;
                    }
                }
            }
        }
        Some((lo.map(|l| l * BRICK), dims, out))
    }
}

impl<V> Bricks<V> {
    /// Every brick with its lowest voxel index.
    fn each(&self) -> impl Iterator<Item = ([i64; 3], &[V])> {
        self.index.iter().map(|(key, &k)| (key.map(|v| v * BRICK), &self.bricks[k][..]))
    }

    /// The box of voxel indices the bricks span: lowest index and size.
    fn span(&self) -> Option<([i64; 3], [usize; 3])> {
        let lo = self.index.keys().fold([i64::MAX; 3], |a, k| std::array::from_fn(|i| a[i].min(k[i])));
        let hi = self.index.keys().fold([i64::MIN; 3], |a, k| std::array::from_fn(|i| a[i].max(k[i])));
        (!self.index.is_empty()).then(|| (lo.map(|l| l * BRICK), std::array::from_fn(|i| ((hi[i] - lo[i] + 1) * BRICK) as usize)))
    }
}

impl<V: Copy + Default> VoxelStore for Bricks<V> {
    type Voxel = V;

    #[inline(always)]
    fn voxel(&mut self, i: [i64; 3]) -> Option<&mut V> {
        let l = i.map(|v| v.rem_euclid(BRICK) as usize);
        let n = BRICK as usize;
        Some(&mut self.brick(i.map(|v| v.div_euclid(BRICK)))[(l[2] * n + l[1]) * n + l[0]])
    }

    #[inline(always)]
    fn block(&mut self, b: [i64; 3]) -> Option<Block<'_, V>> {
        let l = b.map(|v| v.rem_euclid(BRICK) as usize);
        let n = BRICK as usize;
        (l.iter().all(|&v| v + 1 < n)).then(|| Block {
            at: (l[2] * n + l[1]) * n + l[0],
            row: n,
            plane: n * n,
            voxels: self.brick(b.map(|v| v.div_euclid(BRICK))),
        })
    }
}

enum Accumulators {
    Nearest(Bricks<NearestVoxel>),
    Linear(Bricks<RunningLinearVoxel>),
    /// A given grid, all of it held.
    FixedNearest(Grid, Vec<NearestVoxel>),
    FixedLinear(Grid, Vec<RunningLinearVoxel>),
}

/// PLUS's `OutputOrigin` and `OutputExtent`: voxel (i, j, k) at `origin + (i, j, k) * spacing`,
/// for i from `extent[0]` to `extent[1]` (both included), j and k likewise.
pub fn plus_output_grid(origin: [f64; 3], extent: [i64; 6], spacing: [f64; 3]) -> Result<Grid, String> {
    if (0..3).any(|a| extent[2 * a] > extent[2 * a + 1]) {
        return Err(format!("OutputExtent {extent:?}: each axis's first index at most its last"));
    }
    if !origin.iter().chain(&spacing).all(|v| v.is_finite()) || spacing.iter().any(|&s| s <= 0.0) {
        return Err(format!("OutputOrigin {origin:?}, spacing {spacing:?}: finite, and the spacing positive"));
    }
    let span = |a: usize| extent[2 * a + 1].checked_sub(extent[2 * a]).and_then(|d| d.checked_add(1)).and_then(|d| usize::try_from(d).ok());
    let dims: Option<[usize; 3]> = (0..3).map(span).collect::<Option<Vec<usize>>>().map(|d| [d[0], d[1], d[2]]);
    let Some(dims) =
        dims.filter(|d| d.iter().try_fold(1usize, |n, &x| n.checked_mul(x)).is_some_and(|n| n <= crate::metaimage::MAX_VOXELS))
    else {
        return Err(format!("OutputExtent {extent:?}: more voxels than a volume may have"));
    };
    Ok(Grid { origin: std::array::from_fn(|a| origin[a] + extent[2 * a] as f64 * spacing[a]), spacing, dims })
}

/// The growing volume: MEAN compounding by the offline compounding's pixel loops
/// ([`crate::splat`]) into the offline engine's accumulators, on the lattice of voxel centres at
/// integer multiples of the spacing.
pub struct LiveVolume {
    pub spacing_mm: f64,
    pub interpolation: Interpolation,
    accumulators: Accumulators,
    /// The first frame's brick (voxel index): indices are kept relative to it, within [`REACH`].
    anchor: Option<[i64; 3]>,
    /// Frames compounded.
    pub frames: usize,
    /// Frames refused: a matrix that is not finite, or a frame beyond the reach.
    pub refused: usize,
}

/// Why a frame was not compounded.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NotCompounded {
    #[error("its image-to-reference matrix is not finite")]
    NotFinite,
    #[error("it lies {voxels} voxels from the first frame, past the live volume's reach of {REACH} voxels a side")]
    BeyondReach { voxels: i64 },
}

impl LiveVolume {
    pub fn new(spacing_mm: f64, interpolation: Interpolation) -> Self {
        let accumulators = match interpolation {
            Interpolation::NearestNeighbor => Accumulators::Nearest(Bricks::new()),
            Interpolation::Linear => Accumulators::Linear(Bricks::new()),
        };
        LiveVolume { spacing_mm, interpolation, accumulators, anchor: None, frames: 0, refused: 0 }
    }

    /// A live volume on a given grid (PLUS's live reconstruction with `OutputOrigin` and
    /// `OutputExtent`, see [`plus_output_grid`]): all of it held from the start.
    pub fn on_grid(grid: Grid, interpolation: Interpolation) -> Self {
        let accumulators = match interpolation {
            Interpolation::NearestNeighbor => Accumulators::FixedNearest(grid, vec![NearestVoxel::default(); grid.voxels()]),
            Interpolation::Linear => Accumulators::FixedLinear(grid, vec![RunningLinearVoxel::default(); grid.voxels()]),
        };
        LiveVolume { spacing_mm: grid.spacing[0], interpolation, accumulators, anchor: None, frames: 0, refused: 0 }
    }

    /// Bytes held (the bricks).
    pub fn bytes(&self) -> usize {
        self.voxels_held() * self.bytes_per_voxel()
    }

    /// Voxels held: the bricks' (or the given grid's).
    pub fn voxels_held(&self) -> usize {
        match &self.accumulators {
            Accumulators::Nearest(b) => b.bricks.len() * BRICK_VOXELS,
            Accumulators::Linear(b) => b.bricks.len() * BRICK_VOXELS,
            Accumulators::FixedNearest(_, v) => v.len(),
            Accumulators::FixedLinear(_, v) => v.len(),
        }
    }

    /// Bytes a voxel held takes: its accumulator, the offline engine's for the same
    /// interpolation and arithmetic ([`crate::compound::accumulator_bytes`]).
    pub fn bytes_per_voxel(&self) -> usize {
        match &self.accumulators {
            Accumulators::Nearest(_) | Accumulators::FixedNearest(..) => std::mem::size_of::<NearestVoxel>(),
            Accumulators::Linear(_) | Accumulators::FixedLinear(..) => std::mem::size_of::<RunningLinearVoxel>(),
        }
    }

    /// Compounds one frame (all its pixels), or refuses it whole (counted in `refused`).
    pub fn add(&mut self, f: &Frame) -> Result<(), NotCompounded> {
        if f.width == 0 || f.height == 0 {
            self.frames += 1;
            return Ok(());
        }
        let placed = self.place(f);
        match &placed {
            Ok(rows) => {
                let clip = Clip::from_rectangle([0, 0], [0, 0], f.width, f.height);
                match &mut self.accumulators {
                    Accumulators::Nearest(b) => paste_nearest(rows, f, &clip, Compounding::Mean, Positions::Double, None, b),
                    Accumulators::Linear(b) => paste_linear_mean(rows, f, &clip, None, b),
                    Accumulators::FixedNearest(grid, v) => {
                        let mut slab = Slab::new(grid, v, 0, grid.dims[2]);
                        paste_nearest(rows, f, &clip, Compounding::Mean, Positions::Double, None, &mut slab)
                    }
                    Accumulators::FixedLinear(grid, v) => {
                        let mut slab = Slab::new(grid, v, 0, grid.dims[2]);
                        paste_linear_mean(rows, f, &clip, None, &mut slab)
                    }
                }
                self.frames += 1;
            }
            Err(_) => self.refused += 1,
        }
        placed.map(|_| ())
    }

    /// The frame's rows relative to the anchor (set by the first frame placed), if its corners
    /// are within the reach.
    fn place(&mut self, f: &Frame) -> Result<Rows, NotCompounded> {
        if !f.t_reference_pixel.iter().all(|v| v.is_finite()) {
            return Err(NotCompounded::NotFinite);
        }
        if let Accumulators::FixedNearest(grid, _) | Accumulators::FixedLinear(grid, _) = &self.accumulators {
            // Out of the grid is out of the volume: the store takes no voxel outside it.
            return Ok(Rows::new(grid.origin, grid.spacing, f));
        }
        let m = pixel_to_index([0.0; 3], [self.spacing_mm; 3], f);
        let corners = [(0, 0), (f.width - 1, 0), (0, f.height - 1), (f.width - 1, f.height - 1)]
            .map(|(x, y)| m * Vector4::new(x as f64, y as f64, 0.0, 1.0));
        let anchor = *self.anchor.get_or_insert_with(|| corners[0].xyz().map(|v| (v / BRICK as f64).floor() as i64 * BRICK).into());
        let far = corners.iter().flat_map(|c| (0..3).map(move |a| c[a] - anchor[a] as f64)).fold(0.0f64, |a, v| a.max(v.abs()));
        if far > REACH as f64 {
            return Err(NotCompounded::BeyondReach { voxels: far.ceil() as i64 });
        }
        Ok(Rows::new(anchor.map(|a| a as f64 * self.spacing_mm), [self.spacing_mm; 3], f))
    }

    /// The volume so far on the smallest box of bricks holding it (or on the given grid): 8-bit
    /// means, 0 where no pixel reached. `None` before the first frame.
    pub fn snapshot(&self) -> Option<(Grid, Vec<u8>)> {
        let (lo, dims, values) = match &self.accumulators {
            Accumulators::Nearest(b) => b.snapshot(nearest_value)?,
            Accumulators::Linear(b) => b.snapshot(RunningLinearVoxel::value)?,
            _ if self.frames == 0 => return None,
            Accumulators::FixedNearest(grid, v) => return Some((*grid, v.iter().map(|v| nearest_value(v).0).collect())),
            Accumulators::FixedLinear(grid, v) => return Some((*grid, v.iter().map(|v| v.value().0).collect())),
        };
        let anchor = self.anchor.unwrap_or_default();
        let origin = std::array::from_fn(|i| (anchor[i] + lo[i]) as f64 * self.spacing_mm);
        Some((Grid { origin, spacing: [self.spacing_mm; 3], dims }, values))
    }
}

/// One of the three orthogonal planes the bedside view cuts through the volume, named by the
/// two axes it spans (the third is fixed).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Plane {
    Xy,
    Xz,
    Yz,
}

impl Plane {
    pub const ALL: [Plane; 3] = [Plane::Xy, Plane::Xz, Plane::Yz];

    pub fn name(self) -> &'static str {
        match self {
            Plane::Xy => "xy",
            Plane::Xz => "xz",
            Plane::Yz => "yz",
        }
    }

    /// The axis along the slice's columns, the one down its rows, and the fixed one. Rows run
    /// down the second axis (y in xy, z in the others), so that the board's y and the height
    /// above it point up on the screen.
    fn axes(self) -> (usize, usize, usize) {
        match self {
            Plane::Xy => (0, 1, 2),
            Plane::Xz => (0, 2, 1),
            Plane::Yz => (1, 2, 0),
        }
    }
}

/// A slice of the volume: `width * height` 8-bit means (0 where no pixel reached), pixel
/// (c, r) at `origin + c * u + r * v` (mm, the reference frame).
#[derive(Clone, Debug, PartialEq)]
pub struct Slice {
    pub plane: Plane,
    pub width: usize,
    pub height: usize,
    pub values: Vec<u8>,
    pub origin: [f64; 3],
    pub u: [f64; 3],
    pub v: [f64; 3],
}

/// The longest side of a slice, pixels: a larger volume is sampled every few voxels.
pub const MAX_SLICE_SIDE: usize = 512;

/// The voxels of a volume as the slicing sees them: index `i` at `origin + i * spacing`, the
/// held box from `lo` over `dims`.
struct Lattice {
    origin: [f64; 3],
    spacing: [f64; 3],
    lo: [i64; 3],
    dims: [usize; 3],
}

impl Lattice {
    fn index_of(&self, p: [f64; 3], axis: usize) -> i64 {
        ((p[axis] - self.origin[axis]) / self.spacing[axis]).round() as i64
    }
}

impl LiveVolume {
    fn lattice(&self) -> Option<Lattice> {
        let anchored = |span: Option<([i64; 3], [usize; 3])>| {
            let (lo, dims) = span?;
            let a = self.anchor.unwrap_or_default();
            Some(Lattice { origin: a.map(|v| v as f64 * self.spacing_mm), spacing: [self.spacing_mm; 3], lo, dims })
        };
        match &self.accumulators {
            Accumulators::Nearest(b) => anchored(b.span()),
            Accumulators::Linear(b) => anchored(b.span()),
            Accumulators::FixedNearest(g, _) | Accumulators::FixedLinear(g, _) => {
                Some(Lattice { origin: g.origin, spacing: g.spacing, lo: [0; 3], dims: g.dims })
            }
        }
    }

    /// Every held voxel's index and (value, reached), brick by brick, for the voxels whose index
    /// on `axis` is `at` (or all of them).
    fn visit(&self, only: Option<(usize, i64)>, mut f: impl FnMut([i64; 3], (u8, bool))) {
        fn bricks<V>(
            b: &Bricks<V>,
            only: Option<(usize, i64)>,
            value: impl Fn(&V) -> (u8, bool),
            f: &mut impl FnMut([i64; 3], (u8, bool)),
        ) {
            let n = BRICK as usize;
            for (lo, voxels) in b.each() {
                // Within a brick, only the voxels of the plane asked for are read.
                let range = |a: usize| match only {
                    Some((axis, at)) if axis == a => {
                        let l = at - lo[a];
                        (l.max(0) as usize).min(n)..((l + 1).max(0) as usize).min(n)
                    }
                    _ => 0..n,
                };
                for z in range(2) {
                    for y in range(1) {
                        for x in range(0) {
                            f([lo[0] + x as i64, lo[1] + y as i64, lo[2] + z as i64], value(&voxels[(z * n + y) * n + x]));
                        }
                    }
                }
            }
        }
        fn grid<V>(
            g: &Grid,
            v: &[V],
            only: Option<(usize, i64)>,
            value: impl Fn(&V) -> (u8, bool),
            f: &mut impl FnMut([i64; 3], (u8, bool)),
        ) {
            let [nx, ny, nz] = g.dims;
            let range = |axis: usize, n: usize| match only {
                Some((a, at)) if a == axis => (at.max(0) as usize).min(n)..((at + 1).max(0) as usize).min(n),
                _ => 0..n,
            };
            for z in range(2, nz) {
                for y in range(1, ny) {
                    for x in range(0, nx) {
                        f([x as i64, y as i64, z as i64], value(&v[(z * ny + y) * nx + x]));
                    }
                }
            }
        }
        match &self.accumulators {
            Accumulators::Nearest(b) => bricks(b, only, nearest_value, &mut f),
            Accumulators::Linear(b) => bricks(b, only, RunningLinearVoxel::value, &mut f),
            Accumulators::FixedNearest(g, v) => grid(g, v, only, nearest_value, &mut f),
            Accumulators::FixedLinear(g, v) => grid(g, v, only, RunningLinearVoxel::value, &mut f),
        }
    }

    /// The box of voxels held so far (or the given grid), without reading them. `None` before
    /// the first frame.
    pub fn bounds(&self) -> Option<Grid> {
        let l = self.lattice().filter(|_| self.frames > 0)?;
        Some(Grid { origin: std::array::from_fn(|a| l.origin[a] + l.lo[a] as f64 * l.spacing[a]), spacing: l.spacing, dims: l.dims })
    }

    /// The slice in `plane` through `point` (mm) over the whole volume held so far, the point's
    /// voxel clamped into it; sampled every few voxels where a side would pass
    /// [`MAX_SLICE_SIDE`]. `None` before the first frame.
    pub fn slice(&self, plane: Plane, point: [f64; 3]) -> Option<Slice> {
        if self.frames == 0 {
            return None;
        }
        let l = self.lattice()?;
        let (a, b, fixed) = plane.axes();
        let at = l.index_of(point, fixed).clamp(l.lo[fixed], l.lo[fixed] + l.dims[fixed] as i64 - 1);
        let step = l.dims[a].max(l.dims[b]).div_ceil(MAX_SLICE_SIDE).max(1);
        let (width, height) = (l.dims[a].div_ceil(step), l.dims[b].div_ceil(step));
        let mut values = vec![0u8; width * height];
        // Row 0 is the highest index on the row axis.
        let top = l.lo[b] + l.dims[b] as i64 - 1;
        self.visit(Some((fixed, at)), |i, (value, _)| {
            let (c, r) = ((i[a] - l.lo[a]) as usize, (top - i[b]) as usize);
            if c % step == 0 && r % step == 0 {
                values[(r / step) * width + c / step] = value;
            }
        });
        let mut origin = [0.0; 3];
        origin[a] = l.origin[a] + l.lo[a] as f64 * l.spacing[a];
        origin[b] = l.origin[b] + top as f64 * l.spacing[b];
        origin[fixed] = l.origin[fixed] + at as f64 * l.spacing[fixed];
        let (mut u, mut v) = ([0.0; 3], [0.0; 3]);
        u[a] = step as f64 * l.spacing[a];
        v[b] = -(step as f64) * l.spacing[b];
        Some(Slice { plane, width, height, values, origin, u, v })
    }

    /// The voxels some pixel reached, in all and in the box `roi` (mm, two corners in any
    /// order) with how many voxels that box holds: one pass over the volume.
    pub fn coverage(&self, roi: Option<([f64; 3], [f64; 3])>) -> Coverage {
        let spacing = [self.spacing_mm; 3];
        let l = self.lattice().unwrap_or(Lattice { origin: [0.0; 3], spacing, lo: [0; 3], dims: [0; 3] });
        let range: Option<[(i64, i64); 3]> = roi.map(|(lo, hi)| {
            std::array::from_fn(|a| {
                let (p, q) = (lo[a].min(hi[a]), lo[a].max(hi[a]));
                (((p - l.origin[a]) / l.spacing[a]).ceil() as i64, ((q - l.origin[a]) / l.spacing[a]).floor() as i64)
            })
        });
        let (mut reached, mut inside) = (0, 0);
        if self.frames > 0 {
            self.visit(None, |i, (_, hit)| {
                if hit {
                    reached += 1;
                    inside += range.is_some_and(|r| (0..3).all(|a| (r[a].0..=r[a].1).contains(&i[a]))) as usize;
                }
            });
        }
        Coverage { reached, roi: range.map(|r| (inside, r.iter().map(|(p, q)| (q - p + 1).max(0) as usize).product())) }
    }
}

/// What [`LiveVolume::coverage`] counts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Coverage {
    /// Voxels some pixel reached.
    pub reached: usize,
    /// Of the region of interest: voxels reached, voxels in it.
    pub roi: Option<(usize, usize)>,
}

impl Coverage {
    /// The share of the region of interest reached.
    pub fn roi_share(&self) -> Option<f64> {
        self.roi.map(|(r, n)| if n == 0 { 0.0 } else { r as f64 / n as f64 })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_frame_meets_its_pose_whichever_comes_first() {
        let pose = |k: i64, valid: bool| {
            let t = Isometry3::translation(k as f64, 0.0, 0.0);
            ImagePose::new(k as u32, k * 33_333_333, valid.then_some(&t))
        };
        let now = Instant::now();
        let mut m = PoseMatcher::default();
        // The pose first: the frame is placed as it comes (its stamp 1 ns off, an IGTL rounding).
        assert!(m.pose(pose(1, true)).is_empty());
        let (f, t) = m.frame(now, 33_333_334, "one").unwrap();
        assert_eq!((f, t.unwrap().translation.x), ("one", 1.0));
        // The frame first: it waits, and its pose places it.
        assert!(m.frame(now, 2 * 33_333_333, "two").is_none());
        assert!(m.frame(now, 3 * 33_333_333, "three").is_none());
        let placed = m.pose(pose(2, true));
        assert_eq!(placed.len(), 1);
        assert_eq!(placed[0].0, "two");
        // An invalid pose places nothing: the frame comes back without one.
        let placed = m.pose(pose(3, false));
        assert!(placed.len() == 1 && placed[0].1.is_none());
        // A frame whose pose never comes is given up after the patience, not before.
        assert!(m.frame(now, 9 * 33_333_333, "nine").is_none());
        assert!(m.give_up(now + Duration::from_millis(100), Some(Duration::from_millis(500))).is_empty());
        assert_eq!(m.give_up(now + Duration::from_millis(600), Some(Duration::from_millis(500))), vec!["nine"]);
    }
    use nalgebra::Matrix4;

    #[test]
    fn a_frame_lands_where_its_pose_puts_it_and_the_volume_grows_with_the_next() {
        let pixels = vec![200u8; 10 * 10];
        // 0.5 mm pixels, frame in the x-y plane at z = 3 mm, starting at (-2, 1) mm.
        let mut m = Matrix4::new_nonuniform_scaling(&nalgebra::Vector3::new(0.5, 0.5, 1.0));
        m[(0, 3)] = -2.0;
        m[(1, 3)] = 1.0;
        m[(2, 3)] = 3.0;
        let mut live = LiveVolume::new(0.5, Interpolation::NearestNeighbor);
        live.add(&Frame { pixels: &pixels, width: 10, height: 10, t_reference_pixel: m }).unwrap();
        let (g, v) = live.snapshot().unwrap();
        let at = |p: [f64; 3]| {
            let i: [usize; 3] = std::array::from_fn(|a| ((p[a] - g.origin[a]) / g.spacing[a]).round() as usize);
            v[(i[2] * g.dims[1] + i[1]) * g.dims[0] + i[0]]
        };
        assert_eq!(at([-2.0, 1.0, 3.0]), 200);
        assert_eq!(at([2.5, 5.5, 3.0]), 200);
        assert_eq!(at([3.0, 5.5, 3.0]), 0, "past the frame's last column");
        m[(2, 3)] = 40.0;
        live.add(&Frame { pixels: &pixels, width: 10, height: 10, t_reference_pixel: m }).unwrap();
        let (g2, _) = live.snapshot().unwrap();
        assert!(g2.dims[2] > g.dims[2] && live.bytes() > 0);
    }

    #[test]
    fn the_live_volume_is_the_offline_one_on_the_same_lattice() {
        use crate::compound::compound_volume;
        let pixels: Vec<u8> = (0..40 * 30).map(|i| (i * 7 % 251) as u8).collect();
        let pose = |k: usize| {
            let r = nalgebra::Rotation3::from_euler_angles(0.3, 0.1 * k as f64, 0.2).to_homogeneous();
            let mut m = r * Matrix4::new_nonuniform_scaling(&nalgebra::Vector3::new(0.3, 0.3, 1.0));
            // Across brick boundaries and below the lattice's zero, where indices are negative.
            m[(0, 3)] = -5.0 + 0.4 * k as f64;
            m[(1, 3)] = -3.0;
            m[(2, 3)] = 2.0 + 0.25 * k as f64;
            m
        };
        let frames: Vec<Frame> = (0..12).map(|k| Frame { pixels: &pixels, width: 40, height: 30, t_reference_pixel: pose(k) }).collect();
        for interpolation in [Interpolation::NearestNeighbor, Interpolation::Linear] {
            let mut live = LiveVolume::new(0.5, interpolation);
            for f in &frames {
                live.add(f).unwrap();
            }
            let (grid, v) = live.snapshot().unwrap();
            assert!(grid.origin.iter().all(|o| (o / 0.5 - (o / 0.5).round()).abs() < 1e-9), "{grid:?} is off the lattice");
            let clip = Clip::from_rectangle([0, 0], [0, 0], 40, 30);
            let offline = compound_volume(&grid, &frames, &clip, interpolation, Compounding::Mean, Positions::Double, 2);
            assert!(v.iter().filter(|&&x| x > 0).count() > 1000, "{interpolation:?}");
            let (max, _) = differences(&live, &v, &offline);
            match interpolation {
                Interpolation::NearestNeighbor => assert!(v == offline.values, "the live volume differs from the offline one"),
                Interpolation::Linear => assert!(max <= 1, "the live volume {max} grey levels from the offline one"),
            }
        }
    }

    #[test]
    fn on_plus_s_output_grid_the_live_volume_is_that_grid_offline() {
        use crate::compound::compound_volume;
        let pixels: Vec<u8> = (0..40 * 30).map(|i| (i * 11 % 251) as u8).collect();
        let frames: Vec<Frame> = (0..8)
            .map(|k| {
                let r = nalgebra::Rotation3::from_euler_angles(0.2, 0.15 * k as f64, 0.1).to_homogeneous();
                let mut m = r * Matrix4::new_nonuniform_scaling(&nalgebra::Vector3::new(0.3, 0.3, 1.0));
                m[(0, 3)] = 0.5 * k as f64;
                m[(2, 3)] = 1.0 + 0.3 * k as f64;
                Frame { pixels: &pixels, width: 40, height: 30, t_reference_pixel: m }
            })
            .collect();
        // A box that cuts the frames: origin off the spacing's lattice, an extent not from 0.
        let grid = plus_output_grid([0.13, -0.2, 0.7], [-2, 14, 0, 20, 1, 12], [0.5, 0.5, 0.5]).unwrap();
        assert_eq!((grid.dims, grid.origin[0]), ([17, 21, 12], 0.13 - 1.0));
        let clip = Clip::from_rectangle([0, 0], [0, 0], 40, 30);
        for interpolation in [Interpolation::NearestNeighbor, Interpolation::Linear] {
            let mut live = LiveVolume::on_grid(grid, interpolation);
            assert!(live.snapshot().is_none(), "no frame yet");
            for f in &frames {
                live.add(f).unwrap();
            }
            let (g, v) = live.snapshot().unwrap();
            let offline = compound_volume(&grid, &frames, &clip, interpolation, Compounding::Mean, Positions::Double, 1);
            let (max, _) = differences(&live, &v, &offline);
            assert!(g == grid && max <= (interpolation == Interpolation::Linear) as u8, "{interpolation:?}: {max} grey levels off");
            assert!(v.iter().filter(|&&x| x > 0).count() > 500 && live.bytes() >= grid.voxels() * 2);
        }
        assert!(plus_output_grid([0.0; 3], [0, 9, 5, 1, 0, 9], [0.5; 3]).unwrap_err().contains("OutputExtent"));
        assert!(plus_output_grid([0.0; 3], [i64::MIN, i64::MAX, 0, 1, 0, 1], [0.5; 3]).unwrap_err().contains("more voxels"));
    }

    #[test]
    fn a_frame_that_cannot_be_placed_is_refused_whole_and_counted() {
        let pixels = vec![90u8; 8 * 8];
        let mut live = LiveVolume::new(0.5, Interpolation::Linear);
        let mut m = Matrix4::identity();
        live.add(&Frame { pixels: &pixels, width: 8, height: 8, t_reference_pixel: m }).unwrap();
        m[(0, 3)] = f64::NAN;
        assert_eq!(live.add(&Frame { pixels: &pixels, width: 8, height: 8, t_reference_pixel: m }), Err(NotCompounded::NotFinite));
        // 3 m from the first frame at 0.5 mm voxels: 6000 voxels, past the reach.
        m[(0, 3)] = 3000.0;
        let far = live.add(&Frame { pixels: &pixels, width: 8, height: 8, t_reference_pixel: m });
        assert!(matches!(far, Err(NotCompounded::BeyondReach { voxels }) if voxels > REACH), "{far:?}");
        assert_eq!((live.frames, live.refused), (1, 2));
        let (grid, _) = live.snapshot().unwrap();
        assert_eq!(grid.dims, [16, 16, 16], "nothing of the refused frames was pasted");
    }

    #[test]
    fn slices_and_coverage_are_the_snapshot_s_voxels() {
        let pixels: Vec<u8> = (0..40 * 30).map(|i| (i * 7 % 250 + 1) as u8).collect();
        let frames: Vec<Frame> = (0..10)
            .map(|k| {
                let r = nalgebra::Rotation3::from_euler_angles(0.3, 0.1 * k as f64, 0.2).to_homogeneous();
                let mut m = r * Matrix4::new_nonuniform_scaling(&nalgebra::Vector3::new(0.3, 0.3, 1.0));
                (m[(0, 3)], m[(1, 3)], m[(2, 3)]) = (-5.0 + 0.4 * k as f64, -3.0, 2.0 + 0.25 * k as f64);
                Frame { pixels: &pixels, width: 40, height: 30, t_reference_pixel: m }
            })
            .collect();
        let fixed = plus_output_grid([0.13, -0.2, 0.7], [-20, 14, -10, 20, -4, 12], [0.5, 0.5, 0.5]).unwrap();
        for mut live in [LiveVolume::new(0.5, Interpolation::Linear), LiveVolume::on_grid(fixed, Interpolation::NearestNeighbor)] {
            assert!(live.slice(Plane::Xy, [0.0; 3]).is_none());
            for f in &frames {
                live.add(f).unwrap();
            }
            let (g, v) = live.snapshot().unwrap();
            let voxel = |p: [f64; 3]| {
                let i: [usize; 3] = std::array::from_fn(|a| ((p[a] - g.origin[a]) / g.spacing[a]).round() as usize);
                v[(i[2] * g.dims[1] + i[1]) * g.dims[0] + i[0]]
            };
            let point = [-2.0, 1.0, 4.0];
            for plane in Plane::ALL {
                let s = live.slice(plane, point).unwrap();
                assert_eq!(s.width * s.height, s.values.len());
                let mut seen = 0;
                for r in 0..s.height {
                    for c in 0..s.width {
                        let p: [f64; 3] = std::array::from_fn(|a| s.origin[a] + c as f64 * s.u[a] + r as f64 * s.v[a]);
                        assert_eq!(s.values[r * s.width + c], voxel(p), "{plane:?} ({c}, {r})");
                        seen += (s.values[r * s.width + c] > 0) as usize;
                    }
                }
                assert!(seen > 20, "{plane:?} cuts the frames: {seen} voxels");
            }
            // Coverage: every voxel of the snapshot's box reached or not, as the snapshot has it.
            let hi: [f64; 3] = std::array::from_fn(|a| g.origin[a] + (g.dims[a] - 1) as f64 * g.spacing[a]);
            let all = live.coverage(Some((hi, g.origin)));
            let reached = v.iter().filter(|&&x| x > 0).count();
            assert_eq!((all.reached, all.roi), (reached, Some((reached, g.voxels()))));
            let Some((part, of)) = live.coverage(Some(([-2.0, -2.0, 2.0], [0.0, 0.0, 4.0]))).roi else { panic!("a box was given") };
            // 5 lattice points a side on the spacing's own lattice, 4 on the fixed grid's (off it by 0.13 mm).
            assert!((of == 5 * 5 * 5 || of == 4 * 4 * 4) && part > 0 && part <= of, "{part} of {of}");
        }
    }

    /// A sweep of `n` 128x96 frames (0.1 mm pixels, tilted, stepping 0.05 mm) through 0.3 mm
    /// voxels: about 10 pixels of each frame in a voxel's reach, and a voxel in the reach of
    /// about a dozen frames, as a slow freehand scan gives.
    fn sweep(pixels: &[u8], n: usize) -> Vec<Frame<'_>> {
        (0..n)
            .map(|k| {
                let r = nalgebra::Rotation3::from_euler_angles(1.2, 0.1 + 0.002 * k as f64, 0.3).to_homogeneous();
                let mut m = r * Matrix4::new_nonuniform_scaling(&nalgebra::Vector3::new(0.1, 0.1, 1.0));
                (m[(0, 3)], m[(1, 3)], m[(2, 3)]) = (-3.0 + 0.01 * k as f64, -2.0, 1.0 + 0.05 * k as f64);
                Frame { pixels, width: 128, height: 96, t_reference_pixel: m }
            })
            .collect()
    }

    /// The largest difference between a live volume's snapshot `v` and the offline volume on
    /// its grid, and the share of the voxels reached that are the same; the same voxels
    /// reached in both (or a panic).
    fn differences(live: &LiveVolume, v: &[u8], offline: &crate::compound::Volume) -> (u8, f64) {
        assert_eq!(live.coverage(None).reached, offline.hit.count(), "other voxels reached");
        let reached = (0..v.len()).filter(|&i| offline.hit.get(i));
        let max = v.iter().zip(&offline.values).map(|(a, b)| a.abs_diff(*b)).max().unwrap_or(0);
        let same = reached.clone().filter(|&i| v[i] == offline.values[i]).count() as f64 / reached.count().max(1) as f64;
        (max, same)
    }

    #[test]
    fn live_trilinear_is_the_offline_row_sums_within_a_grey_level() {
        use crate::compound::compound_volume;
        // Speckle-like values: a hash of the pixel.
        let pixels: Vec<u8> = (0..128 * 96u32).map(|i| (i.wrapping_mul(2654435761) >> 24) as u8).collect();
        let frames = sweep(&pixels, 120);
        let mut live = LiveVolume::new(0.3, Interpolation::Linear);
        for f in &frames {
            live.add(f).unwrap();
        }
        let (grid, v) = live.snapshot().unwrap();
        let clip = Clip::from_rectangle([0, 0], [0, 0], 128, 96);
        let offline = compound_volume(&grid, &frames, &clip, Interpolation::Linear, Compounding::Mean, Positions::Double, 2);
        let (max, same) = differences(&live, &v, &offline);
        println!(
            "live trilinear against offline, {} voxels reached: max |difference| {max} grey level, {:.3} % the same",
            offline.hit.count(),
            100.0 * same
        );
        assert!(offline.hit.count() > 10_000, "{} voxels", offline.hit.count());
        assert!(max <= 1 && same > 0.98, "max {max}, {same} the same");
    }

    #[test]
    fn a_live_voxel_takes_the_offline_engine_s_accumulator_bytes() {
        use crate::compound::{accumulator_bytes, compound_volume};
        let pixels: Vec<u8> = (0..128 * 96u32).map(|i| (i.wrapping_mul(2654435761) >> 24) as u8).collect();
        let frames = sweep(&pixels, 60);
        let clip = Clip::from_rectangle([0, 0], [0, 0], 128, 96);
        for interpolation in [Interpolation::NearestNeighbor, Interpolation::Linear] {
            let mut live = LiveVolume::new(0.3, interpolation);
            for f in &frames {
                live.add(f).unwrap();
            }
            let (grid, _) = live.snapshot().unwrap();
            // Nearest neighbour: the offline accumulator itself; trilinear: PLUS's 16-bit one.
            let positions = if interpolation == Interpolation::Linear { Positions::Fixed14 } else { Positions::Double };
            let offline = accumulator_bytes(interpolation, Compounding::Mean, positions);
            let volume = compound_volume(&grid, &frames, &clip, interpolation, Compounding::Mean, Positions::Double, 1);
            // The offline volume keeps a byte and a bit a voxel once pasted.
            let kept = (std::mem::size_of_val(&volume.values[..]) + grid.voxels().div_ceil(64) * 8) as f64 / grid.voxels() as f64;
            println!(
                "{interpolation:?}: live {} bytes a voxel ({} voxels held, {:.2} MiB); offline while pasted {} bytes a voxel \
                 in our arithmetic, {offline} in PLUS's; {kept:.3} once compounded",
                live.bytes_per_voxel(),
                live.voxels_held(),
                live.bytes() as f64 / 1048576.0,
                accumulator_bytes(interpolation, Compounding::Mean, Positions::Double),
            );
            assert_eq!(live.bytes_per_voxel(), offline, "{interpolation:?}");
            assert_eq!(live.bytes(), live.voxels_held() * offline);
            assert!(live.voxels_held() > 0 && live.voxels_held() <= grid.voxels());
        }
    }
}
