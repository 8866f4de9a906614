//! Intersection over union of ground footprints, axis-aligned and oriented.
//!
//! Oriented IoU is exact: the intersection of two convex polygons by Sutherland-Hodgman
//! clipping, its area by the shoelace formula. Axis-aligned IoU is that of each footprint's
//! axis-aligned bounding box (what the paper's upright BEV boxes measure). A pair whose union has
//! no area (both footprints degenerate) has IoU 0: nothing was covered, so nothing matches.

use crate::types::Footprint;

/// Which overlap a comparison uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IouKind {
    /// The axis-aligned bounding boxes of the footprints (seed 0's BEV boxes, VOC-style).
    AxisAligned,
    /// The oriented rectangles themselves.
    Oriented,
}

impl IouKind {
    pub fn iou(self, a: &Footprint, b: &Footprint) -> f64 {
        match self {
            IouKind::AxisAligned => iou_axis_aligned(a, b),
            IouKind::Oriented => iou_oriented(a, b),
        }
    }
}

/// IoU of the axis-aligned bounding boxes of `a` and `b`, in 0..1.
pub fn iou_axis_aligned(a: &Footprint, b: &Footprint) -> f64 {
    let (ax0, ay0, ax1, ay1) = a.aabb();
    let (bx0, by0, bx1, by1) = b.aabb();
    let w = (ax1.min(bx1) - ax0.max(bx0)).max(0.0);
    let h = (ay1.min(by1) - ay0.max(by0)).max(0.0);
    let inter = w * h;
    let union = (ax1 - ax0) * (ay1 - ay0) + (bx1 - bx0) * (by1 - by0) - inter;
    ratio(inter, union)
}

/// Exact IoU of the oriented rectangles `a` and `b`, in 0..1.
pub fn iou_oriented(a: &Footprint, b: &Footprint) -> f64 {
    let inter = intersection_area_m2(a, b);
    let union = a.area_m2().abs() + b.area_m2().abs() - inter;
    ratio(inter, union)
}

fn ratio(inter: f64, union: f64) -> f64 {
    let v = inter / union;
    if union > 0.0 && v.is_finite() {
        v.clamp(0.0, 1.0)
    } else {
        0.0
    }
}

/// Area of the intersection of two oriented rectangles, m².
pub fn intersection_area_m2(a: &Footprint, b: &Footprint) -> f64 {
    let clipped = clip_convex(&ccw_corners(a), &ccw_corners(b));
    polygon_area_m2(&clipped).abs()
}

/// The corners counter-clockwise, whatever the signs of length and depth.
fn ccw_corners(f: &Footprint) -> [(f64, f64); 4] {
    let mut c = f.corners();
    if polygon_area_m2(&c) < 0.0 {
        c.reverse();
    }
    c
}

/// Signed shoelace area (positive for counter-clockwise vertices).
pub fn polygon_area_m2(polygon: &[(f64, f64)]) -> f64 {
    let n = polygon.len();
    let twice: f64 = (0..n)
        .map(|i| {
            let (x0, y0) = polygon[i];
            let (x1, y1) = polygon[(i + 1) % n];
            x0 * y1 - x1 * y0
        })
        .sum();
    0.5 * twice
}

