//! OMG CDR, little-endian, as ROS 2 puts it on the wire: a 4-byte encapsulation header
//! (`00 01 00 00`), then each primitive aligned to its own size counted from the end of that header.

/// A message that could not be decoded.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CdrError {
    #[error("CDR payload ends at byte {len} while reading {what} at byte {at}")]
    Truncated { what: &'static str, at: usize, len: usize },
    #[error("CDR encapsulation header {found:02x?}: expected little-endian CDR (00 01 00 00)")]
    Encapsulation { found: [u8; 4] },
    #[error("CDR string at byte {at} is not NUL-terminated UTF-8")]
    BadString { at: usize },
    #[error("CDR field {field}: {reason}")]
    Field { field: &'static str, reason: String },
}

/// Builds one CDR payload.
pub struct CdrWriter {
    buf: Vec<u8>,
}

impl Default for CdrWriter {
    fn default() -> Self {
        Self::with_capacity(256)
    }
}

impl CdrWriter {
    pub fn with_capacity(n: usize) -> Self {
        let mut buf = Vec::with_capacity(n + 4);
        buf.extend_from_slice(&[0x00, 0x01, 0x00, 0x00]);
        CdrWriter { buf }
    }

    fn align(&mut self, n: usize) {
        let pos = self.buf.len() - 4;
        let pad = (n - pos % n) % n;
        self.buf.resize(self.buf.len() + pad, 0);
    }

    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }
    pub fn bool(&mut self, v: bool) {
        self.buf.push(v as u8);
    }
    pub fn u16(&mut self, v: u16) {
        self.align(2);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn f32(&mut self, v: f32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }
    /// `uint8[]`: a length then the bytes.
    /// Bytes with no length in front (the caller wrote the sequence length).
    pub fn raw(&mut self, b: &[u8]) {
        self.buf.extend_from_slice(b);
    }

    pub fn bytes(&mut self, b: &[u8]) {
        self.u32(b.len() as u32);
        self.buf.extend_from_slice(b);
    }
    /// `float64[N]` (fixed) when `with_len` is false, `float64[]` when true.
    pub fn f64s(&mut self, v: &[f64], with_len: bool) {
        if with_len {
            self.u32(v.len() as u32);
        }
        for x in v {
            self.f64(*x);
        }
    }
    pub fn f32s(&mut self, v: &[f32]) {
        self.u32(v.len() as u32);
        for x in v {
            self.f32(*x);
        }
    }
    pub fn u16s(&mut self, v: &[u16]) {
        self.u32(v.len() as u32);
        for x in v {
            self.u16(*x);
        }
    }
    pub fn finish(self) -> Vec<u8> {
        self.buf
    }
}

/// Reads one CDR payload; every read checks the remaining length.
pub struct CdrReader<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> CdrReader<'a> {
    pub fn new(buf: &'a [u8]) -> Result<Self, CdrError> {
        if buf.len() < 4 {
            return Err(CdrError::Truncated { what: "encapsulation header", at: 0, len: buf.len() });
        }
        let head = [buf[0], buf[1], buf[2], buf[3]];
        if head[0] != 0 || head[1] != 1 {
            return Err(CdrError::Encapsulation { found: head });
        }
        Ok(CdrReader { buf, pos: 4 })
    }

    fn align(&mut self, n: usize) {
        let rel = self.pos - 4;
        self.pos += (n - rel % n) % n;
    }

    fn take(&mut self, n: usize, what: &'static str) -> Result<&'a [u8], CdrError> {
        if self.pos + n > self.buf.len() {
            return Err(CdrError::Truncated { what, at: self.pos, len: self.buf.len() });
        }
        let s = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    pub fn u8(&mut self) -> Result<u8, CdrError> {
        Ok(self.take(1, "uint8")?[0])
    }
    pub fn bool(&mut self) -> Result<bool, CdrError> {
        Ok(self.take(1, "bool")?[0] != 0)
    }
    pub fn u16(&mut self) -> Result<u16, CdrError> {
        self.align(2);
        Ok(u16::from_le_bytes(self.take(2, "uint16")?.try_into().unwrap()))
    }
    pub fn u32(&mut self) -> Result<u32, CdrError> {
        self.align(4);
        Ok(u32::from_le_bytes(self.take(4, "uint32")?.try_into().unwrap()))
    }
    pub fn i32(&mut self) -> Result<i32, CdrError> {
        self.align(4);
        Ok(i32::from_le_bytes(self.take(4, "int32")?.try_into().unwrap()))
    }
    pub fn f32(&mut self) -> Result<f32, CdrError> {
        self.align(4);
        Ok(f32::from_le_bytes(self.take(4, "float32")?.try_into().unwrap()))
    }
    pub fn f64(&mut self) -> Result<f64, CdrError> {
        self.align(8);
        Ok(f64::from_le_bytes(self.take(8, "float64")?.try_into().unwrap()))
    }
    pub fn string(&mut self) -> Result<String, CdrError> {
        let n = self.u32()? as usize;
        let at = self.pos;
        let raw = self.take(n, "string")?;
        match raw.split_last() {
            Some((0, body)) => String::from_utf8(body.to_vec()).map_err(|_| CdrError::BadString { at }),
            None => Ok(String::new()),
            _ => Err(CdrError::BadString { at }),
        }
    }
    fn count(&mut self, elem: usize, what: &'static str) -> Result<usize, CdrError> {
        let n = self.u32()? as usize;
        // A corrupt length must not make us allocate past the payload.
        if n.saturating_mul(elem) > self.buf.len().saturating_sub(self.pos) + 8 {
            return Err(CdrError::Truncated { what, at: self.pos, len: self.buf.len() });
        }
        Ok(n)
    }
    pub fn bytes(&mut self) -> Result<Vec<u8>, CdrError> {
        let n = self.count(1, "uint8[]")?;
        Ok(self.take(n, "uint8[]")?.to_vec())
    }
    pub fn f64_array<const N: usize>(&mut self) -> Result<[f64; N], CdrError> {
        let mut out = [0.0; N];
        for v in &mut out {
            *v = self.f64()?;
        }
        Ok(out)
    }
    pub fn f64_seq(&mut self) -> Result<Vec<f64>, CdrError> {
        let n = self.count(8, "float64[]")?;
        (0..n).map(|_| self.f64()).collect()
    }
    pub fn f32_seq(&mut self) -> Result<Vec<f32>, CdrError> {
        let n = self.count(4, "float32[]")?;
        (0..n).map(|_| self.f32()).collect()
    }
    pub fn u16_seq(&mut self) -> Result<Vec<u16>, CdrError> {
        let n = self.count(2, "uint16[]")?;
        (0..n).map(|_| self.u16()).collect()
    }
    /// The element count of a sequence of structs (bounded by the payload size).
    pub fn seq_len(&mut self, min_elem_size: usize) -> Result<usize, CdrError> {
        self.count(min_elem_size.max(1), "sequence")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alignment_counts_from_after_the_header() {
        let mut w = CdrWriter::default();
        w.u8(7);
        w.f64(1.5);
        w.string("ab");
        w.u16(3);
        let b = w.finish();
        // header(4) + u8 + 7 pad + f64(8) + len(4) + "ab\0" + 1 pad + u16
        assert_eq!(b.len(), 4 + 1 + 7 + 8 + 4 + 3 + 1 + 2);
        let mut r = CdrReader::new(&b).unwrap();
        assert_eq!(r.u8().unwrap(), 7);
        assert_eq!(r.f64().unwrap(), 1.5);
        assert_eq!(r.string().unwrap(), "ab");
        assert_eq!(r.u16().unwrap(), 3);
        assert!(matches!(r.u8(), Err(CdrError::Truncated { .. })));
    }

    #[test]
    fn garbage_is_an_error_not_a_panic() {
        assert!(matches!(CdrReader::new(&[1, 2]), Err(CdrError::Truncated { .. })));
        assert!(matches!(CdrReader::new(&[0, 0, 0, 0]), Err(CdrError::Encapsulation { .. })));
        let mut r = CdrReader::new(&[0, 1, 0, 0, 0xff, 0xff, 0xff, 0x7f]).unwrap();
        assert!(matches!(r.bytes(), Err(CdrError::Truncated { .. })));
        let mut r = CdrReader::new(&[0, 1, 0, 0, 2, 0, 0, 0, b'a', b'b']).unwrap();
        assert!(matches!(r.string(), Err(CdrError::BadString { .. })));
    }
}
