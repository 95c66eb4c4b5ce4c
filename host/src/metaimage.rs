//! MetaImage (`.mha`, `.mhd` with `.raw`/`.zraw`): the volume format PLUS and 3D Slicer share, and
//! the container of PLUS's tracked sequences (`.igs.mha`, whose header also carries every frame's
//! transforms). Reads 8-bit images, raw or zlib-compressed, header fields kept in order; writes
//! 8-bit volumes. PLUS's other sequence container, NRRD (`.seq.nrrd`, or `.seq.nhdr` with a data
//! file), is read into the same shape ([`read_sequence_nrrd`]). Bad input is an error naming the
//! file and the field.
//!
//! Coordinates in files ([`ReferenceSpace`]). 3D Slicer shows everything in RAS; it reads
//! MetaImage (through ITK) as LPS physical coordinates, NRRD by its `space` field, and takes
//! OpenIGTLink as RAS. Sonotrack's reference frame, the AprilTag board (mm), IS Slicer's RAS: the
//! edge streams board coordinates as RAS, so every file written from a sonotrack session says the
//! board in its reader's terms, and a saved volume overlays the live stream of the same scan.
//! - [`ReferenceSpace::Ras`] (sonotrack sessions: `reconstruct --session`, `live`, `eval`): NRRD
//!   with `space: right-anterior-superior`, the directions and origin the board's, values as they
//!   are (ITK and Slicer turn RAS NRRD into LPS themselves); MetaImage with its LPS physical
//!   coordinates (-x, -y, z) of the board: `TransformMatrix = -1 0 0 0 -1 0 0 0 1`,
//!   `Offset = -ox -oy oz`, `AnatomicalOrientation = LPI` (what ITK writes for that direction), the
//!   voxels unchanged.
//! - [`ReferenceSpace::Lps`] (PLUS sequences, `reconstruct --plus-config`): PLUS's convention,
//!   its reference frame written as LPS physical: identity direction, `Offset` the origin
//!   (`AnatomicalOrientation = RAI`, ITK's code for identity), NRRD `left-posterior-superior`; so
//!   our volumes match PLUS's own in geometry, direction included.
//!
//! Surfaces (`crate::surface`) are written in LPS with `SPACE=LPS` in their headers, as Slicer
//! writes and reads models. `host/tests/slicer_overlay.rs` checks the convention end to end
//! against the OpenIGTLink stream with SimpleITK and pynrrd (`hil_tests/tools/slicer_overlay.py`).

use std::io::Read;
use std::path::{Path, PathBuf};

/// Why a MetaImage file could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum MetaImageError {
    #[error("{file}: {source}")]
    Io { file: String, source: std::io::Error },
    #[error("{file}: field {field}: {what}")]
    Field { file: String, field: String, what: String },
    #[error("{file}: pixel data: {what}")]
    Data { file: String, what: String },
}

/// The space a volume's or a surface's coordinates are given in, for a writer to say them in its
/// readers' terms (the module's documentation has the convention).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReferenceSpace {
    /// Right-anterior-superior: 3D Slicer's world, and sonotrack's board frame as it is (the
    /// OpenIGTLink stream declares it so). Every volume of a sonotrack session.
    Ras,
    /// Left-posterior-superior: ITK's and DICOM's physical space, in which PLUS writes its
    /// reference frame. Volumes reconstructed from PLUS sequences.
    Lps,
}

impl ReferenceSpace {
    /// A point given in this space, in LPS (x and y negated from RAS: a rotation about z).
    pub fn to_lps(self, p: [f64; 3]) -> [f64; 3] {
        match self {
            ReferenceSpace::Ras => [-p[0], -p[1], p[2]],
            ReferenceSpace::Lps => p,
        }
    }

    /// An LPS point in this space's coordinates (the same flip back).
    pub fn from_lps(self, p: [f64; 3]) -> [f64; 3] {
        self.to_lps(p)
    }
}

