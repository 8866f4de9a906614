//! Tests of `mcap_read`.
use super::*;

fn record(opcode: u8, body: &[u8]) -> Vec<u8> {
    let mut out = vec![opcode];
    out.extend((body.len() as u64).to_le_bytes());
    out.extend(body);
    out
}

fn string(s: &str) -> Vec<u8> {
    let mut out = (s.len() as u32).to_le_bytes().to_vec();
    out.extend(s.as_bytes());
    out
}

/// Found by the `recording` fuzz target: a channel record whose topic length is ~4 GiB made
/// `mcap::parse_record` reserve that much memory for a record of a few bytes.
#[test]
fn huge_string_length_in_a_record_is_an_error_not_an_allocation() {
    let mut file = mcap::MAGIC.to_vec();
    file.extend(record(
        op::HEADER,
        &[string("ros2"), string("test")].concat(),
    ));
    let mut channel = vec![1, 0, 0, 0];
    channel.extend(0xFFFF_FFF0u32.to_le_bytes());
    channel.extend(b"/topic");
    file.extend(record(op::CHANNEL, &channel));
    file.extend(record(op::DATA_END, &[0; 4]));
    file.extend(record(op::FOOTER, &[0; 20]));
    file.extend(mcap::MAGIC);
    let mcap = McapFile::from_bytes(Path::new("t.mcap"), Bytes::from(file)).expect("opens");
    let error = mcap.catalog.error.as_ref().expect("damage reported");
    let text = error.to_string();
    assert!(text.contains("string of 4294967280 bytes"), "{text}");
    assert!(mcap.catalog.channels.is_empty());
}

/// A summary listing one chunk twice (see `chunk_listed_twice_in_the_index_falls_back_to_a_scan`
/// in bag_damage_tests.rs): refused, the scan reads the chunk once.
#[test]
fn chunk_indexed_twice_falls_back_to_scanning() {
    use crate::io::{McapWriter, Message};
    use crate::types::{PoseStamped, Time};
    let mut w = McapWriter::new(std::io::Cursor::new(Vec::new())).expect("writer");
    for i in 0..3 {
        let pose = PoseStamped {
            stamp: Time::from_ns(i),
            frame_id: "map".into(),
            pose: Default::default(),
        };
        w.write("/pose", Time::from_ns(i), &Message::Pose(pose))
            .expect("write");
    }
    let file = w.finish().expect("finish").into_inner();
    let footer = file.len() - 37;
    let summary_start =
        u64::from_le_bytes(file[footer + 9..footer + 17].try_into().unwrap()) as usize;
    let index = frame(&file, summary_start, file.len())
        .0
        .into_iter()
        .find(|r| r.opcode == op::CHUNK_INDEX)
        .expect("chunk index in the summary");
    let copy = file[index.offset..index.body.1].to_vec();
    let mut doubled = file[..index.body.1].to_vec();
    doubled.extend(&copy);
    doubled.extend(&file[index.body.1..]);
    // Footer: summary offsets moved by the copy, CRC not checked (0).
    let footer = doubled.len() - 37;
    let offsets = u64::from_le_bytes(doubled[footer + 17..footer + 25].try_into().unwrap());
    let moved = offsets + copy.len() as u64;
    doubled[footer + 17..footer + 25].copy_from_slice(&moved.to_le_bytes());
    doubled[footer + 25..footer + 29].copy_from_slice(&[0; 4]);
    assert_eq!(
        mcap::read::Summary::read(&doubled)
            .unwrap()
            .unwrap()
            .chunk_indexes
            .len(),
        2
    );
    let mcap = McapFile::from_bytes(Path::new("t.mcap"), Bytes::from(doubled)).expect("opens");
    assert!(!mcap.catalog.indexed);
    assert_eq!(mcap.catalog.blocks.len(), 1);
    assert_eq!(mcap.catalog.message_counts, vec![(1, 3)]);
    let text = mcap.catalog.error.as_ref().expect("noted").to_string();
    assert!(text.contains("two chunk indexes"), "{text}");
}

/// The same in the summary section, which `mcap::read::Summary` parses: the summary is
/// refused and the file is scanned instead.
#[test]
fn huge_string_length_in_the_summary_falls_back_to_scanning() {
    use crate::io::{McapWriter, Message};
    use crate::types::{PoseStamped, Time};
    let mut w = McapWriter::new(std::io::Cursor::new(Vec::new())).expect("writer");
    let pose = PoseStamped {
        stamp: Time::from_ns(5),
        frame_id: "map".into(),
        pose: Default::default(),
    };
    w.write("/pose", Time::from_ns(5), &Message::Pose(pose))
        .expect("write");
    let mut file = w.finish().expect("finish").into_inner();
    let footer = file.len() - 37;
    let summary_start =
        u64::from_le_bytes(file[footer + 9..footer + 17].try_into().unwrap()) as usize;
    let channel = frame(&file, summary_start, file.len())
        .0
        .into_iter()
        .find(|r| r.opcode == op::CHANNEL)
        .expect("channel in the summary");
    let topic_len = channel.body.0 + 4;
    file[topic_len..topic_len + 4].copy_from_slice(&0xFFFF_FFF0u32.to_le_bytes());
    let mcap = McapFile::from_bytes(Path::new("t.mcap"), Bytes::from(file)).expect("opens");
    assert!(!mcap.catalog.indexed);
    assert_eq!(mcap.catalog.channels.len(), 1);
    let text = mcap.catalog.error.as_ref().expect("noted").to_string();
    assert!(
        text.contains("summary unreadable") && text.contains("string of"),
        "{text}"
    );
}
