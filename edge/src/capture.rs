//! V4L2 sources: what a camera or frame grabber offers, which mode the edge takes, what the
//! driver's buffer stamps mean, how dropped frames show, and at what rate frames come.
//!
//! The decisions are pure functions over what the driver reports ([`choose_mode`],
//! [`check_applied`], [`exposure_start_ns`], [`SequenceGaps`], [`FrameRateMeter`]), so they are
//! tested without a device; [`V4l2Device`] is the thin adapter over the `v4l` crate that asks the driver.
//!
//! Frame rates. A camera takes 30 fps where it offers it and otherwise the fastest rate it has
//! (a calibration camera at 15 fps just works); the capture node logs and reports the mode the
//! driver applied (`set_params`' frame interval). No node downstream assumes a rate: each
//! measures it from the stamps of the frames it receives ([`FrameRateMeter`]: the median
//! frame interval over the first frames, a dropped frame's interval divided by the frames it
//! spans), and builds its timing (the fuser's pairing tolerance and gap limits, the refinement's
//! lag) once it knows it, holding its inputs until then (5 frames for a standard rate, 16 for
//! any other). So live the rate is the one the device delivers (a webcam slower than its mode,
//! auto-exposure in dim light, is timed as it delivers; the capture node warns of it), and in a
//! replay it is the recording's own, with nothing on the bus to keep in step.

use std::path::{Path, PathBuf};

use sonotrack_shared::Nanos;
use v4l::video::Capture;

/// One mode a device offers: pixel format, size, frame rate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mode {
    pub fourcc: [u8; 4],
    pub width: u32,
    pub height: u32,
    pub fps: f64,
}

impl std::fmt::Display for Mode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} {}x{} at {:.0} fps", String::from_utf8_lossy(&self.fourcc), self.width, self.height, self.fps)
    }
}

/// What the device is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// A tracking camera: 640x480, 30 fps or else its fastest rate (at least
    /// [`MIN_CAMERA_FPS`]), MJPG preferred (USB 2 bandwidth), YUYV or GREY.
    Camera,
    /// The ultrasound machine's video: 1920x1080 or 1280x720 at 60 or 30 fps.
    Grabber,
}

