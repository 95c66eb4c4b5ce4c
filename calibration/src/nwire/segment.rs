//! The wire crossings of an N-wire phantom found in one B-mode frame, the way PLUS finds them
//! (its `PlusFidSegmentation`, `PlusFidLineFinder` and `PlusFidLabeling`), so that a frame PLUS
//! segments gives the same points here:
//! 1. each of four bar-shaped white top-hats (0, 45, 90, 135 degrees, the bar
//!    `MorphologicalOpeningBarSizeMm` long each way) takes away what is longer than a wire's dot
//!    (the fan edge, reverberations, the phantom's walls), then an opening with a disc of
//!    `MorphologicalOpeningCircleRadiusMm` takes away what is smaller;
//! 2. what is darker than `ThresholdImagePercent` of the way from the darkest to the brightest
//!    pixel is dropped, and each 8-connected blob left is a candidate dot at its centroid weighted
//!    by the remaining pixel values, its intensity their sum over 255;
//! 3. pairs of candidates as far apart as an N-wire's outer wires, then triples with a middle
//!    candidate near their line, are the candidate lines;
//! 4. the first combination (strongest lines first) of as many lines as the phantom has N-wires
//!    that are parallel, as far apart as the N-wire planes and not shifted along each other is
//!    the pattern: lines from the top of the image down are the phantom's N-wires in order,
//!    the dots of each from right to left its wires in order.
//!
//! Where PLUS rounds, truncates or takes a square root in single precision, so does this, since
//! a candidate accepted or not changes which pattern is found.

use nalgebra::{Point2, Vector3};

use super::phantom::PhantomSetup;

/// A dot this close (pixels) to the searched region's edge is no candidate: its blob may be cut.
const EDGE_MARGIN_PX: f64 = 8.0;
/// A blob stops growing at this many pixels (PLUS's bound on a cluster).
const MAX_BLOB_PIXELS: usize = 16384;
/// With `UseOriginalImageIntensityForDotIntensityScore`, a dot's intensity is the frame's own
/// pixel values summed within this radius of its centroid.
const ORIGINAL_INTENSITY_RADIUS_PX: f64 = 3.0;
/// How far the middle wire's dot may be from where it would be at the N's centre (mm): it
/// moves along the diagonal as the plane moves, so PLUS hardly constrains it.
const MIDDLE_WIRE_TOLERANCE_MM: f64 = 15.0;
/// How far the outer wires' dots may be from the N's width apart (mm).
const LINE_LENGTH_TOLERANCE_MM: f64 = 4.0;
/// PLUS's `InclinedLineAngleDegrees` when a device set gives none (it concerns CIRS phantoms
/// only): two non-parallel lines that share an end point are then never a pattern.
const INCLINED_LINE_ANGLE_RAD: f64 = -1.0;

/// A candidate dot: the weighted centroid of a blob left by the morphology, in pixels (x
/// along a row, y down the rows, pixel centres at whole numbers, as PLUS reports them).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Candidate {
    pub x: f64,
    pub y: f64,
    /// The blob's pixel values over 255, summed (PLUS's dot intensity).
    pub intensity: f64,
}

/// The phantom's wire crossings in one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct FoundPattern {
    /// `wires[k][j]`: where wire `j` of the phantom's N-wire `k` crosses the image (pixels).
    pub wires: Vec<[Point2<f64>; 3]>,
    /// PLUS's `SegmentationQualityInIntensityScore`: the pattern's dot intensities summed (PLUS
    /// calls over 100 good and under 25 bad but still valid).
    pub intensity: f64,
}

/// Why a frame gave no pattern.
#[derive(Clone, Debug, PartialEq)]
pub enum NoPattern {
    /// The pixel buffer does not hold `width` x `height` bytes.
    BadFrame { pixels: usize, width: usize, height: usize },
    /// Nothing is left to search once the morphology's margin is kept from the frame's edges.
    EmptyRegion,
    /// No three candidates line up as an N-wire's dots do.
    NoCollinearTriple { candidates: usize, pairs: usize },
    /// Fewer lines of three dots than the phantom has N-wires.
    TooFewLines { lines: usize, needed: usize },
    /// No combination of the lines is parallel, spaced and aligned as the N-wires are.
    NoConsistentLines { lines: usize },
}

impl std::fmt::Display for NoPattern {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NoPattern::BadFrame { pixels, width, height } => {
                write!(f, "{pixels} bytes for a frame of {width} x {height} pixels")
            }
            NoPattern::EmptyRegion => {
                write!(f, "the searched region is empty (frame too small for the morphology's bar, or ClipRectangle outside it)")
            }
            NoPattern::NoCollinearTriple { candidates, pairs } => {
                write!(f, "no three of {candidates} candidate dots line up as an N-wire's ({pairs} pairs as far apart as its outer wires)")
            }
            NoPattern::TooFewLines { lines, needed } => write!(f, "{lines} lines of three dots, the phantom has {needed} N-wires"),
            NoPattern::NoConsistentLines { lines } => {
                write!(f, "no combination of the {lines} lines of three dots is parallel, spaced and aligned as the N-wires are")
            }
        }
    }
}

