//! Camera and BEV images: raw (`sensor_msgs/Image`) and compressed (`sensor_msgs/CompressedImage`).

use super::Time;

/// A raw image as ROS carries it: `height` rows of `step` bytes in `encoding` (rgb8, mono8, ...).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Image {
    pub stamp: Time,
    pub frame_id: String,
    pub width: u32,
    pub height: u32,
    pub encoding: String,
    pub is_bigendian: bool,
    /// Bytes per row (>= width * bytes per pixel).
    pub step: u32,
    pub data: Vec<u8>,
}

impl Image {
    /// Bytes per pixel of the common encodings; None for encodings sitescan does not interpret.
    pub fn bytes_per_pixel(encoding: &str) -> Option<u32> {
        Some(match encoding {
            "mono8" | "8UC1" | "bayer_rggb8" | "bayer_bggr8" | "bayer_gbrg8" | "bayer_grbg8" => 1,
            "mono16" | "16UC1" | "16SC1" => 2,
            "rgb8" | "bgr8" | "8UC3" => 3,
            "rgba8" | "bgra8" | "8UC4" | "32FC1" => 4,
            "rgb16" | "bgr16" => 6,
            _ => return None,
        })
    }

    /// An 8-bit RGB copy for display, for the encodings sitescan interprets.
    pub fn to_rgb8(&self) -> Option<Vec<u8>> {
        let bpp = Self::bytes_per_pixel(&self.encoding)? as usize;
        let (w, h, step) = (
            self.width as usize,
            self.height as usize,
            self.step as usize,
        );
        if step < w * bpp || self.data.len() < step * h {
            return None;
        }
        let mut out = Vec::with_capacity(w * h * 3);
        for row in self.data.chunks_exact(step).take(h) {
            for px in row[..w * bpp].chunks_exact(bpp) {
                let rgb = match self.encoding.as_str() {
                    "rgb8" | "8UC3" | "rgba8" | "8UC4" => [px[0], px[1], px[2]],
                    "bgr8" | "bgra8" => [px[2], px[1], px[0]],
                    "mono16" | "16UC1" | "16SC1" => {
                        let v = if self.is_bigendian { px[0] } else { px[1] };
                        [v, v, v]
                    }
                    _ if bpp == 1 => [px[0], px[0], px[0]],
                    _ => return None,
                };
                out.extend_from_slice(&rgb);
            }
        }
        Some(out)
    }
}

/// A compressed image: `format` is e.g. `jpeg`, `png`, or `rgb8; jpeg compressed bgr8`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CompressedImage {
    pub stamp: Time,
    pub frame_id: String,
    pub format: String,
    pub data: Vec<u8>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bgr_rows_with_padding_become_rgb() {
        let img = Image {
            width: 2,
            height: 2,
            encoding: "bgr8".into(),
            step: 8,
            data: vec![1, 2, 3, 4, 5, 6, 0, 0, 7, 8, 9, 10, 11, 12, 0, 0],
            ..Image::default()
        };
        assert_eq!(
            img.to_rgb8(),
            Some(vec![3, 2, 1, 6, 5, 4, 9, 8, 7, 12, 11, 10])
        );
    }

    #[test]
    fn short_data_is_refused() {
        let img = Image {
            width: 2,
            height: 2,
            encoding: "mono8".into(),
            step: 2,
            data: vec![0; 3],
            ..Image::default()
        };
        assert_eq!(img.to_rgb8(), None);
    }
}
