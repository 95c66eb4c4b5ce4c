//! Recording tracked B-mode frames as they arrive (the live view's Record button) into a PLUS
//! tracked sequence that PLUS, 3D Slicer's Sequences module and our own `reconstruct` read:
//! `recording-NNN.igs.mhd` (the MetaImage header with every frame's fields), its pixels in
//! `recording-NNN.igs.raw`, and beside them the device set `recording-NNN.xml` to compound it
//! with (`reconstruct --plus-config recording-NNN.xml --sequence recording-NNN.igs.mhd`).
//!
//! The pixels go to the raw file frame by frame, never held in memory. The header, whose per-frame
//! fields are kept as text (a few hundred bytes a frame), is rewritten whole about once a second of
//! frames (or of the clock) and at [`TrackedSequenceWriter::finish`]: written to a temporary file,
//! synced, renamed over the old one, the pixels synced first. A crash, or a writer dropped without
//! `finish`, leaves a recording readable up to its last header. Past 1 MiB of header (about
//! 2400 frames, 80 s at 30 frames/s) a rewrite (the pixels' sync with it) waits until 20 times its
//! own last duration has passed, so the rewrites never take more than a twentieth of the time: a
//! crash then loses that much. The fields stay in memory (about 440 bytes a frame, 48 MB an
//! hour at 30 frames/s).
//!
//! Where a frame lies. A frame's `t_reference_pixel` (pixel (column, row, 0) to reference mm, as
//! [`crate::compound::Frame`] takes it) is PLUS's `ImageToReference` with the image frame in
//! pixels, in PLUS's MF orientation (rows as they come: `TrackedSequence::read` flips nothing for
//! MF). It is not rigid (it carries the pixel spacing), and `reconstruct` refuses a per-frame
//! transform that is not, as a tracker's poses never are. So it is stored as PLUS records a probe:
//! a rigid pose per frame, `ImagePlaneToReference` (the image plane in mm: origin at pixel (0, 0),
//! x along the rows, y in the plane), and one fixed `ImageToImagePlane` in the device set (the
//! pixel spacing and any shear of the pixel axes, upper triangular: the QR factor of the first
//! frame's axes). `ImageToReference` is resolved from the two as PLUS and `reconstruct` resolve
//! it. Every number is written in Rust's shortest form that reads back to the same `f64`, so the
//! pose and the calibration come back bit for bit; their product is the pushed matrix but for its
//! own rounding (within 2 ulps; the translation exactly): the spine phantom's frames compound to
//! the same volume voxel for voxel either way (the tests). A bit-exact product cannot be had in
//! general, whatever numbers are stored: a factor's one-ulp steps move the product by more than
//! one of its own ulps.
//!
//! A recording holds one calibration: a frame whose pixel spacing or shear differs from the first
//! one's (its plane pose would not be rigid) is refused, as is a frame of another size.

use std::fmt::Write as _;
use std::fs::File;
use std::io::{Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Matrix4};

use crate::metaimage::ReferenceSpace;
use crate::plus::{Interpolation, REFERENCE_SPACE_FIELD};

/// How often the header is rewritten, in seconds of frame timestamps: what a crash may lose.
const HEADER_INTERVAL_S: f64 = 1.0;

/// A header past this size is rewritten no more than one part in [`HEADER_SHARE`] of the time:
/// its cost grows with the recording.
const LARGE_HEADER: usize = 1 << 20;
const HEADER_SHARE: u32 = 20;

/// The largest `|R^T R - I|` of a frame's plane pose: what `reconstruct` takes as rigid.
const RIGIDITY_TOLERANCE: f64 = 1e-3;

/// The coordinate frames: PLUS's image frame (pixels), which reconstruction reads the pixels in;
/// the image plane (mm), whose rigid pose each frame carries; the reference.
const IMAGE_FRAME: &str = "Image";
const IMAGE_PLANE_FRAME: &str = "ImagePlane";
const REFERENCE_FRAME: &str = "Reference";