/// One frame's segmentation.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameSegmentation {
    pub pattern: Result<FoundPattern, NoPattern>,
    /// The candidate dots, strongest first; at most `NumberOfMaximumFiducialPointCandidates`.
    pub candidates: Vec<Candidate>,
    /// More blobs than `NumberOfMaximumFiducialPointCandidates` were found and only the
    /// strongest kept (PLUS warns and goes on with them).
    pub too_many_candidates: bool,
}

/// The search an N-wire phantom's setup defines, with what depends only on the setup computed
/// once; one `Segmenter` serves any number of frames (and threads).
#[derive(Clone, Debug)]
pub struct Segmenter {
    bar_px: i64,
    /// Half-widths of the disc's rows, from its top row to its bottom row.
    disc_rows: Vec<i64>,
    /// (origin x, origin y, end x, end y) in pixels as the device set gives it.
    clip: [i64; 4],
    threshold: f64,
    use_original_intensity: bool,
    max_candidates: usize,
    min_theta: f64,
    max_theta: f64,
    collinear_px: f64,
    patterns: Vec<PatternLengths>,
    angle_tolerance: f64,
    min_pair_distance_px: f64,
    max_pair_distance_px: f64,
    min_pair_angle: f64,
    max_pair_angle: f64,
    max_shift_px: f64,
}

/// An N-wire's dot spacings along its line, in whole pixels as PLUS rounds them.
#[derive(Clone, Copy, Debug)]
struct PatternLengths {
    middle_px: f64,
    middle_tolerance_px: f64,
    outer_px: f64,
    outer_tolerance_px: f64,
}

/// `floor(mm / spacing + 0.5)`, PLUS's conversion of every mm setting to pixels.
fn whole_px(mm: f64, spacing: f64) -> f64 {
    (mm / spacing + 0.5).floor()
}

impl Segmenter {
    pub fn new(setup: &PhantomSetup) -> Segmenter {
        let s = &setup.segmentation;
        let spacing = s.approximate_spacing_mm_per_pixel;
        let radius = whole_px(s.morphological_opening_circle_radius_mm, spacing).max(0.0) as i64;
        let disc_rows =
            (-radius..=radius).map(|dy| (0..=radius).rev().find(|dx| dx * dx + dy * dy <= radius * radius).unwrap_or(0)).collect();
        let patterns = setup
            .phantom
            .patterns
            .iter()
            .map(|n| {
                let [w0, w1, w2] = &n.wires;
                // The middle wire's centre projected on the line from the first wire to the third.
                let to_middle = nalgebra::center(&w1.front, &w1.back) - w0.front;
                let across = (w2.front - w0.front).normalize();
                let middle_mm = to_middle.dot(&across).abs();
                // PLUS measures the N's width between the back ends, in x and y only.
                let outer_mm = ((w0.back.x - w2.back.x).powi(2) + (w0.back.y - w2.back.y).powi(2)).sqrt();
                PatternLengths {
                    middle_px: whole_px(middle_mm, spacing),
                    middle_tolerance_px: whole_px(MIDDLE_WIRE_TOLERANCE_MM, spacing),
                    outer_px: whole_px(outer_mm, spacing),
                    outer_tolerance_px: whole_px(LINE_LENGTH_TOLERANCE_MM, spacing),
                }
            })
            .collect();
        // The N-wires' planes: the lines of a pattern are as far apart, and at the angles, the
        // planes are.
        let planes: Vec<(Vector3<f64>, nalgebra::Point3<f64>)> = setup
            .phantom
            .patterns
            .iter()
            .map(|n| {
                let [w0, _, w2] = &n.wires;
                let normal = (w0.back - w0.front).cross(&(w2.front - w0.front));
                (normal / normal.norm(), w0.front)
            })
            .collect();
        let (mut min_d, mut max_d) = (f64::MAX, -1.0_f64);
        let (mut min_a, mut max_a) = (std::f64::consts::FRAC_PI_2, 0.0_f64);
        for i in (1..planes.len()).rev() {
            for j in (0..i).rev() {
                let (n_i, o_i) = planes[i];
                let (n_j, o_j) = planes[j];
                let d = n_i.dot(&(o_j - o_i)).abs();
                min_d = min_d.min(d);
                max_d = max_d.max(d);
                let a = fold_angle(n_i.dot(&n_j).acos());
                // A NaN angle (normals parallel to rounding) moves neither bound, as in PLUS.
                if a < min_a {
                    min_a = a;
                }
                if a > max_a {
                    max_a = a;
                }
            }
        }
        let error = s.max_line_pair_distance_error_percent / 100.0;
        Segmenter {
            bar_px: whole_px(s.morphological_opening_bar_size_mm, spacing).max(0.0) as i64,
            disc_rows,
            clip: [s.clip_origin[0], s.clip_origin[1], s.clip_origin[0] + s.clip_size[0], s.clip_origin[1] + s.clip_size[1]],
            threshold: s.threshold_image_percent / 100.0,
            use_original_intensity: s.use_original_image_intensity_for_dot_intensity_score,
            max_candidates: s.number_of_maximum_fiducial_point_candidates,
            min_theta: s.min_theta_deg.to_radians(),
            max_theta: s.max_theta_deg.to_radians(),
            collinear_px: s.collinear_points_max_distance_from_line_mm / spacing,
            patterns,
            angle_tolerance: s.angle_tolerance_deg.to_radians(),
            min_pair_distance_px: whole_px(min_d * (1.0 - error), spacing),
            max_pair_distance_px: whole_px(max_d * (1.0 + error), spacing),
            min_pair_angle: min_a,
            max_pair_angle: max_a,
            max_shift_px: whole_px(s.max_line_shift_mm, spacing),
        }
    }

