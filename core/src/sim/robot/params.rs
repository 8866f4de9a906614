//! The robots' build and limits: kinds, speeds, accelerations, body size and height, sensor
//! mounts, gait bob and the scanning motion, with the seeds' robots as defaults.

use nalgebra::Vector3;

use crate::types::Pose3;

/// Seed 0's scanning motion lasts 10 s.
pub const SCAN_MOTION_DURATION_S: f64 = 10.0;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RobotKind {
    /// Walks forward and turns (turns in place when far off heading); may side-step on command.
    Dog,
    /// Moves in any direction without turning (mecanum wheels).
    Ugv,
}

/// The body's scanning motion: roll and pitch, two sines of different periods under an envelope
/// that rises and falls smoothly over `ramp_s`, so that the motion starts and ends level.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ScanMotionParams {
    pub roll_amplitude_rad: f64,
    pub pitch_amplitude_rad: f64,
    pub roll_period_s: f64,
    pub pitch_period_s: f64,
    pub ramp_s: f64,
}

impl ScanMotionParams {
    /// Seed 0's dog: roll +-15 deg and pitch +-20 deg, combined (2 roll and 3 pitch cycles in 10 s).
    pub fn dog() -> Self {
        Self {
            roll_amplitude_rad: 15f64.to_radians(),
            pitch_amplitude_rad: 20f64.to_radians(),
            roll_period_s: 5.0,
            pitch_period_s: 10.0 / 3.0,
            ramp_s: 1.0,
        }
    }

    /// A body that cannot tilt (the UGV): the scan motion is standing still.
    pub fn none() -> Self {
        Self {
            roll_amplitude_rad: 0.0,
            pitch_amplitude_rad: 0.0,
            ..Self::dog()
        }
    }

    /// (roll, pitch) at `t_s` into a scan of `duration_s`; level outside [0, duration_s].
    pub fn angles_at(&self, t_s: f64, duration_s: f64) -> (f64, f64) {
        if !(0.0..=duration_s).contains(&t_s) {
            return (0.0, 0.0);
        }
        let ramp = self.ramp_s.min(0.5 * duration_s).max(1e-9);
        let smooth = |u: f64| {
            let u = u.clamp(0.0, 1.0);
            u * u * (3.0 - 2.0 * u)
        };
        let envelope = smooth(t_s / ramp) * smooth((duration_s - t_s) / ramp);
        let phase = |period: f64| (std::f64::consts::TAU * t_s / period).sin();
        (
            self.roll_amplitude_rad * envelope * phase(self.roll_period_s),
            self.pitch_amplitude_rad * envelope * phase(self.pitch_period_s),
        )
    }
}

/// A robot's build and limits; [`RobotParams::dog`] and [`RobotParams::ugv`] are the seeds'.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RobotParams {
    pub kind: RobotKind,
    pub max_speed_mps: f64,
    pub max_lateral_speed_mps: f64,
    pub max_yaw_rate_radps: f64,
    pub max_accel_mps2: f64,
    pub max_yaw_accel_radps2: f64,
    /// Deceleration on Stop, when idle and when scanning starts.
    pub brake_decel_mps2: f64,
    pub body_half_extents_m: Vector3<f64>,
    /// Height of the body centre above the ground.
    pub body_height_m: f64,
    /// Obstacles lower than this are stepped (or driven) over.
    pub step_height_m: f64,
    /// Where the LiDAR sits on the body: `world_from_lidar = world_from_body * body_from_lidar`.
    pub body_from_lidar: Pose3,
    pub gait_bob_amplitude_m: f64,
    pub gait_frequency_hz: f64,
    pub scan: ScanMotionParams,
    /// Fastest change of the scan tilt (used when a scan is cut short).
    pub max_tilt_rate_radps: f64,
    /// The last waypoint counts as reached within this distance.
    pub goal_tolerance_m: f64,
    /// An intermediate waypoint counts as passed within this distance (carrot following).
    pub waypoint_pass_radius_m: f64,
    /// The dog turns in place when the heading error is larger.
    pub turn_in_place_above_rad: f64,
    /// Turn rate per radian of heading error.
    pub heading_gain_per_s: f64,
    /// Speed per metre left near the last waypoint.
    pub approach_gain_per_s: f64,
    /// The UGV turns towards its travel direction (off: it keeps its heading, as seed 1's does).
    pub face_travel_direction: bool,
}

impl RobotParams {
    /// Seed 0's robot dog (Unitree A1 class) with the OS1-128 on its back.
    pub fn dog() -> Self {
        Self {
            kind: RobotKind::Dog,
            max_speed_mps: 1.0,
            max_lateral_speed_mps: 0.4,
            max_yaw_rate_radps: 1.5,
            max_accel_mps2: 1.0,
            max_yaw_accel_radps2: 3.0,
            brake_decel_mps2: 2.0,
            body_half_extents_m: Vector3::new(0.35, 0.15, 0.15),
            body_height_m: 0.45,
            step_height_m: 0.10,
            // On the back, 0.15 m above the body centre.
            body_from_lidar: Pose3::translation(-0.05, 0.0, 0.15),
            gait_bob_amplitude_m: 0.01,
            gait_frequency_hz: 2.0,
            scan: ScanMotionParams::dog(),
            max_tilt_rate_radps: 1.5,
            goal_tolerance_m: 0.05,
            waypoint_pass_radius_m: 0.3,
            turn_in_place_above_rad: 0.6,
            heading_gain_per_s: 2.0,
            approach_gain_per_s: 1.0,
            face_travel_direction: true,
        }
    }

    /// Seed 1's holonomic UGV (4WD mecanum) with the RPLiDAR on top.
    pub fn ugv() -> Self {
        Self {
            kind: RobotKind::Ugv,
            max_speed_mps: 0.8,
            max_lateral_speed_mps: 0.8,
            max_yaw_rate_radps: 1.0,
            max_accel_mps2: 0.8,
            max_yaw_accel_radps2: 2.0,
            brake_decel_mps2: 2.0,
            body_half_extents_m: Vector3::new(0.35, 0.3, 0.2),
            body_height_m: 0.25,
            step_height_m: 0.02,
            // The A1's scan plane, 6 cm above the top plate, a little ahead of the centre.
            body_from_lidar: Pose3::translation(0.1, 0.0, 0.26),
            gait_bob_amplitude_m: 0.0,
            gait_frequency_hz: 0.0,
            scan: ScanMotionParams::none(),
            max_tilt_rate_radps: 1.0,
            goal_tolerance_m: 0.05,
            // 0.2 m, not 0.3: the follower cuts a corner by about this radius's share of it,
            // and the explorer keeps only 0.1 m between the box and what it has mapped (at 0.3
            // a body corner touched a table leg and a door jamb in 40 buildings).
            waypoint_pass_radius_m: 0.2,
            turn_in_place_above_rad: 0.6,
            heading_gain_per_s: 2.0,
            approach_gain_per_s: 1.0,
            face_travel_direction: false,
        }
    }

    pub fn for_kind(kind: RobotKind) -> Self {
        match kind {
            RobotKind::Dog => Self::dog(),
            RobotKind::Ugv => Self::ugv(),
        }
    }
}
