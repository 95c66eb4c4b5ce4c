//! Our full-frame tag search, for a frame with no prediction (the first frame, or tracking lost).
//!
//! The method is AprilTag 3's (Wang and Olson, IROS 2016); the code is ours. The image is
//! decimated, thresholded against the local contrast (min and max over 4x4 tiles and their
//! neighbours, so a shadow across the board does not matter), split into black and white
//! connected components, and the boundary between every black and white component pair becomes
//! one cluster of edge points. A cluster that is a tag's outer border is fitted with four
//! straight segments (corners where a line fit over a sliding window fails most), and the
//! tag36h11 code is read through the quad in all four rotations. The quad's corners, good to
//! the decimated pixel, are then moved onto the full-resolution edges ([`refine_edges`]); the
//! tracking detector ([`super::tracking::TrackingDetector`]) refines and verifies them its own
//! way instead. Corners follow the crate's convention (pixel centres at integers, top-left,
//! top-right, bottom-right, bottom-left of the tag).

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use nalgebra::{Matrix3, Vector2, Vector3};
use sonotrack_shared::image::GrayView;

use super::tracking::{bilinear, square_homography, tag36h11_codes};
use super::{DetectError, TagDetection, TagDetector};

/// Tuning of the quad search.
#[derive(Clone, Copy, Debug)]
pub struct QuadOptions {
    /// Search an image this many times smaller (1 or more); 2 keeps every tag of a 640x480
    /// frame with cells of 3 px or more.
    pub decimate: u32,
    /// A tile neighbourhood with less contrast than this (grey levels) is not thresholded.
    pub min_contrast: u8,
    /// Smallest tag side searched, in full-resolution pixels.
    pub min_side_px: f64,
    /// Largest mean squared distance of a side's points from its line, decimated px².
    pub max_line_mse: f64,
    /// Data bits that may read wrong.
    pub max_bit_errors: u32,
    /// Move the sides onto the full-resolution edges before reading the code (off where the
    /// caller refines them its own way).
    pub refine_edges: bool,
}

impl Default for QuadOptions {
    fn default() -> Self {
        QuadOptions { decimate: 2, min_contrast: 10, min_side_px: 12.0, max_line_mse: 1.0, max_bit_errors: 2, refine_edges: true }
    }
}

/// Components smaller than this (decimated pixels) are noise, not tag borders.
const MIN_COMPONENT_PX: u32 = 16;
const UNKNOWN: u8 = 127;
/// Consecutive sides of a quad must differ in direction by more than 10 degrees.
const COS_CRITICAL: f64 = 0.984_807_753;

/// Full-frame tag36h11 detector.
pub struct QuadDetector {
    pub options: QuadOptions,
    codes: Vec<u64>,
    // Buffers kept between frames.
    small: Vec<u8>,
    binary: Vec<u8>,
    runs: Vec<Run>,
    label: Vec<u32>,
    parent: Vec<u32>,
    size: Vec<u32>,
    index: HashMap<u64, usize, BuildHasherDefault<KeyHasher>>,
    clusters: Vec<Vec<EdgePoint>>,
}

/// Pixels `x0..x1` of one row, all of one colour.
#[derive(Clone, Copy, Debug)]
struct Run {
    x0: u32,
    x1: u32,
    value: u8,
}

/// One boundary point in decimated pixels (edges fall half-way between pixel centres), with the
/// direction from dark to bright.
#[derive(Clone, Copy, Debug)]
struct EdgePoint {
    x: f64,
    y: f64,
    gx: f64,
    gy: f64,
    /// Around the cluster's centre, for sorting.
    angle: f64,
}

/// Hashes a component pair's key with one multiply: the keys are already distinct integers, and
/// the default SipHash would take most of the clustering time.
#[derive(Default)]
struct KeyHasher(u64);

impl Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 = (self.0 ^ *b as u64).wrapping_mul(0x100_0000_01b3);
        }
    }
    fn write_u64(&mut self, v: u64) {
        self.0 = (v ^ (v >> 29)).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    }
}

fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        let up = parent[parent[x as usize] as usize];
        parent[x as usize] = up;
        x = up;
    }
    x
}

