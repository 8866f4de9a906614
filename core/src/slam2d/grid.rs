//! One level of the multi-resolution map: a dense log-odds occupancy grid that grows on demand.
//!
//! Owns the cell storage (log-odds, the matching probability `M`, and which scan last touched a
//! cell), the world <-> cell transforms and growth. Cells are axis-aligned with the world; the
//! grid's corner is always a whole number of cells from the world origin, so that the levels of
//! [`super::MultiResolutionMap`] stay aligned. Does not own interpolation ([`super::bilinear`])
//! or ray casting ([`super::ray_update`]).

use nalgebra::{Point2, Vector2};

/// Cells added on a side when the grid grows: growth is rare and copying is cheap.
const GROW_CELLS: i64 = 128;
/// Log-odds are clamped to this magnitude so that a cell seen wrong for a while can recover.
const LOG_ODDS_LIMIT: f32 = 8.0;

/// A dense occupancy grid in log-odds, axis-aligned with the world frame.
#[derive(Debug, Clone)]
pub struct LogOddsGrid {
    cell_m: f64,
    /// Cell index (in whole cells from the world origin) of this grid's cell (0, 0).
    origin_cell: [i64; 2],
    width: usize,
    height: usize,
    log_odds: Vec<f32>,
    /// `M`: occupancy probability, 0.5 where nothing is known.
    prob: Vec<f32>,
    /// The map update (1-based) that last changed the cell; 0 = never observed.
    stamp: Vec<u32>,
}

impl LogOddsGrid {
    /// An empty grid (every cell unknown) with square cells of `cell_m`.
    pub fn new(cell_m: f64) -> Self {
        Self {
            cell_m,
            origin_cell: [0, 0],
            width: 0,
            height: 0,
            log_odds: Vec::new(),
            prob: Vec::new(),
            stamp: Vec::new(),
        }
    }

