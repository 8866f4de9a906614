//! 2D laser scans (`sensor_msgs/LaserScan`) and their conversion to points.

use nalgebra::Point2;

use super::Time;

/// One sweep of a 2D laser. Beam `i` points at `angle_min_rad + i * angle_increment_rad`,
/// counter-clockwise from the sensor's x axis (ROS convention).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LaserScan {
    pub stamp: Time,
    pub frame_id: String,
    pub angle_min_rad: f32,
    pub angle_max_rad: f32,
    pub angle_increment_rad: f32,
    /// Time between beams, seconds.
    pub time_increment_s: f32,
    /// Time between scans, seconds.
    pub scan_time_s: f32,
    pub range_min_m: f32,
    pub range_max_m: f32,
    pub ranges_m: Vec<f32>,
    /// Empty when the sensor gives none.
    pub intensities: Vec<f32>,
}

impl LaserScan {
    pub fn beam_angle_rad(&self, i: usize) -> f32 {
        self.angle_min_rad + i as f32 * self.angle_increment_rad
    }

    /// Whether a reading is a real return: finite and within [range_min, range_max].
    pub fn is_valid_range(&self, range_m: f32) -> bool {
        range_m.is_finite() && range_m >= self.range_min_m && range_m <= self.range_max_m
    }

    /// The valid returns as points in the sensor frame, with their beam index.
    pub fn points(&self) -> Vec<(usize, Point2<f32>)> {
        self.ranges_m
            .iter()
            .enumerate()
            .filter(|&(_, &r)| self.is_valid_range(r))
            .map(|(i, &r)| {
                let a = self.beam_angle_rad(i);
                (i, Point2::new(r * a.cos(), r * a.sin()))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn scan(ranges_m: Vec<f32>) -> LaserScan {
        LaserScan {
            angle_min_rad: -std::f32::consts::FRAC_PI_2,
            angle_max_rad: std::f32::consts::FRAC_PI_2,
            angle_increment_rad: std::f32::consts::FRAC_PI_2,
            range_min_m: 0.1,
            range_max_m: 10.0,
            ranges_m,
            ..LaserScan::default()
        }
    }

    #[test]
    fn beams_sweep_counter_clockwise_from_the_right() {
        let pts = scan(vec![1.0, 2.0, 3.0]).points();
        let close =
            |p: Point2<f32>, x: f32, y: f32| (p.x - x).abs() < 1e-6 && (p.y - y).abs() < 1e-6;
        assert!(close(pts[0].1, 0.0, -1.0));
        assert!(close(pts[1].1, 2.0, 0.0));
        assert!(close(pts[2].1, 0.0, 3.0));
    }

    #[test]
    fn invalid_readings_are_dropped() {
        let pts = scan(vec![0.0, f32::NAN, f32::INFINITY, 0.05, 11.0, 5.0]).points();
        assert_eq!(pts.len(), 1);
        assert_eq!(pts[0].0, 5);
    }

    proptest! {
        #[test]
        fn point_distance_is_the_range(r in 0.1f32..10.0, i in 0usize..3) {
            let mut ranges = vec![f32::NAN; 3];
            ranges[i] = r;
            let pts = scan(ranges).points();
            prop_assert_eq!(pts.len(), 1);
            prop_assert!((pts[0].1.coords.norm() - r).abs() < 1e-4);
        }
    }
}
