//! ROS 1 bag (format 2.0) reader: the container layer of `.bag` files.
//!
//! Owns [`BagFile`], which maps a bag, describes it as a [`Catalog`] (from the bag's own index
//! when it is present and sound, otherwise by scanning the records up to the first damage) and
//! loads one chunk at a time through [`BlockSource`]. It knows the record framing, the header
//! fields, chunk compression (`none`, `bz2`, `lz4` frames) and connection records. It does not
//! decode message contents (that is `msgs`) nor order messages across chunks (that is `merge`).
//!
//! Every length read from the file is checked against the bytes that are left before it is used,
//! and every problem becomes a [`ReadError`] naming the record and its byte offset.

use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use bytes::Bytes;

use super::{BlockInfo, BlockSource, Catalog, Channel, MessageEncoding, RawMessage, ReadError};

const MAGIC: &[u8] = b"#ROSBAG V2.0\n";

const OP_MESSAGE: u8 = 0x02;
const OP_BAG_HEADER: u8 = 0x03;
const OP_CHUNK: u8 = 0x05;
const OP_CHUNK_INFO: u8 = 0x06;
const OP_CONNECTION: u8 = 0x07;

/// Largest uncompressed chunk we allocate for; rosbag writes chunks of 768 KiB by default.
const MAX_CHUNK_BYTES: u64 = 4 << 30;
/// An uncompressed size above `ratio × compressed + slack` is damage, not data: neither bz2 nor
/// lz4 inflates real sensor data by three orders of magnitude.
const MAX_INFLATE_RATIO: u64 = 1024;
const INFLATE_SLACK_BYTES: u64 = 1 << 20;

/// A ROS 1 bag v2.0, mapped (or held) in memory, with its catalog.
pub struct BagFile {
    path: PathBuf,
    bytes: Bytes,
    catalog: Catalog,
    /// What each entry of `catalog.blocks` is, same index.
    kinds: Vec<BlockKind>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum BlockKind {
    /// A chunk record at `BlockInfo.offset`.
    Chunk,
    /// A run of top-level message (and connection) records, file bytes `start..end`, as very old
    /// writers produced them outside chunks.
    Loose { start: usize, end: usize },
}

impl BagFile {
    /// Opens a .bag: checks the `#ROSBAG V2.0\n` magic, reads the bag header record, then the
    /// index (connection records + chunk info records at index_pos) when present and valid;
    /// otherwise (index_pos 0, truncated/unindexed bag, damaged index) scans the file record by
    /// record to build the catalog, stopping at the first damage and recording it in
    /// `catalog.error` (everything before it stays readable).
    pub fn open(path: &Path) -> Result<BagFile, ReadError> {
        let io_error =
            |e: std::io::Error| ReadError::new(path, "file", 0, format!("cannot read: {e}"));
        let file = std::fs::File::open(path).map_err(io_error)?;
        let len_bytes = file.metadata().map_err(io_error)?.len();
        let bytes = if len_bytes == 0 {
            Bytes::new()
        } else {
            // SAFETY: the map is read-only. As with every mapped reader, we rely on nobody
            // truncating or rewriting the bag while it is open.
            let map = unsafe { memmap2::Mmap::map(&file) }.map_err(io_error)?;
            Bytes::from_owner(map)
        };
        Self::from_bytes(path, bytes)
    }

    /// Same from bytes in memory (used by fuzz targets and tests); `name` is used as the file
    /// name in errors.
    pub fn from_bytes(name: &Path, bytes: Bytes) -> Result<BagFile, ReadError> {
        if bytes.get(..MAGIC.len()) != Some(MAGIC) {
            return Err(ReadError::new(
                name,
                "file header",
                0,
                "not a ROS 1 bag v2.0 (no `#ROSBAG V2.0` magic)",
            ));
        }
        let mut bag = BagFile {
            path: name.to_path_buf(),
            bytes,
            catalog: Catalog::default(),
            kinds: Vec::new(),
        };
        bag.describe();
        Ok(bag)
    }

    fn err(&self, at: impl Into<String>, offset: u64, detail: impl Into<String>) -> ReadError {
        ReadError::new(&self.path, at, offset, detail)
    }

