//! The simulated robot bases: a robot dog (seed 0: Unitree A1 class, an OS1-128 on its back,
//! a scanning motion of combined roll and pitch) and a holonomic UGV (seed 1: mecanum wheels,
//! an RPLiDAR on top). Each carries out [`RobotCommand`]s and collides with the world.
//!
//! Owns the kinematics: planar motion with speed, turn-rate and acceleration limits (a dog sent
//! to a waypoint far off its heading brakes to a stop before it turns on the spot), the body's
//! height, roll and pitch (terrain slope under the footprint, the scanning motion, the dog's gait
//! bob), collision, and the motion quantities an IMU needs. Does not own the sensors (they take
//! [`SimRobot::world_from_lidar`], or a [`PoseTrack`] of it within a sweep) nor the mission.
//!
//! Collision: before a step is committed, the body box and the undercarriage box (legs or
//! wheels: the body's footprint from `step_height_m` above the ground up to the body) are tested
//! with [`Collider::box_collision`] along the way, in sub-steps of at most 2 cm and 1 deg, so a
//! thin wall cannot be jumped over by a long step. On contact the robot stays at the last free
//! sub-step, stops, reports the object and stays [`RobotState::Blocked`] until a new command; it
//! never passes through anything. Things lower than `step_height_m` are stepped over.
//!
//! Motion quantities come from finite differences of the committed poses, so they are consistent
//! with them: integrating `angular_velocity_body_radps` (`R_k = R_{k-1} exp(w dt)`) and
//! `linear_acceleration_world_mps2` (semi-implicit Euler) gives the poses back. Step at the IMU
//! rate or faster.

use nalgebra::{Point2, Translation3, UnitQuaternion, Vector3};

use super::{Collider, Terrain};
use crate::types::{Pose2, Pose3, RobotCommand, Twist};

mod params;
mod track;

pub use params::{RobotKind, RobotParams, SCAN_MOTION_DURATION_S, ScanMotionParams};
pub use track::PoseTrack;

/// Longest translation of one collision-checked sub-step.
const SUBSTEP_M: f64 = 0.02;
/// Largest rotation (yaw, roll or pitch) of one sub-step.
const SUBSTEP_RAD: f64 = 0.017_453_292_519_943_295;
/// Below this speed (m/s) and turn rate (rad/s) the robot counts as standing.
const STANDING: f64 = 0.02;
/// The dog starts a turn on the spot once it walks slower than this (m/s); until then it
/// brakes. 0.1 m/s: the body then drifts under a centimetre while the turn gets going.
const TURN_IN_PLACE_BELOW_MPS: f64 = 0.1;

/// What the robot is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RobotState {
    Idle,
    Following,
    Velocity,
    Scanning,
    Stopped,
    /// A collision stopped the robot; it waits for a new command.
    Blocked {
        object_id: u32,
    },
}

/// What one step did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    /// The object that refused this step's motion, if any.
    pub collision: Option<u32>,
    pub state: RobotState,
    /// The command in progress ended this step (last waypoint reached, scan done).
    pub finished: bool,
}

#[derive(Debug, Clone, PartialEq)]
enum Task {
    Idle,
    Follow {
        waypoints: Vec<Point2<f64>>,
        next: usize,
        speed_mps: f64,
    },
    Velocity(Twist),
    Scan {
        elapsed_s: f64,
        duration_s: f64,
    },
    Stop,
    Blocked(u32),
}

/// The robot's free coordinates; the full pose follows from them and the terrain.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Posture {
    x_m: f64,
    y_m: f64,
    yaw_rad: f64,
    scan_roll_rad: f64,
    scan_pitch_rad: f64,
    gait_phase_rad: f64,
    /// 0 standing .. 1 at full speed: scales the gait bob.
    gait_scale: f64,
}

impl Posture {
    fn lerp(&self, to: &Posture, s: f64) -> Posture {
        let mix = |a: f64, b: f64| a + (b - a) * s;
        Posture {
            x_m: mix(self.x_m, to.x_m),
            y_m: mix(self.y_m, to.y_m),
            yaw_rad: mix(self.yaw_rad, to.yaw_rad),
            scan_roll_rad: mix(self.scan_roll_rad, to.scan_roll_rad),
            scan_pitch_rad: mix(self.scan_pitch_rad, to.scan_pitch_rad),
            gait_phase_rad: mix(self.gait_phase_rad, to.gait_phase_rad),
            gait_scale: mix(self.gait_scale, to.gait_scale),
        }
    }
}

