//! MCAP records as the session reader takes them from untrusted bytes: every length and count is
//! checked against the bytes of its record before anything is reserved (the records a session
//! needs: header, footer, schema, channel, message, chunk, attachment, and the summary's chunk
//! and attachment indexes and statistics; the rest are skipped).
//! Writing goes through the `mcap` crate.

use std::collections::BTreeMap;

/// One record, borrowing the file's bytes.
pub enum Record<'a> {
    Header {
        profile: String,
    },
    Footer,
    Schema {
        id: u16,
        name: String,
        encoding: String,
        data: &'a [u8],
    },
    Channel(Channel),
    Message {
        channel_id: u16,
        sequence: u32,
        log_time: u64,
        publish_time: u64,
        data: &'a [u8],
    },
    Chunk {
        uncompressed_size: u64,
        uncompressed_crc: u32,
        compression: String,
        records: &'a [u8],
    },
    Attachment {
        name: String,
        media_type: String,
        data: &'a [u8],
    },
    /// Where a chunk is and which channels it holds messages of.
    ChunkIndex {
        chunk_start_offset: u64,
        chunk_length: u64,
        channels: Vec<u16>,
    },
    /// Where an attachment record is.
    AttachmentIndex {
        offset: u64,
        length: u64,
        data_size: u64,
        name: String,
        media_type: String,
    },
    /// Message counts per channel.
    Statistics {
        channel_message_counts: BTreeMap<u16, u64>,
    },
    /// The end of the data section.
    DataEnd,
    /// A record a session reader has no use for (message indexes, metadata, ...).
    Other,
}

pub struct Channel {
    pub id: u16,
    pub schema_id: u16,
    pub topic: String,
    pub message_encoding: String,
    pub metadata: BTreeMap<String, String>,
}

/// A record's fields read in order, each bounded by what is left.
struct Fields<'a> {
    body: &'a [u8],
    at: usize,
}

impl<'a> Fields<'a> {
    fn take(&mut self, n: u64, what: &str) -> Result<&'a [u8], String> {
        let left = self.body.len() - self.at;
        if n > left as u64 {
            return Err(format!("{what}: {n} bytes claimed at byte {}, {left} left in the record", self.at));
        }
        let out = &self.body[self.at..self.at + n as usize];
        self.at += n as usize;
        Ok(out)
    }
    fn u16(&mut self, what: &str) -> Result<u16, String> {
        Ok(u16::from_le_bytes(self.take(2, what)?.try_into().expect("2 bytes")))
    }
    fn u32(&mut self, what: &str) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.take(4, what)?.try_into().expect("4 bytes")))
    }
    fn u64(&mut self, what: &str) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.take(8, what)?.try_into().expect("8 bytes")))
    }
    fn string(&mut self, what: &str) -> Result<String, String> {
        let n = self.u32(what)?;
        let bytes = self.take(n as u64, what)?;
        String::from_utf8(bytes.to_vec()).map_err(|_| format!("{what}: not UTF-8"))
    }
    fn bytes32(&mut self, what: &str) -> Result<&'a [u8], String> {
        let n = self.u32(what)?;
        self.take(n as u64, what)
    }
    fn bytes64(&mut self, what: &str) -> Result<&'a [u8], String> {
        let n = self.u64(what)?;
        self.take(n, what)
    }
    fn rest(&mut self) -> &'a [u8] {
        let out = &self.body[self.at..];
        self.at = self.body.len();
        out
    }
}