    /// Builds the catalog: from the index when it is sound, otherwise by scanning.
    fn describe(&mut self) {
        let header_err = |detail| self.err("bag header", MAGIC.len() as u64, detail);
        let header = match read_record(&self.bytes, MAGIC.len()) {
            Ok(record) => record,
            Err(detail) => {
                self.catalog.error = Some(header_err(detail));
                return;
            }
        };
        let (header_error, index_error) = match parse_bag_header(&header) {
            Err(detail) => (Some(header_err(detail)), None),
            Ok((0, _, _)) => (None, None),
            Ok((index_pos, conns, chunks)) => match self.read_index(index_pos, conns, chunks) {
                Ok(catalog) => {
                    self.kinds = vec![BlockKind::Chunk; catalog.blocks.len()];
                    self.catalog = catalog;
                    return;
                }
                Err(error) => (None, Some(error)),
            },
        };
        let scan_error = self.scan(header.end);
        // Data lost in the scan matters more than an index we could do without.
        self.catalog.error = header_error.or(scan_error).or(index_error);
    }

    /// Reads the index at `index_pos`: connection records, then one chunk info per chunk.
    fn read_index(&self, index_pos: u64, conns: u32, chunks: u32) -> Result<Catalog, ReadError> {
        let buf: &[u8] = &self.bytes;
        let index_err = |detail: String| self.err("index", index_pos, detail);
        let mut pos = usize::try_from(index_pos)
            .ok()
            .filter(|&pos| pos > MAGIC.len() && pos < buf.len())
            .ok_or_else(|| index_err(format!("index_pos is past the end ({} bytes)", buf.len())))?;
        let mut found = Found::default();
        while pos < buf.len() {
            let fail =
                |detail: String| self.err(format!("index record at {pos}"), pos as u64, detail);
            let record = read_record(buf, pos).map_err(fail)?;
            match record.op {
                OP_CONNECTION => {
                    let channel = parse_connection(&record).map_err(fail)?;
                    found.channels.entry(channel.id).or_insert(channel);
                }
                OP_CHUNK_INFO => {
                    let block = parse_chunk_info(&record, &mut found.counts).map_err(fail)?;
                    found.blocks.push(block);
                    found.kinds.push(BlockKind::Chunk);
                }
                op => return Err(fail(format!("unexpected op 0x{op:02x} in the index"))),
            }
            pos = record.end;
        }
        let (conns_found, chunks_found) = (found.channels.len(), found.blocks.len());
        if conns_found != conns as usize || chunks_found != chunks as usize {
            return Err(index_err(format!(
                "bag header promises {conns} connections and {chunks} chunks, \
                 the index holds {conns_found} and {chunks_found}"
            )));
        }
        if let Some(conn) = found
            .counts
            .keys()
            .find(|c| !found.channels.contains_key(*c))
        {
            return Err(index_err(format!(
                "chunk info counts unknown connection {conn}"
            )));
        }
        for block in &found.blocks {
            let is_chunk = usize::try_from(block.offset)
                .ok()
                .filter(|&pos| block.offset < index_pos && pos > MAGIC.len())
                .and_then(|pos| read_record(buf, pos).ok())
                .is_some_and(|record| record.op == OP_CHUNK);
            if !is_chunk {
                return Err(index_err(format!(
                    "no chunk record at chunk_pos {}",
                    block.offset
                )));
            }
        }
        found.blocks.sort_by_key(|block| block.offset);
        // One chunk listed twice would be read twice: its messages doubled, and a small index
        // could make a reader inflate one chunk thousands of times.
        if let Some(pair) = found.blocks.windows(2).find(|p| p[0].offset == p[1].offset) {
            let at = pair[0].offset;
            return Err(index_err(format!("two chunk infos for the chunk at {at}")));
        }
        Ok(found.into_catalog(true))
    }

