//! PLUS's temporal calibration (its `TemporalCalibration` tool): the lag of a tracker stream
//! behind a video stream, both recorded while the probe moves up and down over a flat reflector
//! such as the bottom of a water tank, from PLUS-format buffers.
//!
//! The video gives a position signal, the depth of the bottom's line in each frame (PLUS's
//! vtkPlusLineSegmentationAlgo): 40 evenly spaced vertical scanlines, on each the centre of
//! gravity of the peak of largest area above half the scanline's maximum; a line through those
//! points by RANSAC (0.5 px), refitted by least squares to its inliers; and the line's depth at
//! the middle column. The tracker gives the probe's position in the reference frame projected
//! on its principal direction of motion (vtkPlusPrincipalMotionDetectionAlgo). The lag is the
//! offset that minimises the sum of squared differences between the two signals, each brought
//! to zero mean and unit standard deviation, the tracker resampled linearly at the video's
//! timestamps shifted by the offset: first in steps of one video frame period over the maximum
//! lag either way, then at the sampling resolution within three frame periods of the best. The
//! tracker signal is tried upside down too (the principal direction has no sign) and the
//! smaller of the two lags wins (vtkPlusTemporalCalibrationAlgo).
//!
//! Where PLUS's choices are odd they are kept, for its results are what we are compared with:
//! - the tracker signal covers the common time range less the maximum lag at each end while
//!   the video signal covers all of it, so near the ends video samples meet the tracker's end
//!   values held constant (vtkPiecewiseFunction clamps);
//! - at each offset the video is normalised with the mean and deviation of its samples whose
//!   times lie within its own first and last time shifted by the offset, the tracker with those
//!   of all its resampled values;
//! - `calibration_error` is the square root of the *sum* of squared differences times the
//!   tracker's deviation in mm (PLUS calls it an RMSE in mm; it is not one), and
//!   `max_calibration_error` the largest single difference, taken against the video as the
//!   last offset searched left it;
//! - PLUS refuses a result whose sum of squared differences exceeds 502: its threshold is
//!   written `-2 ^ 500`, which C++ evaluates as an exclusive or.
//!
//! Two departures, both deterministic where PLUS is not: RANSAC tries every pair of peaks
//! (PLUS draws pairs at random, seeded by the clock, until it is 99.9% sure), so the consensus
//! is always the largest; and a line's direction is taken with x >= 0, so only nearly vertical
//! lines are dropped (PLUS drops a line whose direction, as its eigen solver signs it, has
//! x < 0.01). Like PLUS, a line is fitted to as few as two peaks (its five-scanline minimum is
//! only logged); [`FrameLine::peaks`] says how many there were.

use std::collections::BTreeMap;

use nalgebra::{Matrix3, Matrix4, SymmetricEigen, Vector3};
use sonotrack_host::plus::{resolve, split_transform_name, TrackedSequence};

use crate::CalibError;

/// Scanlines across the scanned region.
const SCANLINES: usize = 40;
/// A scanline's peak is where it is brighter than this fraction of its maximum.
const PEAK_FRACTION: f64 = 0.5;
/// RANSAC's inlier distance from the line.
const INLIER_DISTANCE_PX: f64 = 0.5;
/// A line whose unit direction has a smaller x component is taken as vertical: its depth at
/// the middle column is meaningless.
const MIN_DIRECTION_X: f64 = 0.01;
/// Below these swings a signal is taken as constant.
const MIN_TRACKER_SWING_MM: f64 = 8.0;
const MIN_VIDEO_SWING_PX: f64 = 30.0;
/// PLUS refuses steps finer than this (its TIMESTAMP_EPSILON_SEC).
const MIN_STEP_S: f64 = 0.0001;
/// The fine search spans this many video frame periods either side of the coarse best.
const FINE_HALF_WIDTH_PERIODS: f64 = 3.0;
/// A normalisation whose deviation is below this only removes the mean.
const MIN_DEVIATION: f64 = 1e-10;
/// PLUS's acceptance threshold on the alignment metric (see the module's notes).
const WORST_ACCEPTED_METRIC: f64 = -502.0;

/// The rectangle of a frame the line is looked for in, in pixels of the MF-oriented frame
/// (PLUS's ClipRectangleOrigin and ClipRectangleSize). A size of zero or less in either
/// direction means the whole frame, PLUS's default.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ClipRect {
    pub origin: [i64; 2],
    pub size: [i64; 2],
}

