//! A 2D laser of the RPLiDAR A1 class (seed 1's UGV): 360 deg, 0.15-12 m, about 5.5 Hz, one
//! beam per degree, as `sensor_msgs/LaserScan`.
//!
//! Owns the scanner model and nothing else (the world is any [`RayCaster`], the motion is the
//! caller's). The output is what `rplidar_ros` publishes with angle compensation on
//! (`angle_compensate_multiple = 1`): 360 beams, `angle_min = -pi`, one degree apart,
//! counter-clockwise from the sensor's +x (ROS convention), invalid readings `+inf`, beam `i` at
//! `i * time_increment` after the stamp (`time_increment = scan_time / beams`). The scan plane is
//! the sensor's x-y plane.
//!
//! Return model: Gaussian range noise of 1 % of the range (at least 2 mm; the A1 datasheet gives
//! 1 % below 3 m, 2-2.5 % beyond), nothing outside 0.15-12 m, porous materials let beams through as
//! for the OS1 ([`super::beam::cast_through`]), and `intensities` like the A1's quality byte:
//! `47 * min(1, 4 rho cos(incidence))`, 0 without a return. Each beam is cast from the sensor pose
//! at its own time (rolling shutter). Scan `k` draws its noise from a stream seeded by
//! (seed, k), so the same seed gives the same scans.

use nalgebra::{Point3, Vector3};

use super::RayCaster;
use super::beam::{cast_through, normal, stream_rng};
use crate::types::{LaserScan, Pose3, Time};

/// Frame of the scanner's output.
pub const LASER_FRAME_ID: &str = "laser";

/// The scanner's parameters; the defaults are the RPLiDAR A1M8's.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct Laser2dConfig {
    pub beams: usize,
    pub rate_hz: f64,
    pub min_range_m: f64,
    pub max_range_m: f64,
    /// Range noise as a fraction of the range.
    pub range_noise_fraction: f64,
    pub min_range_noise_sigma_m: f64,
}

impl Default for Laser2dConfig {
    fn default() -> Self {
        Self {
            beams: 360,
            rate_hz: 5.5,
            min_range_m: 0.15,
            max_range_m: 12.0,
            range_noise_fraction: 0.01,
            min_range_noise_sigma_m: 0.002,
        }
    }
}

/// The quality byte of a strong return.
const FULL_QUALITY: f32 = 47.0;

/// The scanner: configuration, the beam table and the noise seed.
#[derive(Debug, Clone)]
pub struct Laser2d {
    config: Laser2dConfig,
    seed: u64,
    next_scan_index: u64,
    /// Per beam: (cos, sin) of its angle.
    beam_cos_sin: Vec<(f64, f64)>,
}

impl Laser2d {
    pub fn new(config: Laser2dConfig, seed: u64) -> Self {
        let increment = std::f64::consts::TAU / config.beams as f64;
        let beam_cos_sin = (0..config.beams)
            .map(|i| {
                let (s, c) = (-std::f64::consts::PI + i as f64 * increment).sin_cos();
                (c, s)
            })
            .collect();
        Self {
            config,
            seed,
            next_scan_index: 0,
            beam_cos_sin,
        }
    }

    pub fn config(&self) -> &Laser2dConfig {
        &self.config
    }

    pub fn scan_time_s(&self) -> f64 {
        1.0 / self.config.rate_hz
    }

    pub fn time_increment_s(&self) -> f64 {
        self.scan_time_s() / self.config.beams as f64
    }

    /// One scan starting at `start`; `world_from_sensor_at(s)` is the sensor pose `s` seconds
    /// after the start.
    pub fn scan<W, F>(&mut self, world: &W, start: Time, world_from_sensor_at: &F) -> LaserScan
    where
        W: RayCaster + ?Sized,
        F: Fn(f64) -> Pose3 + ?Sized,
    {
        self.scan_with_truth(world, start, world_from_sensor_at).0
    }

