//! Review of a recording in the window (`sitescan FILE`, File > Open recording…, a file dropped
//! on the window): read once on a worker thread, then a timeline over what was read.
//!
//! Owns [`ReplayFeed`] and its worker; the reading itself is `reading`'s. Reading feeds the recording's registered clouds and poses
//! through the mission core as they were recorded (the core the robot runs: map, BEV, detector,
//! registry, plan) and keeps, for every [`SNAPSHOT_PERIOD_S`] of recording time, what the panels
//! show. Scrubbing is then a lookup, never a re-run: the map on the GPU is the mission's final
//! map drawn up to the points it had at the cursor (a map only grows, so the map at any time is
//! a prefix of it), the BEV image is the snapshot's (kept zstd-compressed). Where the file holds
//! the robot's own mission topics (a session recorded from the live link, `sitescan run --out`),
//! the scaffolds and the mission state shown are the robot's, not the re-run's. Where it holds a
//! 2D map (`/map`), the floor plan shows the robot's map at the cursor ([`floor_plan`]).

use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use nalgebra::Point2;
use serde_json::Value;
use sitescan_core::detect::Detection;
use sitescan_core::detect::geometric::GeometricDetector;
use sitescan_core::io::{Message, Recording, Role};
use sitescan_core::link::topics::{SCAFFOLDS_TOPIC, STATE_TOPIC};
use sitescan_core::mission::{Mission, MissionConfig, MissionRoi, MissionState};
use sitescan_core::plan::Viewpoint;
use sitescan_core::types::{Pose2, Time, pose2_from_pose3};

use self::floor_plan::RecordedMaps;
use self::packed_bev::PackedBev;
use super::link_feed::parse;
use super::live::{Control, ScaffoldRow, Update, map_points_since};
use super::view::Sample;

/// A snapshot of the panels is kept this often (recording time).
pub const SNAPSHOT_PERIOD_S: f64 = 1.0;
/// While reading, the window is updated this often (wall time).
const READ_UPDATE_PERIOD: Duration = Duration::from_millis(150);
/// While playing or after a seek, updates go out this often.
const PLAY_UPDATE_PERIOD: Duration = Duration::from_millis(50);
/// Without the robot's region in the file: a square this wide around the first pose.
const FALLBACK_ROI_M: f64 = 60.0;

/// Where the timeline stands, for the timeline bar.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayStatus {
    pub path: String,
    /// Recording time read so far, and the whole recording's span (seconds from its start).
    pub read_s: f64,
    pub duration_s: f64,
    /// Reading is finished (the timeline can go anywhere in it).
    pub done_reading: bool,
    pub cursor_s: f64,
    pub playing: bool,
    /// Recorded seconds per wall second while playing.
    pub speed: f64,
    /// Map points drawn at the cursor.
    pub visible_points: usize,
    /// The trajectory up to the cursor (the view replaces its own with it).
    pub trajectory: Vec<[f32; 3]>,
    /// The plots' samples up to the cursor.
    pub samples: Vec<Sample>,
    /// Why reading stopped early, if it did (what was read stays).
    pub error: Option<String>,
}

/// What the panels show at one time of the recording.
#[derive(Debug, Clone)]
struct Snapshot {
    time_s: f64,
    state: MissionState,
    path_in_map: Vec<Point2<f64>>,
    tour: Vec<Viewpoint>,
    scaffolds: Vec<ScaffoldRow>,
    detections: Vec<Detection>,
    map_points: usize,
    map_version: u64,
    /// Index into `bevs` of the BEV at this time.
    bev: Option<usize>,
    /// Log lines (of `log`) up to this time.
    log_lines: usize,
}

/// The recording's robot mission topics, when the file has them (the robot is the authority).
#[derive(Default)]
struct Recorded {
    state: Option<MissionState>,
    scaffolds: Option<Vec<ScaffoldRow>>,
}