/// A simulated robot base.
#[derive(Debug, Clone)]
pub struct SimRobot {
    params: RobotParams,
    task: Task,
    posture: Posture,
    /// Executed body velocity: forward (m/s), left (m/s), yaw rate (rad/s).
    velocity: Vector3<f64>,
    world_from_body: Pose3,
    linear_velocity_world_mps: Vector3<f64>,
    linear_acceleration_world_mps2: Vector3<f64>,
    angular_velocity_body_radps: Vector3<f64>,
}

impl SimRobot {
    /// A robot standing at the planar pose `world_from_start` on `terrain`, idle.
    pub fn new<T: Terrain + ?Sized>(
        params: RobotParams,
        world_from_start: &Pose2,
        terrain: &T,
    ) -> Self {
        let posture = Posture {
            x_m: world_from_start.translation.x,
            y_m: world_from_start.translation.y,
            yaw_rad: world_from_start.rotation.angle(),
            scan_roll_rad: 0.0,
            scan_pitch_rad: 0.0,
            gait_phase_rad: 0.0,
            gait_scale: 0.0,
        };
        let world_from_body = body_pose(&params, &posture, terrain);
        Self {
            params,
            task: Task::Idle,
            posture,
            velocity: Vector3::zeros(),
            world_from_body,
            linear_velocity_world_mps: Vector3::zeros(),
            linear_acceleration_world_mps2: Vector3::zeros(),
            angular_velocity_body_radps: Vector3::zeros(),
        }
    }

    pub fn params(&self) -> &RobotParams {
        &self.params
    }

    /// Takes a new command; it replaces the one in progress (and ends a Blocked state).
    /// Non-finite numbers (from a broken link) are dropped: waypoints skipped, twist parts zeroed.
    pub fn apply(&mut self, command: &RobotCommand) {
        self.task = match command {
            RobotCommand::FollowWaypoints {
                waypoints_m,
                speed_mps,
            } => {
                let waypoints: Vec<Point2<f64>> = waypoints_m
                    .iter()
                    .filter(|p| p.x.is_finite() && p.y.is_finite())
                    .copied()
                    .collect();
                let cruise = speed_mps
                    .filter(|s| s.is_finite())
                    .unwrap_or(self.params.max_speed_mps);
                if waypoints.is_empty() {
                    Task::Idle
                } else {
                    Task::Follow {
                        waypoints,
                        next: 0,
                        speed_mps: cruise.clamp(0.05, self.params.max_speed_mps),
                    }
                }
            }
            RobotCommand::Velocity(twist) => Task::Velocity(Twist {
                linear_mps: twist.linear_mps.map(finite_or_zero),
                angular_radps: twist.angular_radps.map(finite_or_zero),
            }),
            RobotCommand::ScanMotion { duration_s } => Task::Scan {
                elapsed_s: 0.0,
                duration_s: finite_or_zero(*duration_s).max(0.0),
            },
            RobotCommand::Stop => Task::Stop,
        };
    }

    pub fn state(&self) -> RobotState {
        match self.task {
            Task::Idle => RobotState::Idle,
            Task::Follow { .. } => RobotState::Following,
            Task::Velocity(_) => RobotState::Velocity,
            Task::Scan { .. } => RobotState::Scanning,
            Task::Stop => RobotState::Stopped,
            Task::Blocked(object_id) => RobotState::Blocked { object_id },
        }
    }

    /// No command in progress (idle, stopped or blocked) and standing still.
    pub fn is_idle(&self) -> bool {
        matches!(self.task, Task::Idle | Task::Stop | Task::Blocked(_)) && self.is_standing()
    }

    fn is_standing(&self) -> bool {
        self.velocity.xy().norm() < STANDING && self.velocity.z.abs() < STANDING
    }

    pub fn world_from_body(&self) -> Pose3 {
        self.world_from_body
    }

    pub fn world_from_lidar(&self) -> Pose3 {
        self.world_from_body * self.params.body_from_lidar
    }

    /// x, y and heading.
    pub fn planar_pose(&self) -> Pose2 {
        Pose2::new(
            nalgebra::Vector2::new(self.posture.x_m, self.posture.y_m),
            self.posture.yaw_rad,
        )
    }

