//! `sitescan robot`: the simulated robot and the mission core behind the live link, the way a
//! real robot wires its drivers, its autonomy and foxglove_bridge.
//!
//! Owns the edge: the site from a seed, the closed loop (`sitescan_core::closed_loop`: simulator
//! and mission) run at real-time pace, the topics it serves (ROS 2 CDR with `ros2msg` schemas,
//! and sitescan's mission topics as JSON: `docs/operator-protocol.md`), and what a client's
//! message does: a twist on `/cmd_vel` becomes a teleop command, a JSON command on
//! `/sitescan/operator` an operator command whose acknowledgement goes out on
//! `/sitescan/operator_ack`. Client messages are taken before each simulation step and while
//! waiting for the next one (teleop never waits behind telemetry); the mission stops the robot
//! 0.5 s after the last twist (its dead-man).

use std::collections::{BTreeSet, HashSet};
use std::net::SocketAddr;
use std::sync::mpsc::RecvTimeoutError;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::Context;
use rayon::prelude::*;
use serde_json::json;
use sitescan_core::closed_loop::{ClosedLoop, ClosedLoopConfig, LoopStep};
use sitescan_core::detect::geometric::{GeometricDetector, GeometricParams};
use sitescan_core::io::{Message, MessageKind, encode};
use sitescan_core::link::operator::{
    OPERATOR_ACK_JSON_SCHEMA, OPERATOR_ACK_SCHEMA_NAME, OPERATOR_ACK_TOPIC, OPERATOR_TOPIC,
    parse_command,
};
use sitescan_core::link::ros::{
    CMD_VEL_TOPIC, STRING_SCHEMA_NAME, decode_string_cdr, decode_twist, json_channel, ros2_channel,
};
use sitescan_core::link::topics::{
    PLAN_TOPIC, ROBOT_COMMAND_TOPIC, SCAFFOLDS_TOPIC, SCAN_POINTS_TOPIC, STATE_TOPIC,
};
use sitescan_core::link::{OperatorAck, ServerChannel};
use sitescan_core::mission::{Action, Event, OperatorCommand};
use sitescan_core::sim::lidar::ColumnBlock;
use sitescan_core::sim::{ColumnRunner, SimEvent};
use sitescan_core::types::{Path as RosPath, PoseStamped, TransformStamped};

use crate::link::{LinkServer, ServerConfig, ServerEvent};
use crate::sim_cmd;
use crate::sim_topics::{raw_cloud, static_transforms};

/// Column blocks of a sweep on the rayon pool.
struct Parallel;

impl ColumnRunner for Parallel {
    fn run(&self, n: usize, block: &(dyn Fn(usize) -> ColumnBlock + Sync)) -> Vec<ColumnBlock> {
        (0..n).into_par_iter().map(block).collect()
    }
}

pub struct RobotArgs {
    pub seed: Option<u64>,
    pub listen: SocketAddr,
    pub token: Option<String>,
    /// Stop after this many simulated seconds (default: when the mission is done).
    pub duration_s: Option<f64>,
}

/// The robot's channels: id, topic, and whether a slow client gets only the newest frames.
mod ch {
    pub const RAW_CLOUD: u64 = 1;
    pub const REGISTERED_CLOUD: u64 = 2;
    pub const ODOMETRY: u64 = 3;
    pub const PATH: u64 = 4;
    pub const IMU: u64 = 5;
    pub const SCAN: u64 = 6;
    pub const TF: u64 = 7;
    pub const TF_STATIC: u64 = 8;
    pub const STATE: u64 = 9;
    pub const PLAN: u64 = 10;
    pub const SCAFFOLDS: u64 = 11;
    pub const SCAN_POINTS: u64 = 12;
    pub const ROBOT_COMMAND: u64 = 13;
    pub const ACK: u64 = 14;
}

