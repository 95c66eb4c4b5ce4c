//! PLUS device sets for a calibration: the holder's transforms written as PLUS's
//! `CoordinateDefinitions` (with a `VolumeReconstruction` element, so that PLUS's volume
//! reconstructor and `sonotrack-host reconstruct --plus-config` take the file), and a PLUS
//! calibration's `ImageToProbe` read back into `calibration.toml`'s terms.
//!
//! Frames, by their PLUS names (each `<Transform From="A" To="B">` maps points of A into B, so
//! `CameraToProbe` is sonotrack's `T_probe_cam`):
//! - `Image`: PLUS's image frame, in pixels of the MF-oriented image: pixel (column i, row j) is
//!   the point (i, j, 0), the centre of the top-left pixel at the origin;
//! - `Probe`: sonotrack's probe (holder body) frame, mm;
//! - `LeftCamera`, `RightCamera`: the cameras' OpenCV frames (x right, y down, z forward), mm.
//!
//! The image, exactly. Sonotrack's image frame has its origin at the centre of output pixel
//! (0,0), x along columns and y along rows in millimetres, so output pixel (u, v) is at
//! `T_probe_image * (u sx, v sy, 0)` with `[sx, sy] = pixel_spacing_mm`. PLUS pastes pixel (i, j)
//! at `ImageToReference * (i, j, 0, 1)` (and its calibration fits wire centroids in the same
//! indices): both put pixel centres at whole coordinates from the top-left pixel, so when PLUS's
//! image is sonotrack's output image ([`PlusImage::Output`]: a session's `/us/image_raw` frames
//! written as a PLUS sequence, declared MF so that they are taken as they are, unflipped),
//! `ImageToProbe = T_probe_image * diag(sx, sy, 1, 1)`.
//!
//! When PLUS captures the frame grabber itself, its image is the grabber's frame at the
//! grabber's resolution. The edge cuts the `crop` rectangle out and resizes it to the output size
//! with OpenCV's INTER_AREA, which is centre-aligned: output column u covers grabber columns
//! `[crop.x + u k, crop.x + (u + 1) k)` (pixel edges, `k = crop.width / output_width`), so its
//! centre is grabber column `crop.x + (u + 1/2) k - 1/2`. Grabber column g is then output column
//! `u = (g - crop.x + 1/2) / k - 1/2`, and rows alike: an affine map `A` from PLUS's pixels to
//! output pixels, and `ImageToProbe = T_probe_image * diag(sx, sy, 1, 1) * A` (spacing `sx / k`
//! per grabber pixel; the half pixels move the origin). [`PlusImage::Grabber`] is the whole
//! frame (the reconstruction clipped to the crop by `ClipRectangleOrigin/Size`),
//! [`PlusImage::GrabberClipped`] the frame cut to the crop by the video source's own clip
//! rectangle (PLUS's pixel (0,0) is grabber pixel (crop.x, crop.y)). Grabber frames must reach
//! PLUS in the orientation the edge sees them (`PortUsImageOrientation="MF"`). The map is the
//! resize's own geometry; area averaging over whole grabber pixels only wobbles each output
//! pixel's effective position about it, by hundredths of a grabber pixel (0.03 for 800 to 256),
//! with no offset.
//!
//! The z column, which no pixel uses (pixels lie at z = 0), is written as PLUS's fCal writes it:
//! the unit normal x cross y, scaled by the mean length of the x and y columns, so that the matrix
//! can be inverted. Numbers are written in Rust's shortest round-trip form, so a file read back
//! gives the very same doubles.
//!
//! Reading back, the lengths of the x and y columns are the pixel spacing; their directions, made
//! perpendicular symmetrically (the closest orthonormal pair: the bisector stays), with z = x
//! cross y, are `T_probe_image`'s rotation, and the fourth column its translation (pixel (0,0)
//! kept exactly). PLUS's calibrations are least-squares affine fits whose x and y are seldom
//! quite perpendicular: the departure is reported as [`ImagePlane::shear_deg`], and once the
//! image size is known, the largest distance over the image between the matrix and the rigid
//! plane as [`Applied::max_deviation_mm`].

use std::collections::{BTreeMap, HashMap};
use std::fmt::Write as _;
use std::path::Path;
use std::time::{SystemTime, UNIX_EPOCH};

