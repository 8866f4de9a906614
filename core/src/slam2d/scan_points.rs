//! A laser scan's endpoints in the robot frame, ready for matching and mapping.
//!
//! Owns the range filter (the scan's own validity plus the SLAM's min/max range), the
//! `robot_from_laser` mounting transform and the motion correction of a scan taken while the
//! robot moves. Does not own beam geometry ([`crate::types::LaserScan`]).

use nalgebra::Point2;

use crate::types::{LaserScan, Pose2};

/// The valid returns of `scan` within `[min_range_m, max_range_m]`, in the robot frame.
pub fn endpoints_in_robot(
    scan: &LaserScan,
    robot_from_laser: &Pose2,
    min_range_m: f32,
    max_range_m: f32,
) -> Vec<Point2<f64>> {
    endpoints_in_robot_deskewed(scan, robot_from_laser, min_range_m, max_range_m, |_| {
        Pose2::identity()
    })
}

/// [`endpoints_in_robot`] with the robot's motion during the scan taken out: each return is
/// placed where the robot was when its beam fired, in the robot's frame at the scan's stamp.
/// `start_from_robot_at(s)` is the robot's pose `s` seconds after the stamp relative to its
/// pose at the stamp (from odometry). A 5.5 Hz laser on a robot at 0.4 m/s and 1 rad/s moves
/// 7 cm and turns 10 deg during one scan: uncorrected, the scan is bent by that much.
pub fn endpoints_in_robot_deskewed(
    scan: &LaserScan,
    robot_from_laser: &Pose2,
    min_range_m: f32,
    max_range_m: f32,
    start_from_robot_at: impl Fn(f64) -> Pose2,
) -> Vec<Point2<f64>> {
    scan.ranges_m
        .iter()
        .enumerate()
        .filter(|&(_, &r)| scan.is_valid_range(r) && r >= min_range_m && r <= max_range_m)
        .map(|(i, &r)| {
            let a = f64::from(scan.beam_angle_rad(i));
            let r = f64::from(r);
            let start_from_robot = start_from_robot_at(i as f64 * f64::from(scan.time_increment_s));
            start_from_robot * (robot_from_laser * Point2::new(r * a.cos(), r * a.sin()))
        })
        .collect()
}

/// A scan placed at `world_from_robot`: the sensor's position and the endpoints in the world,
/// as a map update takes them.
pub fn in_world(
    points_in_robot: &[Point2<f64>],
    world_from_robot: &Pose2,
    robot_from_laser: &Pose2,
) -> (Point2<f64>, Vec<Point2<f64>>) {
    let sensor = world_from_robot * (robot_from_laser * Point2::origin());
    let endpoints = points_in_robot
        .iter()
        .map(|p| world_from_robot * p)
        .collect();
    (sensor, endpoints)
}

#[cfg(test)]
mod tests {
    use nalgebra::Vector2;

    use super::*;

    /// A robot that drives towards a wall at x = 3 m at 1 m/s while its laser turns: every
    /// return of the wall lands on it in the robot's frame at the stamp once the motion is
    /// taken out, and off it by up to the distance driven without.
    #[test]
    fn deskewed_returns_of_a_wall_land_on_it_in_the_frame_at_the_stamp() {
        let n = 61;
        let dt_s = 0.01;
        let start_from_robot_at = |s: f64| Pose2::new(Vector2::new(s, 0.0), 0.0);
        let angle_min = -0.6f64;
        let inc = 0.02f64;
        let ranges_m = (0..n)
            .map(|i| {
                let a = angle_min + i as f64 * inc;
                ((3.0 - i as f64 * dt_s) / a.cos()) as f32
            })
            .collect();
        let scan = LaserScan {
            angle_min_rad: angle_min as f32,
            angle_max_rad: (angle_min + (n - 1) as f64 * inc) as f32,
            angle_increment_rad: inc as f32,
            time_increment_s: dt_s as f32,
            range_min_m: 0.05,
            range_max_m: 20.0,
            ranges_m,
            ..LaserScan::default()
        };
        let mounted = Pose2::identity();
        let deskewed = endpoints_in_robot_deskewed(&scan, &mounted, 0.1, 10.0, start_from_robot_at);
        let plain = endpoints_in_robot(&scan, &mounted, 0.1, 10.0);
        assert_eq!(deskewed.len(), n);
        for p in &deskewed {
            assert!((p.x - 3.0).abs() < 1e-5, "return at x = {}", p.x);
        }
        let worst = plain.iter().map(|p| (p.x - 3.0).abs()).fold(0.0, f64::max);
        assert!((worst - 0.6).abs() < 1e-5, "uncorrected off by {worst} m");
    }
}