    /// The pattern in one 8-bit frame of `width` x `height` pixels, rows top (near the
    /// transducer) to bottom, the probe's marked side on the left (PLUS's MF orientation).
    pub fn segment(&self, pixels: &[u8], width: usize, height: usize) -> FrameSegmentation {
        let nothing = |why| FrameSegmentation { pattern: Err(why), candidates: Vec::new(), too_many_candidates: false };
        if width.checked_mul(height) != Some(pixels.len()) {
            return nothing(NoPattern::BadFrame { pixels: pixels.len(), width, height });
        }
        let Some(roi) = self.region(width as i64, height as i64) else {
            return nothing(NoPattern::EmptyRegion);
        };
        let mut working = self.morphology(pixels, width, roi);
        suppress(&mut working, self.threshold);
        let (candidates, too_many_candidates) = self.blobs(&mut working, pixels, width, roi);
        let pattern = self.find_pattern(&candidates);
        FrameSegmentation { pattern, candidates, too_many_candidates }
    }

    /// The searched region (x0, y0, x1, y1), ends exclusive, kept a bar (or the disc's radius,
    /// if larger) from the frame's edges so that no structuring element leaves the frame. PLUS
    /// compares in unsigned arithmetic and so misses a region reaching into that margin (then
    /// reading outside its buffers); this clamps it.
    fn region(&self, w: i64, h: i64) -> Option<[i64; 4]> {
        let m = self.bar_px.max(self.disc_rows.len() as i64 / 2);
        if w < 2 * m + 1 || h < 2 * m + 1 {
            return None;
        }
        // A corner left at 0 (no ClipRectangle, or one from the frame's corner) means the whole
        // frame, as PLUS takes it.
        let mut r = if self.clip.contains(&0) { [m + 1, m + 1, w - m - 1, h - m - 1] } else { self.clip };
        if r[0] > r[2] {
            r.swap(0, 2);
        }
        if r[1] > r[3] {
            r.swap(1, 3);
        }
        for (lo, hi, size) in [(0, 2, w), (1, 3, h)] {
            if r[lo] <= m {
                r[lo] = m + 1;
            }
            if r[lo] + m >= size {
                r[lo] = size - m - 1;
            }
            if r[hi] < r[lo] {
                r[hi] = r[lo];
            }
            if r[hi] + m >= size {
                r[hi] = size - m - 1;
            }
        }
        (r[0] < r[2] && r[1] < r[3]).then_some(r)
    }

    /// The frame with what is not dot-shaped taken away: zero outside the region.
    fn morphology(&self, pixels: &[u8], w: usize, roi: [i64; 4]) -> Vec<u8> {
        let mut working = pixels.to_vec();
        let mut eroded = vec![0u8; pixels.len()];
        let mut opened = vec![0u8; pixels.len()];
        for along in BARS {
            bar_filter(&working, &mut eroded, w, roi, self.bar_px, along, u8::min);
            bar_filter(&eroded, &mut opened, w, roi, self.bar_px, along, u8::max);
            // Outside the region the opening is zero, so the frame there stays as it was.
            working.iter_mut().zip(&opened).for_each(|(p, o)| *p = p.saturating_sub(*o));
        }
        disc_filter(&working, &mut eroded, w, roi, &self.disc_rows, u8::min);
        disc_filter(&eroded, &mut working, w, roi, &self.disc_rows, u8::max);
        working
    }