    /// Scans the top-level records from `from` to the end of the file, decompressing every chunk,
    /// and sets the catalog to what it found before the first damage (returned).
    fn scan(&mut self, from: usize) -> Option<ReadError> {
        let buf: &[u8] = &self.bytes;
        let mut found = Found::default();
        let mut loose: Option<Pending> = None;
        let mut pos = from;
        let error = loop {
            if pos >= buf.len() {
                break None;
            }
            let offset = pos as u64;
            let fail = |detail: String| self.err(format!("record at {pos}"), offset, detail);
            let record = match read_record(buf, pos) {
                Ok(record) => record,
                Err(detail) => break Some(fail(detail)),
            };
            let in_run = matches!(record.op, OP_MESSAGE | OP_CONNECTION);
            if let Some(run) = loose.take_if(|_| !in_run) {
                found.push(run);
            }
            let result = match record.op {
                OP_CHUNK => self
                    .scan_chunk(offset, &mut found.channels)
                    .map(|c| found.push(c)),
                _ if in_run => {
                    let empty_run = || {
                        Pending::new(
                            offset,
                            BlockKind::Loose {
                                start: pos,
                                end: pos,
                            },
                        )
                    };
                    let run = loose.get_or_insert_with(empty_run);
                    let visited = visit(&mut found.channels, run, &record).map_err(fail);
                    if visited.is_ok()
                        && let BlockKind::Loose { end, .. } = &mut run.kind
                    {
                        *end = record.end;
                    }
                    visited
                }
                _ => Ok(()),
            };
            if let Err(error) = result {
                break Some(error);
            }
            pos = record.end;
        };
        if let Some(run) = loose {
            found.push(run);
        }
        self.kinds = std::mem::take(&mut found.kinds);
        self.catalog = found.into_catalog(false);
        error
    }

    /// Reads the chunk at `offset` for the scan, adding the connections it defines to `channels`.
    fn scan_chunk(
        &self,
        offset: u64,
        channels: &mut BTreeMap<u32, Channel>,
    ) -> Result<Pending, ReadError> {
        let records = self.chunk_records(offset)?;
        let mut chunk = Pending::new(offset, BlockKind::Chunk);
        walk(&records, |_, record| visit(channels, &mut chunk, record))
            .map_err(|(pos, detail)| self.chunk_err(offset, pos, detail))?;
        Ok(chunk)
    }

    fn chunk_err(&self, offset: u64, pos: usize, detail: String) -> ReadError {
        let detail = format!("record at byte {pos} of the uncompressed chunk: {detail}");
        self.err(format!("chunk at {offset}"), offset, detail)
    }

    /// The uncompressed records of the chunk record at `offset`: a view into the file for
    /// `none`, a fresh buffer otherwise.
    fn chunk_records(&self, offset: u64) -> Result<Bytes, ReadError> {
        let fail = |detail: String| self.err(format!("chunk at {offset}"), offset, detail);
        let pos = usize::try_from(offset).unwrap_or(usize::MAX);
        let record = read_record(&self.bytes, pos).map_err(fail)?;
        if record.op != OP_CHUNK {
            return Err(fail(format!(
                "op is 0x{:02x}, not a chunk (0x05)",
                record.op
            )));
        }
        let size_bytes = record.fields.u32("size").map_err(fail)?;
        match record.fields.bytes("compression").map_err(fail)? {
            b"none" if size_bytes as usize == record.data.len() => {
                Ok(self.bytes.slice_ref(record.data))
            }
            b"none" => Err(fail(format!(
                "size says {size_bytes} bytes, the uncompressed data is {}",
                record.data.len()
            ))),
            compression => inflate(compression, record.data, size_bytes)
                .map(Bytes::from)
                .map_err(fail),
        }
    }
}

impl BlockSource for BagFile {
    fn catalog(&self) -> &Catalog {
        &self.catalog
    }

