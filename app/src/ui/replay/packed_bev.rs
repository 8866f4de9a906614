//! A BEV snapshot of the review, kept zstd-compressed: the timeline holds one per map version.

use sitescan_core::bev::Image8;

use crate::ui::live::BevFrame;

/// A BEV image, compressed (mostly empty pixels: 20 to 50 times smaller).
pub struct PackedBev {
    grid: sitescan_core::bev::BevGrid,
    width_px: u32,
    height_px: u32,
    format: sitescan_core::bev::PixelFormat,
    zstd: Vec<u8>,
    pub map_version: u64,
}

impl PackedBev {
    pub fn pack(frame: &BevFrame) -> Option<PackedBev> {
        Some(PackedBev {
            grid: frame.grid,
            width_px: frame.image.width_px,
            height_px: frame.image.height_px,
            format: frame.image.format,
            zstd: zstd::bulk::compress(&frame.image.pixels, 1).ok()?,
            map_version: frame.map_version,
        })
    }

    pub fn unpack(&self) -> Option<BevFrame> {
        let n = self.width_px as usize * self.height_px as usize * self.format.bytes_per_pixel();
        let pixels = zstd::bulk::decompress(&self.zstd, n).ok()?;
        Some(BevFrame {
            grid: self.grid,
            image: Image8 {
                width_px: self.width_px,
                height_px: self.height_px,
                format: self.format,
                pixels,
            },
            map_version: self.map_version,
        })
    }
}
