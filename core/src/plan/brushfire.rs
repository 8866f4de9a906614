//! Brushfire: the distance from every cell of an occupancy grid to its nearest obstacle cell,
//! and which obstacle cell that is.
//!
//! Owns [`Brushfire`] (a wavefront from the obstacle cells, in order of distance, that carries
//! each cell's nearest obstacle to its 8 neighbours, as in Lau, Sprunk and Burgard 2013,
//! "dynamicvoronoi") and [`GridFrame`] (cell <-> map for a grid laid flat in the map frame).
//! Distances are Euclidean between cell centres; carrying the nearest obstacle instead of
//! adding step lengths keeps them within a small fraction of a cell of the exact transform
//! ([`super::distance_transform_m`], checked in the tests). Does not own the Voronoi diagram
//! ([`super::voronoi`]) nor what counts as an obstacle ([`Obstacles`] says it).

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use nalgebra::{Isometry2, Point2, Vector2};

use crate::types::{OccupancyGrid, pose2_from_pose3};

/// Cells at or above this occupancy (percent) are obstacles: the ROS map_server's default
/// `occupied_thresh` of 0.65.
pub const OCCUPIED_PERCENT: i8 = 65;

/// Cells under this occupancy (percent) are known free: map_server's `free_thresh` of 0.196.
/// Between the two a cell is uncertain (one stray pass through a wall's inside leaves it at 40).
pub const FREE_PERCENT: i8 = 20;

/// Seen and known free (`0 <= v < FREE_PERCENT`).
pub fn is_free(value: i8) -> bool {
    (0..FREE_PERCENT).contains(&value)
}

/// What counts as an obstacle in an occupancy grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Obstacles {
    /// Occupied cells only.
    Occupied,
    /// Every cell not known free: occupied, uncertain and unknown (the drone never flies where
    /// the map has not looked).
    OccupiedOrUnknown,
}

impl Obstacles {
    pub fn is_obstacle(self, value: i8) -> bool {
        match self {
            Obstacles::Occupied => value >= OCCUPIED_PERCENT,
            Obstacles::OccupiedOrUnknown => !is_free(value),
        }
    }
}

/// A grid's size and its placement in the map frame (planar part of `map_from_grid`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridFrame {
    pub cols: usize,
    pub rows: usize,
    pub cell_m: f64,
    pub map_from_grid: Isometry2<f64>,
}

impl GridFrame {
    pub fn of(grid: &OccupancyGrid) -> GridFrame {
        GridFrame {
            cols: grid.width as usize,
            rows: grid.height as usize,
            cell_m: f64::from(grid.resolution_m),
            map_from_grid: pose2_from_pose3(&grid.map_from_grid),
        }
    }

