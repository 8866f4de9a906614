//! Seed 1's autonomous exploration: RRT frontier detection, clustering, and the choice of the
//! next goal by information gain minus travel cost (rrt_exploration's detectors, filter and
//! assigner, for one robot).
//!
//! Owns [`Explorer`] (one planning round: [`Explorer::plan`] takes the current occupancy grid
//! and the robot's pose and answers a reachable goal with its path, or that no reachable
//! frontier is left), its [`ExploreParams`], and the pieces, one per file: the log-odds
//! [`mapper`] for runs without SLAM, the robot's configuration space and Dijkstra ([`nav`]),
//! the RRT detectors ([`rrt`]) and the grid detector, clustering and gain ([`frontier`]).
//! Deterministic: one seeded RNG, no threads, no clock. Does not own the robot's motion, the
//! SLAM, or the simulator (the closed loop is wired at the edge, `sitescan explore`).
//!
//! A round: the robot's configuration space and the travel lengths from it; the global tree
//! (rooted at the first pose, never reset) and the local tree (reset at the robot after each
//! frontier) grow; stored frontier points whose gain fell under `min_gain_m2` are dropped (the
//! filter); with them the grid detector's points are clustered; each cluster's representative
//! gets its gain and a place to stand (the reachable cell nearest to it within
//! `goal_search_m`, in line of sight); the assigner's score `gain_weight * gain - travel`, with
//! the gain times `hysteresis_gain` near the current goal, picks the goal. Gaps in an
//! obstacle's outline ([`outline_gaps`]: the unseen face of a column) are candidates too, with
//! at least the least gain, looked at from in front ([`outline_gap_facing`]), and visited only
//! by a gap goal reached near them. A goal left for another more than `hysteresis_radius_m` away
//! before the robot got there three times is dropped, as a reached one is. When no cluster
//! has a reachable place to stand, the reachable cell that sees the most unknown space (at
//! least `min_gain_m2`, not visited) is the goal; only when there is none either is the
//! exploration done.

pub mod frontier;
pub mod mapper;
pub mod nav;
pub mod rrt;

use nalgebra::Point2;
use rand::SeedableRng;
use rand_pcg::Pcg64;

pub use frontier::{
    Cluster, cluster, grid_frontiers, information_gain_m2, open_frontiers, outline_gap_facing,
    outline_gaps,
};
pub use mapper::{LogOddsMapper, MapperParams};
pub use nav::{NavGrid, NavParams, Reach};
pub use rrt::RrtTree;

use crate::plan::brushfire::{GridFrame, OCCUPIED_PERCENT};
use crate::types::{OccupancyGrid, Pose2};

/// Settings of exploration; rrt_exploration's defaults where it has one.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct ExploreParams {
    pub nav: NavParams,
    /// Steer length of the global tree. 1.0 m: crosses a room in a few steps.
    pub global_eta_m: f64,
    /// Steer length of the local tree. 0.5 m: finds the gaps near the robot.
    pub local_eta_m: f64,
    /// Samples per round for each tree.
    pub global_samples: usize,
    pub local_samples: usize,
    /// Also cluster the grid detector's points (every `grid_stride`-th cell). On: "no
    /// reachable frontier" is then checked on every free cell, not only where the trees went.
    pub grid_detector: bool,
    pub grid_stride: usize,
    /// Clustering tile. 0.5 m: about rrt_exploration's mean-shift bandwidth (0.3 m) and the
    /// robot's size.
    pub tile_m: f64,
    /// Radius of the information gain. 1.0 m: rrt_exploration's `info_radius`.
    pub gain_radius_m: f64,
    /// Frontiers with less visible unknown area are dropped. 0.1 m^2, half rrt_exploration's
    /// filter: the pockets it leaves (a wall's face behind a box, a strip under a shelf) are
    /// what the map's Hausdorff distance to the true walls is made of (sites 0-39 within the
    /// bar: 7 at 0.2, 15 at 0.1; at 0.05 the robot chases specks and runs into the time limit;
    /// measured before cells passed too little to be free counted as unexplored, 20 at 0.1 since).
    pub min_gain_m2: f64,
    /// The assigner's gain weight. 3.0: rrt_exploration's `info_multiplier`.
    pub gain_weight: f64,
    /// Near the current goal the gain counts this much more. 2.0 within 3 m: its hysteresis.
    pub hysteresis_gain: f64,
    pub hysteresis_radius_m: f64,
    /// The robot stands at most this far from the frontier it goes to. 1.5 m: close enough for
    /// the laser to see well past the frontier, far enough to find a cell the body fits.
    pub goal_search_m: f64,
    /// Waypoints handed to the base are this far apart.
    pub waypoint_spacing_m: f64,
    /// A frontier reached is not chosen again within this radius.
    pub visited_radius_m: f64,
}

