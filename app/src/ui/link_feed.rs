//! The live source of a robot over the link (`sitescan ws://HOST:PORT`, File > Connect to
//! robot): what the link client receives, folded into the panels' [`Update`]s on a worker thread.
//!
//! Owns [`LinkFeed`]: the robot's latest state as the panels show it (pose, planned path, plan,
//! scaffolds, mission state, acknowledgements, robot commands) and the map and BEV that the
//! workstation builds itself from the registered clouds (a robot streams clouds, not its map),
//! and the floor plan of a robot that publishes a 2D map (`/map`, e.g. hector_mapping) with the
//! trail of its poses.
//! The robot's mission is the authority: scaffolds, plan and state are what it published, and a
//! command from the panels shows as pending until the robot acknowledges it. What the link
//! does (sockets, retries, reconnection, recording) is `crate::link::client`.

use std::path::PathBuf;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use nalgebra::Point2;
use serde_json::Value;
use sitescan_core::bev::{Bev, BevScale};
use sitescan_core::io::{Message, Role};
use sitescan_core::link::operator::OPERATOR_ACK_TOPIC;
use sitescan_core::link::topics::{PLAN_TOPIC, ROBOT_COMMAND_TOPIC, SCAFFOLDS_TOPIC, STATE_TOPIC};
use sitescan_core::map::VoxelMap;
use sitescan_core::mission::{Action, MissionConfig, MissionRoi, MissionState, OperatorCommand};
use sitescan_core::plan::Viewpoint;
use sitescan_core::scaffold::Scaffold;
use sitescan_core::types::{
    OccupancyGrid, PointCloud, Pose2, RobotCommand, Time, pose2_from_pose3,
};

use super::live::{BevFrame, Control, ScaffoldRow, Update, map_points_since, state_name};
use super::panels::floor_plan::{LIVE, grid_frontiers, map_view};
use crate::explore::ExploreView;
use crate::link::{ClientOptions, LinkClient, LinkEvent, LinkMessage, LinkStats, Payload};

/// Updates go to the UI this often (the panels redraw at most this fast from a link).
const UPDATE_PERIOD: Duration = Duration::from_millis(100);
/// The BEV is made again at most this often (as in the simulated source).
const BEV_PERIOD: Duration = Duration::from_secs(1);
/// Registered clouds wait this long for the robot's region of interest (in its state message)
/// before the map is made with the default region around the map origin.
const ROI_WAIT: Duration = Duration::from_secs(3);
/// Clouds held while waiting for the region, at most (the oldest go first).
const MAX_HELD_CLOUDS: usize = 50;
/// The floor plan gets the robot's 2D map and trail at most this often.
const FLOOR_PLAN_PERIOD: Duration = Duration::from_millis(500);
/// The trail keeps a pose once the robot is this far from the last one kept (metres).
const TRAIL_STEP_M: f64 = 0.05;

/// A 2D map the robot publishes, and the trail of its poses.
#[derive(Default)]
struct FloorPlanFeed {
    /// The newest grid, its topic, and its frontiers (made once per grid).
    map: Option<(String, OccupancyGrid, Vec<Point2<f64>>)>,
    trail_in_map: Vec<Point2<f64>>,
    /// The stamps of the first and the latest pose (the robot's own clock), seconds.
    pose_stamps_s: Option<(f64, f64)>,
    /// Whether a grid or a pose came since the last view, and when that was sent.
    changed: bool,
    sent_at: Option<Instant>,
}

impl FloorPlanFeed {
    fn on_pose(&mut self, pose: &Pose2, stamp: Time) {
        let t = stamp.as_secs_f64();
        let first = self.pose_stamps_s.map_or(t, |(first, _)| first);
        self.pose_stamps_s = Some((first, t));
        let p = Point2::from(pose.translation.vector);
        if self
            .trail_in_map
            .last()
            .is_none_or(|q| (p - q).norm() >= TRAIL_STEP_M)
        {
            self.trail_in_map.push(p);
            self.changed |= self.map.is_some();
        }
    }

