//! The refine node: the US frames (read in place), the fuser's Dual-Cam pose of every US frame
//! and each view's own pose of it in; the refined pose of every US frame out, a fixed lag later
//! (`sonotrack/refined_image_pose`). It runs [`crate::refine::stage::RefineStage`], the stage
//! `process --refine` runs over a recording, on frames in capture order, so the poses are the
//! same. A frame the refinement cannot refine goes out with its Dual-Cam pose, flagged
//! `FLAG_CAMERA_ONLY`, with the reason.
//!
//! The lag is counted in US frames at the US stream's own rate, measured from the frames' stamps
//! ([`crate::capture::FrameRateMeter`]: the first frames wait in the node until it is known; the
//! `us_fps` given is taken only if the stream ends before that). Where the node's thread spends
//! its CPU is measured stage by stage ([`RefineStages`], thread CPU time), for the runtime
//! benchmark.

use std::collections::{HashMap, VecDeque};
use std::path::Path;

use nalgebra::Isometry3;
use serde::Serialize;
use sonotrack_shared::calibration::Calibration;
use sonotrack_shared::Nanos;

use super::{NodeError, Stop, IDLE_WAKE};
use crate::bus::{
    node, pose_parts, thread_cpu_ns, view_image_pose_service_name, BusQos, FrameSubscriber, ImagePoseSample, SamplePublisher,
    SampleSubscriber, Stream, Wakeup, FLAG_CAMERA_ONLY, FLAG_END_OF_STREAM, FLAG_UNREADABLE, IMAGE_POSE_SERVICE,
    REFINED_IMAGE_POSE_SERVICE,
};
use crate::capture::FrameRateMeter;
use crate::refine::inputs::{us_input, RefineFrame, US_SIDE};
use crate::refine::merge::lag_frames;
use crate::refine::model::{Precision, RefineModel};
use crate::refine::stage::{RefineStage, RefinedSample};

/// What the refine node did.
#[derive(Clone, Debug, Default, Serialize)]
pub struct RefineReport {
    pub us_frames: u64,
    pub us_missed: u64,
    pub refined: u64,
    pub passed_through: u64,
    pub invalid: u64,
    pub lag_frames: usize,
    pub lag_ms: f64,
    /// Median per-frame cost: the per-frame graphs, and one window, ms (tract, one thread).
    pub frame_ms_p50: f64,
    pub window_ms_p50: f64,
    /// The US stream's rate the lag is counted at: measured from its stamps, or the `us_fps`
    /// given when the stream ended before it could be.
    pub us_fps: f64,
    pub us_fps_measured: bool,
    pub stages: RefineStages,
}

/// The refine node's CPU stage by stage (its thread's CPU time, `CLOCK_THREAD_CPUTIME_ID`), in
/// total over the run, ms; `*_us_per_frame` divides by the US frames received.
#[derive(Clone, Debug, Default, Serialize)]
pub struct RefineStages {
    /// Loading the three graphs and making their plans (tract's optimisation), once.
    pub load_ms: f64,
    /// US frames and poses taken from the bus, read in place, and the frames' bookkeeping.
    pub receive_ms: f64,
    /// The B-mode frame read out of shared memory and area-resampled to 64 x 64 in [0, 1].
    pub preprocess_ms: f64,
    /// The per-frame graphs: `us_encoder` and `us_frame`.
    pub encoder_ms: f64,
    pub frame_graph_ms: f64,
    /// A window's camera inputs and its features gathered, then the `refine_window` graph.
    pub window_inputs_ms: f64,
    pub window_graph_ms: f64,
    /// Merging the windows into each frame's pose and publishing it.
    pub publish_ms: f64,
    /// Everything else on the thread: waiting for news (the wakeup), the loop itself.
    pub other_ms: f64,
    /// The whole thread from the start of `run`, and the whole process (every thread, model
    /// loading and all) until the report.
    pub thread_ms: f64,
    pub process_ms: f64,
    pub us_frames: u64,
    pub receive_us_per_frame: f64,
    pub preprocess_us_per_frame: f64,
    pub encoder_us_per_frame: f64,
    pub frame_graph_us_per_frame: f64,
    pub window_us_per_frame: f64,
    pub publish_us_per_frame: f64,
    pub other_us_per_frame: f64,
}

impl RefineStages {
    fn finish(&mut self, frames: u64) {
        let per = |ms: f64| if frames > 0 { ms * 1e3 / frames as f64 } else { 0.0 };
        self.us_frames = frames;
        self.other_ms = (self.thread_ms
            - self.load_ms
            - self.receive_ms
            - self.preprocess_ms
            - self.encoder_ms
            - self.frame_graph_ms
            - self.window_inputs_ms
            - self.window_graph_ms
            - self.publish_ms)
            .max(0.0);
        self.receive_us_per_frame = per(self.receive_ms);
        self.preprocess_us_per_frame = per(self.preprocess_ms);
        self.encoder_us_per_frame = per(self.encoder_ms);
        self.frame_graph_us_per_frame = per(self.frame_graph_ms);
        self.window_us_per_frame = per(self.window_inputs_ms + self.window_graph_ms);
        self.publish_us_per_frame = per(self.publish_ms);
        self.other_us_per_frame = per(self.other_ms);
    }
}

