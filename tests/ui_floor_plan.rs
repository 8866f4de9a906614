//! The floor plan panel as an inspector uses it: the UGV explores a small simulated building
//! with Hector SLAM (its own worker thread, as fast as it runs), the map, frontiers and roadmap show, and a click
//! on the map gives the drone a path that keeps its safety radius. A recorded map opens in it,
//! and the map a robot publishes over the live link grows in it as the robot goes.

use std::time::Duration;

use egui_kittest::kittest::Queryable;
use nalgebra::Point2;
use sitescan_core::plan::voronoi::UavPathParams;

use crate::link_support::start_serve;
use crate::ui_support::{harness, wait_for};
use egui_kittest::Harness;
use sitescan_workstation::ui::WorkstationApp;

/// Waits for the roadmap of the newest map (the panel plans it by itself).
fn wait_for_roadmap(h: &mut Harness<'static, WorkstationApp>) {
    wait_for(h, Duration::from_secs(60), "the roadmap", |a| {
        let p = &a.panels.floor_plan;
        p.drone
            .as_ref()
            .is_some_and(|d| !d.roadmap_in_map.is_empty())
            && !p.is_planning()
    });
}

/// The roadmap point farthest from the start: on the roadmap, so clear enough for a goal.
fn farthest_roadmap_point(h: &Harness<'static, WorkstationApp>, start: Point2<f64>) -> Point2<f64> {
    let d = h.state().panels.floor_plan.drone.as_ref().expect("a plan");
    d.roadmap_in_map
        .iter()
        .flatten()
        .copied()
        .max_by(|a, b| (a - start).norm().total_cmp(&(b - start).norm()))
        .expect("roadmap points")
}

/// Waits for the path to the clicked goal (or why there is none).
fn wait_for_drone_path(h: &mut Harness<'static, WorkstationApp>) {
    wait_for(h, Duration::from_secs(60), "the drone's path", |a| {
        let p = &a.panels.floor_plan;
        p.drone
            .as_ref()
            .is_some_and(|d| d.goal_in_map.is_some() && d.path.is_some())
    });
}

#[test]
fn the_ugv_maps_a_building_and_a_click_gives_the_drone_a_safe_path() {
    let mut h = harness("simulated demo site (stepped)");
    h.get_by_label("Floor plan & drone").click();
    h.run_steps(2);
    assert!(
        h.query_by_label_contains("to let the UGV map a simulated building")
            .is_some(),
        "the empty panel says what to do"
    );
    {
        let panel = &mut h.state_mut().panels.floor_plan;
        panel.seed = 1;
        panel.small = true;
        panel.slam = true;
        panel.speed = 0.0;
    }
    h.get_by_label("explore").click();
    wait_for(
        &mut h,
        Duration::from_secs(120),
        "the exploration ends",
        |a| {
            let p = &a.panels.floor_plan;
            !p.is_exploring() && p.latest.as_ref().is_some_and(|v| v.stop_reason.is_some())
        },
    );
    let view = h.state().panels.floor_plan.latest.clone().expect("a view");
    assert_eq!(view.stop_reason, Some("no_reachable_frontier"));
    let explored = view
        .explored_fraction
        .expect("the simulator knows the truth");
    assert!(explored >= 0.9, "{explored}");
    assert_eq!(view.collisions, Some(0));
    assert!(
        h.query_by_label_contains("done: no reachable frontier left")
            .is_some()
    );

    // The roadmap of the final map comes by itself.
    wait_for_roadmap(&mut h);
    // The goal: the roadmap point farthest from the start.
    let goal = farthest_roadmap_point(&h, view.start_in_map);
    let at = h
        .state()
        .panels
        .floor_plan
        .screen_of(goal)
        .expect("the map was drawn");
    crate::ui_workstation::click_at(&mut h, at);
    wait_for_drone_path(&mut h);
    let panel = &h.state().panels.floor_plan;
    let clicked: Point2<f64> = panel.drone_goal_in_map.expect("the clicked goal");
    assert!(
        (clicked - goal).norm() < 0.1,
        "clicked {clicked} for {goal}"
    );
    let path = match panel.drone.as_ref().and_then(|d| d.path.as_ref()) {
        Some(Ok(p)) => p,
        other => panic!("no path: {:?}", other.map(|r| r.as_ref().err())),
    };
    let safety = UavPathParams::default().safety_radius_m;
    assert!(path.min_clearance_m >= safety, "{} m", path.min_clearance_m);
    assert!(path.length_m >= (goal - view.start_in_map).norm() - 0.1);
    assert!(h.query_by_label_contains("drone path").is_some());
    h.run_steps(2);
    let image = h.render().expect("renders");
    let out = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../target/floor_plan_panel.png"
    );
    image.save(out).expect("the picture is written");
}

