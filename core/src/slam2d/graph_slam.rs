//! 2D SLAM that closes loops: Hector scan matching against local submaps (the front end) and a
//! pose graph over every scan (the back end), in the manner of Cartographer (Hess et al. 2016).
//!
//! Owns the pipeline: each scan is matched, coarse to fine as in [`super::HectorSlam`], against
//! the older of two overlapping submaps (multi-resolution log-odds maps of `2 * submap_scans`
//! map updates each, in the front end's own frame, never moved); it becomes a node of the graph,
//! tied to the previous node by the match, with the match's Gauss-Newton Hessian as its
//! information (small along a corridor, so the graph bends there). Every third scan looks for a
//! loop: the nearest scan (by the current estimate) taken at least `loop_min_scans_back` scans
//! before, with its neighbours, is drawn at their optimised poses into a map in its frame; the
//! scan is searched in it by branch and bound ([`super::branch_and_bound`]) over a wide window,
//! and a match above `loop_min_score` that no other pose of the window nearly equals and that
//! Gauss-Newton keeps within two cells becomes a loop constraint; the graph is optimised
//! ([`super::pose_graph`], a Cauchy kernel on every constraint, so that a match the front end
//! got wrong gives way to the loops) when loops came in, at most every 30 scans, and once more
//! at the end ([`GraphSlam::optimize`]). Drawing the old scans at their optimised poses lets a
//! corrected part of the map close the next loop. A scan that two distinct turns fit about
//! equally well is decided by the scans after it (`delayed.rs`: the pipeline is copied, the copy
//! takes the runner-up, and the one whose next matches cost less is kept). The map it
//! publishes is rebuilt from the optimised poses. No wall clock, no threads.

use nalgebra::{Matrix3, Point2, Vector2};

use super::StampedPose2;
use super::branch_and_bound::{Found, PrecomputedGrids};
use super::gauss_newton::{hessian, score};
use super::matching::{Candidate, match_next, odometry_step, refine};
use super::multires::MultiResolutionMap;
use super::params::SlamParams;
use super::pose_graph::{Constraint, PoseGraph, Robust};
use super::scan_points::{endpoints_in_robot, in_world};
use super::step_sizes::StepSizes;
use crate::types::{LaserScan, OccupancyGrid, Pose2, Time};

/// Every this many scans, one loop search (each costs a small map and its precomputed grids).
const LOOP_SEARCH_EVERY: usize = 3;
/// The graph is optimised when new loops came in, at most once per this many scans (one
/// optimisation of a 900-node graph costs about as much as 20 scans; the loop window of
/// +-3 m covers what the estimate drifts meanwhile).
const OPTIMIZE_EVERY: usize = 30;
/// At most this many endpoints are scored by the loop search (every k-th beam); Gauss-Newton
/// refines its pose with all of them.
const LOOP_SEARCH_POINTS: usize = 180;
/// Levels of the loop search's precomputed grids: blocks of up to 32 cells (3.2 m at 0.1 m).
const BRANCH_AND_BOUND_DEPTH: usize = 5;
/// A loop match is refused when another pose of the window, apart from it
/// ([`super::branch_and_bound::DISTINCT_M`]), scores more than this fraction of its score: a
/// corridor with doors at even spacing matches a metre or three along itself almost as well.
/// 0.85: on intel 56 loops, 6 of them off the reference's relative pose by more than 0.3 m or
/// 3 deg; without the test 98, 34 of them off (most by metres along a corridor). On the other
/// three logs 86 loops, 2 off, against 116 and 12.
const LOOP_AMBIGUOUS_RATIO: f64 = 0.85;
/// How far the robot is expected to move from a submap's first scan while the submap takes
/// scans (`2 * submap_scans` map updates of 0.4-1 m each, not in a straight line).
const SUBMAP_TRAVEL_M: f64 = 10.0;
/// The weakest information a match can give, per direction (1 m, 1 m, 0.3 rad): a scan that saw
/// no structure still ties its node to the previous one loosely.
const INFORMATION_FLOOR: [f64; 3] = [1.0, 1.0, 10.0];

#[path = "delayed.rs"]
mod delayed;

/// A local map of the front end, drawn in its own frame (never moved).
#[derive(Debug, Clone)]
struct Submap {
    map: MultiResolutionMap,
    /// Map updates so far.
    scans: usize,
}

