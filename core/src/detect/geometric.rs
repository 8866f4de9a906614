//! The geometric scaffold detector: the default detector, no model file.
//!
//! Owns [`GeometricDetector`], its [`GeometricParams`] and the [`Candidate`]s it weighs. On the
//! BEV's height plane it keeps the pixels above `min_height_m`, joins them into blobs
//! (8-connected), peels every blob into straight arms no deeper than `max_depth_m` (an L or a
//! corner wrap is two or three runs, as the ground truth counts them; `runs`), fits each arm its
//! minimum-area rectangle (the yaw follows the structure) and keeps the arms that look like a
//! scaffold run: as deep as one or two bays, long enough for a bay, tall (its top above
//! `min_top_m`), and filled inside (decks, ledgers and transoms seen from below), where a
//! container or a truck shows only its walls, its roof being above the sensor. Its own tall
//! pixels must also cover the rectangle: a rectangle fitted skew across part of an L joint
//! holds a diagonal band, and a tree crown seen from one side is a squat, round-edged blob. A
//! short arm must reach into three corners of its rectangle: a crown seen past its middle, a
//! disc cut by a chord, fills its rectangle as well as a tower does, but not its corners.
//!
//! Does not own the BEV (`bev`), suppression of overlapping detections (`nms`, which it calls)
//! nor the registry (`scaffold`).

mod runs;

use super::{DetectError, DetectInput, Detection, DetectionClass, Detector, nms};
use crate::metrics::IouKind;
use crate::types::Footprint;

pub use runs::{components, min_area_rect, peel_arms};

/// The detector's few parameters; the defaults are what the tests and the evaluation use.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct GeometricParams {
    /// A pixel is structure above this height above ground. 1.6 m: under a scaffold's first
    /// lift (ledgers and deck at 1.9-2.1 m), so a run's standards join up; over people (and
    /// most of their heads), material stacks and the ground's roughness.
    pub min_height_m: f32,
    /// A run's top (98th percentile of its pixel heights) is at least this. 3.8 m: scaffolds
    /// stand 4 m or more; pipe racks (up to 3.6 m), trucks (3.2 m) and containers (2.6 m) less.
    pub min_top_m: f32,
    /// Depth across a run, metres. 0.6..3.3: one or two bays of 0.7-1.3 m plus tube ends and
    /// covers; a wall (0.3 m), a fence or a hoarding's face is thinner, a building deeper.
    pub depth_m: [f64; 2],
    /// Least length of a run. 1.6 m: one bay (1.8 m) with a little missing at the ends.
    pub min_length_m: f64,
    /// Least share of the rectangle's pixels, away from its edges, that hold any point. 0.7: a
    /// scaffold's decks and transoms fill it; a container or a vehicle is hollow in the BEV, and
    /// what is seen of a building's rooms through its windows is patchy.
    pub min_interior_fill: f64,
    /// Least ratio of length to depth. 1.3: a run is longer than deep (a one-bay tower is
    /// 1.8 m x 1.3 m at its squarest); a tree crown is round.
    pub min_aspect: f64,
    /// A blob deeper than `depth_m` both ways whose rectangle is at least this full is a
    /// building (walls and what is seen through its windows), not an L. 0.5: an L or a corner
    /// wrap fills well under half of its rectangle.
    pub max_blob_fill: f64,
    /// Least share of the rectangle that the arm's own tall pixels cover. 0.5: a scaffold run
    /// fills its rectangle (0.6-0.95 on the development sites); a rectangle that came out
    /// skewed across a piece of an L joint or a wall holds a diagonal band of it, about half.
    pub min_mask_fill: f64,
    /// A squat arm (shorter than this many times its depth) must cover at least
    /// `squat_min_mask_fill` of its rectangle, or hold all four of its corners. 1.8 and 0.7: a
    /// disc covers pi/4 of its square and a tree crown seen from one side less (0.5-0.65 on the
    /// development sites), while a short scaffold run or a tower is a filled rectangle (0.78 and
    /// up). A partly erected run (one bay up to its top, the next only standards and the first
    /// lift's ledgers) covers less, but its end standards hold the four corners, which no crown
    /// does (a disc none, a crown seen from one side at most the two on its chord). On sites
    /// 0-99, of the 21 arms under both bars, the one true run (site 8's, 4.7 m x 2.8 m, 0.57
    /// covered) held four corners, the crowns at most three.
    pub squat_aspect: f64,
    pub squat_min_mask_fill: f64,
    /// An arm no longer than this must hold tall pixels in at least three of the four corners
    /// of its rectangle (within [`CORNER_M`] of both edges). 6 m: the widest tree crown the
    /// simulator grows is 5.6 m. A crown seen past its middle is a disc cut by a chord: it
    /// fills its rectangle to 0.7-0.85 (it passes the squat test), but its round side leaves
    /// two corners empty and its chord side at most two held, while a run's corners are its
    /// end standards (three: one may be hidden, or cut off where an L was peeled).
    pub round_max_length_m: f64,
}

