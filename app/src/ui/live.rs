//! The live source: the simulator and the mission closing the loop, on a worker thread (the
//! window) or stepped by hand (tests), and what it publishes to the UI.
//!
//! Owns [`Update`] (one step's snapshot of what the panels show, with the map points added
//! since the last update and the BEV image when it changed), [`Driver`] (the closed loop and the
//! bookkeeping of what was published) and [`LiveSource`] (the UI's handle: commands in, updates
//! out, never blocking). Does not own the loop itself (`closed_loop`), nor how updates are
//! shown (`view`, the panels).

use std::sync::mpsc;
use std::time::{Duration, Instant};

use nalgebra::Point2;
use rayon::prelude::*;
use sitescan_core::bev::{BevGrid, BevScale, Image8};
use sitescan_core::detect::Detection;
use sitescan_core::detect::geometric::GeometricDetector;
use sitescan_core::map::VoxelMap;
use sitescan_core::mission::{Action, Event, MissionState, OperatorCommand};
use sitescan_core::plan::Viewpoint;
use sitescan_core::scaffold::{Scaffold, ScanDistanceParams, scan_distance_m};
use sitescan_core::sim::lidar::ColumnBlock;
use sitescan_core::sim::{ColumnRunner, Site};
use sitescan_core::types::{Pose2, RobotCommand};

use super::link_feed::{self, LinkFeed, LinkStatus};
use super::replay::{self, ReplayFeed, ReplayStatus};
use crate::explore::ExploreView;
use crate::renderer::GpuPoint;
use sitescan_core::closed_loop::{ClosedLoop, ClosedLoopConfig, LoopStep};

/// The BEV image is made again at most this often (simulated): the composite of a 60 m region
/// is 1.4 M pixels, a few milliseconds to make and to upload, and the detector runs at 1 Hz.
const BEV_PERIOD_S: f64 = 1.0;

/// Column blocks of a sweep on the rayon pool (the result does not depend on the threads).
struct Parallel;

impl ColumnRunner for Parallel {
    fn run(&self, n: usize, block: &(dyn Fn(usize) -> ColumnBlock + Sync)) -> Vec<ColumnBlock> {
        (0..n).into_par_iter().map(block).collect()
    }
}

/// Which site the simulated source runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SiteChoice {
    Demo,
    Seed(u64),
}

impl SiteChoice {
    pub fn make(self) -> Site {
        match self {
            SiteChoice::Demo => Site::demo(),
            SiteChoice::Seed(seed) => {
                Site::generate(seed, &sitescan_core::sim::SiteConfig::default())
            }
        }
    }

    pub fn label(self) -> String {
        match self {
            SiteChoice::Demo => "simulated demo site (live)".into(),
            SiteChoice::Seed(s) => format!("simulated site {s} (live)"),
        }
    }
}

/// What the window opens: a simulated site, or a robot over the link.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SourceChoice {
    Site(SiteChoice),
    /// `ws://HOST:PORT` and the token the robot asks for, if any.
    Link {
        url: String,
        token: Option<String>,
    },
    /// A recording (MCAP or ROS 1 bag) to review.
    Recording(std::path::PathBuf),
}

impl SourceChoice {
    pub fn label(&self) -> String {
        match self {
            SourceChoice::Site(site) => site.label(),
            SourceChoice::Link { url, .. } => format!("robot at {url} (live link)"),
            SourceChoice::Recording(path) => format!("recording {}", path.display()),
        }
    }

    /// Starts the source; `wake` is called after each update (request a repaint).
    pub fn start(&self, wake: impl Fn() + Send + 'static) -> LiveSource {
        match self {
            SourceChoice::Site(site) => LiveSource::spawn(*site, wake),
            SourceChoice::Link { url, token } => LiveSource::connect(url, token.clone(), wake),
            SourceChoice::Recording(path) => match LiveSource::open_recording(path, wake) {
                Ok(source) => source,
                Err(e) => {
                    log::error!("{e:#}");
                    LiveSource::Failed(format!("{e:#}"))
                }
            },
        }
    }
}