/// Why a recording could not be made or a frame not be recorded; each names its file.
#[derive(Debug, thiserror::Error)]
pub enum SequenceWriteError {
    #[error("{}: {what}: {source}", file.display())]
    Io { file: PathBuf, what: &'static str, source: std::io::Error },
    #[error("{}: OutputSpacing {spacing_mm} mm: expected a positive, finite voxel size", dir.display())]
    Spacing { dir: PathBuf, spacing_mm: f64 },
    #[error("{}: frame {frame}: {width}x{height} pixels; the recording's frames are {first_width}x{first_height}", file.display())]
    FrameSize { file: PathBuf, frame: usize, width: usize, height: usize, first_width: usize, first_height: usize },
    #[error("{}: frame {frame}: {bytes} pixel bytes for {width}x{height} pixels (8-bit, one per pixel, and at least one)", file.display())]
    Pixels { file: PathBuf, frame: usize, bytes: usize, width: usize, height: usize },
    #[error("{}: frame {frame}: t_reference_pixel {what}", file.display())]
    Placement { file: PathBuf, frame: usize, what: String },
    #[error("{}: frame {frame}: timestamp {timestamp_s} s: expected a finite number", file.display())]
    Timestamp { file: PathBuf, frame: usize, timestamp_s: f64 },
    #[error("{}: no frame was recorded", file.display())]
    NoFrames { file: PathBuf },
}

/// What the first frame fixed for the whole recording.
#[derive(Clone, Copy, Debug)]
struct Calibration {
    width: usize,
    height: usize,
    /// `ImageToImagePlane`: pixel to plane mm, upper triangular in its 3x3 part.
    t_plane_pixel: Matrix4<f64>,
    t_pixel_plane: Matrix4<f64>,
}

/// A PLUS tracked sequence being recorded (see the module's documentation).
pub struct TrackedSequenceWriter {
    header: PathBuf,
    raw_path: PathBuf,
    device_set: PathBuf,
    raw: File,
    /// Bytes of the whole frames written; a failed write's partial frame beyond is overwritten.
    raw_len: u64,
    spacing_mm: f64,
    interpolation: Interpolation,
    calibration: Option<Calibration>,
    frame_fields: String,
    frames: usize,
    frames_in_header: usize,
    header_timestamp_s: f64,
    /// When the header was last written, and how long that took.
    header_written: Option<(std::time::Instant, std::time::Duration)>,
    /// The space of the reference frame the frames are placed in, said in the header.
    reference_space: ReferenceSpace,
}

impl TrackedSequenceWriter {
    /// A new recording in `dir` under the first number free there (`recording-000`, `001`, ...),
    /// claimed by creating its raw file. Its device set will compound it at `spacing_mm` voxels
    /// with `interpolation`, MEAN compounding, the whole frame.
    pub fn create(
        dir: &Path,
        spacing_mm: f64,
        interpolation: Interpolation,
        reference_space: ReferenceSpace,
    ) -> Result<Self, SequenceWriteError> {
        if !(spacing_mm.is_finite() && spacing_mm > 0.0) {
            return Err(SequenceWriteError::Spacing { dir: dir.to_path_buf(), spacing_mm });
        }
        for number in 0u32.. {
            let stem = format!("recording-{number:03}");
            let header = dir.join(format!("{stem}.igs.mhd"));
            let raw_path = dir.join(format!("{stem}.igs.raw"));
            let device_set = dir.join(format!("{stem}.xml"));
            if header.exists() || device_set.exists() {
                continue;
            }
            let raw = match File::options().write(true).create_new(true).open(&raw_path) {
                Ok(f) => f,
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                Err(source) => return Err(SequenceWriteError::Io { file: raw_path, what: "creating the pixel file", source }),
            };
            return Ok(TrackedSequenceWriter {
                header,
                raw_path,
                device_set,
                raw,
                raw_len: 0,
                spacing_mm,
                interpolation,
                calibration: None,
                frame_fields: String::new(),
                frames: 0,
                frames_in_header: 0,
                header_timestamp_s: f64::NAN,
                header_written: None,
                reference_space,
            });
        }
        unreachable!("more than u32::MAX recordings in one folder")
    }

    /// Frames recorded so far.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Frames the header on disk holds: what a crash now would leave.
    pub fn frames_in_header(&self) -> usize {
        self.frames_in_header
    }

    pub fn header_path(&self) -> &Path {
        &self.header
    }

    pub fn device_set_path(&self) -> &Path {
        &self.device_set
    }

