//! PointCloud2 decoding throughput from a large MCAP, next to the file's raw read speed (the
//! limit for an uncompressed file) and zstd's own decompression speed (the limit for a zstd
//! file). The Python peer (`benches/decode_pointcloud2_peer.py`) runs on the same files; the
//! driver `benches/decode_pointcloud2.sh` runs both and prints the table of BENCHMARKS.md.
//!
//! ```text
//! cargo bench -p sitescan-core --bench decode_pointcloud2 -- generate DIR [--clouds N] [--force]
//! cargo bench -p sitescan-core --bench decode_pointcloud2 -- measure DIR [--reps 3] [--json FILE]
//! cargo bench -p sitescan-core --bench decode_pointcloud2            # both, in target/bench-data
//! ```
//!
//! DIR must be absolute (cargo runs the binary in `core/`). Readers measured, each `--reps`
//! times (median): the raw read of the file (1 MB reads from the page cache); for zstd files
//! zstd alone on every chunk (all cores and one thread) and zstd the way `mcap_read.rs` calls
//! it; `Recording::messages()`; `raw_messages_on(..).map_ahead(decode)` (decoding in the
//! parallel read-ahead); and both suggested fixes together (a bench-local block source with
//! one-call zstd decompression, plus `map_ahead`).
//!
//! The generated files hold OS1-128-sized clouds (128 x 1024 organized points, the Ouster ROS
//! driver's field layout, point_step 48, is_dense false, ~18% no-return points as NaN) of a
//! simple site scene (ground, walls, a few boxes, sensor noise) so that zstd's ratio is close
//! to that of real recordings. `os1_128_none.mcap` has uncompressed chunks, `os1_128_zstd.mcap`
//! zstd chunks; both hold the same messages.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::time::Instant;

use rayon::prelude::*;
use sitescan_core::io::{
    BlockInfo, BlockSource, Catalog, Envelope, Message, MessageEncoding, MessageKind,
    MessageStream, RawMessage, ReadError, Recording, decode,
};
use sitescan_core::types::Time;

const ROWS: usize = 128;
const COLS: usize = 1024;
const POINT_STEP: usize = 48;
const TOPIC: &str = "/ouster/points";
const FILES: [(&str, Option<mcap::Compression>); 2] = [
    ("os1_128_none.mcap", None),
    ("os1_128_zstd.mcap", Some(mcap::Compression::Zstd)),
];

/// `sensor_msgs/msg/PointCloud2` as rosbag2 writes it (what `mcap-ros2-support` parses).
const SCHEMA: &str = "std_msgs/Header header\nuint32 height\nuint32 width\nPointField[] fields\nbool    is_bigendian\nuint32  point_step\nuint32  row_step\nuint8[] data\nbool is_dense\n\
================================================================================\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n\
================================================================================\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n\
================================================================================\nMSG: sensor_msgs/PointField\nuint8 INT8    = 1\nuint8 UINT8   = 2\nuint8 INT16   = 3\nuint8 UINT16  = 4\nuint8 INT32   = 5\nuint8 UINT32  = 6\nuint8 FLOAT32 = 7\nuint8 FLOAT64 = 8\nstring name\nuint32 offset\nuint8  datatype\nuint32 count\n";