    fn on_map(&mut self, topic: &str, grid: OccupancyGrid) {
        let frontiers = grid_frontiers(&grid);
        self.map = Some((topic.to_string(), grid, frontiers));
        self.changed = true;
    }

    /// The floor plan's view, when something changed and it is due.
    fn view(&mut self, url: &str, pose: Option<Pose2>) -> Option<ExploreView> {
        let due = self
            .sent_at
            .is_none_or(|at| at.elapsed() >= FLOOR_PLAN_PERIOD);
        if !self.changed || !due {
            return None;
        }
        let (topic, grid, frontiers) = self.map.as_ref()?;
        let view = map_view(
            format!(
                "robot at {url}: {topic}, {} trail points",
                self.trail_in_map.len()
            ),
            grid.clone(),
            frontiers.clone(),
            &self.trail_in_map,
            pose,
            self.pose_stamps_s
                .map_or(0.0, |(first, last)| (last - first).max(0.0)),
            LIVE,
        );
        self.changed = false;
        self.sent_at = Some(Instant::now());
        Some(view)
    }
}

/// The link's view for the status bar and the panels.
#[derive(Debug, Clone)]
pub struct LinkStatus {
    pub url: String,
    pub stats: LinkStats,
}

/// The robot as the link shows it, and the map built from its clouds.
pub struct LinkFeed {
    client: LinkClient,
    url: String,
    mission: MissionConfig,
    map: Option<(VoxelMap, Bev)>,
    held: Vec<PointCloud>,
    started: Instant,
    roi_known: bool,
    sent_points: usize,
    bev_sent: Option<(u64, Instant)>,
    time_s: f64,
    /// The robot's first clock reading (`time_s`), for robots that send no `elapsed_s`.
    clock_origin_s: Option<f64>,
    state: MissionState,
    pose: Option<Pose2>,
    speed_mps: f64,
    path_in_map: Vec<Point2<f64>>,
    tour: Option<Vec<Viewpoint>>,
    scaffolds: Vec<ScaffoldRow>,
    log: Vec<String>,
    acks: Vec<(String, bool, String)>,
    robot_commands: Vec<RobotCommand>,
    /// Operator commands sent, by id: what the log says when the robot answers.
    sent: Vec<(String, String)>,
    floor_plan: FloorPlanFeed,
}

impl LinkFeed {
    /// Starts connecting (in the background; a refused connection shows as down, retried).
    pub fn connect(url: &str, token: Option<String>) -> LinkFeed {
        let options = ClientOptions {
            token,
            ..ClientOptions::default()
        };
        LinkFeed {
            client: LinkClient::connect(url, options),
            url: url.to_string(),
            mission: MissionConfig::default(),
            map: None,
            held: Vec::new(),
            started: Instant::now(),
            roi_known: false,
            sent_points: 0,
            bev_sent: None,
            time_s: 0.0,
            clock_origin_s: None,
            state: MissionState::Idle,
            pose: None,
            speed_mps: 0.0,
            path_in_map: Vec::new(),
            tour: None,
            scaffolds: Vec::new(),
            log: vec![format!("connecting to {url}")],
            acks: Vec::new(),
            robot_commands: Vec::new(),
            sent: Vec::new(),
            floor_plan: FloorPlanFeed::default(),
        }
    }

    /// A command of the panels: teleop goes on `/cmd_vel` (superseded by the next twist, never
    /// retried), everything else on `/sitescan/operator` (retried until acknowledged).
    pub fn command(&mut self, command: OperatorCommand) {
        if let Action::Teleop { twist } = command.action {
            self.client.send_twist(twist);
            return;
        }
        self.log.push(format!(
            "{:7.1} s  sent {} ({:?}), waiting for the robot",
            self.time_s, command.id, command.action
        ));
        self.sent
            .push((command.id.clone(), format!("{:?}", command.action)));
        self.client.send_operator(command);
    }