/// The part of a frame actually scanned: columns `x..x + width`, rows `y..y + height`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ScanRegion {
    pub x: usize,
    pub y: usize,
    pub width: usize,
    pub height: usize,
}

impl ScanRegion {
    /// The clip rectangle fitted into a `width x height` frame as PLUS fits it: an origin
    /// outside the frame becomes (0, 0) and a size reaching past the frame is cut at its edge.
    pub fn new(width: usize, height: usize, clip: Option<ClipRect>) -> ScanRegion {
        let whole = ScanRegion { x: 0, y: 0, width, height };
        let Some(clip) = clip else { return whole };
        if clip.size[0] <= 0 || clip.size[1] <= 0 {
            return whole;
        }
        let (w, h) = (width as i64, height as i64);
        let o = clip.origin;
        let o = if o[0] < 0 || o[1] < 0 || o[0] >= w || o[1] >= h { [0, 0] } else { o };
        let size_x = if o[0] + clip.size[0] >= w { w - o[0] } else { clip.size[0] };
        let size_y = if o[1] + clip.size[1] > h { h - o[1] } else { clip.size[1] };
        if size_x <= 0 || size_y <= 0 {
            return whole;
        }
        ScanRegion { x: o[0] as usize, y: o[1] as usize, width: size_x as usize, height: size_y as usize }
    }
}

/// The bottom's line in one frame, in pixels of the MF-oriented frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameLine {
    /// The centroid of the inlier peaks (PLUS's LineOriginPointPx).
    pub origin_px: [f64; 2],
    /// Unit direction, x >= 0 (PLUS's LineDirectionVectorPx).
    pub direction_px: [f64; 2],
    /// The line's depth (row, absolute) at the scanned region's middle column: the video
    /// position signal's value.
    pub depth_px: f64,
    /// Scanlines on which a peak was found.
    pub peaks: usize,
    /// Peaks within 0.5 px of the line.
    pub inliers: usize,
}

/// Why a frame gave no line.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum NoLine {
    /// The frame's image status is not OK.
    NoImage,
    /// The frame's time is outside the time range the signal is taken from.
    OutsideTimeRange,
    /// The frame's pixels are not `width x height`, or it has none.
    FrameSize { len: usize, width: usize, height: usize },
    /// Fewer than two scanlines had a peak.
    TooFewPeaks { peaks: usize },
    /// The line runs (nearly) down the beam.
    NearlyVertical { direction_x: f64 },
}

impl std::fmt::Display for NoLine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NoLine::NoImage => write!(f, "image status not OK"),
            NoLine::OutsideTimeRange => write!(f, "outside the common time range"),
            NoLine::FrameSize { len, width, height } => write!(f, "{len} pixels, expected {width} x {height}"),
            NoLine::TooFewPeaks { peaks } => write!(f, "a bright peak on {peaks} scanlines, at least 2 needed"),
            NoLine::NearlyVertical { direction_x } => {
                write!(f, "the line is nearly vertical (direction x {direction_x:.4} < {MIN_DIRECTION_X})")
            }
        }
    }
}

/// The bottom's line in an 8-bit frame of `width` columns (rows follow each other in `frame`,
/// first row nearest the transducer), looked for within `clip`.
pub fn segment_line(frame: &[u8], width: usize, height: usize, clip: Option<ClipRect>) -> Result<FrameLine, NoLine> {
    if width == 0 || height == 0 || frame.len() != width * height {
        return Err(NoLine::FrameSize { len: frame.len(), width, height });
    }
    let region = ScanRegion::new(width, height, clip);
    let spacing = (region.width as f64 - 1.0) / (SCANLINES as f64 - 1.0);
    let mut peaks: Vec<[f64; 2]> = Vec::with_capacity(SCANLINES);
    let mut profile: Vec<i32> = Vec::with_capacity(region.height);
    for k in 0..SCANLINES {
        // PLUS truncates the column to an index.
        let x = (region.x as f64 + spacing * k as f64) as usize;
        profile.clear();
        profile.extend((region.y..region.y + region.height).map(|y| i32::from(frame[y * width + x])));
        if let Some(y) = peak_centre(&profile) {
            peaks.push([x as f64, region.y as f64 + y]);
        }
    }
    let inliers = largest_consensus(&peaks).ok_or(NoLine::TooFewPeaks { peaks: peaks.len() })?;
    let fit: Vec<[f64; 2]> = inliers.iter().map(|&i| peaks[i]).collect();
    let (origin, direction) = fit_line(&fit);
    if direction[0] < MIN_DIRECTION_X {
        return Err(NoLine::NearlyVertical { direction_x: direction[0] });
    }
    let middle = region.x as f64 + 0.5 * region.width as f64;
    let depth = (origin[1] + (middle - origin[0]) / direction[0] * direction[1]).abs();
    Ok(FrameLine { origin_px: origin, direction_px: direction, depth_px: depth, peaks: peaks.len(), inliers: fit.len() })
}

