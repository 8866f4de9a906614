//! The mission's use of `plan`: the grid of the current map, the tour over the viewpoints still
//! to scan, the path to a target, and the nearest frontier to explore.
//!
//! Owns [`Route`] and [`Target`] and the glue that calls [`crate::plan`]; not the algorithms.
//! Exploration is deliberately simple (issue 5 allows it): a frontier is a reachable traversable
//! cell with an unknown 4-neighbour inside the ROI, not near one walked to before; the robot
//! explores the nearest (straight line) once the tour is empty, and before that only frontiers
//! near it that make a clearly shorter plan explored now than left for later
//! ([`frontier_before_tour`]).
//! On the way, a frontier with no unknown ground left near it ([`Mission::frontier_open`]) is
//! dropped, as if walked to.

use nalgebra::Point2;

use super::{Mission, TourOrder};
use crate::plan::{
    CellClass, CostField, PlanError, TraversabilityGrid, Uncovered, Viewpoint, astar,
    distance_matrix, first_blocked, nearest_first, plan_tour, plan_tour_from, scan_points, smooth,
};

/// Two viewpoints of one scaffold this close are the same place (a replan after the footprint
/// grew moves them a little). 1 m: under half a view's width at the least scan distance (2 m).
pub(super) const SAME_VIEWPOINT_M: f64 = 1.0;
/// How far planning looks for a cell to start from when the robot stands on one it may not
/// (after a dodge past an obstacle, or where the latest sweep left the ground unseen). 1 m: the
/// robot's footprint and its inflation; farther, the robot is somewhere the grid cannot explain.
pub(super) const ESCAPE_RADIUS_M: f64 = 1.0;
/// A frontier this close to one walked to before is not chosen again. 2 m: the robot saw what
/// there was to see around it.
const EXPLORED_RADIUS_M: f64 = 2.0;
/// A robot on its way to a viewpoint keeps it first unless a fresh tour is shorter by more than
/// this. 3 m, three seconds of walking: replans come every few seconds while scaffolds refine,
/// and tours that differ by less are the same tour reshuffled; turning the robot round for
/// them costs more than they save.
const KEEP_TARGET_SLACK_M: f64 = 3.0;
/// The first leg of a tour is at most this many times the nearest viewpoint's path length
/// (plus [`NEAR_SLACK_M`]). 1.5 with 3 m: the robot may pass over the nearest for one a few
/// metres farther that starts a better tour, never for one across the site.
const NEAR_FACTOR: f64 = 1.5;
const NEAR_SLACK_M: f64 = 3.0;
/// Frontiers this near the robot (straight line) are weighed against the tour before it
/// leaves: one that costs less to visit now than anywhere later in the tour is visited now.
/// 30 m: half the 60 m region, so that a pocket across the region is weighed while the robot
/// is on its side, not only walked to after the tour from wherever the tour ended (15 m left
/// site 4's last two frontiers to legs of about 22 and 55 m after the last scan). Farther frontiers
/// are left to the exploration after the tour, or to the sweeps on the way that often see them.
const LOCAL_FRONTIER_M: f64 = 30.0;
/// Local frontiers weighed are at least this far apart (one per pocket of unknown ground)...
const FRONTIER_SPACING_M: f64 = 5.0;
/// ... and at most this many, nearest first (each is a search on the grid: a headless run
/// took up to a half more wall time than with 6 within 15 m).
const MAX_LOCAL_FRONTIERS: usize = 10;
/// Frontiers are visited before the tour goes on only when that saves at least this much
/// against leaving them for later ([`frontier_before_tour`]). 5 m: the later place is a guess (the
/// frontier may be seen on the way, the tour change), so the saving must be clear.
const FRONTIER_NOW_SAVING_M: f64 = 5.0;

/// A frontier the robot walks to stays worth the walk while unknown ground is left this near
/// it. 1 m: the robot's footprint and inflation; once the sweeps on the way saw the ground
/// behind it, arriving would show nothing new.
const FRONTIER_OPEN_M: f64 = 1.0;

/// Where the robot is walking to.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Target {
    Viewpoint(Viewpoint),
    Goal(Point2<f64>),
    Frontier(Point2<f64>),
}

impl Target {
    /// Where the robot is to stand, map frame.
    pub fn position(&self) -> Point2<f64> {
        match self {
            Target::Viewpoint(v) => v.position_in_map,
            Target::Goal(g) | Target::Frontier(g) => *g,
        }
    }
}

