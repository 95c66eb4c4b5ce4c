//! The serial pose link's wire format, `no_std` with fixed-size buffers, so that firmware on the
//! probe holder (or any microcontroller that consumes the pose) can share this very code.
//!
//! Each message is `type | body | CRC-32` (IEEE 802.3, little-endian, over type and body),
//! COBS-encoded so that it contains no zero byte, with a zero before and after it. The leading
//! zero means line noise between two messages ends as a frame of its own, which fails its CRC,
//! instead of corrupting the message after it; a cable cut mid-message costs that message only.
//! The decoder takes bytes one at a time, resynchronises on the next zero and counts every kind of
//! damage, so a consumer can tell a quiet link from a broken one.
//!
//! Messages: the fused US image pose (`T_board_image`, millimetres, with its capture time, US frame
//! sequence and validity) from the edge; a node of the edge's graph restarted, with its count,
//! from the edge (the holder may show that the edge is struggling); the holder's events (the
//! record button) to the edge. All fields little-endian.

use heapless::Vec;
use nalgebra::Isometry3;

use crate::Nanos;

const TYPE_IMAGE_POSE: u8 = 0x01;
const TYPE_HOLDER_EVENT: u8 = 0x02;
const TYPE_NODE_RESTARTED: u8 = 0x03;
const IMAGE_POSE_LEN: usize = 1 + 4 + 8 + 1 + 12 + 16;
const HOLDER_EVENT_LEN: usize = 1 + 4 + 1;
/// Bytes of a node's name on the wire (zero-padded ASCII).
pub const NODE_NAME_LEN: usize = 20;
const NODE_RESTARTED_LEN: usize = 1 + 4 + NODE_NAME_LEN;
const CRC_LEN: usize = 4;
/// The longest message before framing: an image pose and its CRC.
pub const MAX_MESSAGE: usize = IMAGE_POSE_LEN + CRC_LEN;
/// The longest frame on the wire: COBS adds one byte per 254, plus the two delimiters.
pub const MAX_FRAME: usize = MAX_MESSAGE + MAX_MESSAGE / 254 + 1 + 2;

/// The US image pose the edge streams for every ultrasound frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImagePose {
    /// The US frame's sequence number (the grabber's counter).
    pub sequence: u32,
    /// Capture time, edge CLOCK_MONOTONIC ns.
    pub capture_ns: Nanos,
    /// False when the camera branch could not give this frame a pose it trusts; the pose fields
    /// then repeat the last trusted one (or identity) and must not be used.
    pub valid: bool,
    /// `T_board_image`: translation in mm, rotation as a unit quaternion `[x, y, z, w]`.
    pub translation_mm: [f32; 3],
    pub rotation_xyzw: [f32; 4],
}

impl ImagePose {
    pub fn new(sequence: u32, capture_ns: Nanos, t_board_image: Option<&Isometry3<f64>>) -> Self {
        let (translation_mm, rotation_xyzw) = match t_board_image {
            Some(t) => {
                let q = t.rotation.quaternion();
                let p = t.translation.vector;
                ([p.x as f32, p.y as f32, p.z as f32], [q.i as f32, q.j as f32, q.k as f32, q.w as f32])
            }
            None => ([0.0; 3], [0.0, 0.0, 0.0, 1.0]),
        };
        ImagePose { sequence, capture_ns, valid: t_board_image.is_some(), translation_mm, rotation_xyzw }
    }

    /// `T_board_image`, if the pose is valid.
    pub fn t_board_image(&self) -> Option<Isometry3<f64>> {
        if !self.valid {
            return None;
        }
        // A rotation that is no rotation cannot be trusted: the pose is invalid.
        crate::se3::pose_from_xyzw(self.translation_mm.map(f64::from), self.rotation_xyzw.map(f64::from)).ok()
    }
}

/// What the probe holder reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EventKind {
    /// The record button: start recording if stopped, stop if recording.
    RecordButton,
}

impl EventKind {
    fn code(self) -> u8 {
        match self {
            EventKind::RecordButton => 1,
        }
    }
    fn from_code(c: u8) -> Option<Self> {
        match c {
            1 => Some(EventKind::RecordButton),
            _ => None,
        }
    }
}

