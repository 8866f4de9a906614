//! A YOLOv5 / YOLOv8 detector on the BEV composite, running an ONNX export with tract.
//!
//! Owns [`YoloDetector`] (load an ONNX file, fix its input shape, run it on one thread), its
//! [`YoloConfig`] and [`YoloError`], and the wiring: BEV planes -> RGB composite (R height, G
//! density, B intensity, as `bev::image` encodes it) -> [`letterbox`] -> tract -> [`decode`]
//! (both output layouts) -> NMS -> undo the letterbox -> map-frame [`Footprint`]s through the
//! [`DetectInput`] pixel <-> map contract. Does not own training or exporting models
//! (`tests/peers/export_yolo.py` does, by hand) or the geometric detector.

pub mod decode;
pub mod letterbox;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use tract_onnx::prelude::*;
use tract_onnx::tract_hir::infer::Factoid;
use tract_onnx::tract_hir::internal::DimLike;

pub use decode::{PixelBox, YoloLayout};
pub use letterbox::{Letterbox, letterbox_rgb8, max_pool_rgb8};

use super::{DetectError, DetectInput, Detection, DetectionClass, Detector};
use crate::types::Footprint;

/// How the detector reads its model and filters its boxes. The defaults are ultralytics'.
#[derive(Debug, Clone, PartialEq)]
pub struct YoloConfig {
    /// Keep boxes with score above this. Default 0.25.
    pub confidence: f32,
    /// NMS suppresses a box overlapping a better one of its class with IoU above this. None: the
    /// layout's default (0.45 YOLOv5, 0.7 YOLOv8).
    pub iou_threshold: Option<f64>,
    /// At most this many detections per image. Default 300.
    pub max_detections: usize,
    /// The model input `(width, height)` in pixels when the ONNX file leaves it symbolic; a
    /// fixed input shape in the file wins. Default 640 x 640.
    pub input_size_px: (usize, usize),
    /// The model's label that means scaffold; other labels are [`DetectionClass::Label`].
    /// Default Some(0): a one-class scaffold model.
    pub scaffold_label: Option<u32>,
    /// Height above ground at full red in the composite; the BEV's `BevScale::max_height_m`
    /// the model was trained with. Default 10 m.
    pub max_height_m: f32,
    /// A BEV larger than the model input is first max-pooled to fit it (keeping its aspect),
    /// as `sitescan sim dataset` makes its training images, so that a tube still lights its
    /// pixel; the letterbox then only pads. False: the letterbox's bilinear resize alone (as
    /// ultralytics does with photos). Default true.
    pub max_pool: bool,
}

impl Default for YoloConfig {
    fn default() -> Self {
        Self {
            confidence: 0.25,
            iou_threshold: None,
            max_detections: 300,
            input_size_px: (640, 640),
            scaffold_label: Some(0),
            max_height_m: 10.0,
            max_pool: true,
        }
    }
}

/// Why a YOLO model could not be loaded or run. Each names the model file.
#[derive(Debug, thiserror::Error)]
pub enum YoloError {
    #[error("YOLO model {path}: cannot read the file: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("YOLO model {path}: not a usable ONNX model: {detail}")]
    NotOnnx { path: PathBuf, detail: String },
    #[error("YOLO model {path}: input shape {shape} is not [1, 3, H, W]")]
    InputShape { path: PathBuf, shape: String },
    #[error(
        "YOLO model {path}: output shape {shape:?} is neither YOLOv5 [1, N, 5 + nc] nor YOLOv8 \
         [1, 4 + nc, N]"
    )]
    OutputShape { path: PathBuf, shape: Vec<usize> },
    #[error("YOLO model {path}: input has {len} values, expected {expected}")]
    InputLen {
        path: PathBuf,
        len: usize,
        expected: usize,
    },
    #[error("YOLO model {path}: image of {width_px} x {height_px} RGB pixels has {len} bytes")]
    ImageSize {
        path: PathBuf,
        width_px: usize,
        height_px: usize,
        len: usize,
    },
    #[error("YOLO model {path}: inference failed: {detail}")]
    Run { path: PathBuf, detail: String },
}

/// A raw output tensor of one run: its shape and values, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct RawOutput {
    pub shape: Vec<usize>,
    pub values: Vec<f32>,
}