/// A device that cannot be used as asked, naming it.
#[derive(Debug, thiserror::Error)]
pub enum CaptureError {
    #[error("{device}: {source}")]
    Io { device: String, source: std::io::Error },
    #[error("{device}: offers no mode a {role:?} can use (wanted {wanted}); it offers: {offered}")]
    NoUsableMode { device: String, role: Role, wanted: &'static str, offered: String },
    #[error("{device}: asked for {asked}, the driver applied {applied}")]
    NotApplied { device: String, asked: Mode, applied: Mode },
    #[error("{device}: streams {width}x{height} but the calibration's {field} is {expected_width}x{expected_height}")]
    CalibrationMismatch { device: String, width: u32, height: u32, field: String, expected_width: u32, expected_height: u32 },
}

const FPS_TOLERANCE: f64 = 0.5;

/// The slowest camera rate tracking takes: below it the hand's motion between frames is more than
/// the fusion's velocity prior and the US frames' interpolation bridge.
pub const MIN_CAMERA_FPS: f64 = 10.0;

/// The mode to take from what the device offers.
pub fn choose_mode(device: &str, role: Role, offered: &[Mode]) -> Result<Mode, CaptureError> {
    let near = |fps: f64, want: f64| (fps - want).abs() <= FPS_TOLERANCE;
    let rank = |m: &Mode| -> Option<(u32, u32, u32)> {
        match role {
            Role::Camera => {
                let format = [*b"MJPG", *b"YUYV", *b"GREY"].iter().position(|f| *f == m.fourcc)? as u32;
                // 30 fps first; else the fastest offered (in mHz, slowest last), any format.
                let rate = if near(m.fps, 30.0) { 0 } else { u32::MAX - (m.fps * 1e3) as u32 };
                (m.width == 640 && m.height == 480 && m.fps + FPS_TOLERANCE >= MIN_CAMERA_FPS).then_some((rate, format, 0))
            }
            Role::Grabber => {
                let size = [(1920, 1080), (1280, 720)].iter().position(|s| *s == (m.width, m.height))? as u32;
                let rate = [60.0, 30.0].iter().position(|f| near(m.fps, *f))? as u32;
                // Uncompressed first: the luma is there without a decoder.
                let format = [*b"YUYV", *b"GREY", *b"MJPG"].iter().position(|f| *f == m.fourcc)? as u32;
                Some((size, rate, format))
            }
        }
    };
    offered.iter().filter_map(|m| rank(m).map(|r| (r, *m))).min_by_key(|(r, _)| *r).map(|(_, m)| m).ok_or_else(|| {
        CaptureError::NoUsableMode {
            device: device.to_string(),
            role,
            wanted: match role {
                Role::Camera => "MJPG, YUYV or GREY at 640x480, at least 10 fps",
                Role::Grabber => "YUYV, GREY or MJPG at 1920x1080 or 1280x720, 60 or 30 fps",
            },
            offered: if offered.is_empty() {
                "nothing".into()
            } else {
                offered.iter().map(|m| m.to_string()).collect::<Vec<_>>().join("; ")
            },
        }
    })
}

/// The driver may adjust what it was asked for: the stream is only usable as asked, and (for a
/// camera) at the calibrated size.
pub fn check_applied(device: &str, asked: &Mode, applied: &Mode, calibrated: Option<(&str, u32, u32)>) -> Result<(), CaptureError> {
    if applied.fourcc != asked.fourcc
        || applied.width != asked.width
        || applied.height != asked.height
        || (applied.fps - asked.fps).abs() > FPS_TOLERANCE
    {
        return Err(CaptureError::NotApplied { device: device.to_string(), asked: *asked, applied: *applied });
    }
    if let Some((field, w, h)) = calibrated {
        if (applied.width, applied.height) != (w, h) {
            return Err(CaptureError::CalibrationMismatch {
                device: device.to_string(),
                width: applied.width,
                height: applied.height,
                field: field.to_string(),
                expected_width: w,
                expected_height: h,
            });
        }
    }
    Ok(())
}

/// Start of exposure of row 0 from a buffer's stamp (CLOCK_MONOTONIC ns). The driver says in the
/// buffer flags whether it stamped the start of exposure or the end of the frame; from the end,
/// the frame's readout and one exposure come off.
pub fn exposure_start_ns(stamp_ns: Nanos, buffer_flags: u32, readout_ns: Nanos, exposure_ns: Nanos) -> Nanos {
    if buffer_flags & v4l::buffer::Flags::TSTAMP_SRC_MASK.bits() == v4l::buffer::Flags::TSTAMP_SRC_SOE.bits() {
        stamp_ns
    } else {
        stamp_ns - readout_ns - exposure_ns
    }
}

/// Counts frames the driver dropped from gaps in its buffer sequence numbers (which wrap).
#[derive(Clone, Copy, Debug, Default)]
pub struct SequenceGaps {
    last: Option<u32>,
    pub dropped: u64,
}

impl SequenceGaps {
    /// Takes a buffer's sequence number; the frames lost just before it.
    pub fn observe(&mut self, sequence: u32) -> u64 {
        let gap = match self.last {
            Some(last) => sequence.wrapping_sub(last).wrapping_sub(1) as u64,
            None => 0,
        };
        // A sequence that went backwards is a restarted stream (reopened device), not 4 billion drops.
        let gap = if gap > u32::MAX as u64 / 2 { 0 } else { gap };
        self.dropped += gap;
        self.last = Some(sequence);
        gap
    }
}

/// A stream's frame rate measured from its frames' stamps and device sequence numbers: the
/// median of the first `intervals` frame intervals, each the time between two frames divided by
/// the frames it spans (a dropped frame's gap counts as two intervals, not one long one), so
/// drops and jitter do not move it. A sequence that goes backwards or jumps far (a restarted
/// device) starts the pair over, without an interval. A rate within 2 % of a standard video rate
/// ([`STANDARD_FPS`]) is taken as that rate: a 15 fps camera runs at 15, not at the 14.98 its
/// stamps' jitter gives, and a 30 fps recording is timed exactly as `process` times it. Such a
/// rate is taken after [`FrameRateMeter::EARLY`] intervals (a consumer holds its inputs that long:
/// 133 ms at 30 fps), any other after the `intervals` asked for. Frames of several streams of the
/// same rate (both cameras) may go into one meter, each under its own `source` number.
#[derive(Clone, Debug)]
pub struct FrameRateMeter {
    wanted: usize,
    last: [Option<(u64, Nanos)>; 2],
    intervals: Vec<Nanos>,
    fps: Option<f64>,
}

/// The rates V4L2 devices offer (frame intervals 1/60 to 1/5 s, 30000/1001 for NTSC).
pub const STANDARD_FPS: [f64; 12] = [60.0, 59.94, 50.0, 30.0, 29.97, 25.0, 24.0, 20.0, 15.0, 12.5, 10.0, 7.5];

impl FrameRateMeter {
    /// Intervals measured before a rate that is no standard one is taken: half a second at 30 fps.
    pub const INTERVALS: usize = 15;
    /// Intervals before a standard rate is taken.
    pub const EARLY: usize = 4;
    /// A sequence jump beyond this is a restarted stream, not drops.
    const MAX_SPAN: u64 = 30;

