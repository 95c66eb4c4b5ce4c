//! OpenIGTLink messages, the way PLUS streams tracked ultrasound to 3D Slicer: TRANSFORM
//! (`ProbeToReference`, `ImageToReference`), IMAGE (each B-mode frame with its `ImageToReference`
//! matrix), STATUS. Pure encoders: bytes out, no sockets.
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

/// A whole message: header and body around `content`.
fn message(kind: &str, device: &str, stamp: Nanos, message_id: u32, content: &[u8]) -> Vec<u8> {
    let mut body = Vec::with_capacity(content.len() + 14);
    body.extend_from_slice(&EXTENDED_HEADER_SIZE.to_be_bytes());
    body.extend_from_slice(&2u16.to_be_bytes()); // metadata header: just its entry count
    body.extend_from_slice(&0u32.to_be_bytes()); // metadata values
    body.extend_from_slice(&message_id.to_be_bytes());
    body.extend_from_slice(content);
    body.extend_from_slice(&0u16.to_be_bytes()); // no metadata entries
    let mut out = Vec::with_capacity(HEADER_SIZE + body.len());
    out.extend_from_slice(&2u16.to_be_bytes());
    let mut field = |s: &str, n: usize| {
        let mut f = vec![0u8; n];
        let b = s.as_bytes();
        f[..b.len().min(n)].copy_from_slice(&b[..b.len().min(n)]);
        out.extend_from_slice(&f);
    };
    field(kind, 12);
    field(device, 20);
    out.extend_from_slice(&timestamp(stamp).to_be_bytes());
    out.extend_from_slice(&(body.len() as u64).to_be_bytes());
    out.extend_from_slice(&crc64(&body).to_be_bytes());
    out.extend_from_slice(&body);
    out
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
    message("TRANSFORM", device, stamp, message_id, &c)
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
    let r = t_reference_image.rotation.to_rotation_matrix();
    let (sx, sy) = (frame.spacing_mm[0], frame.spacing_mm[1]);
    let centre =
        t_reference_image * nalgebra::Point3::new((frame.width as f64 - 1.0) / 2.0 * sx, (frame.height as f64 - 1.0) / 2.0 * sy, 0.0);
    let mut c = Vec::with_capacity(72 + frame.pixels.len());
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
    c.extend_from_slice(frame.pixels);
    message("IMAGE", device, stamp, message_id, &c)
}

/// STATUS: `code` 1 is OK (the protocol's codes), with a short error name and a message.
pub fn status(device: &str, stamp: Nanos, message_id: u32, code: u16, error_name: &str, text: &str) -> Vec<u8> {
    let mut c = Vec::with_capacity(30 + text.len() + 1);
    c.extend_from_slice(&code.to_be_bytes());
    c.extend_from_slice(&0i64.to_be_bytes()); // subcode
    let mut name = [0u8; 20];
    let b = error_name.as_bytes();
    name[..b.len().min(20)].copy_from_slice(&b[..b.len().min(20)]);
    c.extend_from_slice(&name);
    c.extend_from_slice(text.as_bytes());
    c.push(0);
    message("STATUS", device, stamp, message_id, &c)
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
