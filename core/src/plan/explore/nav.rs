//! Where the UGV can go on an occupancy grid, and how far each place is.
//!
//! Owns [`NavGrid`] (the grid's free cells where the robot's body, a box that keeps its heading
//! as seed 1's mecanum UGV does, plus a margin, touches no cell that is not known free: the exact
//! configuration space of a translating box, by a summed-area table) and [`Reach`] (Dijkstra
//! from the robot over it, with a cost that keeps the robot off the walls, and the path back).
//! Does not own the map or the choice of goal.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use nalgebra::Point2;

use crate::plan::brushfire::{GridFrame, is_free};
use crate::plan::distance_transform_m;
use crate::types::OccupancyGrid;

/// The robot's body for planning; defaults for seed 1's UGV ([`crate::sim::RobotParams::ugv`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct NavParams {
    /// Half the body's length along its x and width along its y. 0.35 m x 0.3 m: the UGV's.
    pub half_extents_m: [f64; 2],
    /// Kept between the body and any cell that is not known free. 0.1 m: the path follower cuts
    /// corners by a few centimetres and the map's walls are a cell thick (0.15 m closes the
    /// 1 m passages beside furniture: a start in one is stranded).
    pub margin_m: f64,
    /// Steps nearer than this to the edge of the free space cost more. 0.5 m: the robot keeps
    /// to the middle of doors and corridors, where the follower's corner cutting (a few
    /// centimetres with the UGV's 0.2 m carrot) stays within the margin.
    pub comfort_m: f64,
    /// `w` of that cost: `1 + w (1/(d + 0.1) - 1/(comfort + 0.1))`. 1.0: a metre at the edge of
    /// the free space costs about ten in the open.
    pub clearance_weight: f64,
}

impl Default for NavParams {
    fn default() -> Self {
        Self {
            half_extents_m: [0.35, 0.3],
            margin_m: 0.1,
            comfort_m: 0.5,
            clearance_weight: 1.0,
        }
    }
}

/// The cells where the robot may stand.
#[derive(Debug, Clone)]
pub struct NavGrid {
    frame: GridFrame,
    passable: Vec<bool>,
    weight: Vec<f32>,
}

impl NavGrid {
    /// The configuration space of the body turned by `yaw_rad` (its axis-aligned bounds are used).
    pub fn new(grid: &OccupancyGrid, yaw_rad: f64, params: &NavParams) -> NavGrid {
        let frame = GridFrame::of(grid);
        let (cols, rows) = (frame.cols, frame.rows);
        let (s, c) = (yaw_rad - frame.map_from_grid.rotation.angle()).sin_cos();
        let [hx, hy] = params.half_extents_m;
        let ex = c.abs() * hx + s.abs() * hy + params.margin_m;
        let ey = s.abs() * hx + c.abs() * hy + params.margin_m;
        let kx = (ex / frame.cell_m - 0.5).ceil().max(0.0) as usize;
        let ky = (ey / frame.cell_m - 0.5).ceil().max(0.0) as usize;
        // Summed-area table of blocked cells.
        let w = cols + 1;
        let mut sat = vec![0u32; w * (rows + 1)];
        for r in 0..rows {
            let mut run = 0u32;
            for col in 0..cols {
                let v = grid.data[r * cols + col];
                run += u32::from(!is_free(v));
                sat[(r + 1) * w + col + 1] = sat[r * w + col + 1] + run;
            }
        }
        let passable: Vec<bool> = (0..cols * rows)
            .map(|i| {
                let (col, r) = (i % cols, i / cols);
                if col < kx || r < ky || col + kx >= cols || r + ky >= rows {
                    return false;
                }
                let (c0, c1, r0, r1) = (col - kx, col + kx + 1, r - ky, r + ky + 1);
                sat[r1 * w + c1] + sat[r0 * w + c0] == sat[r0 * w + c1] + sat[r1 * w + c0]
            })
            .collect();
        let edge_m = distance_transform_m(cols, rows, frame.cell_m, |i| !passable[i]);
        let at_comfort = 1.0 / (params.comfort_m + 0.1);
        let weight = edge_m
            .iter()
            .zip(&passable)
            .map(|(&d, &ok)| {
                if !ok {
                    return f32::INFINITY;
                }
                let pen = (1.0 / (f64::from(d) + 0.1) - at_comfort).max(0.0);
                (1.0 + params.clearance_weight * pen) as f32
            })
            .collect();
        NavGrid {
            frame,
            passable,
            weight,
        }
    }

    pub fn frame(&self) -> &GridFrame {
        &self.frame
    }

    pub fn is_passable(&self, i: usize) -> bool {
        self.passable[i]
    }