    /// The blobs of the thresholded frame (emptied on the way) as candidates, strongest first,
    /// and whether there were more than the setup allows.
    fn blobs(&self, working: &mut [u8], original: &[u8], w: usize, roi: [i64; 4]) -> (Vec<Candidate>, bool) {
        let [x0, y0, x1, y1] = roi.map(|v| v as usize);
        let mut dots = Vec::new();
        let mut stack: Vec<usize> = Vec::new();
        let mut blob: Vec<usize> = Vec::new();
        let mut values: Vec<u8> = Vec::new();
        for y in y0..y1 {
            for x in x0..x1 {
                let seed = y * w + x;
                if working[seed] == 0 {
                    continue;
                }
                stack.clear();
                blob.clear();
                values.clear();
                stack.push(seed);
                blob.push(seed);
                values.push(working[seed]);
                working[seed] = 0;
                // Depth first, neighbours row above to row below, as PLUS grows its clusters
                // (the order decides which pixels a blob at the size bound keeps).
                while let Some(p) = stack.pop() {
                    for q in [p - w - 1, p - w, p - w + 1, p - 1, p + 1, p + w - 1, p + w, p + w + 1] {
                        if working[q] > 0 && blob.len() < MAX_BLOB_PIXELS {
                            stack.push(q);
                            blob.push(q);
                            values.push(working[q]);
                            working[q] = 0;
                        }
                    }
                }
                let (mut sy, mut sx, mut total) = (0.0, 0.0, 0.0);
                for (&p, &v) in blob.iter().zip(&values) {
                    let weight = v as f64 / 255.0;
                    sy += (p / w) as f64 * weight;
                    sx += (p % w) as f64 * weight;
                    total += weight;
                }
                let mut dot = Candidate { x: sx / total, y: sy / total, intensity: total };
                let inside = dot.y >= (y0 as f64 + EDGE_MARGIN_PX)
                    && dot.y < (y1 as f64 - EDGE_MARGIN_PX)
                    && dot.x >= (x0 as f64 + EDGE_MARGIN_PX)
                    && dot.x < (x1 as f64 - EDGE_MARGIN_PX);
                if !inside {
                    continue;
                }
                if self.use_original_intensity {
                    let r2 = ORIGINAL_INTENSITY_RADIUS_PX * ORIGINAL_INTENSITY_RADIUS_PX;
                    dot.intensity = blob
                        .iter()
                        .filter(|&&p| ((p / w) as f64 - dot.y).powi(2) + ((p % w) as f64 - dot.x).powi(2) <= r2)
                        .map(|&p| original[p] as f64 / 255.0)
                        .sum();
                }
                dots.push(dot);
            }
        }
        dots.sort_by(|a, b| b.intensity.total_cmp(&a.intensity));
        let too_many = dots.len() > self.max_candidates;
        dots.truncate(self.max_candidates);
        (dots, too_many)
    }

    fn find_pattern(&self, dots: &[Candidate]) -> Result<FoundPattern, NoPattern> {
        let pairs = self.pairs(dots);
        let lines = self.triples(dots, &pairs);
        if lines.is_empty() {
            return Err(NoPattern::NoCollinearTriple { candidates: dots.len(), pairs: pairs.len() });
        }
        let n = self.patterns.len();
        if lines.len() < n {
            return Err(NoPattern::TooFewLines { lines: lines.len(), needed: n });
        }
        let chosen = combinations(lines.len(), n)
            .find(|c| self.consistent(dots, &lines, c))
            .ok_or(NoPattern::NoConsistentLines { lines: lines.len() })?;
        // N-wires from the top of the image down, each one's wires from right to left.
        let mut picked: Vec<&Line> = chosen.iter().map(|&i| &lines[i]).collect();
        picked.sort_by(|a, b| a.middle_y(dots).total_cmp(&b.middle_y(dots)));
        let wires = picked
            .iter()
            .map(|l| {
                let mut p: Vec<Point2<f64>> = l.points.iter().map(|&i| Point2::new(dots[i].x, dots[i].y)).collect();
                p.sort_by(|a, b| b.x.total_cmp(&a.x));
                [p[0], p[1], p[2]]
            })
            .collect();
        Ok(FoundPattern { wires, intensity: picked.iter().map(|l| l.intensity).sum() })
    }

    /// Two-dot lines: candidates as far apart as some N-wire's outer wires, at an accepted
    /// angle; strongest first.
    fn pairs(&self, dots: &[Candidate]) -> Vec<Line> {
        let n = dots.len();
        let mut taken = vec![false; n * n];
        let mut pairs = Vec::new();
        for p in &self.patterns {
            for i in 0..n.saturating_sub(1) {
                for j in i + 1..n {
                    let length = segment_length(&dots[i], &dots[j]);
                    if (length - p.outer_px).abs() >= p.outer_tolerance_px || taken[i * n + j] {
                        continue;
                    }
                    if self.accept_angle((dots[j].y - dots[i].y).atan2(dots[j].x - dots[i].x)) {
                        taken[i * n + j] = true;
                        pairs.push(Line::through(vec![i, j], dots));
                    }
                }
            }
        }
        // PLUS keeps them in index order, then sorts by intensity.
        pairs.sort_by(|a, b| a.points.cmp(&b.points));
        pairs.sort_by(|a, b| b.intensity.total_cmp(&a.intensity));
        pairs
    }

