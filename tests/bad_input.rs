//! Damaged recordings: truncated files, flipped bytes, wrong magic, unknown schemas, clouds
//! whose sizes disagree. Never a panic; a clear error that names the file, the place and the
//! byte offset; and every message before the damage is still delivered.

use crate::common;

use std::path::Path;

use bytes::Bytes;
use sitescan_core::io::{RawMessage, Recording, RecordingInfo};

struct Read {
    messages: Vec<RawMessage>,
    errors: Vec<String>,
}

fn read_all(name: &Path, bytes: Bytes) -> Result<Read, String> {
    let rec = Recording::from_bytes(name, bytes).map_err(|e| e.to_string())?;
    let mut messages = Vec::new();
    let mut errors = Vec::new();
    for item in rec.raw_messages() {
        match item {
            Ok(m) => {
                // Decoding damaged data must not panic either.
                if let Err(e) = rec.decode(&m) {
                    errors.push(e.to_string());
                }
                messages.push(m);
            }
            Err(e) => errors.push(e.to_string()),
        }
    }
    Ok(Read { messages, errors })
}

fn key(m: &RawMessage) -> (u64, u32, Vec<u8>) {
    (m.log_time_ns, m.channel_id, m.data.to_vec())
}

/// Cuts the file at many lengths: whatever was whole before the cut is delivered.
fn truncation_keeps_everything_before_the_cut(path: &Path) {
    let bytes = std::fs::read(path).expect("fixture");
    let name = path.file_name().expect("name");
    let full = read_all(Path::new(name), Bytes::from(bytes.clone())).expect("whole file reads");
    assert!(
        full.errors.is_empty(),
        "{}: {:?}",
        path.display(),
        full.errors
    );
    let full_rec =
        Recording::from_bytes(Path::new(name), Bytes::from(bytes.clone())).expect("opens");
    let mut block_starts: Vec<u64> = full_rec.catalog().blocks.iter().map(|b| b.offset).collect();
    block_starts.sort_unstable();
    let step = (bytes.len() / 300).max(1);
    for cut in (0..bytes.len()).step_by(step) {
        let what = format!("{} cut at {cut} of {}", path.display(), bytes.len());
        let got = match read_all(Path::new(name), Bytes::from(bytes[..cut].to_vec())) {
            Ok(r) => r,
            Err(e) => {
                assert!(
                    cut < 13,
                    "{what}: only a cut magic may refuse the file, got: {e}"
                );
                assert!(e.contains("byte 0"), "{what}: {e}");
                continue;
            }
        };
        assert!(!got.errors.is_empty(), "{what}: a cut file must say so");
        for e in &got.errors {
            assert!(
                e.contains(&*name.to_string_lossy()) && e.contains("at byte"),
                "{what}: error must name the file and offset: {e}"
            );
        }
        let delivered: std::collections::HashSet<_> = got.messages.iter().map(key).collect();
        let all: std::collections::HashSet<_> = full.messages.iter().map(key).collect();
        assert!(
            delivered.is_subset(&all),
            "{what}: delivered a message the file does not have"
        );
        // A message whose block ends before the cut (the next block starts before it) is whole.
        for m in &full.messages {
            let next_block = block_starts.iter().find(|&&s| s > m.offset);
            if next_block.is_some_and(|&s| s as usize <= cut) {
                assert!(
                    delivered.contains(&key(m)),
                    "{what}: lost a message of the block at {}",
                    m.offset
                );
            }
        }
    }
}

/// Flips bytes through the file: never a panic, whatever comes out.
fn flipped_bytes_never_panic(path: &Path) {
    let bytes = std::fs::read(path).expect("fixture");
    let name = Path::new(path.file_name().expect("name"));
    let step = (bytes.len() / 400).max(1);
    for at in (0..bytes.len()).step_by(step) {
        for mask in [0x01u8, 0x80, 0xff] {
            let mut b = bytes.clone();
            b[at] ^= mask;
            let rec = match Recording::from_bytes(name, Bytes::from(b)) {
                Ok(rec) => rec,
                Err(e) => {
                    assert!(e.to_string().contains("at byte"), "{e}");
                    continue;
                }
            };
            let _ = RecordingInfo::gather(&rec, true);
            for m in rec.messages().take(10_000) {
                if let Err(e) = m {
                    assert!(e.to_string().contains("at byte"), "{e}");
                }
            }
        }
    }
}

const LAYOUTS: [&str; 8] = [
    "ros2_zstd.mcap",
    "ros2_lz4_small_chunks.mcap",
    "ros2_unchunked.mcap",
    "ros2_uncompressed_chunks.mcap",
    "ros1_lz4.mcap",
    "ros1_plain.bag",
    "ros1_bz2.bag",
    "rosbags_ros2.mcap",
];

