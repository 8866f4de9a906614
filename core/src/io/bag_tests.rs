//! Tests of the ROS 1 bag reader: small bags written in memory by a tiny writer, damaged in
//! every way we can think of, and the two real bags in `shared/data`.

use std::collections::{BTreeMap, BTreeSet};
use std::io::Write;
use std::path::{Path, PathBuf};

use bytes::Bytes;
use proptest::prelude::*;

use super::*;

// ---------------------------------------------------------------- a tiny bag writer

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Packing {
    None,
    Bz2,
    Lz4,
    /// Top-level records without a chunk, as very old writers did.
    Loose,
}

struct Conn {
    id: u32,
    topic: &'static str,
    type_name: &'static str,
}

#[derive(Debug, Clone, PartialEq, Eq)]
struct Msg {
    conn: u32,
    sec: u32,
    nsec: u32,
    data: Vec<u8>,
}

impl Msg {
    fn time_ns(&self) -> u64 {
        u64::from(self.sec) * 1_000_000_000 + u64::from(self.nsec)
    }
}

struct Writer {
    conns: Vec<Conn>,
    chunks: Vec<(Packing, Vec<Msg>)>,
    /// Writes the index section and its position in the bag header (false: index_pos 0 and no
    /// index, like a bag whose recorder was killed).
    index: bool,
}

fn definition(type_name: &str) -> String {
    format!("# definition of {type_name}\nHeader header\nfloat32[] ranges\n")
}

fn header_fields(fields: &[(&str, &[u8])]) -> Vec<u8> {
    let mut out = Vec::new();
    for (name, value) in fields {
        out.extend(((name.len() + 1 + value.len()) as u32).to_le_bytes());
        out.extend(name.as_bytes());
        out.push(b'=');
        out.extend(*value);
    }
    out
}

fn record(fields: &[(&str, &[u8])], data: &[u8]) -> Vec<u8> {
    let header = header_fields(fields);
    let mut out = Vec::new();
    out.extend((header.len() as u32).to_le_bytes());
    out.extend(header);
    out.extend((data.len() as u32).to_le_bytes());
    out.extend(data);
    out
}

fn time(sec: u32, nsec: u32) -> [u8; 8] {
    let mut out = [0; 8];
    out[..4].copy_from_slice(&sec.to_le_bytes());
    out[4..].copy_from_slice(&nsec.to_le_bytes());
    out
}

fn connection_record(conn: &Conn) -> Vec<u8> {
    let definition = definition(conn.type_name);
    let details = header_fields(&[
        ("topic", conn.topic.as_bytes()),
        ("type", conn.type_name.as_bytes()),
        ("md5sum", b"0123456789abcdef0123456789abcdef"),
        ("message_definition", definition.as_bytes()),
        ("callerid", b"/test"),
    ]);
    let id = conn.id.to_le_bytes();
    record(
        &[
            ("op", &[0x07]),
            ("conn", &id),
            ("topic", conn.topic.as_bytes()),
        ],
        &details,
    )
}

fn bag_header(index_pos: u64, conn_count: u32, chunk_count: u32) -> Vec<u8> {
    let fields = [
        ("op", &[0x03][..]),
        ("index_pos", &index_pos.to_le_bytes()[..]),
        ("conn_count", &conn_count.to_le_bytes()[..]),
        ("chunk_count", &chunk_count.to_le_bytes()[..]),
    ];
    let header_len = header_fields(&fields).len();
    // rosbag pads header + data to 4096 bytes, so the first record starts at 13 + 4104.
    record(&fields, &vec![b' '; 4096 - header_len])
}

fn compress(packing: Packing, bytes: &[u8]) -> (&'static str, Vec<u8>) {
    match packing {
        Packing::None | Packing::Loose => ("none", bytes.to_vec()),
        Packing::Bz2 => {
            let mut encoder =
                bzip2::write::BzEncoder::new(Vec::new(), bzip2::Compression::default());
            encoder.write_all(bytes).unwrap();
            ("bz2", encoder.finish().unwrap())
        }
        Packing::Lz4 => {
            let mut encoder = lz4::EncoderBuilder::new().build(Vec::new()).unwrap();
            encoder.write_all(bytes).unwrap();
            let (out, result) = encoder.finish();
            result.unwrap();
            ("lz4", out)
        }
    }
}

impl Writer {
    fn conn(&self, id: u32) -> Option<&Conn> {
        self.conns.iter().find(|c| c.id == id)
    }