    /// Starts (Some) or finishes (None) recording the session to MCAP.
    pub fn record(&mut self, path: Option<PathBuf>) {
        match &path {
            Some(p) => self.log.push(format!("recording to {}", p.display())),
            None => self.log.push("recording finished".into()),
        }
        self.client.record(path);
    }

    /// Takes what arrived within `wait`, then the update of everything since the last one.
    pub fn poll(&mut self, wait: Duration) -> Update {
        let until = Instant::now() + wait;
        loop {
            let left = until.saturating_duration_since(Instant::now());
            match self.client.events().recv_timeout(left) {
                Ok(event) => self.on_event(event),
                Err(_) => break,
            }
        }
        if !self.roi_known && self.map.is_none() && self.started.elapsed() >= ROI_WAIT {
            self.make_map();
        }
        self.update()
    }

    fn on_event(&mut self, event: LinkEvent) {
        match event {
            LinkEvent::Connected { server, .. } => {
                self.log.push(format!("connected to {}", server.name));
            }
            LinkEvent::Disconnected { reason } => {
                self.log.push(format!(
                    "link down: {reason}; reconnecting, keeping what arrived"
                ));
            }
            LinkEvent::Channels { subscribed, .. } => {
                self.log
                    .push(format!("subscribed to {} topics", subscribed.len()));
            }
            LinkEvent::Status { level, message } => {
                self.log.push(format!("robot status ({level}): {message}"));
            }
            LinkEvent::Ack { ack, round_trip } => {
                let what = self
                    .sent
                    .iter()
                    .find(|(id, _)| *id == ack.id)
                    .map_or(String::new(), |(_, a)| format!(" ({a})"));
                self.log.push(format!(
                    "{:7.1} s  command {}{what}: {} by the robot {} after {:.0} ms",
                    self.time_s,
                    ack.id,
                    if ack.accepted { "accepted" } else { "refused" },
                    ack.reason,
                    round_trip.as_secs_f64() * 1e3
                ));
                self.acks.push((ack.id, ack.accepted, ack.reason));
            }
            LinkEvent::Message(m) => self.on_message(m),
        }
    }

    fn on_message(&mut self, m: LinkMessage) {
        match (m.payload, m.role) {
            (Payload::Ros(Message::PointCloud(cloud)), Some(Role::RegisteredScan)) => {
                self.add_cloud(cloud);
            }
            (Payload::Ros(Message::Odometry(odom)), _) => {
                let pose = pose2_from_pose3(&odom.frame_from_child);
                self.floor_plan.on_pose(&pose, odom.stamp);
                self.pose = Some(pose);
                self.speed_mps = odom.twist.linear_mps.xy().norm();
            }
            (Payload::Ros(Message::Pose(p)), Some(Role::Odometry)) => {
                let pose = pose2_from_pose3(&p.pose);
                self.floor_plan.on_pose(&pose, p.stamp);
                self.pose = Some(pose);
            }
            (Payload::Ros(Message::OccupancyGrid(grid)), _) => {
                self.floor_plan.on_map(&m.topic, grid);
            }
            (Payload::Json(v), _) => self.on_json(&m.topic, &v),
            _ => {}
        }
    }