/// A YOLO ONNX model, optimised for its fixed input shape, ready to run.
#[derive(Debug, Clone)]
pub struct YoloDetector {
    path: PathBuf,
    model: Arc<TypedRunnableModel>,
    input_width_px: usize,
    input_height_px: usize,
    layout: YoloLayout,
    boxes: usize,
    config: YoloConfig,
}

impl YoloDetector {
    /// Reads an ONNX export (static or symbolic input `[1, 3, H, W]`, no NMS in the graph), fixes
    /// its input shape, optimises it and checks that its first output is a YOLO head.
    pub fn load(path: impl AsRef<Path>, config: YoloConfig) -> Result<Self, YoloError> {
        let path = path.as_ref().to_path_buf();
        let bytes = std::fs::read(&path).map_err(|source| YoloError::Read {
            path: path.clone(),
            source,
        })?;
        let not_onnx = |e: TractError| YoloError::NotOnnx {
            path: path.clone(),
            detail: format!("{e:#}"),
        };
        let mut model = tract_onnx::onnx()
            .model_for_read(&mut bytes.as_slice())
            .map_err(not_onnx)?;
        let fact = model.input_fact(0).map_err(not_onnx)?.clone();
        let dims = fact
            .shape
            .dims()
            .map(|d| d.concretize())
            .collect::<Vec<_>>();
        let input_shape = || YoloError::InputShape {
            path: path.clone(),
            shape: format!("{:?}", fact.shape),
        };
        let dim = |i: usize, default: usize| -> Result<usize, YoloError> {
            match dims.get(i) {
                // A symbolic dimension (e.g. `height`) takes the configured size.
                Some(Some(d)) => Ok(d.to_usize().unwrap_or(default)),
                Some(None) => Ok(default),
                None => Err(input_shape()),
            }
        };
        let (batch, channels) = (dim(0, 1)?, dim(1, 3)?);
        let input_height_px = dim(2, config.input_size_px.1)?;
        let input_width_px = dim(3, config.input_size_px.0)?;
        if dims.len() != 4
            || batch != 1
            || channels != 3
            || input_width_px == 0
            || input_height_px == 0
        {
            return Err(input_shape());
        }
        model
            .set_input_fact(0, f32::fact([1, 3, input_height_px, input_width_px]).into())
            .map_err(not_onnx)?;
        let model = model
            .into_optimized()
            .and_then(|m| m.into_runnable())
            .map_err(not_onnx)?;
        let out_fact = model.model().output_fact(0).map_err(not_onnx)?;
        let shape: Vec<usize> = out_fact
            .shape
            .as_concrete()
            .map(|s| s.to_vec())
            .unwrap_or_default();
        let Some(layout) = YoloLayout::of_shape(&shape) else {
            return Err(YoloError::OutputShape { path, shape });
        };
        let boxes = match layout {
            YoloLayout::V5 { .. } => shape[1],
            YoloLayout::V8 { .. } => shape[2],
        };
        Ok(Self {
            path,
            model,
            input_width_px,
            input_height_px,
            layout,
            boxes,
            config,
        })
    }

    /// The model input `(width, height)` in pixels.
    pub fn input_size_px(&self) -> (usize, usize) {
        (self.input_width_px, self.input_height_px)
    }

    pub fn layout(&self) -> YoloLayout {
        self.layout
    }