    /// Three-dot lines: a pair and a candidate within `CollinearPointsMaxDistanceFromLineMm`
    /// of its line, on its side of the pair's start and about where the N-wire's middle wire
    /// would be; strongest first.
    fn triples(&self, dots: &[Candidate], pairs: &[Line]) -> Vec<Line> {
        let mut found: std::collections::BTreeMap<[usize; 3], Option<Line>> = std::collections::BTreeMap::new();
        for p in &self.patterns {
            for pair in pairs {
                let (start, end) = (&dots[pair.start], &dots[pair.end]);
                for (k, dot) in dots.iter().enumerate() {
                    if pair.points.contains(&k) || distance_to_line(start, end, dot) > self.collinear_px {
                        continue;
                    }
                    let length = segment_length(start, dot);
                    if (length - p.middle_px).abs() >= p.middle_tolerance_px {
                        continue;
                    }
                    let along = (end.x - start.x) * (dot.x - start.x) + (end.y - start.y) * (dot.y - start.y);
                    if along < 0.0 {
                        continue;
                    }
                    let mut key = [pair.points[0], pair.points[1], k];
                    key.sort_unstable();
                    found.entry(key).or_insert_with(|| {
                        let line = Line::through(key.to_vec(), dots);
                        self.accept_angle(line.direction[1].atan2(line.direction[0])).then_some(line)
                    });
                }
            }
        }
        let mut lines: Vec<Line> = found.into_values().flatten().collect();
        lines.sort_by(|a, b| b.intensity.total_cmp(&a.intensity));
        lines
    }

    /// Whether a line at `angle` (radians from the x axis, either way along it) is within
    /// `MinThetaDegrees`..`MaxThetaDegrees`, as PLUS decides it.
    fn accept_angle(&self, angle: f64) -> bool {
        use std::f64::consts::{FRAC_PI_2, PI};
        let (min, max) = (self.min_theta, self.max_theta);
        if angle > min && angle < max {
            return true;
        }
        if max < FRAC_PI_2 && min > -FRAC_PI_2 {
            angle < max - PI || angle > min + PI
        } else if max > FRAC_PI_2 {
            angle < max - PI && angle > min - PI
        } else if min < -FRAC_PI_2 {
            angle < max + PI && angle > min + PI
        } else {
            false
        }
    }

    /// Whether the lines `chosen` (indices into `lines`) can be the phantom's N-wires: every
    /// two parallel, as far apart as the planes and not shifted along each other by more than
    /// `MaxLineShiftMm` (or, were the planes at angles, at the planes' angles).
    fn consistent(&self, dots: &[Candidate], lines: &[Line], chosen: &[usize]) -> bool {
        for (a, &i) in chosen.iter().enumerate() {
            for &j in &chosen[a + 1..] {
                let (l1, l2) = (&lines[i], &lines[j]);
                let angle = angle_between(l1.direction, l2.direction);
                if angle < self.angle_tolerance {
                    let distance = distance_to_line(&dots[l2.start], &dots[l2.end], &dots[l1.start]);
                    if distance > self.max_pair_distance_px || distance < self.min_pair_distance_px {
                        return false;
                    }
                    if shift(dots, l1, l2).abs() > self.max_shift_px {
                        return false;
                    }
                } else {
                    // Comparisons with a NaN angle fail, so such a pair passes, as in PLUS.
                    if angle > self.max_pair_angle + self.angle_tolerance || angle < self.min_pair_angle - self.angle_tolerance {
                        return false;
                    }
                    let common = l1.start == l2.start || l1.start == l2.end || l1.end == l2.start || l1.end == l2.end;
                    if common
                        && (angle > INCLINED_LINE_ANGLE_RAD + self.angle_tolerance
                            || angle < INCLINED_LINE_ANGLE_RAD - self.angle_tolerance)
                    {
                        return false;
                    }
                }
            }
        }
        true
    }
}

/// A line through two or three candidates.
#[derive(Clone, Debug)]
struct Line {
    /// Indices into the candidates, ascending.
    points: Vec<usize>,
    intensity: f64,
    /// The end points: `start` about the rightmost, `end` the farthest from it.
    start: usize,
    end: usize,
    /// Along the line: end minus start for two dots, the fitted unit direction for more.
    direction: [f64; 2],
}

impl Line {
    fn through(points: Vec<usize>, dots: &[Candidate]) -> Line {
        let intensity = points.iter().map(|&p| dots[p].intensity).sum();
        let distance = |a: usize, b: usize| ((dots[a].x - dots[b].x).powi(2) + (dots[a].y - dots[b].y).powi(2)).sqrt();
        // PLUS keeps the running largest x and the running largest distance in integers (so a
        // later dot within the same whole pixel wins); the end points follow from that.
        let mut start = points[0];
        let mut largest_x = dots[start].x as i32;
        for &p in &points {
            if dots[p].x > largest_x as f64 {
                largest_x = dots[p].x as i32;
                start = p;
            }
        }
        let farthest = |from: usize, default: usize| {
            let (mut best, mut far) = (default, 0i32);
            for &p in &points {
                let d = distance(from, p);
                if d > far as f64 {
                    far = d as i32;
                    best = p;
                }
            }
            best
        };
        let end = farthest(start, start);
        let start = farthest(end, start);
        let direction = if points.len() > 2 {
            // Total least squares: the normal is the scatter's least eigenvector.
            let k = points.len() as f64;
            let (mx, my) = (points.iter().map(|&p| dots[p].x).sum::<f64>() / k, points.iter().map(|&p| dots[p].y).sum::<f64>() / k);
            let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
            for &p in &points {
                let (dx, dy) = (dots[p].x - mx, dots[p].y - my);
                sxx += dx * dx;
                sxy += dx * dy;
                syy += dy * dy;
            }
            let theta = 0.5 * (2.0 * sxy).atan2(sxx - syy);
            let (n1, n2) = (-theta.sin(), theta.cos());
            if -n2 < 0.0 && n1 < 0.0 {
                [n2, -n1]
            } else {
                [-n2, n1]
            }
        } else {
            [dots[end].x - dots[start].x, dots[end].y - dots[start].y]
        };
        Line { points, intensity, start, end, direction }
    }

