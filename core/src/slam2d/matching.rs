//! Matching one scan against a multi-resolution map, Hector's way, shared by both pipelines.
//!
//! Owns the choice of start poses (odometry, constant velocity, the last pose, a step of a
//! sub-sampled log's size, the best distinct poses of the exact search of the window) and
//! Gauss-Newton from each start on every level, coarsest first, with the weak motion prior; the
//! lowest Eq. 2 cost on the 0.1 m level wins, with a sub-sampled log's steps that fall short of
//! its thresholds ([`super::step_sizes`]) weighed against.

use nalgebra::{Point2, Vector2};

use super::branch_and_bound::PrecomputedGrids;
use super::gauss_newton::{PosePrior, cost, match_scan};
use super::multires::MultiResolutionMap;
use super::params::SlamParams;
use super::step_sizes::{StepSizes, StepThresholds};
use crate::types::Pose2;

/// The odometry's increment `previous_from_current` between two scans, when both have a pose.
pub fn odometry_step(current: Option<Pose2>, previous: Option<Pose2>) -> Option<Pose2> {
    Some(previous?.inverse() * current?)
}

/// Matches a scan taken after `previous`: every start's result ([`starts`]), least cost first
/// ([`ranked_matches`]; the first is [`best_match`]'s choice), with a sub-sampled log's
/// thresholds from `sizes` when they apply. Empty only when no start gave a finite cost; the
/// caller then keeps the prediction.
pub fn match_next(
    map: &MultiResolutionMap,
    params: &SlamParams,
    previous: &Pose2,
    points: &[Point2<f64>],
    last_step: &Pose2,
    odometry_step: Option<Pose2>,
    sizes: &StepSizes,
) -> Vec<Candidate> {
    let thresholds = sub_sampled_thresholds(sizes, params, odometry_step);
    let starts = starts(
        map,
        params,
        previous,
        points,
        last_step,
        odometry_step,
        thresholds.as_ref(),
    );
    let sub_sampled = thresholds.as_ref().map(|thresholds| SubSampled {
        previous,
        thresholds,
    });
    ranked_matches(map, params, points, &starts, sub_sampled)
}

/// The thresholds of a sub-sampled log, when matching without odometry, the weight is not 0
/// and the steps so far show them ([`super::step_sizes`]).
pub fn sub_sampled_thresholds(
    sizes: &StepSizes,
    params: &SlamParams,
    odometry_step: Option<Pose2>,
) -> Option<StepThresholds> {
    let wanted = odometry_step.is_none() && params.step_shortfall_weight_per_point > 0.0;
    wanted.then(|| sizes.thresholds()).flatten()
}

/// Start poses for matching against `map`: the odometry prediction alone when odometry is given
/// (`odometry_step`, `previous_from_current`), else the constant-velocity prediction
/// (`last_step`), the last pose, a sub-sampled log's steps (when `sub_sampled` has its
/// thresholds: the distance ahead, the angle either way, and both at once), and the best
/// distinct poses of the exact search of the whole window around the last pose on a coarse
/// level ([`search_start`]). Both at once is the step of a robot that turns while it drives:
/// csail weaves 30-40 degrees either way between scans a metre apart, which neither the
/// constant-velocity prediction (the last turn was the other way) nor the search (the scan
/// looks where the map is thin) starts near. On intel and csail, each from ten first scans, the
/// front end broke 67 and 53 times without those two starts, 46 and 52 with them.
pub fn starts(
    map: &MultiResolutionMap,
    params: &SlamParams,
    previous: &Pose2,
    points: &[Point2<f64>],
    last_step: &Pose2,
    odometry_step: Option<Pose2>,
    sub_sampled: Option<&StepThresholds>,
) -> Vec<Pose2> {
    if let Some(step) = odometry_step {
        return vec![previous * step];
    }
    let mut starts = vec![previous * last_step, *previous];
    if let Some(thresholds) = sub_sampled {
        let (d, a) = (thresholds.distance_m(), thresholds.angle_rad());
        starts.extend([(d, 0.0), (0.0, a), (0.0, -a), (d, a), (d, -a)].iter().map(
            |&(ahead_m, turn_rad)| previous * Pose2::new(Vector2::new(ahead_m, 0.0), turn_rad),
        ));
    }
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
/// The search gives this many distinct poses as starts (best first). The best pose on the coarse
/// level is not always the right one: a doorway or a turn of the corridor aliases it, and on
/// intel a third, on csail half of the front end's breaks came from a search that missed the
/// right pose although it cost less. Gauss-Newton from each decides. The four CARMEN logs, each
/// also from its 8th, 16th, 31st and 46th scan: with one start the front end broke (three
/// scans' motion off the reference by over 0.3 m or 5 deg) 103 times on intel, 65 on csail, 6
/// on seattle, 1 on freiburg-101; with four (and [`COMPARE_LEVEL`]) 48, 32, 1, 0. Eight, for
/// [`super::GraphSlam`]'s delayed decisions: at csail's scan 53 (a turn of 65 degrees where
/// the constant-velocity prediction turns -22) the right pose is the search's fifth to eighth,
/// and it is the runner-up that the decision must see; eight alone, without the delayed
/// decision, broke about as often as four.
const SEARCH_STARTS: usize = 8;
/// Starts are compared by their cost on this level: 1, the 0.1 m cells. On the finest level a
/// wall seen edge-on from afar is a dotted line of hits (one beam per degree reaches it every
/// few cells), while the wall beside the robot's last poses is solid; a scan taken a metre on
/// then fits better a metre back, where the robot was. At 0.1 m the dotted wall is nearly
/// whole. Gauss-Newton still ends on the finest level.
const COMPARE_LEVEL: usize = 1;

/// Without odometry nothing predicts a sub-sampled log's next pose (one scan per metre or per
/// 30 degrees, turns of up to 80 degrees in place): the [`SEARCH_STARTS`] best distinct poses
/// of every pose within `search_window_m` and `search_window_rad` of the last one, found by
/// branch and bound ([`super::branch_and_bound`], the best exactly). Unknown cells score 0
/// there, so that the scan is not pushed into unmapped space.
pub fn search_start(
    map: &MultiResolutionMap,
    params: &SlamParams,
    previous: &Pose2,
    points: &[Point2<f64>],
) -> Vec<Pose2> {
    let levels = map.levels();
    let Some(level) = levels.get(SEARCH_LEVEL).or(levels.last()) else {
        return Vec::new();
    };
    let grids = PrecomputedGrids::new(level, SEARCH_DEPTH);
    let stride = points.len().div_ceil(SEARCH_POINTS).max(1);
    let sampled: Vec<Point2<f64>> = points.iter().step_by(stride).copied().collect();
    grids
        .search_distinct(
            &sampled,
            previous,
            params.search_window_m,
            params.search_window_rad,
            SEARCH_MIN_SCORE,
            SEARCH_STARTS,
        )
        .into_iter()
        .map(|found| found.world_from_robot)
        .collect()
}

/// A sub-sampled log's thresholds and the pose its step is measured from (the last scan's).
#[derive(Debug, Clone, Copy)]
pub struct SubSampled<'a> {
    pub previous: &'a Pose2,
    pub thresholds: &'a StepThresholds,
}