    /// The body's twist over the last step, in the body frame.
    pub fn body_twist(&self) -> Twist {
        Twist {
            linear_mps: self
                .world_from_body
                .rotation
                .inverse_transform_vector(&self.linear_velocity_world_mps),
            angular_radps: self.angular_velocity_body_radps,
        }
    }

    /// Angular velocity over the last step, body frame (for the gyroscope).
    pub fn angular_velocity_body_radps(&self) -> Vector3<f64> {
        self.angular_velocity_body_radps
    }

    /// Linear acceleration over the last step, world frame, without gravity (for the
    /// accelerometer).
    pub fn linear_acceleration_world_mps2(&self) -> Vector3<f64> {
        self.linear_acceleration_world_mps2
    }

    pub fn linear_velocity_world_mps(&self) -> Vector3<f64> {
        self.linear_velocity_world_mps
    }

    /// The boxes tested for collision at the current pose: the body, then the undercarriage.
    pub fn collision_boxes<T: Terrain + ?Sized>(&self, terrain: &T) -> Vec<(Pose3, Vector3<f64>)> {
        let mut boxes = vec![(
            body_pose(&self.params, &self.posture, terrain),
            self.params.body_half_extents_m,
        )];
        boxes.extend(undercarriage(&self.params, &self.posture, terrain));
        boxes
    }

    /// Advances the robot by `dt_s` seconds in `world`.
    pub fn step<W: Terrain + Collider + ?Sized>(&mut self, dt_s: f64, world: &W) -> StepOutcome {
        if !(dt_s > 0.0 && dt_s.is_finite()) {
            return self.outcome(None, false);
        }
        let (desired, tilt_goal, brake, finished) = self.plan(dt_s);
        let velocity = self.limited_velocity(desired, brake, dt_s);
        let target = self.next_posture(&velocity, tilt_goal, dt_s);

        let start = self.posture;
        let substeps = substeps(&start, &target);
        let mut reached = start;
        let mut collision = None;
        for k in 1..=substeps {
            let candidate = start.lerp(&target, k as f64 / substeps as f64);
            if let Some(id) = collides(&self.params, &candidate, world) {
                collision = Some(id);
                break;
            }
            reached = candidate;
        }
        reached.yaw_rad = wrap_angle(reached.yaw_rad);
        reached.gait_phase_rad %= std::f64::consts::TAU;
        self.posture = reached;
        if let Some(id) = collision {
            self.velocity = Vector3::zeros();
            self.posture.gait_scale = 0.0;
            self.task = Task::Blocked(id);
        } else {
            self.velocity = velocity;
        }

        let world_from_body = body_pose(&self.params, &self.posture, world);
        let linear_velocity =
            (world_from_body.translation.vector - self.world_from_body.translation.vector) / dt_s;
        self.linear_acceleration_world_mps2 =
            (linear_velocity - self.linear_velocity_world_mps) / dt_s;
        self.linear_velocity_world_mps = linear_velocity;
        self.angular_velocity_body_radps =
            (self.world_from_body.rotation.inverse() * world_from_body.rotation).scaled_axis()
                / dt_s;
        self.world_from_body = world_from_body;
        self.outcome(collision, finished && collision.is_none())
    }

    fn outcome(&self, collision: Option<u32>, finished: bool) -> StepOutcome {
        StepOutcome {
            collision,
            state: self.state(),
            finished,
        }
    }