fn channels() -> Vec<ServerChannel> {
    let object = r#"{"type":"object"}"#;
    vec![
        ros2_channel(
            ch::RAW_CLOUD,
            "/os_cloud_node/points",
            MessageKind::PointCloud2,
        ),
        ros2_channel(
            ch::REGISTERED_CLOUD,
            "/lio_sam/mapping/cloud_registered_raw",
            MessageKind::PointCloud2,
        ),
        ros2_channel(
            ch::ODOMETRY,
            "/lio_sam/mapping/odometry",
            MessageKind::Odometry,
        ),
        ros2_channel(ch::PATH, "/lio_sam/mapping/path", MessageKind::Path),
        ros2_channel(ch::IMU, "/imu/data", MessageKind::Imu),
        ros2_channel(ch::SCAN, "/scan", MessageKind::LaserScan),
        ros2_channel(ch::TF, "/tf", MessageKind::TfMessage),
        ros2_channel(ch::TF_STATIC, "/tf_static", MessageKind::TfMessage),
        json_channel(ch::STATE, STATE_TOPIC, "sitescan/MissionState", object),
        json_channel(ch::PLAN, PLAN_TOPIC, "sitescan/MissionPlan", object),
        json_channel(ch::SCAFFOLDS, SCAFFOLDS_TOPIC, "sitescan/Scaffolds", object),
        json_channel(
            ch::SCAN_POINTS,
            SCAN_POINTS_TOPIC,
            "sitescan/ScanPoints",
            object,
        ),
        json_channel(
            ch::ROBOT_COMMAND,
            ROBOT_COMMAND_TOPIC,
            "sitescan/RobotCommand",
            object,
        ),
        json_channel(
            ch::ACK,
            OPERATOR_ACK_TOPIC,
            OPERATOR_ACK_SCHEMA_NAME,
            OPERATOR_ACK_JSON_SCHEMA,
        ),
    ]
}

/// Wall-clock ns now: the log time of everything served, so a client can tell its latency.
fn wall_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

struct Robot<'a> {
    server: LinkServer,
    closed_loop: ClosedLoop<'a>,
    path: RosPath,
    next_path_s: f64,
    next_tf_s: f64,
    next_slow_s: f64,
    teleop_count: u64,
    /// Twists not applied because a newer one was already waiting.
    superseded_twists: u64,
    unused_topics: BTreeSet<String>,
    malformed: u64,
    statics: Vec<TransformStamped>,
    tour: serde_json::Value,
}