    fn load_block(&self, index: usize) -> (Vec<RawMessage>, Option<ReadError>) {
        let mut messages = Vec::new();
        let (Some(block), Some(&kind)) = (self.catalog.blocks.get(index), self.kinds.get(index))
        else {
            let detail = format!("no block {index} in {}", self.catalog.blocks.len());
            return (messages, Some(self.err("block", 0, detail)));
        };
        let records = match kind {
            BlockKind::Chunk => self.chunk_records(block.offset),
            BlockKind::Loose { start, end } => {
                let outside = || self.err("records", block.offset, "run is outside the file");
                let run = self.bytes.get(start..end).ok_or_else(outside);
                run.map(|run| self.bytes.slice_ref(run))
            }
        };
        let records = match records {
            Ok(records) => records,
            Err(error) => return (messages, Some(error)),
        };
        let loose = matches!(kind, BlockKind::Loose { .. });
        let walked = walk(&records, |pos, record| {
            if record.op != OP_MESSAGE {
                return Ok(());
            }
            let (conn, time_ns) = message_header(record)?;
            if self.catalog.channel(conn).is_none() {
                return Err(format!("message references unknown connection {conn}"));
            }
            messages.push(RawMessage {
                channel_id: conn,
                log_time_ns: time_ns,
                publish_time_ns: time_ns,
                data: records.slice_ref(record.data),
                offset: block.offset + if loose { pos as u64 } else { 0 },
            });
            Ok(())
        });
        let error = walked.err().map(|(pos, detail)| {
            if loose {
                let offset = block.offset + pos as u64;
                self.err(format!("record at {offset}"), offset, detail)
            } else {
                self.chunk_err(block.offset, pos, detail)
            }
        });
        (messages, error)
    }
}

/// A block the scan is reading: its info, what it is, its message count per connection.
struct Pending {
    info: BlockInfo,
    kind: BlockKind,
    counts: BTreeMap<u32, u64>,
}

impl Pending {
    fn new(offset: u64, kind: BlockKind) -> Self {
        let info = BlockInfo {
            start_ns: u64::MAX,
            end_ns: 0,
            offset,
            message_count: Some(0),
        };
        Pending {
            info,
            kind,
            counts: BTreeMap::new(),
        }
    }
}

/// What the index or the scan found: becomes the catalog.
#[derive(Default)]
struct Found {
    channels: BTreeMap<u32, Channel>,
    counts: BTreeMap<u32, u64>,
    blocks: Vec<BlockInfo>,
    kinds: Vec<BlockKind>,
}

impl Found {
    /// Adds a block read to its end; empty ones are left out.
    fn push(&mut self, block: Pending) {
        if block.info.message_count == Some(0) {
            return;
        }
        for (conn, n) in block.counts {
            *self.counts.entry(conn).or_insert(0) += n;
        }
        self.blocks.push(block.info);
        self.kinds.push(block.kind);
    }

    fn into_catalog(self, indexed: bool) -> Catalog {
        let count = |id: &u32| self.counts.get(id).copied().unwrap_or(0);
        Catalog {
            message_counts: self.channels.keys().map(|id| (*id, count(id))).collect(),
            channels: self.channels.into_values().collect(),
            blocks: self.blocks,
            error: None,
            indexed,
        }
    }
}

/// Adds a connection or message record met in a scan to `channels` or `block`.
fn visit(
    channels: &mut BTreeMap<u32, Channel>,
    block: &mut Pending,
    record: &Record,
) -> Result<(), String> {
    match record.op {
        OP_CONNECTION => {
            let channel = parse_connection(record)?;
            channels.entry(channel.id).or_insert(channel);
        }
        OP_MESSAGE => {
            let (conn, time_ns) = message_header(record)?;
            if !channels.contains_key(&conn) {
                return Err(format!("message references unknown connection {conn}"));
            }
            *block.counts.entry(conn).or_insert(0) += 1;
            let info = &mut block.info;
            info.start_ns = info.start_ns.min(time_ns);
            info.end_ns = info.end_ns.max(time_ns);
            info.message_count = Some(info.message_count.unwrap_or(0) + 1);
        }
        _ => {}
    }
    Ok(())
}

/// Decompresses a bz2 or lz4 chunk of `size_bytes` uncompressed bytes, refusing an absurd size
/// before allocating for it.
fn inflate(compression: &[u8], compressed: &[u8], size_bytes: u32) -> Result<Vec<u8>, String> {
    let name = String::from_utf8_lossy(compression);
    if !matches!(compression, b"bz2" | b"lz4") {
        return Err(format!("unknown compression `{name}`"));
    }
    let compressed_bytes = compressed.len() as u64;
    let limit_bytes = MAX_CHUNK_BYTES
        .min(compressed_bytes.saturating_mul(MAX_INFLATE_RATIO) + INFLATE_SLACK_BYTES);
    if u64::from(size_bytes) > limit_bytes {
        return Err(format!(
            "uncompressed size {size_bytes} is absurd for {compressed_bytes} {name} bytes"
        ));
    }
    let size = size_bytes as usize;
    let mut out = Vec::with_capacity(size);
    let take_bytes = u64::from(size_bytes) + 1;
    let inflated = if compression == b"bz2" {
        bzip2::read::BzDecoder::new(compressed)
            .take(take_bytes)
            .read_to_end(&mut out)
    } else {
        lz4::Decoder::new(compressed).and_then(|d| d.take(take_bytes).read_to_end(&mut out))
    };
    inflated.map_err(|e| format!("{name} decompression failed: {e}"))?;
    if out.len() != size {
        let more = if out.len() > size { "more than " } else { "" };
        let got = out.len().min(size);
        return Err(format!(
            "chunk says {size} bytes uncompressed, {name} gave {more}{got}"
        ));
    }
    Ok(out)
}

/// One record, `u32 header_len, header, u32 data_len, data`, read from a buffer.
struct Record<'a> {
    op: u8,
    fields: Fields<'a>,
    data: &'a [u8],
    /// Position in the buffer of the first byte after the record.
    end: usize,
}