use nalgebra::{Isometry3, Matrix3, Matrix4, Rotation3, Translation3, UnitQuaternion, Vector3, Vector4};
use sonotrack_shared::calibration::{Calibration, TransformEntry, UltrasoundCalibration};

use crate::CalibError;

/// PLUS's names of the frames written.
pub const IMAGE_FRAME: &str = "Image";
pub const PROBE_FRAME: &str = "Probe";

/// Which image PLUS's `Image` frame is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlusImage {
    /// Sonotrack's output image (the sessions' `/us/image_raw`), pixel for pixel.
    Output,
    /// The grabber's whole frame at its own resolution.
    Grabber,
    /// The grabber's frame cut to the crop rectangle by PLUS's video source, unresized.
    GrabberClipped,
}

/// What [`export_device_set`] writes beside the transforms.
#[derive(Clone, Debug)]
pub struct DeviceSetOptions {
    pub image: PlusImage,
    /// PLUS's `Date` of every transform (PLUS writes `%Y.%m.%d %H:%M:%S`; see [`plus_date`]).
    pub date: String,
    /// PLUS's `Error` (mm) by transform name (`ImageToProbe`, `LeftCameraToProbe`,
    /// `RightCameraToProbe`); a transform with none is written without, as PLUS does.
    pub errors_mm: BTreeMap<String, f64>,
    /// `VolumeReconstruction`: voxel size, mm, and the frame volumes are built in.
    pub output_spacing_mm: [f64; 3],
    pub reference_frame: String,
}

impl DeviceSetOptions {
    /// The output image, PLUS's usual reconstruction (0.5 mm voxels in `Reference`), no errors.
    pub fn new(date: impl Into<String>) -> Self {
        DeviceSetOptions {
            image: PlusImage::Output,
            date: date.into(),
            errors_mm: BTreeMap::new(),
            output_spacing_mm: [0.5; 3],
            reference_frame: "Reference".into(),
        }
    }
}

/// A time as PLUS dates its transforms (`%Y.%m.%d %H:%M:%S`), in UTC.
pub fn plus_date(t: SystemTime) -> String {
    let s = t.duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs()) as i64;
    let (days, rest) = (s.div_euclid(86_400), s.rem_euclid(86_400));
    // Days since 1970-01-01 to a civil date (proleptic Gregorian, eras of 400 years).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!("{year:04}.{month:02}.{day:02} {:02}:{:02}:{:02}", rest / 3600, rest / 60 % 60, rest % 60)
}

/// The PLUS frame of a sonotrack camera: `left` is `LeftCamera`.
pub fn camera_frame(camera: &str) -> String {
    plus_frame_name(camera) + "Camera"
}

/// The map from PLUS's pixel coordinates of `image` to sonotrack's output pixel coordinates.
fn plus_to_output_pixels(u: &UltrasoundCalibration, image: PlusImage) -> Matrix4<f64> {
    let origin = match image {
        PlusImage::Output => return Matrix4::identity(),
        PlusImage::Grabber => [u.crop.x as f64, u.crop.y as f64],
        PlusImage::GrabberClipped => [0.0, 0.0],
    };
    let kx = u.output_width as f64 / u.crop.width as f64;
    let ky = u.output_height as f64 / u.crop.height as f64;
    let mut a = Matrix4::identity();
    a[(0, 0)] = kx;
    a[(1, 1)] = ky;
    a[(0, 3)] = (0.5 - origin[0]) * kx - 0.5;
    a[(1, 3)] = (0.5 - origin[1]) * ky - 0.5;
    a
}

/// `ImageToProbe` for PLUS's pixels of `image`, z column as PLUS's fCal makes it.
pub fn image_to_probe_matrix(cal: &Calibration, image: PlusImage) -> Matrix4<f64> {
    let u = &cal.ultrasound;
    let [sx, sy] = u.pixel_spacing_mm;
    let scale = Matrix4::new_nonuniform_scaling(&Vector3::new(sx, sy, 1.0));
    let mut m = u.t_probe_image.to_pose().to_homogeneous() * scale * plus_to_output_pixels(u, image);
    complete_z_column(&mut m);
    m
}

