//! Writes the seed corpus of the fuzz targets: small valid inputs that reach deep into the
//! readers and decoders.
//!
//!     cd fuzz && cargo run --example make_seeds -- seeds
//!
//! - `seeds/cdr_decode/`, `seeds/ros1_decode/`: one file per message variant, the first byte
//!   the index of its kind in `MessageKind::ALL` (what the targets read), the rest the message
//!   as `sitescan_core::io::encode` writes it.
//! - `seeds/recording/gen_*`: MCAPs (sitescan's own writer: CDR, zstd chunks, summary; and
//!   ROS 1 encoded ones, chunked and unchunked, with and without a summary) and ROS 1 bags
//!   (chunks stored `none`, `bz2`, `lz4`, loose records, with and without an index).
//!
//! Every file is a few hundred bytes to a few KB. Output is deterministic.

use std::collections::BTreeMap;
use std::io::{Cursor, Write};
use std::path::Path;

use nalgebra::{Translation3, UnitQuaternion, Vector3};
use sitescan_core::io::{McapWriter, Message, MessageKind, encode};
use sitescan_core::types::{
    CompressedImage, Image, Imu, LaserScan, OccupancyGrid, Odometry, Path as PathMsg, PointCloud,
    Pose3, PoseStamped, Time, TransformStamped, Twist,
};

fn pose(x: f64, yaw: f64) -> Pose3 {
    Pose3::from_parts(
        Translation3::new(x, 2.0 * x, 0.5),
        UnitQuaternion::from_euler_angles(0.0, 0.1, yaw),
    )
}

fn stamp(i: i64) -> Time {
    Time::from_sec_nsec(1_700_000_000 + i, 250_000_000)
}

/// Named message variants covering every kind and the optional parts of each.
fn messages() -> Vec<(&'static str, Message)> {
    let t = stamp(0);
    let mut cloud = PointCloud::new(t, "os_sensor");
    cloud.positions_m = vec![[1.0, 2.0, 3.0], [-1.0, 0.5, 0.25], [4.0, 4.0, -2.0]];
    cloud.intensity = vec![10.0, 20.0, 30.0];
    let mut cloud_tr = cloud.clone();
    cloud_tr.point_time_s = Some(vec![0.0, 0.05, 0.1]);
    cloud_tr.ring = Some(vec![0, 7, 127]);
    let empty_cloud = PointCloud::new(t, "velodyne");
    let imu = Imu {
        stamp: t,
        frame_id: "imu_link".into(),
        orientation: Some(UnitQuaternion::from_euler_angles(0.01, -0.02, 1.0)),
        angular_velocity_radps: Vector3::new(0.1, 0.2, 0.3),
        linear_acceleration_mps2: Vector3::new(0.0, 0.0, 9.81),
    };
    let imu_no_orientation = Imu {
        orientation: None,
        ..imu.clone()
    };
    let scan = LaserScan {
        stamp: t,
        frame_id: "laser".into(),
        angle_min_rad: -1.5,
        angle_max_rad: 1.5,
        angle_increment_rad: 0.5,
        time_increment_s: 0.001,
        scan_time_s: 0.1,
        range_min_m: 0.1,
        range_max_m: 30.0,
        ranges_m: vec![1.0, 2.0, f32::INFINITY, 3.5, 0.0, 4.0, 5.0],
        intensities: vec![100.0; 7],
    };
    let image = Image {
        stamp: t,
        frame_id: "camera".into(),
        width: 4,
        height: 2,
        encoding: "rgb8".into(),
        is_bigendian: false,
        step: 12,
        data: (0..24).collect(),
    };
    let compressed = CompressedImage {
        stamp: t,
        frame_id: "camera".into(),
        format: "jpeg".into(),
        data: vec![
            0xFF, 0xD8, 0xFF, 0xE0, 0, 16, b'J', b'F', b'I', b'F', 0, 0xFF, 0xD9,
        ],
    };
    let odom = Odometry {
        stamp: t,
        frame_id: "odom".into(),
        child_frame_id: "base_link".into(),
        frame_from_child: pose(1.0, 0.3),
        twist: Twist {
            linear_mps: Vector3::new(0.5, 0.0, 0.0),
            angular_radps: Vector3::new(0.0, 0.0, 0.1),
        },
    };
    let pose_stamped = |i: i64| PoseStamped {
        stamp: stamp(i),
        frame_id: "map".into(),
        pose: pose(i as f64, 0.1 * i as f64),
    };
    let path = PathMsg {
        stamp: t,
        frame_id: "map".into(),
        poses: (0..3).map(pose_stamped).collect(),
    };
    let empty_path = PathMsg {
        poses: Vec::new(),
        ..path.clone()
    };
    let grid = OccupancyGrid {
        stamp: t,
        frame_id: "map".into(),
        resolution_m: 0.05,
        width: 4,
        height: 3,
        map_from_grid: pose(-1.0, 0.0),
        data: vec![-1, 0, 100, 50, 0, 0, 0, 100, -1, -1, 0, 0],
    };
    let tf = |parent: &str, child: &str, x: f64| TransformStamped {
        stamp: t,
        parent_frame: parent.into(),
        child_frame: child.into(),
        parent_from_child: pose(x, 0.2),
    };
    vec![
        ("pointcloud2", Message::PointCloud(cloud)),
        ("pointcloud2_time_ring", Message::PointCloud(cloud_tr)),
        ("pointcloud2_empty", Message::PointCloud(empty_cloud)),
        ("imu", Message::Imu(imu)),
        ("imu_no_orientation", Message::Imu(imu_no_orientation)),
        ("laserscan", Message::LaserScan(scan)),
        ("image", Message::Image(image)),
        ("compressedimage", Message::CompressedImage(compressed)),
        ("odometry", Message::Odometry(odom)),
        ("path", Message::Path(path)),
        ("path_empty", Message::Path(empty_path)),
        ("occupancygrid", Message::OccupancyGrid(grid)),
        ("posestamped", Message::Pose(pose_stamped(1))),
        (
            "tfmessage",
            Message::Tf(vec![tf("map", "odom", 0.0), tf("odom", "base_link", 1.0)]),
        ),
        ("tfmessage_empty", Message::Tf(Vec::new())),
    ]
}