    pub fn cell_m(&self) -> f64 {
        self.cell_m
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    /// World position of the corner of cell (0, 0).
    pub fn origin_m(&self) -> Vector2<f64> {
        Vector2::new(
            self.origin_cell[0] as f64 * self.cell_m,
            self.origin_cell[1] as f64 * self.cell_m,
        )
    }

    /// Continuous grid coordinates of a world point, with cell centres at whole numbers.
    pub fn to_grid(&self, point_in_world: Point2<f64>) -> Vector2<f64> {
        (point_in_world.coords - self.origin_m()) / self.cell_m - Vector2::new(0.5, 0.5)
    }

    /// The cell (column, row) containing a world point; it may lie outside the grid.
    pub fn cell_of(&self, point_in_world: Point2<f64>) -> [i64; 2] {
        let g = (point_in_world.coords - self.origin_m()) / self.cell_m;
        [g.x.floor() as i64, g.y.floor() as i64]
    }

    fn index(&self, col: i64, row: i64) -> Option<usize> {
        (col >= 0 && row >= 0 && (col as usize) < self.width && (row as usize) < self.height)
            .then(|| row as usize * self.width + col as usize)
    }

    /// `M` of a cell: its occupancy probability, 0.5 outside the grid or where unobserved.
    #[inline]
    pub fn prob(&self, col: i64, row: i64) -> f32 {
        self.index(col, row).map_or(0.5, |i| self.prob[i])
    }

    /// The cell's log-odds (0 where unobserved or outside).
    pub fn log_odds(&self, col: i64, row: i64) -> f32 {
        self.index(col, row).map_or(0.0, |i| self.log_odds[i])
    }

    /// Whether any map update touched the cell.
    pub fn is_observed(&self, col: i64, row: i64) -> bool {
        self.index(col, row).is_some_and(|i| self.stamp[i] != 0)
    }

    /// Adds `delta` log-odds to a cell unless update `stamp` already changed it; returns whether
    /// it did. The cell must lie inside the grid (see [`Self::ensure_covers`]).
    #[inline]
    pub fn add_once(&mut self, col: i64, row: i64, delta: f32, stamp: u32) -> bool {
        let Some(i) = self.index(col, row) else {
            return false;
        };
        if self.stamp[i] == stamp {
            return false;
        }
        let l = (self.log_odds[i] + delta).clamp(-LOG_ODDS_LIMIT, LOG_ODDS_LIMIT);
        self.log_odds[i] = l;
        self.prob[i] = 1.0 - 1.0 / (1.0 + l.exp());
        self.stamp[i] = stamp;
        true
    }

    /// Grows the grid (keeping its content) so that it holds every cell of the world box.
    pub fn ensure_covers(&mut self, min_in_world: Point2<f64>, max_in_world: Point2<f64>) {
        let lo = self.cell_of(min_in_world);
        let hi = self.cell_of(max_in_world);
        let inside = self.width > 0
            && lo[0] >= 0
            && lo[1] >= 0
            && (hi[0] as usize) < self.width
            && (hi[1] as usize) < self.height;
        if inside {
            return;
        }
        let (old_lo, old_hi) = if self.width == 0 {
            (lo, hi)
        } else {
            ([0, 0], [self.width as i64 - 1, self.height as i64 - 1])
        };
        // Grow by a margin and by half the present size, so that growth is amortised.
        let grow = [
            GROW_CELLS.max(self.width as i64 / 2),
            GROW_CELLS.max(self.height as i64 / 2),
        ];
        let empty = self.width == 0;
        let new_lo = [
            if empty || lo[0] < old_lo[0] {
                lo[0] - grow[0]
            } else {
                old_lo[0]
            },
            if empty || lo[1] < old_lo[1] {
                lo[1] - grow[1]
            } else {
                old_lo[1]
            },
        ];
        let new_hi = [
            if empty || hi[0] > old_hi[0] {
                hi[0] + grow[0]
            } else {
                old_hi[0]
            },
            if empty || hi[1] > old_hi[1] {
                hi[1] + grow[1]
            } else {
                old_hi[1]
            },
        ];
        // Keep the old content where it was when the grid had some.
        let (new_lo, new_hi) = if self.width == 0 {
            (new_lo, new_hi)
        } else {
            (
                [new_lo[0].min(0), new_lo[1].min(0)],
                [
                    new_hi[0].max(self.width as i64 - 1),
                    new_hi[1].max(self.height as i64 - 1),
                ],
            )
        };
        let width = (new_hi[0] - new_lo[0] + 1) as usize;
        let height = (new_hi[1] - new_lo[1] + 1) as usize;
        let mut log_odds = vec![0.0; width * height];
        let mut prob = vec![0.5; width * height];
        let mut stamp = vec![0; width * height];
        for row in 0..self.height {
            let src = row * self.width;
            let dst = (row as i64 - new_lo[1]) as usize * width + (-new_lo[0]) as usize;
            log_odds[dst..dst + self.width].copy_from_slice(&self.log_odds[src..src + self.width]);
            prob[dst..dst + self.width].copy_from_slice(&self.prob[src..src + self.width]);
            stamp[dst..dst + self.width].copy_from_slice(&self.stamp[src..src + self.width]);
        }
        self.origin_cell = [
            self.origin_cell[0] + new_lo[0],
            self.origin_cell[1] + new_lo[1],
        ];
        self.width = width;
        self.height = height;
        self.log_odds = log_odds;
        self.prob = prob;
        self.stamp = stamp;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn growing_keeps_cells_at_their_world_place() {
        let mut grid = LogOddsGrid::new(0.1);
        grid.ensure_covers(Point2::new(0.0, 0.0), Point2::new(1.0, 1.0));
        let p = Point2::new(0.55, 0.25);
        let [c, r] = grid.cell_of(p);
        assert!(grid.add_once(c, r, 2.0, 1));
        grid.ensure_covers(Point2::new(-50.0, -30.0), Point2::new(40.0, 2.0));
        let [c2, r2] = grid.cell_of(p);
        assert_eq!(grid.log_odds(c2, r2), 2.0);
        assert!(grid.is_observed(c2, r2));
        assert!(grid.prob(c2, r2) > 0.85);
        assert!(grid.cell_of(Point2::new(-50.0, -30.0))[0] >= 0);
    }

    #[test]
    fn a_cell_changes_once_per_update() {
        let mut grid = LogOddsGrid::new(0.05);
        grid.ensure_covers(Point2::new(0.0, 0.0), Point2::new(1.0, 1.0));
        assert!(grid.add_once(3, 4, 1.0, 7));
        assert!(!grid.add_once(3, 4, 1.0, 7));
        assert!(grid.add_once(3, 4, 1.0, 8));
        assert_eq!(grid.log_odds(3, 4), 2.0);
    }

    #[test]
    fn outside_cells_are_unknown() {
        let grid = LogOddsGrid::new(0.05);
        assert_eq!(grid.prob(-1, 5), 0.5);
        assert!(!grid.is_observed(0, 0));
    }
}
