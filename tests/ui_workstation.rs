//! The workstation as an inspector uses it, driven headless by egui_kittest with the real wgpu
//! renderer (software Vulkan: lavapipe, `mesa-vulkan-drivers`, installed by tests/run.sh).
//!
//! The live source is stepped by the test (0.1 s simulated per step, no threads, no wall
//! clock), so every run sees the same mission.

use eframe::egui::{self, Key, Pos2};
use eframe::egui_wgpu::RendererOptions;
use egui_kittest::kittest::Queryable;
use egui_kittest::wgpu::{WgpuTestRenderer, create_render_state, default_wgpu_setup};
use egui_kittest::{Harness, SnapshotOptions};
use sitescan_core::mission::{Action, MissionState};
use sitescan_core::scaffold::Status;
use sitescan_core::types::RobotCommand;
use sitescan_workstation::ui::WorkstationApp;
use sitescan_workstation::ui::live::{LiveSource, SiteChoice};

fn harness() -> Harness<'static, WorkstationApp> {
    let render_state = create_render_state(default_wgpu_setup(), RendererOptions::PREDICTABLE);
    let source = LiveSource::stepped(SiteChoice::Demo).expect("the demo site starts");
    let ctx = egui::Context::default();
    let app = WorkstationApp::headless(
        &ctx,
        Some(&render_state),
        source,
        "simulated demo site (stepped)".into(),
    );
    Harness::builder()
        .with_size([1500.0, 950.0])
        .with_context_setup(move |c| c.set_theme(egui::Theme::Dark))
        .renderer(WgpuTestRenderer::from_render_state(render_state))
        .build_ui_state(|ui, app: &mut WorkstationApp| app.frame_ui(ui), app)
}

/// Steps the loop `n` times and lets the UI take the updates.
fn advance(h: &mut Harness<'static, WorkstationApp>, n: usize) {
    h.state_mut().step_source(n);
    h.run_steps(2);
}

/// Steps until `done` holds, at most `max_steps` (0.1 s simulated each).
fn advance_until(
    h: &mut Harness<'static, WorkstationApp>,
    max_steps: usize,
    what: &str,
    done: impl Fn(&WorkstationApp) -> bool,
) {
    for _ in 0..max_steps / 10 {
        if done(h.state()) {
            return;
        }
        advance(h, 10);
    }
    assert!(done(h.state()), "not reached in {max_steps} steps: {what}");
}

pub fn click_at(h: &mut Harness<'static, WorkstationApp>, pos: Pos2) {
    h.hover_at(pos);
    h.run_steps(1);
    h.event(egui::Event::PointerButton {
        pos,
        button: egui::PointerButton::Primary,
        pressed: true,
        modifiers: egui::Modifiers::NONE,
    });
    h.run_steps(1);
    h.event(egui::Event::PointerButton {
        pos,
        button: egui::PointerButton::Primary,
        pressed: false,
        modifiers: egui::Modifiers::NONE,
    });
    h.run_steps(2);
}

fn scaffold_status(app: &WorkstationApp, id: u32) -> Option<Status> {
    app.view.scaffold(id).map(|r| r.scaffold.status)
}

#[test]
fn approve_and_reject_buttons_reach_the_mission() {
    let mut h = harness();
    advance_until(&mut h, 400, "two scaffolds detected", |a| {
        a.view.scaffolds.len() >= 2
    });
    let ids: Vec<u32> = h
        .state()
        .view
        .scaffolds
        .iter()
        .map(|r| r.scaffold.id)
        .take(2)
        .collect();
    let (a, b) = (ids[0], ids[1]);
    assert_eq!(scaffold_status(h.state(), a), Some(Status::Detected));

    h.get_by_label(&format!("approve #{a}")).click();
    h.run_steps(3);
    h.get_by_label(&format!("reject #{b}")).click();
    h.run_steps(3);
    advance(&mut h, 1);

    let app = h.state();
    assert!(
        app.sent
            .iter()
            .any(|c| c.action == Action::Approve { scaffold: a })
    );
    assert!(
        app.sent
            .iter()
            .any(|c| c.action == Action::Reject { scaffold: b })
    );
    // The statuses the table shows come back from the mission's registry.
    assert_eq!(scaffold_status(app, a), Some(Status::Approved));
    assert_eq!(scaffold_status(app, b), Some(Status::Rejected));
    assert!(
        app.view.acks.iter().filter(|(_, ok, _)| *ok).count() >= 2,
        "{:?}",
        app.view.acks
    );
}

#[test]
fn a_click_on_the_bev_selects_that_scaffold_in_the_table() {
    let mut h = harness();
    advance_until(&mut h, 400, "a scaffold and a BEV", |a| {
        !a.view.scaffolds.is_empty() && a.view.bev.is_some()
    });
    let s = h.state().view.scaffolds[0].scaffold;
    let pos = h
        .state()
        .panels
        .bev
        .screen_of(s.footprint.center_x_m, s.footprint.center_y_m)
        .expect("the BEV was drawn");
    assert_eq!(h.state().shared.selected, None);
    click_at(&mut h, pos);
    assert_eq!(h.state().shared.selected, Some(s.id));
    // The table shows it: its row is there with the id.
    assert!(h.query_by_label(&format!("#{}", s.id)).is_some());
}

