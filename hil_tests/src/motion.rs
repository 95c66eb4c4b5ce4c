//! Freehand probe motion: the five scan patterns of the paper (linear, C, S, zigzag, back and
//! forth) at 5-20 mm/s over 80-200 mm paths along the forearm, with probe tilt and rocking, hand
//! tremor and varying contact pressure. `T_board_probe(t)` is a smooth closed form, so it can be
//! evaluated at any instant: every rolling-shutter row, every exposure sample, every device stamp.

use std::f64::consts::{PI, TAU};

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::phantom::Phantom;
use crate::rng::Rng;

/// The scan patterns.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, clap::ValueEnum, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Pattern {
    Linear,
    C,
    S,
    Zigzag,
    Backforth,
    /// Calibration: the probe held still in many poses above the board, moved between them
    /// (intrinsics, hand-eye, camera to camera).
    #[value(name = "board-sweep")]
    #[serde(rename = "board-sweep")]
    BoardSweep,
    /// Calibration: a bead in water imaged from many poses, held still in each (image to probe).
    #[value(name = "target-scan")]
    #[serde(rename = "target-scan")]
    TargetScan,
    /// Calibration: an N-wire phantom in water imaged across its wires from many poses, held
    /// still in each (image to probe as PLUS's fCal does it).
    #[value(name = "nwire-scan")]
    #[serde(rename = "nwire-scan")]
    NwireScan,
}

impl Pattern {
    pub const ALL: [Pattern; 5] = [Pattern::Linear, Pattern::C, Pattern::S, Pattern::Zigzag, Pattern::Backforth];
    pub fn name(self) -> &'static str {
        match self {
            Pattern::Linear => "linear",
            Pattern::C => "c",
            Pattern::S => "s",
            Pattern::Zigzag => "zigzag",
            Pattern::Backforth => "backforth",
            Pattern::BoardSweep => "board-sweep",
            Pattern::TargetScan => "target-scan",
            Pattern::NwireScan => "nwire-scan",
        }
    }

    /// The calibration sweeps, whose motion is a list of still poses.
    pub fn is_calibration(self) -> bool {
        matches!(self, Pattern::BoardSweep | Pattern::TargetScan | Pattern::NwireScan)
    }
}

#[derive(Clone, Copy, Debug)]
struct Wave {
    amp: f64,
    freq_hz: f64,
    phase: f64,
}

impl Wave {
    fn at(&self, t: f64) -> f64 {
        self.amp * (TAU * self.freq_hz * t + self.phase).sin()
    }
}

/// A sampled-free description of one scan.
#[derive(Clone, Debug)]
pub struct Trajectory {
    pub pattern: Pattern,
    /// Path length, mm, and mean probe speed, mm/s.
    pub path_mm: f64,
    pub speed_mm_s: f64,
    start: [f64; 2],
    lateral_amp: f64,
    speed_wave: Wave,
    yaw0: f64,
    tilt0: f64,
    rock0: f64,
    tilt: Wave,
    rock: Wave,
    press: Wave,
    tremor_t: [[Wave; 3]; 3],
    tremor_r: [[Wave; 2]; 3],
    phantom: Phantom,
    /// Calibration sweeps: still poses instead of a scan.
    keys: Option<Keyframes>,
}

/// Still poses, each held for `hold_s` and left for the next over `move_s` (smooth in position
/// and orientation, at rest at both ends of every move).
#[derive(Clone, Debug)]
pub struct Keyframes {
    pub poses: Vec<Isometry3<f64>>,
    pub hold_s: f64,
    pub move_s: f64,
}

impl Keyframes {
    pub fn pose_at(&self, t: f64) -> Isometry3<f64> {
        let period = self.hold_s + self.move_s;
        let k = (t.max(0.0) / period).floor() as usize;
        let last = self.poses.len() - 1;
        if k >= last {
            return self.poses[last];
        }
        let into = t - k as f64 * period - self.hold_s;
        if into <= 0.0 {
            return self.poses[k];
        }
        let s = (into / self.move_s).min(1.0);
        let w = s * s * (3.0 - 2.0 * s);
        let (a, b) = (&self.poses[k], &self.poses[k + 1]);
        let p = a.translation.vector.lerp(&b.translation.vector, w);
        Isometry3::from_parts(Translation3::from(p), a.rotation.slerp(&b.rotation, w))
    }

