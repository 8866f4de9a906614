//! `sitescan explore`: the UGV explores a simulated indoor building on its own, then the drone's
//! path is planned on the map it made (seed 1's pipeline, closed loop in the simulator).
//!
//! Owns the edge of the loop: the building from a seed, the simulator stepped in 0.1 s slices,
//! scans into the mapper, a planning round of [`Explorer`] every `REPLAN_S` or when a goal is
//! reached, the goal as waypoints to the base; then the drone's path ([`uav_path`]) from the
//! start to the farthest place the drone can reach, and the checks against the building's
//! truth (explored fraction, Hausdorff distance of the map's walls to the true ones, the
//! drone's clearance to the true obstacles). The algorithms are `sitescan_core::plan`.
//!
//! Mapping: no SLAM is wired in yet, so the map is made from the simulator's true poses
//! (`mapping: "true_pose"` in the output, and `ate_rmse_m` is null). The robot's planner reads
//! only the map and the pose the mapping uses, never the simulator's world.

use std::collections::VecDeque;
use std::time::Instant;

use crate::map_picture::MapPicture;
use anyhow::Context;
use nalgebra::Point2;
use rayon::prelude::*;
use serde::Serialize;
use sitescan_core::plan::brushfire::{Brushfire, GridFrame, OCCUPIED_PERCENT, Obstacles, is_free};
use sitescan_core::plan::distance_transform_m;
use sitescan_core::plan::explore::{
    Decision, ExploreParams, Explorer, LogOddsMapper, MapperParams,
};
use sitescan_core::plan::voronoi::{UavPathParams, uav_path};
use sitescan_core::sim::{
    IndoorConfig, IndoorSite, RobotKind, RobotParams, Sequential, SimConfig, SimEvent, Simulation,
};
use sitescan_core::types::{OccupancyGrid, Pose2, Pose3, RobotCommand, Time, pose2_from_pose3};

/// A planning round at least this often (simulated seconds): new walls seen on the way
/// change the best goal.
const REPLAN_S: f64 = 1.5;
/// The simulator is stepped this much between looks at its events.
const SLICE_S: f64 = 0.1;
/// Explored area is recorded this often.
const RECORD_S: f64 = 5.0;
/// Exploration speed. 0.5 m/s: a scan (0.18 s) then spans 9 cm of motion.
const SPEED_MPS: f64 = 0.5;
/// The robot stands this long before the first round: about eight scans, so the cells around
/// it are known free (four passes) rather than uncertain.
const INITIAL_SCAN_S: f64 = 1.5;
/// The bar on the Hausdorff distance; walls farther apart than this are marked in the picture.
const WALL_TOLERANCE_M: f64 = 0.10;
/// Rounds in a row without a cell to stand on before giving up.
const MAX_STUCK: usize = 5;

/// What to run.
#[derive(Debug, Clone)]
pub struct ExploreArgs {
    pub sites: std::ops::Range<u64>,
    pub small: bool,
    pub max_duration_s: f64,
    /// Where to draw each site's map (`OUT.png`, or `OUT-SEED.png` for a range of sites).
    pub map_png: Option<std::path::PathBuf>,
}

/// Explored area at one time.
#[derive(Debug, Clone, Serialize)]
pub struct Sample {
    pub t_s: f64,
    pub free_area_m2: f64,
    pub explored_fraction: f64,
}

