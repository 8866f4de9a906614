//! MCAP containers in: the summary when the file has a good one, a record-by-record scan when
//! it does not (unchunked, unfinished or damaged files), and loading of one chunk at a time.
//!
//! Owns MCAP record framing, chunk decompression (zstd, lz4, none) with CRC checks, and the
//! mapping of MCAP schemas and channels to [`Channel`]s. Record bodies are parsed by the `mcap`
//! crate; ordering across chunks is `merge`'s job, message contents are `msgs`'s.

use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use bytes::Bytes;
use mcap::records::{self, Record, op};

use super::mcap_frame::{Framed, frame, parse_record, summary_strings_fit};
use super::{BlockInfo, BlockSource, Catalog, Channel, MessageEncoding, RawMessage, ReadError};

/// Messages of an unchunked file are grouped into blocks of about this many bytes.
const RUN_BYTES: u64 = 4 << 20;

#[derive(Debug, Clone)]
enum Block {
    Chunk {
        compression: String,
        data: (usize, usize),
        uncompressed_size: u64,
        crc: u32,
    },
    /// Top-level records from `start` to `end` (byte offsets) in an unchunked file.
    Run { start: usize, end: usize },
}

/// An open MCAP file.
pub struct McapFile {
    path: PathBuf,
    bytes: Bytes,
    catalog: Catalog,
    blocks: Vec<Block>,
}

fn channel_from(
    id: u16,
    topic: &str,
    encoding: &str,
    schema: Option<&(String, String, Arc<str>)>,
) -> Channel {
    let (schema_name, schema_encoding, schema_text) = schema.cloned().unwrap_or_default();
    Channel {
        id: u32::from(id),
        topic: topic.to_string(),
        schema_name,
        schema_encoding,
        schema: schema_text,
        message_encoding: MessageEncoding::from_mcap(encoding),
        message_encoding_name: encoding.to_string(),
    }
}

impl McapFile {
    pub fn open(path: &Path) -> Result<Self, ReadError> {
        let file = std::fs::File::open(path)
            .map_err(|e| ReadError::new(path, "file", 0, format!("cannot open: {e}")))?;
        // SAFETY: the map is read-only; a file truncated by another process while mapped can
        // fault, which is the documented limit of reading recordings by memory map.
        let map = unsafe { memmap2::Mmap::map(&file) }
            .map_err(|e| ReadError::new(path, "file", 0, format!("cannot map: {e}")))?;
        Self::from_bytes(path, Bytes::from_owner(map))
    }

    /// Reads an MCAP held in memory; `name` stands for the file in errors.
    pub fn from_bytes(name: &Path, bytes: Bytes) -> Result<Self, ReadError> {
        if bytes.get(..mcap::MAGIC.len()) != Some(mcap::MAGIC) {
            return Err(ReadError::new(
                name,
                "magic",
                0,
                "not an MCAP file: it does not start with the MCAP magic \\x89MCAP0\\r\\n",
            ));
        }
        let mut file = Self {
            path: name.to_path_buf(),
            bytes,
            catalog: Catalog::default(),
            blocks: Vec::new(),
        };
        let summary_problem = match file.read_summary() {
            Ok(true) => return Ok(file),
            Ok(false) => None,
            Err(e) => Some(e),
        };
        file.scan();
        if let (Some(problem), None) = (summary_problem, &file.catalog.error) {
            // A damaged summary over intact data: the scan recovered everything; keep a note.
            file.catalog.error = Some(ReadError::new(
                name,
                "summary",
                0,
                format!("summary unreadable, recovered by scanning: {problem}"),
            ));
        }
        Ok(file)
    }

    fn error(
        &self,
        location: impl Into<String>,
        offset: usize,
        detail: impl Into<String>,
    ) -> ReadError {
        ReadError::new(&self.path, location, offset as u64, detail)
    }

