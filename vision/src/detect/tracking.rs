//! The tracking detector: where the board must be, look only there.
//!
//! From a predicted `T_board_cam` (the last view poses carried forward at constant velocity) every
//! tag that should be in view is projected; each of its four sides is found again near the
//! prediction (the strongest dark-to-bright step along the side's normal, then its sub-pixel
//! position by area, exact for an anti-aliased step), the side points are undistorted and fitted
//! with straight lines, and the lines' intersections are the corners. A tag whose sides are too
//! blurred for that is found again by the quad search's gradient-centroid edges. Either way the
//! tag is kept only if its 6x6 code, sampled through those corners, reads as the expected id (few
//! bit errors, a clear margin) and its border is black: a tag half hidden by the hand fails here.
//! A predicted tag that neither way verifies is searched for afresh by the quad search in a
//! window around its prediction. When too few tags verify, or there is no prediction, our
//! full-frame quad search ([`super::quad::QuadDetector`]) runs and its tags are refined and
//! verified the same way.

use nalgebra::{Isometry3, Matrix3, Vector2, Vector3};
use opencv::prelude::*;
use sonotrack_shared::board::Board;
use sonotrack_shared::camera::PinholeCamera;
use sonotrack_shared::image::GrayView;
use sonotrack_shared::stats::{median, median_in_place};

use super::quad::{refine_edges, QuadDetector};
use super::{DetectError, TagDetection, TagDetector};

/// How a frame was searched.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SearchMode {
    Tracked,
    FullFrame,
}

/// Tuning.
#[derive(Clone, Copy, Debug)]
pub struct TrackingOptions {
    /// How far from the prediction a side may be found, px.
    pub search_px: f64,
    /// Tags smaller than this (cell size, px) are not searched.
    pub min_cell_px: f64,
    /// Fewer verified tags than this and the frame is searched in full.
    pub min_verified: usize,
    /// Data bits that may read wrong in a verified tag.
    pub max_bit_errors: u32,
    /// The camera's response, `value = linear^(1/gamma)`: edges are located in linear light.
    pub gamma: f64,
    /// In a full-frame search, keep the tags the quad search read but our refinement cannot
    /// confirm (motion blur in a fast turn), with the quad search's gradient-centroid corners, so
    /// tracking can start again; the pose's geometric check still judges them.
    pub keep_unconfirmed: bool,
}

impl Default for TrackingOptions {
    fn default() -> Self {
        TrackingOptions { search_px: 5.0, min_cell_px: 2.5, min_verified: 8, max_bit_errors: 2, gamma: 2.2, keep_unconfirmed: true }
    }
}

/// Carries a camera's last two board poses forward at constant velocity: the tracking
/// detector's prediction for the next frame. Forgets after a failed frame or a long gap.
#[derive(Clone, Debug, Default)]
pub struct PosePredictor {
    history: Vec<(sonotrack_shared::Nanos, Isometry3<f64>)>,
}

impl PosePredictor {
    /// Longest gap to carry a pose across.
    const MAX_GAP_NS: sonotrack_shared::Nanos = 120_000_000;

    /// Records the pose solved for the frame at `t` (`None` when the frame gave none).
    pub fn update(&mut self, t: sonotrack_shared::Nanos, t_board_cam: Option<Isometry3<f64>>) {
        match t_board_cam {
            Some(p) => {
                self.history.push((t, p));
                if self.history.len() > 2 {
                    self.history.remove(0);
                }
            }
            None => self.history.clear(),
        }
    }

    /// The pose expected at `t`, if the history is recent enough.
    pub fn predict(&self, t: sonotrack_shared::Nanos) -> Option<Isometry3<f64>> {
        use sonotrack_shared::se3::{exp, log};
        match self.history.as_slice() {
            [.., (ta, a), (tb, b)] if t - tb < Self::MAX_GAP_NS && tb > ta => {
                let xi = log(&(a.inverse() * b)) / ((tb - ta) as f64 * 1e-9);
                Some(b * exp(&(xi * ((t - tb) as f64 * 1e-9))))
            }
            [.., (tb, b)] if t - tb < Self::MAX_GAP_NS => Some(*b),
            _ => None,
        }
    }
}

