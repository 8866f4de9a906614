//! Scaffolds: the registry of what has been found, how far to stand to scan it, its points.
//!
//! Owns [`Scaffold`] and its [`Status`], the [`Registry`] that turns per-frame detections into
//! de-duplicated scaffolds (seed 0, 2.3: a detection is new only when farther than a threshold from
//! every known one; max height = highest height pixel inside the box), the operator's status
//! changes, the scan distance (seed 0, Eq. 1), and the extraction of a scaffold's points from a
//! map. Does not own detection (`detect`), the BEV or the map (it reads them through
//! [`HeightField`] and plain point slices), nor the planner that visits scaffolds (`plan`).

mod extract;
mod geometry;
mod registry;
mod scan_distance;

pub use extract::{ExtractRegion, extract_from_cloud, extract_points};
pub use geometry::{axis_difference_rad, canonical, gap_m};
pub use registry::{Registry, RegistryChange, RegistryError, RegistryParams, StatusChange};
pub use scan_distance::{ScanDistanceError, ScanDistanceParams, scan_distance_m};

use crate::detect::{Detection, DetectionClass};
use crate::types::{Footprint, Time};

/// Where a scaffold stands in the inspector's and the planner's eyes.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Found by the detector, no decision yet (pending).
    Detected,
    /// The inspector confirmed it: to be scanned.
    Approved,
    /// The inspector said it is not a scaffold: never visited, never re-created.
    Rejected,
    /// The robot has scanned it.
    Scanned,
}

/// One scaffold as the registry knows it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Scaffold {
    /// Given in order of creation from 1, never reused (an id merged away is retired).
    pub id: u32,
    /// Map frame, canonical: `length_m >= depth_m`, yaw of the long axis in (-pi/2, pi/2].
    pub footprint: Footprint,
    /// Highest height above ground inside the footprint seen so far, metres.
    pub height_m: f64,
    pub status: Status,
    /// Detections folded into it.
    pub observations: u32,
    pub first_seen: Time,
    pub last_seen: Time,
    /// The best score of its detections.
    pub score: f32,
}

impl Scaffold {
    /// The scaffold as a detection (to score a registry with `metrics`).
    pub fn as_detection(&self) -> Detection {
        Detection {
            footprint: self.footprint,
            score: self.score,
            class: DetectionClass::Scaffold,
            height_m: Some(self.height_m),
        }
    }
}

/// Heights above ground over the map: what the registry reads a scaffold's height from. The BEV's
/// height plane implements it; so does any `Fn(&Footprint) -> Option<f64>`.
pub trait HeightField {
    /// The highest height above ground (metres) of the cells inside `footprint`, or None when no
    /// cell inside holds a height.
    fn max_height_in(&self, footprint: &Footprint) -> Option<f64>;
}

impl<F: Fn(&Footprint) -> Option<f64>> HeightField for F {
    fn max_height_in(&self, footprint: &Footprint) -> Option<f64> {
        self(footprint)
    }
}