/// An image of 2 or 3 dimensions (a 3-D one may be a sequence of 2-D frames), 8-bit or float
/// (`MET_FLOAT`, little-endian in `data`, 4 bytes a voxel: [`MetaImage::float_pixels`]).
#[derive(Clone, Debug, PartialEq)]
pub struct MetaImage {
    /// Every header field before `ElementDataFile`, in order.
    pub fields: Vec<(String, String)>,
    /// x, y, z (z is 1 for a 2-D image).
    pub dims: [usize; 3],
    pub spacing: [f64; 3],
    pub offset: [f64; 3],
    /// x fastest, then y, then z.
    pub data: Vec<u8>,
}

impl MetaImage {
    /// A header field's value.
    pub fn field(&self, key: &str) -> Option<&str> {
        self.fields.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
    }

    /// The voxels of a `MET_FLOAT` image; `None` for an 8-bit one.
    pub fn float_pixels(&self) -> Option<Vec<f32>> {
        (self.field("ElementType") == Some("MET_FLOAT"))
            .then(|| self.data.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect())
    }

    /// A float volume as a `.mha` (`MET_FLOAT`, little-endian), `origin` and axes in `space`
    /// as [`MetaImage::write_volume_in`] writes them.
    pub fn write_float_volume(
        path: &Path,
        dims: [usize; 3],
        spacing: [f64; 3],
        origin: [f64; 3],
        space: ReferenceSpace,
        data: &[f32],
    ) -> Result<(), MetaImageError> {
        let bytes: Vec<u8> = data.iter().flat_map(|v| v.to_le_bytes()).collect();
        Self::write_volume_typed(path, dims, spacing, origin, space, "MET_FLOAT", &bytes)
    }