    fn build(&self) -> Vec<u8> {
        let chunk_count = self
            .chunks
            .iter()
            .filter(|(p, _)| *p != Packing::Loose)
            .count() as u32;
        let mut out = MAGIC.to_vec();
        out.extend(bag_header(0, self.conns.len() as u32, chunk_count));
        let mut written = BTreeSet::new();
        let mut infos = Vec::new();
        for (packing, msgs) in &self.chunks {
            let chunk_pos = out.len() as u64;
            let mut inner = Vec::new();
            let mut per_conn: BTreeMap<u32, Vec<u8>> = BTreeMap::new();
            for msg in msgs {
                if let Some(conn) = self.conn(msg.conn) {
                    if written.insert(conn.id) {
                        inner.extend(connection_record(conn));
                    }
                    let entries = per_conn.entry(conn.id).or_default();
                    entries.extend(time(msg.sec, msg.nsec));
                    entries.extend((inner.len() as u32).to_le_bytes());
                }
                let fields: [(&str, &[u8]); 3] = [
                    ("op", &[0x02]),
                    ("conn", &msg.conn.to_le_bytes()),
                    ("time", &time(msg.sec, msg.nsec)),
                ];
                inner.extend(record(&fields, &msg.data));
            }
            if *packing == Packing::Loose {
                out.extend(inner);
                continue;
            }
            let (name, compressed) = compress(*packing, &inner);
            let size = (inner.len() as u32).to_le_bytes();
            out.extend(record(
                &[
                    ("op", &[0x05]),
                    ("compression", name.as_bytes()),
                    ("size", &size),
                ],
                &compressed,
            ));
            for (conn, entries) in &per_conn {
                let count = ((entries.len() / 12) as u32).to_le_bytes();
                let fields: [(&str, &[u8]); 4] = [
                    ("op", &[0x04]),
                    ("ver", &1u32.to_le_bytes()),
                    ("conn", &conn.to_le_bytes()),
                    ("count", &count),
                ];
                out.extend(record(&fields, entries));
            }
            let first = msgs
                .iter()
                .min_by_key(|m| m.time_ns())
                .map_or([0; 8], |m| time(m.sec, m.nsec));
            let last = msgs
                .iter()
                .max_by_key(|m| m.time_ns())
                .map_or([0; 8], |m| time(m.sec, m.nsec));
            infos.push((chunk_pos, first, last, per_conn));
        }
        if self.index {
            let index_pos = out.len() as u64;
            for conn in &self.conns {
                out.extend(connection_record(conn));
            }
            for (chunk_pos, first, last, per_conn) in &infos {
                let mut counts = Vec::new();
                for (conn, entries) in per_conn {
                    counts.extend(conn.to_le_bytes());
                    counts.extend(((entries.len() / 12) as u32).to_le_bytes());
                }
                let fields: [(&str, &[u8]); 6] = [
                    ("op", &[0x06]),
                    ("ver", &1u32.to_le_bytes()),
                    ("chunk_pos", &chunk_pos.to_le_bytes()),
                    ("start_time", first),
                    ("end_time", last),
                    ("count", &(per_conn.len() as u32).to_le_bytes()),
                ];
                out.extend(record(&fields, &counts));
            }
            let at = find(&out, b"index_pos=", 0) + b"index_pos=".len();
            out[at..at + 8].copy_from_slice(&index_pos.to_le_bytes());
        }
        out
    }

    fn messages(&self) -> Vec<Msg> {
        self.chunks
            .iter()
            .flat_map(|(_, msgs)| msgs.iter().cloned())
            .collect()
    }
}

fn find(haystack: &[u8], needle: &[u8], from: usize) -> usize {
    from + haystack[from..]
        .windows(needle.len())
        .position(|w| w == needle)
        .expect("needle in bag")
}

fn msg(conn: u32, sec: u32, nsec: u32) -> Msg {
    Msg {
        conn,
        sec,
        nsec,
        data: format!("payload of {conn} at {sec}.{nsec:09}").into_bytes(),
    }
}

/// Two chunks, three connections: `/scan` twice (two publishers) and `/imu`.
fn sample(packings: [Packing; 2], index: bool) -> Writer {
    Writer {
        conns: vec![
            Conn {
                id: 0,
                topic: "/scan",
                type_name: "sensor_msgs/LaserScan",
            },
            Conn {
                id: 1,
                topic: "/imu",
                type_name: "sensor_msgs/Imu",
            },
            Conn {
                id: 2,
                topic: "/scan",
                type_name: "sensor_msgs/LaserScan",
            },
        ],
        chunks: vec![
            (
                packings[0],
                vec![
                    msg(0, 100, 5),
                    msg(1, 100, 7),
                    msg(0, 100, 900_000_000),
                    msg(1, 101, 0),
                ],
            ),
            (
                packings[1],
                vec![
                    msg(2, 101, 1),
                    msg(0, 102, 3),
                    msg(1, 102, 4),
                    msg(2, 103, 999_999_999),
                ],
            ),
        ],
        index,
    }
}