/// An event from the probe holder, numbered by the holder.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct HolderEvent {
    pub sequence: u32,
    pub kind: EventKind,
}

/// A node of the edge's graph died and was started again.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NodeRestarted {
    /// How often this node has been restarted since the graph started.
    pub restarts: u32,
    /// The node's name (`tracker-left`, `recorder`, ...), UTF-8 (the graph's names are ASCII),
    /// zero-padded; longer names are cut at a character boundary.
    pub node: [u8; NODE_NAME_LEN],
}

impl NodeRestarted {
    pub fn new(node: &str, restarts: u32) -> Self {
        let mut name = [0u8; NODE_NAME_LEN];
        let mut n = node.len().min(NODE_NAME_LEN);
        while !node.is_char_boundary(n) {
            n -= 1;
        }
        name[..n].copy_from_slice(&node.as_bytes()[..n]);
        NodeRestarted { restarts, node: name }
    }

    /// The name, up to its padding; `None` if the bytes are not UTF-8.
    pub fn node_name(&self) -> Option<&str> {
        let end = self.node.iter().position(|&b| b == 0).unwrap_or(NODE_NAME_LEN);
        core::str::from_utf8(&self.node[..end]).ok()
    }
}

/// One message on the link.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Message {
    ImagePose(ImagePose),
    HolderEvent(HolderEvent),
    NodeRestarted(NodeRestarted),
}

/// CRC-32 (IEEE 802.3: reflected polynomial 0xEDB88320, initial and final value all ones).
pub fn crc32(bytes: &[u8]) -> u32 {
    const TABLE: [u32; 256] = {
        let mut t = [0u32; 256];
        let mut i = 0;
        while i < 256 {
            let mut c = i as u32;
            let mut k = 0;
            while k < 8 {
                c = if c & 1 != 0 { 0xEDB8_8320 ^ (c >> 1) } else { c >> 1 };
                k += 1;
            }
            t[i] = c;
            i += 1;
        }
        t
    };
    let mut c = 0xFFFF_FFFFu32;
    for &b in bytes {
        c = TABLE[((c ^ b as u32) & 0xFF) as usize] ^ (c >> 8);
    }
    c ^ 0xFFFF_FFFF
}

/// Appends the COBS encoding of `data` (no zero bytes in it) to `out`.
fn cobs_encode<const N: usize>(data: &[u8], out: &mut Vec<u8, N>) -> Result<(), ()> {
    let mut code_at = out.len();
    out.push(0).map_err(|_| ())?;
    let mut code = 1u8;
    for &b in data {
        if b == 0 {
            out[code_at] = code;
            code_at = out.len();
            out.push(0).map_err(|_| ())?;
            code = 1;
        } else {
            out.push(b).map_err(|_| ())?;
            code += 1;
            if code == 0xFF {
                out[code_at] = code;
                code_at = out.len();
                out.push(0).map_err(|_| ())?;
                code = 1;
            }
        }
    }
    out[code_at] = code;
    Ok(())
}

/// Decodes COBS in place; the decoded length, or `None` if the bytes are not valid COBS.
fn cobs_decode(buf: &mut [u8]) -> Option<usize> {
    let (mut read, mut write) = (0, 0);
    while read < buf.len() {
        let code = buf[read] as usize;
        if code == 0 || read + code > buf.len() {
            return None;
        }
        read += 1;
        for _ in 1..code {
            buf[write] = buf[read];
            write += 1;
            read += 1;
        }
        if code != 0xFF && read < buf.len() {
            buf[write] = 0;
            write += 1;
        }
    }
    Some(write)
}

