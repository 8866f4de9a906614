//! Branch-and-bound correlative scan matching (Hess et al. 2016, "Real-time loop closure in 2D
//! LIDAR SLAM", Sec. V): the exact best pose of a scan in a large window of a finished map.
//!
//! Owns the precomputed max-pooled grids (level `k` holds, for each cell, the largest
//! probability of the `2^k x 2^k` cells from it up and right) and the depth-first search over
//! them. A level's sum over the scan's endpoints bounds every translation its cell block
//! stands for, so whole blocks of the window are skipped once a better pose is known. Unknown
//! cells count 0, so that a pose cannot win by putting the scan where the map saw nothing.
//! Does not own which maps are searched or whether a match is kept ([`super::GraphSlam`]).

use nalgebra::{Point2, Vector2};

use super::grid::LogOddsGrid;
use crate::types::Pose2;

/// The max-pooled levels of one grid, probabilities quantised to 0..=255.
#[derive(Debug, Clone)]
pub struct PrecomputedGrids {
    cell_m: f64,
    /// World position of the corner of base cell (0, 0).
    origin_m: Vector2<f64>,
    width: i64,
    height: i64,
    /// Cells of padding below and left of the grid: `2^depth - 1`, what the coarsest level
    /// reaches past the grid's corner.
    pad: i64,
    /// Every level on the same padded raster: base cell (c, r) at `(r + pad) * stride + c + pad`.
    stride: i64,
    levels: Vec<Vec<u8>>,
}

/// The best pose a search found and its score, the mean probability at the scan's endpoints.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Found {
    pub world_from_robot: Pose2,
    pub score: f64,
}

impl PrecomputedGrids {
    /// `depth` levels above the grid itself (blocks of up to `2^depth` cells).
    pub fn new(grid: &LogOddsGrid, depth: usize) -> Self {
        let (width, height) = (grid.width() as i64, grid.height() as i64);
        let pad = (1i64 << depth) - 1;
        let stride = width + pad;
        let rows = height + pad;
        let mut base = vec![0u8; (stride * rows) as usize];
        for r in 0..height {
            let row = ((r + pad) * stride + pad) as usize;
            for c in 0..width {
                if grid.is_observed(c, r) {
                    base[row + c as usize] = (grid.prob(c, r) * 255.0).round() as u8;
                }
            }
        }
        let mut levels = vec![base];
        for k in 1..=depth {
            // Level k at c = max of level k-1 at c and c + half, in x and then in y; cells past
            // the grid are 0, so a shift past the raster's end keeps the cell itself.
            let half = 1usize << (k - 1);
            let prev = &levels[k - 1];
            let mut in_x = prev.clone();
            for row in in_x.chunks_exact_mut(stride as usize) {
                let n = row.len();
                if half < n {
                    for i in 0..n - half {
                        row[i] = row[i].max(row[i + half]);
                    }
                }
            }
            let mut level = in_x.clone();
            let shift = half * stride as usize;
            if shift < level.len() {
                let n = level.len() - shift;
                for (out, below) in level[..n].iter_mut().zip(&in_x[shift..]) {
                    *out = (*out).max(*below);
                }
            }
            levels.push(level);
        }
        Self {
            cell_m: grid.cell_m(),
            origin_m: grid.origin_m(),
            width,
            height,
            pad,
            stride,
            levels,
        }
    }

    pub fn depth(&self) -> usize {
        self.levels.len() - 1
    }

    #[inline]
    fn value(&self, level: usize, c: i64, r: i64) -> u32 {
        if c < -self.pad || r < -self.pad || c >= self.width || r >= self.height {
            return 0;
        }
        u32::from(self.levels[level][((r + self.pad) * self.stride + c + self.pad) as usize])
    }

    fn cell_of(&self, p: Point2<f64>) -> [i64; 2] {
        let g = (p.coords - self.origin_m) / self.cell_m;
        [g.x.floor() as i64, g.y.floor() as i64]
    }