    /// The task's wish for this step: body velocity, scan tilt, whether to brake, and whether
    /// the task ended. Advances waypoints and the scan clock.
    fn plan(&mut self, dt_s: f64) -> (Vector3<f64>, (f64, f64), bool, bool) {
        let standing = self.is_standing();
        let p = &self.params;
        let (x, y) = (self.posture.x_m, self.posture.y_m);
        match &mut self.task {
            Task::Idle | Task::Stop | Task::Blocked(_) => {
                (Vector3::zeros(), (0.0, 0.0), true, false)
            }
            Task::Velocity(twist) => {
                let v = Vector3::new(
                    twist.linear_mps.x,
                    twist.linear_mps.y,
                    twist.angular_radps.z,
                );
                (v, (0.0, 0.0), false, false)
            }
            Task::Scan {
                elapsed_s,
                duration_s,
            } => {
                if standing {
                    *elapsed_s += dt_s;
                }
                let tilt = p.scan.angles_at(*elapsed_s, *duration_s);
                let done = *elapsed_s >= *duration_s;
                if done {
                    self.task = Task::Idle;
                }
                (Vector3::zeros(), tilt, true, done)
            }
            Task::Follow {
                waypoints,
                next,
                speed_mps,
            } => {
                let here = Point2::new(x, y);
                let last = waypoints.len() - 1;
                while *next < last && (waypoints[*next] - here).norm() < p.waypoint_pass_radius_m {
                    *next += 1;
                }
                let to_target = waypoints[*next] - here;
                let remaining_m = to_target.norm()
                    + waypoints[*next..]
                        .windows(2)
                        .map(|w| (w[1] - w[0]).norm())
                        .sum::<f64>();
                if *next == last && to_target.norm() < p.goal_tolerance_m {
                    self.task = Task::Idle;
                    return (Vector3::zeros(), (0.0, 0.0), true, true);
                }
                let speed = speed_mps
                    .min((2.0 * p.max_accel_mps2 * remaining_m).sqrt())
                    .min(p.approach_gain_per_s * remaining_m);
                let heading_error =
                    wrap_angle(to_target.y.atan2(to_target.x) - self.posture.yaw_rad);
                let turn = (p.heading_gain_per_s * heading_error)
                    .clamp(-p.max_yaw_rate_radps, p.max_yaw_rate_radps);
                let walking = self.velocity.xy().norm() > TURN_IN_PLACE_BELOW_MPS;
                let (v, brake) = match p.kind {
                    // A turn on the spot begins once the walk has stopped, braking: a turn
                    // while still walking sweeps the body along an arc off the path.
                    RobotKind::Dog if heading_error.abs() > p.turn_in_place_above_rad => {
                        if walking {
                            (Vector3::zeros(), true)
                        } else {
                            (Vector3::new(0.0, 0.0, turn), false)
                        }
                    }
                    RobotKind::Dog => (Vector3::new(speed * heading_error.cos(), 0.0, turn), false),
                    RobotKind::Ugv => {
                        let along = to_target / to_target.norm() * speed;
                        let (s, c) = self.posture.yaw_rad.sin_cos();
                        let far = to_target.norm() > p.waypoint_pass_radius_m;
                        let w = if p.face_travel_direction && far {
                            turn
                        } else {
                            0.0
                        };
                        (
                            Vector3::new(c * along.x + s * along.y, -s * along.x + c * along.y, w),
                            false,
                        )
                    }
                };
                (v, (0.0, 0.0), brake, false)
            }
        }
    }

    /// The wished velocity within the speed limits, reached under the acceleration limits.
    fn limited_velocity(&self, desired: Vector3<f64>, brake: bool, dt_s: f64) -> Vector3<f64> {
        let p = &self.params;
        let desired = Vector3::new(
            desired.x.clamp(-p.max_speed_mps, p.max_speed_mps),
            desired
                .y
                .clamp(-p.max_lateral_speed_mps, p.max_lateral_speed_mps),
            desired.z.clamp(-p.max_yaw_rate_radps, p.max_yaw_rate_radps),
        );
        let accel = if brake {
            p.brake_decel_mps2
        } else {
            p.max_accel_mps2
        };
        let change = desired.xy() - self.velocity.xy();
        let max_change = accel * dt_s;
        let linear = if change.norm() > max_change {
            self.velocity.xy() + change * (max_change / change.norm())
        } else {
            desired.xy()
        };
        let max_turn_change = p.max_yaw_accel_radps2 * dt_s;
        let yaw_rate = self.velocity.z
            + (desired.z - self.velocity.z).clamp(-max_turn_change, max_turn_change);
        Vector3::new(linear.x, linear.y, yaw_rate)
    }

    /// Where the step would take the robot if nothing were in the way.
    fn next_posture(&self, velocity: &Vector3<f64>, tilt_goal: (f64, f64), dt_s: f64) -> Posture {
        let p = &self.params;
        let mut next = self.posture;
        let mid_yaw = next.yaw_rad + 0.5 * velocity.z * dt_s;
        let (s, c) = mid_yaw.sin_cos();
        next.x_m += (c * velocity.x - s * velocity.y) * dt_s;
        next.y_m += (s * velocity.x + c * velocity.y) * dt_s;
        next.yaw_rad += velocity.z * dt_s;
        let max_tilt = p.max_tilt_rate_radps * dt_s;
        next.scan_roll_rad += (tilt_goal.0 - next.scan_roll_rad).clamp(-max_tilt, max_tilt);
        next.scan_pitch_rad += (tilt_goal.1 - next.scan_pitch_rad).clamp(-max_tilt, max_tilt);
        let effort = velocity.xy().norm() + 0.3 * velocity.z.abs();
        next.gait_scale = (effort / p.max_speed_mps.max(1e-9)).min(1.0);
        if next.gait_scale > 0.0 {
            next.gait_phase_rad += std::f64::consts::TAU * p.gait_frequency_hz * dt_s;
        }
        next
    }
}

