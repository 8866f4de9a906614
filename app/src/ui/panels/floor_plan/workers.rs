//! The floor plan's workers, off the UI thread: the exploration (an [`ExploreSession`] run at
//! a pace, sending views), the reader of a recorded map and the drone planner (the roadmap of a grid and the path to a goal).

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use nalgebra::Point2;
use sitescan_core::plan::brushfire::{Brushfire, Obstacles};
use sitescan_core::plan::voronoi::{Gvd, Roadmap, UavPathParams, uav_path};
use sitescan_core::sim::IndoorConfig;
use sitescan_core::types::OccupancyGrid;

use anyhow::Context;
use sitescan_core::io::{Message, Recording, Role};
use sitescan_core::plan::explore::{ExploreParams, open_frontiers};
use sitescan_core::types::{Pose2, pose2_from_pose3};

use crate::explore::{ExploreSession, ExploreView, Mapping, building};

/// The stop reason of a view read from a recording.
pub const RECORDED: &str = "recorded";
/// The stop reason of a view of a robot's own map over the live link (it goes on).
pub const LIVE: &str = "live";
/// The stop reason of a view of a recording's map at the review's cursor (it follows the
/// timeline).
pub const REVIEW: &str = "review";

/// A view is sent this often (simulated seconds).
const VIEW_EVERY_S: f64 = 0.5;
/// Exploration stops after this long, as `sitescan explore` does by default.
const MAX_DURATION_S: f64 = 1500.0;

/// What the drone planner made of one grid.
pub struct DronePlan {
    /// The grid's version it was made on, and the goal it was asked for.
    pub version: u64,
    pub goal_in_map: Option<Point2<f64>>,
    /// The roadmap's edges as polylines (map frame).
    pub roadmap_in_map: Vec<Vec<Point2<f64>>>,
    /// The path to the goal with its least clearance, or why there is none.
    pub path: Option<Result<DronePath, String>>,
    pub seconds: f64,
}

pub struct DronePath {
    pub waypoints_in_map: Vec<Point2<f64>>,
    pub length_m: f64,
    pub min_clearance_m: f64,
}

/// The roadmap of `grid` and, with a goal, the drone's path from `start` (off the UI thread).
pub fn plan(
    grid: &OccupancyGrid,
    start: Point2<f64>,
    goal: Option<Point2<f64>>,
    version: u64,
) -> DronePlan {
    let clock = Instant::now();
    let params = UavPathParams::default();
    let bf = Brushfire::of_grid(grid, Obstacles::OccupiedOrUnknown);
    let frame = *bf.frame();
    let polylines = |roadmap: &Roadmap| {
        roadmap
            .edges
            .iter()
            .map(|e| {
                let mut pts = vec![roadmap.nodes[e.from].position_in_map];
                pts.extend(e.cells.iter().map(|&c| frame.center_in_map(c)));
                pts.push(roadmap.nodes[e.to].position_in_map);
                pts
            })
            .collect::<Vec<_>>()
    };
    let (roadmap_in_map, path) = match goal {
        Some(goal) => match uav_path(grid, start, goal, &params) {
            Ok(p) => (
                polylines(&p.roadmap),
                Some(Ok(DronePath {
                    waypoints_in_map: p.waypoints_in_map,
                    length_m: p.length_m,
                    min_clearance_m: p.min_clearance_m,
                })),
            ),
            Err(e) => {
                let gvd = Gvd::new(&bf, params.safety_radius_m);
                (
                    polylines(&Roadmap::new(&gvd, &bf)),
                    Some(Err(e.to_string())),
                )
            }
        },
        None => {
            let gvd = Gvd::new(&bf, params.safety_radius_m);
            (polylines(&Roadmap::new(&gvd, &bf)), None)
        }
    };
    DronePlan {
        version,
        goal_in_map: goal,
        roadmap_in_map,
        path,
        seconds: clock.elapsed().as_secs_f64(),
    }
}

/// The exploration thread: runs the session at the pace asked for and sends a view every
/// `VIEW_EVERY_S` and at the end; stops when asked or when the panel is gone.
pub fn explore_worker(
    seed: u64,
    small: bool,
    mapping: Mapping,
    tx: &std::sync::mpsc::Sender<anyhow::Result<ExploreView>>,
    stop: &AtomicBool,
    speed: &AtomicU64,
) {
    let config = if small {
        IndoorConfig::small()
    } else {
        IndoorConfig::default()
    };
    let indoor = match building(seed, &config) {
        Ok(b) => b,
        Err(e) => {
            let _ = tx.send(Err(e));
            return;
        }
    };
    let mut session = ExploreSession::new(&indoor, seed, MAX_DURATION_S, mapping);
    let mut clock = Instant::now();
    let (mut paced_s, mut next_view_s, mut last_pace) = (0.0, 0.0, f64::NAN);
    loop {
        if stop.load(Ordering::Relaxed) {
            return;
        }
        let before = session.elapsed_s();
        let running = session.advance();
        let t = session.elapsed_s();
        if !running {
            session.refine_map();
        }
        if t >= next_view_s || !running {
            next_view_s = t + VIEW_EVERY_S;
            if tx.send(Ok(session.view())).is_err() {
                return;
            }
        }
        if !running {
            return;
        }
        // Keep simulated time at `speed` times the wall clock (0: no waiting).
        let pace = f64::from_bits(speed.load(Ordering::Relaxed));
        if pace != last_pace {
            (clock, paced_s, last_pace) = (Instant::now(), 0.0, pace);
        }
        if pace > 0.0 {
            paced_s += (t - before) / pace;
            let ahead = paced_s - clock.elapsed().as_secs_f64();
            if ahead > 0.0 {
                std::thread::sleep(Duration::from_secs_f64(ahead.min(0.5)));
            }
        }
    }
}