    pub fn new(intervals: usize) -> Self {
        FrameRateMeter { wanted: intervals.max(1), last: [None; 2], intervals: Vec::new(), fps: None }
    }

    /// Takes one frame (device sequence, stamp ns); the rate (fps) once it is known.
    pub fn observe(&mut self, sequence: u64, stamp: Nanos) -> Option<f64> {
        self.observe_source(0, sequence, stamp)
    }

    /// Takes one frame of stream `source` (0 or 1).
    pub fn observe_source(&mut self, source: usize, sequence: u64, stamp: Nanos) -> Option<f64> {
        if self.fps.is_some() {
            return self.fps;
        }
        if let Some((s0, t0)) = self.last[source] {
            let span = sequence.wrapping_sub(s0);
            if (1..=Self::MAX_SPAN).contains(&span) && stamp > t0 {
                self.intervals.push((stamp - t0) / span as Nanos);
            }
        }
        self.last[source] = Some((sequence, stamp));
        let n = self.intervals.len();
        if n >= self.wanted {
            self.fps = self.median_fps();
        } else if n >= Self::EARLY.min(self.wanted) {
            self.fps = self.median_fps().filter(|f| STANDARD_FPS.contains(f));
        }
        self.fps
    }

    fn median_fps(&self) -> Option<f64> {
        let mut v = self.intervals.clone();
        v.sort_unstable();
        let median = match v.len() {
            0 => return None,
            n if n % 2 == 1 => v[n / 2] as f64,
            n => (v[n / 2 - 1] + v[n / 2]) as f64 / 2.0,
        };
        Some(Self::nominal(1e9 / median))
    }

    /// A measured rate as the standard rate it is within 2 % of, or as measured.
    pub fn nominal(fps: f64) -> f64 {
        STANDARD_FPS
            .iter()
            .copied()
            .min_by(|a, b| (a - fps).abs().total_cmp(&(b - fps).abs()))
            .filter(|s| (s - fps).abs() <= 0.02 * s)
            .unwrap_or(fps)
    }

    /// The rate, once measured in full.
    pub fn fps(&self) -> Option<f64> {
        self.fps
    }

    /// The stream ended, or waiting longer is worse than knowing less: the rate from the
    /// intervals seen so far (none if no two consecutive frames came).
    pub fn settle(&mut self) -> Option<f64> {
        if self.fps.is_none() {
            self.fps = self.median_fps();
        }
        self.fps
    }

    /// The frame period of a rate, ns, as [`sonotrack_vision::track::TrackingConfig`] makes it.
    pub fn period_ns(fps: f64) -> Nanos {
        (1e9 / fps) as Nanos
    }
}

/// A V4L2 device, opened by path (`/dev/video0`) or stable id (`/dev/v4l/by-id/...`).
pub struct V4l2Device {
    pub path: PathBuf,
    device: v4l::Device,
}

impl V4l2Device {
    pub fn open(path: &Path) -> Result<Self, CaptureError> {
        let device = v4l::Device::with_path(path).map_err(|source| CaptureError::Io { device: path.display().to_string(), source })?;
        Ok(V4l2Device { path: path.to_path_buf(), device })
    }