/// Topic names sitescan gives roles to, so that the role logic runs on the seeds too.
fn topic_of(kind: MessageKind) -> &'static str {
    match kind {
        MessageKind::PointCloud2 => "/points_raw",
        MessageKind::Imu => "/imu/data",
        MessageKind::LaserScan => "/scan",
        MessageKind::Image => "/camera/image_raw",
        MessageKind::CompressedImage => "/camera/image_raw/compressed",
        MessageKind::Odometry => "/lio_sam/mapping/odometry",
        MessageKind::Path => "/lio_sam/mapping/path",
        MessageKind::OccupancyGrid => "/map",
        MessageKind::PoseStamped => "/slam_out_pose",
        MessageKind::TfMessage => "/tf",
    }
}

fn kind_index(kind: MessageKind) -> u8 {
    MessageKind::ALL.iter().position(|&k| k == kind).unwrap() as u8
}

fn ros1_name(kind: MessageKind) -> String {
    let (p, t) = kind.package_and_type();
    format!("{p}/{t}")
}

fn write(dir: &Path, name: &str, bytes: &[u8]) {
    std::fs::write(dir.join(name), bytes).unwrap();
}

// ---------------------------------------------------------------- MCAP

/// sitescan's own writer: ROS 2 CDR, zstd chunks, full summary.
fn mcap_sitescan(msgs: &[(&str, Message)]) -> Vec<u8> {
    let mut w = McapWriter::new(Cursor::new(Vec::new())).unwrap();
    for (i, (_, m)) in msgs.iter().enumerate() {
        w.write(topic_of(m.kind()), stamp(i as i64 / 3), m).unwrap();
    }
    w.finish().unwrap().into_inner()
}

/// ROS 1 encoded messages in an MCAP (as `mcap convert` of a bag writes), via the mcap crate.
fn mcap_ros1(
    msgs: &[(&str, Message)],
    chunked: bool,
    compression: Option<mcap::Compression>,
) -> Vec<u8> {
    let mut w = mcap::WriteOptions::new()
        .profile("ros1")
        .use_chunks(chunked)
        .compression(compression)
        .create(Cursor::new(Vec::new()))
        .unwrap();
    let mut channels = BTreeMap::new();
    for (i, (_, m)) in msgs.iter().enumerate() {
        let kind = m.kind();
        let id = *channels.entry(kind).or_insert_with(|| {
            let name = ros1_name(kind);
            let schema = w
                .add_schema(
                    &name,
                    "ros1msg",
                    format!("# {name}\nHeader header\n").as_bytes(),
                )
                .unwrap();
            w.add_channel(schema, topic_of(kind), "ros1", &BTreeMap::new())
                .unwrap()
        });
        let t = stamp(i as i64).as_log_time();
        let header = mcap::records::MessageHeader {
            channel_id: id,
            sequence: i as u32,
            log_time: t,
            publish_time: t,
        };
        w.write_to_known_channel(&header, &encode(m, true)).unwrap();
    }
    w.finish().unwrap();
    w.into_inner().into_inner()
}