/// A recording being read, and the timeline over it.
pub struct ReplayFeed {
    path: PathBuf,
    /// Taken while reading (the stream borrows it).
    recording: Option<Recording>,
    start_ns: u64,
    duration_s: f64,
    mission: Mission,
    recorded: Recorded,
    has_recorded_topics: bool,
    snapshots: Vec<Snapshot>,
    bevs: Vec<PackedBev>,
    /// Every pose: (time, pose, speed).
    poses: Vec<(f64, Pose2, f64)>,
    /// The robot's 2D maps, for the floor plan.
    maps: RecordedMaps,
    /// Map size after every cloud: (time, points).
    map_sizes: Vec<(f64, usize)>,
    log: Vec<String>,
    detections: Vec<Detection>,
    tour: Vec<Viewpoint>,
    read_s: f64,
    done_reading: bool,
    error: Option<String>,
    /// Map points handed to the view so far.
    sent_points: usize,
    cursor_s: f64,
    /// While reading: the cursor follows the reading (until the inspector moves it).
    follow_reading: bool,
    playing: bool,
    speed: f64,
    /// What the last update showed: (snapshot index, cursor) — nothing is sent again unchanged.
    shown: Option<(usize, f64)>,
    bev_shown: Option<usize>,
    /// The tour last sent (the 3D lines are rebuilt only when it changes).
    tour_shown: Option<Vec<Viewpoint>>,
    log_shown: usize,
}

impl ReplayFeed {
    /// Opens the file (an error names it and what is wrong); reading starts with [`Self::read`].
    pub fn open(path: &Path) -> anyhow::Result<ReplayFeed> {
        let recording = Recording::open(path)?;
        let blocks = &recording.catalog().blocks;
        let start_ns = blocks.iter().map(|b| b.start_ns).min().unwrap_or(0);
        let end_ns = blocks.iter().map(|b| b.end_ns).max().unwrap_or(start_ns);
        anyhow::ensure!(
            recording.roles().topic_for(Role::RegisteredScan).is_some()
                || recording.roles().topic_for(Role::Odometry).is_some()
                || recording.roles().topic_for(Role::Map2d).is_some(),
            "{}: no registered clouds, no odometry and no 2D map to show (`sitescan info` lists its topics and roles)",
            path.display()
        );
        let has_recorded_topics = recording
            .catalog()
            .channels
            .iter()
            .any(|c| c.topic == SCAFFOLDS_TOPIC);
        let roi = first_roi(&recording).unwrap_or_else(|| {
            let (center_x_m, center_y_m) =
                first_pose(&recording).map_or((0.0, 0.0), |p| (p.translation.x, p.translation.y));
            MissionRoi {
                center_x_m,
                center_y_m,
                size_x_m: FALLBACK_ROI_M,
                size_y_m: FALLBACK_ROI_M,
            }
        });
        let config = MissionConfig {
            roi,
            ..MissionConfig::default()
        };
        let mission = Mission::new(config, Box::new(GeometricDetector::default()))
            .map_err(|e| anyhow::anyhow!("{}: the mission core refused it: {e}", path.display()))?;
        Ok(ReplayFeed {
            path: path.to_path_buf(),
            recording: Some(recording),
            start_ns,
            duration_s: end_ns.saturating_sub(start_ns) as f64 * 1e-9,
            mission,
            recorded: Recorded::default(),
            has_recorded_topics,
            snapshots: Vec::new(),
            bevs: Vec::new(),
            poses: Vec::new(),
            maps: RecordedMaps::default(),
            map_sizes: Vec::new(),
            log: vec![format!("reading {}", path.display())],
            detections: Vec::new(),
            tour: Vec::new(),
            read_s: 0.0,
            done_reading: false,
            error: None,
            sent_points: 0,
            cursor_s: 0.0,
            follow_reading: true,
            playing: false,
            speed: 1.0,
            shown: None,
            bev_shown: None,
            tour_shown: None,
            log_shown: 0,
        })
    }

    fn rel_s(&self, t: Time) -> f64 {
        (t.as_log_time().saturating_sub(self.start_ns)) as f64 * 1e-9
    }

    fn seek(&mut self, t: f64) {
        let end = if self.done_reading {
            self.duration_s
        } else {
            self.read_s
        };
        self.cursor_s = t.clamp(0.0, end);
    }