    fn middle_y(&self, dots: &[Candidate]) -> f64 {
        (dots[self.start].y + dots[self.end].y) / 2.0
    }
}

/// The distance of two candidates as PLUS measures it, its square root in single precision.
fn segment_length(a: &Candidate, b: &Candidate) -> f64 {
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    ((dx * dx + dy * dy) as f32).sqrt() as f64
}

/// Distance of `p` from the line through `a` and `b` (from `a` when they coincide).
fn distance_to_line(a: &Candidate, b: &Candidate, p: &Candidate) -> f64 {
    let (ux, uy) = unit(b.x - a.x, b.y - a.y);
    let (vx, vy) = (p.x - a.x, p.y - a.y);
    let along = ux * vx + uy * vy;
    ((vx - along * ux).powi(2) + (vy - along * uy).powi(2)).sqrt()
}

/// The vector over its length, or left as it is when that is zero.
fn unit(x: f64, y: f64) -> (f64, f64) {
    let n = (x * x + y * y).sqrt();
    if n != 0.0 {
        (x / n, y / n)
    } else {
        (x, y)
    }
}

/// How far the middle of `l2` is from the middle of `l1` along `l1`.
fn shift(dots: &[Candidate], l1: &Line, l2: &Line) -> f64 {
    let middle = |l: &Line| ((dots[l.start].x + dots[l.end].x) / 2.0, (dots[l.start].y + dots[l.end].y) / 2.0);
    let ((x1, y1), (x2, y2)) = (middle(l1), middle(l2));
    let (ux, uy) = unit(dots[l1.end].x - dots[l1.start].x, dots[l1.end].y - dots[l1.start].y);
    ux * (x2 - x1) + uy * (y2 - y1)
}

/// The angle between two line directions, 0 to pi/2. PLUS divides only the y term by the
/// lengths; the three-dot lines it compares have unit directions, where that is the cosine.
fn angle_between(a: [f64; 2], b: [f64; 2]) -> f64 {
    let c = a[0] * b[0] + a[1] * b[1] / (a[0] * a[0] + a[1] * a[1]).sqrt() / (b[0] * b[0] + b[1] * b[1]).sqrt();
    fold_angle(c.acos())
}

/// An angle between lines (either way along them) folded to 0..pi/2.
fn fold_angle(a: f64) -> f64 {
    use std::f64::consts::{FRAC_PI_2, PI};
    let a = if a > FRAC_PI_2 {
        a - PI
    } else if a < -FRAC_PI_2 {
        a + PI
    } else {
        a
    };
    a.abs()
}

/// The `k`-subsets of `0..n` in the order PLUS tries them: the last index slowest, each
/// subset's indices descending.
fn combinations(n: usize, k: usize) -> impl Iterator<Item = Vec<usize>> {
    // idx[0] > idx[1] > ... > idx[k-1]; idx[0] moves fastest.
    let mut idx: Vec<usize> = (0..k).rev().collect();
    let mut first = true;
    std::iter::from_fn(move || {
        if k == 0 || n < k {
            return None;
        }
        if first {
            first = false;
            return Some(idx.clone());
        }
        for i in 0..k {
            if idx[i] + 1 < n - i {
                idx[i] += 1;
                for j in (0..i).rev() {
                    idx[j] = idx[j + 1] + 1;
                }
                return Some(idx.clone());
            }
        }
        None
    })
}

/// Drops what is darker than `fraction` of the way from the frame's darkest pixel to its
/// brightest (rounded to a whole level).
fn suppress(frame: &mut [u8], fraction: f64) {
    let (min, max) = frame.iter().fold((u8::MAX, 0u8), |(lo, hi), &p| (lo.min(p), hi.max(p)));
    let min = if frame.is_empty() { 0 } else { min };
    let level = min as f64 + ((max.saturating_sub(min)) as f64 * fraction + 0.5).floor();
    let level = level.clamp(0.0, 255.0) as u8;
    frame.iter_mut().filter(|p| **p < level).for_each(|p| *p = 0);
}

/// A bar's direction: along a row, or down the rows moving `dx` columns a row.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Bar {
    Row,
    Down(i64),
}

