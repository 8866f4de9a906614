//! `sitescan explore` as a user runs it: a small simulated building, explored on its own, then
//! the drone's path planned on the map.

use std::process::Command;

fn sitescan(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_sitescan"))
        .args(args)
        .output()
        .expect("sitescan runs")
}

#[test]
fn the_ugv_explores_a_small_building_and_the_drone_path_keeps_its_safety_radius() {
    // Bounded: a small building and at most 400 simulated seconds.
    let out = sitescan(&[
        "explore",
        "--site",
        "1",
        "--small",
        "--max-duration",
        "400",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    for key in [
        "mapping",
        "explored_fraction",
        "hausdorff_m",
        "ate_rmse_m",
        "duration_s",
        "collisions",
        "uav_path_m",
        "uav_min_clearance_m",
        "explored_over_time",
    ] {
        assert!(r.get(key).is_some(), "key {key} missing: {r}");
    }
    assert_eq!(r["mapping"], "true_pose");
    assert!(r["ate_rmse_m"].is_null(), "no SLAM, no trajectory error");
    assert_eq!(r["stop_reason"], "no_reachable_frontier", "{r}");
    assert_eq!(r["collisions"], 0);
    let explored = r["explored_fraction"].as_f64().expect("fraction");
    assert!(explored >= 0.9, "explored {explored}");
    let hausdorff = r["hausdorff_m"].as_f64().expect("metres");
    assert!(hausdorff < 0.3, "hausdorff {hausdorff}");
    let safety = r["uav_safety_radius_m"].as_f64().expect("metres");
    let clearance = r["uav_min_clearance_m"].as_f64().expect("a drone path");
    assert!(clearance >= safety, "clearance {clearance} < {safety}");
    let true_clearance = r["uav_min_true_clearance_m"].as_f64().expect("metres");
    assert!(
        true_clearance >= safety - 0.1,
        "true clearance {true_clearance}"
    );
    assert!(r["uav_path_m"].as_f64().expect("metres") > 3.0);
    // Explored area grows over time.
    let series = r["explored_over_time"].as_array().expect("series");
    assert!(series.len() >= 3);
    let first = series[0]["explored_fraction"].as_f64().expect("f");
    let last = series[series.len() - 1]["explored_fraction"]
        .as_f64()
        .expect("f");
    assert!(last > first);
}

/// With Hector SLAM in the loop the map, the planner and the robot's goals are in the SLAM's
/// frame; the trajectory error against the simulator's truth is reported. At the end the
/// keyframe graph refines the trajectory and the map is drawn again: within the bar.
#[test]
fn with_hector_slam_in_the_loop_the_ugv_still_explores_and_reports_its_trajectory_error() {
    let out = sitescan(&[
        "explore",
        "--site",
        "1",
        "--small",
        "--slam",
        "--max-duration",
        "400",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(r["mapping"], "hector");
    assert_eq!(r["stop_reason"], "no_reachable_frontier", "{r}");
    assert_eq!(r["collisions"], 0);
    let ate = r["ate_rmse_m"].as_f64().expect("an ATE with SLAM");
    assert!(ate > 0.0 && ate < 0.03, "ATE {ate} m");
    let graph = &r["keyframe_graph"];
    let keyframes = graph["keyframes"].as_u64().expect("keyframes");
    assert!(
        graph["matches"].as_u64().expect("matches") > 2 * keyframes,
        "{graph}"
    );
    let front_end = graph["front_end_ate_rmse_m"].as_f64().expect("metres");
    assert!(ate < front_end, "refined {ate} m, HectorSlam {front_end} m");
    let explored = r["explored_fraction"].as_f64().expect("fraction");
    assert!(explored >= 0.95, "explored {explored}");
    let hausdorff = r["hausdorff_m"].as_f64().expect("metres");
    assert!(hausdorff <= 0.10, "hausdorff {hausdorff}");
    let safety = r["uav_safety_radius_m"].as_f64().expect("metres");
    let true_clearance = r["uav_min_true_clearance_m"].as_f64().expect("metres");
    assert!(
        true_clearance >= safety - 0.15,
        "true clearance {true_clearance}"
    );
}

#[test]
fn an_empty_site_range_is_named() {
    let out = sitescan(&["explore", "--site", "5..5"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("empty"));
}