/// The frame for `message`, delimiters included, ready to write to the port.
pub fn encode(message: &Message) -> Vec<u8, MAX_FRAME> {
    let mut raw: Vec<u8, MAX_MESSAGE> = Vec::new();
    // Capacities are sized for the longest message: these pushes cannot fail.
    let mut put = |bytes: &[u8]| raw.extend_from_slice(bytes).expect("message fits MAX_MESSAGE");
    match message {
        Message::ImagePose(p) => {
            put(&[TYPE_IMAGE_POSE]);
            put(&p.sequence.to_le_bytes());
            put(&p.capture_ns.to_le_bytes());
            put(&[u8::from(p.valid)]);
            for v in p.translation_mm.iter().chain(&p.rotation_xyzw) {
                put(&v.to_le_bytes());
            }
        }
        Message::HolderEvent(e) => {
            put(&[TYPE_HOLDER_EVENT]);
            put(&e.sequence.to_le_bytes());
            put(&[e.kind.code()]);
        }
        Message::NodeRestarted(r) => {
            put(&[TYPE_NODE_RESTARTED]);
            put(&r.restarts.to_le_bytes());
            put(&r.node);
        }
    }
    let crc = crc32(&raw);
    raw.extend_from_slice(&crc.to_le_bytes()).expect("message fits MAX_MESSAGE");
    let mut frame: Vec<u8, MAX_FRAME> = Vec::new();
    frame.push(0).expect("frame fits MAX_FRAME");
    cobs_encode(&raw, &mut frame).expect("frame fits MAX_FRAME");
    frame.push(0).expect("frame fits MAX_FRAME");
    frame
}

/// What a frame that was not delivered went wrong with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameError {
    /// Not valid COBS (a byte lost or added inside the frame).
    Framing,
    /// The CRC does not match: noise, or the tail of a frame cut short.
    Crc,
    /// Longer than any message: a lost delimiter joined frames.
    Overrun,
    /// A type or length no message has.
    Unknown,
}

/// What a decoder has seen since it started.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LinkStats {
    pub messages: u32,
    pub framing_errors: u32,
    pub crc_errors: u32,
    pub overruns: u32,
    pub unknown: u32,
    /// Bytes thrown away with the damaged frames.
    pub bytes_discarded: u32,
}

impl LinkStats {
    /// Frames lost to damage of any kind.
    pub fn damaged(&self) -> u32 {
        self.framing_errors + self.crc_errors + self.overruns + self.unknown
    }
}

/// Turns the byte stream back into messages.
#[derive(Debug, Default)]
pub struct FrameDecoder {
    buf: Vec<u8, MAX_FRAME>,
    overflowed: bool,
    pub stats: LinkStats,
}

impl FrameDecoder {
    pub fn new() -> Self {
        Self::default()
    }

    /// Takes the next byte; a message when it completes one, the damage when it ends a bad frame.
    pub fn push(&mut self, byte: u8) -> Option<Result<Message, FrameError>> {
        if byte != 0 {
            if self.buf.push(byte).is_err() {
                self.overflowed = true;
                self.stats.bytes_discarded += 1;
            }
            return None;
        }
        if self.buf.is_empty() && !self.overflowed {
            return None; // between frames
        }
        let result = if self.overflowed { Err(FrameError::Overrun) } else { self.parse() };
        match result {
            Ok(_) => self.stats.messages += 1,
            Err(e) => {
                self.stats.bytes_discarded += self.buf.len() as u32;
                match e {
                    FrameError::Framing => self.stats.framing_errors += 1,
                    FrameError::Crc => self.stats.crc_errors += 1,
                    FrameError::Overrun => self.stats.overruns += 1,
                    FrameError::Unknown => self.stats.unknown += 1,
                }
            }
        }
        self.buf.clear();
        self.overflowed = false;
        Some(result)
    }