    pub fn len(&self) -> usize {
        self.cols * self.rows
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn col_row(&self, i: usize) -> (usize, usize) {
        (i % self.cols, i / self.cols)
    }

    pub fn index(&self, col: usize, row: usize) -> usize {
        row * self.cols + col
    }

    pub fn center_in_map(&self, i: usize) -> Point2<f64> {
        let (c, r) = self.col_row(i);
        self.map_from_grid
            * Point2::new(
                (c as f64 + 0.5) * self.cell_m,
                (r as f64 + 0.5) * self.cell_m,
            )
    }

    /// A map point in grid units (cells, from the grid's corner).
    pub fn in_cells(&self, p_in_map: Point2<f64>) -> Vector2<f64> {
        (self.map_from_grid.inverse() * p_in_map).coords / self.cell_m
    }

    /// The cell containing a map point, if inside.
    pub fn cell_of(&self, p_in_map: Point2<f64>) -> Option<usize> {
        let g = self.in_cells(p_in_map);
        let (c, r) = (g.x.floor(), g.y.floor());
        (c >= 0.0 && r >= 0.0 && c < self.cols as f64 && r < self.rows as f64)
            .then(|| self.index(c as usize, r as usize))
    }

    /// Every cell the segment from `a` to `b` crosses, in order (Amanatides and Woo's
    /// traversal); through a corner, both cells beside it too. `None` for a cell outside the
    /// grid.
    pub fn cells_crossed(&self, a: Point2<f64>, b: Point2<f64>) -> Vec<Option<usize>> {
        let cell = |col: i64, row: i64| {
            let inside =
                (0..self.cols as i64).contains(&col) && (0..self.rows as i64).contains(&row);
            inside.then(|| self.index(col as usize, row as usize))
        };
        let (from, to) = (self.in_cells(a), self.in_cells(b));
        let (mut col, mut row) = (from.x.floor() as i64, from.y.floor() as i64);
        let (end_col, end_row) = (to.x.floor() as i64, to.y.floor() as i64);
        let d = to - from;
        // Per axis: the cell step, the segment's parameter at the next border, and per cell.
        let axis = |start: f64, cell: i64, delta: f64| -> (i64, f64, f64) {
            if delta > 0.0 {
                (1, ((cell + 1) as f64 - start) / delta, 1.0 / delta)
            } else if delta < 0.0 {
                (-1, (cell as f64 - start) / delta, -1.0 / delta)
            } else {
                (0, f64::INFINITY, f64::INFINITY)
            }
        };
        let (step_col, mut next_x, per_x) = axis(from.x, col, d.x);
        let (step_row, mut next_y, per_y) = axis(from.y, row, d.y);
        let mut crossed = vec![cell(col, row)];
        // One step per border crossed (a corner is two at once), so the loop ends.
        let borders = (end_col - col).abs() + (end_row - row).abs();
        for _ in 0..borders {
            if (col, row) == (end_col, end_row) {
                break;
            }
            if (next_x - next_y).abs() < 1e-12 {
                crossed.push(cell(col + step_col, row));
                crossed.push(cell(col, row + step_row));
                col += step_col;
                row += step_row;
                next_x += per_x;
                next_y += per_y;
            } else if next_x < next_y {
                col += step_col;
                next_x += per_x;
            } else {
                row += step_row;
                next_y += per_y;
            }
            crossed.push(cell(col, row));
        }
        if (col, row) != (end_col, end_row) {
            crossed.push(cell(end_col, end_row));
        }
        crossed
    }

    /// The 8 neighbours of a cell inside the grid, with their step length in cells.
    pub fn neighbours(&self, i: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let (c, r) = self.col_row(i);
        const STEPS: [(i64, i64, f64); 8] = [
            (1, 0, 1.0),
            (-1, 0, 1.0),
            (0, 1, 1.0),
            (0, -1, 1.0),
            (1, 1, std::f64::consts::SQRT_2),
            (-1, 1, std::f64::consts::SQRT_2),
            (1, -1, std::f64::consts::SQRT_2),
            (-1, -1, std::f64::consts::SQRT_2),
        ];
        STEPS.iter().filter_map(move |&(dc, dr, len)| {
            let (nc, nr) = (c as i64 + dc, r as i64 + dr);
            (nc >= 0 && nr >= 0 && nc < self.cols as i64 && nr < self.rows as i64)
                .then(|| (self.index(nc as usize, nr as usize), len))
        })
    }
}

/// No obstacle anywhere.
const NONE: u32 = u32::MAX;

/// Each cell's nearest obstacle cell and the distance to it.
#[derive(Debug, Clone, PartialEq)]
pub struct Brushfire {
    frame: GridFrame,
    /// Squared distance in cells to the nearest obstacle cell; `NONE` where there is none.
    sq_cells: Vec<u32>,
    /// Index of the nearest obstacle cell; `NONE` where there is none.
    nearest: Vec<u32>,
}

impl Brushfire {
    /// The brushfire of `grid` with `obstacles` deciding which cells are obstacles.
    pub fn of_grid(grid: &OccupancyGrid, obstacles: Obstacles) -> Brushfire {
        let frame = GridFrame::of(grid);
        Brushfire::new(frame, |i| {
            grid.data.get(i).is_none_or(|&v| obstacles.is_obstacle(v))
        })
    }

    /// The brushfire of a grid where `is_obstacle(i)` says which cells are obstacles.
    pub fn new(frame: GridFrame, is_obstacle: impl Fn(usize) -> bool) -> Brushfire {
        let n = frame.len();
        let mut sq_cells = vec![NONE; n];
        let mut nearest = vec![NONE; n];
        let mut open: BinaryHeap<Reverse<(u32, u32)>> = BinaryHeap::new();
        for i in 0..n {
            if is_obstacle(i) {
                sq_cells[i] = 0;
                nearest[i] = i as u32;
                // Only obstacle cells beside a free one start a wave; the rest stay at 0.
                if frame.neighbours(i).any(|(j, _)| !is_obstacle(j)) {
                    open.push(Reverse((0, i as u32)));
                }
            }
        }
        while let Some(Reverse((d, i))) = open.pop() {
            let i = i as usize;
            if d != sq_cells[i] {
                continue;
            }
            let o = nearest[i] as usize;
            let (oc, or) = frame.col_row(o);
            for (j, _) in frame.neighbours(i) {
                let (jc, jr) = frame.col_row(j);
                let (dx, dy) = (jc.abs_diff(oc) as u64, jr.abs_diff(or) as u64);
                let d2 = (dx * dx + dy * dy).min(u64::from(NONE - 1)) as u32;
                if d2 < sq_cells[j] {
                    sq_cells[j] = d2;
                    nearest[j] = o as u32;
                    open.push(Reverse((d2, j as u32)));
                }
            }
        }
        Brushfire {
            frame,
            sq_cells,
            nearest,
        }
    }