fn open(bytes: Vec<u8>) -> BagFile {
    BagFile::from_bytes(Path::new("test.bag"), Bytes::from(bytes)).expect("the magic is intact")
}

/// Every message of every block, in block order, and the errors met.
fn read_all(bag: &BagFile) -> (Vec<Msg>, Vec<ReadError>) {
    let mut messages = Vec::new();
    let mut errors = Vec::new();
    for index in 0..bag.catalog().blocks.len() {
        let (raw, error) = bag.load_block(index);
        messages.extend(raw.into_iter().map(|m| {
            assert_eq!(m.log_time_ns, m.publish_time_ns);
            Msg {
                conn: m.channel_id,
                sec: (m.log_time_ns / 1_000_000_000) as u32,
                nsec: (m.log_time_ns % 1_000_000_000) as u32,
                data: m.data.to_vec(),
            }
        }));
        errors.extend(error);
    }
    (messages, errors)
}

// ---------------------------------------------------------------- well-formed bags

#[test]
fn indexed_uncompressed_bag_lists_channels_blocks_and_messages() {
    let writer = sample([Packing::None, Packing::None], true);
    let bag = open(writer.build());
    let catalog = bag.catalog();
    assert!(catalog.indexed);
    assert_eq!(catalog.error, None);

    let scan = catalog.channel(0).unwrap();
    assert_eq!(scan.topic, "/scan");
    assert_eq!(scan.schema_name, "sensor_msgs/LaserScan");
    assert_eq!(scan.schema_encoding, "ros1msg");
    assert_eq!(&*scan.schema, definition("sensor_msgs/LaserScan"));
    assert_eq!(scan.message_encoding, MessageEncoding::Ros1);
    assert_eq!(scan.message_encoding_name, "ros1");
    assert_eq!(catalog.message_counts, vec![(0, 3), (1, 3), (2, 2)]);

    let offsets: Vec<u64> = catalog.blocks.iter().map(|b| b.offset).collect();
    assert_eq!(
        offsets[0], 4117,
        "the first chunk follows the padded bag header"
    );
    assert_eq!(catalog.blocks[0].start_ns, 100_000_000_005);
    assert_eq!(catalog.blocks[0].end_ns, 101_000_000_000);
    assert_eq!(catalog.blocks[1].end_ns, 103_999_999_999);
    assert_eq!(catalog.blocks[1].message_count, Some(4));

    let (messages, errors) = read_all(&bag);
    assert!(errors.is_empty(), "{errors:?}");
    assert_eq!(messages, writer.messages());
    let (second, _) = bag.load_block(1);
    assert!(
        second.iter().all(|m| m.offset == offsets[1]),
        "message offset is its chunk's"
    );
}

#[test]
fn bz2_and_lz4_chunks_read_like_uncompressed_ones() {
    for packings in [
        [Packing::Bz2, Packing::Bz2],
        [Packing::Lz4, Packing::Lz4],
        [Packing::Bz2, Packing::Lz4],
    ] {
        let writer = sample(packings, true);
        let bag = open(writer.build());
        assert_eq!(bag.catalog().error, None, "{packings:?}");
        let (messages, errors) = read_all(&bag);
        assert!(errors.is_empty(), "{packings:?}: {errors:?}");
        assert_eq!(messages, writer.messages(), "{packings:?}");
    }
}

#[test]
fn two_connections_on_one_topic_stay_two_channels() {
    let bag = open(sample([Packing::None, Packing::Lz4], true).build());
    let on_scan: Vec<u32> = bag
        .catalog()
        .channels
        .iter()
        .filter(|c| c.topic == "/scan")
        .map(|c| c.id)
        .collect();
    assert_eq!(on_scan, vec![0, 2]);
    let (messages, _) = read_all(&bag);
    assert_eq!(messages.iter().filter(|m| m.conn == 2).count(), 2);
}

#[test]
fn unindexed_bag_is_scanned_to_the_same_catalog() {
    for packings in [[Packing::None, Packing::None], [Packing::Bz2, Packing::Lz4]] {
        let indexed = open(sample(packings, true).build());
        let writer = sample(packings, false);
        let scanned = open(writer.build());
        let (a, b) = (indexed.catalog(), scanned.catalog());
        assert!(!b.indexed);
        assert_eq!(b.error, None);
        assert_eq!(a.channels, b.channels);
        assert_eq!(a.blocks, b.blocks);
        assert_eq!(a.message_counts, b.message_counts);
        assert_eq!(read_all(&scanned).0, writer.messages());
    }
}

