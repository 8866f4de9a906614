//! The BEV's geometry: which map-frame square each pixel covers.
//!
//! Owns [`BevGrid`] and [`PixelRect`]. Image convention, north up: column 0 is the west (min x)
//! edge, **row 0 is the north (max y) edge**, so a PNG of the planes reads like a map. Pixel
//! (col, row) covers x in `[min_x + col r, min_x + (col + 1) r)` and y in
//! `(max_y - (row + 1) r, max_y - row r]`, half-open so that every point falls in exactly one
//! pixel: a point on the east or north edge of the grid is outside, one on the west or south
//! edge is inside.

use super::BevError;

/// Pixel <-> map transforms of a BEV (map frame, metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BevGrid {
    /// West edge of column 0.
    pub min_x_m: f64,
    /// South edge of the last row.
    pub min_y_m: f64,
    /// Pixel edge.
    pub resolution_m: f64,
    pub width_px: u32,
    pub height_px: u32,
}

/// The most pixels along a side (16384 px = 819 m at 5 cm).
const MAX_SIDE_PX: u32 = 16_384;

impl BevGrid {
    /// A grid with its south-west corner at (min_x, min_y).
    pub fn new(
        min_x_m: f64,
        min_y_m: f64,
        resolution_m: f64,
        width_px: u32,
        height_px: u32,
    ) -> Result<BevGrid, BevError> {
        let bad = |field, value, reason| {
            Err(BevError::InvalidGrid {
                field,
                value,
                reason,
            })
        };
        if !(0.001..=100.0).contains(&resolution_m) {
            return bad("resolution_m", resolution_m, "must be in 0.001..=100");
        }
        if !(min_x_m.is_finite() && min_y_m.is_finite()) {
            return bad("min_x_m/min_y_m", min_x_m, "must be finite");
        }
        for (field, v) in [("width_px", width_px), ("height_px", height_px)] {
            if !(1..=MAX_SIDE_PX).contains(&v) {
                return bad(field, f64::from(v), "must be in 1..=16384");
            }
        }
        Ok(BevGrid {
            min_x_m,
            min_y_m,
            resolution_m,
            width_px,
            height_px,
        })
    }

    /// The grid of `size_x_m` x `size_y_m` (rounded up to whole pixels) centred on (x, y).
    pub fn centered(
        center_x_m: f64,
        center_y_m: f64,
        size_x_m: f64,
        size_y_m: f64,
        resolution_m: f64,
    ) -> Result<BevGrid, BevError> {
        let px = |size: f64| {
            // A hair below whole: 30 m / 0.05 m is 600 px, not 601 from rounding.
            let n = (size / resolution_m - 1e-9).ceil();
            if n.is_finite() && n >= 1.0 && n <= f64::from(MAX_SIDE_PX) {
                Ok(n as u32)
            } else {
                Err(BevError::InvalidGrid {
                    field: "size_x_m/size_y_m",
                    value: size,
                    reason: "must give 1..=16384 pixels",
                })
            }
        };
        if !(0.001..=100.0).contains(&resolution_m) {
            return Err(BevError::InvalidGrid {
                field: "resolution_m",
                value: resolution_m,
                reason: "must be in 0.001..=100",
            });
        }
        let (w, h) = (px(size_x_m)?, px(size_y_m)?);
        BevGrid::new(
            center_x_m - 0.5 * f64::from(w) * resolution_m,
            center_y_m - 0.5 * f64::from(h) * resolution_m,
            resolution_m,
            w,
            h,
        )
    }

    /// East edge of the last column.
    pub fn max_x_m(&self) -> f64 {
        self.min_x_m + f64::from(self.width_px) * self.resolution_m
    }

    /// North edge of row 0.
    pub fn max_y_m(&self) -> f64 {
        self.min_y_m + f64::from(self.height_px) * self.resolution_m
    }

    /// Number of pixels.
    pub fn len(&self) -> usize {
        self.width_px as usize * self.height_px as usize
    }

    /// Never true (a grid has at least one pixel); for clippy's `len` rule.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The map-frame centre (x, y) of pixel (col, row).
    pub fn map_from_pixel(&self, col: u32, row: u32) -> (f64, f64) {
        let r = self.resolution_m;
        (
            self.min_x_m + (f64::from(col) + 0.5) * r,
            self.min_y_m + (f64::from(self.height_px) - f64::from(row) - 0.5) * r,
        )
    }

    /// The pixel (col, row) that map-frame (x, y) falls in; None outside the grid.
    #[inline]
    pub fn pixel_of(&self, x_m: f64, y_m: f64) -> Option<(u32, u32)> {
        let col = (x_m - self.min_x_m) / self.resolution_m;
        let up = (y_m - self.min_y_m) / self.resolution_m;
        // floor(q) is in 0..w exactly when q is in [0, w), and then the cast (truncation) is
        // the floor: no libm `floor` call per point. Written so that NaN fails too.
        if col >= 0.0
            && col < f64::from(self.width_px)
            && up >= 0.0
            && up < f64::from(self.height_px)
        {
            Some((col as u32, self.height_px - 1 - up as u32))
        } else {
            None
        }
    }

    /// Row-major index (`row * width + col`) of the pixel a point falls in.
    #[inline]
    pub fn index_of(&self, x_m: f64, y_m: f64) -> Option<usize> {
        self.pixel_of(x_m, y_m)
            .map(|(c, r)| r as usize * self.width_px as usize + c as usize)
    }

    /// The pixels whose squares meet the map-frame box, clipped to the grid (None: no overlap).
    pub fn rect_of_box(
        &self,
        min_x_m: f64,
        min_y_m: f64,
        max_x_m: f64,
        max_y_m: f64,
    ) -> Option<PixelRect> {
        let r = self.resolution_m;
        let c0 = ((min_x_m - self.min_x_m) / r).floor().max(0.0);
        let c1 = ((max_x_m - self.min_x_m) / r)
            .floor()
            .min(f64::from(self.width_px) - 1.0);
        let u0 = ((min_y_m - self.min_y_m) / r).floor().max(0.0);
        let u1 = ((max_y_m - self.min_y_m) / r)
            .floor()
            .min(f64::from(self.height_px) - 1.0);
        if !(c0 <= c1 && u0 <= u1) {
            return None;
        }
        let (c0, c1, u0, u1) = (c0 as u32, c1 as u32, u0 as u32, u1 as u32);
        Some(PixelRect {
            col: c0,
            row: self.height_px - 1 - u1,
            width: c1 - c0 + 1,
            height: u1 - u0 + 1,
        })
    }
}

/// A rectangle of pixels: columns `col..col + width`, rows `row..row + height`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct PixelRect {
    pub col: u32,
    pub row: u32,
    pub width: u32,
    pub height: u32,
}

impl PixelRect {
    /// The smallest rectangle holding both.
    pub fn union(&self, other: &PixelRect) -> PixelRect {
        let c0 = self.col.min(other.col);
        let r0 = self.row.min(other.row);
        let c1 = (self.col + self.width).max(other.col + other.width);
        let r1 = (self.row + self.height).max(other.row + other.height);
        PixelRect {
            col: c0,
            row: r0,
            width: c1 - c0,
            height: r1 - r0,
        }
    }

    /// Whether pixel (col, row) is inside.
    pub fn contains(&self, col: u32, row: u32) -> bool {
        col >= self.col
            && col < self.col + self.width
            && row >= self.row
            && row < self.row + self.height
    }
}