/// One site's run.
#[derive(Debug, Clone, Serialize)]
pub struct ExploreReport {
    pub site: u64,
    /// `true_pose`: the map is made from the simulator's true poses (no SLAM yet).
    pub mapping: &'static str,
    pub explored_fraction: f64,
    pub hausdorff_m: f64,
    /// Directed: the farthest map wall cell from a true wall, and the farthest true wall cell
    /// from the map's walls (walls: occupied cells bordering free space, see `wall_distances`).
    pub hausdorff_map_to_truth_m: f64,
    pub hausdorff_truth_to_map_m: f64,
    /// The same with every occupied map cell, also those inside walls (see `wall_distances`).
    pub hausdorff_all_occupied_m: f64,
    /// 95th percentile of both directed distances together.
    pub wall_distance_p95_m: f64,
    pub ate_rmse_m: Option<f64>,
    pub duration_s: f64,
    pub collisions: u64,
    pub walked_m: f64,
    /// `no_reachable_frontier`, `time_limit` or `stuck`.
    pub stop_reason: &'static str,
    pub unreachable_frontiers: usize,
    pub planning_rounds: usize,
    pub reference_free_area_m2: f64,
    pub explored_over_time: Vec<Sample>,
    pub uav_safety_radius_m: f64,
    pub uav_start: [f64; 2],
    pub uav_goal: [f64; 2],
    pub uav_path_m: Option<f64>,
    pub uav_min_clearance_m: Option<f64>,
    /// The path's least distance to the building's true obstacles at the laser's height.
    pub uav_min_true_clearance_m: Option<f64>,
    pub uav_waypoints: Vec<[f64; 2]>,
    pub uav_error: Option<String>,
    pub roadmap_nodes: usize,
    pub roadmap_edges: usize,
    pub seconds: f64,
}

/// Runs every site (in parallel, one per core).
pub fn run(args: &ExploreArgs) -> anyhow::Result<Vec<ExploreReport>> {
    let config = if args.small {
        IndoorConfig::small()
    } else {
        IndoorConfig::default()
    };
    args.sites
        .clone()
        .into_par_iter()
        .map(|seed| {
            let picture = args.map_png.as_ref().map(|out| {
                if args.sites.end - args.sites.start == 1 {
                    out.clone()
                } else {
                    let stem = out.file_stem().unwrap_or_default().to_string_lossy();
                    out.with_file_name(format!("{stem}-{seed}.png"))
                }
            });
            explore_site(seed, &config, args.max_duration_s, picture.as_deref())
        })
        .collect()
}

