//! The simulator closing the loop around a mission: what a robot's drivers, its SLAM and its
//! base controller do, in one deterministic step.
//!
//! Owns [`ClosedLoop`] (one [`Simulation`] and one [`Mission`] stepped together), its
//! [`ClosedLoopConfig`] and what a step hands out ([`LoopStep`]). Each step advances the
//! simulator 0.1 s, turns every finished OS1 sweep into a registered (deskewed, map-frame)
//! cloud as LIO-SAM's `cloud_registered_raw` would be, gives the mission the latest pose and a
//! tick, and hands the mission's robot commands to the simulated robot. The mission never sees
//! the ground truth; the object ids of each registered point are handed out beside it for the
//! metrics only. No threads and no I/O: the caller's [`ColumnRunner`] may cast a sweep on
//! several threads (the result does not depend on how). Used by `sitescan run`, the workstation's
//! built-in live site and `sitescan robot`.

use crate::detect::Detector;
use crate::mission::SensorMessage;
use crate::mission::{Event, Mission, MissionConfig, MissionError, MissionRoi, OperatorCommand};
use crate::sim::{ColumnRunner, RobotKind, SimConfig, SimEvent, Simulation, Site};
use crate::types::{PointCloud, Pose3, Time, pose2_from_pose3};

/// One closed-loop step, simulated seconds: the mission's control rate (10 Hz), one OS1 sweep.
pub const STEP_S: f64 = 0.1;

/// The frame the mission's map is in.
pub const MAP_FRAME_ID: &str = "map";

/// What is simulated and how the mission runs.
#[derive(Debug, Clone, PartialEq)]
pub struct ClosedLoopConfig {
    pub sim: SimConfig,
    pub mission: MissionConfig,
}

impl ClosedLoopConfig {
    /// The robot dog of seed 0 on `site`, with exact registered outputs (no SLAM drift), and a
    /// mission whose region of interest is the site's own region.
    pub fn for_site(site: &Site) -> Self {
        let r = &site.truth.region;
        let mission = MissionConfig {
            roi: MissionRoi {
                center_x_m: 0.5 * (r.min_x_m + r.max_x_m),
                center_y_m: 0.5 * (r.min_y_m + r.max_y_m),
                size_x_m: r.max_x_m - r.min_x_m,
                size_y_m: r.max_y_m - r.min_y_m,
            },
            ..MissionConfig::default()
        };
        Self {
            sim: SimConfig::new(RobotKind::Dog, site.seed),
            mission,
        }
    }
}

/// What one step produced, in time order within each list.
#[derive(Debug, Clone, Default)]
pub struct LoopStep {
    /// Everything the simulator produced (IMU, 2D scans, raw sweeps, true poses, collisions).
    pub sim_events: Vec<SimEvent>,
    /// The registered clouds given to the mission (map frame), one per finished sweep.
    pub clouds_in_map: Vec<PointCloud>,
    /// Ground truth for the metrics: the object id of each point of `clouds_in_map` (0: ground).
    pub object_ids: Vec<Vec<u32>>,
    /// Everything the mission said: map, BEV, detections, plan, states, decisions, commands.
    pub events: Vec<Event>,
}

/// The simulator and the mission, stepped together (see the module doc).
pub struct ClosedLoop<'a> {
    sim: Simulation<'a>,
    mission: Mission,
    collisions: u64,
}

impl std::fmt::Debug for ClosedLoop<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ClosedLoop")
            .field("time", &self.sim.time())
            .field("mission", &self.mission)
            .finish_non_exhaustive()
    }
}

impl<'a> ClosedLoop<'a> {
    /// The robot at the site's start; the mission has seen nothing yet.
    pub fn new(
        site: &'a Site,
        config: ClosedLoopConfig,
        detector: Box<dyn Detector>,
    ) -> Result<Self, MissionError> {
        let mission = Mission::new(config.mission, detector)?;
        let sim = Simulation::new(site, config.sim);
        Ok(Self {
            sim,
            mission,
            collisions: 0,
        })
    }

    pub fn mission(&self) -> &Mission {
        &self.mission
    }

