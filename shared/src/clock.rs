//! Device clocks mapped onto the edge's clock: one model for every device, an online estimator
//! that follows a drifting clock and notices a re-plugged device, and an offline fit over a
//! whole recording.
//!
//! A device stamps its samples on its own clock (`device`); the edge logs when each arrives
//! (`arrival`, CLOCK_MONOTONIC). A [`ClockModel`] maps one onto the other,
//! `edge = offset + (1 + drift) * (device - device_ref)`. The cameras and the frame grabber stamp
//! through V4L2 on CLOCK_MONOTONIC, the edge's own clock, so theirs is [`ClockModel::identity`];
//! the optical tracker runs its own crystal (25 ppm fast in the simulator: 90 ms over an hour)
//! and restarts its clock when it is re-plugged.
//!
//! Arrival is the true time plus a delivery delay that is positive and jittery, so the clock
//! relation shows in the *lower envelope* of `arrival - device`: the line below every sample that
//! touches the fastest deliveries. It is fitted as the support line of the samples' lower convex
//! hull over their mean (the linear programme of Moon, Skelly and Towsley's skew estimation: below
//! every point, least summed distance above it), which late samples cannot pull up.
//!
//! What arrival times cannot show is the minimum delivery delay itself: the envelope is the
//! earliest a sample *can* arrive, not when it was captured. The fit gives the clock relation up
//! to that constant, and the calibrated latency offset supplies it: DESIGN.md's capture time is
//! `device stamp - latency offset`, which the recorder applies to the tracker's stamps as a
//! constant; that holds at the recording's first sample, so [`capture_times`] takes the minimum
//! delivery delay to be the envelope there minus that capture time, and carries it across the
//! drift and across every re-plug (a re-plug resets the device's clock, not its transport). A
//! temporal calibration that finds the tracker's stamps late moves the calibrated offset, and so
//! this delay, by the same amount.

use std::collections::{BTreeMap, VecDeque};

use crate::Nanos;

/// A device's clock on the edge's clock: `edge = offset + (1 + drift) * (device - device_ref)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClockModel {
    /// The device stamp the model is anchored at, device ns.
    pub device_ref: Nanos,
    /// The edge time of `device_ref`, edge ns.
    pub offset: Nanos,
    /// How much faster the edge's clock runs than the device's (edge ns per device ns, minus 1).
    pub drift: f64,
}

impl ClockModel {
    /// A device that stamps on the edge's own clock (V4L2 cameras and grabbers, CLOCK_MONOTONIC).
    pub fn identity() -> Self {
        ClockModel { device_ref: 0, offset: 0, drift: 0.0 }
    }

    /// The edge time of a device stamp.
    pub fn to_edge(&self, device: Nanos) -> Nanos {
        let dx = device - self.device_ref;
        // The whole nanoseconds stay integer; only the drift's share goes through f64.
        self.offset + dx + (self.drift * dx as f64).round() as i64
    }

    /// The device stamp of an edge time (the inverse of [`ClockModel::to_edge`]).
    pub fn to_device(&self, edge: Nanos) -> Nanos {
        let de = edge - self.offset;
        self.device_ref + de - (de as f64 * self.drift / (1.0 + self.drift)).round() as i64
    }

    /// The drift in parts per million.
    pub fn drift_ppm(&self) -> f64 {
        self.drift * 1e6
    }