fn union(parent: &mut [u32], size: &mut [u32], a: u32, b: u32) {
    let (mut ra, mut rb) = (find(parent, a), find(parent, b));
    if ra == rb {
        return;
    }
    if size[ra as usize] < size[rb as usize] {
        std::mem::swap(&mut ra, &mut rb);
    }
    parent[rb as usize] = ra;
    size[ra as usize] += size[rb as usize];
}

/// A monotonic stand-in for the angle of `(dx, dy)`, in [0, 4).
fn pseudo_angle(dx: f64, dy: f64) -> f64 {
    let p = dy / (dx.abs() + dy.abs() + 1e-12);
    if dx < 0.0 {
        2.0 - p
    } else if dy < 0.0 {
        4.0 + p
    } else {
        p
    }
}

/// Prefix sums of a cluster's points (relative to its centre) for line fits over any circular
/// range in constant time.
struct Moments {
    sums: Vec<[f64; 6]>,
}

/// A fitted line: centroid, unit direction, mean squared distance of the points from it.
#[derive(Clone, Copy, Debug)]
struct LineFit {
    point: Vector2<f64>,
    dir: Vector2<f64>,
    mse: f64,
}

impl Moments {
    fn new(points: &[EdgePoint], cx: f64, cy: f64) -> Moments {
        let mut sums = Vec::with_capacity(points.len() + 1);
        let mut acc = [0.0; 6];
        sums.push(acc);
        for p in points {
            let (x, y) = (p.x - cx, p.y - cy);
            acc[0] += 1.0;
            acc[1] += x;
            acc[2] += y;
            acc[3] += x * x;
            acc[4] += x * y;
            acc[5] += y * y;
            sums.push(acc);
        }
        Moments { sums }
    }

    fn len(&self) -> usize {
        self.sums.len() - 1
    }

    /// The line through points `i0..=i1`, wrapping round the end.
    fn fit(&self, i0: usize, i1: usize) -> LineFit {
        let n = self.len();
        let range = |a: usize, b: usize| -> [f64; 6] { std::array::from_fn(|k| self.sums[b][k] - self.sums[a][k]) };
        let m = if i1 >= i0 {
            range(i0, i1 + 1)
        } else {
            let (a, b) = (range(i0, n), range(0, i1 + 1));
            std::array::from_fn(|k| a[k] + b[k])
        };
        let w = m[0].max(1.0);
        let (ex, ey) = (m[1] / w, m[2] / w);
        let (cxx, cxy, cyy) = (m[3] / w - ex * ex, m[4] / w - ex * ey, m[5] / w - ey * ey);
        let half_diff = 0.5 * (cxx - cyy);
        let root = (half_diff * half_diff + cxy * cxy).sqrt();
        let (major, minor) = (0.5 * (cxx + cyy) + root, 0.5 * (cxx + cyy) - root);
        let a = Vector2::new(cxy, major - cxx);
        let b = Vector2::new(major - cyy, cxy);
        let dir = if a.norm_squared() > b.norm_squared() { a } else { b };
        let dir = if dir.norm_squared() > 0.0 { dir.normalize() } else { Vector2::new(1.0, 0.0) };
        LineFit { point: Vector2::new(ex, ey), dir, mse: minor.max(0.0) }
    }
}

fn intersect(a: &LineFit, b: &LineFit) -> Option<Vector2<f64>> {
    let cross = a.dir.x * b.dir.y - a.dir.y * b.dir.x;
    if cross.abs() < 1e-9 {
        return None;
    }
    let d = b.point - a.point;
    Some(a.point + a.dir * ((d.x * b.dir.y - d.y * b.dir.x) / cross))
}

/// The 6x6 data bits turned a quarter: what the tag reads when the corners are listed starting
/// one later.
fn rotate_bits(bits: u64) -> u64 {
    let mut out = 0;
    for r in 0..6 {
        for c in 0..6 {
            if bits >> (c * 6 + (5 - r)) & 1 == 1 {
                out |= 1 << (r * 6 + c);
            }
        }
    }
    out
}