    /// Records a frame: `width x height` 8-bit pixels, rows top first as the image shows them,
    /// placed by `t_reference_pixel` (pixel (column, row, 0) to reference mm), taken at
    /// `timestamp_s`. A refused frame leaves the recording as it was. An error rewriting the header
    /// leaves the frame recorded; the next rewrite or `finish` writes it.
    pub fn push(
        &mut self,
        pixels: &[u8],
        width: usize,
        height: usize,
        t_reference_pixel: &Matrix4<f64>,
        timestamp_s: f64,
    ) -> Result<(), SequenceWriteError> {
        let frame = self.frames;
        let file = || self.header.clone();
        if width.checked_mul(height).is_none_or(|n| n == 0 || n != pixels.len()) {
            return Err(SequenceWriteError::Pixels { file: file(), frame, bytes: pixels.len(), width, height });
        }
        if let Some(c) = self.calibration.filter(|c| (c.width, c.height) != (width, height)) {
            return Err(SequenceWriteError::FrameSize { file: file(), frame, width, height, first_width: c.width, first_height: c.height });
        }
        if !timestamp_s.is_finite() {
            return Err(SequenceWriteError::Timestamp { file: file(), frame, timestamp_s });
        }
        let placement = |what: String| SequenceWriteError::Placement { file: file(), frame, what };
        let a = t_reference_pixel;
        if a.iter().any(|x| !x.is_finite()) {
            return Err(placement(format!("{a:?}: not finite")));
        }
        // A matrix chained through inverses may miss 0 0 0 1 by rounding, kept as it is.
        let last_row = [a[(3, 0)], a[(3, 1)], a[(3, 2)], a[(3, 3)]];
        if last_row.iter().zip([0.0, 0.0, 0.0, 1.0]).any(|(x, want)| (x - want).abs() > 1e-9) {
            return Err(placement(format!("last row {last_row:?}: expected 0 0 0 1 (an affine placement)")));
        }
        let calibration = match self.calibration {
            Some(c) => c,
            None => first_calibration(a, width, height).map_err(placement)?,
        };
        let t_reference_plane = plane_in_reference(a, &calibration);
        let rigidity = rigidity_error(&t_reference_plane);
        if rigidity > RIGIDITY_TOLERANCE {
            let spacing =
                |m: &Matrix4<f64>| format!("{:.5} x {:.5} mm", m.fixed_view::<3, 1>(0, 0).norm(), m.fixed_view::<3, 1>(0, 1).norm());
            return Err(placement(format!(
                "pixel spacing {} (or the pixel axes' shear) differs from the first frame's {}: its plane pose is not rigid \
                 (|R^T R - I| = {rigidity:.2e}); a recording holds one calibration, start another",
                spacing(a),
                spacing(&calibration.t_plane_pixel)
            )));
        }
        self.raw.seek(SeekFrom::Start(self.raw_len)).and_then(|_| self.raw.write_all(pixels)).map_err(|source| SequenceWriteError::Io {
            file: self.raw_path.clone(),
            what: "appending a frame's pixels",
            source,
        })?;
        if self.calibration.is_none() {
            self.write_device_set(&calibration)?;
            self.calibration = Some(calibration);
        }
        self.raw_len += pixels.len() as u64;
        self.frames += 1;
        self.frame_fields.push_str(&frame_fields(frame, &t_reference_plane, timestamp_s));
        // Due after a second of frames, or a second of the clock (a sender whose stamps stand
        // still); a large header only when its last rewrite is long enough ago.
        let (since, took) =
            self.header_written.map_or((std::time::Duration::MAX, std::time::Duration::ZERO), |(at, took)| (at.elapsed(), took));
        let due = (timestamp_s - self.header_timestamp_s).abs() >= HEADER_INTERVAL_S || since.as_secs_f64() >= HEADER_INTERVAL_S;
        let cheap = self.frame_fields.len() < LARGE_HEADER || since >= took * HEADER_SHARE;
        if frame == 0 || (due && cheap) {
            self.header_timestamp_s = timestamp_s;
            self.write_header()?;
        }
        Ok(())
    }

    /// Writes the header with every frame and returns its path (the sequence to read).
    pub fn finish(mut self) -> Result<PathBuf, SequenceWriteError> {
        if self.frames == 0 {
            // Nothing to read: the claimed number is given back.
            let raw_path = self.raw_path.clone();
            drop(self);
            std::fs::remove_file(&raw_path).map_err(|source| SequenceWriteError::Io {
                file: raw_path.clone(),
                what: "removing the empty pixel file",
                source,
            })?;
            return Err(SequenceWriteError::NoFrames { file: raw_path });
        }
        self.write_header()?;
        Ok(self.header)
    }