    fn parse(&mut self) -> Result<Message, FrameError> {
        let n = cobs_decode(&mut self.buf).ok_or(FrameError::Framing)?;
        let raw = &self.buf[..n];
        if n < 1 + CRC_LEN {
            return Err(FrameError::Crc);
        }
        let (body, crc) = raw.split_at(n - CRC_LEN);
        if crc32(body) != u32::from_le_bytes([crc[0], crc[1], crc[2], crc[3]]) {
            return Err(FrameError::Crc);
        }
        let u32_at = |i: usize| u32::from_le_bytes([body[i], body[i + 1], body[i + 2], body[i + 3]]);
        let f32_at = |i: usize| f32::from_bits(u32_at(i));
        match (body[0], body.len()) {
            (TYPE_IMAGE_POSE, IMAGE_POSE_LEN) => {
                let mut ns = [0u8; 8];
                ns.copy_from_slice(&body[5..13]);
                Ok(Message::ImagePose(ImagePose {
                    sequence: u32_at(1),
                    capture_ns: i64::from_le_bytes(ns),
                    valid: body[13] == 1,
                    translation_mm: [f32_at(14), f32_at(18), f32_at(22)],
                    rotation_xyzw: [f32_at(26), f32_at(30), f32_at(34), f32_at(38)],
                }))
            }
            (TYPE_HOLDER_EVENT, HOLDER_EVENT_LEN) => {
                let kind = EventKind::from_code(body[5]).ok_or(FrameError::Unknown)?;
                Ok(Message::HolderEvent(HolderEvent { sequence: u32_at(1), kind }))
            }
            (TYPE_NODE_RESTARTED, NODE_RESTARTED_LEN) => {
                let mut node = [0u8; NODE_NAME_LEN];
                node.copy_from_slice(&body[5..]);
                Ok(Message::NodeRestarted(NodeRestarted { restarts: u32_at(1), node }))
            }
            _ => Err(FrameError::Unknown),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    fn decode_all(bytes: &[u8]) -> (FrameDecoder, [Option<Message>; 8], usize) {
        let mut d = FrameDecoder::new();
        let mut out = [None; 8];
        let mut n = 0;
        for &b in bytes {
            if let Some(Ok(m)) = d.push(b) {
                out[n] = Some(m);
                n += 1;
            }
        }
        (d, out, n)
    }

    fn pose(seq: u32) -> Message {
        let t = Isometry3::from_parts(
            Translation3::new(370.25, -12.5, 61.0),
            UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3 + seq as f64 * 0.01),
        );
        Message::ImagePose(ImagePose::new(seq, 1_000_000_000 + seq as i64 * 33_333_333, Some(&t)))
    }

    #[test]
    fn crc32_check_value() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
    }

    #[test]
    fn cobs_round_trips_zeros_and_long_runs() {
        let mut data = [7u8; 300];
        data[0] = 0;
        data[10] = 0;
        data[299] = 0;
        let mut enc: Vec<u8, 400> = Vec::new();
        cobs_encode(&data, &mut enc).unwrap();
        assert!(!enc.contains(&0));
        let n = cobs_decode(&mut enc).unwrap();
        assert_eq!(&enc[..n], &data[..]);
        assert_eq!(cobs_decode(&mut [5, 1, 2]), None, "a code past the end");
    }

    #[test]
    fn messages_round_trip_and_poses_survive_f32() {
        let frames = [encode(&pose(7)), encode(&Message::HolderEvent(HolderEvent { sequence: 3, kind: EventKind::RecordButton }))];
        let mut bytes: Vec<u8, 128> = Vec::new();
        for f in &frames {
            assert!(f.len() <= MAX_FRAME);
            bytes.extend_from_slice(f).unwrap();
        }
        let (d, out, n) = decode_all(&bytes);
        assert_eq!(n, 2);
        assert_eq!(out[0], Some(pose(7)));
        assert_eq!(out[1], Some(Message::HolderEvent(HolderEvent { sequence: 3, kind: EventKind::RecordButton })));
        assert_eq!(d.stats.damaged(), 0);
        let Some(Message::ImagePose(p)) = out[0] else { unreachable!() };
        let t = p.t_board_image().unwrap();
        assert!((t.translation.vector.x - 370.25).abs() < 1e-4);
        assert!(ImagePose::new(1, 2, None).t_board_image().is_none());
    }

    #[test]
    fn a_node_restart_round_trips_with_its_name_and_count() {
        let restarted = Message::NodeRestarted(NodeRestarted::new("capture-cam_right", 3));
        let (d, out, n) = decode_all(&encode(&restarted));
        assert_eq!((n, d.stats.damaged()), (1, 0));
        let Some(Message::NodeRestarted(r)) = out[0] else { panic!("{:?}", out[0]) };
        assert_eq!((r.node_name(), r.restarts), (Some("capture-cam_right"), 3));
        // A name longer than the field is cut, not refused.
        assert_eq!(NodeRestarted::new("a-node-with-a-very-long-name", 1).node_name(), Some("a-node-with-a-very-l"));
        // 19 bytes of ASCII and a two-byte character: the character is not cut in half.
        assert_eq!(NodeRestarted::new("tracker-left-camera\u{e9}", 1).node_name(), Some("tracker-left-camera"));
    }

