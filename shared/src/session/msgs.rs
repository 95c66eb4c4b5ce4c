//! The ROS 2 message types a session carries, their `ros2msg` schemas and their CDR codecs.
//!
//! Field lists follow the published ROS 2 definitions (checked in the tests against the copies in
//! testdata/ros2msg); two small types of our own live in `sonotrack_msgs`. Poses are millimetres in
//! code and metres on the wire, as every ROS tool expects (REP 103); the conversion happens here and
//! nowhere else.

use nalgebra::{Isometry3, Translation3, UnitQuaternion};

use super::cdr::{CdrError, CdrReader, CdrWriter};
use crate::Nanos;

const MM_PER_M: f64 = 1000.0;

/// One message definition: its name, its fields, the types it refers to.
pub struct Definition {
    pub name: &'static str,
    pub fields: &'static str,
    pub deps: &'static [&'static str],
}

/// Every definition the session format uses.
pub const DEFINITIONS: &[Definition] = &[
    Definition { name: "builtin_interfaces/Time", fields: "int32 sec\nuint32 nanosec\n", deps: &[] },
    Definition { name: "std_msgs/Header", fields: "builtin_interfaces/Time stamp\nstring frame_id\n", deps: &["builtin_interfaces/Time"] },
    Definition { name: "geometry_msgs/Point", fields: "float64 x\nfloat64 y\nfloat64 z\n", deps: &[] },
    Definition { name: "geometry_msgs/Vector3", fields: "float64 x\nfloat64 y\nfloat64 z\n", deps: &[] },
    Definition { name: "geometry_msgs/Quaternion", fields: "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n", deps: &[] },
    Definition {
        name: "geometry_msgs/Pose",
        fields: "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n",
        deps: &["geometry_msgs/Point", "geometry_msgs/Quaternion"],
    },
    Definition { name: "geometry_msgs/PoseStamped", fields: "std_msgs/Header header\ngeometry_msgs/Pose pose\n", deps: &["std_msgs/Header", "geometry_msgs/Pose"] },
    Definition {
        name: "geometry_msgs/PoseWithCovariance",
        fields: "geometry_msgs/Pose pose\nfloat64[36] covariance\n",
        deps: &["geometry_msgs/Pose"],
    },
    Definition {
        name: "geometry_msgs/PoseWithCovarianceStamped",
        fields: "std_msgs/Header header\ngeometry_msgs/PoseWithCovariance pose\n",
        deps: &["std_msgs/Header", "geometry_msgs/PoseWithCovariance"],
    },
    Definition {
        name: "geometry_msgs/Transform",
        fields: "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n",
        deps: &["geometry_msgs/Vector3", "geometry_msgs/Quaternion"],
    },
    Definition {
        name: "geometry_msgs/TransformStamped",
        fields: "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n",
        deps: &["std_msgs/Header", "geometry_msgs/Transform"],
    },
    Definition { name: "tf2_msgs/TFMessage", fields: "geometry_msgs/TransformStamped[] transforms\n", deps: &["geometry_msgs/TransformStamped"] },
    Definition {
        name: "sensor_msgs/Image",
        fields: "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\nuint32 step\nuint8[] data\n",
        deps: &["std_msgs/Header"],
    },
    Definition { name: "sensor_msgs/CompressedImage", fields: "std_msgs/Header header\nstring format\nuint8[] data\n", deps: &["std_msgs/Header"] },
    Definition {
        name: "sensor_msgs/RegionOfInterest",
        fields: "uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify\n",
        deps: &[],
    },
    Definition {
        name: "sensor_msgs/CameraInfo",
        fields: "std_msgs/Header header\nuint32 height\nuint32 width\nstring distortion_model\nfloat64[] d\nfloat64[9] k\nfloat64[9] r\nfloat64[12] p\nuint32 binning_x\nuint32 binning_y\nsensor_msgs/RegionOfInterest roi\n",
        deps: &["std_msgs/Header", "sensor_msgs/RegionOfInterest"],
    },
    Definition {
        name: "sonotrack_msgs/TagCorners",
        // Per tag: id; 8 floats (x0 y0 .. x3 y3, pixel centres at integers); per corner 1 = in the
        // image and not hidden, 0 otherwise.
        fields: "std_msgs/Header header\nuint16[] ids\nfloat32[] corners\nuint8[] visible\n",
        deps: &["std_msgs/Header"],
    },
    Definition {
        name: "sonotrack_msgs/TrackingQuality",
        // source: "dual", "left", "right" (a probe pose) or "image" (a US frame's pose).
        fields: "std_msgs/Header header\nstring source\nbool valid\nstring reason\nuint16 tags_left\nuint16 tags_right\nfloat64 reprojection_rms_px\nfloat64 covariance_trace\nfloat64 crlb_translation_mm\n",
        deps: &["std_msgs/Header"],
    },
    Definition { name: "sonotrack_msgs/TextDocument", fields: "std_msgs/Header header\nstring format\nstring text\n", deps: &["std_msgs/Header"] },
];