/// The centre of gravity (index along the profile) of the run above half the profile's maximum
/// whose summed intensity is largest; a run still open at the profile's end does not count.
fn peak_centre(profile: &[i32]) -> Option<f64> {
    let threshold = f64::from(*profile.iter().max()?) * PEAK_FRACTION;
    let (mut best_area, mut best_start) = (0i64, 0usize);
    let mut run: Option<(usize, i64)> = None;
    for (i, &v) in profile.iter().enumerate() {
        let above = f64::from(v) > threshold;
        let below = f64::from(v) < threshold;
        run = match run {
            None if above => Some((i, i64::from(v))),
            Some((start, area)) if above => Some((start, area + i64::from(v))),
            Some((start, area)) if below => {
                if area > best_area {
                    (best_area, best_start) = (area, start);
                }
                None
            }
            // A value exactly at the threshold neither opens, grows nor closes a run.
            other => other,
        };
    }
    if best_area == 0 {
        return None;
    }
    let (moment, mass) = profile[best_start..]
        .iter()
        .take_while(|&&v| f64::from(v) > threshold)
        .enumerate()
        .fold((0.0, 0.0), |(m, s), (i, &v)| (m + (best_start + i) as f64 * f64::from(v), s + f64::from(v)));
    (mass > 0.0).then(|| moment / mass)
}

/// Indices of the largest set of points within [`INLIER_DISTANCE_PX`] of a line through two of
/// them (the first such set found when several are as large); `None` with fewer than two
/// distinct points.
fn largest_consensus(points: &[[f64; 2]]) -> Option<Vec<usize>> {
    let n = points.len();
    let mut best: Vec<usize> = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            let (a, b) = (points[i], points[j]);
            let d = [b[0] - a[0], b[1] - a[1]];
            let len = d[0].hypot(d[1]);
            if len <= f64::EPSILON {
                continue;
            }
            let normal = [-d[1] / len, d[0] / len];
            let votes: Vec<usize> = (0..n)
                .filter(|&k| {
                    let s = normal[0] * (points[k][0] - a[0]) + normal[1] * (points[k][1] - a[1]);
                    s * s < INLIER_DISTANCE_PX * INLIER_DISTANCE_PX
                })
                .collect();
            if votes.len() > best.len() {
                best = votes;
                if best.len() == n {
                    return Some(best);
                }
            }
        }
    }
    (!best.is_empty()).then_some(best)
}

/// The least-squares line through points: their centroid and the unit direction of largest
/// spread, x >= 0.
fn fit_line(points: &[[f64; 2]]) -> ([f64; 2], [f64; 2]) {
    let n = points.len() as f64;
    let c = [points.iter().map(|p| p[0]).sum::<f64>() / n, points.iter().map(|p| p[1]).sum::<f64>() / n];
    let (sxx, sxy, syy) = points.iter().fold((0.0, 0.0, 0.0), |(xx, xy, yy), p| {
        let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
        (xx + dx * dx, xy + dx * dy, yy + dy * dy)
    });
    // The angle lies in [-pi/2, pi/2], so its cosine is not negative.
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    (c, [angle.cos(), angle.sin()])
}

/// A position signal: values at increasing times, and what it was computed from (named in
/// errors).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PositionSignal {
    pub source: String,
    pub times_s: Vec<f64>,
    pub values: Vec<f64>,
}

impl PositionSignal {
    fn swing(&self) -> f64 {
        let max = self.values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let min = self.values.iter().copied().fold(f64::INFINITY, f64::min);
        max - min
    }
}

/// One video frame: its time and its 8-bit MF-oriented pixels (`None` when its image status is
/// not OK).
#[derive(Clone, Copy, Debug)]
pub struct VideoFrame<'a> {
    pub timestamp_s: f64,
    pub pixels: Option<&'a [u8]>,
}

