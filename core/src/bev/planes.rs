//! The BEV planes and how they follow the map: full projection, incremental update, reading.
//!
//! Owns [`Bev`] and [`BevUpdate`]. The raw planes (max z, count, max intensity) depend only on
//! the map's points and their max intensities, which only ever grow, so applying
//! [`crate::map::MapChanges`] in any number of steps gives exactly (bit for bit) the planes of
//! one full projection of the final map. Heights above ground are computed when read.

use super::grid::{BevGrid, PixelRect};
use super::{BevError, density_of_count};
use crate::map::{GroundGrid, GroundRaster, VoxelMap, VoxelStats};
use crate::types::Footprint;

/// Edge of the dirty tiles an update reports (a 600 x 600 px BEV has 10 x 10).
pub const TILE_PX: u32 = 64;

/// The raw planes of one pixel, side by side so that a point touches one cache line.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Cell {
    /// Max z (map frame); `-inf` where no point fell.
    max_z_m: f32,
    /// Map points (voxels).
    count: u32,
    /// Max intensity; `-inf` where no point fell.
    max_intensity: f32,
}

const EMPTY: Cell = Cell {
    max_z_m: f32::NEG_INFINITY,
    count: 0,
    max_intensity: f32::NEG_INFINITY,
};

impl Cell {
    #[inline]
    fn add(&mut self, z_m: f32, intensity: f32) {
        self.max_z_m = self.max_z_m.max(z_m);
        self.count += 1;
        self.max_intensity = self.max_intensity.max(intensity);
    }
}

/// Height, density and intensity planes over a [`BevGrid`] (see the module doc of `bev`).
#[derive(Debug, Clone, PartialEq)]
pub struct Bev {
    grid: BevGrid,
    /// Row-major.
    cells: Vec<Cell>,
    /// The map version the planes hold.
    map_version: u64,
}

/// What one [`Bev::update`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct BevUpdate {
    /// Map versions before and after.
    pub since_version: u64,
    pub version: u64,
    /// New map points projected, and how many of them fell outside the grid.
    pub new_points: usize,
    pub outside: usize,
    /// Older points whose raised intensity was applied.
    pub raised: usize,
    /// The bounding rectangle of every pixel whose raw planes changed (None: none did).
    pub dirty: Option<PixelRect>,
    /// The [`TILE_PX`] tiles (clipped to the grid) that hold a changed pixel, row by row: what a
    /// texture upload needs. Heights above ground may change anywhere when the ground estimate
    /// improves; they are computed when the plane is read, so re-read the height plane for that.
    pub dirty_tiles: Vec<PixelRect>,
}

/// Which tiles and which bounding box changed.
struct Dirty {
    tiles_x: usize,
    tiles: Vec<bool>,
    min: (u32, u32),
    max: (u32, u32),
    any: bool,
}

impl Dirty {
    fn new(grid: &BevGrid) -> Dirty {
        let tiles_x = grid.width_px.div_ceil(TILE_PX) as usize;
        let tiles_y = grid.height_px.div_ceil(TILE_PX) as usize;
        Dirty {
            tiles_x,
            tiles: vec![false; tiles_x * tiles_y],
            min: (u32::MAX, u32::MAX),
            max: (0, 0),
            any: false,
        }
    }

    #[inline]
    fn mark(&mut self, col: u32, row: u32) {
        let t = (row / TILE_PX) as usize * self.tiles_x + (col / TILE_PX) as usize;
        if let Some(flag) = self.tiles.get_mut(t) {
            *flag = true;
        }
        self.min = (self.min.0.min(col), self.min.1.min(row));
        self.max = (self.max.0.max(col), self.max.1.max(row));
        self.any = true;
    }

    fn finish(self, grid: &BevGrid) -> (Option<PixelRect>, Vec<PixelRect>) {
        let dirty = self.any.then(|| PixelRect {
            col: self.min.0,
            row: self.min.1,
            width: self.max.0 - self.min.0 + 1,
            height: self.max.1 - self.min.1 + 1,
        });
        let tiles = self
            .tiles
            .iter()
            .enumerate()
            .filter(|(_, d)| **d)
            .map(|(t, _)| {
                let col = (t % self.tiles_x) as u32 * TILE_PX;
                let row = (t / self.tiles_x) as u32 * TILE_PX;
                PixelRect {
                    col,
                    row,
                    width: TILE_PX.min(grid.width_px - col),
                    height: TILE_PX.min(grid.height_px - row),
                }
            })
            .collect();
        (dirty, tiles)
    }
}