    /// Uses the file's summary. Ok(false) when there is none or it cannot describe the messages
    /// (an unchunked file, chunks outside the file).
    fn read_summary(&mut self) -> Result<bool, String> {
        summary_strings_fit(&self.bytes)?;
        let summary = match mcap::read::Summary::read(&self.bytes) {
            Ok(Some(s)) => s,
            Ok(None) => return Ok(false),
            Err(e) => return Err(e.to_string()),
        };
        let stats_messages = summary.stats.as_ref().map(|s| s.message_count);
        if summary.chunk_indexes.is_empty() && stats_messages != Some(0) {
            return Ok(false);
        }
        let schemas: BTreeMap<u16, (String, String, Arc<str>)> = summary
            .schemas
            .iter()
            .map(|(&id, s)| {
                (
                    id,
                    (
                        s.name.clone(),
                        s.encoding.clone(),
                        Arc::from(String::from_utf8_lossy(&s.data).as_ref()),
                    ),
                )
            })
            .collect();
        let mut channels: Vec<Channel> = summary
            .channels
            .values()
            .map(|c| {
                let schema = c.schema.as_ref().and_then(|s| schemas.get(&s.id));
                channel_from(c.id, &c.topic, &c.message_encoding, schema)
            })
            .collect();
        channels.sort_by_key(|c| c.id);
        let mut blocks = Vec::new();
        let mut infos = Vec::new();
        let mut starts = std::collections::BTreeSet::new();
        for index in &summary.chunk_indexes {
            // One chunk indexed twice would be read twice (see `read_index` of bag.rs).
            if !starts.insert(index.chunk_start_offset) {
                return Err(format!(
                    "two chunk indexes for the chunk at {}",
                    index.chunk_start_offset
                ));
            }
            let (Some(data_offset), Ok(start)) = (
                index.compressed_data_offset().ok(),
                usize::try_from(index.chunk_start_offset),
            ) else {
                return Err(format!(
                    "chunk index at {} points outside the file",
                    index.chunk_start_offset
                ));
            };
            let data_start = usize::try_from(data_offset).unwrap_or(usize::MAX);
            let data_end = data_start
                .saturating_add(usize::try_from(index.compressed_size).unwrap_or(usize::MAX));
            if data_end > self.bytes.len() || start >= self.bytes.len() {
                return Err(format!("chunk at {start} runs past the end of the file"));
            }
            let crc = match self.bytes.get(start..data_start).and_then(|r| r.get(9..)) {
                Some(body) if body.len() >= 28 => {
                    u32::from_le_bytes([body[24], body[25], body[26], body[27]])
                }
                _ => return Err(format!("chunk at {start} is too short")),
            };
            blocks.push(Block::Chunk {
                compression: index.compression.clone(),
                data: (data_start, data_end),
                uncompressed_size: index.uncompressed_size,
                crc,
            });
            infos.push(BlockInfo {
                start_ns: index.message_start_time,
                end_ns: index.message_end_time,
                offset: index.chunk_start_offset,
                message_count: None,
            });
        }
        let message_counts = summary
            .stats
            .as_ref()
            .map(|s| {
                s.channel_message_counts
                    .iter()
                    .map(|(&id, &n)| (u32::from(id), n))
                    .collect()
            })
            .unwrap_or_default();
        self.catalog = Catalog {
            channels,
            blocks: infos,
            message_counts,
            error: None,
            indexed: true,
        };
        self.blocks = blocks;
        Ok(true)
    }

    /// Builds the catalog by walking every record (what `mcap recover` does).
    fn scan(&mut self) {
        let buf = self.bytes.clone();
        let (records, framing_error) = frame(&buf, mcap::MAGIC.len(), buf.len());
        let mut schemas: BTreeMap<u16, (String, String, Arc<str>)> = BTreeMap::new();
        let mut channels: BTreeMap<u16, Channel> = BTreeMap::new();
        let mut counts: BTreeMap<u32, u64> = BTreeMap::new();
        let mut error = framing_error.map(|(at, detail)| {
            self.error(
                "record",
                at,
                format!("{detail}; the file ends here (truncated?)"),
            )
        });
        let mut run: Option<(usize, usize, u64, u64, u64)> = None; // start, end, t0, t1, count
        let mut finished = false;

        let mut note = |schemas: &mut BTreeMap<u16, (String, String, Arc<str>)>,
                        channels: &mut BTreeMap<u16, Channel>,
                        record: Record<'_>| match record {
            Record::Schema { header, data } => {
                schemas.insert(
                    header.id,
                    (
                        header.name,
                        header.encoding,
                        Arc::from(String::from_utf8_lossy(&data).as_ref()),
                    ),
                );
            }
            Record::Channel(c) => {
                let ch = channel_from(
                    c.id,
                    &c.topic,
                    &c.message_encoding,
                    schemas.get(&c.schema_id),
                );
                channels.insert(c.id, ch);
            }
            _ => {}
        };

