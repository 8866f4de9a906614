//! The traversability grid: what the map's points make of each cell.

use std::time::Instant;

use super::*;
use crate::plan::{CellClass, TraversabilityParams, UnknownPolicy};

#[test]
fn a_wall_is_an_obstacle_and_its_clearance_grows_away_from_it() {
    let mut pts = ground(0.0, 0.0, 10.0, 6.0);
    pts.extend(wall(5.0, 0.0, 5.0, 6.0, 2.0));
    let grid = grid_of(&map_of(&pts), (1.0, 3.0));
    let at = |x, y| grid.cell_of(p((x, y))).unwrap();
    assert_eq!(grid.class(at(5.02, 3.0)), CellClass::Obstacle);
    assert_eq!(grid.class(at(2.0, 3.0)), CellClass::Free);
    let c = grid.clearance_m(at(3.0, 3.0));
    assert!((c - 2.0).abs() < 0.11, "2 m from the wall: clearance {c}");
    assert!(!grid.traversable_at(p((5.3, 3.0))), "inside the inflation");
    assert!(grid.traversable_at(p((5.6, 3.0))));
}

#[test]
fn low_clutter_is_stepped_over_and_a_deck_is_walked_under() {
    let mut pts = ground(0.0, 0.0, 6.0, 6.0);
    // A 5 cm plank on the ground and a deck 2 m up.
    pts.extend(plane(1.0, 1.0, 2.0, 1.2, 0.05, STEP_M));
    pts.extend(plane(3.0, 3.0, 5.0, 5.0, 2.0, STEP_M));
    let grid = grid_of(&map_of(&pts), (0.5, 0.5));
    for (x, y) in [(1.5, 1.1), (4.0, 4.0)] {
        let c = grid.cell_of(p((x, y))).unwrap();
        assert_ne!(grid.class(c), CellClass::Obstacle, "({x}, {y})");
        assert!(grid.is_traversable(c), "({x}, {y})");
    }
}

#[test]
fn a_kerb_higher_than_a_step_is_a_step_cell() {
    let mut pts = ground(0.0, 0.0, 3.0, 6.0);
    pts.extend(plane(3.05, 0.0, 6.0, 6.0, 0.25, STEP_M));
    let grid = grid_of(&map_of(&pts), (1.0, 3.0));
    let c = grid.cell_of(p((3.02, 3.0))).unwrap();
    assert!(matches!(
        grid.class(c),
        CellClass::Step | CellClass::Obstacle
    ));
    assert!(!grid.traversable_at(p((3.0, 3.0))));
}

#[test]
fn unseen_space_is_forbidden_except_around_the_robot_or_with_a_cost() {
    // Ground seen over [0, 10] x [0, 4], nothing seen over [10, 14] x [0, 4] but a far strip.
    let mut pts = ground(0.0, 0.0, 10.0, 4.0);
    pts.extend(ground(14.0, 0.0, 15.0, 4.0));
    let map = map_of(&pts);
    let grid = grid_of(&map, (1.0, 2.0));
    let gap = grid.cell_of(p((12.0, 2.0))).unwrap();
    assert_eq!(grid.class(gap), CellClass::Unknown);
    assert!(!grid.is_traversable(gap));
    let near_robot = grid_of(&map, (11.5, 2.0));
    assert!(
        near_robot.traversable_at(p((12.0, 2.0))),
        "within the blind radius"
    );
    let params = TraversabilityParams {
        unknown: UnknownPolicy::Cost { factor: 3.0 },
        ..TraversabilityParams::default()
    };
    let costly = TraversabilityGrid::build(&map, p((1.0, 2.0)), &params).unwrap();
    assert!(costly.is_traversable(gap));
    assert_eq!(costly.unknown_factor(gap), 3.0);
}

#[test]
fn an_empty_map_has_no_ground_to_plan_on() {
    let map = VoxelMap::new(MapConfig::default()).unwrap();
    let err = TraversabilityGrid::build(&map, p((0.0, 0.0)), &TraversabilityParams::default());
    assert!(matches!(err, Err(crate::plan::PlanError::NoGround { .. })));
}

/// Measures a rebuild of a 60 m x 60 m site at 0.1 m (`--nocapture` shows it; no timed assert).
#[test]
fn rebuild_of_a_60_m_site_is_fast() {
    let mut pts = ground(-30.0, -30.0, 30.0, 30.0);
    for k in 0..10 {
        let y = -25.0 + 5.0 * k as f32;
        pts.extend(wall(-20.0, y, 10.0, y, 2.5));
        pts.extend(post(20.0, y, 0.3, 1.0));
    }
    let map = map_of(&pts);
    let t = Instant::now();
    let grid = grid_of(&map, (0.0, 0.0));
    let build_s = t.elapsed().as_secs_f64();
    let field = crate::plan::CostField::new(&grid, &crate::plan::PathCostParams::default());
    let t = Instant::now();
    let path = crate::plan::astar(&field, p((-28.0, -28.0)), p((28.0, 28.0))).unwrap();
    let astar_s = t.elapsed().as_secs_f64();
    println!(
        "grid {} x {} cells from {} map points: build {:.1} ms; A* corner to corner {:.1} ms ({:.1} m)",
        grid.cols(),
        grid.rows(),
        map.len(),
        build_s * 1e3,
        astar_s * 1e3,
        path.length_m
    );
    assert!(grid.cols() >= 600 && grid.rows() >= 600);
}