/// Sets a pixels-to-mm matrix's z column, which no pixel uses, as PLUS's fCal does: the unit
/// normal of the x and y columns scaled by their mean length, so that the matrix can be
/// inverted and 3-D objects moved by it keep their shape.
pub fn complete_z_column(m: &mut Matrix4<f64>) {
    let (x, y) = (m.fixed_view::<3, 1>(0, 0).into_owned(), m.fixed_view::<3, 1>(0, 1).into_owned());
    let z = x.cross(&y).normalize() * ((x.norm() + y.norm()) / 2.0);
    m.fixed_view_mut::<3, 1>(0, 2).copy_from(&z);
}

/// The pixels PLUS's reconstruction should paste (origin, size): the B-mode and no more.
fn clip_rectangle(u: &UltrasoundCalibration, image: PlusImage) -> ([u32; 2], [u32; 2]) {
    match image {
        PlusImage::Output => ([0, 0], [u.output_width, u.output_height]),
        PlusImage::Grabber => ([u.crop.x, u.crop.y], [u.crop.width, u.crop.height]),
        PlusImage::GrabberClipped => ([0, 0], [u.crop.width, u.crop.height]),
    }
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

fn matrix_attribute(m: &Matrix4<f64>) -> String {
    (0..4).map(|r| (0..4).map(|c| format!("{}", m[(r, c)])).collect::<Vec<_>>().join(" ")).collect::<Vec<_>>().join("\n        ")
}

/// A PLUS device set holding the calibration's `ImageToProbe` and each camera's
/// `<Name>CameraToProbe`, and a `VolumeReconstruction` element in `options.reference_frame`.
pub fn export_device_set(cal: &Calibration, options: &DeviceSetOptions) -> Result<String, CalibError> {
    let bad = |what: String| CalibError::Input { file: "device set options".into(), what };
    cal.validate("the calibration").map_err(|e| bad(e.to_string()))?;
    if options.date.trim().is_empty() {
        return Err(bad("date: empty; PLUS dates every calibrated transform (see plus_date)".into()));
    }
    if options.output_spacing_mm.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
        return Err(bad(format!("output_spacing_mm {:?}: expected three positive sizes, mm", options.output_spacing_mm)));
    }
    if !options.reference_frame.starts_with(|c: char| c.is_ascii_alphabetic()) || options.reference_frame.contains(['"', '<', '&']) {
        return Err(bad(format!("reference_frame {:?}: expected a frame name such as Reference", options.reference_frame)));
    }
    let mut transforms = vec![(IMAGE_FRAME.to_string(), image_to_probe_matrix(cal, options.image))];
    for (name, c) in &cal.cameras {
        transforms.push((camera_frame(name), c.t_probe_cam.to_pose().to_homogeneous()));
    }
    for (name, e) in &options.errors_mm {
        if !transforms.iter().any(|(from, _)| format!("{from}To{PROBE_FRAME}") == *name) {
            return Err(bad(format!("errors_mm names {name}, which is not written (ImageToProbe, LeftCameraToProbe, RightCameraToProbe)")));
        }
        if !(e.is_finite() && *e >= 0.0) {
            return Err(bad(format!("errors_mm {name} = {e}: expected a distance >= 0, mm")));
        }
    }
    let u = &cal.ultrasound;
    let (clip_origin, clip_size) = clip_rectangle(u, options.image);
    let image = match options.image {
        PlusImage::Output => format!("sonotrack's output image, {}x{} pixels", u.output_width, u.output_height),
        PlusImage::Grabber => format!("the grabber's whole {}x{} frame", u.grabber_width, u.grabber_height),
        PlusImage::GrabberClipped => {
            format!("the grabber's frame clipped to {}x{} at ({}, {})", u.crop.width, u.crop.height, u.crop.x, u.crop.y)
        }
    };
    let mut xml = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<PlusConfiguration version=\"2.1\">\n");
    let _ = writeln!(
        xml,
        "  <!-- Written by sonotrack from calibration.toml. Image: {image} (pixel centres at whole coordinates, MF). Probe: the holder. LeftCamera, RightCamera: the cameras' OpenCV frames. Millimetres. -->"
    );
    xml.push_str("  <CoordinateDefinitions>\n");
    for (from, m) in &transforms {
        let name = format!("{from}To{PROBE_FRAME}");
        let _ = write!(xml, "    <Transform From=\"{from}\" To=\"{PROBE_FRAME}\"\n      Matrix=\"\n        {}\"", matrix_attribute(m));
        if let Some(e) = options.errors_mm.get(&name).filter(|e| **e > 0.0) {
            let _ = write!(xml, "\n      Error=\"{e}\"");
        }
        let _ = writeln!(xml, " Date=\"{}\" />", escape(&options.date));
    }
    xml.push_str("  </CoordinateDefinitions>\n");
    let [dx, dy, dz] = options.output_spacing_mm;
    let _ = writeln!(
        xml,
        "  <VolumeReconstruction ImageCoordinateFrame=\"{IMAGE_FRAME}\" ReferenceCoordinateFrame=\"{}\"\n    OutputSpacing=\"{dx} {dy} {dz}\" ClipRectangleOrigin=\"{} {}\" ClipRectangleSize=\"{} {}\"\n    Interpolation=\"LINEAR\" Optimization=\"FULL\" CompoundingMode=\"MEAN\" FillHoles=\"OFF\" />",
        options.reference_frame, clip_origin[0], clip_origin[1], clip_size[0], clip_size[1]
    );
    xml.push_str("</PlusConfiguration>\n");
    Ok(xml)
}

