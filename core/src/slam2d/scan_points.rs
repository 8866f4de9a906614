//! A laser scan's endpoints in the robot frame, ready for matching and mapping.
//!
//! Owns the range filter (the scan's own validity plus the SLAM's min/max range) and the
//! `robot_from_laser` mounting transform. Does not own beam geometry ([`crate::types::LaserScan`]).

use nalgebra::Point2;

use crate::types::{LaserScan, Pose2};

/// The valid returns of `scan` within `[min_range_m, max_range_m]`, in the robot frame.
pub fn endpoints_in_robot(
    scan: &LaserScan,
    robot_from_laser: &Pose2,
    min_range_m: f32,
    max_range_m: f32,
) -> Vec<Point2<f64>> {
    scan.ranges_m
        .iter()
        .enumerate()
        .filter(|&(_, &r)| scan.is_valid_range(r) && r >= min_range_m && r <= max_range_m)
        .map(|(i, &r)| {
            let a = f64::from(scan.beam_angle_rad(i));
            let r = f64::from(r);
            robot_from_laser * Point2::new(r * a.cos(), r * a.sin())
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