    fn on_json(&mut self, topic: &str, v: &Value) {
        // A field that does not parse is left as it was: the next message may carry it.
        match topic {
            STATE_TOPIC => {
                // The mission's own time; from a robot that sends only its clock, the time
                // since its first state message.
                if let Some(t) = v.get("elapsed_s").and_then(Value::as_f64) {
                    self.time_s = t;
                } else if let Some(t) = v.get("time_s").and_then(Value::as_f64) {
                    self.time_s = t - *self.clock_origin_s.get_or_insert(t);
                }
                if let Some(state) = parse::<MissionState>(v.get("state")) {
                    if let (Some(from), Some(reason)) = (
                        parse::<MissionState>(v.get("from")),
                        v.get("reason").and_then(Value::as_str),
                    ) {
                        self.log.push(format!(
                            "{:7.1} s  {} -> {}: {reason}",
                            self.time_s,
                            state_name(&from),
                            state_name(&state)
                        ));
                    }
                    self.state = state;
                }
                if let Some(roi) = parse::<MissionRoi>(v.get("roi"))
                    && !self.roi_known
                {
                    self.roi_known = true;
                    if self.map.is_none() {
                        self.mission.roi = roi;
                        self.make_map();
                    }
                }
            }
            PLAN_TOPIC => {
                if let Some(tour) = parse::<Vec<Viewpoint>>(v.get("tour")) {
                    self.tour = Some(tour);
                }
                if let Some(path) = parse::<Vec<[f64; 2]>>(v.get("path_in_map")) {
                    self.path_in_map = path.iter().map(|p| Point2::new(p[0], p[1])).collect();
                }
            }
            SCAFFOLDS_TOPIC => {
                if let Some(scaffolds) = parse::<Vec<Scaffold>>(v.get("scaffolds")) {
                    self.scaffolds =
                        ScaffoldRow::rows(scaffolds, &self.mission.scan_points.distance);
                }
            }
            ROBOT_COMMAND_TOPIC => {
                if let Some(c) = parse::<RobotCommand>(v.get("command")) {
                    self.robot_commands.push(c);
                }
            }
            OPERATOR_ACK_TOPIC => {} // the client reports acknowledgements as events
            _ => {}
        }
    }

    fn add_cloud(&mut self, cloud: PointCloud) {
        let Some((map, bev)) = self.map.as_mut() else {
            if self.held.len() == MAX_HELD_CLOUDS {
                self.held.remove(0);
            }
            self.held.push(cloud);
            return;
        };
        match map.insert(&cloud) {
            Ok(stats) if stats.new_voxels > 0 => {
                if bev.update(map).is_err() {
                    *bev = Bev::project(*bev.grid(), map);
                }
            }
            Ok(_) => {}
            Err(e) => self.log.push(format!("cloud skipped: {e}")),
        }
    }

    /// The map and BEV of the mission's region (the robot's, or the default one), then the
    /// clouds held until now.
    fn make_map(&mut self) {
        let made = VoxelMap::new(self.mission.map_config())
            .map_err(|e| e.to_string())
            .and_then(|map| {
                let grid = self
                    .mission
                    .bev_config()
                    .grid()
                    .map_err(|e| e.to_string())?;
                Ok((map, Bev::new(grid)))
            });
        match made {
            Ok(m) => {
                self.map = Some(m);
                for cloud in std::mem::take(&mut self.held) {
                    self.add_cloud(cloud);
                }
            }
            Err(e) => {
                self.log.push(format!(
                    "cannot make a map of the robot's region {:?}: {e}",
                    self.mission.roi
                ));
                // Fall back to the default region once.
                if self.mission.roi != MissionRoi::default() {
                    self.mission.roi = MissionRoi::default();
                    self.make_map();
                }
            }
        }
    }

    fn update(&mut self) -> Update {
        let mut new_points = Vec::new();
        let (mut map_points, mut map_version, mut bev_frame) = (0, 0, None);
        if let Some((map, bev)) = &self.map {
            new_points = map_points_since(map, self.sent_points);
            self.sent_points = map.len();
            map_points = map.len();
            map_version = map.version();
            let due = match self.bev_sent {
                None => true,
                Some((version, at)) => version != map_version && at.elapsed() >= BEV_PERIOD,
            };
            if due && !map.is_empty() {
                self.bev_sent = Some((map_version, Instant::now()));
                bev_frame = Some(BevFrame {
                    grid: *bev.grid(),
                    image: bev.to_rgb8(map.ground(), &BevScale::default()),
                    map_version,
                });
            }
        }
        let goal = match self.state {
            MissionState::GoingToGoal { x_m, y_m } => Some(Point2::new(x_m, y_m)),
            _ => None,
        };
        Update {
            time_s: self.time_s,
            state: self.state,
            pose: self.pose,
            path_in_map: self.path_in_map.clone(),
            tour: self.tour.take(),
            scaffolds: self.scaffolds.clone(),
            detections: None,
            new_points,
            map_points,
            map_version,
            bev: bev_frame,
            log: std::mem::take(&mut self.log),
            acks: std::mem::take(&mut self.acks),
            robot_commands: std::mem::take(&mut self.robot_commands),
            goal,
            speed_mps: self.speed_mps,
            step_ms: 0.0,
            done: self.state == MissionState::Done,
            link: Some(LinkStatus {
                url: self.url.clone(),
                stats: self.client.stats(),
            }),
            replay: None,
            floor_plan: self.floor_plan.view(&self.url, self.pose),
        }
    }
}

