//! The fuser node: both trackers' detections and the US frames in, the fused probe pose of
//! every group of camera frames and every US frame's pose out. It runs the streaming stages of
//! [`sonotrack_vision::track`], the ones `process` runs over a recording, so the poses are the same. When a
//! tracker stops (it died and is being restarted), the other view carries the pose alone and
//! the samples say so; when both stop, the US frames' poses turn invalid with the reason. Each
//! view's own pose of every US frame goes out too, for the refine node's camera branch.
//!
//! The stages' timing (which frames of the two cameras pair up, how long a lone view waits, how
//! far a US frame's pose may be interpolated) is in camera frame periods, and the period is the
//! cameras' own, measured from both views' stamps ([`crate::capture::FrameRateMeter`]): a
//! calibration camera at 15 fps is fused at 15 fps. Until it is known (a few frames of each
//! camera: 70 ms at 30 fps, 130 at 15; a rate no device mode has takes a quarter of a second) the
//! views and US frames wait, in arrival order, and then go through the stages as they came. The
//! links hold a US frame for its pose up to [`crate::bus::BusQos::us_subscriber_borrowed`]
//! frames: with the refinement's lag on top, the first frames of a 15 fps session may go out
//! without a pose.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use serde::Serialize;
use sonotrack_shared::calibration::Calibration;
use sonotrack_shared::Nanos;
use sonotrack_vision::detect::TagDetection;
use sonotrack_vision::track::{CameraFrame, FusedSample, FusionStage, ImagePoseStage, ImageSample, TrackingConfig};

use super::{NodeError, Stop, IDLE_WAKE};
use crate::bus::{
    monotonic_ns, node, pose_parts, view_image_pose_service_name, view_pose_service_name, BusQos, FrameSubscriber, ImagePoseSample,
    ProbePoseSample, SamplePublisher, SampleSubscriber, Stream, ViewPoseSample, Wakeup, FLAG_END_OF_STREAM, IMAGE_POSE_SERVICE,
    PROBE_POSE_SERVICE,
};
use crate::capture::FrameRateMeter;

/// What the fuser did.
#[derive(Clone, Debug, Default, Serialize)]
pub struct FuserReport {
    pub view_samples: [u64; 2],
    /// Camera frames whose view never came (a tracker that was down, or fell behind).
    pub views_missing: [u64; 2],
    pub fused_both: u64,
    pub fused_one: u64,
    pub fused_invalid: u64,
    pub us_frames: u64,
    pub us_missed: u64,
    pub image_poses_valid: u64,
    pub image_poses_invalid: u64,
    /// From a US frame's write into shared memory to its pose's publication, ms.
    pub pose_latency_ms_p50: f64,
    pub pose_latency_ms_p99: f64,
    /// The camera frame rate the stages ran at, measured from the views' stamps (0 if no view
    /// came); false if the streams ended before it was measured in full.
    pub camera_fps: f64,
    pub camera_fps_measured: bool,
}

/// An input that came before the camera rate was known.
enum Held {
    View(usize, Box<ViewPoseSample>),
    Us(u64, Nanos, i64),
}

/// The camera rate used when no view came at all (nothing is fused then; the US frames' poses
/// are invalid whatever the rate).
const NO_VIEWS_FPS: f64 = 30.0;
/// The longest the inputs are held for the rate, wall time: a tracker that is slow to start
/// should not hold the US frames' poses back for longer.
const RATE_PATIENCE: Duration = Duration::from_secs(2);

/// A tracker's sample as the fusion stage takes it.
pub fn camera_frame(camera: usize, s: &ViewPoseSample) -> CameraFrame {
    let n = s.detection_count as usize;
    CameraFrame {
        camera,
        sequence: s.device_sequence as u32,
        start: s.capture_ns,
        detections: s.detections[..n.min(s.detections.len())]
            .iter()
            .map(|d| TagDetection { id: d.id, corners: d.corners, decision_margin: None })
            .collect(),
        error: (s.searched == 0).then(|| "frame not searched".to_string()),
    }
}

