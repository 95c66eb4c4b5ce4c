//! The clock estimators against synthetic devices whose true clock is known: drifting, stepped,
//! delivered late, at the simulator's jitter (0.5 ms |normal| over a 4 ms minimum delay).

use super::*;

const S: i64 = 1_000_000_000;
const MS: f64 = 1e6;

/// A deterministic normal source (splitmix64, Box-Muller).
struct Noise(u64);

impl Noise {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn unit(&mut self) -> f64 {
        ((self.next() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        (-2.0 * self.unit().ln()).sqrt() * (std::f64::consts::TAU * self.unit()).cos()
    }
}

/// One synthetic sample: true capture (edge ns), device stamp, arrival.
#[derive(Clone, Copy, Debug)]
struct Sample {
    capture: Nanos,
    device: Nanos,
    arrival: Nanos,
}

const MIN_DELAY: Nanos = 4_000_000;

/// A device at `hz` for `seconds`, its clock `fast_ppm(t)` fast (integrated), starting at
/// `device_at_start`; at `step` (s, new device time) its clock is set to the new time.
fn stream(hz: f64, seconds: f64, fast_ppm: impl Fn(f64) -> f64, device_at_start: Nanos, step: Option<(f64, Nanos)>) -> Vec<Sample> {
    let t0: Nanos = 1_000 * S;
    let mut noise = Noise(7);
    let period = (S as f64 / hz) as i64;
    let (mut device, mut last_t) = (device_at_start as f64, 0.0);
    let mut stepped = false;
    let mut out = Vec::new();
    for k in 0.. {
        let t = (k * period) as f64 / S as f64;
        if t >= seconds {
            break;
        }
        device += (t - last_t) * S as f64 * (1.0 + fast_ppm(t) * 1e-6);
        last_t = t;
        if let Some((_, new)) = step.filter(|s| !stepped && t >= s.0) {
            device = new as f64;
            stepped = true;
        }
        let capture = t0 + k * period;
        let arrival = capture + MIN_DELAY + (0.5 * MS * noise.normal().abs()) as i64;
        out.push(Sample { capture, device: device as i64, arrival });
    }
    out
}

/// The largest online error (model's earliest arrival against the truth) over the samples from
/// `from_s` on that the model holds for, and the estimator at the end.
fn run_online(samples: &[Sample], from_s: f64) -> (f64, ClockEstimator) {
    let mut est = ClockEstimator::new(EstimatorConfig::default());
    let start = samples[0].capture;
    let mut worst: f64 = 0.0;
    for s in samples {
        let pushed = est.push(s.device, s.arrival);
        if pushed == Pushed::Held || ((s.capture - start) as f64) < from_s * S as f64 {
            continue;
        }
        let m = est.model().expect("a model after warm-up");
        worst = worst.max((m.to_edge(s.device) - (s.capture + MIN_DELAY)).abs() as f64);
    }
    (worst, est)
}

#[test]
fn an_hour_at_25_ppm_with_a_replug_at_30_minutes_stays_within_a_millisecond() {
    // The tracker restarts its clock from 0 when re-plugged.
    let samples = stream(120.0, 3600.0, |_| 25.0, 5 * S, Some((1800.0, 0)));
    let (worst, est) = run_online(&samples, 3.0);
    eprintln!("online, 1 h at 25 ppm, re-plugged at 30 min: worst error after 3 s {:.3} ms", worst / MS);
    assert!(worst < MS, "worst error after 3 s: {:.3} ms", worst / MS);
    assert_eq!(est.steps().len(), 1, "{:?}", est.steps());
    let step = est.steps()[0];
    let first_after = samples.iter().position(|s| s.capture - samples[0].capture >= 1800 * S).unwrap();
    assert_eq!(step.sample, first_after);
    // The clock read 5 s + the time since the start (+25 ppm) when it restarted from 0.
    let read = 5e9 + (samples[first_after].capture - samples[0].capture) as f64 * (1.0 + 25e-6);
    assert!((step.set_back_ns as f64 - read).abs() < 2.0 * MS, "{step:?} against {read}");
    let last = samples.last().unwrap();
    let m = est.model().unwrap();
    let end_error = (m.to_edge(last.device) - (last.capture + MIN_DELAY)).abs() as f64;
    assert!(end_error < MS, "{:.3} ms at the end", end_error / MS);
    assert!((m.drift_ppm() + 25.0).abs() < 0.5, "{} ppm", m.drift_ppm());
    // Without the drift the re-plug's offset would be 45 ms off half an hour later.
    let frozen = ClockModel { drift: 0.0, ..m };
    assert!((frozen.to_edge(last.device) - (last.capture + MIN_DELAY)).abs() as f64 > 40.0 * MS);
}

#[test]
fn a_clock_without_drift() {
    let samples = stream(120.0, 600.0, |_| 0.0, -3 * S, None);
    let (worst, est) = run_online(&samples, 1.0);
    assert!(worst < 0.1 * MS, "{:.3} ms", worst / MS);
    assert!(est.steps().is_empty());
    assert!(est.model().unwrap().drift_ppm().abs() < 0.2, "{}", est.model().unwrap().drift_ppm());
}

#[test]
fn a_slow_clock_at_minus_40_ppm() {
    let samples = stream(60.0, 1200.0, |_| -40.0, 77 * S, None);
    let (worst, est) = run_online(&samples, 3.0);
    assert!(worst < MS, "{:.3} ms", worst / MS);
    assert!(est.steps().is_empty());
    assert!((est.model().unwrap().drift_ppm() - 40.0).abs() < 0.5, "{}", est.model().unwrap().drift_ppm());
}

#[test]
fn a_clock_set_forward_is_a_step() {
    let samples = stream(120.0, 120.0, |_| 25.0, 5 * S, Some((60.0, 5 * S + 62 * S + 1_500_000)));
    let (worst, est) = run_online(&samples, 3.0);
    assert!(worst < MS, "{:.3} ms", worst / MS);
    assert_eq!(est.steps().len(), 1);
    // Set to 2 s past its reading at 60 s, one sample period before the first sample on the new clock.
    let expected = -2.0e9 + (samples[1].capture - samples[0].capture) as f64;
    assert!((est.steps()[0].set_back_ns as f64 - expected).abs() < 2.0 * MS, "{:?}", est.steps());
}

#[test]
fn a_stalled_link_is_late_delivery_not_a_step() {
    let mut samples = stream(120.0, 90.0, |_| 25.0, 5 * S, None);
    // 300 ms without deliveries at 30 s, then the held samples arrive together, 0.1 ms apart.
    let stall = samples[0].capture + 30 * S;
    let mut burst = 0;
    for s in samples.iter_mut().filter(|s| s.capture >= stall && s.capture < stall + 300_000_000) {
        s.arrival = stall + 300_000_000 + MIN_DELAY + burst * 100_000;
        burst += 1;
    }
    let (_, est) = run_online(&samples, 3.0);
    assert!(est.steps().is_empty(), "{:?}", est.steps());
    let last = samples.last().unwrap();
    assert!((est.model().unwrap().to_edge(last.device) - (last.capture + MIN_DELAY)).abs() < 1_000_000);
}

#[test]
fn too_few_samples_give_no_model() {
    let mut est = ClockEstimator::new(EstimatorConfig::default());
    assert_eq!(est.model(), None);
    for s in stream(120.0, 1.0, |_| 25.0, 0, None).iter().take(7) {
        est.push(s.device, s.arrival);
    }
    assert_eq!(est.model(), None, "7 samples of the 8 needed");
    let err = fit_recording("tracker", &[], &EstimatorConfig::default()).unwrap_err();
    assert_eq!(err, ClockError::TooFewSamples { device: "tracker".into(), needed: 1, got: 0 });
    assert!(err.to_string().starts_with("tracker: 0 "), "{err}");
}

#[test]
fn the_offline_fit_splits_at_the_replug_and_gives_capture_times_within_a_millisecond() {
    let samples = stream(120.0, 3600.0, |_| 25.0, 5 * S, Some((1800.0, 0)));
    let pairs: Vec<(Nanos, Nanos)> = samples.iter().map(|s| (s.device, s.arrival)).collect();
    let cfg = EstimatorConfig::default();
    let clock = fit_recording("tracker", &pairs, &cfg).unwrap();
    assert_eq!(clock.steps(), 1);
    let after = samples.iter().position(|s| s.capture - samples[0].capture >= 1800 * S).unwrap();
    assert_eq!(clock.segments[1].first_sample, after);
    for seg in &clock.segments {
        assert!((seg.model.drift_ppm() + 25.0).abs() < 0.1, "{}", seg.model.drift_ppm());
    }
    // The first sample's capture time by the calibrated offset anchors the delivery delay.
    let first_capture = samples[0].capture;
    let fixed = capture_times("tracker", &pairs, first_capture, &cfg).unwrap();
    assert!((fixed.min_delivery_ns - MIN_DELAY).abs() < 100_000, "{}", fixed.min_delivery_ns);
    let worst = samples.iter().zip(&fixed.capture).map(|(s, c)| (c - s.capture).abs()).max().unwrap();
    eprintln!("offline, 1 h at 25 ppm, re-plugged at 30 min: worst capture error {:.3} ms", worst as f64 / MS);
    assert!((worst as f64) < MS, "{:.3} ms", worst as f64 / MS);
    // The constant offset of the first sample, as the recorder stamps: 45 ms off by the re-plug.
    let offset = samples[0].device - first_capture;
    let before = &samples[after - 1];
    assert!(((before.device - offset) - before.capture) as f64 > 40.0 * MS);
}

#[test]
fn the_offline_pieces_follow_a_wandering_drift() {
    // 25 +- 3 ppm with a 20-minute period: one line over the hour is off by about a millisecond.
    let wander = |t: f64| 25.0 + 3.0 * (std::f64::consts::TAU * t / 1200.0).sin();
    let samples = stream(120.0, 3600.0, wander, 5 * S, None);
    let pairs: Vec<(Nanos, Nanos)> = samples.iter().map(|s| (s.device, s.arrival)).collect();
    let clock = fit_recording("tracker", &pairs, &EstimatorConfig::default()).unwrap();
    let err = |f: &dyn Fn(usize, Nanos) -> Nanos| {
        samples.iter().enumerate().map(|(i, s)| (f(i, s.device) - (s.capture + MIN_DELAY)).abs()).max().unwrap() as f64
    };
    let pieces = err(&|i, d| clock.earliest_arrival(i, d));
    let line = err(&|_, d| clock.segments[0].model.to_edge(d));
    assert!(pieces < 0.2 * MS, "pieces {:.3} ms", pieces / MS);
    assert!(line > 0.5 * MS, "one line {:.3} ms", line / MS);
    let (online, _) = run_online(&samples, 3.0);
    assert!(online < 0.2 * MS, "online {:.3} ms", online / MS);
}

#[test]
fn the_identity_and_the_inverse() {
    assert_eq!(ClockModel::identity().to_edge(123_456_789), 123_456_789);
    let m = ClockModel { device_ref: 5 * S, offset: 1_000 * S, drift: -25e-6 };
    for d in [5 * S, 65 * S, 3_605 * S, -7] {
        assert!((m.to_device(m.to_edge(d)) - d).abs() <= 1);
    }
    assert_eq!(m.to_edge(3_605 * S), 1_000 * S + 3_600 * S - 90_000_000);
    assert_eq!(m.earlier_by(4_000_000).to_edge(5 * S), 1_000 * S - 4_000_000);
}
