//! The rim between recordings and the edge's tracking: tracking results (and the refinement's)
//! written back as session topics, and a tracked recording's poses as `igtl-replay` and
//! `serial-replay` send them. Camera frames come out of a session through
//! [`sonotrack_vision::recorded`].

use std::path::Path;

use nalgebra::Isometry3;
use rayon::prelude::*;
use sonotrack_shared::session::msgs::{Header, Image, PoseStamped, PoseWithCovarianceStamped, TrackingQuality};
use sonotrack_shared::session::{topics, Session, SessionError, SessionWriter};
use sonotrack_shared::Nanos;
use sonotrack_vision::recorded::RecordingError;
use sonotrack_vision::track::{ImageSample, TrackResult, TrackingConfig};

use crate::refine::inputs::{refine_frames, us_input, US_SIDE};
use crate::refine::merge::lag_frames;
use crate::refine::model::RefineModel;
use crate::refine::stage::{RefineStage, RefinedSample};

/// Every ultrasound frame's (sequence, capture time).
pub fn us_captures(session: &Session) -> Result<Vec<(u32, Nanos)>, RecordingError> {
    let mut v: Vec<_> = session.decode::<Image>(topics::US_IMAGE)?.into_iter().map(|(m, i)| (m.sequence, i.header.stamp)).collect();
    v.sort_by_key(|x| x.1);
    Ok(v)
}

/// Every readable US frame's refinement input ([`us_input`]), by sequence. A frame that is not
/// mono8 or is smaller than the input is left out (its windows pass the camera pose through).
pub fn us_inputs(session: &Session) -> Result<std::collections::HashMap<u32, Vec<f32>>, RecordingError> {
    let images = session.decode::<Image>(topics::US_IMAGE)?;
    Ok(images
        .into_par_iter()
        .filter(|(_, i)| i.encoding == "mono8" && i.width as usize >= US_SIDE && i.height as usize >= US_SIDE)
        .filter(|(_, i)| i.data.len() >= (i.height as usize - 1) * i.step as usize + i.width as usize)
        .map(|(m, i)| {
            let (w, h, step) = (i.width as usize, i.height as usize, i.step as usize);
            let rows: Vec<u8> = (0..h).flat_map(|y| &i.data[y * step..y * step + w]).copied().collect();
            (m.sequence, us_input(&rows, w, h))
        })
        .collect())
}

/// What refining a tracked recording gave, beside the refined poses that replace its image poses.
pub struct RefineRun {
    pub samples: Vec<RefinedSample>,
    /// The Dual-Cam image poses before refinement.
    pub camera_images: Vec<ImageSample>,
    pub lag_frames: usize,
    pub lag_ns: Nanos,
    /// Per frame: the per-frame graphs (encoder and frame context), and the window model (one
    /// window per frame), ms each.
    pub frame_ms: Vec<f64>,
    pub window_ms: Vec<f64>,
    pub refined_windows: usize,
    pub skipped_windows: usize,
}

/// Refines a tracked recording with `model`, as the refine node would have live: the stage fed
/// in capture order, the lag from the nominal US frame rate. `result.images` become the refined poses.
pub fn refine_tracked(
    session: &Session,
    cfg: &TrackingConfig,
    result: &mut TrackResult,
    us: &[(u32, Nanos)],
    model: &mut RefineModel,
    us_fps: f64,
) -> Result<RefineRun, RecordingError> {
    let frames = refine_frames(cfg, result, us);
    let inputs = us_inputs(session)?;
    let period = (1e9 / us_fps) as Nanos;
    let lag = lag_frames(period);
    let err = |e: crate::refine::model::RefineError| RecordingError::Content { file: session.file.clone(), what: e.to_string() };
    let mut stage = RefineStage::new(model, lag);
    let mut samples = Vec::with_capacity(frames.len());
    for f in frames {
        let input = inputs.get(&f.sequence).map(|v| v.as_slice());
        samples.extend(stage.push(f, input).map_err(err)?);
    }
    samples.extend(stage.finish());
    let (refined_windows, skipped_windows) = (stage.refined_windows, stage.skipped_windows);
    let (frame_ms, window_ms) = stage.timing();
    let camera_images = std::mem::take(&mut result.images);
    let back = cfg.centre_offset().inverse();
    result.images = samples
        .iter()
        .map(|s| ImageSample {
            sequence: s.sequence,
            capture: s.capture,
            t_board_image: s.t_board_centre.map(|p| p * back),
            reason: if s.t_board_centre.is_some() { String::new() } else { s.reason.clone() },
        })
        .collect();
    Ok(RefineRun {
        samples,
        camera_images,
        lag_frames: lag,
        lag_ns: lag as Nanos * period,
        frame_ms,
        window_ms,
        refined_windows,
        skipped_windows,
    })
}