/// The data section only: everything up to the data-end record, then (`finished`) that record,
/// a footer without summary and the closing magic: a valid MCAP the reader has to scan. Not
/// finished, the file of a recorder that was killed.
fn without_summary(mcap: &[u8], finished: bool) -> Vec<u8> {
    assert!(mcap::read::Summary::read(mcap).unwrap().is_some());
    // Walk the top-level records, stop at DataEnd (opcode 0x0F).
    let mut pos = mcap::MAGIC.len();
    while pos + 9 <= mcap.len() {
        let op = mcap[pos];
        let len = u64::from_le_bytes(mcap[pos + 1..pos + 9].try_into().unwrap()) as usize;
        if op == 0x0F {
            let mut out = mcap[..pos].to_vec();
            if finished {
                out.extend_from_slice(&mcap[pos..pos + 9 + len]);
                out.push(0x02); // footer: summary_start 0, summary_offset_start 0, crc 0
                out.extend_from_slice(&20u64.to_le_bytes());
                out.extend_from_slice(&[0; 20]);
                out.extend_from_slice(mcap::MAGIC);
            }
            return out;
        }
        pos += 9 + len;
    }
    panic!("no data end record");
}

// ---------------------------------------------------------------- ROS 1 bag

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

fn ros_time(t: Time) -> [u8; 8] {
    let (sec, nsec) = t.to_sec_nsec();
    let mut out = [0; 8];
    out[..4].copy_from_slice(&(sec as u32).to_le_bytes());
    out[4..].copy_from_slice(&nsec.to_le_bytes());
    out
}

fn connection_record(id: u32, kind: MessageKind) -> Vec<u8> {
    let name = ros1_name(kind);
    let topic = topic_of(kind);
    let definition = format!("# {name}\nHeader header\n");
    let details = header_fields(&[
        ("topic", topic.as_bytes()),
        ("type", name.as_bytes()),
        ("md5sum", b"0123456789abcdef0123456789abcdef"),
        ("message_definition", definition.as_bytes()),
        ("callerid", b"/seed"),
    ]);
    record(
        &[
            ("op", &[0x07]),
            ("conn", &id.to_le_bytes()),
            ("topic", topic.as_bytes()),
        ],
        &details,
    )
}

#[derive(Clone, Copy, PartialEq)]
enum Packing {
    None,
    Bz2,
    Lz4,
    /// Top-level message records, no chunk.
    Loose,
}

fn compress(packing: Packing, bytes: &[u8]) -> (&'static str, Vec<u8>) {
    match packing {
        Packing::None | Packing::Loose => ("none", bytes.to_vec()),
        Packing::Bz2 => {
            let mut e = bzip2::write::BzEncoder::new(Vec::new(), bzip2::Compression::best());
            e.write_all(bytes).unwrap();
            ("bz2", e.finish().unwrap())
        }
        Packing::Lz4 => {
            let mut e = lz4::EncoderBuilder::new().build(Vec::new()).unwrap();
            e.write_all(bytes).unwrap();
            let (out, r) = e.finish();
            r.unwrap();
            ("lz4", out)
        }
    }
}

