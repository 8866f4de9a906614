//! Scan viewpoints: both long faces at Eq. 1 distance, a wall on one side, towers, clutter.

use super::*;
use crate::plan::{Face, ScanPointParams, scan_points};
use crate::scaffold::{Scaffold, ScanDistanceParams, Status, scan_distance_m};
use crate::types::{Footprint, Time};

fn scaffold(id: u32, footprint: Footprint, height_m: f64) -> Scaffold {
    Scaffold {
        id,
        footprint,
        height_m,
        status: Status::Approved,
        observations: 1,
        first_seen: Time::from_ns(0),
        last_seen: Time::from_ns(0),
        score: 1.0,
    }
}

/// The standards of a scaffold: posts every 2 m along both long sides, `height_m` tall.
fn standards(f: &Footprint, height_m: f32) -> Vec<[f32; 3]> {
    let mut out = Vec::new();
    let n = (f.length_m / 2.0).round() as i32;
    for i in 0..=n {
        for side in [-1.0, 1.0] {
            let u = -0.5 * f.length_m + f.length_m * f64::from(i) / f64::from(n);
            let v = side * 0.5 * f.depth_m;
            let (c, s) = (f.yaw_rad.cos(), f.yaw_rad.sin());
            let (x, y) = (f.center_x_m + c * u - s * v, f.center_y_m + s * u + c * v);
            out.extend(post(x as f32, y as f32, 0.05, height_m));
        }
    }
    out
}

#[test]
fn a_long_scaffold_gets_viewpoints_on_both_faces_at_the_eq1_distance() {
    let f = Footprint {
        center_x_m: 0.0,
        center_y_m: 0.0,
        length_m: 20.0,
        depth_m: 2.0,
        yaw_rad: 0.0,
    };
    let mut pts = ground(-20.0, -15.0, 20.0, 15.0);
    pts.extend(standards(&f, 8.0));
    let robot = (-15.0, 12.0);
    let grid = grid_of(&map_of(&pts), robot);
    let reach = grid.reachable_from(p(robot));
    let plan = scan_points(
        &[scaffold(1, f, 8.0)],
        &grid,
        &reach,
        &ScanPointParams::default(),
    )
    .unwrap();
    let d = scan_distance_m(8.0, &ScanDistanceParams::default()).unwrap();
    assert!((d - 8.73).abs() < 0.01, "Eq. 1: 8 / tan 42.5 deg = {d}");
    assert!(plan.uncovered.is_empty(), "{:?}", plan.uncovered);
    for face in [Face::Left, Face::Right] {
        let views: Vec<_> = plan.viewpoints.iter().filter(|v| v.face == face).collect();
        assert!(
            views.len() >= 2,
            "a 20 m face needs more than one view: {views:?}"
        );
        for v in &views {
            let off_face = v.position_in_map.y.abs() - 1.0;
            assert!((off_face - d).abs() < 1e-6, "{v:?}");
            assert!((v.distance_m - d).abs() < 1e-9);
            // Facing the scaffold: towards -y from the left face, +y from the right.
            let toward = if face == Face::Left { -1.0 } else { 1.0 };
            assert!(v.yaw_rad.sin() * toward > 0.8, "{v:?}");
        }
        // Consecutive views' coverage (half width d tan 45 deg) overlaps and spans the face.
        let mut xs: Vec<f64> = views.iter().map(|v| v.position_in_map.x).collect();
        xs.sort_by(f64::total_cmp);
        assert!(xs[0] - d <= -10.0 && xs[xs.len() - 1] + d >= 10.0);
        assert!(xs.windows(2).all(|w| w[1] - w[0] < 2.0 * d));
    }
}

