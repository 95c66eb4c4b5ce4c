//! OpenIGTLink messages, the way PLUS streams tracked ultrasound to 3D Slicer: TRANSFORM
//! (`ProbeToReference`, `ImageToReference`), IMAGE (each B-mode frame with its `ImageToReference`
//! matrix), STATUS, STRING (the edge's `TrackingState`). Pure encoders and readers: bytes in and
//! out, no sockets.
//!
//! Header version 2 (the OpenIGTLink 3 layout): the 58-byte header (version, type, device name,
//! timestamp, body size, CRC-64 ECMA-182 of the body), then the body: a 12-byte extended header,
//! the content, an empty metadata block. All numbers big-endian. The reference frame is the board;
//! lengths are millimetres (Slicer's unit). Timestamps carry the capture time on the edge's
//! CLOCK_MONOTONIC, split into seconds and 2^-32 fractions as the protocol does.

use nalgebra::Isometry3;

use crate::Nanos;

/// OpenIGTLink's default port.
pub const DEFAULT_PORT: u16 = 18944;
/// The fixed header in front of every body.
pub const HEADER_SIZE: usize = 58;
const EXTENDED_HEADER_SIZE: u16 = 12;

/// CRC-64 ECMA-182 as OpenIGTLink uses it: polynomial 0x42F0E1EBA9EA3693, not reflected, zero
/// initial value, no final xor.
pub fn crc64(bytes: &[u8]) -> u64 {
    const POLY: u64 = 0x42F0_E1EB_A9EA_3693;
    const TABLE: [u64; 256] = {
        let mut t = [0u64; 256];
        let mut i = 0;
        while i < 256 {
            let mut c = (i as u64) << 56;
            let mut k = 0;
            while k < 8 {
                c = if c & (1 << 63) != 0 { (c << 1) ^ POLY } else { c << 1 };
                k += 1;
            }
            t[i] = c;
            i += 1;
        }
        t
    };
    let mut c = 0u64;
    for &b in bytes {
        c = TABLE[(((c >> 56) as u8) ^ b) as usize] ^ (c << 8);
    }
    c
}

fn timestamp(t: Nanos) -> u64 {
    let t = t.max(0) as u64;
    let (secs, nanos) = (t / 1_000_000_000, t % 1_000_000_000);
    (secs << 32) | ((nanos << 32) / 1_000_000_000)
}

/// A whole message: header and body around the content `parts` (in order), with `metadata`
/// (key, value) entries. The body is written once, in place after the header's room.
fn message(kind: &str, device: &str, stamp: Nanos, message_id: u32, parts: &[&[u8]], metadata: &[(&str, &str)]) -> Vec<u8> {
    let values: usize = metadata.iter().map(|(k, v)| k.len() + v.len()).sum();
    let content: usize = parts.iter().map(|p| p.len()).sum();
    let mut out = Vec::with_capacity(HEADER_SIZE + 14 + content + 8 * metadata.len() + values);
    out.resize(HEADER_SIZE, 0);
    out.extend_from_slice(&EXTENDED_HEADER_SIZE.to_be_bytes());
    out.extend_from_slice(&(2 + 8 * metadata.len() as u16).to_be_bytes()); // metadata header: count, then an index entry each
    out.extend_from_slice(&(values as u32).to_be_bytes());
    out.extend_from_slice(&message_id.to_be_bytes());
    for p in parts {
        out.extend_from_slice(p);
    }
    out.extend_from_slice(&(metadata.len() as u16).to_be_bytes());
    for (k, v) in metadata {
        out.extend_from_slice(&(k.len() as u16).to_be_bytes());
        out.extend_from_slice(&METADATA_US_ASCII.to_be_bytes());
        out.extend_from_slice(&(v.len() as u32).to_be_bytes());
    }
    for (k, v) in metadata {
        out.extend_from_slice(k.as_bytes());
        out.extend_from_slice(v.as_bytes());
    }
    let body_len = (out.len() - HEADER_SIZE) as u64;
    let crc = crc64(&out[HEADER_SIZE..]);
    let h = &mut out[..HEADER_SIZE];
    h[0..2].copy_from_slice(&2u16.to_be_bytes());
    let mut field = |at: usize, s: &str, n: usize| {
        let b = s.as_bytes();
        h[at..at + b.len().min(n)].copy_from_slice(&b[..b.len().min(n)]);
    };
    field(2, kind, 12);
    field(14, device, 20);
    h[34..42].copy_from_slice(&timestamp(stamp).to_be_bytes());
    h[42..50].copy_from_slice(&body_len.to_be_bytes());
    h[50..58].copy_from_slice(&crc.to_be_bytes());
    out
}