/// [`export_device_set`] written to `path`.
pub fn write_device_set(cal: &Calibration, options: &DeviceSetOptions, path: &Path) -> Result<(), CalibError> {
    let xml = export_device_set(cal, options)?;
    std::fs::write(path, xml).map_err(|e| CalibError::Input { file: path.display().to_string(), what: format!("cannot write: {e}") })
}

/// One `CoordinateDefinitions/Transform` element.
#[derive(Clone, Debug)]
pub struct Definition {
    /// Frame names as PLUS takes them (first letter capitalised).
    pub from: String,
    pub to: String,
    pub matrix: Matrix4<f64>,
    pub error_mm: Option<f64>,
    pub date: Option<String>,
    /// Line of the element in the file.
    pub line: u32,
}

/// A PLUS configuration's coordinate definitions.
#[derive(Clone, Debug)]
pub struct CoordinateDefinitions {
    pub file: String,
    pub transforms: Vec<Definition>,
}

/// PLUS capitalises the first letter of every frame name it reads.
fn plus_frame_name(name: &str) -> String {
    let mut c = name.chars();
    c.next().map(|f| f.to_uppercase().chain(c).collect()).unwrap_or_default()
}

impl CoordinateDefinitions {
    /// Reads the `CoordinateDefinitions` child of a `PlusConfiguration`; every `Transform` in it
    /// must be whole (PLUS fails the configuration for any that is not). `file` names the text
    /// in errors.
    pub fn parse(text: &str, file: &str) -> Result<Self, CalibError> {
        let bad = |what: String| CalibError::Input { file: file.to_string(), what };
        let doc = roxmltree::Document::parse(text).map_err(|e| bad(format!("not XML: {e}")))?;
        let root = doc.root_element();
        if !root.has_tag_name("PlusConfiguration") {
            return Err(bad(format!("root element <{}>, expected <PlusConfiguration>", root.tag_name().name())));
        }
        let defs = root
            .children()
            .find(|n| n.has_tag_name("CoordinateDefinitions"))
            .ok_or_else(|| bad("no CoordinateDefinitions element under PlusConfiguration".into()))?;
        let mut transforms = Vec::new();
        for t in defs.children().filter(|n| n.is_element() && n.tag_name().name().eq_ignore_ascii_case("Transform")) {
            let line = doc.text_pos_at(t.range().start).row;
            let here = |what: String| bad(format!("line {line}: CoordinateDefinitions/Transform: {what}"));
            let (Some(from), Some(to)) = (t.attribute("From").filter(|s| !s.is_empty()), t.attribute("To").filter(|s| !s.is_empty()))
            else {
                return Err(here("needs From and To frame names".into()));
            };
            let name = format!("From=\"{from}\" To=\"{to}\"");
            let text = t.attribute("Matrix").ok_or_else(|| here(format!("{name}: no Matrix attribute (16 numbers, row by row)")))?;
            let numbers: Vec<f64> = text
                .split_whitespace()
                .map(|x| x.parse::<f64>().ok().filter(|v| v.is_finite()))
                .collect::<Option<_>>()
                .ok_or_else(|| here(format!("{name}: Matrix holds something that is not a finite number")))?;
            if numbers.len() != 16 {
                return Err(here(format!("{name}: Matrix has {} numbers, expected 16 (a 4x4 matrix row by row)", numbers.len())));
            }
            let error_mm = match t.attribute("Error") {
                None => None,
                Some(e) => Some(e.trim().parse::<f64>().map_err(|_| here(format!("{name}: Error=\"{e}\": expected a number, mm")))?),
            };
            transforms.push(Definition {
                from: plus_frame_name(from),
                to: plus_frame_name(to),
                matrix: Matrix4::from_row_slice(&numbers),
                error_mm,
                date: t.attribute("Date").map(str::to_string),
                line,
            });
        }
        Ok(CoordinateDefinitions { file: file.to_string(), transforms })
    }

