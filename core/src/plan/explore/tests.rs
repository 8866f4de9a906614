//! The explorer's tests: goals, their places to stand, and when exploring is done.

use super::*;
use crate::types::Pose3;

#[test]
fn a_goal_left_three_times_before_it_was_reached_is_not_chosen_again() {
    let mut explorer = Explorer::new(ExploreParams::default(), 1);
    let (a, b) = (Point2::new(0.0, 0.0), Point2::new(10.0, 0.0));
    for _ in 0..MAX_ABANDONED - 1 {
        explorer.choose(a, false);
        explorer.choose(Point2::new(0.2, 0.1), false); // within the hysteresis radius: kept on
        explorer.choose(b, false);
    }
    assert!(!explorer.is_visited(a));
    explorer.choose(a, false);
    explorer.choose(b, false);
    assert!(explorer.is_visited(Point2::new(0.1, 0.0)));
    assert!(!explorer.is_visited(b), "b was never left");
}

/// A 6 m x 4 m room (0.05 m cells) whose east half is unknown, with the robot in the west.
fn half_seen_room() -> OccupancyGrid {
    let (w, h) = (140u32, 100u32);
    let mut grid = OccupancyGrid::unknown("map", 0.05, w, h, Pose3::translation(-1.0, -1.0, 0.0));
    for r in 0..h as usize {
        for c in 0..w as usize {
            let (x, y) = (c as f64 * 0.05 - 1.0, r as f64 * 0.05 - 1.0);
            let wall = !((0.0..6.0).contains(&x) && (0.0..4.0).contains(&y))
                && (-0.05..6.05).contains(&x)
                && (-0.05..4.05).contains(&y);
            grid.data[r * w as usize + c] = if wall && x < 3.0 {
                100
            } else if (0.0..3.0).contains(&x) && (0.0..4.0).contains(&y) {
                0
            } else {
                -1
            };
        }
    }
    grid
}

#[test]
fn the_explorer_sends_the_robot_to_the_unknown_half_and_is_done_once_it_is_known() {
    let grid = half_seen_room();
    let mut explorer = Explorer::new(ExploreParams::default(), 7);
    let robot = Pose2::translation(1.0, 2.0);
    let Decision::Goal(goal) = explorer.plan(&grid, &robot) else {
        panic!("a goal expected");
    };
    assert!(goal.frontier_in_map.x > 2.8, "{:?}", goal.frontier_in_map);
    assert!(goal.gain_m2 >= 0.2);
    let last = goal.waypoints_in_map.last().expect("a path");
    assert!((last - goal.stand_in_map).norm() < 1e-9);
    assert!(goal.stand_in_map.x < 3.0 && goal.travel_m > 0.5);
    // The same seed gives the same goal.
    let mut again = Explorer::new(ExploreParams::default(), 7);
    assert_eq!(again.plan(&grid, &robot), Decision::Goal(goal));

    // The whole room known: nothing left.
    let mut known = half_seen_room();
    let frame = GridFrame::of(&known);
    for i in 0..known.data.len() {
        let p = frame.center_in_map(i);
        if (0.0..6.0).contains(&p.x) && (0.0..4.0).contains(&p.y) {
            known.data[i] = 0;
        } else if (-0.05..6.05).contains(&p.x) && (-0.05..4.05).contains(&p.y) {
            known.data[i] = 100;
        }
    }
    let mut explorer = Explorer::new(ExploreParams::default(), 7);
    assert_eq!(
        explorer.plan(&known, &robot),
        Decision::Done { unreachable: 0 }
    );
}

/// A 4 m x 3 m room, known, with a 0.25 m column whose east face is unseen (unknown), as
/// a box seen only from its corners is.
fn room_with_unseen_face() -> (OccupancyGrid, Point2<f64>) {
    let (w, h) = (80u32, 60u32);
    let mut grid = OccupancyGrid::unknown("map", 0.05, w, h, Pose3::identity());
    for r in 0..h as usize {
        for c in 0..w as usize {
            let edge = c == 0 || r == 0 || c + 1 == w as usize || r + 1 == h as usize;
            let column = (40..45).contains(&c) && (30..35).contains(&r);
            let rim = column && (c == 40 || c == 44 || r == 30 || r == 34);
            grid.data[r * w as usize + c] = if edge || (rim && c != 44) {
                100
            } else if column || (rim && c == 44) {
                -1
            } else {
                0
            };
        }
    }
    (grid, Point2::new(44.5 * 0.05, 32.5 * 0.05))
}