/// The IANA MIBenum of US-ASCII: how OpenIGTLink names a metadata value's encoding.
const METADATA_US_ASCII: u16 = 3;

/// A received message's header and metadata, as a client reads them.
#[derive(Clone, Debug, PartialEq)]
pub struct Received {
    pub kind: String,
    pub device: String,
    pub stamp: Nanos,
    pub body_size: u64,
    pub metadata: Vec<(String, String)>,
}

/// Why bytes are not an OpenIGTLink version 2 message.
#[derive(Debug, PartialEq, Eq, thiserror::Error)]
pub enum ParseError {
    #[error("OpenIGTLink: {0}")]
    Malformed(String),
}

/// The fixed header's body size as the peer claims it.
pub fn body_size(header: &[u8; HEADER_SIZE]) -> u64 {
    u64::from_be_bytes(header[42..50].try_into().unwrap_or([0; 8]))
}

/// The largest body a client reads (128 MiB): an 8-bit IMAGE of 8192 x 8192 with its headers
/// and metadata. A peer's header claiming more is refused before anything is allocated.
pub const MAX_BODY_SIZE: u64 = 1 << 27;

/// The body size to read after `header`, if within [`MAX_BODY_SIZE`].
pub fn checked_body_size(header: &[u8; HEADER_SIZE]) -> Result<usize, ParseError> {
    match body_size(header) {
        n if n <= MAX_BODY_SIZE => Ok(n as usize),
        n => Err(ParseError::Malformed(format!("a header claims a body of {n} bytes, more than the {MAX_BODY_SIZE} a client reads"))),
    }
}

/// The largest coordinate (mm) a received matrix may hold: 1 km, far beyond any tracked volume.
pub const MAX_COORDINATE_MM: f64 = 1e6;

/// A received matrix's entries are finite and within [`MAX_COORDINATE_MM`].
fn check_matrix(kind: &str, m: &[[f64; 4]; 4]) -> Result<(), ParseError> {
    match m.iter().flatten().find(|v| !v.is_finite() || v.abs() > MAX_COORDINATE_MM) {
        Some(v) => Err(ParseError::Malformed(format!("{kind} matrix holds {v}: expected finite values within {MAX_COORDINATE_MM} mm"))),
        None => Ok(()),
    }
}

/// Reads a message's header and metadata, checking the body's CRC-64.
pub fn parse(header: &[u8; HEADER_SIZE], body: &[u8]) -> Result<Received, ParseError> {
    let bad = |w: &str| ParseError::Malformed(w.to_string());
    let text = |b: &[u8]| String::from_utf8_lossy(&b[..b.iter().position(|&c| c == 0).unwrap_or(b.len())]).into_owned();
    if body.len() as u64 != body_size(header) {
        return Err(bad("body shorter than its header says"));
    }
    if u64::from_be_bytes(header[50..58].try_into().unwrap_or([0; 8])) != crc64(body) {
        return Err(bad("body CRC-64 does not match"));
    }
    let raw = u64::from_be_bytes(header[34..42].try_into().unwrap_or([0; 8]));
    let stamp = ((raw >> 32) * 1_000_000_000 + (((raw & 0xffff_ffff) * 1_000_000_000 + (1 << 31)) >> 32)) as Nanos;
    let mut metadata = Vec::new();
    if u16::from_be_bytes([header[0], header[1]]) >= 2 {
        let be16 =
            |at: usize| body.get(at..at + 2).map(|b| u16::from_be_bytes([b[0], b[1]]) as usize).ok_or_else(|| bad("metadata cut short"));
        let be32 = |at: usize| {
            body.get(at..at + 4).map(|b| u32::from_be_bytes([b[0], b[1], b[2], b[3]]) as usize).ok_or_else(|| bad("metadata cut short"))
        };
        let (ext, meta_header, meta_size) = (be16(0)?, be16(2)?, be32(4)?);
        let index_at =
            body.len().checked_sub(meta_header + meta_size).filter(|&a| a >= ext).ok_or_else(|| bad("metadata larger than the body"))?;
        let count = be16(index_at)?;
        let mut value_at = index_at + meta_header;
        for k in 0..count {
            let entry = index_at + 2 + 8 * k;
            let (key_len, value_len) = (be16(entry)?, be32(entry + 4)?);
            let key = body.get(value_at..value_at + key_len).ok_or_else(|| bad("metadata key cut short"))?;
            let value = body.get(value_at + key_len..value_at + key_len + value_len).ok_or_else(|| bad("metadata value cut short"))?;
            metadata.push((String::from_utf8_lossy(key).into_owned(), String::from_utf8_lossy(value).into_owned()));
            value_at += key_len + value_len;
        }
    }
    Ok(Received { kind: text(&header[2..14]), device: text(&header[14..34]), stamp, body_size: body.len() as u64, metadata })
}

