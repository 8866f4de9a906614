//! Settings of the map and of its ground estimate, with their defaults and the reason for each.
//!
//! Owns [`MapConfig`], [`MapRoi`] and [`GroundConfig`] and their validation; not the algorithms
//! that read them (`voxel`, `ground`).

use serde::{Deserialize, Serialize};

use super::MapError;

/// Settings of a [`super::VoxelMap`]. Missing keys take the defaults (`#[serde(default)]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MapConfig {
    /// Edge of a voxel. Default 0.05 m: the BEV's pixel size (one voxel column per pixel), fine
    /// enough that a 48 mm scaffold tube keeps its place, and about twice the OS1's range noise,
    /// so finer voxels would mostly store noise.
    pub voxel_size_m: f64,
    /// Only points inside this box (map frame) go into the map; the others are counted in
    /// [`super::InsertStats::outside_roi`]. None: everything goes in.
    pub roi: Option<MapRoi>,
    pub ground: GroundConfig,
}

impl Default for MapConfig {
    fn default() -> Self {
        Self {
            voxel_size_m: 0.05,
            roi: None,
            ground: GroundConfig::default(),
        }
    }
}

/// An axis-aligned box in the map frame, bounds included.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MapRoi {
    pub min_m: [f64; 3],
    pub max_m: [f64; 3],
}

impl MapRoi {
    /// The box of `size_x_m` x `size_y_m` centred on (x, y), from `min_z_m` to `max_z_m`.
    pub fn around(
        center_x_m: f64,
        center_y_m: f64,
        size_x_m: f64,
        size_y_m: f64,
        min_z_m: f64,
        max_z_m: f64,
    ) -> MapRoi {
        MapRoi {
            min_m: [
                center_x_m - 0.5 * size_x_m,
                center_y_m - 0.5 * size_y_m,
                min_z_m,
            ],
            max_m: [
                center_x_m + 0.5 * size_x_m,
                center_y_m + 0.5 * size_y_m,
                max_z_m,
            ],
        }
    }

    /// Whether a point in the map frame lies in the box (bounds included).
    pub fn contains(&self, point_in_map: &[f32; 3]) -> bool {
        (0..3).all(|i| {
            let v = f64::from(point_in_map[i]);
            v >= self.min_m[i] && v <= self.max_m[i]
        })
    }
}

/// Settings of the ground estimate ([`super::GroundGrid`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct GroundConfig {
    /// Edge of a ground cell. Default 1 m: the ground of a site bends over metres, and a
    /// 1 m cell next to a scaffold, a wall or a container still sees ground beside it.
    pub cell_size_m: f64,
    /// A cell's ground is the z of its `rank`-th lowest voxel, so up to `rank - 1` stray voxels
    /// below the ground (multipath, noise) are ignored; a cell with fewer voxels has no estimate
    /// of its own. Default 8 (a flat 1 m cell seen up close holds ~400 ground voxels). 1..=16.
    pub rank: usize,
    /// A cell whose low height is more than this above the lowest of its 8 neighbours is taken
    /// for something on the ground (a deck, a container top, a roof seen without the ground
    /// under it) and takes its neighbours' ground instead. Default 0.5 m: steeper than any
    /// walkable slope over 1 m, lower than a deck or a container.
    pub max_step_m: f64,
    /// A cell with no estimate of its own takes the mean of the nearest ring of cells (up to
    /// this many cells away) that have one, else the map's global ground (the median of all
    /// cells). Default 3.
    pub search_cells: usize,
}

impl Default for GroundConfig {
    fn default() -> Self {
        Self {
            cell_size_m: 1.0,
            rank: 8,
            max_step_m: 0.5,
            search_cells: 3,
        }
    }
}

/// The most stray voxels below ground a cell can ignore, plus one ([`GroundConfig::rank`]).
pub(crate) const MAX_GROUND_RANK: usize = 16;

impl MapConfig {
    /// Checks every setting; [`super::VoxelMap::new`] calls it.
    pub fn validate(&self) -> Result<(), MapError> {
        let bad = |field: &'static str, value: f64, reason: &'static str| {
            Err(MapError::InvalidConfig {
                field,
                value,
                reason,
            })
        };
        // 1 mm .. 10 m: finer than the sensor's noise is pointless, coarser is not a map.
        if !(self.voxel_size_m >= 0.001 && self.voxel_size_m <= 10.0) {
            return bad("voxel_size_m", self.voxel_size_m, "must be in 0.001..=10");
        }
        if let Some(roi) = &self.roi {
            for i in 0..3 {
                let (lo, hi) = (roi.min_m[i], roi.max_m[i]);
                if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                    return bad(
                        "roi.min_m/max_m",
                        lo,
                        "bounds must be finite with min <= max",
                    );
                }
            }
        }
        let g = &self.ground;
        if !(g.cell_size_m >= self.voxel_size_m && g.cell_size_m <= 100.0) {
            return bad(
                "ground.cell_size_m",
                g.cell_size_m,
                "must be at least one voxel and at most 100 m",
            );
        }
        if !(1..=MAX_GROUND_RANK).contains(&g.rank) {
            return bad("ground.rank", g.rank as f64, "must be in 1..=16");
        }
        if !(g.max_step_m >= 0.0 && g.max_step_m.is_finite()) {
            return bad("ground.max_step_m", g.max_step_m, "must be finite and >= 0");
        }
        if g.search_cells > 64 {
            return bad(
                "ground.search_cells",
                g.search_cells as f64,
                "must be <= 64",
            );
        }
        Ok(())
    }
}