    /// The best pose within `window_m` (x and y) and `window_rad` (yaw) of `centre` whose score
    /// is at least `min_score`, or `None`. The yaw step keeps the farthest used endpoint's arc
    /// under one cell; translations step by whole cells.
    pub fn search(
        &self,
        points_in_robot: &[Point2<f64>],
        centre: &Pose2,
        window_m: f64,
        window_rad: f64,
        min_score: f64,
    ) -> Option<Found> {
        if points_in_robot.is_empty() {
            return None;
        }
        let n = points_in_robot.len() as f64;
        let reach_m = points_in_robot
            .iter()
            .map(|p| p.coords.norm())
            .fold(1.0, f64::max);
        let yaw_step = (1.0 - self.cell_m.powi(2) / (2.0 * reach_m.powi(2)))
            .acos()
            .max(1e-3);
        let yaw_steps = (window_rad / yaw_step).ceil() as i64;
        let shifts = (window_m / self.cell_m).ceil() as i64;
        let depth = self.depth();
        let block = 1i64 << depth;
        // Each yaw's endpoints as base cells, with the window's centre at offset 0.
        let scans: Vec<Vec<[i64; 2]>> = (-yaw_steps..=yaw_steps)
            .map(|k| {
                let turned = Pose2::new(
                    centre.translation.vector,
                    centre.rotation.angle() + k as f64 * yaw_step,
                );
                points_in_robot
                    .iter()
                    .map(|p| self.cell_of(turned * p))
                    .collect()
            })
            .collect();
        let threshold = (min_score * n * 255.0).ceil() as u32;
        let score = |level: usize, yaw: usize, dx: i64, dy: i64| -> u32 {
            scans[yaw]
                .iter()
                .map(|[c, r]| self.value(level, c + dx, r + dy))
                .sum()
        };
        let mut roots: Vec<Candidate> = Vec::new();
        for yaw in 0..scans.len() {
            let mut dy = -shifts;
            while dy <= shifts {
                let mut dx = -shifts;
                while dx <= shifts {
                    let s = score(depth, yaw, dx, dy);
                    if s >= threshold {
                        roots.push(Candidate {
                            level: depth,
                            yaw,
                            dx,
                            dy,
                            score: s,
                        });
                    }
                    dx += block;
                }
                dy += block;
            }
        }
        roots.sort_by_key(|c| std::cmp::Reverse(c.score));
        let mut best: Option<Candidate> = None;
        let mut stack: Vec<Candidate> = Vec::new();
        for root in roots {
            if best.is_some_and(|b| root.score <= b.score) {
                break;
            }
            stack.push(root);
            while let Some(c) = stack.pop() {
                let bar = best.map_or(threshold, |b| b.score + 1);
                if c.score < bar {
                    continue;
                }
                if c.level == 0 {
                    best = Some(c);
                    continue;
                }
                let level = c.level - 1;
                let half = 1i64 << level;
                let mut children: Vec<Candidate> = Vec::with_capacity(4);
                for (ox, oy) in [(0, 0), (half, 0), (0, half), (half, half)] {
                    let (dx, dy) = (c.dx + ox, c.dy + oy);
                    if dx > shifts || dy > shifts {
                        continue;
                    }
                    let s = score(level, c.yaw, dx, dy);
                    if s >= bar {
                        children.push(Candidate {
                            level,
                            yaw: c.yaw,
                            dx,
                            dy,
                            score: s,
                        });
                    }
                }
                // Best child on top of the stack: it is searched first.
                children.sort_by_key(|c| c.score);
                stack.extend(children);
            }
        }
        best.map(|b| Found {
            world_from_robot: Pose2::new(
                centre.translation.vector + Vector2::new(b.dx as f64, b.dy as f64) * self.cell_m,
                centre.rotation.angle() + (b.yaw as i64 - yaw_steps) as f64 * yaw_step,
            ),
            score: f64::from(b.score) / (255.0 * n),
        })
    }
}

#[derive(Debug, Clone, Copy)]
struct Candidate {
    level: usize,
    yaw: usize,
    dx: i64,
    dy: i64,
    score: u32,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An L of walls and a post, mapped from the origin by ray casting.
    fn mapped_corner() -> (LogOddsGrid, Vec<Point2<f64>>) {
        let mut points = Vec::new();
        for i in 0..80 {
            points.push(Point2::new(4.0, -2.0 + i as f64 * 0.05));
            points.push(Point2::new(-1.0 + i as f64 * 0.05, 2.0));
        }
        for i in 0..8 {
            points.push(Point2::new(1.0 + i as f64 * 0.05, -1.5));
        }
        let mut grid = LogOddsGrid::new(0.05);
        for stamp in 1..=3 {
            super::super::ray_update::integrate_scan(
                &mut grid,
                Point2::origin(),
                &points,
                2.2,
                -0.4,
                stamp,
            );
        }
        (grid, points)
    }

    #[test]
    fn finds_a_far_offset_exactly_and_matches_exhaustive_search() {
        let (grid, world_points) = mapped_corner();
        let grids = PrecomputedGrids::new(&grid, 5);
        let truth = Pose2::new(Vector2::new(0.3, -0.2), 0.25);
        let in_robot: Vec<Point2<f64>> = world_points.iter().map(|p| truth.inverse() * p).collect();
        let guess = Pose2::new(Vector2::new(-0.6, 0.5), 0.0);
        let found = grids
            .search(&in_robot, &guess, 1.2, 0.4, 0.3)
            .expect("a match");
        let d = truth.inverse() * found.world_from_robot;
        assert!(d.translation.vector.norm() < 0.08, "{d}");
        assert!(d.rotation.angle().abs() < 0.02, "{d}");
        assert!(found.score > 0.5, "{}", found.score);
        // The exhaustive search over the same candidates agrees on the score.
        let depth0 = PrecomputedGrids::new(&grid, 0);
        let exhaustive = depth0
            .search(&in_robot, &guess, 1.2, 0.4, 0.3)
            .expect("a match");
        assert!((exhaustive.score - found.score).abs() < 1e-9);
    }

    #[test]
    fn a_scan_of_somewhere_else_finds_nothing_above_the_bar() {
        let (grid, _) = mapped_corner();
        let grids = PrecomputedGrids::new(&grid, 4);
        let elsewhere: Vec<Point2<f64>> = (0..100)
            .map(|i| Point2::new(-3.0, -3.0 + i as f64 * 0.06))
            .collect();
        assert!(
            grids
                .search(&elsewhere, &Pose2::identity(), 0.5, 0.2, 0.6)
                .is_none()
        );
        assert!(
            grids
                .search(&[], &Pose2::identity(), 0.5, 0.2, 0.1)
                .is_none()
        );
    }
}
