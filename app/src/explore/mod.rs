//! Seed 1's closed loop in the simulator (`sitescan explore` and the workstation's floor plan):
//! the UGV explores a simulated indoor building on its own, then the drone's path is planned on
//! the map it made.
//!
//! Owns the runs over seeds (`sitescan explore`), the building from a seed, the arguments and
//! the report's keys ([`ExploreReport`]). The stepped loop is [`ExploreSession`] (`session.rs`):
//! the simulator in 0.1 s slices, scans into the mapper, a planning round of the explorer every
//! 1.5 s or when a goal is reached, the goal as waypoints to the base; then the drone's path
//! from the start to the farthest place the drone can reach, and the checks against the
//! building's truth (`truth.rs`: explored fraction, Hausdorff distance of the map's walls to the
//! true ones, the drone's clearance to the true obstacles). The algorithms are
//! `sitescan_core::plan`.
//!
//! Mapping ([`Mapping`]): from the simulator's true poses (`"true_pose"`, `ate_rmse_m` null),
//! or with Hector SLAM in the loop (`"hector"`): each scan is corrected for the motion during
//! it and matched with the wheel odometry as the prior, inserted at the SLAM's pose (moved
//! along the odometry within the scan), the planner runs on that map from the SLAM's pose, and
//! the base follows the goal as the SLAM sees it. A SLAM map is checked against the truth after
//! the rigid alignment of its trajectory (the ATE's). The robot's planner reads only the map
//! and the pose the mapping gives, never the simulator's world.

mod session;
mod slam_record;
mod truth;

pub use session::{ExploreSession, ExploreView};

use anyhow::Context;
use rayon::prelude::*;
use serde::Serialize;
use sitescan_core::sim::{IndoorConfig, IndoorSite};

/// The bar on the Hausdorff distance; walls farther apart than this are marked in the picture.
pub const WALL_TOLERANCE_M: f64 = 0.10;

/// What to run.
#[derive(Debug, Clone)]
pub struct ExploreArgs {
    pub sites: std::ops::Range<u64>,
    pub small: bool,
    pub max_duration_s: f64,
    /// Where to draw each site's map (`OUT.png`, or `OUT-SEED.png` for a range of sites).
    pub map_png: Option<std::path::PathBuf>,
    pub mapping: Mapping,
}

/// Where the poses the map is made with come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mapping {
    /// The simulator's true poses: the map measures the laser model and the mapper alone.
    TruePose,
    /// Hector SLAM (`core::slam2d::HectorSlam`) on the scans, with the wheel odometry as its
    /// prior and to correct each scan for the motion during it: the map, the planner and the
    /// robot's goals live in the SLAM's frame.
    Hector,
}

impl Mapping {
    pub fn name(self) -> &'static str {
        match self {
            Mapping::TruePose => "true_pose",
            Mapping::Hector => "hector",
        }
    }
}

/// Explored area at one time.
#[derive(Debug, Clone, Serialize)]
pub struct Sample {
    pub t_s: f64,
    pub free_area_m2: f64,
    pub explored_fraction: f64,
}

/// One site's run.
#[derive(Debug, Clone, Serialize)]
pub struct ExploreReport {
    pub site: u64,
    /// `true_pose` (the simulator's true poses) or `hector` (Hector SLAM in the loop).
    pub mapping: &'static str,
    pub explored_fraction: f64,
    pub hausdorff_m: f64,
    /// Directed: the farthest map wall cell (an occupied cell bordering free space) from a
    /// true wall, and the farthest true wall cell from an occupied map cell (see
    /// `wall_distances`).
    pub hausdorff_map_to_truth_m: f64,
    pub hausdorff_truth_to_map_m: f64,
    /// The farthest true wall cell from a map wall cell (the stricter measure reported as
    /// `hausdorff_truth_to_map_m` until 2026-12-24).
    pub hausdorff_truth_to_map_faces_m: f64,
    /// The same with every occupied map cell, also those inside walls (see `wall_distances`).
    pub hausdorff_all_occupied_m: f64,
    /// 95th percentile of both directed distances together.
    pub wall_distance_p95_m: f64,
    pub ate_rmse_m: Option<f64>,
    /// With SLAM: the keyframe graph that refined HectorSlam's trajectory before the map was
    /// drawn again (`core::slam2d::keyframes`), and HectorSlam's own ATE.
    pub keyframe_graph: Option<KeyframeGraphReport>,
    pub duration_s: f64,
    pub collisions: u64,
    pub walked_m: f64,
    /// `no_reachable_frontier`, `time_limit` or `stuck`.
    pub stop_reason: &'static str,
    pub unreachable_frontiers: usize,
    pub planning_rounds: usize,
    pub reference_free_area_m2: f64,
    pub explored_over_time: Vec<Sample>,
    pub uav_safety_radius_m: f64,
    pub uav_start: [f64; 2],
    pub uav_goal: [f64; 2],
    pub uav_path_m: Option<f64>,
    pub uav_min_clearance_m: Option<f64>,
    /// The path's least distance to the building's true obstacles at the laser's height.
    pub uav_min_true_clearance_m: Option<f64>,
    pub uav_waypoints: Vec<[f64; 2]>,
    pub uav_error: Option<String>,
    pub roadmap_nodes: usize,
    pub roadmap_edges: usize,
    pub seconds: f64,
}

/// What the keyframe graph did (see [`ExploreReport::keyframe_graph`]).
#[derive(Debug, Clone, Serialize)]
pub struct KeyframeGraphReport {
    pub keyframes: usize,
    /// ICP matches kept as constraints, and rejected (little overlap, or far off HectorSlam's).
    pub matches: usize,
    pub rejected: usize,
    /// HectorSlam's trajectory error before the refinement (`ate_rmse_m` is after).
    pub front_end_ate_rmse_m: Option<f64>,
}

/// Runs every site (in parallel, one per core).
pub fn run(args: &ExploreArgs) -> anyhow::Result<Vec<ExploreReport>> {
    let config = if args.small {
        IndoorConfig::small()
    } else {
        IndoorConfig::default()
    };
    args.sites
        .clone()
        .into_par_iter()
        .map(|seed| {
            let picture = args.map_png.as_ref().map(|out| {
                if args.sites.end - args.sites.start == 1 {
                    out.clone()
                } else {
                    let stem = out.file_stem().unwrap_or_default().to_string_lossy();
                    out.with_file_name(format!("{stem}-{seed}.png"))
                }
            });
            explore_site(
                seed,
                &config,
                args.max_duration_s,
                args.mapping,
                picture.as_deref(),
            )
        })
        .collect()
}

fn explore_site(
    seed: u64,
    config: &IndoorConfig,
    max_duration_s: f64,
    mapping: Mapping,
    map_png: Option<&std::path::Path>,
) -> anyhow::Result<ExploreReport> {
    let indoor = building(seed, config)?;
    let mut session = ExploreSession::new(&indoor, seed, max_duration_s, mapping);
    while session.advance() {}
    session.finish(map_png)
}

/// The building of a seed.
pub fn building(seed: u64, config: &IndoorConfig) -> anyhow::Result<IndoorSite> {
    IndoorSite::generate(seed, config)
        .map_err(anyhow::Error::msg)
        .with_context(|| format!("indoor site {seed}"))
}