    /// The same clock, every edge time `ns` earlier (a constant delay taken off).
    pub fn earlier_by(self, ns: Nanos) -> Self {
        ClockModel { offset: self.offset - ns, ..self }
    }
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ClockError {
    #[error("{device}: {got} (device, arrival) stamp pairs to fit its clock on; need at least {needed}")]
    TooFewSamples { device: String, needed: usize, got: usize },
}

/// How the estimator bins, windows and decides that a clock has stepped.
#[derive(Clone, Debug)]
pub struct EstimatorConfig {
    /// Each bin keeps its fastest delivery, device ns.
    pub bin_ns: Nanos,
    /// Bins the online fit looks back over (the drift of a crystal wanders with temperature).
    pub window_bins: usize,
    /// Samples in a segment before the online estimator gives a model.
    pub min_samples: usize,
    /// Samples spanning less than this give no drift of their own: the last known drift (the
    /// same crystal after a re-plug) or none is used, device ns.
    pub min_span_ns: Nanos,
    /// A sample this far off the envelope (either way) may be a new clock, ns. Smaller steps are
    /// taken for delays (late) or absorbed as the window slides (early).
    pub step_threshold_ns: Nanos,
    /// Consecutive samples off the envelope, consistent among themselves (within half the
    /// threshold), that make a step. A stalled link's burst is not consistent: its samples' delays
    /// fall by one sample period each.
    pub step_confirm: usize,
    /// The offline fit's pieces, device ns: one line per piece, so a wandering drift is followed.
    pub piece_ns: Nanos,
}

impl Default for EstimatorConfig {
    fn default() -> Self {
        EstimatorConfig {
            bin_ns: 1_000_000_000,
            window_bins: 120,
            min_samples: 8,
            min_span_ns: 5_000_000_000,
            step_threshold_ns: 10_000_000,
            step_confirm: 12,
            piece_ns: 60_000_000_000,
        }
    }
}

/// A device's clock stepped: it was re-plugged (its clock restarted) or its clock was set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepChange {
    /// Index (in push order) of the first sample on the new clock.
    pub sample: usize,
    pub device_ns: Nanos,
    pub arrival_ns: Nanos,
    /// How far the device's clock was set back, device ns: the old clock's reading when this
    /// sample arrived (less its delivery jitter) minus its stamp. A clock restarted from 0 after an
    /// hour was set back by about an hour; one set forward gives a negative value.
    pub set_back_ns: Nanos,
}

/// What became of a pushed sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pushed {
    /// It is in the fit.
    Fitted,
    /// It is off the envelope by more than the step threshold: a late delivery or the start of a
    /// new clock, not known yet; the current model does not hold for it.
    Held,
    /// It confirmed a step: the estimator restarted from the held samples.
    Step,
}

/// One run of a clock between steps: the fastest delivery per bin.
#[derive(Clone, Debug)]
struct Segment {
    device_ref: Nanos,
    /// `arrival - device` of the segment's first sample, so the fit works on small numbers.
    y_ref: Nanos,
    samples: usize,
    /// (bin index, device - device_ref, arrival - device - y_ref) of each bin's fastest delivery.
    bins: VecDeque<(i64, f64, f64)>,
    /// (intercept, slope) of the envelope in the same coordinates.
    line: (f64, f64),
}

impl Segment {
    fn new(device: Nanos, arrival: Nanos) -> Self {
        Segment { device_ref: device, y_ref: arrival - device, samples: 0, bins: VecDeque::new(), line: (0.0, 0.0) }
    }

    fn residual(&self, device: Nanos, arrival: Nanos) -> f64 {
        let (x, y) = ((device - self.device_ref) as f64, (arrival - device - self.y_ref) as f64);
        y - (self.line.0 + self.line.1 * x)
    }

    fn span(&self) -> f64 {
        match (self.bins.front(), self.bins.back()) {
            (Some(a), Some(b)) => b.1 - a.1,
            _ => 0.0,
        }
    }

    fn add(&mut self, device: Nanos, arrival: Nanos, cfg: &EstimatorConfig, prior_drift: f64) {
        self.samples += 1;
        let dx = device - self.device_ref;
        let (x, y) = (dx as f64, (arrival - device - self.y_ref) as f64);
        let bin = dx.div_euclid(cfg.bin_ns);
        let changed = match self.bins.back_mut() {
            Some(b) if b.0 == bin => {
                let lower = y < b.2;
                if lower {
                    *b = (bin, x, y);
                }
                lower
            }
            Some(b) if b.0 > bin => match self.bins.iter_mut().rev().find(|b| b.0 == bin) {
                Some(b) if y < b.2 => {
                    *b = (bin, x, y);
                    true
                }
                // Older than the window, or a bin whose faster delivery is already kept.
                _ => false,
            },
            _ => {
                self.bins.push_back((bin, x, y));
                while self.bins.front().is_some_and(|f| f.0 <= bin - cfg.window_bins as i64) {
                    self.bins.pop_front();
                }
                true
            }
        };
        if changed {
            let mut points: Vec<(f64, f64)> = self.bins.iter().map(|b| (b.1, b.2)).collect();
            self.line = support_line(&mut points, prior_drift, cfg.min_span_ns as f64).expect("a segment holds a sample");
        }
    }