impl Default for ExploreParams {
    fn default() -> Self {
        Self {
            nav: NavParams::default(),
            global_eta_m: 1.0,
            local_eta_m: 0.5,
            global_samples: 150,
            local_samples: 100,
            grid_detector: true,
            grid_stride: 2,
            tile_m: 0.5,
            gain_radius_m: 1.0,
            min_gain_m2: 0.1,
            gain_weight: 3.0,
            hysteresis_gain: 2.0,
            hysteresis_radius_m: 3.0,
            goal_search_m: 1.5,
            waypoint_spacing_m: 0.25,
            visited_radius_m: 0.5,
        }
    }
}

/// The goal of one round.
#[derive(Debug, Clone, PartialEq)]
pub struct Goal {
    /// The cluster representative the robot goes to look at.
    pub frontier_in_map: Point2<f64>,
    /// Where it stands, the path's last point.
    pub stand_in_map: Point2<f64>,
    /// From the robot's cell to the stand point.
    pub waypoints_in_map: Vec<Point2<f64>>,
    pub gain_m2: f64,
    pub travel_m: f64,
    pub score: f64,
}

/// What a round decided.
#[derive(Debug, Clone, PartialEq)]
pub enum Decision {
    Goal(Goal),
    /// No frontier the robot can reach is left; `unreachable` clusters remain beyond reach.
    Done {
        unreachable: usize,
    },
    /// The robot's own cell is not in the configuration space (the map closed in on it).
    Stuck,
}

/// Exploration state between rounds.
#[derive(Debug, Clone)]
pub struct Explorer {
    params: ExploreParams,
    rng: Pcg64,
    global: Option<RrtTree>,
    local: Option<RrtTree>,
    /// Frontier points the trees reported, one per cell.
    stored: std::collections::BTreeMap<usize, Point2<f64>>,
    visited: Vec<Point2<f64>>,
    /// Outline gaps reached. Only these keep a gap from being chosen again: a frontier goal
    /// reached beside a gap was looked at from wherever its stand was, often along the face.
    visited_gaps: Vec<Point2<f64>>,
    /// Goals left for one farther than `hysteresis_radius_m` before the robot got there.
    abandoned: Vec<Point2<f64>>,
    current: Option<Point2<f64>>,
    /// Whether the current goal is an outline gap.
    current_is_gap: bool,
    rounds: usize,
}

/// A goal left this many times before it was reached is not chosen again: where a gain comes
/// and goes with each scan (a wall's face not yet sure), the robot would go back and forth.
const MAX_ABANDONED: usize = 3;

impl Explorer {
    pub fn new(params: ExploreParams, seed: u64) -> Explorer {
        Explorer {
            params,
            rng: Pcg64::seed_from_u64(seed ^ 0x7272_7421),
            global: None,
            local: None,
            stored: Default::default(),
            visited: Vec::new(),
            visited_gaps: Vec::new(),
            abandoned: Vec::new(),
            current: None,
            current_is_gap: false,
            rounds: 0,
        }
    }

    pub fn params(&self) -> &ExploreParams {
        &self.params
    }

    pub fn rounds(&self) -> usize {
        self.rounds
    }

    /// The frontier points the trees hold now (for display).
    pub fn frontier_points(&self) -> impl Iterator<Item = &Point2<f64>> {
        self.stored.values()
    }

    /// The global tree's nodes (for display).
    pub fn global_tree(&self) -> &[Point2<f64>] {
        self.global.as_ref().map_or(&[], |t| t.nodes())
    }

    /// The robot got to the goal of `frontier_in_map`: it is not chosen again.
    pub fn reached(&mut self, frontier_in_map: Point2<f64>) {
        if self.current_is_gap {
            self.visited_gaps.push(frontier_in_map);
        } else {
            self.visited.push(frontier_in_map);
        }
        self.current = None;
    }

    /// Reached, or abandoned [`MAX_ABANDONED`] times.
    fn is_visited(&self, p: Point2<f64>) -> bool {
        let near = |v: &Point2<f64>| (v - p).norm() < self.params.visited_radius_m;
        self.visited.iter().any(near) || self.is_visited_gap(p)
    }

    /// An outline gap is visited once a gap goal near it was reached (or it was left
    /// [`MAX_ABANDONED`] times); reached frontiers do not count (see `visited_gaps`).
    fn is_visited_gap(&self, p: Point2<f64>) -> bool {
        let near = |v: &Point2<f64>| (v - p).norm() < self.params.visited_radius_m;
        self.visited_gaps.iter().any(near)
            || self.abandoned.iter().filter(|v| near(v)).count() >= MAX_ABANDONED
    }