#[test]
fn the_building_side_of_a_scaffold_against_a_wall_is_reported_uncovered() {
    // A facade at y = -1.5 with the site in front of it (y > -1.5) and nothing seen behind.
    let f = Footprint {
        center_x_m: 0.0,
        center_y_m: 0.0,
        length_m: 12.0,
        depth_m: 1.5,
        yaw_rad: 0.0,
    };
    let mut pts = ground(-15.0, -1.5, 15.0, 15.0);
    pts.extend(wall(-15.0, -1.5, 15.0, -1.5, 10.0));
    pts.extend(standards(&f, 6.0));
    // A container right where the first left view would stand.
    let d = scan_distance_m(6.0, &ScanDistanceParams::default()).unwrap();
    let nominal_y = 0.75 + d;
    pts.extend(post(-3.0, nominal_y as f32, 1.0, 2.5));
    pts.extend(post(3.0, nominal_y as f32, 1.0, 2.5));
    let robot = (-12.0, 12.0);
    let grid = grid_of(&map_of(&pts), robot);
    let reach = grid.reachable_from(p(robot));
    let plan = scan_points(
        &[scaffold(7, f, 6.0)],
        &grid,
        &reach,
        &ScanPointParams::default(),
    )
    .unwrap();
    assert!(
        plan.viewpoints.iter().all(|v| v.face == Face::Left),
        "{:?}",
        plan.viewpoints
    );
    assert!(!plan.viewpoints.is_empty());
    assert!(plan.uncovered.iter().all(|u| u.face == Face::Right));
    assert_eq!(plan.not_fully_covered(), vec![7]);
    for v in &plan.viewpoints {
        let c = grid.cell_of(v.position_in_map).unwrap();
        assert!(
            grid.is_traversable(c) && reach[c],
            "viewpoint in an obstacle: {v:?}"
        );
        assert!(f64::from(grid.clearance_m(c)) >= grid.params().robot_radius_m);
        assert!(v.distance_m >= d - 1e-9, "never closer than Eq. 1");
    }
}

/// The ground round a building that stands on [x0, x1] x [y0, y1], and its four walls, `height_m`
/// tall, as a robot that walked round it sees them: nothing inside.
fn building(x0: f32, y0: f32, x1: f32, y1: f32, height_m: f32) -> Vec<[f32; 3]> {
    let mut pts = ground(-25.0, -25.0, 25.0, y0);
    pts.extend(ground(-25.0, y1, 25.0, 20.0));
    pts.extend(ground(-25.0, y0, x0, y1));
    pts.extend(ground(x1, y0, 25.0, y1));
    pts.extend(wall(x0, y0, x1, y0, height_m));
    pts.extend(wall(x0, y1, x1, y1, height_m));
    pts.extend(wall(x0, y0, x0, y1, height_m));
    pts.extend(wall(x1, y0, x1, y1, height_m));
    pts
}

#[test]
fn the_side_of_a_scaffold_against_a_building_gets_no_view_from_behind_the_building() {
    // A building 10 m deep (y from -11.5 to -1.5), a 12 m scaffold tied to its front wall.
    // Eq. 1 puts the view of the scaffold's back face 13.1 m behind it, on the ground behind
    // the building, where the robot can walk round to: from there it would see the building.
    let f = Footprint {
        center_x_m: 0.0,
        center_y_m: -0.5,
        length_m: 12.0,
        depth_m: 1.5,
        yaw_rad: 0.0,
    };
    let mut pts = building(-10.0, -11.5, 10.0, -1.5, 15.0);
    pts.extend(standards(&f, 12.0));
    let robot = (-20.0, 15.0);
    let grid = grid_of(&map_of(&pts), robot);
    let reach = grid.reachable_from(p(robot));
    let behind = grid.cell_of(p((0.0, -14.35))).unwrap();
    assert!(
        grid.is_traversable(behind) && reach[behind],
        "the robot could stand there"
    );
    let plan = scan_points(
        &[scaffold(3, f, 12.0)],
        &grid,
        &reach,
        &ScanPointParams::default(),
    )
    .unwrap();
    assert!(!plan.viewpoints.is_empty());
    assert!(
        plan.viewpoints.iter().all(|v| v.face == Face::Left),
        "{:?}",
        plan.viewpoints
    );
    assert!(!plan.uncovered.is_empty());
    assert!(
        plan.uncovered
            .iter()
            .all(|u| u.face == Face::Right && u.reason == crate::plan::UncoveredReason::Hidden)
    );
}