    pub fn read(path: &Path) -> Result<MetaImage, MetaImageError> {
        let file = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|source| MetaImageError::Io { file: file.clone(), source })?;
        let field_err = |field: &str, what: String| MetaImageError::Field { file: file.clone(), field: field.into(), what };
        let mut fields: Vec<(String, String)> = Vec::new();
        let mut at = 0;
        let mut data_file = None;
        while at < bytes.len() {
            let end = bytes[at..].iter().position(|&b| b == b'\n').map_or(bytes.len(), |n| at + n);
            let line = String::from_utf8_lossy(&bytes[at..end]).trim().to_string();
            at = end + 1;
            if line.is_empty() {
                continue;
            }
            let Some((k, v)) = line.split_once('=') else {
                return Err(field_err(&line, "expected `key = value` in the header".into()));
            };
            let (k, v) = (k.trim().to_string(), v.trim().to_string());
            if k == "ElementDataFile" {
                data_file = Some(v);
                break;
            }
            fields.push((k, v));
        }
        let data_file = data_file.ok_or_else(|| field_err("ElementDataFile", "missing: the header never ends".into()))?;
        let get = |key: &str| fields.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str());
        let ndims: usize =
            get("NDims").ok_or_else(|| field_err("NDims", "missing".into()))?.parse().map_err(|e| field_err("NDims", format!("{e}")))?;
        if !(2..=3).contains(&ndims) {
            return Err(field_err("NDims", format!("{ndims}: only 2-D and 3-D images are read")));
        }
        let numbers = |key: &str, n: usize, default: Option<f64>| -> Result<[f64; 3], MetaImageError> {
            let mut out = [default.unwrap_or(0.0); 3];
            match get(key) {
                None if default.is_some() => Ok(out),
                None => Err(field_err(key, "missing".into())),
                Some(v) => {
                    let vals: Vec<f64> = v
                        .split_whitespace()
                        .map(|x| x.parse::<f64>())
                        .collect::<Result<_, _>>()
                        .map_err(|e| field_err(key, format!("{v:?}: {e}")))?;
                    if vals.len() < n {
                        return Err(field_err(key, format!("{v:?}: expected {n} numbers")));
                    }
                    out[..n].copy_from_slice(&vals[..n]);
                    Ok(out)
                }
            }
        };
        let d = numbers("DimSize", ndims, None)?;
        // PLUS writes a buffer of tracked frames without images (a tracker buffer) as frames of
        // 0 x 0 pixels: its frames' fields are what counts, and whatever bytes follow are not read.
        let imageless = ndims == 3 && d[0] == 0.0 && d[1] == 0.0 && d[2] >= 1.0 && d[2].fract() == 0.0;
        // Such a buffer's frames are nothing but their header fields (PLUS writes at least a
        // timestamp for each), so it cannot hold more frames than its header has fields.
        if imageless && d[2] > fields.len() as f64 {
            return Err(field_err(
                "DimSize",
                format!("{d:?}: {} frames without images, but the header has only {} fields", d[2], fields.len()),
            ));
        }
        if !imageless && d.iter().take(ndims).any(|&x| x < 1.0 || x.fract() != 0.0) {
            return Err(field_err("DimSize", format!("{d:?}: expected positive integers (or 0 0 N: N frames without images)")));
        }
        let dims = [d[0] as usize, d[1] as usize, if ndims == 3 { d[2] as usize } else { 1 }];
        let expected = voxels(dims).ok_or_else(|| field_err("DimSize", format!("{d:?}: more than {MAX_VOXELS} voxels")))?;
        let spacing = numbers("ElementSpacing", ndims, Some(1.0))?;
        // ITK writes `Offset`; `Origin` and `Position` are its synonyms.
        let origin_key = ["Offset", "Origin", "Position"].into_iter().find(|k| get(k).is_some()).unwrap_or("Offset");
        let offset = numbers(origin_key, ndims, Some(0.0))?;
        if let Some((key, v)) =
            [("ElementSpacing", spacing), (origin_key, offset)].into_iter().find(|(_, v)| v.iter().any(|x| !x.is_finite()))
        {
            return Err(field_err(key, format!("{v:?}: expected finite numbers")));
        }
        let element = get("ElementType").ok_or_else(|| field_err("ElementType", "missing".into()))?;
        let bytes_per_voxel = match element {
            "MET_UCHAR" => 1,
            "MET_FLOAT" => 4,
            _ => return Err(field_err("ElementType", format!("{element}: only MET_UCHAR (8-bit) and MET_FLOAT images are read"))),
        };
        let msb = get("BinaryDataByteOrderMSB").or(get("ElementByteOrderMSB")).is_some_and(|v| v.eq_ignore_ascii_case("true"));
        if msb && bytes_per_voxel > 1 {
            return Err(field_err("BinaryDataByteOrderMSB", "True: only little-endian float data is read".into()));
        }
        let expected =
            expected.checked_mul(bytes_per_voxel).ok_or_else(|| field_err("DimSize", format!("{d:?}: more than {MAX_VOXELS} voxels")))?;
        if get("ElementNumberOfChannels").is_some_and(|c| c != "1") {
            return Err(field_err("ElementNumberOfChannels", "only single-channel images are read".into()));
        }
        if imageless {
            return Ok(MetaImage { fields, dims, spacing, offset, data: Vec::new() });
        }
        let compressed = get("CompressedData").is_some_and(|v| v.eq_ignore_ascii_case("true"));
        let raw: Vec<u8> =
            if data_file == "LOCAL" { bytes[at.min(bytes.len())..].to_vec() } else { beside(path, "ElementDataFile", &data_file)? };
        let data = if compressed { inflate(flate2::read::ZlibDecoder::new(&raw[..]), expected, &file, "zlib")? } else { raw };
        let data = exactly(data, expected, file, "DimSize")?;
        Ok(MetaImage { fields, dims, spacing, offset, data })
    }

    /// The volume's axes as [`MetaImage::write_volume_in`] writes them: [`ReferenceSpace::Lps`]
    /// for an identity `TransformMatrix` (or none), [`ReferenceSpace::Ras`] for
    /// `-1 0 0 0 -1 0 0 0 1`; `None` for any other direction or a field that is not 9 numbers.
    pub fn reference_space(&self) -> Option<ReferenceSpace> {
        let m: Vec<f64> = match self.field("TransformMatrix") {
            None => return Some(ReferenceSpace::Lps),
            Some(v) => v.split_whitespace().map(|x| x.parse::<f64>()).collect::<Result<_, _>>().ok()?,
        };
        let is = |d: [f64; 3]| m.len() == 9 && (0..9).all(|k| m[k] == if k % 4 == 0 { d[k / 4] } else { 0.0 });
        if is([1.0, 1.0, 1.0]) {
            Some(ReferenceSpace::Lps)
        } else if is([-1.0, -1.0, 1.0]) {
            Some(ReferenceSpace::Ras)
        } else {
            None
        }
    }

    /// The origin in the coordinates of [`MetaImage::reference_space`] (for a sonotrack volume,
    /// the board's): `offset` for LPS, (-x, -y, z) of it for RAS. `None` where the space is not
    /// one of the two.
    pub fn origin(&self) -> Option<[f64; 3]> {
        let o = self.offset;
        self.reference_space().map(|s| s.from_lps(o))
    }

    /// A 3-D volume as a `.mha` (uncompressed, so any reader takes it), `offset` and the axes as
    /// given: LPS physical coordinates with an identity direction (PLUS's convention; the same as
    /// [`MetaImage::write_volume_in`] with [`ReferenceSpace::Lps`]).
    pub fn write_volume(path: &Path, dims: [usize; 3], spacing: [f64; 3], offset: [f64; 3], data: &[u8]) -> Result<(), MetaImageError> {
        Self::write_volume_in(path, dims, spacing, offset, ReferenceSpace::Lps, data)
    }

    /// A 3-D volume as a `.mha` whose `origin` and axes are in `space`, written as the LPS
    /// physical coordinates MetaImage readers (ITK, SimpleITK, 3D Slicer) take: for RAS (a
    /// sonotrack session's board frame), direction diag(-1, -1, 1) and `Offset = -ox -oy oz`, the
    /// voxels as they are, so voxel (i, j, k) is at board `origin + (i, j, k) * spacing`.
    pub fn write_volume_in(
        path: &Path,
        dims: [usize; 3],
        spacing: [f64; 3],
        origin: [f64; 3],
        space: ReferenceSpace,
        data: &[u8],
    ) -> Result<(), MetaImageError> {
        Self::write_volume_typed(path, dims, spacing, origin, space, "MET_UCHAR", data)
    }

    fn write_volume_typed(
        path: &Path,
        dims: [usize; 3],
        spacing: [f64; 3],
        origin: [f64; 3],
        space: ReferenceSpace,
        element: &str,
        data: &[u8],
    ) -> Result<(), MetaImageError> {
        let file = path.display().to_string();
        let (orientation, matrix) = match space {
            ReferenceSpace::Lps => ("RAI", "1 0 0 0 1 0 0 0 1"),
            ReferenceSpace::Ras => ("LPI", "-1 0 0 0 -1 0 0 0 1"),
        };
        let offset = space.to_lps(origin);
        let header = format!(
            "ObjectType = Image\nNDims = 3\nAnatomicalOrientation = {orientation}\nBinaryData = True\nBinaryDataByteOrderMSB = False\n\
             CompressedData = False\nTransformMatrix = {matrix}\nOffset = {} {} {}\nCenterOfRotation = 0 0 0\n\
             ElementSpacing = {} {} {}\nDimSize = {} {} {}\nElementNumberOfChannels = 1\nElementType = {element}\nElementDataFile = LOCAL\n",
            offset[0], offset[1], offset[2], spacing[0], spacing[1], spacing[2], dims[0], dims[1], dims[2]
        );
        let mut bytes = header.into_bytes();
        bytes.extend_from_slice(data);
        std::fs::write(path, bytes).map_err(|source| MetaImageError::Io { file, source })
    }
}