/// Tracks the board in one camera's frames.
pub struct TrackingDetector {
    /// The search when there is no prediction or it failed.
    pub full_frame: QuadDetector,
    board: Board,
    camera: PinholeCamera,
    /// Expected 6x6 data bits of every tag, bit `r * 6 + c` set where black.
    codes: Vec<u64>,
    /// Linear intensity of each grey level, for `linear_gamma`.
    linear: Box<[f64; 256]>,
    linear_gamma: f64,
    pub options: TrackingOptions,
}

fn backend(e: opencv::Error) -> DetectError {
    DetectError::Backend { detector: "ours", message: e.to_string() }
}

/// The data bits of every tag36h11 code, from OpenCV's dictionary.
pub(super) fn tag36h11_codes(count: u32) -> Result<Vec<u64>, DetectError> {
    let dict = opencv::aruco::get_predefined_dictionary(opencv::aruco::PREDEFINED_DICTIONARY_NAME::DICT_APRILTAG_36h11).map_err(backend)?;
    let bytes = dict.bytes_list();
    (0..count as i32)
        .map(|id| {
            let row = bytes.row(id).map_err(backend)?;
            let bits = opencv::aruco::Dictionary::get_bits_from_byte_list(&row, 6).map_err(backend)?;
            let mut code = 0u64;
            for r in 0..6 {
                for c in 0..6 {
                    if *bits.at_2d::<u8>(r, c).map_err(backend)? != 0 {
                        // OpenCV's bit 1 is white.
                    } else {
                        code |= 1 << (r * 6 + c);
                    }
                }
            }
            Ok(code)
        })
        .collect()
}

pub(super) fn bilinear(img: &GrayView, x: f64, y: f64) -> Option<f64> {
    if x < 0.0 || y < 0.0 || x >= (img.width - 1) as f64 || y >= (img.height - 1) as f64 {
        return None;
    }
    let (x0, y0) = (x as u32, y as u32);
    let (fx, fy) = (x - x0 as f64, y - y0 as f64);
    let p = |dx, dy| img.at(x0 + dx, y0 + dy) as f64;
    Some((p(0, 0) * (1.0 - fx) + p(1, 0) * fx) * (1.0 - fy) + (p(0, 1) * (1.0 - fx) + p(1, 1) * fx) * fy)
}

/// Total-least-squares line through points, then again without those 3 median deviations off.
fn fit_line(pts: &[Vector2<f64>]) -> Option<(Vector2<f64>, Vector2<f64>)> {
    let fit = |pts: &[Vector2<f64>]| {
        let m = pts.iter().sum::<Vector2<f64>>() / pts.len() as f64;
        let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
        for p in pts {
            let d = p - m;
            sxx += d.x * d.x;
            sxy += d.x * d.y;
            syy += d.y * d.y;
        }
        let a = 0.5 * (2.0 * sxy).atan2(sxx - syy);
        (m, Vector2::new(a.cos(), a.sin()))
    };
    if pts.len() < 4 {
        return None;
    }
    let first = fit(pts);
    let n = Vector2::new(-first.1.y, first.1.x);
    let res: Vec<f64> = pts.iter().map(|p| (p - first.0).dot(&n).abs()).collect();
    let mad = median(&res).max(1e-9);
    let kept: Vec<Vector2<f64>> = pts.iter().zip(&res).filter(|(_, r)| **r <= 3.0 * mad).map(|(p, _)| *p).collect();
    Some(if kept.len() >= 4 { fit(&kept) } else { first })
}