#[test]
fn truncated_files_deliver_every_message_before_the_cut() {
    let dir = common::fixtures_dir();
    for f in LAYOUTS {
        truncation_keeps_everything_before_the_cut(&dir.join(f));
    }
}

#[test]
fn flipped_bytes_give_errors_not_panics() {
    let dir = common::fixtures_dir();
    for f in LAYOUTS {
        flipped_bytes_never_panic(&dir.join(f));
    }
}

#[test]
fn a_flipped_byte_in_a_chunk_is_named_and_the_other_chunks_still_read() {
    // Uncompressed chunks carry a CRC: a flipped payload byte is caught as damage.
    let path = common::fixtures_dir().join("ros2_uncompressed_chunks.mcap");
    let bytes = std::fs::read(&path).expect("fixture");
    let rec =
        Recording::from_bytes(Path::new("f.mcap"), Bytes::from(bytes.clone())).expect("opens");
    let blocks = rec.catalog().blocks.clone();
    assert!(blocks.len() >= 3);
    let full: Vec<RawMessage> = rec
        .raw_messages()
        .map(|m| m.expect("whole file reads"))
        .collect();
    let in_damaged = full.iter().filter(|m| m.offset == blocks[1].offset).count();
    assert!(in_damaged > 0);
    let mut b = bytes;
    let target = blocks[1].offset as usize + 200;
    b[target] ^= 0x55;
    let got = read_all(Path::new("f.mcap"), Bytes::from(b)).expect("opens");
    assert!(
        got.errors
            .iter()
            .any(|e| e.contains(&format!("chunk at {}", blocks[1].offset)) && e.contains("CRC")),
        "{:?}",
        got.errors
    );
    assert_eq!(
        got.messages.len(),
        full.len() - in_damaged,
        "only the damaged chunk's messages are missing"
    );
    assert!(got.messages.iter().all(|m| m.offset != blocks[1].offset));
}

#[test]
fn wrong_magic_is_refused_with_the_file_and_offset() {
    let err = Recording::from_bytes(
        Path::new("notes.mcap"),
        Bytes::from_static(b"hello world, not a recording"),
    )
    .err()
    .expect("refused");
    let text = err.to_string();
    assert!(
        text.contains("notes.mcap") && text.contains("byte 0") && text.contains("not an MCAP"),
        "{text}"
    );
    let err = Recording::from_bytes(Path::new("old.bag"), Bytes::from_static(b"#ROSBAG V1.2\n"))
        .err()
        .expect("refused");
    assert!(err.to_string().contains("old.bag"), "{err}");
}

#[test]
fn a_cloud_whose_sizes_disagree_is_an_error_naming_topic_and_offset() {
    let path = common::fixtures_dir().join("bad_cloud.mcap");
    let rec = Recording::open(&path).expect("opens");
    let info = RecordingInfo::gather(&rec, true);
    let topic = info
        .topics
        .iter()
        .find(|t| t.topic == "/cloud/bad")
        .expect("topic");
    assert_eq!((topic.count, topic.decode_errors), (1, 1));
    let e = &info.errors[0];
    assert!(
        e.contains("bad_cloud.mcap")
            && e.contains("/cloud/bad")
            && e.contains("PointCloud2")
            && e.contains("at byte"),
        "{e}"
    );
    assert!(e.contains("row_step"), "says which sizes disagree: {e}");
}

#[test]
fn unknown_schemas_are_listed_but_not_decoded() {
    let rec = Recording::open(&common::fixtures_dir().join("ros2_zstd.mcap")).expect("opens");
    let info = RecordingInfo::gather(&rec, true);
    let weird = info
        .topics
        .iter()
        .find(|t| t.topic == "/weird")
        .expect("listed");
    assert!(!weird.decodable);
    assert!(weird.count > 0);
    assert!(info.complete, "{:?}", info.errors);
    assert!(
        rec.messages()
            .all(|m| m.is_ok_and(|e| &*e.topic != "/weird"))
    );
}

#[test]
fn info_of_a_truncated_file_reports_how_far_it_got() {
    let path = common::shared_data("husky-imu-odom/test1_ros2.mcap");
    let bytes = std::fs::read(&path).expect("data");
    let dir = common::scratch_dir("info_truncated");
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).expect("write");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_sitescan"))
        .args(["info", "--json"])
        .arg(&cut)
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(1), "a damaged file exits 1");
    let info: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json on stdout");
    assert_eq!(info["complete"], false);
    let read = info["message_count"].as_u64().expect("count");
    assert!(
        read > 5_000 && read < 16_806,
        "read {read} of 16806 messages"
    );
    assert!(info["read_until_ns"].as_u64().is_some());
    let errors = info["errors"].as_array().expect("errors");
    assert!(
        errors.iter().any(|e| e
            .as_str()
            .is_some_and(|s| s.contains("cut.mcap") && s.contains("at byte"))),
        "{errors:?}"
    );
    assert_eq!(info["indexed"], false, "no summary: scanned");
}