/// A real map: `sitescan slam2d --out` on the seattle log, opened in the panel. Its poses are
/// the robot's path, the frontiers are the grid's own, and a click plans the drone's path.
#[test]
fn a_slam2d_recording_opens_in_the_floor_plan_and_the_drone_gets_a_path_on_it() {
    let dir = std::env::temp_dir().join(format!("sitescan-floor-plan-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a temporary folder");
    let mcap = dir.join("seattle.mcap");
    slam2d_out("carmen/seattle-corrected.log.gz", &[], &mcap);

    let mut h = harness("simulated demo site (stepped)");
    h.get_by_label("Floor plan & drone").click();
    h.run_steps(2);
    h.state_mut().panels.floor_plan.open_map(mcap.clone());
    wait_for(&mut h, Duration::from_secs(60), "the recorded map", |a| {
        let p = &a.panels.floor_plan;
        p.latest.is_some() && !p.is_exploring()
    });
    let view = h.state().panels.floor_plan.latest.clone().expect("a view");
    assert!(view.source.contains("seattle.mcap"), "{}", view.source);
    assert_eq!(view.walked_in_map.len(), 241, "one pose per scan");
    assert!(!view.frontiers_in_map.is_empty());
    assert_eq!(view.explored_fraction, None, "a recording has no truth");
    assert!(h.query_by_label_contains("recorded map").is_some());
    let length_m = click_a_safe_drone_path(&mut h, view.start_in_map);
    assert!(length_m > 5.0, "{length_m} m");
    h.run_steps(2);
    let image = h.render().expect("renders");
    let picture = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../target/floor_plan_seattle.png"
    );
    image.save(picture).expect("the picture is written");
    std::fs::remove_dir_all(&dir).expect("the temporary folder goes");
}

/// Waits for the roadmap, clicks the point of it farthest from `start` as the drone's goal and
/// checks the path it gets keeps the safety radius; its length, metres.
fn click_a_safe_drone_path(h: &mut Harness<'static, WorkstationApp>, start: Point2<f64>) -> f64 {
    wait_for_roadmap(h);
    let goal = farthest_roadmap_point(h, start);
    let at = h.state().panels.floor_plan.screen_of(goal).expect("drawn");
    crate::ui_workstation::click_at(h, at);
    wait_for_drone_path(h);
    let panel = &h.state().panels.floor_plan;
    match panel.drone.as_ref().and_then(|d| d.path.as_ref()) {
        Some(Ok(p)) => {
            let safety = UavPathParams::default().safety_radius_m;
            assert!(p.min_clearance_m >= safety, "{} m", p.min_clearance_m);
            p.length_m
        }
        other => panic!("no path: {:?}", other.map(|r| r.as_ref().err())),
    }
}

/// `sitescan slam2d` on a log of ../shared/data (`rel`) with `extra` arguments, its MCAP to `out`.
fn slam2d_out(rel: &str, extra: &[&str], out: &std::path::Path) {
    let log = crate::common::shared_data(rel);
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_sitescan"))
        .arg("slam2d")
        .arg(&log)
        .args(extra)
        .arg("--out")
        .arg(out)
        .output()
        .expect("sitescan runs");
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
}