fn covariance36(c: &nalgebra::Matrix6<f64>) -> [f64; 36] {
    let mut out = [0.0; 36];
    for r in 0..6 {
        for k in 0..6 {
            out[6 * r + k] = c[(r, k)];
        }
    }
    out
}

/// Writes the input session with the tracking results added. With a refined result
/// `/sonotrack/image_pose` holds the refined poses, the Dual-Cam ones move to
/// `/sonotrack/camera_image_pose`, and a `refine` tracking-quality record per US frame says
/// whether it was refined (with the lag) or passed through, and why.
pub fn write_tracked_refined(
    input: &Session,
    cfg: &TrackingConfig,
    result: &TrackResult,
    refine: Option<&RefineRun>,
    out: &Path,
) -> Result<(), RecordingError> {
    let mut w = SessionWriter::create(out)?;
    for a in &input.attachments {
        w.attach(&a.name, &a.media_type, &a.data, input.messages.first().map_or(0, |m| m.log_time))?;
    }
    // New messages are logged when they could have been computed: with the frame they come from.
    enum New {
        View(usize, PoseWithCovarianceStamped),
        Probe(PoseWithCovarianceStamped),
        Image(PoseStamped, PoseStamped),
        CameraImage(PoseStamped),
        Quality(TrackingQuality),
    }
    let mut added: Vec<(Nanos, New)> = Vec::new();
    let quality = |t: Nanos, source: &str, valid: bool, reason: &str, tags: [usize; 2], rms: f64, cov: f64, crlb: f64| TrackingQuality {
        header: Header::new(t, "board"),
        source: source.into(),
        valid,
        reason: reason.into(),
        tags_left: tags[0] as u16,
        tags_right: tags[1] as u16,
        reprojection_rms_px: rms,
        covariance_trace: cov,
        crlb_translation_mm: crlb,
    };
    for (c, views) in result.views.iter().enumerate() {
        for v in views {
            let mut tags = [0, 0];
            tags[c] = v.tags_used;
            let name = ["left", "right"][c];
            if let Some(p) = v.t_board_probe {
                added.push((
                    v.t,
                    New::View(
                        c,
                        PoseWithCovarianceStamped { header: Header::new(v.t, "board"), pose: p, covariance: covariance36(&v.covariance) },
                    ),
                ));
            }
            added.push((
                v.t,
                New::Quality(quality(
                    v.t,
                    name,
                    v.t_board_probe.is_some(),
                    &v.reason,
                    tags,
                    v.reprojection_rms_px,
                    v.covariance.trace(),
                    f64::NAN,
                )),
            ));
        }
    }
    for f in &result.fused {
        match &f.estimate {
            Some(e) => {
                added.push((
                    f.t,
                    New::Probe(PoseWithCovarianceStamped {
                        header: Header::new(f.t, "board"),
                        pose: e.t_board_probe,
                        covariance: covariance36(&e.covariance),
                    }),
                ));
                added.push((
                    f.t,
                    New::Quality(quality(
                        f.t,
                        "dual",
                        true,
                        &f.reason,
                        e.tags_used,
                        e.reprojection_rms_px,
                        e.covariance.trace(),
                        e.crlb_translation_mm,
                    )),
                ));
            }
            None => added.push((f.t, New::Quality(quality(f.t, "dual", false, &f.reason, [0, 0], f64::NAN, f64::NAN, f64::NAN)))),
        }
    }
    let centre = cfg.centre_offset();
    for i in &result.images {
        match i.t_board_image {
            Some(p) => {
                let origin = PoseStamped { header: Header::new(i.capture, "board"), pose: p };
                let centre_pose: Isometry3<f64> = p * centre;
                added.push((i.capture, New::Image(origin, PoseStamped { header: Header::new(i.capture, "board"), pose: centre_pose })));
                added.push((i.capture, New::Quality(quality(i.capture, "image", true, "", [0, 0], f64::NAN, f64::NAN, f64::NAN))));
            }
            None => {
                added.push((i.capture, New::Quality(quality(i.capture, "image", false, &i.reason, [0, 0], f64::NAN, f64::NAN, f64::NAN))))
            }
        }
    }
    if let Some(r) = refine {
        for i in &r.camera_images {
            if let Some(p) = i.t_board_image {
                added.push((i.capture, New::CameraImage(PoseStamped { header: Header::new(i.capture, "board"), pose: p })));
            }
        }
        let lag = format!("lag {} frames ({:.0} ms)", r.lag_frames, r.lag_ns as f64 / 1e6);
        for s in &r.samples {
            let reason = if s.refined { format!("refined, {lag}") } else { format!("{}, {lag}", s.reason) };
            added.push((s.capture, New::Quality(quality(s.capture, "refine", s.refined, &reason, [0, 0], f64::NAN, f64::NAN, f64::NAN))));
        }
    }
    added.sort_by_key(|a| a.0);
    let mut k = 0;
    let write_new = |w: &mut SessionWriter<_>, (t, n): &(Nanos, New)| -> Result<(), SessionError> {
        match n {
            New::View(c, m) => w.write([topics::VIEW_POSE_LEFT, topics::VIEW_POSE_RIGHT][*c], m, *t, *t, None),
            New::Probe(m) => w.write(topics::PROBE_POSE, m, *t, *t, None),
            New::Image(o, c) => {
                w.write(topics::IMAGE_POSE, o, *t, *t, None)?;
                w.write(topics::IMAGE_CENTRE_POSE, c, *t, *t, None)
            }
            New::CameraImage(m) => w.write(topics::CAMERA_IMAGE_POSE, m, *t, *t, None),
            New::Quality(q) => w.write(topics::TRACKING_QUALITY, q, *t, *t, None),
        }
    };
    let mut inputs: Vec<&sonotrack_shared::session::RawMessage> = input.messages.iter().collect();
    inputs.sort_by_key(|m| m.log_time);
    for m in inputs {
        while k < added.len() && added[k].0 <= m.log_time {
            write_new(&mut w, &added[k])?;
            k += 1;
        }
        w.write_raw(&input.channels[&m.channel], m)?;
    }
    for a in &added[k..] {
        write_new(&mut w, a)?;
    }
    w.finish()?;
    Ok(())
}