fn definition(name: &str) -> &'static Definition {
    DEFINITIONS.iter().find(|d| d.name == name).expect("every dependency is defined")
}

/// The `ros2msg` schema of a type: its fields, then every type it uses, each once, after a line
/// of 80 `=` and `MSG: pkg/Type`.
pub fn schema_text(name: &str) -> String {
    let mut order: Vec<&'static str> = Vec::new();
    fn visit(name: &'static str, order: &mut Vec<&'static str>) {
        for dep in definition(name).deps {
            if !order.contains(dep) {
                order.push(dep);
                visit(dep, order);
            }
        }
    }
    let root = definition(name);
    visit(root.name, &mut order);
    let mut text = root.fields.to_string();
    for dep in order {
        text.push_str(&"=".repeat(80));
        text.push_str("\nMSG: ");
        text.push_str(dep);
        text.push('\n');
        text.push_str(definition(dep).fields);
    }
    text
}

/// A message type the session format can write and read.
pub trait RosMessage: Sized {
    /// The schema name, `pkg/msg/Type`.
    const TYPE: &'static str;
    fn encode(&self) -> Vec<u8>;
    fn decode(bytes: &[u8]) -> Result<Self, CdrError>;
    fn schema() -> String {
        schema_text(&Self::TYPE.replacen("/msg/", "/", 1))
    }
}

/// `std_msgs/Header`: the stamp in nanoseconds, the frame it refers to.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Header {
    pub stamp: Nanos,
    pub frame_id: String,
}

impl Header {
    pub fn new(stamp: Nanos, frame_id: &str) -> Self {
        Header { stamp, frame_id: frame_id.to_string() }
    }
    fn write(&self, w: &mut CdrWriter) {
        let sec = self.stamp.div_euclid(1_000_000_000);
        w.i32(sec as i32);
        w.u32(self.stamp.rem_euclid(1_000_000_000) as u32);
        w.string(&self.frame_id);
    }
    fn read(r: &mut CdrReader) -> Result<Self, CdrError> {
        let sec = r.i32()? as i64;
        let nanosec = r.u32()? as i64;
        if nanosec >= 1_000_000_000 {
            return Err(CdrError::Field { field: "header.stamp.nanosec", reason: format!("{nanosec} is not below 1e9") });
        }
        Ok(Header { stamp: sec * 1_000_000_000 + nanosec, frame_id: r.string()? })
    }
}

fn write_pose(w: &mut CdrWriter, t: &Isometry3<f64>) {
    let p = t.translation.vector / MM_PER_M;
    w.f64(p.x);
    w.f64(p.y);
    w.f64(p.z);
    write_quat(w, &t.rotation);
}

fn write_quat(w: &mut CdrWriter, q: &UnitQuaternion<f64>) {
    let q = q.quaternion();
    w.f64(q.i);
    w.f64(q.j);
    w.f64(q.k);
    w.f64(q.w);
}

fn read_quat(r: &mut CdrReader) -> Result<UnitQuaternion<f64>, CdrError> {
    let xyzw = [r.f64()?, r.f64()?, r.f64()?, r.f64()?];
    crate::se3::rotation_from_xyzw(xyzw).map_err(|e| CdrError::Field { field: "orientation", reason: e.to_string() })
}

fn read_pose(r: &mut CdrReader) -> Result<Isometry3<f64>, CdrError> {
    let (x, y, z) = (r.f64()?, r.f64()?, r.f64()?);
    let q = read_quat(r)?;
    Ok(Isometry3::from_parts(Translation3::new(x * MM_PER_M, y * MM_PER_M, z * MM_PER_M), q))
}

/// `geometry_msgs/PoseStamped`; `pose` is `T_frame_child` in mm.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseStamped {
    pub header: Header,
    pub pose: Isometry3<f64>,
}