#[path = "decode_pointcloud2/generate.rs"]
mod generate;
use generate::generate;

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    let default_dir =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/bench-data/decode_pointcloud2");
    let flag = |name: &str| args.iter().any(|a| a == name);
    let value = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let dir = args
        .get(1)
        .filter(|a| !a.starts_with("--") && !args[0].starts_with("--"))
        .map(PathBuf::from)
        .unwrap_or(default_dir);
    let clouds: usize = value("--clouds").map_or(176, |v| v.parse().expect("--clouds N"));
    let reps: usize = value("--reps").map_or(3, |v| v.parse().expect("--reps N"));
    // `cargo bench` passes --bench; `cargo test --all-targets` runs this binary without it, and
    // then it should not write and read 1.5 GB.
    let benching = std::env::args().any(|a| a == "--bench");
    let command = args
        .first()
        .map(String::as_str)
        .filter(|a| !a.starts_with("--"));
    match command {
        None if !benching => {
            eprintln!(
                "decode_pointcloud2: run it with `cargo bench` (see benches/decode_pointcloud2.sh)"
            );
        }
        Some("generate") => generate(&dir, clouds, flag("--force")),
        Some("measure") => measure(&dir, reps, value("--json").map(PathBuf::from)),
        // One reader on one file, for profilers: `decode-only FILE` (decoding messages already
        // in memory, one thread), `sitescan FILE`, `sitescan-ahead FILE`, `sitescan-fixed FILE`.
        Some("decode-only") => {
            let messages = raw_clouds(&dir);
            let bytes: usize = messages.iter().map(|m| m.len()).sum();
            let (s, (clouds, points)) = timed(reps, || decode_only(&messages));
            eprintln!(
                "{clouds} clouds, {points} points, median {s:.3} s, {:.1} Mpoints/s, {:.2} GB/s of messages",
                points as f64 / s / 1e6,
                bytes as f64 / s / 1e9
            );
        }
        Some(cmd @ ("sitescan" | "sitescan-ahead" | "sitescan-fixed")) => {
            let decode = match cmd {
                "sitescan" => sitescan_decode,
                "sitescan-ahead" => sitescan_decode_ahead,
                _ => sitescan_decode_fixed,
            };
            let (s, (clouds, points)) = timed(reps, || decode(&dir));
            eprintln!("{clouds} clouds, {points} points, median {s:.3} s");
        }
        None => {
            generate(&dir, clouds, false);
            measure(&dir, reps, None);
        }
        Some(other) => {
            eprintln!(
                "unknown command `{other}` (generate DIR | measure DIR | decode-only FILE | sitescan FILE | sitescan-ahead FILE | sitescan-fixed FILE)"
            );
            std::process::exit(2);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Measurement

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

thread_local! {
    /// Every repetition's seconds, by measurement name, for the JSON output.
    static RUNS: std::cell::RefCell<Vec<(String, Vec<f64>)>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Runs `f` `reps` times; the median of its seconds and the value of the last run.
fn timed<T>(reps: usize, f: impl FnMut() -> T) -> (f64, T) {
    timed_as("", reps, f)
}

/// [`timed`], noting every repetition under `name`.
fn timed_as<T>(name: &str, reps: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut secs = Vec::new();
    let mut last = None;
    for _ in 0..reps {
        let t = Instant::now();
        let v = std::hint::black_box(f());
        secs.push(t.elapsed().as_secs_f64());
        last = Some(v);
    }
    if !name.is_empty() {
        RUNS.with(|r| r.borrow_mut().push((name.to_string(), secs.clone())));
    }
    (median(secs), last.expect("reps >= 1"))
}

/// The file read from the page cache through a 1 MB buffer: the speed limit of any reader.
fn read_loop(path: &Path) -> u64 {
    let mut file = std::fs::File::open(path).expect("open");
    let mut buf = vec![0u8; 1 << 20];
    let mut n = 0u64;
    loop {
        match file.read(&mut buf).expect("read") {
            0 => return n,
            k => n += k as u64,
        }
    }
}

/// Every PointCloud2 of the file decoded through `Recording::messages()`: (clouds, points).
fn sitescan_decode(path: &Path) -> (u64, u64) {
    let recording = Recording::open(path).expect("open recording");
    let (mut clouds, mut points) = (0u64, 0u64);
    for envelope in recording.messages() {
        if let Message::PointCloud(cloud) = envelope.expect("decode").message {
            clouds += 1;
            points += cloud.len() as u64;
        }
    }
    (clouds, points)
}

/// The same decoding with `MessageStream::map_ahead`: each cloud decoded on a read-ahead
/// worker right after its chunk is loaded, which is what `Recording::messages()` does once
/// it decodes through `map_ahead` (see BENCHMARKS.md).
fn sitescan_decode_ahead(path: &Path) -> (u64, u64) {
    let recording = Recording::open(path).expect("open recording");
    let topics: Vec<&str> = recording
        .catalog()
        .channels
        .iter()
        .filter(|c| MessageKind::from_schema_name(&c.schema_name).is_some())
        .map(|c| c.topic.as_str())
        .collect();
    let (mut clouds, mut points) = (0u64, 0u64);
    let stream = recording
        .raw_messages_on(&topics)
        .map_ahead(|raw| recording.decode(&raw));
    for item in stream {
        let decoded = item.and_then(|d| d).expect("decode");
        if let Some(Envelope {
            message: Message::PointCloud(cloud),
            ..
        }) = decoded
        {
            clouds += 1;
            points += cloud.len() as u64;
        }
    }
    (clouds, points)
}

/// A chunked MCAP read the way `mcap_read.rs` would with the suggested fix: zstd chunks
/// decompressed in one call into a buffer of the declared size (no streaming decoder, no
/// zeroing, no window copy), CRC checked, records framed. Bench-only, for files with a summary.
struct BulkZstdFile {
    bytes: bytes::Bytes,
    catalog: Catalog,
    /// (compressed range, uncompressed size, CRC, compressed with zstd)
    chunks: Vec<(usize, usize, usize, u32, bool)>,
}

impl BulkZstdFile {
    fn open(path: &Path) -> Self {
        let file = std::fs::File::open(path).expect("open");
        // SAFETY: read-only map of a file nobody truncates during the bench.
        let map = unsafe { memmap2::Mmap::map(&file) }.expect("map");
        let bytes = bytes::Bytes::from_owner(map);
        let recording = Recording::open(path).expect("open recording");
        let summary = mcap::read::Summary::read(&bytes)
            .expect("summary")
            .expect("file has a summary");
        let mut catalog = recording.catalog().clone();
        catalog.blocks.clear();
        let mut chunks = Vec::new();
        for c in &summary.chunk_indexes {
            let start = c.compressed_data_offset().expect("offset") as usize;
            let head = c.chunk_start_offset as usize + 9;
            let crc = u32::from_le_bytes(bytes[head + 24..head + 28].try_into().expect("crc"));
            chunks.push((
                start,
                start + c.compressed_size as usize,
                c.uncompressed_size as usize,
                crc,
                c.compression == "zstd",
            ));
            catalog.blocks.push(BlockInfo {
                start_ns: c.message_start_time,
                end_ns: c.message_end_time,
                offset: c.chunk_start_offset,
                message_count: None,
            });
        }
        Self {
            bytes,
            catalog,
            chunks,
        }
    }
}

impl BlockSource for BulkZstdFile {
    fn catalog(&self) -> &Catalog {
        &self.catalog
    }

    fn load_block(&self, index: usize) -> (Vec<RawMessage>, Option<ReadError>) {
        let (start, end, size, crc, zstd) = self.chunks[index];
        let content = if zstd {
            // What mcap_read.rs would do: one call, straight into a buffer of `size` bytes.
            bytes::Bytes::from(zstd::bulk::decompress(&self.bytes[start..end], size).expect("zstd"))
        } else {
            self.bytes.slice(start..end)
        };
        assert!(crc == 0 || crc32fast::hash(&content) == crc, "chunk CRC");
        let mut messages = Vec::new();
        let mut pos = 0;
        while pos + 9 <= content.len() {
            let opcode = content[pos];
            let len =
                u64::from_le_bytes(content[pos + 1..pos + 9].try_into().expect("len")) as usize;
            let body = pos + 9..pos + 9 + len;
            if opcode == 0x05 {
                let b = &content[body.clone()];
                let log_time = u64::from_le_bytes(b[6..14].try_into().expect("time"));
                messages.push(RawMessage {
                    channel_id: u32::from(u16::from_le_bytes([b[0], b[1]])),
                    log_time_ns: log_time,
                    publish_time_ns: u64::from_le_bytes(b[14..22].try_into().expect("time")),
                    data: content.slice(body.start + 22..body.end),
                    offset: self.catalog.blocks[index].offset,
                });
            }
            pos = body.end;
        }
        (messages, None)
    }
}

/// Both suggested fixes together: [`BulkZstdFile`] for `mcap_read.rs`, and decoding in the
/// read-ahead (`map_ahead`) for `mod.rs`.
fn sitescan_decode_fixed(path: &Path) -> (u64, u64) {
    let source = BulkZstdFile::open(path);
    let ids: Vec<u32> = source
        .catalog
        .channels
        .iter()
        .filter(|c| MessageKind::from_schema_name(&c.schema_name) == Some(MessageKind::PointCloud2))
        .map(|c| c.id)
        .collect();
    let (mut clouds, mut points) = (0u64, 0u64);
    let stream = MessageStream::new(&source)
        .with_channels(ids)
        .map_ahead(|raw| decode(MessageKind::PointCloud2, MessageEncoding::Cdr, &raw.data));
    for item in stream {
        if let Message::PointCloud(cloud) = item.expect("read").expect("decode") {
            clouds += 1;
            points += cloud.len() as u64;
        }
    }
    (clouds, points)
}

/// The raw PointCloud2 messages of the file, in memory (for timing decoding alone).
fn raw_clouds(path: &Path) -> Vec<bytes::Bytes> {
    let recording = Recording::open(path).expect("open recording");
    recording
        .raw_messages()
        .map(|m| m.expect("raw message").data)
        .collect()
}

/// Decodes messages already in memory on one thread: (clouds, points).
fn decode_only(messages: &[bytes::Bytes]) -> (u64, u64) {
    let mut points = 0u64;
    for data in messages {
        match decode(MessageKind::PointCloud2, MessageEncoding::Cdr, data) {
            Ok(Message::PointCloud(cloud)) => points += cloud.len() as u64,
            other => panic!("not a cloud: {other:?}"),
        }
    }
    (messages.len() as u64, points)
}

/// The chunks' compressed byte ranges and uncompressed sizes, from the summary.
fn chunks(bytes: &[u8]) -> Vec<(usize, usize, usize)> {
    let summary = mcap::read::Summary::read(bytes)
        .expect("summary")
        .expect("file has a summary");
    summary
        .chunk_indexes
        .iter()
        .map(|c| {
            let start = c.compressed_data_offset().expect("offset") as usize;
            (
                start,
                start + c.compressed_size as usize,
                c.uncompressed_size as usize,
            )
        })
        .collect()
}

/// Decompresses every chunk with zstd alone (no parsing), each thread into its own reused
/// buffer: the limit for reading a zstd file.
fn zstd_all(bytes: &[u8], chunks: &[(usize, usize, usize)], parallel: bool) -> u64 {
    let one = |(buf, dec): &mut (Vec<u8>, zstd::bulk::Decompressor<'static>),
               c: &(usize, usize, usize)| {
        buf.clear();
        buf.reserve(c.2);
        dec.decompress_to_buffer(&bytes[c.0..c.1], buf)
            .expect("zstd") as u64
    };
    let init = || {
        (
            Vec::new(),
            zstd::bulk::Decompressor::new().expect("zstd context"),
        )
    };
    if parallel {
        chunks.par_iter().with_max_len(1).map_init(init, one).sum()
    } else {
        let mut state = init();
        chunks.iter().map(|c| one(&mut state, c)).sum()
    }
}

/// Decompresses every chunk (all cores) the way `mcap_read.rs` does today: a streaming decoder
/// reading into a fresh buffer, then the CRC. Shows what that costs next to zstd alone.
fn zstd_like_mcap_read(bytes: &[u8], chunks: &[(usize, usize, usize)]) -> u64 {
    chunks
        .par_iter()
        .with_max_len(1)
        .map(|c| {
            let mut out = Vec::with_capacity(c.2);
            zstd::stream::read::Decoder::new(&bytes[c.0..c.1])
                .and_then(|d| d.take(c.2 as u64 + 1).read_to_end(&mut out))
                .expect("zstd");
            std::hint::black_box(crc32fast::hash(&out));
            out.len() as u64
        })
        .sum()
}

#[derive(Default)]
struct Row {
    file: String,
    compression: String,
    file_bytes: u64,
    uncompressed_bytes: u64,
    clouds: u64,
    points: u64,
    raw_read_s: f64,
    sitescan_s: f64,
    sitescan_ahead_s: f64,
    sitescan_fixed_s: f64,
    zstd_parallel_s: Option<f64>,
    zstd_single_s: Option<f64>,
    zstd_like_mcap_read_s: Option<f64>,
}

fn measure(dir: &Path, reps: usize, json: Option<PathBuf>) {
    let threads = rayon::current_num_threads();
    eprintln!("measure: {reps} repetitions each, median; rayon threads {threads}");
    let gbs = |bytes: u64, s: f64| bytes as f64 / s / 1e9;
    let mut rows = Vec::new();
    for (name, compression) in FILES {
        let path = dir.join(name);
        if !path.exists() {
            eprintln!(
                "measure: {} is missing (run `generate` first)",
                path.display()
            );
            std::process::exit(1);
        }
        let mut row = Row {
            file: path.display().to_string(),
            compression: compression.map_or("none", |_| "zstd").into(),
            ..Row::default()
        };
        let bytes = std::fs::read(&path).expect("read file"); // also warms the page cache
        row.file_bytes = bytes.len() as u64;
        let chunk_list = chunks(&bytes);
        row.uncompressed_bytes = chunk_list.iter().map(|c| c.2 as u64).sum();

        let (s, n) = timed_as(&format!("{name}/raw_read"), reps, || read_loop(&path));
        assert_eq!(n, row.file_bytes);
        row.raw_read_s = s;
        eprintln!("  {name}: raw read {:.2} GB/s", gbs(n, s));

        if compression.is_some() {
            let (s, n) = timed_as(&format!("{name}/zstd_parallel"), reps, || {
                zstd_all(&bytes, &chunk_list, true)
            });
            assert_eq!(n, row.uncompressed_bytes);
            row.zstd_parallel_s = Some(s);
            eprintln!(
                "  {name}: zstd alone, {threads} threads {:.2} GB/s out",
                gbs(n, s)
            );
            let (s, _) = timed_as(&format!("{name}/zstd_single"), reps, || {
                zstd_all(&bytes, &chunk_list, false)
            });
            row.zstd_single_s = Some(s);
            eprintln!("  {name}: zstd alone, 1 thread {:.2} GB/s out", gbs(n, s));
            let (s, _) = timed_as(&format!("{name}/zstd_like_mcap_read"), reps, || {
                zstd_like_mcap_read(&bytes, &chunk_list)
            });
            row.zstd_like_mcap_read_s = Some(s);
            eprintln!(
                "  {name}: zstd as mcap_read.rs does it (stream decoder, fresh buffer, CRC), {threads} threads {:.2} GB/s out",
                gbs(n, s)
            );
        }
        drop(bytes);

        let (s, (clouds, points)) =
            timed_as(&format!("{name}/sitescan"), reps, || sitescan_decode(&path));
        row.sitescan_s = s;
        row.clouds = clouds;
        row.points = points;
        eprintln!(
            "  {name}: sitescan messages(): {clouds} clouds, {points} points, {:.1} Mpoints/s, {:.0} MB/s of file",
            points as f64 / s / 1e6,
            row.file_bytes as f64 / s / 1e6
        );
        let (s, counts) = timed_as(&format!("{name}/sitescan_ahead"), reps, || {
            sitescan_decode_ahead(&path)
        });
        assert_eq!(counts, (clouds, points));
        row.sitescan_ahead_s = s;
        eprintln!(
            "  {name}: sitescan map_ahead(decode): {:.1} Mpoints/s, {:.0} MB/s of file",
            points as f64 / s / 1e6,
            row.file_bytes as f64 / s / 1e6
        );
        let (s, counts) = timed_as(&format!("{name}/sitescan_fixed"), reps, || {
            sitescan_decode_fixed(&path)
        });
        assert_eq!(counts, (clouds, points));
        row.sitescan_fixed_s = s;
        eprintln!(
            "  {name}: sitescan with both fixes (bulk zstd + map_ahead): {:.1} Mpoints/s, {:.0} MB/s of file",
            points as f64 / s / 1e6,
            row.file_bytes as f64 / s / 1e6
        );
        rows.push(row);
    }

    println!(
        "| file | compression | file GB | clouds | valid points | raw read GB/s | zstd alone GB/s out (all cores / 1 thread) | sitescan messages() Mpoints/s (MB/s of file) | sitescan map_ahead Mpoints/s (MB/s of file) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for r in &rows {
        let zstd = match (r.zstd_parallel_s, r.zstd_single_s) {
            (Some(p), Some(s)) => format!(
                "{:.2} / {:.2}",
                gbs(r.uncompressed_bytes, p),
                gbs(r.uncompressed_bytes, s)
            ),
            _ => "-".into(),
        };
        let rate = |s: f64| {
            format!(
                "{:.1} ({:.0})",
                r.points as f64 / s / 1e6,
                r.file_bytes as f64 / s / 1e6
            )
        };
        println!(
            "| {} | {} | {:.3} | {} | {} | {:.2} | {} | {} | {} |",
            Path::new(&r.file)
                .file_name()
                .map_or("?".into(), |f| f.to_string_lossy()),
            r.compression,
            r.file_bytes as f64 / 1e9,
            r.clouds,
            r.points,
            gbs(r.file_bytes, r.raw_read_s),
            zstd,
            rate(r.sitescan_s),
            rate(r.sitescan_ahead_s),
        );
    }
    if let Some(json) = json {
        let items: Vec<serde_json::Value> = rows
            .iter()
            .map(|r| {
                serde_json::json!({
                    "file": r.file,
                    "compression": r.compression,
                    "file_bytes": r.file_bytes,
                    "uncompressed_bytes": r.uncompressed_bytes,
                    "clouds": r.clouds,
                    "points": r.points,
                    "raw_read_s": r.raw_read_s,
                    "sitescan_s": r.sitescan_s,
                    "sitescan_ahead_s": r.sitescan_ahead_s,
                    "sitescan_fixed_s": r.sitescan_fixed_s,
                    "zstd_parallel_s": r.zstd_parallel_s,
                    "zstd_single_s": r.zstd_single_s,
                    "zstd_like_mcap_read_s": r.zstd_like_mcap_read_s,
                    "threads": threads,
                    "reps": reps,
                })
            })
            .collect();
        let runs: serde_json::Map<String, serde_json::Value> = RUNS.with(|r| {
            r.borrow()
                .iter()
                .map(|(k, v)| (k.clone(), serde_json::json!(v)))
                .collect()
        });
        let out = serde_json::json!({ "files": items, "runs_s": runs });
        let text = serde_json::to_string_pretty(&out).expect("json");
        std::fs::write(&json, text + "\n").expect("write json");
    }
}
