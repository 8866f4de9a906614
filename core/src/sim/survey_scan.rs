//! Survey accumulation: the registered clouds a robot dog gathers walking a site's survey route.
//!
//! Owns [`SurveyScanConfig`] and [`survey_sweeps`] / [`survey_scan`]: plan the route
//! ([`plan_survey_route`]: every reachable survey stop, nearest first, and back to the start),
//! stand the OS1-128 still every `spacing_m` along it, at the dog's LiDAR height, facing along
//! the route, and take one sweep there. The clouds come deskewed in the world frame (= map frame,
//! no drift: what LIO-SAM's `cloud_registered_raw` holds) with the object id of every point.
//! Deterministic and sequential (no threads): the same site and config give the same clouds.
//! Both the detection evaluation and the BEV training set are made from it.
//!
//! Does not own the route planning itself (`survey`), the sensor model (`lidar`), the map the
//! clouds go into (`map`) nor the robot's dynamics (`robot`, `run`: the dog here does not walk,
//! it is placed, which is what makes a site take seconds rather than minutes).

use nalgebra::{Point2, Translation3, UnitQuaternion, Vector3};

use super::survey::{FreeGrid, survey_route, survey_stops};
use super::{LidarSweep, Os1Config, Os1Lidar, RobotParams, Site, Terrain};
use crate::types::{PointCloud, Pose3, Time};

/// How the survey is sampled.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct SurveyScanConfig {
    /// Distance between sweeps along the route. 2 m: a dog walks 2 m in about 2 s, so this is
    /// one sweep in 20 of the real 10 Hz stream; every surface near the route is still seen from
    /// several places, and a site takes seconds.
    pub spacing_m: f64,
    /// LiDAR height above the ground. 0.6 m: the dog's body height (0.45 m) plus its mount.
    pub sensor_height_m: f64,
    /// Nose-down pitch of the sensor. 2 deg: a walking dog leans a little into its gait.
    pub pitch_down_rad: f64,
    /// The sensor: the OS1-128 in its 512x10 mode (a real mode: 0.7 deg between columns,
    /// still 14 columns on a 1.2 m bay at 10 m), half the rays of 1024x10.
    pub lidar: Os1Config,
    /// Seed of the sensor noise.
    pub noise_seed: u64,
}

impl Default for SurveyScanConfig {
    fn default() -> Self {
        Self {
            spacing_m: 2.0,
            sensor_height_m: 0.6,
            pitch_down_rad: 2f64.to_radians(),
            lidar: Os1Config {
                columns: 512,
                ..Os1Config::default()
            },
            noise_seed: 7,
        }
    }
}

/// The survey route of a site for a robot: every reachable survey stop, nearest first, and
/// back to the start. Returns the waypoints (map frame), the number of stops and of stops that
/// could not be reached.
pub fn plan_survey_route(site: &Site, params: &RobotParams) -> (Vec<Point2<f64>>, usize, usize) {
    let r = &site.truth.region;
    let margin = Vector3::new(
        params.body_half_extents_m.x + 0.25,
        params.body_half_extents_m.y + 0.25,
        params.body_half_extents_m.z,
    );
    let grid = FreeGrid::build(
        &site.world,
        |x, y| site.world.ground_height_m(x, y),
        Point2::new(r.min_x_m, r.min_y_m),
        Point2::new(r.max_x_m, r.max_y_m),
        0.25,
        margin,
        params.body_height_m,
    );
    let start = Point2::new(site.truth.start.x_m, site.truth.start.y_m);
    let stops = survey_stops(&site.truth);
    let (mut route, unreachable) = survey_route(&grid, start, &stops);
    if let Some(&last) = route.last()
        && let Some(back) = grid.path(last, start)
    {
        route.extend(back.into_iter().skip(1));
    }
    (route, stops.len(), unreachable.len())
}