/// How many collision-checked sub-steps the move from `a` to `b` needs.
fn substeps(a: &Posture, b: &Posture) -> usize {
    let moved_m = (b.x_m - a.x_m).hypot(b.y_m - a.y_m);
    let turned_rad = (b.yaw_rad - a.yaw_rad)
        .abs()
        .max((b.scan_roll_rad - a.scan_roll_rad).abs())
        .max((b.scan_pitch_rad - a.scan_pitch_rad).abs());
    let n = (moved_m / SUBSTEP_M).max(turned_rad / SUBSTEP_RAD).ceil();
    (n as usize).clamp(1, 100_000)
}

/// The ground under the footprint: mean height, and the roll and pitch of a body resting on it.
fn stance<T: Terrain + ?Sized>(
    params: &RobotParams,
    posture: &Posture,
    terrain: &T,
) -> (f64, f64, f64) {
    let (l, w) = (params.body_half_extents_m.x, params.body_half_extents_m.y);
    let (s, c) = posture.yaw_rad.sin_cos();
    let (x, y) = (posture.x_m, posture.y_m);
    let front = terrain.ground_height_m(x + l * c, y + l * s);
    let back = terrain.ground_height_m(x - l * c, y - l * s);
    let left = terrain.ground_height_m(x - w * s, y + w * c);
    let right = terrain.ground_height_m(x + w * s, y - w * c);
    let ground_m = 0.25 * (front + back + left + right);
    let pitch = -((front - back) / (2.0 * l)).atan();
    let roll = ((left - right) / (2.0 * w)).atan();
    (ground_m, roll, pitch)
}

fn body_pose<T: Terrain + ?Sized>(params: &RobotParams, posture: &Posture, terrain: &T) -> Pose3 {
    let (ground_m, roll, pitch) = stance(params, posture, terrain);
    let bob_m = params.gait_bob_amplitude_m * posture.gait_scale * posture.gait_phase_rad.sin();
    Pose3::from_parts(
        Translation3::new(
            posture.x_m,
            posture.y_m,
            ground_m + params.body_height_m + bob_m,
        ),
        UnitQuaternion::from_euler_angles(
            roll + posture.scan_roll_rad,
            pitch + posture.scan_pitch_rad,
            posture.yaw_rad,
        ),
    )
}

/// The legs' (or wheels') box: the body footprint from `step_height_m` above the ground to the
/// body's underside, tilted with the terrain only.
fn undercarriage<T: Terrain + ?Sized>(
    params: &RobotParams,
    posture: &Posture,
    terrain: &T,
) -> Option<(Pose3, Vector3<f64>)> {
    let half = params.body_half_extents_m;
    let underside_m = params.body_height_m - half.z;
    let half_height_m = 0.5 * (underside_m - params.step_height_m);
    if half_height_m <= 0.0 {
        return None;
    }
    let (ground_m, roll, pitch) = stance(params, posture, terrain);
    let centre_z = ground_m + params.step_height_m + half_height_m;
    Some((
        Pose3::from_parts(
            Translation3::new(posture.x_m, posture.y_m, centre_z),
            UnitQuaternion::from_euler_angles(roll, pitch, posture.yaw_rad),
        ),
        Vector3::new(half.x, half.y, half_height_m),
    ))
}

fn collides<W: Terrain + Collider + ?Sized>(
    params: &RobotParams,
    posture: &Posture,
    world: &W,
) -> Option<u32> {
    world
        .box_collision(
            &body_pose(params, posture, world),
            &params.body_half_extents_m,
        )
        .or_else(|| {
            let (pose, half) = undercarriage(params, posture, world)?;
            world.box_collision(&pose, &half)
        })
}

fn wrap_angle(a: f64) -> f64 {
    let wrapped =
        (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
    if wrapped == -std::f64::consts::PI {
        std::f64::consts::PI
    } else {
        wrapped
    }
}

fn finite_or_zero(v: f64) -> f64 {
    if v.is_finite() { v } else { 0.0 }
}

#[cfg(test)]
mod tests;