impl QuadDetector {
    /// Reads all 587 tag36h11 codes.
    pub fn tag36h11() -> Result<Self, DetectError> {
        Ok(QuadDetector {
            options: QuadOptions::default(),
            codes: tag36h11_codes(sonotrack_shared::board::TagFamily::Tag36h11.code_count())?,
            small: Vec::new(),
            binary: Vec::new(),
            runs: Vec::new(),
            label: Vec::new(),
            parent: Vec::new(),
            size: Vec::new(),
            index: HashMap::default(),
            clusters: Vec::new(),
        })
    }

    /// The search for a single photo, where time matters less than the smallest tag: full
    /// resolution, and quads down to 8 px a side. The side limit applies to the quad fitted on
    /// the thresholded boundary, before its edges are refined, which is a pixel or two smaller
    /// than the tag: at the default 12 px, real photos lose slanted tags of 10-12 px sides that
    /// AprilTag 3 reads.
    pub fn full_resolution() -> Result<Self, DetectError> {
        let mut d = Self::tag36h11()?;
        d.options.decimate = 1;
        d.options.min_side_px = 8.0;
        Ok(d)
    }

    /// Averages `f`x`f` blocks into `self.small`; returns its size.
    fn decimate(&mut self, img: &GrayView) -> (usize, usize) {
        let f = self.options.decimate.max(1) as usize;
        let (w, h) = (img.width as usize / f, img.height as usize / f);
        self.small.clear();
        self.small.reserve(w * h);
        if f == 1 {
            for y in 0..h {
                self.small.extend_from_slice(&img.row(y as u32)[..w]);
            }
            return (w, h);
        }
        if f == 2 {
            for y in 0..h {
                let (r0, r1) = (&img.row(2 * y as u32)[..2 * w], &img.row(2 * y as u32 + 1)[..2 * w]);
                self.small.extend(
                    r0.chunks_exact(2)
                        .zip(r1.chunks_exact(2))
                        .map(|(a, b)| ((a[0] as u16 + a[1] as u16 + b[0] as u16 + b[1] as u16 + 2) >> 2) as u8),
                );
            }
            return (w, h);
        }
        let norm = (f * f) as u32;
        let mut acc = vec![0u32; w];
        for y in 0..h {
            acc.iter_mut().for_each(|a| *a = 0);
            for k in 0..f {
                let row = img.row((y * f + k) as u32);
                for (a, block) in acc.iter_mut().zip(row.chunks_exact(f)) {
                    *a += block.iter().map(|&v| v as u32).sum::<u32>();
                }
            }
            self.small.extend(acc.iter().map(|&a| ((a + norm / 2) / norm) as u8));
        }
        (w, h)
    }

    /// Black (0), white (255) or too flat to say (127), against the min and max of the 3x3
    /// tiles of 4x4 pixels around each pixel.
    fn threshold(&mut self, w: usize, h: usize) {
        const TILE: usize = 4;
        let (tw, th) = (w.div_ceil(TILE), h.div_ceil(TILE));
        let mut lo = vec![255u8; tw * th];
        let mut hi = vec![0u8; tw * th];
        for y in 0..h {
            let row = &self.small[y * w..(y + 1) * w];
            let t = (y / TILE) * tw;
            for (k, chunk) in row.chunks(TILE).enumerate() {
                let (a, b) = chunk.iter().fold((255u8, 0u8), |(a, b), &v| (a.min(v), b.max(v)));
                lo[t + k] = lo[t + k].min(a);
                hi[t + k] = hi[t + k].max(b);
            }
        }
        let mut mid = vec![0u8; tw * th];
        let mut flat = vec![false; tw * th];
        for ty in 0..th {
            for tx in 0..tw {
                let (mut a, mut b) = (255u8, 0u8);
                for y in ty.saturating_sub(1)..(ty + 2).min(th) {
                    for x in tx.saturating_sub(1)..(tx + 2).min(tw) {
                        a = a.min(lo[y * tw + x]);
                        b = b.max(hi[y * tw + x]);
                    }
                }
                mid[ty * tw + tx] = a + (b - a) / 2;
                flat[ty * tw + tx] = b - a < self.options.min_contrast;
            }
        }
        self.binary.clear();
        self.binary.resize(w * h, UNKNOWN);
        for y in 0..h {
            let t = (y / TILE) * tw;
            let (src, dst) = (&self.small[y * w..(y + 1) * w], &mut self.binary[y * w..(y + 1) * w]);
            for (k, (s, d)) in src.chunks(TILE).zip(dst.chunks_mut(TILE)).enumerate() {
                if flat[t + k] {
                    continue;
                }
                let m = mid[t + k];
                for (v, o) in s.iter().zip(d.iter_mut()) {
                    *o = if *v > m { 255 } else { 0 };
                }
            }
        }
    }

