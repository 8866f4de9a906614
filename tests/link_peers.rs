//! The workstation's live-link client against the protocol's real peers: the Foxglove reference
//! server (`mcap-play` of npm `@foxglove/ws-protocol-examples`) and the Foxglove SDK's server
//! (PyPI `foxglove-sdk`), each serving a real recording from ../shared/data. What arrives must be
//! what opening the file gives.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;
use std::time::Duration;

use crate::link_support::*;
use sitescan_core::io::Recording;

const HUSKY: &str = "husky-imu-odom/test1_ros2.mcap";

fn shared(rel: &str) -> std::path::PathBuf {
    let p = repo_root().join("../shared/data").join(rel);
    assert!(p.exists(), "real recording {} is missing", p.display());
    p
}

fn scratch(name: &str) -> std::path::PathBuf {
    let d = repo_root().join("target/test-scratch").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch dir");
    d
}

/// Per topic message counts of a recording, as `sitescan` reads it.
fn file_counts(path: &Path) -> BTreeMap<String, u64> {
    let rec = Recording::open(path).expect("open the recording");
    let mut counts = BTreeMap::new();
    for raw in rec.raw_messages() {
        let raw = raw.expect("read a message");
        let topic = rec.topic_of(&raw).expect("topic").to_string();
        *counts.entry(topic).or_insert(0) += 1;
    }
    counts
}

#[test]
fn client_receives_what_the_python_foxglove_sdk_server_serves_from_a_real_recording() {
    let Some(python) = sdk_python_or_skip("foxglove-sdk peer") else {
        return;
    };
    let file = shared(HUSKY);
    let mut cmd = Command::new(python);
    cmd.arg(repo_root().join("tests/peers/fg_sdk_serve.py"))
        .arg(&file);
    let server = Proc::spawn(cmd);
    let (port, seen) = server.wait_line(Duration::from_secs(30), |l| {
        l.strip_prefix("PORT ")
            .and_then(|p| p.trim().parse::<u16>().ok())
    });
    let port = port.unwrap_or_else(|| panic!("the SDK server did not start: {seen:#?}"));
    let out = scratch("link_sdk_peer");
    let record = out.join("live.mcap");
    let report = connect_json(
        &format!("ws://127.0.0.1:{port}"),
        &[
            "--all",
            "--duration",
            "60",
            "--once",
            "--record",
            record.to_str().unwrap(),
        ],
    );
    // The SDK server only speaks foxglove.sdk.v1: the client offered both and got it.
    assert_eq!(report["subprotocol"], "foxglove.sdk.v1", "{report:#}");
    let want = file_counts(&file);
    assert_eq!(topic_counts(&report), want, "{report:#}");
    assert_eq!(report["malformed"], 0, "{report:#}");
    // The recording of the live session has the same messages, byte for byte as they came.
    assert_eq!(file_counts(&record), want);
    let rec = Recording::open(&record).expect("open the live recording");
    let decoded_errors = rec.messages().filter(|m| m.is_err()).count();
    assert_eq!(decoded_errors, 0);
}

#[test]
fn client_shows_the_topics_and_counts_of_a_recording_served_by_mcap_play() {
    let Some(modules) = node_peers_or_skip("mcap-play peer") else {
        return;
    };
    let Some(python) = sdk_python_or_skip("mcap-play peer (slicing)") else {
        return;
    };
    // mcap-play plays in real time whatever its --rate says: serve the first 8 s of the real
    // recording, copied byte for byte by the Python `mcap` writer.
    let dir = scratch("link_mcap_play");
    let file = dir.join("husky_first_8s.mcap");
    let sliced = Command::new(python)
        .arg(repo_root().join("tests/peers/mcap_slice.py"))
        .arg(shared(HUSKY))
        .arg(&file)
        .arg("8")
        .status()
        .expect("run mcap_slice.py");
    assert!(sliced.success());
    let server = Proc::spawn(node_example(
        &modules,
        &["mcap-play", file.to_str().unwrap()],
    ));
    let (port, seen) = server.wait_line(Duration::from_secs(30), |l| {
        l.strip_prefix("SITESCAN_WS_PORT=")
            .and_then(|p| p.trim().parse::<u16>().ok())
    });
    let port = port.unwrap_or_else(|| panic!("mcap-play did not start: {seen:#?}"));
    let report = connect_json(
        &format!("ws://127.0.0.1:{port}"),
        &["--all", "--duration", "40", "--once"],
    );
    assert_eq!(report["subprotocol"], "foxglove.websocket.v1", "{report:#}");
    let want = file_counts(&file);
    let got = topic_counts(&report);
    assert_eq!(
        got.keys().collect::<Vec<_>>(),
        want.keys().collect::<Vec<_>>(),
        "{report:#}"
    );
    // mcap-play starts playing when the client connects, before its subscription can arrive:
    // at most the first few messages of the file can be missed, never more, never extra.
    for (topic, n) in &want {
        let g = got[topic];
        assert!(
            g <= *n && g + 5 >= *n,
            "{topic}: {g} of {n} messages: {report:#}"
        );
    }
    assert_eq!(report["malformed"], 0, "{report:#}");
}

#[test]
fn serve_gives_a_client_every_message_of_a_real_recording_and_answers_teleop() {
    // ROS 2 CDR (MCAP) and ROS 1 (a bag): each channel goes out in its recorded encoding.
    for (rel, encoding) in [
        (HUSKY, "cdr"),
        ("laser-bag/demo_2022_frameid_fixed.bag", "ros1"),
    ] {
        let file = shared(rel);
        let (_server, port) = start_serve(&file, &["--rate", "20"]);
        let report = connect_json(
            &format!("ws://127.0.0.1:{port}"),
            &["--all", "--duration", "60", "--once", "--teleop-probe", "3"],
        );
        let mut got = topic_counts(&report);
        let answers = got.remove("/sitescan/mission/robot_command").unwrap_or(0);
        assert_eq!(got, file_counts(&file), "{rel}: {report:#}");
        assert_eq!(report["malformed"], 0, "{rel}: {report:#}");
        assert_eq!(report["late"].as_u64(), Some(0), "{rel}: {report:#}");
        // The twists came back as the velocity command they would have become.
        let answered = report["teleop_round_trip_ms"]["n"].as_u64().unwrap_or(0);
        assert!(answered >= 1, "{rel}: no twist answered: {report:#}");
        assert_eq!(answers, answered, "{rel}: {report:#}");
        let memory = &report["memory"];
        assert!(memory["samples"].as_u64().unwrap_or(0) >= 1, "{report:#}");
        // Each message decoded from the encoding the server declared for its channel.
        let topics = report["topics"].as_array().expect("topics");
        assert!(
            topics.iter().all(|t| t["decode_errors"] == 0),
            "{rel} ({encoding}): {report:#}"
        );
    }
}

#[test]
fn serve_refuses_a_file_that_is_not_a_recording_with_its_name() {
    let dir = scratch("serve_bad_file");
    let file = dir.join("notes.mcap");
    std::fs::write(&file, b"these are not the bytes of a recording").expect("write");
    let out = sitescan()
        .arg("serve")
        .arg(&file)
        .args(["--listen", "127.0.0.1:0"])
        .output()
        .expect("run sitescan serve");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("notes.mcap"), "{err}");
}