    pub fn simulation(&self) -> &Simulation<'a> {
        &self.sim
    }

    /// The simulated clock.
    pub fn time(&self) -> Time {
        self.sim.time()
    }

    /// Simulated seconds since the start.
    pub fn elapsed_s(&self) -> f64 {
        self.sim.elapsed_s()
    }

    /// Whether the mission has finished (every scaffold to visit scanned, nothing to explore).
    pub fn is_done(&self) -> bool {
        self.mission.state() == crate::mission::MissionState::Done
    }

    /// Collisions the simulated robot reported so far.
    pub fn collisions(&self) -> u64 {
        self.collisions
    }

    /// An operator command, applied at the current simulated time; the robot commands it
    /// causes (an e-stop's stop, a teleop twist) reach the robot at once.
    pub fn command(&mut self, command: OperatorCommand) -> Vec<Event> {
        let events = self.mission.command(command, self.sim.time());
        self.obey(&events);
        events
    }

    /// Advances [`STEP_S`] of simulated time (see the module doc).
    pub fn step(&mut self, runner: &dyn ColumnRunner) -> LoopStep {
        let mut out = LoopStep {
            sim_events: self.sim.advance(STEP_S, runner),
            ..LoopStep::default()
        };
        let mut latest_pose: Option<(Time, Pose3)> = None;
        for event in &out.sim_events {
            match event {
                SimEvent::Sweep {
                    sweep,
                    odom_from_world,
                } => {
                    let (mut cloud, ids) = sweep.deskewed_in_world();
                    for p in &mut cloud.positions_m {
                        let q = odom_from_world
                            * nalgebra::Point3::new(
                                f64::from(p[0]),
                                f64::from(p[1]),
                                f64::from(p[2]),
                            );
                        *p = [q.x as f32, q.y as f32, q.z as f32];
                    }
                    cloud.frame_id = MAP_FRAME_ID.to_string();
                    out.events
                        .extend(self.mission.ingest(SensorMessage::Cloud(cloud.clone())));
                    out.clouds_in_map.push(cloud);
                    out.object_ids.push(ids);
                }
                SimEvent::Pose {
                    stamp,
                    odom_from_body,
                    ..
                } => latest_pose = Some((*stamp, *odom_from_body)),
                SimEvent::Collision { .. } => self.collisions += 1,
                _ => {}
            }
        }
        if let Some((stamp, map_from_body)) = latest_pose {
            out.events.extend(self.mission.ingest(SensorMessage::Pose {
                stamp,
                map_from_robot: pose2_from_pose3(&map_from_body),
            }));
        }
        let tick = self.mission.tick(self.sim.time());
        self.obey(&tick.events);
        out.events.extend(tick.events);
        out
    }

    /// Sends every robot command among `events` to the simulated robot, in order.
    fn obey(&mut self, events: &[Event]) {
        for command in events.iter().filter_map(Event::robot_command) {
            self.sim.command(command);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detect::geometric::GeometricDetector;
    use crate::mission::{Action, MissionState};
    use crate::sim::Sequential;
    use crate::types::{RobotCommand, Twist};

    fn small_site() -> Site {
        Site::demo()
    }

    fn fast_config(site: &Site) -> ClosedLoopConfig {
        let mut config = ClosedLoopConfig::for_site(site);
        // A coarse OS1 mode keeps the debug test quick; the loop is the same.
        config.sim.os1.columns = 256;
        config.sim.os1.channels = 32;
        config
    }

    #[test]
    fn the_mission_starts_with_its_scanning_motion_and_sees_the_site() {
        let site = small_site();
        let mut lp = ClosedLoop::new(
            &site,
            fast_config(&site),
            Box::new(GeometricDetector::default()),
        )
        .unwrap();
        let mut states = Vec::new();
        let mut commands = Vec::new();
        for _ in 0..15 {
            let step = lp.step(&Sequential);
            for e in &step.events {
                match e {
                    Event::StateChanged { to, .. } => states.push(*to),
                    Event::RobotCommandIssued(c) => commands.push(c.clone()),
                    _ => {}
                }
            }
        }
        assert_eq!(states.first(), Some(&MissionState::InitialScan));
        assert!(matches!(
            commands.first(),
            Some(RobotCommand::ScanMotion { .. })
        ));
        assert!(lp.mission().map().len() > 1000, "the map took the sweeps");
        assert_eq!(lp.collisions(), 0);
    }

    #[test]
    fn a_teleop_twist_moves_the_robot_and_the_deadman_stops_it() {
        let site = small_site();
        let mut lp = ClosedLoop::new(
            &site,
            fast_config(&site),
            Box::new(GeometricDetector::default()),
        )
        .unwrap();
        lp.step(&Sequential);
        let start = lp.simulation().robot().planar_pose().translation.vector;
        let twist = Twist::planar(0.5, 0.0, 0.0);
        let events = lp.command(OperatorCommand::new("t1", Action::Teleop { twist }));
        assert!(
            events
                .iter()
                .any(|e| matches!(e, Event::Ack { accepted: true, .. }))
        );
        for _ in 0..3 {
            lp.step(&Sequential);
        }
        let moved = lp.simulation().robot().planar_pose().translation.vector;
        assert!((moved - start).norm() > 0.02, "the twist drove the robot");
        assert_eq!(lp.mission().state(), MissionState::Teleop);
        // No further twist: 0.5 s later the dead-man has stopped it.
        let mut stopped = false;
        for _ in 0..10 {
            let step = lp.step(&Sequential);
            stopped |= step
                .events
                .iter()
                .any(|e| matches!(e, Event::RobotCommandIssued(RobotCommand::Stop)));
        }
        assert!(stopped);
        let a = lp.simulation().robot().planar_pose().translation.vector;
        lp.step(&Sequential);
        let b = lp.simulation().robot().planar_pose().translation.vector;
        assert!(
            (b - a).norm() < 1e-3,
            "the robot stands still after the dead-man"
        );
    }
}
