//! A volume that grows as frames arrive: the live compounding of `sonotrack-host live`. The grid
//! is a fixed lattice (voxel centres at integer multiples of the spacing in the reference frame)
//! stored as 16^3-voxel bricks made when a frame first reaches them, so no extent is needed in
//! advance and memory follows the region actually scanned. Pure: frames in, snapshots out.
//!
//! [`PoseMatcher`] pairs frames with the poses of the serial link, which come on another line.

use std::collections::{HashMap, VecDeque};
use std::time::{Duration, Instant};

use nalgebra::Isometry3;
use sonotrack_shared::wire::ImagePose;
use sonotrack_shared::Nanos;

use crate::compound::{Frame, Grid};
use crate::plus::Interpolation;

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

const BRICK: i64 = 16;
const BRICK_VOXELS: usize = (BRICK * BRICK * BRICK) as usize;

/// The growing volume: a weighted sum and weight per voxel (MEAN).
pub struct LiveVolume {
    pub spacing_mm: f64,
    pub interpolation: Interpolation,
    bricks: HashMap<[i64; 3], Box<[[f32; 2]]>>,
    pub frames: usize,
}

impl LiveVolume {
    pub fn new(spacing_mm: f64, interpolation: Interpolation) -> Self {
        LiveVolume { spacing_mm, interpolation, bricks: HashMap::new(), frames: 0 }
    }

    /// Bytes held (the bricks).
    pub fn bytes(&self) -> usize {
        self.bricks.len() * BRICK_VOXELS * 8
    }

    /// Compounds one frame (all its pixels).
    pub fn add(&mut self, f: &Frame) {
        let m = f.t_reference_pixel / self.spacing_mm;
        let dx = [m[(0, 0)], m[(1, 0)], m[(2, 0)]];
        let dy = [m[(0, 1)], m[(1, 1)], m[(2, 1)]];
        let o = [m[(0, 3)], m[(1, 3)], m[(2, 3)]];
        // The brick last written: consecutive pixels mostly stay in it.
        let mut cached: Option<([i64; 3], *mut [f32; 2])> = None;
        let bricks = &mut self.bricks;
        let mut voxel = |idx: [i64; 3]| -> &mut [f32; 2] {
            let key = idx.map(|i| i.div_euclid(BRICK));
            let local = idx.map(|i| i.rem_euclid(BRICK));
            let base = match cached {
                Some((k, p)) if k == key => p,
                _ => {
                    let b = bricks.entry(key).or_insert_with(|| vec![[0f32; 2]; BRICK_VOXELS].into_boxed_slice());
                    let p = b.as_mut_ptr();
                    cached = Some((key, p));
                    p
                }
            };
            let at = ((local[2] * BRICK + local[1]) * BRICK + local[0]) as usize;
            // SAFETY: `base` points at a live brick of BRICK_VOXELS voxels (bricks are boxed, so
            // they do not move when the map grows) and `at < BRICK_VOXELS`.
            unsafe { &mut *base.add(at) }
        };
        for y in 0..f.height {
            let s = [o[0] + y as f64 * dy[0], o[1] + y as f64 * dy[1], o[2] + y as f64 * dy[2]];
            let row = &f.pixels[y * f.width..(y + 1) * f.width];
            for (x, &v) in row.iter().enumerate() {
                let xf = x as f64;
                let p = [s[0] + xf * dx[0], s[1] + xf * dx[1], s[2] + xf * dx[2]];
                let v = v as f32;
                match self.interpolation {
                    Interpolation::NearestNeighbor => {
                        let c = voxel(p.map(|q| (q + 0.5).floor() as i64));
                        c[0] += v;
                        c[1] += 1.0;
                    }
                    Interpolation::Linear => {
                        let b = p.map(|q| q.floor());
                        let fr = [(p[0] - b[0]) as f32, (p[1] - b[1]) as f32, (p[2] - b[2]) as f32];
                        for k in 0..8 {
                            let off = [k & 1, (k >> 1) & 1, (k >> 2) & 1];
                            let w: f32 = (0..3).map(|a| if off[a] == 1 { fr[a] } else { 1.0 - fr[a] }).product();
                            if w > 0.0 {
                                let c = voxel([b[0] as i64 + off[0] as i64, b[1] as i64 + off[1] as i64, b[2] as i64 + off[2] as i64]);
                                c[0] += v * w;
                                c[1] += w;
                            }
                        }
                    }
                }
            }
        }
        self.frames += 1;
    }

