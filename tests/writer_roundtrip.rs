//! sitescan's own MCAP output: what it writes reads back identically, and the real peers
//! (PyPI mcap + mcap-ros2-support) decode it with the embedded schemas.

use crate::common;

use nalgebra::{Translation3, UnitQuaternion, Vector3};
use sitescan_core::io::{McapWriter, Message, Recording, encode};
use sitescan_core::types::{
    CompressedImage, Image, Imu, LaserScan, OccupancyGrid, Odometry, Path, PointCloud, Pose3,
    PoseStamped, Time, TransformStamped, Twist,
};

fn pose(x: f64, yaw: f64) -> Pose3 {
    Pose3::from_parts(
        Translation3::new(x, -x, 0.5),
        UnitQuaternion::from_euler_angles(0.1, -0.2, yaw),
    )
}

/// One message of every kind sitescan writes, on its usual topic.
fn samples() -> Vec<(&'static str, Message)> {
    let t = Time::from_sec_nsec(1_700_000_000, 123_456_789);
    let cloud = PointCloud {
        stamp: t,
        frame_id: "os_sensor".into(),
        positions_m: (0..50)
            .map(|i| [i as f32 * 0.5, -(i as f32), 1.25])
            .collect(),
        intensity: (0..50).map(|i| i as f32).collect(),
        point_time_s: Some((0..50).map(|i| i as f32 * 0.002).collect()),
        ring: Some((0..50).map(|i| (i % 128) as u16).collect()),
    };
    let registered = PointCloud {
        frame_id: "map".into(),
        point_time_s: None,
        ring: None,
        ..cloud.clone()
    };
    vec![
        ("/os_cloud_node/points", Message::PointCloud(cloud)),
        (
            "/lio_sam/mapping/cloud_registered_raw",
            Message::PointCloud(registered),
        ),
        (
            "/imu/data",
            Message::Imu(Imu {
                stamp: t,
                frame_id: "imu_link".into(),
                orientation: Some(UnitQuaternion::from_euler_angles(0.0, 0.1, 1.0)),
                angular_velocity_radps: Vector3::new(0.1, -0.2, 0.3),
                linear_acceleration_mps2: Vector3::new(0.0, 0.0, 9.81),
            }),
        ),
        (
            "/imu/raw",
            Message::Imu(Imu {
                stamp: t,
                frame_id: "imu_link".into(),
                orientation: None,
                angular_velocity_radps: Vector3::new(1.0, 2.0, 3.0),
                linear_acceleration_mps2: Vector3::new(0.5, 0.0, 9.7),
            }),
        ),
        (
            "/scan",
            Message::LaserScan(LaserScan {
                stamp: t,
                frame_id: "laser".into(),
                angle_min_rad: -3.1,
                angle_max_rad: 3.1,
                angle_increment_rad: 0.01,
                time_increment_s: 1e-4,
                scan_time_s: 0.18,
                range_min_m: 0.15,
                range_max_m: 12.0,
                ranges_m: vec![1.0, 2.5, f32::INFINITY, 0.0],
                intensities: vec![47.0, 12.0, 0.0, 0.0],
            }),
        ),
        (
            "/lio_sam/mapping/odometry",
            Message::Odometry(Odometry {
                stamp: t,
                frame_id: "map".into(),
                child_frame_id: "base_link".into(),
                frame_from_child: pose(3.0, 0.7),
                twist: Twist::planar(0.8, 0.0, 0.2),
            }),
        ),
        (
            "/lio_sam/mapping/path",
            Message::Path(Path {
                stamp: t,
                frame_id: "map".into(),
                poses: (0..3)
                    .map(|i| PoseStamped {
                        stamp: t,
                        frame_id: "map".into(),
                        pose: pose(f64::from(i), 0.1),
                    })
                    .collect(),
            }),
        ),
        (
            "/map",
            Message::OccupancyGrid(OccupancyGrid {
                stamp: t,
                frame_id: "map".into(),
                resolution_m: 0.05,
                width: 3,
                height: 2,
                map_from_grid: pose(-1.0, 0.0),
                data: vec![-1, 0, 100, 50, 0, -1],
            }),
        ),
        (
            "/goal_pose",
            Message::Pose(PoseStamped {
                stamp: t,
                frame_id: "map".into(),
                pose: pose(2.0, -1.0),
            }),
        ),
        (
            "/tf",
            Message::Tf(vec![
                TransformStamped {
                    stamp: t,
                    parent_frame: "map".into(),
                    child_frame: "odom".into(),
                    parent_from_child: pose(0.0, 0.0),
                },
                TransformStamped {
                    stamp: t,
                    parent_frame: "odom".into(),
                    child_frame: "base_link".into(),
                    parent_from_child: pose(1.0, 0.3),
                },
            ]),
        ),
        (
            "/bev/image",
            Message::Image(Image {
                stamp: t,
                frame_id: "map".into(),
                width: 2,
                height: 2,
                encoding: "rgb8".into(),
                is_bigendian: false,
                step: 6,
                data: (0..12).collect(),
            }),
        ),
        (
            "/camera/compressed",
            Message::CompressedImage(CompressedImage {
                stamp: t,
                frame_id: "cam".into(),
                format: "jpeg".into(),
                data: vec![0xFF, 0xD8, 0xFF, 0xD9],
            }),
        ),
    ]
}