/// Matches from every start, coarse to fine, and keeps the result of least cost (with the
/// prior) on [`COMPARE_LEVEL`]. The first start is the prediction and the centre of the motion
/// prior. In a sub-sampled log a result whose step falls short of the thresholds costs
/// `step_shortfall_weight_per_point` per endpoint times the shortfall squared.
pub fn best_match(
    map: &MultiResolutionMap,
    params: &SlamParams,
    points: &[Point2<f64>],
    starts: &[Pose2],
    sub_sampled: Option<SubSampled<'_>>,
) -> Pose2 {
    let prediction = starts.first().copied().unwrap_or_default();
    ranked_matches(map, params, points, starts, sub_sampled)
        .first()
        .map_or(prediction, |c| c.world_from_robot)
}

/// A start's result after Gauss-Newton and its cost on [`COMPARE_LEVEL`] (prior and shortfall
/// included).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    pub world_from_robot: Pose2,
    pub cost: f64,
}

/// [`best_match`]'s results from every distinct start, least cost first (a stable sort: of
/// equal costs, the earlier start first).
pub fn ranked_matches(
    map: &MultiResolutionMap,
    params: &SlamParams,
    points: &[Point2<f64>],
    starts: &[Pose2],
    sub_sampled: Option<SubSampled<'_>>,
) -> Vec<Candidate> {
    let levels = map.levels();
    let compared = levels.get(COMPARE_LEVEL).unwrap_or_else(|| map.finest());
    let prediction = starts.first().copied().unwrap_or_default();
    let prior = PosePrior {
        world_from_robot: prediction,
        weight: params.prior_weight_per_point * points.len() as f64,
    };
    let mut ranked: Vec<Candidate> = Vec::with_capacity(starts.len());
    for (i, start) in starts.iter().enumerate() {
        if starts[..i].iter().any(|earlier| same_start(earlier, start)) {
            continue;
        }
        let pose = refine(levels, params, points, *start, Some(&prior));
        let shortfall = sub_sampled.map_or(0.0, |s| {
            s.thresholds.shortfall(&(s.previous.inverse() * pose))
        });
        let penalty = if shortfall > 0.0 {
            params.step_shortfall_weight_per_point * points.len() as f64 * shortfall.powi(2)
        } else {
            0.0
        };
        let cost = cost(compared, points, &pose, Some(&prior)) + penalty;
        if !cost.is_finite() {
            continue;
        }
        ranked.push(Candidate {
            world_from_robot: pose,
            cost,
        });
    }
    ranked.sort_by(|a, b| a.cost.total_cmp(&b.cost));
    ranked
}

/// Two starts this close lead Gauss-Newton to the same pose (one cell of the search level, and
/// 3 degrees); the later is skipped.
const SAME_START_M: f64 = 0.2;
const SAME_START_RAD: f64 = 0.05;

fn same_start(a: &Pose2, b: &Pose2) -> bool {
    let d = a.inverse() * b;
    d.translation.vector.norm() < SAME_START_M && d.rotation.angle().abs() < SAME_START_RAD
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