    /// Labels every pixel with its connected component: runs of one colour along each row,
    /// joined to the touching runs of the row above, white by 8-connectivity and black by 4, so
    /// that a thin black border and the white around it cannot both leak through one diagonal.
    fn components(&mut self, w: usize, h: usize) {
        self.runs.clear();
        self.label.clear();
        self.label.resize(w * h, u32::MAX);
        let mut row_start = 0;
        for y in 0..h {
            let b = &self.binary[y * w..(y + 1) * w];
            let this_row = self.runs.len();
            let mut x = 0;
            while x < w {
                let v = b[x];
                let x0 = x;
                while x < w && b[x] == v {
                    x += 1;
                }
                if v != UNKNOWN {
                    let id = self.runs.len() as u32;
                    self.runs.push(Run { x0: x0 as u32, x1: x as u32, value: v });
                    self.label[y * w + x0..y * w + x].iter_mut().for_each(|l| *l = id);
                }
            }
            let n = self.runs.len();
            self.parent.extend(self.parent.len() as u32..n as u32);
            self.size.extend(self.runs[this_row..].iter().map(|r| r.x1 - r.x0));
            // Each run against the runs above that reach it (diagonally too, for white).
            let mut i = row_start;
            for j in this_row..n {
                let r = self.runs[j];
                while i < this_row && self.runs[i].x1 < r.x0 {
                    i += 1;
                }
                let reach = u32::from(r.value == 255);
                let mut k = i;
                while k < this_row && self.runs[k].x0 <= r.x1 {
                    let a = self.runs[k];
                    if a.value == r.value && a.x0 < r.x1 + reach && r.x0 < a.x1 + reach {
                        union(&mut self.parent, &mut self.size, k as u32, j as u32);
                    }
                    k += 1;
                }
            }
            row_start = this_row;
        }
    }