/// A 3-D 8-bit volume as NRRD (raw, one file: 3D Slicer and pynrrd open it), `origin` and the
/// axes (along +x, +y, +z, `spacing` apart) in `space`, which the header names
/// (`right-anterior-superior` or `left-posterior-superior`); the values as they are.
pub fn write_nrrd(
    path: &Path,
    dims: [usize; 3],
    spacing: [f64; 3],
    origin: [f64; 3],
    space: ReferenceSpace,
    data: &[u8],
) -> Result<(), MetaImageError> {
    let name = match space {
        ReferenceSpace::Ras => "right-anterior-superior",
        ReferenceSpace::Lps => "left-posterior-superior",
    };
    let header = format!(
        "NRRD0004\ntype: uint8\ndimension: 3\nspace: {name}\nsizes: {} {} {}\n\
         space directions: ({},0,0) (0,{},0) (0,0,{})\nkinds: domain domain domain\nendian: little\nencoding: raw\n\
         space origin: ({},{},{})\n\n",
        dims[0], dims[1], dims[2], spacing[0], spacing[1], spacing[2], origin[0], origin[1], origin[2]
    );
    let mut bytes = header.into_bytes();
    bytes.extend_from_slice(data);
    std::fs::write(path, bytes).map_err(|source| MetaImageError::Io { file: path.display().to_string(), source })
}

