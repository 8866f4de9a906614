//! Non-maximum suppression: of detections that overlap, keep the best.
//!
//! Greedy, per class: visit detections by descending score (equal scores: the earlier in the
//! input first, so the result is deterministic; a NaN score counts as the lowest), keep one
//! unless it overlaps an already kept detection of the same class with IoU above the threshold.
//! The IoU is either kind of [`IouKind`] (axis-aligned boxes, as YOLO's NMS does, or oriented
//! footprints).

use super::Detection;
use crate::metrics::IouKind;

/// Indices into `detections` of the kept ones, best first.
pub fn nms_indices(detections: &[Detection], iou_threshold: f64, kind: IouKind) -> Vec<usize> {
    let mut order: Vec<usize> = (0..detections.len()).collect();
    let score = |i: usize| {
        let s = detections[i].score;
        if s.is_nan() { f32::NEG_INFINITY } else { s }
    };
    // Stable sort: equal scores keep their input order.
    order.sort_by(|&a, &b| score(b).total_cmp(&score(a)));
    let mut kept: Vec<usize> = Vec::new();
    for i in order {
        let d = &detections[i];
        let suppressed = kept.iter().any(|&k| {
            let other = &detections[k];
            other.class == d.class && kind.iou(&other.footprint, &d.footprint) > iou_threshold
        });
        if !suppressed {
            kept.push(i);
        }
    }
    kept
}

/// The kept detections, best first (see the module doc for the rule).
pub fn nms(detections: &[Detection], iou_threshold: f64, kind: IouKind) -> Vec<Detection> {
    nms_indices(detections, iou_threshold, kind)
        .into_iter()
        .map(|i| detections[i])
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detect::DetectionClass;
    use crate::types::Footprint;

    fn boxed(min_x: f64, min_y: f64, max_x: f64, max_y: f64, score: f32) -> Detection {
        Detection {
            footprint: Footprint::axis_aligned(min_x, min_y, max_x, max_y),
            score,
            class: DetectionClass::Scaffold,
            height_m: None,
        }
    }

    #[test]
    fn nms_keeps_the_best_of_overlapping_boxes() {
        // Two boxes on one scaffold (IoU 9 / 11 = 0.82), one on another far away.
        let detections = [
            boxed(0.0, 0.0, 10.0, 1.0, 0.6),
            boxed(1.0, 0.0, 11.0, 1.0, 0.9),
            boxed(20.0, 0.0, 25.0, 1.0, 0.4),
        ];
        let kept = nms_indices(&detections, 0.5, IouKind::AxisAligned);
        assert_eq!(kept, vec![1, 2], "the 0.9 box wins, the far one stays");
        let kept = nms(&detections, 0.85, IouKind::Oriented);
        assert_eq!(
            kept.len(),
            3,
            "IoU 0.82 is not above 0.85: nothing suppressed"
        );
    }

    #[test]
    fn equal_scores_keep_the_earlier_and_classes_do_not_suppress_each_other() {
        let mut other = boxed(0.0, 0.0, 4.0, 1.0, 0.5);
        other.class = DetectionClass::Label(3);
        let detections = [
            boxed(0.0, 0.0, 4.0, 1.0, 0.5),
            boxed(0.0, 0.0, 4.0, 1.0, 0.5),
            other,
            boxed(0.0, 0.0, 4.0, 1.0, f32::NAN),
        ];
        assert_eq!(
            nms_indices(&detections, 0.5, IouKind::AxisAligned),
            vec![0, 2]
        );
    }
}
