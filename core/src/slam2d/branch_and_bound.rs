//! Branch-and-bound correlative scan matching (Hess et al. 2016, "Real-time loop closure in 2D
//! LIDAR SLAM", Sec. V): the exact best pose of a scan in a large window of a finished map, and
//! the runners-up that lie apart from it (a corridor's doors, a repeated room).
//!
//! Owns the precomputed max-pooled grids (level `k` holds, for each cell, the largest
//! probability of the `2^k x 2^k` cells from it up and right) and the depth-first search over
//! them. A level's sum over the scan's endpoints bounds every translation its cell block
//! stands for, so whole blocks of the window are skipped once enough better poses are known.
//! Unknown cells count 0, so that a pose cannot win by putting the scan where the map saw
//! nothing.
//! Does not own which maps are searched or whether a match is kept ([`super::GraphSlam`]).

use nalgebra::{Point2, Vector2};

use super::grid::{LogOddsGrid, floor_to_i64};
use crate::types::Pose2;

/// Two poses of [`PrecomputedGrids::search_distinct`] this close in x and y ...
pub const DISTINCT_M: f64 = 0.5;
/// ... and in yaw are the same match. 0.5 m and 0.1 rad: Gauss-Newton from either ends in the
/// same place.
pub const DISTINCT_RAD: f64 = 0.1;
/// The runners-up score at least this fraction of the best's: poorer poses are not worth
/// refining, and the bar they set prunes most of the window (`slam2d` on freiburg-101 ran
/// 10-15 % faster at 0.6 than with no floor, and the front end broke about as often on the
/// four CARMEN logs).
pub const DISTINCT_MIN_FRACTION: f64 = 0.6;

