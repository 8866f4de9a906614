//! The floor plan's picture: the observed part of an occupancy grid as an image, and where
//! its cells lie in the map.

use eframe::egui::{self, Color32, Pos2, Rect, Vec2};
use nalgebra::Point2;
use sitescan_core::plan::brushfire::{FREE_PERCENT, OCCUPIED_PERCENT};
use sitescan_core::types::OccupancyGrid;

/// Where a grid's cells are in the map (the part of it the panel draws).
#[derive(Debug, Clone, Copy)]
pub struct GridGeometry {
    pub origin_x_m: f64,
    pub origin_y_m: f64,
    pub cell_m: f64,
    pub cols: usize,
    pub rows: usize,
}

impl GridGeometry {
    pub fn to_screen(self, image: Rect, p: Point2<f64>) -> Pos2 {
        let sx = image.width() / self.cols as f32;
        let col = ((p.x - self.origin_x_m) / self.cell_m) as f32;
        let row = self.rows as f32 - ((p.y - self.origin_y_m) / self.cell_m) as f32;
        image.min + Vec2::new(col * sx, row * sx)
    }

    pub fn to_map(self, image: Rect, pos: Pos2) -> Point2<f64> {
        let sx = image.width() / self.cols as f32;
        let d = (pos - image.min) / sx;
        Point2::new(
            self.origin_x_m + f64::from(d.x) * self.cell_m,
            self.origin_y_m + (self.rows as f64 - f64::from(d.y)) * self.cell_m,
        )
    }
}

/// The observed part of the grid (with a margin of ten cells).
fn observed_part(grid: &OccupancyGrid) -> GridGeometry {
    let (w, h) = (grid.width as usize, grid.height as usize);
    let (mut c0, mut r0, mut c1, mut r1) = (w, h, 0, 0);
    for (i, &v) in grid.data.iter().enumerate() {
        if v != OccupancyGrid::UNKNOWN {
            let (c, r) = (i % w.max(1), i / w.max(1));
            (c0, r0, c1, r1) = (c0.min(c), r0.min(r), c1.max(c + 1), r1.max(r + 1));
        }
    }
    if c1 <= c0 {
        (c0, r0, c1, r1) = (0, 0, w, h);
    }
    let (c0, r0) = (c0.saturating_sub(10), r0.saturating_sub(10));
    let (c1, r1) = ((c1 + 10).min(w), (r1 + 10).min(h));
    let cell_m = f64::from(grid.resolution_m);
    let o = grid.map_from_grid.translation.vector;
    GridGeometry {
        origin_x_m: o.x + c0 as f64 * cell_m,
        origin_y_m: o.y + r0 as f64 * cell_m,
        cell_m,
        cols: c1 - c0,
        rows: r1 - r0,
    }
}

/// The observed part of the grid as an image, north up: unknown dark, free light, unsure
/// grey, occupied black.
pub fn grid_image(grid: &OccupancyGrid) -> (egui::ColorImage, GridGeometry) {
    let g = observed_part(grid);
    let (w, h) = (grid.width as usize, grid.height as usize);
    let o = grid.map_from_grid.translation.vector;
    let cell_m = f64::from(grid.resolution_m);
    let c0 = ((g.origin_x_m - o.x) / cell_m).round() as usize;
    let r0 = ((g.origin_y_m - o.y) / cell_m).round() as usize;
    let mut pixels = Vec::with_capacity(g.cols * g.rows);
    for y in 0..g.rows {
        let r = r0 + g.rows - 1 - y;
        for x in 0..g.cols {
            let c = c0 + x;
            let v = if r < h && c < w {
                grid.data[r * w + c]
            } else {
                OccupancyGrid::UNKNOWN
            };
            pixels.push(match v {
                OccupancyGrid::UNKNOWN => Color32::from_gray(90),
                v if v >= OCCUPIED_PERCENT => Color32::from_gray(10),
                v if v >= FREE_PERCENT => Color32::from_gray(170),
                _ => Color32::from_gray(235),
            });
        }
    }
    (egui::ColorImage::new([g.cols, g.rows], pixels), g)
}

#[cfg(test)]
mod tests {
    use super::*;
    use sitescan_core::types::Pose3;

    #[test]
    fn the_picture_is_the_observed_part_and_points_map_back() {
        // 100 x 80 cells of 0.1 m from (-5, -4); cells 30..40 x 20..25 seen.
        let mut grid =
            OccupancyGrid::unknown("map", 0.1, 100, 80, Pose3::translation(-5.0, -4.0, 0.0));
        for r in 20..25 {
            for c in 30..40 {
                grid.data[r * 100 + c] = if c == 39 { 100 } else { 0 };
            }
        }
        let (image, g) = grid_image(&grid);
        // Ten cells of margin each side.
        assert_eq!((g.cols, g.rows), (30, 25));
        assert_eq!(image.size, [30, 25]);
        assert!((g.origin_x_m - (-5.0 + 2.0)).abs() < 1e-6);
        assert!((g.origin_y_m - (-4.0 + 1.0)).abs() < 1e-6);
        // North up: grid row 20 (the lowest seen) is image row 25 - 1 - 10.
        let px = |x: usize, y: usize| image.pixels[y * 30 + x];
        assert_eq!(px(10, 14), Color32::from_gray(235));
        assert_eq!(px(19, 14), Color32::from_gray(10));
        assert_eq!(px(0, 0), Color32::from_gray(90));
        let rect = Rect::from_min_size(Pos2::new(100.0, 50.0), Vec2::new(300.0, 250.0));
        let p = Point2::new(-1.23, -1.57);
        let back = g.to_map(rect, g.to_screen(rect, p));
        assert!((back - p).norm() < 1e-4, "{back}");
    }
}
