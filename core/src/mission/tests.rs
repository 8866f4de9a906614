//! Stories of a whole mission in a small synthetic world: flat ground over the 20 m x 20 m ROI,
//! scaffold-like blocks (four point sheets, 3 m tall), a test double for the detector, and a
//! simulated robot that walks the commanded waypoints at 1 m/s and reports its pose every 0.1 s.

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

#[test]
fn scans_first_then_detects_approaches_scans_and_finishes() {
    let mut run = Run::new(config(), &[(6.0, 0.0)]);
    run.run_until(80.0);
    let states = run.states();
    assert_eq!(
        states.first(),
        Some(&MissionState::InitialScan),
        "{states:?}"
    );
    assert_eq!(states.last(), Some(&MissionState::Done), "{states:?}");
    let scans: Vec<_> = states
        .iter()
        .filter_map(|s| match s {
            MissionState::Scanning { viewpoint } => Some(*viewpoint),
            _ => None,
        })
        .collect();
    assert_eq!(scans.len(), 2, "one view per long face: {states:?}");
    assert!(scans[0].y_m * scans[1].y_m < 0.0, "both faces: {scans:?}");
    let s = run.mission.registry().get(1).unwrap();
    assert_eq!(s.status, Status::Scanned);
    let motions = run
        .robot_commands()
        .iter()
        .filter(|c| matches!(c, RobotCommand::ScanMotion { duration_s } if *duration_s == 10.0))
        .count();
    assert_eq!(motions, 3, "initial scan and one per viewpoint");
    assert!(
        run.events
            .iter()
            .any(|e| matches!(e, Event::PlanUpdated { tour, .. } if tour.len() == 2))
    );
}

#[test]
fn rejected_scaffold_is_never_visited() {
    let mut run = Run::new(config(), &[(6.0, 0.0), (-6.0, 0.0)]);
    run.run_until(3.0);
    assert_eq!(run.mission.registry().scaffolds().len(), 2);
    let ack = run.command("r1", Action::Reject { scaffold: 1 });
    assert!(
        matches!(&ack[0], Event::Ack { accepted: true, .. }),
        "{ack:?}"
    );
    run.run_until(80.0);
    assert!(!run.visited(1), "{:?}", run.states());
    assert!(run.visited(2));
    assert_eq!(
        run.mission.registry().get(2).unwrap().status,
        Status::Scanned
    );
    assert_eq!(
        run.mission.registry().get(1).unwrap().status,
        Status::Rejected
    );
    assert_eq!(run.mission.state(), MissionState::Done);
}

#[test]
fn set_goal_goes_first() {
    let mut run = Run::new(config(), &[(6.0, 0.0)]);
    run.run_until(11.0);
    assert!(matches!(
        run.mission.state(),
        MissionState::Approaching { .. }
    ));
    run.command(
        "g",
        Action::SetGoal {
            x_m: -5.0,
            y_m: 5.0,
            yaw_rad: 0.0,
        },
    );
    run.step();
    assert_eq!(
        run.mission.state(),
        MissionState::GoingToGoal {
            x_m: -5.0,
            y_m: 5.0
        }
    );
    let mut reached_goal = false;
    while run.t_ns < 40_000_000_000 && !matches!(run.mission.state(), MissionState::Scanning { .. })
    {
        reached_goal |= (run.position - Point2::new(-5.0, 5.0)).norm() < 0.31;
        run.step();
    }
    assert!(reached_goal, "the robot went to the goal before scanning");
    assert!(matches!(run.mission.state(), MissionState::Scanning { .. }));
}