    /// Start and end (s) of every hold.
    pub fn holds(&self) -> Vec<(f64, f64)> {
        let period = self.hold_s + self.move_s;
        (0..self.poses.len()).map(|k| (k as f64 * period, k as f64 * period + self.hold_s)).collect()
    }
}

impl Trajectory {
    /// A calibration sweep through `keys`.
    pub fn keyframed(pattern: Pattern, seed: u64, phantom: &Phantom, keys: Keyframes) -> Self {
        let mut t = Trajectory::new(Pattern::Linear, seed, phantom);
        t.pattern = pattern;
        t.path_mm = keys.poses.windows(2).map(|w| (w[1].translation.vector - w[0].translation.vector).norm()).sum();
        t.speed_mm_s = t.path_mm / (keys.poses.len() as f64 * (keys.hold_s + keys.move_s));
        t.keys = Some(keys);
        t
    }

    pub fn new(pattern: Pattern, seed: u64, phantom: &Phantom) -> Self {
        let mut r = Rng::new(seed, 0x4d4f_5449_4f4e);
        let path_mm = r.range(80.0, 200.0);
        let speed_mm_s = r.range(5.0, 20.0);
        let centre_x = phantom.arm_centre[0] + r.range(-30.0, 30.0);
        let centre_y = phantom.arm_centre[1] + r.range(-2.0, 2.0);
        let lateral_amp = match pattern {
            Pattern::C => (0.1 * path_mm).min(12.0) * if r.uniform() < 0.5 { -1.0 } else { 1.0 },
            Pattern::S => (0.07 * path_mm).min(9.0),
            Pattern::Zigzag => 5.0,
            _ => 0.0,
        };
        let mut wave = |amp: f64, lo: f64, hi: f64| Wave { amp, freq_hz: r.range(lo, hi), phase: r.range(0.0, TAU) };
        let speed_wave = wave(0.15, 0.1, 0.2);
        let tilt = wave(4.0f64.to_radians(), 0.15, 0.3);
        let rock = wave(3.0f64.to_radians(), 0.25, 0.45);
        let press = wave(0.5, 0.3, 0.7);
        // Physiological tremor: 7-12 Hz, a tenth of a millimetre and a few hundredths of a degree.
        let tremor_t = [[(); 3]; 3].map(|a| a.map(|_| wave(0.06, 7.0, 12.0)));
        let tremor_r = [[(); 2]; 3].map(|a| a.map(|_| wave(0.04f64.to_radians(), 7.0, 12.0)));
        Trajectory {
            pattern,
            path_mm,
            speed_mm_s,
            start: [centre_x - path_mm / 2.0, centre_y],
            lateral_amp,
            speed_wave,
            yaw0: r.range(-6.0, 6.0).to_radians(),
            tilt0: r.range(-5.0, 5.0).to_radians(),
            rock0: r.range(-3.0, 3.0).to_radians(),
            tilt,
            rock,
            press,
            tremor_t,
            tremor_r,
            phantom: phantom.clone(),
            keys: None,
        }
    }

    /// Traversals of the path completed at time t (s), with the speed varying about its mean.
    fn traversals(&self, t: f64) -> f64 {
        let w = &self.speed_wave;
        let wobble = -w.amp / (TAU * w.freq_hz) * ((TAU * w.freq_hz * t + w.phase).cos() - w.phase.cos());
        self.speed_mm_s * (t + wobble) / self.path_mm
    }

    /// Position along the path in [0, 1] (smooth ping-pong: rest at each end, then back).
    fn progress(&self, t: f64) -> f64 {
        match self.pattern {
            Pattern::Backforth => {
                // A slow sweep with short strokes back and forth on top of it.
                let stroke_mm = 10.0;
                let slow = 0.5 * (1.0 - (PI * self.traversals(t) / 3.0).cos());
                let freq = self.speed_mm_s / (4.0 * stroke_mm);
                slow + stroke_mm / self.path_mm * (TAU * freq * t).sin()
            }
            _ => 0.5 * (1.0 - (PI * self.traversals(t)).cos()),
        }
    }

