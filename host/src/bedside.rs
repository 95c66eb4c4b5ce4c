//! The bedside view's picture of a scan: what `sonotrack-host live --web` shows the operator, as
//! the messages of `host/web/PROTOCOL.md`. Pure: frames, tracking states and the live volume in;
//! JSON text out. The web server that carries it is [`crate::web`].
//!
//! - Tracking: the edge's `TrackingState` STRING after each frame's pose (tags per camera, the
//!   pose's validity and 1-sigma uncertainty, the frames it dropped).
//! - The sweep: the image plane's speed along its own normal, against the fastest sweep that
//!   leaves no voxel between two frames unreached at this frame rate and voxel size.
//! - Coverage: the swept planes' outlines and the share of a region of interest reached.
//! - The volume: three orthogonal slices through a picked point and the latest B-mode frame, as
//!   base64 PNG.

use std::collections::VecDeque;

use base64::Engine;
use nalgebra::{Matrix4, Vector3, Vector4};

use crate::live::{LiveVolume, Plane, Slice};
use crate::plus::Interpolation;

/// What the edge says of tracking after each frame's pose (`TrackingState`, a JSON STRING; see
/// the edge's links node). Unknown values are `None`.
#[derive(Clone, Debug, Default, PartialEq, serde::Deserialize)]
pub struct TrackingState {
    pub valid: bool,
    pub reason: Option<String>,
    /// Tags each camera contributed to the last probe pose.
    pub tags: Option<[u32; 2]>,
    pub sigma_mm: Option<f64>,
    pub us_dropped: u64,
    pub images_without_pose: u64,
}

impl TrackingState {
    /// Reads the STRING's text; what is not such an object is named.
    pub fn parse(text: &str) -> Result<Self, String> {
        serde_json::from_str(text).map_err(|e| format!("TrackingState {text:?}: {e}; expected the edge's JSON object"))
    }
}

/// How far back the sweep speed looks: long enough to average a hand's tremor out, short
/// enough to follow a change of pace.
const SPEED_WINDOW_S: f64 = 0.5;
/// How far back the frame rate is counted.
const RATE_WINDOW_S: f64 = 2.0;
/// Frames kept for both: two seconds of a 250 frames/s stream.
const MAX_RECENT: usize = 500;

/// The image plane's recent centres and normals, for its speed and the frame rate.
#[derive(Default)]
pub struct SweepMeter {
    recent: VecDeque<(f64, Vector3<f64>, Vector3<f64>)>,
}

impl SweepMeter {
    /// A frame captured at `t_s` (its own stamp, seconds), placed by `t_reference_pixel`.
    pub fn push(&mut self, t_s: f64, t_reference_pixel: &Matrix4<f64>, width: usize, height: usize) {
        let centre = (t_reference_pixel * Vector4::new((width as f64 - 1.0) / 2.0, (height as f64 - 1.0) / 2.0, 0.0, 1.0)).xyz();
        let normal = t_reference_pixel.fixed_view::<3, 1>(0, 0).cross(&t_reference_pixel.fixed_view::<3, 1>(0, 1));
        let normal = normal.try_normalize(0.0).unwrap_or_else(Vector3::z);
        // A stamp that goes back (a replay restarted, a clock stepped) starts the window again.
        if self.recent.back().is_some_and(|&(t, _, _)| t_s < t) {
            self.recent.clear();
        }
        self.recent.push_back((t_s, centre, normal));
        // Bounded by count too: a sender whose stamps stand still would fill it without end.
        while self.recent.front().is_some_and(|&(t, _, _)| t < t_s - RATE_WINDOW_S) || self.recent.len() > MAX_RECENT {
            self.recent.pop_front();
        }
    }

    /// Frames a second over the last two seconds.
    pub fn frame_rate_hz(&self) -> Option<f64> {
        let (first, last) = (self.recent.front()?, self.recent.back()?);
        let span = last.0 - first.0;
        (span > 0.0).then(|| (self.recent.len() - 1) as f64 / span)
    }

    /// The plane's speed along its normal over the last half second, mm/s: the motion that
    /// opens gaps between frames (sliding within the plane opens none).
    pub fn speed_mm_s(&self) -> Option<f64> {
        let &(t1, c1, n1) = self.recent.back()?;
        let &(t0, c0, _) = self.recent.iter().find(|(t, _, _)| *t >= t1 - SPEED_WINDOW_S)?;
        (t1 > t0).then(|| (c1 - c0).dot(&n1).abs() / (t1 - t0))
    }
}

/// The sweep speeds that fill the grid, mm/s: at most the speed at which consecutive frames lie
/// as far apart as the interpolation bridges (a trilinear pixel reaches the two voxels on either
/// side, so 2 voxels; a nearest one only its own, 1), at least a quarter of that (slower only
/// takes longer and lets the tissue move).
pub fn recommended_speed_mm_s(frame_rate_hz: f64, spacing_mm: f64, interpolation: Interpolation) -> [f64; 2] {
    let bridged = match interpolation {
        Interpolation::Linear => 2.0,
        Interpolation::NearestNeighbor => 1.0,
    };
    let fastest = frame_rate_hz * spacing_mm * bridged;
    [fastest / 4.0, fastest]
}