/// The fusion's stages at the cameras' measured rate (see the module docs).
fn fusion_stages(
    cal: &Calibration,
    rate: &mut FrameRateMeter,
    report: &mut FuserReport,
) -> (FusionStage, ImagePoseStage, [ImagePoseStage; 2]) {
    let full = rate.fps();
    let measured = full.or_else(|| rate.settle());
    report.camera_fps_measured = full.is_some();
    let fps = match measured {
        Some(f) => f,
        None => {
            tracing::warn!(fps = NO_VIEWS_FPS, "no camera view came to measure the frame rate from");
            NO_VIEWS_FPS
        }
    };
    report.camera_fps = if measured.is_some() { fps } else { 0.0 };
    tracing::info!(camera_fps = fps, measured = report.camera_fps_measured, "camera frame rate");
    let cfg = TrackingConfig::from_calibration(cal, fps);
    (FusionStage::new(&cfg), ImagePoseStage::new(&cfg), [ImagePoseStage::new(&cfg), ImagePoseStage::new(&cfg)])
}

/// Runs the fuser until the US stream and both views end (or the views stay silent for a second
/// after the US stream ended), or `stop`.
pub fn run(cal: &Calibration, qos: &BusQos, stop: &Stop) -> Result<FuserReport, NodeError> {
    let node = node("sonotrack-fuser")?;
    let probe_out = SamplePublisher::<ProbePoseSample>::create(&node, PROBE_POSE_SERVICE, qos)?;
    let image_out = SamplePublisher::<ImagePoseSample>::create(&node, IMAGE_POSE_SERVICE, qos)?;
    let view_images_out = [
        SamplePublisher::<ImagePoseSample>::create(&node, view_image_pose_service_name(0), qos)?,
        SamplePublisher::<ImagePoseSample>::create(&node, view_image_pose_service_name(1), qos)?,
    ];
    let views = [0, 1].map(|k| SampleSubscriber::<ViewPoseSample>::create(&node, view_pose_service_name(k), qos));
    let [views_l, views_r] = views;
    let views = [views_l?, views_r?];
    let mut us = FrameSubscriber::create(&node, Stream::Us, qos)?;
    let wake = Wakeup::new(&node, &[view_pose_service_name(0), view_pose_service_name(1), Stream::Us.service_name()], qos)?;
    tracing::info!("fuser listening");
    let mut rate = FrameRateMeter::new(FrameRateMeter::INTERVALS);
    let mut held: Vec<Held> = Vec::new();
    let mut held_since: Option<Instant> = None;
    // Made once the camera rate is known.
    let mut stages: Option<(FusionStage, ImagePoseStage, [ImagePoseStage; 2])> = None;
    let mut report = FuserReport::default();
    let mut last_view: [Option<u64>; 2] = [None, None];
    let mut views_ended = [false, false];
    // The US frames waiting for their pose: capture time -> (device sequence, written_ns).
    let mut waiting: HashMap<Nanos, (u64, i64)> = HashMap::new();
    let mut latencies: Vec<f64> = Vec::new();
    let mut us_ended_at: Option<Instant> = None;

    let publish_fused = |f: &FusedSample, report: &mut FuserReport| -> Result<(), NodeError> {
        let mut s = ProbePoseSample { t_ns: f.t, ..Default::default() };
        match &f.estimate {
            Some(e) => {
                s.valid = 1;
                s.tags_used = [e.tags_used[0] as u32, e.tags_used[1] as u32];
                s.translation_sigma_mm = e.translation_sigma_mm();
                (s.translation_mm, s.rotation_xyzw) = pose_parts(&e.t_board_probe);
                s.covariance = std::array::from_fn(|i| e.covariance[(i / 6, i % 6)]);
                if e.both_views() {
                    report.fused_both += 1
                } else {
                    report.fused_one += 1
                }
            }
            None => report.fused_invalid += 1,
        }
        Ok(probe_out.publish(&s)?)
    };
    let publish_images = |decided: Vec<ImageSample>,
                          waiting: &mut HashMap<Nanos, (u64, i64)>,
                          report: &mut FuserReport,
                          latencies: &mut Vec<f64>|
     -> Result<(), NodeError> {
        for i in decided {
            let (device_sequence, written_ns) = waiting.remove(&i.capture).unwrap_or((i.sequence as u64, 0));
            let mut s = ImagePoseSample { device_sequence, capture_ns: i.capture, written_ns, ..Default::default() };
            match i.t_board_image {
                Some(p) => {
                    s.valid = 1;
                    (s.translation_mm, s.rotation_xyzw) = pose_parts(&p);
                    report.image_poses_valid += 1;
                }
                None => {
                    s.set_reason(&i.reason);
                    report.image_poses_invalid += 1;
                }
            }
            image_out.publish(&s)?;
            if written_ns > 0 {
                latencies.push((monotonic_ns() - written_ns) as f64 / 1e6);
            }
        }
        Ok(())
    };

    let publish_view_images = |k: usize, decided: Vec<ImageSample>| -> Result<(), NodeError> {
        for i in decided {
            let mut s = ImagePoseSample { device_sequence: i.sequence as u64, capture_ns: i.capture, ..Default::default() };
            match i.t_board_image {
                Some(p) => {
                    s.valid = 1;
                    (s.translation_mm, s.rotation_xyzw) = pose_parts(&p);
                }
                None => s.set_reason(&i.reason),
            }
            view_images_out[k].publish(&s)?;
        }
        Ok(())
    };

    while !stop.requested() {
        let mut idle = true;
        for k in 0..2 {
            while let Some(s) = views[k].receive()? {
                idle = false;
                if s.flags & FLAG_END_OF_STREAM != 0 {
                    views_ended[k] = true;
                    continue;
                }
                // A restarted tracker starts again: its stream is new, not ended.
                views_ended[k] = false;
                report.view_samples[k] += 1;
                if let Some(last) = last_view[k] {
                    report.views_missing[k] += s.device_sequence.saturating_sub(last + 1);
                }
                last_view[k] = Some(s.device_sequence);
                rate.observe_source(k, s.device_sequence, s.capture_ns);
                held.push(Held::View(k, Box::new(s)));
            }
        }
        loop {
            let got = us.receive(|h, _| (h.flags & FLAG_END_OF_STREAM == 0).then_some((h.device_sequence, h.capture_ns, h.written_ns)))?;
            let Some(frame) = got else { break };
            idle = false;
            if let Some((device_sequence, capture, written)) = frame {
                report.us_frames += 1;
                held.push(Held::Us(device_sequence, capture, written));
            }
        }
        if !held.is_empty() {
            held_since.get_or_insert_with(Instant::now);
        }
        let ending = us.stats.ended && views_ended == [true, true];
        let patience_over = held_since.is_some_and(|t| t.elapsed() > RATE_PATIENCE);
        if stages.is_none() && (rate.fps().is_some() || ending || patience_over || stop.requested()) {
            stages = Some(fusion_stages(cal, &mut rate, &mut report));
        }
        if let Some((fusion, images, view_images)) = stages.as_mut() {
            for h in held.drain(..) {
                match h {
                    Held::View(k, s) => {
                        for g in fusion.push(camera_frame(k, &s)) {
                            publish_fused(&g.fused, &mut report)?;
                            publish_images(images.push_fused(&g.fused), &mut waiting, &mut report, &mut latencies)?;
                            for v in &g.views {
                                publish_view_images(v.camera, view_images[v.camera].push_view(v))?;
                            }
                        }
                    }
                    Held::Us(device_sequence, capture, written) => {
                        waiting.insert(capture, (device_sequence, written));
                        publish_images(images.push_us(device_sequence as u32, capture), &mut waiting, &mut report, &mut latencies)?;
                        for (k, stage) in view_images.iter_mut().enumerate() {
                            publish_view_images(k, stage.push_us(device_sequence as u32, capture))?;
                        }
                    }
                }
            }
        }
        if us.stats.ended {
            let since = *us_ended_at.get_or_insert_with(Instant::now);
            if views_ended == [true, true] || since.elapsed() > Duration::from_secs(1) {
                break;
            }
        }
        if idle {
            wake.wait(IDLE_WAKE)?;
        }
    }
    if let Some((fusion, images, view_images)) = stages.as_mut() {
        for g in fusion.finish() {
            publish_fused(&g.fused, &mut report)?;
            publish_images(images.push_fused(&g.fused), &mut waiting, &mut report, &mut latencies)?;
            for v in &g.views {
                publish_view_images(v.camera, view_images[v.camera].push_view(v))?;
            }
        }
        publish_images(images.finish(), &mut waiting, &mut report, &mut latencies)?;
        for (k, stage) in view_images.iter_mut().enumerate() {
            publish_view_images(k, stage.finish())?;
        }
    }
    for out in &view_images_out {
        out.publish(&ImagePoseSample { flags: FLAG_END_OF_STREAM, ..Default::default() })?;
    }
    probe_out.publish(&ProbePoseSample { flags: FLAG_END_OF_STREAM, ..Default::default() })?;
    image_out.publish(&ImagePoseSample { flags: FLAG_END_OF_STREAM, ..Default::default() })?;
    report.us_missed = us.stats.missed;
    latencies.sort_by(f64::total_cmp);
    let q = |p: f64| sonotrack_shared::stats::quantile_of_sorted(&latencies, p);
    (report.pose_latency_ms_p50, report.pose_latency_ms_p99) = (q(0.5), q(0.99));
    Ok(report)
}
