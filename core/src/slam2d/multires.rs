//! The multi-resolution map: the same log-odds occupancy map at cell sizes `res * 2^i`.
//!
//! Owns the levels, updating all of them with one scan, and the ROS occupancy grid of the finest
//! level (0 free, 100 occupied, -1 unknown). Coarse levels are for matching only: they widen
//! the Gauss-Newton basin (hector_mapping keeps a separate map per level rather than
//! down-sampling, so each level has its own sharp walls).

use nalgebra::Point2;

use super::grid::LogOddsGrid;
use super::ray_update::integrate_scan;
use crate::types::{OccupancyGrid, Pose3, Time};

#[derive(Debug, Clone)]
pub struct MultiResolutionMap {
    /// Level 0 is the finest.
    levels: Vec<LogOddsGrid>,
    updates: u32,
}

impl MultiResolutionMap {
    /// `levels` maps (at least one), the finest with cells of `resolution_m`.
    pub fn new(resolution_m: f64, levels: usize) -> Self {
        Self {
            levels: (0..levels.max(1))
                .map(|i| LogOddsGrid::new(resolution_m * f64::from(1u32 << i)))
                .collect(),
            updates: 0,
        }
    }

    /// As [`Self::new`], with every level holding exactly the world box (see
    /// [`LogOddsGrid::covering`]): for a map drawn once from scans whose extent is known.
    pub fn covering(
        resolution_m: f64,
        levels: usize,
        min_in_world: Point2<f64>,
        max_in_world: Point2<f64>,
    ) -> Self {
        Self {
            levels: (0..levels.max(1))
                .map(|i| {
                    let cell_m = resolution_m * f64::from(1u32 << i);
                    LogOddsGrid::covering(cell_m, min_in_world, max_in_world)
                })
                .collect(),
            updates: 0,
        }
    }

    pub fn levels(&self) -> &[LogOddsGrid] {
        &self.levels
    }

    pub fn finest(&self) -> &LogOddsGrid {
        &self.levels[0]
    }

    /// Grows every level (keeping its content) to hold the world box, so that integrating scans
    /// inside it never copies the grids.
    pub fn ensure_covers(&mut self, min_in_world: Point2<f64>, max_in_world: Point2<f64>) {
        for level in &mut self.levels {
            level.ensure_covers(min_in_world, max_in_world);
        }
    }

    /// How many scans went into the map.
    pub fn updates(&self) -> u32 {
        self.updates
    }

    /// Integrates one scan into every level.
    pub fn integrate(
        &mut self,
        sensor_in_world: Point2<f64>,
        endpoints_in_world: &[Point2<f64>],
        log_odds_hit: f32,
        log_odds_free: f32,
    ) {
        self.updates += 1;
        for level in &mut self.levels {
            integrate_scan(
                level,
                sensor_in_world,
                endpoints_in_world,
                log_odds_hit,
                log_odds_free,
                self.updates,
            );
        }
    }

    /// The finest level as a ROS occupancy grid in `frame_id`: 100 where the log-odds say
    /// occupied, 0 where observed and not occupied, -1 where never observed.
    pub fn occupancy_grid(&self, frame_id: &str, stamp: Time) -> OccupancyGrid {
        let grid = self.finest();
        let origin = grid.origin_m();
        let mut out = OccupancyGrid::unknown(
            frame_id,
            grid.cell_m() as f32,
            grid.width() as u32,
            grid.height() as u32,
            Pose3::translation(origin.x, origin.y, 0.0),
        );
        out.stamp = stamp;
        for row in 0..grid.height() {
            for col in 0..grid.width() {
                let (c, r) = (col as i64, row as i64);
                if grid.is_observed(c, r) {
                    out.data[row * grid.width() + col] = if grid.log_odds(c, r) > 0.0 {
                        OccupancyGrid::OCCUPIED
                    } else {
                        OccupancyGrid::FREE
                    };
                }
            }
        }
        out
    }
}