    /// [`Laser2d::scan`] and the object hit by each beam (0 for none), for ground truth.
    pub fn scan_with_truth<W, F>(
        &mut self,
        world: &W,
        start: Time,
        world_from_sensor_at: &F,
    ) -> (LaserScan, Vec<u32>)
    where
        W: RayCaster + ?Sized,
        F: Fn(f64) -> Pose3 + ?Sized,
    {
        let cfg = &self.config;
        let mut rng = stream_rng(self.seed, self.next_scan_index, 0x2d);
        self.next_scan_index += 1;
        let increment = std::f64::consts::TAU / cfg.beams as f64;
        let dt_s = self.time_increment_s();
        let mut ranges_m = vec![f32::INFINITY; cfg.beams];
        let mut intensities = vec![0.0f32; cfg.beams];
        let mut object_id = vec![0u32; cfg.beams];
        for (i, &(c, s)) in self.beam_cos_sin.iter().enumerate() {
            let world_from_sensor = world_from_sensor_at(i as f64 * dt_s);
            let origin = Point3::from(world_from_sensor.translation.vector);
            let dir = world_from_sensor.rotation * Vector3::new(c, s, 0.0);
            let Some(hit) = cast_through(world, &origin, &dir, cfg.max_range_m, &mut rng) else {
                continue;
            };
            let d = hit.distance_m;
            let sigma_m = (cfg.range_noise_fraction * d).max(cfg.min_range_noise_sigma_m);
            let range_m = d + sigma_m * normal(&mut rng);
            if range_m < cfg.min_range_m || range_m > cfg.max_range_m {
                continue;
            }
            let cos_incidence = (-dir.dot(&hit.normal)).clamp(0.0, 1.0) as f32;
            ranges_m[i] = range_m as f32;
            intensities[i] = (FULL_QUALITY
                * (4.0 * hit.material.reflectivity() * cos_incidence).min(1.0))
            .round();
            object_id[i] = hit.object_id;
        }
        let angle_min_rad = -std::f32::consts::PI;
        let scan = LaserScan {
            stamp: start,
            frame_id: LASER_FRAME_ID.to_string(),
            angle_min_rad,
            angle_max_rad: (-std::f64::consts::PI + (cfg.beams - 1) as f64 * increment) as f32,
            angle_increment_rad: increment as f32,
            time_increment_s: dt_s as f32,
            scan_time_s: self.scan_time_s() as f32,
            range_min_m: cfg.min_range_m as f32,
            range_max_m: cfg.max_range_m as f32,
            ranges_m,
            intensities,
        };
        (scan, object_id)
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::{Translation3, UnitQuaternion};

    use super::*;
    use crate::sim::testworld::TestWorld;

    fn sigma_m(range_m: f64) -> f64 {
        (0.01 * range_m).max(0.002)
    }

    #[test]
    fn square_room_ranges_match_the_walls() {
        // A 6 m x 6 m room with the scanner in the middle: beam at angle a meets a wall at
        // 3 / max(|cos a|, |sin a|).
        let world = TestWorld::empty().square_room(3.0);
        let mut laser = Laser2d::new(Laser2dConfig::default(), 1);
        let (scan, ids) = laser.scan_with_truth(&world, Time::from_ns(3), &|_| {
            Pose3::translation(0.0, 0.0, 0.3)
        });
        assert_eq!(scan.ranges_m.len(), 360);
        assert!((scan.scan_time_s - 1.0 / 5.5).abs() < 1e-6);
        assert!((scan.time_increment_s * 360.0 - scan.scan_time_s).abs() < 1e-6);
        assert!((scan.angle_max_rad - (std::f32::consts::PI - 1f32.to_radians())).abs() < 1e-5);
        for (i, &r) in scan.ranges_m.iter().enumerate() {
            let a = f64::from(scan.beam_angle_rad(i));
            let expected = 3.0 / a.cos().abs().max(a.sin().abs());
            assert!(scan.is_valid_range(r));
            assert!(
                (f64::from(r) - expected).abs() < 5.0 * sigma_m(expected),
                "beam {i}: {r}"
            );
            assert!(scan.intensities[i] > 0.0);
        }
        // Beam 0 looks along -x (angle -pi): the wall at x = -3, id 11; beam 180 along +x: id 10.
        assert_eq!((ids[0], ids[180], ids[90], ids[270]), (11, 10, 13, 12));
        let points = scan.points();
        assert!(points[180].1.x > 2.9 && points[270].1.y > 2.9);
    }

    #[test]
    fn nothing_in_range_reads_infinity() {
        let world = TestWorld::empty().square_room(20.0);
        let scan = Laser2d::new(Laser2dConfig::default(), 2)
            .scan(&world, Time::ZERO, &|_| Pose3::identity());
        assert!(scan.ranges_m.iter().all(|r| *r == f32::INFINITY));
        assert!(scan.intensities.iter().all(|q| *q == 0.0));
        assert!(scan.points().is_empty());
    }

    #[test]
    fn a_turning_scanner_sees_the_room_turned_by_its_rotation_at_each_beam() {
        // Turning at 1 rad/s: beam i is fired after i * time_increment, rotated by that much.
        let world = TestWorld::empty().square_room(3.0);
        let mut laser = Laser2d::new(Laser2dConfig::default(), 3);
        let turning = |s: f64| {
            Pose3::from_parts(
                Translation3::new(0.0, 0.0, 0.3),
                UnitQuaternion::from_euler_angles(0.0, 0.0, s),
            )
        };
        let scan = laser.scan(&world, Time::ZERO, &turning);
        for (i, &r) in scan.ranges_m.iter().enumerate() {
            let a = f64::from(scan.beam_angle_rad(i)) + i as f64 * f64::from(scan.time_increment_s);
            let expected = 3.0 / a.cos().abs().max(a.sin().abs());
            assert!(
                (f64::from(r) - expected).abs() < 5.0 * sigma_m(expected),
                "beam {i}"
            );
        }
    }

    #[test]
    fn same_seed_gives_the_same_scans() {
        let world = TestWorld::empty().square_room(4.0);
        let pose = |_| Pose3::translation(0.5, -1.0, 0.2);
        let mut a = Laser2d::new(Laser2dConfig::default(), 9);
        let mut b = Laser2d::new(Laser2dConfig::default(), 9);
        let first = a.scan(&world, Time::ZERO, &pose);
        assert_eq!(first, b.scan(&world, Time::ZERO, &pose));
        assert_ne!(first.ranges_m, a.scan(&world, Time::ZERO, &pose).ranges_m);
    }
}