/// A scaffold as the table shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct ScaffoldRow {
    pub scaffold: Scaffold,
    /// Seed 0, Eq. 1 for its height (None when the height is not usable).
    pub scan_distance_m: Option<f64>,
}

impl ScaffoldRow {
    /// The table's rows of these scaffolds, each with its scan distance.
    pub fn rows(
        scaffolds: impl IntoIterator<Item = Scaffold>,
        distance: &ScanDistanceParams,
    ) -> Vec<ScaffoldRow> {
        scaffolds
            .into_iter()
            .map(|scaffold| ScaffoldRow {
                scan_distance_m: scan_distance_m(scaffold.height_m, distance).ok(),
                scaffold,
            })
            .collect()
    }
}

/// The map's points from index `from` on (x, y, z, intensity), as the GPU takes them: what a
/// source sends the view since its last update.
pub fn map_points_since(map: &VoxelMap, from: usize) -> Vec<GpuPoint> {
    (from..map.len())
        .filter_map(|i| {
            let (p, intensity) = (map.point_in_map(i)?, map.max_intensity(i)?);
            Some([p[0], p[1], p[2], intensity])
        })
        .collect()
}

/// The BEV composite (R height, G density, B intensity) and where it lies.
#[derive(Debug, Clone, PartialEq)]
pub struct BevFrame {
    pub grid: BevGrid,
    pub image: Image8,
    /// The map version it was made from.
    pub map_version: u64,
}

/// What one step of the source tells the UI.
#[derive(Debug, Clone)]
pub struct Update {
    /// Mission time, seconds since the start.
    pub time_s: f64,
    pub state: MissionState,
    pub pose: Option<Pose2>,
    pub path_in_map: Vec<Point2<f64>>,
    /// The tour of the latest plan (None: no new plan in this step).
    pub tour: Option<Vec<Viewpoint>>,
    pub scaffolds: Vec<ScaffoldRow>,
    /// The latest detector run's detections (None: the detector did not run in this step).
    pub detections: Option<Vec<Detection>>,
    /// Map points added since the previous update (x, y, z, intensity).
    pub new_points: Vec<GpuPoint>,
    pub map_points: usize,
    pub map_version: u64,
    pub bev: Option<BevFrame>,
    /// Human-readable lines for the log (state changes, acknowledgements, ...).
    pub log: Vec<String>,
    /// Acknowledgements of operator commands: (id, accepted, reason).
    pub acks: Vec<(String, bool, String)>,
    /// Robot commands the mission issued in this step.
    pub robot_commands: Vec<RobotCommand>,
    /// The operator's goal the mission holds (from its state), if any.
    pub goal: Option<Point2<f64>>,
    /// Body speed of the robot, m/s.
    pub speed_mps: f64,
    /// Wall time of the step, milliseconds.
    pub step_ms: f64,
    pub done: bool,
    /// The link's state and counters (a robot over the link; None for the simulated source).
    pub link: Option<LinkStatus>,
    /// The timeline of a recording under review (None for live sources).
    pub replay: Option<ReplayStatus>,
    /// The robot's own 2D map and trail for the floor plan (a robot over the link that
    /// publishes one; None when nothing new came).
    pub floor_plan: Option<ExploreView>,
}

/// The closed loop and what of it was published already.
pub struct Driver<'a> {
    closed_loop: ClosedLoop<'a>,
    sent_points: usize,
    bev_sent_version: Option<u64>,
    bev_sent_at_s: f64,
    pending: Vec<Event>,
    start_ns: i64,
    /// Whether steps are timed (not in stepped sources: what tests see must not depend on the
    /// machine).
    timed: bool,
}

impl<'a> Driver<'a> {
    pub fn new(site: &'a Site) -> anyhow::Result<Self> {
        let closed_loop = ClosedLoop::new(
            site,
            ClosedLoopConfig::for_site(site),
            Box::new(GeometricDetector::default()),
        )
        .map_err(|e| anyhow::anyhow!("starting the simulated mission: {e}"))?;
        let start_ns = closed_loop.time().ns;
        Ok(Self {
            closed_loop,
            sent_points: 0,
            bev_sent_version: None,
            bev_sent_at_s: f64::NEG_INFINITY,
            pending: Vec::new(),
            start_ns,
            timed: true,
        })
    }

