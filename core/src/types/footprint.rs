//! Oriented rectangles on the ground plane and angle wrapping.
//!
//! Owns [`Footprint`]: what a scaffold, a building or a detection covers on the ground (map
//! frame, metres, yaw counter-clockwise from +x). Ground truth, detectors, the registry and the
//! metrics all speak it. Polygon overlap (IoU) lives in `metrics`, not here.

use serde::{Deserialize, Serialize};

/// An oriented rectangle on the ground: `length_m` along `yaw_rad`, `depth_m` across.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Footprint {
    pub center_x_m: f64,
    pub center_y_m: f64,
    pub length_m: f64,
    pub depth_m: f64,
    pub yaw_rad: f64,
}

impl Footprint {
    /// An axis-aligned footprint from its min and max corners (length along x).
    pub fn axis_aligned(min_x_m: f64, min_y_m: f64, max_x_m: f64, max_y_m: f64) -> Footprint {
        Footprint {
            center_x_m: 0.5 * (min_x_m + max_x_m),
            center_y_m: 0.5 * (min_y_m + max_y_m),
            length_m: (max_x_m - min_x_m).abs(),
            depth_m: (max_y_m - min_y_m).abs(),
            yaw_rad: 0.0,
        }
    }

    /// The four corners, counter-clockwise.
    pub fn corners(&self) -> [(f64, f64); 4] {
        let (c, s) = (self.yaw_rad.cos(), self.yaw_rad.sin());
        let (hl, hd) = (self.length_m * 0.5, self.depth_m * 0.5);
        [(-hl, -hd), (hl, -hd), (hl, hd), (-hl, hd)].map(|(u, v)| {
            (
                self.center_x_m + c * u - s * v,
                self.center_y_m + s * u + c * v,
            )
        })
    }

    pub fn area_m2(&self) -> f64 {
        self.length_m * self.depth_m
    }

    /// The axis-aligned box that holds the rectangle: `(min_x, min_y, max_x, max_y)`.
    pub fn aabb(&self) -> (f64, f64, f64, f64) {
        self.corners().iter().fold(
            (
                f64::INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::NEG_INFINITY,
            ),
            |(x0, y0, x1, y1), &(x, y)| (x0.min(x), y0.min(y), x1.max(x), y1.max(y)),
        )
    }

    /// (x, y) in the rectangle's own axes: `u` along the length, `v` across, from the centre.
    pub fn local(&self, x: f64, y: f64) -> (f64, f64) {
        let (c, s) = (self.yaw_rad.cos(), self.yaw_rad.sin());
        let (dx, dy) = (x - self.center_x_m, y - self.center_y_m);
        (c * dx + s * dy, -s * dx + c * dy)
    }

    /// Whether (x, y) lies inside (or within `margin_m` of) the rectangle.
    pub fn contains(&self, x: f64, y: f64, margin_m: f64) -> bool {
        let (u, v) = self.local(x, y);
        u.abs() <= self.length_m * 0.5 + margin_m && v.abs() <= self.depth_m * 0.5 + margin_m
    }

    /// Rounds lengths to the micrometre and the yaw (wrapped into (-pi, pi]) to the
    /// microradian, so that JSON parses back to exactly these numbers.
    pub fn round(&mut self) {
        for v in [
            &mut self.center_x_m,
            &mut self.center_y_m,
            &mut self.length_m,
            &mut self.depth_m,
        ] {
            *v = (*v * 1e6).round() / 1e6;
        }
        self.yaw_rad = (wrap_angle(self.yaw_rad) * 1e6).round() / 1e6;
    }
}

/// An angle in (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let w = a.rem_euclid(TAU);
    if w > PI { w - TAU } else { w }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_turned_rectangle_holds_its_centre_and_not_a_point_past_its_end() {
        let f = Footprint {
            center_x_m: 2.0,
            center_y_m: 1.0,
            length_m: 4.0,
            depth_m: 1.0,
            yaw_rad: std::f64::consts::FRAC_PI_2,
        };
        assert!(f.contains(2.0, 1.0, 0.0));
        assert!(f.contains(2.0, 2.9, 0.0), "along the length, now along +y");
        assert!(!f.contains(3.0, 1.0, 0.0), "across, beyond half the depth");
        assert!(f.contains(2.55, 1.0, 0.1));
        let (x0, y0, x1, y1) = f.aabb();
        assert!((x0 - 1.5).abs() < 1e-9 && (x1 - 2.5).abs() < 1e-9);
        assert!((y0 + 1.0).abs() < 1e-9 && (y1 - 3.0).abs() < 1e-9);
        assert!((f.area_m2() - 4.0).abs() < 1e-12);
    }

    #[test]
    fn angles_wrap_into_the_half_open_interval() {
        use std::f64::consts::PI;
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(0.5) - 0.5).abs() < 1e-12);
    }
}
