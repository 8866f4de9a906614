//! The `sitescan` command line as a user runs it.

use crate::common;

use std::process::Command;

fn sitescan(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_sitescan"))
        .args(args)
        .output()
        .expect("sitescan runs")
}

#[test]
fn no_command_without_a_display_says_so_and_lists_the_commands() {
    // With no command sitescan opens the workstation window; without a display it cannot.
    let out = Command::new(env!("CARGO_BIN_EXE_sitescan"))
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .expect("sitescan runs");
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("info"));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no display"));
}

#[test]
fn help_lists_the_commands_and_the_screenshot_option() {
    let out = sitescan(&["--help"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("info") && text.contains("--screenshot"),
        "{text}"
    );
}

#[test]
fn info_json_has_the_documented_keys_and_true_counts() {
    let file = common::shared_data("ouster-os1-128/OS-1-128_v2.3.0_1024x10_lb_n3.mcap");
    let out = sitescan(&["info", "--json", "--check", file.to_str().expect("utf8")]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let info: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    for key in [
        "file",
        "format",
        "message_encodings",
        "indexed",
        "message_count",
        "start_ns",
        "end_ns",
        "duration_s",
        "topics",
        "role_notes",
        "errors",
        "complete",
        "read_until_ns",
        "checked",
    ] {
        assert!(info.get(key).is_some(), "missing key {key}");
    }
    assert_eq!(info["format"], "mcap");
    assert_eq!(info["message_encodings"], serde_json::json!(["cdr"]));
    assert_eq!(info["message_count"], 9);
    let topics = info["topics"].as_array().expect("topics");
    let raw = topics
        .iter()
        .find(|t| t["topic"] == "/os_cloud_node/points")
        .expect("raw topic");
    for key in [
        "topic",
        "type",
        "schema_encoding",
        "message_encoding",
        "decodable",
        "role",
        "role_source",
        "primary",
        "count",
        "first_ns",
        "last_ns",
        "rate_hz",
        "decode_errors",
    ] {
        assert!(raw.get(key).is_some(), "missing topic key {key}");
    }
    assert_eq!(raw["type"], "sensor_msgs/msg/PointCloud2");
    assert_eq!(raw["role"], "raw_scan");
    assert_eq!(raw["role_source"], "well_known_name");
    assert_eq!(raw["count"], 3);
    assert!((raw["rate_hz"].as_f64().expect("rate") - 10.0).abs() < 0.05);
}

#[test]
fn info_text_and_role_overrides() {
    let file = common::shared_data("husky-imu-odom/test1.bag");
    let f = file.to_str().expect("utf8");
    let out = sitescan(&["info", f]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success());
    assert!(text.contains("ROS 1 bag v2.0"), "{text}");
    assert!(
        text.contains("11865") && text.contains("3952") && text.contains("989"),
        "{text}"
    );
    let out = sitescan(&[
        "info",
        "--json",
        "--role",
        "/husky_velocity_controller/odom=none",
        f,
    ]);
    let info: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    let odom = info["topics"]
        .as_array()
        .expect("topics")
        .iter()
        .find(|t| t["topic"] == "/husky_velocity_controller/odom")
        .expect("odom");
    assert_eq!(odom["role"], serde_json::Value::Null);
    assert_eq!(odom["role_source"], "override");
    let bad = sitescan(&["info", "--role", "/x=bogus", f]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("unknown role"));
}

#[test]
fn a_missing_file_is_a_clear_error() {
    let out = sitescan(&["info", "/nonexistent/run.mcap"]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("/nonexistent/run.mcap") && err.contains("cannot"),
        "{err}"
    );
}

/// `--order nearest-first` runs seed 0's order as the mission itself: it walks exactly what the
/// baseline walks (the planned order, 25 s into the demo site, has walked 6.50 m to its 6.48).
#[test]
fn run_with_seed_0s_order_walks_what_its_baseline_walks() {
    let out = sitescan(&[
        "run",
        "--max-duration",
        "25",
        "--order",
        "nearest-first",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    let path_m = summary["path_m"].as_f64().expect("path_m");
    assert!(
        path_m > 1.0,
        "the robot walked after its scanning motion: {summary}"
    );
    assert_eq!(
        summary["baseline_path_m"].as_f64(),
        Some(path_m),
        "{summary}"
    );
    assert_eq!(
        summary["viewpoints_scanned"],
        summary["baseline"]["viewpoints_scanned"]
    );
    let bad = sitescan(&["run", "--order", "shortest", "--max-duration", "1"]);
    assert!(!bad.status.success());
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("planned or nearest-first"), "{err}");
}

#[test]
fn run_records_the_mission_topics_and_a_journal_with_the_documented_keys() {
    let dir = common::scratch_dir("cli_run");
    let mcap = dir.join("demo.mcap");
    let journal = dir.join("demo.mcap.journal.jsonl");
    let _ = std::fs::remove_file(&journal);
    let mcap_arg = mcap.to_str().expect("utf8");
    // 12 s: the initial scanning motion (10 s) and the first plan.
    let out = sitescan(&["run", "--max-duration", "12", "--out", mcap_arg, "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    for key in [
        "scaffolds_total",
        "scaffolds_scanned",
        "coverage",
        "collisions",
        "path_m",
        "duration_s",
        "baseline_path_m",
        "nearest_first_tour_m",
        "tour_path_m",
        "done",
    ] {
        assert!(summary.get(key).is_some(), "missing key {key}: {summary}");
    }
    assert!(
        summary["scaffolds_total"].as_u64().unwrap_or(0) >= 4,
        "{summary}"
    );
    assert_eq!(summary["done"], false, "12 s is not a whole mission");
    assert_eq!(summary["collisions"], 0);

    let text = std::fs::read_to_string(&journal).expect("the journal beside the recording");
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).expect("each journal line is JSON"))
        .collect();
    assert_eq!(summary["journal_lines"].as_u64(), Some(lines.len() as u64));
    assert_eq!(lines[0]["decision"], "state_changed");
    assert_eq!(lines[0]["to"]["state"], "initial_scan");
    assert!(lines.iter().any(|l| l["decision"] == "scaffold_status"));

    let info = sitescan(&["info", "--json", mcap_arg]);
    assert!(
        info.status.success(),
        "{}",
        String::from_utf8_lossy(&info.stderr)
    );
    let info: serde_json::Value = serde_json::from_slice(&info.stdout).expect("json");
    let topics: Vec<&str> = info["topics"]
        .as_array()
        .expect("topics")
        .iter()
        .filter_map(|t| t["topic"].as_str())
        .collect();
    for topic in [
        "/lio_sam/mapping/cloud_registered_raw",
        "/lio_sam/mapping/odometry",
        "/imu/data",
        "/sitescan/mission/state",
        "/sitescan/mission/decisions",
        "/sitescan/mission/scaffolds",
        "/sitescan/mission/detections",
    ] {
        assert!(topics.contains(&topic), "{topic} missing from {topics:?}");
    }
}
