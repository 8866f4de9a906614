//! Stories of a whole mission in a small synthetic world: flat ground over the 20 m x 20 m ROI,
//! scaffold-like blocks (four point sheets, 3 m tall), a test double for the detector, and a
//! simulated robot that walks the commanded waypoints at 1 m/s and reports its pose every 0.1 s.
//! This file is the harness; the stories are in `stories` (autonomy and overrides) and
//! `commands` (acknowledgements, determinism, the journal).

mod commands;
mod stories;

use nalgebra::{Point2, Vector2};

use super::*;
use crate::detect::{DetectError, Detection, DetectionClass};
use crate::map::testscans::{cloud, plane};
use crate::scaffold::Status;
use crate::types::{Footprint, Pose2, RobotCommand, Time, Twist};

const DT_NS: i64 = 100_000_000;

/// Test double: reports its fixed footprints once the BEV shows something over 1 m tall inside
/// them (it never looks at the real planes otherwise).
struct StubDetector {
    footprints: Vec<(Footprint, f32)>,
}

impl Detector for StubDetector {
    fn detect(&mut self, input: &DetectInput) -> Result<Vec<Detection>, DetectError> {
        input.validate()?;
        let tall = |f: &Footprint| {
            let (x0, y0, x1, y1) = f.aabb();
            let n = ((x1 - x0) / 0.05) as usize;
            let m = ((y1 - y0) / 0.05) as usize;
            (0..=n).any(|i| {
                (0..=m).any(|j| {
                    let (x, y) = (x0 + i as f64 * 0.05, y0 + j as f64 * 0.05);
                    input.pixel_of(x, y).is_some_and(|(c, r)| {
                        input.height_above_ground_m[r * input.width + c] > 1.0
                    })
                })
            })
        };
        Ok(self
            .footprints
            .iter()
            .filter(|(f, _)| tall(f))
            .map(|&(footprint, score)| Detection {
                footprint,
                score,
                class: DetectionClass::Scaffold,
                height_m: None,
            })
            .collect())
    }
}

/// The test double for these scaffolds, scores 0.9, 0.8, ... (ids follow).
fn stub(scaffolds: &[Footprint]) -> Box<dyn Detector> {
    let footprints = scaffolds
        .iter()
        .enumerate()
        .map(|(i, f)| (*f, 0.9 - 0.1 * i as f32))
        .collect();
    Box::new(StubDetector { footprints })
}

/// A 4 m x 1 m scaffold footprint along x centred on (x, y).
fn footprint(x: f64, y: f64) -> Footprint {
    Footprint::axis_aligned(x - 2.0, y - 0.5, x + 2.0, y + 0.5)
}

/// The four sides of a footprint as point sheets, 3 m tall.
fn block(f: &Footprint) -> Vec<[f32; 3]> {
    let (x0, y0, x1, y1) = f.aabb();
    let (x0, y0, x1, y1) = (x0 as f32, y0 as f32, x1 as f32, y1 as f32);
    let mut out = Vec::new();
    for k in 0..=60 {
        let z = k as f32 * 0.05;
        out.extend(plane(x0, y0, x1, y0, z, 0.05));
        out.extend(plane(x0, y1, x1, y1, z, 0.05));
        out.extend(plane(x0, y0, x0, y1, z, 0.05));
        out.extend(plane(x1, y0, x1, y1, z, 0.05));
    }
    out
}

fn stamped(points: &[[f32; 3]], t_ns: i64) -> SensorMessage {
    let mut c = cloud(points, 100.0);
    c.stamp = Time::from_ns(t_ns);
    SensorMessage::Cloud(c)
}

/// A mission, the simulated robot, and everything that went in and came out.
struct Run {
    mission: Mission,
    position: Point2<f64>,
    waypoints: Vec<Point2<f64>>,
    velocity_mps: Vector2<f64>,
    t_ns: i64,
    events: Vec<Event>,
    inputs: Vec<ReplayInput>,
    scaffolds: Vec<Footprint>,
    /// The base takes commands but does not move (held by something the map does not show).
    stuck: bool,
}

impl Run {
    /// Ground at t = 0; the scaffolds' points arrive at 2 s (during the initial scan).
    fn new(config: MissionConfig, scaffolds: &[(f64, f64)]) -> Run {
        Run::with_ground(config, scaffolds, 10.0)
    }

    /// As [`Run::new`], the ground only up to x = `ground_max_x_m`.
    fn with_ground(config: MissionConfig, scaffolds: &[(f64, f64)], ground_max_x_m: f32) -> Run {
        let scaffolds: Vec<Footprint> = scaffolds.iter().map(|&(x, y)| footprint(x, y)).collect();
        let mission = Mission::new(config, stub(&scaffolds)).unwrap();
        let mut run = Run {
            mission,
            position: Point2::origin(),
            waypoints: Vec::new(),
            velocity_mps: Vector2::zeros(),
            t_ns: 0,
            events: Vec::new(),
            inputs: Vec::new(),
            scaffolds,
            stuck: false,
        };
        run.feed(stamped(
            &plane(-10.0, -10.0, ground_max_x_m, 10.0, 0.0, 0.05),
            0,
        ));
        run
    }