/// The video position signal (line depth in pixels, at the frames where a line was found) and
/// the outcome of every frame.
#[derive(Clone, Debug)]
pub struct VideoSignal {
    pub signal: PositionSignal,
    pub lines: Vec<Result<FrameLine, NoLine>>,
}

/// The video position signal from the frames whose time lies within `range_s` (inclusive).
pub fn video_position_signal(
    source: &str,
    frames: &[VideoFrame],
    width: usize,
    height: usize,
    clip: Option<ClipRect>,
    range_s: [f64; 2],
) -> VideoSignal {
    let lines: Vec<Result<FrameLine, NoLine>> = frames
        .iter()
        .map(|f| {
            if f.timestamp_s < range_s[0] || f.timestamp_s > range_s[1] {
                return Err(NoLine::OutsideTimeRange);
            }
            segment_line(f.pixels.ok_or(NoLine::NoImage)?, width, height, clip)
        })
        .collect();
    let (times_s, values) = frames.iter().zip(&lines).filter_map(|(f, l)| l.as_ref().ok().map(|l| (f.timestamp_s, l.depth_px))).unzip();
    VideoSignal { signal: PositionSignal { source: source.to_string(), times_s, values }, lines }
}

/// One tracker sample: its time and the probe's pose in the reference frame, if the tracker
/// had one (all transforms it is made of OK).
#[derive(Clone, Copy, Debug)]
pub struct TrackerPose {
    pub timestamp_s: f64,
    pub probe_to_reference: Option<Matrix4<f64>>,
}

/// The tracker position signal (mm along the principal direction of motion) and that
/// direction, in the reference frame (its sign is arbitrary).
#[derive(Clone, Debug)]
pub struct TrackerSignal {
    pub signal: PositionSignal,
    pub axis: Vector3<f64>,
}

/// The tracker position signal from the poses whose time lies within `range_s` (inclusive):
/// each probe position projected on the principal axis of all of them.
pub fn tracker_position_signal(source: &str, poses: &[TrackerPose], range_s: [f64; 2]) -> TrackerSignal {
    let (times_s, positions): (Vec<f64>, Vec<Vector3<f64>>) = poses
        .iter()
        .filter(|p| p.timestamp_s >= range_s[0] && p.timestamp_s <= range_s[1])
        .filter_map(|p| p.probe_to_reference.map(|m| (p.timestamp_s, Vector3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]))))
        .unzip();
    let axis = principal_axis(&positions);
    let values = positions.iter().map(|p| p.dot(&axis)).collect();
    TrackerSignal { signal: PositionSignal { source: source.to_string(), times_s, values }, axis }
}

/// The unit direction of largest spread of points (zero when there are none).
fn principal_axis(points: &[Vector3<f64>]) -> Vector3<f64> {
    if points.is_empty() {
        return Vector3::zeros();
    }
    let mean = points.iter().sum::<Vector3<f64>>() / points.len() as f64;
    let scatter: Matrix3<f64> = points.iter().map(|p| (p - mean) * (p - mean).transpose()).sum();
    let eigen = SymmetricEigen::new(scatter);
    let largest = eigen.eigenvalues.imax();
    eigen.eigenvectors.column(largest).into_owned()
}

/// How the lag is searched.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LagSearch {
    /// The lag is searched within +- this (PLUS's MaximumMovingLagSec, default 0.5 s).
    pub max_lag_s: f64,
    /// The fine search's step (PLUS's SamplingResolutionSec, default 0.001 s).
    pub sampling_resolution_s: f64,
}

impl Default for LagSearch {
    fn default() -> LagSearch {
        LagSearch { max_lag_s: 0.5, sampling_resolution_s: 0.001 }
    }
}

/// The alignment metric (minus the sum of squared differences of the normalised signals) at
/// each offset tried.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MetricCurve {
    pub offsets_s: Vec<f64>,
    pub values: Vec<f64>,
}

