//! Detection precision, recall and F1 at an IoU threshold, with the matched pairs.
//!
//! Matching is greedy and one-to-one by descending score, as VOC and COCO evaluate: visit the
//! detections from the highest score down (equal scores: the earlier in the input first); each
//! takes the still unmatched truth it overlaps most (equal IoU: the earlier truth), if that IoU
//! is at least the threshold, and is a true positive; otherwise it is a false positive. Truths
//! left unmatched are false negatives. A truth may be marked *ignored* (not visible, like VOC's
//! "difficult" objects): it takes part in the matching, but a detection matched to it is neither a
//! true nor a false positive, and it is no false negative when unmatched. See docs/metrics.md.

use crate::detect::Detection;
use crate::types::Footprint;

use super::IouKind;

/// The IoU at which a detection counts as finding a truth (seed 0's evaluation, VOC's AP50).
pub const DEFAULT_IOU_THRESHOLD: f64 = 0.5;

/// One ground-truth object to be found: for scaffolds, one straight run.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TruthObject {
    /// The run id of the ground truth (`RunTruth::id`).
    pub id: u32,
    pub footprint: Footprint,
    /// Height above its base, metres.
    pub height_m: f64,
}

/// True positives, false positives and false negatives. Sums over sites with `+=`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct DetectionCounts {
    pub true_positives: u64,
    pub false_positives: u64,
    pub false_negatives: u64,
}

impl DetectionCounts {
    /// TP / (TP + FP); None when there were no detections (0/0).
    pub fn precision(&self) -> Option<f64> {
        fraction(
            self.true_positives,
            self.true_positives + self.false_positives,
        )
    }

    /// TP / (TP + FN); None when there was nothing to find (0/0).
    pub fn recall(&self) -> Option<f64> {
        fraction(
            self.true_positives,
            self.true_positives + self.false_negatives,
        )
    }

    /// 2 TP / (2 TP + FP + FN), the harmonic mean of precision and recall where both exist; defined
    /// whenever anything was detected or to be found, None only for 0/0 (nothing either side).
    pub fn f1(&self) -> Option<f64> {
        fraction(
            2 * self.true_positives,
            2 * self.true_positives + self.false_positives + self.false_negatives,
        )
    }

    /// The sum over sites (micro-average: P/R/F1 of the sum, not the mean of per-site values).
    pub fn sum<'a>(per_site: impl IntoIterator<Item = &'a DetectionCounts>) -> DetectionCounts {
        let mut total = DetectionCounts::default();
        for c in per_site {
            total += *c;
        }
        total
    }
}

impl std::ops::AddAssign for DetectionCounts {
    fn add_assign(&mut self, rhs: Self) {
        self.true_positives += rhs.true_positives;
        self.false_positives += rhs.false_positives;
        self.false_negatives += rhs.false_negatives;
    }
}

fn fraction(num: u64, den: u64) -> Option<f64> {
    (den > 0).then(|| num as f64 / den as f64)
}

/// A detection matched to a truth, with the errors a user reads off it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct MatchedPair {
    /// Index into the detections.
    pub detection: usize,
    /// Index into the truths.
    pub truth: usize,
    pub iou: f64,
    /// Distance between the footprint centres, metres.
    pub position_error_m: f64,
    /// Detected minus true height, metres; None when the detection carries no height.
    pub height_error_m: Option<f64>,
}

/// The outcome of matching one site's detections against its truths.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize)]
pub struct DetectionMatch {
    pub counts: DetectionCounts,
    /// In matching order (descending detection score).
    pub pairs: Vec<MatchedPair>,
    pub unmatched_detections: Vec<usize>,
    /// Counted truths left unmatched (ignored truths are never listed).
    pub unmatched_truths: Vec<usize>,
    /// Detections matched to an ignored truth: not counted either way.
    pub ignored_detections: Vec<usize>,
}

/// Matches `detections` to `truths` (see the module doc) at `iou >= iou_threshold`.
pub fn match_detections(
    detections: &[Detection],
    truths: &[TruthObject],
    kind: IouKind,
    iou_threshold: f64,
) -> DetectionMatch {
    match_detections_ignoring(detections, truths, &[], kind, iou_threshold)
}

