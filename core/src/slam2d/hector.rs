//! The Hector SLAM pipeline: predict, match coarse to fine, update the map after a threshold.
//!
//! Owns [`HectorSlam`], which only wires the methods of its sibling modules: the prediction
//! (odometry increment when given, else constant velocity), the start candidates without
//! odometry, Gauss-Newton per level from the coarsest to the finest, the map-update threshold,
//! and the pose stream; with odometry through the scan, the scan is first corrected for the
//! robot's motion during it. No loop closure (Hector has none; [`super::keyframes`] refines a
//! trajectory afterwards).

use nalgebra::Point2;

use super::matching::{match_next, odometry_step};
use super::multires::MultiResolutionMap;
use super::params::SlamParams;
use super::scan_points::{endpoints_in_robot, endpoints_in_robot_deskewed, in_world};
use super::step_sizes::StepSizes;
use crate::types::{LaserScan, OccupancyGrid, Pose2, Time};

/// A pose of the robot at a scan's time: `world_from_robot`, world = the SLAM map frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StampedPose2 {
    pub stamp: Time,
    pub world_from_robot: Pose2,
}

/// Hector-style 2D SLAM: scan-to-map matching on a multi-resolution occupancy map.
#[derive(Debug, Clone)]
pub struct HectorSlam {
    params: SlamParams,
    robot_from_laser: Pose2,
    map: MultiResolutionMap,
    poses: Vec<StampedPose2>,
    /// The increment of the last step (`previous_from_current`), for the constant-velocity guess.
    last_step: Pose2,
    /// The recent steps, for a sub-sampled log's thresholds.
    step_sizes: StepSizes,
    last_odometry: Option<Pose2>,
    last_map_update: Option<Pose2>,
    used_odometry: bool,
}

impl HectorSlam {
    /// A SLAM with an empty map; the laser sits at the robot's origin until
    /// [`Self::set_robot_from_laser`] says otherwise.
    pub fn new(params: SlamParams) -> Self {
        let map = MultiResolutionMap::new(params.resolution_m, params.levels);
        Self {
            params,
            robot_from_laser: Pose2::identity(),
            map,
            poses: Vec::new(),
            last_step: Pose2::identity(),
            step_sizes: StepSizes::default(),
            last_odometry: None,
            last_map_update: None,
            used_odometry: false,
        }
    }

    /// Where the laser is mounted on the robot.
    pub fn set_robot_from_laser(&mut self, robot_from_laser: Pose2) {
        self.robot_from_laser = robot_from_laser;
    }

    pub fn params(&self) -> &SlamParams {
        &self.params
    }

    /// Matches one scan against the map and returns the robot's pose `world_from_robot`.
    ///
    /// `odometry_prior` is the robot's odometry pose (`odom_from_robot`) at the scan's time; only
    /// its increment since the previous scan is used, as the matcher's start. Without it the starts
    /// and the choice among them are [`super::matching::starts`] and
    /// [`super::matching::best_match`]'s. The first scan defines the world frame (at its odometry
    /// pose when given).
    pub fn update(&mut self, scan: &LaserScan, odometry_prior: Option<Pose2>) -> Pose2 {
        let points = endpoints_in_robot(
            scan,
            &self.robot_from_laser,
            self.params.min_range_m,
            self.params.max_range_m,
        );
        self.update_points(scan.stamp, &points, odometry_prior)
    }

    /// [`Self::update`] with odometry through the scan: `odom_from_robot_at(s)` is the
    /// robot's odometry pose `s` seconds after the scan's stamp. The scan is first corrected
    /// for the motion during it ([`endpoints_in_robot_deskewed`]), and the pose returned is
    /// the robot's at the stamp.
    pub fn update_deskewed(
        &mut self,
        scan: &LaserScan,
        odom_from_robot_at: impl Fn(f64) -> Pose2,
    ) -> Pose2 {
        let odom_from_start = odom_from_robot_at(0.0);
        let start_from_odom = odom_from_start.inverse();
        let points = endpoints_in_robot_deskewed(
            scan,
            &self.robot_from_laser,
            self.params.min_range_m,
            self.params.max_range_m,
            |s| start_from_odom * odom_from_robot_at(s),
        );
        self.update_points(scan.stamp, &points, Some(odom_from_start))
    }

    fn update_points(
        &mut self,
        stamp: Time,
        points: &[Point2<f64>],
        odometry_prior: Option<Pose2>,
    ) -> Pose2 {
        let pose = match self.poses.last() {
            None => odometry_prior.unwrap_or_else(Pose2::identity),
            Some(previous) => {
                let previous = previous.world_from_robot;
                let odometry_step = odometry_step(odometry_prior, self.last_odometry);
                let prediction = previous * odometry_step.unwrap_or(self.last_step);
                match_next(
                    &self.map,
                    &self.params,
                    &previous,
                    points,
                    &self.last_step,
                    odometry_step,
                    &self.step_sizes,
                )
                .first()
                .map_or(prediction, |c| c.world_from_robot)
            }
        };
        let update_map = self.needs_map_update(&pose);
        self.used_odometry |= odometry_prior.is_some();
        if let Some(previous) = self.poses.last() {
            self.last_step = previous.world_from_robot.inverse() * pose;
            self.step_sizes.push(&self.last_step);
        }
        self.last_odometry = odometry_prior;
        self.poses.push(StampedPose2 {
            stamp,
            world_from_robot: pose,
        });
        if update_map {
            self.integrate(points, &pose);
        }
        pose
    }

    fn needs_map_update(&self, pose: &Pose2) -> bool {
        let Some(last) = self.last_map_update else {
            return true;
        };
        let delta = last.inverse() * pose;
        delta.translation.vector.norm() >= self.params.map_update_distance_m
            || delta.rotation.angle().abs() >= self.params.map_update_angle_rad
    }

    fn integrate(&mut self, points_in_robot: &[Point2<f64>], world_from_robot: &Pose2) {
        let (sensor, endpoints) =
            in_world(points_in_robot, world_from_robot, &self.robot_from_laser);
        self.map.integrate(
            sensor,
            &endpoints,
            self.params.log_odds_hit,
            self.params.log_odds_free,
        );
        self.last_map_update = Some(*world_from_robot);
    }

    /// The robot's poses, one per scan given to [`Self::update`].
    pub fn poses(&self) -> &[StampedPose2] {
        &self.poses
    }

    /// The latest pose (identity before the first scan).
    pub fn pose(&self) -> Pose2 {
        self.poses
            .last()
            .map_or_else(Pose2::identity, |p| p.world_from_robot)
    }

    /// Whether any update was given an odometry prior.
    pub fn used_odometry(&self) -> bool {
        self.used_odometry
    }

    /// The map (finest level) as a ROS occupancy grid in frame `map`.
    pub fn occupancy_grid(&self) -> OccupancyGrid {
        let stamp = self.poses.last().map_or(Time::ZERO, |p| p.stamp);
        self.map.occupancy_grid("map", stamp)
    }

    /// The multi-resolution map itself (for inspection and tests).
    pub fn map(&self) -> &MultiResolutionMap {
        &self.map
    }
}