#[test]
fn loose_top_level_messages_form_one_block() {
    // Loose records after a chunk, and before one (then with top-level connection records).
    for loose_first in [false, true] {
        let mut writer = sample([Packing::Loose, Packing::None], false);
        if !loose_first {
            writer.chunks.swap(0, 1);
        }
        let bytes = writer.build();
        let bag = open(bytes.clone());
        let catalog = bag.catalog();
        assert_eq!(catalog.error, None);
        assert_eq!(catalog.blocks.len(), 2);
        assert_eq!(catalog.message_counts, vec![(0, 3), (1, 3), (2, 2)]);
        assert_eq!(read_all(&bag).0, writer.messages());
        let (loose, error) = bag.load_block(usize::from(!loose_first));
        assert_eq!(error, None);
        for message in &loose {
            let record = read_record(&bytes, message.offset as usize).unwrap();
            assert_eq!(
                record.op, OP_MESSAGE,
                "a loose message's offset is its own record's"
            );
        }
    }
}

// ---------------------------------------------------------------- damage

#[path = "bag_damage_tests.rs"]
mod damage;

// ---------------------------------------------------------------- real bags

fn shared(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/data")
        .join(path)
}

/// The same bag with index_pos 0, so that it must be scanned.
fn unindexed_copy(path: &Path) -> BagFile {
    let mut bytes = std::fs::read(path).unwrap();
    let at = find(&bytes, b"index_pos=", 0) + 10;
    bytes[at..at + 8].fill(0);
    open(bytes)
}

fn counts_by_topic(bag: &BagFile) -> Vec<(String, String, u64)> {
    let catalog = bag.catalog();
    let mut out: Vec<_> = catalog
        .message_counts
        .iter()
        .map(|(id, n)| {
            let channel = catalog.channel(*id).unwrap();
            (channel.topic.clone(), channel.schema_name.clone(), *n)
        })
        .collect();
    out.sort();
    out
}

#[test]
fn laser_bag_has_360_scans_from_the_hokuyo() {
    let path = shared("laser-bag/demo_2022_frameid_fixed.bag");
    let bag = BagFile::open(&path).unwrap();
    assert!(bag.catalog().indexed);
    assert_eq!(bag.catalog().error, None);
    assert_eq!(
        counts_by_topic(&bag),
        vec![("/scan".into(), "sensor_msgs/LaserScan".into(), 360)]
    );
    let (messages, errors) = read_all(&bag);
    assert!(errors.is_empty(), "{errors:?}");
    assert_eq!(messages.len(), 360);
    let times: Vec<u64> = messages.iter().map(Msg::time_ns).collect();
    assert_eq!(times.iter().min(), Some(&1_282_836_370_970_876_375));
    assert_eq!(times.iter().max(), Some(&1_282_836_406_786_728_375));
    // ROS 1 LaserScan: Header { seq u32, stamp (u32, u32), frame_id string } first.
    let first = &messages[0].data;
    assert_eq!(&first[12..16], &5u32.to_le_bytes());
    assert_eq!(&first[16..21], b"laser");

    let scanned = unindexed_copy(&path);
    assert!(!scanned.catalog().indexed);
    assert_eq!(scanned.catalog().error, None);
    assert_eq!(scanned.catalog().blocks, bag.catalog().blocks);
    assert_eq!(read_all(&scanned).0, messages);
}

#[test]
fn husky_bag_has_imu_odometry_and_gps_in_bz2_chunks() {
    let path = shared("husky-imu-odom/test1.bag");
    let bag = BagFile::open(&path).unwrap();
    let expected: Vec<(String, String, u64)> = vec![
        ("/fix".into(), "sensor_msgs/NavSatFix".into(), 989),
        (
            "/husky_velocity_controller/odom".into(),
            "nav_msgs/Odometry".into(),
            3952,
        ),
        ("/imu/data".into(), "sensor_msgs/Imu".into(), 11865),
    ];
    assert!(bag.catalog().indexed);
    assert_eq!(counts_by_topic(&bag), expected);
    let (messages, errors) = read_all(&bag);
    assert!(errors.is_empty(), "{errors:?}");
    assert_eq!(messages.len(), 16_806);
    for (block, index) in bag.catalog().blocks.iter().zip(0..) {
        let (raw, _) = bag.load_block(index);
        assert_eq!(Some(raw.len() as u64), block.message_count);
        assert!(
            raw.iter()
                .all(|m| (block.start_ns..=block.end_ns).contains(&m.log_time_ns))
        );
    }

    let scanned = unindexed_copy(&path);
    assert!(!scanned.catalog().indexed);
    assert_eq!(counts_by_topic(&scanned), expected);
    assert_eq!(scanned.catalog().blocks, bag.catalog().blocks);
    assert_eq!(read_all(&scanned).0, messages);
}
