//! The registered 3D map: scans already in the map frame, merged into one growing cloud.
//!
//! Owns [`VoxelMap`] (a voxel hash that keeps one representative point per voxel, with an
//! optional region-of-interest crop; the hash is [`VoxelIndex`], keyed by 4 x 4 x 4-voxel
//! bricks), its append-only chunked point store with a version and [`MapChanges`] (what a GPU
//! renderer or the BEV must catch up on), and the coarse ground height estimate
//! [`GroundGrid`]. Its settings are [`MapConfig`].
//!
//! Does not own registration (scans come registered, from LIO-SAM's `cloud_registered_raw` or
//! from `odometry`), the bird's-eye view (`bev`) or drawing. The 2D occupancy grid and the map
//! from 3D by height band, which DESIGN.md also puts in `map`, are not written yet.
//!
//! Why one point per voxel, and which: a robot that stands still for a 10 s scanning motion sends
//! 100 scans of the same surfaces; the map must not grow with dwell time, and a renderer must not
//! redraw what it already has. The *first* point that falls in a voxel stays (its position never
//! changes afterwards, so a chunk uploaded to the GPU stays valid); later points only raise the
//! voxel's hit count and its max intensity (the BEV's intensity plane is the max intensity, see
//! `bev`). Points are not averaged: an average would move uploaded points and blur thin tubes.

mod bricks;
mod config;
mod ground;
mod hash;
mod store;
mod voxel;

#[cfg(test)]
mod tests;
#[cfg(test)]
pub(crate) mod testscans;

pub use bricks::VoxelIndex;
pub use config::{GroundConfig, MapConfig, MapRoi};
pub use ground::{GroundGrid, GroundRaster};
pub use hash::{GridBuildHasher, GridHasher};
pub use store::{CHUNK_POINTS, MapChanges, MapChunk, VoxelStats};
pub use voxel::{InsertStats, VoxelKey, VoxelMap};

use crate::types::PointCloudError;

/// What went wrong building or feeding a map.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MapError {
    /// A setting of [`MapConfig`] is out of range.
    #[error("map config: {field} = {value} is invalid: {reason}")]
    InvalidConfig {
        field: &'static str,
        value: f64,
        reason: &'static str,
    },
    /// A scan is in another frame than the scans before it.
    #[error("scan stamped {stamp} is in frame {got:?}, but the map is in frame {expected:?}")]
    FrameMismatch {
        stamp: crate::types::Time,
        expected: String,
        got: String,
    },
    /// A scan's arrays disagree in length.
    #[error("scan stamped {stamp}: {source}")]
    BadCloud {
        stamp: crate::types::Time,
        source: PointCloudError,
    },
    /// The store indexes points with `u32`; this scan would overflow it.
    #[error(
        "map is full: {points} points stored, a scan of {scan_points} more could overflow u32 indices"
    )]
    Full { points: usize, scan_points: usize },
    /// [`VoxelMap::changes_since`] was asked about a version the map has not reached (the
    /// caller holds another map's version).
    #[error("changes since version {asked} asked of a map at version {current}")]
    FutureVersion { asked: u64, current: u64 },
}
