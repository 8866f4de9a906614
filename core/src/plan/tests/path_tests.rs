//! A*, smoothing and the replan check, in corridors and around corners.

use super::*;
use crate::plan::{
    CostField, PathCostParams, PlanError, astar, first_blocked, segment_is_clear, smooth,
};

/// A corridor 2 m wide (walls at y = +-1) along x from 0 to 20, the only ground there is.
fn corridor() -> Vec<[f32; 3]> {
    let mut pts = ground(0.0, -1.0, 20.0, 1.0);
    pts.extend(wall(0.0, -1.0, 20.0, -1.0, 2.0));
    pts.extend(wall(0.0, 1.0, 20.0, 1.0, 2.0));
    pts
}

#[test]
fn a_corridor_between_two_walls_gives_a_path_through_its_middle() {
    let grid = grid_of(&map_of(&corridor()), (1.0, 0.0));
    let field = CostField::new(&grid, &PathCostParams::default());
    let path = astar(&field, p((1.0, 0.3)), p((19.0, -0.3))).unwrap();
    for q in path
        .points_in_map
        .iter()
        .filter(|q| q.x > 4.0 && q.x < 16.0)
    {
        assert!(q.y.abs() <= 0.1, "off the middle at {q:?}");
    }
    assert!(path.length_m < 18.5, "{}", path.length_m);
    // The same search gives the same path.
    assert_eq!(astar(&field, p((1.0, 0.3)), p((19.0, -0.3))).unwrap(), path);
}

#[test]
fn a_closed_door_makes_astar_report_no_path_naming_start_and_goal() {
    let mut pts = corridor();
    pts.extend(wall(10.0, -1.0, 10.0, 1.0, 2.0));
    let grid = grid_of(&map_of(&pts), (1.0, 0.0));
    let field = CostField::new(&grid, &PathCostParams::default());
    let err = astar(&field, p((1.0, 0.0)), p((19.0, 0.0))).unwrap_err();
    assert_eq!(
        err,
        PlanError::NoPath {
            start_in_map: p((1.0, 0.0)),
            goal_in_map: p((19.0, 0.0)),
        }
    );
    assert!(err.to_string().contains("(1.00, 0.00)") && err.to_string().contains("(19.00, 0.00)"));
    let inside = astar(&field, p((1.0, 0.0)), p((10.0, 0.0))).unwrap_err();
    assert!(
        matches!(inside, PlanError::NotTraversable { what: "goal", .. }),
        "{inside}"
    );
}

#[test]
fn replan_finds_the_first_waypoint_cut_off_by_a_new_wall() {
    let pts = corridor();
    let mut map = map_of(&pts);
    let grid = grid_of(&map, (1.0, 0.0));
    let field = CostField::new(&grid, &PathCostParams::default());
    let path = smooth(
        &grid,
        &astar(&field, p((1.0, 0.0)), p((19.0, 0.0)))
            .unwrap()
            .points_in_map,
    );
    assert_eq!(first_blocked(&grid, &path), None, "clear before the wall");
    // The map reveals a wall across the corridor at x = 12.
    map.insert(&cloud(&wall(12.0, -1.0, 12.0, 1.0, 2.0), 10.0))
        .unwrap();
    let updated = grid_of(&map, (1.0, 0.0));
    let blocked = first_blocked(&updated, &path).expect("the wall cuts the path");
    let before = path[blocked.waypoint_index - 1];
    let after = path[blocked.waypoint_index];
    assert!(before.x < 12.0 && after.x > 11.5, "{before:?} -> {after:?}");
    assert!((blocked.cell_in_map.x - 12.0).abs() < 0.5, "{blocked:?}");
}

#[test]
fn smoothing_cuts_no_corner_under_the_required_clearance() {
    // An L-shaped room: ground [0, 10] x [0, 10] with a solid block over [3, 10] x [3, 10].
    let mut pts = ground(0.0, 0.0, 10.0, 10.0);
    for (x0, y0, x1, y1) in [(3.0, 3.0, 10.0, 3.0), (3.0, 3.0, 3.0, 10.0)] {
        pts.extend(wall(x0, y0, x1, y1, 2.0));
    }
    let grid = grid_of(&map_of(&pts), (1.0, 9.0));
    let field = CostField::new(&grid, &PathCostParams::default());
    let raw = astar(&field, p((1.5, 9.0)), p((9.0, 1.5))).unwrap();
    let smoothed = smooth(&grid, &raw.points_in_map);
    assert!(
        smoothed.len() < raw.points_in_map.len() / 4,
        "{} waypoints",
        smoothed.len()
    );
    assert_eq!(smoothed.first(), raw.points_in_map.first());
    assert_eq!(smoothed.last(), raw.points_in_map.last());
    let radius = grid.params().robot_radius_m;
    for w in smoothed.windows(2) {
        assert!(segment_is_clear(&grid, w[0], w[1]), "{w:?} of {smoothed:?}");
        // Dense samples along the segment keep the robot's radius from the block's corner.
        for k in 0..=200 {
            let q = w[0] + (w[1] - w[0]) * (k as f64 / 200.0);
            let c = grid.cell_of(q).unwrap();
            assert!(f64::from(grid.clearance_m(c)) >= radius, "{q:?}");
            let to_block = ((3.0 - q.x).max(0.0).powi(2) + (3.0 - q.y).max(0.0).powi(2)).sqrt();
            assert!(
                to_block >= radius,
                "cuts the corner at {q:?}, {to_block} m from the block"
            );
        }
    }
    let len: f64 = smoothed.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
    assert!(len <= raw.length_m + 1e-9);
}