/// PLUS's four bars in its order: 0, 45 (up to the right), 90 and 135 degrees.
const BARS: [Bar; 4] = [Bar::Row, Bar::Down(-1), Bar::Down(0), Bar::Down(1)];

/// `dst` = `op` (min or max) of `src` over a bar of `2 bar + 1` pixels centred on each pixel
/// of the region; zero outside the region.
fn bar_filter<F: Fn(u8, u8) -> u8 + Copy>(src: &[u8], dst: &mut [u8], w: usize, roi: [i64; 4], bar: i64, along: Bar, op: F) {
    dst.fill(0);
    let [x0, y0, x1, y1] = roi.map(|v| v as usize);
    let win = 2 * bar as usize + 1;
    let b = bar as usize;
    let dx = match along {
        Bar::Row => {
            // The region's rows as one run of the frame: a bar never crosses a row's end.
            let start = y0 * w + x0 - b;
            let mut out = Vec::new();
            window_op(&src[start..(y1 - 1) * w + x1 + b], win, &mut out, op);
            for y in y0..y1 {
                let at = y * w + x0 - b - start;
                dst[y * w + x0..y * w + x1].copy_from_slice(&out[at..at + (x1 - x0)]);
            }
            return;
        }
        Bar::Down(dx) => dx,
    };
    // Down the rows, whole rows at a time: on the grid sheared so that each bar is a column
    // (u = x - y dx), van Herk / Gil-Werman runs over blocks of rows.
    let (x0, y0, x1, y1) = (x0 as i64, y0 as i64, x1 as i64, y1 as i64);
    let (u_lo, u_hi) = match dx.signum() {
        1 => (x0 - (y1 - 1), x1 - y0),
        -1 => (x0 + y0, x1 + y1 - 1),
        _ => (x0, x1),
    };
    let span = (u_hi - u_lo) as usize;
    let first = y0 - bar;
    let rows = (y1 - y0) as usize + 2 * b;
    let mut ahead = vec![0u8; rows * span];
    for (t, row) in ahead.chunks_exact_mut(span).enumerate() {
        // Row `first + t`, columns u_lo + y dx onwards; what falls outside the frame is never
        // in a bar of the region, so any value does.
        let y = first + t as i64;
        let c0 = u_lo + y * dx;
        let (lo, hi) = (c0.max(0), (c0 + span as i64).min(w as i64));
        if lo < hi {
            let at = (lo - c0) as usize;
            row[at..at + (hi - lo) as usize].copy_from_slice(&src[(y * w as i64 + lo) as usize..(y * w as i64 + hi) as usize]);
        }
    }
    let mut behind = ahead.clone();
    for t in 1..rows {
        if t % win != 0 {
            let (done, rest) = ahead.split_at_mut(t * span);
            let above = &done[(t - 1) * span..];
            rest[..span].iter_mut().zip(above).for_each(|(v, a)| *v = op(*a, *v));
        }
    }
    for t in (0..rows - 1).rev() {
        if (t + 1) % win != 0 {
            let (head, below) = behind.split_at_mut((t + 1) * span);
            head[t * span..].iter_mut().zip(&below[..span]).for_each(|(v, b)| *v = op(*b, *v));
        }
    }
    for y in y0..y1 {
        // The bar through (x, y) spans sheared rows y - y0 .. y - y0 + 2 bar.
        let t = (y - y0) as usize;
        let u = (x0 - y * dx - u_lo) as usize;
        let cols = (x1 - x0) as usize;
        let top = &behind[t * span + u..t * span + u + cols];
        let bottom = &ahead[(t + 2 * b) * span + u..(t + 2 * b) * span + u + cols];
        let out = &mut dst[(y * w as i64 + x0) as usize..(y * w as i64 + x1) as usize];
        out.iter_mut().zip(top.iter().zip(bottom)).for_each(|(o, (a, b))| *o = op(*a, *b));
    }
}

/// `out[i]` = `op` over `a[i..i + len]`: by doubling, `op` over 1, 2, 4 ... samples, then two
/// overlapping runs of the largest power of two (whole runs at a time, so it vectorises).
fn window_op<F: Fn(u8, u8) -> u8 + Copy>(a: &[u8], len: usize, out: &mut Vec<u8>, op: F) {
    out.clear();
    if len == 0 || a.len() < len {
        return;
    }
    out.extend_from_slice(a);
    let mut next = Vec::with_capacity(a.len());
    let mut p = 1;
    while 2 * p <= len {
        next.clear();
        next.extend(out.iter().zip(&out[p..]).map(|(&x, &y)| op(x, y)));
        std::mem::swap(out, &mut next);
        p *= 2;
    }
    next.clear();
    next.extend(out.iter().zip(&out[len - p..]).map(|(&x, &y)| op(x, y)));
    std::mem::swap(out, &mut next);
}