fn intersect(a: &(Vector2<f64>, Vector2<f64>), b: &(Vector2<f64>, Vector2<f64>)) -> Option<Vector2<f64>> {
    let cross = a.1.x * b.1.y - a.1.y * b.1.x;
    if cross.abs() < 1e-9 {
        return None;
    }
    let d = b.0 - a.0;
    Some(a.0 + a.1 * ((d.x * b.1.y - d.y * b.1.x) / cross))
}

/// The homography from the unit tag square (0..1, 0..1, corners in board order) to the plane of
/// undistorted coordinates.
pub(super) fn square_homography(c: &[Vector2<f64>; 4]) -> Option<Matrix3<f64>> {
    // Solve with the fourth corner normalised (the standard square-to-quad mapping).
    let (x0, y0, x1, y1, x2, y2, x3, y3) = (c[0].x, c[0].y, c[1].x, c[1].y, c[2].x, c[2].y, c[3].x, c[3].y);
    let (dx1, dx2, dx3) = (x1 - x2, x3 - x2, x0 - x1 + x2 - x3);
    let (dy1, dy2, dy3) = (y1 - y2, y3 - y2, y0 - y1 + y2 - y3);
    let den = dx1 * dy2 - dx2 * dy1;
    if den.abs() < 1e-15 {
        return None;
    }
    let g = (dx3 * dy2 - dx2 * dy3) / den;
    let h = (dx1 * dy3 - dx3 * dy1) / den;
    Some(Matrix3::new(x1 - x0 + g * x1, x3 - x0 + h * x3, x0, y1 - y0 + g * y1, y3 - y0 + h * y3, y0, g, h, 1.0))
}

impl TrackingDetector {
    pub fn new(board: Board, camera: PinholeCamera) -> Result<Self, DetectError> {
        let mut full_frame = QuadDetector::tag36h11()?;
        // Our own refinement follows; the quad search's is only the fallback for what it rejects.
        full_frame.options.refine_edges = false;
        Ok(TrackingDetector {
            codes: tag36h11_codes(board.tag_count())?,
            linear: Box::new([0.0; 256]),
            linear_gamma: f64::NAN,
            full_frame,
            board,
            camera,
            options: TrackingOptions::default(),
        })
    }

    /// Where each tag's corners should be in a view from `t_board_cam`.
    pub fn predict(&self, t_board_cam: &Isometry3<f64>) -> Vec<(u32, [Vector2<f64>; 4])> {
        let t_cam_board = t_board_cam.inverse();
        let (w, h) = (self.camera.width as f64, self.camera.height as f64);
        // A tag with a corner up to a pixel outside the image still has most of both its sides
        // inside; they lose only the seeds whose search leaves the image.
        let margin = -1.0;
        (0..self.board.tag_count())
            .filter_map(|id| {
                let c3 = self.board.tag_corners(id)?;
                let mut px = [Vector2::zeros(); 4];
                for (k, p) in c3.iter().enumerate() {
                    let pc = t_cam_board * p;
                    // Far outside the field of view the distortion polynomial folds back.
                    if pc.z <= 1.0 || (pc.x / pc.z).hypot(pc.y / pc.z) > 1.4 {
                        return None;
                    }
                    let (u, v) = self.camera.project(&pc)?;
                    if u < margin || v < margin || u > w - 1.0 - margin || v > h - 1.0 - margin {
                        return None;
                    }
                    px[k] = Vector2::new(u, v);
                }
                let side = (0..4).map(|k| (px[k] - px[(k + 1) % 4]).norm()).fold(f64::MAX, f64::min);
                (side / 8.0 >= self.options.min_cell_px).then_some((id, px))
            })
            .collect()
    }

    fn undistort(&self, p: &Vector2<f64>) -> Vector2<f64> {
        let (x, y) = self.camera.undistort(p.x, p.y);
        Vector2::new(x, y)
    }

    fn distort(&self, p: &Vector2<f64>) -> Vector2<f64> {
        let (u, v) = self.camera.distort(p.x, p.y);
        Vector2::new(u, v)
    }