    fn io(&self, source: std::io::Error) -> CaptureError {
        CaptureError::Io { device: self.path.display().to_string(), source }
    }

    /// The card's name, as the driver reports it.
    pub fn card(&self) -> Result<String, CaptureError> {
        Ok(self.device.query_caps().map_err(|e| self.io(e))?.card)
    }

    /// Every discrete mode the device offers for capture.
    pub fn modes(&self) -> Result<Vec<Mode>, CaptureError> {
        let mut out = Vec::new();
        for format in self.device.enum_formats().map_err(|e| self.io(e))? {
            for size in self.device.enum_framesizes(format.fourcc).map_err(|e| self.io(e))? {
                for d in size.size.to_discrete() {
                    let intervals = self.device.enum_frameintervals(format.fourcc, d.width, d.height).map_err(|e| self.io(e))?;
                    for i in intervals {
                        if let v4l::frameinterval::FrameIntervalEnum::Discrete(f) = i.interval {
                            if f.numerator > 0 {
                                out.push(Mode {
                                    fourcc: format.fourcc.repr,
                                    width: d.width,
                                    height: d.height,
                                    fps: f.denominator as f64 / f.numerator as f64,
                                });
                            }
                        }
                    }
                }
            }
        }
        Ok(out)
    }

    /// Asks for `mode` and returns what the driver applied.
    pub fn apply(&self, mode: &Mode) -> Result<Mode, CaptureError> {
        let mut format = self.device.format().map_err(|e| self.io(e))?;
        format.width = mode.width;
        format.height = mode.height;
        format.fourcc = v4l::FourCC::new(&mode.fourcc);
        let format = self.device.set_format(&format).map_err(|e| self.io(e))?;
        let params = self.device.set_params(&v4l::video::capture::Parameters::with_fps(mode.fps.round() as u32)).map_err(|e| self.io(e))?;
        let fps = if params.interval.numerator > 0 { params.interval.denominator as f64 / params.interval.numerator as f64 } else { 0.0 };
        Ok(Mode { fourcc: format.fourcc.repr, width: format.width, height: format.height, fps })
    }
}

impl V4l2Device {
    /// Starts mmap streaming with `buffers` driver buffers.
    pub fn mmap_stream(&self, buffers: u32) -> Result<v4l::io::mmap::Stream<'static>, CaptureError> {
        v4l::io::mmap::Stream::with_buffers(&self.device, v4l::buffer::Type::VideoCapture, buffers).map_err(|e| self.io(e))
    }
}

