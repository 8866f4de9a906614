//! The survey route a simulated robot walks when no planner drives it (`sitescan sim`).
//!
//! Owns a coarse free-space grid of the true world (the simulator may look at its own world;
//! the mission and its planners never do) and shortest collision-free paths on it: an
//! 8-connected A* between the survey's stops, shortened by line-of-sight pruning. The stops
//! are the caller's (e.g. a viewpoint beside every scaffold, visited nearest first).

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use nalgebra::{Point2, Vector3};

use super::Collider;
use crate::types::Pose3;

/// Free space of a rectangle, in square cells.
pub struct FreeGrid {
    origin: Point2<f64>,
    cell_m: f64,
    cols: usize,
    rows: usize,
    free: Vec<bool>,
}

impl FreeGrid {
    /// Marks a cell free when a box of `half_extents_m` (the robot plus a margin, turned to
    /// either axis) at the cell centre, `body_z_m` above `z_of(x, y)`, touches nothing.
    pub fn build(
        world: &impl Collider,
        z_of: impl Fn(f64, f64) -> f64,
        min: Point2<f64>,
        max: Point2<f64>,
        cell_m: f64,
        half_extents_m: Vector3<f64>,
        body_z_m: f64,
    ) -> Self {
        let cols = ((max.x - min.x) / cell_m).ceil().max(1.0) as usize;
        let rows = ((max.y - min.y) / cell_m).ceil().max(1.0) as usize;
        // A disc-like footprint: the box's larger half extent both ways.
        let r = half_extents_m.x.max(half_extents_m.y);
        let square = Vector3::new(r, r, half_extents_m.z);
        let mut free = vec![false; cols * rows];
        for row in 0..rows {
            for col in 0..cols {
                let x = min.x + (col as f64 + 0.5) * cell_m;
                let y = min.y + (row as f64 + 0.5) * cell_m;
                let pose = Pose3::translation(x, y, z_of(x, y) + body_z_m);
                free[row * cols + col] = world.box_collision(&pose, &square).is_none();
            }
        }
        Self {
            origin: min,
            cell_m,
            cols,
            rows,
            free,
        }
    }

    fn cell_of(&self, p: Point2<f64>) -> Option<(usize, usize)> {
        let c = ((p.x - self.origin.x) / self.cell_m).floor();
        let r = ((p.y - self.origin.y) / self.cell_m).floor();
        (c >= 0.0 && r >= 0.0 && (c as usize) < self.cols && (r as usize) < self.rows)
            .then_some((c as usize, r as usize))
    }

    fn center(&self, (c, r): (usize, usize)) -> Point2<f64> {
        Point2::new(
            self.origin.x + (c as f64 + 0.5) * self.cell_m,
            self.origin.y + (r as f64 + 0.5) * self.cell_m,
        )
    }

    pub fn is_free(&self, p: Point2<f64>) -> bool {
        self.cell_of(p)
            .is_some_and(|(c, r)| self.free[r * self.cols + c])
    }

    /// The free cell centre nearest to `p` within `radius_m`, if any.
    pub fn nearest_free(&self, p: Point2<f64>, radius_m: f64) -> Option<Point2<f64>> {
        let steps = (radius_m / self.cell_m).ceil() as i64;
        let (pc, pr) = (
            ((p.x - self.origin.x) / self.cell_m).floor() as i64,
            ((p.y - self.origin.y) / self.cell_m).floor() as i64,
        );
        let mut best: Option<(f64, Point2<f64>)> = None;
        for dr in -steps..=steps {
            for dc in -steps..=steps {
                let (c, r) = (pc + dc, pr + dr);
                if c < 0
                    || r < 0
                    || c as usize >= self.cols
                    || r as usize >= self.rows
                    || !self.free[r as usize * self.cols + c as usize]
                {
                    continue;
                }
                let q = self.center((c as usize, r as usize));
                let d = (q - p).norm();
                if d <= radius_m && best.is_none_or(|(bd, _)| d < bd) {
                    best = Some((d, q));
                }
            }
        }
        best.map(|b| b.1)
    }

