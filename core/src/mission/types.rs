//! What goes into a mission and what comes out: sensor messages, operator commands, states and
//! events.
//!
//! Owns [`SensorMessage`], [`OperatorCommand`] and its [`Action`], [`MissionState`] (seed 0,
//! Fig. 6, plus the operator's states), [`ViewpointRef`], [`Event`] and [`Tick`]. Does not own the
//! state machine that moves between them (`tick`, `command`) or the journal's records
//! (`journal`).

use nalgebra::Point2;
use serde::{Deserialize, Serialize};

use super::journal::JournalEntry;
use crate::bev::PixelRect;
use crate::detect::Detection;
use crate::plan::{Uncovered, Viewpoint};
use crate::scaffold::{RegistryChange, StatusChange};
use crate::types::{Odometry, PointCloud, Pose2, RobotCommand, Time, Twist};

/// One message from the robot's sensors or its SLAM, already in the map frame.
#[derive(Debug, Clone, PartialEq)]
pub enum SensorMessage {
    /// A registered scan (LIO-SAM's `cloud_registered_raw`): points in the map frame.
    Cloud(PointCloud),
    /// The robot's pose in the map frame (`frame_from_child` = `map_from_robot`).
    Odometry(Odometry),
    /// A bare planar pose in the map frame, with its stamp.
    Pose { stamp: Time, map_from_robot: Pose2 },
    /// An IMU sample or anything else the mission does not read (kept so that a recording can be
    /// fed whole); ignored.
    Other { stamp: Time },
}

impl SensorMessage {
    pub fn stamp(&self) -> Time {
        match self {
            SensorMessage::Cloud(c) => c.stamp,
            SensorMessage::Odometry(o) => o.stamp,
            SensorMessage::Pose { stamp, .. } | SensorMessage::Other { stamp } => *stamp,
        }
    }
}

/// What an inspector asks, with the id the client chose to match the acknowledgement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OperatorCommand {
    pub id: String,
    pub action: Action,
}

impl OperatorCommand {
    pub fn new(id: impl Into<String>, action: Action) -> Self {
        Self {
            id: id.into(),
            action,
        }
    }
}

/// The operator's actions (issue 5, item 4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "action", rename_all = "snake_case")]
pub enum Action {
    /// Confirm a detected scaffold: it is to be scanned.
    Approve {
        scaffold: u32,
    },
    /// Not a scaffold: never visited.
    Reject {
        scaffold: u32,
    },
    /// Plan again now (the robot's tour and path).
    Replan,
    /// Go here next, before the tour; held until reached (within the arrival tolerance) or
    /// cleared. The yaw is journaled but not yet commanded: `FollowWaypoints` carries no
    /// heading, so the robot ends facing along its last segment.
    SetGoal {
        x_m: f64,
        y_m: f64,
        yaw_rad: f64,
    },
    ClearGoal,
    /// Drive by hand: autonomy yields until `Resume`; no twist for the dead-man time stops the
    /// robot.
    Teleop {
        twist: Twist,
    },
    /// Stop and hold until `Resume`.
    Pause,
    /// Back to autonomy from a pause or teleop (from an e-stop only when the config allows).
    Resume,
    EmergencyStop,
}

/// A viewpoint as states and records name it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ViewpointRef {
    pub scaffold_id: u32,
    pub x_m: f64,
    pub y_m: f64,
    pub yaw_rad: f64,
}

impl ViewpointRef {
    pub fn of(v: &Viewpoint) -> Self {
        Self {
            scaffold_id: v.scaffold_id,
            x_m: v.position_in_map.x,
            y_m: v.position_in_map.y,
            yaw_rad: v.yaw_rad,
        }
    }

    pub fn position_in_map(&self) -> Point2<f64> {
        Point2::new(self.x_m, self.y_m)
    }
}

/// Where the mission stands (seed 0, Fig. 6, and the operator's overrides).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "state", rename_all = "snake_case")]
pub enum MissionState {
    /// Not started (no pose yet), or waiting (for an approval, for a plan that failed).
    Idle,
    /// Nothing known: the scanning motion in place (seed 0: 10 s of roll and pitch).
    InitialScan,
    /// Walking to a frontier between known traversable and unknown space.
    Exploring {
        x_m: f64,
        y_m: f64,
    },
    /// Walking to the operator's goal.
    GoingToGoal {
        x_m: f64,
        y_m: f64,
    },
    /// Walking to the next viewpoint of the tour.
    Approaching {
        viewpoint: ViewpointRef,
    },
    /// The scanning motion at a viewpoint.
    Scanning {
        viewpoint: ViewpointRef,
    },
    /// An operator drives.
    Teleop,
    Paused,
    /// Emergency stop (see [`super::MissionConfig::allow_resume_after_emergency_stop`]).
    Stopped,
    /// Every scaffold to visit in the region is scanned and nothing is left to explore.
    Done,
}

impl MissionState {
    /// The operator holds the robot (autonomy does not move it).
    pub fn is_held(&self) -> bool {
        matches!(
            self,
            MissionState::Teleop | MissionState::Paused | MissionState::Stopped
        )
    }
}

/// What a mission tells its watchers.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// The map took a scan.
    MapUpdated {
        version: u64,
        points: usize,
    },
    /// A cloud was refused (wrong frame, bad arrays, full map).
    CloudRejected {
        stamp: Time,
        reason: String,
    },
    /// The BEV planes changed inside this rectangle.
    BevUpdated {
        dirty: PixelRect,
    },
    /// One detector run.
    Detections {
        stamp: Time,
        detections: Vec<Detection>,
    },
    DetectorFailed {
        stamp: Time,
        reason: String,
    },
    /// What the registry did with one detector run.
    Registry {
        changes: Vec<RegistryChange>,
    },
    /// A scaffold's status changed (an operator's approve or reject, the robot's scan).
    ScaffoldStatus(StatusChange),
    /// A new plan: the viewpoints still to scan in tour order, the parts of faces with no place
    /// to stand, and the path to the first target.
    PlanUpdated {
        tour: Vec<Viewpoint>,
        uncovered: Vec<Uncovered>,
        path_in_map: Vec<Point2<f64>>,
    },
    StateChanged {
        from: MissionState,
        to: MissionState,
        reason: String,
    },
    /// The answer to the operator command `id`.
    Ack {
        id: String,
        accepted: bool,
        reason: String,
    },
    /// A record for the journal (write it at the edge: [`super::JournalWriter`]).
    Decision(JournalEntry),
    /// A command for the robot base: send it on.
    RobotCommandIssued(RobotCommand),
}

impl Event {
    /// The robot command this event carries, if any: what the edge sends to the robot.
    pub fn robot_command(&self) -> Option<&RobotCommand> {
        match self {
            Event::RobotCommandIssued(c) => Some(c),
            _ => None,
        }
    }
}

/// What one [`super::Mission::tick`] gives: the robot commands (also in `events` as
/// [`Event::RobotCommandIssued`], in order) and the events.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Tick {
    pub commands: Vec<RobotCommand>,
    pub events: Vec<Event>,
}