/// CPU time of the calling process, every thread, ns.
fn process_cpu_ns() -> i64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes the timespec it is given; the clock exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts) };
    ts.tv_sec * 1_000_000_000 + ts.tv_nsec
}

/// Thread CPU since `t0` (from [`thread_cpu_ns`]), ms, and the clock read again.
fn lap(t0: &mut i64) -> f64 {
    let now = thread_cpu_ns();
    let ms = (now - *t0) as f64 / 1e6;
    *t0 = now;
    ms
}

/// A US frame waiting for its three poses.
#[derive(Default)]
struct Pending {
    sequence: u32,
    input: Option<Vec<f32>>,
    /// Dual-Cam, left, right: `Some(pose or none)` once decided.
    poses: [Option<Option<Isometry3<f64>>>; 3],
    reason: String,
}

/// Runs until the US stream and the fuser's streams end, or `stop`. `on_sample` sees every
/// refined sample as it is published.
pub fn run(
    cal: &Calibration,
    models: &Path,
    precision: Precision,
    us_fps: f64,
    qos: &BusQos,
    stop: &Stop,
    mut on_sample: impl FnMut(&RefinedSample),
) -> Result<RefineReport, NodeError> {
    let thread_start = thread_cpu_ns();
    let mut clock = thread_start;
    // Geometry only (the image centre): the node's timing is the US stream's.
    let cfg = super::geometry_config(cal);
    let mut model = RefineModel::load(models, precision).map_err(|e| NodeError::Setup(e.to_string()))?;
    let mut stages = RefineStages { load_ms: lap(&mut clock), ..Default::default() };
    let node = node("sonotrack-refine")?;
    let out = SamplePublisher::<ImagePoseSample>::create(&node, REFINED_IMAGE_POSE_SERVICE, qos)?;
    let poses = [
        SampleSubscriber::<ImagePoseSample>::create(&node, IMAGE_POSE_SERVICE, qos)?,
        SampleSubscriber::<ImagePoseSample>::create(&node, view_image_pose_service_name(0), qos)?,
        SampleSubscriber::<ImagePoseSample>::create(&node, view_image_pose_service_name(1), qos)?,
    ];
    let mut us = FrameSubscriber::create(&node, Stream::Us, qos)?;
    let wake = Wakeup::new(
        &node,
        &[IMAGE_POSE_SERVICE, view_image_pose_service_name(0), view_image_pose_service_name(1), Stream::Us.service_name()],
        qos,
    )?;
    tracing::info!("refine listening");
    let mut rate = FrameRateMeter::new(FrameRateMeter::INTERVALS);
    // Made once the US stream's rate is known.
    let mut stage: Option<RefineStage> = None;
    let mut report = RefineReport::default();
    let centre = cfg.centre_offset();
    let back = centre.inverse();
    let mut order: VecDeque<Nanos> = VecDeque::new();
    let mut pending: HashMap<Nanos, Pending> = HashMap::new();
    let mut ended = [false; 4];
    // The newest frame each pose stream decided: it decides in capture order, so a frame older
    // than that without a pose from it (a US frame the fuser missed) will never get one.
    let mut decided_upto: [Nanos; 3] = [Nanos::MIN; 3];
    let mut preprocess_ns = 0i64;

    let mut publish = |s: &RefinedSample, report: &mut RefineReport| -> Result<(), NodeError> {
        let mut m = ImagePoseSample { device_sequence: s.sequence as u64, capture_ns: s.capture, ..Default::default() };
        match s.t_board_centre {
            Some(p) => {
                m.valid = 1;
                (m.translation_mm, m.rotation_xyzw) = pose_parts(&(p * back));
                if s.refined {
                    report.refined += 1;
                } else {
                    m.flags |= FLAG_CAMERA_ONLY;
                    m.set_reason(&s.reason);
                    report.passed_through += 1;
                }
            }
            None => {
                m.set_reason(&s.reason);
                report.invalid += 1;
            }
        }
        out.publish(&m)?;
        on_sample(s);
        Ok(())
    };

    loop {
        let mut idle = true;
        loop {
            let got = us.receive(|h, px| {
                if h.flags & FLAG_END_OF_STREAM != 0 {
                    return None;
                }
                let readable = h.flags & FLAG_UNREADABLE == 0 && h.width as usize >= US_SIDE && h.height as usize >= US_SIDE;
                let t0 = thread_cpu_ns();
                let input = readable.then(|| {
                    let (w, hgt, stride) = (h.width as usize, h.height as usize, h.stride as usize);
                    // Packed rows are read where they lie; a padded frame is packed first.
                    if stride == w {
                        us_input(&px[..w * hgt], w, hgt)
                    } else {
                        let rows: Vec<u8> = (0..hgt).flat_map(|y| &px[y * stride..y * stride + w]).copied().collect();
                        us_input(&rows, w, hgt)
                    }
                });
                preprocess_ns += thread_cpu_ns() - t0;
                Some((h.device_sequence, h.capture_ns, input))
            })?;
            let Some(frame) = got else { break };
            idle = false;
            match frame {
                Some((sequence, capture, input)) => {
                    report.us_frames += 1;
                    rate.observe(sequence, capture);
                    let p = pending.entry(capture).or_default();
                    p.sequence = sequence as u32;
                    p.input = input;
                    order.push_back(capture);
                }
                None => ended[3] = true,
            }
        }
        for (k, sub) in poses.iter().enumerate() {
            while let Some(s) = sub.receive()? {
                idle = false;
                if s.flags & FLAG_END_OF_STREAM != 0 {
                    ended[k] = true;
                    continue;
                }
                decided_upto[k] = decided_upto[k].max(s.capture_ns);
                let p = pending.entry(s.capture_ns).or_default();
                p.poses[k] = Some(s.pose());
                if k == 0 && s.valid == 0 {
                    p.reason = s.reason().to_string();
                }
            }
        }
        stages.receive_ms += lap(&mut clock);
        let all_ended = ended.iter().all(|&e| e);
        if stage.is_none() && (rate.fps().is_some() || all_ended || stop.requested()) {
            let (fps, measured) = match rate.settle() {
                Some(f) => (f, true),
                None => (us_fps, false),
            };
            let period = FrameRateMeter::period_ns(fps);
            let lag = lag_frames(period);
            (report.us_fps, report.us_fps_measured) = (fps, measured);
            (report.lag_frames, report.lag_ms) = (lag, (lag as Nanos * period) as f64 / 1e6);
            tracing::info!(us_fps = report.us_fps, measured, lag_frames = lag, "US frame rate");
            stage = Some(RefineStage::new(&mut model, lag));
        }
        // In capture order: a frame goes in once its image and its three poses are in.
        while let (Some(&capture), Some(stage)) = (order.front(), stage.as_mut()) {
            let ready = pending.get(&capture).is_some_and(|p| (0..3).all(|k| p.poses[k].is_some() || decided_upto[k] > capture));
            if !ready && !ended.iter().all(|&e| e) {
                break;
            }
            order.pop_front();
            let p = pending.remove(&capture).unwrap_or_default();
            let [dual, left, right] = p.poses.map(Option::flatten);
            let frame = RefineFrame {
                sequence: p.sequence,
                capture,
                left: left.map(|q| q * centre),
                right: right.map(|q| q * centre),
                dual: dual.map(|q| q * centre),
                reason: if p.reason.is_empty() { "no Dual-Cam pose".into() } else { p.reason },
            };
            stages.receive_ms += lap(&mut clock);
            let refined = stage.push(frame, p.input.as_deref()).map_err(|e| NodeError::Setup(e.to_string()))?;
            lap(&mut clock);
            for s in refined {
                publish(&s, &mut report)?;
            }
            stages.publish_ms += lap(&mut clock);
        }
        if ended.iter().all(|&e| e) && order.is_empty() {
            break;
        }
        if stop.requested() {
            break;
        }
        if idle {
            wake.wait(IDLE_WAKE)?;
        }
        lap(&mut clock);
    }
    if let Some(stage) = stage.as_mut() {
        for s in stage.finish() {
            publish(&s, &mut report)?;
        }
    }
    out.publish(&ImagePoseSample { flags: FLAG_END_OF_STREAM, ..Default::default() })?;
    stages.publish_ms += lap(&mut clock);
    if let Some(stage) = &stage {
        let (frame_ms, window_ms) = stage.timing();
        report.frame_ms_p50 = sonotrack_shared::stats::median(&frame_ms);
        report.window_ms_p50 = sonotrack_shared::stats::median(&window_ms);
        let cpu = stage.cpu;
        stages.encoder_ms = cpu.encoder_ns as f64 / 1e6;
        stages.frame_graph_ms = cpu.frame_ns as f64 / 1e6;
        stages.window_inputs_ms = cpu.window_inputs_ns as f64 / 1e6;
        stages.window_graph_ms = cpu.window_ns as f64 / 1e6;
    }
    // The stage's own figures were counted in no lap: the receive laps hold the preprocessing.
    stages.preprocess_ms = preprocess_ns as f64 / 1e6;
    stages.receive_ms -= stages.preprocess_ms;
    stages.thread_ms = (thread_cpu_ns() - thread_start) as f64 / 1e6;
    stages.process_ms = process_cpu_ns() as f64 / 1e6;
    stages.finish(report.us_frames);
    report.stages = stages;
    report.us_missed = us.stats.missed;
    Ok(report)
}