    /// Whether the straight segment stays in free cells (sampled at a quarter cell).
    pub fn line_free(&self, a: Point2<f64>, b: Point2<f64>) -> bool {
        let n = ((b - a).norm() / (self.cell_m * 0.25)).ceil().max(1.0) as usize;
        (0..=n).all(|i| self.is_free(a + (b - a) * (i as f64 / n as f64)))
    }

    /// Shortest 8-connected path of free cells from `a` to `b`, pruned to the corners that
    /// line of sight needs. None when `b` cannot be reached.
    pub fn path(&self, a: Point2<f64>, b: Point2<f64>) -> Option<Vec<Point2<f64>>> {
        let start = self.cell_of(a)?;
        let goal = self.cell_of(b)?;
        let idx = |(c, r): (usize, usize)| r * self.cols + c;
        if !self.free[idx(start)] || !self.free[idx(goal)] {
            return None;
        }
        let h = |(c, r): (usize, usize)| {
            let (dc, dr) = (
                (c as f64 - goal.0 as f64).abs(),
                (r as f64 - goal.1 as f64).abs(),
            );
            (dc.max(dr) + (std::f64::consts::SQRT_2 - 1.0) * dc.min(dr)) * 1000.0
        };
        let mut cost = vec![u64::MAX; self.free.len()];
        let mut parent = vec![usize::MAX; self.free.len()];
        let mut open = BinaryHeap::new();
        cost[idx(start)] = 0;
        open.push(Reverse((h(start) as u64, idx(start))));
        while let Some(Reverse((_, i))) = open.pop() {
            if i == idx(goal) {
                break;
            }
            let (c, r) = (i % self.cols, i / self.cols);
            for (dc, dr) in [
                (-1i64, 0i64),
                (1, 0),
                (0, -1),
                (0, 1),
                (-1, -1),
                (-1, 1),
                (1, -1),
                (1, 1),
            ] {
                let (nc, nr) = (c as i64 + dc, r as i64 + dr);
                if nc < 0 || nr < 0 || nc as usize >= self.cols || nr as usize >= self.rows {
                    continue;
                }
                let n = (nc as usize, nr as usize);
                // No corner cutting: a diagonal step needs both side cells free.
                if !self.free[idx(n)]
                    || (dc != 0
                        && dr != 0
                        && (!self.free[idx((nc as usize, r))] || !self.free[idx((c, nr as usize))]))
                {
                    continue;
                }
                let step = if dc != 0 && dr != 0 { 1414 } else { 1000 };
                let next = cost[i] + step;
                if next < cost[idx(n)] {
                    cost[idx(n)] = next;
                    parent[idx(n)] = i;
                    open.push(Reverse((next + h(n) as u64, idx(n))));
                }
            }
        }
        if cost[idx(goal)] == u64::MAX {
            return None;
        }
        let mut cells = vec![idx(goal)];
        while let Some(&last) = cells.last() {
            if last == idx(start) {
                break;
            }
            cells.push(parent[last]);
        }
        cells.reverse();
        let mut points: Vec<Point2<f64>> = cells
            .iter()
            .map(|&i| self.center((i % self.cols, i / self.cols)))
            .collect();
        if let Some(first) = points.first_mut() {
            *first = a;
        }
        if let Some(last) = points.last_mut() {
            *last = b;
        }
        // Line-of-sight pruning: keep a corner only where the straight line would leave free space.
        let mut pruned = vec![points[0]];
        let mut k = 0;
        while k + 1 < points.len() {
            let mut far = k + 1;
            while far + 1 < points.len() && self.line_free(points[k], points[far + 1]) {
                far += 1;
            }
            pruned.push(points[far]);
            k = far;
        }
        Some(pruned)
    }
}