    /// `goal` becomes the current goal; the one before it counts as abandoned when it lies
    /// farther off than the hysteresis radius.
    fn choose(&mut self, goal: Point2<f64>, is_gap: bool) {
        if let Some(c) = self.current
            && (c - goal).norm() > self.params.hysteresis_radius_m
        {
            self.abandoned.push(c);
        }
        self.current = Some(goal);
        self.current_is_gap = is_gap;
    }

    /// One round (module doc).
    pub fn plan(&mut self, grid: &OccupancyGrid, map_from_robot: &Pose2) -> Decision {
        self.rounds += 1;
        let p = self.params.clone();
        let robot = Point2::from(map_from_robot.translation.vector);
        let nav = NavGrid::new(grid, map_from_robot.rotation.angle(), &p.nav);
        let Some(start) = nav.nearest_passable(robot, 0.5) else {
            return Decision::Stuck;
        };
        let reach = nav.reach(start);
        let frame = GridFrame::of(grid);

        // Detectors.
        let bounds = known_bounds(grid, &frame, 1.0);
        let mut found = Vec::new();
        if let Some(bounds) = bounds {
            let global = self
                .global
                .get_or_insert_with(|| RrtTree::new(robot, p.global_eta_m));
            global.grow(
                grid,
                bounds,
                p.global_samples,
                None,
                &mut self.rng,
                &mut found,
            );
            let local = self
                .local
                .get_or_insert_with(|| RrtTree::new(robot, p.local_eta_m));
            local.grow(
                grid,
                bounds,
                p.local_samples,
                Some(robot),
                &mut self.rng,
                &mut found,
            );
        }
        for f in found {
            if let Some(i) = frame.cell_of(f) {
                self.stored.insert(i, f);
            }
        }
        // Filter.
        let (min_gain, radius) = (p.min_gain_m2, p.gain_radius_m);
        self.stored
            .retain(|_, f| information_gain_m2(grid, *f, radius) >= min_gain);
        let mut points: Vec<Point2<f64>> = self.stored.values().copied().collect();
        if p.grid_detector {
            points.extend(grid_frontiers(grid, p.grid_stride));
        }
        // Assign. A gap in an obstacle's outline counts as a frontier of the least gain.
        let gaps = cluster(&outline_gaps(grid), p.tile_m);
        let mut best: Option<(Goal, usize, bool)> = None;
        let mut unreachable = 0;
        let candidates = cluster(&points, p.tile_m)
            .into_iter()
            .map(|c| (c, false))
            .chain(gaps.into_iter().map(|c| (c, true)));
        for (c, gap) in candidates {
            let f = c.representative;
            let visited = if gap {
                self.is_visited_gap(f)
            } else {
                self.is_visited(f)
            };
            if visited {
                continue;
            }
            let mut gain = information_gain_m2(grid, f, radius);
            if gap {
                gain = gain.max(min_gain);
            }
            if gain < min_gain {
                continue;
            }
            let facing = if gap {
                outline_gap_facing(grid, f)
            } else {
                None
            };
            // In front of a gap if the robot fits there, else wherever it sees the gap from.
            let stand = stand_cell(&nav, &reach, grid, f, facing, p.goal_search_m).or_else(|| {
                facing.and_then(|_| stand_cell(&nav, &reach, grid, f, None, p.goal_search_m))
            });
            let Some(stand) = stand else {
                unreachable += 1;
                continue;
            };
            if self
                .current
                .is_some_and(|g| (g - f).norm() < p.hysteresis_radius_m)
            {
                gain *= p.hysteresis_gain;
            }
            let travel = reach.length_m(stand);
            let score = p.gain_weight * gain - travel;
            if best.as_ref().is_none_or(|(b, _, _)| score > b.score) {
                let goal = Goal {
                    frontier_in_map: f,
                    stand_in_map: frame.center_in_map(stand),
                    waypoints_in_map: Vec::new(),
                    gain_m2: gain,
                    travel_m: travel,
                    score,
                };
                best = Some((goal, stand, gap));
            }
        }
        match best {
            Some((mut goal, stand, gap)) => {
                // The path is traced once, for the winner.
                goal.waypoints_in_map = reach
                    .path_to(stand, p.waypoint_spacing_m)
                    .unwrap_or_default();
                self.choose(goal.frontier_in_map, gap);
                Decision::Goal(goal)
            }
            None => match self.edge_goal(&nav, &reach, grid) {
                Some(goal) => {
                    self.choose(goal.frontier_in_map, false);
                    Decision::Goal(goal)
                }
                None => Decision::Done { unreachable },
            },
        }
    }