impl Default for GeometricParams {
    fn default() -> Self {
        Self {
            min_height_m: 1.6,
            min_top_m: 3.8,
            depth_m: [0.6, 3.3],
            min_length_m: 1.6,
            min_interior_fill: 0.7,
            min_aspect: 1.3,
            max_blob_fill: 0.5,
            min_mask_fill: 0.5,
            squat_aspect: 1.8,
            squat_min_mask_fill: 0.7,
            round_max_length_m: 6.0,
        }
    }
}

/// Bin of the band search when peeling arms: two BEV pixels at the default 0.05 m.
const PEEL_BIN_M: f64 = 0.1;
/// At most this many arms per blob (a corner wrap has three).
const MAX_ARMS: usize = 8;
/// Blobs of fewer pixels are noise (0.25 m^2 at 0.05 m/px).
const MIN_BLOB_PX: usize = 100;
/// A rectangle's corner is held when a tall pixel lies within this of both edges there. 0.3 m:
/// a standard (0.05 m) and a pixel or two of jitter in the fitted rectangle, and well under the
/// 0.41 r that a disc of radius r leaves empty along its square's diagonal (0.5 m and more for
/// the crowns of the simulator's trees).
pub const CORNER_M: f64 = 0.3;

/// One straight arm and what the detector measured on it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Candidate {
    pub footprint: Footprint,
    /// 98th percentile of the arm's pixel heights above ground.
    pub top_m: f32,
    /// Highest pixel of the arm.
    pub max_height_m: f32,
    /// Share of the pixels inside the rectangle (shrunk by a pixel row) that hold a point.
    pub interior_fill: f64,
    /// Share of the rectangle's area that the arm's tall pixels cover.
    pub mask_fill: f64,
    /// How many of the rectangle's four corners hold one of the arm's tall pixels
    /// ([`CORNER_M`]).
    pub corners: u8,
    pub pixels: usize,
    /// Whether it passed every test; `reason` says the first it failed.
    pub accepted: bool,
    pub reason: &'static str,
}

/// Finds scaffold runs in the BEV by their geometry (see the module doc).
#[derive(Debug, Clone, Default)]
pub struct GeometricDetector {
    pub params: GeometricParams,
}

impl GeometricDetector {
    pub fn new(params: GeometricParams) -> Self {
        Self { params }
    }