fn le_u32(buf: &[u8], pos: usize) -> Option<u32> {
    let bytes = buf.get(pos..pos.checked_add(4)?)?;
    Some(u32::from_le_bytes(bytes.try_into().ok()?))
}

/// `len` bytes of `buf` at `pos`, or what ran past the end.
fn bytes_at<'a>(buf: &'a [u8], pos: usize, len: usize, what: &str) -> Result<&'a [u8], String> {
    let left = buf.len().saturating_sub(pos);
    let bytes = buf.get(pos..pos.saturating_add(len));
    bytes.ok_or_else(|| format!("{what} of {len} bytes runs past the end ({left} left)"))
}

/// The `u32` length prefix at `pos`.
fn len_at(buf: &[u8], pos: usize, what: &str) -> Result<usize, String> {
    let left = buf.len().saturating_sub(pos);
    let len = le_u32(buf, pos).ok_or_else(|| format!("{what} needs 4 bytes, {left} left"))?;
    Ok(len as usize)
}

fn read_record(buf: &[u8], pos: usize) -> Result<Record<'_>, String> {
    let header_len = len_at(buf, pos, "header length")?;
    let header = bytes_at(buf, pos + 4, header_len, "header")?;
    let data_len_pos = pos + 4 + header_len;
    let data_len = len_at(buf, data_len_pos, "data length")?;
    let data = bytes_at(buf, data_len_pos + 4, data_len, "data")?;
    let fields = Fields::parse(header)?;
    let op = fields.u8("op")?;
    let end = data_len_pos + 4 + data_len;
    Ok(Record {
        op,
        fields,
        data,
        end,
    })
}

/// Walks the records of `buf` (a chunk's uncompressed data or a run of top-level records) in
/// order; an error carries the position in `buf` of the record that failed.
fn walk(
    buf: &[u8],
    mut visit: impl FnMut(usize, &Record) -> Result<(), String>,
) -> Result<(), (usize, String)> {
    let mut pos = 0;
    while pos < buf.len() {
        let record = read_record(buf, pos).map_err(|detail| (pos, detail))?;
        visit(pos, &record).map_err(|detail| (pos, detail))?;
        pos = record.end;
    }
    Ok(())
}

/// The `name=value` fields of a record header (values are binary).
struct Fields<'a>(Vec<(&'a [u8], &'a [u8])>);

impl<'a> Fields<'a> {
    fn parse(header: &'a [u8]) -> Result<Self, String> {
        let mut fields = Vec::new();
        let mut pos = 0;
        while pos < header.len() {
            let len = len_at(header, pos, "header field length")?;
            let field = bytes_at(header, pos + 4, len, "header field")?;
            let mut parts = field.splitn(2, |&b| b == b'=');
            match (parts.next(), parts.next()) {
                (Some(name), Some(value)) => fields.push((name, value)),
                _ => return Err(format!("header field at {pos} has no `=`")),
            }
            pos += 4 + field.len();
        }
        Ok(Fields(fields))
    }