/// A target and the smoothed path to it.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Route {
    pub target: Target,
    /// From the robot's position at planning time to the target, map frame.
    pub path_in_map: Vec<Point2<f64>>,
    /// The robot stood where it may not (too near something) and is stepping out to the
    /// path's second point without turning; the waypoints follow once it is out.
    pub stepping_out: bool,
}

/// The viewpoints still to scan in tour order, and what the plan could not cover.
pub(super) struct TourPlan {
    pub tour: Vec<Viewpoint>,
    pub all: Vec<Viewpoint>,
    pub uncovered: Vec<Uncovered>,
    pub tour_length_m: f64,
    /// A frontier near the robot to explore before the tour goes on: cheaper now, on the way,
    /// than anywhere later (only with [`TourOrder::Planned`]; see [`frontier_before_tour`]).
    pub frontier_first: Option<Point2<f64>>,
}

impl Mission {
    /// The robot's position, map frame.
    pub(super) fn position(&self) -> Option<Point2<f64>> {
        self.pose
            .map(|p| Point2::new(p.translation.x, p.translation.y))
    }

    /// The grid of the current map version, built when the map changed since.
    pub(super) fn ensure_grid(&mut self, robot: Point2<f64>) -> Result<(), PlanError> {
        let fresh = self
            .grid
            .as_ref()
            .is_some_and(|g| g.map_version() == self.map.version());
        if !fresh {
            self.grid = Some(TraversabilityGrid::build(
                &self.map,
                robot,
                &self.config.traversability,
            )?);
            self.grid_built_at = Some(self.now);
        }
        Ok(())
    }

    fn grid_ref(&self) -> Result<&TraversabilityGrid, PlanError> {
        self.grid.as_ref().ok_or(PlanError::NoGround {
            points: self.map.len(),
        })
    }

    /// Viewpoints of the scaffolds to visit (seed 0, Eq. 1 per viewpoint), the ones not scanned
    /// yet ordered over the obstacle-aware distance matrix: by [`near_first_tour`] (or seed 0's
    /// [`nearest_first`] with [`TourOrder::NearestFirst`]). `heading_to`: the
    /// viewpoint the robot is on its way to, kept first unless the fresh tour is shorter by more
    /// than [`KEEP_TARGET_SLACK_M`].
    pub(super) fn tour_plan(
        &self,
        robot: Point2<f64>,
        heading_to: Option<&Viewpoint>,
    ) -> Result<TourPlan, PlanError> {
        let grid = self.grid_ref()?;
        let reachable = grid.reachable_from(robot);
        let scaffolds: Vec<_> = self
            .registry
            .scaffolds()
            .iter()
            .filter(|s| self.to_visit(s))
            .copied()
            .collect();
        let plan = scan_points(&scaffolds, grid, &reachable, &self.config.scan_points)?;
        let todo: Vec<Viewpoint> = plan
            .viewpoints
            .iter()
            .filter(|v| !self.viewpoint_done(v) && !self.viewpoint_skipped(v))
            .copied()
            .collect();
        let field = CostField::new(grid, &self.config.path_cost);
        let mut points: Vec<Point2<f64>> = todo.iter().map(|v| v.position_in_map).collect();
        if self.config.tour_order == TourOrder::NearestFirst {
            let matrix = distance_matrix(&field, robot, &points)?;
            let tour = nearest_first(&matrix);
            return Ok(TourPlan {
                tour: tour.order.iter().map(|&i| todo[i]).collect(),
                all: plan.viewpoints,
                uncovered: plan.uncovered,
                tour_length_m: tour.length_m,
                frontier_first: None,
            });
        }
        // The local frontiers go into the same searches, after the viewpoints.
        let frontiers = if todo.is_empty() || !self.config.frontiers_during_tour {
            Vec::new()
        } else {
            self.local_frontiers(robot)?
        };
        points.extend(&frontiers);
        let all_points = distance_matrix(&field, robot, &points)?;
        let matrix = all_points.leading(todo.len() + 1);
        let mut tour = near_first_tour(&matrix);
        let same = |v: &Viewpoint, h: &Viewpoint| {
            v.scaffold_id == h.scaffold_id
                && (v.position_in_map - h.position_in_map).norm() <= SAME_VIEWPOINT_M
        };
        if let Some(k) = heading_to.and_then(|h| todo.iter().position(|v| same(v, h))) {
            let kept = plan_tour_from(&matrix, k);
            if kept.order.first() == Some(&k)
                && kept.length_m <= tour.length_m + KEEP_TARGET_SLACK_M
            {
                tour = kept;
            }
        }
        let frontier_first =
            frontier_before_tour(&all_points, &tour.order, todo.len()).map(|j| frontiers[j]);
        Ok(TourPlan {
            tour: tour.order.iter().map(|&i| todo[i]).collect(),
            all: plan.viewpoints,
            uncovered: plan.uncovered,
            tour_length_m: tour.length_m,
            frontier_first,
        })
    }