    pub fn read(path: &Path) -> Result<Self, CalibError> {
        let file = path.display().to_string();
        let text =
            std::fs::read_to_string(path).map_err(|e| CalibError::Input { file: file.clone(), what: format!("cannot read: {e}") })?;
        Self::parse(&text, &file)
    }

    fn bad(&self, what: String) -> CalibError {
        CalibError::Input { file: self.file.clone(), what }
    }

    /// `T_to_from`: the definition itself when there is one (returned too), else the chain of
    /// definitions (each usable both ways) that joins the frames, as PLUS resolves it.
    pub fn transform(&self, from: &str, to: &str) -> Result<(Matrix4<f64>, Option<&Definition>), CalibError> {
        let (from, to) = (plus_frame_name(from), plus_frame_name(to));
        let direct: Vec<&Definition> = self.transforms.iter().filter(|d| d.from == from && d.to == to).collect();
        match direct[..] {
            [d] => return Ok((d.matrix, Some(d))),
            [a, b, ..] => {
                return Err(self.bad(format!("CoordinateDefinitions defines {from}To{to} more than once (lines {} and {})", a.line, b.line)))
            }
            [] => {}
        }
        let fixed: Vec<(String, String, Matrix4<f64>)> = self.transforms.iter().map(|d| (d.from.clone(), d.to.clone(), d.matrix)).collect();
        sonotrack_host::plus::resolve(&from, &to, &fixed, &HashMap::new()).map(|m| (m, None)).ok_or_else(|| {
            let defined: Vec<String> = self.transforms.iter().map(|d| format!("{}To{}", d.from, d.to)).collect();
            self.bad(format!(
                "CoordinateDefinitions has no transform from {from} to {to}, directly or through others (it defines: {})",
                if defined.is_empty() { "nothing".to_string() } else { defined.join(", ") }
            ))
        })
    }

    /// The probe's `ImageToProbe` (`image_frame` to `probe_frame`), split.
    pub fn image_to_probe(&self, image_frame: &str, probe_frame: &str) -> Result<ImageToProbe, CalibError> {
        let (matrix, definition) = self.transform(image_frame, probe_frame)?;
        let at = definition.map_or(String::new(), |d| format!("line {}: ", d.line));
        let plane = ImagePlane::split(&matrix)
            .map_err(|what| self.bad(format!("{at}{}To{}: {what}", plus_frame_name(image_frame), plus_frame_name(probe_frame))))?;
        Ok(ImageToProbe {
            file: self.file.clone(),
            matrix,
            plane,
            error_mm: definition.and_then(|d| d.error_mm),
            date: definition.and_then(|d| d.date.clone()),
            line: definition.map(|d| d.line),
        })
    }

    /// A sonotrack camera's `T_probe_cam` from `<Name>CameraToProbe`: rigid within 1e-3 (as the
    /// host takes a tracked frame's transforms), made exactly so.
    pub fn camera_to_probe(&self, camera: &str) -> Result<Isometry3<f64>, CalibError> {
        let from = camera_frame(camera);
        let (m, definition) = self.transform(&from, PROBE_FRAME)?;
        let at = definition.map_or(String::new(), |d| format!("line {}: ", d.line));
        let name = format!("{at}{from}To{PROBE_FRAME}");
        if let Some(what) = not_affine(&m) {
            return Err(self.bad(format!("{name}: {what}")));
        }
        let r: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into_owned();
        let rigidity = (r.transpose() * r - Matrix3::identity()).abs().max();
        if rigidity > 1e-3 || r.determinant() < 0.0 {
            return Err(self.bad(format!(
                "{name}: not a rigid transform (|R^T R - I| = {rigidity:.2e}, det {:.4}): a camera's pose holds no scale or mirror",
                r.determinant()
            )));
        }
        let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix(&r));
        Ok(Isometry3::from_parts(Translation3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]), rotation))
    }
}