/// The most voxels an image read may have (8 GiB of 8-bit voxels): far above any scan, and a
/// size claimed beyond it is refused before memory is reserved.
pub const MAX_VOXELS: usize = 1 << 33;

/// The voxel count of `dims`, if within [`MAX_VOXELS`].
fn voxels(dims: [usize; 3]) -> Option<usize> {
    dims.iter().try_fold(1usize, |n, &d| n.checked_mul(d)).filter(|&n| n <= MAX_VOXELS)
}

/// A data file named in a header, beside it (or where an absolute name says). Only a regular
/// file is read: a device or a pipe named there could be read forever.
fn beside(header: &Path, field: &str, name: &str) -> Result<Vec<u8>, MetaImageError> {
    let p: PathBuf = header.parent().unwrap_or(Path::new(".")).join(name);
    let bad = |what: String| MetaImageError::Field { file: header.display().to_string(), field: field.into(), what };
    let io = |e: std::io::Error| bad(format!("{}: {e}", p.display()));
    if !std::fs::metadata(&p).map_err(io)?.is_file() {
        return Err(bad(format!("{}: not a regular file", p.display())));
    }
    std::fs::read(&p).map_err(io)
}

/// Up to one byte more than `expected` out of a decompressor (a longer stream is cut there).
/// Memory follows what the stream holds, not what the header claims.
fn inflate(decoder: impl Read, expected: usize, file: &str, format: &str) -> Result<Vec<u8>, MetaImageError> {
    let mut out = Vec::new();
    decoder
        .take(expected as u64 + 1)
        .read_to_end(&mut out)
        .map_err(|e| MetaImageError::Data { file: file.into(), what: format!("{format}: {e} (a truncated file?)") })?;
    Ok(out)
}

/// The first `expected` bytes, or an error saying the file is shorter than `field` says.
fn exactly(mut data: Vec<u8>, expected: usize, file: String, field: &str) -> Result<Vec<u8>, MetaImageError> {
    if data.len() < expected {
        return Err(MetaImageError::Data { file, what: format!("{} bytes, {field} needs {expected}: the file is truncated", data.len()) });
    }
    data.truncate(expected);
    Ok(data)
}