    /// Where planning starts from: the robot's position when the grid lets it stand there, else
    /// the centre of the nearest cell within [`ESCAPE_RADIUS_M`] where it may (the robot steps
    /// out to it first); the robot's position when there is none (planning then says why).
    pub(super) fn plan_origin(&self, robot: Point2<f64>) -> Point2<f64> {
        self.grid
            .as_ref()
            .and_then(|g| g.nearest_traversable(robot, ESCAPE_RADIUS_M))
            .unwrap_or(robot)
    }

    /// The smoothed path from the robot to `goal`: from [`Self::plan_origin`], with the step
    /// out to it first when the robot stands where it may not.
    pub(super) fn path_from_robot(
        &self,
        robot: Point2<f64>,
        goal: Point2<f64>,
    ) -> Result<Vec<Point2<f64>>, PlanError> {
        let origin = self.plan_origin(robot);
        let mut path = self.path_to(origin, goal)?;
        if origin != robot {
            path.insert(0, robot);
        }
        Ok(path)
    }

    /// The smoothed A* path from the robot to `goal`.
    pub(super) fn path_to(
        &self,
        robot: Point2<f64>,
        goal: Point2<f64>,
    ) -> Result<Vec<Point2<f64>>, PlanError> {
        let grid = self.grid_ref()?;
        let field = CostField::new(grid, &self.config.path_cost);
        let path = astar(&field, robot, goal)?;
        Ok(smooth(grid, &path.points_in_map))
    }

    /// Where the rest of the stored route (from the robot, through the waypoints after the
    /// segment nearest to it) is cut by the current grid, if it is.
    pub(super) fn route_blocked(&self, robot: Point2<f64>) -> Option<Point2<f64>> {
        let (grid, route) = (self.grid.as_ref()?, self.route.as_ref()?);
        let path = &route.path_in_map;
        let nearest_segment = (1..path.len())
            .map(|i| (i, distance_to_segment_m(robot, path[i - 1], path[i])))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map_or(path.len(), |(i, _)| i);
        let rest: Vec<Point2<f64>> = std::iter::once(self.plan_origin(robot))
            .chain(path[nearest_segment.min(path.len())..].iter().copied())
            .collect();
        first_blocked(grid, &rest).map(|b| b.cell_in_map)
    }