    fn path_point(&self, s: f64) -> [f64; 2] {
        let a = self.lateral_amp;
        let dy = match self.pattern {
            Pattern::Linear | Pattern::Backforth | Pattern::BoardSweep | Pattern::TargetScan | Pattern::NwireScan => 0.0,
            Pattern::C => a * (1.0 - (2.0 * s - 1.0).powi(2)),
            Pattern::S => a * (TAU * s).sin(),
            Pattern::Zigzag => a * 2.0 / PI * (0.985 * (TAU * 3.0 * s).sin()).asin(),
        };
        [self.start[0] + self.path_mm * s, self.start[1] + dy]
    }

    /// `T_board_probe` at `t` seconds after the session start.
    pub fn pose_at(&self, t: f64) -> Isometry3<f64> {
        if let Some(keys) = &self.keys {
            return keys.pose_at(t);
        }
        let s = self.progress(t);
        let [x, y] = self.path_point(s);
        let [x2, y2] = self.path_point(s + 1e-4);
        let tangent = (y2 - y).atan2(x2 - x);
        let mut tr = [0.0; 3];
        for (k, waves) in self.tremor_t.iter().enumerate() {
            tr[k] = waves.iter().map(|w| w.at(t)).sum();
        }
        let mut rot = [0.0; 3];
        for (k, waves) in self.tremor_r.iter().enumerate() {
            rot[k] = waves.iter().map(|w| w.at(t)).sum();
        }
        // The face rests on the skin, pressed in by about a millimetre.
        let z = self.phantom.skin_z(y) + 1.0 + self.press.at(t);
        let (_, slope) = self.phantom.skin_slope(y);
        let yaw = PI / 2.0 + self.yaw0 + 0.3 * tangent + rot[2];
        // Tilt about the array (probe x) fans the plane along the arm; rocking (probe y) follows
        // the skin's slope across it.
        let tilt = self.tilt0 + self.tilt.at(t) + rot[0];
        let rock = self.rock0 + self.rock.at(t) + 0.5 * slope.atan() + rot[1];
        let r = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), tilt)
            * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), rock);
        Isometry3::from_parts(Translation3::new(x + tr[0], y + tr[1], z + tr[2]), r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patterns_move_at_freehand_speeds_over_their_paths() {
        let phantom = Phantom::new(3);
        for pattern in Pattern::ALL {
            for seed in 0..4 {
                let tr = Trajectory::new(pattern, seed, &phantom);
                assert!((80.0..200.0).contains(&tr.path_mm) && (5.0..20.0).contains(&tr.speed_mm_s));
                let dt = 1.0 / 30.0;
                let mut len = 0.0;
                let mut prev = tr.pose_at(0.0);
                let mut xs = (f64::MAX, f64::MIN);
                for i in 1..=900 {
                    let p = tr.pose_at(i as f64 * dt);
                    len += (p.translation.vector - prev.translation.vector).norm();
                    xs = (xs.0.min(p.translation.x), xs.1.max(p.translation.x));
                    prev = p;
                }
                let mean_speed = len / 30.0;
                assert!(
                    mean_speed > 0.6 * tr.speed_mm_s && mean_speed < 2.0 * tr.speed_mm_s,
                    "{pattern:?} {seed}: {mean_speed} vs {}",
                    tr.speed_mm_s
                );
                // Probe axis points into the board (down into the arm).
                let axis = prev.rotation * Vector3::z();
                assert!(axis.z > 0.9);
            }
        }
    }

    #[test]
    fn pose_is_smooth_and_deterministic() {
        let phantom = Phantom::new(1);
        let a = Trajectory::new(Pattern::S, 9, &phantom);
        let b = Trajectory::new(Pattern::S, 9, &phantom);
        assert_eq!(a.pose_at(3.3), b.pose_at(3.3));
        let p0 = a.pose_at(10.0);
        let p1 = a.pose_at(10.0 + 1e-4);
        assert!((p1.translation.vector - p0.translation.vector).norm() < 0.01);
    }
}