/// Every US frame's pose in a tracked recording (what `process` wrote), in capture order, as the
/// serial link carries it: valid with `T_board_image` where `/sonotrack/image_pose` has one,
/// invalid where the tracking quality says the frame has none.
pub fn image_pose_stream(session: &Session) -> Result<Vec<sonotrack_shared::wire::ImagePose>, RecordingError> {
    use sonotrack_shared::wire::ImagePose;
    if session.channel_by_topic(topics::TRACKING_QUALITY).is_none() {
        return Err(RecordingError::Content {
            file: session.file.clone(),
            what: format!("no {}: not a tracked recording (run sonotrack-edge process first)", topics::TRACKING_QUALITY),
        });
    }
    let poses: std::collections::HashMap<Nanos, Isometry3<f64>> =
        session.decode::<PoseStamped>(topics::IMAGE_POSE)?.into_iter().map(|(_, p)| (p.header.stamp, p.pose)).collect();
    let sequence: std::collections::HashMap<Nanos, u32> = us_captures(session)?.into_iter().map(|(s, t)| (t, s)).collect();
    let mut out: Vec<ImagePose> = session
        .decode::<TrackingQuality>(topics::TRACKING_QUALITY)?
        .into_iter()
        .filter(|(_, q)| q.source == "image")
        .map(|(_, q)| {
            let t = q.header.stamp;
            let pose = if q.valid { poses.get(&t) } else { None };
            ImagePose::new(sequence.get(&t).copied().unwrap_or(0), t, pose)
        })
        .collect();
    out.sort_by_key(|p| p.capture_ns);
    Ok(out)
}