fn explore_site(
    seed: u64,
    config: &IndoorConfig,
    max_duration_s: f64,
    map_png: Option<&std::path::Path>,
) -> anyhow::Result<ExploreReport> {
    let wall_clock = Instant::now();
    let indoor = IndoorSite::generate(seed, config)
        .map_err(anyhow::Error::msg)
        .with_context(|| format!("indoor site {seed}"))?;
    let params = RobotParams::ugv();
    let body_from_laser = params.body_from_lidar;
    let laser_height_m = params.body_height_m + body_from_laser.translation.z;
    let mut sim = Simulation::new(&indoor.site, SimConfig::new(RobotKind::Ugv, seed));
    let start = indoor.site.start_pose();
    let start_xy = Point2::from(start.translation.vector);
    let mut mapper = LogOddsMapper::new(start_xy, MapperParams::default());
    let mut explorer = Explorer::new(ExploreParams::default(), seed);
    let truth = Truth::new(&indoor, mapper.frame(), laser_height_m, start_xy);

    let mut poses: VecDeque<(Time, Pose3)> = VecDeque::new();
    let mut collisions = 0u64;
    let mut goal_frontier: Option<Point2<f64>> = None;
    let mut next_plan_s = INITIAL_SCAN_S;
    let mut next_record_s = 0.0;
    let mut stuck = 0usize;
    let mut samples = Vec::new();
    let mut walked_in_map = vec![start_xy];
    let mut unreachable_frontiers = 0;
    let stop_reason;
    loop {
        let mut arrived = false;
        for event in sim.advance(SLICE_S, &Sequential) {
            match event {
                SimEvent::Pose {
                    stamp,
                    world_from_body,
                    ..
                } => poses.push_back((stamp, world_from_body)),
                SimEvent::Scan { scan, .. } => {
                    let at = |s: f64| {
                        let t = scan.stamp + std::time::Duration::from_secs_f64(s.max(0.0));
                        let body = nearest_pose(&poses, t)
                            .unwrap_or_else(|| sim.robot().world_from_body());
                        pose2_from_pose3(&(body * body_from_laser))
                    };
                    mapper.insert(&scan, at);
                }
                SimEvent::Collision { .. } => collisions += 1,
                SimEvent::CommandDone { .. } => arrived = true,
                _ => {}
            }
        }
        let here = sim.robot().planar_pose().translation.vector;
        walked_in_map.push(Point2::from(here));
        while poses.len() > 400 {
            poses.pop_front();
        }
        let t = sim.elapsed_s();
        if t >= next_record_s {
            let grid = mapper.grid(sim.time(), "map");
            samples.push(Sample {
                t_s: t,
                free_area_m2: mapper.free_area_m2(),
                explored_fraction: truth.explored_fraction(&grid),
            });
            next_record_s += RECORD_S;
        }
        if t >= max_duration_s {
            stop_reason = "time_limit";
            break;
        }
        if !(arrived || t >= next_plan_s) {
            continue;
        }
        if arrived && let Some(f) = goal_frontier.take() {
            explorer.reached(f);
        }
        next_plan_s = t + REPLAN_S;
        let grid = mapper.grid(sim.time(), "map");
        let robot: Pose2 = sim.robot().planar_pose();
        match explorer.plan(&grid, &robot) {
            Decision::Goal(goal) => {
                stuck = 0;
                goal_frontier = Some(goal.frontier_in_map);
                sim.command(&RobotCommand::FollowWaypoints {
                    waypoints_m: goal.waypoints_in_map,
                    speed_mps: Some(SPEED_MPS),
                });
            }
            Decision::Done { unreachable } => {
                unreachable_frontiers = unreachable;
                stop_reason = "no_reachable_frontier";
                break;
            }
            Decision::Stuck => {
                stuck += 1;
                if stuck >= MAX_STUCK {
                    stop_reason = "stuck";
                    break;
                }
            }
        }
    }
    sim.command(&RobotCommand::Stop);
    let grid = mapper.grid(sim.time(), "map");
    let explored_fraction = truth.explored_fraction(&grid);
    samples.push(Sample {
        t_s: sim.elapsed_s(),
        free_area_m2: mapper.free_area_m2(),
        explored_fraction,
    });
    let walls = truth.wall_distances(&grid);
    // The drone: from the start to the farthest place it can reach on the map.
    let uav_params = UavPathParams::default();
    let bf = Brushfire::of_grid(&grid, Obstacles::OccupiedOrUnknown);
    let uav_goal =
        farthest_reachable(&bf, start_xy, uav_params.safety_radius_m).unwrap_or(start_xy);
    let uav = uav_path(&grid, start_xy, uav_goal, &uav_params);
    let (uav_path_m, uav_min_clearance_m, uav_true, uav_waypoints, uav_error, nodes, edges) =
        match &uav {
            Ok(p) => (
                Some(p.length_m),
                Some(p.min_clearance_m),
                Some(truth.path_clearance_m(&p.waypoints_in_map)),
                p.waypoints_in_map.iter().map(|q| [q.x, q.y]).collect(),
                None,
                p.roadmap.nodes.len(),
                p.roadmap.edges.len(),
            ),
            Err(e) => (None, None, None, Vec::new(), Some(e.to_string()), 0, 0),
        };
    if let Some(out) = map_png {
        let mut picture = MapPicture::new(&grid)?;
        picture.polyline(&walked_in_map, [40, 90, 220]);
        if let Ok(p) = &uav {
            picture.polyline(&p.waypoints_in_map, [20, 170, 60]);
        }
        for &i in walls.misplaced_map_walls.iter() {
            picture.paint(i, [220, 0, 220]);
        }
        for &i in walls.missed_true_walls.iter() {
            picture.paint(i, [230, 40, 30]);
        }
        picture.write(out)?;
    }
    Ok(ExploreReport {
        site: seed,
        mapping: "true_pose",
        explored_fraction,
        hausdorff_m: walls.map_to_truth_m.max(walls.truth_to_map_m),
        hausdorff_map_to_truth_m: walls.map_to_truth_m,
        hausdorff_truth_to_map_m: walls.truth_to_map_m,
        hausdorff_all_occupied_m: walls.all_occupied_m,
        wall_distance_p95_m: walls.p95_m,
        ate_rmse_m: None,
        duration_s: sim.elapsed_s(),
        collisions,
        walked_m: sim.walked_m(),
        stop_reason,
        unreachable_frontiers,
        planning_rounds: explorer.rounds(),
        reference_free_area_m2: truth.free_area_m2(),
        explored_over_time: samples,
        uav_safety_radius_m: uav_params.safety_radius_m,
        uav_start: [start_xy.x, start_xy.y],
        uav_goal: [uav_goal.x, uav_goal.y],
        uav_path_m,
        uav_min_clearance_m,
        uav_min_true_clearance_m: uav_true,
        uav_waypoints,
        uav_error,
        roadmap_nodes: nodes,
        roadmap_edges: edges,
        seconds: wall_clock.elapsed().as_secs_f64(),
    })
}

