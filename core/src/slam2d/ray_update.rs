//! The map update of one level: a scan's endpoints raise their cells' log-odds, the cells the
//! beams pass through (Bresenham lines from the sensor) lower theirs.
//!
//! Owns the inverse sensor model of hector_mapping: hit `+logit(p_hit)`, free `+logit(p_free)`,
//! each cell changed at most once per update, and a cell a beam ends in is never freed by
//! another beam of the same scan; a beam that meets a surface at a grazing angle stops freeing
//! before its end ([`grazing_margin_m`]). Endpoints come in beam order. Does not own when
//! updates happen (the pipelines).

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
    for (i, p) in endpoints_in_world.iter().enumerate() {
        let end = grid.cell_of(*p);
        let range_m = (p - sensor_in_world).norm();
        let keep = free_cells(
            start,
            end,
            range_m,
            grazing_margin_m(endpoints_in_world, sensor_in_world, i),
        );
        grid.add_once_along(start, end, keep, log_odds_free, stamp);
    }
}

/// The largest margin a beam keeps clear of its end: a wall seen edge-on is not freed by beams
/// that run along it.
const MAX_GRAZING_MARGIN_M: f64 = 2.0;

/// How far before its end beam `i` stops freeing cells: the larger range difference to its
/// neighbouring beams (capped). A beam that meets a wall head-on has neighbours of about its own
/// range and frees all the way; one that meets it at a grazing angle runs within a cell of
/// the wall for about that distance, and would otherwise free the wall cells the previous scans
/// hit there (the map then pulls the next scan back along a corridor).
fn grazing_margin_m(endpoints: &[Point2<f64>], sensor: Point2<f64>, i: usize) -> f64 {
    let range = |j: usize| (endpoints[j] - sensor).norm();
    let r = range(i);
    let before = i.checked_sub(1).map_or(0.0, |j| (range(j) - r).abs());
    let after = endpoints
        .get(i + 1)
        .map_or(0.0, |_| (range(i + 1) - r).abs());
    before.max(after).min(MAX_GRAZING_MARGIN_M)
}

/// How many of the beam's Bresenham cells (from `start` to `end`, `range_m` long) are freed when
/// the last `margin_m` are kept. The cell just before the end is never freed: a return's range
/// is good to about a cell, so that cell may hold the surface itself (freeing it thins every
/// wall to its hit cells and narrows the matcher's basin).
fn free_cells(start: [i64; 2], end: [i64; 2], range_m: f64, margin_m: f64) -> usize {
    let steps = (end[0] - start[0]).abs().max((end[1] - start[1]).abs()) as f64;
    let before_end = (steps - 1.0).max(0.0);
    if range_m <= 0.0 {
        return before_end as usize;
    }
    (steps * (1.0 - margin_m / range_m))
        .floor()
        .clamp(0.0, before_end) as usize
}

/// Calls `f` on every cell of the Bresenham line from `start` up to, not including, `end`
/// (the walk [`LogOddsGrid::add_once_along`] makes, kept here as its reference in tests).
#[cfg(test)]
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

    /// The grid's walk frees the reference walk's cells, the first `count` of them, and no other.
    #[test]
    fn the_grids_line_walk_is_bresenhams() {
        let mut grid = LogOddsGrid::new(1.0);
        grid.ensure_covers(Point2::new(-20.0, -20.0), Point2::new(20.0, 20.0));
        let mut stamp = 0;
        let mut ends = vec![[7, 3], [-5, 9], [0, -11], [-13, -2], [4, 4], [0, 0], [1, 0]];
        ends.extend((-9..=9).flat_map(|x| (-9..=9).map(move |y| [x, y])));
        for end in ends {
            let start = grid.cell_of(Point2::new(0.5, 0.5));
            let end = [start[0] + end[0], start[1] + end[1]];
            let mut reference = Vec::new();
            for_each_cell_before(start, end, |c, r| reference.push([c, r]));
            for count in [
                0,
                1,
                reference.len() / 2,
                reference.len(),
                reference.len() + 3,
            ] {
                stamp += 1;
                grid.add_once_along(start, end, count, -1.0, stamp);
                let changed: Vec<[i64; 2]> = (0..grid.width() as i64)
                    .flat_map(|c| (0..grid.height() as i64).map(move |r| [c, r]))
                    .filter(|[c, r]| grid.log_odds(*c, *r) != 0.0)
                    .collect();
                let mut expected = reference[..count.min(reference.len())].to_vec();
                expected.sort_unstable();
                assert_eq!(changed, expected, "line to {end:?}, {count} cells");
                grid.add_once_along(start, end, count, 1.0, stamp + 1_000);
            }
        }
    }

    /// A corridor wall seen from two places 0.5 m apart: the second scan's beams run along the
    /// wall at grazing angles, and must not free the cells the first scan's beams ended in.
    #[test]
    fn grazing_beams_keep_the_wall_they_run_along() {
        let wall_y = 1.0;
        let scan_from = |x0: f64| -> (Point2<f64>, Vec<Point2<f64>>) {
            let sensor = Point2::new(x0, 0.0);
            let ends = (1..80)
                .map(|i| {
                    let a = f64::from(i) * 0.01; // beams 0.01..0.79 rad above the x axis
                    Point2::new(x0 + wall_y / a.tan(), wall_y + 0.01)
                })
                .collect();
            (sensor, ends)
        };
        let mut grid = LogOddsGrid::new(0.05);
        grid.ensure_covers(Point2::new(-1.0, -1.0), Point2::new(110.0, 2.0));
        let (sensor, first) = scan_from(0.0);
        integrate_scan(&mut grid, sensor, &first, 2.2, -0.4, 1);
        let (sensor, second) = scan_from(0.5);
        integrate_scan(&mut grid, sensor, &second, 2.2, -0.4, 2);
        let second_cells: Vec<[i64; 2]> = second.iter().map(|p| grid.cell_of(*p)).collect();
        let freed: Vec<[i64; 2]> = first
            .iter()
            .map(|p| grid.cell_of(*p))
            .filter(|cell| !second_cells.contains(cell))
            .filter(|[c, r]| grid.log_odds(*c, *r) < 2.2)
            .collect();
        assert!(
            freed.is_empty(),
            "wall cells freed by grazing beams: {freed:?}"
        );
    }

    #[test]
    fn head_on_beams_free_up_to_the_cell_before_their_end() {
        let mut grid = LogOddsGrid::new(0.1);
        let sensor = Point2::new(0.05, 0.05);
        let wall: Vec<Point2<f64>> = (0..5)
            .map(|i| Point2::new(3.05, 0.05 + f64::from(i) * 0.01))
            .collect();
        integrate_scan(&mut grid, sensor, &wall, 2.2, -0.4, 1);
        let at = |x: f64| {
            let [c, r] = grid.cell_of(Point2::new(x, 0.05));
            grid.log_odds(c, r)
        };
        assert!(at(2.85) < 0.0, "two cells before the wall is free");
        assert_eq!(at(2.95), 0.0, "the cell next to the wall is left as it was");
        assert!(at(3.05) > 0.0);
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