/// A route from `start` through every reachable stop (nearest first), on free cells.
/// Returns the waypoints and the stops that could not be reached.
pub fn survey_route(
    grid: &FreeGrid,
    start: Point2<f64>,
    stops: &[Point2<f64>],
) -> (Vec<Point2<f64>>, Vec<Point2<f64>>) {
    let mut pending: Vec<Point2<f64>> = stops
        .iter()
        .filter_map(|&s| grid.nearest_free(s, 3.0))
        .collect();
    let unreachable_near: Vec<Point2<f64>> = stops
        .iter()
        .copied()
        .filter(|&s| grid.nearest_free(s, 3.0).is_none())
        .collect();
    let mut unreachable = unreachable_near;
    let mut here = start;
    let mut route = vec![start];
    while !pending.is_empty() {
        // Nearest by straight distance first; fall back to the next if no path exists.
        pending.sort_by(|a, b| (b - here).norm().total_cmp(&(a - here).norm()));
        let Some(next) = pending.pop() else { break };
        match grid.path(here, next) {
            Some(path) => {
                route.extend(path.into_iter().skip(1));
                here = next;
            }
            None => unreachable.push(next),
        }
    }
    (route, unreachable)
}

/// Where a survey stops to look at the scaffolds: beside every run's outer face (and its inner
/// face when no building stands there), every ~8 m along it, at a distance that grows with the
/// run's height (0.6 H, 4-10 m).
pub fn survey_stops(truth: &super::GroundTruth) -> Vec<Point2<f64>> {
    let mut stops = Vec::new();
    for scaffold in &truth.scaffolds {
        for run in &scaffold.runs {
            let f = &run.footprint;
            let (c, s) = (f.yaw_rad.cos(), f.yaw_rad.sin());
            let along = nalgebra::Vector2::new(c, s);
            let right = nalgebra::Vector2::new(s, -c);
            let view_m = (0.6 * run.height_m).clamp(4.0, 10.0) + f.depth_m * 0.5;
            let n = (f.length_m / 8.0).ceil().max(1.0) as usize;
            let sides: &[f64] = if scaffold.building.is_some() {
                &[1.0]
            } else {
                &[1.0, -1.0]
            };
            for &side in sides {
                for k in 0..n {
                    let u = (k as f64 + 0.5) / n as f64 - 0.5;
                    let center = Point2::new(f.center_x_m, f.center_y_m);
                    stops.push(center + along * (u * f.length_m) + right * (side * view_m));
                }
            }
        }
    }
    stops
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A world with one wall from (5, -5) to (5, 5), 0.2 m thick.
    struct Wall;
    impl Collider for Wall {
        fn box_collision(&self, world_from_body: &Pose3, half: &Vector3<f64>) -> Option<u32> {
            let p = world_from_body.translation.vector;
            let hits = (p.x - 5.0).abs() < 0.1 + half.x && p.y.abs() < 5.0 + half.y;
            hits.then_some(7)
        }
    }

    fn grid() -> FreeGrid {
        FreeGrid::build(
            &Wall,
            |_, _| 0.0,
            Point2::new(-2.0, -10.0),
            Point2::new(12.0, 10.0),
            0.25,
            Vector3::new(0.35, 0.15, 0.15),
            0.45,
        )
    }

    #[test]
    fn the_path_goes_round_the_wall_and_stays_free() {
        let g = grid();
        let path = g
            .path(Point2::new(0.0, 0.0), Point2::new(10.0, 0.0))
            .expect("reachable round the end");
        assert!(path.windows(2).all(|w| g.line_free(w[0], w[1])));
        assert!(
            path.iter().any(|p| p.y.abs() > 5.0),
            "goes past an end of the wall: {path:?}"
        );
        assert!(path.len() <= 6, "pruned to a few corners: {path:?}");
    }

    #[test]
    fn an_enclosed_stop_is_reported_unreachable() {
        let g = grid();
        assert!(
            g.path(Point2::new(0.0, 0.0), Point2::new(5.0, 0.0))
                .is_none()
        );
        let (route, unreachable) = survey_route(
            &g,
            Point2::new(0.0, 0.0),
            &[Point2::new(8.0, 2.0), Point2::new(-1.0, 9.0)],
        );
        assert!(unreachable.is_empty());
        assert!(route.len() >= 3);
    }
}