    /// The nearest reachable frontier not explored before (see the module doc).
    pub(super) fn frontier(&self, robot: Point2<f64>) -> Result<Option<Point2<f64>>, PlanError> {
        Ok(self
            .frontier_cells(robot)?
            .into_iter()
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, p)| p))
    }

    /// Up to [`MAX_LOCAL_FRONTIERS`] frontier cells within [`LOCAL_FRONTIER_M`] of the robot,
    /// nearest first, each at least [`FRONTIER_SPACING_M`] from those before it.
    fn local_frontiers(&self, robot: Point2<f64>) -> Result<Vec<Point2<f64>>, PlanError> {
        let mut near: Vec<(f64, Point2<f64>)> = self
            .frontier_cells(robot)?
            .into_iter()
            .filter(|(d, _)| *d <= LOCAL_FRONTIER_M)
            .collect();
        near.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut chosen: Vec<Point2<f64>> = Vec::new();
        for (_, p) in near {
            if chosen.len() == MAX_LOCAL_FRONTIERS {
                break;
            }
            if chosen.iter().all(|q| (q - p).norm() >= FRONTIER_SPACING_M) {
                chosen.push(p);
            }
        }
        Ok(chosen)
    }

    /// Whether unknown ground is left within [`FRONTIER_OPEN_M`] of `frontier_in_map` on the
    /// current grid (true without a grid, or off it: nothing says it was seen).
    pub(super) fn frontier_open(&self, frontier_in_map: Point2<f64>) -> bool {
        let Some(grid) = self.grid.as_ref() else {
            return true;
        };
        let Some(cell) = grid.cell_of(frontier_in_map) else {
            return true;
        };
        let (col, row) = grid.col_row(cell);
        let reach = (FRONTIER_OPEN_M / grid.cell_m()).ceil() as i64;
        let within = (FRONTIER_OPEN_M / grid.cell_m()).powi(2);
        let (cols, rows) = (grid.cols() as i64, grid.rows() as i64);
        (-reach..=reach).any(|dr| {
            (-reach..=reach).any(|dc| {
                let (c, r) = (col as i64 + dc, row as i64 + dr);
                ((dc * dc + dr * dr) as f64) <= within
                    && (0..cols).contains(&c)
                    && (0..rows).contains(&r)
                    && grid.class((r * cols + c) as usize) == CellClass::Unknown
            })
        })
    }

    /// Every reachable frontier cell not explored before, with its straight-line distance from
    /// the robot (see the module doc).
    fn frontier_cells(&self, robot: Point2<f64>) -> Result<Vec<(f64, Point2<f64>)>, PlanError> {
        let grid = self.grid_ref()?;
        let reachable = grid.reachable_from(robot);
        let (cols, rows) = (grid.cols(), grid.rows());
        let mut cells = Vec::new();
        for (cell, _) in reachable.iter().enumerate().filter(|(_, r)| **r) {
            let (c, r) = grid.col_row(cell);
            let unknown_next = [
                (c + 1 < cols).then(|| cell + 1),
                (c > 0).then(|| cell - 1),
                (r + 1 < rows).then(|| cell + cols),
                (r > 0).then(|| cell - cols),
            ]
            .into_iter()
            .flatten()
            .any(|n| grid.class(n) == CellClass::Unknown);
            if !unknown_next {
                continue;
            }
            let p = grid.center_in_map(cell);
            if !self.config.roi.contains(p.x, p.y)
                || self
                    .explored
                    .iter()
                    .any(|e| (e - p).norm() <= EXPLORED_RADIUS_M)
            {
                continue;
            }
            cells.push(((p - robot).norm(), p));
        }
        Ok(cells)
    }
}

/// Which of the frontiers (nodes `viewpoints + 1 ..` of `matrix`, after the robot and the
/// viewpoints) to explore before the tour's first viewpoint, if any. Whole plans are compared:
/// the tour now and every frontier later ([`frontiers_later_m`]), against a walk over frontiers
/// first (from any one of them on, nearest-neighbour: one, two, ... of them), then the tour,
/// then the frontiers left. The walk that saves the most, at least [`FRONTIER_NOW_SAVING_M`],
/// gives its first frontier. The frontiers left for later are priced together, so that a row
/// of them, which one trip after the tour would sweep, does not look as dear as one trip each
/// (site 8 took six in a row, each cheaper now than its own trip back, and then walked back
/// 29 s to the tour). Seed 0 explores only once every scaffold is scanned, and then walks back
/// across the site to the pockets it left behind.
fn frontier_before_tour(
    matrix: &crate::plan::DistanceMatrix,
    tour: &[usize],
    viewpoints: usize,
) -> Option<usize> {
    let first = *tour.first()? + 1;
    let frontiers: Vec<usize> = (viewpoints + 1..matrix.nodes()).collect();
    let tour_first_m = matrix.get(0, first) + frontiers_later_m(matrix, tour, &frontiers);
    let mut best: Option<(f64, usize)> = None;
    for (j, &start) in frontiers.iter().enumerate() {
        let mut walked_m = matrix.get(0, start);
        if !walked_m.is_finite() {
            continue;
        }
        let mut left: Vec<usize> = frontiers.iter().copied().filter(|&f| f != start).collect();
        let mut at = start;
        loop {
            let plan_m = walked_m + matrix.get(at, first) + frontiers_later_m(matrix, tour, &left);
            let saving = tour_first_m - plan_m;
            if saving >= FRONTIER_NOW_SAVING_M && best.is_none_or(|(s, _)| saving > s) {
                best = Some((saving, j));
            }
            let Some(k) = nearest_of(matrix, at, &left) else {
                break;
            };
            let next = left.swap_remove(k);
            walked_m += matrix.get(at, next);
            at = next;
        }
    }
    best.map(|(_, j)| j)
}

