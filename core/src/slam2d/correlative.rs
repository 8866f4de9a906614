//! Correlative search for the matcher's start (Olson 2009, "Real-time correlative scan
//! matching"): every pose of a window around a guess is scored on a coarse map level, and the
//! best few become Gauss-Newton starts.
//!
//! Owns only the exhaustive search. Gauss-Newton (seed 1, Eq. 2-5) converges only within a cell
//! or two of the answer; logs sub-sampled to one scan per metre or per 20 degrees (the Radish
//! CARMEN logs) move farther than that between scans, and without odometry nothing else gives a
//! start. Translations step by whole cells, so that for each yaw the endpoints' cells are
//! computed once and shifted by integers.

use nalgebra::{Point2, Vector2};

use super::grid::LogOddsGrid;
use crate::types::Pose2;

/// At most this many endpoints are scored per pose (every k-th beam): the window holds
/// thousands of poses and coarse cells do not need every beam.
const MAX_POINTS: usize = 60;

/// The `keep` best-scoring distinct poses within `window_m` (x and y) and `window_rad` (yaw)
/// of `centre`, best first. The yaw step keeps the farthest endpoint's arc under one cell, but
/// is at least 0.02 rad (Gauss-Newton refines the rest).
pub fn search(
    grid: &LogOddsGrid,
    points_in_robot: &[Point2<f64>],
    centre: &Pose2,
    window_m: f64,
    window_rad: f64,
    keep: usize,
) -> Vec<Pose2> {
    if points_in_robot.is_empty() || keep == 0 {
        return Vec::new();
    }
    let stride = points_in_robot.len().div_ceil(MAX_POINTS);
    let points: Vec<Point2<f64>> = points_in_robot.iter().step_by(stride).copied().collect();
    let reach_m = points.iter().map(|p| p.coords.norm()).fold(1.0, f64::max);
    let cell = grid.cell_m();
    let yaw_step = (cell / reach_m).clamp(0.02, 0.1);
    let yaw_steps = (window_rad / yaw_step).ceil() as i64;
    let shifts = (window_m / cell).ceil() as i64;
    let mut scored: Vec<(f32, Pose2)> = Vec::new();
    let mut cells: Vec<[i64; 2]> = Vec::with_capacity(points.len());
    for k in -yaw_steps..=yaw_steps {
        let yaw = centre.rotation.angle() + k as f64 * yaw_step;
        let turned = Pose2::new(centre.translation.vector, yaw);
        cells.clear();
        cells.extend(points.iter().map(|p| grid.cell_of(turned * p)));
        for dy in -shifts..=shifts {
            for dx in -shifts..=shifts {
                let score: f32 = cells.iter().map(|[c, r]| grid.prob(c + dx, r + dy)).sum();
                let t = centre.translation.vector + Vector2::new(dx as f64, dy as f64) * cell;
                scored.push((score, Pose2::new(t, yaw)));
            }
        }
    }
    scored.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut best: Vec<Pose2> = Vec::with_capacity(keep);
    for (_, pose) in scored {
        let distinct = best.iter().all(|b: &Pose2| {
            let d = b.inverse() * pose;
            d.translation.vector.norm() > 1.5 * cell || d.rotation.angle().abs() > 4.0 * yaw_step
        });
        if distinct {
            best.push(pose);
            if best.len() == keep {
                break;
            }
        }
    }
    best
}