/// Sutherland-Hodgman: `subject` clipped by the convex, counter-clockwise polygon `clip`. Points
/// on a clip edge count as inside, so touching polygons give a zero-area result.
pub fn clip_convex(subject: &[(f64, f64)], clip: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut output: Vec<(f64, f64)> = subject.to_vec();
    let n = clip.len();
    for i in 0..n {
        if output.is_empty() {
            break;
        }
        let (e0, e1) = (clip[i], clip[(i + 1) % n]);
        // > 0 left of the edge (inside for a counter-clockwise clip polygon).
        let side = |p: (f64, f64)| (e1.0 - e0.0) * (p.1 - e0.1) - (e1.1 - e0.1) * (p.0 - e0.0);
        let input = std::mem::take(&mut output);
        for j in 0..input.len() {
            let (p, q) = (input[j], input[(j + 1) % input.len()]);
            let (sp, sq) = (side(p), side(q));
            if sp >= 0.0 {
                output.push(p);
            }
            if (sp >= 0.0) != (sq >= 0.0) {
                let t = sp / (sp - sq);
                output.push((p.0 + t * (q.0 - p.0), p.1 + t * (q.1 - p.1)));
            }
        }
    }
    output
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_1_SQRT_2, FRAC_PI_4, SQRT_2};

    fn rect(cx: f64, cy: f64, length: f64, depth: f64, yaw: f64) -> Footprint {
        Footprint {
            center_x_m: cx,
            center_y_m: cy,
            length_m: length,
            depth_m: depth,
            yaw_rad: yaw,
        }
    }

    fn both(a: &Footprint, b: &Footprint) -> (f64, f64) {
        (iou_axis_aligned(a, b), iou_oriented(a, b))
    }

    fn close(got: f64, want: f64) {
        assert!((got - want).abs() < 1e-9, "got {got}, want {want}");
    }

    #[test]
    fn identical_footprints_have_iou_one() {
        let a = rect(3.0, -2.0, 10.0, 1.2, 0.7);
        close(iou_oriented(&a, &a), 1.0);
        close(iou_axis_aligned(&a, &a), 1.0);
    }

    #[test]
    fn disjoint_footprints_have_iou_zero() {
        let a = rect(0.0, 0.0, 2.0, 1.0, 0.3);
        let b = rect(10.0, 0.0, 2.0, 1.0, -0.3);
        assert_eq!(both(&a, &b), (0.0, 0.0));
    }

    #[test]
    fn a_rectangle_shifted_by_half_its_length_has_iou_one_third() {
        // 2 x 1 and the same shifted by 1 along x: intersection 1, union 3.
        let (aa, or) = both(
            &rect(0.0, 0.0, 2.0, 1.0, 0.0),
            &rect(1.0, 0.0, 2.0, 1.0, 0.0),
        );
        close(aa, 1.0 / 3.0);
        close(or, 1.0 / 3.0);
    }

    #[test]
    fn a_square_turned_45_degrees_inside_a_square() {
        // The 2 x 2 square and the square on its edge midpoints (side sqrt 2, area 2).
        let outer = rect(0.0, 0.0, 2.0, 2.0, 0.0);
        let inner = rect(0.0, 0.0, SQRT_2, SQRT_2, FRAC_PI_4);
        close(iou_oriented(&outer, &inner), 0.5);
        // The inner square's bounding box is the outer square.
        close(iou_axis_aligned(&outer, &inner), 1.0);
        // Two 2 x 2 squares, one turned 45 deg: the octagon of area 8 sqrt 2 - 8, IoU 1 / sqrt 2.
        let turned = rect(0.0, 0.0, 2.0, 2.0, FRAC_PI_4);
        close(intersection_area_m2(&outer, &turned), 8.0 * SQRT_2 - 8.0);
        close(iou_oriented(&outer, &turned), FRAC_1_SQRT_2);
        // Its bounding box is 2 sqrt 2 wide (area 8) and holds the outer square: 4 / 8.
        close(iou_axis_aligned(&outer, &turned), 0.5);
    }

    #[test]
    fn a_tiny_sliver_of_overlap_is_a_tiny_iou() {
        // Two unit squares overlapping by 1e-6 m along x: intersection 1e-6, union 2 - 1e-6.
        let a = rect(0.0, 0.0, 1.0, 1.0, 0.0);
        let b = rect(1.0 - 1e-6, 0.0, 1.0, 1.0, 0.0);
        let want = 1e-6 / (2.0 - 1e-6);
        assert!((iou_oriented(&a, &b) - want).abs() < 1e-12);
        assert!((iou_axis_aligned(&a, &b) - want).abs() < 1e-12);
        // Squares that only touch along an edge share no area.
        let touching = rect(1.0, 0.0, 1.0, 1.0, 0.0);
        assert!(iou_oriented(&a, &touching) < 1e-12);
        assert_eq!(iou_axis_aligned(&a, &touching), 0.0);
    }

    #[test]
    fn degenerate_footprints_have_iou_zero() {
        let point = rect(0.0, 0.0, 0.0, 0.0, 0.0);
        let line = rect(0.0, 0.0, 3.0, 0.0, 0.2);
        assert_eq!(both(&point, &point), (0.0, 0.0));
        assert_eq!(both(&line, &line).1, 0.0);
        let square = rect(0.0, 0.0, 1.0, 1.0, 0.0);
        assert_eq!(both(&point, &square), (0.0, 0.0));
        let nan = rect(f64::NAN, 0.0, 1.0, 1.0, 0.0);
        assert_eq!(both(&nan, &square), (0.0, 0.0));
    }

    #[test]
    fn negative_extents_are_the_same_rectangle() {
        let a = rect(0.0, 0.0, 2.0, 1.0, 0.4);
        let flipped = rect(0.0, 0.0, -2.0, 1.0, 0.4);
        close(iou_oriented(&a, &flipped), 1.0);
    }
}
