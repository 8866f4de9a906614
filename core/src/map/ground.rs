//! The ground height estimate: a coarse 2D grid of robust low heights, queryable anywhere.
//!
//! Owns [`GroundGrid`] (filled by the map with every new voxel) and [`GroundRaster`] (the
//! estimate with its fallbacks resolved over a region, for reading many heights at once, as the
//! BEV does). Does not own segmentation of ground points (nothing here labels a point).
//!
//! Per cell ([`GroundConfig::cell_size_m`], 1 m): the z of the `rank`-th lowest voxel
//! (default the 8th), so a few stray voxels below the ground are ignored. The lowest points of a
//! column are the ground wherever the sensor saw any ground there: under a scaffold deck the
//! beams reach the ground between the standards, so the deck never counts. A cell that saw no
//! ground (a container top, a deck seen only from above) sits more than
//! [`GroundConfig::max_step_m`] above its lowest neighbour and is replaced by its neighbours.
//! Cells without an estimate take the mean of the nearest ring of cells that have one (up to
//! [`GroundConfig::search_cells`] away), else the global ground (the median of all cells).
//! Heights between cell centres are bilinear. Resolution: the voxel (0.05 m).

use std::collections::HashMap;

use super::config::{GroundConfig, MAX_GROUND_RANK};
use super::hash::GridBuildHasher;

/// The lowest voxels of one cell, ascending.
#[derive(Debug, Clone, Copy)]
struct LowCell {
    lowest_z_m: [f32; MAX_GROUND_RANK],
    n: u8,
}

/// Robust low height per ground cell (see the module doc).
#[derive(Debug, Clone)]
pub struct GroundGrid {
    config: GroundConfig,
    cells_per_m: f64,
    cells: HashMap<(i32, i32), LowCell, GridBuildHasher>,
    global_m: Option<f32>,
    changed: bool,
}

impl GroundGrid {
    /// An empty estimate (the config is checked by [`super::MapConfig::validate`]).
    pub fn new(config: GroundConfig) -> GroundGrid {
        GroundGrid {
            cells_per_m: 1.0 / config.cell_size_m,
            config,
            cells: HashMap::default(),
            global_m: None,
            changed: false,
        }
    }

    pub fn config(&self) -> &GroundConfig {
        &self.config
    }

    /// The cell (x, y) falls in.
    pub fn cell_of(&self, x_m: f64, y_m: f64) -> (i32, i32) {
        // Far-out points land in the edge cells.
        let cell = |v: f64| {
            super::voxel::floor_i32(v * self.cells_per_m).unwrap_or(if v > 0.0 {
                i32::MAX
            } else {
                i32::MIN
            })
        };
        (cell(x_m), cell(y_m))
    }

    /// Counts a new voxel's point (map frame) in its cell.
    pub(crate) fn add(&mut self, point_in_map: &[f32; 3]) {
        let key = self.cell_of(f64::from(point_in_map[0]), f64::from(point_in_map[1]));
        let rank = self.config.rank;
        let z = point_in_map[2];
        let cell = self.cells.entry(key).or_insert(LowCell {
            lowest_z_m: [f32::INFINITY; MAX_GROUND_RANK],
            n: 0,
        });
        let n = usize::from(cell.n);
        if n >= rank && z >= cell.lowest_z_m[rank - 1] {
            return;
        }
        // Insertion into the ascending list of the `rank` lowest.
        let mut i = n.min(rank - 1);
        while i > 0 && cell.lowest_z_m[i - 1] > z {
            cell.lowest_z_m[i] = cell.lowest_z_m[i - 1];
            i -= 1;
        }
        cell.lowest_z_m[i] = z;
        if n < rank {
            cell.n += 1;
        }
        if usize::from(cell.n) >= rank {
            self.changed = true;
        }
    }

    /// Closes an insert: refreshes the global ground when a cell's estimate changed.
    pub(crate) fn commit(&mut self) {
        if !self.changed {
            return;
        }
        self.changed = false;
        let rank = self.config.rank;
        let mut lows: Vec<f32> = self
            .cells
            .values()
            .filter(|c| usize::from(c.n) >= rank)
            .map(|c| c.lowest_z_m[rank - 1])
            .collect();
        if lows.is_empty() {
            return;
        }
        let mid = lows.len() / 2;
        let (_, median, _) = lows.select_nth_unstable_by(mid, f32::total_cmp);
        self.global_m = Some(*median);
    }

    /// The cell's own low height (its `rank`-th lowest voxel), before any check or fallback.
    pub fn cell_low_m(&self, cell: (i32, i32)) -> Option<f32> {
        let rank = self.config.rank;
        self.cells
            .get(&cell)
            .filter(|c| usize::from(c.n) >= rank)
            .map(|c| c.lowest_z_m[rank - 1])
    }

    /// Number of cells that hold at least one voxel.
    pub fn cells(&self) -> usize {
        self.cells.len()
    }

    /// The median of all cells' low heights: the fallback where no cell near has one.
    pub fn global_height_m(&self) -> Option<f32> {
        self.global_m
    }

    /// The ground height at (x, y), map frame, with every fallback; None only for a map with
    /// no ground estimate at all. For many queries use [`GroundGrid::raster`].
    pub fn height_at(&self, x_m: f64, y_m: f64) -> Option<f32> {
        self.raster(x_m, y_m, x_m, y_m).height_at(x_m, y_m)
    }

