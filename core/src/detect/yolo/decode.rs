//! Decoding a YOLO output tensor into scored boxes, and their non-maximum suppression.
//!
//! Owns the two output layouts ([`YoloLayout`]: YOLOv5 `[1, N, 5 + nc]` with objectness, YOLOv8
//! `[1, 4 + nc, N]` without), the confidence filter and the box conversion (cx, cy, w, h ->
//! corners, all in model-input pixels), and [`suppress`], which follows ultralytics'
//! `non_max_suppression` (best class per box, score > confidence, at most 30 000 boxes into
//! NMS, per-class greedy NMS at IoU > threshold, at most `max_detections` out). Does not own the
//! letterbox or the map frame.

use crate::detect::{Detection, DetectionClass, nms_indices};
use crate::metrics::IouKind;
use crate::types::Footprint;

/// Which YOLO head wrote an output tensor, and how many classes it scores.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum YoloLayout {
    /// `[1, N, 5 + nc]`: cx, cy, w, h, objectness, class scores; score = objectness x class.
    V5 { classes: usize },
    /// `[1, 4 + nc, N]`: cx, cy, w, h, class scores; score = best class.
    V8 { classes: usize },
}

impl YoloLayout {
    /// The layout of an output of shape `dims`, or None when it is neither. A `[1, a, b]` tensor
    /// with `a < b` is a YOLOv8 head (channels first), else a YOLOv5 one (boxes first): a head
    /// always has more boxes than channels.
    pub fn of_shape(dims: &[usize]) -> Option<YoloLayout> {
        match *dims {
            [1, a, b] if a < b && a > 4 => Some(YoloLayout::V8 { classes: a - 4 }),
            [1, a, b] if a > b && b > 5 => Some(YoloLayout::V5 { classes: b - 5 }),
            _ => None,
        }
    }

    /// The NMS IoU threshold each family uses by default: 0.45 (YOLOv5), 0.7 (ultralytics).
    pub fn default_iou_threshold(self) -> f64 {
        match self {
            YoloLayout::V5 { .. } => 0.45,
            YoloLayout::V8 { .. } => 0.7,
        }
    }

    pub fn classes(self) -> usize {
        match self {
            YoloLayout::V5 { classes } | YoloLayout::V8 { classes } => classes,
        }
    }

    /// The number of values one output of `boxes` boxes holds.
    pub fn output_len(self, boxes: usize) -> usize {
        match self {
            YoloLayout::V5 { classes } => boxes * (5 + classes),
            YoloLayout::V8 { classes } => boxes * (4 + classes),
        }
    }
}

/// One box in model-input pixels (corners, x right, y down), its score and best class.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PixelBox {
    pub x0_px: f32,
    pub y0_px: f32,
    pub x1_px: f32,
    pub y1_px: f32,
    pub score: f32,
    pub class: u32,
}

fn corners(cx: f32, cy: f32, w: f32, h: f32, score: f32, class: usize) -> PixelBox {
    PixelBox {
        x0_px: cx - w / 2.0,
        y0_px: cy - h / 2.0,
        x1_px: cx + w / 2.0,
        y1_px: cy + h / 2.0,
        score,
        class: class as u32,
    }
}

/// The best class and its score of `scores` (the first of equal ones, as `argmax` does).
fn best(scores: impl Iterator<Item = f32>) -> (usize, f32) {
    scores
        .enumerate()
        .fold((0, f32::NEG_INFINITY), |(bi, bs), (i, s)| {
            if s > bs { (i, s) } else { (bi, bs) }
        })
}

/// The boxes of `output` (one image, laid out as `layout` with `boxes` boxes) whose score is
/// above `confidence`, in output order. `output.len()` must be `layout.output_len(boxes)`.
pub fn decode(output: &[f32], layout: YoloLayout, boxes: usize, confidence: f32) -> Vec<PixelBox> {
    let mut out = Vec::new();
    if output.len() != layout.output_len(boxes) {
        return out;
    }
    match layout {
        YoloLayout::V5 { classes } => {
            for row in output.chunks_exact(5 + classes) {
                let objectness = row[4];
                // YOLOv5's first filter is on objectness alone, then on objectness x class.
                if objectness <= confidence {
                    continue;
                }
                let (class, score) = best(row[5..].iter().map(|&c| c * objectness));
                if score > confidence {
                    out.push(corners(row[0], row[1], row[2], row[3], score, class));
                }
            }
        }
        YoloLayout::V8 { classes } => {
            let at = |channel: usize, i: usize| output[channel * boxes + i];
            for i in 0..boxes {
                let (class, score) = best((0..classes).map(|c| at(4 + c, i)));
                if score > confidence {
                    out.push(corners(
                        at(0, i),
                        at(1, i),
                        at(2, i),
                        at(3, i),
                        score,
                        class,
                    ));
                }
            }
        }
    }
    out
}

/// At most this many boxes, the best, go into NMS (ultralytics' `max_nms`).
pub const MAX_NMS_BOXES: usize = 30_000;

