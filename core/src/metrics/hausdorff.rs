//! Map accuracy (seed 1): the Hausdorff distance between two maps' occupied cells.
//!
//! Owns turning an occupancy grid into the centres of its occupied cells and the directed and
//! symmetric Hausdorff distances between two point sets, by nearest-neighbour queries in a k-d
//! tree (kiddo). The maximum is fragile (one stray cell sets it), so the 95th percentile and the
//! means of the nearest-neighbour distances are reported beside it. Does not align the maps:
//! callers express both in one frame first (e.g. with the trajectory alignment of
//! [`super::trajectory`]).

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::{Point2, Point3};

use crate::types::{GridCell, OccupancyGrid, Pose2};

/// Distances between two point sets A and B, in metres.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Hausdorff {
    /// max(a_to_b_max_m, b_to_a_max_m): the Hausdorff distance.
    pub hausdorff_m: f64,
    /// The farthest point of A from B (directed Hausdorff distance A -> B).
    pub a_to_b_max_m: f64,
    pub b_to_a_max_m: f64,
    pub a_to_b_mean_m: f64,
    pub b_to_a_mean_m: f64,
    /// The 95th percentile of both directions' nearest-neighbour distances pooled.
    pub p95_m: f64,
}

/// Cells at or above this value count as occupied (ROS maps use 100; 65 is map_server's
/// default `occupied_thresh`).
pub const OCCUPIED_AT_LEAST: i8 = 65;

/// The centres of a grid's occupied cells, in the grid's frame (`frame_id`).
pub fn occupied_points(grid: &OccupancyGrid) -> Vec<Point2<f64>> {
    let mut points = Vec::new();
    for row in 0..grid.height {
        for col in 0..grid.width {
            let cell = GridCell { col, row };
            if grid.get(cell).is_some_and(|v| v >= OCCUPIED_AT_LEAST) {
                let c: Point3<f64> = grid.cell_center_in_map(cell);
                points.push(Point2::new(c.x, c.y));
            }
        }
    }
    points
}

/// The points moved by `to_from_points` (e.g. a SLAM map's points into the reference frame).
pub fn transformed(points: &[Point2<f64>], to_from_points: &Pose2) -> Vec<Point2<f64>> {
    points.iter().map(|p| to_from_points * p).collect()
}

/// The Hausdorff distances between A and B; `None` when either set is empty.
pub fn hausdorff(a: &[Point2<f64>], b: &[Point2<f64>]) -> Option<Hausdorff> {
    if a.is_empty() || b.is_empty() {
        return None;
    }
    let a_to_b = nearest_distances(a, b);
    let b_to_a = nearest_distances(b, a);
    let max = |d: &[f64]| d.iter().copied().fold(0.0, f64::max);
    let mean = |d: &[f64]| d.iter().sum::<f64>() / d.len() as f64;
    let mut pooled: Vec<f64> = a_to_b.iter().chain(&b_to_a).copied().collect();
    pooled.sort_by(f64::total_cmp);
    let p95 = pooled[((pooled.len() - 1) as f64 * 0.95).round() as usize];
    let (ab, ba) = (max(&a_to_b), max(&b_to_a));
    Some(Hausdorff {
        hausdorff_m: ab.max(ba),
        a_to_b_max_m: ab,
        b_to_a_max_m: ba,
        a_to_b_mean_m: mean(&a_to_b),
        b_to_a_mean_m: mean(&b_to_a),
        p95_m: p95,
    })
}

/// For each point of `from`, the distance to its nearest point of `to` (infinite when `to` is
/// empty).
pub fn nearest_distances(from: &[Point2<f64>], to: &[Point2<f64>]) -> Vec<f64> {
    if to.is_empty() {
        return vec![f64::INFINITY; from.len()];
    }
    let coords: Vec<[f64; 2]> = to.iter().map(|p| [p.x, p.y]).collect();
    let tree: ImmutableKdTree<f64, 2> = ImmutableKdTree::new_from_slice(&coords);
    from.iter()
        .map(|p| {
            tree.nearest_one::<SquaredEuclidean>(&[p.x, p.y])
                .distance
                .sqrt()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn brute_force_directed(a: &[Point2<f64>], b: &[Point2<f64>]) -> f64 {
        a.iter()
            .map(|p| {
                b.iter()
                    .map(|q| (p - q).norm())
                    .fold(f64::INFINITY, f64::min)
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn kd_tree_distances_equal_brute_force() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        // Grid-aligned points share coordinates, as occupied cells do.
        let mut cloud = |n: usize| -> Vec<Point2<f64>> {
            (0..n)
                .map(|_| {
                    Point2::new(
                        f64::from(rng.random_range(0..80i32)) * 0.05,
                        f64::from(rng.random_range(0..60i32)) * 0.05,
                    )
                })
                .collect()
        };
        let (a, b) = (cloud(700), cloud(500));
        let h = hausdorff(&a, &b).unwrap();
        assert!((h.a_to_b_max_m - brute_force_directed(&a, &b)).abs() < 1e-12);
        assert!((h.b_to_a_max_m - brute_force_directed(&b, &a)).abs() < 1e-12);
        assert!(h.p95_m <= h.hausdorff_m);
    }

    #[test]
    fn a_shifted_wall_is_as_far_as_the_shift() {
        let wall: Vec<Point2<f64>> = (0..100i32)
            .map(|i| Point2::new(f64::from(i) * 0.05, 0.0))
            .collect();
        let shifted = transformed(&wall, &Pose2::translation(0.0, 0.15));
        let h = hausdorff(&wall, &shifted).unwrap();
        assert!((h.hausdorff_m - 0.15).abs() < 1e-12);
        assert!((h.a_to_b_mean_m - 0.15).abs() < 1e-12);
        assert_eq!(hausdorff(&wall, &[]), None);
    }

    #[test]
    fn occupied_cells_become_their_centres() {
        let mut grid = OccupancyGrid::unknown(
            "map",
            0.5,
            4,
            2,
            crate::types::Pose3::translation(1.0, 2.0, 0.0),
        );
        grid.data[5] = OccupancyGrid::OCCUPIED; // col 1, row 1
        grid.data[2] = OccupancyGrid::FREE;
        assert_eq!(occupied_points(&grid), vec![Point2::new(1.75, 2.75)]);
    }
}