    /// A control from the timeline, while reading or after. While reading, the cursor goes
    /// anywhere in what has been read; taking it to the end of that (or playing into it) makes
    /// it follow the reading again.
    fn control(&mut self, control: Control) {
        // Whatever the UI asked for is shown, even where the cursor stays.
        self.shown = None;
        match control {
            Control::Seek(t) => {
                self.seek(t);
                self.follow_reading = !self.done_reading && t >= self.read_s;
            }
            Control::Speed(s) if s > 0.0 => {
                self.speed = s.min(100.0);
                if !self.done_reading && self.follow_reading {
                    // At the edge of the reading already (and the window's first speed is the
                    // simulated source's setting): the review stays with the reading.
                    return;
                }
                if !self.playing && self.done_reading && self.cursor_s >= self.duration_s {
                    self.cursor_s = 0.0;
                }
                self.playing = true;
            }
            Control::Speed(_) => self.playing = false,
            // A recording is not commanded, nor recorded again.
            Control::Command(_) | Control::Record(_) => {}
        }
    }

    /// Moves a playing cursor on by `dt_s` of wall time; it stops at the end of the file, and
    /// while reading joins the reading when it catches up.
    fn play(&mut self, dt_s: f64) {
        if !self.playing {
            return;
        }
        self.seek(self.cursor_s + dt_s * self.speed);
        if self.done_reading && self.cursor_s >= self.duration_s {
            self.playing = false;
            self.shown = None;
        } else if !self.done_reading && self.cursor_s >= self.read_s {
            self.playing = false;
            self.follow_reading = true;
        }
    }

    /// The update for the cursor (None when nothing changed since the last one).
    fn update(&mut self) -> Option<Update> {
        // The last snapshot at or before the cursor; before the first one (the recording's
        // first message), the first.
        if self.snapshots.is_empty() {
            return None;
        }
        let k = self
            .snapshots
            .partition_point(|s| s.time_s <= self.cursor_s)
            .saturating_sub(1);
        if self.shown == Some((k, self.cursor_s)) && self.sent_points == self.mission.map().len() {
            return None;
        }
        self.shown = Some((k, self.cursor_s));
        let snap = &self.snapshots[k];
        // Every point of the map goes to the GPU once; the cursor picks how many are drawn.
        let map = self.mission.map();
        let new_points = map_points_since(map, self.sent_points);
        self.sent_points = map.len();
        let at = |v: &[(f64, usize)]| v.partition_point(|(t, _)| *t <= self.cursor_s);
        let visible_points = match at(&self.map_sizes) {
            0 => 0,
            n => self.map_sizes[n - 1].1,
        };
        let poses_to = self.poses.partition_point(|(t, _, _)| *t <= self.cursor_s);
        let (pose, speed_mps) = match poses_to.checked_sub(1) {
            Some(i) => (Some(self.poses[i].1), self.poses[i].2),
            None => (None, 0.0),
        };
        let trajectory = thin_trajectory(&self.poses[..poses_to]);
        let bev = match snap.bev {
            Some(b) if self.bev_shown != Some(b) => {
                self.bev_shown = Some(b);
                self.bevs[b].unpack()
            }
            _ => None,
        };
        let samples = self.snapshots[..=k]
            .iter()
            .map(|s| Sample {
                time_s: s.time_s,
                map_points: s.map_points,
                scaffolds: s.scaffolds.len(),
                detections: Some(s.detections.len()),
                speed_mps: self
                    .poses
                    .get(
                        self.poses
                            .partition_point(|(t, _, _)| *t <= s.time_s)
                            .saturating_sub(1),
                    )
                    .map_or(0.0, |p| p.2),
                step_ms: 0.0,
            })
            .collect();
        // Log lines come as they are read; a seek does not repeat them.
        let log_to = if self.done_reading {
            self.log.len()
        } else {
            snap.log_lines.max(self.log_shown)
        };
        let log = self.log[self.log_shown.min(log_to)..log_to].to_vec();
        self.log_shown = log_to;
        let tour = (self.tour_shown.as_ref() != Some(&snap.tour)).then(|| snap.tour.clone());
        if tour.is_some() {
            self.tour_shown = tour.clone();
        }
        let goal = match snap.state {
            MissionState::GoingToGoal { x_m, y_m } => Some(Point2::new(x_m, y_m)),
            _ => None,
        };
        Some(Update {
            time_s: self.cursor_s,
            state: snap.state,
            pose,
            path_in_map: snap.path_in_map.clone(),
            tour,
            scaffolds: snap.scaffolds.clone(),
            detections: Some(snap.detections.clone()),
            new_points,
            map_points: snap.map_points,
            map_version: snap.map_version,
            bev,
            log,
            acks: Vec::new(),
            robot_commands: Vec::new(),
            goal,
            speed_mps,
            step_ms: 0.0,
            done: false,
            link: None,
            replay: Some(ReplayStatus {
                path: self.path.display().to_string(),
                read_s: self.read_s,
                duration_s: if self.done_reading {
                    self.duration_s
                } else {
                    self.duration_s.max(self.read_s)
                },
                done_reading: self.done_reading,
                cursor_s: self.cursor_s,
                playing: self.playing,
                speed: self.speed,
                visible_points,
                trajectory,
                samples,
                error: self.error.clone(),
            }),
            floor_plan: self.maps.view_at(self.cursor_s, &self.poses),
        })
    }
}