    fn model(&self) -> ClockModel {
        ClockModel { device_ref: self.device_ref, offset: self.device_ref + self.y_ref + self.line.0.round() as i64, drift: self.line.1 }
    }
}

/// Follows one device's clock online from its (device stamp, arrival) pairs, in arrival order.
#[derive(Clone, Debug)]
pub struct ClockEstimator {
    cfg: EstimatorConfig,
    segment: Option<Segment>,
    /// (push index, device, arrival) of the samples held off the envelope.
    held: Vec<(usize, Nanos, Nanos)>,
    /// The drift of the last segment long enough to show one: a re-plugged device keeps its crystal.
    prior_drift: f64,
    steps: Vec<StepChange>,
    pushed: usize,
}

impl ClockEstimator {
    pub fn new(cfg: EstimatorConfig) -> Self {
        ClockEstimator { cfg, segment: None, held: Vec::new(), prior_drift: 0.0, steps: Vec::new(), pushed: 0 }
    }

    /// One sample: its stamp on the device's clock and its arrival on the edge's, ns.
    pub fn push(&mut self, device_ns: Nanos, arrival_ns: Nanos) -> Pushed {
        let index = self.pushed;
        self.pushed += 1;
        let cfg = &self.cfg;
        let seg = self.segment.get_or_insert_with(|| Segment::new(device_ns, arrival_ns));
        if seg.samples < cfg.min_samples || seg.residual(device_ns, arrival_ns).abs() <= cfg.step_threshold_ns as f64 {
            // Whatever was held was late, not a new clock: its deliveries are above the envelope.
            self.held.clear();
            seg.add(device_ns, arrival_ns, cfg, self.prior_drift);
            return Pushed::Fitted;
        }
        let offset = arrival_ns - device_ns;
        if self.held.first().is_some_and(|&(_, d, a)| ((a - d) - offset).abs() > cfg.step_threshold_ns / 2) {
            self.held.clear();
        }
        self.held.push((index, device_ns, arrival_ns));
        if self.held.len() < cfg.step_confirm {
            return Pushed::Held;
        }
        if seg.span() >= cfg.min_span_ns as f64 {
            self.prior_drift = seg.line.1;
        }
        let (sample, d, a) = self.held[0];
        let set_back_ns = seg.model().to_device(a) - d;
        self.steps.push(StepChange { sample, device_ns: d, arrival_ns: a, set_back_ns });
        let mut fresh = Segment::new(d, a);
        for &(_, d, a) in &self.held {
            fresh.add(d, a, cfg, self.prior_drift);
        }
        self.segment = Some(fresh);
        self.held.clear();
        Pushed::Step
    }

    /// The current clock model, once the current segment has `min_samples` samples.
    pub fn model(&self) -> Option<ClockModel> {
        self.segment.as_ref().filter(|s| s.samples >= self.cfg.min_samples).map(Segment::model)
    }

    /// Every step seen so far, oldest first.
    pub fn steps(&self) -> &[StepChange] {
        &self.steps
    }

    /// Samples pushed so far.
    pub fn samples(&self) -> usize {
        self.pushed
    }
}