    /// The header with every frame recorded, in place of the old one at once; the pixels it
    /// counts are on disk first.
    fn write_header(&mut self) -> Result<(), SequenceWriteError> {
        let Some(c) = self.calibration else { return Ok(()) };
        // Timed whole, the pixels' sync with it: that is what the rewrites cost the caller.
        let begun = std::time::Instant::now();
        self.raw.sync_data().map_err(io(&self.raw_path, "syncing the pixels"))?;
        let raw_name = self.raw_path.file_name().expect("a file name").to_string_lossy();
        let text = format!(
            "ObjectType = Image\nNDims = 3\nAnatomicalOrientation = RAI\nBinaryData = True\nBinaryDataByteOrderMSB = False\n\
             CenterOfRotation = 0 0 0\nCompressedData = False\nDimSize = {} {} {}\nElementNumberOfChannels = 1\n\
             ElementSpacing = 1 1 1\nElementType = MET_UCHAR\nKinds = domain domain list\nOffset = 0 0 0\n\
             TransformMatrix = 1 0 0 0 1 0 0 0 1\nUltrasoundImageOrientation = MF\nUltrasoundImageType = BRIGHTNESS\n\
             {REFERENCE_SPACE_FIELD} = {}\n{}ElementDataFile = {raw_name}\n",
            c.width,
            c.height,
            self.frames,
            match self.reference_space {
                ReferenceSpace::Ras => "RAS",
                ReferenceSpace::Lps => "LPS",
            },
            self.frame_fields
        );
        replace_file(&self.header, text.as_bytes())?;
        self.header_written = Some((std::time::Instant::now(), begun.elapsed()));
        self.frames_in_header = self.frames;
        Ok(())
    }

