//! Tests of the ROS 1 bag reader on damaged bags: bad magic, truncation, flipped bytes, absurd
//! or wrong sizes, unknown compression and connections, broken indexes. Each must give an error
//! that names what was wrong and where, keep what came before it, and never panic.

use super::*;

#[test]
fn bad_magic_is_refused_at_byte_0() {
    let mut bytes = sample([Packing::None, Packing::None], true).build();
    bytes[9] = b'1';
    let error = BagFile::from_bytes(Path::new("old.bag"), Bytes::from(bytes))
        .err()
        .unwrap();
    assert_eq!(error.offset, 0);
    assert!(error.detail.contains("not a ROS 1 bag v2.0"), "{error}");
    assert!(error.to_string().starts_with("old.bag: "), "{error}");
}

#[test]
fn missing_file_is_an_error_naming_it() {
    let error = BagFile::open(Path::new("/nonexistent/x.bag"))
        .err()
        .unwrap();
    assert_eq!(error.file, PathBuf::from("/nonexistent/x.bag"));
}

#[test]
fn truncated_bag_yields_a_prefix_of_its_messages_at_every_length() {
    for packings in [[Packing::None, Packing::None], [Packing::Bz2, Packing::Lz4]] {
        let writer = sample(packings, true);
        let full = writer.build();
        let all = writer.messages();
        for len in 0..full.len() {
            let prefix = Bytes::copy_from_slice(&full[..len]);
            let Ok(bag) = BagFile::from_bytes(Path::new("cut.bag"), prefix) else {
                assert!(
                    len < MAGIC.len(),
                    "only a cut magic is refused, not {len} bytes"
                );
                continue;
            };
            assert!(bag.catalog().error.is_some(), "a bag cut at {len} says so");
            let (messages, _) = read_all(&bag);
            assert_eq!(messages, all[..messages.len()], "cut at {len}");
        }
    }
}

#[test]
fn flipped_byte_anywhere_never_panics() {
    for packings in [
        [Packing::None, Packing::Loose],
        [Packing::Bz2, Packing::Lz4],
    ] {
        let full = sample(packings, true).build();
        for at in 0..full.len() {
            for mask in [0x01, 0x80, 0xff] {
                let mut bytes = full.clone();
                bytes[at] ^= mask;
                if let Ok(bag) = BagFile::from_bytes(Path::new("flip.bag"), Bytes::from(bytes)) {
                    let (messages, _) = read_all(&bag);
                    assert!(messages.len() <= 16, "flip at {at}");
                }
            }
        }
    }
}

proptest! {
    #[test]
    fn random_damage_never_panics(edits in prop::collection::vec((any::<usize>(), any::<u8>()), 1..8)) {
        let mut bytes = sample([Packing::Lz4, Packing::Bz2], true).build();
        let len = bytes.len();
        for (at, value) in edits {
            bytes[MAGIC.len() + at % (len - MAGIC.len())] = value;
        }
        let bag = open(bytes);
        let _ = read_all(&bag);
    }
}

