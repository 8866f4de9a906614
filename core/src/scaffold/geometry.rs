//! Footprint geometry the registry decides by: gap between footprints, axes, and growth.
//!
//! Owns the registry's notion of "the same scaffold" in shapes: the gap between two oriented
//! rectangles (0 when they overlap), the angle between their long axes, and growing one
//! footprint to cover another in its own axes. IoU lives in `metrics`.

use crate::metrics::intersection_area_m2;
use crate::types::{Footprint, wrap_angle};

/// A footprint with `length_m >= depth_m >= 0` and the yaw of its long axis in (-pi/2, pi/2]
/// (a scaffold has no front end, so yaw and yaw + pi are the same).
pub fn canonical(f: &Footprint) -> Footprint {
    let (mut length_m, mut depth_m) = (f.length_m.abs(), f.depth_m.abs());
    let mut yaw = f.yaw_rad;
    if depth_m > length_m {
        std::mem::swap(&mut length_m, &mut depth_m);
        yaw += std::f64::consts::FRAC_PI_2;
    }
    Footprint {
        length_m,
        depth_m,
        yaw_rad: axis_yaw(yaw),
        ..*f
    }
}

/// An axis direction in (-pi/2, pi/2].
fn axis_yaw(yaw_rad: f64) -> f64 {
    0.5 * wrap_angle(2.0 * yaw_rad)
}

/// The angle between two axes (directions modulo pi), in [0, pi/2].
pub fn axis_difference_rad(a_yaw_rad: f64, b_yaw_rad: f64) -> f64 {
    axis_yaw(a_yaw_rad - b_yaw_rad).abs()
}

/// Whether a canonical footprint has a long axis worth trusting: at least `ratio` times longer
/// than deep.
pub fn is_elongated(f: &Footprint, ratio: f64) -> bool {
    f.length_m >= ratio * f.depth_m
}

/// The share of the smaller footprint's area that the two have in common, 0..1 (0 when the
/// smaller has no area).
pub fn overlap_of_smaller(a: &Footprint, b: &Footprint) -> f64 {
    let smaller = a.area_m2().abs().min(b.area_m2().abs());
    if smaller > 0.0 {
        (intersection_area_m2(a, b) / smaller).clamp(0.0, 1.0)
    } else {
        0.0
    }
}

/// The least distance between two oriented rectangles, metres; 0 when they touch or overlap.
pub fn gap_m(a: &Footprint, b: &Footprint) -> f64 {
    let (pa, pb) = (a.corners(), b.corners());
    if !separated(&pa, &pb) {
        return 0.0;
    }
    // Disjoint convex polygons: the least distance is from a corner of one to an edge of the other.
    let mut best = f64::INFINITY;
    for (points, edges) in [(&pa, &pb), (&pb, &pa)] {
        for &p in points.iter() {
            for i in 0..4 {
                best = best.min(point_segment_m(p, edges[i], edges[(i + 1) % 4]));
            }
        }
    }
    best
}

/// Separating axis test on the four edge normals (a rectangle has two per footprint).
fn separated(a: &[(f64, f64); 4], b: &[(f64, f64); 4]) -> bool {
    let axes = [
        (a[1].0 - a[0].0, a[1].1 - a[0].1),
        (a[3].0 - a[0].0, a[3].1 - a[0].1),
        (b[1].0 - b[0].0, b[1].1 - b[0].1),
        (b[3].0 - b[0].0, b[3].1 - b[0].1),
    ];
    axes.iter().any(|&(ax, ay)| {
        let project = |pts: &[(f64, f64); 4]| {
            pts.iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                    let d = p.0 * ax + p.1 * ay;
                    (lo.min(d), hi.max(d))
                })
        };
        let ((a0, a1), (b0, b1)) = (project(a), project(b));
        a1 < b0 || b1 < a0
    })
}

fn point_segment_m(p: (f64, f64), s0: (f64, f64), s1: (f64, f64)) -> f64 {
    let (dx, dy) = (s1.0 - s0.0, s1.1 - s0.1);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p.0 - s0.0) * dx + (p.1 - s0.1) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p.0 - s0.0 - t * dx).hypot(p.1 - s0.1 - t * dy)
}