/// One scan: its time, its endpoints and whether it went into the maps.
#[derive(Debug, Clone)]
struct Node {
    stamp: Time,
    points: Vec<Point2<f64>>,
    frontend_from_robot: Pose2,
    inserted: bool,
}

/// Hector matching on submaps plus a pose graph with loop closures.
#[derive(Debug, Clone)]
pub struct GraphSlam {
    params: SlamParams,
    robot_from_laser: Pose2,
    graph: PoseGraph,
    nodes: Vec<Node>,
    submaps: Vec<Submap>,
    /// Indices of the active submaps, oldest (the one matched against) first.
    active: Vec<usize>,
    last_step: Pose2,
    /// The recent steps, for a sub-sampled log's thresholds.
    step_sizes: StepSizes,
    last_odometry: Option<Pose2>,
    last_insert: Option<Pose2>,
    used_odometry: bool,
    loop_closures: usize,
    loop_closing: bool,
    /// Loop constraints added since the last optimisation, and the scan it ran at.
    unoptimized_loops: usize,
    last_optimized: usize,
    /// The other hypothesis while a decision is delayed ([`delayed`]).
    branch: Option<Box<delayed::Branch>>,
    /// Sum of the chosen matches' costs per endpoint since the last ambiguous scan.
    window_cost: f64,
    delayed_decisions: usize,
    changed_decisions: usize,
}

/// A scan matched against the front end's submap, not yet added: its endpoints and every
/// start's result, least cost first (none before there is a submap).
#[derive(Debug, Clone)]
struct Matched {
    stamp: Time,
    points: Vec<Point2<f64>>,
    odometry_prior: Option<Pose2>,
    candidates: Vec<Candidate>,
}

impl GraphSlam {
    pub fn new(params: SlamParams) -> Self {
        Self {
            params,
            robot_from_laser: Pose2::identity(),
            graph: PoseGraph::with_robust(Robust::All),
            nodes: Vec::new(),
            submaps: Vec::new(),
            active: Vec::new(),
            last_step: Pose2::identity(),
            step_sizes: StepSizes::default(),
            last_odometry: None,
            last_insert: None,
            used_odometry: false,
            loop_closures: 0,
            loop_closing: true,
            unoptimized_loops: 0,
            last_optimized: 0,
            branch: None,
            window_cost: 0.0,
            delayed_decisions: 0,
            changed_decisions: 0,
        }
    }

    /// Where the laser is mounted on the robot.
    pub fn set_robot_from_laser(&mut self, robot_from_laser: Pose2) {
        self.robot_from_laser = robot_from_laser;
    }

    /// Turns the loop search off: the front end and the graph of sequential matches alone.
    pub fn without_loop_closing(mut self) -> Self {
        self.loop_closing = false;
        self
    }

    pub fn params(&self) -> &SlamParams {
        &self.params
    }

    /// The scan's endpoints and its candidate poses in the front end's frame.
    fn match_scan(&self, scan: &LaserScan, odometry_prior: Option<Pose2>) -> Matched {
        let points = endpoints_in_robot(
            scan,
            &self.robot_from_laser,
            self.params.min_range_m,
            self.params.max_range_m,
        );
        let map = self.active.first().map(|&s| &self.submaps[s].map);
        let candidates = match (self.nodes.last(), map) {
            (Some(previous), Some(map)) => match_next(
                map,
                &self.params,
                &previous.frontend_from_robot,
                &points,
                &self.last_step,
                odometry_step(odometry_prior, self.last_odometry),
                &self.step_sizes,
            ),
            _ => Vec::new(),
        };
        Matched {
            stamp: scan.stamp,
            points,
            odometry_prior,
            candidates,
        }
    }