/// The line below every point `(x, y)` that touches their lower convex hull over the points'
/// mean x, as (intercept at x = 0, slope); points spanning less than `min_span` in x take
/// `prior_slope` (the support line of that slope). None for no points.
fn support_line(points: &mut Vec<(f64, f64)>, prior_slope: f64, min_span: f64) -> Option<(f64, f64)> {
    points.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    // Of samples at one device time only the fastest delivery bounds the envelope.
    points.dedup_by(|later, kept| later.0 == kept.0);
    let (first, last) = (*points.first()?, *points.last()?);
    if points.len() < 2 || last.0 - first.0 < min_span {
        let c = points.iter().map(|p| p.1 - prior_slope * p.0).fold(f64::INFINITY, f64::min);
        return Some((c, prior_slope));
    }
    let mut hull: Vec<(f64, f64)> = Vec::new();
    for &p in points.iter() {
        while let [.., a, b] = hull[..] {
            if (b.0 - a.0) * (p.1 - a.1) - (b.1 - a.1) * (p.0 - a.0) > 0.0 {
                break;
            }
            hull.pop();
        }
        hull.push(p);
    }
    let mean = points.iter().map(|p| p.0).sum::<f64>() / points.len() as f64;
    let edge = hull.windows(2).find(|e| e[1].0 >= mean).unwrap_or(&hull[hull.len() - 2..]);
    let slope = (edge[1].1 - edge[0].1) / (edge[1].0 - edge[0].0);
    Some((edge[0].1 - slope * edge[0].0, slope))
}

/// One line of a segment's clock, from `device_from` on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClockPiece {
    pub device_from: Nanos,
    pub model: ClockModel,
}

/// A run of the device's clock between steps, in a recording.
#[derive(Clone, Debug, PartialEq)]
pub struct ClockSegment {
    /// Its samples are `first_sample..end_sample` of the pairs fitted.
    pub first_sample: usize,
    pub end_sample: usize,
    /// One line over the whole segment (its drift is the segment's).
    pub model: ClockModel,
    /// Lines over `piece_ns` each, in device order: what [`ClockSegment::to_edge`] uses.
    pub pieces: Vec<ClockPiece>,
}

impl ClockSegment {
    /// The earliest arrival of a device stamp of this segment on the edge's clock.
    pub fn to_edge(&self, device: Nanos) -> Nanos {
        let k = self.pieces.partition_point(|p| p.device_from <= device).saturating_sub(1);
        self.pieces[k].model.to_edge(device)
    }
}

/// A device's clock over a whole recording: segments split at steps.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordingClock {
    pub segments: Vec<ClockSegment>,
}

impl RecordingClock {
    /// The segment of the `sample`th pair fitted.
    pub fn segment_of(&self, sample: usize) -> &ClockSegment {
        let k = self.segments.partition_point(|s| s.first_sample <= sample).saturating_sub(1);
        &self.segments[k]
    }

    /// The earliest arrival of the `sample`th pair's device stamp, edge ns.
    pub fn earliest_arrival(&self, sample: usize, device: Nanos) -> Nanos {
        self.segment_of(sample).to_edge(device)
    }

    /// Steps of the device's clock in the recording.
    pub fn steps(&self) -> usize {
        self.segments.len() - 1
    }
}

/// Fits a device's clock over a whole recording of its (device stamp, arrival) pairs in arrival
/// order: the steps found as the online estimator finds them, then each segment's envelope from
/// all its samples, a line per `piece_ns`.
pub fn fit_recording(device: &str, pairs: &[(Nanos, Nanos)], cfg: &EstimatorConfig) -> Result<RecordingClock, ClockError> {
    if pairs.is_empty() {
        return Err(ClockError::TooFewSamples { device: device.into(), needed: 1, got: 0 });
    }
    let mut online = ClockEstimator::new(cfg.clone());
    for &(d, a) in pairs {
        online.push(d, a);
    }
    let mut starts: Vec<usize> = std::iter::once(0).chain(online.steps().iter().map(|s| s.sample)).collect();
    starts.push(pairs.len());
    let mut prior = 0.0;
    let mut segments = Vec::new();
    for w in starts.windows(2) {
        let (first, end) = (w[0], w[1]);
        let (d0, a0) = pairs[first];
        let point = |&(d, a): &(Nanos, Nanos)| ((d - d0) as f64, (a - d - (a0 - d0)) as f64);
        let model_of = |line: (f64, f64)| ClockModel { device_ref: d0, offset: a0 + line.0.round() as i64, drift: line.1 };
        let mut all: Vec<(f64, f64)> = pairs[first..end].iter().map(point).collect();
        let whole = support_line(&mut all, prior, cfg.min_span_ns as f64).expect("a segment holds a sample");
        let mut by_piece: BTreeMap<i64, Vec<(f64, f64)>> = BTreeMap::new();
        for p in &pairs[first..end] {
            by_piece.entry((p.0 - d0).div_euclid(cfg.piece_ns)).or_default().push(point(p));
        }
        let pieces = by_piece
            .into_iter()
            .map(|(k, mut points)| {
                let line = support_line(&mut points, whole.1, cfg.min_span_ns as f64).expect("a piece holds a sample");
                ClockPiece { device_from: d0 + k * cfg.piece_ns, model: model_of(line) }
            })
            .collect();
        if all.last().map_or(0.0, |l| l.0) - all[0].0 >= cfg.min_span_ns as f64 {
            prior = whole.1;
        }
        segments.push(ClockSegment { first_sample: first, end_sample: end, model: model_of(whole), pieces });
    }
    Ok(RecordingClock { segments })
}

