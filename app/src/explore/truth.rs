//! The building's truth on the map's grid, and the checks of a map against it: the explored
//! share, the Hausdorff distance of the walls, the clearance of a path to the true obstacles.
//! A SLAM map is first resampled into the truth's frame ([`resampled`]).

use nalgebra::Point2;
use sitescan_core::plan::brushfire::{GridFrame, OCCUPIED_PERCENT, is_free};
use sitescan_core::plan::distance_transform_m;
use sitescan_core::sim::IndoorSite;
use sitescan_core::types::{OccupancyGrid, Pose2};

use super::WALL_TOLERANCE_M;

/// `grid` seen in the truth's frame: each cell of `frame` takes the value of the grid's cell
/// under it once moved by `truth_from_map` (nearest cell; unknown outside the grid).
pub fn resampled(grid: &OccupancyGrid, frame: &GridFrame, truth_from_map: &Pose2) -> OccupancyGrid {
    let map_from_truth = truth_from_map.inverse();
    let mut out = grid.clone();
    for (i, v) in out.data.iter_mut().enumerate() {
        let p = map_from_truth * frame.center_in_map(i);
        *v = grid
            .cell_at(p)
            .and_then(|c| grid.get(c))
            .unwrap_or(OccupancyGrid::UNKNOWN);
    }
    out
}

/// The building's truth on the map's grid.
pub struct Truth {
    pub frame: GridFrame,
    /// Free at the laser's height and connected to the start.
    pub reference_free: Vec<bool>,
    /// Obstacle cells beside a reference free cell: the walls the robot can see.
    pub reference_walls: Vec<bool>,
    /// Distance to the nearest true obstacle cell (any), metres.
    pub obstacle_distance_m: Vec<f32>,
    /// Distance to the nearest reference wall cell, metres.
    pub wall_distance_m: Vec<f32>,
}

pub struct WallDistances {
    /// Map wall cells farther than `WALL_TOLERANCE_M` from a true wall (cell indices).
    pub misplaced_map_walls: Vec<usize>,
    /// True wall cells farther than `WALL_TOLERANCE_M` from a map wall.
    pub missed_true_walls: Vec<usize>,
    pub map_to_truth_m: f64,
    pub truth_to_map_m: f64,
    pub all_occupied_m: f64,
    pub p95_m: f64,
}

impl Truth {
    pub fn new(indoor: &IndoorSite, frame: &GridFrame, z_m: f64, start: Point2<f64>) -> Truth {
        let origin = Point2::from(frame.map_from_grid.translation.vector);
        let (cols, rows) = (frame.cols, frame.rows);
        let occupied = indoor.occupied_cells(z_m, origin, frame.cell_m, cols, rows);
        let mut reference_free = vec![false; cols * rows];
        if let Some(s) = frame.cell_of(start).filter(|&s| !occupied[s]) {
            let mut stack = vec![s];
            reference_free[s] = true;
            while let Some(i) = stack.pop() {
                let (c, r) = frame.col_row(i);
                let next = [
                    (c + 1 < cols).then(|| i + 1),
                    (c > 0).then(|| i - 1),
                    (r + 1 < rows).then(|| i + cols),
                    (r > 0).then(|| i - cols),
                ];
                for j in next.into_iter().flatten() {
                    if !occupied[j] && !reference_free[j] {
                        reference_free[j] = true;
                        stack.push(j);
                    }
                }
            }
        }
        let reference_walls: Vec<bool> = (0..cols * rows)
            .map(|i| occupied[i] && frame.neighbours(i).any(|(j, _)| reference_free[j]))
            .collect();
        let obstacle_distance_m = distance_transform_m(cols, rows, frame.cell_m, |i| occupied[i]);
        let wall_distance_m =
            distance_transform_m(cols, rows, frame.cell_m, |i| reference_walls[i]);
        Truth {
            frame: *frame,
            reference_free,
            reference_walls,
            obstacle_distance_m,
            wall_distance_m,
        }
    }

    pub fn free_area_m2(&self) -> f64 {
        self.reference_free.iter().filter(|v| **v).count() as f64 * self.frame.cell_m.powi(2)
    }

    /// Share of the reference free cells the map holds as known free.
    pub fn explored_fraction(&self, grid: &OccupancyGrid) -> f64 {
        let (mut total, mut known) = (0usize, 0usize);
        for (i, &f) in self.reference_free.iter().enumerate() {
            if f {
                total += 1;
                known += usize::from(is_free(grid.data[i]));
            }
        }
        if total == 0 {
            0.0
        } else {
            known as f64 / total as f64
        }
    }

    /// Hausdorff distance between the map's walls and the reference walls, both as the
    /// occupied cells that border free space (cell centres; exact Euclidean distance transforms
    /// instead of a kd-tree). A wall is compared as seen from the room: range noise that lands a
    /// return behind the wall's face makes occupied cells inside the wall, which the map's own
    /// free space never borders; `all_occupied_m` keeps them, for comparison.
    pub fn wall_distances(&self, grid: &OccupancyGrid) -> WallDistances {
        let (cols, rows) = (self.frame.cols, self.frame.rows);
        let occupied: Vec<bool> = grid.data.iter().map(|&v| v >= OCCUPIED_PERCENT).collect();
        let free: Vec<bool> = grid.data.iter().map(|&v| is_free(v)).collect();
        let walls: Vec<bool> = (0..cols * rows)
            .map(|i| occupied[i] && self.frame.neighbours(i).any(|(j, _)| free[j]))
            .collect();
        let map_distance = distance_transform_m(cols, rows, self.frame.cell_m, |i| walls[i]);
        let mut all = Vec::new();
        let (mut misplaced_map_walls, mut missed_true_walls) = (Vec::new(), Vec::new());
        let (mut map_to_truth, mut truth_to_map, mut all_occupied) = (0.0f64, 0.0f64, 0.0f64);
        for i in 0..cols * rows {
            if occupied[i] {
                let d = f64::from(self.wall_distance_m[i]);
                all_occupied = all_occupied.max(d);
                if walls[i] {
                    if d > WALL_TOLERANCE_M {
                        misplaced_map_walls.push(i);
                    }
                    map_to_truth = map_to_truth.max(d);
                    all.push(d);
                }
            }
            if self.reference_walls[i] {
                let d = f64::from(map_distance[i]);
                if d > WALL_TOLERANCE_M {
                    missed_true_walls.push(i);
                }
                truth_to_map = truth_to_map.max(d);
                all.push(d);
            }
        }
        all.sort_by(f64::total_cmp);
        let p95_m = all
            .get(all.len() * 95 / 100)
            .copied()
            .unwrap_or(f64::INFINITY);
        WallDistances {
            misplaced_map_walls,
            missed_true_walls,
            map_to_truth_m: map_to_truth,
            truth_to_map_m: truth_to_map,
            all_occupied_m: all_occupied.max(truth_to_map),
            p95_m,
        }
    }

    /// The least distance from a polyline to a true obstacle cell, sampled every quarter cell.
    pub fn path_clearance_m(&self, points: &[Point2<f64>]) -> f64 {
        let step = self.frame.cell_m * 0.25;
        let mut least = f64::INFINITY;
        for w in points.windows(2) {
            let n = ((w[1] - w[0]).norm() / step).ceil().max(1.0) as usize;
            for k in 0..=n {
                let p = w[0] + (w[1] - w[0]) * (k as f64 / n as f64);
                let d = self
                    .frame
                    .cell_of(p)
                    .map_or(0.0, |i| f64::from(self.obstacle_distance_m[i]));
                least = least.min(d);
            }
        }
        least
    }
}
