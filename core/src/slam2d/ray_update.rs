//! The map update of one level: a scan's endpoints raise their cells' log-odds, the cells the
//! beams pass through (Bresenham lines from the sensor) lower theirs.
//!
//! Owns the inverse sensor model of hector_mapping: hit `+logit(p_hit)`, free `+logit(p_free)`,
//! each cell changed at most once per update, and a cell a beam ends in is never freed by
//! another beam of the same scan. Does not own when updates happen ([`super::HectorSlam`]).

use nalgebra::Point2;

use super::grid::LogOddsGrid;

/// Integrates one scan into `grid` as update number `stamp` (1-based, increasing).
pub fn integrate_scan(
    grid: &mut LogOddsGrid,
    sensor_in_world: Point2<f64>,
    endpoints_in_world: &[Point2<f64>],
    log_odds_hit: f32,
    log_odds_free: f32,
    stamp: u32,
) {
    let Some(first) = endpoints_in_world.first() else {
        return;
    };
    let (mut lo, mut hi) = (sensor_in_world, sensor_in_world);
    for p in std::iter::once(first).chain(endpoints_in_world) {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    grid.ensure_covers(lo, hi);
    for p in endpoints_in_world {
        let [c, r] = grid.cell_of(*p);
        grid.add_once(c, r, log_odds_hit, stamp);
    }
    let start = grid.cell_of(sensor_in_world);
    for p in endpoints_in_world {
        let end = grid.cell_of(*p);
        for_each_cell_before(start, end, |c, r| {
            grid.add_once(c, r, log_odds_free, stamp);
        });
    }
}

/// Calls `f` on every cell of the Bresenham line from `start` up to, not including, `end`.
fn for_each_cell_before(start: [i64; 2], end: [i64; 2], mut f: impl FnMut(i64, i64)) {
    let (mut x, mut y) = (start[0], start[1]);
    let dx = (end[0] - x).abs();
    let dy = -(end[1] - y).abs();
    let sx = if end[0] >= x { 1 } else { -1 };
    let sy = if end[1] >= y { 1 } else { -1 };
    let mut err = dx + dy;
    while [x, y] != end {
        f(x, y);
        let e2 = 2 * err;
        if e2 >= dy {
            err += dy;
            x += sx;
        }
        if e2 <= dx {
            err += dx;
            y += sy;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bresenham_visits_a_connected_line_without_its_end() {
        let mut cells = Vec::new();
        for_each_cell_before([0, 0], [5, -3], |c, r| cells.push([c, r]));
        assert_eq!(cells.first(), Some(&[0, 0]));
        assert!(!cells.contains(&[5, -3]));
        assert_eq!(cells.len(), 5);
        for w in cells.windows(2) {
            assert!((w[1][0] - w[0][0]).abs() <= 1 && (w[1][1] - w[0][1]).abs() <= 1);
        }
    }

    #[test]
    fn beams_free_their_path_and_mark_their_end() {
        let mut grid = LogOddsGrid::new(0.1);
        let sensor = Point2::new(0.05, 0.05);
        let wall = [Point2::new(2.05, 0.05), Point2::new(2.05, 0.15)];
        integrate_scan(&mut grid, sensor, &wall, 2.2, -0.4, 1);
        let [c, r] = grid.cell_of(wall[0]);
        assert!(grid.prob(c, r) > 0.85);
        let [c, r] = grid.cell_of(Point2::new(1.0, 0.05));
        assert!(grid.prob(c, r) < 0.5);
        // The second beam's path does not free the first beam's end cell, nor twice a cell.
        let [c, r] = grid.cell_of(Point2::new(0.55, 0.05));
        assert!((grid.log_odds(c, r) + 0.4).abs() < 1e-6);
    }
}