    /// `raw` (type and body) framed as `encode` frames a message: CRC, COBS, delimiters.
    fn frame_raw(raw: &[u8]) -> Vec<u8, MAX_FRAME> {
        let mut with_crc: Vec<u8, MAX_MESSAGE> = Vec::new();
        with_crc.extend_from_slice(raw).unwrap();
        with_crc.extend_from_slice(&crc32(raw).to_le_bytes()).unwrap();
        let mut frame: Vec<u8, MAX_FRAME> = Vec::new();
        frame.push(0).unwrap();
        cobs_encode(&with_crc, &mut frame).unwrap();
        frame.push(0).unwrap();
        frame
    }

    #[test]
    fn a_node_restart_of_the_wrong_size_or_an_unknown_type_is_damage_and_the_next_frame_arrives() {
        let good = encode(&Message::NodeRestarted(NodeRestarted::new("recorder", 2)));
        let mut body = [0u8; NODE_RESTARTED_LEN + 1];
        body[0] = TYPE_NODE_RESTARTED;
        let mut bytes: Vec<u8, 256> = Vec::new();
        // One byte short, one byte long, and a type nobody defined; each with a valid CRC.
        for raw in [&body[..NODE_RESTARTED_LEN - 1], &body[..], &[0x7Fu8, 1, 2, 3][..]] {
            bytes.extend_from_slice(&frame_raw(raw)).unwrap();
        }
        bytes.extend_from_slice(&good).unwrap();
        let (d, out, n) = decode_all(&bytes);
        assert_eq!((n, d.stats.unknown, d.stats.crc_errors, d.stats.framing_errors), (1, 3, 0, 0), "{:?}", d.stats);
        let Some(Message::NodeRestarted(r)) = out[0] else { panic!("{:?}", out[0]) };
        assert_eq!((r.node_name(), r.restarts), (Some("recorder"), 2));
    }

    #[test]
    fn noise_and_a_cut_cost_only_the_damaged_frame() {
        let mut bytes: Vec<u8, 256> = Vec::new();
        bytes.extend_from_slice(&encode(&pose(1))).unwrap();
        bytes.extend_from_slice(&[0x55, 0xAA, 0x13]).unwrap(); // noise between frames
        bytes.extend_from_slice(&encode(&pose(2))).unwrap();
        let cut = encode(&pose(3));
        bytes.extend_from_slice(&cut[..cut.len() / 2]).unwrap(); // the cable pulled mid-frame
        bytes.extend_from_slice(&encode(&pose(4))).unwrap();
        let mut flipped = encode(&pose(5));
        flipped[20] ^= 0x04; // one bit flipped
        bytes.extend_from_slice(&flipped).unwrap();
        let (d, out, n) = decode_all(&bytes);
        assert_eq!(n, 3);
        assert_eq!([out[0], out[1], out[2]], [Some(pose(1)), Some(pose(2)), Some(pose(4))]);
        assert_eq!(d.stats.messages, 3);
        assert_eq!(d.stats.damaged(), 3, "{:?}", d.stats);
        assert!(d.stats.bytes_discarded >= 3);
    }

    #[test]
    fn a_lost_delimiter_is_an_overrun_then_the_link_recovers() {
        let mut d = FrameDecoder::new();
        for _ in 0..3 * MAX_FRAME {
            assert_eq!(d.push(0x42), None);
        }
        assert_eq!(d.push(0), Some(Err(FrameError::Overrun)));
        let f = encode(&pose(9));
        let got: Option<Message> = f.iter().filter_map(|&b| d.push(b)).find_map(|r| r.ok());
        assert_eq!(got, Some(pose(9)));
        assert_eq!((d.stats.overruns, d.stats.messages), (1, 1));
    }
}