/// A tracked recording (what `process` wrote) as the OpenIGTLink stream the live edge sends, in
/// capture order: `ProbeToReference` at every fused probe pose; for every US frame with a pose,
/// `ImageToReference` and the frame itself as an IMAGE placed by it (as PLUS streams tracked
/// frames); a STATUS whenever the frames' validity changes (with the reason when they turn
/// invalid); after every US frame's pose a `TrackingState` STRING, as the links node sends it
/// (the tags and uncertainty of the last fused pose at or before the frame). Returns (capture
/// time, encoded message) pairs.
pub fn igtl_stream(session: &Session) -> Result<Vec<(Nanos, Vec<u8>)>, RecordingError> {
    use sonotrack_shared::igtl;
    let cal = session.calibration()?;
    let poses = image_pose_stream(session)?;
    let reasons: std::collections::HashMap<Nanos, String> = session
        .decode::<TrackingQuality>(topics::TRACKING_QUALITY)?
        .into_iter()
        .filter(|(_, q)| q.source == "image" && !q.valid)
        .map(|(_, q)| (q.header.stamp, q.reason))
        .collect();
    let frames: std::collections::HashMap<Nanos, Image> =
        session.decode::<Image>(topics::US_IMAGE)?.into_iter().map(|(_, i)| (i.header.stamp, i)).collect();
    let spacing = cal.ultrasound.pixel_spacing_mm;
    let mut out: Vec<(Nanos, Vec<u8>)> = Vec::new();
    let mut id = 0u32;
    let mut next_id = || {
        id += 1;
        id
    };
    // The fused poses' tags per camera and 1-sigma translation, by time, for TrackingState.
    let mut fused: Vec<(Nanos, [u32; 2], f64)> = Vec::new();
    for (_, p) in session.decode::<PoseWithCovarianceStamped>(topics::PROBE_POSE)? {
        out.push((p.header.stamp, igtl::transform("ProbeToReference", p.header.stamp, next_id(), &p.pose)));
        let sigma = (p.covariance[0] + p.covariance[7] + p.covariance[14]).sqrt();
        fused.push((p.header.stamp, [0, 0], sigma));
    }
    let tags: std::collections::HashMap<Nanos, [u32; 2]> = session
        .decode::<TrackingQuality>(topics::TRACKING_QUALITY)?
        .into_iter()
        .filter(|(_, q)| q.source == "dual" && q.valid)
        .map(|(_, q)| (q.header.stamp, [q.tags_left as u32, q.tags_right as u32]))
        .collect();
    for f in &mut fused {
        f.1 = tags.get(&f.0).copied().unwrap_or_default();
    }
    fused.sort_by_key(|f| f.0);
    // The US frames' device counter: a gap is a dropped frame.
    let mut sequences: Vec<(Nanos, u32)> =
        session.decode::<Image>(topics::US_IMAGE)?.into_iter().map(|(m, i)| (i.header.stamp, m.sequence)).collect();
    sequences.sort_by_key(|s| s.0);
    let (mut was_valid, mut received, mut dropped, mut without_pose, mut last_sequence) = (None, 0u64, 0u64, 0u64, None::<u32>);
    for p in &poses {
        let t = p.capture_ns;
        let valid = p.t_board_image().is_some();
        if let Ok(k) = sequences.binary_search_by_key(&t, |s| s.0) {
            let sequence = sequences[k].1;
            dropped += last_sequence.map_or(0, |l| sequence.saturating_sub(l).saturating_sub(1) as u64);
            last_sequence = Some(sequence);
        }
        received += 1;
        without_pose += !valid as u64;
        let probe = fused.partition_point(|f| f.0 <= t).checked_sub(1).map(|k| fused[k]);
        let state = crate::nodes::links::TrackingState {
            valid,
            reason: reasons.get(&t).map(|r| r.as_str()),
            tags: probe.map(|f| f.1),
            sigma_mm: probe.map(|f| f.2),
            us_received: received,
            us_dropped: dropped,
            images_without_pose: without_pose,
        };
        if was_valid != Some(valid) {
            let (code, name, text) = if valid {
                (1, "OK", "tracking".to_string())
            } else {
                (13, "TrackingInvalid", reasons.get(&t).cloned().unwrap_or_default())
            };
            out.push((t, igtl::status("Tracking", t, next_id(), code, name, &text)));
            was_valid = Some(valid);
        }
        let (Some(pose), Some(frame)) = (p.t_board_image(), frames.get(&t)) else {
            out.push((t, igtl::string(crate::nodes::links::TRACKING_STATE_DEVICE, t, next_id(), &state.text())));
            continue;
        };
        if frame.encoding != "mono8" || frame.step != frame.width {
            return Err(RecordingError::Content {
                file: session.file.clone(),
                what: format!("{} at {t}: {} with step {}, expected packed mono8", topics::US_IMAGE, frame.encoding, frame.step),
            });
        }
        out.push((t, igtl::transform("ImageToReference", t, next_id(), &pose)));
        let image = igtl::ImageFrame { width: frame.width as u16, height: frame.height as u16, pixels: &frame.data, spacing_mm: spacing };
        out.push((t, igtl::image("Image_Reference", t, next_id(), &image, &pose)));
        out.push((t, igtl::string(crate::nodes::links::TRACKING_STATE_DEVICE, t, next_id(), &state.text())));
    }
    // Stable: a frame's messages keep their order (its TrackingState after its IMAGE).
    out.sort_by_key(|m| m.0);
    Ok(out)
}