    /// Applies an operator command now; its events go out with the next update.
    pub fn command(&mut self, command: OperatorCommand) {
        let events = self.closed_loop.command(command);
        self.pending.extend(events);
    }

    /// One step of the loop (0.1 s simulated) and its update.
    pub fn step(&mut self) -> Update {
        let started = Instant::now();
        let step = self.closed_loop.step(&Parallel);
        let step_ms = if self.timed {
            started.elapsed().as_secs_f64() * 1e3
        } else {
            0.0
        };
        self.publish(step, step_ms)
    }

    /// An update with what is pending, without stepping (after a command while paused).
    pub fn flush(&mut self) -> Update {
        self.publish(LoopStep::default(), 0.0)
    }

    fn publish(&mut self, step: LoopStep, step_ms: f64) -> Update {
        let mission = self.closed_loop.mission();
        let time_s = (self.closed_loop.time().ns - self.start_ns) as f64 * 1e-9;
        let mut events = std::mem::take(&mut self.pending);
        events.extend(step.events);

        let map = mission.map();
        let new_points = map_points_since(map, self.sent_points);
        self.sent_points = map.len();

        let bev = mission.bev();
        let bev_frame = (self.bev_sent_version != Some(bev.map_version())
            && time_s - self.bev_sent_at_s >= BEV_PERIOD_S)
            .then(|| {
                self.bev_sent_version = Some(bev.map_version());
                self.bev_sent_at_s = time_s;
                BevFrame {
                    grid: *bev.grid(),
                    image: bev.to_rgb8(map.ground(), &BevScale::default()),
                    map_version: bev.map_version(),
                }
            });

        let mut log = Vec::new();
        let mut acks = Vec::new();
        let mut tour = None;
        let mut detections = None;
        let mut robot_commands = Vec::new();
        for e in events {
            match e {
                Event::StateChanged { from, to, reason } => {
                    log.push(format!(
                        "{time_s:7.1} s  {} -> {}: {reason}",
                        state_name(&from),
                        state_name(&to)
                    ));
                }
                Event::Ack {
                    id,
                    accepted,
                    reason,
                } => {
                    log.push(format!(
                        "{time_s:7.1} s  command {id}: {} {reason}",
                        if accepted { "accepted" } else { "refused" }
                    ));
                    acks.push((id, accepted, reason));
                }
                Event::PlanUpdated { tour: t, .. } => tour = Some(t),
                Event::Detections { detections: d, .. } => detections = Some(d),
                Event::RobotCommandIssued(c) => robot_commands.push(c),
                Event::CloudRejected { reason, .. } | Event::DetectorFailed { reason, .. } => {
                    log.push(format!("{time_s:7.1} s  warning: {reason}"));
                }
                Event::ScaffoldStatus(change) => {
                    log.push(format!("{time_s:7.1} s  scaffold {change:?}"));
                }
                _ => {}
            }
        }
        let distance = &mission.config().scan_points.distance;
        let scaffolds = ScaffoldRow::rows(mission.registry().scaffolds().iter().copied(), distance);
        let state = mission.state();
        let goal = match state {
            MissionState::GoingToGoal { x_m, y_m } => Some(Point2::new(x_m, y_m)),
            _ => None,
        };
        let twist = self.closed_loop.simulation().robot().body_twist();
        Update {
            time_s,
            state,
            pose: mission.pose(),
            path_in_map: mission.path_in_map().map(<[_]>::to_vec).unwrap_or_default(),
            tour,
            scaffolds,
            detections,
            new_points,
            map_points: map.len(),
            map_version: map.version(),
            bev: bev_frame,
            log,
            acks,
            robot_commands,
            goal,
            speed_mps: twist.linear_mps.xy().norm(),
            step_ms,
            done: self.closed_loop.is_done(),
            link: None,
            replay: None,
            floor_plan: None,
        }
    }
}