impl RosMessage for PoseStamped {
    const TYPE: &'static str = "geometry_msgs/msg/PoseStamped";
    fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::with_capacity(96);
        self.header.write(&mut w);
        write_pose(&mut w, &self.pose);
        w.finish()
    }
    fn decode(b: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(b)?;
        Ok(PoseStamped { header: Header::read(&mut r)?, pose: read_pose(&mut r)? })
    }
}

/// `geometry_msgs/PoseWithCovarianceStamped`; covariance in mm^2 / rad^2 in code, row-major
/// over (x, y, z, rot x, rot y, rot z); metres on the wire.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseWithCovarianceStamped {
    pub header: Header,
    pub pose: Isometry3<f64>,
    pub covariance: [f64; 36],
}

fn covariance_scale(i: usize) -> f64 {
    let (r, c) = (i / 6, i % 6);
    let s = |k: usize| if k < 3 { MM_PER_M } else { 1.0 };
    s(r) * s(c)
}

impl RosMessage for PoseWithCovarianceStamped {
    const TYPE: &'static str = "geometry_msgs/msg/PoseWithCovarianceStamped";
    fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::with_capacity(400);
        self.header.write(&mut w);
        write_pose(&mut w, &self.pose);
        for (i, v) in self.covariance.iter().enumerate() {
            w.f64(v / covariance_scale(i));
        }
        w.finish()
    }
    fn decode(b: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(b)?;
        let header = Header::read(&mut r)?;
        let pose = read_pose(&mut r)?;
        let mut covariance: [f64; 36] = r.f64_array()?;
        for (i, v) in covariance.iter_mut().enumerate() {
            *v *= covariance_scale(i);
        }
        Ok(PoseWithCovarianceStamped { header, pose, covariance })
    }
}

/// `sensor_msgs/Image`.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub header: Header,
    pub height: u32,
    pub width: u32,
    pub encoding: String,
    pub is_bigendian: u8,
    pub step: u32,
    pub data: Vec<u8>,
}

impl Image {
    /// An 8-bit grey image (`mono8`), rows packed.
    pub fn mono8(header: Header, width: u32, height: u32, data: Vec<u8>) -> Self {
        Image { header, height, width, encoding: "mono8".into(), is_bigendian: 0, step: width, data }
    }
}

impl Image {
    /// The CDR bytes of a mono8 image straight from pixels held elsewhere (a shared-memory
    /// frame), rows `stride` apart, packed on the way: the one copy is the serialisation itself.
    pub fn encode_mono8(header: &Header, width: u32, height: u32, pixels: &[u8], stride: usize) -> Vec<u8> {
        let n = (width * height) as usize;
        let mut w = CdrWriter::with_capacity(n + 64);
        header.write(&mut w);
        w.u32(height);
        w.u32(width);
        w.string("mono8");
        w.u8(0);
        w.u32(width);
        w.u32(n as u32);
        for row in pixels.chunks(stride.max(1)).take(height as usize) {
            w.raw(&row[..(width as usize).min(row.len())]);
        }
        w.finish()
    }
}

impl RosMessage for Image {
    const TYPE: &'static str = "sensor_msgs/msg/Image";
    fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::with_capacity(self.data.len() + 64);
        self.header.write(&mut w);
        w.u32(self.height);
        w.u32(self.width);
        w.string(&self.encoding);
        w.u8(self.is_bigendian);
        w.u32(self.step);
        w.bytes(&self.data);
        w.finish()
    }
    fn decode(b: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(b)?;
        let img = Image {
            header: Header::read(&mut r)?,
            height: r.u32()?,
            width: r.u32()?,
            encoding: r.string()?,
            is_bigendian: r.u8()?,
            step: r.u32()?,
            data: r.bytes()?,
        };
        // Every encoding takes at least a byte a pixel.
        if img.step < img.width {
            return Err(CdrError::Field { field: "step", reason: format!("{} bytes a row for {} pixels", img.step, img.width) });
        }
        if (img.step as u64) * (img.height as u64) != img.data.len() as u64 {
            return Err(CdrError::Field {
                field: "data",
                reason: format!("{} bytes for step {} x height {}", img.data.len(), img.step, img.height),
            });
        }
        Ok(img)
    }
}

/// `sensor_msgs/CompressedImage` (`format` is `jpeg` for the cameras' MJPEG).
#[derive(Clone, Debug, PartialEq)]
pub struct CompressedImage {
    pub header: Header,
    pub format: String,
    pub data: Vec<u8>,
}

