//! Planning on the robot's own registered map: where the robot can walk, how it gets there,
//! in which order it visits the scan points, and where it stands to scan a scaffold.
//!
//! Owns, one method per file: the 2D traversability grid built from the registered
//! [`crate::map::VoxelMap`] and its ground estimate ([`TraversabilityGrid`]: height band, step
//! height, unknown space, clearance by an exact Euclidean distance transform), A* with a
//! clearance cost ([`astar`]), line-of-sight smoothing ([`smooth`]), the check of a stored path
//! against an updated grid ([`first_blocked`]), the tour order over scan points (nearest
//! neighbour + 2-opt + or-opt, and seed 0's nearest-first baseline: [`plan_tour`],
//! [`nearest_first`]) and the scan viewpoints of a scaffold (seed 0, Eq. 1 per viewpoint,
//! several per long or tall scaffold: [`scan_points`]).
//!
//! Seed 0's planner (Fig. 6) goes to the nearest scaffold along a straight line and stops at
//! the scan distance; its authors name what it lacks: obstacle avoidance, path optimisation and
//! general scan planning. This module is the answer to the three.
//!
//! Seed 1's pieces live in their own modules: [`brushfire`] (distance to the nearest obstacle
//! and which one), [`voronoi`] (the generalized Voronoi diagram, its roadmap graph and the
//! drone's path of greatest clearance) and [`explore`] (RRT frontier exploration).
//!
//! Does not own the mission state machine (`mission`, Fig. 6 itself), following a path (the
//! robot base), and it never reads the simulator's world: everything comes from the map the
//! robot registered.

mod astar;
pub mod brushfire;
mod clearance;
mod cost;
pub mod explore;
mod replan;
mod scan_points;
mod sight;
mod smooth;
mod tour;
mod traversability;
pub mod voronoi;

#[cfg(test)]
mod tests;

pub use astar::{GridPath, astar};
pub use clearance::distance_transform_m;
pub use cost::{CostField, PathCostParams};
pub use replan::{Blocked, first_blocked};
pub use scan_points::{
    Face, ScanPlan, ScanPointParams, Uncovered, UncoveredReason, Viewpoint, scan_points,
};
pub use sight::Columns;
pub use smooth::{segment_is_clear, smooth};
pub use tour::{DistanceMatrix, Tour, distance_matrix, nearest_first, plan_tour, plan_tour_from};
pub use traversability::{CellClass, TraversabilityGrid, TraversabilityParams, UnknownPolicy};

use nalgebra::Point2;

/// What went wrong planning.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// A setting is out of range.
    #[error("plan config: {field} = {value} is invalid: {reason}")]
    InvalidConfig {
        field: &'static str,
        value: f64,
        reason: &'static str,
    },
    /// The map holds no ground estimate yet (no scan came, or none saw the ground).
    #[error("traversability: the map has no ground estimate yet ({points} points)")]
    NoGround { points: usize },
    /// The grid would be too large to hold.
    #[error("traversability: a grid of {cols} x {rows} cells is too large")]
    GridTooLarge { cols: usize, rows: usize },
    /// A point lies outside the grid.
    #[error("{what} ({x_m:.2}, {y_m:.2}) m lies outside the grid")]
    OutsideGrid {
        what: &'static str,
        x_m: f64,
        y_m: f64,
    },
    /// The robot cannot stand at a point (obstacle, too little clearance, or forbidden unknown).
    #[error(
        "{what} ({x_m:.2}, {y_m:.2}) m is not traversable ({class:?}, clearance {clearance_m:.2} m)"
    )]
    NotTraversable {
        what: &'static str,
        x_m: f64,
        y_m: f64,
        class: CellClass,
        clearance_m: f32,
    },
    /// A scaffold's scan distance (seed 0, Eq. 1) cannot be computed.
    #[error("scaffold {id}: {source}")]
    ScanDistance {
        id: u32,
        source: crate::scaffold::ScanDistanceError,
    },
    /// No path joins start and goal in the grid.
    #[error("no path from ({:.2}, {:.2}) m to ({:.2}, {:.2}) m", start_in_map.x, start_in_map.y, goal_in_map.x, goal_in_map.y)]
    NoPath {
        start_in_map: Point2<f64>,
        goal_in_map: Point2<f64>,
    },
}