/// `dst` = `op` (min or max) of `src` over the disc whose rows have half-widths `rows` round
/// each pixel of the region; zero outside it.
fn disc_filter<F: Fn(u8, u8) -> u8 + Copy>(src: &[u8], dst: &mut [u8], w: usize, roi: [i64; 4], rows: &[i64], op: F) {
    dst.fill(0);
    let [x0, y0, x1, y1] = roi.map(|v| v as usize);
    let r = rows.len() / 2;
    let cols = x1 - x0;
    // The rows the disc reaches, filtered along x once per half-width it uses.
    let mut widths: Vec<i64> = rows.to_vec();
    widths.sort_unstable();
    widths.dedup();
    let first = (y0 - r) * w + x0;
    let last = (y1 + r - 1) * w + x1;
    let runs: Vec<Vec<u8>> = widths
        .iter()
        .map(|&h| {
            let h = h as usize;
            let mut run = Vec::new();
            window_op(&src[first - h..last + h], 2 * h + 1, &mut run, op);
            run
        })
        .collect();
    let which: Vec<usize> = rows.iter().map(|h| widths.iter().position(|v| v == h).unwrap_or(0)).collect();
    for y in y0..y1 {
        let row = &mut dst[y * w + x0..y * w + x1];
        for (dy, &k) in which.iter().enumerate() {
            // Pixel (x0, y + dy - r), in the band of rows that starts at (x0, y0 - r).
            let from = (y + dy - r) * w + x0 - first;
            let run = &runs[k][from..from + cols];
            if dy == 0 {
                row.copy_from_slice(run);
            } else {
                row.iter_mut().zip(run).for_each(|(d, s)| *d = op(*d, *s));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn combinations_come_in_plus_order() {
        let c: Vec<Vec<usize>> = combinations(4, 2).collect();
        assert_eq!(c, vec![vec![1, 0], vec![2, 0], vec![3, 0], vec![2, 1], vec![3, 1], vec![3, 2]]);
        assert_eq!(combinations(5, 3).count(), 10);
        assert_eq!(combinations(5, 3).next(), Some(vec![2, 1, 0]));
        assert_eq!(combinations(2, 3).count(), 0);
        assert_eq!(combinations(3, 1).collect::<Vec<_>>(), vec![vec![0], vec![1], vec![2]]);
    }

    #[test]
    fn window_min_and_max_match_brute_force() {
        let a: Vec<u8> = (0..97u32).map(|i| ((i * 37 + 11) % 251) as u8).collect();
        for len in [1, 2, 3, 7, 8, 9, 53, 97] {
            let mut out = Vec::new();
            window_op(&a, len, &mut out, u8::min);
            let brute: Vec<u8> = a.windows(len).map(|s| *s.iter().min().unwrap()).collect();
            assert_eq!(out, brute, "min {len}");
            window_op(&a, len, &mut out, u8::max);
            let brute: Vec<u8> = a.windows(len).map(|s| *s.iter().max().unwrap()).collect();
            assert_eq!(out, brute, "max {len}");
        }
    }

    #[test]
    fn bar_and_disc_filters_match_brute_force() {
        let (w, h) = (40usize, 30usize);
        let src: Vec<u8> = (0..w * h).map(|i| ((i * 7919 + 13) % 256) as u8).collect();
        // The region a bar and a pixel from the edges, as tight as it gets.
        let roi = [5i64, 5, 35, 25];
        let bar = 4i64;
        for (along, step) in BARS.into_iter().zip([(1i64, 0i64), (-1, 1), (0, 1), (1, 1)]) {
            for (op, name) in [(u8::min as fn(u8, u8) -> u8, "min"), (u8::max, "max")] {
                let mut dst = vec![0u8; w * h];
                bar_filter(&src, &mut dst, w, roi, bar, along, op);
                for y in 0..h as i64 {
                    for x in 0..w as i64 {
                        let inside = x >= roi[0] && x < roi[2] && y >= roi[1] && y < roi[3];
                        let want = if inside {
                            (-bar..=bar).map(|t| src[((y + t * step.1) * w as i64 + x + t * step.0) as usize]).reduce(op).unwrap()
                        } else {
                            0
                        };
                        assert_eq!(dst[(y * w as i64 + x) as usize], want, "{along:?} {name} at {x},{y}");
                    }
                }
            }
        }
        let radius = 3i64;
        let rows: Vec<i64> = (-radius..=radius).map(|dy| (0..=radius).rev().find(|dx| dx * dx + dy * dy <= 9).unwrap()).collect();
        let mut dst = vec![0u8; w * h];
        disc_filter(&src, &mut dst, w, roi, &rows, u8::max);
        for y in roi[1]..roi[3] {
            for x in roi[0]..roi[2] {
                let mut want = 0u8;
                for dy in -radius..=radius {
                    for dx in -radius..=radius {
                        if ((dx * dx + dy * dy) as f64).sqrt() <= radius as f64 {
                            want = want.max(src[((y + dy) * w as i64 + x + dx) as usize]);
                        }
                    }
                }
                assert_eq!(dst[(y * w as i64 + x) as usize], want, "disc at {x},{y}");
            }
        }
    }
}