#[test]
fn absurd_uncompressed_size_is_refused_before_allocating() {
    let mut bytes = sample([Packing::Lz4, Packing::None], true).build();
    let at = find(&bytes, b"size=", 4117) + 5;
    bytes[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
    let bag = open(bytes);
    let (messages, error) = bag.load_block(0);
    assert!(messages.is_empty());
    let error = error.unwrap();
    assert_eq!(
        (error.location.as_str(), error.offset),
        ("chunk at 4117", 4117)
    );
    assert!(error.detail.contains("absurd"), "{error}");
}

#[test]
fn uncompressed_size_mismatch_is_an_error() {
    let mut bytes = sample([Packing::Bz2, Packing::None], true).build();
    let at = find(&bytes, b"size=", 4117) + 5;
    let size = u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
    bytes[at..at + 4].copy_from_slice(&(size + 1).to_le_bytes());
    let (_, error) = open(bytes).load_block(0);
    assert!(
        error
            .unwrap()
            .detail
            .contains(&format!("{} bytes uncompressed, bz2 gave {size}", size + 1))
    );
}

#[test]
fn unknown_compression_names_the_chunk() {
    let mut bytes = sample([Packing::Lz4, Packing::None], true).build();
    let at = find(&bytes, b"compression=lz4", 0) + 12;
    bytes[at..at + 3].copy_from_slice(b"xz4");
    let (_, error) = open(bytes).load_block(0);
    let error = error.unwrap();
    assert_eq!(
        error.to_string(),
        "test.bag: chunk at 4117 at byte 4117: unknown compression `xz4`"
    );
}

#[test]
fn message_on_unknown_connection_ends_the_block_keeping_what_came_before() {
    let mut writer = sample([Packing::None, Packing::Bz2], true);
    writer.chunks[1].1.insert(2, msg(9, 102, 5));
    let bag = open(writer.build());
    assert!(
        bag.catalog().indexed,
        "the index knows nothing of connection 9"
    );
    let (messages, error) = bag.load_block(1);
    assert_eq!(messages.len(), 2);
    let error = error.unwrap();
    assert_eq!(
        error.location,
        format!("chunk at {}", bag.catalog().blocks[1].offset)
    );
    assert!(
        error
            .detail
            .ends_with("message references unknown connection 9"),
        "{error}"
    );

    writer.index = false;
    let scanned = open(writer.build());
    assert_eq!(
        scanned.catalog().blocks.len(),
        1,
        "the scan stops before the damaged chunk"
    );
    assert!(
        scanned
            .catalog()
            .error
            .as_ref()
            .unwrap()
            .detail
            .contains("unknown connection 9")
    );
}

#[test]
fn damaged_index_falls_back_to_a_scan() {
    let writer = sample([Packing::Lz4, Packing::None], true);
    let mut bytes = writer.build();
    let at = find(&bytes, b"chunk_pos=", 0) + 10;
    bytes[at] ^= 0x40;
    let bag = open(bytes);
    let catalog = bag.catalog();
    assert!(!catalog.indexed);
    assert_eq!(catalog.message_counts, vec![(0, 3), (1, 3), (2, 2)]);
    assert_eq!(read_all(&bag).0, writer.messages());
    let error = catalog.error.as_ref().unwrap();
    assert_eq!(error.location, "index");
    assert!(error.detail.contains("no chunk record"), "{error}");
}

/// One chunk listed by two chunk infos (found by probing the reader with the fuzz seeds'
/// writer: a 47 KB bag listing one 337-byte bz2 chunk 400 times made a read take 13 s and
/// 670 MB): the index is refused and the scan reads every chunk once.
#[test]
fn chunk_listed_twice_in_the_index_falls_back_to_a_scan() {
    let writer = sample([Packing::Bz2, Packing::None], true);
    let mut bytes = writer.build();
    let first = find(&bytes, b"chunk_pos=", 0) + 10;
    let second = find(&bytes, b"chunk_pos=", first) + 10;
    let pos: [u8; 8] = bytes[first..first + 8].try_into().unwrap();
    bytes[second..second + 8].copy_from_slice(&pos);
    let bag = open(bytes);
    let catalog = bag.catalog();
    assert!(!catalog.indexed);
    assert_eq!(catalog.blocks.len(), 2);
    assert_eq!(read_all(&bag).0, writer.messages());
    let error = catalog.error.as_ref().unwrap();
    assert_eq!(error.location, "index");
    assert!(error.detail.contains("two chunk infos"), "{error}");
}

#[test]
fn missing_connection_type_names_the_connection() {
    let mut bytes = sample([Packing::None, Packing::None], false).build();
    let at = find(&bytes, b"type=sensor_msgs/LaserScan", 0);
    bytes[at..at + 4].copy_from_slice(b"tipe");
    let bag = open(bytes);
    let error = bag.catalog().error.as_ref().unwrap();
    assert_eq!(error.location, "chunk at 4117");
    assert!(
        error
            .detail
            .contains("connection 0 (/scan): connection header: missing header field `type`"),
        "{error}"
    );
}