    /// Adds the matched scan at the `chosen` candidate (the prediction without one) and returns
    /// the robot's pose `world_from_robot` in the optimised map.
    fn add(&mut self, matched: Matched, chosen: Option<Candidate>) -> Pose2 {
        let Matched {
            stamp,
            points,
            odometry_prior,
            ..
        } = matched;
        self.used_odometry |= odometry_prior.is_some();
        let index = self.nodes.len();
        let Some(previous) = self.nodes.last() else {
            let start = odometry_prior.unwrap_or_else(Pose2::identity);
            self.graph.add_node(start);
            self.nodes.push(Node {
                stamp,
                points,
                frontend_from_robot: start,
                inserted: false,
            });
            self.last_odometry = odometry_prior;
            self.insert(index);
            return start;
        };
        let previous_frontend = previous.frontend_from_robot;
        let odometry_step = odometry_step(odometry_prior, self.last_odometry);
        let prediction = previous_frontend * odometry_step.unwrap_or(self.last_step);
        let (frontend_from_robot, information) =
            match self.active.first().map(|&s| &self.submaps[s].map) {
                Some(map) => {
                    let pose = chosen.map_or(prediction, |c| c.world_from_robot);
                    (pose, self.information(map.finest(), &points, &pose))
                }
                None => (
                    prediction,
                    Matrix3::from_diagonal(&INFORMATION_FLOOR.into()),
                ),
            };
        if let Some(c) = chosen {
            self.window_cost += c.cost / points.len().max(1) as f64;
        }
        let step = previous_frontend.inverse() * frontend_from_robot;
        self.last_step = step;
        self.step_sizes.push(&step);
        self.last_odometry = odometry_prior;
        let world_from_previous = self.graph.nodes()[index - 1];
        self.graph.add_node(world_from_previous * step);
        self.graph.add_constraint(Constraint {
            from: index - 1,
            to: index,
            from_from_to: step,
            information,
            is_loop: false,
        });
        self.nodes.push(Node {
            stamp,
            points,
            frontend_from_robot,
            inserted: false,
        });
        if self.needs_insert(&frontend_from_robot) {
            self.insert(index);
        }
        if self.loop_closing && self.close_loops(index) {
            self.unoptimized_loops += 1;
        }
        if self.unoptimized_loops > 0 && index >= self.last_optimized + OPTIMIZE_EVERY {
            self.graph.optimize(10);
            self.unoptimized_loops = 0;
            self.last_optimized = index;
        }
        self.graph.nodes()[index]
    }

    /// The match's information in the robot frame of the matched pose (the frame of the
    /// constraint's error), from the Hessian in the map frame.
    fn information(
        &self,
        grid: &super::LogOddsGrid,
        points: &[Point2<f64>],
        map_from_robot: &Pose2,
    ) -> Matrix3<f64> {
        let h = hessian(grid, points, map_from_robot) * self.params.match_information_scale;
        let rotation = map_from_robot.rotation.to_rotation_matrix().into_inner();
        let mut a = Matrix3::identity();
        a.fixed_view_mut::<2, 2>(0, 0).copy_from(&rotation);
        a.transpose() * h * a + Matrix3::from_diagonal(&INFORMATION_FLOOR.into())
    }

    fn needs_insert(&self, frontend_from_robot: &Pose2) -> bool {
        let Some(last) = self.last_insert else {
            return true;
        };
        let delta = last.inverse() * frontend_from_robot;
        delta.translation.vector.norm() >= self.params.map_update_distance_m
            || delta.rotation.angle().abs() >= self.params.map_update_angle_rad
    }

    /// Puts node `index`'s scan into the active submaps, starting a new submap halfway through
    /// the newest and finishing the oldest when it is full.
    fn insert(&mut self, index: usize) {
        let half = self.params.submap_scans.max(1);
        let needs_new = self
            .active
            .last()
            .is_none_or(|&s| self.submaps[s].scans >= half);
        let node = &mut self.nodes[index];
        node.inserted = true;
        let pose = node.frontend_from_robot;
        let (sensor, endpoints) = in_world(&node.points, &pose, &self.robot_from_laser);
        if needs_new {
            // Sized once for what the submap's scans can reach, so that it never grows (each
            // growth copied the whole grid); cells never seen stay untouched zeroed memory.
            let reach = Vector2::repeat(f64::from(self.params.max_range_m) + SUBMAP_TRAVEL_M);
            let mut map = MultiResolutionMap::new(self.params.resolution_m, self.params.levels);
            map.ensure_covers(sensor - reach, sensor + reach);
            self.submaps.push(Submap { map, scans: 0 });
            self.active.push(self.submaps.len() - 1);
        }
        for &s in &self.active {
            let submap = &mut self.submaps[s];
            submap.map.integrate(
                sensor,
                &endpoints,
                self.params.log_odds_hit,
                self.params.log_odds_free,
            );
            submap.scans += 1;
        }
        self.last_insert = Some(pose);
        if let Some(&oldest) = self.active.first()
            && self.submaps[oldest].scans >= 2 * half
        {
            // A finished submap is not matched against again: free its cells.
            self.submaps[oldest].map = MultiResolutionMap::new(self.params.resolution_m, 1);
            self.active.remove(0);
        }
    }

