//! The one pipeline: sensor messages in, events and robot commands out, operator commands
//! applied (DESIGN.md, `mission::Mission`; issue 5).
//!
//! Owns [`Mission`] (map, BEV, detector cadence, registry, plan and the state machine of seed 0,
//! Fig. 6), its inputs and outputs ([`SensorMessage`], [`OperatorCommand`], [`Event`], [`Tick`]),
//! [`MissionConfig`], and the journal ([`journal`]). No threads, no I/O, no wall clock: time comes
//! only from message stamps and [`Mission::tick`]'s `now`, so the same inputs give the same
//! outputs. Does not own the algorithms it wires (`map`, `bev`, `detect`, `scaffold`, `plan`), the
//! journal file or the link (the edges).
//!
//! How the edge drives it: feed every message to [`Mission::ingest`], every operator command to
//! [`Mission::command`], call [`Mission::tick`] at the control rate (10 Hz is plenty), send on
//! every [`Event::RobotCommandIssued`] (from `command` as well: an e-stop's `Stop` comes at
//! once) and append every [`Event::Decision`] to the journal.

mod command;
mod config;
pub mod journal;
mod planning;
mod tick;
mod types;

#[cfg(test)]
mod tests;

pub use config::{MissionConfig, MissionRoi, TourOrder};
pub use journal::{
    Decision, JournalEntry, JournalError, JournalWriter, ReplayInput, parse_journal, to_json_line,
};
pub use types::{Action, Event, MissionState, OperatorCommand, SensorMessage, Tick, ViewpointRef};

use nalgebra::Point2;

use crate::bev::Bev;
use crate::detect::{DetectInput, Detector};
use crate::map::VoxelMap;
use crate::plan::{PlanError, TraversabilityGrid, Viewpoint};
use crate::scaffold::{Registry, RegistryChange, Status};
use crate::types::{Footprint, Pose2, RobotCommand, Time, pose2_from_pose3};

use planning::Route;