/// Known cells of a view's grid (free or occupied).
fn known_cells(view: &sitescan_workstation::explore::ExploreView) -> usize {
    view.grid.data.iter().filter(|&&v| v >= 0).count()
}

/// A robot over the live link that publishes its 2D map, as hector_mapping does (`/map` and
/// `/slam_out_pose`): here `sitescan serve` of what `sitescan slam2d --out` wrote on the real
/// freiburg-101 log (a map every 20 scans), at 40 times its pace. The floor plan follows the
/// robot's map as it grows, with the robot's trail, and a click plans the drone on it.
#[test]
fn the_floor_plan_follows_the_map_a_robot_publishes_over_the_link() {
    let dir = std::env::temp_dir().join(format!("sitescan-floor-plan-link-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a temporary folder");
    let mcap = dir.join("freiburg-101.mcap");
    slam2d_out("carmen/freiburg-101-corrected.log.gz", &["--hector"], &mcap);
    let (_server, port) = start_serve(&mcap, &["--rate", "40"]);
    let url = format!("ws://127.0.0.1:{port}");

    let mut h = harness("simulated demo site (stepped)");
    h.get_by_label("Floor plan & drone").click();
    h.run_steps(2);
    // File > Connect to robot…, as an inspector connects.
    h.get_by_label("File").click();
    h.run_steps(2);
    h.get_by_label("Connect to robot…").click();
    h.run_steps(2);
    h.state_mut().open_connect_dialog(&url);
    h.run_steps(1);
    h.get_by_label("Connect").click();
    h.run_steps(2);
    wait_for(
        &mut h,
        Duration::from_secs(60),
        "the robot's first map",
        |a| a.panels.floor_plan.shows_link_map(),
    );
    let first = h.state().panels.floor_plan.latest.clone().expect("a view");
    assert!(first.source.contains(&url), "{}", first.source);
    assert!(first.source.contains("/map"), "{}", first.source);
    assert_eq!(first.explored_fraction, None, "a robot's map has no truth");
    assert!(h.query_by_label_contains("live: the robot's map").is_some());
    // The map grows and the trail follows the robot.
    wait_for(&mut h, Duration::from_secs(60), "the map grown", |a| {
        a.panels.floor_plan.latest.as_ref().is_some_and(|v| {
            known_cells(v) > known_cells(&first) * 3 / 2
                && v.walked_in_map.len() > first.walked_in_map.len()
        })
    });
    let view = h.state().panels.floor_plan.latest.clone().expect("a view");
    assert!(
        !view.frontiers_in_map.is_empty(),
        "a map in the making has frontiers"
    );
    let robot = Point2::from(view.map_from_robot.translation.vector);
    let last = *view.walked_in_map.last().expect("a trail");
    assert!(
        (robot - last).norm() < 0.1,
        "the robot {robot} at its trail's end {last}"
    );

    // The drone's goal by a click, on the map as it is now.
    click_a_safe_drone_path(&mut h, view.start_in_map);
    let panel = &h.state().panels.floor_plan;
    // A later map keeps the inspector's goal.
    let clicked_on = panel.latest.as_ref().map_or(0, known_cells);
    let goal_in_map = panel.drone_goal_in_map;
    assert!(goal_in_map.is_some());
    wait_for(&mut h, Duration::from_secs(60), "a later map", |a| {
        a.panels
            .floor_plan
            .latest
            .as_ref()
            .is_some_and(|v| known_cells(v) > clicked_on)
    });
    assert_eq!(h.state().panels.floor_plan.drone_goal_in_map, goal_in_map);
    h.run_steps(2);
    let image = h.render().expect("renders");
    let picture = concat!(env!("CARGO_MANIFEST_DIR"), "/../target/floor_plan_link.png");
    image.save(picture).expect("the picture is written");
    std::fs::remove_dir_all(&dir).expect("the temporary folder goes");
}

/// The review of a 2D robot's recording (what `sitescan slam2d --out` wrote on the real
/// freiburg-101 log: `/map` every 20 scans, `/slam_out_pose` per scan): the floor plan shows
/// the robot's map at the timeline's cursor, with its trail up to there. Scrubbing back shows
/// the smaller map the robot had then; the end shows the whole one.
#[test]
fn the_floor_plan_follows_the_review_timeline_of_a_recorded_2d_map() {
    let dir = crate::common::scratch_dir("ui_floor_plan_review");
    let mcap = dir.join("freiburg-101.mcap");
    slam2d_out("carmen/freiburg-101-corrected.log.gz", &["--hector"], &mcap);
    let mut h = harness("simulated demo site (stepped)");
    h.get_by_label("Floor plan & drone").click();
    h.run_steps(2);
    let ctx = h.ctx.clone();
    h.state_mut().open_recording(&ctx, &mcap);
    h.run_steps(2);
    wait_for(&mut h, Duration::from_secs(60), "reading done", |a| {
        a.view.replay.as_ref().is_some_and(|r| r.done_reading)
    });
    wait_for(&mut h, Duration::from_secs(10), "the last map", |a| {
        a.panels.floor_plan.shows_link_map()
            && a.panels
                .floor_plan
                .latest
                .as_ref()
                .and_then(|v| map_number(&v.source))
                .is_some_and(|(k, n)| k == n && n >= 10)
    });
    let end = h.state().panels.floor_plan.latest.clone().expect("a view");
    let duration_s = h
        .state()
        .view
        .replay
        .as_ref()
        .expect("a timeline")
        .duration_s;
    assert!(
        h.query_by_label_contains("review: the robot's map at the cursor")
            .is_some()
    );
    assert!(
        (end.t_s - duration_s).abs() < 1e-6,
        "{} vs {duration_s}",
        end.t_s
    );

    // A third of the way in: the map of then, smaller, and the trail up to then.
    let third_s = duration_s / 3.0;
    h.state_mut().seek_timeline(third_s);
    wait_for(&mut h, Duration::from_secs(10), "the map at a third", |a| {
        a.panels
            .floor_plan
            .latest
            .as_ref()
            .is_some_and(|v| (v.t_s - third_s).abs() < 1e-6)
    });
    let then = h.state().panels.floor_plan.latest.clone().expect("a view");
    assert!(
        known_cells(&then) * 3 / 2 < known_cells(&end),
        "{} known cells at {third_s:.0} s, {} at the end",
        known_cells(&then),
        known_cells(&end)
    );
    assert!(then.walked_in_map.len() * 2 < end.walked_in_map.len());
    assert_eq!(then.walked_in_map.first(), end.walked_in_map.first());
    let robot = Point2::from(then.map_from_robot.translation.vector);
    let last = *then.walked_in_map.last().expect("a trail");
    assert!(
        (robot - last).norm() < 0.1,
        "the robot {robot} at its trail's end {last}"
    );
    // The map shown is the last one the robot had published by then (one every 20 scans).
    let (k, n) = map_number(&then.source).expect("the map's number in the source line");
    assert!(k * 5 >= n && k * 2 <= n, "{}", then.source);
    h.run_steps(3);
    let image = h.render().expect("renders");
    let picture = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../target/floor_plan_review.png"
    );
    image.save(picture).expect("the picture is written");
}

/// "K of N" in a review's source line: the map shown and the maps in the file.
fn map_number(source: &str) -> Option<(usize, usize)> {
    let mut words = source.split_whitespace();
    while let Some(w) = words.next() {
        if let (Ok(k), Some("of"), Some(n)) =
            (w.parse(), words.clone().next(), words.clone().nth(1))
        {
            return Some((k, n.parse().ok()?));
        }
    }
    None
}
