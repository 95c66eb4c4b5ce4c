//! The refine node: the US frames (read in place), the fuser's Dual-Cam pose of every US frame
//! and each view's own pose of it in; the refined pose of every US frame out, a fixed lag later
//! (`sonotrack/refined_image_pose`). It runs [`crate::refine::stage::RefineStage`], the stage
//! `process --refine` runs over a recording, on frames in capture order, so the poses are the
//! same. A frame the refinement cannot refine goes out with its Dual-Cam pose, flagged
//! `FLAG_CAMERA_ONLY`, with the reason.

use std::collections::{HashMap, VecDeque};
use std::path::Path;

use nalgebra::Isometry3;
use serde::Serialize;
use sonotrack_shared::calibration::Calibration;
use sonotrack_shared::Nanos;
use sonotrack_vision::track::TrackingConfig;

use super::{NodeError, Stop, IDLE_WAKE};
use crate::bus::{
    node, pose_parts, view_image_pose_service_name, BusQos, FrameSubscriber, ImagePoseSample, SamplePublisher, SampleSubscriber, Stream,
    Wakeup, FLAG_CAMERA_ONLY, FLAG_END_OF_STREAM, FLAG_UNREADABLE, IMAGE_POSE_SERVICE, REFINED_IMAGE_POSE_SERVICE,
};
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
    let cfg = TrackingConfig::from_calibration(cal, 30.0);
    let mut model = RefineModel::load(models, precision).map_err(|e| NodeError::Setup(e.to_string()))?;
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
    let period = (1e9 / us_fps) as Nanos;
    let lag = lag_frames(period);
    let mut stage = RefineStage::new(&mut model, lag);
    let mut report = RefineReport { lag_frames: lag, lag_ms: (lag as Nanos * period) as f64 / 1e6, ..Default::default() };
    let centre = cfg.centre_offset();
    let back = centre.inverse();
    let mut order: VecDeque<Nanos> = VecDeque::new();
    let mut pending: HashMap<Nanos, Pending> = HashMap::new();
    let mut ended = [false; 4];
    // The newest frame each pose stream decided: it decides in capture order, so a frame older
    // than that without a pose from it (a US frame the fuser missed) will never get one.
    let mut decided_upto: [Nanos; 3] = [Nanos::MIN; 3];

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
                let input = readable.then(|| {
                    let (w, hgt, stride) = (h.width as usize, h.height as usize, h.stride as usize);
                    let rows: Vec<u8> = (0..hgt).flat_map(|y| &px[y * stride..y * stride + w]).copied().collect();
                    us_input(&rows, w, hgt)
                });
                Some((h.device_sequence as u32, h.capture_ns, input))
            })?;
            let Some(frame) = got else { break };
            idle = false;
            match frame {
                Some((sequence, capture, input)) => {
                    report.us_frames += 1;
                    let p = pending.entry(capture).or_default();
                    p.sequence = sequence;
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
        // In capture order: a frame goes in once its image and its three poses are in.
        while let Some(&capture) = order.front() {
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
            for s in stage.push(frame, p.input.as_deref()).map_err(|e| NodeError::Setup(e.to_string()))? {
                publish(&s, &mut report)?;
            }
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
    }
    for s in stage.finish() {
        publish(&s, &mut report)?;
    }
    out.publish(&ImagePoseSample { flags: FLAG_END_OF_STREAM, ..Default::default() })?;
    let (frame_ms, window_ms) = stage.timing();
    report.frame_ms_p50 = sonotrack_shared::stats::median(&frame_ms);
    report.window_ms_p50 = sonotrack_shared::stats::median(&window_ms);
    report.us_missed = us.stats.missed;
    Ok(report)
}