/// The lag and PLUS's figures of merit.
#[derive(Clone, Debug)]
pub struct PlusLagResult {
    /// PLUS's TrackerLagSec: by how much the tracker's data lag the video's, positive when the
    /// tracker is late. The video frame stamped `t` shows the probe where the tracker's sample
    /// stamped `t + tracker_lag_s` has it; subtracting the lag from tracker times puts them on
    /// the video's clock.
    pub tracker_lag_s: f64,
    /// PLUS's CalibrationError: sqrt(sum of squared differences) x the tracker's deviation, mm.
    pub calibration_error: f64,
    /// PLUS's MaxCalibrationError: the largest difference x the tracker's deviation, mm.
    pub max_calibration_error: f64,
    /// The alignment metric at the lag.
    pub best_metric: f64,
    /// The lag was found with the tracker signal upside down.
    pub tracker_inverted: bool,
    /// The metric of the coarse and of the fine search, for the sign kept.
    pub coarse: MetricCurve,
    pub fine: MetricCurve,
    /// The signals as PLUS plots them: the video normalised, and the tracker (inverted if it
    /// was) over the span the video covers at the lag, normalised, on its own clock (subtract
    /// the lag from its times to align it with the video).
    pub video_normalised: PositionSignal,
    pub tracker_normalised: PositionSignal,
}

/// A signal as a piecewise-linear function of time, holding its end values beyond its ends
/// (vtkPiecewiseFunction with clamping); of samples at the same time the last counts.
struct Piecewise {
    nodes: Vec<(f64, f64)>,
}

impl Piecewise {
    fn new(times: &[f64], values: &[f64], sign: f64) -> Piecewise {
        let by_time: BTreeMap<u64, (f64, f64)> = times.iter().zip(values).map(|(&t, &v)| (ordered_bits(t), (t, sign * v))).collect();
        Piecewise { nodes: by_time.into_values().collect() }
    }

    fn at(&self, t: f64) -> f64 {
        let i = self.nodes.partition_point(|&(x, _)| x <= t);
        match (i, self.nodes.len()) {
            (_, 0) => 0.0,
            (i, n) if i == n => self.nodes[n - 1].1,
            (0, _) => self.nodes[0].1,
            (i, _) => {
                let ((t0, v0), (t1, v1)) = (self.nodes[i - 1], self.nodes[i]);
                let s = (t - t0) / (t1 - t0);
                (1.0 - s) * v0 + s * v1
            }
        }
    }
}

/// A key that orders finite f64 as the numbers do.
fn ordered_bits(x: f64) -> u64 {
    let b = x.to_bits();
    if b >> 63 == 1 {
        !b
    } else {
        b | 1 << 63
    }
}

/// `values` less the mean of `values[lo..=hi]`, divided by their (sample) deviation, and that
/// divisor's inverse.
fn normalise(values: &[f64], lo: usize, hi: usize) -> (Vec<f64>, f64) {
    let part = &values[lo..=hi];
    let n = part.len() as f64;
    let mean = part.iter().sum::<f64>() / n;
    let deviation = part.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>().sqrt() / (n - 1.0).sqrt();
    let factor = if deviation >= MIN_DEVIATION { 1.0 / deviation } else { 1.0 };
    (values.iter().map(|x| (x - mean) * factor).collect(), factor)
}

/// The video samples the normalisation at offset `offset` is taken over: those from the first
/// at or after the first time + offset to the last at or before the last time + offset.
fn normalisation_span(times: &[f64], offset: f64) -> (usize, usize) {
    let n = times.len();
    let (first, last) = (times[0] + offset, times[n - 1] + offset);
    let lo = times.iter().position(|&t| t >= first).unwrap_or(0);
    let hi = (1..n).rev().find(|&i| times[i] <= last).unwrap_or(n - 1);
    if lo <= hi {
        (lo, hi)
    } else {
        (0, n - 1)
    }
}

/// One sweep of offsets `from, from + step, ...` up to `to`.
struct Sweep {
    curve: MetricCurve,
    best_offset: f64,
    best_metric: f64,
    /// The tracker's normalisation factor (1 / deviation, 1/mm) at the best offset.
    best_factor: f64,
    last_offset: f64,
}