    /// Every straight arm found, accepted or not, with its measurements.
    pub fn candidates(&self, input: &DetectInput) -> Result<Vec<Candidate>, DetectError> {
        input.validate()?;
        let p = &self.params;
        let (w, r) = (input.width, input.resolution_m);
        let mask: Vec<bool> = input
            .height_above_ground_m
            .iter()
            .map(|&h| h >= p.min_height_m)
            .collect();
        let mut out = Vec::new();
        for blob in runs::components(&mask, w) {
            if blob.len() < MIN_BLOB_PX {
                continue;
            }
            let centre = |i: usize| input.pixel_center_m(i % w, i / w);
            let pts: Vec<(f64, f64)> = blob.iter().map(|&i| centre(i)).collect();
            if let Some(rect) = runs::min_area_rect(&pts, 0.5 * r) {
                let fill = pts.len() as f64 * r * r / rect.area_m2().max(1e-9);
                if rect.depth_m > p.depth_m[1] && fill >= p.max_blob_fill {
                    continue;
                }
            }
            for arm in runs::peel_arms(&pts, p.depth_m[1], PEEL_BIN_M, MAX_ARMS) {
                let arm_pts: Vec<(f64, f64)> = arm.iter().map(|&k| pts[k]).collect();
                let Some(footprint) = runs::min_area_rect(&arm_pts, 0.5 * r) else {
                    continue;
                };
                let mut heights: Vec<f32> = arm
                    .iter()
                    .map(|&k| input.height_above_ground_m[blob[k]])
                    .collect();
                heights.sort_by(f32::total_cmp);
                let top_m = heights[((heights.len() - 1) as f64 * 0.98) as usize];
                let max_height_m = heights.last().copied().unwrap_or(0.0);
                let interior_fill = interior_fill(input, &footprint);
                let mask_fill = arm.len() as f64 * r * r / footprint.area_m2().max(1e-9);
                let mut c = Candidate {
                    footprint,
                    top_m,
                    max_height_m,
                    interior_fill,
                    mask_fill,
                    corners: corners_held(&footprint, &arm_pts),
                    pixels: arm.len(),
                    accepted: false,
                    reason: "",
                };
                c.reason = self.verdict(&c);
                c.accepted = c.reason == "scaffold";
                out.push(c);
            }
        }
        Ok(out)
    }

    /// "scaffold", or the first test the candidate fails.
    fn verdict(&self, c: &Candidate) -> &'static str {
        let p = &self.params;
        let f = &c.footprint;
        if f.depth_m < p.depth_m[0] {
            "thinner than a bay (wall, fence, hoarding)"
        } else if f.depth_m > p.depth_m[1] {
            "deeper than two bays"
        } else if f.length_m < p.min_length_m {
            "shorter than a bay"
        } else if f.length_m < p.min_aspect * f.depth_m {
            "round (a tree crown)"
        } else if c.top_m < p.min_top_m {
            "too low"
        } else if c.interior_fill < p.min_interior_fill {
            "hollow"
        } else if c.mask_fill < p.min_mask_fill {
            "skewed (the rectangle holds a diagonal band)"
        } else if f.length_m < p.squat_aspect * f.depth_m
            && c.mask_fill < p.squat_min_mask_fill
            && c.corners < 4
        {
            "rounded (part of a tree crown)"
        } else if f.length_m <= p.round_max_length_m && c.corners < 3 {
            "corners empty (a tree crown seen past its middle)"
        } else {
            "scaffold"
        }
    }
}

/// How many of the four corners of `f` have a point of `pts` within [`CORNER_M`] of both
/// edges there.
fn corners_held(f: &Footprint, pts: &[(f64, f64)]) -> u8 {
    let (du, dv) = (0.5 * f.length_m - CORNER_M, 0.5 * f.depth_m - CORNER_M);
    let mut held = [false; 4];
    for &(x, y) in pts {
        let (u, v) = f.local(x, y);
        if u.abs() >= du && v.abs() >= dv {
            held[usize::from(u > 0.0) * 2 + usize::from(v > 0.0)] = true;
        }
    }
    held.iter().filter(|&&h| h).count() as u8
}

/// Share of the pixels whose centre lies inside `f` shrunk by one pixel that hold a point.
fn interior_fill(input: &DetectInput, f: &Footprint) -> f64 {
    let r = input.resolution_m;
    let inner = Footprint {
        length_m: (f.length_m - 2.0 * r).max(r),
        depth_m: (f.depth_m - 2.0 * r).max(r),
        ..*f
    };
    let (x0, y0, x1, y1) = inner.aabb();
    let (Some((c0, r0)), Some((c1, r1))) = (
        input.pixel_of(x0.max(input.left_x_m), y1.min(input.top_y_m - 1e-9)),
        input.pixel_of(
            x1.min(input.left_x_m + input.width as f64 * r - 1e-9),
            y0.max(input.top_y_m - input.height as f64 * r),
        ),
    ) else {
        return 0.0;
    };
    let (mut inside, mut filled) = (0usize, 0usize);
    for row in r0..=r1 {
        for col in c0..=c1 {
            let (x, y) = input.pixel_center_m(col, row);
            if inner.contains(x, y, 0.0) {
                inside += 1;
                if input.density[row * input.width + col] > 0.0 {
                    filled += 1;
                }
            }
        }
    }
    if inside == 0 {
        0.0
    } else {
        filled as f64 / inside as f64
    }
}

