//! Commands to a robot: what the mission core (or an inspector) asks the robot's base to do.
//!
//! The same type drives the simulator's robots and, through the live link, a real robot.

use nalgebra::Point2;

use super::Twist;

/// One command to the robot base. A new command replaces the one being carried out.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum RobotCommand {
    /// Walk through these map-frame points in order (x, y in metres), at most `speed_mps`
    /// (None: the robot's own cruise speed); stop at the last one.
    FollowWaypoints {
        waypoints_m: Vec<Point2<f64>>,
        speed_mps: Option<f64>,
    },
    /// Move with this body-frame twist until the next command (teleop, fine approach).
    Velocity(Twist),
    /// Stand still and run the scanning motion (seed 0: combined roll and pitch of the body)
    /// for this long.
    ScanMotion { duration_s: f64 },
    /// Stop now and hold.
    Stop,
}