/// What the `frontiers` (matrix nodes) add to the tour (`tour`: viewpoint indices, node
/// `i + 1`) when they are left for later: cheapest insertion, one frontier at a time, between
/// two viewpoints, next to a frontier already placed, or after the last. Frontiers near each
/// other share one trip.
fn frontiers_later_m(
    matrix: &crate::plan::DistanceMatrix,
    tour: &[usize],
    frontiers: &[usize],
) -> f64 {
    let mut placed: Vec<usize> = tour.iter().map(|&i| i + 1).collect();
    if placed.is_empty() {
        return 0.0;
    }
    let mut left = frontiers.to_vec();
    let mut added_m = 0.0;
    loop {
        let mut cheapest: Option<(f64, usize, usize)> = None;
        for (k, &f) in left.iter().enumerate() {
            for at in 0..placed.len() {
                let a = placed[at];
                let cost = match placed.get(at + 1) {
                    Some(&b) => matrix.get(a, f) + matrix.get(f, b) - matrix.get(a, b),
                    None => matrix.get(a, f),
                };
                if cost.is_finite() && cheapest.is_none_or(|(c, _, _)| cost < c) {
                    cheapest = Some((cost, k, at));
                }
            }
        }
        let Some((cost, k, at)) = cheapest else {
            return added_m;
        };
        placed.insert(at + 1, left.swap_remove(k));
        added_m += cost;
    }
}

/// The index in `nodes` of the node nearest `from` by a finite path, if any.
fn nearest_of(matrix: &crate::plan::DistanceMatrix, from: usize, nodes: &[usize]) -> Option<usize> {
    nodes
        .iter()
        .enumerate()
        .filter(|(_, n)| matrix.get(from, **n).is_finite())
        .min_by(|a, b| matrix.get(from, *a.1).total_cmp(&matrix.get(from, *b.1)))
        .map(|(k, _)| k)
}

/// The planner's tour, its first leg short: of the viewpoints about as near as the nearest
/// (path length at most [`NEAR_FACTOR`] times the nearest's plus [`NEAR_SLACK_M`]), the one
/// that starts the shortest tour ([`plan_tour_from`]). A tour that opens with a long leg bets
/// that the rest of it will still be the plan when the robot gets there; online, with
/// scaffolds found and footprints growing as it walks, it rarely is, and seed 0's greedy
/// choice walked less than the free tour on three of the four sites it was measured on.
fn near_first_tour(matrix: &crate::plan::DistanceMatrix) -> crate::plan::Tour {
    let points = matrix.nodes().saturating_sub(1);
    let nearest = (0..points)
        .map(|i| matrix.get(0, i + 1))
        .fold(f64::INFINITY, f64::min);
    if !nearest.is_finite() {
        return plan_tour(matrix);
    }
    let limit = NEAR_FACTOR * nearest + NEAR_SLACK_M;
    (0..points)
        .filter(|&i| matrix.get(0, i + 1) <= limit)
        .map(|i| plan_tour_from(matrix, i))
        .min_by(|a, b| a.length_m.total_cmp(&b.length_m))
        .unwrap_or_else(|| plan_tour(matrix))
}