/// An IMAGE message's 8-bit frame and where it lies, as a client reads it.
#[derive(Clone, Debug, PartialEq)]
pub struct ReceivedImage {
    pub width: usize,
    pub height: usize,
    pub pixels: Vec<u8>,
    /// From pixel (column, row, 0, 1) to the reference frame, mm: the protocol's scaled axes and
    /// its image centre, moved to the centre of pixel (0, 0).
    pub t_reference_pixel: [[f64; 4]; 4],
}

/// Reads an IMAGE body (header version 2: after the extended header, before the metadata): one
/// 8-bit component, one slice.
pub fn parse_image(header: &[u8; HEADER_SIZE], body: &[u8]) -> Result<ReceivedImage, ParseError> {
    let bad = |w: String| ParseError::Malformed(w);
    let be16 = |b: &[u8], at: usize| {
        b.get(at..at + 2).map(|x| u16::from_be_bytes([x[0], x[1]]) as usize).ok_or_else(|| bad("IMAGE cut short".into()))
    };
    let (start, end) = content_range(header, body)?;
    let c = &body[start..end];
    if c.len() < 72 {
        return Err(bad(format!("IMAGE content of {} bytes, the image header alone is 72", c.len())));
    }
    let (components, scalar) = (c[2], c[3]);
    if components != 1 || scalar != 3 {
        return Err(bad(format!("IMAGE with {components} components of scalar type {scalar}: only 8-bit grey (1, uint8) is read")));
    }
    let (w, h, d) = (be16(c, 6)?, be16(c, 8)?, be16(c, 10)?);
    if d != 1 {
        return Err(bad(format!("IMAGE of {d} slices: only single frames are read")));
    }
    let f = |k: usize| f32::from_be_bytes([c[12 + 4 * k], c[13 + 4 * k], c[14 + 4 * k], c[15 + 4 * k]]) as f64;
    let pixels = c.get(72..72 + w * h).ok_or_else(|| bad(format!("IMAGE {w}x{h} with {} pixel bytes", c.len() - 72)))?.to_vec();
    let (cx, cy) = ((w as f64 - 1.0) / 2.0, (h as f64 - 1.0) / 2.0);
    let mut m = [[0.0; 4]; 4];
    for row in 0..3 {
        let (ax, ay, az, centre) = (f(row), f(3 + row), f(6 + row), f(9 + row));
        m[row] = [ax, ay, az, centre - cx * ax - cy * ay];
    }
    m[3] = [0.0, 0.0, 0.0, 1.0];
    // The coordinate byte (c[5]) is not read: 3D Slicer's OpenIGTLinkIO takes every IMAGE as RAS
    // whatever it declares (pyigtl sends LPS by default, older senders 0), and the live volume
    // must lie where Slicer shows the stream.
    check_matrix("IMAGE", &m)?;
    for (axis, name) in [(0, "column"), (1, "row")] {
        if (0..3).all(|r| m[r][axis] == 0.0) {
            return Err(bad(format!("IMAGE {name} axis of zero length: the pixels would all fall on one point")));
        }
    }
    Ok(ReceivedImage { width: w, height: h, pixels, t_reference_pixel: m })
}