/// The unseen face of an obstacle is looked at from in front of it, and a frontier goal
/// reached beside it (looked at from anywhere) does not count as its visit; a gap goal
/// reached does.
#[test]
fn an_unseen_face_is_looked_at_from_in_front_until_a_gap_goal_there_is_reached() {
    let (grid, face) = room_with_unseen_face();
    let mut explorer = Explorer::new(ExploreParams::default(), 3);
    explorer.choose(face, false);
    explorer.reached(face);
    let robot = Pose2::translation(0.6, 0.6);
    let Decision::Goal(goal) = explorer.plan(&grid, &robot) else {
        panic!("the unseen face is a goal");
    };
    assert!((goal.frontier_in_map - face).norm() < 0.2, "{goal:?}");
    let offset = goal.stand_in_map - goal.frontier_in_map;
    let angle = offset.y.atan2(offset.x).abs();
    assert!(
        angle <= GAP_VIEW_MAX_RAD + 1e-9,
        "stand {offset} off the face's normal"
    );
    explorer.reached(goal.frontier_in_map);
    assert_eq!(
        explorer.plan(&grid, &robot),
        Decision::Done { unreachable: 0 }
    );
}

/// The explorer's configuration space of `grid` and the travel from the cell nearest `robot`
/// (and that cell).
fn nav_from(
    grid: &OccupancyGrid,
    explorer: &Explorer,
    robot: Point2<f64>,
) -> (NavGrid, Reach, usize) {
    let nav = NavGrid::new(grid, 0.0, &explorer.params.nav);
    let start = nav.nearest_passable(robot, 0.5).expect("a start");
    let reach = nav.reach(start);
    (nav, reach, start)
}

/// With a wall 0.15 m in front of the unseen face, no place in front of it is left to look
/// from: the nearest cells that see the gap lie along the face's line, which do not count
/// as in front (the explorer then falls back to them).
#[test]
fn an_unseen_face_is_not_looked_at_from_along_its_line() {
    let (mut grid, face) = room_with_unseen_face();
    let frame = GridFrame::of(&grid);
    for i in 0..grid.data.len() {
        let p = frame.center_in_map(i);
        if (2.35..2.5).contains(&p.x) && (1.2..2.1).contains(&p.y) {
            grid.data[i] = 100;
        }
    }
    let mut explorer = Explorer::new(ExploreParams::default(), 3);
    let (nav, reach, _) = nav_from(&grid, &explorer, Point2::new(0.6, 0.6));
    let anywhere = stand_cell(&nav, &reach, &grid, face, None, 1.5).expect("a cell");
    let offset = frame.center_in_map(anywhere) - face;
    assert!(
        offset.y.atan2(offset.x).abs() > GAP_VIEW_MAX_RAD,
        "{offset}"
    );
    let facing = outline_gap_facing(&grid, face);
    assert_eq!(facing, Some(nalgebra::Vector2::new(1.0, 0.0)));
    assert_eq!(stand_cell(&nav, &reach, &grid, face, facing, 1.5), None);
    let Decision::Goal(goal) = explorer.plan(&grid, &Pose2::translation(0.6, 0.6)) else {
        panic!("the gap is still a goal, looked at from where the robot fits");
    };
    assert!((goal.frontier_in_map - face).norm() < 0.2, "{goal:?}");
    assert_eq!(goal.stand_in_map, frame.center_in_map(anywhere));
}

/// With no frontier to go to, the explorer goes to the reachable cell that sees the most
/// unknown space, and there is none once the room is known.
#[test]
fn the_edge_goal_is_a_reachable_cell_that_sees_unknown_space() {
    let grid = half_seen_room();
    let explorer = Explorer::new(ExploreParams::default(), 7);
    let (nav, reach, start) = nav_from(&grid, &explorer, Point2::new(1.0, 2.0));
    let goal = explorer
        .edge_goal(&nav, &reach, &grid)
        .expect("an edge goal");
    assert!(goal.gain_m2 >= explorer.params.min_gain_m2);
    assert!(
        goal.stand_in_map.x > 2.0,
        "towards the unknown half: {:?}",
        goal.stand_in_map
    );
    let frame = *nav.frame();
    let cell = frame.cell_of(goal.stand_in_map).expect("inside");
    assert!(reach.is_reachable(cell));
    assert!(goal.waypoints_in_map.len() >= 2);

    let mut known = half_seen_room();
    for v in known.data.iter_mut() {
        if *v == -1 {
            *v = 100;
        }
    }
    let nav = NavGrid::new(&known, 0.0, &explorer.params.nav);
    let reach = nav.reach(start);
    assert!(explorer.edge_goal(&nav, &reach, &known).is_none());
}