#[test]
fn the_selected_scaffolds_points_export_to_ply_and_las() {
    let mut h = harness();
    advance_until(&mut h, 400, "a scaffold", |a| !a.view.scaffolds.is_empty());
    let s = h.state().view.scaffolds[0].scaffold;
    h.state_mut().shared.selected = Some(s.id);
    h.run_steps(2);
    // The button is there for the selection (it opens the system's save dialog, which a
    // headless test cannot drive: the export it starts is called directly).
    h.get_by_label(&format!("export #{} points…", s.id));
    let dir =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/test-scratch/ui_export");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    let (ply, las) = (dir.join("scaffold.ply"), dir.join("scaffold.las"));
    h.state_mut().export_scaffold(s.id, &ply);
    h.state_mut().export_scaffold(s.id, &las);
    let done = |a: &WorkstationApp| {
        a.view
            .log
            .iter()
            .filter(|l| l.starts_with("exported "))
            .count()
    };
    for _ in 0..100 {
        if done(h.state()) == 2 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
        h.run_steps(1);
    }
    let lines: Vec<&String> = h
        .state()
        .view
        .log
        .iter()
        .filter(|l| l.starts_with("exported "))
        .collect();
    assert_eq!(lines.len(), 2, "{:?}", h.state().view.log);
    let n: usize = lines[0]
        .split_whitespace()
        .nth(1)
        .and_then(|n| n.parse().ok())
        .expect("a point count");
    assert!(n > 100, "{n} points exported");
    let text = std::fs::read(&ply).expect("the PLY");
    let head = String::from_utf8_lossy(&text[..200.min(text.len())]).into_owned();
    assert!(head.contains(&format!("element vertex {n}")), "{head}");
    // LAS 1.2: the point count at byte 107, little-endian.
    let bytes = std::fs::read(&las).expect("the LAS");
    assert_eq!(&bytes[..4], b"LASF");
    let count = u32::from_le_bytes([bytes[107], bytes[108], bytes[109], bytes[110]]);
    assert_eq!(count as usize, n);
}

#[test]
fn a_goal_clicked_on_the_bev_becomes_the_robots_next_goal() {
    let mut h = harness();
    advance_until(&mut h, 200, "a pose and a BEV", |a| {
        a.view.pose.is_some() && a.view.bev.is_some()
    });
    let pose = h.state().view.pose.expect("pose");
    let (gx, gy) = (pose.translation.x + 4.0, pose.translation.y);
    h.get_by_label("set goal by click (G)").click();
    h.run_steps(2);
    assert!(h.state().shared.picking_goal);
    let pos = h
        .state()
        .panels
        .bev
        .screen_of(gx, gy)
        .expect("the BEV was drawn");
    click_at(&mut h, pos);
    assert!(!h.state().shared.picking_goal, "one click sets one goal");
    let sent = h
        .state()
        .sent
        .iter()
        .find_map(|c| match c.action {
            Action::SetGoal { x_m, y_m, .. } => Some((x_m, y_m)),
            _ => None,
        })
        .expect("a SetGoal was sent");
    // Within a BEV pixel or two of where the click was.
    assert!(
        (sent.0 - gx).abs() < 0.2 && (sent.1 - gy).abs() < 0.2,
        "{sent:?} vs ({gx}, {gy})"
    );
    advance_until(&mut h, 200, "the robot going to the goal", |a| {
        matches!(a.view.state, MissionState::GoingToGoal { .. })
    });
    let MissionState::GoingToGoal { x_m, y_m } = h.state().view.state else {
        unreachable!("checked above");
    };
    assert!((x_m - sent.0).abs() < 1e-9 && (y_m - sent.1).abs() < 1e-9);
    let last_waypoint = h
        .state()
        .view
        .robot_commands
        .iter()
        .rev()
        .find_map(|c| match c {
            RobotCommand::FollowWaypoints { waypoints_m, .. } => waypoints_m.last().copied(),
            _ => None,
        });
    let w = last_waypoint.expect("the robot was sent waypoints");
    assert!(
        (w.x - sent.0).hypot(w.y - sent.1) < 0.5,
        "path ends at the goal: {w:?}"
    );
}

