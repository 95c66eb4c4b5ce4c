//! The tracker node of one camera: its grey frames in from the bus (read in place), the board
//! tracked frame by frame ([`sonotrack_vision::recorded::CameraTracker`], the same step `process` runs),
//! and for every frame a [`ViewPoseSample`] out: the view's own probe pose and the detections
//! the fuser solves both views from.
//!
//! Tracking a frame needs no frame rate; the tracker measures its camera's anyway, from the
//! frames' stamps ([`crate::capture::FrameRateMeter`]), logs it once and reports it, so a
//! camera that runs slower than its mode (dim light, a 15 fps calibration camera) is seen.

use serde::Serialize;
use sonotrack_shared::calibration::Calibration;
use sonotrack_shared::image::GrayView;
use sonotrack_vision::fuse::adjoint;
use sonotrack_vision::recorded::CameraTracker;

use super::{NodeError, Stop, IDLE_WAKE};
use crate::bus::{
    node, pose_parts, view_pose_service_name, BusQos, FrameSubscriber, SamplePublisher, Stream, StreamStats, TagSample, ViewPoseSample,
    Wakeup, FLAG_END_OF_STREAM, FLAG_UNREADABLE, MAX_TAGS,
};
use crate::capture::FrameRateMeter;

/// What a tracker saw.
#[derive(Clone, Debug, Default, Serialize)]
pub struct TrackerReport {
    pub camera: String,
    pub frames: u64,
    pub missed: u64,
    pub device_dropped: u64,
    pub valid_views: u64,
    /// Tags found beyond what a sample carries (0 unless the board is seen unusually whole).
    pub detections_dropped: u64,
    pub ended: bool,
    /// The camera's frame rate measured from its stamps (0 before enough frames came).
    pub camera_fps: f64,
}

/// Runs the tracker of `camera` (0 left, 1 right) until its stream ends or `stop`;
/// `on_pose` sees each sample published.
pub fn run(
    camera: usize,
    cal: &Calibration,
    qos: &BusQos,
    stop: &Stop,
    mut on_pose: impl FnMut(&ViewPoseSample),
) -> Result<TrackerReport, NodeError> {
    let name = ["left", "right"][camera];
    let cfg = super::geometry_config(cal);
    let rig = &cfg.rig[camera];
    let mut tracker = CameraTracker::new(cal.board(), rig.model.clone()).map_err(|e| NodeError::Setup(e.to_string()))?;
    let node = node(&format!("sonotrack-tracker-{name}"))?;
    let stream = [Stream::CamLeft, Stream::CamRight][camera];
    let poses = SamplePublisher::<ViewPoseSample>::create(&node, view_pose_service_name(camera), qos)?;
    let mut frames = FrameSubscriber::create(&node, stream, qos)?;
    let wake = Wakeup::new(&node, &[stream.service_name()], qos)?;
    tracing::info!(service = stream.service_name(), "tracker listening");
    let t_cam_probe = rig.t_probe_cam.inverse();
    let mut report = TrackerReport { camera: name.into(), ..Default::default() };
    let mut rate = FrameRateMeter::new(FrameRateMeter::INTERVALS);
    while !frames.stats.ended && !stop.requested() {
        let sample = frames.receive(|h, pixels| {
            if h.flags & FLAG_END_OF_STREAM != 0 {
                return None;
            }
            let mut out = ViewPoseSample {
                device_sequence: h.device_sequence,
                capture_ns: h.capture_ns,
                t_ns: rig.frame_time(h.capture_ns),
                written_ns: h.written_ns,
                ..Default::default()
            };
            if h.flags & FLAG_UNREADABLE != 0 {
                tracker.lost(h.capture_ns);
                return Some(out);
            }
            // The frame is read where the source wrote it.
            let view = match GrayView::new(h.width, h.height, h.stride, pixels) {
                Ok(v) => v,
                Err(e) => {
                    tracker.lost(h.capture_ns);
                    tracing::warn!(error = %e, "frame not searched");
                    return Some(out);
                }
            };
            match tracker.track(&view, h.capture_ns) {
                Err(e) => tracing::warn!(error = %e, "frame not searched"),
                Ok(t) => {
                    out.searched = 1;
                    out.detection_count = t.detections.len().min(MAX_TAGS) as u32;
                    out.detections_dropped = t.detections.len().saturating_sub(MAX_TAGS) as u32;
                    for (slot, d) in out.detections.iter_mut().zip(&t.detections) {
                        *slot = TagSample { id: d.id, corners: d.corners };
                    }
                    if let Ok(v) = t.view {
                        (out.translation_mm, out.rotation_xyzw) = pose_parts(&(v.t_board_cam * t_cam_probe));
                        out.valid = 1;
                        out.tags_used = v.tags_used as u32;
                        out.reprojection_rms_px = v.reprojection_rms_px;
                        let ad = adjoint(&rig.t_probe_cam);
                        let c = ad * v.covariance * ad.transpose();
                        out.covariance = std::array::from_fn(|i| c[(i / 6, i % 6)]);
                    }
                }
            }
            Some(out)
        })?;
        match sample {
            None => wake.wait(IDLE_WAKE)?,
            Some(None) => {}
            Some(Some(s)) => {
                if rate.fps().is_none() && rate.observe(s.device_sequence, s.capture_ns).is_some() {
                    report.camera_fps = rate.fps().unwrap_or(0.0);
                    tracing::info!(camera = name, fps = report.camera_fps, "camera frame rate");
                }
                poses.publish(&s)?;
                report.valid_views += s.valid as u64;
                report.detections_dropped += s.detections_dropped as u64;
                on_pose(&s);
            }
        }
    }
    poses.publish(&ViewPoseSample { flags: FLAG_END_OF_STREAM, ..Default::default() })?;
    let StreamStats { received, missed, device_dropped, ended } = frames.stats;
    (report.frames, report.missed, report.device_dropped, report.ended) = (received, missed, device_dropped, ended);
    report.camera_fps = rate.settle().unwrap_or(0.0);
    Ok(report)
}