/// `base` grown to cover `other`, in the axes of a footprint with `yaw_rad` (normally `base`'s
/// own). `other` contributes its extent along the axis from its corners; across, when its axis
/// agrees with `yaw_rad` within `aligned_rad`, only its centre line +- half its depth (so a
/// slightly turned observation of a long run does not fatten the run), else its corners too.
///
/// A `base` turned to another `yaw_rad` (a blob taking the axis of a run seen in it) keeps its
/// length and depth about its centre: covering its own turned corners instead would grow it by
/// up to sqrt 2 at every turn, without bound over many observations of a blob whose runs are
/// seen at changing angles.
pub fn grown(base: &Footprint, other: &Footprint, yaw_rad: f64, aligned_rad: f64) -> Footprint {
    let frame = Footprint { yaw_rad, ..*base };
    let extent = |points: &[(f64, f64)]| {
        points.iter().fold(
            (
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
            ),
            |(u0, u1, v0, v1), &(x, y)| {
                let (u, v) = frame.local(x, y);
                (u0.min(u), u1.max(u), v0.min(v), v1.max(v))
            },
        )
    };
    let (hl, hd) = (0.5 * base.length_m.abs(), 0.5 * base.depth_m.abs());
    let (bu0, bu1, bv0, bv1) = (-hl, hl, -hd, hd);
    let (ou0, ou1, mut ov0, mut ov1) = extent(&other.corners());
    let o = canonical(other);
    if axis_difference_rad(o.yaw_rad, yaw_rad) <= aligned_rad {
        let (_, v) = frame.local(o.center_x_m, o.center_y_m);
        (ov0, ov1) = (v - 0.5 * o.depth_m, v + 0.5 * o.depth_m);
    }
    let (u0, u1, v0, v1) = (bu0.min(ou0), bu1.max(ou1), bv0.min(ov0), bv1.max(ov1));
    let (uc, vc) = (0.5 * (u0 + u1), 0.5 * (v0 + v1));
    let (c, s) = (yaw_rad.cos(), yaw_rad.sin());
    Footprint {
        center_x_m: frame.center_x_m + c * uc - s * vc,
        center_y_m: frame.center_y_m + s * uc + c * vc,
        length_m: u1 - u0,
        depth_m: v1 - v0,
        yaw_rad,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    fn rect(cx: f64, cy: f64, length: f64, depth: f64, yaw: f64) -> Footprint {
        Footprint {
            center_x_m: cx,
            center_y_m: cy,
            length_m: length,
            depth_m: depth,
            yaw_rad: yaw,
        }
    }

    #[test]
    fn gap_between_footprints_is_edge_to_edge() {
        let a = rect(0.0, 0.0, 10.0, 1.0, 0.0);
        assert_eq!(gap_m(&a, &rect(12.0, 0.0, 2.0, 1.0, 0.0)), 11.0 - 5.0);
        assert_eq!(gap_m(&a, &rect(4.0, 0.0, 4.0, 1.0, 0.0)), 0.0, "overlap");
        assert_eq!(
            gap_m(&a, &rect(0.0, 3.5, 10.0, 1.0, 0.0)),
            2.5,
            "side by side"
        );
        // A 2 m square turned 45 deg, its left corner (at x = 8 - sqrt 2) pointing at the end.
        let diamond = rect(8.0, 0.0, 2.0, 2.0, std::f64::consts::FRAC_PI_4);
        assert!((gap_m(&a, &diamond) - (8.0 - 2f64.sqrt() - 5.0)).abs() < 1e-12);
    }

    #[test]
    fn canonical_puts_the_long_side_first() {
        let c = canonical(&rect(1.0, 2.0, 1.0, 6.0, 0.0));
        assert_eq!((c.length_m, c.depth_m), (6.0, 1.0));
        assert!((c.yaw_rad - FRAC_PI_2).abs() < 1e-12);
        assert!(axis_difference_rad(0.1, 0.1 + std::f64::consts::PI) < 1e-12);
        assert!((axis_difference_rad(0.0, 3.0 * FRAC_PI_2) - FRAC_PI_2).abs() < 1e-12);
    }

    #[test]
    fn growing_covers_both_along_and_keeps_the_depth_of_aligned_observations() {
        let base = rect(0.0, 0.0, 4.0, 1.0, 0.0);
        // Slightly turned observation of the next 4 m.
        let next = rect(4.0, 0.05, 4.0, 1.0, 0.03);
        let g = grown(&base, &next, 0.0, 0.2);
        let (x0, _, x1, _) = next.aabb();
        assert!((g.length_m - (x1 + 2.0)).abs() < 1e-12, "{g:?} {x0}");
        assert!(
            (g.depth_m - 1.05).abs() < 1e-12,
            "only the 5 cm offset widens it"
        );
        assert_eq!(g.yaw_rad, 0.0);
    }

    #[test]
    fn a_blob_turned_to_a_run_keeps_its_size_and_does_not_grow_over_many_turns() {
        // A 6 x 5 m blob, observed again and again as a 4 x 1 m run inside it at angles
        // alternating 0 and 45 deg: each turn takes the run's axis.
        let mut f = rect(0.0, 0.0, 6.0, 5.0, 0.0);
        for k in 0..60 {
            let yaw = if k % 2 == 0 {
                std::f64::consts::FRAC_PI_4
            } else {
                0.0
            };
            f = canonical(&grown(&f, &rect(0.0, 0.0, 4.0, 1.0, yaw), yaw, 0.2));
            assert!(
                f.length_m <= 6.0 + 1e-9 && f.depth_m <= 5.0 + 1e-9,
                "turn {k}: {f:?}"
            );
        }
        assert!((f.center_x_m.abs() + f.center_y_m.abs()) < 1e-9);
    }
}