/// The max-pooled levels of one grid, probabilities quantised to 0..=255.
#[derive(Debug, Clone)]
pub struct PrecomputedGrids {
    cell_m: f64,
    /// World position of the corner of the source grid's cell (0, 0).
    origin_m: Vector2<f64>,
    /// The source grid's cell of base cell (0, 0): the levels hold only the box of observed
    /// cells (everything else scores 0 anyway).
    crop: [i64; 2],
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
        let (crop, width, height) = match grid.observed_box() {
            Some((lo, hi)) => (lo, hi[0] - lo[0] + 1, hi[1] - lo[1] + 1),
            None => ([0, 0], 0, 0),
        };
        let pad = (1i64 << depth) - 1;
        let stride = width + pad;
        let rows = height + pad;
        let mut base = vec![0u8; (stride * rows) as usize];
        for r in 0..height {
            let row = ((r + pad) * stride + pad) as usize;
            let out = &mut base[row..row + width as usize];
            let source = grid
                .observed_prob_row((r + crop[1]) as usize)
                .skip(crop[0] as usize);
            for (cell, p) in out.iter_mut().zip(source) {
                *cell = quantised(p);
            }
        }
        let mut levels = Vec::with_capacity(depth + 1);
        levels.push(base);
        for k in 1..=depth {
            // Level k at c = max of level k-1 at c and c + half, in x and then in y; cells past
            // the grid are 0, so a shift past the raster's end keeps the cell itself.
            let half = 1usize << (k - 1);
            let mut level = levels[k - 1].clone();
            for row in level.chunks_exact_mut(stride as usize) {
                max_with_shifted(row, half);
            }
            max_with_shifted(&mut level, half * stride as usize);
            levels.push(level);
        }
        Self {
            cell_m: grid.cell_m(),
            origin_m: grid.origin_m(),
            crop,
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

    /// A scan's cells for a search that shifts them by at most `shifts` cells in x and y:
    /// those on the padded raster at every shift go in by their place on it, those off it at
    /// every shift (they score 0) are left out, and the rest are kept to be tested per shift.
    fn turned_scan(
        &self,
        cells: impl ExactSizeIterator<Item = [i64; 2]>,
        shifts: i64,
    ) -> TurnedScan {
        let mut scan = TurnedScan {
            offsets: Vec::with_capacity(cells.len()),
            border: Vec::new(),
        };
        let (lo, hi) = (-self.pad, [self.width, self.height]);
        for [c, r] in cells {
            let inside =
                c - shifts >= lo && r - shifts >= lo && c + shifts < hi[0] && r + shifts < hi[1];
            let outside =
                c + shifts < lo || r + shifts < lo || c - shifts >= hi[0] || r - shifts >= hi[1];
            if inside {
                scan.offsets
                    .push((r + self.pad) * self.stride + c + self.pad);
            } else if !outside {
                scan.border.push([c, r]);
            }
        }
        scan
    }

    /// The sum of level `level` over the scan's cells shifted by `(dx, dy)`, at most the
    /// scan's `shifts` in each.
    #[inline]
    fn score(&self, level: usize, scan: &TurnedScan, dx: i64, dy: i64) -> u32 {
        let cells = &self.levels[level];
        let shift = dy * self.stride + dx;
        let inside: u32 = scan
            .offsets
            .iter()
            .map(|&o| u32::from(cells[(o + shift) as usize]))
            .sum();
        let border: u32 = scan
            .border
            .iter()
            .map(|[c, r]| self.value(level, c + dx, r + dy))
            .sum();
        inside + border
    }

    /// [`Self::score`] at `(dx, dy)`, `(dx + half, dy)`, `(dx, dy + half)` and
    /// `(dx + half, dy + half)` (a search node's four children), in one pass over the scan: each
    /// endpoint's four cells lie close together, so they are read while its cache lines are
    /// fresh. Every shift must be at most the scan's `shifts`.
    #[inline]
    fn score_four(&self, level: usize, scan: &TurnedScan, dx: i64, dy: i64, half: i64) -> [u32; 4] {
        let cells = &self.levels[level];
        let shift = dy * self.stride + dx;
        let (right, up) = (half, half * self.stride);
        let mut sums = [0u32; 4];
        for &o in &scan.offsets {
            let i = o + shift;
            sums[0] += u32::from(cells[i as usize]);
            sums[1] += u32::from(cells[(i + right) as usize]);
            sums[2] += u32::from(cells[(i + up) as usize]);
            sums[3] += u32::from(cells[(i + up + right) as usize]);
        }
        for [c, r] in &scan.border {
            let (c, r) = (c + dx, r + dy);
            sums[0] += self.value(level, c, r);
            sums[1] += self.value(level, c + half, r);
            sums[2] += self.value(level, c, r + half);
            sums[3] += self.value(level, c + half, r + half);
        }
        sums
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
        self.search_distinct(points_in_robot, centre, window_m, window_rad, min_score, 1)
            .into_iter()
            .next()
    }

    /// The `count` best poses of [`Self::search`]'s window that lie apart: a pose within
    /// [`DISTINCT_M`] and [`DISTINCT_RAD`] of a better one found is the same match and only
    /// the better is kept, and none scores under [`DISTINCT_MIN_FRACTION`] of the best. Best
    /// first. Exact for the best; the others are the best of what the search visited, as the
    /// bar rises with the `count`-th.
    pub fn search_distinct(
        &self,
        points_in_robot: &[Point2<f64>],
        centre: &Pose2,
        window_m: f64,
        window_rad: f64,
        min_score: f64,
        count: usize,
    ) -> Vec<Found> {
        if points_in_robot.is_empty() || count == 0 {
            return Vec::new();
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
        // Each yaw's endpoints as base cells, with the window's centre at offset 0: the points
        // in cell units, turned and moved to the raster's corner, then floored.
        let in_cells: Vec<Vector2<f64>> = points_in_robot
            .iter()
            .map(|p| p.coords / self.cell_m)
            .collect();
        let corner = Vector2::new(self.crop[0] as f64, self.crop[1] as f64);
        let to_centre = (centre.translation.vector - self.origin_m) / self.cell_m - corner;
        let scans: Vec<TurnedScan> = (-yaw_steps..=yaw_steps)
            .map(|k| {
                let (im, re) = (centre.rotation.angle() + k as f64 * yaw_step).sin_cos();
                let cells = in_cells.iter().map(|q| {
                    let x = re * q.x - im * q.y + to_centre.x;
                    let y = im * q.x + re * q.y + to_centre.y;
                    [floor_to_i64(x), floor_to_i64(y)]
                });
                self.turned_scan(cells, shifts)
            })
            .collect();
        let threshold = (min_score * n * 255.0).ceil() as u32;
        let score = |level: usize, yaw: usize, dx: i64, dy: i64| -> u32 {
            self.score(level, &scans[yaw], dx, dy)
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
        let near_cells = (DISTINCT_M / self.cell_m).ceil() as i64;
        let near_yaws = (DISTINCT_RAD / yaw_step).ceil() as i64;
        let near = |a: &Candidate, b: &Candidate| {
            (a.dx - b.dx).abs() <= near_cells
                && (a.dy - b.dy).abs() <= near_cells
                && (a.yaw as i64 - b.yaw as i64).abs() <= near_yaws
        };
        // The best leaves so far, mutually apart; the bar is the worst of them once full.
        let mut kept: Vec<Candidate> = Vec::with_capacity(count);
        let bar_of = |kept: &[Candidate]| {
            let best = kept.iter().map(|c| c.score).max().unwrap_or(0);
            let floor = ((f64::from(best) * DISTINCT_MIN_FRACTION).ceil() as u32).max(threshold);
            if kept.len() < count {
                floor
            } else {
                kept.iter()
                    .map(|c| c.score)
                    .min()
                    .map_or(floor, |s| (s + 1).max(floor))
            }
        };
        let mut stack: Vec<Candidate> = Vec::new();
        for root in roots {
            if root.score < bar_of(&kept) {
                break;
            }
            stack.push(root);
            while let Some(c) = stack.pop() {
                let bar = bar_of(&kept);
                if c.score < bar {
                    continue;
                }
                if c.level == 0 {
                    // The same match as a kept pose at least as good: nothing new. Better than
                    // every kept pose it is near: it takes their place (so that the kept stay
                    // apart); near none, it takes the worst's place once the list is full.
                    if kept.iter().any(|k| near(k, &c) && k.score >= c.score) {
                        continue;
                    }
                    let before = kept.len();
                    kept.retain(|k| !near(k, &c));
                    if kept.len() == before && kept.len() == count {
                        if let Some(worst) = (0..kept.len()).min_by_key(|&i| kept[i].score) {
                            kept[worst] = c;
                        }
                    } else {
                        kept.push(c);
                    }
                    continue;
                }
                let level = c.level - 1;
                let half = 1i64 << level;
                let mut children: Vec<Candidate> = Vec::with_capacity(4);
                // All four children inside the window: scored in one pass.
                let four = (c.dx + half <= shifts && c.dy + half <= shifts)
                    .then(|| self.score_four(level, &scans[c.yaw], c.dx, c.dy, half));
                for (k, (ox, oy)) in [(0, 0), (half, 0), (0, half), (half, half)]
                    .into_iter()
                    .enumerate()
                {
                    let (dx, dy) = (c.dx + ox, c.dy + oy);
                    if dx > shifts || dy > shifts {
                        continue;
                    }
                    let s = match four {
                        Some(four) => four[k],
                        None => score(level, c.yaw, dx, dy),
                    };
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
        kept.sort_by_key(|c| std::cmp::Reverse(c.score));
        kept.iter()
            .map(|b| Found {
                world_from_robot: Pose2::new(
                    centre.translation.vector
                        + Vector2::new(b.dx as f64, b.dy as f64) * self.cell_m,
                    centre.rotation.angle() + (b.yaw as i64 - yaw_steps) as f64 * yaw_step,
                ),
                score: f64::from(b.score) / (255.0 * n),
            })
            .collect()
    }
}

/// `(p * 255).round()` as a byte for `p` in 0..=1, without libm's `roundf`.
#[inline]
fn quantised(p: f32) -> u8 {
    let x = (p * 255.0).clamp(0.0, 255.0);
    let whole = x as u8;
    whole + u8::from(x - f32::from(whole) >= 0.5)
}

/// `v[i] = max(v[i], v[i + shift])` for every `i` that has a `v[i + shift]`, each reading the
/// old value (blocks of `shift` cells, each from the unchanged block after it).
fn max_with_shifted(v: &mut [u8], shift: usize) {
    if shift == 0 {
        return;
    }
    let mut start = 0;
    while start + shift < v.len() {
        let (block, rest) = v[start..].split_at_mut(shift);
        for (a, b) in block.iter_mut().zip(rest.iter()) {
            *a = (*a).max(*b);
        }
        start += shift;
    }
}

/// One yaw's endpoints as base cells (see [`PrecomputedGrids::turned_scan`]).
struct TurnedScan {
    /// The raster index of each cell that stays on the raster at every shift.
    offsets: Vec<i64>,
    /// The cells that are on it at some shifts only.
    border: Vec<[i64; 2]>,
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

    /// A node's four children scored in one pass are the four scores, on every level, for
    /// endpoints well inside the raster and for ones at its edge (the border cells).
    #[test]
    fn four_children_scored_at_once_are_four_scores() {
        let (grid, world_points) = mapped_corner();
        let grids = PrecomputedGrids::new(&grid, 3);
        let shifts = 12;
        let corner = Vector2::new(grids.crop[0] as f64, grids.crop[1] as f64);
        let cells = world_points.iter().map(|p| {
            let g = (p.coords - grids.origin_m) / grids.cell_m - corner;
            [floor_to_i64(g.x), floor_to_i64(g.y)]
        });
        let scan = grids.turned_scan(cells, shifts);
        assert!(!scan.offsets.is_empty() && !scan.border.is_empty());
        for level in 0..=grids.depth() {
            let half = 1i64 << level;
            for (dx, dy) in [
                (-shifts, -shifts),
                (-3, 5),
                (0, 0),
                (shifts - half, shifts - half),
            ] {
                let one_by_one = [(0, 0), (half, 0), (0, half), (half, half)]
                    .map(|(ox, oy)| grids.score(level, &scan, dx + ox, dy + oy));
                assert_eq!(
                    grids.score_four(level, &scan, dx, dy, half),
                    one_by_one,
                    "level {level}, ({dx}, {dy})"
                );
            }
        }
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

    /// Two equal brackets 2.5 m apart along x (doorframes of a corridor): a scan of one
    /// matches both. The distinct search gives both, best first, the best equal to
    /// [`PrecomputedGrids::search`]'s.
    #[test]
    fn the_distinct_search_gives_each_alias_of_a_repeated_structure_once() {
        let bracket = |x0: f64| {
            let mut points: Vec<Point2<f64>> = (0..20)
                .map(|i| Point2::new(x0 + 0.025 + i as f64 * 0.05, 1.525))
                .collect();
            points.extend((1..20).map(|i| Point2::new(x0 + 0.025, 1.525 + i as f64 * 0.05)));
            points
        };
        let mut grid = LogOddsGrid::new(0.05);
        let both: Vec<Point2<f64>> = bracket(0.0).into_iter().chain(bracket(2.5)).collect();
        for stamp in 1..=3 {
            super::super::ray_update::integrate_scan(
                &mut grid,
                Point2::new(1.25, -1.0),
                &both,
                2.2,
                -0.4,
                stamp,
            );
        }
        let grids = PrecomputedGrids::new(&grid, 4);
        let scan = bracket(0.0);
        let guess = Pose2::new(Vector2::new(1.25, 0.0), 0.0);
        let found = grids.search_distinct(&scan, &guess, 1.5, 0.2, 0.3, 3);
        assert_eq!(found.len(), 2, "{found:?}");
        // The two score alike, so either may come first.
        let mut by_x = found.clone();
        by_x.sort_by(|a, b| {
            a.world_from_robot
                .translation
                .x
                .total_cmp(&b.world_from_robot.translation.x)
        });
        for (f, x) in by_x.iter().zip([0.0, 2.5]) {
            let d = f.world_from_robot;
            assert!((d.translation.x - x).abs() < 0.06, "{found:?}");
            assert!(
                d.translation.y.abs() < 0.06 && d.rotation.angle().abs() < 0.03,
                "{found:?}"
            );
        }
        assert!(found[0].score >= found[1].score);
        assert!(found[1].score > 0.9 * found[0].score, "{found:?}");
        let best = grids.search(&scan, &guess, 1.5, 0.2, 0.3).expect("a match");
        assert_eq!(best, found[0]);
        assert_eq!(
            grids.search_distinct(&scan, &guess, 1.5, 0.2, 0.3, 1),
            vec![best]
        );
    }

    #[test]
    fn quantised_rounds_like_round() {
        for i in 0..=100_000 {
            let p = i as f32 / 100_000.0;
            assert_eq!(quantised(p), (p * 255.0).round() as u8, "{p}");
        }
    }

    #[test]
    fn shifted_max_reads_the_old_values() {
        for shift in [1, 2, 3, 7] {
            let old: Vec<u8> = (0..23u8).map(|i| i.wrapping_mul(37) % 11).collect();
            let mut v = old.clone();
            max_with_shifted(&mut v, shift);
            for i in 0..old.len() {
                let expected = old.get(i + shift).map_or(old[i], |&b| old[i].max(b));
                assert_eq!(v[i], expected, "shift {shift}, cell {i}");
            }
        }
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