impl Detector for GeometricDetector {
    fn detect(&mut self, input: &DetectInput) -> Result<Vec<Detection>, DetectError> {
        let p = &self.params;
        let detections: Vec<Detection> = self
            .candidates(input)?
            .into_iter()
            .filter(|c| c.accepted)
            .map(|c| {
                // Surer the taller above the threshold and the fuller inside.
                let tall = ((c.top_m - p.min_top_m) / 4.0).clamp(0.0, 1.0);
                let score = 0.5 + 0.25 * tall + 0.25 * c.interior_fill.clamp(0.0, 1.0) as f32;
                Detection {
                    footprint: c.footprint,
                    score,
                    class: DetectionClass::Scaffold,
                    height_m: Some(f64::from(c.max_height_m)),
                }
            })
            .collect();
        Ok(nms(&detections, 0.5, IouKind::Oriented))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::Time;

    /// A hand-made BEV of 40 m x 30 m at 0.05 m/px, map x in [-20, 20], y in [-15, 15].
    struct Planes {
        width: usize,
        height: usize,
        height_m: Vec<f32>,
        density: Vec<f32>,
    }

    impl Planes {
        fn new() -> Planes {
            let (width, height) = (800, 600);
            Planes {
                width,
                height,
                height_m: vec![0.0; width * height],
                density: vec![0.0; width * height],
            }
        }

        fn input(&self) -> DetectInput<'_> {
            DetectInput {
                stamp: Time::ZERO,
                width: self.width,
                height: self.height,
                resolution_m: 0.05,
                left_x_m: -20.0,
                top_y_m: 15.0,
                height_above_ground_m: &self.height_m,
                density: &self.density,
                intensity: &self.density,
            }
        }

        /// Empties every pixel whose centre is in `f`.
        fn clear(&mut self, f: &Footprint) {
            for row in 0..self.height {
                for col in 0..self.width {
                    let (x, y) = self.input().pixel_center_m(col, row);
                    if f.contains(x, y, 0.0) {
                        self.height_m[row * self.width + col] = 0.0;
                        self.density[row * self.width + col] = 0.0;
                    }
                }
            }
        }

        /// Raises every pixel whose centre is in `f` to `height_m` (and `density`).
        fn paint(&mut self, f: &Footprint, height_m: f32, density: f32) {
            for row in 0..self.height {
                for col in 0..self.width {
                    let (x, y) = self.input().pixel_center_m(col, row);
                    if f.contains(x, y, 0.0) {
                        let i = row * self.width + col;
                        self.height_m[i] = self.height_m[i].max(height_m);
                        self.density[i] = self.density[i].max(density);
                    }
                }
            }
        }
    }

    /// A rectangle in the frame of a run at (cx, cy) turned by `yaw_rad`: centred at (u, v).
    fn rect(cx: f64, cy: f64, yaw_rad: f64, u: f64, v: f64, len: f64, dep: f64) -> Footprint {
        let (c, s) = (yaw_rad.cos(), yaw_rad.sin());
        Footprint {
            center_x_m: cx + c * u - s * v,
            center_y_m: cy + s * u + c * v,
            length_m: len,
            depth_m: dep,
            yaw_rad,
        }
    }

    /// A 10 m run of five 2 m bays, 1.2 m deep, 8 m tall: standards every 2 m on both faces,
    /// ledgers along both faces, transoms at every standard, decks (seen from below) between.
    fn paint_scaffold(p: &mut Planes, cx: f64, cy: f64, yaw_rad: f64) {
        p.paint(&rect(cx, cy, yaw_rad, 0.0, 0.0, 10.0, 1.2), 2.0, 0.3);
        for face in [-0.575, 0.575] {
            p.paint(&rect(cx, cy, yaw_rad, 0.0, face, 10.0, 0.05), 7.0, 0.8);
            for k in 0..=5 {
                let u = -5.0 + 0.025 + k as f64 * 1.99;
                p.paint(&rect(cx, cy, yaw_rad, u, 0.0, 0.05, 1.2), 7.0, 0.8);
                p.paint(&rect(cx, cy, yaw_rad, u, face, 0.05, 0.05), 8.0, 1.0);
            }
        }
    }

