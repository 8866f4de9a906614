//! The building's truth on the map's grid, and the checks of a map against it: the explored
//! share, the Hausdorff distance of the walls, the clearance of a path to the true obstacles.
//! A SLAM map's walls are compared as points, its cells' centres moved by the alignment into
//! the truth's frame (resampling the map first would move each by up to half a cell's
//! diagonal); the explored share reads the map resampled into the truth's frame
//! ([`resampled`]).

use nalgebra::Point2;
use sitescan_core::metrics::hausdorff::nearest_distances;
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
}

pub struct WallDistances {
    /// Map wall cells farther than `WALL_TOLERANCE_M` from a true wall, as the truth's cells
    /// they fall in (those outside the truth's grid left out).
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

impl WallDistances {
    /// A map that cannot be compared: every distance infinite.
    fn unmatched() -> WallDistances {
        WallDistances {
            misplaced_map_walls: Vec::new(),
            missed_true_walls: Vec::new(),
            map_to_truth_m: f64::INFINITY,
            truth_to_map_m: f64::INFINITY,
            truth_to_map_faces_m: f64::INFINITY,
            all_occupied_m: f64::INFINITY,
            p95_m: f64::INFINITY,
        }
    }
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
        Truth {
            frame: *frame,
            reference_free,
            reference_walls,
            obstacle_distance_m,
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

    /// Hausdorff distance between the map and the reference walls: cell centres as points, the
    /// map's moved by `truth_from_map` (identity for a map made at the true poses), nearest
    /// neighbours by k-d tree. `grid` is the map in its own frame, on the truth's grid layout.
    /// - From the map: its walls, the occupied cells that border free space, each to the
    ///   nearest reference wall. A wall is compared as seen from the room: range noise that
    ///   lands a return behind the wall's face makes occupied cells inside the wall, which the
    ///   map's own free space never borders; `all_occupied_m` keeps them, for comparison.
    /// - To the map: each reference wall cell to the nearest occupied map cell. Whether the
    ///   map has the obstacle there is the question, not whether the cell before it is already
    ///   sure to be free: the cell in front of a face that the face's returns sometimes land
    ///   in stays between free and occupied. `truth_to_map_faces_m` asks for map walls there
    ///   too, for comparison (until 2026-12-24 it was the reported distance).
    ///
    /// Misplaced map walls are reported as the truth's cells they fall in. A grid on another
    /// layout than the truth's, or an alignment that is not finite, compares as infinitely far.
    pub fn wall_distances(&self, grid: &OccupancyGrid, truth_from_map: &Pose2) -> WallDistances {
        let n = self.frame.cols * self.frame.rows;
        let finite = truth_from_map
            .translation
            .vector
            .iter()
            .all(|v| v.is_finite())
            && truth_from_map.rotation.angle().is_finite();
        if grid.data.len() != n || !finite {
            return WallDistances::unmatched();
        }
        let occupied: Vec<bool> = grid.data.iter().map(|&v| v >= OCCUPIED_PERCENT).collect();
        let free: Vec<bool> = grid.data.iter().map(|&v| is_free(v)).collect();
        let in_truth = |i: usize| truth_from_map * self.frame.center_in_map(i);
        let (mut map_walls, mut map_occupied) = (Vec::new(), Vec::new());
        for i in (0..n).filter(|&i| occupied[i]) {
            let p = in_truth(i);
            map_occupied.push(p);
            if self.frame.neighbours(i).any(|(j, _)| free[j]) {
                map_walls.push(p);
            }
        }
        let true_walls: Vec<Point2<f64>> = (0..n)
            .filter(|&i| self.reference_walls[i])
            .map(|i| self.frame.center_in_map(i))
            .collect();
        let from_map_walls_m = nearest_distances(&map_walls, &true_walls);
        let from_map_occupied_m = nearest_distances(&map_occupied, &true_walls);
        let to_map_m = nearest_distances(&true_walls, &map_occupied);
        let to_map_walls_m = nearest_distances(&true_walls, &map_walls);
        let beyond = |d: f64| d > WALL_TOLERANCE_M + 1e-6;
        let misplaced_map_walls = map_walls
            .iter()
            .zip(&from_map_walls_m)
            .filter(|(_, d)| beyond(**d))
            .filter_map(|(p, _)| self.frame.cell_of(*p))
            .collect();
        let missed_true_walls = (0..n)
            .filter(|&i| self.reference_walls[i])
            .zip(&to_map_m)
            .filter(|(_, d)| beyond(**d))
            .map(|(i, _)| i)
            .collect();
        let max = |d: &[f64]| d.iter().copied().fold(0.0, f64::max);
        let truth_to_map = max(&to_map_m);
        let mut all: Vec<f64> = from_map_walls_m.iter().chain(&to_map_m).copied().collect();
        all.sort_by(f64::total_cmp);
        let p95_m = all
            .get(all.len() * 95 / 100)
            .copied()
            .unwrap_or(f64::INFINITY);
        WallDistances {
            misplaced_map_walls,
            missed_true_walls,
            map_to_truth_m: max(&from_map_walls_m),
            truth_to_map_m: truth_to_map,
            truth_to_map_faces_m: max(&to_map_walls_m),
            all_occupied_m: max(&from_map_occupied_m).max(truth_to_map),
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

    /// A SLAM map is aligned by a fraction of a cell: its walls are that far off, not a whole
    /// cell or none as they would be after resampling onto the truth's cells.
    #[test]
    fn a_map_moved_by_part_of_a_cell_is_that_far_from_the_truth() {
        let truth = wall_truth();
        let moved = truth.wall_distances(&map(|_, _| None), &Pose2::translation(0.02, 0.0));
        assert!(
            (moved.map_to_truth_m - 0.02).abs() < 1e-9,
            "{}",
            moved.map_to_truth_m
        );
        assert!(
            (moved.truth_to_map_m - 0.02).abs() < 1e-9,
            "{}",
            moved.truth_to_map_m
        );
        let turned = truth.wall_distances(&map(|_, _| None), &Pose2::rotation(0.01));
        // The face is 0.5 m from the origin and 1 m long: turned by 0.01 rad about the origin,
        // its far end moves by up to 1.1 cm.
        assert!(turned.map_to_truth_m > 0.004 && turned.map_to_truth_m < 0.012);
        assert!(turned.misplaced_map_walls.is_empty() && turned.missed_true_walls.is_empty());
    }

    #[test]
    fn a_map_on_another_grid_or_a_broken_alignment_is_infinitely_far() {
        let truth = wall_truth();
        let mut small = map(|_, _| None);
        small.data.truncate(N * N / 2);
        let other = truth.wall_distances(&small, &Pose2::identity());
        assert!(other.map_to_truth_m.is_infinite() && other.truth_to_map_m.is_infinite());
        let nan = truth.wall_distances(&map(|_, _| None), &Pose2::translation(f64::NAN, 0.0));
        assert!(nan.map_to_truth_m.is_infinite());
    }

    #[test]
    fn a_face_with_unsure_cells_before_it_is_still_on_the_map() {
        let truth = wall_truth();
        let whole = truth.wall_distances(&map(|_, _| None), &Pose2::identity());
        assert_eq!(whole.truth_to_map_m, 0.0);
        assert_eq!(whole.map_to_truth_m, 0.0);
        // Rows 5-14 of the cells before the face are between free and occupied (returns of
        // the face land there now and then): the face is on the map, and its rows 6-13 are
        // not map walls (5 and 14 border a free cell diagonally).
        let unsure = truth.wall_distances(
            &map(|c, r| (c == 9 && (5..15).contains(&r)).then_some(40)),
            &Pose2::identity(),
        );
        assert_eq!(unsure.truth_to_map_m, 0.0);
        assert!(unsure.missed_true_walls.is_empty());
        assert!(
            unsure.truth_to_map_faces_m >= 0.2 - 1e-6,
            "faces {}",
            unsure.truth_to_map_faces_m
        );
        // Rows 5-14 of the face itself freed: the map misses that stretch of wall.
        let gap = truth.wall_distances(
            &map(|c, r| (c == 10 && (5..15).contains(&r)).then_some(0)),
            &Pose2::identity(),
        );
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
