//! A running simulation: the site, one robot, its sensors and the clock, stepped together.
//!
//! Owns the timing of the sensors (IMU every step, the 2D laser at its rate, OS1 sweeps every
//! 100 ms with the rolling shutter read from the robot's pose track), the optional SLAM drift
//! of the "registered" outputs, and what each step hands out as [`SimEvent`]s. No threads and
//! no I/O: the caller may compute a sweep's column blocks on several threads through
//! [`ColumnRunner`] (the result does not depend on how), and writes the events where it likes.

use nalgebra::{Translation3, UnitQuaternion};

use super::lidar::ColumnBlock;
use super::robot::{PoseTrack, RobotKind, RobotParams, RobotState, SimRobot};
use super::{ImuConfig, ImuModel, Laser2d, Laser2dConfig, LidarSweep, Os1Config, Os1Lidar, Site};
use crate::types::{Imu, LaserScan, Pose3, RobotCommand, Time};

/// Simulated time starts here (2026-01-01T00:00:00Z), so recordings carry plausible stamps.
pub const SIM_EPOCH: Time = Time::from_ns(1_767_225_600_000_000_000);

/// Physics and IMU step.
const STEP_S: f64 = 0.005;

/// A slowly growing error of the "registered" outputs, like a LiDAR-inertial SLAM's: a random
/// walk in x, y and yaw per metre walked.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DriftConfig {
    pub translation_sigma_per_sqrt_m: f64,
    pub yaw_sigma_rad_per_sqrt_m: f64,
}

impl Default for DriftConfig {
    /// About 1 cm and 0.05 deg after 10 m walked (one sigma): a good LIO-SAM.
    fn default() -> Self {
        Self {
            translation_sigma_per_sqrt_m: 0.003,
            yaw_sigma_rad_per_sqrt_m: 0.0003,
        }
    }
}

impl DriftConfig {
    /// A UGV's wheel odometry: 1 cm and 0.17 deg per square-root metre (about 10 cm and 1.7 deg
    /// after 100 m, one sigma), the order of a well-calibrated indoor base on a smooth floor.
    pub fn wheel_odometry() -> Self {
        Self {
            translation_sigma_per_sqrt_m: 0.01,
            yaw_sigma_rad_per_sqrt_m: 0.003,
        }
    }
}

/// What is simulated.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {
    pub robot: RobotKind,
    /// Seed of every sensor's noise (the site has its own).
    pub seed: u64,
    /// None: the registered outputs are exact.
    pub drift: Option<DriftConfig>,
    pub os1: Os1Config,
    pub laser: Laser2dConfig,
    pub imu: ImuConfig,
}

impl SimConfig {
    pub fn new(robot: RobotKind, seed: u64) -> Self {
        Self {
            robot,
            seed,
            drift: None,
            os1: Os1Config::default(),
            laser: Laser2dConfig::default(),
            imu: ImuConfig::default(),
        }
    }
}

/// Computes the column blocks of one sweep: sequentially here, on threads at the app's edge.
pub trait ColumnRunner {
    /// Calls `block(i)` for every i in 0..n and returns the results in order.
    fn run(&self, n: usize, block: &(dyn Fn(usize) -> ColumnBlock + Sync)) -> Vec<ColumnBlock>;
}

/// One block after the other.
pub struct Sequential;

impl ColumnRunner for Sequential {
    fn run(&self, n: usize, block: &(dyn Fn(usize) -> ColumnBlock + Sync)) -> Vec<ColumnBlock> {
        (0..n).map(block).collect()
    }
}

/// What a step produced.
#[derive(Debug, Clone, PartialEq)]
pub enum SimEvent {
    Imu(Imu),
    /// A finished 2D scan and the object each beam hit (0 for none).
    Scan {
        scan: LaserScan,
        object_id: Vec<u32>,
    },
    /// A finished OS1 sweep. `odom_from_world` is the drift of the registered outputs at its
    /// start (identity without drift).
    Sweep {
        sweep: Box<LidarSweep>,
        odom_from_world: Pose3,
    },
    /// The true body pose (world frame) and the drifting estimate (odom frame), at the step.
    Pose {
        stamp: Time,
        world_from_body: Pose3,
        odom_from_body: Pose3,
    },
    /// The robot refused a motion that would have touched an object.
    Collision {
        stamp: Time,
        object_id: u32,
    },
    /// The robot finished its command (reached the last waypoint, ended a scan).
    CommandDone {
        stamp: Time,
    },
}