        for r in &records {
            let body = &buf[r.body.0..r.body.1];
            match r.opcode {
                op::MESSAGE => {
                    let Ok(Record::Message { header, .. }) = parse_record(r.opcode, body) else {
                        error = Some(self.error(
                            "message record",
                            r.offset,
                            "message record is malformed",
                        ));
                        break;
                    };
                    *counts.entry(u32::from(header.channel_id)).or_default() += 1;
                    let t = header.log_time;
                    let end = r.body.1;
                    run = Some(match run {
                        Some((s, _, t0, t1, n)) if (end - s) as u64 <= RUN_BYTES => {
                            (s, end, t0.min(t), t1.max(t), n + 1)
                        }
                        prev => {
                            if let Some(p) = prev {
                                self.push_run(p);
                            }
                            (r.offset, end, t, t, 1)
                        }
                    });
                }
                op::CHUNK => {
                    if let Some(p) = run.take() {
                        self.push_run(p);
                    }
                    match self.scan_chunk(r, &mut schemas, &mut channels, &mut counts, &mut note) {
                        Ok(()) => {}
                        Err(e) => {
                            error = Some(e);
                            break;
                        }
                    }
                }
                op::SCHEMA | op::CHANNEL => match parse_record(r.opcode, body) {
                    Ok(rec) => note(&mut schemas, &mut channels, rec),
                    Err(e) => {
                        error = Some(self.error("schema/channel record", r.offset, e));
                        break;
                    }
                },
                op::DATA_END | op::FOOTER => {
                    finished = true;
                    break;
                }
                _ => {}
            }
        }
        if let Some(p) = run.take() {
            self.push_run(p);
        }
        if finished {
            error = None;
        } else if error.is_none() {
            error = Some(self.error(
                "file",
                buf.len(),
                "file ends without a data-end or footer record (recording not finished?)",
            ));
        }
        self.catalog.channels = channels.into_values().collect();
        self.catalog.message_counts = counts.into_iter().collect();
        self.catalog.error = error;
        self.catalog.indexed = false;
    }

    fn push_run(&mut self, (start, end, t0, t1, n): (usize, usize, u64, u64, u64)) {
        self.blocks.push(Block::Run { start, end });
        self.catalog.blocks.push(BlockInfo {
            start_ns: t0,
            end_ns: t1,
            offset: start as u64,
            message_count: Some(n),
        });
    }

    fn scan_chunk(
        &mut self,
        r: &Framed,
        schemas: &mut BTreeMap<u16, (String, String, Arc<str>)>,
        channels: &mut BTreeMap<u16, Channel>,
        counts: &mut BTreeMap<u32, u64>,
        note: &mut impl FnMut(
            &mut BTreeMap<u16, (String, String, Arc<str>)>,
            &mut BTreeMap<u16, Channel>,
            Record<'_>,
        ),
    ) -> Result<(), ReadError> {
        let buf = self.bytes.clone();
        let body = &buf[r.body.0..r.body.1];
        let header = match parse_record(op::CHUNK, body) {
            Ok(Record::Chunk { header, data }) => {
                let data_start = r.body.0 + (data.as_ptr() as usize - body.as_ptr() as usize);
                (header, (data_start, data_start + data.len()))
            }
            Ok(_) | Err(_) => {
                return Err(self.error(
                    format!("chunk at {}", r.offset),
                    r.offset,
                    "chunk record is malformed",
                ));
            }
        };
        let (h, data) = header;
        let block = Block::Chunk {
            compression: h.compression.clone(),
            data,
            uncompressed_size: h.uncompressed_size,
            crc: h.uncompressed_crc,
        };
        let content = self.decompress(&block, r.offset)?;
        let (inner, inner_error) = frame(&content, 0, content.len());
        let mut n = 0;
        for rec in &inner {
            let body = &content[rec.body.0..rec.body.1];
            if rec.opcode == op::MESSAGE {
                if let Ok(Record::Message { header, .. }) = parse_record(rec.opcode, body) {
                    *counts.entry(u32::from(header.channel_id)).or_default() += 1;
                    n += 1;
                }
            } else if let Ok(record) = parse_record(rec.opcode, body) {
                note(schemas, channels, record);
            }
        }
        self.blocks.push(block);
        self.catalog.blocks.push(BlockInfo {
            start_ns: h.message_start_time,
            end_ns: h.message_end_time,
            offset: r.offset as u64,
            message_count: Some(n),
        });
        match inner_error {
            Some((at, detail)) => Err(self.error(
                format!("chunk at {}", r.offset),
                r.offset,
                format!("inside the chunk at byte {at}: {detail}"),
            )),
            None => Ok(()),
        }
    }

    /// The uncompressed records of a block.
    fn decompress(&self, block: &Block, offset: usize) -> Result<Bytes, ReadError> {
        let (compression, (start, end), size, crc) = match block {
            Block::Chunk {
                compression,
                data,
                uncompressed_size,
                crc,
            } => (compression.as_str(), *data, *uncompressed_size, *crc),
            Block::Run { start, end } => return Ok(self.bytes.slice(*start..*end)),
        };
        let location = || format!("chunk at {offset}");
        let compressed = self.bytes.slice(start..end);
        let limit = (compressed.len() as u64)
            .saturating_mul(1024)
            .saturating_add(1 << 20)
            .min(1 << 34);
        if size > limit {
            return Err(self.error(
                location(),
                offset,
                format!(
                    "declared uncompressed size {size} is implausible for {} compressed bytes",
                    compressed.len()
                ),
            ));
        }
        let size = size as usize;
        let content = match compression {
            "" => compressed,
            "zstd" => {
                // One call into zstd with the declared size; the streaming decoder below is
                // only the fallback that explains what went wrong.
                if let Ok(out) = zstd::bulk::decompress(&compressed, size) {
                    Bytes::from(out)
                } else {
                    let mut out = Vec::with_capacity(size);
                    zstd::stream::read::Decoder::new(&compressed[..])
                        .and_then(|d| d.take(size as u64 + 1).read_to_end(&mut out))
                        .map_err(|e| self.error(location(), offset, format!("zstd: {e}")))?;
                    Bytes::from(out)
                }
            }
            "lz4" => {
                let mut out = Vec::with_capacity(size);
                lz4::Decoder::new(&compressed[..])
                    .and_then(|d| d.take(size as u64 + 1).read_to_end(&mut out))
                    .map_err(|e| self.error(location(), offset, format!("lz4: {e}")))?;
                Bytes::from(out)
            }
            other => {
                return Err(self.error(
                    location(),
                    offset,
                    format!("unsupported chunk compression `{other}`"),
                ));
            }
        };
        if content.len() != size {
            return Err(self.error(
                location(),
                offset,
                format!(
                    "chunk holds {} bytes, its header says {size}",
                    content.len()
                ),
            ));
        }
        if crc != 0 && crc32fast::hash(&content) != crc {
            return Err(self.error(
                location(),
                offset,
                "CRC of the uncompressed chunk does not match (damaged data)",
            ));
        }
        Ok(content)
    }
}

