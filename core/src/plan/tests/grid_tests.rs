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
fn low_clutter_is_stepped_over_a_low_deck_roofs_its_cells_and_a_high_one_is_walked_under() {
    let mut pts = ground(0.0, 0.0, 8.0, 6.0);
    // A 5 cm plank on the ground, a deck 2 m up and a boom 5 m up.
    pts.extend(plane(1.0, 1.0, 2.0, 1.2, 0.05, STEP_M));
    pts.extend(plane(3.0, 3.0, 5.0, 5.0, 2.0, STEP_M));
    pts.extend(plane(6.0, 3.0, 7.0, 5.0, 5.0, STEP_M));
    let grid = grid_of(&map_of(&pts), (0.5, 0.5));
    let at = |x, y| grid.cell_of(p((x, y))).unwrap();
    for (x, y) in [(1.5, 1.1), (6.5, 4.0)] {
        assert_ne!(grid.class(at(x, y)), CellClass::Obstacle, "({x}, {y})");
        assert!(grid.is_traversable(at(x, y)), "({x}, {y})");
    }
    let under_deck = at(4.0, 4.0);
    assert_eq!(grid.class(under_deck), CellClass::Roofed);
    assert!(!grid.is_traversable(under_deck), "not stood under a deck");
    // A roof is no obstacle to the body: right beside the deck the clearance is the open space's.
    assert!(grid.clearance_m(at(2.9, 4.0)) > 2.0);
    assert!(grid.traversable_at(p((2.9, 4.0))));
}

#[test]
fn a_doorway_under_a_lintel_is_closed_and_an_open_gap_is_not() {
    // A wall along y = 3 from x = 0 to 10 with a 1.4 m gap at x = 4.3..5.7; ground both sides.
    let door = |lintel: bool| {
        let mut pts = ground(0.0, 0.0, 10.0, 6.0);
        pts.extend(wall(0.0, 3.0, 4.3, 3.0, 3.0));
        pts.extend(wall(5.7, 3.0, 10.0, 3.0, 3.0));
        if lintel {
            // The underside of the wall above the door, 2.3 m up, 0.3 m deep.
            pts.extend(plane(4.3, 2.85, 5.7, 3.15, 2.3, STEP_M));
        }
        let map = map_of(&pts);
        // The grid over the ground alone, so that no way leads round the wall's ends.
        let params = TraversabilityParams::default();
        let grid = TraversabilityGrid::build_in(
            &map,
            p((5.0, 1.0)),
            p((0.0, 0.0)),
            p((10.0, 6.0)),
            &params,
        )
        .unwrap();
        grid.reachable_from(p((5.0, 1.0)))[grid.cell_of(p((5.0, 5.0))).unwrap()]
    };
    assert!(door(false), "a 1.4 m gap is wide enough for the dog");
    assert!(
        !door(true),
        "the same gap under a lintel is a door: the dog stays out"
    );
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
    let points: Vec<_> = (0..20)
        .map(|k| {
            p((
                -27.0 + 2.8 * f64::from(k),
                if k % 2 == 0 { 27.0 } else { -27.0 },
            ))
        })
        .collect();
    let t = Instant::now();
    let matrix = crate::plan::distance_matrix(&field, p((0.0, -28.0)), &points).unwrap();
    let matrix_s = t.elapsed().as_secs_f64();
    let (greedy, tour) = (
        crate::plan::nearest_first(&matrix),
        crate::plan::plan_tour(&matrix),
    );
    println!(
        "distance matrix 21 x 21 {:.1} ms; tour {:.1} m vs nearest-first {:.1} m",
        matrix_s * 1e3,
        tour.length_m,
        greedy.length_m
    );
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

/// On the simulator's registered OS1-128 scans (sparse ground, noise), the ground around the
/// standing dog is seen and free, and the grid counts what it made of the site.
#[test]
fn the_dogs_own_first_scans_give_free_ground_around_it() {
    let (_site, scans) = crate::map::testscans::sim_scans(3, 10, 0.0);
    let mut map = VoxelMap::new(MapConfig::default()).unwrap();
    for s in &scans {
        map.insert(s).unwrap();
    }
    let grid = TraversabilityGrid::build_in(
        &map,
        p((0.0, 0.0)),
        p((-15.0, -15.0)),
        p((15.0, 15.0)),
        &TraversabilityParams::default(),
    )
    .unwrap();
    let count = |k: CellClass| (0..grid.len()).filter(|&c| grid.class(c) == k).count();
    let within = |r: f64| {
        let cells: Vec<usize> = (0..grid.len())
            .filter(|&c| (grid.center_in_map(c) - p((0.0, 0.0))).norm() <= r)
            .collect();
        cells.iter().filter(|&&c| grid.is_traversable(c)).count() as f64 / cells.len() as f64
    };
    let reach = grid.reachable_from(p((0.0, 0.0)));
    println!(
        "sim site 3, 10 sweeps standing: free {} obstacle {} step {} unknown {}; traversable within 3 m {:.2}, 8 m {:.2}; reachable {}",
        count(CellClass::Free),
        count(CellClass::Obstacle),
        count(CellClass::Step),
        count(CellClass::Unknown),
        within(3.0),
        within(8.0),
        reach.iter().filter(|&&r| r).count()
    );
    assert!(grid.traversable_at(p((0.0, 0.0))));
    assert!(within(3.0) > 0.9, "{}", within(3.0));
}
