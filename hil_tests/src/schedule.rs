//! When each device captures, how it stamps, which frames it drops and when they reach the
//! recorder. Stamps follow the real devices: a UVC camera stamps the start of exposure on the
//! monotonic clock (with a small offset and jitter), the frame grabber stamps arrival (the B-mode
//! frame is tens of ms old by then), the optical tracker stamps on its own drifting clock.

use serde::{Deserialize, Serialize};

use crate::motion::Pattern;
use crate::realism::{burst_dropped, level_at, normal_at, stepped_level, Realism};
use crate::rig::DeviceTiming;
use crate::rng::{hash, unit, Rng};
use crate::NS;

/// Everything that defines one simulated session.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SimConfig {
    pub pattern: Pattern,
    pub seed: u64,
    pub duration_s: f64,
    pub cam_fps: f64,
    pub us_fps: f64,
    pub tracker_hz: f64,
    /// Probability that a device loses a frame.
    pub drop_rate: f64,
    /// Samples per pixel (anti-aliasing and motion blur): 1, 4, 16 or 64.
    pub samples: usize,
    pub sensor_noise: bool,
    /// The scanning hand over the probe.
    pub hand: bool,
    pub jpeg_quality: i32,
    /// 1-sigma position noise of the optical tracker, mm.
    pub tracker_noise_mm: f64,
    /// A holder built to tolerance (`sweeps::perturbed_holder` of this seed): rendered with its
    /// true calibration; the design's is attached (an uncalibrated holder) unless
    /// `attach_calibration` or `attach_truth` says otherwise.
    #[serde(default)]
    pub holder_seed: Option<u64>,
    /// How wrong the attached latency offsets are, ms (left, right, ultrasound, tracker): each
    /// stream's recorded stamps are this much later than its samples.
    #[serde(default)]
    pub latency_error_ms: [f64; 4],
    /// The board sweep's largest tilt each way, degrees.
    #[serde(default = "default_sweep_tilt")]
    pub sweep_tilt_deg: f64,
    /// The calibration attached instead of the design's: a holder's calibration as
    /// `sonotrack-calib` estimated it.
    #[serde(skip)]
    pub attach_calibration: Option<sonotrack_shared::calibration::Calibration>,
    /// Attach the holder's true calibration (one calibrated perfectly) instead of the design's.
    #[serde(default)]
    pub attach_truth: bool,
    /// The error sources of a real scan (`realism`): none in the ideal profile.
    #[serde(default)]
    pub realism: Realism,
    /// The optical tracker re-plugged this many seconds into the session: it delivers nothing for
    /// [`TRACKER_REPLUG_NS`], and its clock restarts from 0 at the re-plug (still drifting). A
    /// recorder stamping with a constant offset is then off by the whole time before it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tracker_clock_step_at_s: Option<f64>,
}

/// How long a re-plugged tracker is away, ns.
pub const TRACKER_REPLUG_NS: i64 = 300_000_000;

fn default_sweep_tilt() -> f64 {
    30.0
}

impl SimConfig {
    pub fn new(pattern: Pattern, seed: u64, duration_s: f64) -> Self {
        SimConfig {
            pattern,
            seed,
            duration_s,
            cam_fps: 30.0,
            us_fps: 30.0,
            tracker_hz: 120.0,
            drop_rate: 0.005,
            samples: 4,
            sensor_noise: true,
            hand: true,
            jpeg_quality: 85,
            tracker_noise_mm: 0.15,
            holder_seed: None,
            latency_error_ms: [0.0; 4],
            sweep_tilt_deg: default_sweep_tilt(),
            attach_calibration: None,
            attach_truth: false,
            realism: Realism::ideal(),
            tracker_clock_step_at_s: None,
        }
    }

    /// The same session with the error sources of `realism` (its MJPEG quality among them).
    pub fn with_realism(mut self, realism: Realism) -> Self {
        self.jpeg_quality = realism.optics.as_ref().map_or(85, |o| o.jpeg_quality);
        self.realism = realism;
        self
    }
}

/// One camera frame.
#[derive(Clone, Debug)]
pub struct CameraEvent {
    pub camera: usize,
    pub sequence: u32,
    /// True start of exposure of row 0 (monotonic ns).
    pub exposure_start: i64,
    pub exposure_ns: i64,
    /// Brightness relative to nominal (exposure drift and light).
    pub gain: f64,
    /// The V4L2 stamp.
    pub stamp: i64,
    /// Arrival at the recorder.
    pub log_time: i64,
    pub dropped: bool,
}