/// The buffered pose nearest in time.
fn nearest_pose(poses: &VecDeque<(Time, Pose3)>, t: Time) -> Option<Pose3> {
    poses
        .iter()
        .min_by_key(|(s, _)| s.ns.abs_diff(t.ns))
        .map(|(_, p)| *p)
}

/// The cell farthest (along 8-connected cells with at least `safety_m` of clearance) from `start`.
fn farthest_reachable(bf: &Brushfire, start: Point2<f64>, safety_m: f64) -> Option<Point2<f64>> {
    let frame = *bf.frame();
    let s = frame.cell_of(start)?;
    let mut dist = vec![f64::INFINITY; frame.len()];
    let mut open = std::collections::BinaryHeap::new();
    dist[s] = 0.0;
    open.push(std::cmp::Reverse((0u64, s)));
    let mut far = (0.0, s);
    while let Some(std::cmp::Reverse((k, c))) = open.pop() {
        if k != dist[c].to_bits() {
            continue;
        }
        if dist[c] > far.0 {
            far = (dist[c], c);
        }
        for (n, len) in frame.neighbours(c) {
            // A little more than the safety radius, so the goal is not on the edge.
            if bf.clearance_m(n) < safety_m + 0.1 {
                continue;
            }
            let d = dist[c] + len * frame.cell_m;
            if d < dist[n] {
                dist[n] = d;
                open.push(std::cmp::Reverse((d.to_bits(), n)));
            }
        }
    }
    Some(frame.center_in_map(far.1))
}

/// The building's truth on the map's grid.
struct Truth {
    frame: GridFrame,
    /// Free at the laser's height and connected to the start.
    reference_free: Vec<bool>,
    /// Obstacle cells beside a reference free cell: the walls the robot can see.
    reference_walls: Vec<bool>,
    /// Distance to the nearest true obstacle cell (any), metres.
    obstacle_distance_m: Vec<f32>,
    /// Distance to the nearest reference wall cell, metres.
    wall_distance_m: Vec<f32>,
}

struct WallDistances {
    /// Map wall cells farther than `WALL_TOLERANCE_M` from a true wall (cell indices).
    misplaced_map_walls: Vec<usize>,
    /// True wall cells farther than `WALL_TOLERANCE_M` from a map wall.
    missed_true_walls: Vec<usize>,
    map_to_truth_m: f64,
    truth_to_map_m: f64,
    all_occupied_m: f64,
    p95_m: f64,
}