impl CompressedImage {
    /// The CDR bytes straight from data held elsewhere (a shared-memory frame).
    pub fn encode_borrowed(header: &Header, format: &str, data: &[u8]) -> Vec<u8> {
        let mut w = CdrWriter::with_capacity(data.len() + 64);
        header.write(&mut w);
        w.string(format);
        w.bytes(data);
        w.finish()
    }
}

impl RosMessage for CompressedImage {
    const TYPE: &'static str = "sensor_msgs/msg/CompressedImage";
    fn encode(&self) -> Vec<u8> {
        Self::encode_borrowed(&self.header, &self.format, &self.data)
    }
    fn decode(b: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(b)?;
        Ok(CompressedImage { header: Header::read(&mut r)?, format: r.string()?, data: r.bytes()? })
    }
}

/// `sensor_msgs/CameraInfo` (pixel units; no metres involved).
#[derive(Clone, Debug, PartialEq)]
pub struct CameraInfo {
    pub header: Header,
    pub height: u32,
    pub width: u32,
    pub distortion_model: String,
    pub d: Vec<f64>,
    pub k: [f64; 9],
    pub r: [f64; 9],
    pub p: [f64; 12],
    pub binning_x: u32,
    pub binning_y: u32,
    /// x_offset, y_offset, height, width, do_rectify.
    pub roi: (u32, u32, u32, u32, bool),
}

impl CameraInfo {
    /// What a calibrated camera's driver would publish beside its frames.
    pub fn from_calibration(c: &crate::calibration::CameraCalibration, frame_id: &str, stamp: Nanos) -> Self {
        CameraInfo {
            header: Header::new(stamp, frame_id),
            height: c.height,
            width: c.width,
            distortion_model: c.distortion_model.clone(),
            d: c.distortion.to_vec(),
            k: [c.fx, 0.0, c.cx, 0.0, c.fy, c.cy, 0.0, 0.0, 1.0],
            r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            p: [c.fx, 0.0, c.cx, 0.0, 0.0, c.fy, c.cy, 0.0, 0.0, 0.0, 1.0, 0.0],
            binning_x: 0,
            binning_y: 0,
            roi: (0, 0, 0, 0, false),
        }
    }
}

impl RosMessage for CameraInfo {
    const TYPE: &'static str = "sensor_msgs/msg/CameraInfo";
    fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::with_capacity(512);
        self.header.write(&mut w);
        w.u32(self.height);
        w.u32(self.width);
        w.string(&self.distortion_model);
        w.f64s(&self.d, true);
        w.f64s(&self.k, false);
        w.f64s(&self.r, false);
        w.f64s(&self.p, false);
        w.u32(self.binning_x);
        w.u32(self.binning_y);
        w.u32(self.roi.0);
        w.u32(self.roi.1);
        w.u32(self.roi.2);
        w.u32(self.roi.3);
        w.bool(self.roi.4);
        w.finish()
    }
    fn decode(b: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(b)?;
        Ok(CameraInfo {
            header: Header::read(&mut r)?,
            height: r.u32()?,
            width: r.u32()?,
            distortion_model: r.string()?,
            d: r.f64_seq()?,
            k: r.f64_array()?,
            r: r.f64_array()?,
            p: r.f64_array()?,
            binning_x: r.u32()?,
            binning_y: r.u32()?,
            roi: (r.u32()?, r.u32()?, r.u32()?, r.u32()?, r.bool()?),
        })
    }
}

/// `geometry_msgs/TransformStamped`: `transform` is `T_{header.frame_id}_{child_frame_id}` in mm.
#[derive(Clone, Debug, PartialEq)]
pub struct TransformStamped {
    pub header: Header,
    pub child_frame_id: String,
    pub transform: Isometry3<f64>,
}

/// `tf2_msgs/TFMessage`.
#[derive(Clone, Debug, PartialEq)]
pub struct TfMessage {
    pub transforms: Vec<TransformStamped>,
}

impl RosMessage for TfMessage {
    const TYPE: &'static str = "tf2_msgs/msg/TFMessage";
    fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::with_capacity(128 * self.transforms.len() + 8);
        w.u32(self.transforms.len() as u32);
        for t in &self.transforms {
            t.header.write(&mut w);
            w.string(&t.child_frame_id);
            write_pose(&mut w, &t.transform);
        }
        w.finish()
    }
    fn decode(b: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(b)?;
        let n = r.seq_len(64)?;
        let mut transforms = Vec::with_capacity(n);
        for _ in 0..n {
            let header = Header::read(&mut r)?;
            let child_frame_id = r.string()?;
            let transform = read_pose(&mut r)?;
            transforms.push(TransformStamped { header, child_frame_id, transform });
        }
        Ok(TfMessage { transforms })
    }
}