/// A field of a robot's JSON message as `T`; None when it is missing or does not parse (a
/// later message may carry it).
pub fn parse<T: serde::de::DeserializeOwned>(v: Option<&Value>) -> Option<T> {
    v.and_then(|v| serde_json::from_value(v.clone()).ok())
}

/// The feed's thread: polls the link, hands an update to the UI every [`UPDATE_PERIOD`], and
/// carries out the UI's controls. Ends when the UI drops its side.
pub fn worker(
    mut feed: LinkFeed,
    control: &mpsc::Receiver<Control>,
    updates: &mpsc::Sender<Update>,
    wake: &dyn Fn(),
) {
    loop {
        loop {
            match control.try_recv() {
                Ok(Control::Command(c)) => feed.command(c),
                Ok(Control::Record(path)) => feed.record(path),
                // The robot runs at its own pace.
                Ok(Control::Speed(_) | Control::Seek(_)) => {}
                Err(mpsc::TryRecvError::Empty) => break,
                Err(mpsc::TryRecvError::Disconnected) => return,
            }
        }
        let update = feed.poll(UPDATE_PERIOD);
        if updates.send(update).is_err() {
            return;
        }
        wake();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sitescan_core::types::Pose3;

    fn pose_at(x: f64) -> Pose2 {
        Pose2::new(nalgebra::Vector2::new(x, 0.0), 0.0)
    }

    #[test]
    fn the_floor_plan_gets_a_view_once_a_map_came_with_a_thinned_trail_and_the_robots_clock() {
        let mut feed = FloorPlanFeed::default();
        for (k, x) in [0.0, 0.01, 0.02, 0.06, 0.2].into_iter().enumerate() {
            feed.on_pose(&pose_at(x), Time::from_secs_f64(100.0 + k as f64));
        }
        assert!(
            feed.view("ws://robot", Some(pose_at(0.2))).is_none(),
            "no map yet"
        );
        let mut grid = OccupancyGrid::unknown("map", 0.05, 40, 40, Pose3::identity());
        grid.data[0] = OccupancyGrid::FREE;
        feed.on_map("/map", grid.clone());
        let view = feed
            .view("ws://robot", Some(pose_at(0.2)))
            .expect("a map came");
        assert_eq!(view.grid, grid);
        assert_eq!(view.stop_reason, Some(LIVE));
        // Poses closer than TRAIL_STEP_M to the last one kept are left out.
        let xs: Vec<f64> = view.walked_in_map.iter().map(|p| p.x).collect();
        assert_eq!(xs, vec![0.0, 0.06, 0.2]);
        assert_eq!(view.start_in_map, Point2::origin());
        assert!((view.t_s - 4.0).abs() < 1e-9, "{}", view.t_s);
        assert!(view.source.contains("ws://robot") && view.source.contains("/map"));
        // Nothing new, or too soon after the last view: no view.
        assert!(feed.view("ws://robot", None).is_none());
        feed.on_pose(&pose_at(1.0), Time::from_secs_f64(105.0));
        assert!(feed.view("ws://robot", None).is_none(), "not due yet");
        feed.sent_at = Instant::now().checked_sub(FLOOR_PLAN_PERIOD);
        assert_eq!(
            feed.view("ws://robot", None).map(|v| v.walked_in_map.len()),
            Some(4)
        );
    }
}