    pub fn config(&self) -> &YoloConfig {
        &self.config
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The NMS IoU threshold in use (the config's, else the layout's default).
    pub fn iou_threshold(&self) -> f64 {
        self.config
            .iou_threshold
            .unwrap_or(self.layout.default_iou_threshold())
    }

    /// Runs the model on one letterboxed input (`[1, 3, H, W]`, RGB / 255) and returns its first
    /// output as it is.
    pub fn infer(&self, input_nchw: &[f32]) -> Result<RawOutput, YoloError> {
        let (w, h) = (self.input_width_px, self.input_height_px);
        let expected = 3 * w * h;
        if input_nchw.len() != expected {
            return Err(YoloError::InputLen {
                path: self.path.clone(),
                len: input_nchw.len(),
                expected,
            });
        }
        let run_err = |e: TractError| YoloError::Run {
            path: self.path.clone(),
            detail: format!("{e:#}"),
        };
        let input = Tensor::from_shape(&[1, 3, h, w], input_nchw).map_err(run_err)?;
        let outputs = self.model.run(tvec!(input.into())).map_err(run_err)?;
        let Some(first) = outputs.first() else {
            return Err(YoloError::Run {
                path: self.path.clone(),
                detail: "the model gave no output".into(),
            });
        };
        let view = first.to_plain_array_view::<f32>().map_err(run_err)?;
        let shape = view.shape().to_vec();
        if YoloLayout::of_shape(&shape) != Some(self.layout) {
            return Err(YoloError::OutputShape {
                path: self.path.clone(),
                shape,
            });
        }
        Ok(RawOutput {
            shape,
            values: view.iter().copied().collect(),
        })
    }

    /// Decodes and suppresses one raw output: boxes in model-input pixels, best first.
    pub fn postprocess(&self, output: &RawOutput) -> Vec<PixelBox> {
        let boxes = decode::decode(
            &output.values,
            self.layout,
            self.boxes,
            self.config.confidence,
        );
        decode::suppress(boxes, self.iou_threshold(), self.config.max_detections)
    }

    /// Detects on an RGB image (rows packed, row 0 at the top): boxes in image pixels (clipped
    /// to the image), best first.
    pub fn detect_rgb8(
        &self,
        rgb: &[u8],
        width_px: usize,
        height_px: usize,
    ) -> Result<Vec<PixelBox>, YoloError> {
        if rgb.len() != width_px.saturating_mul(height_px).saturating_mul(3)
            || width_px == 0
            || height_px == 0
        {
            return Err(YoloError::ImageSize {
                path: self.path.clone(),
                width_px,
                height_px,
                len: rgb.len(),
            });
        }
        let (input, lb) = letterbox_rgb8(
            rgb,
            width_px,
            height_px,
            self.input_width_px,
            self.input_height_px,
        );
        let output = self.infer(&input)?;
        Ok(self
            .postprocess(&output)
            .into_iter()
            .map(|b| unletterbox(&b, &lb))
            .collect())
    }

    fn class_of(&self, label: u32) -> DetectionClass {
        if self.config.scaffold_label == Some(label) {
            DetectionClass::Scaffold
        } else {
            DetectionClass::Label(label)
        }
    }
}

/// A box in model-input pixels taken back to image pixels (`x = (x' - pad) / r`), clipped to the
/// image as ultralytics' `scale_boxes` does.
pub fn unletterbox(b: &PixelBox, lb: &Letterbox) -> PixelBox {
    let (w, h) = (lb.image_width_px as f64, lb.image_height_px as f64);
    let (x0, y0) = lb.to_image(b.x0_px as f64, b.y0_px as f64);
    let (x1, y1) = lb.to_image(b.x1_px as f64, b.y1_px as f64);
    PixelBox {
        x0_px: x0.clamp(0.0, w) as f32,
        y0_px: y0.clamp(0.0, h) as f32,
        x1_px: x1.clamp(0.0, w) as f32,
        y1_px: y1.clamp(0.0, h) as f32,
        ..*b
    }
}

/// `value / full_scale` in 0..=255, rounded; 0 for NaN (the rounding of `bev::image`).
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

/// The Complex-YOLO composite of a detector input, as `bev::image` writes it: R = height above
/// ground / `max_height_m`, G = density, B = intensity (already 0..1 in a [`DetectInput`]).
/// The caller validates the input.
pub fn composite_rgb8(input: &DetectInput, max_height_m: f32) -> Vec<u8> {
    let mut rgb = Vec::with_capacity(input.width * input.height * 3);
    for ((h, d), i) in input
        .height_above_ground_m
        .iter()
        .zip(input.density)
        .zip(input.intensity)
    {
        rgb.extend_from_slice(&[to_u8(*h, max_height_m), to_u8(*d, 1.0), to_u8(*i, 1.0)]);
    }
    rgb
}

impl Detector for YoloDetector {
    fn detect(&mut self, input: &DetectInput) -> Result<Vec<Detection>, DetectError> {
        input.validate()?;
        let rgb = composite_rgb8(input, self.config.max_height_m);
        let (w, h) = (input.width, input.height);
        let scale =
            (self.input_width_px as f64 / w as f64).min(self.input_height_px as f64 / h as f64);
        let pooled = (self.config.max_pool && scale < 1.0).then(|| {
            let (pw, ph) = (
                ((w as f64 * scale).round() as usize).clamp(1, self.input_width_px),
                ((h as f64 * scale).round() as usize).clamp(1, self.input_height_px),
            );
            (max_pool_rgb8(&rgb, w, h, pw, ph), pw, ph)
        });
        let (image, iw, ih) = match &pooled {
            Some((p, pw, ph)) => (p.as_slice(), *pw, *ph),
            None => (rgb.as_slice(), w, h),
        };
        let (sx, sy) = (w as f32 / iw as f32, h as f32 / ih as f32);
        let boxes: Vec<PixelBox> = self
            .detect_rgb8(image, iw, ih)
            .map_err(|e| DetectError::Detector {
                detector: "yolo".into(),
                detail: e.to_string(),
            })?
            .into_iter()
            .map(|b| PixelBox {
                x0_px: b.x0_px * sx,
                y0_px: b.y0_px * sy,
                x1_px: b.x1_px * sx,
                y1_px: b.y1_px * sy,
                ..b
            })
            .collect();
        Ok(boxes
            .iter()
            .map(|b| Detection {
                footprint: footprint_of_box(input, b),
                score: b.score,
                class: self.class_of(b.class),
                height_m: None,
            })
            .collect())
    }
}

/// The map footprint of a box in image pixels (pixel (0, 0) covers `[0, 1) x [0, 1)`).
pub fn footprint_of_box(input: &DetectInput, b: &PixelBox) -> Footprint {
    input.footprint_of_pixels(
        b.x0_px as f64,
        b.y0_px as f64,
        b.x1_px as f64,
        b.y1_px as f64,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::Time;

    #[test]
    fn a_missing_file_is_named() {
        let err = YoloDetector::load("/nonexistent/model.onnx", YoloConfig::default()).unwrap_err();
        let text = err.to_string();
        assert!(
            text.contains("/nonexistent/model.onnx") && text.contains("cannot read"),
            "{text}"
        );
    }

    #[test]
    fn a_file_that_is_not_onnx_is_named() {
        let path =
            std::env::temp_dir().join(format!("sitescan-not-onnx-{}.onnx", std::process::id()));
        std::fs::write(&path, b"this is not a protobuf \xff\xff\xff").unwrap();
        let err = YoloDetector::load(&path, YoloConfig::default()).unwrap_err();
        let _ = std::fs::remove_file(&path);
        assert!(matches!(err, YoloError::NotOnnx { .. }), "{err}");
        assert!(err.to_string().contains("sitescan-not-onnx"), "{err}");
    }

    #[test]
    fn the_composite_encodes_height_density_intensity_as_rgb() {
        let height = [5.0f32, 20.0];
        let density = [1.0f32, 0.0];
        let intensity = [0.5f32, f32::NAN];
        let input = DetectInput {
            stamp: Time::ZERO,
            width: 2,
            height: 1,
            resolution_m: 0.05,
            left_x_m: 0.0,
            top_y_m: 0.0,
            height_above_ground_m: &height,
            density: &density,
            intensity: &intensity,
        };
        assert_eq!(composite_rgb8(&input, 10.0), vec![128, 255, 128, 255, 0, 0]);
    }

    #[test]
    fn a_box_goes_back_to_image_pixels_and_the_map() {
        // 600 x 400 image into 320 x 320: r = 0.5333, 53 rows of padding above.
        let lb = Letterbox::new(600, 400, 320, 320);
        let (x0, y0) = lb.to_input(60.0, 40.0);
        let (x1, y1) = lb.to_input(660.0, 100.0); // past the right edge: clipped
        let b = PixelBox {
            x0_px: x0 as f32,
            y0_px: y0 as f32,
            x1_px: x1 as f32,
            y1_px: y1 as f32,
            score: 0.5,
            class: 0,
        };
        let back = unletterbox(&b, &lb);
        assert!((back.x0_px - 60.0).abs() < 1e-3 && (back.y0_px - 40.0).abs() < 1e-3);
        assert!((back.x1_px - 600.0).abs() < 1e-3 && (back.y1_px - 100.0).abs() < 1e-3);
        let planes = vec![0.0f32; 600 * 400];
        let input = DetectInput {
            stamp: Time::ZERO,
            width: 600,
            height: 400,
            resolution_m: 0.05,
            left_x_m: -15.0,
            top_y_m: 10.0,
            height_above_ground_m: &planes,
            density: &planes,
            intensity: &planes,
        };
        let (mx0, my0, mx1, my1) = footprint_of_box(&input, &back).aabb();
        // cols 60..600 -> x -12..15; rows 40..100 -> y 8..5 (north up).
        for (got, want) in [(mx0, -12.0), (mx1, 15.0), (my0, 5.0), (my1, 8.0)] {
            assert!((got - want).abs() < 1e-4, "{got} vs {want}");
        }
    }
}
