//! `calibration.toml`: everything the edge must know about one probe holder.
//!
//! Per camera: intrinsics (pinhole + plumb_bob), the rolling-shutter timing and `T_probe_cam`; the
//! ultrasound image: crop rectangle in grabber pixels, output size, pixel spacing, `T_probe_image`;
//! per-stream latency offsets; the board. Values are kept exactly as written (arrays, not nalgebra
//! types), so a file read and written again is the same file. Every field is checked on load; an
//! error names the file and the field (`cameras.left.fx`) and says what was expected.

use std::collections::BTreeMap;
use std::path::Path;

use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

use crate::board::{Board, TagFamily};

/// A calibration file that could not be used.
#[derive(Debug, thiserror::Error)]
pub enum CalibrationError {
    #[error("{file}: cannot read: {source}")]
    Io { file: String, source: std::io::Error },
    #[error("{file}: {message}")]
    Syntax { file: String, message: String },
    #[error("{file}: field `{field}`: expected {expected}, found {found}")]
    Field { file: String, field: String, expected: String, found: String },
    #[error("cannot serialise calibration: {0}")]
    Serialise(String),
}

/// A rigid transform as written in the file: translation (mm) and a unit quaternion (x, y, z, w).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransformEntry {
    pub translation_mm: [f64; 3],
    pub rotation_xyzw: [f64; 4],
}

impl TransformEntry {
    pub fn from_pose(t: &Isometry3<f64>) -> Self {
        let p = t.translation.vector;
        TransformEntry { translation_mm: [p.x, p.y, p.z], rotation_xyzw: crate::se3::xyzw(&t.rotation) }
    }

    pub fn to_pose(&self) -> Isometry3<f64> {
        crate::se3::pose_from_xyzw(self.translation_mm, self.rotation_xyzw).expect("calibration files are validated on load (`transform`)")
    }
}

/// One camera's intrinsics, timing and mounting.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraCalibration {
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    /// Only `plumb_bob` (OpenCV's k1 k2 p1 p2 k3) is accepted.
    pub distortion_model: String,
    /// `[k1, k2, p1, p2, k3]`.
    pub distortion: [f64; 5],
    /// Rolling shutter: time from the start of one row's exposure to the next row's, ns (0 = global shutter).
    pub line_time_ns: i64,
    /// Exposure of one row, ns.
    pub exposure_ns: i64,
    #[serde(rename = "T_probe_cam")]
    pub t_probe_cam: TransformEntry,
}

impl CameraCalibration {
    /// The camera model of these intrinsics.
    pub fn pinhole(&self) -> crate::camera::PinholeCamera {
        crate::camera::PinholeCamera {
            width: self.width,
            height: self.height,
            fx: self.fx,
            fy: self.fy,
            cx: self.cx,
            cy: self.cy,
            d: self.distortion,
            rational: None,
        }
    }
}

/// An axis-aligned rectangle in grabber pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rect {
    pub x: u32,
    pub y: u32,
    pub width: u32,
    pub height: u32,
}

/// Where the B-mode image is in the grabber's frame and where its plane is on the probe.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UltrasoundCalibration {
    pub grabber_width: u32,
    pub grabber_height: u32,
    /// The B-mode rectangle in grabber pixels.
    pub crop: Rect,
    pub output_width: u32,
    pub output_height: u32,
    /// Spacing of output pixels, mm: `[along columns (x), along rows (y, depth)]`.
    pub pixel_spacing_mm: [f64; 2],
    /// Image frame: origin at the centre of output pixel (0,0), x along columns, y along rows.
    #[serde(rename = "T_probe_image")]
    pub t_probe_image: TransformEntry,
}

/// The board as data.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoardEntry {
    pub rows: u32,
    pub cols: u32,
    pub tag_size_mm: f64,
    pub gap_mm: f64,
    pub family: TagFamily,
}

impl From<Board> for BoardEntry {
    fn from(b: Board) -> Self {
        BoardEntry { rows: b.rows, cols: b.cols, tag_size_mm: b.tag_size_mm, gap_mm: b.gap_mm, family: b.family }
    }
}