/// The first region of interest the robot's state messages name, if any (only files with a
/// state topic are looked through: the filtered stream would read a whole file for nothing).
fn first_roi(recording: &Recording) -> Option<MissionRoi> {
    let has_state = recording
        .catalog()
        .channels
        .iter()
        .any(|c| c.topic == STATE_TOPIC);
    if !has_state {
        return None;
    }
    for item in recording.raw_messages_on(&[STATE_TOPIC]).take(50) {
        let raw = item.ok()?;
        let v: Value = serde_json::from_slice(&raw.data).ok()?;
        if let Some(roi) = parse::<MissionRoi>(v.get("roi")) {
            return Some(roi);
        }
    }
    None
}

/// The first pose of the odometry topic, if any.
fn first_pose(recording: &Recording) -> Option<Pose2> {
    let topic = recording.roles().topic_for(Role::Odometry)?;
    let raw = recording.raw_messages_on(&[topic]).next()?.ok()?;
    match recording.decode(&raw).ok()??.message {
        Message::Odometry(o) => Some(pose2_from_pose3(&o.frame_from_child)),
        _ => None,
    }
}

/// The poses as a line: a point whenever the robot moved 0.1 m.
fn thin_trajectory(poses: &[(f64, Pose2, f64)]) -> Vec<[f32; 3]> {
    let mut line: Vec<[f32; 3]> = Vec::new();
    for (_, p, _) in poses {
        let q = [p.translation.x as f32, p.translation.y as f32, 0.0];
        let far = line.last().is_none_or(|l| {
            let (dx, dy) = (f64::from(q[0] - l[0]), f64::from(q[1] - l[1]));
            dx * dx + dy * dy >= 0.01
        });
        if far {
            line.push(q);
        }
    }
    line
}

/// The feed's thread: reads the file (updating the window as it goes), then serves the
/// timeline: play, pause, speed and seek from the UI. Ends when the UI drops its side.
pub fn worker(
    mut feed: ReplayFeed,
    control: &mpsc::Receiver<Control>,
    updates: &mpsc::Sender<Update>,
    wake: &dyn Fn(),
) {
    // While reading, the view follows the reading unless the timeline moved the cursor into
    // what has been read; controls are taken at every progress update.
    let mut last = Instant::now();
    feed.read(&mut |feed| {
        for c in control.try_iter() {
            feed.control(c);
        }
        let now = Instant::now();
        feed.play((now - last).as_secs_f64());
        last = now;
        if let Some(u) = feed.update() {
            if updates.send(u).is_err() {
                return false;
            }
            wake();
        }
        true
    });
    for c in control.try_iter() {
        feed.control(c);
    }
    if feed.follow_reading {
        // The review starts paused at the end, the whole mission in view.
        feed.playing = false;
    }
    feed.shown = None;
    let mut last = Instant::now();
    loop {
        let wait = if feed.playing {
            PLAY_UPDATE_PERIOD
        } else {
            Duration::from_millis(200)
        };
        match control.recv_timeout(wait) {
            Ok(c) => feed.control(c),
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => return,
        }
        let now = Instant::now();
        feed.play((now - last).as_secs_f64());
        last = now;
        if let Some(u) = feed.update() {
            if updates.send(u).is_err() {
                return;
            }
            wake();
        }
    }
}

mod floor_plan;
mod packed_bev;
mod reading;
#[cfg(test)]
mod tests;