fn sweep(video: &PositionSignal, tracker: &Piecewise, from: f64, to: f64, step: f64) -> Sweep {
    let mut s =
        Sweep { curve: MetricCurve::default(), best_offset: from, best_metric: f64::NEG_INFINITY, best_factor: 1.0, last_offset: from };
    // The offsets accumulate as PLUS's do, rounding and all.
    let mut offset = from;
    while offset <= to {
        let (lo, hi) = normalisation_span(&video.times_s, offset);
        let (fixed, _) = normalise(&video.values, lo, hi);
        let resampled: Vec<f64> = video.times_s.iter().map(|t| tracker.at(t + offset)).collect();
        let (moving, factor) = normalise(&resampled, 0, resampled.len() - 1);
        let metric = -fixed.iter().zip(&moving).map(|(a, b)| (a - b) * (a - b)).sum::<f64>();
        if s.curve.values.is_empty() || metric > s.best_metric {
            (s.best_offset, s.best_metric, s.best_factor) = (offset, metric, factor);
        }
        s.curve.offsets_s.push(offset);
        s.curve.values.push(metric);
        s.last_offset = offset;
        offset += step;
    }
    s
}

/// The tracker's lag behind the video by PLUS's method, from the video position signal (fixed)
/// and the tracker position signal (moving), each already limited to PLUS's time ranges (see
/// [`plus_temporal`]).
pub fn plus_lag(video: &PositionSignal, tracker: &PositionSignal, search: &LagSearch) -> Result<PlusLagResult, CalibError> {
    let options = |what: String| CalibError::Input { file: "temporal calibration options".into(), what };
    if !search.max_lag_s.is_finite() || search.max_lag_s <= 0.0 {
        return Err(options(format!("maximum lag {} s: expected more than 0", search.max_lag_s)));
    }
    if !search.sampling_resolution_s.is_finite() || search.sampling_resolution_s < MIN_STEP_S {
        return Err(options(format!("sampling resolution {} s: PLUS searches no finer than {MIN_STEP_S} s", search.sampling_resolution_s)));
    }
    if video.times_s.len() < 2 || video.values.len() != video.times_s.len() {
        return Err(CalibError::Input {
            file: video.source.clone(),
            what: format!("a line of the bottom in {} frames in the common time range, at least 2 needed", video.values.len()),
        });
    }
    if tracker.times_s.is_empty() || tracker.values.len() != tracker.times_s.len() {
        return Err(CalibError::Input { file: tracker.source.clone(), what: "no tracker pose in the common time range".into() });
    }
    if video.swing() < MIN_VIDEO_SWING_PX {
        return Err(CalibError::NoMotion {
            stream: video.source.clone(),
            what: format!(
                "the bottom's line moved {:.1} px, at least {MIN_VIDEO_SWING_PX} px needed: move the probe up and down over the tank's bottom",
                video.swing()
            ),
        });
    }
    if tracker.swing() < MIN_TRACKER_SWING_MM {
        return Err(CalibError::NoMotion {
            stream: tracker.source.clone(),
            what: format!(
                "the probe moved {:.1} mm along its main direction, at least {MIN_TRACKER_SWING_MM} mm needed: move it up and down over the tank's bottom",
                tracker.swing()
            ),
        });
    }
    let n = video.times_s.len();
    let video_span = video.times_s[n - 1] - video.times_s[0];
    let period = video_span / (n - 1) as f64;
    if !period.is_finite() || period < MIN_STEP_S {
        return Err(CalibError::Input {
            file: video.source.clone(),
            what: format!("frames {period} s apart on average: their timestamps do not increase"),
        });
    }
    if video_span <= 2.0 * search.max_lag_s {
        return Err(CalibError::Input {
            file: video.source.clone(),
            what: format!("the frames with a line span {video_span:.3} s, not more than twice the maximum lag ({} s)", search.max_lag_s),
        });
    }
    let fine_half_width = FINE_HALF_WIDTH_PERIODS * period;
    let coarse_then_fine = |sign: f64| {
        let moving = Piecewise::new(&tracker.times_s, &tracker.values, sign);
        let coarse = sweep(video, &moving, -search.max_lag_s, search.max_lag_s, period);
        let fine =
            sweep(video, &moving, coarse.best_offset - fine_half_width, coarse.best_offset + fine_half_width, search.sampling_resolution_s);
        (coarse, fine)
    };
    let upright = coarse_then_fine(1.0);
    let inverted = coarse_then_fine(-1.0);
    // PLUS leaves the video as its very last offset normalised it, and measures the largest
    // difference against that.
    let (lo, hi) = normalisation_span(&video.times_s, inverted.1.last_offset);
    let (video_normalised, _) = normalise(&video.values, lo, hi);
    let tracker_inverted = upright.1.best_offset.abs() >= inverted.1.best_offset.abs();
    let ((coarse, fine), sign) = if tracker_inverted { (inverted, -1.0) } else { (upright, 1.0) };
    let lag = fine.best_offset;

    let (first, last) = (video.times_s[0] + lag, video.times_s[n - 1] + lag);
    let (window_times, window_values): (Vec<f64>, Vec<f64>) =
        tracker.times_s.iter().zip(&tracker.values).filter(|(&t, _)| t > first && t < last).map(|(&t, &v)| (t, sign * v)).unzip();
    let tracker_normalised = match window_values.len() {
        0 => Vec::new(),
        m => normalise(&window_values, 0, m - 1).0,
    };
    let window = Piecewise::new(&window_times, &tracker_normalised, 1.0);
    let largest_square = video.times_s.iter().zip(&video_normalised).map(|(t, v)| (window.at(t + lag) - v).powi(2)).fold(0.0, f64::max);
    let result = PlusLagResult {
        tracker_lag_s: lag,
        calibration_error: (-fine.best_metric).sqrt() / fine.best_factor,
        max_calibration_error: largest_square.sqrt() / fine.best_factor,
        best_metric: fine.best_metric,
        tracker_inverted,
        coarse: coarse.curve,
        fine: fine.curve,
        video_normalised: PositionSignal { source: video.source.clone(), times_s: video.times_s.clone(), values: video_normalised },
        tracker_normalised: PositionSignal { source: tracker.source.clone(), times_s: window_times, values: tracker_normalised },
    };
    if result.best_metric <= WORST_ACCEPTED_METRIC {
        return Err(CalibError::Solve(format!(
            "{} against {}: the normalised signals differ by {:.1} (sum of squares) at the best lag {:.4} s, PLUS accepts at most {}: \
             the video's line and the tracker do not follow the same motion",
            video.source, tracker.source, -result.best_metric, lag, -WORST_ACCEPTED_METRIC
        )));
    }
    Ok(result)
}