impl Truth {
    fn new(indoor: &IndoorSite, frame: &GridFrame, z_m: f64, start: Point2<f64>) -> Truth {
        let origin = Point2::from(frame.map_from_grid.translation.vector);
        let (cols, rows) = (frame.cols, frame.rows);
        let occupied = indoor.occupied_cells(z_m, origin, frame.cell_m, cols, rows);
        let mut reference_free = vec![false; cols * rows];
        if let Some(s) = frame.cell_of(start).filter(|&s| !occupied[s]) {
            let mut stack = vec![s];
            reference_free[s] = true;
            while let Some(i) = stack.pop() {
                let (c, r) = frame.col_row(i);
                let next = [
                    (c + 1 < cols).then(|| i + 1),
                    (c > 0).then(|| i - 1),
                    (r + 1 < rows).then(|| i + cols),
                    (r > 0).then(|| i - cols),
                ];
                for j in next.into_iter().flatten() {
                    if !occupied[j] && !reference_free[j] {
                        reference_free[j] = true;
                        stack.push(j);
                    }
                }
            }
        }
        let reference_walls: Vec<bool> = (0..cols * rows)
            .map(|i| occupied[i] && frame.neighbours(i).any(|(j, _)| reference_free[j]))
            .collect();
        let obstacle_distance_m = distance_transform_m(cols, rows, frame.cell_m, |i| occupied[i]);
        let wall_distance_m =
            distance_transform_m(cols, rows, frame.cell_m, |i| reference_walls[i]);
        Truth {
            frame: *frame,
            reference_free,
            reference_walls,
            obstacle_distance_m,
            wall_distance_m,
        }
    }

    fn free_area_m2(&self) -> f64 {
        self.reference_free.iter().filter(|v| **v).count() as f64 * self.frame.cell_m.powi(2)
    }

    /// Share of the reference free cells the map holds as known free.
    fn explored_fraction(&self, grid: &OccupancyGrid) -> f64 {
        let (mut total, mut known) = (0usize, 0usize);
        for (i, &f) in self.reference_free.iter().enumerate() {
            if f {
                total += 1;
                known += usize::from(is_free(grid.data[i]));
            }
        }
        if total == 0 {
            0.0
        } else {
            known as f64 / total as f64
        }
    }

    /// Hausdorff distance between the map's walls and the reference walls, both as the
    /// occupied cells that border free space (cell centres; exact Euclidean distance transforms
    /// instead of a kd-tree). A wall is compared as seen from the room: range noise that lands a
    /// return behind the wall's face makes occupied cells inside the wall, which the map's own
    /// free space never borders; `all_occupied_m` keeps them, for comparison.
    fn wall_distances(&self, grid: &OccupancyGrid) -> WallDistances {
        let (cols, rows) = (self.frame.cols, self.frame.rows);
        let occupied: Vec<bool> = grid.data.iter().map(|&v| v >= OCCUPIED_PERCENT).collect();
        let free: Vec<bool> = grid.data.iter().map(|&v| is_free(v)).collect();
        let walls: Vec<bool> = (0..cols * rows)
            .map(|i| occupied[i] && self.frame.neighbours(i).any(|(j, _)| free[j]))
            .collect();
        let map_distance = distance_transform_m(cols, rows, self.frame.cell_m, |i| walls[i]);
        let mut all = Vec::new();
        let (mut misplaced_map_walls, mut missed_true_walls) = (Vec::new(), Vec::new());
        let (mut map_to_truth, mut truth_to_map, mut all_occupied) = (0.0f64, 0.0f64, 0.0f64);
        for i in 0..cols * rows {
            if occupied[i] {
                let d = f64::from(self.wall_distance_m[i]);
                all_occupied = all_occupied.max(d);
                if walls[i] {
                    if d > WALL_TOLERANCE_M {
                        misplaced_map_walls.push(i);
                    }
                    map_to_truth = map_to_truth.max(d);
                    all.push(d);
                }
            }
            if self.reference_walls[i] {
                let d = f64::from(map_distance[i]);
                if d > WALL_TOLERANCE_M {
                    missed_true_walls.push(i);
                }
                truth_to_map = truth_to_map.max(d);
                all.push(d);
            }
        }
        all.sort_by(f64::total_cmp);
        let p95_m = all
            .get(all.len() * 95 / 100)
            .copied()
            .unwrap_or(f64::INFINITY);
        WallDistances {
            misplaced_map_walls,
            missed_true_walls,
            map_to_truth_m: map_to_truth,
            truth_to_map_m: truth_to_map,
            all_occupied_m: all_occupied.max(truth_to_map),
            p95_m,
        }
    }

