//! A sonotrack session as frames to compound: every US frame (`/us/image_raw`) with the pose of
//! its image origin in the board, from the edge (`/sonotrack/image_pose`, written by `process` or
//! the recorder; matched by stamp) or from the simulator's ground truth (`/gt/image_pose`, matched
//! by the frame's sequence number), and the calibration's pixel spacing (the true one for the
//! truth's frames, where the simulator attached it). A frame without a pose is left out and
//! counted.

use nalgebra::Matrix4;
use sonotrack_shared::session::msgs::{Image, PoseStamped};
use sonotrack_shared::session::{topics, Session, SessionError};

/// Where the poses come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PoseSource {
    /// The edge's: `/sonotrack/image_pose`.
    Edge,
    /// The simulator's ground truth: `/gt/image_pose`.
    GroundTruth,
}

impl PoseSource {
    pub fn topic(self) -> &'static str {
        match self {
            PoseSource::Edge => topics::IMAGE_POSE,
            PoseSource::GroundTruth => topics::GT_IMAGE_POSE,
        }
    }
}

/// US frames with their `T_board_pixel` (pixel column, row, 0 to board millimetres).
pub struct SessionFrames {
    pub width: usize,
    pub height: usize,
    pub pixels: Vec<Vec<u8>>,
    pub t_board_pixel: Vec<Matrix4<f64>>,
    /// Each frame's sequence number and `T_board_image`.
    pub sequences: Vec<u32>,
    pub t_board_image: Vec<nalgebra::Isometry3<f64>>,
    pub without_pose: usize,
}

impl SessionFrames {
    /// The frames as the compounding takes them.
    pub fn frames(&self) -> Vec<crate::compound::Frame<'_>> {
        self.pixels
            .iter()
            .zip(&self.t_board_pixel)
            .map(|(p, m)| crate::compound::Frame { pixels: p, width: self.width, height: self.height, t_reference_pixel: *m })
            .collect()
    }
}

pub fn session_frames(session: &Session, poses: PoseSource) -> Result<SessionFrames, SessionError> {
    frames_of(session, topics::US_IMAGE, poses)
}

/// The frames of any per-US-frame image topic (`/us/image_raw`, the simulator's vessel masks on
/// `/gt/us_label`) with their poses.
pub fn frames_of(session: &Session, image_topic: &str, poses: PoseSource) -> Result<SessionFrames, SessionError> {
    let bad = |topic: &str, what: String| SessionError::Topic { file: session.file.clone(), topic: topic.into(), what };
    // The truth's frames are placed by the true pixel spacing where the session carries it: a
    // holder calibrated as estimated has its spacing slightly off, and the truth must not be.
    let cal = match poses {
        PoseSource::GroundTruth => session.true_calibration()?.map_or_else(|| session.calibration(), Ok)?,
        PoseSource::Edge => session.calibration()?,
    };
    let [sx, sy] = cal.ultrasound.pixel_spacing_mm;
    if session.channel_by_topic(poses.topic()).is_none() {
        return Err(bad(
            poses.topic(),
            format!(
                "missing: {}",
                match poses {
                    PoseSource::Edge => "track it first (sonotrack-edge process), or use --poses gt",
                    PoseSource::GroundTruth => "not a simulated session; use --poses edge",
                }
            ),
        ));
    }
    // The edge stamps a frame's pose with the frame's own stamp; the simulator's truth is at the
    // frame's true capture time, so it is found by the frame's sequence number instead.
    let key = |sequence: u32, stamp: i64| match poses {
        PoseSource::Edge => stamp,
        PoseSource::GroundTruth => sequence as i64,
    };
    let by_key: std::collections::HashMap<i64, nalgebra::Isometry3<f64>> =
        session.decode::<PoseStamped>(poses.topic())?.into_iter().map(|(m, p)| (key(m.sequence, p.header.stamp), p.pose)).collect();
    let scale = Matrix4::new_nonuniform_scaling(&nalgebra::Vector3::new(sx, sy, 1.0));
    let mut out = SessionFrames {
        width: 0,
        height: 0,
        pixels: Vec::new(),
        t_board_pixel: Vec::new(),
        sequences: Vec::new(),
        t_board_image: Vec::new(),
        without_pose: 0,
    };
    if session.channel_by_topic(image_topic).is_none() {
        return Err(bad(image_topic, "missing".into()));
    }
    for (m, image) in session.decode::<Image>(image_topic)? {
        if image.encoding != "mono8" || image.step != image.width {
            return Err(bad(image_topic, format!("{} with step {}, expected packed mono8", image.encoding, image.step)));
        }
        if out.pixels.is_empty() {
            (out.width, out.height) = (image.width as usize, image.height as usize);
        } else if (out.width, out.height) != (image.width as usize, image.height as usize) {
            return Err(bad(image_topic, format!("frames change size to {}x{}", image.width, image.height)));
        }
        match by_key.get(&key(m.sequence, image.header.stamp)) {
            Some(p) => {
                out.t_board_pixel.push(p.to_homogeneous() * scale);
                out.pixels.push(image.data);
                out.sequences.push(m.sequence);
                out.t_board_image.push(*p);
            }
            None => out.without_pose += 1,
        }
    }
    Ok(out)
}

/// Why user-supplied masks could not be taken.
#[derive(Debug, thiserror::Error)]
pub enum MaskError {
    #[error("{file}: {what}")]
    Mask { file: String, what: String },
}

/// Puts each frame's mask in place of its pixels: `dir/NNNNNN.png` (the frame's sequence number,
/// six digits), 8-bit grey, the frame's size, 255 inside. Frames without a mask are left out and
/// counted; returns how many.
pub fn use_masks(sf: &mut SessionFrames, dir: &std::path::Path) -> Result<usize, MaskError> {
    let mut kept = 0;
    let mut missing = 0;
    for k in 0..sf.pixels.len() {
        let path = dir.join(format!("{:06}.png", sf.sequences[k]));
        let file = path.display().to_string();
        let bad = |what: String| MaskError::Mask { file: file.clone(), what };
        let Ok(f) = std::fs::File::open(&path) else {
            missing += 1;
            continue;
        };
        let mut decoder = png::Decoder::new(std::io::BufReader::new(f));
        decoder.set_transformations(png::Transformations::EXPAND);
        let mut reader = decoder.read_info().map_err(|e| bad(format!("PNG: {e}")))?;
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).map_err(|e| bad(format!("PNG: {e}")))?;
        if info.color_type != png::ColorType::Grayscale || info.bit_depth != png::BitDepth::Eight {
            return Err(bad(format!("{:?} {:?}: expected an 8-bit grey mask", info.color_type, info.bit_depth)));
        }
        if (info.width as usize, info.height as usize) != (sf.width, sf.height) {
            return Err(bad(format!("{}x{}: the US frames are {}x{}", info.width, info.height, sf.width, sf.height)));
        }
        buf.truncate(sf.width * sf.height);
        sf.pixels[kept] = buf;
        sf.t_board_pixel[kept] = sf.t_board_pixel[k];
        sf.sequences[kept] = sf.sequences[k];
        sf.t_board_image[kept] = sf.t_board_image[k];
        kept += 1;
    }
    sf.pixels.truncate(kept);
    sf.t_board_pixel.truncate(kept);
    sf.sequences.truncate(kept);
    sf.t_board_image.truncate(kept);
    sf.without_pose += missing;
    Ok(missing)
}