fn not_affine(m: &Matrix4<f64>) -> Option<String> {
    let bottom = [m[(3, 0)], m[(3, 1)], m[(3, 2)], m[(3, 3)]];
    (bottom != [0.0, 0.0, 0.0, 1.0]).then(|| format!("bottom row {bottom:?}, expected 0 0 0 1 (an affine transform)"))
}

/// An image plane on the probe in sonotrack's terms.
#[derive(Clone, Debug, PartialEq)]
pub struct ImagePlane {
    /// The x and y columns' lengths, mm per pixel.
    pub pixel_spacing_mm: [f64; 2],
    /// The columns' directions made perpendicular symmetrically, and the matrix's origin.
    pub t_probe_image: Isometry3<f64>,
    /// 90 degrees minus the angle between the x and y columns.
    pub shear_deg: f64,
}

impl ImagePlane {
    /// Splits a pixels-to-mm matrix; says why when it is no image plane.
    pub fn split(m: &Matrix4<f64>) -> Result<ImagePlane, String> {
        if let Some(what) = not_affine(m) {
            return Err(what);
        }
        let (x, y) = (m.fixed_view::<3, 1>(0, 0).into_owned(), m.fixed_view::<3, 1>(0, 1).into_owned());
        let (sx, sy) = (x.norm(), y.norm());
        if !(sx > 0.0 && sy > 0.0) {
            return Err(format!("singular matrix: its {} column is zero (no pixel spacing)", if sx > 0.0 { "y" } else { "x" }));
        }
        let (xu, yu) = (x / sx, y / sy);
        let sin = xu.cross(&yu).norm();
        if sin < 1e-6 {
            return Err(format!(
                "singular matrix: its x and y columns are parallel (sine of their angle {sin:.1e}), so pixels span no plane"
            ));
        }
        let angle_deg = xu.dot(&yu).clamp(-1.0, 1.0).acos().to_degrees();
        // The closest orthonormal pair to two unit vectors keeps their bisector and its normal.
        let (b, d) = ((xu + yu).normalize(), (xu - yu).normalize());
        let (xr, yr) = ((b + d) / 2f64.sqrt(), (b - d) / 2f64.sqrt());
        let r = Matrix3::from_columns(&[xr, yr, xr.cross(&yr)]);
        let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
        Ok(ImagePlane {
            pixel_spacing_mm: [sx, sy],
            t_probe_image: Isometry3::from_parts(Translation3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]), rotation),
            shear_deg: 90.0 - angle_deg,
        })
    }

    /// The plane as a pixels-to-mm matrix (z column: the unit normal).
    pub fn matrix(&self) -> Matrix4<f64> {
        let [sx, sy] = self.pixel_spacing_mm;
        self.t_probe_image.to_homogeneous() * Matrix4::new_nonuniform_scaling(&Vector3::new(sx, sy, 1.0))
    }
}

/// A PLUS configuration's `ImageToProbe`, as defined and split, in PLUS's pixels.
#[derive(Clone, Debug)]
pub struct ImageToProbe {
    pub file: String,
    pub matrix: Matrix4<f64>,
    pub plane: ImagePlane,
    pub error_mm: Option<f64>,
    pub date: Option<String>,
    /// The `Transform` element's line; none when composed from a chain of definitions.
    pub line: Option<u32>,
}

/// `ImageToProbe` (frames `Image` and `Probe`) of a PLUS configuration's text; `file` names it
/// in errors.
pub fn import_image_to_probe(text: &str, file: &str) -> Result<ImageToProbe, CalibError> {
    CoordinateDefinitions::parse(text, file)?.image_to_probe(IMAGE_FRAME, PROBE_FRAME)
}