/// Reads a TRANSFORM body (after the extended header, before the metadata): the 4x4 matrix.
pub fn parse_transform(header: &[u8; HEADER_SIZE], body: &[u8]) -> Result<[[f64; 4]; 4], ParseError> {
    let (start, end) = content_range(header, body)?;
    let c = &body[start..end];
    if c.len() < 48 {
        return Err(ParseError::Malformed(format!("TRANSFORM content of {} bytes, expected 48", c.len())));
    }
    let f = |k: usize| f32::from_be_bytes([c[4 * k], c[4 * k + 1], c[4 * k + 2], c[4 * k + 3]]) as f64;
    let mut m = [[0.0; 4]; 4];
    for row in 0..3 {
        m[row] = [f(row), f(3 + row), f(6 + row), f(9 + row)];
    }
    m[3] = [0.0, 0.0, 0.0, 1.0];
    check_matrix("TRANSFORM", &m)?;
    Ok(m)
}

/// Where a version 2 body's content lies: after the extended header, before the metadata.
fn content_range(header: &[u8; HEADER_SIZE], body: &[u8]) -> Result<(usize, usize), ParseError> {
    let bad = |w: &str| ParseError::Malformed(w.to_string());
    if u16::from_be_bytes([header[0], header[1]]) < 2 {
        return Ok((0, body.len()));
    }
    if body.len() < 12 {
        return Err(bad("body shorter than its extended header"));
    }
    let ext = u16::from_be_bytes([body[0], body[1]]) as usize;
    let meta = u16::from_be_bytes([body[2], body[3]]) as usize + u32::from_be_bytes([body[4], body[5], body[6], body[7]]) as usize;
    let end = body.len().checked_sub(meta).filter(|&e| e >= ext).ok_or_else(|| bad("metadata larger than the body"))?;
    Ok((ext, end))
}

fn push_f32(out: &mut Vec<u8>, v: f64) {
    out.extend_from_slice(&(v as f32).to_be_bytes());
}

/// TRANSFORM: `T_reference_device` as the rotation's columns, then the translation (mm).
pub fn transform(device: &str, stamp: Nanos, message_id: u32, t: &Isometry3<f64>) -> Vec<u8> {
    let r = t.rotation.to_rotation_matrix();
    let mut c = Vec::with_capacity(48);
    for col in 0..3 {
        for row in 0..3 {
            push_f32(&mut c, r[(row, col)]);
        }
    }
    for v in t.translation.vector.iter() {
        push_f32(&mut c, *v);
    }
    message("TRANSFORM", device, stamp, message_id, &[&c], &[])
}

/// One grey B-mode frame for an IMAGE message.
pub struct ImageFrame<'a> {
    pub width: u16,
    pub height: u16,
    /// Row-major, `width * height` bytes.
    pub pixels: &'a [u8],
    /// Column and row spacing, mm.
    pub spacing_mm: [f64; 2],
}

/// IMAGE: an 8-bit frame placed by `T_reference_image` (image frame: origin at the centre of
/// pixel (0, 0), x along columns, y along rows, mm). The protocol places an image by its centre
/// and the scaled directions of its columns, rows and (one 1 mm) slice.
pub fn image(device: &str, stamp: Nanos, message_id: u32, frame: &ImageFrame, t_reference_image: &Isometry3<f64>) -> Vec<u8> {
    image_with_metadata(device, stamp, message_id, frame, t_reference_image, &[])
}

/// IMAGE with metadata entries (the live edge adds when the frame entered shared memory).
pub fn image_with_metadata(
    device: &str,
    stamp: Nanos,
    message_id: u32,
    frame: &ImageFrame,
    t_reference_image: &Isometry3<f64>,
    metadata: &[(&str, &str)],
) -> Vec<u8> {
    let r = t_reference_image.rotation.to_rotation_matrix();
    let (sx, sy) = (frame.spacing_mm[0], frame.spacing_mm[1]);
    let centre =
        t_reference_image * nalgebra::Point3::new((frame.width as f64 - 1.0) / 2.0 * sx, (frame.height as f64 - 1.0) / 2.0 * sy, 0.0);
    let mut c = Vec::with_capacity(72);
    c.extend_from_slice(&1u16.to_be_bytes()); // image header version
    c.push(1); // components
    c.push(3); // uint8
    c.push(1); // big endian (irrelevant for bytes)
    c.push(1); // RAS: the board frame as it is
    for n in [frame.width, frame.height, 1] {
        c.extend_from_slice(&n.to_be_bytes());
    }
    for (axis, scale) in [(0, sx), (1, sy), (2, 1.0)] {
        for row in 0..3 {
            push_f32(&mut c, r[(row, axis)] * scale);
        }
    }
    for v in centre.coords.iter() {
        push_f32(&mut c, *v);
    }
    for n in [0u16, 0, 0, frame.width, frame.height, 1] {
        c.extend_from_slice(&n.to_be_bytes());
    }
    message("IMAGE", device, stamp, message_id, &[&c, frame.pixels], metadata)
}

