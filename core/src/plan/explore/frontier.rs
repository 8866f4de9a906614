//! Frontier points turned into goals: the grid detector, clustering, information gain.
//!
//! Owns [`grid_frontiers`] (free cells beside unexplored ones, rrt_exploration's image-based
//! detector; it makes "no frontier left" a certainty where the random trees only make it
//! likely), [`cluster`] (grid clustering: the points in each `tile_m` square become one
//! cluster, represented by its point nearest the cluster mean) and [`information_gain_m2`]
//! (unexplored area within `radius_m` that is not behind an occupied cell: a flood fill through
//! non-occupied cells, so the unseen inside of a wall or the outside of the building does not
//! count, where rrt_exploration's square window would count it), [`outline_gaps`] (unknown
//! cells in an obstacle's outline beside known free space) and the way each faces
//! ([`outline_gap_facing`]), and [`open_frontiers`], the three together for a finished map.
//! *Unexplored* is unknown, or seen by too few beams to be
//! known free and hit by none ([`FREE_PERCENT`] to 50 %): a room seen only from its doorway,
//! far off, is a few passes per cell, and the robot must go in to know it free. Does not own
//! the trees ([`super::rrt`]) or the ranking ([`super::Explorer`]).

use std::collections::BTreeMap;

use nalgebra::{Point2, Vector2};

use crate::plan::brushfire::{FREE_PERCENT, GridFrame, OCCUPIED_PERCENT, is_free};
use crate::types::OccupancyGrid;

/// Free cells with an unexplored 4-neighbour, every `stride`-th row and column.
pub fn grid_frontiers(grid: &OccupancyGrid, stride: usize) -> Vec<Point2<f64>> {
    let frame = GridFrame::of(grid);
    let stride = stride.max(1);
    let (cols, rows) = (frame.cols, frame.rows);
    let mut out = Vec::new();
    for r in (1..rows.saturating_sub(1)).step_by(stride) {
        for c in (1..cols.saturating_sub(1)).step_by(stride) {
            let i = r * cols + c;
            if !is_free(grid.data[i]) {
                continue;
            }
            if four_neighbours(i, cols).any(|j| unexplored(grid.data[j])) {
                out.push(frame.center_in_map(i));
            }
        }
    }
    out
}

/// Unknown cells in an obstacle's outline that face known free space: 4-neighbour of a free
/// cell, 8-neighbour of an occupied one. The unseen face of a column or a box whose
/// surroundings the laser saw from the side: too small a pocket for a frontier's gain, but a
/// wall the map lacks.
pub fn outline_gaps(grid: &OccupancyGrid) -> Vec<Point2<f64>> {
    let frame = GridFrame::of(grid);
    let (cols, rows) = (frame.cols, frame.rows);
    let mut out = Vec::new();
    for r in 1..rows.saturating_sub(1) {
        for c in 1..cols.saturating_sub(1) {
            let i = r * cols + c;
            if grid.data[i] >= 0 {
                continue;
            }
            let beside_free = four_neighbours(i, cols).any(|j| is_free(grid.data[j]));
            if beside_free
                && frame
                    .neighbours(i)
                    .any(|(j, _)| grid.data[j] >= OCCUPIED_PERCENT)
            {
                out.push(frame.center_in_map(i));
            }
        }
    }
    out
}

/// Which way the outline gap at `p` faces: the unit sum of the steps to its 4-neighbours that
/// were seen and are not occupied (free, or passed and hit alike, as the cells round a
/// blurred corner are), towards the room it is seen from; `None` where there is no such
/// neighbour or they cancel out (or `p` lies on the grid's edge or off it). An obstacle's
/// face is seen only from in front of it: the beams of a robot standing along the face's line
/// run past it.
pub fn outline_gap_facing(grid: &OccupancyGrid, p: Point2<f64>) -> Option<Vector2<f64>> {
    let frame = GridFrame::of(grid);
    let i = frame.cell_of(p)?;
    let (c, r) = frame.col_row(i);
    if c == 0 || r == 0 || c + 1 >= frame.cols || r + 1 >= frame.rows {
        return None;
    }
    let steps = [(-1.0, 0.0), (1.0, 0.0), (0.0, -1.0), (0.0, 1.0)];
    let sum = four_neighbours(i, frame.cols)
        .zip(steps)
        .filter(|&(j, _)| (0..OCCUPIED_PERCENT).contains(&grid.data[j]))
        .fold(Vector2::zeros(), |s, (_, (x, y))| s + Vector2::new(x, y));
    (sum.norm() > 0.5).then(|| sum.normalize())
}