    /// When no frontier can be reached: the reachable cell that sees the most unknown space
    /// (at least `min_gain_m2`, not visited), by the same score. Round a start where the first
    /// scans leave the body too little known-free room to stand near any frontier, moving is
    /// the only way to see more.
    fn edge_goal(&self, nav: &NavGrid, reach: &Reach, grid: &OccupancyGrid) -> Option<Goal> {
        let p = &self.params;
        let frame = *nav.frame();
        let stride = 4;
        let mut best: Option<(Goal, usize)> = None;
        for r in (0..frame.rows).step_by(stride) {
            for c in (0..frame.cols).step_by(stride) {
                let i = frame.index(c, r);
                if !reach.is_reachable(i) {
                    continue;
                }
                let at = frame.center_in_map(i);
                if self.is_visited(at) {
                    continue;
                }
                let gain = information_gain_m2(grid, at, p.gain_radius_m);
                if gain < p.min_gain_m2 {
                    continue;
                }
                let travel = reach.length_m(i);
                let score = p.gain_weight * gain - travel;
                if best.as_ref().is_none_or(|(b, _)| score > b.score) {
                    let goal = Goal {
                        frontier_in_map: at,
                        stand_in_map: at,
                        waypoints_in_map: Vec::new(),
                        gain_m2: gain,
                        travel_m: travel,
                        score,
                    };
                    best = Some((goal, i));
                }
            }
        }
        let (mut goal, stand) = best?;
        goal.waypoints_in_map = reach.path_to(stand, p.waypoint_spacing_m)?;
        Some(goal)
    }
}

/// An outline gap is looked at from at most this far off the way it faces. 45 deg: the A1's
/// beams, 1 deg apart, then land on the face about 2.5 cm apart from 1 m, every cell of it;
/// from along the face's line they run past it (site 66: a box's side seen only from its
/// corners stayed unmapped).
const GAP_VIEW_MAX_RAD: f64 = std::f64::consts::FRAC_PI_4;

/// The reachable cell nearest to `f` within `radius_m` that sees it (no occupied cell
/// between), and, for an outline gap that faces `facing`, lies within [`GAP_VIEW_MAX_RAD`]
/// of that way from it.
fn stand_cell(
    nav: &NavGrid,
    reach: &Reach,
    grid: &OccupancyGrid,
    f: Point2<f64>,
    facing: Option<nalgebra::Vector2<f64>>,
    radius_m: f64,
) -> Option<usize> {
    let frame = *nav.frame();
    let g = frame.in_cells(f);
    let k = (radius_m / frame.cell_m).ceil() as i64;
    let (c0, r0) = (g.x.floor() as i64, g.y.floor() as i64);
    let mut cands: Vec<(f64, usize)> = Vec::new();
    for r in (r0 - k)..=(r0 + k) {
        for c in (c0 - k)..=(c0 + k) {
            if c < 0 || r < 0 || c >= frame.cols as i64 || r >= frame.rows as i64 {
                continue;
            }
            let i = frame.index(c as usize, r as usize);
            if !reach.is_reachable(i) {
                continue;
            }
            let offset = frame.center_in_map(i) - f;
            let d = offset.norm();
            let in_front = facing.is_none_or(|n| offset.dot(&n) >= d * GAP_VIEW_MAX_RAD.cos());
            if d <= radius_m && in_front {
                cands.push((d, i));
            }
        }
    }
    cands.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    cands
        .into_iter()
        .find(|&(_, i)| sees(grid, &frame, frame.center_in_map(i), f))
        .map(|(_, i)| i)
}

/// No occupied cell on the segment (sampled every half cell).
fn sees(grid: &OccupancyGrid, frame: &GridFrame, a: Point2<f64>, b: Point2<f64>) -> bool {
    let n = ((b - a).norm() / (frame.cell_m * 0.5)).ceil().max(1.0) as usize;
    (0..=n).all(|k| {
        frame
            .cell_of(a + (b - a) * (k as f64 / n as f64))
            .is_some_and(|i| grid.data[i] < OCCUPIED_PERCENT)
    })
}

/// The bounding box of the known cells, grown by `margin_m`; None when nothing is known.
fn known_bounds(
    grid: &OccupancyGrid,
    frame: &GridFrame,
    margin_m: f64,
) -> Option<(Point2<f64>, Point2<f64>)> {
    let (mut c0, mut r0, mut c1, mut r1) = (usize::MAX, usize::MAX, 0, 0);
    for (i, &v) in grid.data.iter().enumerate() {
        if v >= 0 {
            let (c, r) = frame.col_row(i);
            c0 = c0.min(c);
            r0 = r0.min(r);
            c1 = c1.max(c);
            r1 = r1.max(r);
        }
    }
    if c0 == usize::MAX {
        return None;
    }
    let lo = frame.center_in_map(frame.index(c0, r0));
    let hi = frame.center_in_map(frame.index(c1, r1));
    let m = nalgebra::Vector2::new(margin_m, margin_m);
    Some((lo - m, hi + m))
}

#[cfg(test)]
mod tests;
