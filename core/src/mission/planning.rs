//! The mission's use of `plan`: the grid of the current map, the tour over the viewpoints still
//! to scan, the path to a target, and the nearest frontier to explore.
//!
//! Owns [`Route`] and [`Target`] and the glue that calls [`crate::plan`]; not the algorithms.
//! Exploration is deliberately simple (issue 5 allows it): the frontier is the nearest (by
//! straight line) reachable traversable cell with an unknown 4-neighbour inside the ROI, not one
//! walked to before.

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
const ESCAPE_RADIUS_M: f64 = 1.0;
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
}

/// The viewpoints still to scan in tour order, and what the plan could not cover.
pub(super) struct TourPlan {
    pub tour: Vec<Viewpoint>,
    pub all: Vec<Viewpoint>,
    pub uncovered: Vec<Uncovered>,
    pub tour_length_m: f64,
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
        let points: Vec<Point2<f64>> = todo.iter().map(|v| v.position_in_map).collect();
        let matrix = distance_matrix(&field, robot, &points)?;
        if self.config.tour_order == TourOrder::NearestFirst {
            let tour = nearest_first(&matrix);
            return Ok(TourPlan {
                tour: tour.order.iter().map(|&i| todo[i]).collect(),
                all: plan.viewpoints,
                uncovered: plan.uncovered,
                tour_length_m: tour.length_m,
            });
        }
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
        Ok(TourPlan {
            tour: tour.order.iter().map(|&i| todo[i]).collect(),
            all: plan.viewpoints,
            uncovered: plan.uncovered,
            tour_length_m: tour.length_m,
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
        let grid = self.grid_ref()?;
        let reachable = grid.reachable_from(robot);
        let (cols, rows) = (grid.cols(), grid.rows());
        let mut best: Option<(f64, Point2<f64>)> = None;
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
            let d = (p - robot).norm();
            if best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, p));
            }
        }
        Ok(best.map(|(_, p)| p))
    }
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