    /// The edge points between every pair of black and white components that touch (each pixel
    /// against its right and lower neighbours), grouped in `self.clusters` (the first `count`
    /// entries, reused between frames).
    fn clusters(&mut self, w: usize, h: usize) -> usize {
        let mut root = vec![0u32; self.runs.len()];
        for (i, r) in root.iter_mut().enumerate() {
            *r = find(&mut self.parent, i as u32);
        }
        self.index.clear();
        let mut count = 0;
        let mut last: (u64, usize) = (u64::MAX, 0);
        let (b, label, size) = (&self.binary, &self.label, &self.size);
        let comp = |i: usize| -> Option<u32> {
            let l = label[i];
            (l != u32::MAX).then(|| root[l as usize]).filter(|r| size[*r as usize] >= MIN_COMPONENT_PX)
        };
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                let v0 = b[i];
                if v0 == UNKNOWN {
                    continue;
                }
                let other = 255 - v0;
                let right = x + 1 < w && b[i + 1] == other;
                let below = y + 1 < h && b[i + w] == other;
                if !right && !below {
                    continue;
                }
                let Some(r0) = comp(i) else { continue };
                for (dx, dy) in [(1i64, 0i64), (0, 1)] {
                    let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                    if nx < 0 || nx >= w as i64 || ny >= h as i64 {
                        continue;
                    }
                    let j = ny as usize * w + nx as usize;
                    if b[j] != other {
                        continue;
                    }
                    let Some(r1) = comp(j) else { continue };
                    let key = (r0.min(r1) as u64) << 32 | r0.max(r1) as u64;
                    let k = if key == last.0 {
                        last.1
                    } else {
                        let k = *self.index.entry(key).or_insert(count);
                        if k == count {
                            if self.clusters.len() == count {
                                self.clusters.push(Vec::new());
                            }
                            self.clusters[count].clear();
                            count += 1;
                        }
                        last = (key, k);
                        k
                    };
                    let s = if v0 == 0 { 1.0 } else { -1.0 };
                    self.clusters[k].push(EdgePoint {
                        x: x as f64 + 0.5 * dx as f64,
                        y: y as f64 + 0.5 * dy as f64,
                        gx: s * dx as f64,
                        gy: s * dy as f64,
                        angle: 0.0,
                    });
                }
            }
        }
        count
    }

    /// Four corners (decimated pixels, clockwise on screen) if the cluster is the outer border
    /// of a dark square.
    fn fit_quad(&self, points: &mut [EdgePoint], w: usize, h: usize) -> Option<[Vector2<f64>; 4]> {
        let n = points.len();
        let min_side = self.options.min_side_px / self.options.decimate.max(1) as f64;
        if n < 24 || n > 8 * (w + h) {
            return None;
        }
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for p in points.iter() {
            x0 = x0.min(p.x);
            x1 = x1.max(p.x);
            y0 = y0.min(p.y);
            y1 = y1.max(p.y);
        }
        if x1 - x0 < min_side * 0.7 || y1 - y0 < min_side * 0.7 {
            return None;
        }
        // Off the exact middle, so that no point sits on the centre's axis.
        let (cx, cy) = (0.5 * (x0 + x1) + 0.05118, 0.5 * (y0 + y1) - 0.02843);
        // Dark inside, bright outside: the gradient points away from the centre.
        let outward: f64 = points.iter().map(|p| (p.x - cx) * p.gx + (p.y - cy) * p.gy).sum();
        if outward <= 0.0 {
            return None;
        }
        for p in points.iter_mut() {
            p.angle = pseudo_angle(p.x - cx, p.y - cy);
        }
        points.sort_unstable_by(|a, b| a.angle.total_cmp(&b.angle));
        let moments = Moments::new(points, cx, cy);
        // Where a short line fails most is where the border turns.
        let k = (n / 12).min(20);
        if k < 2 {
            return None;
        }
        let raw: Vec<f64> = (0..n).map(|i| moments.fit((i + n - k) % n, (i + k) % n).mse).collect();
        const KERNEL: [f64; 7] = [0.011, 0.135, 0.607, 1.0, 0.607, 0.135, 0.011];
        let err: Vec<f64> = (0..n).map(|i| (0..7).map(|j| KERNEL[j] * raw[(i + n + j - 3) % n]).sum()).collect();
        let mut maxima: Vec<usize> = (0..n).filter(|&i| err[i] > err[(i + n - 1) % n] && err[i] >= err[(i + 1) % n]).collect();
        if maxima.len() < 4 {
            return None;
        }
        maxima.sort_by(|a, b| err[*b].total_cmp(&err[*a]));
        maxima.truncate(10);
        maxima.sort_unstable();
        let m = maxima.len();
        let mut fits = vec![None; m * m];
        for a in 0..m {
            for b in 0..m {
                if a != b {
                    fits[a * m + b] = Some(moments.fit(maxima[a], maxima[b]));
                }
            }
        }
        let fit = |a: usize, b: usize| fits[a * m + b].unwrap();
        let mut best: Option<(f64, [usize; 4])> = None;
        for a in 0..m {
            for b in a + 1..m {
                let ab = fit(a, b);
                if ab.mse > self.options.max_line_mse {
                    continue;
                }
                for c in b + 1..m {
                    let bc = fit(b, c);
                    if bc.mse > self.options.max_line_mse || ab.dir.dot(&bc.dir).abs() > COS_CRITICAL {
                        continue;
                    }
                    for d in c + 1..m {
                        let (cd, da) = (fit(c, d), fit(d, a));
                        if cd.mse > self.options.max_line_mse || da.mse > self.options.max_line_mse {
                            continue;
                        }
                        if bc.dir.dot(&cd.dir).abs() > COS_CRITICAL
                            || cd.dir.dot(&da.dir).abs() > COS_CRITICAL
                            || da.dir.dot(&ab.dir).abs() > COS_CRITICAL
                        {
                            continue;
                        }
                        let total = ab.mse + bc.mse + cd.mse + da.mse;
                        if best.is_none_or(|(e, _)| total < e) {
                            best = Some((total, [a, b, c, d]));
                        }
                    }
                }
            }
        }
        let (_, [a, b, c, d]) = best?;
        let lines = [fit(a, b), fit(b, c), fit(c, d), fit(d, a)];
        let mut corners = [Vector2::zeros(); 4];
        for i in 0..4 {
            let p = intersect(&lines[(i + 3) % 4], &lines[i])?;
            corners[i] = Vector2::new(p.x + cx, p.y + cy);
        }
        // Convex, wound clockwise on screen (y down), sides long enough.
        for i in 0..4 {
            let (p, q, r) = (corners[i], corners[(i + 1) % 4], corners[(i + 2) % 4]);
            let cross = (q - p).x * (r - q).y - (q - p).y * (r - q).x;
            if cross <= 0.0 || (q - p).norm() < min_side {
                return None;
            }
        }
        Some(corners)
    }

    /// The id, rotation and margin of the code read through `corners` (full-resolution pixels,
    /// clockwise on screen).
    fn decode(&self, img: &GrayView, corners: &[Vector2<f64>; 4]) -> Option<(u32, usize, f64)> {
        let hm: Matrix3<f64> = square_homography(corners)?;
        let cells = 8.0;
        let sample = |u: f64, v: f64| {
            let p = hm * Vector3::new(u / cells, v / cells, 1.0);
            bilinear(img, p.x / p.z, p.y / p.z)
        };
        // Black and white levels as planes over the tag, from the black border ring and the
        // white ring outside it: a tag across a shadow reads the same.
        let mut black = Vec::with_capacity(28);
        let mut white = Vec::with_capacity(36);
        for k in 0..8 {
            let s = k as f64 + 0.5;
            for (u, v) in [(s, 0.5), (s, 7.5), (0.5, s), (7.5, s)] {
                black.extend(sample(u, v).map(|x| (u, v, x)));
            }
            for (u, v) in [(s, -0.5), (s, 8.5), (-0.5, s), (8.5, s)] {
                white.extend(sample(u, v).map(|x| (u, v, x)));
            }
        }
        let plane = |pts: &[(f64, f64, f64)]| -> Option<Vector3<f64>> {
            let (mut a, mut r) = (Matrix3::zeros(), Vector3::zeros());
            for &(u, v, x) in pts {
                let row = Vector3::new(1.0, u, v);
                a += row * row.transpose();
                r += row * x;
            }
            a.try_inverse().map(|i| i * r)
        };
        if white.len() < 16 {
            return None;
        }
        let (pb, pw) = (plane(&black)?, plane(&white)?);
        let mut bits = 0u64;
        let mut margins = [0.0f64; 36];
        for r in 0..6 {
            for c in 0..6 {
                let (u, v) = (c as f64 + 1.5, r as f64 + 1.5);
                let x = sample(u, v)?;
                let lvl = |p: &Vector3<f64>| p.x + p.y * u + p.z * v;
                let (b, w) = (lvl(&pb), lvl(&pw));
                if w - b < self.options.min_contrast as f64 {
                    return None;
                }
                let t = 0.5 * (b + w);
                if x < t {
                    bits |= 1 << (r * 6 + c);
                }
                margins[r * 6 + c] = ((x - t) / (0.5 * (w - b))).abs();
            }
        }
        let mut best: Option<(u32, usize, u32)> = None;
        let mut turned = bits;
        for rot in 0..4 {
            for (id, code) in self.codes.iter().enumerate() {
                let errors = (turned ^ code).count_ones();
                if errors <= self.options.max_bit_errors && best.is_none_or(|b| errors < b.2) {
                    best = Some((id as u32, rot, errors));
                }
            }
            turned = rotate_bits(turned);
        }
        let (id, rot, _) = best?;
        let margin = margins.iter().fold(f64::MAX, |a, &b| a.min(b)).min(1.0);
        Some((id, rot, 100.0 * margin))
    }
}