    /// The least distance from a polyline to a true obstacle cell, sampled every quarter cell.
    fn path_clearance_m(&self, points: &[Point2<f64>]) -> f64 {
        let step = self.frame.cell_m * 0.25;
        let mut least = f64::INFINITY;
        for w in points.windows(2) {
            let n = ((w[1] - w[0]).norm() / step).ceil().max(1.0) as usize;
            for k in 0..=n {
                let p = w[0] + (w[1] - w[0]) * (k as f64 / n as f64);
                let d = self
                    .frame
                    .cell_of(p)
                    .map_or(0.0, |i| f64::from(self.obstacle_distance_m[i]));
                least = least.min(d);
            }
        }
        least
    }
}

/// Prints one report per site (JSON: one object for one site, else an array and a summary).
pub fn print(reports: &[ExploreReport], json: bool) -> anyhow::Result<()> {
    if json {
        let value = if reports.len() == 1 {
            serde_json::to_value(&reports[0])?
        } else {
            serde_json::json!({ "sites": reports, "summary": summary(reports) })
        };
        println!("{}", serde_json::to_string_pretty(&value)?);
        return Ok(());
    }
    println!(
        "site  mapping    explored  hausdorff  collisions  duration  uav_path  uav_clearance  stop"
    );
    for r in reports {
        println!(
            "{:>4}  {:9}  {:>7.1}%  {:>7.3} m  {:>10}  {:>6.0} s  {:>6} m  {:>11} m  {}",
            r.site,
            r.mapping,
            100.0 * r.explored_fraction,
            r.hausdorff_m,
            r.collisions,
            r.duration_s,
            r.uav_path_m.map_or("-".into(), |v| format!("{v:.1}")),
            r.uav_min_clearance_m
                .map_or("-".into(), |v| format!("{v:.2}")),
            r.stop_reason,
        );
    }
    if reports.len() > 1 {
        println!("{}", serde_json::to_string_pretty(&summary(reports))?);
    }
    Ok(())
}

fn summary(reports: &[ExploreReport]) -> serde_json::Value {
    let n = reports.len().max(1) as f64;
    let min =
        |f: &dyn Fn(&ExploreReport) -> f64| reports.iter().map(f).fold(f64::INFINITY, f64::min);
    let max = |f: &dyn Fn(&ExploreReport) -> f64| reports.iter().map(f).fold(0.0, f64::max);
    serde_json::json!({
        "sites": reports.len(),
        "mean_explored_fraction": reports.iter().map(|r| r.explored_fraction).sum::<f64>() / n,
        "min_explored_fraction": min(&|r| r.explored_fraction),
        "max_hausdorff_m": max(&|r| r.hausdorff_m),
        "mean_hausdorff_m": reports.iter().map(|r| r.hausdorff_m).sum::<f64>() / n,
        "total_collisions": reports.iter().map(|r| r.collisions).sum::<u64>(),
        "min_uav_clearance_m": min(&|r| r.uav_min_clearance_m.unwrap_or(0.0)),
        "uav_failures": reports.iter().filter(|r| r.uav_error.is_some()).count(),
        "sites_meeting_bar": reports.iter().filter(|r| r.explored_fraction >= 0.95 && r.hausdorff_m <= WALL_TOLERANCE_M + 1e-6 && r.collisions == 0 && r.uav_min_clearance_m.is_some_and(|c| c >= r.uav_safety_radius_m)).count(),
    })
}