impl Robot<'_> {
    fn publish(&self, channel: u64, message: &Message) {
        if self.server.has_subscribers(channel) {
            self.server
                .publish(channel, wall_ns(), &encode(message, false));
        }
    }

    fn publish_json(&self, channel: u64, value: &serde_json::Value) {
        if self.server.has_subscribers(channel) {
            self.server
                .publish(channel, wall_ns(), value.to_string().as_bytes());
        }
    }

    fn publish_ack(&self, ack: &OperatorAck) {
        self.server
            .publish(ch::ACK, wall_ns(), ack.to_json().as_bytes());
    }

    /// A client's message: teleop, an operator command, or something we log once and ignore.
    fn on_published(
        &mut self,
        client: u64,
        topic: &str,
        encoding: &str,
        schema: &str,
        payload: &[u8],
    ) {
        match topic {
            CMD_VEL_TOPIC => match decode_twist(encoding, payload) {
                Ok(twist) => {
                    self.teleop_count += 1;
                    let id = format!("cmd_vel-{}", self.teleop_count);
                    let events = self
                        .closed_loop
                        .command(OperatorCommand::new(id, Action::Teleop { twist }));
                    self.publish_events(&events, false);
                }
                Err(e) => self.malformed(client, &format!("{CMD_VEL_TOPIC}: {e}")),
            },
            OPERATOR_TOPIC => {
                let json = if encoding == "cdr" && schema == STRING_SCHEMA_NAME {
                    match decode_string_cdr(payload) {
                        Ok(s) => s.into_bytes(),
                        Err(e) => return self.malformed(client, &format!("{OPERATOR_TOPIC}: {e}")),
                    }
                } else {
                    payload.to_vec()
                };
                match parse_command(&json) {
                    Ok(command) => {
                        let events = self.closed_loop.command(command);
                        self.publish_events(&events, true);
                    }
                    Err(e) => match e.id {
                        Some(id) => self.publish_ack(&OperatorAck {
                            id,
                            accepted: false,
                            reason: e.reason,
                        }),
                        None => self.malformed(client, &e.to_string()),
                    },
                }
            }
            other => {
                if self.unused_topics.insert(other.to_string()) {
                    eprintln!(
                        "sitescan robot: client {client} publishes on {other} ({schema}, {encoding}): not a topic the robot reads; ignored"
                    );
                }
            }
        }
    }

    fn malformed(&mut self, client: u64, detail: &str) {
        self.malformed += 1;
        if self.malformed <= 20 {
            eprintln!("sitescan robot: skipped from client {client}: {detail}");
        }
        self.server.send_status(client, 1, detail);
    }

    /// Mission events: acknowledgements (when they answer an operator command), state, plan,
    /// scaffolds, robot commands.
    fn publish_events(&mut self, events: &[Event], acks: bool) {
        let mut scaffolds_changed = false;
        for e in events {
            match e {
                Event::Ack {
                    id,
                    accepted,
                    reason,
                } if acks => self.publish_ack(&OperatorAck {
                    id: id.clone(),
                    accepted: *accepted,
                    reason: if *accepted { String::new() } else { reason.clone() },
                }),
                Event::StateChanged { from, to, reason } => self.publish_json(
                    ch::STATE,
                    &json!({"state": to, "from": from, "reason": reason, "time_s": self.closed_loop.time().as_secs_f64(), "elapsed_s": self.closed_loop.simulation().elapsed_s()}),
                ),
                Event::PlanUpdated {
                    tour,
                    uncovered,
                    path_in_map,
                } => {
                    let path: Vec<[f64; 2]> = path_in_map.iter().map(|p| [p.x, p.y]).collect();
                    self.tour = json!(tour);
                    self.publish_json(
                        ch::PLAN,
                        &json!({"tour": tour, "uncovered": uncovered, "path_in_map": path}),
                    );
                    self.publish_json(ch::SCAN_POINTS, &json!({"scan_points": tour}));
                }
                Event::Registry { .. } | Event::ScaffoldStatus(_) => scaffolds_changed = true,
                Event::RobotCommandIssued(c) => self.publish_json(
                    ch::ROBOT_COMMAND,
                    &json!({"command": c, "time_s": self.closed_loop.time().as_secs_f64()}),
                ),
                _ => {}
            }
        }
        if scaffolds_changed {
            self.publish_scaffolds();
        }
    }

    fn publish_scaffolds(&self) {
        let scaffolds = self.closed_loop.mission().registry().scaffolds();
        self.publish_json(ch::SCAFFOLDS, &json!({"scaffolds": scaffolds}));
    }

    fn publish_step(&mut self, step: &LoopStep) {
        let sim = self.closed_loop.simulation();
        for event in &step.sim_events {
            match event {
                SimEvent::Imu(m) => self.publish(ch::IMU, &Message::Imu(m.clone())),
                SimEvent::Scan { scan, .. } => {
                    self.publish(ch::SCAN, &Message::LaserScan(scan.clone()))
                }
                SimEvent::Sweep { sweep, .. } => {
                    if self.server.has_subscribers(ch::RAW_CLOUD) {
                        let raw = raw_cloud(sweep);
                        self.server
                            .publish(ch::RAW_CLOUD, wall_ns(), &raw.encode_cdr());
                    }
                }
                SimEvent::Pose {
                    stamp,
                    odom_from_body,
                    ..
                } => {
                    // Odometry and /tf at 10 Hz, as LIO-SAM and `sitescan sim` give them.
                    let t = sim.elapsed_s();
                    if t + 1e-9 < self.next_tf_s {
                        continue;
                    }
                    self.next_tf_s = t + 0.1;
                    let tf = TransformStamped {
                        stamp: *stamp,
                        parent_frame: "odom".into(),
                        child_frame: "base_link".into(),
                        parent_from_child: *odom_from_body,
                    };
                    self.publish(ch::TF, &Message::Tf(vec![tf]));
                    if t >= self.next_path_s {
                        self.next_path_s = t + 1.0;
                        self.path.stamp = *stamp;
                        self.path.poses.push(PoseStamped {
                            stamp: *stamp,
                            frame_id: "odom".into(),
                            pose: *odom_from_body,
                        });
                        self.publish(ch::PATH, &Message::Path(self.path.clone()));
                    }
                    let odom = sitescan_core::types::Odometry {
                        stamp: *stamp,
                        frame_id: "odom".into(),
                        child_frame_id: "base_link".into(),
                        frame_from_child: *odom_from_body,
                        twist: sim.robot().body_twist(),
                    };
                    self.publish(ch::ODOMETRY, &Message::Odometry(odom));
                }
                SimEvent::Collision { .. } | SimEvent::CommandDone { .. } => {}
            }
        }
        for cloud in &step.clouds_in_map {
            self.publish(ch::REGISTERED_CLOUD, &Message::PointCloud(cloud.clone()));
        }
        self.publish_events(&step.events, false);
        // Slow topics again every second, for clients that joined late.
        let t = self.closed_loop.simulation().elapsed_s();
        if t >= self.next_slow_s {
            self.next_slow_s = t + 1.0;
            self.publish(ch::TF_STATIC, &Message::Tf(self.statics.clone()));
            self.publish_json(
                ch::STATE,
                &json!({"state": self.closed_loop.mission().state(), "time_s": self.closed_loop.time().as_secs_f64(), "elapsed_s": t, "roi": self.closed_loop.mission().config().roi}),
            );
            self.publish_scaffolds();
            self.publish_json(ch::SCAN_POINTS, &json!({"scan_points": self.tour}));
        }
    }

    fn on_event(&mut self, event: ServerEvent) {
        match event {
            ServerEvent::Connected {
                client,
                peer,
                subprotocol,
            } => eprintln!("sitescan robot: client {client} connected from {peer} ({subprotocol})"),
            ServerEvent::Disconnected { client, reason } => {
                eprintln!("sitescan robot: client {client} disconnected: {reason}")
            }
            ServerEvent::Refused { peer, reason } => {
                eprintln!("sitescan robot: refused {peer}: {reason}")
            }
            ServerEvent::Published {
                client,
                topic,
                encoding,
                schema_name,
                payload,
                ..
            } => self.on_published(client, &topic, &encoding, &schema_name, &payload),
            ServerEvent::Malformed { client, detail } => {
                self.malformed += 1;
                if self.malformed <= 20 {
                    eprintln!("sitescan robot: skipped from client {client}: {detail}");
                }
            }
        }
    }
}

