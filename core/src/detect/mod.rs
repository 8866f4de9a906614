//! Scaffold detection: the types every detector shares, and non-maximum suppression.
//!
//! Owns [`Detection`] (an oriented ground footprint with a score), the [`Detector`] trait, the
//! [`DetectInput`] contract (three BEV planes and their pixel <-> map geometry), and [`nms`].
//! Does not own the BEV projection itself (`bev` fills a [`DetectInput`]; this module does not
//! depend on it), the detectors themselves (the geometric one in [`geometric`], the YOLO ONNX
//! one in [`yolo`], behind the `yolo` feature), the registry that de-duplicates detections over
//! time (`scaffold`), or their evaluation (`metrics`, whose IoU [`nms`] reuses).

pub mod geometric;
mod nms;
#[cfg(feature = "yolo")]
pub mod yolo;

pub use nms::{nms, nms_indices};

use crate::types::{Footprint, Time};

/// What a detection says it found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DetectionClass {
    Scaffold,
    /// Any other class of a model, by the model's own label index.
    Label(u32),
}

/// One detection: where on the ground, how sure, and (if the detector measured it) how tall.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Detection {
    /// Map frame. An upright-box detector (YOLO on a north-up BEV) gives `yaw_rad = 0`.
    pub footprint: Footprint,
    /// Confidence in 0..1 (higher is surer).
    pub score: f32,
    pub class: DetectionClass,
    /// Height above ground of the detected object, when the detector measured one. The registry
    /// measures its own from the height plane (seed 0: highest pixel inside the box).
    pub height_m: Option<f64>,
}

/// Why a detector could not run on an input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DetectError {
    #[error("detector input: plane `{plane}` has {len} pixels, expected {width} x {height}")]
    PlaneSize {
        plane: &'static str,
        len: usize,
        width: usize,
        height: usize,
    },
    #[error("detector input: resolution {resolution_m} m/px is not a positive finite number")]
    Resolution { resolution_m: f64 },
    #[error("detector `{detector}`: {detail}")]
    Detector { detector: String, detail: String },
}

/// What a bird's-eye-view detector sees: three planes of one north-up raster over the map.
///
/// The contract (the BEV fills it, detectors read it):
/// - Planes are row-major, `width * height` pixels each, index `row * width + col`.
/// - North up: row 0 is the row of largest map y; col 0 the column of smallest map x.
/// - Pixel `(col, row)` covers map x in `[left_x_m + col * r, left_x_m + (col + 1) * r)` and map y
///   in `(top_y_m - (row + 1) * r, top_y_m - row * r]`, with `r = resolution_m`; so
///   `(left_x_m, top_y_m)` is the outer corner of pixel (0, 0).
/// - `height_above_ground_m`: the highest point of the pixel above the ground under it, metres;
///   0 where no point fell.
/// - `density`: `min(1, ln(N + 1) / ln 64)` of the pixel's N points (Complex-YOLO), 0..1; 0 means
///   no point fell there (unobserved or empty, the planes do not tell them apart).
/// - `intensity`: the highest intensity of the pixel's points, normalised to 0..1.
#[derive(Debug, Clone, Copy)]
pub struct DetectInput<'a> {
    pub stamp: Time,
    pub width: usize,
    pub height: usize,
    pub resolution_m: f64,
    pub left_x_m: f64,
    pub top_y_m: f64,
    pub height_above_ground_m: &'a [f32],
    pub density: &'a [f32],
    pub intensity: &'a [f32],
}

impl DetectInput<'_> {
    /// Checks the contract's sizes and resolution; detectors call it first.
    pub fn validate(&self) -> Result<(), DetectError> {
        if !(self.resolution_m.is_finite() && self.resolution_m > 0.0) {
            return Err(DetectError::Resolution {
                resolution_m: self.resolution_m,
            });
        }
        let expected = self.width.saturating_mul(self.height);
        for (plane, data) in [
            ("height_above_ground_m", self.height_above_ground_m),
            ("density", self.density),
            ("intensity", self.intensity),
        ] {
            if data.len() != expected {
                return Err(DetectError::PlaneSize {
                    plane,
                    len: data.len(),
                    width: self.width,
                    height: self.height,
                });
            }
        }
        Ok(())
    }

    /// Map (x, y) of the centre of pixel `(col, row)`.
    pub fn pixel_center_m(&self, col: usize, row: usize) -> (f64, f64) {
        (
            self.left_x_m + (col as f64 + 0.5) * self.resolution_m,
            self.top_y_m - (row as f64 + 0.5) * self.resolution_m,
        )
    }

    /// The pixel `(col, row)` holding map point (x, y), or None outside the raster.
    pub fn pixel_of(&self, x_m: f64, y_m: f64) -> Option<(usize, usize)> {
        let col = ((x_m - self.left_x_m) / self.resolution_m).floor();
        let row = ((self.top_y_m - y_m) / self.resolution_m).floor();
        let inside =
            col >= 0.0 && row >= 0.0 && col < self.width as f64 && row < self.height as f64;
        inside.then_some((col as usize, row as usize))
    }

    /// The upright map footprint of the pixel box `cols x rows` (half-open, in pixels), as an
    /// image-space detector (YOLO) reports it: length along map x, depth along map y.
    pub fn footprint_of_pixels(&self, col0: f64, row0: f64, col1: f64, row1: f64) -> Footprint {
        let r = self.resolution_m;
        Footprint::axis_aligned(
            self.left_x_m + col0 * r,
            self.top_y_m - row1 * r,
            self.left_x_m + col1 * r,
            self.top_y_m - row0 * r,
        )
    }
}

/// Finds scaffolds in one BEV input. Implementations are deterministic: the same input gives the
/// same detections in the same order.
pub trait Detector: Send {
    fn detect(&mut self, input: &DetectInput) -> Result<Vec<Detection>, DetectError>;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pixel_geometry_is_north_up_from_the_top_left_corner() {
        let planes = vec![0.0f32; 4 * 3];
        let input = DetectInput {
            stamp: Time::ZERO,
            width: 4,
            height: 3,
            resolution_m: 0.5,
            left_x_m: 10.0,
            top_y_m: 20.0,
            height_above_ground_m: &planes,
            density: &planes,
            intensity: &planes,
        };
        assert!(input.validate().is_ok());
        assert_eq!(input.pixel_center_m(0, 0), (10.25, 19.75));
        assert_eq!(input.pixel_of(10.25, 19.75), Some((0, 0)));
        assert_eq!(
            input.pixel_of(11.9, 18.6),
            Some((3, 2)),
            "last col, last row"
        );
        assert_eq!(input.pixel_of(12.0, 19.0), None, "past the right edge");
        assert_eq!(input.pixel_of(11.0, 20.1), None, "north of row 0");
        let f = input.footprint_of_pixels(1.0, 0.0, 3.0, 1.0);
        assert_eq!(f.aabb(), (10.5, 19.5, 11.5, 20.0));
    }

    #[test]
    fn a_short_plane_is_named() {
        let planes = vec![0.0f32; 6];
        let short = vec![0.0f32; 5];
        let input = DetectInput {
            stamp: Time::ZERO,
            width: 3,
            height: 2,
            resolution_m: 0.05,
            left_x_m: 0.0,
            top_y_m: 0.0,
            height_above_ground_m: &planes,
            density: &short,
            intensity: &planes,
        };
        let err = input.validate().unwrap_err();
        assert!(err.to_string().contains("`density` has 5 pixels"), "{err}");
    }
}
