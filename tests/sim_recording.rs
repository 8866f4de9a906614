//! `sitescan sim` writes a recording laid out like a real robot's, byte-identical for the same
//! seed whatever the thread count, that sitescan and the Python peers read back.

use crate::common;

use std::process::Command;

use sitescan_core::io::{Message, Recording, Role};

fn sim(args: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_sitescan"))
        .arg("sim")
        .args(args)
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "sitescan sim {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn a_simulated_run_is_deterministic_and_reads_back_as_a_robot_recording() {
    let dir = common::scratch_dir("sim_recording");
    let a = dir.join("a.mcap");
    let b = dir.join("b.mcap");
    sim(&[
        "--site",
        "2",
        "--duration",
        "1.5",
        "--threads",
        "1",
        "--out",
        a.to_str().expect("utf8"),
    ]);
    sim(&[
        "--site",
        "2",
        "--duration",
        "1.5",
        "--threads",
        "2",
        "--out",
        b.to_str().expect("utf8"),
    ]);
    let bytes = std::fs::read(&a).expect("a");
    assert!(
        bytes == std::fs::read(&b).expect("b"),
        "same seed, same bytes, whatever the threads"
    );

    let rec = Recording::open(&a).expect("opens");
    let roles = rec.roles();
    assert_eq!(
        roles.topic_for(Role::RawScan),
        Some("/os_cloud_node/points")
    );
    assert_eq!(
        roles.topic_for(Role::RegisteredScan),
        Some("/lio_sam/mapping/cloud_registered_raw")
    );
    assert_eq!(
        roles.topic_for(Role::Odometry),
        Some("/lio_sam/mapping/odometry")
    );
    assert_eq!(roles.topic_for(Role::Imu), Some("/imu/data"));
    assert_eq!(roles.topic_for(Role::Scan2d), Some("/scan"));
    assert_eq!(
        roles.role_of("/sitescan/ground_truth"),
        Some(Role::GroundTruth)
    );
    assert_eq!(
        roles.role_of("/sitescan/ground_truth/labels"),
        Some(Role::GroundTruth)
    );
    assert!(
        roles.notes.is_empty(),
        "a LIO-SAM layout needs no notes: {:?}",
        roles.notes
    );

    let mut counts = std::collections::BTreeMap::<String, usize>::new();
    let mut truth = None;
    for raw in rec.raw_messages() {
        let raw = raw.expect("whole");
        let topic = rec.topic_of(&raw).expect("topic").to_string();
        *counts.entry(topic.clone()).or_default() += 1;
        if topic == "/sitescan/ground_truth" && truth.is_none() {
            // std_msgs/String: CDR header, u32 length, text, NUL.
            let text = &raw.data[8..raw.data.len() - 1];
            truth =
                Some(serde_json::from_slice::<serde_json::Value>(text).expect("ground truth JSON"));
        }
        if topic == "/os_cloud_node/points" && counts[&topic] == 1 {
            let Some(env) = rec.decode(&raw).expect("decodes") else {
                panic!("a cloud")
            };
            let Message::PointCloud(c) = env.message else {
                panic!("a cloud")
            };
            assert_eq!(
                c.len(),
                128 * 1024,
                "organized like ouster-ros, no-return points kept as zeros"
            );
            assert!(c.ring.is_some() && c.point_time_s.is_some());
            assert_eq!(c.frame_id, "os_sensor");
        }
    }
    assert_eq!(counts["/os_cloud_node/points"], 15);
    assert_eq!(counts["/lio_sam/mapping/cloud_registered_raw"], 15);
    assert_eq!(counts["/sitescan/ground_truth/labels"], 15);
    assert_eq!(counts["/lio_sam/mapping/odometry"], 15);
    assert_eq!(counts["/imu/data"], 300);
    assert!(
        (8..=9).contains(&counts["/scan"]),
        "5.5 Hz: {}",
        counts["/scan"]
    );
    let truth = truth.expect("ground truth");
    assert_eq!(truth["kind"], "site");
    assert!(
        !truth["truth"]["scaffolds"]
            .as_array()
            .expect("scaffolds")
            .is_empty()
    );

    // The real peer reads it with the embedded schemas.
    let out = Command::new(common::peer_python())
        .arg(common::repo_root().join("tests/peers/read_sitescan.py"))
        .arg(&a)
        .output()
        .expect("python");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let peer: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    for (topic, n) in &counts {
        assert_eq!(
            peer["topics"][topic]["count"].as_u64(),
            Some(*n as u64),
            "{topic}"
        );
    }
    let raw = &peer["topics"]["/os_cloud_node/points"]["first"];
    assert_eq!(
        (
            raw["width"].as_u64(),
            raw["height"].as_u64(),
            raw["point_step"].as_u64()
        ),
        (Some(1024), Some(128), Some(48))
    );
    assert_eq!(
        peer["topics"]["/sitescan/ground_truth"]["type"],
        "std_msgs/msg/String"
    );
}