    #[test]
    fn a_straight_ten_metre_scaffold_is_found_with_its_yaw_and_footprint() {
        let mut p = Planes::new();
        let yaw = 30f64.to_radians();
        paint_scaffold(&mut p, 2.0, 1.0, yaw);
        let found = GeometricDetector::default()
            .detect(&p.input())
            .expect("valid input");
        assert_eq!(found.len(), 1, "{found:?}");
        let f = found[0].footprint;
        let yaw_err = crate::types::wrap_angle(2.0 * (f.yaw_rad - yaw)).abs() / 2.0;
        assert!(yaw_err < 1f64.to_radians(), "yaw {f:?}");
        assert!(
            (f.length_m - 10.0).abs() < 0.2 && (f.depth_m - 1.2).abs() < 0.2,
            "{f:?}"
        );
        assert!((f.center_x_m - 2.0).abs() < 0.1 && (f.center_y_m - 1.0).abs() < 0.1);
        let iou = crate::metrics::iou_oriented(&f, &rect(2.0, 1.0, yaw, 0.0, 0.0, 10.0, 1.2));
        assert!(iou > 0.85, "IoU {iou}");
        assert_eq!(found[0].height_m, Some(8.0));
        assert!((0.0..=1.0).contains(&found[0].score));
    }

    #[test]
    fn containers_and_a_fence_are_not_scaffolds() {
        let mut p = Planes::new();
        // A 20 ft container (2.59 m) and a stacked pair (5.18 m): walls only, the roof is above
        // the sensor.
        for (cx, h) in [(-12.0, 2.59f32), (-3.0, 5.18)] {
            p.paint(&rect(cx, 8.0, 0.0, 0.0, 0.0, 6.06, 2.44), h, 1.0);
            p.clear(&rect(cx, 8.0, 0.0, 0.0, 0.0, 5.96, 2.34));
        }
        // A mesh fence of 20 m, 2 m tall, with its feet (0.7 m) every 3.5 m.
        p.paint(&rect(0.0, -8.0, 0.1, 0.0, 0.0, 20.0, 0.05), 2.0, 0.6);
        for k in 0..6 {
            let u = -10.0 + k as f64 * 3.5;
            p.paint(&rect(0.0, -8.0, 0.1, u, 0.0, 0.1, 0.7), 0.3, 0.5);
        }
        let detector = GeometricDetector::default();
        let found = detector.clone().detect(&p.input()).expect("valid input");
        assert!(found.is_empty(), "{found:?}");
        let reasons: Vec<&str> = detector
            .candidates(&p.input())
            .expect("valid input")
            .iter()
            .map(|c| c.reason)
            .collect();
        assert!(reasons.contains(&"too low"), "{reasons:?}");
        assert!(reasons.contains(&"hollow"), "{reasons:?}");
    }

    /// A tree crown of `radius_m` at (cx, cy) as the survey sees it from the -y side: the
    /// disc up to `past_m` beyond its centre, less the low ring round the trunk (`hole_m`),
    /// where the BEV holds the ground.
    fn paint_crown(p: &mut Planes, cx: f64, cy: f64, radius_m: f64, past_m: f64, hole_m: f64) {
        for row in 0..p.height {
            for col in 0..p.width {
                let (x, y) = p.input().pixel_center_m(col, row);
                let (dx, dy) = (x - cx, y - cy);
                let r = dx.hypot(dy);
                if dy <= past_m && r <= radius_m {
                    let i = row * p.width + col;
                    p.height_m[i] = if r <= hole_m { 0.0 } else { 6.0 };
                    p.density[i] = 1.0;
                }
            }
        }
    }

    /// The candidate left of x = 0, where the crown tests paint their crown.
    fn crown_candidate(detector: &GeometricDetector, p: &Planes) -> Candidate {
        detector
            .candidates(&p.input())
            .expect("valid input")
            .into_iter()
            .find(|c| c.footprint.center_x_m < 0.0)
            .expect("the crown is a candidate")
    }