/// `sonotrack_msgs/TagCorners`: the board's tag corners as a camera sees them.
#[derive(Clone, Debug, PartialEq)]
pub struct TagCorners {
    pub header: Header,
    pub ids: Vec<u16>,
    /// 8 values per tag: x0 y0 x1 y1 x2 y2 x3 y3 in pixels, pixel centres at integer coordinates.
    pub corners: Vec<f32>,
    /// 4 values per tag: 1 when the corner is inside the image and not hidden.
    pub visible: Vec<u8>,
}

impl RosMessage for TagCorners {
    const TYPE: &'static str = "sonotrack_msgs/msg/TagCorners";
    fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::with_capacity(64 + self.ids.len() * 40);
        self.header.write(&mut w);
        w.u16s(&self.ids);
        w.f32s(&self.corners);
        w.bytes(&self.visible);
        w.finish()
    }
    fn decode(b: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(b)?;
        let m = TagCorners { header: Header::read(&mut r)?, ids: r.u16_seq()?, corners: r.f32_seq()?, visible: r.bytes()? };
        if m.corners.len() != 8 * m.ids.len() || m.visible.len() != 4 * m.ids.len() {
            return Err(CdrError::Field {
                field: "corners",
                reason: format!("{} tags but {} corner values and {} flags", m.ids.len(), m.corners.len(), m.visible.len()),
            });
        }
        Ok(m)
    }
}

/// `sonotrack_msgs/TrackingQuality`: how far a pose estimate can be trusted, and why not.
#[derive(Clone, Debug, PartialEq)]
pub struct TrackingQuality {
    pub header: Header,
    pub source: String,
    pub valid: bool,
    pub reason: String,
    pub tags_left: u16,
    pub tags_right: u16,
    pub reprojection_rms_px: f64,
    /// Trace of the pose covariance (mm^2 and rad^2 summed, as the solver reports it).
    pub covariance_trace: f64,
    pub crlb_translation_mm: f64,
}

impl RosMessage for TrackingQuality {
    const TYPE: &'static str = "sonotrack_msgs/msg/TrackingQuality";
    fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::with_capacity(128);
        self.header.write(&mut w);
        w.string(&self.source);
        w.bool(self.valid);
        w.string(&self.reason);
        w.u16(self.tags_left);
        w.u16(self.tags_right);
        w.f64(self.reprojection_rms_px);
        w.f64(self.covariance_trace);
        w.f64(self.crlb_translation_mm);
        w.finish()
    }
    fn decode(b: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(b)?;
        Ok(TrackingQuality {
            header: Header::read(&mut r)?,
            source: r.string()?,
            valid: r.bool()?,
            reason: r.string()?,
            tags_left: r.u16()?,
            tags_right: r.u16()?,
            reprojection_rms_px: r.f64()?,
            covariance_trace: r.f64()?,
            crlb_translation_mm: r.f64()?,
        })
    }
}

/// `sonotrack_msgs/TextDocument`: a text file carried as a message (format e.g. `toml`).
#[derive(Clone, Debug, PartialEq)]
pub struct TextDocument {
    pub header: Header,
    pub format: String,
    pub text: String,
}