fn is_twist(e: &ServerEvent) -> bool {
    matches!(e, ServerEvent::Published { topic, .. } if topic == CMD_VEL_TOPIC)
}

pub fn run(args: &RobotArgs) -> anyhow::Result<()> {
    // Refuse a bad listen address before the minutes of building a site and a mission.
    sitescan_core::link::check_listen(args.listen, args.token.as_deref())?;
    let site = sim_cmd::load_site(args.seed, None)?;
    let config = ClosedLoopConfig::for_site(&site);
    let detector = Box::new(GeometricDetector::new(GeometricParams::default()));
    let closed_loop = ClosedLoop::new(&site, config, detector).context("starting the mission")?;
    let server_config = ServerConfig {
        listen: args.listen,
        token: args.token.clone(),
        name: format!(
            "sitescan robot ({})",
            args.seed
                .map_or("demo site".into(), |s| format!("site {s}"))
        ),
        bulk_channels: HashSet::from([ch::RAW_CLOUD, ch::REGISTERED_CLOUD]),
    };
    let (server, events) = LinkServer::start(server_config, channels())?;
    // Tests and scripts read the address from this line (port 0 picks a free one).
    println!("sitescan robot: listening on ws://{}", server.local_addr());
    let t0 = closed_loop.time();
    let statics = static_transforms(closed_loop.simulation());
    let mut robot = Robot {
        server,
        closed_loop,
        path: RosPath {
            stamp: t0,
            frame_id: "odom".into(),
            poses: Vec::new(),
        },
        next_path_s: 0.0,
        next_tf_s: 0.0,
        next_slow_s: 0.0,
        teleop_count: 0,
        superseded_twists: 0,
        unused_topics: BTreeSet::new(),
        malformed: 0,
        statics,
        tour: json!([]),
    };
    let started = Instant::now();
    let max_s = args.duration_s.unwrap_or(f64::INFINITY);
    let mut behind_warned = false;
    loop {
        let sim_s = robot.closed_loop.simulation().elapsed_s();
        if sim_s >= max_s || (args.duration_s.is_none() && robot.closed_loop.is_done()) {
            break;
        }
        // Take client messages until the simulated clock is due (at once when behind).
        let due = started + Duration::from_secs_f64(sim_s);
        loop {
            let wait = due.saturating_duration_since(Instant::now());
            match events.recv_timeout(wait) {
                Ok(first) => {
                    // Everything queued behind it too; of the twists only the newest counts (a
                    // twist supersedes the one before), so a backlog never replays old motion.
                    let mut batch = vec![first];
                    batch.extend(events.try_iter());
                    let newest_twist = batch.iter().rposition(is_twist);
                    for (i, e) in batch.into_iter().enumerate() {
                        if is_twist(&e) && Some(i) != newest_twist {
                            robot.superseded_twists += 1;
                            continue;
                        }
                        robot.on_event(e);
                    }
                }
                Err(RecvTimeoutError::Timeout) => break,
                Err(RecvTimeoutError::Disconnected) => anyhow::bail!("the link server stopped"),
            }
        }
        if !behind_warned && Instant::now() > due + Duration::from_secs(2) {
            behind_warned = true;
            eprintln!(
                "sitescan robot: warning: the simulation runs slower than real time on this machine"
            );
        }
        let step = robot.closed_loop.step(&Parallel);
        robot.publish_step(&step);
    }
    let stats = robot.server.stats();
    eprintln!(
        "sitescan robot: done after {:.1} s simulated, {} client(s) connected, {} frames dropped for slow clients, {} twists applied, {} superseded by a newer one",
        robot.closed_loop.simulation().elapsed_s(),
        stats.clients,
        stats.dropped,
        robot.teleop_count,
        robot.superseded_twists
    );
    Ok(())
}