/// A frame's outline in the reference frame (mm): the centres of its first pixel, the end of
/// its first row, the end of its last row and the start of its last row.
pub fn frame_outline(t_reference_pixel: &Matrix4<f64>, width: usize, height: usize) -> [[f64; 3]; 4] {
    let (w, h) = ((width.max(1) - 1) as f64, (height.max(1) - 1) as f64);
    [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)].map(|(c, r)| {
        let p = t_reference_pixel * Vector4::new(c, r, 0.0, 1.0);
        [p.x, p.y, p.z]
    })
}

/// The image centre of a frame (mm).
pub fn frame_centre(t_reference_pixel: &Matrix4<f64>, width: usize, height: usize) -> [f64; 3] {
    let p = t_reference_pixel * Vector4::new((width as f64 - 1.0) / 2.0, (height as f64 - 1.0) / 2.0, 0.0, 1.0);
    [p.x, p.y, p.z]
}

/// 8-bit grey pixels as a PNG, in base64. Fast compression: a slice goes out several times a
/// second, and B-mode speckle does not compress much further anyway.
pub fn grey_png_base64(width: usize, height: usize, pixels: &[u8]) -> Result<String, String> {
    let mut out = Vec::with_capacity(pixels.len() / 2 + 64);
    {
        let mut e = png::Encoder::new(&mut out, width as u32, height as u32);
        e.set_color(png::ColorType::Grayscale);
        e.set_depth(png::BitDepth::Eight);
        e.set_compression(png::Compression::Fast);
        e.set_filter(png::FilterType::Sub);
        let mut w = e.write_header().map_err(|e| format!("PNG {width}x{height}: {e}"))?;
        w.write_image_data(pixels).map_err(|e| format!("PNG {width}x{height}: {e}"))?;
    }
    Ok(base64::engine::general_purpose::STANDARD.encode(out))
}

/// The widest B-mode frame the view is sent: a tablet's pane shows no more.
pub const BMODE_MAX_WIDTH: usize = 320;

/// A frame shrunk by a whole factor to at most [`BMODE_MAX_WIDTH`] columns (each output pixel
/// the mean of its block).
pub fn shrink_frame(width: usize, height: usize, pixels: &[u8]) -> (usize, usize, Vec<u8>) {
    // Never so far that a short frame loses all its rows.
    let f = width.div_ceil(BMODE_MAX_WIDTH).clamp(1, height.max(1));
    if f == 1 {
        return (width, height, pixels.to_vec());
    }
    let (w, h) = (width / f, height / f);
    let mut out = Vec::with_capacity(w * h);
    for r in 0..h {
        for c in 0..w {
            let mut sum = 0u32;
            for y in r * f..(r + 1) * f {
                sum += pixels[y * width + c * f..y * width + (c + 1) * f].iter().map(|&v| v as u32).sum::<u32>();
            }
            out.push((sum / (f * f) as u32) as u8);
        }
    }
    (w, h, out)
}

fn plane_json(s: &Slice) -> Result<serde_json::Value, String> {
    Ok(serde_json::json!({
        "name": s.plane.name(),
        "png": grey_png_base64(s.width, s.height, &s.values)?,
        "width": s.width, "height": s.height,
        "origin": s.origin, "u": s.u, "v": s.v,
    }))
}

/// The `slices` message: the volume's three planes through `point` and the latest frame.
pub fn slices_message(
    id: u64,
    volume: &LiveVolume,
    point: [f64; 3],
    bmode: Option<(usize, usize, &[u8])>,
) -> Result<Option<String>, String> {
    let mut planes = Vec::with_capacity(3);
    for plane in Plane::ALL {
        match volume.slice(plane, point) {
            Some(s) => planes.push(plane_json(&s)?),
            None => return Ok(None),
        }
    }
    let bmode = match bmode.filter(|&(w, h, _)| w > 0 && h > 0) {
        Some((w, h, pixels)) => {
            let (w, h, small) = shrink_frame(w, h, pixels);
            serde_json::json!({"png": grey_png_base64(w, h, &small)?, "width": w, "height": h})
        }
        None => serde_json::Value::Null,
    };
    Ok(Some(
        serde_json::json!({"type": "slices", "id": id, "frames": volume.frames, "point": point, "planes": planes, "bmode": bmode})
            .to_string(),
    ))
}