/// What `TemporalCalibration` takes besides the two buffers, with its defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct PlusTemporalOptions {
    /// `--sampling-resolution-sec`, default 0.001 s.
    pub sampling_resolution_s: f64,
    /// `--max-time-offset-sec`, default 0.5 s.
    pub max_lag_s: f64,
    /// `--clip-rect-origin` and `--clip-rect-size`; `None`, the default, scans the whole frame.
    pub clip: Option<ClipRect>,
    /// `--moving-probe-to-reference-transform`: the tracker transform whose translation moves,
    /// `<From>To<To>`, found directly or by chaining the frame's OK transforms (PLUS's
    /// transform repository makes ProbeToReference from ProbeToTracker and ReferenceToTracker).
    pub probe_to_reference: String,
}

impl Default for PlusTemporalOptions {
    fn default() -> PlusTemporalOptions {
        let search = LagSearch::default();
        PlusTemporalOptions {
            sampling_resolution_s: search.sampling_resolution_s,
            max_lag_s: search.max_lag_s,
            clip: None,
            probe_to_reference: "ProbeToReference".into(),
        }
    }
}

/// The lag and everything it was computed from.
#[derive(Clone, Debug)]
pub struct PlusTemporal {
    pub lag: PlusLagResult,
    /// The raw video signal (px) and every frame's line or why it has none.
    pub video: VideoSignal,
    /// The raw tracker signal (mm) and the principal axis.
    pub tracker: TrackerSignal,
    /// The time ranges the two signals were taken from: the buffers' common range, and that
    /// less the maximum lag at each end.
    pub video_range_s: [f64; 2],
    pub tracker_range_s: [f64; 2],
}

/// The first and last frame's times (PLUS's span of a buffer), every time checked.
fn span(sequence: &TrackedSequence) -> Result<[f64; 2], CalibError> {
    let bad = |what: String| CalibError::Input { file: sequence.file.clone(), what };
    if let Some(k) = sequence.frames.iter().position(|f| !f.timestamp_s.is_finite()) {
        return Err(bad(format!("frame {k} has no Timestamp")));
    }
    match (sequence.frames.first(), sequence.frames.last()) {
        (Some(a), Some(b)) => Ok([a.timestamp_s, b.timestamp_s]),
        _ => Err(bad("no frames".into())),
    }
}