/// A bag of `msgs` in chunks of `per_chunk` messages packed as `packing`; with `index`, the
/// index section and its position in the bag header. No 4 KiB header padding (rosbag pads; the
/// reader does not need it and the fuzzer is better off without it), except with `pad`.
fn bag(
    msgs: &[(&str, Message)],
    packing: Packing,
    per_chunk: usize,
    index: bool,
    pad: bool,
) -> Vec<u8> {
    let mut conns: BTreeMap<MessageKind, u32> = BTreeMap::new();
    for (_, m) in msgs {
        let n = conns.len() as u32;
        conns.entry(m.kind()).or_insert(n);
    }
    let bag_header = |index_pos: u64, chunks: u32| {
        let fields = [
            ("op", &[0x03][..]),
            ("index_pos", &index_pos.to_le_bytes()[..]),
            ("conn_count", &(conns.len() as u32).to_le_bytes()[..]),
            ("chunk_count", &chunks.to_le_bytes()[..]),
        ];
        let padding = if pad {
            4096 - header_fields(&fields).len()
        } else {
            0
        };
        record(&fields, &vec![b' '; padding])
    };
    let groups: Vec<_> = msgs.chunks(per_chunk.max(1)).collect();
    let chunk_count = if packing == Packing::Loose {
        0
    } else {
        groups.len() as u32
    };
    let mut out = b"#ROSBAG V2.0\n".to_vec();
    let header_at = out.len();
    out.extend(bag_header(0, chunk_count));
    let mut written = Vec::new();
    let mut infos = Vec::new();
    let mut i = 0i64;
    for group in groups {
        let chunk_pos = out.len() as u64;
        let mut inner = Vec::new();
        let mut per_conn: BTreeMap<u32, Vec<u8>> = BTreeMap::new();
        let (mut first, mut last) = (None, None);
        for (_, m) in group {
            let id = conns[&m.kind()];
            if !written.contains(&id) {
                written.push(id);
                inner.extend(connection_record(id, m.kind()));
            }
            let t = stamp(i);
            i += 1;
            first = first.or(Some(t));
            last = Some(t);
            let entries = per_conn.entry(id).or_default();
            entries.extend(ros_time(t));
            entries.extend((inner.len() as u32).to_le_bytes());
            let fields: [(&str, &[u8]); 3] = [
                ("op", &[0x02]),
                ("conn", &id.to_le_bytes()),
                ("time", &ros_time(t)),
            ];
            inner.extend(record(&fields, &encode(m, true)));
        }
        if packing == Packing::Loose {
            out.extend(inner);
            continue;
        }
        let (name, compressed) = compress(packing, &inner);
        out.extend(record(
            &[
                ("op", &[0x05]),
                ("compression", name.as_bytes()),
                ("size", &(inner.len() as u32).to_le_bytes()),
            ],
            &compressed,
        ));
        for (conn, entries) in &per_conn {
            let fields: [(&str, &[u8]); 4] = [
                ("op", &[0x04]),
                ("ver", &1u32.to_le_bytes()),
                ("conn", &conn.to_le_bytes()),
                ("count", &((entries.len() / 12) as u32).to_le_bytes()),
            ];
            out.extend(record(&fields, entries));
        }
        infos.push((chunk_pos, first.unwrap(), last.unwrap(), per_conn));
    }
    if index && packing != Packing::Loose {
        let index_pos = out.len() as u64;
        for (&kind, &id) in &conns {
            out.extend(connection_record(id, kind));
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
                ("start_time", &ros_time(*first)),
                ("end_time", &ros_time(*last)),
                ("count", &(per_conn.len() as u32).to_le_bytes()),
            ];
            out.extend(record(&fields, &counts));
        }
        let header = bag_header(index_pos, chunk_count);
        out.splice(header_at..header_at + header.len(), header);
    }
    out
}