/// STRING: a text, as 3D Slicer keeps in a text node (US-ASCII; longer than 65535 bytes is cut).
pub fn string(device: &str, stamp: Nanos, message_id: u32, text: &str) -> Vec<u8> {
    let b = &text.as_bytes()[..text.len().min(u16::MAX as usize)];
    let mut c = Vec::with_capacity(4 + b.len());
    c.extend_from_slice(&METADATA_US_ASCII.to_be_bytes());
    c.extend_from_slice(&(b.len() as u16).to_be_bytes());
    c.extend_from_slice(b);
    message("STRING", device, stamp, message_id, &[&c], &[])
}

/// Reads a STRING body: its text (bytes that are not UTF-8 replaced).
pub fn parse_string(header: &[u8; HEADER_SIZE], body: &[u8]) -> Result<String, ParseError> {
    let (start, end) = content_range(header, body)?;
    let c = &body[start..end];
    let n = c.get(2..4).map(|b| u16::from_be_bytes([b[0], b[1]]) as usize);
    match n.and_then(|n| c.get(4..4 + n)) {
        Some(text) => Ok(String::from_utf8_lossy(text).into_owned()),
        None => Err(ParseError::Malformed(format!("STRING content of {} bytes, shorter than its length field says", c.len()))),
    }
}

/// STATUS: `code` 1 is OK (the protocol's codes), with a short error name and a message.
pub fn status(device: &str, stamp: Nanos, message_id: u32, code: u16, error_name: &str, text: &str) -> Vec<u8> {
    status_with_subcode(device, stamp, message_id, code, 0, error_name, text)
}

