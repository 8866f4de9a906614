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
    /// True wall cells farther than `WALL_TOLERANCE_M` from an occupied map cell.
    pub missed_true_walls: Vec<usize>,
    pub map_to_truth_m: f64,
    pub truth_to_map_m: f64,
    /// The true walls to the map's walls (occupied cells that border free space).
    pub truth_to_map_faces_m: f64,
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

    /// Hausdorff distance between the map and the reference walls (cell centres; exact
    /// Euclidean distance transforms instead of a kd-tree).
    /// - From the map: its walls, the occupied cells that border free space, each to the
    ///   nearest reference wall. A wall is compared as seen from the room: range noise that
    ///   lands a return behind the wall's face makes occupied cells inside the wall, which the
    ///   map's own free space never borders; `all_occupied_m` keeps them, for comparison.
    /// - To the map: each reference wall cell to the nearest occupied map cell. Whether the
    ///   map has the obstacle there is the question, not whether the cell before it is already
    ///   sure to be free: the cell in front of a face that the face's returns sometimes land
    ///   in stays between free and occupied. `truth_to_map_faces_m` asks for map walls there
    ///   too, for comparison (until 2026-12-24 it was the reported distance).
    pub fn wall_distances(&self, grid: &OccupancyGrid) -> WallDistances {
        let (cols, rows) = (self.frame.cols, self.frame.rows);
        let occupied: Vec<bool> = grid.data.iter().map(|&v| v >= OCCUPIED_PERCENT).collect();
        let free: Vec<bool> = grid.data.iter().map(|&v| is_free(v)).collect();
        let walls: Vec<bool> = (0..cols * rows)
            .map(|i| occupied[i] && self.frame.neighbours(i).any(|(j, _)| free[j]))
            .collect();
        let map_distance = distance_transform_m(cols, rows, self.frame.cell_m, |i| occupied[i]);
        let face_distance = distance_transform_m(cols, rows, self.frame.cell_m, |i| walls[i]);
        let mut all = Vec::new();
        let (mut misplaced_map_walls, mut missed_true_walls) = (Vec::new(), Vec::new());
        let (mut map_to_truth, mut truth_to_map, mut all_occupied) = (0.0f64, 0.0f64, 0.0f64);
        let mut truth_to_map_faces = 0.0f64;
        for i in 0..cols * rows {
            if occupied[i] {
                let d = f64::from(self.wall_distance_m[i]);
                all_occupied = all_occupied.max(d);
                if walls[i] {
                    if d > WALL_TOLERANCE_M + 1e-6 {
                        misplaced_map_walls.push(i);
                    }
                    map_to_truth = map_to_truth.max(d);
                    all.push(d);
                }
            }
            if self.reference_walls[i] {
                let d = f64::from(map_distance[i]);
                if d > WALL_TOLERANCE_M + 1e-6 {
                    missed_true_walls.push(i);
                }
                truth_to_map = truth_to_map.max(d);
                truth_to_map_faces = truth_to_map_faces.max(f64::from(face_distance[i]));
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
            truth_to_map_faces_m: truth_to_map_faces,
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

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Isometry2;
    use sitescan_core::types::Pose3;

    const N: usize = 20;

    /// A 1 m square at 0.05 m: free west of column 10, a wall from column 10 on.
    fn wall_truth() -> Truth {
        let frame = GridFrame {
            cols: N,
            rows: N,
            cell_m: 0.05,
            map_from_grid: Isometry2::identity(),
        };
        let occupied = |i: usize| i % N >= 10;
        let reference_free: Vec<bool> = (0..N * N).map(|i| !occupied(i)).collect();
        let reference_walls: Vec<bool> = (0..N * N).map(|i| i % N == 10).collect();
        Truth {
            obstacle_distance_m: distance_transform_m(N, N, 0.05, occupied),
            wall_distance_m: distance_transform_m(N, N, 0.05, |i| reference_walls[i]),
            frame,
            reference_free,
            reference_walls,
        }
    }

    /// The map of `wall_truth` with the wall's face occupied and the rest free, `edit`ed.
    fn map(edit: impl Fn(usize, usize) -> Option<i8>) -> OccupancyGrid {
        let mut grid = OccupancyGrid::unknown("map", 0.05, N as u32, N as u32, Pose3::identity());
        for r in 0..N {
            for c in 0..N {
                let v = match c {
                    0..10 => 0,
                    10 => 100,
                    _ => OccupancyGrid::UNKNOWN,
                };
                grid.data[r * N + c] = edit(c, r).unwrap_or(v);
            }
        }
        grid
    }

    #[test]
    fn a_face_with_unsure_cells_before_it_is_still_on_the_map() {
        let truth = wall_truth();
        let whole = truth.wall_distances(&map(|_, _| None));
        assert_eq!(whole.truth_to_map_m, 0.0);
        assert_eq!(whole.map_to_truth_m, 0.0);
        // Rows 5-14 of the cells before the face are between free and occupied (returns of
        // the face land there now and then): the face is on the map, and its rows 6-13 are
        // not map walls (5 and 14 border a free cell diagonally).
        let unsure =
            truth.wall_distances(&map(|c, r| (c == 9 && (5..15).contains(&r)).then_some(40)));
        assert_eq!(unsure.truth_to_map_m, 0.0);
        assert!(unsure.missed_true_walls.is_empty());
        assert!(
            unsure.truth_to_map_faces_m >= 0.2 - 1e-6,
            "faces {}",
            unsure.truth_to_map_faces_m
        );
        // Rows 5-14 of the face itself freed: the map misses that stretch of wall.
        let gap = truth.wall_distances(&map(|c, r| (c == 10 && (5..15).contains(&r)).then_some(0)));
        assert!(
            (gap.truth_to_map_m - 0.25).abs() < 1e-6,
            "{}",
            gap.truth_to_map_m
        );
        assert_eq!(
            gap.missed_true_walls.len(),
            6,
            "rows 7-12 more than 0.1 m off"
        );
    }
}
