//! `sitescan eval detect` and `sitescan sim dataset` as a user runs them, on two small sites.

use crate::common;

use std::process::Command;

fn sitescan(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_sitescan"))
        .args(args)
        .output()
        .expect("sitescan runs")
}

/// `sitescan eval detect ARGS --json`: the report, after checking that it succeeded.
fn eval_detect_json(args: &[&str]) -> serde_json::Value {
    let out = sitescan(&[&["eval", "detect"], args, &["--json"]].concat());
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("the report is JSON")
}

#[test]
fn eval_detect_json_has_the_documented_keys_and_sane_values() {
    let out = sitescan(&["eval", "detect", "--sites", "0..2", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    for key in [
        "precision",
        "recall",
        "f1",
        "f1_oriented",
        "height_mae_m",
        "position_mae_m",
        "sites",
        "scaffolds",
        "excluded",
    ] {
        assert!(report.get(key).is_some(), "key {key} missing: {report}");
    }
    assert_eq!(report["sites"], 2);
    assert!(
        report["scaffolds"].as_u64().expect("count") >= 4,
        "{report}"
    );
    for key in ["precision", "recall", "f1", "f1_oriented"] {
        let v = report[key].as_f64().expect("a ratio");
        assert!((0.5..=1.0).contains(&v), "{key} = {v}");
    }
    let position = report["position_mae_m"].as_f64().expect("metres");
    assert!((0.0..1.5).contains(&position), "position error {position}");
}

#[test]
fn a_missing_onnx_model_is_named_in_the_error() {
    let out = sitescan(&[
        "eval",
        "detect",
        "--sites",
        "0",
        "--detector",
        "onnx:no-such-model.onnx",
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no-such-model.onnx"), "{err}");
}

#[test]
fn an_onnx_model_runs_through_the_whole_evaluation() {
    // The committed test model has random weights: its scores say nothing; the pipeline
    // (BEV composite, letterbox, tract, decoding, NMS, map-frame boxes, matching) must run.
    let model = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../tests/data/yolo/yolov5n-320.onnx"
    );
    let report = eval_detect_json(&["--sites", "0", "--detector", &format!("onnx:{model}")]);
    assert_eq!(report["sites"].as_u64(), Some(1));
    assert!(report["scaffolds"].as_u64().is_some_and(|n| n > 0));
}

#[test]
fn the_shipped_bev_model_finds_the_scaffolds_of_sites_it_was_not_trained_on() {
    // assets/models/sitescan-bev-yolov8n-320.onnx was trained on sites 200-499 only.
    let model = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../assets/models/sitescan-bev-yolov8n-320.onnx"
    );
    let report = eval_detect_json(&[
        "--sites",
        "0..2",
        "--detector",
        &format!("onnx:{model}"),
        "--min-score",
        "0.5",
    ]);
    for key in ["precision", "recall", "f1"] {
        let v = report[key].as_f64().unwrap_or(0.0);
        assert!(v >= 0.8, "{key} = {v}: {report}");
    }
}

#[test]
fn sim_dataset_writes_the_yolo_layout_with_normalised_labels() {
    let dir = common::scratch_dir("sim_dataset");
    let out = sitescan(&[
        "sim",
        "dataset",
        "--sites",
        "1",
        "--out",
        dir.to_str().expect("utf8"),
        "--size",
        "320",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let yaml = std::fs::read_to_string(dir.join("data.yaml")).expect("data.yaml");
    assert!(yaml.contains("names: [scaffold]"), "{yaml}");
    assert!(dir.join("images/train/site_00001.png").exists());
    assert!(dir.join("images/val").is_dir() && dir.join("labels/val").is_dir());
    let labels = std::fs::read_to_string(dir.join("labels/train/site_00001.txt")).expect("labels");
    assert!(labels.lines().count() >= 2, "{labels}");
    for line in labels.lines() {
        let f: Vec<f64> = line
            .split_whitespace()
            .map(|v| v.parse().expect("number"))
            .collect();
        assert_eq!(f.len(), 5, "{line}");
        assert_eq!(f[0], 0.0, "class scaffold");
        assert!(f[1..].iter().all(|v| (0.0..=1.0).contains(v)), "{line}");
        assert!(f[3] > 0.0 && f[4] > 0.0, "{line}");
    }
}
