//! Occupancy grids as PNG pictures for the command line (`slam2d --map`, `explore --map`):
//! north up, unknown grey, free white, occupied black, unsure light grey, with marked cells and paths drawn over.

use std::path::Path;

use anyhow::Context;
use nalgebra::Point2;
use sitescan_core::plan::brushfire::{FREE_PERCENT, OCCUPIED_PERCENT};
use sitescan_core::types::OccupancyGrid;

/// An RGB picture of one grid, one pixel per cell.
pub struct MapPicture<'a> {
    grid: &'a OccupancyGrid,
    rgb: Vec<u8>,
}

impl<'a> MapPicture<'a> {
    /// The grid itself; an empty grid is an error (there is nothing to draw).
    pub fn new(grid: &'a OccupancyGrid) -> anyhow::Result<MapPicture<'a>> {
        let (w, h) = (grid.width as usize, grid.height as usize);
        anyhow::ensure!(w > 0 && h > 0, "the map is empty: nothing to draw");
        let mut picture = MapPicture {
            grid,
            rgb: vec![0u8; w * h * 3],
        };
        for (i, &v) in grid.data.iter().enumerate() {
            // Cells the map is unsure of (between free and occupied) a lighter grey.
            let grey = match v {
                OccupancyGrid::UNKNOWN => 160,
                v if v >= OCCUPIED_PERCENT => 0,
                v if v >= FREE_PERCENT => 215,
                _ => 255,
            };
            picture.paint(i, [grey; 3]);
        }
        Ok(picture)
    }

    /// Paints the cell with row-major index `i` (as in `grid.data`).
    pub fn paint(&mut self, i: usize, color: [u8; 3]) {
        let w = self.grid.width as usize;
        let h = self.grid.height as usize;
        let (col, row) = (i % w, i / w);
        if row < h {
            let p = ((h - 1 - row) * w + col) * 3;
            self.rgb[p..p + 3].copy_from_slice(&color);
        }
    }

    /// Paints the cells a polyline in map coordinates passes (sampled every half cell).
    pub fn polyline(&mut self, points_in_map: &[Point2<f64>], color: [u8; 3]) {
        let step = f64::from(self.grid.resolution_m) * 0.5;
        let mut dot = |p: Point2<f64>| {
            if let Some(cell) = self.grid.cell_at(p) {
                self.paint(
                    cell.row as usize * self.grid.width as usize + cell.col as usize,
                    color,
                );
            }
        };
        if let [only] = points_in_map {
            dot(*only);
        }
        for w in points_in_map.windows(2) {
            let n = ((w[1] - w[0]).norm() / step).ceil().max(1.0) as usize;
            for k in 0..=n {
                dot(w[0] + (w[1] - w[0]) * (k as f64 / n as f64));
            }
        }
    }

    /// Paints a ring of `radius_m` round a point in map coordinates: a mark that stays visible
    /// over a path (where a run broke, say).
    pub fn ring(&mut self, centre_in_map: Point2<f64>, radius_m: f64, color: [u8; 3]) {
        let circle: Vec<Point2<f64>> = (0..=32)
            .map(|k| {
                let a = f64::from(k) * std::f64::consts::TAU / 32.0;
                centre_in_map + nalgebra::Vector2::new(a.cos(), a.sin()) * radius_m
            })
            .collect();
        self.polyline(&circle, color);
    }

    /// Writes the picture, cropped to the observed and painted cells (plus a margin of ten
    /// cells) and scaled up by whole pixels to about 1000 pixels across.
    pub fn write(&self, out: &Path) -> anyhow::Result<()> {
        let (w, h) = (self.grid.width as usize, self.grid.height as usize);
        let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
        for y in 0..h {
            for x in 0..w {
                let p = (y * w + x) * 3;
                if self.rgb[p..p + 3] != [160, 160, 160] {
                    (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x + 1), y1.max(y + 1));
                }
            }
        }
        if x1 <= x0 {
            (x0, y0, x1, y1) = (0, 0, w, h);
        }
        let (x0, y0) = (x0.saturating_sub(10), y0.saturating_sub(10));
        let (x1, y1) = ((x1 + 10).min(w), (y1 + 10).min(h));
        let side = (x1 - x0).max(y1 - y0);
        let scale = ((1000 + side / 2) / side).clamp(1, 8);
        let (cw, ch) = ((x1 - x0) * scale, (y1 - y0) * scale);
        let mut rgb = Vec::with_capacity(cw * ch * 3);
        for y in 0..ch {
            for x in 0..cw {
                let p = ((y0 + y / scale) * w + x0 + x / scale) * 3;
                rgb.extend_from_slice(&self.rgb[p..p + 3]);
            }
        }
        let file =
            std::fs::File::create(out).with_context(|| format!("creating {}", out.display()))?;
        let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), cw as u32, ch as u32);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        encoder
            .write_header()?
            .write_image_data(&rgb)
            .with_context(|| format!("writing {}", out.display()))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sitescan_core::types::Pose3;

    #[test]
    fn cells_land_north_up_and_the_file_decodes() {
        let mut grid = OccupancyGrid::unknown("map", 1.0, 3, 2, Pose3::identity());
        grid.data[0] = 0;
        grid.data[5] = 100;
        let mut picture = MapPicture::new(&grid).unwrap();
        picture.polyline(&[Point2::new(1.5, 0.5)], [255, 0, 0]);
        let path = std::env::temp_dir().join(format!("map-picture-{}.png", std::process::id()));
        picture.write(&path).unwrap();
        let decoder =
            png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&path).unwrap()));
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        reader.next_frame(&mut buf).unwrap();
        std::fs::remove_file(&path).unwrap();
        // Small maps are scaled up (8 pixels a cell here); row 0 of the grid is the bottom row.
        assert_eq!((reader.info().width, reader.info().height), (24, 16));
        let px = |col: usize, row: usize| {
            let p = (((1 - row) * 8) * 24 + col * 8) * 3;
            [buf[p], buf[p + 1], buf[p + 2]]
        };
        assert_eq!(px(0, 0), [255, 255, 255]);
        assert_eq!(px(1, 0), [255, 0, 0]);
        assert_eq!(px(2, 1), [0, 0, 0]);
        assert_eq!(px(0, 1), [160, 160, 160]);
    }

    #[test]
    fn a_ring_marks_its_circle_and_not_its_centre() {
        let grid = OccupancyGrid::unknown("map", 0.1, 40, 40, Pose3::identity());
        let mut picture = MapPicture::new(&grid).unwrap();
        picture.ring(Point2::new(2.0, 2.0), 1.0, [0, 0, 255]);
        let at = |x: f64, y: f64| {
            let cell = grid.cell_at(Point2::new(x, y)).unwrap();
            let i = cell.row as usize * 40 + cell.col as usize;
            let p = ((39 - i / 40) * 40 + i % 40) * 3;
            [picture.rgb[p], picture.rgb[p + 1], picture.rgb[p + 2]]
        };
        assert_eq!(at(3.0, 2.0), [0, 0, 255]);
        assert_eq!(at(2.0, 1.0), [0, 0, 255]);
        assert_eq!(at(2.0, 2.0), [160, 160, 160]);
    }
}