/// The record of `opcode` in `body` (the bytes after its 9-byte opcode and length).
pub fn parse(opcode: u8, body: &[u8]) -> Result<Record<'_>, String> {
    let mut f = Fields { body, at: 0 };
    Ok(match opcode {
        0x01 => {
            let profile = f.string("header profile")?;
            f.string("header library")?;
            Record::Header { profile }
        }
        0x02 => {
            f.take(20, "footer")?;
            Record::Footer
        }
        0x03 => Record::Schema {
            id: f.u16("schema id")?,
            name: f.string("schema name")?,
            encoding: f.string("schema encoding")?,
            data: f.bytes32("schema data")?,
        },
        0x04 => {
            let (id, schema_id) = (f.u16("channel id")?, f.u16("channel schema id")?);
            let (topic, message_encoding) = (f.string("channel topic")?, f.string("channel message encoding")?);
            let map = f.bytes32("channel metadata")?;
            let mut m = Fields { body: map, at: 0 };
            let mut metadata = BTreeMap::new();
            while m.at < map.len() {
                let k = m.string("channel metadata key")?;
                metadata.insert(k, m.string("channel metadata value")?);
            }
            Record::Channel(Channel { id, schema_id, topic, message_encoding, metadata })
        }
        0x05 => Record::Message {
            channel_id: f.u16("message channel id")?,
            sequence: f.u32("message sequence")?,
            log_time: f.u64("message log time")?,
            publish_time: f.u64("message publish time")?,
            data: f.rest(),
        },
        0x06 => {
            f.take(16, "chunk times")?;
            Record::Chunk {
                uncompressed_size: f.u64("chunk uncompressed size")?,
                uncompressed_crc: f.u32("chunk uncompressed CRC")?,
                compression: f.string("chunk compression")?,
                records: f.bytes64("chunk records")?,
            }
        }
        0x09 => {
            f.take(16, "attachment times")?;
            let name = f.string("attachment name")?;
            let media_type = f.string("attachment media type")?;
            let data = f.bytes64("attachment data")?;
            let covered = f.at;
            let crc = f.u32("attachment CRC")?;
            if crc != 0 && crc32fast::hash(&body[..covered]) != crc {
                return Err(format!("attachment {name:?}: CRC does not match"));
            }
            Record::Attachment { name, media_type, data }
        }
        0x08 => {
            f.take(16, "chunk index times")?;
            let chunk_start_offset = f.u64("chunk index start offset")?;
            let chunk_length = f.u64("chunk index length")?;
            let map = f.bytes32("chunk index message index offsets")?;
            if map.len() % 10 != 0 {
                return Err(format!("chunk index message index offsets: {} bytes, not a multiple of 10", map.len()));
            }
            let channels = map.chunks_exact(10).map(|e| u16::from_le_bytes([e[0], e[1]])).collect();
            Record::ChunkIndex { chunk_start_offset, chunk_length, channels }
        }
        0x0a => {
            let (offset, length) = (f.u64("attachment index offset")?, f.u64("attachment index length")?);
            f.take(16, "attachment index times")?;
            let data_size = f.u64("attachment index data size")?;
            let name = f.string("attachment index name")?;
            Record::AttachmentIndex { offset, length, data_size, name, media_type: f.string("attachment index media type")? }
        }
        0x0b => {
            f.take(8 + 2 + 4 * 4 + 16, "statistics counts")?;
            let map = f.bytes32("statistics channel message counts")?;
            if map.len() % 10 != 0 {
                return Err(format!("statistics channel message counts: {} bytes, not a multiple of 10", map.len()));
            }
            let channel_message_counts = map
                .chunks_exact(10)
                .map(|e| (u16::from_le_bytes([e[0], e[1]]), u64::from_le_bytes(e[2..10].try_into().expect("8 bytes"))))
                .collect();
            Record::Statistics { channel_message_counts }
        }
        0x0f => Record::DataEnd,
        _ => Record::Other,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn string(s: &str) -> Vec<u8> {
        [(s.len() as u32).to_le_bytes().to_vec(), s.as_bytes().to_vec()].concat()
    }

    fn channel_body() -> Vec<u8> {
        let map = [string("offered_qos_profiles"), string("- history: 3")].concat();
        [
            3u16.to_le_bytes().to_vec(),
            1u16.to_le_bytes().to_vec(),
            string("/us/image_raw"),
            string("cdr"),
            (map.len() as u32).to_le_bytes().to_vec(),
            map,
        ]
        .concat()
    }

    fn attachment_body(crc_ok: bool) -> Vec<u8> {
        let mut b =
            [vec![0u8; 16], string("calibration.toml"), string("application/toml"), 5u64.to_le_bytes().to_vec(), b"[a]\nb".to_vec()]
                .concat();
        let crc = if crc_ok { crc32fast::hash(&b) } else { 1 };
        b.extend(crc.to_le_bytes());
        b
    }

    #[test]
    fn records_read_back_and_every_truncation_is_an_error_naming_the_field() {
        let Record::Channel(c) = parse(0x04, &channel_body()).unwrap() else { panic!("a channel") };
        assert_eq!(
            (c.id, c.schema_id, c.topic.as_str(), c.metadata["offered_qos_profiles"].as_str()),
            (3, 1, "/us/image_raw", "- history: 3")
        );
        let attachment = attachment_body(true);
        let Record::Attachment { name, data, .. } = parse(0x09, &attachment).unwrap() else { panic!("an attachment") };
        assert_eq!((name.as_str(), data), ("calibration.toml", &b"[a]\nb"[..]));
        for (opcode, body) in [(0x04, channel_body()), (0x09, attachment_body(true))] {
            for cut in 0..body.len() {
                let e = parse(opcode, &body[..cut]).err().unwrap_or_else(|| panic!("opcode {opcode:#x} cut at {cut} was read"));
                assert!(e.contains("claimed") && (e.starts_with("channel") || e.starts_with("attachment")), "{e}");
            }
        }
    }

    #[test]
    fn lengths_past_the_record_and_wrong_crcs_are_refused_before_anything_is_reserved() {
        // A topic claiming 4 GiB in a record of a few bytes.
        let mut body = channel_body();
        body[4..8].copy_from_slice(&u32::MAX.to_le_bytes());
        let e = parse(0x04, &body).err().unwrap();
        assert!(e.contains("channel topic") && e.contains("4294967295"), "{e}");
        // A chunk whose records claim 2^62 bytes.
        let chunk =
            [vec![0u8; 16], 10u64.to_le_bytes().to_vec(), 0u32.to_le_bytes().to_vec(), string(""), (1u64 << 62).to_le_bytes().to_vec()]
                .concat();
        let e = parse(0x06, &chunk).err().unwrap();
        assert!(e.contains("chunk records") && e.contains("4611686018427387904"), "{e}");
        let e = parse(0x09, &attachment_body(false)).err().unwrap();
        assert!(e.contains("calibration.toml") && e.contains("CRC"), "{e}");
        // A name that is not UTF-8; garbage of a record nobody reads is skipped.
        let mut body = channel_body();
        body[8] = 0xff;
        assert!(parse(0x04, &body).err().unwrap().contains("not UTF-8"));
        assert!(matches!(parse(0x0c, b"anything at all"), Ok(Record::Other)));
    }
}
