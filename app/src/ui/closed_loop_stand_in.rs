//! A stand-in for `sitescan_core::closed_loop` (being added on main by another branch) with its
//! announced API, so that the workstation builds and runs before it lands. Delete this file and
//! import `sitescan_core::closed_loop` instead once it is there.
//!
//! Wires the simulator and the mission the way the robot's edge does: every sweep, registered
//! into the map frame without drift, goes to the mission as a cloud, the body pose as a pose;
//! the mission ticks at 10 Hz and its robot commands go to the simulated robot.

use sitescan_core::detect::Detector;
use sitescan_core::mission::{
    Event, Mission, MissionConfig, MissionError, MissionRoi, OperatorCommand, SensorMessage,
};
use sitescan_core::sim::{ColumnRunner, RobotKind, SimConfig, SimEvent, Simulation, Site};
use sitescan_core::types::{PointCloud, Time, pose2_from_pose3};

pub struct ClosedLoopConfig {
    pub sim: SimConfig,
    pub mission: MissionConfig,
}

impl ClosedLoopConfig {
    /// The robot dog on `site`, the mission's region of interest the site's.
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

pub struct LoopStep {
    pub sim_events: Vec<SimEvent>,
    pub clouds_in_map: Vec<PointCloud>,
    pub events: Vec<Event>,
}

pub struct ClosedLoop<'a> {
    simulation: Simulation<'a>,
    mission: Mission,
}

impl<'a> ClosedLoop<'a> {
    pub fn new(
        site: &'a Site,
        config: ClosedLoopConfig,
        detector: Box<dyn Detector>,
    ) -> Result<Self, MissionError> {
        Ok(Self {
            simulation: Simulation::new(site, config.sim),
            mission: Mission::new(config.mission, detector)?,
        })
    }

    /// Advances 0.1 s simulated.
    pub fn step(&mut self, runner: &dyn ColumnRunner) -> LoopStep {
        let sim_events = self.simulation.advance(0.1, runner);
        let mut events = Vec::new();
        let mut clouds_in_map = Vec::new();
        let mut last_pose = None;
        for e in &sim_events {
            match e {
                SimEvent::Sweep { sweep, .. } => {
                    let (mut cloud, _) = sweep.deskewed_in_world();
                    cloud.frame_id = "map".into();
                    events.extend(self.mission.ingest(SensorMessage::Cloud(cloud.clone())));
                    clouds_in_map.push(cloud);
                }
                SimEvent::Pose {
                    stamp,
                    world_from_body,
                    ..
                } => last_pose = Some((*stamp, pose2_from_pose3(world_from_body))),
                _ => {}
            }
        }
        if let Some((stamp, map_from_robot)) = last_pose {
            events.extend(self.mission.ingest(SensorMessage::Pose {
                stamp,
                map_from_robot,
            }));
        }
        let tick = self.mission.tick(self.simulation.time());
        for c in &tick.commands {
            self.simulation.command(c);
        }
        events.extend(tick.events);
        LoopStep {
            sim_events,
            clouds_in_map,
            events,
        }
    }

    pub fn command(&mut self, command: OperatorCommand) -> Vec<Event> {
        let events = self.mission.command(command, self.simulation.time());
        for e in &events {
            if let Some(c) = e.robot_command() {
                self.simulation.command(c);
            }
        }
        events
    }

    pub fn mission(&self) -> &Mission {
        &self.mission
    }

    pub fn simulation(&self) -> &Simulation<'a> {
        &self.simulation
    }

    pub fn time(&self) -> Time {
        self.simulation.time()
    }

    pub fn is_done(&self) -> bool {
        matches!(
            self.mission.state(),
            sitescan_core::mission::MissionState::Done
        )
    }
}
