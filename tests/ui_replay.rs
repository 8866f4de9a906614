//! Post-mission review in the window, as an inspector does it: a recording opens (here the way a
//! dropped file or File > Open does), reads with a progress bar while the window stays live, and
//! the timeline then shows the mission at any time: scrubbing back shows the smaller map, the
//! earlier trajectory and scaffolds; play moves the cursor. A file that is not a recording is
//! refused with its name, and the previous view stays.

use std::path::{Path, PathBuf};
use std::time::Duration;

use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT, Queryable};
use sitescan_workstation::ui::WorkstationApp;

use crate::common;
use crate::link_support::sitescan;
use crate::ui_support::{harness, wait_for};

/// A 12 s mission on the demo site, recorded with the mission's own topics.
fn mission_recording(dir: &Path) -> PathBuf {
    let file = dir.join("demo.mcap");
    let out = sitescan()
        .args(["run", "--max-duration", "12", "--out"])
        .arg(&file)
        .output()
        .expect("sitescan run");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    file
}

fn open(h: &mut Harness<'static, WorkstationApp>, path: &Path) {
    let ctx = h.ctx.clone();
    h.state_mut().open_recording(&ctx, path);
    h.run_steps(2);
}

#[test]
fn a_recorded_mission_reads_then_scrubs_and_plays_on_the_timeline() {
    let dir = common::scratch_dir("ui_replay");
    let file = mission_recording(&dir);
    let mut h = harness("demo");
    h.run_steps(2);
    open(&mut h, &file);
    h.get_by_label(&format!("source: recording {}", file.display()));
    wait_for(&mut h, Duration::from_secs(120), "reading done", |a| {
        a.view.replay.as_ref().is_some_and(|r| r.done_reading)
    });
    h.run_steps(3);

    // At the end: the whole mission in view, the robot's scaffolds, the BEV.
    let end = h.state().view.replay.clone().expect("a timeline");
    assert!((11.0..=12.5).contains(&end.duration_s), "{end:?}");
    assert!(end.error.is_none(), "{end:?}");
    assert_eq!(end.cursor_s, end.duration_s);
    let (points, scaffolds) = (h.state().view.map_points, h.state().view.scaffolds.len());
    assert!(points > 10_000, "{points} map points");
    assert_eq!(end.visible_points, points);
    assert!(scaffolds >= 1, "no scaffolds at the end");
    assert!(h.state().view.bev.is_some());
    let trajectory_end = h.state().view.trajectory.len();
    h.get_by_label("play");
    // Nothing to command in a recording: the decisions and plan controls are greyed out.
    let id = h.state().view.scaffolds[0].scaffold.id;
    assert!(
        h.get_by_label(&format!("reject #{id}"))
            .accesskit_node()
            .is_disabled()
    );
    assert!(h.get_by_label("replan (R)").accesskit_node().is_disabled());

    // Back to 2 s: a smaller map, fewer samples, no later ones.
    h.state_mut().seek_timeline(2.0);
    wait_for(&mut h, Duration::from_secs(10), "the cursor at 2 s", |a| {
        a.view
            .replay
            .as_ref()
            .is_some_and(|r| (r.cursor_s - 2.0).abs() < 1e-9)
    });
    let early = h.state().view.replay.clone().expect("a timeline");
    assert!(
        early.visible_points > 0 && early.visible_points < points,
        "{} of {points} points at 2 s",
        early.visible_points
    );
    assert!(h.state().view.map_points <= points);
    assert!(h.state().view.samples.iter().all(|s| s.time_s <= 2.0));
    assert!(h.state().view.scaffolds.len() <= scaffolds);
    assert!(h.state().view.trajectory.len() <= trajectory_end);
    let time_s = h.state().view.time_s;
    assert!((time_s - 2.0).abs() < 1e-9, "mission time {time_s}");

    // Play: the cursor moves on by itself.
    h.get_by_label("play").click();
    wait_for(&mut h, Duration::from_secs(20), "the cursor playing", |a| {
        a.view
            .replay
            .as_ref()
            .is_some_and(|r| r.playing && r.cursor_s > 2.5)
    });
    h.run_steps(2);
    h.get_by_label("pause").click();
    wait_for(&mut h, Duration::from_secs(10), "paused", |a| {
        a.view.replay.as_ref().is_some_and(|r| !r.playing)
    });

    if let Ok(image) = h.render() {
        let _ = image.save(dir.join("window.png"));
    }
}

#[test]
fn a_file_that_is_not_a_recording_is_refused_with_its_name_and_the_view_stays() {
    let dir = common::scratch_dir("ui_replay_bad");
    let bad = dir.join("notes.mcap");
    std::fs::write(&bad, b"not a recording at all").expect("write");
    let mut h = harness("demo");
    h.state_mut().step_source(3);
    h.run_steps(2);
    let before = h.state().view.updates;
    open(&mut h, &bad);
    h.run_steps(2);
    h.get_by_label("Cannot open the recording");
    assert!(
        h.state().view.log.iter().any(|l| l.contains("notes.mcap")),
        "{:?}",
        h.state().view.log
    );
    assert!(h.state().view.replay.is_none());
    assert!(h.state().view.updates >= before, "the demo view was kept");
    h.get_by_label("OK").click();
    h.run_steps(2);
    assert!(h.query_by_label("Cannot open the recording").is_none());
}

#[test]
fn a_real_recording_with_odometry_only_shows_the_trajectory() {
    // The Husky recording (ROS 2 MCAP): wheel odometry, IMU and GPS, no clouds.
    let file = common::shared_data("husky-imu-odom/test1_ros2.mcap");
    let mut h = harness("demo");
    open(&mut h, &file);
    wait_for(&mut h, Duration::from_secs(60), "reading done", |a| {
        a.view.replay.as_ref().is_some_and(|r| r.done_reading)
    });
    h.run_steps(2);
    let r = h.state().view.replay.clone().expect("a timeline");
    assert!(r.duration_s > 60.0, "{r:?}");
    assert_eq!(h.state().view.map_points, 0);
    assert!(h.state().view.pose.is_some());
    assert!(
        h.state().view.trajectory.len() > 10,
        "{} trajectory points",
        h.state().view.trajectory.len()
    );
}