/// Points every `spacing_m` along a polyline (its first point included), each with the
/// heading of its segment.
pub fn sample_route(route_m: &[Point2<f64>], spacing_m: f64) -> Vec<(Point2<f64>, f64)> {
    let spacing_m = if spacing_m.is_finite() && spacing_m > 0.01 {
        spacing_m
    } else {
        1.5
    };
    let mut out = Vec::new();
    // Distance still to go along the route before the next sample.
    let mut to_next_m = 0.0;
    let mut heading_rad = 0.0;
    for w in route_m.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len_m = (b - a).norm();
        if len_m < 1e-9 {
            continue;
        }
        heading_rad = (b.y - a.y).atan2(b.x - a.x);
        let mut s_m = to_next_m;
        while s_m <= len_m {
            out.push((a + (b - a) * (s_m / len_m), heading_rad));
            s_m += spacing_m;
        }
        to_next_m = s_m - len_m;
    }
    if out.is_empty()
        && let Some(&p) = route_m.first()
    {
        out.push((p, heading_rad));
    }
    out
}

/// What a survey took: where it looked from and how much it saw.
#[derive(Debug, Clone, PartialEq)]
pub struct SurveySummary {
    /// The sensor pose of each sweep (world frame).
    pub world_from_sensor: Vec<Pose3>,
    pub stops: usize,
    pub unreachable_stops: usize,
    /// Route length, metres.
    pub route_length_m: f64,
    pub points: usize,
}

/// Walks the survey route of `site` (see the module doc) and hands every sweep's registered
/// cloud (world frame) and the object id of each of its points to `on_sweep`, in route order.
pub fn survey_sweeps(
    site: &Site,
    config: &SurveyScanConfig,
    mut on_sweep: impl FnMut(&PointCloud, &[u32]),
) -> SurveySummary {
    let (route, stops, unreachable_stops) = plan_survey_route(site, &RobotParams::dog());
    let route_length_m = route.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
    let mut lidar = Os1Lidar::new(config.lidar.clone(), config.noise_seed);
    let mut sweep = LidarSweep::default();
    let period_ns = (1e9 / config.lidar.rate_hz.max(1e-3)) as i64;
    let mut poses = Vec::new();
    let mut points = 0;
    for (k, (p, heading_rad)) in sample_route(&route, config.spacing_m)
        .into_iter()
        .enumerate()
    {
        let ground_m = site.world.ground_height_m(p.x, p.y);
        let world_from_sensor = Pose3::from_parts(
            Translation3::new(p.x, p.y, ground_m + config.sensor_height_m),
            UnitQuaternion::from_euler_angles(0.0, config.pitch_down_rad, heading_rad),
        );
        let start = Time::from_ns(k as i64 * period_ns);
        lidar.sweep_into(&site.world, start, &|_| world_from_sensor, &mut sweep);
        let (cloud, ids) = sweep.deskewed_in_world();
        points += cloud.len();
        on_sweep(&cloud, &ids);
        poses.push(world_from_sensor);
    }
    SurveySummary {
        world_from_sensor: poses,
        stops,
        unreachable_stops,
        route_length_m,
        points,
    }
}

/// [`survey_sweeps`], collected: the registered clouds (world frame) and their per-point object
/// ids, one pair per sweep. About 100k points (1.6 MB) per sweep: for long routes prefer
/// [`survey_sweeps`], which keeps one sweep at a time.
pub fn survey_scan(
    site: &Site,
    config: &SurveyScanConfig,
) -> (Vec<(PointCloud, Vec<u32>)>, SurveySummary) {
    let mut clouds = Vec::new();
    let summary = survey_sweeps(site, config, |cloud, ids| {
        clouds.push((cloud.clone(), ids.to_vec()))
    });
    (clouds, summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_are_evenly_spaced_along_the_route_and_face_along_it() {
        let route = [
            Point2::new(0.0, 0.0),
            Point2::new(4.0, 0.0),
            Point2::new(4.0, 3.0),
        ];
        let s = sample_route(&route, 1.5);
        let along: Vec<f64> = s.iter().map(|(p, _)| p.x + p.y).collect();
        assert_eq!(s.len(), 5, "0, 1.5, 3, 4.5, 6 m of 7 m: {along:?}");
        assert!((s[3].0 - Point2::new(4.0, 0.5)).norm() < 1e-9, "{:?}", s[3]);
        assert_eq!(s[0].1, 0.0);
        assert!((s[4].1 - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
    }

    #[test]
    fn a_one_point_route_still_gets_a_sweep() {
        assert_eq!(sample_route(&[Point2::new(1.0, 2.0)], 1.5).len(), 1);
        assert!(sample_route(&[], 1.5).is_empty());
    }
}