pub struct Simulation<'a> {
    site: &'a Site,
    config: SimConfig,
    robot: SimRobot,
    track: PoseTrack,
    lidar: Option<Os1Lidar>,
    laser: Laser2d,
    imu: ImuModel,
    time: Time,
    next_sweep_start: Time,
    next_scan_start: Time,
    odom_from_world: Pose3,
    drift_rng: rand_pcg::Pcg32,
    walked_m: f64,
    collisions: u64,
    last_blocked: Option<u32>,
}

/// Where the 2D laser sits on the dog (front, under the head); the UGV's is its main sensor.
fn body_from_laser(params: &RobotParams) -> Pose3 {
    match params.kind {
        RobotKind::Dog => Pose3::translation(0.3, 0.0, 0.05),
        RobotKind::Ugv => params.body_from_lidar,
    }
}

impl<'a> Simulation<'a> {
    pub fn new(site: &'a Site, config: SimConfig) -> Self {
        let params = RobotParams::for_kind(config.robot);
        let robot = SimRobot::new(params, &site.start_pose(), &site.world);
        let mut track = PoseTrack::new();
        track.push(SIM_EPOCH, robot.world_from_body());
        let lidar = (config.robot == RobotKind::Dog)
            .then(|| Os1Lidar::new(config.os1.clone(), config.seed ^ 0x05_1128));
        let laser = Laser2d::new(config.laser.clone(), config.seed ^ 0x2d_1a5e);
        let imu = ImuModel::new(config.imu.clone(), config.seed ^ 0x1_a1a1);
        let drift_rng = super::beam::stream_rng(config.seed, 0xd71f7, 0);
        Self {
            site,
            config,
            robot,
            track,
            lidar,
            laser,
            imu,
            time: SIM_EPOCH,
            next_sweep_start: SIM_EPOCH,
            next_scan_start: SIM_EPOCH,
            odom_from_world: Pose3::identity(),
            drift_rng,
            walked_m: 0.0,
            collisions: 0,
            last_blocked: None,
        }
    }

    pub fn site(&self) -> &Site {
        self.site
    }

    pub fn time(&self) -> Time {
        self.time
    }

    pub fn elapsed_s(&self) -> f64 {
        (self.time - SIM_EPOCH) as f64 * 1e-9
    }

    pub fn robot(&self) -> &SimRobot {
        &self.robot
    }

    pub fn walked_m(&self) -> f64 {
        self.walked_m
    }

    pub fn collisions(&self) -> u64 {
        self.collisions
    }

    pub fn odom_from_world(&self) -> Pose3 {
        self.odom_from_world
    }

    /// Transforms published on `/tf_static`: body to each sensor.
    pub fn body_from_sensors(&self) -> Vec<(&'static str, Pose3)> {
        let p = self.robot.params();
        let mut out = vec![
            (super::imu::IMU_FRAME_ID, Pose3::identity()),
            (super::laser2d::LASER_FRAME_ID, body_from_laser(p)),
        ];
        if self.lidar.is_some() {
            out.push((super::lidar::OS1_FRAME_ID, p.body_from_lidar));
        }
        out
    }

    pub fn command(&mut self, command: &RobotCommand) {
        self.robot.apply(command);
        self.last_blocked = None;
    }

    /// Advances by about `duration_s` (whole 5 ms steps) and returns what happened, in time order.
    pub fn advance(&mut self, duration_s: f64, runner: &dyn ColumnRunner) -> Vec<SimEvent> {
        let steps = (duration_s / STEP_S).round().max(1.0) as usize;
        let mut events = Vec::new();
        for _ in 0..steps {
            self.step(runner, &mut events);
        }
        events
    }