/// Distance from `p` to the segment `a`-`b`, metres.
fn distance_to_segment_m(p: Point2<f64>, a: Point2<f64>, b: Point2<f64>) -> f64 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 {
        ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + ab * t - p).norm()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::DistanceMatrix;

    /// A symmetric matrix from its upper triangle, row by row (node 0 the robot).
    fn symmetric(nodes: usize, upper: &[f64]) -> DistanceMatrix {
        let mut length_m = vec![0.0; nodes * nodes];
        let mut k = 0;
        for a in 0..nodes {
            for b in a + 1..nodes {
                length_m[a * nodes + b] = upper[k];
                length_m[b * nodes + a] = upper[k];
                k += 1;
            }
        }
        DistanceMatrix::from_lengths(nodes, length_m).expect("sizes agree")
    }

    #[test]
    fn a_frontier_beside_the_robot_and_far_from_the_tour_is_explored_before_leaving() {
        // Robot 0, viewpoint A (node 1) 20 m off, frontier F (node 2) 3 m from the robot and
        // 22 m from A: 5 m more now, 22 m after A.
        let m = symmetric(3, &[20.0, 3.0, 22.0]);
        assert_eq!(frontier_before_tour(&m, &[0], 1), Some(0));
        assert_eq!(m.leading(2).nodes(), 2);
        assert_eq!(m.leading(2).get(0, 1), 20.0);
    }

    /// Straight-line distances between points (the first is the robot).
    fn euclidean(points: &[(f64, f64)]) -> DistanceMatrix {
        let n = points.len();
        let length_m = (0..n * n)
            .map(|k| {
                let ((ax, ay), (bx, by)) = (points[k / n], points[k % n]);
                (ax - bx).hypot(ay - by)
            })
            .collect();
        DistanceMatrix::from_lengths(n, length_m).expect("sizes agree")
    }

    #[test]
    fn a_row_of_frontiers_that_one_trip_after_the_tour_sweeps_waits_for_it() {
        // The robot at the origin; the tour goes 15 m south to A, then 25 m east to B. Frontiers
        // in a row 4 m north, from x = 4 m to 24 m, 5 m apart.
        let robot_and_tour = [(0.0, 0.0), (0.0, -15.0), (25.0, -15.0)];
        let row = [
            (4.0, 4.0),
            (9.0, 4.0),
            (14.0, 4.0),
            (19.0, 4.0),
            (24.0, 4.0),
        ];
        // The first alone: 10.1 m more now, 22.7 m later (between A and B): it goes first.
        let alone = euclidean(&[&robot_and_tour[..], &row[..1]].concat());
        assert_eq!(frontier_before_tour(&alone, &[0, 1], 2), Some(0));
        // The whole row: one walk from B sweeps it (39 m), and no walk over part of it now
        // comes out 5 m shorter. Each on its own looked 12.7 m cheaper now.
        let whole = euclidean(&[&robot_and_tour[..], &row[..]].concat());
        assert_eq!(frontier_before_tour(&whole, &[0, 1], 2), None);
        assert!((frontiers_later_m(&whole, &[0, 1], &[3, 4, 5, 6, 7]) - 39.0).abs() < 0.1);
        // A row the tour goes away from is walked now: west of the robot, the tour east.
        let away = euclidean(&[
            (0.0, 0.0),
            (10.0, 0.0),
            (10.0, 20.0),
            (-5.0, 0.0),
            (-10.0, 0.0),
            (-15.0, 0.0),
        ]);
        assert_eq!(frontier_before_tour(&away, &[0, 1], 2), Some(0));
    }

    #[test]
    fn a_frontier_on_the_tours_way_or_saving_little_waits_for_the_tour() {
        // Viewpoints A (10 m) and B (20 m, 10 m past A); F 14 m off, 2 m from B: on the way.
        let on_the_way = symmetric(4, &[10.0, 20.0, 14.0, 10.0, 9.0, 2.0]);
        assert_eq!(frontier_before_tour(&on_the_way, &[0, 1], 2), None);
        // A (10 m), B (10 m past A); F 5 m off and 8 m from both: 3 m more now, 6 m between
        // A and B; a 3 m saving is no reason to change the plan.
        let little = symmetric(4, &[10.0, 20.0, 5.0, 10.0, 8.0, 8.0]);
        assert_eq!(frontier_before_tour(&little, &[0, 1], 2), None);
        // The same F 9 m from B: its best place later costs 7 m, a 4 m saving; it waits.
        let still = symmetric(4, &[10.0, 20.0, 5.0, 10.0, 8.0, 9.0]);
        assert_eq!(frontier_before_tour(&still, &[0, 1], 2), None);
        // F 14 m from A and from B: 9 m more now, 14 m at best later (after B): a 5 m saving
        // is enough.
        let behind = symmetric(4, &[10.0, 20.0, 5.0, 10.0, 14.0, 14.0]);
        assert_eq!(frontier_before_tour(&behind, &[0, 1], 2), Some(0));
        // Unreachable frontiers and empty tours give nothing.
        let unreachable = symmetric(3, &[20.0, f64::INFINITY, f64::INFINITY]);
        assert_eq!(frontier_before_tour(&unreachable, &[0], 1), None);
        assert_eq!(frontier_before_tour(&little, &[], 2), None);
    }
}