    /// Finds a tag's corners near `guess` and checks its code; `None` when it does not verify.
    fn refine(&self, img: &GrayView, id: u32, guess: &[Vector2<f64>; 4]) -> Option<TagDetection> {
        let und: Vec<Vector2<f64>> = guess.iter().map(|p| self.undistort(p)).collect();
        let centre = guess.iter().sum::<Vector2<f64>>() / 4.0;
        let cell_px = (0..4).map(|k| (guess[k] - guess[(k + 1) % 4]).norm()).fold(f64::MAX, f64::min) / 8.0;
        // The area window must stay inside the one-cell black border.
        let half = if cell_px >= 4.0 { 3 } else { 2 };
        let mut lines = Vec::with_capacity(4);
        for i in 0..4 {
            let (a, b) = (und[i], und[(i + 1) % 4]);
            let mut pts = Vec::with_capacity(16);
            for k in 0..14 {
                let s = 0.18 + 0.64 * k as f64 / 13.0;
                let seed = self.distort(&(a + (b - a) * s));
                let ahead = self.distort(&(a + (b - a) * (s + 0.01)));
                let tangent = (ahead - seed).normalize();
                let mut normal = Vector2::new(-tangent.y, tangent.x);
                if normal.dot(&(seed - centre)) < 0.0 {
                    normal = -normal;
                }
                if let Some(e) = self.edge_point(img, &seed, &normal, half) {
                    pts.push(e);
                }
            }
            // Every edge point of a clean side sees the same black and the same white; where the
            // hand or the arm covers part of the side or the gap beside it, they differ.
            let dark = median_in_place(&mut pts.iter().map(|e| e.1).collect::<Vec<_>>());
            let bright = median_in_place(&mut pts.iter().map(|e| e.2).collect::<Vec<_>>());
            let tol = 0.35 * (bright - dark);
            let good: Vec<Vector2<f64>> =
                pts.iter().filter(|e| (e.1 - dark).abs() <= tol && (e.2 - bright).abs() <= tol).map(|e| self.undistort(&e.0)).collect();
            if good.len() < 6 {
                return None;
            }
            lines.push(fit_line(&good)?);
        }
        let mut corners_und = [Vector2::zeros(); 4];
        for i in 0..4 {
            corners_und[i] = intersect(&lines[(i + 3) % 4], &lines[i])?;
        }
        let corners_px = corners_und.map(|p| self.distort(&p));
        // The refined corners must stay near the guess: a jump means another edge was found.
        if corners_px.iter().zip(guess).any(|(a, b)| (a - b).norm() > self.options.search_px + 1.5) {
            return None;
        }
        let margin = self.verify(img, id, &corners_und)?;
        Some(TagDetection { id, corners: corners_px.map(|p| [p.x, p.y]), decision_margin: Some(margin) })
    }