    /// The passable cell nearest to `p_in_map` within `radius_m` (ties: lower index).
    pub fn nearest_passable(&self, p_in_map: Point2<f64>, radius_m: f64) -> Option<usize> {
        let g = self.frame.in_cells(p_in_map);
        let k = (radius_m / self.frame.cell_m).ceil() as i64;
        let (c0, r0) = (g.x.floor() as i64, g.y.floor() as i64);
        let mut best: Option<(f64, usize)> = None;
        for r in (r0 - k)..=(r0 + k) {
            for c in (c0 - k)..=(c0 + k) {
                if c < 0 || r < 0 || c >= self.frame.cols as i64 || r >= self.frame.rows as i64 {
                    continue;
                }
                let i = self.frame.index(c as usize, r as usize);
                if !self.passable[i] {
                    continue;
                }
                let d = (self.frame.center_in_map(i) - p_in_map).norm();
                if d <= radius_m && best.is_none_or(|(bd, _)| d < bd) {
                    best = Some((d, i));
                }
            }
        }
        best.map(|(_, i)| i)
    }

    /// Dijkstra from `start` over passable cells.
    pub fn reach(&self, start: usize) -> Reach {
        let n = self.frame.len();
        let mut cost = vec![f64::INFINITY; n];
        let mut length_m = vec![f32::INFINITY; n];
        let mut parent = vec![u32::MAX; n];
        let mut open = BinaryHeap::new();
        if self.passable[start] {
            cost[start] = 0.0;
            length_m[start] = 0.0;
            open.push(Reverse((0u64, start)));
        }
        while let Some(Reverse((k, cell))) = open.pop() {
            if k != cost[cell].to_bits() {
                continue;
            }
            for (next, len) in self.frame.neighbours(cell) {
                if !self.passable[next] {
                    continue;
                }
                let step = len * self.frame.cell_m;
                let cand =
                    cost[cell] + step * 0.5 * f64::from(self.weight[cell] + self.weight[next]);
                if cand < cost[next] {
                    cost[next] = cand;
                    length_m[next] = length_m[cell] + step as f32;
                    parent[next] = cell as u32;
                    open.push(Reverse((cand.to_bits(), next)));
                }
            }
        }
        Reach {
            frame: self.frame,
            start,
            length_m,
            parent,
        }
    }
}

/// Everything reachable from one cell.
#[derive(Debug, Clone)]
pub struct Reach {
    frame: GridFrame,
    start: usize,
    length_m: Vec<f32>,
    parent: Vec<u32>,
}

impl Reach {
    /// Length of the cheapest path to the cell (infinite: unreachable).
    pub fn length_m(&self, i: usize) -> f64 {
        f64::from(self.length_m[i])
    }

    pub fn is_reachable(&self, i: usize) -> bool {
        self.length_m[i].is_finite()
    }

    /// Cell centres from the start to `goal`, every `spacing_m` or so (both ends kept).
    pub fn path_to(&self, goal: usize, spacing_m: f64) -> Option<Vec<Point2<f64>>> {
        if !self.is_reachable(goal) {
            return None;
        }
        let mut cells = vec![goal];
        let mut c = goal;
        while c != self.start {
            c = self.parent[c] as usize;
            cells.push(c);
        }
        cells.reverse();
        let mut out = vec![self.frame.center_in_map(cells[0])];
        let mut since = 0.0;
        for w in cells.windows(2) {
            let (a, b) = (
                self.frame.center_in_map(w[0]),
                self.frame.center_in_map(w[1]),
            );
            since += (b - a).norm();
            if since >= spacing_m {
                out.push(b);
                since = 0.0;
            }
        }
        let last = self.frame.center_in_map(goal);
        if out.last() != Some(&last) {
            out.push(last);
        }
        Some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::Pose3;

    #[test]
    fn the_box_fits_a_door_it_is_narrower_than_and_not_one_it_is_wider_than() {
        // A wall across y = 2 m with a door from x = 1.0 to 1.9 m (0.9 m): 0.7 m of body + 0.2 m
        // margin does not fit; 1.1 m does.
        for (door_m, passes) in [(0.85, false), (1.1, true)] {
            let mut grid = OccupancyGrid::unknown("map", 0.05, 60, 80, Pose3::identity());
            grid.data.iter_mut().for_each(|v| *v = 0);
            for c in 0..60 {
                let x = (c as f64 + 0.5) * 0.05;
                if !(1.0..1.0 + door_m).contains(&x) {
                    grid.data[40 * 60 + c] = 100;
                }
            }
            let nav = NavGrid::new(&grid, 0.0, &NavParams::default());
            let start = nav
                .nearest_passable(Point2::new(1.5, 0.6), 0.1)
                .expect("start");
            let goal = nav
                .nearest_passable(Point2::new(1.5, 3.4), 0.1)
                .expect("goal");
            let reach = nav.reach(start);
            assert_eq!(reach.is_reachable(goal), passes, "door {door_m} m");
            if passes {
                let path = reach.path_to(goal, 0.2).expect("path");
                let len = reach.length_m(goal);
                assert!((2.7..3.3).contains(&len), "{len}");
                assert!(path.len() >= 10);
            }
        }
    }
}