#[test]
fn teleop_keys_drive_only_while_the_deadman_is_held_and_releasing_it_stops() {
    let mut h = harness();
    advance(&mut h, 20);
    // W without the dead-man: nothing goes out.
    h.key_down(Key::W);
    h.run_steps(3);
    assert!(
        !h.state()
            .sent
            .iter()
            .any(|c| matches!(c.action, Action::Teleop { .. }))
    );
    // Space held: forward twists.
    h.key_down(Key::Space);
    h.run_steps(3);
    let forward: Vec<f64> = h
        .state()
        .sent
        .iter()
        .filter_map(|c| match &c.action {
            Action::Teleop { twist } => Some(twist.linear_mps.x),
            _ => None,
        })
        .collect();
    assert!(
        !forward.is_empty() && forward.iter().all(|&v| v > 0.1),
        "{forward:?}"
    );
    advance(&mut h, 1);
    assert_eq!(h.state().view.state, MissionState::Teleop);
    let moving = h
        .state()
        .view
        .robot_commands
        .iter()
        .rev()
        .find_map(|c| match c {
            RobotCommand::Velocity(t) => Some(t.linear_mps.x),
            _ => None,
        });
    assert!(
        moving.is_some_and(|v| v > 0.1),
        "the robot was told to walk: {moving:?}"
    );

    // Release the dead-man (W still held): one zero twist, and the robot stops.
    h.key_up(Key::Space);
    h.run_steps(3);
    let last = h.state().sent.last().map(|c| c.action.clone());
    let Some(Action::Teleop { twist }) = last else {
        panic!("the last command is a teleop twist: {last:?}");
    };
    assert_eq!(twist.linear_mps.x, 0.0);
    assert_eq!(twist.angular_radps.z, 0.0);
    let sent_before = h.state().sent.len();
    h.run_steps(5);
    assert_eq!(h.state().sent.len(), sent_before, "no twist while released");
    advance(&mut h, 1);
    let stopped = h
        .state()
        .view
        .robot_commands
        .iter()
        .rev()
        .find_map(|c| match c {
            RobotCommand::Velocity(t) => Some(t.linear_mps.norm() == 0.0),
            RobotCommand::Stop => Some(true),
            _ => None,
        });
    assert_eq!(stopped, Some(true), "the robot was told to stop");
    h.key_up(Key::W);
}

#[test]
fn escape_is_the_emergency_stop() {
    let mut h = harness();
    advance(&mut h, 20);
    h.key_press(Key::Escape);
    h.run_steps(2);
    advance(&mut h, 1);
    assert!(
        h.state()
            .sent
            .iter()
            .any(|c| c.action == Action::EmergencyStop)
    );
    assert_eq!(h.state().view.state, MissionState::Stopped);
}

#[test]
fn a_static_map_uploads_no_bytes_and_a_growing_one_only_its_new_points() {
    let mut h = harness();
    advance_until(&mut h, 100, "map points", |a| a.view.map_points > 0);
    h.render().expect("renders");
    let counter = |h: &Harness<'static, WorkstationApp>| h.state().upload_counter().point_bytes();
    let after_first = counter(&h);
    assert_eq!(
        after_first,
        h.state().view.map_points as u64 * 16,
        "every point once, 16 B each"
    );
    h.render().expect("renders");
    h.render().expect("renders");
    assert_eq!(
        counter(&h),
        after_first,
        "nothing uploaded while the map is unchanged"
    );
    let before = h.state().view.map_points;
    advance_until(&mut h, 100, "the map grows", |a| a.view.map_points > before);
    h.render().expect("renders");
    let grown = h.state().view.map_points - before;
    assert_eq!(counter(&h) - after_first, grown as u64 * 16);
}

#[test]
fn the_workstation_on_the_demo_site_looks_as_reviewed() {
    let mut h = harness();
    advance_until(&mut h, 400, "scaffolds detected", |a| {
        a.view.scaffolds.len() >= 2
    });
    advance(&mut h, 10);
    let options = SnapshotOptions::new()
        .output_path(concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/snapshots"));
    h.snapshot_options("workstation_demo_site", &options);
}

#[test]
fn colouring_by_object_paints_each_scaffolds_points_in_its_own_colour() {
    use sitescan_workstation::ui::panels::map3d::object_color;
    let mut h = harness();
    advance_until(&mut h, 400, "scaffolds detected", |a| {
        a.view.scaffolds.len() >= 2
    });
    advance(&mut h, 10);
    let ids: Vec<u32> = h
        .state()
        .view
        .scaffolds
        .iter()
        .map(|s| s.scaffold.id)
        .collect();
    // Pixels of the 3D view (the left half, under its toolbar) within a few levels of a colour.
    let count = |(rgba, w, h): &(Vec<u8>, usize, usize), c: egui::Color32| {
        let mut n = 0usize;
        for y in 70..(h * 6 / 10) {
            for x in 10..(w * 45 / 100) {
                let p = &rgba[4 * (y * w + x)..4 * (y * w + x) + 3];
                let near = |a: u8, b: u8| a.abs_diff(b) <= 6;
                n += (near(p[0], c.r()) && near(p[1], c.g()) && near(p[2], c.b())) as usize;
            }
        }
        n
    };
    let render = |h: &mut Harness<'static, WorkstationApp>| {
        let image = h.render().expect("renders");
        let (w, hh) = (image.width() as usize, image.height() as usize);
        (image.into_raw(), w, hh)
    };
    let by_height = render(&mut h);
    h.get_by_label("object").click();
    h.run_steps(2);
    let by_object = render(&mut h);
    for id in ids {
        let (before, after) = (
            count(&by_height, object_color(id)),
            count(&by_object, object_color(id)),
        );
        assert!(
            after >= 200 && after > 5 * before,
            "scaffold #{id}: {after} pixels of its colour by object, {before} by height"
        );
    }
}