/// A short name of a state for people.
pub fn state_name(state: &MissionState) -> String {
    match state {
        MissionState::Idle => "idle".into(),
        MissionState::InitialScan => "initial scan".into(),
        MissionState::Exploring { .. } => "exploring".into(),
        MissionState::GoingToGoal { .. } => "going to goal".into(),
        MissionState::Approaching { viewpoint } => {
            format!("approaching scaffold {}", viewpoint.scaffold_id)
        }
        MissionState::Scanning { viewpoint } => {
            format!("scanning scaffold {}", viewpoint.scaffold_id)
        }
        MissionState::Teleop => "TELEOP".into(),
        MissionState::Paused => "PAUSED".into(),
        MissionState::Stopped => "EMERGENCY STOP".into(),
        MissionState::Done => "done".into(),
    }
}

/// What the UI sends the worker.
pub enum Control {
    Command(OperatorCommand),
    /// Simulated seconds per wall second (0: hold the simulation).
    Speed(f64),
    /// Record the session into this MCAP from now on, or finish the recording (a link only).
    Record(Option<std::path::PathBuf>),
    /// Move a recording's timeline to this time (seconds from its start).
    Seek(f64),
}

/// The UI's handle on a live source. `poll` and `send` never block.
pub enum LiveSource {
    /// The loop on its own thread, paced to wall time.
    Thread {
        control: mpsc::Sender<Control>,
        updates: mpsc::Receiver<Update>,
    },
    /// The loop stepped by the caller (tests): deterministic, no threads.
    Stepped {
        driver: Box<Driver<'static>>,
        queued: Vec<Update>,
    },
    /// A source that could not start, and why (shown in the log; the view stays empty).
    Failed(String),
}

impl LiveSource {
    /// Starts the loop on a worker thread; `wake` is called after each update (request a
    /// repaint).
    pub fn spawn(site: SiteChoice, wake: impl Fn() + Send + 'static) -> LiveSource {
        let (control_tx, control_rx) = mpsc::channel::<Control>();
        let (update_tx, update_rx) = mpsc::channel::<Update>();
        let spawned = std::thread::Builder::new()
            .name("sitescan live loop".into())
            .spawn(move || {
                let site = site.make();
                let mut driver = match Driver::new(&site) {
                    Ok(d) => d,
                    Err(e) => {
                        log::error!("{e:#}");
                        return;
                    }
                };
                worker(&mut driver, &control_rx, &update_tx, &wake);
            });
        if let Err(e) = spawned {
            log::error!("starting the live loop thread: {e}");
        }
        LiveSource::Thread {
            control: control_tx,
            updates: update_rx,
        }
    }

    /// A robot over the link (`ws://HOST:PORT`): the link client and the feed on a worker
    /// thread; connects in the background and reconnects by itself.
    pub fn connect(
        url: &str,
        token: Option<String>,
        wake: impl Fn() + Send + 'static,
    ) -> LiveSource {
        let (control_tx, control_rx) = mpsc::channel::<Control>();
        let (update_tx, update_rx) = mpsc::channel::<Update>();
        let feed = LinkFeed::connect(url, token);
        let spawned = std::thread::Builder::new()
            .name("sitescan link feed".into())
            .spawn(move || link_feed::worker(feed, &control_rx, &update_tx, &wake));
        if let Err(e) = spawned {
            log::error!("starting the link feed thread: {e}");
        }
        LiveSource::Thread {
            control: control_tx,
            updates: update_rx,
        }
    }

    /// A recording under review: opened here (an error names the file and what is wrong), read
    /// on a worker thread that then serves the timeline.
    pub fn open_recording(
        path: &std::path::Path,
        wake: impl Fn() + Send + 'static,
    ) -> anyhow::Result<LiveSource> {
        let feed = ReplayFeed::open(path)?;
        let (control_tx, control_rx) = mpsc::channel::<Control>();
        let (update_tx, update_rx) = mpsc::channel::<Update>();
        std::thread::Builder::new()
            .name("sitescan replay".into())
            .spawn(move || replay::worker(feed, &control_rx, &update_tx, &wake))?;
        Ok(LiveSource::Thread {
            control: control_tx,
            updates: update_rx,
        })
    }