#[test]
fn teleop_yields_and_dead_man_stops_after_half_a_second() {
    let mut run = Run::new(config(), &[(6.0, 0.0)]);
    run.run_until(3.0);
    let events = run.command(
        "drive",
        Action::Teleop {
            twist: Twist::planar(0.5, 0.0, 0.0),
        },
    );
    assert!(
        events
            .iter()
            .any(|e| matches!(e, Event::RobotCommandIssued(RobotCommand::Velocity(_))))
    );
    assert_eq!(run.mission.state(), MissionState::Teleop);
    let before = run.robot_commands().len();
    let mut stop_at = None;
    while run.t_ns < 8_000_000_000 {
        let n = run.robot_commands().len();
        run.step();
        for c in &run.robot_commands()[n..] {
            assert_eq!(
                **c,
                RobotCommand::Stop,
                "autonomy yields: only the dead-man's stop"
            );
            stop_at.get_or_insert(run.t_ns - DT_NS);
        }
    }
    assert_eq!(
        stop_at,
        Some(3_500_000_000),
        "stopped 0.5 s after the last twist"
    );
    assert_eq!(run.robot_commands().len(), before + 1);
    run.command("back", Action::Resume);
    run.run_until(10.0);
    assert!(!run.mission.state().is_held());
}

#[test]
fn emergency_stop_stops_and_acknowledges() {
    let mut run = Run::new(config(), &[(6.0, 0.0)]);
    run.run_until(12.0);
    let events = run.command("stop", Action::EmergencyStop);
    assert!(matches!(&events[0], Event::Ack { id, accepted: true, .. } if id == "stop"));
    assert!(events.contains(&Event::RobotCommandIssued(RobotCommand::Stop)));
    assert_eq!(run.mission.state(), MissionState::Stopped);
    let n = run.robot_commands().len();
    run.run_until(20.0);
    assert_eq!(
        run.robot_commands().len(),
        n,
        "nothing moves it after an e-stop"
    );
    for (id, action) in [
        ("resume", Action::Resume),
        (
            "teleop",
            Action::Teleop {
                twist: Twist::planar(1.0, 0.0, 0.0),
            },
        ),
    ] {
        let events = run.command(id, action);
        assert!(
            matches!(
                &events[0],
                Event::Ack {
                    accepted: false,
                    ..
                }
            ),
            "{events:?}"
        );
    }
    assert_eq!(run.mission.state(), MissionState::Stopped);
}

/// A scripted mission with commands of every kind, good and bad.
fn scripted() -> Run {
    let mut run = Run::new(config(), &[(6.0, 0.0), (-6.0, 0.0)]);
    run.run_until(3.0);
    run.command("a1", Action::Approve { scaffold: 1 });
    run.command("a99", Action::Approve { scaffold: 99 });
    run.command("clear", Action::ClearGoal);
    run.command(
        "far",
        Action::SetGoal {
            x_m: 50.0,
            y_m: 0.0,
            yaw_rad: 0.0,
        },
    );
    run.run_until(12.0);
    run.command("p1", Action::Pause);
    run.command("p2", Action::Pause);
    run.command("r", Action::Resume);
    run.command("r again", Action::Resume);
    run.command("replan", Action::Replan);
    run.run_until(16.0);
    run.command("stop", Action::EmergencyStop);
    run.command("resume", Action::Resume);
    run.run_until(17.0);
    run
}

#[test]
fn every_command_gets_exactly_one_ack() {
    let run = scripted();
    let ids = [
        "a1", "a99", "clear", "far", "p1", "p2", "r", "r again", "replan", "stop", "resume",
    ];
    for id in ids {
        let acks: Vec<bool> = run
            .events
            .iter()
            .filter_map(|e| match e {
                Event::Ack {
                    id: i, accepted, ..
                } if i == id => Some(*accepted),
                _ => None,
            })
            .collect();
        assert_eq!(acks.len(), 1, "{id}: {acks:?}");
    }
    let acks = run
        .events
        .iter()
        .filter(|e| matches!(e, Event::Ack { .. }))
        .count();
    assert_eq!(acks, ids.len());
}

#[test]
fn same_inputs_give_identical_event_streams() {
    let (a, b) = (scripted(), scripted());
    assert!(!a.events.is_empty());
    assert_eq!(a.events, b.events);
}