impl BoardEntry {
    pub fn to_board(&self) -> Board {
        Board { rows: self.rows, cols: self.cols, tag_size_mm: self.tag_size_mm, gap_mm: self.gap_mm, family: self.family }
    }
}

/// Latency offsets, ns: the capture time of a sample is its device stamp minus its stream's offset.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LatencyEntry {
    pub cam_left: i64,
    pub cam_right: i64,
    pub us: i64,
    /// The tracker stamps on its own clock: this offset maps its stamps onto the edge's clock.
    pub tracker: i64,
}

/// The whole file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    pub board: BoardEntry,
    /// Keyed by camera name: `left` and `right`.
    pub cameras: BTreeMap<String, CameraCalibration>,
    pub ultrasound: UltrasoundCalibration,
    pub latency_ns: LatencyEntry,
}

/// The camera names the system expects, in the order it publishes them.
pub const CAMERA_NAMES: [&str; 2] = ["left", "right"];

impl Calibration {
    /// Reads and validates a calibration file.
    pub fn load(path: &Path) -> Result<Self, CalibrationError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| CalibrationError::Io { file: file.clone(), source })?;
        Self::from_toml_str(&text, &file)
    }

    /// Parses and validates calibration text; `origin` names where it came from in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, CalibrationError> {
        let cal: Calibration =
            toml::from_str(text).map_err(|e| CalibrationError::Syntax { file: origin.to_string(), message: e.to_string() })?;
        cal.validate(origin)?;
        Ok(cal)
    }

    /// The TOML text; parsing it gives back an equal value.
    pub fn to_toml_string(&self) -> Result<String, CalibrationError> {
        toml::to_string(self).map_err(|e| CalibrationError::Serialise(e.to_string()))
    }

    pub fn camera(&self, name: &str) -> Option<&CameraCalibration> {
        self.cameras.get(name)
    }

    pub fn board(&self) -> Board {
        self.board.to_board()
    }

    /// Checks every range the rest of the system relies on.
    pub fn validate(&self, origin: &str) -> Result<(), CalibrationError> {
        let err = |field: String, expected: &str, found: String| CalibrationError::Field {
            file: origin.to_string(),
            field,
            expected: expected.to_string(),
            found,
        };
        let b = &self.board;
        if b.rows == 0 || b.cols == 0 {
            return Err(err("board.rows/cols".into(), "at least one row and one column", format!("{}x{}", b.rows, b.cols)));
        }
        if b.rows as u64 * b.cols as u64 > b.family.code_count() as u64 {
            return Err(err(
                "board.rows".into(),
                &format!("at most {} tags for the family", b.family.code_count()),
                format!("{}", b.rows * b.cols),
            ));
        }
        positive(b.tag_size_mm, "board.tag_size_mm", origin)?;
        if !(b.gap_mm.is_finite() && b.gap_mm >= 0.0) {
            return Err(err("board.gap_mm".into(), "a finite value >= 0", b.gap_mm.to_string()));
        }
        for name in CAMERA_NAMES {
            if !self.cameras.contains_key(name) {
                return Err(err(format!("cameras.{name}"), "a camera block", "none".into()));
            }
        }
        for (name, c) in &self.cameras {
            if !CAMERA_NAMES.contains(&name.as_str()) {
                return Err(err(format!("cameras.{name}"), "a camera named left or right", name.clone()));
            }
            let f = |k: &str| format!("cameras.{name}.{k}");
            if c.width == 0 || c.height == 0 {
                return Err(err(f("width"), "a non-zero image size", format!("{}x{}", c.width, c.height)));
            }
            positive(c.fx, &f("fx"), origin)?;
            positive(c.fy, &f("fy"), origin)?;
            in_range(c.cx, 0.0, c.width as f64, &f("cx"), origin)?;
            in_range(c.cy, 0.0, c.height as f64, &f("cy"), origin)?;
            if c.distortion_model != "plumb_bob" {
                return Err(err(f("distortion_model"), "\"plumb_bob\"", format!("{:?}", c.distortion_model)));
            }
            for (k, v) in c.distortion.iter().enumerate() {
                in_range(*v, -10.0, 10.0, &format!("{}[{k}]", f("distortion")), origin)?;
            }
            if c.line_time_ns < 0 || c.line_time_ns.checked_mul(c.height as i64).is_none_or(|t| t > 100_000_000) {
                return Err(err(f("line_time_ns"), "0 to 100 ms of readout per frame", c.line_time_ns.to_string()));
            }
            if c.exposure_ns <= 0 || c.exposure_ns > 1_000_000_000 {
                return Err(err(f("exposure_ns"), "1 ns to 1 s", c.exposure_ns.to_string()));
            }
            transform(&c.t_probe_cam, &f("T_probe_cam"), origin)?;
        }
        let u = &self.ultrasound;
        if u.crop.width == 0
            || u.crop.height == 0
            || u.crop.x as u64 + u.crop.width as u64 > u.grabber_width as u64
            || u.crop.y as u64 + u.crop.height as u64 > u.grabber_height as u64
        {
            return Err(err(
                "ultrasound.crop".into(),
                &format!("a non-empty rectangle inside the {}x{} grabber frame", u.grabber_width, u.grabber_height),
                format!("{}x{} at ({}, {})", u.crop.width, u.crop.height, u.crop.x, u.crop.y),
            ));
        }
        if u.output_width == 0 || u.output_height == 0 {
            return Err(err("ultrasound.output_width".into(), "a non-zero output size", format!("{}x{}", u.output_width, u.output_height)));
        }
        positive(u.pixel_spacing_mm[0], "ultrasound.pixel_spacing_mm[0]", origin)?;
        positive(u.pixel_spacing_mm[1], "ultrasound.pixel_spacing_mm[1]", origin)?;
        transform(&u.t_probe_image, "ultrasound.T_probe_image", origin)?;
        let l = &self.latency_ns;
        for (k, v) in [("cam_left", l.cam_left), ("cam_right", l.cam_right), ("us", l.us)] {
            if v.abs() > 2_000_000_000 {
                return Err(err(format!("latency_ns.{k}"), "an offset within +-2 s", v.to_string()));
            }
        }
        Ok(())
    }
}