impl BlockSource for McapFile {
    fn catalog(&self) -> &Catalog {
        &self.catalog
    }

    fn load_block(&self, index: usize) -> (Vec<RawMessage>, Option<ReadError>) {
        let (Some(block), Some(info)) = (self.blocks.get(index), self.catalog.blocks.get(index))
        else {
            return (
                Vec::new(),
                Some(self.error("block", 0, format!("no block {index}"))),
            );
        };
        let offset = info.offset as usize;
        let content = match self.decompress(block, offset) {
            Ok(c) => c,
            Err(e) => return (Vec::new(), Some(e)),
        };
        let (records, framing_error) = frame(&content, 0, content.len());
        let mut messages = Vec::with_capacity(records.len());
        let run_start = match block {
            Block::Run { start, .. } => Some(*start),
            Block::Chunk { .. } => None,
        };
        let is_run = run_start.is_some();
        let file_offset = |at: usize| run_start.map_or(offset, |s| s + at);
        for r in &records {
            if r.opcode != op::MESSAGE {
                continue;
            }
            let body = &content[r.body.0..r.body.1];
            let Some(head) = body.get(..22) else {
                return (
                    messages,
                    Some(self.error(
                        "message record",
                        file_offset(r.offset),
                        "message record shorter than its 22-byte header",
                    )),
                );
            };
            let header: records::MessageHeader = records::MessageHeader {
                channel_id: u16::from_le_bytes([head[0], head[1]]),
                sequence: u32::from_le_bytes([head[2], head[3], head[4], head[5]]),
                log_time: u64::from_le_bytes(head[6..14].try_into().unwrap_or_default()),
                publish_time: u64::from_le_bytes(head[14..22].try_into().unwrap_or_default()),
            };
            messages.push(RawMessage {
                channel_id: u32::from(header.channel_id),
                log_time_ns: header.log_time,
                publish_time_ns: header.publish_time,
                data: content.slice(r.body.0 + 22..r.body.1),
                offset: file_offset(r.offset) as u64,
            });
        }
        let error = framing_error.map(|(at, detail)| {
            if is_run {
                self.error("record", file_offset(at), detail)
            } else {
                self.error(
                    format!("chunk at {offset}"),
                    offset,
                    format!("inside the chunk at byte {at}: {detail}"),
                )
            }
        });
        (messages, error)
    }
}

#[cfg(test)]
#[path = "mcap_read_tests.rs"]
mod tests;