#[test]
fn journal_round_trips_and_replays_the_mission() {
    let run = scripted();
    let mut writer = JournalWriter::new(Vec::new());
    writer.append_events(&run.events).unwrap();
    let text = String::from_utf8(writer.into_inner()).unwrap();
    let entries = parse_journal(&text).unwrap();
    let original: Vec<JournalEntry> = run
        .events
        .iter()
        .filter_map(|e| match e {
            Event::Decision(d) => Some(d.clone()),
            _ => None,
        })
        .collect();
    assert_eq!(entries, original);
    assert!(
        entries
            .iter()
            .any(|e| matches!(e.decision, Decision::Plan { .. }))
    );
    let mut fresh = Mission::new(config(), stub(&run.scaffolds)).unwrap();
    let replayed = fresh.replay(run.inputs.clone(), &entries);
    assert_eq!(replayed, run.events);
}

#[test]
fn a_torn_journal_line_is_named_by_its_number() {
    let entry = JournalEntry {
        time: Time::from_ns(5),
        decision: Decision::Command {
            id: "x".into(),
            action: Action::Replan,
            accepted: true,
            reason: "replanning".into(),
        },
    };
    let line = to_json_line(&entry).unwrap();
    let text = format!("{line}\n{line}{{\"time\":{{\"ns\":7}},\"decis");
    let err = parse_journal(&text).unwrap_err();
    assert!(err.to_string().starts_with("journal line 4:"), "{err}");
    assert_eq!(
        parse_journal(&format!("{line}{line}")).unwrap(),
        vec![entry.clone(), entry]
    );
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

#[test]
fn a_wall_across_the_path_makes_it_replan_around() {
    let mut run = Run::new(config(), &[(6.0, 0.0)]);
    run.run_until(11.0);
    assert!(matches!(
        run.mission.state(),
        MissionState::Approaching { .. }
    ));
    let t = run.t_ns;
    run.feed(stamped(&wall(1.5, 3.5, 4.5, 1.0), t));
    run.step();
    let replanned = run.events.iter().any(
        |e| matches!(e, Event::StateChanged { reason, .. } if reason.contains("path blocked")),
    ) || run.events.iter().any(|e| {
        matches!(e, Event::Decision(JournalEntry { decision: Decision::Plan { .. }, time }) if *time == Time::from_ns(t))
    });
    assert!(replanned, "{:?}", run.states());
    let path = run.mission.path_in_map().unwrap().to_vec();
    let (a, b) = (Point2::new(1.5, 3.5), Point2::new(4.5, 1.0));
    let cross = |o: Point2<f64>, p: Point2<f64>, q: Point2<f64>| (p - o).perp(&(q - o));
    for w in path.windows(2) {
        let crosses = cross(a, b, w[0]) * cross(a, b, w[1]) < 0.0
            && cross(w[0], w[1], a) * cross(w[0], w[1], b) < 0.0;
        assert!(!crosses, "the new path keeps off the wall: {path:?}");
    }
    run.run_until(80.0);
    assert_eq!(
        run.mission.state(),
        MissionState::Done,
        "{:?}",
        run.states()
    );
    assert_eq!(
        run.mission.registry().get(1).unwrap().status,
        Status::Scanned
    );
}

#[test]
fn unapproved_scaffolds_wait_for_the_inspector() {
    let mut config = config();
    config.visit_unapproved = false;
    let mut run = Run::new(config, &[(6.0, 0.0)]);
    run.run_until(15.0);
    assert_eq!(run.mission.state(), MissionState::Idle);
    assert!(!run.visited(1));
    run.command("ok", Action::Approve { scaffold: 1 });
    run.run_until(80.0);
    assert_eq!(
        run.mission.registry().get(1).unwrap().status,
        Status::Scanned
    );
    assert_eq!(run.mission.state(), MissionState::Done);
}

#[test]
fn with_nothing_found_it_explores_a_frontier() {
    let mut run = Run::with_ground(config(), &[], 2.0);
    run.run_until(10.5);
    let state = run.mission.state();
    assert!(
        matches!(state, MissionState::Exploring { x_m, .. } if x_m > 1.5),
        "{state:?}"
    );
}