    fn feed(&mut self, msg: SensorMessage) {
        self.inputs.push(ReplayInput::Sensor(msg.clone()));
        let events = self.mission.ingest(msg);
        self.events.extend(events);
    }

    fn obey(&mut self, events: &[Event]) {
        for c in events.iter().filter_map(Event::robot_command) {
            self.velocity_mps = Vector2::zeros();
            self.waypoints.clear();
            match c {
                RobotCommand::FollowWaypoints { waypoints_m, .. } => {
                    self.waypoints = waypoints_m.clone()
                }
                RobotCommand::Velocity(t) => {
                    self.velocity_mps = Vector2::new(t.linear_mps.x, t.linear_mps.y)
                }
                RobotCommand::ScanMotion { .. } | RobotCommand::Stop => {}
            }
        }
    }

    /// The inspector's goal at (x, y), command id "g".
    fn set_goal(&mut self, x_m: f64, y_m: f64) -> Vec<Event> {
        self.command(
            "g",
            Action::SetGoal {
                x_m,
                y_m,
                yaw_rad: 0.0,
            },
        )
    }

    fn command(&mut self, id: &str, action: Action) -> Vec<Event> {
        let events = self
            .mission
            .command(OperatorCommand::new(id, action), Time::from_ns(self.t_ns));
        self.obey(&events);
        self.events.extend(events.clone());
        events
    }

    /// One control step: pose in, tick, obey, walk 0.1 s.
    fn step(&mut self) {
        if self.t_ns == 2_000_000_000 {
            let points: Vec<[f32; 3]> = self.scaffolds.iter().flat_map(block).collect();
            self.feed(stamped(&points, self.t_ns));
        }
        let pose = Pose2::new(self.position.coords, 0.0);
        self.feed(SensorMessage::Pose {
            stamp: Time::from_ns(self.t_ns),
            map_from_robot: pose,
        });
        self.inputs
            .push(ReplayInput::Tick(Time::from_ns(self.t_ns)));
        let tick = self.mission.tick(Time::from_ns(self.t_ns));
        self.obey(&tick.events);
        self.events.extend(tick.events);
        if self.stuck {
            self.waypoints.clear();
            self.velocity_mps = Vector2::zeros();
        }
        let mut left_m = 0.1;
        while let Some(&w) = self.waypoints.first() {
            let d = (w - self.position).norm();
            if d > left_m {
                self.position += (w - self.position) * (left_m / d);
                break;
            }
            self.position = w;
            left_m -= d;
            self.waypoints.remove(0);
        }
        self.position += self.velocity_mps * 0.1;
        self.t_ns += DT_NS;
    }

    fn run_until(&mut self, t_s: f64) {
        while (self.t_ns as f64) < t_s * 1e9 {
            self.step();
        }
    }

    fn states(&self) -> Vec<MissionState> {
        self.events
            .iter()
            .filter_map(|e| match e {
                Event::StateChanged { to, .. } => Some(*to),
                _ => None,
            })
            .collect()
    }

    /// The reasons of every state change, in order.
    fn reasons(&self) -> Vec<String> {
        self.events
            .iter()
            .filter_map(|e| match e {
                Event::StateChanged { reason, .. } => Some(reason.clone()),
                _ => None,
            })
            .collect()
    }

    fn robot_commands(&self) -> Vec<&RobotCommand> {
        self.events
            .iter()
            .filter_map(Event::robot_command)
            .collect()
    }

    fn visited(&self, scaffold: u32) -> bool {
        self.states().iter().any(|s| {
            matches!(s, MissionState::Approaching { viewpoint } | MissionState::Scanning { viewpoint }
                if viewpoint.scaffold_id == scaffold)
        })
    }
}

fn config() -> MissionConfig {
    MissionConfig {
        roi: MissionRoi {
            size_x_m: 20.0,
            size_y_m: 20.0,
            ..MissionRoi::default()
        },
        ..MissionConfig::default()
    }
}

/// A sheet of points from (x0, y0) to (x1, y1), from the ground to 0.8 m (body height).
fn wall(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<[f32; 3]> {
    let n = (((x1 - x0).hypot(y1 - y0)) / 0.05).round() as usize;
    (0..=n)
        .flat_map(|i| {
            let t = i as f64 / n as f64;
            let (x, y) = (x0 + t * (x1 - x0), y0 + t * (y1 - y0));
            (0..=16).map(move |k| [x as f32, y as f32, k as f32 * 0.05])
        })
        .collect()
}