/// A PLUS tracked sequence in NRRD, as PLUS's sequence writer makes it: `field: value` lines and
/// `key:=value` pairs (the frames' `Seq_FrameNNNN_...` among them) up to a blank line, then the
/// frames' pixels (raw or gzip) or a `data file:` beside the header. The frames are the axis of
/// kind `list` or `time`; the others are the image's (`domain`, a third of size 1 allowed), one
/// 8-bit component. Read into the shape an `.igs.mha` gives: its fields (PLUS's `ultrasound image
/// orientation` as `UltrasoundImageOrientation`), `dims` = width, height, frames.
pub fn read_sequence_nrrd(path: &Path) -> Result<MetaImage, MetaImageError> {
    let file = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| MetaImageError::Io { file: file.clone(), source })?;
    let field_err = |field: &str, what: String| MetaImageError::Field { file: file.clone(), field: field.into(), what };
    if !bytes.starts_with(b"NRRD") {
        return Err(field_err("magic", "expected a NRRD file (its first line NRRD000N)".into()));
    }
    let mut header: Vec<(String, String)> = Vec::new();
    let mut fields: Vec<(String, String)> = Vec::new();
    let mut at = 0;
    let mut data_at = None;
    while at < bytes.len() {
        let end = bytes[at..].iter().position(|&b| b == b'\n').map_or(bytes.len(), |n| at + n);
        let line = String::from_utf8_lossy(&bytes[at..end]).trim_end_matches('\r').to_string();
        at = end + 1;
        if line.is_empty() {
            data_at = Some(at.min(bytes.len()));
            break;
        }
        if line.starts_with('#') || line.starts_with("NRRD") {
            continue;
        }
        if let Some((k, v)) = line.split_once(":=") {
            let k = k.trim();
            let k = if k.eq_ignore_ascii_case("ultrasound image orientation") { "UltrasoundImageOrientation" } else { k };
            fields.push((k.to_string(), v.trim().to_string()));
        } else if let Some((k, v)) = line.split_once(':') {
            header.push((k.trim().to_ascii_lowercase(), v.trim().to_string()));
        } else {
            return Err(field_err(&line, "expected `field: value` or `key:=value` in the header".into()));
        }
    }
    let get = |key: &str| header.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str());
    let need = |key: &str| get(key).ok_or_else(|| field_err(key, "missing".into()));
    let kind = need("type")?;
    let bytes_per_pixel = if ["unsigned char", "uchar", "uint8", "uint8_t"].contains(&kind) {
        1
    } else if kind == "float" {
        // Read as a MetaImage's float data is (little-endian).
        if get("endian").is_some_and(|e| e != "little") {
            return Err(field_err("endian", "only little-endian float frames are read".into()));
        }
        fields.push(("ElementType".into(), "MET_FLOAT".into()));
        4
    } else {
        return Err(field_err("type", format!("{kind}: only 8-bit (unsigned char) and float frames are read")));
    };
    let kinds: Vec<String> = need("kinds")?.split_whitespace().map(|k| k.to_ascii_lowercase()).collect();
    let sizes: Vec<usize> = need("sizes")?
        .split_whitespace()
        .map(|x| x.parse::<usize>())
        .collect::<Result<_, _>>()
        .map_err(|e| field_err("sizes", format!("{e}")))?;
    if sizes.len() != kinds.len() {
        return Err(field_err("sizes", format!("{} sizes for {} kinds", sizes.len(), kinds.len())));
    }
    let (mut image, mut frames) = (Vec::new(), None);
    for (k, &n) in kinds.iter().zip(&sizes) {
        match k.as_str() {
            "domain" | "space" => image.push(n),
            "list" | "time" => frames = Some(n),
            "vector" | "scalar" if n == 1 => {}
            other => return Err(field_err("kinds", format!("{other} of size {n}: only single-component 8-bit frames are read"))),
        }
    }
    let Some(count) = frames.filter(|_| kinds.last().is_some_and(|k| k == "list" || k == "time")) else {
        return Err(field_err("kinds", format!("{:?}: the frames must be the last axis, of kind list or time", need("kinds")?)));
    };
    let dims = match image[..] {
        [w, h] | [w, h, 1] => [w, h, count],
        _ => return Err(field_err("sizes", format!("{image:?}: frames of 2 dimensions (a third of size 1) are read"))),
    };
    if dims[0] == 0 || dims[1] == 0 {
        return Err(field_err("sizes", format!("{image:?}: a frame of no pixels")));
    }
    let raw: Vec<u8> = match get("data file").or_else(|| get("datafile")) {
        Some(name) if name.starts_with("LIST") || name.contains('%') => {
            return Err(field_err("data file", format!("{name}: one data file is read, not a list")));
        }
        Some(name) => beside(path, "data file", name)?,
        None => bytes[data_at.ok_or_else(|| field_err("header", "no blank line ends it: the file is truncated".into()))?..].to_vec(),
    };
    let expected = voxels(dims)
        .and_then(|n| n.checked_mul(bytes_per_pixel))
        .ok_or_else(|| field_err("sizes", format!("{sizes:?}: more than {MAX_VOXELS} voxels")))?;
    let data = match need("encoding")? {
        "raw" => raw,
        // PLUS appends its frames to the stream, which may make several gzip members.
        "gz" | "gzip" => inflate(flate2::read::MultiGzDecoder::new(&raw[..]), expected, &file, "gzip")?,
        other => return Err(field_err("encoding", format!("{other}: raw or gzip are read"))),
    };
    let data = exactly(data, expected, file, "sizes")?;
    Ok(MetaImage { fields, dims, spacing: [1.0; 3], offset: [0.0; 3], data })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_nrrd_sequence_that_is_not_one_is_named() {
        let dir = std::env::temp_dir().join(format!("sonotrack-nrrd-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let header = |fields: &str| format!("NRRD0004\n# a comment\n{fields}Seq_Frame0000_Status:=OK\n\n");
        let good = "type: unsigned char\ndimension: 3\nsizes: 4 3 2\nkinds: domain domain list\nencoding: raw\n";
        let read = |name: &str, bytes: Vec<u8>| {
            let p = dir.join(name);
            std::fs::write(&p, bytes).unwrap();
            read_sequence_nrrd(&p)
        };
        let mut ok = header(good).into_bytes();
        ok.extend(0..24u8);
        let seq = read("ok.seq.nrrd", ok).unwrap();
        assert_eq!((seq.dims, seq.data.len(), seq.field("Seq_Frame0000_Status")), ([4, 3, 2], 24, Some("OK")));
        // Float frames (little-endian) are read as a float MetaImage's are.
        let mut floats = header(&good.replace("unsigned char", "float")).into_bytes();
        floats.extend((0..24).flat_map(|i| (i as f32 * 0.5).to_le_bytes()));
        let seq = read("float.seq.nrrd", floats).unwrap();
        assert_eq!(seq.float_pixels().unwrap(), (0..24).map(|i| i as f32 * 0.5).collect::<Vec<_>>());
        let big = [header(&good.replace("unsigned char", "float").replace("encoding", "endian: big\nencoding")).into_bytes(), vec![0; 96]]
            .concat();
        assert!(read("big.seq.nrrd", big).unwrap_err().to_string().contains("endian"));
        let cases: [(&str, Vec<u8>, &str); 6] = [
            ("garbage.seq.nrrd", b"\x89PNG not a NRRD at all".to_vec(), "magic"),
            ("short.seq.nrrd", [header(&good.replace("unsigned char", "short")).into_bytes(), vec![0; 48]].concat(), "type"),
            ("sizes.seq.nrrd", [header(&good.replace("sizes: 4 3 2", "sizes: 4 3")).into_bytes(), vec![0; 24]].concat(), "sizes"),
            ("noenc.seq.nrrd", [header(&good.replace("encoding: raw\n", "")).into_bytes(), vec![0; 24]].concat(), "encoding"),
            ("cut.seq.nrrd", [header(good).into_bytes(), vec![0; 23]].concat(), "truncated"),
            (
                "vector.seq.nrrd",
                [header(&good.replace("domain domain list", "vector domain list")).into_bytes(), vec![0; 24]].concat(),
                "kinds",
            ),
        ];
        for (name, bytes, field) in cases {
            let e = read(name, bytes).unwrap_err().to_string();
            assert!(e.contains(name) && e.contains(field), "{name}: {e}");
        }
        std::fs::remove_dir_all(&dir).ok();
    }

    /// PLUS's tracker buffers: frames of 0 x 0 pixels whose fields are all there is; any other
    /// zero size is still refused.
    #[test]
    fn a_buffer_of_frames_without_images_reads_its_fields() {
        let dir = std::env::temp_dir().join(format!("sonotrack-mha-imageless-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let header = |dims: &str| {
            format!(
                "ObjectType = Image\nNDims = 3\nDimSize = {dims}\nElementType = MET_UCHAR\nSeq_Frame0001_Timestamp = 2.5\nElementDataFile = LOCAL\n\x01\x02\x03"
            )
        };
        let p = dir.join("tracker.igs.mha");
        std::fs::write(&p, header("0 0 3")).unwrap();
        let m = MetaImage::read(&p).unwrap();
        assert_eq!((m.dims, m.data.len(), m.field("Seq_Frame0001_Timestamp")), ([0, 0, 3], 0, Some("2.5")));
        for dims in ["0 4 3", "4 0 3", "0 0 0", "0 0 4294967296"] {
            std::fs::write(&p, header(dims)).unwrap();
            let e = MetaImage::read(&p).unwrap_err().to_string();
            assert!(e.contains("tracker.igs.mha") && e.contains("DimSize"), "{dims}: {e}");
        }
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_volume_written_reads_back_and_a_truncated_one_is_named() {
        let dir = std::env::temp_dir().join(format!("sonotrack-mha-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("v.mha");
        let data: Vec<u8> = (0..24).collect();
        MetaImage::write_volume(&p, [2, 3, 4], [0.5, 0.5, 1.0], [1.0, -2.0, 3.5], &data).unwrap();
        let v = MetaImage::read(&p).unwrap();
        assert_eq!((v.dims, v.spacing, v.offset, v.data.clone()), ([2, 3, 4], [0.5, 0.5, 1.0], [1.0, -2.0, 3.5], data.clone()));
        assert_eq!((v.reference_space(), v.origin()), (Some(ReferenceSpace::Lps), Some([1.0, -2.0, 3.5])));
        // A board-frame (RAS) volume: LPS physical coordinates in the file, the board's origin back.
        let ras = dir.join("ras.mha");
        MetaImage::write_volume_in(&ras, [2, 3, 4], [0.5, 0.5, 1.0], [1.0, -2.0, 3.5], ReferenceSpace::Ras, &data).unwrap();
        let r = MetaImage::read(&ras).unwrap();
        assert_eq!((r.field("TransformMatrix"), r.field("AnatomicalOrientation")), (Some("-1 0 0 0 -1 0 0 0 1"), Some("LPI")));
        assert_eq!((r.offset, r.data.clone()), ([-1.0, 2.0, 3.5], data.clone()));
        assert_eq!((r.reference_space(), r.origin()), (Some(ReferenceSpace::Ras), Some([1.0, -2.0, 3.5])));
        let mut odd = r.clone();
        odd.fields.iter_mut().find(|(k, _)| k == "TransformMatrix").unwrap().1 = "0 1 0 1 0 0 0 0 1".into();
        assert_eq!((odd.reference_space(), odd.origin()), (None, None));
        let nrrd = dir.join("ras.nrrd");
        write_nrrd(&nrrd, [2, 3, 4], [0.5, 0.5, 1.0], [1.0, -2.0, 3.5], ReferenceSpace::Ras, &data).unwrap();
        let text = String::from_utf8_lossy(&std::fs::read(&nrrd).unwrap()).to_string();
        assert!(text.contains("space: right-anterior-superior\n") && text.contains("space origin: (1,-2,3.5)\n"), "{text}");
        let bytes = std::fs::read(&p).unwrap();
        std::fs::write(&p, &bytes[..bytes.len() - 5]).unwrap();
        let e = MetaImage::read(&p).unwrap_err().to_string();
        assert!(e.contains("v.mha") && e.contains("truncated"), "{e}");
        // A float volume reads back as floats; big-endian float data is named.
        let f = dir.join("f.mha");
        let floats: Vec<f32> = (0..24).map(|i| i as f32 / 3.0).collect();
        MetaImage::write_float_volume(&f, [2, 3, 4], [0.5; 3], [0.0; 3], ReferenceSpace::Lps, &floats).unwrap();
        assert_eq!(MetaImage::read(&f).unwrap().float_pixels().unwrap(), floats);
        let text = std::fs::read(&f).unwrap();
        // A float volume cut short counts 4 bytes a voxel, and is named.
        std::fs::write(&f, &text[..text.len() - 3]).unwrap();
        let e = MetaImage::read(&f).unwrap_err().to_string();
        assert!(e.contains("f.mha") && e.contains("truncated") && e.contains("96"), "{e}");
        let swapped = String::from_utf8_lossy(&text).replace("BinaryDataByteOrderMSB = False", "BinaryDataByteOrderMSB = True");
        std::fs::write(&f, swapped.as_bytes()).unwrap();
        assert!(MetaImage::read(&f).unwrap_err().to_string().contains("BinaryDataByteOrderMSB"));
        std::fs::write(&p, b"NDims = 3\nDimSize = 2 2\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n").unwrap();
        let e = MetaImage::read(&p).unwrap_err().to_string();
        assert!(e.contains("DimSize") && e.contains("3 numbers"), "{e}");
        std::fs::write(&p, [0xffu8, 0x00, 0x17, 0x80, 0x0a, 0x41]).unwrap();
        let e = MetaImage::read(&p).unwrap_err().to_string();
        assert!(e.contains("v.mha") && e.contains("key = value"), "garbage is named: {e}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
