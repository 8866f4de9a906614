//! Evaluation against ground truth: detection precision, recall and F1 at IoU, visibility, and
//! how much of each scaffold's surface a mission saw (coverage).
//!
//! Owns the IoU of ground footprints (axis-aligned boxes as the paper's BEV boxes, and exact
//! oriented rectangles), greedy one-to-one matching of detections to truths with the matched
//! pairs' position and height errors, the sum of counts over sites, and the rule of which truth
//! scaffold runs count as visible. Definitions: docs/metrics.md. Only evaluation and tests read
//! ground truth; the mission never calls this module. Does not own detection itself (`detect`).

mod coverage;
mod detection;
mod iou;
mod visibility;

pub use coverage::{CoverageCounter, CoverageParams, ScaffoldCoverage};
pub use detection::{
    DEFAULT_IOU_THRESHOLD, DetectionCounts, DetectionMatch, MatchedPair, TruthObject,
    match_detections, match_detections_ignoring,
};
pub use iou::{
    IouKind, clip_convex, intersection_area_m2, iou_axis_aligned, iou_oriented, polygon_area_m2,
};
pub use visibility::{
    RunVisibility, Visibility, VisibilityError, VisibilityParams, run_visibility, scaffold_runs,
};