/// Ultralytics-style NMS of decoded boxes: best first, per class, suppress IoU > `iou_threshold`,
/// keep at most `max_detections`.
pub fn suppress(
    mut boxes: Vec<PixelBox>,
    iou_threshold: f64,
    max_detections: usize,
) -> Vec<PixelBox> {
    // Stable: equal scores keep output order.
    boxes.sort_by(|a, b| b.score.total_cmp(&a.score));
    boxes.truncate(MAX_NMS_BOXES);
    // The shared NMS works on footprints; an axis-aligned IoU does not care that these are
    // pixels with y down.
    let as_detections: Vec<Detection> = boxes
        .iter()
        .map(|b| Detection {
            footprint: Footprint::axis_aligned(
                b.x0_px as f64,
                b.y0_px as f64,
                b.x1_px as f64,
                b.y1_px as f64,
            ),
            score: b.score,
            class: DetectionClass::Label(b.class),
            height_m: None,
        })
        .collect();
    nms_indices(&as_detections, iou_threshold, IouKind::AxisAligned)
        .into_iter()
        .take(max_detections)
        .map(|i| boxes[i])
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_are_told_apart_by_shape() {
        assert_eq!(
            YoloLayout::of_shape(&[1, 6300, 6]),
            Some(YoloLayout::V5 { classes: 1 })
        );
        assert_eq!(
            YoloLayout::of_shape(&[1, 84, 8400]),
            Some(YoloLayout::V8 { classes: 80 })
        );
        assert_eq!(YoloLayout::of_shape(&[1, 3, 640, 640]), None);
        assert_eq!(YoloLayout::of_shape(&[2, 6, 6300]), None, "batch of two");
    }

    #[test]
    fn a_v5_score_is_objectness_times_class() {
        // Three boxes, two classes: [cx, cy, w, h, obj, c0, c1].
        #[rustfmt::skip]
        let output = [
            100.0, 50.0, 20.0, 10.0, 0.9, 0.2, 0.8, // 0.72 class 1
            10.0, 10.0, 4.0, 4.0, 0.2, 1.0, 1.0,    // objectness 0.2: dropped
            30.0, 40.0, 10.0, 20.0, 0.5, 0.6, 0.1,  // 0.30 class 0
        ];
        let boxes = decode(&output, YoloLayout::V5 { classes: 2 }, 3, 0.25);
        assert_eq!(boxes.len(), 2);
        assert_eq!(
            (
                boxes[0].x0_px,
                boxes[0].y0_px,
                boxes[0].x1_px,
                boxes[0].y1_px
            ),
            (90.0, 45.0, 110.0, 55.0)
        );
        assert!((boxes[0].score - 0.72).abs() < 1e-6 && boxes[0].class == 1);
        assert!((boxes[1].score - 0.30).abs() < 1e-6 && boxes[1].class == 0);
    }

    #[test]
    fn a_v8_output_is_read_channels_first() {
        // Two boxes, one class: channels cx, cy, w, h, c0, each over the boxes.
        #[rustfmt::skip]
        let output = [
            100.0, 10.0, // cx
            50.0, 10.0,  // cy
            20.0, 4.0,   // w
            10.0, 4.0,   // h
            0.9, 0.1,    // class 0
        ];
        let boxes = decode(&output, YoloLayout::V8 { classes: 1 }, 2, 0.25);
        assert_eq!(boxes.len(), 1, "the 0.1 box is under the confidence");
        assert_eq!(
            (
                boxes[0].x0_px,
                boxes[0].y0_px,
                boxes[0].x1_px,
                boxes[0].y1_px
            ),
            (90.0, 45.0, 110.0, 55.0)
        );
        assert_eq!((boxes[0].score, boxes[0].class), (0.9, 0));
        assert!(decode(&output[..9], YoloLayout::V8 { classes: 1 }, 2, 0.25).is_empty());
    }

    #[test]
    fn suppression_is_per_class_and_keeps_the_best() {
        let b = |x0: f32, score: f32, class: u32| PixelBox {
            x0_px: x0,
            y0_px: 0.0,
            x1_px: x0 + 10.0,
            y1_px: 10.0,
            score,
            class,
        };
        // IoU of boxes 1 px apart: 9 / 11 = 0.82.
        let boxes = vec![
            b(0.0, 0.5, 0),
            b(1.0, 0.9, 0),
            b(1.0, 0.4, 1),
            b(50.0, 0.3, 0),
        ];
        let kept = suppress(boxes.clone(), 0.45, 300);
        assert_eq!(kept, vec![b(1.0, 0.9, 0), b(1.0, 0.4, 1), b(50.0, 0.3, 0)]);
        assert_eq!(
            suppress(boxes.clone(), 0.9, 300).len(),
            4,
            "0.82 is not above 0.9"
        );
        assert_eq!(suppress(boxes, 0.45, 2).len(), 2, "max detections");
    }
}
