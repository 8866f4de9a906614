//! Smoothing a grid path by line of sight (string pulling).
//!
//! Owns [`smooth`] and the segment check it rests on ([`segment_is_clear`]: every cell the
//! segment touches is traversable, i.e. has at least the robot's radius of clearance, found by
//! an exact grid traversal after Amanatides and Woo that takes both cells where the segment
//! passes a corner). Smoothing only drops waypoints, so it never cuts through a cell under
//! the required clearance. Does not own the search ([`super::astar`]).

use nalgebra::Point2;

use super::TraversabilityGrid;

/// Whether the robot's centre can move straight from `a` to `b` (map frame): every grid cell the
/// segment touches is traversable. False when it leaves the grid.
pub fn segment_is_clear(grid: &TraversabilityGrid, a: Point2<f64>, b: Point2<f64>) -> bool {
    cells_on_segment(grid, a, b, |c| grid.is_traversable(c))
}

/// Visits the cells the segment touches, in order, while `visit` returns true; false when a
/// visit said no or the segment leaves the grid.
pub(crate) fn cells_on_segment(
    grid: &TraversabilityGrid,
    a: Point2<f64>,
    b: Point2<f64>,
    mut visit: impl FnMut(usize) -> bool,
) -> bool {
    let (Some(first), Some(last)) = (grid.cell_of(a), grid.cell_of(b)) else {
        return false;
    };
    let cell_m = grid.cell_m();
    let o = grid.origin_in_map();
    let (u0, v0) = ((a.x - o.x) / cell_m, (a.y - o.y) / cell_m);
    let (du, dv) = ((b.x - a.x) / cell_m, (b.y - a.y) / cell_m);
    let (mut c, mut r) = grid.col_row(first);
    let (lc, lr) = grid.col_row(last);
    let step_c: i64 = if du > 0.0 { 1 } else { -1 };
    let step_r: i64 = if dv > 0.0 { 1 } else { -1 };
    // Parameter t in [0, 1] along the segment where it crosses the next column / row line.
    let next_t = |pos: f64, d: f64, idx: usize| {
        if d == 0.0 {
            return f64::INFINITY;
        }
        let line = if d > 0.0 {
            idx as f64 + 1.0
        } else {
            idx as f64
        };
        (line - pos) / d
    };
    let delta_c = if du == 0.0 {
        f64::INFINITY
    } else {
        1.0 / du.abs()
    };
    let delta_r = if dv == 0.0 {
        f64::INFINITY
    } else {
        1.0 / dv.abs()
    };
    let mut t_c = next_t(u0, du, c);
    let mut t_r = next_t(v0, dv, r);
    let (cols, rows) = (grid.cols() as i64, grid.rows() as i64);
    let at = |c: usize, r: usize| r * grid.cols() + c;
    if !visit(first) {
        return false;
    }
    // Step over every column or row line the segment crosses before its end (t <= 1).
    loop {
        if (c, r) == (lc, lr) || t_c.min(t_r) > 1.0 {
            break;
        }
        let (nc, nr, corner) = if (t_c - t_r).abs() < 1e-12 {
            (c as i64 + step_c, r as i64 + step_r, true)
        } else if t_c < t_r {
            (c as i64 + step_c, r as i64, false)
        } else {
            (c as i64, r as i64 + step_r, false)
        };
        if nc < 0 || nr < 0 || nc >= cols || nr >= rows {
            return false;
        }
        if corner {
            // Through a corner exactly: the two cells beside it count as touched.
            for (x, y) in [(nc, r as i64), (c as i64, nr)] {
                if !visit(at(x as usize, y as usize)) {
                    return false;
                }
            }
            t_c += delta_c;
            t_r += delta_r;
        } else if nc != c as i64 {
            t_c += delta_c;
        } else {
            t_r += delta_r;
        }
        (c, r) = (nc as usize, nr as usize);
        if !visit(at(c, r)) {
            return false;
        }
    }
    // An end exactly on a cell line may round into the cell beside: it is touched too.
    (c, r) == (lc, lr) || visit(last)
}

/// The waypoints of `path_in_map` that line of sight needs: from each kept point, the farthest
/// later point reachable by a clear segment ([`segment_is_clear`]) comes next. Keeps the first
/// and the last point; a path whose own segments are not clear keeps those segments as they are.
pub fn smooth(grid: &TraversabilityGrid, path_in_map: &[Point2<f64>]) -> Vec<Point2<f64>> {
    let Some(&first) = path_in_map.first() else {
        return Vec::new();
    };
    let mut out = vec![first];
    let mut anchor = 0;
    while anchor + 1 < path_in_map.len() {
        let mut reach = anchor + 1;
        while reach + 1 < path_in_map.len()
            && segment_is_clear(grid, path_in_map[anchor], path_in_map[reach + 1])
        {
            reach += 1;
        }
        out.push(path_in_map[reach]);
        anchor = reach;
    }
    out
}
