//! Bird's-eye-view projection of the registered map (seed 0, 2.2): per-pixel height, density
//! and intensity planes, pixel <-> map transforms, and images of them.
//!
//! Owns [`BevGrid`] (the geometry), [`Bev`] (the planes, updated incrementally from
//! [`crate::map::VoxelMap::changes_since`]), [`BevConfig`] and the 8-bit images ([`Image8`]).
//! Does not own the map or its ground estimate (`map`), detection on the images (`detect`),
//! nor drawing on screen (the app).
//!
//! The planes, per pixel, over the points of the map (one per 5 cm voxel) that fall in it:
//!
//! - **height**: the max z is stored; the height above ground is computed when the plane is
//!   read, from the map's [`crate::map::GroundGrid`], so a better ground estimate later needs
//!   no re-projection;
//! - **density**: `min(1, ln(N + 1) / ln 64)` (Complex-YOLO), N = map points (voxels) in the
//!   pixel, not raw hits, so a robot standing still does not saturate it; with 5 cm voxels N
//!   reaches 63 with about 3 m of vertical surface in the pixel;
//! - **intensity**: the max intensity of the pixel's voxels (each voxel keeps the max of its
//!   hits). The max, as DESIGN.md says, rather than Complex-YOLO's top point's intensity: it
//!   is the brightest return seen there (steel tubes, sheeting), and it only rises, which keeps
//!   the incremental update exact.
//!
//! The region is fixed: by default 30 m x 30 m centred on the map origin, which is where the
//! robot starts in LIO-SAM's (and our) map frame, as in the paper. It does not grow with the
//! map: pixel coordinates (detections, registry boxes, textures) stay valid, and the planes
//! never shift. A mission that leaves the region makes a new [`Bev`] over another region and
//! [`Bev::project`]s the whole map into it (a few ms per million points, see BENCHMARKS.md).

mod grid;
mod image;
mod planes;

#[cfg(test)]
mod tests;

pub use grid::{BevGrid, PixelRect};
pub use image::{BevPlane, Image8, PixelFormat};
pub use planes::{Bev, BevUpdate, TILE_PX};

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

/// Complex-YOLO's density of a pixel holding `n` points: `min(1, ln(n + 1) / ln 64)`.
#[inline]
pub fn density_of_count(n: u32) -> f32 {
    ((n as f32 + 1.0).ln() / 64f32.ln()).min(1.0)
}

/// Settings of a BEV. Missing keys take the defaults (`#[serde(default)]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct BevConfig {
    /// Pixel edge. Default 0.05 m, the paper's: a scaffold bay (~2 m) is 40 px, a tube 1 px.
    pub resolution_m: f64,
    pub region: BevRegion,
    pub scale: BevScale,
}

impl Default for BevConfig {
    fn default() -> Self {
        Self {
            resolution_m: 0.05,
            region: BevRegion::default(),
            scale: BevScale::default(),
        }
    }
}

impl BevConfig {
    /// The grid of this config: the region, rounded up to whole pixels.
    pub fn grid(&self) -> Result<BevGrid, BevError> {
        let r = &self.region;
        BevGrid::centered(
            r.center_x_m,
            r.center_y_m,
            r.size_x_m,
            r.size_y_m,
            self.resolution_m,
        )
    }
}

/// The map-frame rectangle a BEV covers.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct BevRegion {
    pub center_x_m: f64,
    pub center_y_m: f64,
    pub size_x_m: f64,
    pub size_y_m: f64,
}

impl Default for BevRegion {
    /// 30 m x 30 m around the start (the map origin), as in the paper.
    fn default() -> Self {
        Self {
            center_x_m: 0.0,
            center_y_m: 0.0,
            size_x_m: 30.0,
            size_y_m: 30.0,
        }
    }
}

/// How planes map to 8-bit image values (full scale = 255).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct BevScale {
    /// Height above ground at full scale. Default 10 m: a four-lift scaffold; taller clips.
    pub max_height_m: f32,
    /// Intensity at full scale. Default 1000: the simulated OS1's signal range.
    pub max_intensity: f32,
}

impl Default for BevScale {
    fn default() -> Self {
        Self {
            max_height_m: 10.0,
            max_intensity: 1000.0,
        }
    }
}

/// What went wrong making, updating or writing a BEV.
#[derive(Debug, thiserror::Error)]
pub enum BevError {
    /// A grid setting is out of range.
    #[error("BEV grid: {field} = {value} is invalid: {reason}")]
    InvalidGrid {
        field: &'static str,
        value: f64,
        reason: &'static str,
    },
    /// The map is behind the BEV: it is not the map the BEV was made from.
    #[error("BEV is at map version {bev_version} but the map is at {map_version}: another map?")]
    MapBehind { bev_version: u64, map_version: u64 },
    /// The PNG file could not be created.
    #[error("BEV image {}: cannot create the file: {source}", path.display())]
    CreatePng {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The PNG could not be encoded or written.
    #[error("BEV image {}: cannot write the PNG: {source}", path.display())]
    WritePng {
        path: PathBuf,
        source: png::EncodingError,
    },
}