/// Moves each side of a quad (full-resolution pixels, clockwise on screen) onto the image's
/// dark-to-bright step: along the outward normal at points spread over the side, the centroid of
/// the squared intensity gradient within `reach` pixels, then a weighted line fit through them
/// and the lines' intersections. Works down to sides a few pixels long, where the tracking
/// detector's stricter refinement gives up.
pub fn refine_edges(img: &GrayView, corners: &[Vector2<f64>; 4], reach: f64) -> Option<[Vector2<f64>; 4]> {
    let corners = &{
        // Clockwise on screen is what the normals assume; tag order can be either.
        let c = corners;
        let cross = (c[1] - c[0]).x * (c[2] - c[1]).y - (c[1] - c[0]).y * (c[2] - c[1]).x;
        if cross >= 0.0 {
            *c
        } else {
            return refine_edges(img, &[c[3], c[2], c[1], c[0]], reach).map(|r| [r[3], r[2], r[1], r[0]]);
        }
    };
    let mut lines = [LineFit { point: Vector2::zeros(), dir: Vector2::zeros(), mse: 0.0 }; 4];
    let mut profile = Vec::new();
    for (i, line) in lines.iter_mut().enumerate() {
        let (a, b) = (corners[i], corners[(i + 1) % 4]);
        let along = b - a;
        let len = along.norm();
        let dir = along / len;
        // Clockwise on screen with y down: the outside is to the left of the direction of travel.
        let normal = Vector2::new(dir.y, -dir.x);
        let samples = ((len / 4.0) as usize).clamp(8, 32);
        let (mut sw, mut sp) = (0.0, Vector2::zeros());
        let mut pts = Vec::with_capacity(samples);
        for k in 0..samples {
            let p = a + along * ((k as f64 + 0.5) / samples as f64);
            // The profile across the side in quarter pixels (half pixels for a wide search);
            // the gradient spans two pixels.
            let q = if reach > 2.5 { 0.5 } else { 0.25 };
            let (steps, span) = ((reach / q).round() as usize, (1.0 / q) as usize);
            profile.clear();
            profile.extend((0..2 * steps + 2 * span + 1).map(|k| {
                let n = (k as f64 - (steps + span) as f64) * q;
                bilinear(img, p.x + normal.x * n, p.y + normal.y * n)
            }));
            let (mut w, mut wn) = (0.0, 0.0);
            for k in 0..=2 * steps {
                if let (Some(o), Some(i)) = (profile[k + 2 * span], profile[k]) {
                    if o > i {
                        let g = (o - i) * (o - i);
                        w += g;
                        wn += g * (k as f64 - steps as f64) * q;
                    }
                }
            }
            if w > 0.0 {
                let q = p + normal * (wn / w);
                pts.push((q, w));
                sw += w;
                sp += q * w;
            }
        }
        if pts.len() < 4 {
            return None;
        }
        let m = sp / sw;
        let (mut cxx, mut cxy, mut cyy) = (0.0, 0.0, 0.0);
        for (q, w) in &pts {
            let d = q - m;
            cxx += w * d.x * d.x;
            cxy += w * d.x * d.y;
            cyy += w * d.y * d.y;
        }
        let angle = 0.5 * (2.0 * cxy).atan2(cxx - cyy);
        *line = LineFit { point: m, dir: Vector2::new(angle.cos(), angle.sin()), mse: 0.0 };
    }
    let mut out = [Vector2::zeros(); 4];
    for i in 0..4 {
        out[i] = intersect(&lines[(i + 3) % 4], &lines[i])?;
        if (out[i] - corners[i]).norm() > 2.0 * reach {
            return None;
        }
    }
    Some(out)
}

