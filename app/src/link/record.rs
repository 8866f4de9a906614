//! Recording a live link into MCAP, byte for byte as the messages came.
//!
//! Owns the mapping from a server's channels (topic, message encoding, schema name, encoding and
//! text) to MCAP schemas and channels, and writing each message with its log time. Messages are
//! not decoded and re-encoded, so every field and either ROS version survive. Schemas of binary
//! schema encodings (`protobuf`, `flatbuffer`) travel as base64 and are written decoded.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use anyhow::Context;
use sitescan_core::link::ServerChannel;

pub struct LiveRecorder {
    path: PathBuf,
    writer: mcap::Writer<BufWriter<File>>,
    /// server channel id -> MCAP channel id
    channels: HashMap<u64, u16>,
    /// (schema name, encoding, data) -> MCAP schema id
    schemas: HashMap<(String, String, Vec<u8>), u16>,
    sequence: u32,
}

impl LiveRecorder {
    pub fn create(path: &Path) -> anyhow::Result<Self> {
        let file =
            File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
        let writer = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("sitescan ", env!("CARGO_PKG_VERSION"), " live"))
            .compression(Some(mcap::Compression::Zstd))
            .create(BufWriter::new(file))
            .with_context(|| format!("cannot start MCAP {}", path.display()))?;
        Ok(Self {
            path: path.to_path_buf(),
            writer,
            channels: HashMap::new(),
            schemas: HashMap::new(),
            sequence: 0,
        })
    }

    /// Registers a server channel (again after a reconnect: same topic, new id, is fine).
    pub fn add_channel(&mut self, c: &ServerChannel) -> anyhow::Result<()> {
        if self.channels.contains_key(&c.id) {
            return Ok(());
        }
        let encoding = c.schema_encoding.clone().unwrap_or_else(|| {
            match c.encoding.as_str() {
                "json" => "jsonschema",
                "ros1" => "ros1msg",
                "cdr" => "ros2msg",
                "protobuf" => "protobuf",
                _ => "",
            }
            .to_string()
        });
        let data = match encoding.as_str() {
            "protobuf" | "flatbuffer" => base64_decode(&c.schema).unwrap_or_default(),
            _ => c.schema.as_bytes().to_vec(),
        };
        let schema_id = if encoding.is_empty() {
            0
        } else {
            let key = (c.schema_name.clone(), encoding.clone(), data.clone());
            match self.schemas.get(&key) {
                Some(&id) => id,
                None => {
                    let id = self.writer.add_schema(&c.schema_name, &encoding, &data)?;
                    self.schemas.insert(key, id);
                    id
                }
            }
        };
        let id = self
            .writer
            .add_channel(schema_id, &c.topic, &c.encoding, &BTreeMap::new())?;
        self.channels.insert(c.id, id);
        Ok(())
    }

    pub fn write(
        &mut self,
        server_channel: u64,
        log_time_ns: u64,
        data: &[u8],
    ) -> anyhow::Result<()> {
        let Some(&channel_id) = self.channels.get(&server_channel) else {
            anyhow::bail!("message on channel {server_channel}, never registered");
        };
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time: log_time_ns,
            publish_time: log_time_ns,
        };
        self.sequence = self.sequence.wrapping_add(1);
        self.writer.write_to_known_channel(&header, data)?;
        Ok(())
    }

    /// Writes the summary; without it the file still reads up to its end.
    pub fn finish(mut self) -> anyhow::Result<()> {
        self.writer
            .finish()
            .with_context(|| format!("cannot finish {}", self.path.display()))?;
        Ok(())
    }
}

/// Standard base64 (with or without padding); None for anything else.
fn base64_decode(s: &str) -> Option<Vec<u8>> {
    let mut out = Vec::with_capacity(s.len() * 3 / 4);
    let (mut acc, mut bits) = (0u32, 0u32);
    for c in s.bytes().filter(|c| !c.is_ascii_whitespace() && *c != b'=') {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            _ => return None,
        } as u32;
        acc = (acc << 6) | v;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    #[test]
    fn base64_of_protobuf_schemas_decodes() {
        assert_eq!(
            super::base64_decode("aGVsbG8=").as_deref(),
            Some(&b"hello"[..])
        );
        assert_eq!(
            super::base64_decode("aGVsbG8").as_deref(),
            Some(&b"hello"[..])
        );
        assert_eq!(super::base64_decode("a$"), None);
    }
}