/// The video devices present (`/dev/video*`), sorted.
pub fn video_devices() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir("/dev")
        .map(|d| {
            d.filter_map(|e| e.ok())
                .map(|e| e.path())
                .filter(|p| p.file_name().is_some_and(|n| n.to_string_lossy().starts_with("video")))
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(f: &[u8; 4], w: u32, h: u32, fps: f64) -> Mode {
        Mode { fourcc: *f, width: w, height: h, fps }
    }

    #[test]
    fn a_camera_takes_mjpg_at_640x480_30_and_falls_back_to_yuyv() {
        let webcam = [m(b"YUYV", 640, 480, 30.0), m(b"MJPG", 1280, 720, 30.0), m(b"MJPG", 640, 480, 30.0), m(b"YUYV", 640, 480, 15.0)];
        assert_eq!(choose_mode("/dev/video0", Role::Camera, &webcam).unwrap(), m(b"MJPG", 640, 480, 30.0));
        let no_mjpg = [m(b"YUYV", 640, 480, 29.97), m(b"YUYV", 320, 240, 30.0)];
        assert_eq!(choose_mode("cam", Role::Camera, &no_mjpg).unwrap(), m(b"YUYV", 640, 480, 29.97));
        let e =
            choose_mode("/dev/video4", Role::Camera, &[m(b"H264", 640, 480, 30.0), m(b"MJPG", 800, 600, 30.0)]).unwrap_err().to_string();
        assert!(e.contains("/dev/video4") && e.contains("H264 640x480 at 30 fps") && e.contains("640x480, at least 10 fps"), "{e}");
        assert!(choose_mode("x", Role::Camera, &[]).unwrap_err().to_string().contains("offers: nothing"));
    }

    #[test]
    fn a_grabber_takes_the_largest_size_the_fastest_rate_uncompressed_first() {
        let hdmi = [m(b"MJPG", 1920, 1080, 60.0), m(b"YUYV", 1920, 1080, 5.0), m(b"YUYV", 1280, 720, 60.0), m(b"MJPG", 1280, 720, 30.0)];
        assert_eq!(choose_mode("grabber", Role::Grabber, &hdmi).unwrap(), m(b"MJPG", 1920, 1080, 60.0));
        let yuyv_1080 = [m(b"MJPG", 1920, 1080, 30.0), m(b"YUYV", 1920, 1080, 30.0)];
        assert_eq!(choose_mode("grabber", Role::Grabber, &yuyv_1080).unwrap(), m(b"YUYV", 1920, 1080, 30.0));
        assert!(choose_mode("grabber", Role::Grabber, &[m(b"YUYV", 720, 576, 25.0)]).is_err());
    }

    #[test]
    fn the_applied_mode_must_be_the_asked_and_the_calibrated_one() {
        let asked = m(b"MJPG", 640, 480, 30.0);
        assert!(check_applied("cam", &asked, &asked, Some(("cameras.left.width/height", 640, 480))).is_ok());
        let e = check_applied("/dev/video2", &asked, &m(b"YUYV", 640, 480, 30.0), None).unwrap_err().to_string();
        assert!(e.contains("/dev/video2") && e.contains("applied YUYV"), "{e}");
        let e = check_applied("/dev/video2", &asked, &asked, Some(("cameras.left.width/height", 800, 600))).unwrap_err().to_string();
        assert!(e.contains("cameras.left.width/height is 800x600"), "{e}");
    }

    #[test]
    fn end_of_frame_stamps_come_back_to_the_start_of_exposure() {
        let soe = v4l::buffer::Flags::TSTAMP_SRC_SOE.bits() | v4l::buffer::Flags::TIMESTAMP_MONOTONIC.bits();
        assert_eq!(exposure_start_ns(1_000_000_000, soe, 25_000_000, 10_000_000), 1_000_000_000);
        let eof = v4l::buffer::Flags::TIMESTAMP_MONOTONIC.bits();
        assert_eq!(exposure_start_ns(1_000_000_000, eof, 25_000_000, 10_000_000), 965_000_000);
    }

    #[test]
    fn sequence_gaps_are_drops_even_across_the_wrap() {
        let mut g = SequenceGaps::default();
        for s in [7, 8, 9, 12, 13] {
            g.observe(s);
        }
        assert_eq!(g.dropped, 2);
        let mut g = SequenceGaps::default();
        assert_eq!([u32::MAX - 1, u32::MAX, 1].map(|s| g.observe(s)), [0, 0, 1]);
        assert_eq!(g.observe(0), 0, "a restarted stream is not a drop");
    }

    #[test]
    fn a_calibration_camera_at_15_fps_is_taken_and_30_is_preferred() {
        let slow = [m(b"MJPG", 640, 480, 15.0), m(b"YUYV", 640, 480, 7.5), m(b"MJPG", 1280, 720, 30.0)];
        assert_eq!(choose_mode("cam", Role::Camera, &slow).unwrap(), m(b"MJPG", 640, 480, 15.0));
        let both = [m(b"YUYV", 640, 480, 15.0), m(b"YUYV", 640, 480, 30.0), m(b"MJPG", 640, 480, 20.0)];
        assert_eq!(choose_mode("cam", Role::Camera, &both).unwrap(), m(b"YUYV", 640, 480, 30.0));
        assert!(choose_mode("cam", Role::Camera, &[m(b"MJPG", 640, 480, 5.0)]).is_err(), "5 fps is too slow to track");
    }

    /// Stamps of `n` frames at `fps` from `t0`, each with its sequence number.
    fn stamps(fps: f64, n: u64) -> Vec<(u64, Nanos)> {
        (0..n).map(|i| (100 + i, 5_000_000_000 + (i as f64 * 1e9 / fps) as Nanos)).collect()
    }

    fn measured(frames: &[(u64, Nanos)]) -> Option<f64> {
        let mut meter = FrameRateMeter::new(FrameRateMeter::INTERVALS);
        frames.iter().filter_map(|&(s, t)| meter.observe(s, t)).next()
    }

    #[test]
    fn the_meter_measures_30_and_15_fps() {
        assert_eq!(measured(&stamps(30.0, 40)), Some(30.0));
        assert_eq!(measured(&stamps(15.0, 40)), Some(15.0));
        // A rate no mode has is kept as measured; one near a standard rate is that rate.
        let odd = measured(&stamps(22.0, 40)).unwrap();
        assert!((odd - 22.0).abs() < 0.01, "{odd}");
        assert_eq!(measured(&stamps(14.9, 40)), Some(15.0));
        // Not before it has its intervals.
        assert_eq!(measured(&stamps(30.0, FrameRateMeter::EARLY as u64)), None);
        assert_eq!(measured(&stamps(30.0, FrameRateMeter::EARLY as u64 + 1)), Some(30.0), "a standard rate is taken early");
        assert_eq!(measured(&stamps(22.0, FrameRateMeter::INTERVALS as u64)), None, "another rate waits for all its intervals");
        // Two cameras into one meter: each stream's own intervals, not the two interleaved.
        let mut both = FrameRateMeter::new(FrameRateMeter::INTERVALS);
        let (left, right) = (stamps(15.0, 3), stamps(15.0, 3));
        let mut got = None;
        for (l, r) in left.iter().zip(&right) {
            both.observe_source(0, l.0, l.1);
            got = both.observe_source(1, r.0 + 7, r.1 + 20_000_000);
        }
        assert_eq!(got, Some(15.0));
    }

    #[test]
    fn drops_and_jitter_do_not_move_the_rate() {
        // Every third frame dropped (the sequence says so), and one run of five lost at once.
        let dropped: Vec<(u64, Nanos)> = stamps(15.0, 80).into_iter().filter(|(s, _)| s % 3 != 0 && !(120..125).contains(s)).collect();
        assert_eq!(measured(&dropped), Some(15.0));
        // Stamps without sequence gaps but the device lost frames before stamping (a gap in time
        // only): the median still takes the usual interval.
        let mut gaps: Vec<(u64, Nanos)> = stamps(30.0, 40);
        for (k, f) in gaps.iter_mut().enumerate() {
            f.0 = k as u64;
            if k > 10 {
                f.1 += 33_333_333 * 2;
            }
        }
        assert_eq!(measured(&gaps), Some(30.0));
        // Jitter of +-4 ms on each stamp (a USB camera's dequeue), deterministic.
        let jittered: Vec<(u64, Nanos)> = stamps(15.0, 60)
            .into_iter()
            .enumerate()
            .map(|(k, (s, t))| (s, t + ((k * 7919) % 9) as Nanos * 1_000_000 - 4_000_000))
            .collect();
        assert_eq!(measured(&jittered), Some(15.0));
        // A restarted stream (sequence back to 0) gives no interval across the restart.
        let mut meter = FrameRateMeter::new(3);
        for (s, t) in [(50, 0), (51, 66_666_666), (0, 10_000_000_000), (1, 10_066_666_666)] {
            meter.observe(s, t);
        }
        assert_eq!(meter.fps(), None);
        assert_eq!(meter.settle(), Some(15.0), "a stream that ends early is measured on what came");
    }

    #[test]
    fn a_device_that_is_not_there_is_named() {
        let e = V4l2Device::open(Path::new("/dev/video-not-here")).err().expect("no such device").to_string();
        assert!(e.contains("/dev/video-not-here"), "{e}");
    }
}
