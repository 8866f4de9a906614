//! 8-bit images of the BEV planes and PNG files of them.
//!
//! Owns [`Image8`] (gray or RGB, row 0 at the north edge like the planes), the Complex-YOLO
//! style composite [`Bev::to_rgb8`] (R = height, G = density, B = intensity), single planes as
//! gray ([`Bev::to_gray8`]), and [`Image8::write_png`]. Does not own colour maps for people
//! (the app) or the detector's letterbox (`detect`).

use std::io::BufWriter;
use std::path::Path;

use super::planes::Bev;
use super::{BevError, BevScale};
use crate::map::GroundGrid;

/// A plane of the BEV.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BevPlane {
    /// Height above ground, full scale [`BevScale::max_height_m`].
    Height,
    /// `min(1, ln(N + 1) / ln 64)`, full scale 1.
    Density,
    /// Max intensity, full scale [`BevScale::max_intensity`].
    Intensity,
}

/// How an [`Image8`]'s bytes are laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PixelFormat {
    /// One byte per pixel.
    Gray8,
    /// Three bytes per pixel: R, G, B.
    Rgb8,
}

impl PixelFormat {
    pub fn bytes_per_pixel(self) -> usize {
        match self {
            PixelFormat::Gray8 => 1,
            PixelFormat::Rgb8 => 3,
        }
    }
}

/// An 8-bit image, rows packed without padding, row 0 at the top (north).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Image8 {
    pub width_px: u32,
    pub height_px: u32,
    pub format: PixelFormat,
    pub pixels: Vec<u8>,
}

/// `value / full_scale` in 0..=255, rounded; 0 for NaN.
#[inline]
fn to_u8(value: f32, full_scale: f32) -> u8 {
    let v = (value / full_scale * 255.0).round();
    if v >= 255.0 {
        255
    } else if v > 0.0 {
        v as u8
    } else {
        0
    }
}

impl Image8 {
    /// Writes the image as an 8-bit PNG (gray or RGB).
    pub fn write_png(&self, path: &Path) -> Result<(), BevError> {
        let file = std::fs::File::create(path).map_err(|source| BevError::CreatePng {
            path: path.to_path_buf(),
            source,
        })?;
        let wrap = |source| BevError::WritePng {
            path: path.to_path_buf(),
            source,
        };
        let mut encoder = png::Encoder::new(BufWriter::new(file), self.width_px, self.height_px);
        encoder.set_color(match self.format {
            PixelFormat::Gray8 => png::ColorType::Grayscale,
            PixelFormat::Rgb8 => png::ColorType::Rgb,
        });
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().map_err(wrap)?;
        writer.write_image_data(&self.pixels).map_err(wrap)?;
        writer.finish().map_err(wrap)
    }
}

impl Bev {
    /// The Complex-YOLO style composite: R = height above ground / `max_height_m`, G = density,
    /// B = max intensity / `max_intensity`; black where no point fell.
    pub fn to_rgb8(&self, ground: &GroundGrid, scale: &BevScale) -> Image8 {
        let height = self.height_plane(ground);
        let density = self.density_plane();
        let intensity = self.intensity_plane();
        let mut pixels = Vec::with_capacity(height.len() * 3);
        for ((h, d), i) in height.iter().zip(&density).zip(&intensity) {
            pixels.extend_from_slice(&[
                to_u8(*h, scale.max_height_m),
                to_u8(*d, 1.0),
                to_u8(*i, scale.max_intensity),
            ]);
        }
        Image8 {
            width_px: self.grid().width_px,
            height_px: self.grid().height_px,
            format: PixelFormat::Rgb8,
            pixels,
        }
    }

    /// One plane as gray (0 = empty or zero, 255 = full scale).
    pub fn to_gray8(&self, plane: BevPlane, ground: &GroundGrid, scale: &BevScale) -> Image8 {
        let (values, full_scale) = match plane {
            BevPlane::Height => (self.height_plane(ground), scale.max_height_m),
            BevPlane::Density => (self.density_plane(), 1.0),
            BevPlane::Intensity => (self.intensity_plane(), scale.max_intensity),
        };
        Image8 {
            width_px: self.grid().width_px,
            height_px: self.grid().height_px,
            format: PixelFormat::Gray8,
            pixels: values.iter().map(|&v| to_u8(v, full_scale)).collect(),
        }
    }
}