    /// The volume so far on the smallest box of bricks holding it: 8-bit means, 0 where no pixel
    /// reached. `None` before the first frame.
    pub fn snapshot(&self) -> Option<(Grid, Vec<u8>)> {
        let lo = self.bricks.keys().fold([i64::MAX; 3], |a, k| std::array::from_fn(|i| a[i].min(k[i])));
        let hi = self.bricks.keys().fold([i64::MIN; 3], |a, k| std::array::from_fn(|i| a[i].max(k[i])));
        if self.bricks.is_empty() {
            return None;
        }
        let dims: [usize; 3] = std::array::from_fn(|i| ((hi[i] - lo[i] + 1) * BRICK) as usize);
        let mut out = vec![0u8; dims[0] * dims[1] * dims[2]];
        for (key, brick) in &self.bricks {
            let base: [usize; 3] = std::array::from_fn(|i| ((key[i] - lo[i]) * BRICK) as usize);
            for z in 0..BRICK as usize {
                for y in 0..BRICK as usize {
                    for x in 0..BRICK as usize {
                        let [s, w] = brick[(z * BRICK as usize + y) * BRICK as usize + x];
                        if w > 0.0 {
                            out[((base[2] + z) * dims[1] + base[1] + y) * dims[0] + base[0] + x] = (s / w).round().clamp(0.0, 255.0) as u8;
                        }
                    }
                }
            }
        }
        let origin = std::array::from_fn(|i| (lo[i] * BRICK) as f64 * self.spacing_mm);
        Some((Grid { origin, spacing: [self.spacing_mm; 3], dims }, out))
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
        live.add(&Frame { pixels: &pixels, width: 10, height: 10, t_reference_pixel: m });
        let (g, v) = live.snapshot().unwrap();
        let at = |p: [f64; 3]| {
            let i: [usize; 3] = std::array::from_fn(|a| ((p[a] - g.origin[a]) / g.spacing[a]).round() as usize);
            v[(i[2] * g.dims[1] + i[1]) * g.dims[0] + i[0]]
        };
        assert_eq!(at([-2.0, 1.0, 3.0]), 200);
        assert_eq!(at([2.5, 5.5, 3.0]), 200);
        assert_eq!(at([3.0, 5.5, 3.0]), 0, "past the frame's last column");
        m[(2, 3)] = 40.0;
        live.add(&Frame { pixels: &pixels, width: 10, height: 10, t_reference_pixel: m });
        let (g2, _) = live.snapshot().unwrap();
        assert!(g2.dims[2] > g.dims[2] && live.bytes() > 0);
    }

    #[test]
    fn the_live_volume_is_the_offline_one_on_the_same_lattice() {
        use crate::compound::{compound_volume, Clip, Positions};
        use crate::plus::Compounding;
        let pixels: Vec<u8> = (0..40 * 30).map(|i| (i * 7 % 251) as u8).collect();
        let pose = |k: usize| {
            let r = nalgebra::Rotation3::from_euler_angles(0.3, 0.1 * k as f64, 0.2).to_homogeneous();
            let mut m = r * Matrix4::new_nonuniform_scaling(&nalgebra::Vector3::new(0.3, 0.3, 1.0));
            m[(0, 3)] = 5.0 + 0.4 * k as f64;
            m[(1, 3)] = -3.0;
            m[(2, 3)] = 2.0 + 0.25 * k as f64;
            m
        };
        let frames: Vec<Frame> = (0..12).map(|k| Frame { pixels: &pixels, width: 40, height: 30, t_reference_pixel: pose(k) }).collect();
        let mut live = LiveVolume::new(0.5, Interpolation::Linear);
        for f in &frames {
            live.add(f);
        }
        let (grid, v) = live.snapshot().unwrap();
        let clip = Clip::from_rectangle([0, 0], [0, 0], 40, 30);
        let offline = compound_volume(&grid, &frames, &clip, Interpolation::Linear, Compounding::Mean, Positions::Double, 2);
        let differ = v.iter().zip(&offline.values).filter(|(a, b)| (**a as i32 - **b as i32).abs() > 1).count();
        assert!(v.iter().filter(|&&x| x > 0).count() > 1000);
        assert_eq!(differ, 0, "every voxel within a grey level of the offline reconstruction");
    }
}
