//! Settings of a mission, with their defaults and the reason for each.
//!
//! Owns [`MissionConfig`] and [`MissionRoi`]. The map, BEV, grid and viewpoint settings are the
//! owning modules' own (`map`, `bev`, `plan`); this file only picks the region they cover.

use serde::{Deserialize, Serialize};

use crate::bev::{BevConfig, BevRegion};
use crate::map::{MapConfig, MapRoi};
use crate::plan::{PathCostParams, ScanPointParams, TraversabilityParams};
use crate::scaffold::RegistryParams;

/// The region of interest: an axis-aligned rectangle of the map frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MissionRoi {
    pub center_x_m: f64,
    pub center_y_m: f64,
    pub size_x_m: f64,
    pub size_y_m: f64,
}

impl Default for MissionRoi {
    /// 30 m x 30 m around the start (the map origin), as in seed 0.
    fn default() -> Self {
        Self {
            center_x_m: 0.0,
            center_y_m: 0.0,
            size_x_m: 30.0,
            size_y_m: 30.0,
        }
    }
}

impl MissionRoi {
    /// Whether map (x, y) lies in the rectangle (bounds included).
    pub fn contains(&self, x_m: f64, y_m: f64) -> bool {
        (x_m - self.center_x_m).abs() <= 0.5 * self.size_x_m
            && (y_m - self.center_y_m).abs() <= 0.5 * self.size_y_m
    }
}

/// In which order the mission visits the viewpoints it knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TourOrder {
    /// [`crate::plan::plan_tour`]: nearest neighbour, 2-opt, or-opt (never longer than seed 0's).
    Planned,
    /// Seed 0's: the nearest viewpoint by path, each time ([`crate::plan::nearest_first`]). The
    /// baseline `sitescan run` measures against.
    NearestFirst,
}

/// Settings of a [`super::Mission`]. Missing keys take the defaults (`#[serde(default)]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MissionConfig {
    /// Where the mission maps, detects, explores and scans. Default: seed 0's 30 m x 30 m.
    pub roi: MissionRoi,
    /// Run the detector once this much new surface (new voxels x voxel area) entered the map.
    /// 25 m^2: a scaffold face of 5 m x 5 m, so a new scaffold is looked for as soon as one face
    /// of it is in.
    pub detect_new_area_m2: f64,
    /// ... or once this long passed since the last run and the map changed. 1 s: the BEV of the
    /// 30 m region and a detector on it take tens of milliseconds; a walking robot moves 1 m.
    pub detect_period_s: f64,
    /// Visit detected scaffolds before an inspector approved them (seed 0's behaviour); false:
    /// only approved ones are visited, detected ones wait.
    pub visit_unapproved: bool,
    /// Map the whole region before the first scan: frontiers until none is reachable, then the
    /// tour over every scaffold found, planned knowing them and their whole footprints (no
    /// walking back to one found late or grown since). Default false, seed 0's Fig. 6 (each
    /// scaffold as soon as it is known): on sites 0 and 1 the survey alone walked 220-240 m,
    /// about 70 % of a whole interleaved mission there, before the first scans.
    pub survey_first: bool,
    /// The order of visits. Default [`TourOrder::Planned`].
    pub tour_order: TourOrder,
    /// With [`TourOrder::Planned`], explore a frontier near the robot before the tour goes on
    /// when that makes the whole plan clearly shorter (`planning::frontier_before_tour`).
    /// False: frontiers wait until the tour is empty, as in seed 0.
    pub frontiers_during_tour: bool,
    /// Length of the scanning motion (seed 0: 10 s of roll and pitch).
    pub scan_duration_s: f64,
    /// The robot has arrived when its latest pose is this close to the target. 0.3 m: under the
    /// slack the viewpoints' 20 % overlap leaves along a face, over a dog's tracking error.
    pub arrival_tolerance_m: f64,
    /// While walking, look for a blocked path on a fresh grid at most this often. 1 s: the
    /// robot walks 1 m, well inside the 3 m of map ahead of it that one sweep fills; a grid
    /// reads the whole map, and the map changes with every sweep.
    pub blocked_check_period_s: f64,
    /// A route with no progress (0.3 m) for this long is planned again. 8 s: a dog turns on the
    /// spot in 3 s; eight seconds standing means the base refused to go on.
    pub stall_timeout_s: f64,
    /// Stalls on one target after which it is given up (viewpoint skipped, frontier explored,
    /// goal dropped). 1: one fresh plan from where the robot stands, then move on.
    pub stall_retries: u32,
    /// Teleop dead-man: with no twist for this long the robot is stopped. 0.5 s (issue 5).
    pub deadman_s: f64,
    /// Whether `Resume` may leave an emergency stop. Default false: after an e-stop a person
    /// walks to the robot; a click on a laptop must not start it again. A new mission is the way
    /// out.
    pub allow_resume_after_emergency_stop: bool,
    pub registry: RegistryParams,
    pub traversability: TraversabilityParams,
    pub path_cost: PathCostParams,
    pub scan_points: ScanPointParams,
}

impl Default for MissionConfig {
    fn default() -> Self {
        Self {
            roi: MissionRoi::default(),
            detect_new_area_m2: 25.0,
            detect_period_s: 1.0,
            visit_unapproved: true,
            survey_first: false,
            tour_order: TourOrder::Planned,
            frontiers_during_tour: true,
            scan_duration_s: 10.0,
            arrival_tolerance_m: 0.3,
            blocked_check_period_s: 1.0,
            stall_timeout_s: 8.0,
            stall_retries: 1,
            deadman_s: 0.5,
            allow_resume_after_emergency_stop: false,
            registry: RegistryParams::default(),
            traversability: TraversabilityParams::default(),
            path_cost: PathCostParams::default(),
            scan_points: ScanPointParams::default(),
        }
    }
}

impl MissionConfig {
    /// The map's settings: default voxels, cropped to the ROI from 5 m below to 30 m above the
    /// start (a ten-storey scaffold fits, a crane boom does not).
    pub fn map_config(&self) -> MapConfig {
        let r = &self.roi;
        MapConfig {
            roi: Some(MapRoi::around(
                r.center_x_m,
                r.center_y_m,
                r.size_x_m,
                r.size_y_m,
                -5.0,
                30.0,
            )),
            ..MapConfig::default()
        }
    }

    /// The BEV's settings: default pixels over the ROI.
    pub fn bev_config(&self) -> BevConfig {
        let r = &self.roi;
        BevConfig {
            region: BevRegion {
                center_x_m: r.center_x_m,
                center_y_m: r.center_y_m,
                size_x_m: r.size_x_m,
                size_y_m: r.size_y_m,
            },
            ..BevConfig::default()
        }
    }
}