/// One B-mode frame.
#[derive(Clone, Debug)]
pub struct UsEvent {
    pub sequence: u32,
    pub capture: i64,
    /// The grabber's arrival stamp.
    pub stamp: i64,
    pub log_time: i64,
    pub dropped: bool,
}

/// One optical-tracker sample.
#[derive(Clone, Debug)]
pub struct TrackerEvent {
    pub sequence: u32,
    pub capture: i64,
    /// On the tracker's own clock.
    pub device_stamp: i64,
    pub log_time: i64,
    pub dropped: bool,
}

#[derive(Clone, Debug)]
pub struct Schedule {
    pub cameras: [Vec<CameraEvent>; 2],
    pub us: Vec<UsEvent>,
    pub tracker: Vec<TrackerEvent>,
}

fn dropped(seed: u64, stream: u64, k: u64, rate: f64) -> bool {
    unit(hash(&[seed, 0xd209, stream, k])) < rate
}

/// Plans every frame of a session that starts at `t0` (monotonic ns).
pub fn plan(cfg: &SimConfig, timing: &DeviceTiming, t0: i64, line_time_ns: i64, height: u32) -> Schedule {
    let mut r = Rng::new(cfg.seed, 0x5343_4845);
    let end = t0 + (cfg.duration_s * NS as f64) as i64;
    let clocks = cfg.realism.clocks.as_ref();
    let optics = cfg.realism.optics.as_ref();
    let nominal_exposure_ns = optics.map_or(10.0e6, |o| o.exposure_ms * 1e6);
    let bursts = |stream: u64, frames: usize, fps: f64| {
        clocks.map_or(vec![false; frames], |c| burst_dropped(cfg.seed, stream, frames, fps, c.bursts_per_min, c.burst_frames))
    };
    let cameras = [0usize, 1].map(|cam| {
        // Free-running cameras: each its own phase and a slightly different crystal.
        let phase = r.range(0.0, 1.0 / cfg.cam_fps) * NS as f64;
        let ppm = r.range(-40.0, 40.0);
        let drift_phase = r.range(0.0, std::f64::consts::TAU);
        let period = NS as f64 / cfg.cam_fps * (1.0 + ppm * 1e-6);
        let steps = optics.map(|o| stepped_level(cfg.seed, 0x4145_0000 + cam as u64, o.exposure_step_s, o.exposure_step, cfg.duration_s));
        let frames = (cfg.duration_s * cfg.cam_fps).ceil() as usize + 2;
        let burst = bursts(cam as u64, frames, cfg.cam_fps);
        let mut out = Vec::new();
        for k in 0.. {
            let irregular = clocks.map_or(0.0, |c| c.interval_jitter_ns as f64 * normal_at(&[cfg.seed, 0x4956, cam as u64, k]));
            let start = t0 + (phase + k as f64 * period + irregular) as i64;
            if start >= end {
                break;
            }
            let t = (start - t0) as f64 / NS as f64;
            // Auto-exposure follows the light slowly, and a webcam's steps now and then.
            let ae = 1.0 + 0.15 * (std::f64::consts::TAU * t / 17.0 + drift_phase).sin();
            let exposure_ns = (nominal_exposure_ns * ae) as i64;
            let light = 1.0 + 0.05 * (std::f64::consts::TAU * t / 41.0 + 2.0 * drift_phase).sin();
            let step = steps.as_ref().map_or(1.0, |s| level_at(s, t));
            let gain = exposure_ns as f64 / nominal_exposure_ns * light * step;
            let jitter = timing.cam_stamp_jitter_ns as f64 * r.normal();
            let extra_jitter = clocks.map_or(0.0, |c| c.stamp_jitter_ns as f64 * normal_at(&[cfg.seed, 0x534a, cam as u64, k]));
            let readout_end = start + line_time_ns * (height as i64 - 1) + exposure_ns;
            out.push(CameraEvent {
                camera: cam,
                sequence: k as u32,
                exposure_start: start,
                exposure_ns,
                gain,
                stamp: start + timing.cam_stamp_offset_ns[cam] + jitter as i64 + extra_jitter as i64,
                log_time: readout_end + timing.cam_delivery_ns + (1.0e6 * r.normal().abs()) as i64,
                dropped: dropped(cfg.seed, cam as u64, k, cfg.drop_rate) || burst.get(k as usize).copied().unwrap_or(false),
            });
        }
        out
    });
    let us_phase = r.range(0.0, 1.0 / cfg.us_fps) * NS as f64;
    let us_period = NS as f64 / cfg.us_fps * (1.0 + r.range(-50.0, 50.0) * 1e-6);
    let us_burst = bursts(2, (cfg.duration_s * cfg.us_fps).ceil() as usize + 2, cfg.us_fps);
    let mut us = Vec::new();
    for k in 0.. {
        let capture = t0 + (us_phase + k as f64 * us_period) as i64;
        if capture >= end {
            break;
        }
        let stamp = capture + timing.us_latency_ns + (timing.us_jitter_ns as f64 * r.normal()) as i64;
        let lost = dropped(cfg.seed, 2, k, cfg.drop_rate) || us_burst.get(k as usize).copied().unwrap_or(false);
        us.push(UsEvent { sequence: k as u32, capture, stamp, log_time: stamp + 300_000, dropped: lost });
    }
    let tr_phase = r.range(0.0, 1.0 / cfg.tracker_hz) * NS as f64;
    let replug = cfg.tracker_clock_step_at_s.map(|s| t0 + (s * NS as f64) as i64);
    let tracker_rate = 1.0 + timing.tracker_drift_ppm * 1e-6;
    let mut tracker = Vec::new();
    for k in 0.. {
        let capture = t0 + (tr_phase + k as f64 * NS as f64 / cfg.tracker_hz) as i64;
        if capture >= end {
            break;
        }
        let device_stamp = match replug {
            Some(at) if capture >= at => ((capture - at) as f64 * tracker_rate) as i64,
            _ => timing.tracker_at_t0_ns + ((capture - t0) as f64 * tracker_rate) as i64,
        };
        let away = replug.is_some_and(|at| capture >= at && capture < at + TRACKER_REPLUG_NS);
        tracker.push(TrackerEvent {
            sequence: k as u32,
            capture,
            device_stamp,
            log_time: capture + timing.tracker_delivery_ns + (0.5e6 * r.normal().abs()) as i64,
            dropped: dropped(cfg.seed, 3, k, cfg.drop_rate) || away,
        });
    }
    Schedule { cameras, us, tracker }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thirty_seconds_at_thirty_fps() {
        let cfg = SimConfig::new(Pattern::Linear, 4, 30.0);
        let s = plan(&cfg, &DeviceTiming::default(), 1_000 * NS, 52_000, 480);
        for c in &s.cameras {
            assert!((899..=901).contains(&c.len()), "{}", c.len());
            // Stamps are start of exposure plus the driver's offset; arrival follows readout.
            assert!(c.iter().all(|e| e.log_time > e.exposure_start + 25_000_000 && e.stamp > e.exposure_start));
        }
        assert!((899..=901).contains(&s.us.len()));
        assert!((3599..=3601).contains(&s.tracker.len()));
        assert!(s.us.iter().all(|e| (e.stamp - e.capture - 83_000_000).abs() < 5_000_000));
        let drops: usize = s.cameras.iter().flatten().filter(|e| e.dropped).count();
        assert!(drops > 0 && drops < 30, "{drops}");
        let replugged =
            plan(&SimConfig { tracker_clock_step_at_s: Some(10.0), ..cfg.clone() }, &DeviceTiming::default(), 1_000 * NS, 52_000, 480);
        let at = 1_010 * NS;
        for (a, b) in s.tracker.iter().zip(&replugged.tracker) {
            // Only the tracker's clock and its samples while away change.
            assert_eq!((a.capture, a.log_time), (b.capture, b.log_time));
            if a.capture < at {
                assert_eq!((a.device_stamp, a.dropped), (b.device_stamp, b.dropped));
            } else {
                assert_eq!(b.device_stamp, ((b.capture - at) as f64 * (1.0 + 25e-6)) as i64);
                assert!(b.dropped || b.capture >= at + TRACKER_REPLUG_NS);
            }
        }
        assert_eq!(s.cameras[0].len(), replugged.cameras[0].len());
        // Unset, the option leaves the ground truth's config as it was.
        assert!(!toml::to_string(&cfg).unwrap().contains("tracker_clock_step"));
        assert!(toml::to_string(&SimConfig { tracker_clock_step_at_s: Some(10.0), ..cfg.clone() }).unwrap().contains("tracker_clock_step"));
        let cfg10 = SimConfig { us_fps: 10.0, ..cfg };
        assert!((299..=301).contains(&plan(&cfg10, &DeviceTiming::default(), 0, 52_000, 480).us.len()));
    }
}