/// What applying an `ImageToProbe` set.
#[derive(Clone, Debug, PartialEq)]
pub struct Applied {
    /// In sonotrack's output pixels: what `calibration.toml` now holds.
    pub plane: ImagePlane,
    /// Largest distance over the output image between the PLUS matrix and the rigid plane with
    /// its spacing (the shear's cost), mm.
    pub max_deviation_mm: f64,
}

/// Sets `cal`'s pixel spacing and `T_probe_image` from a PLUS `ImageToProbe` made for `image`
/// (the crop and output size of `cal` relate PLUS's pixels to the output image's).
pub fn apply_image_to_probe(cal: &mut Calibration, plus: &ImageToProbe, image: PlusImage) -> Result<Applied, CalibError> {
    let u = &cal.ultrasound;
    let a = plus_to_output_pixels(u, image);
    let to_output = a.try_inverse().expect("a positive scale and a shift");
    let m = plus.matrix * to_output;
    let at = plus.line.map_or(String::new(), |l| format!("line {l}: "));
    let bad = |what: String| CalibError::Input { file: plus.file.clone(), what: format!("{at}ImageToProbe: {what}") };
    let plane = ImagePlane::split(&m).map_err(bad)?;
    let rigid = plane.matrix();
    let (w, h) = ((u.output_width - 1) as f64, (u.output_height - 1) as f64);
    // The deviation is linear in the pixel: largest at a corner.
    let max_deviation_mm = [(0.0, 0.0), (w, 0.0), (0.0, h), (w, h)]
        .iter()
        .map(|&(px, py)| {
            let p = Vector4::new(px, py, 0.0, 1.0);
            (m * p - rigid * p).norm()
        })
        .fold(0.0, f64::max);
    let mut updated = cal.clone();
    updated.ultrasound.pixel_spacing_mm = plane.pixel_spacing_mm;
    updated.ultrasound.t_probe_image = TransformEntry::from_pose(&plane.t_probe_image);
    updated.validate(&plus.file).map_err(|e| bad(format!("gives no usable calibration: {e}")))?;
    *cal = updated;
    Ok(Applied { plane, max_deviation_mm })
}

/// Sets `cal`'s image plane and both cameras' `T_probe_cam` from a device set written by
/// [`export_device_set`] (or any holding `ImageToProbe` and `LeftCameraToProbe`,
/// `RightCameraToProbe`).
pub fn apply_device_set(cal: &mut Calibration, defs: &CoordinateDefinitions, image: PlusImage) -> Result<Applied, CalibError> {
    let mut updated = cal.clone();
    for name in sonotrack_shared::calibration::CAMERA_NAMES {
        let t = defs.camera_to_probe(name)?;
        crate::output::set_t_probe_cam(&mut updated, name, &t);
    }
    let applied = apply_image_to_probe(&mut updated, &defs.image_to_probe(IMAGE_FRAME, PROBE_FRAME)?, image)?;
    *cal = updated;
    Ok(applied)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dates_are_civil_utc() {
        assert_eq!(plus_date(UNIX_EPOCH), "1970.01.01 00:00:00");
        // 2024-02-29 13:05:09 UTC, a leap day.
        assert_eq!(plus_date(UNIX_EPOCH + std::time::Duration::from_secs(1_709_211_909)), "2024.02.29 13:05:09");
    }

    #[test]
    fn a_sheared_plane_keeps_its_bisector() {
        let t = 3f64.to_radians();
        let mut m = Matrix4::identity();
        m.fixed_view_mut::<3, 1>(0, 0).copy_from(&(Vector3::new(t.cos(), t.sin(), 0.0) * 0.2));
        m.fixed_view_mut::<3, 1>(0, 1).copy_from(&(Vector3::new(t.sin(), t.cos(), 0.0) * 0.3));
        let p = ImagePlane::split(&m).unwrap();
        assert!((p.shear_deg - 6.0).abs() < 1e-12, "{}", p.shear_deg);
        assert!((p.pixel_spacing_mm[0] - 0.2).abs() < 1e-15 && (p.pixel_spacing_mm[1] - 0.3).abs() < 1e-15);
        // The bisector of x and y was the diagonal: the rigid plane is the identity.
        assert!(p.t_probe_image.rotation.angle() < 1e-12, "{}", p.t_probe_image.rotation.angle());
    }
}