    fn step(&mut self, runner: &dyn ColumnRunner, events: &mut Vec<SimEvent>) {
        let before = self.robot.world_from_body().translation.vector;
        let outcome = self.robot.step(STEP_S, &self.site.world);
        self.time = self.time + std::time::Duration::from_secs_f64(STEP_S);
        let world_from_body = self.robot.world_from_body();
        self.track.push(self.time, world_from_body);
        let moved_m = (world_from_body.translation.vector - before).xy().norm();
        self.walked_m += moved_m;
        if let Some(drift) = self.config.drift {
            self.add_drift(&drift, moved_m);
        }
        if let Some(object_id) = outcome.collision {
            // One report per blocked command, not one per step.
            if self.last_blocked != Some(object_id) {
                self.collisions += 1;
                events.push(SimEvent::Collision {
                    stamp: self.time,
                    object_id,
                });
            }
            self.last_blocked = Some(object_id);
        } else if !matches!(outcome.state, RobotState::Blocked { .. }) {
            self.last_blocked = None;
        }
        if outcome.finished {
            events.push(SimEvent::CommandDone { stamp: self.time });
        }
        events.push(SimEvent::Imu(self.imu.sample(
            self.time,
            &world_from_body,
            &self.robot.angular_velocity_body_radps(),
            &self.robot.linear_acceleration_world_mps2(),
        )));
        events.push(SimEvent::Pose {
            stamp: self.time,
            world_from_body,
            odom_from_body: self.odom_from_world * world_from_body,
        });

        let scan_time_s = self.laser.scan_time_s();
        if self.time >= self.next_scan_start + std::time::Duration::from_secs_f64(scan_time_s) {
            let start = self.next_scan_start;
            let body_from_laser = body_from_laser(self.robot.params());
            let track = &self.track;
            let at =
                |s: f64| track.at_offset(start, s).unwrap_or(world_from_body) * body_from_laser;
            let (scan, object_id) = self.laser.scan_with_truth(&self.site.world, start, &at);
            events.push(SimEvent::Scan { scan, object_id });
            self.next_scan_start = start + std::time::Duration::from_secs_f64(scan_time_s);
        }

        if let Some(lidar) = &mut self.lidar {
            let period_s = 1.0 / lidar.config().rate_hz;
            if self.time >= self.next_sweep_start + std::time::Duration::from_secs_f64(period_s) {
                let start = self.next_sweep_start;
                let body_from_lidar = self.robot.params().body_from_lidar;
                let index = lidar.begin_sweep();
                let columns = lidar.config().columns;
                let blocks = 16.min(columns).max(1);
                let per = columns.div_ceil(blocks);
                let track = &self.track;
                let world = &self.site.world;
                let lidar_ref: &Os1Lidar = lidar;
                let at =
                    |s: f64| track.at_offset(start, s).unwrap_or(world_from_body) * body_from_lidar;
                let block = |b: usize| {
                    lidar_ref.sweep_columns(
                        world,
                        index,
                        b * per..((b + 1) * per).min(columns),
                        &at,
                    )
                };
                let parts = runner.run(blocks, &block);
                if let Ok(sweep) = lidar_ref.assemble(start, index, parts) {
                    events.push(SimEvent::Sweep {
                        sweep: Box::new(sweep),
                        odom_from_world: self.odom_from_world,
                    });
                }
                self.next_sweep_start = start + std::time::Duration::from_secs_f64(period_s);
                self.track
                    .forget_before(self.next_sweep_start.min(self.next_scan_start));
            }
        }
        if self.lidar.is_none() {
            self.track.forget_before(self.next_scan_start);
        }
    }

    fn add_drift(&mut self, drift: &DriftConfig, moved_m: f64) {
        if moved_m <= 0.0 {
            return;
        }
        let s = moved_m.sqrt();
        let n = |rng: &mut rand_pcg::Pcg32| super::beam::normal(rng);
        let dx = n(&mut self.drift_rng) * drift.translation_sigma_per_sqrt_m * s;
        let dy = n(&mut self.drift_rng) * drift.translation_sigma_per_sqrt_m * s;
        let dyaw = n(&mut self.drift_rng) * drift.yaw_sigma_rad_per_sqrt_m * s;
        // The error grows about the robot, as a SLAM's does.
        let robot = self.robot.world_from_body().translation.vector;
        let about_robot: Pose3 = Translation3::from(robot)
            * UnitQuaternion::from_euler_angles(0.0, 0.0, dyaw)
            * Translation3::from(-robot);
        let step: Pose3 = Translation3::new(dx, dy, 0.0) * about_robot;
        self.odom_from_world = step * self.odom_from_world;
    }
}