/// What went wrong making a mission.
#[derive(Debug, thiserror::Error)]
pub enum MissionError {
    #[error("mission: map: {0}")]
    Map(#[from] crate::map::MapError),
    #[error("mission: BEV: {0}")]
    Bev(#[from] crate::bev::BevError),
    #[error("mission: plan: {0}")]
    Plan(#[from] PlanError),
}

/// The teleop channel's state.
#[derive(Debug, Clone, Copy, PartialEq)]
struct TeleopState {
    last_twist_at: Time,
    stopped: bool,
}

/// The mission (see the module doc).
pub struct Mission {
    config: MissionConfig,
    detector: Box<dyn Detector>,
    map: VoxelMap,
    bev: Bev,
    registry: Registry,
    state: MissionState,
    /// The latest pose of the robot, map frame.
    pose: Option<Pose2>,
    /// The latest time seen (messages, ticks, commands).
    now: Time,
    last_detect_at: Option<Time>,
    new_area_m2: f64,
    map_version_detected: u64,
    /// The grid of the current map version (built when needed).
    grid: Option<TraversabilityGrid>,
    /// When `grid` was built (mission time).
    grid_built_at: Option<Time>,
    /// The route being walked: target, path and the plan it came from.
    route: Option<Route>,
    /// The plan must be made again (new scaffolds, a command, a blocked path).
    replan: Option<String>,
    goal: Option<(Point2<f64>, f64)>,
    /// Every viewpoint of the last tour plan, done or not (to tell when a scaffold is done).
    planned: Vec<Viewpoint>,
    /// Viewpoints scanned, by scaffold.
    scanned_at: Vec<(u32, Point2<f64>)>,
    /// Since when and where the robot last made progress, and towards which target (a new
    /// route to the same target keeps the clock running: replans every second must not hide a
    /// robot that stands still).
    progress: Option<(Time, Point2<f64>, Point2<f64>)>,
    /// Targets the robot stalled on, and how often.
    stalls: Vec<(Point2<f64>, u32)>,
    /// Viewpoints given up after stalls (not planned again), by scaffold.
    skipped: Vec<(u32, Point2<f64>)>,
    /// Frontier targets walked to, given up, or seen on the way (not chosen again).
    explored: Vec<Point2<f64>>,
    initial_scan_done: bool,
    /// With `survey_first`: no frontier was left once, the tour may begin.
    survey_done: bool,
    /// When the current scanning motion began.
    scan_started: Option<Time>,
    teleop: Option<TeleopState>,
    /// The map version the last failed plan was tried at (not retried until the map changes).
    failed_at_version: Option<u64>,
}

impl std::fmt::Debug for Mission {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Mission")
            .field("state", &self.state)
            .field("map_points", &self.map.len())
            .field("scaffolds", &self.registry.scaffolds().len())
            .finish_non_exhaustive()
    }
}

impl Mission {
    /// A mission that has seen nothing, in state `Idle`.
    pub fn new(
        config: MissionConfig,
        detector: Box<dyn Detector>,
    ) -> Result<Mission, MissionError> {
        let map = VoxelMap::new(config.map_config())?;
        let bev = Bev::new(config.bev_config().grid()?);
        config.traversability.validate()?;
        Ok(Mission {
            registry: Registry::new(config.registry),
            config,
            detector,
            map,
            bev,
            state: MissionState::Idle,
            pose: None,
            now: Time::ZERO,
            last_detect_at: None,
            new_area_m2: 0.0,
            map_version_detected: 0,
            grid: None,
            grid_built_at: None,
            route: None,
            replan: None,
            goal: None,
            planned: Vec::new(),
            scanned_at: Vec::new(),
            explored: Vec::new(),
            progress: None,
            stalls: Vec::new(),
            skipped: Vec::new(),
            initial_scan_done: false,
            survey_done: false,
            scan_started: None,
            teleop: None,
            failed_at_version: None,
        })
    }

    pub fn config(&self) -> &MissionConfig {
        &self.config
    }

    pub fn state(&self) -> MissionState {
        self.state
    }

    pub fn map(&self) -> &VoxelMap {
        &self.map
    }

    pub fn bev(&self) -> &Bev {
        &self.bev
    }

    pub fn registry(&self) -> &Registry {
        &self.registry
    }

    /// The latest pose of the robot (map frame), once one came.
    pub fn pose(&self) -> Option<Pose2> {
        self.pose
    }

    /// The viewpoints scanned so far, in the order they were scanned: scaffold id and where the
    /// robot stood (map frame).
    pub fn scanned_viewpoints(&self) -> &[(u32, Point2<f64>)] {
        &self.scanned_at
    }

    /// Every viewpoint of the latest tour plan, scanned or not.
    pub fn planned_viewpoints(&self) -> &[Viewpoint] {
        &self.planned
    }

    /// The operator's goal, while one is held.
    pub fn goal(&self) -> Option<(Point2<f64>, f64)> {
        self.goal
    }

    /// The path being walked (map frame), if any.
    pub fn path_in_map(&self) -> Option<&[Point2<f64>]> {
        self.route.as_ref().map(|r| r.path_in_map.as_slice())
    }

    /// Takes one sensor message: clouds go into the map and the BEV and, at the configured
    /// cadence, to the detector and the registry; poses update the robot's pose.
    pub fn ingest(&mut self, msg: SensorMessage) -> Vec<Event> {
        let mut events = Vec::new();
        self.now = self.now.max(msg.stamp());
        match msg {
            SensorMessage::Odometry(o) => self.pose = Some(pose2_from_pose3(&o.frame_from_child)),
            SensorMessage::Pose { map_from_robot, .. } => self.pose = Some(map_from_robot),
            SensorMessage::Other { .. } => {}
            SensorMessage::Cloud(cloud) => self.ingest_cloud(&cloud, &mut events),
        }
        events
    }

    fn ingest_cloud(&mut self, cloud: &crate::types::PointCloud, events: &mut Vec<Event>) {
        let stats = match self.map.insert(cloud) {
            Ok(s) => s,
            Err(e) => {
                events.push(Event::CloudRejected {
                    stamp: cloud.stamp,
                    reason: e.to_string(),
                });
                return;
            }
        };
        if stats.new_voxels == 0 {
            return;
        }
        let voxel_m = self.map.config().voxel_size_m;
        self.new_area_m2 += stats.new_voxels as f64 * voxel_m * voxel_m;
        events.push(Event::MapUpdated {
            version: self.map.version(),
            points: self.map.len(),
        });
        match self.bev.update(&self.map) {
            Ok(update) => {
                if let Some(dirty) = update.dirty {
                    events.push(Event::BevUpdated { dirty });
                }
            }
            Err(_) => self.bev = Bev::project(*self.bev.grid(), &self.map),
        }
        let period_ns = (self.config.detect_period_s * 1e9) as i64;
        let due = match self.last_detect_at {
            None => true,
            Some(t) => {
                self.new_area_m2 >= self.config.detect_new_area_m2 || cloud.stamp - t >= period_ns
            }
        };
        if due && self.map.version() != self.map_version_detected {
            self.detect(cloud.stamp, events);
        }
    }

    /// Runs the detector on the BEV and folds its detections into the registry.
    fn detect(&mut self, stamp: Time, events: &mut Vec<Event>) {
        self.last_detect_at = Some(stamp);
        self.new_area_m2 = 0.0;
        self.map_version_detected = self.map.version();
        let g = *self.bev.grid();
        let height = self.bev.height_plane(self.map.ground());
        let density = self.bev.density_plane();
        let intensity = self.bev.intensity_plane();
        let input = DetectInput {
            stamp,
            width: g.width_px as usize,
            height: g.height_px as usize,
            resolution_m: g.resolution_m,
            left_x_m: g.min_x_m,
            top_y_m: g.max_y_m(),
            height_above_ground_m: &height,
            density: &density,
            intensity: &intensity,
        };
        let detections = match self.detector.detect(&input) {
            Ok(d) => d,
            Err(e) => {
                events.push(Event::DetectorFailed {
                    stamp,
                    reason: e.to_string(),
                });
                return;
            }
        };
        let (bev, ground) = (&self.bev, self.map.ground());
        let heights = |f: &Footprint| bev.max_height_in(f, ground).map(f64::from);
        let changes = self.registry.ingest(&detections, &heights, stamp);
        events.push(Event::Detections { stamp, detections });
        if changes.is_empty() {
            return;
        }
        events.push(Event::Registry {
            changes: changes.clone(),
        });
        for c in &changes {
            match *c {
                RegistryChange::Created { id } => {
                    self.replan = Some(format!("scaffold {id} found"));
                    self.decide(
                        events,
                        Decision::ScaffoldStatus {
                            scaffold: id,
                            from: None,
                            to: Status::Detected,
                        },
                    );
                }
                RegistryChange::Merged { kept, absorbed } => {
                    self.replan = Some(format!("scaffold {absorbed} merged into {kept}"));
                }
                RegistryChange::Refined { .. } | RegistryChange::Suppressed { .. } => {}
            }
        }
    }

    /// Records a decision at the mission's time.
    fn decide(&self, events: &mut Vec<Event>, decision: Decision) {
        events.push(Event::Decision(JournalEntry {
            time: self.now,
            decision,
        }));
    }

    /// Moves to `to` (no-op when already there), with its event and journal record.
    fn set_state(&mut self, to: MissionState, reason: impl Into<String>, events: &mut Vec<Event>) {
        if self.state == to {
            return;
        }
        let (from, reason) = (self.state, reason.into());
        self.state = to;
        events.push(Event::StateChanged {
            from,
            to,
            reason: reason.clone(),
        });
        self.decide(events, Decision::StateChanged { from, to, reason });
    }

    fn issue(&self, command: RobotCommand, out: &mut Tick) {
        out.events.push(Event::RobotCommandIssued(command.clone()));
        out.commands.push(command);
    }

    /// Whether a scaffold is one to visit: in the ROI, not rejected or scanned, and approved
    /// (or, with `visit_unapproved`, detected).
    fn to_visit(&self, s: &crate::scaffold::Scaffold) -> bool {
        let in_roi = self
            .config
            .roi
            .contains(s.footprint.center_x_m, s.footprint.center_y_m);
        in_roi
            && match s.status {
                Status::Approved => true,
                Status::Detected => self.config.visit_unapproved,
                Status::Rejected | Status::Scanned => false,
            }
    }

    /// Whether the robot scanned this viewpoint's part of the face already, from here or from
    /// anywhere that sees the part as well ([`Viewpoint::seen_from`]), for this scaffold or
    /// another: the OS1 sees all round and the scanning motion only rolls and pitches, so a
    /// scan covers every face in view. A footprint that grew gets viewpoints a little off the
    /// ones scanned; a fragment's lie on its run's face; neither sends the robot back.
    fn viewpoint_done(&self, v: &Viewpoint) -> bool {
        let incidence = self.config.scan_points.max_incidence_rad;
        self.scanned_at.iter().any(|(_, p)| {
            (p - v.position_in_map).norm() <= planning::SAME_VIEWPOINT_M
                || v.seen_from(*p, incidence)
        })
    }

    /// Whether a viewpoint was given up after the robot stalled on it.
    fn viewpoint_skipped(&self, v: &Viewpoint) -> bool {
        self.skipped.iter().any(|(id, p)| {
            *id == v.scaffold_id && (p - v.position_in_map).norm() <= planning::SAME_VIEWPOINT_M
        })
    }

    /// The viewpoints given up after stalls: scaffold id and position (map frame).
    pub fn skipped_viewpoints(&self) -> &[(u32, Point2<f64>)] {
        &self.skipped
    }
}