fn positive(v: f64, field: &str, origin: &str) -> Result<(), CalibrationError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(CalibrationError::Field {
            file: origin.into(),
            field: field.into(),
            expected: "a finite value > 0".into(),
            found: v.to_string(),
        })
    }
}

fn in_range(v: f64, lo: f64, hi: f64, field: &str, origin: &str) -> Result<(), CalibrationError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(CalibrationError::Field {
            file: origin.into(),
            field: field.into(),
            expected: format!("a value in [{lo}, {hi}]"),
            found: v.to_string(),
        })
    }
}

fn transform(t: &TransformEntry, field: &str, origin: &str) -> Result<(), CalibrationError> {
    let bad = |expected: &str, found: String| CalibrationError::Field {
        file: origin.into(),
        field: field.into(),
        expected: expected.into(),
        found,
    };
    if t.translation_mm.iter().any(|v| !v.is_finite() || v.abs() > 10_000.0) {
        return Err(bad("a translation within 10 m", format!("{:?}", t.translation_mm)));
    }
    if let Err(e) = crate::se3::rotation_from_xyzw(t.rotation_xyzw) {
        return Err(bad("a unit quaternion (x, y, z, w) in rotation_xyzw", e.to_string()));
    }
    Ok(())
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::se3::from_report_vector;

    pub(crate) fn example() -> Calibration {
        let cam = |yaw: f64| CameraCalibration {
            width: 640,
            height: 480,
            fx: 361.3,
            fy: 361.1,
            cx: 319.7,
            cy: 240.2,
            distortion_model: "plumb_bob".into(),
            distortion: [-0.3, 0.09, 0.0004, -0.0002, -0.012],
            line_time_ns: 41_666,
            exposure_ns: 8_000_000,
            t_probe_cam: TransformEntry::from_pose(&from_report_vector(&[60.0, 0.0, -180.0, 170.0, 20.0, yaw])),
        };
        Calibration {
            board: Board::default().into(),
            cameras: [("left".to_string(), cam(90.0)), ("right".to_string(), cam(-90.0))].into_iter().collect(),
            ultrasound: UltrasoundCalibration {
                grabber_width: 1920,
                grabber_height: 1080,
                crop: Rect { x: 480, y: 100, width: 912, height: 960 },
                output_width: 256,
                output_height: 256,
                pixel_spacing_mm: [38.0 / 256.0, 40.0 / 256.0],
                t_probe_image: TransformEntry::from_pose(&from_report_vector(&[-19.0, 0.0, 10.0, -90.0, 0.0, 0.0])),
            },
            latency_ns: LatencyEntry { cam_left: 2_000_000, cam_right: 2_500_000, us: 80_000_000, tracker: -1_000_000 },
        }
    }

    #[test]
    fn round_trips_exactly() {
        let cal = example();
        let text = cal.to_toml_string().unwrap();
        let back = Calibration::from_toml_str(&text, "mem.toml").unwrap();
        assert_eq!(back, cal);
        assert_eq!(back.to_toml_string().unwrap(), text);
    }

    fn error_for(edit: impl Fn(&str) -> String) -> String {
        let text = edit(&example().to_toml_string().unwrap());
        Calibration::from_toml_str(&text, "probe7.toml").unwrap_err().to_string()
    }

    #[test]
    // 0.7071 is typed to four decimals on purpose, as a user would: not FRAC_1_SQRT_2.
    #[allow(clippy::approx_constant)]
    fn a_rotation_that_is_not_a_unit_quaternion_is_named() {
        let mut cal = example();
        cal.cameras.get_mut("left").unwrap().t_probe_cam.rotation_xyzw = [0.0, 0.0, 0.0, 1.01];
        let e = cal.validate("probe7.toml").unwrap_err().to_string();
        assert!(e.contains("probe7.toml") && e.contains("rotation_xyzw") && e.contains("quaternion norm 1.01"), "{e}");
        // Four decimals typed by hand are a rotation (normalised on use).
        cal.cameras.get_mut("left").unwrap().t_probe_cam.rotation_xyzw = [0.0, 0.7071, 0.0, 0.7071];
        cal.validate("probe7.toml").unwrap();
        let q = cal.cameras["left"].t_probe_cam.to_pose().rotation;
        assert!((q.quaternion().norm() - 1.0).abs() < 1e-15);
    }

    #[test]
    fn errors_name_file_and_field() {
        let e = error_for(|t| t.replacen("fx = 361.3", "fx = -1.0", 1));
        assert!(e.contains("probe7.toml") && e.contains("cameras.left.fx"), "{e}");
        let e = error_for(|t| t.replacen("fx = 361.3\n", "", 1));
        assert!(e.contains("probe7.toml") && e.contains("fx"), "{e}");
        let e = error_for(|t| t.replacen("distortion_model = \"plumb_bob\"", "distortion_model = \"fisheye\"", 1));
        assert!(e.contains("distortion_model") && e.contains("plumb_bob"), "{e}");
        let e = error_for(|t| t.replace("rotation_xyzw = [", "rotation_xyzw = [0.5, "));
        assert!(e.contains("rotation_xyzw"), "{e}");
        let e = error_for(|t| t.replacen("width = 912", "width = 1900", 1));
        assert!(e.contains("ultrasound.crop"), "{e}");
        let e = error_for(|t| t.replacen("gap_mm = 10.0", "gap_mm = 10.0\nspare = 1", 1));
        assert!(e.contains("spare"), "{e}");
        let e = error_for(|t| t.replacen("[cameras.right]", "[cameras.middle]", 1));
        assert!(e.contains("cameras.right") || e.contains("cameras.middle"), "{e}");
        let e = error_for(|t| t.replacen("family = \"tag36h11\"", "family = \"tag25h9\"", 1));
        assert!(e.contains("family") || e.contains("tag25h9"), "{e}");
        let e = error_for(|_| "this is [not toml".into());
        assert!(e.contains("probe7.toml"), "{e}");
    }

    #[test]
    fn transforms_come_back_as_poses() {
        let cal = example();
        let t = cal.camera("left").unwrap().t_probe_cam.to_pose();
        let again = TransformEntry::from_pose(&t);
        for k in 0..4 {
            assert!((again.rotation_xyzw[k] - cal.cameras["left"].t_probe_cam.rotation_xyzw[k]).abs() < 1e-15);
        }
    }
}