/// A recorded device's samples on the edge's clock.
#[derive(Clone, Debug, PartialEq)]
pub struct CaptureTimes {
    /// Capture time of each pair, edge ns, in the pairs' order.
    pub capture: Vec<Nanos>,
    /// The minimum delivery delay the calibrated offset implies, ns.
    pub min_delivery_ns: Nanos,
    pub clock: RecordingClock,
}

/// Capture times of a device's samples from their (device stamp, arrival) pairs, in arrival
/// order: each sample's earliest arrival ([`fit_recording`]) less the minimum delivery delay,
/// which `first_capture` (the first sample's capture time by the calibrated latency offset,
/// `device stamp - offset`) fixes; see the module's docs.
pub fn capture_times(
    device: &str,
    pairs: &[(Nanos, Nanos)],
    first_capture: Nanos,
    cfg: &EstimatorConfig,
) -> Result<CaptureTimes, ClockError> {
    let clock = fit_recording(device, pairs, cfg)?;
    let min_delivery_ns = clock.earliest_arrival(0, pairs[0].0) - first_capture;
    let capture = pairs.iter().enumerate().map(|(i, &(d, _))| clock.earliest_arrival(i, d) - min_delivery_ns).collect();
    Ok(CaptureTimes { capture, min_delivery_ns, clock })
}

/// Capture times of a recorded device's samples, each given as (device stamp, arrival, the
/// capture time the recorder stamped with the calibrated constant offset), in arrival order:
/// [`capture_times`] anchored at the first sample's recorded stamp (where the constant offset
/// holds), so a session's calibration need not be read again. The recordings keep the device
/// stamp as each message's publish time and its arrival as its log time.
pub fn recorded_capture_times(device: &str, samples: &[(Nanos, Nanos, Nanos)]) -> Result<CaptureTimes, ClockError> {
    let pairs: Vec<(Nanos, Nanos)> = samples.iter().map(|s| (s.0, s.1)).collect();
    let first = samples.first().ok_or_else(|| ClockError::TooFewSamples { device: device.into(), needed: 1, got: 0 })?;
    let fixed = capture_times(device, &pairs, first.2, &EstimatorConfig::default())?;
    let last = fixed.clock.segments.last().expect("a fit has a segment");
    let worst = samples.iter().zip(&fixed.capture).map(|(s, c)| (s.2 - c).abs()).max().unwrap_or(0);
    tracing::info!(
        device,
        samples = samples.len(),
        steps = fixed.clock.steps(),
        drift_ppm = format!("{:.2}", last.model.drift_ppm()),
        min_delivery_ms = format!("{:.3}", fixed.min_delivery_ns as f64 / 1e6),
        moved_ms = format!("{:.3}", worst as f64 / 1e6),
        "device clock fitted over the recording: capture times moved off the constant offset by up to moved_ms"
    );
    Ok(fixed)
}

#[cfg(test)]
#[path = "clock_tests.rs"]
mod tests;