/// STATUS with a device-specific `subcode` (a count, for the node restarts).
pub fn status_with_subcode(device: &str, stamp: Nanos, message_id: u32, code: u16, subcode: i64, error_name: &str, text: &str) -> Vec<u8> {
    let mut c = Vec::with_capacity(30 + text.len() + 1);
    c.extend_from_slice(&code.to_be_bytes());
    c.extend_from_slice(&subcode.to_be_bytes());
    let mut name = [0u8; 20];
    let b = error_name.as_bytes();
    name[..b.len().min(20)].copy_from_slice(&b[..b.len().min(20)]);
    c.extend_from_slice(&name);
    c.extend_from_slice(text.as_bytes());
    c.push(0);
    message("STATUS", device, stamp, message_id, &[&c], &[])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_string_reads_back_and_one_cut_short_is_refused() {
        let m = string("TrackingState", 1_500_000_000, 7, "{\"valid\":true}");
        let header: [u8; HEADER_SIZE] = m[..HEADER_SIZE].try_into().unwrap();
        let r = parse(&header, &m[HEADER_SIZE..]).unwrap();
        assert_eq!((r.kind.as_str(), r.device.as_str(), r.stamp), ("STRING", "TrackingState", 1_500_000_000));
        assert_eq!(parse_string(&header, &m[HEADER_SIZE..]).unwrap(), "{\"valid\":true}");
        // The length field claims more than the content holds.
        let mut cut = m[HEADER_SIZE..].to_vec();
        cut[12 + 3] = 200;
        assert!(parse_string(&header, &cut).unwrap_err().to_string().contains("STRING content of"));
    }

    #[test]
    fn crc64_ecma_check_value() {
        // The CRC-64/ECMA-182 catalogue check value of "123456789".
        assert_eq!(crc64(b"123456789"), 0x6C40_DF5F_0B49_7347);
    }

    #[test]
    fn header_fields_and_sizes() {
        let t = Isometry3::identity();
        let m = transform("ProbeToReference", 3_500_000_000, 7, &t);
        assert_eq!(m.len(), HEADER_SIZE + 12 + 48 + 2);
        assert_eq!(&m[0..2], &2u16.to_be_bytes());
        assert_eq!(&m[2..11], b"TRANSFORM");
        assert_eq!(&m[14..30], b"ProbeToReference");
        assert_eq!(u64::from_be_bytes(m[34..42].try_into().unwrap()), (3 << 32) | (1u64 << 31));
        assert_eq!(u64::from_be_bytes(m[42..50].try_into().unwrap()), (m.len() - HEADER_SIZE) as u64);
        assert_eq!(u64::from_be_bytes(m[50..58].try_into().unwrap()), crc64(&m[HEADER_SIZE..]));
    }

    #[test]
    fn metadata_read_back() {
        let frame = ImageFrame { width: 2, height: 2, pixels: &[1, 2, 3, 4], spacing_mm: [0.1, 0.1] };
        let m = image_with_metadata("Image", 1_250_000_000, 1, &frame, &Isometry3::identity(), &[("a", "1"), ("written_ns", "42")]);
        let header: [u8; HEADER_SIZE] = m[..HEADER_SIZE].try_into().unwrap();
        let r = parse(&header, &m[HEADER_SIZE..]).unwrap();
        assert_eq!((r.kind.as_str(), r.device.as_str(), r.stamp), ("IMAGE", "Image", 1_250_000_000));
        assert_eq!(r.metadata, vec![("a".into(), "1".into()), ("written_ns".into(), "42".into())]);
        let mut damaged = m[HEADER_SIZE..].to_vec();
        damaged[20] ^= 1;
        assert!(parse(&header, &damaged).is_err());
        let back = parse_image(&header, &m[HEADER_SIZE..]).unwrap();
        assert_eq!((back.width, back.height, back.pixels.as_slice()), (2, 2, &[1u8, 2, 3, 4][..]));
        // Identity pose, 0.1 mm pixels: pixel (1, 0) lies at x = 0.1 mm.
        let m4 = back.t_reference_pixel;
        assert!((m4[0][0] - 0.1).abs() < 1e-7 && m4[0][3].abs() < 1e-7 && (m4[1][1] - 0.1).abs() < 1e-7, "{m4:?}");
        // An IMAGE cut short, or not an image at all, is an error, not garbage pixels.
        let body = &m[HEADER_SIZE..];
        assert!(parse_image(&header, &body[..40]).is_err());
        let t = transform("ImageToReference", 0, 3, &Isometry3::identity());
        let th: [u8; HEADER_SIZE] = t[..HEADER_SIZE].try_into().unwrap();
        assert!(parse_image(&th, &t[HEADER_SIZE..]).is_err());
        let pose =
            Isometry3::from_parts(nalgebra::Translation3::new(1.0, -2.0, 3.5), nalgebra::UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3));
        let t = transform("ImageToReference", 0, 4, &pose);
        let th: [u8; HEADER_SIZE] = t[..HEADER_SIZE].try_into().unwrap();
        let m = parse_transform(&th, &t[HEADER_SIZE..]).unwrap();
        let h = pose.to_homogeneous();
        assert!((0..3).all(|r| (0..4).all(|c| (m[r][c] - h[(r, c)]).abs() < 1e-6)), "{m:?}");
        assert!(parse_transform(&th, &t[HEADER_SIZE..HEADER_SIZE + 20]).is_err());
        // We declare RAS; an IMAGE declared otherwise is placed as 3D Slicer places it, by its
        // matrix alone.
        let placed = Isometry3::translation(5.0, 6.0, 7.0);
        let m = image("Image", 0, 5, &frame, &placed);
        let header: [u8; HEADER_SIZE] = m[..HEADER_SIZE].try_into().unwrap();
        let ras = parse_image(&header, &m[HEADER_SIZE..]).unwrap().t_reference_pixel;
        let mut body = m[HEADER_SIZE..].to_vec();
        assert_eq!(body[12 + 5], 1, "we send RAS");
        body[12 + 5] = 2;
        assert_eq!(parse_image(&header, &body).unwrap().t_reference_pixel, ras);
        let plain = status("Tracking", 0, 2, 1, "OK", "fine");
        let header: [u8; HEADER_SIZE] = plain[..HEADER_SIZE].try_into().unwrap();
        assert!(parse(&header, &plain[HEADER_SIZE..]).unwrap().metadata.is_empty());
    }
}