    #[test]
    fn a_tree_crown_seen_past_its_middle_leaves_its_corners_empty() {
        let mut p = Planes::new();
        // A 1.4 m crown at 6 m seen 0.6 m past its middle, round a 0.3 m trunk: a 2.8 m x
        // 2.0 m blob that fills about 0.8 of its rectangle, as a tower would.
        paint_crown(&mut p, -8.0, 0.0, 1.4, 0.6, 0.3);
        // A one-bay tower, 1.8 m x 1.3 m, and a two-bay one, 3.8 m x 1.3 m, turned 25 deg.
        p.paint(&rect(2.0, 0.0, 0.0, 0.0, 0.0, 1.8, 1.3), 6.0, 0.9);
        p.paint(&rect(10.0, 0.0, 0.44, 0.0, 0.0, 3.8, 1.3), 6.0, 0.9);
        let detector = GeometricDetector::default();
        let crown = crown_candidate(&detector, &p);
        assert!(crown.mask_fill >= 0.7, "{crown:?}");
        assert!(crown.corners <= 2, "{crown:?}");
        assert_eq!(
            crown.reason, "corners empty (a tree crown seen past its middle)",
            "{crown:?}"
        );
        let found = detector.clone().detect(&p.input()).expect("valid input");
        let mut xs: Vec<f64> = found.iter().map(|d| d.footprint.center_x_m).collect();
        xs.sort_by(f64::total_cmp);
        assert_eq!(xs.len(), 2, "{found:?}");
        assert!(
            (xs[0] - 2.0).abs() < 0.1 && (xs[1] - 10.0).abs() < 0.1,
            "{found:?}"
        );
    }

    #[test]
    fn a_partly_erected_run_holds_its_corners_and_is_a_scaffold() {
        let mut p = Planes::new();
        // Two bays, 4.6 m x 2.8 m in all: the first 6 m tall and decked; the second only its
        // standards and the first lift's ledgers (2 m) round a low base (0.4 m).
        p.paint(&rect(0.0, 0.0, 0.0, -1.15, 0.0, 2.3, 2.8), 6.0, 0.9);
        p.paint(&rect(0.0, 0.0, 0.0, 1.15, 0.0, 2.3, 2.8), 0.4, 0.5);
        for (u, v, len, dep) in [
            (1.15, 1.35, 2.3, 0.1),
            (1.15, -1.35, 2.3, 0.1),
            (2.25, 0.0, 0.1, 2.8),
        ] {
            p.paint(&rect(0.0, 0.0, 0.0, u, v, len, dep), 2.0, 0.9);
        }
        let detector = GeometricDetector::default();
        let candidates = detector.candidates(&p.input()).expect("valid input");
        let run = candidates
            .iter()
            .max_by_key(|c| c.pixels)
            .expect("the run is a candidate");
        let f = &run.footprint;
        assert!(f.length_m < 1.8 * f.depth_m, "squat: {run:?}");
        assert!(run.mask_fill < 0.7, "{run:?}");
        assert_eq!(run.corners, 4, "{run:?}");
        assert_eq!(run.reason, "scaffold", "{run:?}");
    }

    #[test]
    fn a_tree_crown_seen_from_one_side_is_not_a_scaffold_tower() {
        let mut p = Planes::new();
        // A 1.4 m crown at 6 m, seen 0.3 m past its middle, round a 0.5 m trunk ring: a squat
        // 2.8 m x 1.7 m blob that covers about 0.64 of its rectangle.
        paint_crown(&mut p, -8.0, 0.0, 1.4, 0.3, 0.5);
        // A two-bay tower, 3.8 m x 1.3 m, 6 m tall, decked at every lift.
        p.paint(&rect(8.0, 0.0, 0.4, 0.0, 0.0, 3.8, 1.3), 6.0, 0.9);
        let detector = GeometricDetector::default();
        let crown = crown_candidate(&detector, &p);
        assert_eq!(crown.reason, "rounded (part of a tree crown)", "{crown:?}");
        assert!(crown.mask_fill < 0.7, "{crown:?}");
        let found = detector.clone().detect(&p.input()).expect("valid input");
        assert_eq!(found.len(), 1, "{found:?}");
        assert!(
            (found[0].footprint.center_x_m - 8.0).abs() < 0.1,
            "{found:?}"
        );
    }
}