    fn bytes(&self, name: &str) -> Result<&'a [u8], String> {
        let found = self
            .0
            .iter()
            .find(|(n, _)| *n == name.as_bytes())
            .map(|(_, v)| *v);
        found.ok_or_else(|| format!("missing header field `{name}`"))
    }

    fn array<const N: usize>(&self, name: &str) -> Result<[u8; N], String> {
        let value = self.bytes(name)?;
        let len = value.len();
        value
            .try_into()
            .map_err(|_| format!("header field `{name}` is {len} bytes, not {N}"))
    }

    fn u8(&self, name: &str) -> Result<u8, String> {
        let [value] = self.array(name)?;
        Ok(value)
    }

    fn u32(&self, name: &str) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.array(name)?))
    }

    fn u64(&self, name: &str) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.array(name)?))
    }

    /// A ROS time (`u32 sec, u32 nsec`) in nanoseconds.
    fn time_ns(&self, name: &str) -> Result<u64, String> {
        let [s0, s1, s2, s3, n0, n1, n2, n3] = self.array(name)?;
        let secs = u64::from(u32::from_le_bytes([s0, s1, s2, s3]));
        let nanos = u64::from(u32::from_le_bytes([n0, n1, n2, n3]));
        Ok(secs * 1_000_000_000 + nanos)
    }

    fn string(&self, name: &str) -> Result<String, String> {
        Ok(String::from_utf8_lossy(self.bytes(name)?).into_owned())
    }
}

/// The bag header's index_pos, conn_count and chunk_count.
fn parse_bag_header(record: &Record) -> Result<(u64, u32, u32), String> {
    if record.op != OP_BAG_HEADER {
        return Err(format!(
            "op is 0x{:02x}, not a bag header (0x03)",
            record.op
        ));
    }
    let fields = &record.fields;
    Ok((
        fields.u64("index_pos")?,
        fields.u32("conn_count")?,
        fields.u32("chunk_count")?,
    ))
}

/// A message data record's connection id and time.
fn message_header(record: &Record) -> Result<(u32, u64), String> {
    Ok((record.fields.u32("conn")?, record.fields.time_ns("time")?))
}

/// A connection record as a channel; the error names the connection as far as it is known.
fn parse_connection(record: &Record) -> Result<Channel, String> {
    let id = record
        .fields
        .u32("conn")
        .map_err(|d| format!("connection: {d}"))?;
    let topic = record
        .fields
        .string("topic")
        .map_err(|d| format!("connection {id}: {d}"))?;
    let fail = |d: String| format!("connection {id} ({topic}): connection header: {d}");
    let details = Fields::parse(record.data).map_err(fail)?;
    Ok(Channel {
        id,
        schema_name: details.string("type").map_err(fail)?,
        schema: Arc::from(details.string("message_definition").map_err(fail)?),
        topic,
        schema_encoding: "ros1msg".to_string(),
        message_encoding: MessageEncoding::Ros1,
        message_encoding_name: "ros1".to_string(),
    })
}

/// A chunk info record as a block; adds its per-connection counts to `counts`.
fn parse_chunk_info(record: &Record, counts: &mut BTreeMap<u32, u64>) -> Result<BlockInfo, String> {
    let fields = &record.fields;
    let version = fields.u32("ver")?;
    if version != 1 {
        return Err(format!("chunk info version {version}, expected 1"));
    }
    let entries = fields.u32("count")? as usize;
    if record.data.len() != entries.saturating_mul(8) {
        let data_bytes = record.data.len();
        return Err(format!("{entries} connection counts in {data_bytes} bytes"));
    }
    let mut message_count = 0u64;
    for entry in record.data.chunks_exact(8) {
        let (conn, n) = le_u32(entry, 0)
            .zip(le_u32(entry, 4))
            .ok_or("short count entry")?;
        *counts.entry(conn).or_insert(0) += u64::from(n);
        message_count += u64::from(n);
    }
    Ok(BlockInfo {
        start_ns: fields.time_ns("start_time")?,
        end_ns: fields.time_ns("end_time")?,
        offset: fields.u64("chunk_pos")?,
        message_count: Some(message_count),
    })
}

#[cfg(test)]
#[path = "bag_tests.rs"]
mod tests;