fn assert_close(a: &Message, b: &Message) {
    match (a, b) {
        (Message::PointCloud(a), Message::PointCloud(b)) => {
            assert_eq!(
                (a.stamp, &a.frame_id, &a.positions_m, &a.intensity, &a.ring),
                (b.stamp, &b.frame_id, &b.positions_m, &b.intensity, &b.ring)
            );
            match (&a.point_time_s, &b.point_time_s) {
                (Some(x), Some(y)) => assert!(x.iter().zip(y).all(|(p, q)| (p - q).abs() < 1e-8)),
                (x, y) => assert_eq!(x.is_some(), y.is_some()),
            }
        }
        (a, b) => assert_eq!(a, b),
    }
}

#[test]
fn sitescan_mcap_reads_back_identically_in_both_encodings() {
    let dir = common::scratch_dir("writer_roundtrip");
    let path = dir.join("out.mcap");
    let mut writer = McapWriter::create(&path).expect("create");
    let samples = samples();
    for (i, (topic, m)) in samples.iter().enumerate() {
        writer
            .write(
                topic,
                Time::from_sec_nsec(1_700_000_001, i as u32 * 1000),
                m,
            )
            .expect("write");
    }
    writer.finish().expect("finish");
    let rec = Recording::open(&path).expect("reads");
    assert!(rec.catalog().indexed, "summary written");
    let back: Vec<_> = rec.messages().map(|m| m.expect("decodes")).collect();
    assert_eq!(back.len(), samples.len());
    for ((topic, m), e) in samples.iter().zip(&back) {
        assert_eq!(&*e.topic, *topic);
        assert_close(m, &e.message);
        // ROS 1 serialization round-trips through the same decoders.
        let ros1 = encode(m, true);
        let decoded =
            sitescan_core::io::decode(m.kind(), sitescan_core::io::MessageEncoding::Ros1, &ros1)
                .expect("ros1");
        assert_close(m, &decoded);
    }
}

#[test]
fn the_python_peer_decodes_sitescan_output_with_the_embedded_schemas() {
    let dir = common::scratch_dir("writer_peer");
    let path = dir.join("out.mcap");
    let mut writer = McapWriter::create(&path).expect("create");
    for (i, (topic, m)) in samples().iter().enumerate() {
        for k in 0..3u32 {
            writer
                .write(
                    topic,
                    Time::from_sec_nsec(1_700_000_001 + i64::from(k), i as u32),
                    m,
                )
                .expect("write");
        }
    }
    writer.finish().expect("finish");
    let out = std::process::Command::new(common::peer_python())
        .arg(common::repo_root().join("tests/peers/read_sitescan.py"))
        .arg(&path)
        .output()
        .expect("python runs");
    assert!(
        out.status.success(),
        "peer failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let got: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(got["profile"], "ros2");
    let topics = got["topics"].as_object().expect("topics");
    for (topic, m) in samples() {
        let t = &topics[topic];
        assert_eq!(t["type"], m.kind().ros2_name(), "{topic}");
        assert_eq!(
            (
                t["schema_encoding"].as_str(),
                t["message_encoding"].as_str()
            ),
            (Some("ros2msg"), Some("cdr"))
        );
        assert_eq!(t["count"], 3, "{topic}");
    }
    let cloud = &topics["/os_cloud_node/points"]["first"];
    assert_eq!(cloud["width"], 50);
    assert_eq!(cloud["fields"][4][0], "t");
    assert_eq!(
        cloud["data_len"],
        50 * cloud["point_step"].as_u64().expect("step")
    );
    assert_eq!(
        topics["/imu/data"]["first"]["angular_velocity"],
        serde_json::json!([0.1, -0.2, 0.3])
    );
    assert_eq!(topics["/imu/raw"]["first"]["orientation_covariance0"], -1.0);
    assert_eq!(topics["/scan"]["first"]["ranges"][1], 2.5);
    assert_eq!(
        topics["/lio_sam/mapping/odometry"]["first"]["child_frame_id"],
        "base_link"
    );
    assert_eq!(topics["/lio_sam/mapping/path"]["first"]["poses"], 3);
    assert_eq!(
        topics["/map"]["first"]["data"],
        serde_json::json!([-1, 0, 100, 50, 0, -1])
    );
    assert_eq!(
        topics["/tf"]["first"]["children"],
        serde_json::json!(["odom", "base_link"])
    );
    assert_eq!(topics["/bev/image"]["first"]["data_len"], 12);
}

#[test]
fn the_same_input_writes_the_same_bytes() {
    let dir = common::scratch_dir("writer_determinism");
    let write = |name: &str| {
        let path = dir.join(name);
        let mut w = McapWriter::create(&path).expect("create");
        for (i, (topic, m)) in samples().iter().enumerate() {
            w.write(topic, Time::from_ns(i as i64), m).expect("write");
        }
        w.finish().expect("finish");
        std::fs::read(path).expect("read")
    };
    assert_eq!(write("a.mcap"), write("b.mcap"));
}