impl Bev {
    /// Empty planes (map version 0).
    pub fn new(grid: BevGrid) -> Bev {
        Bev {
            grid,
            cells: vec![EMPTY; grid.len()],
            map_version: 0,
        }
    }

    /// The full projection of the whole map.
    pub fn project(grid: BevGrid, map: &VoxelMap) -> Bev {
        let mut bev = Bev::new(grid);
        let w = grid.width_px as usize;
        for chunk in map.chunks() {
            for (p, stats) in chunk.positions_m.iter().zip(&chunk.stats) {
                if let Some((c, r)) = grid.pixel_of(f64::from(p[0]), f64::from(p[1])) {
                    bev.cells[r as usize * w + c as usize].add(p[2], stats.max_intensity);
                }
            }
        }
        bev.map_version = map.version();
        bev
    }

    /// Projects what changed in the map since the last update (or since [`Bev::new`]): only the
    /// pixels of new points and of raised intensities are touched. An error when the map is
    /// behind the BEV (not the map it was made from); nothing changes then.
    pub fn update(&mut self, map: &VoxelMap) -> Result<BevUpdate, BevError> {
        let changes = map
            .changes_since(self.map_version)
            .map_err(|_| BevError::MapBehind {
                bev_version: self.map_version,
                map_version: map.version(),
            })?;
        let grid = self.grid;
        let w = grid.width_px as usize;
        let mut dirty = Dirty::new(&grid);
        let (mut new_points, mut outside, mut raised) = (0, 0, 0);
        let chunks = map.chunks();
        for (c, range) in changes.new_chunk_ranges() {
            let Some(chunk) = chunks.get(c) else { continue };
            let points = chunk.positions_m.get(range.clone()).unwrap_or_default();
            let stats = chunk.stats.get(range).unwrap_or_default();
            for (p, &VoxelStats { max_intensity, .. }) in points.iter().zip(stats) {
                new_points += 1;
                let Some((col, row)) = grid.pixel_of(f64::from(p[0]), f64::from(p[1])) else {
                    outside += 1;
                    continue;
                };
                self.cells[row as usize * w + col as usize].add(p[2], max_intensity);
                dirty.mark(col, row);
            }
        }
        for index in changes.raised_intensity() {
            let (Some(p), Some(intensity)) = (map.point_in_map(index), map.max_intensity(index))
            else {
                continue;
            };
            let Some((col, row)) = grid.pixel_of(f64::from(p[0]), f64::from(p[1])) else {
                continue;
            };
            raised += 1;
            let cell = &mut self.cells[row as usize * w + col as usize];
            if intensity > cell.max_intensity {
                cell.max_intensity = intensity;
                dirty.mark(col, row);
            }
        }
        self.map_version = changes.version;
        let (dirty, dirty_tiles) = dirty.finish(&grid);
        Ok(BevUpdate {
            since_version: changes.since_version,
            version: changes.version,
            new_points,
            outside,
            raised,
            dirty,
            dirty_tiles,
        })
    }

    pub fn grid(&self) -> &BevGrid {
        &self.grid
    }

    /// The map version the planes hold.
    pub fn map_version(&self) -> u64 {
        self.map_version
    }

    fn index(&self, col: u32, row: u32) -> Option<usize> {
        (col < self.grid.width_px && row < self.grid.height_px)
            .then(|| row as usize * self.grid.width_px as usize + col as usize)
    }

    /// Max z (map frame) in pixel (col, row); None where no point fell or outside the grid.
    pub fn max_z_m(&self, col: u32, row: u32) -> Option<f32> {
        let z = self.cells[self.index(col, row)?].max_z_m;
        (z > f32::NEG_INFINITY).then_some(z)
    }

    /// Map points (voxels) in pixel (col, row).
    pub fn count(&self, col: u32, row: u32) -> u32 {
        self.index(col, row).map_or(0, |i| self.cells[i].count)
    }

    /// Density of pixel (col, row): `min(1, ln(N + 1) / ln 64)`.
    pub fn density(&self, col: u32, row: u32) -> f32 {
        density_of_count(self.count(col, row))
    }