    /// The estimate resolved over the box (map frame): what [`GroundRaster::height_at`] reads.
    pub fn raster(&self, min_x_m: f64, min_y_m: f64, max_x_m: f64, max_y_m: f64) -> GroundRaster {
        // Bilinear between centres: a query at x needs the cells around x - half a cell.
        let c = |v: f64| (v * self.cells_per_m - 0.5).floor() as i32;
        let (cx0, cy0) = (c(min_x_m.min(max_x_m)), c(min_y_m.min(max_y_m)));
        let (cx1, cy1) = (c(max_x_m.max(min_x_m)) + 1, c(max_y_m.max(min_y_m)) + 1);
        let s = self.config.search_cells as i32;
        // Raw lows one ring further than the accepted ones, which the search rings need.
        let raw = Patch::fill(cx0 - s - 1, cy0 - s - 1, cx1 + s + 1, cy1 + s + 1, |k| {
            self.cell_low_m(k)
        });
        let step = self.config.max_step_m as f32;
        let accepted = Patch::fill(cx0 - s, cy0 - s, cx1 + s, cy1 + s, |(x, y)| {
            let z = raw.get(x, y)?;
            let lowest_neighbour = (-1..=1)
                .flat_map(|dy| (-1..=1).map(move |dx| (dx, dy)))
                .filter(|&d| d != (0, 0))
                .filter_map(|(dx, dy)| raw.get(x + dx, y + dy))
                .fold(f32::INFINITY, f32::min);
            (z <= lowest_neighbour + step).then_some(z)
        });
        let global = self.global_m;
        let estimate = Patch::fill(cx0, cy0, cx1, cy1, |(x, y)| {
            if let Some(z) = accepted.get(x, y) {
                return Some(z);
            }
            for r in 1..=s {
                let (mut sum, mut n) = (0.0f64, 0u32);
                for dy in -r..=r {
                    for dx in -r..=r {
                        if dx.abs() != r && dy.abs() != r {
                            continue;
                        }
                        if let Some(z) = accepted.get(x + dx, y + dy) {
                            sum += f64::from(z);
                            n += 1;
                        }
                    }
                }
                if n > 0 {
                    return Some((sum / f64::from(n)) as f32);
                }
            }
            global
        });
        GroundRaster {
            cells_per_m: self.cells_per_m,
            patch: estimate,
        }
    }
}

/// A dense block of cells, NaN for none.
#[derive(Debug, Clone)]
struct Patch {
    x0: i32,
    y0: i32,
    width: usize,
    height: usize,
    z_m: Vec<f32>,
}

impl Patch {
    fn fill(
        x0: i32,
        y0: i32,
        x1: i32,
        y1: i32,
        mut f: impl FnMut((i32, i32)) -> Option<f32>,
    ) -> Patch {
        let width = (x1 - x0 + 1).max(0) as usize;
        let height = (y1 - y0 + 1).max(0) as usize;
        let mut z_m = Vec::with_capacity(width * height);
        for y in y0..=y1 {
            for x in x0..=x1 {
                z_m.push(f((x, y)).unwrap_or(f32::NAN));
            }
        }
        Patch {
            x0,
            y0,
            width,
            height,
            z_m,
        }
    }

    #[inline]
    fn get(&self, x: i32, y: i32) -> Option<f32> {
        let (i, j) = (x.wrapping_sub(self.x0), y.wrapping_sub(self.y0));
        if i < 0 || j < 0 || i as usize >= self.width || j as usize >= self.height {
            return None;
        }
        let z = self.z_m[j as usize * self.width + i as usize];
        (!z.is_nan()).then_some(z)
    }
}

/// The ground estimate resolved over a region ([`GroundGrid::raster`]).
#[derive(Debug, Clone)]
pub struct GroundRaster {
    cells_per_m: f64,
    patch: Patch,
}

impl GroundRaster {
    /// The ground height at (x, y), bilinear between cell centres; a query outside the raster's
    /// region takes its nearest edge. None only when the map has no ground estimate at all.
    #[inline]
    pub fn height_at(&self, x_m: f64, y_m: f64) -> Option<f32> {
        let p = &self.patch;
        if p.width == 0 || p.height == 0 {
            return None;
        }
        let (max_i, max_j) = ((p.width - 1) as f64, (p.height - 1) as f64);
        let u = (x_m * self.cells_per_m - 0.5 - f64::from(p.x0)).clamp(0.0, max_i);
        let v = (y_m * self.cells_per_m - 0.5 - f64::from(p.y0)).clamp(0.0, max_j);
        // u, v >= 0 (NaN clamps to NaN and casts to 0): truncation is the floor, without
        // libm's `floor` call (no floor instruction on baseline x86_64).
        let (i, j) = (u as usize, v as usize);
        let (fx, fy) = (u - i as f64, v - j as f64);
        let (i1, j1) = ((i + 1).min(p.width - 1), (j + 1).min(p.height - 1));
        let at = |a: usize, b: usize| f64::from(p.z_m[b * p.width + a]);
        let z = (1.0 - fy) * ((1.0 - fx) * at(i, j) + fx * at(i1, j))
            + fy * ((1.0 - fx) * at(i, j1) + fx * at(i1, j1));
        (!z.is_nan()).then_some(z as f32)
    }
}