/// The 4-neighbours of cell `i` of a grid `cols` wide; `i` must not lie on the grid's edge.
fn four_neighbours(i: usize, cols: usize) -> impl Iterator<Item = usize> {
    [i - 1, i + 1, i - cols, i + cols].into_iter()
}

/// Unknown, or seen by too few beams to be free, and more missed than hit (see the module doc).
fn unexplored(value: i8) -> bool {
    value < 0 || (FREE_PERCENT..50).contains(&value)
}

/// The frontiers of a finished map worth showing: the grid detector's points clustered in
/// `tile_m` squares, each cluster's representative kept when the cluster holds at least
/// `min_cells` frontier cells (a gap, not a speck of noise in a wall) and at least
/// `min_gain_m2` of unknown area lies within `radius_m` of it (the explorer's own filter).
pub fn open_frontiers(
    grid: &OccupancyGrid,
    tile_m: f64,
    min_cells: usize,
    radius_m: f64,
    min_gain_m2: f64,
) -> Vec<Point2<f64>> {
    cluster(&grid_frontiers(grid, 1), tile_m)
        .into_iter()
        .filter(|c| c.members >= min_cells)
        .map(|c| c.representative)
        .filter(|&p| information_gain_m2(grid, p, radius_m) >= min_gain_m2)
        .collect()
}

/// A cluster of frontier points.
#[derive(Debug, Clone, PartialEq)]
pub struct Cluster {
    /// The member nearest the members' mean.
    pub representative: Point2<f64>,
    pub members: usize,
}

/// Grid clustering (see the module doc); clusters in tile order.
pub fn cluster(points: &[Point2<f64>], tile_m: f64) -> Vec<Cluster> {
    let mut tiles: BTreeMap<(i64, i64), Vec<Point2<f64>>> = BTreeMap::new();
    for &p in points {
        let key = ((p.x / tile_m).floor() as i64, (p.y / tile_m).floor() as i64);
        tiles.entry(key).or_default().push(p);
    }
    tiles
        .into_values()
        .map(|members| {
            let mean = members
                .iter()
                .fold(nalgebra::Vector2::zeros(), |s, p| s + p.coords)
                / members.len() as f64;
            let representative = *members
                .iter()
                .min_by(|a, b| {
                    (a.coords - mean)
                        .norm()
                        .total_cmp(&(b.coords - mean).norm())
                })
                .unwrap_or(&members[0]);
            Cluster {
                representative,
                members: members.len(),
            }
        })
        .collect()
}

