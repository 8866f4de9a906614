//! Whether a stored path still holds on an updated grid.
//!
//! Owns [`first_blocked`]: the first waypoint of a path that the robot can no longer reach along
//! the path's own segments (the map revealed a wall, a pallet, a trench edge). What to do then
//! (plan again from the robot to the same goal) is the caller's: the mission replans with
//! [`super::astar`] when this says so. Does not own the search.

use nalgebra::Point2;

use super::TraversabilityGrid;
use super::smooth::cells_on_segment;

/// Where a path is cut.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Blocked {
    /// The first waypoint that cannot be reached (0: the robot may not stand at the start).
    pub waypoint_index: usize,
    /// The centre of the first cell on the way to it where the robot may not stand, map frame.
    pub cell_in_map: Point2<f64>,
}

/// The first waypoint of `path_in_map` that the path's segments no longer reach on `grid`
/// (every cell a segment touches must be traversable), or None when the whole path is clear.
pub fn first_blocked(grid: &TraversabilityGrid, path_in_map: &[Point2<f64>]) -> Option<Blocked> {
    let outside = |p: Point2<f64>| Blocked {
        waypoint_index: 0,
        cell_in_map: p,
    };
    let first = *path_in_map.first()?;
    match grid.cell_of(first) {
        None => return Some(outside(first)),
        Some(c) if !grid.is_traversable(c) => {
            return Some(Blocked {
                waypoint_index: 0,
                cell_in_map: grid.center_in_map(c),
            });
        }
        Some(_) => {}
    }
    for (i, w) in path_in_map.windows(2).enumerate() {
        let mut bad = None;
        let clear = cells_on_segment(grid, w[0], w[1], |c| {
            let ok = grid.is_traversable(c);
            if !ok {
                bad = Some(c);
            }
            ok
        });
        if !clear {
            return Some(Blocked {
                waypoint_index: i + 1,
                cell_in_map: bad.map_or(w[1], |c| grid.center_in_map(c)),
            });
        }
    }
    None
}