/// The point the slices go through before the operator picks one: the middle of what has been
/// scanned so far.
pub fn default_point(volume: &LiveVolume) -> Option<[f64; 3]> {
    let g = volume.bounds()?;
    Some(std::array::from_fn(|a| g.origin[a] + (g.dims[a] as f64 - 1.0) / 2.0 * g.spacing[a]))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plane_at(z_mm: f64, x_mm: f64) -> Matrix4<f64> {
        // Columns along x, rows down z: the image plane is x-z, its normal along y.
        let mut m = Matrix4::zeros();
        (m[(0, 0)], m[(2, 1)], m[(1, 3)], m[(0, 3)], m[(2, 3)], m[(3, 3)]) = (0.2, -0.2, z_mm, x_mm, 0.0, 1.0);
        m
    }

    #[test]
    fn the_sweep_speed_is_the_motion_across_the_plane_and_the_rate_is_counted() {
        let mut meter = SweepMeter::default();
        assert_eq!((meter.speed_mm_s(), meter.frame_rate_hz()), (None, None));
        // 30 frames a second, 6 mm/s across the plane (y) and 20 mm/s within it (x).
        for k in 0..90 {
            let t = k as f64 / 30.0;
            meter.push(t, &plane_at(6.0 * t, 20.0 * t), 100, 80);
        }
        assert!((meter.speed_mm_s().unwrap() - 6.0).abs() < 1e-9, "{:?}", meter.speed_mm_s());
        assert!((meter.frame_rate_hz().unwrap() - 30.0).abs() < 1e-9);
        // A replay that starts again is a new sweep, not a leap backwards.
        meter.push(0.0, &plane_at(0.0, 0.0), 100, 80);
        assert_eq!(meter.speed_mm_s(), None);
        let [slow, fast] = recommended_speed_mm_s(30.0, 0.25, Interpolation::Linear);
        assert_eq!((slow, fast), (3.75, 15.0));
        assert_eq!(recommended_speed_mm_s(30.0, 0.25, Interpolation::NearestNeighbor)[1], 7.5);
    }

    #[test]
    fn outlines_centres_and_the_tracking_state_read_as_documented() {
        let m = plane_at(3.0, 1.0);
        let o = frame_outline(&m, 11, 6);
        assert_eq!(o[0], [1.0, 3.0, 0.0]);
        assert!((o[2][0] - 3.0).abs() < 1e-12 && (o[2][2] + 1.0).abs() < 1e-12);
        assert!((frame_centre(&m, 11, 6)[0] - 2.0).abs() < 1e-12);
        let s = TrackingState::parse(
            r#"{"valid":false,"reason":"no tag seen","tags":[0,3],"sigma_mm":null,"us_received":9,"us_dropped":1,"images_without_pose":2}"#,
        )
        .unwrap();
        assert_eq!((s.valid, s.tags, s.sigma_mm, s.reason.as_deref()), (false, Some([0, 3]), None, Some("no tag seen")));
        assert!(TrackingState::parse("tracking").unwrap_err().contains("TrackingState \"tracking\""));
    }

    #[test]
    fn the_slices_message_carries_pngs_that_decode_to_the_slices() {
        let pixels: Vec<u8> = (0..640 * 48).map(|i| (i % 200 + 1) as u8).collect();
        let mut volume = LiveVolume::new(0.5, Interpolation::Linear);
        assert_eq!(slices_message(0, &volume, [0.0; 3], None).unwrap(), None);
        for k in 0..6 {
            let m = plane_at(0.3 * k as f64, 0.0);
            volume.add(&crate::compound::Frame { pixels: &pixels, width: 640, height: 48, t_reference_pixel: m }).unwrap();
        }
        let point = default_point(&volume).unwrap();
        let text = slices_message(4, &volume, point, Some((640, 48, &pixels))).unwrap().unwrap();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!((v["type"].as_str(), v["id"].as_u64(), v["frames"].as_u64()), (Some("slices"), Some(4), Some(6)));
        for (k, plane) in Plane::ALL.iter().enumerate() {
            let p = &v["planes"][k];
            let png = base64::engine::general_purpose::STANDARD.decode(p["png"].as_str().unwrap()).unwrap();
            let mut reader = png::Decoder::new(std::io::Cursor::new(png)).read_info().unwrap();
            let mut buf = vec![0; reader.output_buffer_size()];
            let info = reader.next_frame(&mut buf).unwrap();
            let s = volume.slice(*plane, point).unwrap();
            assert_eq!((info.width as usize, info.height as usize, &buf[..info.buffer_size()]), (s.width, s.height, &s.values[..]));
            assert_eq!(p["name"], plane.name());
        }
        // The frame shrunk to 320 columns, each pixel its 2x2 block's mean.
        assert_eq!((v["bmode"]["width"].as_u64(), v["bmode"]["height"].as_u64()), (Some(320), Some(24)));
        assert_eq!(shrink_frame(1000, 3, &vec![7; 3000]).1, 1, "a short, wide frame keeps a row");
        let (_, _, small) = shrink_frame(640, 48, &pixels);
        assert_eq!(small[1], ((pixels[2] as u32 + pixels[3] as u32 + pixels[642] as u32 + pixels[643] as u32) / 4) as u8);
    }
}