    pub fn frame(&self) -> &GridFrame {
        &self.frame
    }

    /// Distance from the cell's centre to the nearest obstacle cell's centre, metres
    /// (infinite when the grid has no obstacle).
    pub fn clearance_m(&self, i: usize) -> f64 {
        match self.sq_cells[i] {
            NONE => f64::INFINITY,
            d2 => f64::from(d2).sqrt() * self.frame.cell_m,
        }
    }

    /// The clearance of the cell under a map point; 0 outside the grid.
    pub fn clearance_at_m(&self, p_in_map: Point2<f64>) -> f64 {
        self.frame
            .cell_of(p_in_map)
            .map_or(0.0, |i| self.clearance_m(i))
    }

    /// The nearest obstacle cell, if any.
    pub fn nearest_obstacle(&self, i: usize) -> Option<usize> {
        (self.nearest[i] != NONE).then_some(self.nearest[i] as usize)
    }

    pub fn is_obstacle(&self, i: usize) -> bool {
        self.sq_cells[i] == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::distance_transform_m;
    use rand::{RngExt, SeedableRng};

    fn frame(cols: usize, rows: usize) -> GridFrame {
        GridFrame {
            cols,
            rows,
            cell_m: 0.1,
            map_from_grid: Isometry2::identity(),
        }
    }

    #[test]
    fn a_segment_crosses_every_cell_under_it_and_both_beside_a_corner() {
        let f = frame(5, 4);
        let cells = |a: (f64, f64), b: (f64, f64)| -> Vec<Option<(usize, usize)>> {
            f.cells_crossed(Point2::new(a.0, a.1), Point2::new(b.0, b.1))
                .into_iter()
                .map(|c| c.map(|i| f.col_row(i)))
                .collect()
        };
        // Along row 1, from column 0 to 3.
        let along: Vec<_> = (0..4).map(|c| Some((c, 1))).collect();
        assert_eq!(cells((0.05, 0.15), (0.35, 0.15)), along);
        // Through the corner at (0.2, 0.2), down and to the right: both cells beside it.
        assert_eq!(
            cells((0.15, 0.25), (0.25, 0.15)),
            vec![Some((1, 2)), Some((2, 2)), Some((1, 1)), Some((2, 1))]
        );
        // A shallow diagonal crosses a cell the quarter-cell samples skip: (1, 0).
        let shallow = cells((0.05, 0.01), (0.45, 0.19));
        assert!(shallow.contains(&Some((1, 0))), "{shallow:?}");
        assert_eq!(shallow.last(), Some(&Some((4, 1))));
        // Off the grid: None.
        assert_eq!(cells((0.45, 0.05), (0.55, 0.05)), vec![Some((4, 0)), None]);
        // Within one cell: that cell.
        assert_eq!(cells((0.11, 0.11), (0.19, 0.12)), vec![Some((1, 1))]);
    }

    #[test]
    fn brushfire_is_within_a_fifth_of_a_cell_of_the_exact_transform() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(4);
        let f = frame(60, 45);
        let obstacles: Vec<bool> = (0..f.len()).map(|_| rng.random_bool(0.02)).collect();
        let bf = Brushfire::new(f, |i| obstacles[i]);
        let exact = distance_transform_m(60, 45, 0.1, |i| obstacles[i]);
        let mut worst = 0.0f64;
        for (i, &e) in exact.iter().enumerate() {
            let err = bf.clearance_m(i) - f64::from(e);
            assert!(err > -1e-6, "cell {i}: brushfire below the exact distance");
            worst = worst.max(err);
            let o = bf.nearest_obstacle(i).expect("an obstacle");
            assert!(obstacles[o]);
        }
        assert!(worst < 0.02, "worst error {worst} m");
    }

    #[test]
    fn unknown_cells_are_obstacles_only_when_asked() {
        let mut grid = OccupancyGrid::unknown("map", 0.1, 5, 1, crate::types::Pose3::identity());
        grid.data = vec![0, 0, 0, -1, 100];
        let known = Brushfire::of_grid(&grid, Obstacles::Occupied);
        let drone = Brushfire::of_grid(&grid, Obstacles::OccupiedOrUnknown);
        assert!((known.clearance_m(0) - 0.4).abs() < 1e-6);
        assert!((drone.clearance_m(0) - 0.3).abs() < 1e-6);
        assert_eq!(drone.nearest_obstacle(1), Some(3));
    }
}