    fn write_device_set(&self, c: &Calibration) -> Result<(), SequenceWriteError> {
        let interpolation = match self.interpolation {
            Interpolation::Linear => "LINEAR",
            Interpolation::NearestNeighbor => "NEAREST_NEIGHBOR",
        };
        let s = self.spacing_mm;
        let text = format!(
            "<PlusConfiguration version=\"2.1\">\n  <CoordinateDefinitions>\n    \
             <Transform From=\"{IMAGE_FRAME}\" To=\"{IMAGE_PLANE_FRAME}\" Matrix=\"{}\" />\n  </CoordinateDefinitions>\n  \
             <VolumeReconstruction ImageCoordinateFrame=\"{IMAGE_FRAME}\" ReferenceCoordinateFrame=\"{REFERENCE_FRAME}\"\n    \
             OutputSpacing=\"{s} {s} {s}\" Interpolation=\"{interpolation}\" CompoundingMode=\"MEAN\" Compounding=\"On\" />\n\
             </PlusConfiguration>\n",
            row_major(&c.t_plane_pixel)
        );
        replace_file(&self.device_set, text.as_bytes())
    }
}

/// `bytes` as `path`, through a synced temporary file renamed over it: a reader sees the old
/// file or the new one, never part of one.
fn replace_file(path: &Path, bytes: &[u8]) -> Result<(), SequenceWriteError> {
    let mut name = path.file_name().expect("a file name").to_os_string();
    name.push(".tmp");
    let tmp = path.with_file_name(name);
    let mut f = File::create(&tmp).map_err(io(&tmp, "creating"))?;
    f.write_all(bytes).and_then(|_| f.sync_all()).map_err(io(&tmp, "writing"))?;
    std::fs::rename(&tmp, path).map_err(io(path, "replacing with the new version"))
}

/// An io error with the file it happened to and what was being done.
fn io(file: &Path, what: &'static str) -> impl FnOnce(std::io::Error) -> SequenceWriteError {
    let file = file.to_path_buf();
    move |source| SequenceWriteError::Io { file, what, source }
}

/// One frame's header lines, as PLUS writes them.
fn frame_fields(frame: usize, t_reference_plane: &Matrix4<f64>, timestamp_s: f64) -> String {
    let mut s = String::new();
    let transform = format!("{IMAGE_PLANE_FRAME}To{REFERENCE_FRAME}Transform");
    let _ = writeln!(s, "Seq_Frame{frame:04}_FrameNumber = {frame}");
    let _ = writeln!(s, "Seq_Frame{frame:04}_{transform} = {}", row_major(t_reference_plane));
    let _ = writeln!(s, "Seq_Frame{frame:04}_{transform}Status = OK");
    let _ = writeln!(s, "Seq_Frame{frame:04}_Timestamp = {timestamp_s}");
    let _ = writeln!(s, "Seq_Frame{frame:04}_ImageStatus = OK");
    s
}

/// 16 numbers, row by row, each in the shortest form that reads back to the same `f64`.
fn row_major(m: &Matrix4<f64>) -> String {
    let mut s = String::new();
    for r in 0..4 {
        for c in 0..4 {
            let _ = write!(s, "{}{}", if s.is_empty() { "" } else { " " }, m[(r, c)]);
        }
    }
    s
}

/// `|R^T R - I|` of a transform's 3x3 part, as `reconstruct` measures rigidity.
fn rigidity_error(m: &Matrix4<f64>) -> f64 {
    let r = m.fixed_view::<3, 3>(0, 0);
    (r.transpose() * r - Matrix3::identity()).abs().max()
}

/// The recording's `ImageToImagePlane` from its first frame: the upper-triangular factor of the
/// pixel axes (Gram-Schmidt, positive diagonal), so the frame's plane pose is their orthonormal
/// part.
fn first_calibration(a: &Matrix4<f64>, width: usize, height: usize) -> Result<Calibration, String> {
    let col = |j: usize| a.fixed_view::<3, 1>(0, j).into_owned();
    let (a0, a1, a2) = (col(0), col(1), col(2));
    let degenerate = || format!("{a:?}: its pixel axes are of zero length or parallel");
    let n0 = a0.norm();
    if n0 == 0.0 {
        return Err(degenerate());
    }
    let q0 = a0 / n0;
    let r01 = q0.dot(&a1);
    let u1 = a1 - q0 * r01;
    let n1 = u1.norm();
    if n1 <= 1e-9 * a1.norm() {
        return Err(degenerate());
    }
    let q1 = u1 / n1;
    let (r02, r12) = (q0.dot(&a2), q1.dot(&a2));
    let n2 = (a2 - q0 * r02 - q1 * r12).norm();
    if n2 <= 1e-9 * a2.norm() || n2 == 0.0 {
        return Err(degenerate());
    }
    let t_plane_pixel = Matrix4::new(n0, r01, r02, 0.0, 0.0, n1, r12, 0.0, 0.0, 0.0, n2, 0.0, 0.0, 0.0, 0.0, 1.0);
    let t_pixel_plane = t_plane_pixel.try_inverse().ok_or_else(degenerate)?;
    Ok(Calibration { width, height, t_plane_pixel, t_pixel_plane })
}

/// The frame's `ImagePlaneToReference`: `a * ImageToImagePlane^-1`, its last column `a`'s (which
/// the product passes through untouched).
fn plane_in_reference(a: &Matrix4<f64>, c: &Calibration) -> Matrix4<f64> {
    let mut p = a * c.t_pixel_plane;
    p.fixed_view_mut::<4, 1>(0, 3).copy_from(&a.fixed_view::<4, 1>(0, 3));
    p
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compound::Frame;
    use crate::plus::{resolve, PlusConfig, TrackedSequence};

    fn plus_testdata(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../testdata/plus").join(name)
    }

    fn scratch(test: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("sonotrack-sequence-writer-{test}-{}", std::process::id()));
        std::fs::remove_dir_all(&dir).ok();
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// PLUS's spine phantom scan: 21 frames of 820 x 616 pixels, each with its `ImageToReference`
    /// (pixel to mm, through PLUS's calibration and tracker poses) as `reconstruct` resolves it,
    /// and its timestamp.
    struct Scan {
        sequence: TrackedSequence,
        placements: Vec<Matrix4<f64>>,
    }

    impl Scan {
        fn read() -> Scan {
            let sequence = TrackedSequence::read(&plus_testdata("SpinePhantomFreehand.igs.mha")).unwrap();
            let config = PlusConfig::read(&plus_testdata("PlusDeviceSet_VolumeReconstructionOnly_SpinePhantom_NN_MEAN.xml")).unwrap();
            let placements = sequence
                .frames
                .iter()
                .map(|f| resolve("Image", "Reference", &config.transforms, &f.transforms).expect("every spine frame is tracked"))
                .collect();
            Scan { sequence, placements }
        }

        fn push(&self, writer: &mut TrackedSequenceWriter, frames: usize) {
            let s = &self.sequence;
            for k in 0..frames {
                writer.push(s.frame_pixels(k), s.width, s.height, &self.placements[k], s.frames[k].timestamp_s).unwrap();
            }
        }
    }

    /// A recording's frames as `reconstruct` places them: `ImageToReference` resolved from the
    /// sequence and its device set.
    fn placements(sequence: &TrackedSequence, config: &PlusConfig) -> Vec<Matrix4<f64>> {
        let r = &config.reconstruction;
        sequence.frames.iter().map(|f| resolve(&r.image_frame, &r.reference_frame, &config.transforms, &f.transforms).unwrap()).collect()
    }

    /// The resolved `ImageToReference` is the pushed matrix to a few ulps: the rigid pose and the
    /// fixed calibration are each read back bit for bit, their product rounds once more.
    fn assert_same_placements(got: &[Matrix4<f64>], pushed: &[Matrix4<f64>]) {
        assert_eq!(got.len(), pushed.len());
        for (k, (g, p)) in got.iter().zip(pushed).enumerate() {
            for j in 0..4 {
                let scale = p.fixed_view::<4, 1>(0, j).norm();
                for i in 0..4 {
                    assert!((g[(i, j)] - p[(i, j)]).abs() <= 4.0 * f64::EPSILON * scale, "frame {k} ({i}, {j}): {g} against {p}");
                }
                // The translation passes through untouched.
                assert!(j < 3 || g.column(3) == p.column(3), "frame {k}");
            }
        }
    }

    #[test]
    fn a_recording_reads_back_with_the_same_pixels_placements_and_timestamps() {
        let dir = scratch("round-trip");
        let scan = Scan::read();
        let s = &scan.sequence;
        let mut writer = TrackedSequenceWriter::create(&dir, 0.5, Interpolation::Linear, ReferenceSpace::Ras).unwrap();
        scan.push(&mut writer, s.frames.len());
        assert_eq!(writer.frames(), 21);
        let device_set = writer.device_set_path().to_path_buf();
        let header = writer.finish().unwrap();
        assert_eq!(header, dir.join("recording-000.igs.mhd"));
        assert_eq!(device_set, dir.join("recording-000.xml"));
        let back = TrackedSequence::read(&header).unwrap();
        let config = PlusConfig::read(&device_set).unwrap();
        assert_eq!((back.width, back.height, back.frames.len()), (820, 616, 21));
        assert_eq!(back.reference_space, Some(ReferenceSpace::Ras), "the stream's board, said in the header");
        // A space that is neither is refused, the field named.
        let text = std::fs::read_to_string(&header).unwrap().replace("SonotrackReferenceSpace = RAS", "SonotrackReferenceSpace = XYZ");
        let odd = dir.join("odd.igs.mhd");
        std::fs::write(&odd, text).unwrap();
        let e = TrackedSequence::read(&odd).err().unwrap().to_string();
        assert!(e.contains("SonotrackReferenceSpace = XYZ: expected RAS or LPS"), "{e}");
        std::fs::remove_file(&odd).unwrap();
        assert!(back.pixels == s.pixels, "the pixels as they were pushed, rows as they were");
        // Bit for bit: the numbers as written read back, and their product is the frame's matrix.
        assert_same_placements(&placements(&back, &config), &scan.placements);
        // The numbers as written read back to the same f64.
        for m in &scan.placements {
            let read: Vec<f64> = row_major(m).split(' ').map(|x| x.parse().unwrap()).collect();
            assert_eq!(Matrix4::from_row_slice(&read), *m);
        }
        let stamps = |q: &TrackedSequence| q.frames.iter().map(|f| f.timestamp_s).collect::<Vec<_>>();
        assert_eq!(stamps(&back), stamps(s));
        assert!(back.frames.iter().all(|f| f.image_ok && f.invalid.is_empty()));
        let r = &config.reconstruction;
        assert_eq!((r.spacing_mm, r.interpolation, r.compounding), ([0.5; 3], Interpolation::Linear, crate::plus::Compounding::Mean));
        assert_eq!((r.clip_size, r.fan, r.output_extent, r.fill_holes.len()), ([0, 0], None, None, 0));
        let text = std::fs::read_to_string(&header).unwrap();
        for field in [
            "UltrasoundImageOrientation = MF\n",
            "DimSize = 820 616 21\n",
            "SonotrackReferenceSpace = RAS\n",
            "ElementDataFile = recording-000.igs.raw\n",
        ] {
            assert!(text.contains(field), "{field}");
        }
        assert!(
            text.contains("Seq_Frame0020_FrameNumber = 20\n") && text.contains("Seq_Frame0020_ImagePlaneToReferenceTransformStatus = OK\n")
        );
        assert_eq!(std::fs::metadata(dir.join("recording-000.igs.raw")).unwrap().len(), 21 * 820 * 616);
        // The next recording takes the next number.
        let next = TrackedSequenceWriter::create(&dir, 0.5, Interpolation::NearestNeighbor, ReferenceSpace::Ras).unwrap();
        assert_eq!(next.header_path(), dir.join("recording-001.igs.mhd"));
        // Nothing recorded: named, and the number given back.
        let e = next.finish().unwrap_err();
        assert!(matches!(e, SequenceWriteError::NoFrames { .. }) && e.to_string().contains("recording-001.igs.raw"), "{e}");
        assert!(!dir.join("recording-001.igs.raw").exists());
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_recording_compounds_to_the_volume_of_its_frames() {
        let dir = scratch("compound");
        let scan = Scan::read();
        let s = &scan.sequence;
        for interpolation in [Interpolation::Linear, Interpolation::NearestNeighbor] {
            let mut writer = TrackedSequenceWriter::create(&dir, 0.8, interpolation, ReferenceSpace::Ras).unwrap();
            scan.push(&mut writer, s.frames.len());
            let device_set = writer.device_set_path().to_path_buf();
            let header = writer.finish().unwrap();
            // As `sonotrack-host reconstruct --plus-config --sequence` does it.
            let config = PlusConfig::read(&device_set).unwrap();
            let recorded = crate::reconstruct::reconstruct(&TrackedSequence::read(&header).unwrap(), &config, 2).unwrap();
            let frames: Vec<Frame> = (0..s.frames.len())
                .map(|k| Frame { pixels: s.frame_pixels(k), width: s.width, height: s.height, t_reference_pixel: scan.placements[k] })
                .collect();
            let direct = crate::reconstruct::compound(&frames, &config.reconstruction, 2).unwrap();
            assert_eq!((recorded.frames_used, recorded.frames_skipped), (21, 0));
            assert_eq!(recorded.grid, direct.grid);
            assert!(recorded.values == direct.values, "{interpolation:?}: the same voxels");
            assert!(recorded.voxels_hit > 100_000 && recorded.voxels_hit == direct.voxels_hit, "{}", recorded.voxels_hit);
        }
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_recording_cut_short_reads_up_to_its_last_header() {
        let dir = scratch("crash");
        let scan = Scan::read();
        let s = &scan.sequence;
        let mut writer = TrackedSequenceWriter::create(&dir, 0.5, Interpolation::Linear, ReferenceSpace::Ras).unwrap();
        // The spine frames come 0.09 s apart: the header is rewritten at the first and about a
        // second later.
        scan.push(&mut writer, 16);
        let saved = writer.frames_in_header();
        assert!(saved > 1 && saved < 16, "{saved}");
        assert!(s.frames[saved - 1].timestamp_s - s.frames[0].timestamp_s >= HEADER_INTERVAL_S);
        let header = writer.header_path().to_path_buf();
        drop(writer);
        let back = TrackedSequence::read(&header).unwrap();
        assert_eq!(back.frames.len(), saved);
        assert!(back.pixels[..] == s.pixels[..saved * 820 * 616]);
        let config = PlusConfig::read(&dir.join("recording-000.xml")).unwrap();
        assert_same_placements(&placements(&back, &config), &scan.placements[..saved]);
        assert!(!dir.join("recording-000.igs.mhd.tmp").exists());
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_frame_that_does_not_fit_the_recording_is_refused_and_named() {
        let dir = scratch("refused");
        let mut writer = TrackedSequenceWriter::create(&dir, 0.5, Interpolation::Linear, ReferenceSpace::Ras).unwrap();
        let placed = Matrix4::new(0.2, 0.0, 0.0, 1.0, 0.0, 0.0, 0.2, 2.0, 0.0, -0.2, 0.0, 3.0, 0.0, 0.0, 0.0, 1.0);
        writer.push(&[7; 12], 4, 3, &placed, 0.0).unwrap();
        let e = writer.push(&[7; 20], 5, 4, &placed, 0.1).unwrap_err();
        let text = e.to_string();
        assert!(matches!(e, SequenceWriteError::FrameSize { .. }), "{text}");
        assert!(text.contains("recording-000.igs.mhd") && text.contains("5x4") && text.contains("4x3"), "{text}");
        let e = writer.push(&[7; 11], 4, 3, &placed, 0.1).unwrap_err().to_string();
        assert!(e.contains("recording-000.igs.mhd") && e.contains("11 pixel bytes"), "{e}");
        let mut bad = placed;
        bad[(1, 3)] = f64::NAN;
        let e = writer.push(&[7; 12], 4, 3, &bad, 0.1).unwrap_err().to_string();
        assert!(e.contains("recording-000.igs.mhd") && e.contains("not finite"), "{e}");
        let e = writer.push(&[7; 12], 4, 3, &placed, f64::INFINITY).unwrap_err().to_string();
        assert!(e.contains("timestamp"), "{e}");
        // Another pixel spacing is another calibration.
        let e = writer.push(&[7; 12], 4, 3, &(placed * Matrix4::new_scaling(1.5)), 0.1).unwrap_err().to_string();
        assert!(e.contains("pixel spacing 0.30000 x 0.30000 mm") && e.contains("0.20000 x 0.20000 mm"), "{e}");
        let flat = Matrix4::new(0.2, 0.4, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0);
        let other =
            TrackedSequenceWriter::create(&dir, 0.5, Interpolation::Linear, ReferenceSpace::Ras).unwrap().push(&[0; 4], 2, 2, &flat, 0.0);
        assert!(other.unwrap_err().to_string().contains("parallel"));
        // The refusals left the recording as it was.
        writer.push(&[9; 12], 4, 3, &placed, 0.2).unwrap();
        let back = TrackedSequence::read(&writer.finish().unwrap()).unwrap();
        assert_eq!((back.frames.len(), back.pixels.clone()), (2, [[7u8; 12], [9; 12]].concat()));
        let e = TrackedSequenceWriter::create(&dir, 0.0, Interpolation::Linear, ReferenceSpace::Ras).err().unwrap().to_string();
        assert!(e.contains("OutputSpacing 0 mm"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }

    /// SimpleITK (CI has it) opens the header with its raw file: frames x rows x columns, the
    /// pixels where they were pushed.
    #[test]
    fn a_recording_opens_in_simpleitk() {
        let dir = scratch("simpleitk");
        let mut writer = TrackedSequenceWriter::create(&dir, 0.5, Interpolation::Linear, ReferenceSpace::Ras).unwrap();
        let (w, h) = (6, 4);
        for k in 0..3usize {
            let pixels: Vec<u8> = (0..w * h).map(|i| (i + 40 * k) as u8).collect();
            let placed = Matrix4::new_translation(&nalgebra::Vector3::new(0.0, 0.0, k as f64)) * Matrix4::new_scaling(0.25);
            writer.push(&pixels, w, h, &placed, 10.0 + k as f64 * 0.05).unwrap();
        }
        let header = writer.finish().unwrap();
        let script = format!(
            "import SimpleITK as s; i = s.ReadImage(r'{}'); a = s.GetArrayFromImage(i); print(*i.GetSize(), a[2, 3, 5], a[1, 2, 1])",
            header.display()
        );
        let py = std::process::Command::new("python3").args(["-c", &script]).output().unwrap();
        assert!(py.status.success(), "SimpleITK: {}", String::from_utf8_lossy(&py.stderr));
        let printed: Vec<usize> = String::from_utf8_lossy(&py.stdout).split_whitespace().map(|v| v.parse().unwrap()).collect();
        assert_eq!(printed, [w, h, 3, 3 * w + 5 + 80, 2 * w + 1 + 40]);
        std::fs::remove_dir_all(&dir).ok();
    }
}