    /// The position of the dark-to-bright step crossing `seed` along `normal` (pointing out of
    /// the tag): strongest gradient within the search distance, then its sub-pixel position by
    /// area along the pixel row or column that best follows the normal.
    /// Returns the point with the linear dark and bright levels on either side.
    fn edge_point(&self, img: &GrayView, seed: &Vector2<f64>, normal: &Vector2<f64>, half: i64) -> Option<(Vector2<f64>, f64, f64)> {
        let r = self.options.search_px;
        let steps = (2.0 * r / 0.5) as i32;
        let mut best = (0.0, 0.0);
        let mut prev = bilinear(img, seed.x - normal.x * r, seed.y - normal.y * r)?;
        for k in 1..=steps {
            let t = -r + k as f64 * 0.5;
            let v = bilinear(img, seed.x + normal.x * t, seed.y + normal.y * t)?;
            if v - prev > best.0 {
                best = (v - prev, t - 0.25);
            }
            prev = v;
        }
        if best.0 < 8.0 {
            return None;
        }
        let at = seed + normal * best.1;
        // Area across the step, along whichever image axis the normal is closer to.
        let horizontal = normal.x.abs() >= normal.y.abs();
        let dir = if horizontal { normal.x.signum() } else { normal.y.signum() } as i64;
        let (x0, y0) = (at.x.round() as i64, at.y.round() as i64);
        let mut vals = [0.0; 7];
        let vals = &mut vals[..(2 * half + 1) as usize];
        for (j, t) in (-half..=half).enumerate() {
            let (x, y) = if horizontal { (x0 + t * dir, y0) } else { (x0, y0 + t * dir) };
            if x < 0 || y < 0 || x >= img.width as i64 || y >= img.height as i64 {
                return None;
            }
            // The area method needs linear intensity.
            vals[j] = self.linear[img.at(x as u32, y as u32) as usize];
        }
        let (dark, bright) = (vals[0], vals[vals.len() - 1]);
        if bright - dark < 0.05 {
            return None;
        }
        let bright_len: f64 = vals.iter().map(|v| ((v - dark) / (bright - dark)).clamp(0.0, 1.0)).sum();
        let along = (vals.len() as f64 - 0.5 - bright_len - half as f64) * dir as f64;
        let p = if horizontal { Vector2::new(x0 as f64 + along, y0 as f64) } else { Vector2::new(x0 as f64, y0 as f64 + along) };
        Some((p, dark, bright))
    }