    /// Max intensity in pixel (col, row); None where no point fell.
    pub fn max_intensity(&self, col: u32, row: u32) -> Option<f32> {
        let v = self.cells[self.index(col, row)?].max_intensity;
        (v > f32::NEG_INFINITY).then_some(v)
    }

    /// Copies of the raw planes, row-major: max z (`-inf` where empty), count, max intensity
    /// (`-inf` where empty). For comparing BEVs bit for bit and for uploads.
    pub fn raw_planes(&self) -> (Vec<f32>, Vec<u32>, Vec<f32>) {
        (
            self.cells.iter().map(|c| c.max_z_m).collect(),
            self.cells.iter().map(|c| c.count).collect(),
            self.cells.iter().map(|c| c.max_intensity).collect(),
        )
    }

    fn ground_raster(&self, ground: &GroundGrid) -> GroundRaster {
        let g = &self.grid;
        ground.raster(g.min_x_m, g.min_y_m, g.max_x_m(), g.max_y_m())
    }

    /// Height above ground of pixel (col, row) (max z minus the ground at the pixel centre,
    /// negative for a point below the estimated ground); None where no point fell. With no
    /// ground estimate at all, the ground is taken as z = 0.
    pub fn height_m(&self, col: u32, row: u32, ground: &GroundGrid) -> Option<f32> {
        let z = self.max_z_m(col, row)?;
        let (x, y) = self.grid.map_from_pixel(col, row);
        Some(z - ground.height_at(x, y).unwrap_or(0.0))
    }

    /// The height-above-ground plane, row-major: 0 where empty, negative heights (a point
    /// below the estimated ground) clamped to 0.
    pub fn height_plane(&self, ground: &GroundGrid) -> Vec<f32> {
        let raster = self.ground_raster(ground);
        let g = &self.grid;
        let mut out = vec![0.0f32; g.len()];
        for row in 0..g.height_px {
            for col in 0..g.width_px {
                let i = row as usize * g.width_px as usize + col as usize;
                let z = self.cells[i].max_z_m;
                if z > f32::NEG_INFINITY {
                    let (x, y) = g.map_from_pixel(col, row);
                    out[i] = (z - raster.height_at(x, y).unwrap_or(0.0)).max(0.0);
                }
            }
        }
        out
    }

    /// The density plane, row-major (0 where empty).
    pub fn density_plane(&self) -> Vec<f32> {
        // The density saturates at 63 points: a table of the 64 values saves a `ln` per pixel.
        let table: Vec<f32> = (0..64).map(density_of_count).collect();
        self.cells
            .iter()
            .map(|c| table.get(c.count as usize).copied().unwrap_or(1.0))
            .collect()
    }

    /// The max-intensity plane, row-major (0 where empty).
    pub fn intensity_plane(&self) -> Vec<f32> {
        self.cells
            .iter()
            .map(|c| c.max_intensity.max(0.0))
            .collect()
    }

    /// The max height above ground inside an oriented box (seed 0: "the highest pixel inside
    /// the detection bounding box"): over the pixels whose centre is inside, plus the pixel of
    /// the box centre (so a box smaller than a pixel still reads one). None when no point fell
    /// in any of them.
    pub fn max_height_in(&self, footprint: &Footprint, ground: &GroundGrid) -> Option<f32> {
        let (x0, y0, x1, y1) = footprint.aabb();
        let rect = self.grid.rect_of_box(x0, y0, x1, y1)?;
        let raster = ground.raster(x0, y0, x1, y1);
        let height = |col: u32, row: u32| {
            let z = self.max_z_m(col, row)?;
            let (x, y) = self.grid.map_from_pixel(col, row);
            Some(z - raster.height_at(x, y).unwrap_or(0.0))
        };
        let centre = self
            .grid
            .pixel_of(footprint.center_x_m, footprint.center_y_m)
            .and_then(|(c, r)| height(c, r));
        let mut best = centre;
        for row in rect.row..rect.row + rect.height {
            for col in rect.col..rect.col + rect.width {
                let (x, y) = self.grid.map_from_pixel(col, row);
                if !footprint.contains(x, y, 0.0) {
                    continue;
                }
                if let Some(h) = height(col, row) {
                    best = Some(best.map_or(h, |b: f32| b.max(h)));
                }
            }
        }
        best
    }
}