impl TagDetector for QuadDetector {
    fn name(&self) -> &'static str {
        "ours"
    }

    fn detect(&mut self, image: &GrayView) -> Result<Vec<TagDetection>, DetectError> {
        let (w, h) = self.decimate(image);
        if w < 8 || h < 8 {
            return Ok(Vec::new());
        }
        self.threshold(w, h);
        self.parent.clear();
        self.size.clear();
        self.components(w, h);
        let count = self.clusters(w, h);
        let f = self.options.decimate.max(1) as f64;
        let mut found: Vec<TagDetection> = Vec::new();
        let mut clusters = std::mem::take(&mut self.clusters);
        for points in clusters[..count].iter_mut() {
            let Some(quad) = self.fit_quad(points, w, h) else { continue };
            // A decimated pixel's centre is the middle of the block it averages.
            let coarse = quad.map(|p| p * f + Vector2::repeat(0.5 * (f - 1.0)));
            let full = if self.options.refine_edges { refine_edges(image, &coarse, f + 1.0).unwrap_or(coarse) } else { coarse };
            let Some((id, rot, margin)) = self.decode(image, &full).or_else(|| self.decode(image, &coarse)) else { continue };
            // Listed from the tag's own top-left.
            let corners: [[f64; 2]; 4] = std::array::from_fn(|k| {
                let p = full[(k + rot) % 4];
                [p.x, p.y]
            });
            let centre = |c: &[[f64; 2]; 4]| c.iter().fold([0.0, 0.0], |a, p| [a[0] + p[0] / 4.0, a[1] + p[1] / 4.0]);
            let side = (full[0] - full[2]).norm() * 0.5;
            let c = centre(&corners);
            let det = TagDetection { id, corners, decision_margin: Some(margin) };
            match found.iter_mut().find(|o| {
                let oc = centre(&o.corners);
                o.id == id && (oc[0] - c[0]).hypot(oc[1] - c[1]) < side
            }) {
                Some(o) if o.decision_margin < det.decision_margin => *o = det,
                Some(_) => {}
                None => found.push(det),
            }
        }
        self.clusters = clusters;
        Ok(found)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_quarter_turn_four_times_is_the_same_code() {
        let codes = tag36h11_codes(3).unwrap();
        for c in codes {
            assert_ne!(rotate_bits(c), c);
            assert_eq!(rotate_bits(rotate_bits(rotate_bits(rotate_bits(c)))), c);
        }
    }

    /// Frames with nothing to find, of any size: no tag, no panic.
    #[test]
    fn empty_flat_noisy_and_tiny_frames_give_nothing() {
        let mut det = QuadDetector::tag36h11().unwrap();
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut noise = |n: usize| -> Vec<u8> {
            (0..n)
                .map(|_| {
                    state ^= state << 13;
                    state ^= state >> 7;
                    state ^= state << 17;
                    (state >> 56) as u8
                })
                .collect()
        };
        for (w, h, pixels) in [
            (640, 480, vec![0u8; 640 * 480]),
            (640, 480, vec![255u8; 640 * 480]),
            (641, 479, noise(641 * 479)),
            (3, 3, vec![0u8; 9]),
            (17, 1, vec![128u8; 17]),
        ] {
            for decimate in [1, 2, 3] {
                det.options.decimate = decimate;
                let found = det.detect(&GrayView::packed(w, h, &pixels).unwrap()).unwrap();
                assert!(found.is_empty(), "{w}x{h} at decimate {decimate}: {found:?}");
            }
        }
    }

    #[test]
    fn pseudo_angle_increases_with_the_angle() {
        let angles: Vec<f64> = (0..64).map(|k| k as f64 * std::f64::consts::TAU / 64.0).collect();
        let p: Vec<f64> = angles.iter().map(|a| pseudo_angle(a.cos(), a.sin())).collect();
        assert!(p.windows(2).all(|w| w[1] > w[0]), "{p:?}");
    }

    /// Tags drawn by OpenCV, turned by each quarter and shown at an angle: found with the right
    /// id and the top-left corner where it was drawn.
    #[test]
    fn finds_drawn_tags_in_every_rotation() {
        let mut det = QuadDetector::tag36h11().unwrap();
        for (id, rot) in [(0, 0), (5, 1), (300, 2), (586, 3)] {
            let (pixels, corners) = crate::detect::drawn_tag(id, rot);
            let found = det.detect(&GrayView::packed(480, 480, &pixels).unwrap()).unwrap();
            assert_eq!(found.len(), 1, "tag {id} turned {rot}: {found:?}");
            assert_eq!(found[0].id, id);
            for (c, e) in found[0].corners.iter().zip(&corners) {
                assert!((c[0] - e[0]).hypot(c[1] - e[1]) < 0.5, "tag {id} turned {rot}: {c:?} vs {e:?}");
            }
        }
    }
}