fn main() {
    let root = std::env::args().nth(1).unwrap_or_else(|| "seeds".into());
    let root = Path::new(&root);
    let msgs = messages();

    for (dir, ros1) in [("cdr_decode", false), ("ros1_decode", true)] {
        let dir = root.join(dir);
        std::fs::create_dir_all(&dir).unwrap();
        for (name, m) in &msgs {
            let mut bytes = vec![kind_index(m.kind())];
            bytes.extend(encode(m, ros1));
            write(&dir, &format!("gen_{name}"), &bytes);
        }
    }

    let dir = root.join("recording");
    std::fs::create_dir_all(&dir).unwrap();
    // One message of each kind, and a smaller mix with repeated topics across chunks.
    let one_each: Vec<_> = msgs
        .iter()
        .filter(|(n, _)| !n.contains('_'))
        .cloned()
        .collect();
    let few: Vec<_> = [
        "imu",
        "laserscan",
        "tfmessage",
        "imu",
        "odometry",
        "laserscan",
    ]
    .iter()
    .map(|want| msgs.iter().find(|(n, _)| n == want).unwrap().clone())
    .collect();

    let own = mcap_sitescan(&one_each);
    write(&dir, "gen_mcap_cdr_zstd_all_kinds.mcap", &own);
    write(&dir, "gen_mcap_cdr_zstd_few.mcap", &mcap_sitescan(&few));
    write(
        &dir,
        "gen_mcap_cdr_zstd_no_summary.mcap",
        &without_summary(&mcap_sitescan(&few), true),
    );
    write(
        &dir,
        "trunc_mcap_cdr_zstd_unfinished.mcap",
        &without_summary(&mcap_sitescan(&few), false),
    );
    write(
        &dir,
        "gen_mcap_ros1_chunked_none.mcap",
        &mcap_ros1(&few, true, None),
    );
    write(
        &dir,
        "gen_mcap_ros1_chunked_lz4.mcap",
        &mcap_ros1(&few, true, Some(mcap::Compression::Lz4)),
    );
    write(
        &dir,
        "gen_mcap_ros1_unchunked.mcap",
        &mcap_ros1(&few, false, None),
    );
    write(
        &dir,
        "gen_mcap_ros1_unchunked_no_summary.mcap",
        &without_summary(&mcap_ros1(&few, false, None), true),
    );

    write(
        &dir,
        "gen_bag_none_index.bag",
        &bag(&few, Packing::None, 3, true, false),
    );
    write(
        &dir,
        "gen_bag_bz2_index.bag",
        &bag(&few, Packing::Bz2, 3, true, false),
    );
    write(
        &dir,
        "gen_bag_lz4_index.bag",
        &bag(&few, Packing::Lz4, 3, true, false),
    );
    write(
        &dir,
        "gen_bag_none_no_index.bag",
        &bag(&few, Packing::None, 2, false, false),
    );
    // Regression: one chunk listed by two chunk infos (bag.rs refuses such an index now).
    let mut twice = bag(&few, Packing::Bz2, 3, true, false);
    let find = |b: &[u8], from: usize| {
        from + b[from..]
            .windows(10)
            .position(|w| w == b"chunk_pos=")
            .unwrap()
            + 10
    };
    let first = find(&twice, 0);
    let second = find(&twice, first);
    let pos: [u8; 8] = twice[first..first + 8].try_into().unwrap();
    twice[second..second + 8].copy_from_slice(&pos);
    write(&dir, "regress_bag_chunk_listed_twice.bag", &twice);
    let whole = bag(&few, Packing::Lz4, 2, true, false);
    write(&dir, "trunc_bag_lz4.bag", &whole[..whole.len() * 2 / 3]);
    write(
        &dir,
        "gen_bag_loose.bag",
        &bag(&few, Packing::Loose, 100, false, false),
    );
    write(
        &dir,
        "gen_bag_all_kinds_padded.bag",
        &bag(&one_each, Packing::None, 4, true, true),
    );

    check(root);
}

/// Every seed is valid: messages decode, recordings read to the end without damage.
fn check(root: &Path) {
    use sitescan_core::io::{MessageEncoding, Recording, RecordingInfo, decode};
    for (dir, encoding) in [
        ("cdr_decode", MessageEncoding::Cdr),
        ("ros1_decode", MessageEncoding::Ros1),
    ] {
        for entry in std::fs::read_dir(root.join(dir)).unwrap() {
            let path = entry.unwrap().path();
            let bytes = std::fs::read(&path).unwrap();
            let kind = MessageKind::ALL[usize::from(bytes[0]) % MessageKind::ALL.len()];
            if let Err(e) = decode(kind, encoding, &bytes[1..]) {
                panic!("{}: {e}", path.display());
            }
        }
    }
    for entry in std::fs::read_dir(root.join("recording")).unwrap() {
        let path = entry.unwrap().path();
        let bytes = std::fs::read(&path).unwrap();
        let len = bytes.len();
        let rec = Recording::from_bytes(&path, bytes.into()).unwrap();
        let decoded = rec.messages().filter(|m| m.is_ok()).count();
        let info = RecordingInfo::gather(&rec, true);
        let generated = path
            .file_name()
            .unwrap()
            .to_string_lossy()
            .starts_with("gen_");
        // The generated files must be perfect; truncated and regression ones and copied fixtures
        // are damaged on purpose.
        if generated {
            assert!(
                info.complete && decoded > 0,
                "{}: {decoded} decoded, {:?}",
                path.display(),
                info.errors
            );
        }
        println!(
            "{:50} {:>6} B {:>3} msgs decoded, indexed {}, errors {}",
            path.file_name().unwrap().to_string_lossy(),
            len,
            decoded,
            info.indexed,
            info.errors.len()
        );
    }
}
