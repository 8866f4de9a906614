//! Matching one scan against a multi-resolution map, Hector's way, shared by both pipelines.
//!
//! Owns the choice of start poses (odometry, constant velocity, the last pose, the exact search
//! of the window) and Gauss-Newton from each start on every level, coarsest first, with the
//! weak motion prior; the lowest Eq. 2 cost on the finest level wins.

use nalgebra::Point2;

use super::branch_and_bound::PrecomputedGrids;
use super::gauss_newton::{PosePrior, cost, match_scan};
use super::multires::MultiResolutionMap;
use super::params::SlamParams;
use crate::types::Pose2;

/// The odometry's increment `previous_from_current` between two scans, when both have a pose.
pub fn odometry_step(current: Option<Pose2>, previous: Option<Pose2>) -> Option<Pose2> {
    Some(previous?.inverse() * current?)
}

/// Start poses for matching against `map`: the odometry prediction alone when odometry is given
/// (`odometry_step`, `previous_from_current`), else the constant-velocity prediction
/// (`last_step`), the last pose, and the best pose of the exact search of the whole window
/// around the last pose on a coarse level ([`search_start`]).
pub fn starts(
    map: &MultiResolutionMap,
    params: &SlamParams,
    previous: &Pose2,
    points: &[Point2<f64>],
    last_step: &Pose2,
    odometry_step: Option<Pose2>,
) -> Vec<Pose2> {
    if let Some(step) = odometry_step {
        return vec![previous * step];
    }
    let mut starts = vec![previous * last_step, *previous];
    starts.extend(search_start(map, params, previous, points));
    starts
}

/// The level the start is searched on: 0.2 m cells (level 2) when the map has them. Coarser
/// than the finest so that a pose within a cell or two converges by Gauss-Newton; finer than
/// the coarsest, whose 0.4 m cells alias doorways and repeated rooms.
const SEARCH_LEVEL: usize = 2;
/// Blocks of up to 16 cells for the branch and bound on that level.
const SEARCH_DEPTH: usize = 4;
/// At most this many endpoints are scored (every k-th beam): coarse cells need no more.
const SEARCH_POINTS: usize = 120;
/// Poses whose mean probability at the endpoints is under this are not worth a start.
const SEARCH_MIN_SCORE: f64 = 0.05;

/// Without odometry nothing predicts a sub-sampled log's next pose (one scan per metre or per
/// 30 degrees, turns of up to 80 degrees in place): the best pose of every pose within
/// `search_window_m` and `search_window_rad` of the last one, found exactly by branch and bound
/// ([`super::branch_and_bound`]). Unknown cells score 0 there, so that the scan is not pushed
/// into unmapped space.
pub fn search_start(
    map: &MultiResolutionMap,
    params: &SlamParams,
    previous: &Pose2,
    points: &[Point2<f64>],
) -> Option<Pose2> {
    let levels = map.levels();
    let level = levels.get(SEARCH_LEVEL).or(levels.last())?;
    let grids = PrecomputedGrids::new(level, SEARCH_DEPTH);
    let stride = points.len().div_ceil(SEARCH_POINTS).max(1);
    let sampled: Vec<Point2<f64>> = points.iter().step_by(stride).copied().collect();
    grids
        .search(
            &sampled,
            previous,
            params.search_window_m,
            params.search_window_rad,
            SEARCH_MIN_SCORE,
        )
        .map(|found| found.world_from_robot)
}

/// Matches from every start, coarse to fine, and keeps the best-scoring result.
/// The first start is the prediction and the centre of the motion prior.
pub fn best_match(
    map: &MultiResolutionMap,
    params: &SlamParams,
    points: &[Point2<f64>],
    starts: &[Pose2],
) -> Pose2 {
    let levels = map.levels();
    let finest = map.finest();
    let prediction = starts.first().copied().unwrap_or_default();
    let prior = PosePrior {
        world_from_robot: prediction,
        weight: params.prior_weight_per_point * points.len() as f64,
    };
    let mut best = (f64::INFINITY, prediction);
    for start in starts {
        let pose = refine(levels, params, points, *start, Some(&prior));
        let c = cost(finest, points, &pose, Some(&prior));
        if c < best.0 {
            best = (c, pose);
        }
    }
    best.1
}

/// Gauss-Newton from `start` on each level, coarsest first.
pub fn refine(
    levels: &[super::LogOddsGrid],
    params: &SlamParams,
    points: &[Point2<f64>],
    start: Pose2,
    prior: Option<&PosePrior>,
) -> Pose2 {
    let mut pose = start;
    for (i, level) in levels.iter().enumerate().rev() {
        let iterations = if i == 0 {
            params.iterations_fine
        } else {
            params.iterations_coarse
        };
        pose = match_scan(level, points, pose, iterations, prior);
    }
    pose
}