/// Unexplored area (m^2) within `radius_m` of `p` reachable from it through non-occupied cells
/// (4-connected); 0 when `p` lies on an occupied cell or outside the grid.
pub fn information_gain_m2(grid: &OccupancyGrid, p: Point2<f64>, radius_m: f64) -> f64 {
    let frame = GridFrame::of(grid);
    let Some(start) = frame.cell_of(p) else {
        return 0.0;
    };
    if grid.data[start] >= OCCUPIED_PERCENT {
        return 0.0;
    }
    let k = (radius_m / frame.cell_m).ceil() as i64;
    let side = (2 * k + 1) as usize;
    let (sc, sr) = frame.col_row(start);
    let mut seen = vec![false; side * side];
    let local = |c: usize, r: usize| -> Option<usize> {
        let (dc, dr) = (c as i64 - sc as i64, r as i64 - sr as i64);
        (dc * dc + dr * dr <= k * k).then(|| ((dr + k) as usize) * side + (dc + k) as usize)
    };
    let mut stack = vec![start];
    if let Some(l) = local(sc, sr) {
        seen[l] = true;
    }
    let mut unknown = 0usize;
    while let Some(i) = stack.pop() {
        if unexplored(grid.data[i]) {
            unknown += 1;
        }
        let (c, r) = frame.col_row(i);
        let next = [
            (c + 1 < frame.cols).then(|| (c + 1, r)),
            c.checked_sub(1).map(|c| (c, r)),
            (r + 1 < frame.rows).then(|| (c, r + 1)),
            r.checked_sub(1).map(|r| (c, r)),
        ];
        for (nc, nr) in next.into_iter().flatten() {
            let Some(l) = local(nc, nr) else { continue };
            let j = frame.index(nc, nr);
            if seen[l] || grid.data[j] >= OCCUPIED_PERCENT {
                continue;
            }
            seen[l] = true;
            stack.push(j);
        }
    }
    unknown as f64 * frame.cell_m * frame.cell_m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::Pose3;

    /// A column (a 5 x 5 block of cells, its inside unknown) in free space, seen all round but
    /// for `open` cells of its east face, which stay unknown.
    fn column(open: &[(usize, usize)]) -> OccupancyGrid {
        let mut grid = OccupancyGrid::unknown("map", 0.05, 20, 20, Pose3::identity());
        for r in 0..20 {
            for c in 0..20 {
                let inside = (8..13).contains(&c) && (8..13).contains(&r);
                let rim = inside && (c == 8 || c == 12 || r == 8 || r == 12);
                grid.data[r * 20 + c] = match (inside, rim) {
                    (false, _) => 0,
                    (true, true) if !open.contains(&(c, r)) => 100,
                    _ => OccupancyGrid::UNKNOWN,
                };
            }
        }
        grid
    }

    #[test]
    fn an_unseen_face_of_a_column_is_a_gap_in_its_outline() {
        assert!(outline_gaps(&column(&[])).is_empty());
        let gaps = outline_gaps(&column(&[(12, 10), (12, 11)]));
        let centre =
            |c: usize, r: usize| Point2::new(c as f64 * 0.05 + 0.025, r as f64 * 0.05 + 0.025);
        assert_eq!(gaps.len(), 2, "{gaps:?}");
        for (c, r) in [(12, 10), (12, 11)] {
            assert!(
                gaps.iter().any(|g| (g - centre(c, r)).norm() < 1e-6),
                "{c},{r}"
            );
        }
        // Too small a pocket for a frontier of the explorer's least gain.
        assert!(information_gain_m2(&column(&[(12, 10), (12, 11)]), centre(14, 10), 1.0) < 0.05);
    }

    #[test]
    fn an_outline_gap_faces_the_free_space_it_is_seen_from() {
        let centre =
            |c: usize, r: usize| Point2::new(c as f64 * 0.05 + 0.025, r as f64 * 0.05 + 0.025);
        let east = column(&[(12, 10), (12, 11)]);
        let facing = outline_gap_facing(&east, centre(12, 10)).expect("a free neighbour");
        assert!((facing - Vector2::new(1.0, 0.0)).norm() < 1e-9, "{facing}");
        // The south-west corner cell opened: free to the west and to the south.
        let corner = column(&[(8, 8)]);
        let facing = outline_gap_facing(&corner, centre(8, 8)).expect("free neighbours");
        let diagonal = Vector2::new(-1.0, -1.0).normalize();
        assert!((facing - diagonal).norm() < 1e-9, "{facing}");
        // Inside the column every neighbour is unknown or occupied; off the grid there is no
        // cell.
        assert_eq!(outline_gap_facing(&east, centre(10, 10)), None);
        assert_eq!(outline_gap_facing(&east, Point2::new(-1.0, 0.3)), None);
    }

    fn half_known() -> OccupancyGrid {
        // 4 m x 2 m at 0.1 m: x < 2 m free, x >= 2 m unknown, except a wall at x = 1.0 m with
        // unknown space sealed behind it at y >= 1 m.
        let mut grid = OccupancyGrid::unknown("map", 0.1, 40, 20, Pose3::identity());
        for r in 0..20 {
            for c in 0..40 {
                grid.data[r * 40 + c] = if c < 20 { 0 } else { -1 };
            }
        }
        for r in 10..20 {
            grid.data[r * 40 + 10] = 100;
            for c in 0..10 {
                grid.data[r * 40 + c] = -1;
            }
        }
        for c in 0..10 {
            grid.data[10 * 40 + c] = 100;
        }
        grid
    }

    #[test]
    fn open_frontiers_are_one_per_tile_and_skip_specks() {
        let mut grid = half_known();
        // A speck: one unknown cell in the free half, far from the border.
        grid.data[3 * 40 + 3] = -1;
        let all = grid_frontiers(&grid, 1);
        let open = open_frontiers(&grid, 0.5, 1, 1.0, 0.1);
        assert!(
            open.len() < all.len() / 3,
            "{} of {}",
            open.len(),
            all.len()
        );
        assert!(open.iter().all(|p| (p.x - 1.95).abs() < 1e-6), "{open:?}");
        let mut tiles: Vec<(i64, i64)> = open
            .iter()
            .map(|p| ((p.x / 0.5).floor() as i64, (p.y / 0.5).floor() as i64))
            .collect();
        tiles.dedup();
        assert_eq!(tiles.len(), open.len());
    }

    #[test]
    fn the_grid_detector_finds_the_free_unknown_border() {
        let grid = half_known();
        let f = grid_frontiers(&grid, 1);
        assert!(f.iter().all(|p| (p.x - 1.95).abs() < 1e-6), "{f:?}");
        assert_eq!(f.len(), 18, "rows 1..19 at x = 1.95 m");
        let clusters = cluster(&f, 1.0);
        assert_eq!(clusters.len(), 2);
        assert_eq!(clusters.iter().map(|c| c.members).sum::<usize>(), 18);
    }

    #[test]
    fn cells_seen_too_little_to_be_free_are_frontiers_and_gain() {
        // The unknown half seen by a few beams (30 %: missed, not yet free), except one column
        // a beam hit once (55 %).
        let mut grid = half_known();
        for r in 0..10 {
            for c in 20..40 {
                grid.data[r * 40 + c] = if c == 30 { 55 } else { 30 };
            }
        }
        let f = grid_frontiers(&grid, 1);
        assert!(f.iter().all(|p| (p.x - 1.95).abs() < 1e-6), "{f:?}");
        assert_eq!(
            f.len(),
            18,
            "rows 1..19 at x = 1.95 m, beside 30 % or unknown"
        );
        let gain = information_gain_m2(&grid, Point2::new(1.95, 0.55), 1.0);
        assert!(gain > 1.0 && gain < 1.7, "{gain}");
        // Known free at 10 %: neither.
        for v in grid.data.iter_mut().filter(|v| **v == 30) {
            *v = 10;
        }
        let f = grid_frontiers(&grid, 1);
        assert!(
            f.iter().all(|p| (p.x - 1.95).abs() > 1e-6 || p.y > 1.0),
            "{f:?}"
        );
        assert!(information_gain_m2(&grid, Point2::new(1.95, 0.55), 0.5) < 1e-9);
    }

    #[test]
    fn gain_counts_what_can_be_seen_not_what_is_behind_a_wall() {
        let grid = half_known();
        let at_border = information_gain_m2(&grid, Point2::new(1.95, 0.55), 1.0);
        assert!(at_border > 1.0 && at_border < 1.7, "{at_border}");
        // In front of the sealed pocket: the unknown behind the wall does not count.
        let sealed = information_gain_m2(&grid, Point2::new(0.45, 0.85), 0.5);
        assert_eq!(sealed, 0.0);
        assert_eq!(information_gain_m2(&grid, Point2::new(1.05, 1.5), 1.0), 0.0);
    }
}