/// PLUS's `TemporalCalibration --fixed-seq-file=VIDEO --moving-seq-file=TRACKER
/// --moving-probe-to-reference-transform=...`: the tracker's lag behind the video.
pub fn plus_temporal(
    video: &TrackedSequence,
    tracker: &TrackedSequence,
    options: &PlusTemporalOptions,
) -> Result<PlusTemporal, CalibError> {
    let video_span = span(video)?;
    let tracker_span = span(tracker)?;
    let bad_video = |what: String| CalibError::Input { file: video.file.clone(), what };
    if video.float_pixels.is_some() {
        return Err(bad_video("float pixels: PLUS's line segmentation takes 8-bit frames".into()));
    }
    let frame_len = video.width * video.height;
    if video.pixels.len() < frame_len * video.frames.len() {
        return Err(bad_video(format!(
            "{} bytes of pixels for {} frames of {} x {}",
            video.pixels.len(),
            video.frames.len(),
            video.width,
            video.height
        )));
    }
    let name = options.probe_to_reference.as_str();
    let Some((from, to)) = split_transform_name(name) else {
        return Err(CalibError::Input {
            file: tracker.file.clone(),
            what: format!("transform name {name:?}: expected <From>To<To>, such as ProbeToReference"),
        });
    };
    let poses: Vec<TrackerPose> = tracker
        .frames
        .iter()
        .map(|f| TrackerPose { timestamp_s: f.timestamp_s, probe_to_reference: resolve(from, to, &[], &f.transforms) })
        .collect();
    if poses.iter().all(|p| p.probe_to_reference.is_none()) {
        let mut present: Vec<&str> = tracker.frames.iter().flat_map(|f| f.transforms.keys().map(String::as_str)).collect();
        present.sort_unstable();
        present.dedup();
        return Err(CalibError::Input {
            file: tracker.file.clone(),
            what: format!(
                "no tracker transform named {name} in any frame, nor OK transforms that chain {from} to {to} (OK transforms present: {})",
                if present.is_empty() { "none".to_string() } else { present.join(", ") }
            ),
        });
    }

    let common = [video_span[0].max(tracker_span[0]), video_span[1].min(tracker_span[1])];
    let tracker_range_s = [common[0] + options.max_lag_s, common[1] - options.max_lag_s];
    if tracker_range_s[0] >= tracker_range_s[1] {
        return Err(CalibError::Input {
            file: format!("{} and {}", video.file, tracker.file),
            what: format!(
                "the video spans {:.3}-{:.3} s and the tracker {:.3}-{:.3} s: they overlap by less than twice the maximum lag ({} s)",
                video_span[0], video_span[1], tracker_span[0], tracker_span[1], options.max_lag_s
            ),
        });
    }

    let frames: Vec<VideoFrame> = video
        .frames
        .iter()
        .enumerate()
        .map(|(k, f)| VideoFrame { timestamp_s: f.timestamp_s, pixels: f.image_ok.then(|| video.frame_pixels(k)) })
        .collect();
    let video_signal = video_position_signal(&video.file, &frames, video.width, video.height, options.clip, common);
    if video_signal.signal.values.len() < 2 {
        let mut why: BTreeMap<String, usize> = BTreeMap::new();
        for e in video_signal.lines.iter().filter_map(|l| l.as_ref().err()) {
            *why.entry(e.to_string()).or_default() += 1;
        }
        let why: Vec<String> = why.into_iter().map(|(w, k)| format!("{k} x {w}")).collect();
        return Err(bad_video(format!(
            "a line of the bottom in {} of {} frames, at least 2 needed in the common time range {:.3}-{:.3} s ({})",
            video_signal.signal.values.len(),
            frames.len(),
            common[0],
            common[1],
            why.join("; ")
        )));
    }
    let tracker_signal = tracker_position_signal(&tracker.file, &poses, tracker_range_s);
    if tracker_signal.signal.values.is_empty() {
        return Err(CalibError::Input {
            file: tracker.file.clone(),
            what: format!("no frame between {:.3} and {:.3} s has {name}", tracker_range_s[0], tracker_range_s[1]),
        });
    }
    let search = LagSearch { max_lag_s: options.max_lag_s, sampling_resolution_s: options.sampling_resolution_s };
    let lag = plus_lag(&video_signal.signal, &tracker_signal.signal, &search)?;
    Ok(PlusTemporal { lag, video: video_signal, tracker: tracker_signal, video_range_s: common, tracker_range_s })
}