/// As [`match_detections`], with `ignored[t]` true for truths that do not count (missing
/// entries count).
pub fn match_detections_ignoring(
    detections: &[Detection],
    truths: &[TruthObject],
    ignored: &[bool],
    kind: IouKind,
    iou_threshold: f64,
) -> DetectionMatch {
    let is_ignored = |t: usize| ignored.get(t).copied().unwrap_or(false);
    let mut order: Vec<usize> = (0..detections.len()).collect();
    let score = |i: usize| {
        let s = detections[i].score;
        if s.is_nan() { f32::NEG_INFINITY } else { s }
    };
    order.sort_by(|&a, &b| score(b).total_cmp(&score(a)));

    let mut taken = vec![false; truths.len()];
    let mut result = DetectionMatch::default();
    for d in order {
        let det = &detections[d];
        let best = truths
            .iter()
            .enumerate()
            .filter(|(t, _)| !taken[*t])
            .map(|(t, truth)| (t, kind.iou(&det.footprint, &truth.footprint)))
            .filter(|(_, iou)| *iou >= iou_threshold)
            .fold(None::<(usize, f64)>, |best, (t, iou)| match best {
                Some((_, b)) if b >= iou => best,
                _ => Some((t, iou)),
            });
        match best {
            Some((t, _)) if is_ignored(t) => {
                taken[t] = true;
                result.ignored_detections.push(d);
            }
            Some((t, iou)) => {
                taken[t] = true;
                let truth = &truths[t];
                result.pairs.push(MatchedPair {
                    detection: d,
                    truth: t,
                    iou,
                    position_error_m: (det.footprint.center_x_m - truth.footprint.center_x_m)
                        .hypot(det.footprint.center_y_m - truth.footprint.center_y_m),
                    height_error_m: det.height_m.map(|h| h - truth.height_m),
                });
            }
            None => result.unmatched_detections.push(d),
        }
    }
    result.unmatched_detections.sort_unstable();
    result.ignored_detections.sort_unstable();
    result.unmatched_truths = (0..truths.len())
        .filter(|&t| !taken[t] && !is_ignored(t))
        .collect();
    result.counts = DetectionCounts {
        true_positives: result.pairs.len() as u64,
        false_positives: result.unmatched_detections.len() as u64,
        false_negatives: result.unmatched_truths.len() as u64,
    };
    result
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detect::DetectionClass;

    fn det(min_x: f64, max_x: f64, score: f32, height_m: Option<f64>) -> Detection {
        Detection {
            footprint: Footprint::axis_aligned(min_x, 0.0, max_x, 1.0),
            score,
            class: DetectionClass::Scaffold,
            height_m,
        }
    }

    fn truth(id: u32, min_x: f64, max_x: f64, height_m: f64) -> TruthObject {
        TruthObject {
            id,
            footprint: Footprint::axis_aligned(min_x, 0.0, max_x, 1.0),
            height_m,
        }
    }

    #[test]
    fn precision_recall_f1_of_a_small_site_by_hand() {
        // Three scaffolds; four detections: two good ones, one duplicate of the first (lower
        // score, so it comes second and finds its truth taken), one on empty ground.
        let truths = [
            truth(1, 0.0, 10.0, 8.0),
            truth(2, 20.0, 26.0, 6.0),
            truth(3, 40.0, 44.0, 4.0),
        ];
        let detections = [
            det(0.5, 10.5, 0.9, Some(8.5)),  // IoU 9.5 / 10.5 with truth 1
            det(20.0, 25.0, 0.8, Some(5.0)), // IoU 5 / 6 with truth 2
            det(0.0, 9.0, 0.7, None),        // truth 1 again: taken
            det(60.0, 62.0, 0.95, None),     // nothing there
        ];
        let m = match_detections(&detections, &truths, IouKind::Oriented, 0.5);
        assert_eq!(
            m.counts,
            DetectionCounts {
                true_positives: 2,
                false_positives: 2,
                false_negatives: 1
            }
        );
        assert_eq!(m.unmatched_detections, vec![2, 3]);
        assert_eq!(m.unmatched_truths, vec![2]);
        // P = 2/4, R = 2/3, F1 = 4 / (4 + 2 + 1).
        assert_eq!(m.counts.precision(), Some(0.5));
        assert_eq!(m.counts.recall(), Some(2.0 / 3.0));
        assert_eq!(m.counts.f1(), Some(4.0 / 7.0));
        let first = m.pairs[0];
        assert_eq!((first.detection, first.truth), (0, 0));
        assert!((first.iou - 9.5 / 10.5).abs() < 1e-12);
        assert!((first.position_error_m - 0.5).abs() < 1e-12);
        assert_eq!(first.height_error_m, Some(0.5));
        assert_eq!(m.pairs[1].height_error_m, Some(-1.0));
    }

    #[test]
    fn a_box_below_the_iou_threshold_is_a_miss_and_a_false_alarm() {
        // Half-shifted: IoU 1/3.
        let m = match_detections(
            &[det(5.0, 15.0, 0.9, None)],
            &[truth(1, 0.0, 10.0, 5.0)],
            IouKind::AxisAligned,
            DEFAULT_IOU_THRESHOLD,
        );
        assert_eq!(
            (
                m.counts.true_positives,
                m.counts.false_positives,
                m.counts.false_negatives
            ),
            (0, 1, 1)
        );
    }

    #[test]
    fn a_detection_of_an_ignored_truth_counts_neither_way() {
        let truths = [
            truth(1, 0.0, 10.0, 5.0),
            truth(2, 20.0, 30.0, 5.0),
            truth(3, 40.0, 50.0, 5.0),
        ];
        let detections = [det(0.0, 10.0, 0.9, None), det(20.0, 30.0, 0.8, None)];
        // Truth 2 and 3 were barely seen: the detection of 2 is ignored, missing 3 is no miss.
        let m = match_detections_ignoring(
            &detections,
            &truths,
            &[false, true, true],
            IouKind::Oriented,
            0.5,
        );
        assert_eq!(
            (
                m.counts.true_positives,
                m.counts.false_positives,
                m.counts.false_negatives
            ),
            (1, 0, 0)
        );
        assert_eq!(m.ignored_detections, vec![1]);
        assert!(m.unmatched_truths.is_empty());
    }

    #[test]
    fn sites_sum_before_the_ratios_and_empty_sites_are_not_zero() {
        let empty = DetectionCounts::default();
        assert_eq!(
            (empty.precision(), empty.recall(), empty.f1()),
            (None, None, None)
        );
        let only_false_alarms = DetectionCounts {
            false_positives: 2,
            ..empty
        };
        assert_eq!(only_false_alarms.precision(), Some(0.0));
        assert_eq!(only_false_alarms.recall(), None, "nothing to find");
        assert_eq!(only_false_alarms.f1(), Some(0.0));
        let good = DetectionCounts {
            true_positives: 8,
            false_positives: 0,
            false_negatives: 2,
        };
        let total = DetectionCounts::sum([&good, &empty, &only_false_alarms]);
        assert_eq!(total.precision(), Some(0.8));
        assert_eq!(total.recall(), Some(0.8));
    }
}