/// A recorded map's frontiers are shown one per square of this side...
const RECORDED_FRONTIER_TILE_M: f64 = 2.0;
/// ... where at least this many frontier cells (0.25 m at 5 cm) make a gap, not a speck.
const RECORDED_FRONTIER_CELLS: usize = 5;

/// The frontiers of a grid made elsewhere: free cells beside unexplored ones (the explorer's
/// notion, `open_frontiers`), one per 2 m square with unexplored area worth a look.
pub fn grid_frontiers(grid: &OccupancyGrid) -> Vec<Point2<f64>> {
    let p = ExploreParams::default();
    open_frontiers(
        grid,
        RECORDED_FRONTIER_TILE_M,
        RECORDED_FRONTIER_CELLS,
        p.gain_radius_m,
        p.min_gain_m2,
    )
}

/// The last occupancy grid of a recording (MCAP or bag; `/map` of `sitescan slam2d --out`)
/// and the robot's poses on its odometry topic (`/slam_out_pose`), as a view ([`map_view`]).
pub fn read_map(path: &std::path::Path) -> anyhow::Result<ExploreView> {
    let rec = Recording::open(path)?;
    let map_topic = rec
        .roles()
        .topic_for(Role::Map2d)
        .with_context(|| format!("{} has no OccupancyGrid (map_2d) topic", path.display()))?
        .to_string();
    let pose_topic = rec.roles().topic_for(Role::Odometry).map(str::to_string);
    let mut topics = vec![map_topic.as_str()];
    topics.extend(pose_topic.as_deref());
    let (mut grid, mut poses, mut stamps) = (None, Vec::<Pose2>::new(), Vec::new());
    for raw in rec.raw_messages_on(&topics) {
        let Some(env) = rec.decode(&raw?)? else {
            continue;
        };
        match env.message {
            Message::OccupancyGrid(g) => grid = Some(g),
            Message::Pose(p) => {
                poses.push(pose2_from_pose3(&p.pose));
                stamps.push(p.stamp);
            }
            Message::Odometry(o) => {
                poses.push(pose2_from_pose3(&o.frame_from_child));
                stamps.push(o.stamp);
            }
            _ => {}
        }
    }
    let grid = grid.with_context(|| {
        format!(
            "{}: no OccupancyGrid message on {map_topic}",
            path.display()
        )
    })?;
    let t_s = match (stamps.first(), stamps.last()) {
        (Some(a), Some(b)) => (b.as_secs_f64() - a.as_secs_f64()).max(0.0),
        _ => 0.0,
    };
    let name = path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    let trail: Vec<Point2<f64>> = poses
        .iter()
        .map(|p| Point2::from(p.translation.vector))
        .collect();
    let frontiers_in_map = grid_frontiers(&grid);
    Ok(map_view(
        format!("{name}: {map_topic}, {} poses", poses.len()),
        grid,
        frontiers_in_map,
        &trail,
        poses.last().copied(),
        t_s,
        RECORDED,
    ))
}

/// A map that comes from elsewhere (a recording, a robot over the link) as a view: `trail_in_map`
/// the robot's positions, oldest first (the first is where it started: the drone takes off
/// there), `pose` its latest, `frontiers_in_map` the grid's own ([`grid_frontiers`]).
pub fn map_view(
    source: String,
    grid: OccupancyGrid,
    frontiers_in_map: Vec<Point2<f64>>,
    trail_in_map: &[Point2<f64>],
    pose: Option<Pose2>,
    t_s: f64,
    stop_reason: &'static str,
) -> ExploreView {
    ExploreView {
        source,
        t_s,
        frontiers_in_map,
        grid,
        walked_in_map: trail_in_map.to_vec(),
        map_from_robot: pose.unwrap_or_else(Pose2::identity),
        start_in_map: trail_in_map.first().copied().unwrap_or_else(Point2::origin),
        goal_frontier_in_map: None,
        explored_fraction: None,
        collisions: None,
        stop_reason: Some(stop_reason),
    }
}