    /// Moves a recording's timeline (no-op on live sources).
    pub fn seek(&mut self, time_s: f64) {
        if let LiveSource::Thread { control, .. } = self {
            let _ = control.send(Control::Seek(time_s));
        }
    }

    /// Records the session from now on into `path`, or finishes it (`None`).
    pub fn record(&mut self, path: Option<std::path::PathBuf>) {
        if let LiveSource::Thread { control, .. } = self {
            let _ = control.send(Control::Record(path));
        }
    }

    /// A loop that only moves when [`LiveSource::step`] is called (the site lives as long as
    /// the process: tests make a few).
    pub fn stepped(site: SiteChoice) -> anyhow::Result<LiveSource> {
        let site: &'static Site = Box::leak(Box::new(site.make()));
        let mut driver = Driver::new(site)?;
        driver.timed = false;
        Ok(LiveSource::Stepped {
            driver: Box::new(driver),
            queued: Vec::new(),
        })
    }

    /// Steps a stepped source `n` times (no-op on a threaded one).
    pub fn step(&mut self, n: usize) {
        if let LiveSource::Stepped { driver, queued } = self {
            for _ in 0..n {
                queued.push(driver.step());
            }
        }
    }

    pub fn send(&mut self, command: OperatorCommand) {
        match self {
            LiveSource::Thread { control, .. } => {
                // A closed channel means the worker ended; its error was logged there.
                let _ = control.send(Control::Command(command));
            }
            LiveSource::Stepped { driver, queued } => {
                driver.command(command);
                queued.push(driver.flush());
            }
            LiveSource::Failed(_) => {}
        }
    }

    /// Simulated seconds per wall second (threaded source only).
    pub fn set_speed(&mut self, speed: f64) {
        if let LiveSource::Thread { control, .. } = self {
            let _ = control.send(Control::Speed(speed));
        }
    }

    /// Every update that came since the last poll.
    pub fn poll(&mut self) -> Vec<Update> {
        match self {
            LiveSource::Thread { updates, .. } => updates.try_iter().collect(),
            LiveSource::Stepped { queued, .. } => std::mem::take(queued),
            LiveSource::Failed(_) => Vec::new(),
        }
    }
}

fn worker(
    driver: &mut Driver<'_>,
    control: &mpsc::Receiver<Control>,
    updates: &mpsc::Sender<Update>,
    wake: &dyn Fn(),
) {
    let mut speed = 1.0_f64;
    let mut next = Instant::now();
    loop {
        let mut commanded = false;
        loop {
            match control.try_recv() {
                Ok(Control::Command(c)) => {
                    driver.command(c);
                    commanded = true;
                }
                Ok(Control::Speed(s)) => speed = s.clamp(0.0, 50.0),
                // The simulated source has nothing to record from (`sitescan run --out` does),
                // and no timeline.
                Ok(Control::Record(_) | Control::Seek(_)) => {}
                Err(mpsc::TryRecvError::Empty) => break,
                Err(mpsc::TryRecvError::Disconnected) => return,
            }
        }
        if speed <= 0.0 {
            if commanded && updates.send(driver.flush()).is_err() {
                return;
            }
            wake();
            std::thread::sleep(Duration::from_millis(20));
            next = Instant::now();
            continue;
        }
        let update = driver.step();
        if updates.send(update).is_err() {
            return;
        }
        wake();
        // Real time (times `speed`); a loop slower than that runs as fast as it can.
        next += Duration::from_secs_f64(0.1 / speed);
        let now = Instant::now();
        if next > now {
            std::thread::sleep(next - now);
        } else {
            next = now;
        }
    }
}

/// An operator command with an id the UI made.
pub fn operator_command(n: u64, action: Action) -> OperatorCommand {
    OperatorCommand::new(format!("ui-{n}"), action)
}
