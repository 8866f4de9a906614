//! A laser scan's endpoints in the robot frame, ready for matching and mapping.
//!
//! Owns the range filter (the scan's own validity plus the SLAM's min/max range), the
//! `robot_from_laser` mounting transform, the motion correction of a scan taken while the
//! robot moves, and the optional smoothing of ranges along one surface ([`smoothed_ranges`]).
//! Does not own beam geometry ([`crate::types::LaserScan`]).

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

/// Neighbouring returns this much apart (a fraction of the range) may be on one surface.
const SAME_SURFACE_FRACTION: f32 = 0.1;
/// ... if the range also bends by at most this (the second difference over the three beams, a
/// fraction of the range): a wall seen at up to about 80 deg of incidence bends by 2 % a
/// degree, the noise of three returns (1 % each) by 2.4 % (one sigma); a table leg 0.2 m
/// before a wall 3 m off bends by 14 %.
const SAME_SURFACE_BEND: f32 = 0.05;

/// `scan` with each range replaced by the mean of its own and its two neighbours' where all
/// three are valid, within [`SAME_SURFACE_FRACTION`] of it and bend by at most
/// [`SAME_SURFACE_BEND`] (one surface; a range that changes linearly across the beams, a wall
/// seen at a slant, keeps its value). Edges, thin objects hit by one beam (also in front of a
/// wall a little behind them) and the first and last beam of a scan that is not a full turn
/// are left as they are.
///
/// For a laser whose range noise grows with the range (an RPLiDAR's 1 %): the mean of three
/// divides the noise by sqrt(3). Scan-to-map matching on a map drawn from noisy scans is
/// pulled back toward where those scans were taken, a little each map update. In the
/// simulated buildings (sites 0-3) the SLAM's trajectory came out too small with the
/// raw ranges (0.9-1.2 %), 0.4-1.0 % with these, and 0-0.4 % with a tenth of the noise.
pub fn smoothed_ranges(scan: &LaserScan) -> LaserScan {
    let n = scan.ranges_m.len();
    let mut out = scan.clone();
    if n < 3 {
        return out;
    }
    let increment_rad = f64::from(scan.angle_increment_rad.abs());
    let full_turn = increment_rad * n as f64 >= std::f64::consts::TAU - 0.5 * increment_rad;
    let valid = |r: f32| scan.is_valid_range(r);
    for i in 0..n {
        let r = scan.ranges_m[i];
        let (before, after) = match (i, full_turn) {
            (0, false) => continue,
            (_, false) if i + 1 == n => continue,
            _ => (scan.ranges_m[(i + n - 1) % n], scan.ranges_m[(i + 1) % n]),
        };
        let near = |q: f32| valid(q) && (q - r).abs() <= SAME_SURFACE_FRACTION * r;
        let bend = (before + after - 2.0 * r).abs();
        if valid(r) && near(before) && near(after) && bend <= SAME_SURFACE_BEND * r {
            out.ranges_m[i] = (before + r + after) / 3.0;
        }
    }
    out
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

    fn scan_of(ranges_m: Vec<f32>, angle_increment_rad: f32) -> LaserScan {
        LaserScan {
            angle_min_rad: -std::f32::consts::PI,
            angle_increment_rad,
            range_min_m: 0.15,
            range_max_m: 12.0,
            ranges_m,
            ..LaserScan::default()
        }
    }

    /// A full turn at a wall 4 m off with +-4 cm of alternating noise, a one-beam table leg at
    /// 2 m, a door edge where the range jumps to 7 m, and a beam without a return.
    #[test]
    fn ranges_are_smoothed_along_a_surface_and_kept_at_edges_and_thin_objects() {
        let n = 360;
        let mut ranges: Vec<f32> = (0..n)
            .map(|i| 4.0 + if i % 2 == 0 { 0.04 } else { -0.04 })
            .collect();
        ranges[100] = 2.0;
        // A leg 0.2 m before the wall: within 10 % of the wall's ranges, but a bend of 10 %.
        ranges[140] = 3.8;
        for r in &mut ranges[200..210] {
            *r = 7.0;
        }
        ranges[300] = f32::INFINITY;
        let scan = scan_of(ranges.clone(), 1f32.to_radians());
        let out = smoothed_ranges(&scan).ranges_m;
        // Along the wall (the wrap from the last beam to the first included) the noise is a
        // third of what it was.
        for i in [0, 1, 50, 150, 250, 359] {
            assert!((out[i] - 4.0).abs() < 0.014, "beam {i}: {}", out[i]);
        }
        // The legs and the first one's neighbours, the beams on either side of the door edge,
        // the beams next to the missing return: as they were.
        for i in [99, 100, 101, 140, 199, 200, 209, 210, 299, 301] {
            assert_eq!(out[i], ranges[i], "beam {i}");
        }
        assert!(out[300].is_infinite());
        assert!((out[205] - 7.0).abs() < 1e-6);
    }

    /// A scan of half a turn (CARMEN's 180 beams over 180 deg) does not wrap its ends.
    #[test]
    fn a_scan_that_is_not_a_full_turn_keeps_its_first_and_last_beam() {
        let ranges: Vec<f32> = (0..180).map(|i| 3.0 + 0.01 * (i % 3) as f32).collect();
        let scan = scan_of(ranges.clone(), 1f32.to_radians());
        let out = smoothed_ranges(&scan).ranges_m;
        assert_eq!((out[0], out[179]), (ranges[0], ranges[179]));
        assert!((out[1] - 3.01).abs() < 1e-6);
    }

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