impl RosMessage for TextDocument {
    const TYPE: &'static str = "sonotrack_msgs/msg/TextDocument";
    fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::with_capacity(self.text.len() + 64);
        self.header.write(&mut w);
        w.string(&self.format);
        w.string(&self.text);
        w.finish()
    }
    fn decode(b: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(b)?;
        Ok(TextDocument { header: Header::read(&mut r)?, format: r.string()?, text: r.string()? })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::se3::from_report_vector;

    /// Field lines of a published .msg file: comments and blank lines dropped, same-package
    /// types written out in full, spacing normalised.
    fn published_fields(pkg: &str, text: &str) -> Vec<String> {
        const PRIMITIVES: &[&str] = &[
            "bool", "byte", "char", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64", "float32", "float64",
            "string",
        ];
        text.lines()
            .map(|l| l.split('#').next().unwrap().trim())
            .filter(|l| !l.is_empty())
            .map(|l| {
                let mut parts = l.split_whitespace();
                let ty = parts.next().unwrap();
                let base = ty.split('[').next().unwrap();
                let ty = if PRIMITIVES.contains(&base) || ty.contains('/') { ty.to_string() } else { format!("{pkg}/{ty}") };
                std::iter::once(ty).chain(parts.map(str::to_string)).collect::<Vec<_>>().join(" ")
            })
            .collect()
    }

    #[test]
    fn definitions_match_the_published_ros2_messages() {
        let root = std::env::current_dir().unwrap().join("../testdata/ros2msg");
        let mut checked = 0;
        for d in DEFINITIONS.iter().filter(|d| !d.name.starts_with("sonotrack_msgs/")) {
            let (pkg, ty) = d.name.split_once('/').unwrap();
            let path = root.join(pkg).join("msg").join(format!("{ty}.msg"));
            let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            let ours: Vec<String> = d.fields.lines().map(str::to_string).collect();
            assert_eq!(ours, published_fields(pkg, &text), "{}", d.name);
            checked += 1;
        }
        assert_eq!(checked, 16);
    }

    #[test]
    fn schema_lists_each_dependency_once() {
        let s = PoseWithCovarianceStamped::schema();
        assert!(s.starts_with("std_msgs/Header header\n"));
        for dep in [
            "std_msgs/Header",
            "builtin_interfaces/Time",
            "geometry_msgs/Pose",
            "geometry_msgs/Point",
            "geometry_msgs/Quaternion",
            "geometry_msgs/PoseWithCovariance",
        ] {
            assert_eq!(s.matches(&format!("MSG: {dep}\n")).count(), 1, "{dep} in\n{s}");
        }
    }

    #[test]
    fn messages_round_trip() {
        let pose = from_report_vector(&[10.0, -20.5, 300.25, 5.0, -10.0, 170.0]);
        let h = Header::new(-1_500_000_001, "board");
        let m = PoseStamped { header: h.clone(), pose };
        let back = PoseStamped::decode(&m.encode()).unwrap();
        assert_eq!(back.header, h);
        assert!((back.pose.to_homogeneous() - pose.to_homogeneous()).norm() < 1e-9);

        let mut covariance = [0.0; 36];
        covariance[0] = 0.04;
        covariance[35] = 1e-6;
        covariance[3] = 0.002;
        let m = PoseWithCovarianceStamped { header: h.clone(), pose, covariance };
        let back = PoseWithCovarianceStamped::decode(&m.encode()).unwrap();
        for (b, c) in back.covariance.iter().zip(&covariance) {
            assert!((b - c).abs() < 1e-15);
        }

        let img = Image::mono8(h.clone(), 3, 2, vec![1, 2, 3, 4, 5, 6]);
        assert_eq!(Image::decode(&img.encode()).unwrap(), img);
        let ci = CameraInfo {
            header: h.clone(),
            height: 480,
            width: 640,
            distortion_model: "plumb_bob".into(),
            d: vec![-0.3, 0.1, 0.0, 0.0, 0.0],
            k: [1.0; 9],
            r: [0.0; 9],
            p: [2.0; 12],
            binning_x: 0,
            binning_y: 0,
            roi: (0, 0, 0, 0, false),
        };
        assert_eq!(CameraInfo::decode(&ci.encode()).unwrap(), ci);
        // Pixels with a row stride are packed by the borrowed encoder.
        let strided = [1u8, 2, 3, 99, 4, 5, 6, 99];
        let img = Image::decode(&Image::encode_mono8(&Header::new(7, "us_image"), 3, 2, &strided, 4)).unwrap();
        assert_eq!(img, Image::mono8(Header::new(7, "us_image"), 3, 2, vec![1, 2, 3, 4, 5, 6]));
        let tc = TagCorners { header: h.clone(), ids: vec![3, 17], corners: (0..16).map(|v| v as f32).collect(), visible: vec![1; 8] };
        assert_eq!(TagCorners::decode(&tc.encode()).unwrap(), tc);
    }

    #[test]
    fn truncated_messages_are_errors() {
        let img = Image::mono8(Header::new(5, "us"), 4, 4, vec![9; 16]);
        let bytes = img.encode();
        for cut in [0, 3, 10, bytes.len() - 1] {
            assert!(Image::decode(&bytes[..cut]).is_err(), "cut at {cut}");
        }
        let tc = TagCorners { header: Header::new(1, "c"), ids: vec![1, 2], corners: vec![0.0; 8], visible: vec![1; 8] };
        assert!(matches!(TagCorners::decode(&tc.encode()), Err(CdrError::Field { .. })));
    }
}