    /// Reads the tag's cells through its corners; the margin (0-100) if it is `id` with a black
    /// border and few bit errors.
    fn verify(&self, img: &GrayView, id: u32, corners_und: &[Vector2<f64>; 4]) -> Option<f64> {
        let h = square_homography(corners_und)?;
        let sample = |u: f64, v: f64| {
            let p = h * Vector3::new(u, v, 1.0);
            let px = self.distort(&Vector2::new(p.x / p.z, p.y / p.z));
            bilinear(img, px.x, px.y)
        };
        let cells = self.board.family.cells_across_border() as usize;
        let cell = 1.0 / cells as f64;
        let mut border = Vec::with_capacity(28);
        let mut white = Vec::with_capacity(32);
        let mut data = [0.0; 36];
        for r in 0..cells {
            for c in 0..cells {
                let v = sample((c as f64 + 0.5) * cell, (r as f64 + 0.5) * cell)?;
                if r == 0 || c == 0 || r == cells - 1 || c == cells - 1 {
                    border.push(v);
                } else {
                    data[(r - 1) * 6 + (c - 1)] = v;
                }
            }
        }
        // A cell outside the border is the middle of the white gap between tags (where the
        // forearm lies over the gap it is not white, but the tag is still good: the mean is
        // only the threshold's white level).
        for k in 0..cells {
            let s = (k as f64 + 0.5) * cell;
            for (u, v) in [(s, -cell), (s, 1.0 + cell), (-cell, s), (1.0 + cell, s)] {
                if let Some(x) = sample(u, v) {
                    white.push(x);
                }
            }
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        let (black_level, white_level) = (mean(&border), mean(&white));
        let contrast = white_level - black_level;
        if contrast < 20.0 || white.len() < 16 {
            return None;
        }
        // The white gap all round the tag must be white: a hand or an arm over part of it is not.
        let threshold = black_level + contrast / 2.0;
        if border.iter().any(|&v| v > threshold) {
            return None;
        }
        let expected = self.codes[id as usize];
        let mut errors = 0;
        let mut margin = f64::MAX;
        for (k, &v) in data.iter().enumerate() {
            let black = v < threshold;
            if black != (expected >> k & 1 == 1) {
                errors += 1;
            } else {
                margin = margin.min((v - threshold).abs() / (contrast / 2.0));
            }
        }
        (errors <= self.options.max_bit_errors).then_some(100.0 * margin.min(1.0))
    }

    /// A tag whose sides the strict refinement could not all confirm (motion blur smears the
    /// step; a short side has few points): the quad search's gradient-centroid edges from the
    /// prediction, kept only if the code, the black border and the white gap still verify.
    fn rescue(&self, img: &GrayView, id: u32, guess: &[Vector2<f64>; 4]) -> Option<TagDetection> {
        // Wide enough to reach the edge from the prediction, then narrow, so the neighbouring
        // tags' edges do not pull the centroid.
        let near = refine_edges(img, guess, self.options.search_px)?;
        let corners = refine_edges(img, &near, 1.5)?;
        let und = corners.map(|p| self.undistort(&p));
        let margin = self.verify(img, id, &und)?;
        Some(TagDetection { id, corners: corners.map(|p| [p.x, p.y]), decision_margin: Some(margin) })
    }

    /// The quad search again around the predicted tags that did not verify, for those tags
    /// only: what it reads is refined and verified as in the full-frame search, or kept with the
    /// quad search's edges when `keep_unconfirmed` (the pose's geometric check judges it then).
    /// Overlapping windows (a hand over neighbouring tags) are searched as one.
    fn search_near(&mut self, img: &GrayView, missed: &[(u32, [Vector2<f64>; 4])]) -> Result<Vec<TagDetection>, DetectError> {
        let mut windows: Vec<[u32; 4]> = Vec::new();
        for (_, guess) in missed {
            let side = (0..4).map(|k| (guess[k] - guess[(k + 1) % 4]).norm()).fold(0.0, f64::max);
            let pad = 0.5 * side + self.options.search_px;
            let (lo, hi) = guess.iter().fold((Vector2::repeat(f64::MAX), Vector2::repeat(f64::MIN)), |(lo, hi), p| (lo.inf(p), hi.sup(p)));
            let mut w = [
                (lo.x - pad).floor().max(0.0) as u32,
                (lo.y - pad).floor().max(0.0) as u32,
                ((hi.x + pad).ceil().max(0.0) as u32).min(img.width),
                ((hi.y + pad).ceil().max(0.0) as u32).min(img.height),
            ];
            // Merge with every window it overlaps, until it overlaps none.
            while let Some(k) = windows.iter().position(|o| o[0] < w[2] && w[0] < o[2] && o[1] < w[3] && w[1] < o[3]) {
                let o = windows.swap_remove(k);
                w = [w[0].min(o[0]), w[1].min(o[1]), w[2].max(o[2]), w[3].max(o[3])];
            }
            windows.push(w);
        }
        let reach = self.full_frame.options.decimate as f64 + 1.0;
        let mut out = Vec::new();
        for [x0, y0, x1, y1] in windows {
            if x1 <= x0 + 8 || y1 <= y0 + 8 {
                continue;
            }
            let start = (y0 * img.stride + x0) as usize;
            let window = GrayView { width: x1 - x0, height: y1 - y0, stride: img.stride, data: &img.data[start..] };
            let offset = Vector2::new(x0 as f64, y0 as f64);
            for d in self.full_frame.detect(&window)? {
                if !missed.iter().any(|(id, _)| *id == d.id) || out.iter().any(|o: &TagDetection| o.id == d.id) {
                    continue;
                }
                let coarse = d.corners.map(|p| Vector2::new(p[0], p[1]) + offset);
                let found = self.refine(img, d.id, &coarse).or_else(|| {
                    let fine = refine_edges(img, &coarse, reach).unwrap_or(coarse);
                    self.options.keep_unconfirmed.then(|| TagDetection { corners: fine.map(|p| [p.x, p.y]), ..d })
                });
                out.extend(found);
            }
        }
        Ok(out)
    }

    /// Detects the board's tags, tracking from `prediction` when given.
    pub fn detect_tracked(
        &mut self,
        img: &GrayView,
        prediction: Option<&Isometry3<f64>>,
    ) -> Result<(Vec<TagDetection>, SearchMode), DetectError> {
        if self.linear_gamma != self.options.gamma {
            let g = self.options.gamma;
            self.linear.iter_mut().enumerate().for_each(|(v, l)| *l = (v as f64 / 255.0).powf(g));
            self.linear_gamma = g;
        }
        if let Some(t) = prediction {
            let mut found = Vec::new();
            let mut missed = Vec::new();
            for (id, guess) in self.predict(t) {
                match self.refine(img, id, &guess).or_else(|| self.rescue(img, id, &guess)) {
                    Some(d) => found.push(d),
                    None => missed.push((id, guess)),
                }
            }
            if found.len() >= self.options.min_verified {
                // Defocus, glare or a fast turn can cost a tag the sides the refinement needs
                // near where it should be; a fresh quad search around it still finds it.
                found.extend(self.search_near(img, &missed)?);
                return Ok((found, SearchMode::Tracked));
            }
        }
        // Lost: the full-frame search (see `keep_unconfirmed` for what it found that our
        // refinement cannot confirm).
        let candidates = self.full_frame.detect(img)?;
        let keep = self.options.keep_unconfirmed;
        let reach = self.full_frame.options.decimate as f64 + 1.0;
        let refined = candidates
            .into_iter()
            .filter(|d| d.id < self.board.tag_count())
            .filter_map(|d| {
                let coarse = d.corners.map(|p| Vector2::new(p[0], p[1]));
                self.refine(img, d.id, &coarse).or_else(|| {
                    let fine =
                        if self.full_frame.options.refine_edges { coarse } else { refine_edges(img, &coarse, reach).unwrap_or(coarse) };
                    keep.then(|| TagDetection { corners: fine.map(|p| [p.x, p.y]), ..d })
                })
            })
            .collect();
        Ok((refined, SearchMode::FullFrame))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn predictor_carries_the_motion_forward_and_forgets_after_a_failure() {
        use sonotrack_shared::se3::from_report_vector;
        let mut p = PosePredictor::default();
        assert!(p.predict(0).is_none());
        p.update(0, Some(from_report_vector(&[0.0, 0.0, 0.0, 0.0, 0.0, 0.0])));
        p.update(33_000_000, Some(from_report_vector(&[1.0, 0.0, 0.0, 0.0, 0.0, 2.0])));
        let next = p.predict(66_000_000).unwrap();
        assert!((next.translation.x - 2.0).abs() < 0.05 && (sonotrack_shared::se3::to_report_vector(&next)[5] - 4.0).abs() < 1e-6);
        assert!(p.predict(33_000_000 + 200_000_000).is_none(), "too long a gap");
        p.update(66_000_000, None);
        assert!(p.predict(70_000_000).is_none());
    }

    #[test]
    fn square_homography_maps_the_unit_square_to_the_quad() {
        let q = [Vector2::new(1.0, 2.0), Vector2::new(5.0, 2.5), Vector2::new(4.5, 6.0), Vector2::new(0.5, 5.0)];
        let h = square_homography(&q).unwrap();
        for (i, (u, v)) in [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)].iter().enumerate() {
            let p = h * Vector3::new(*u, *v, 1.0);
            assert!((Vector2::new(p.x / p.z, p.y / p.z) - q[i]).norm() < 1e-12);
        }
    }

    #[test]
    fn codes_match_the_board_bitmaps_opencv_draws() {
        let codes = tag36h11_codes(225).unwrap();
        let dict = opencv::aruco::get_predefined_dictionary(opencv::aruco::PREDEFINED_DICTIONARY_NAME::DICT_APRILTAG_36h11).unwrap();
        for id in [0, 17, 224] {
            let mut img = opencv::core::Mat::default();
            opencv::aruco::draw_marker(&dict, id, 8, &mut img, 1).unwrap();
            for r in 0..6 {
                for c in 0..6 {
                    let black = *img.at_2d::<u8>(r + 1, c + 1).unwrap() < 128;
                    assert_eq!(black, codes[id as usize] >> (r * 6 + c) & 1 == 1, "tag {id} bit ({r}, {c})");
                }
            }
        }
    }
}