    /// Searches the scans near node `index`'s estimate, taken long before it, for a loop:
    /// the nearest such scan and its neighbours are drawn at their current (optimised) poses
    /// into a map in that scan's frame, which is searched by branch and bound. Returns whether
    /// a constraint was added.
    fn close_loops(&mut self, index: usize) -> bool {
        let gap = self.params.loop_min_scans_back;
        if index < gap || !index.is_multiple_of(LOOP_SEARCH_EVERY) {
            return false;
        }
        let poses = self.graph.nodes();
        let world_from_robot = poses[index];
        let here = world_from_robot.translation.vector;
        let Some((nearest, distance)) = (0..index - gap)
            .filter(|&k| self.nodes[k].inserted)
            .map(|k| (k, (poses[k].translation.vector - here).norm()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
        else {
            return false;
        };
        if distance > self.params.loop_search_distance_m {
            return false;
        }
        let half = self.params.submap_scans / 2;
        let lo = nearest.saturating_sub(half);
        let hi = (nearest + half).min(index - gap);
        let world_from_centre = poses[nearest];
        let centre_from_world = world_from_centre.inverse();
        // The old scans in the frame of the nearest, sized once so that the grid never grows.
        let drawn: Vec<(Point2<f64>, Vec<Point2<f64>>)> = (lo..=hi)
            .filter(|&k| self.nodes[k].inserted)
            .map(|k| {
                let centre_from_robot = centre_from_world * poses[k];
                in_world(
                    &self.nodes[k].points,
                    &centre_from_robot,
                    &self.robot_from_laser,
                )
            })
            .collect();
        let Some((lo_m, hi_m)) = bounds(&drawn) else {
            return false;
        };
        let mut map = MultiResolutionMap::covering(self.params.resolution_m, 2, lo_m, hi_m);
        for (sensor, endpoints) in &drawn {
            map.integrate(
                *sensor,
                endpoints,
                self.params.log_odds_hit,
                self.params.log_odds_free,
            );
        }
        // Searched on the coarser level (a quarter of the cells), refined on both.
        let Some(coarse) = map.levels().last() else {
            return false;
        };
        let grids = PrecomputedGrids::new(coarse, BRANCH_AND_BOUND_DEPTH);
        let points = &self.nodes[index].points;
        let stride = points.len().div_ceil(LOOP_SEARCH_POINTS).max(1);
        let sampled: Vec<Point2<f64>> = points.iter().step_by(stride).copied().collect();
        let guess = centre_from_world * world_from_robot;
        // The best two distinct poses over the bar's fraction, so that a runner-up near the
        // best one is seen even when it is under the bar itself.
        let candidates = grids.search_distinct(
            &sampled,
            &guess,
            self.params.loop_window_m,
            self.params.loop_window_rad,
            self.params.loop_min_score * LOOP_AMBIGUOUS_RATIO,
            2,
        );
        let Some(found) = unambiguous(&candidates, self.params.loop_min_score) else {
            return false;
        };
        let refined = refine(
            map.levels(),
            &self.params,
            points,
            found.world_from_robot,
            None,
        );
        let moved = found.world_from_robot.inverse() * refined;
        if moved.translation.vector.norm() > 2.0 * coarse.cell_m()
            || score(map.finest(), points, &refined) < self.params.loop_min_score
        {
            return false;
        }
        let information = self.information(map.finest(), points, &refined);
        self.graph.add_constraint(Constraint {
            from: nearest,
            to: index,
            from_from_to: refined,
            information,
            is_loop: true,
        });
        self.loop_closures += 1;
        true
    }

    /// The robot's poses in the optimised map, one per scan given to [`Self::update`].
    pub fn poses(&self) -> Vec<StampedPose2> {
        self.nodes
            .iter()
            .zip(self.graph.nodes())
            .map(|(n, p)| StampedPose2 {
                stamp: n.stamp,
                world_from_robot: *p,
            })
            .collect()
    }

    /// Whether any update was given an odometry prior.
    pub fn used_odometry(&self) -> bool {
        self.used_odometry
    }

    /// Loop constraints added so far.
    pub fn loop_closures(&self) -> usize {
        self.loop_closures
    }

    /// The graph's constraints: one per scan after the first, then the loops.
    pub fn constraints(&self) -> &[Constraint] {
        self.graph.constraints()
    }

    pub fn submaps(&self) -> usize {
        self.submaps.len()
    }

    /// Scans whose choice was ambiguous and waited for the scans after them (`delayed.rs`).
    pub fn delayed_decisions(&self) -> usize {
        self.delayed_decisions
    }

    /// Of those, the ones where the runner-up won: the trajectory from there was replaced.
    pub fn changed_decisions(&self) -> usize {
        self.changed_decisions
    }

    /// Optimises the whole graph once more (say, at the end of a log), after deciding a delayed
    /// decision still open on the scans it has seen.
    pub fn optimize(&mut self) {
        self.decide_now();
        self.graph.optimize(20);
    }

    /// The map of every inserted scan at its optimised pose (finest level only).
    pub fn map(&self) -> MultiResolutionMap {
        let drawn: Vec<(Point2<f64>, Vec<Point2<f64>>)> = self
            .nodes
            .iter()
            .zip(self.graph.nodes())
            .filter(|(node, _)| node.inserted)
            .map(|(node, pose)| in_world(&node.points, pose, &self.robot_from_laser))
            .collect();
        let Some((lo, hi)) = bounds(&drawn) else {
            return MultiResolutionMap::new(self.params.resolution_m, 1);
        };
        // Sized once for every scan, so that drawing them never grows (copies) the grid.
        let mut map = MultiResolutionMap::covering(self.params.resolution_m, 1, lo, hi);
        for (sensor, endpoints) in &drawn {
            map.integrate(
                *sensor,
                endpoints,
                self.params.log_odds_hit,
                self.params.log_odds_free,
            );
        }
        map
    }

    /// [`Self::map`] as a ROS occupancy grid in frame `map`.
    pub fn occupancy_grid(&self) -> OccupancyGrid {
        let stamp = self.nodes.last().map_or(Time::ZERO, |n| n.stamp);
        self.map().occupancy_grid("map", stamp)
    }
}

/// The best of a loop search's distinct poses (best first) when it reaches `min_score` and no
/// other scores more than [`LOOP_AMBIGUOUS_RATIO`] of it.
fn unambiguous(candidates: &[Found], min_score: f64) -> Option<Found> {
    let best = *candidates.first()?;
    let ambiguous = candidates
        .get(1)
        .is_some_and(|second| second.score > LOOP_AMBIGUOUS_RATIO * best.score);
    (best.score >= min_score && !ambiguous).then_some(best)
}

/// The box of every sensor position and endpoint of the scans, or `None` without any.
fn bounds(drawn: &[(Point2<f64>, Vec<Point2<f64>>)]) -> Option<(Point2<f64>, Point2<f64>)> {
    let all = drawn.iter().flat_map(|(s, e)| std::iter::once(s).chain(e));
    let (lo, hi) = all.fold(
        (
            Point2::new(f64::MAX, f64::MAX),
            Point2::new(f64::MIN, f64::MIN),
        ),
        |(lo, hi), p| (lo.inf(p), hi.sup(p)),
    );
    (lo.x <= hi.x).then_some((lo, hi))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn found(score: f64) -> Found {
        Found {
            world_from_robot: Pose2::identity(),
            score,
        }
    }

    #[test]
    fn a_loop_match_is_kept_only_when_it_is_good_and_no_other_pose_nearly_equals_it() {
        assert_eq!(unambiguous(&[found(0.9)], 0.55), Some(found(0.9)));
        assert_eq!(
            unambiguous(&[found(0.9), found(0.7)], 0.55),
            Some(found(0.9))
        );
        // A corridor's doors a few metres along: the runner-up is within 15 % of the best.
        assert_eq!(unambiguous(&[found(0.9), found(0.8)], 0.55), None);
        assert_eq!(unambiguous(&[found(0.5)], 0.55), None);
        assert_eq!(unambiguous(&[], 0.55), None);
    }
}
