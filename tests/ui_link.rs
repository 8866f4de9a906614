//! The workstation on a robot over the live link, as an inspector uses it: File > Connect to
//! robot, the panels fill from `sitescan robot`, an approval reaches the robot and comes back
//! acknowledged, the session is recorded from the window, and a robot killed mid-mission leaves
//! the window with everything it had, showing the link down.
//!
//! The robot runs in real time, so the test waits on what the window shows, bounded in time.

use std::time::Duration;

use egui_kittest::kittest::Queryable;
use sitescan_core::mission::MissionState;
use sitescan_core::scaffold::Status;
use sitescan_workstation::link::LinkState;
use sitescan_workstation::ui::WorkstationApp;

use crate::common;
use crate::link_support::{sitescan, start_robot, start_robot_on};
use crate::ui_support::{harness, wait_for};

fn link_state(app: &WorkstationApp) -> Option<LinkState> {
    app.view.link.as_ref().map(|l| l.stats.state.clone())
}

#[test]
fn the_window_connects_to_a_robot_approves_records_and_survives_its_death() {
    let (mut robot, port) = start_robot(&[]);
    let url = format!("ws://127.0.0.1:{port}");
    let mut h = harness("demo");
    h.run_steps(2);

    // File > Connect to robot… opens the dialog; its Connect button switches the source.
    h.get_by_label("File").click();
    h.run_steps(2);
    h.get_by_label("Connect to robot…").click();
    h.run_steps(2);
    h.get_by_label("Connect to robot");
    h.state_mut().open_connect_dialog(&url);
    h.run_steps(1);
    h.get_by_label("Connect").click();
    h.run_steps(2);

    wait_for(&mut h, Duration::from_secs(60), "the link up", |a| {
        link_state(a) == Some(LinkState::Connected)
    });
    h.get_by_label(&format!("source: robot at {url} (live link)"));
    // The map, the pose and the mission's state come from the robot.
    wait_for(
        &mut h,
        Duration::from_secs(90),
        "map points and a pose",
        |a| a.view.map_points > 1000 && a.view.pose.is_some() && a.view.bev.is_some(),
    );
    wait_for(
        &mut h,
        Duration::from_secs(120),
        "a scaffold detected",
        |a| !a.view.scaffolds.is_empty() && a.view.state != MissionState::Idle,
    );

    // Record from the window while approving.
    let dir = common::scratch_dir("ui_link");
    let file = dir.join("live.mcap");
    h.get_by_label("File").click();
    h.run_steps(2);
    h.get_by_label("Record to MCAP…").click();
    h.run_steps(2);
    h.get_by_label("Record the live session");
    h.state_mut()
        .open_record_dialog(file.to_str().expect("a UTF-8 path"));
    h.run_steps(1);
    h.get_by_label("Start recording").click();
    h.run_steps(2);
    wait_for(&mut h, Duration::from_secs(10), "recording", |a| {
        a.view
            .link
            .as_ref()
            .is_some_and(|l| l.stats.recording.is_some())
    });

    let id = h.state().view.scaffolds[0].scaffold.id;
    h.get_by_label(&format!("approve #{id}")).click();
    h.run_steps(2);
    wait_for(
        &mut h,
        Duration::from_secs(30),
        "the approval acknowledged",
        |a| {
            a.view.acks.iter().any(|(_, ok, _)| *ok)
                && a.view
                    .scaffold(id)
                    .is_some_and(|r| r.scaffold.status == Status::Approved)
        },
    );
    let sent = h.state().sent.last().expect("a command sent").id.clone();
    assert!(
        h.state()
            .view
            .acks
            .iter()
            .any(|(ack, ok, _)| *ack == sent && *ok),
        "{:?}",
        h.state().view.acks
    );
    std::thread::sleep(Duration::from_secs(2));
    h.state_mut().record(None);
    // Finishing writes the file's chunks and summary: on two loaded cores (the suite beside a
    // build) that took more than 10 s once. The wait ends as soon as it is done.
    wait_for(
        &mut h,
        Duration::from_secs(60),
        "the recording finished",
        |a| {
            a.view
                .link
                .as_ref()
                .is_some_and(|l| l.stats.recording.is_none())
        },
    );
    let out = sitescan()
        .args(["info", file.to_str().expect("path"), "--json"])
        .output()
        .expect("sitescan info");
    let info: serde_json::Value =
        serde_json::from_slice(&out.stdout).expect("the recording reads back");
    let topics: Vec<&str> = info["topics"]
        .as_array()
        .expect("topics")
        .iter()
        .filter_map(|t| t["topic"].as_str())
        .collect();
    for want in [
        "/lio_sam/mapping/cloud_registered_raw",
        "/sitescan/operator_ack",
    ] {
        assert!(topics.contains(&want), "{want} not recorded: {info:#}");
    }

    // The robot dies: the window keeps what it had and says the link is down.
    robot.kill();
    wait_for(&mut h, Duration::from_secs(20), "the link down", |a| {
        link_state(a) == Some(LinkState::Down)
    });
    h.run_steps(2);
    h.get_by_label("LINK DOWN: reconnecting, showing what arrived");
    // Clouds that arrived before the link went down may still be on their way into the map
    // (a loaded machine lags): let it settle, then it must stay as it is.
    let settle_until = std::time::Instant::now() + Duration::from_secs(10);
    let mut last = h.state().view.map_points;
    loop {
        std::thread::sleep(Duration::from_millis(500));
        h.run_steps(2);
        let now = h.state().view.map_points;
        if now == last || std::time::Instant::now() > settle_until {
            break;
        }
        last = now;
    }
    let (points, scaffolds) = (h.state().view.map_points, h.state().view.scaffolds.clone());
    assert!(points > 1000 && !scaffolds.is_empty());
    std::thread::sleep(Duration::from_secs(1));
    h.run_steps(5);
    assert_eq!(
        h.state().view.map_points,
        points,
        "the map changed with the link down"
    );
    assert_eq!(
        h.state().view.scaffolds.len(),
        scaffolds.len(),
        "the scaffolds changed with the link down"
    );
    assert!(
        h.state()
            .view
            .scaffold(id)
            .is_some_and(|r| r.scaffold.status == Status::Approved),
        "the approved scaffold is still shown as approved"
    );

    // For a person to look at (target/test-scratch/ui_link/window.png).
    if let Ok(image) = h.render() {
        let _ = image.save(dir.join("window.png"));
    }

    // The robot comes back on the same port: the window reconnects by itself (backoff),
    // subscribes again and goes on adding to what it kept.
    let _robot = start_robot_on(port);
    wait_for(&mut h, Duration::from_secs(60), "the link up again", |a| {
        link_state(a) == Some(LinkState::Connected)
            && a.view.link.as_ref().is_some_and(|l| l.stats.connects >= 2)
    });
    wait_for(
        &mut h,
        Duration::from_secs(60),
        "the map growing again",
        |a| a.view.map_points > points,
    );
    // (The scaffold list is the restarted robot's own from here on: a new mission starts with
    // none, and the window shows what the robot says, not what an earlier mission knew.)
}
