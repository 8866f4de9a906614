//! A* on the traversability grid: the cheapest 8-connected path of traversable cells.
//!
//! Owns [`astar`] and [`GridPath`]. Costs are [`super::CostField`]'s (length, more near
//! obstacles and in unseen space); the heuristic is the octile distance, admissible because no
//! cell weighs less than 1. Ties break on the smaller heuristic, then the smaller cell index, so
//! the same grid always gives the same path. Does not own smoothing ([`super::smooth`]).

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use nalgebra::Point2;

use super::{CostField, PlanError, TraversabilityGrid};

/// A path of grid cells with its cost and length.
#[derive(Debug, Clone, PartialEq)]
pub struct GridPath {
    /// From the start's cell to the goal's, each an 8-neighbour of the one before.
    pub cells: Vec<usize>,
    /// The start, the centres of the cells between, the goal (map frame).
    pub points_in_map: Vec<Point2<f64>>,
    /// The summed step costs ([`CostField`]).
    pub cost: f64,
    /// Length of `points_in_map`, metres.
    pub length_m: f64,
}

/// A heap entry: smallest f, then smallest h, then smallest cell first.
pub(crate) type Key = Reverse<(u64, u64, usize)>;

/// A non-negative cost as an integer with the same order.
#[inline]
pub(crate) fn ordered(v: f64) -> u64 {
    v.max(0.0).to_bits()
}

/// The cell of a map-frame point where the robot may stand, or why not.
pub(crate) fn standing_cell(
    grid: &TraversabilityGrid,
    what: &'static str,
    p: Point2<f64>,
) -> Result<usize, PlanError> {
    let cell = grid.cell_of(p).ok_or(PlanError::OutsideGrid {
        what,
        x_m: p.x,
        y_m: p.y,
    })?;
    if !grid.is_traversable(cell) {
        return Err(PlanError::NotTraversable {
            what,
            x_m: p.x,
            y_m: p.y,
            class: grid.class(cell),
            clearance_m: grid.clearance_m(cell),
        });
    }
    Ok(cell)
}

/// Octile distance between two cells, metres.
fn octile_m(grid: &TraversabilityGrid, a: usize, b: usize) -> f64 {
    let ((ac, ar), (bc, br)) = (grid.col_row(a), grid.col_row(b));
    let (dx, dy) = (ac.abs_diff(bc) as f64, ar.abs_diff(br) as f64);
    let (lo, hi) = (dx.min(dy), dx.max(dy));
    (hi + (std::f64::consts::SQRT_2 - 1.0) * lo) * grid.cell_m()
}

/// The cheapest path from `start_in_map` to `goal_in_map`. Errors: either end outside the grid
/// or where the robot cannot stand, or [`PlanError::NoPath`] naming both.
pub fn astar(
    field: &CostField<'_>,
    start_in_map: Point2<f64>,
    goal_in_map: Point2<f64>,
) -> Result<GridPath, PlanError> {
    let grid = field.grid();
    let start = standing_cell(grid, "start", start_in_map)?;
    let goal = standing_cell(grid, "goal", goal_in_map)?;
    let n = grid.len();
    let mut g = vec![f64::INFINITY; n];
    let mut parent = vec![usize::MAX; n];
    let mut closed = vec![false; n];
    let mut open: BinaryHeap<Key> = BinaryHeap::new();
    g[start] = 0.0;
    let h0 = octile_m(grid, start, goal);
    open.push(Reverse((ordered(h0), ordered(h0), start)));
    while let Some(Reverse((_, _, cell))) = open.pop() {
        if closed[cell] {
            continue;
        }
        closed[cell] = true;
        if cell == goal {
            return Ok(trace(
                grid,
                &parent,
                g[goal],
                start,
                goal,
                start_in_map,
                goal_in_map,
            ));
        }
        for (next, len) in grid.neighbours(cell) {
            if closed[next] || !field.weight(next).is_finite() {
                continue;
            }
            let cand = g[cell] + field.step_cost(cell, next, len);
            if cand < g[next] {
                g[next] = cand;
                parent[next] = cell;
                let h = octile_m(grid, next, goal);
                open.push(Reverse((ordered(cand + h), ordered(h), next)));
            }
        }
    }
    Err(PlanError::NoPath {
        start_in_map,
        goal_in_map,
    })
}

/// The path from `start` to `goal` by the parent links.
pub(crate) fn trace(
    grid: &TraversabilityGrid,
    parent: &[usize],
    cost: f64,
    start: usize,
    goal: usize,
    start_in_map: Point2<f64>,
    goal_in_map: Point2<f64>,
) -> GridPath {
    let mut cells = vec![goal];
    let mut c = goal;
    while c != start {
        c = parent[c];
        cells.push(c);
    }
    cells.reverse();
    let mut points_in_map: Vec<Point2<f64>> =
        cells.iter().map(|&c| grid.center_in_map(c)).collect();
    if let Some(first) = points_in_map.first_mut() {
        *first = start_in_map;
    }
    if let Some(last) = points_in_map.last_mut() {
        *last = goal_in_map;
    }
    if cells.len() == 1 {
        points_in_map = vec![start_in_map, goal_in_map];
    }
    GridPath {
        length_m: polyline_length_m(&points_in_map),
        cells,
        points_in_map,
        cost,
    }
}

/// Length of a polyline, metres.
pub(crate) fn polyline_length_m(points: &[Point2<f64>]) -> f64 {
    points.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
}