#[test]
fn a_scaffold_a_fence_or_a_pole_between_a_view_and_its_face_does_not_hide_it() {
    // A 12 m scaffold in the open; in front of its left face (y > 0.75), 13.1 m out, stand a
    // second tall scaffold (its inside seen), a 2.4 m hoarding and a pole, all between.
    let f = Footprint {
        center_x_m: 0.0,
        center_y_m: 0.0,
        length_m: 6.0,
        depth_m: 1.5,
        yaw_rad: 0.0,
    };
    let other = Footprint {
        center_x_m: 0.0,
        center_y_m: 5.0,
        length_m: 8.0,
        depth_m: 1.5,
        yaw_rad: 0.0,
    };
    let mut pts = ground(-25.0, -25.0, 25.0, 20.0);
    pts.extend(standards(&f, 12.0));
    pts.extend(standards(&other, 14.0));
    pts.extend(wall(-5.0, 9.0, 5.0, 9.0, 2.4));
    pts.extend(post(0.5, 11.0, 0.2, 8.0));
    let robot = (-20.0, 15.0);
    let grid = grid_of(&map_of(&pts), robot);
    let reach = grid.reachable_from(p(robot));
    let plan = scan_points(
        &[scaffold(4, f, 12.0)],
        &grid,
        &reach,
        &ScanPointParams::default(),
    )
    .unwrap();
    assert!(plan.uncovered.is_empty(), "{:?}", plan.uncovered);
    assert!(
        plan.viewpoints.iter().any(|v| v.face == Face::Left),
        "{:?}",
        plan.viewpoints
    );
}

#[test]
fn a_3_m_tower_gets_one_to_four_viewpoints_and_rejected_or_scanned_ones_none() {
    let f = Footprint {
        center_x_m: 0.0,
        center_y_m: 0.0,
        length_m: 3.0,
        depth_m: 3.0,
        yaw_rad: 0.6,
    };
    let mut pts = ground(-10.0, -10.0, 10.0, 10.0);
    pts.extend(standards(&f, 3.0));
    let robot = (-8.0, -8.0);
    let grid = grid_of(&map_of(&pts), robot);
    let reach = grid.reachable_from(p(robot));
    let params = ScanPointParams::default();
    let plan = scan_points(&[scaffold(2, f, 3.0)], &grid, &reach, &params).unwrap();
    assert!(
        (1..=4).contains(&plan.viewpoints.len()),
        "{:?}",
        plan.viewpoints
    );
    assert!(plan.uncovered.is_empty());
    let mut rejected = scaffold(3, f, 3.0);
    rejected.status = Status::Rejected;
    let mut scanned = scaffold(4, f, 3.0);
    scanned.status = Status::Scanned;
    let none = scan_points(&[rejected, scanned], &grid, &reach, &params).unwrap();
    assert!(none.viewpoints.is_empty() && none.uncovered.is_empty());
}

#[test]
fn a_part_is_seen_from_in_front_of_it_within_the_planners_range_and_angle() {
    // A viewpoint 4 m south of its part's middle at the origin, facing north (+y).
    let v = crate::plan::Viewpoint {
        scaffold_id: 1,
        face: Face::Right,
        part: 0,
        parts: 1,
        position_in_map: p((0.0, -4.0)),
        yaw_rad: std::f64::consts::FRAC_PI_2,
        distance_m: 4.0,
        scan_distance_m: 4.0,
    };
    let max = 45f64.to_radians();
    for (x, y) in [(0.0, -4.0), (2.0, -5.0), (-3.5, -4.0), (0.0, -5.9)] {
        assert!(v.seen_from(p((x, y)), max), "({x}, {y})");
    }
    for (x, y, why) in [
        (0.0, -3.0, "too near: the top is out of view"),
        (0.0, -6.5, "farther than the planner stands"),
        (4.5, -4.0, "more than 45 deg off the normal"),
        (0.0, 4.0, "behind the face"),
    ] {
        assert!(!v.seen_from(p((x, y)), max), "{why}");
    }
}
