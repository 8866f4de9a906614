//! One exploration run, stepped: the simulator in 0.1 s slices, scans into the mapper (with
//! Hector SLAM in the loop when asked), a planning round of the explorer every `REPLAN_S` or
//! when a goal is reached, the goal as waypoints to the base, a back-off along the robot's own
//! track after a collision; at the end, with SLAM, the map drawn again at the keyframe graph's
//! poses ([`super::slam_record`]), then the drone's path and the checks against the truth.
//!
//! Owns [`ExploreSession`] and [`ExploreView`] (what the workstation draws while it runs).
//! Does not own the sites, the CLI or the report's keys (the parent module does).

use std::collections::VecDeque;
use std::time::Instant;

use crate::map_picture::MapPicture;

use super::slam_record::SlamRecord;
use super::truth::{Truth, resampled};
use super::{ExploreReport, KeyframeGraphReport, Mapping, Sample};
use nalgebra::Point2;
use sitescan_core::metrics::trajectory::ate;
use sitescan_core::plan::brushfire::{Brushfire, Obstacles};
use sitescan_core::plan::explore::{
    Decision, ExploreParams, Explorer, LogOddsMapper, MapperParams,
};
use sitescan_core::plan::voronoi::{UavPathParams, uav_path};
use sitescan_core::sim::{
    DriftConfig, IndoorSite, RobotKind, RobotParams, Sequential, SimConfig, SimEvent, Simulation,
};
use sitescan_core::slam2d::scan_points::smoothed_ranges;
use sitescan_core::slam2d::{HectorSlam, SlamParams};
use sitescan_core::types::{
    LaserScan, OccupancyGrid, Pose2, Pose3, RobotCommand, Time, pose2_from_pose3,
};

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
/// Rounds in a row without a cell to stand on before giving up.
const MAX_STUCK: usize = 5;
/// How far a robot that hit something backs off along its own track before it plans again.
const BACK_OFF_M: f64 = 0.4;
/// The back-off gives up after this long (it may be blocked too).
const BACK_OFF_TIMEOUT_S: f64 = 5.0;

/// What an exploration in progress looks like: for the floor plan panel.
#[derive(Debug, Clone)]
pub struct ExploreView {
    /// What the map comes from, in words (the building and the mapping, or a file).
    pub source: String,
    /// Simulated seconds since the start.
    pub t_s: f64,
    pub grid: OccupancyGrid,
    /// Where the robot has been (map frame, one point per 0.1 s; once the SLAM map is redrawn,
    /// one per scan at its refined pose).
    pub walked_in_map: Vec<Point2<f64>>,
    pub map_from_robot: Pose2,
    /// Where the robot started (the drone takes off there).
    pub start_in_map: Point2<f64>,
    /// The frontier points the explorer keeps, and the one it is driving to.
    pub frontiers_in_map: Vec<Point2<f64>>,
    pub goal_frontier_in_map: Option<Point2<f64>>,
    /// Against the building's truth (the simulator knows it; a recording does not).
    pub explored_fraction: Option<f64>,
    pub collisions: Option<u64>,
    /// Why it stopped, once it has.
    pub stop_reason: Option<&'static str>,
}

/// One exploration in progress: the simulator on a building, the mapper and the explorer.
/// [`ExploreSession::advance`] runs one slice of simulated time; [`ExploreSession::finish`]
/// plans the drone's path and checks the map against the truth.
pub struct ExploreSession<'a> {
    seed: u64,
    sim: Simulation<'a>,
    body_from_laser: Pose3,
    start_xy: Point2<f64>,
    mapper: LogOddsMapper,
    explorer: Explorer,
    truth: Truth,
    /// Recent (stamp, true pose, odometry pose) of the body.
    poses: VecDeque<(Time, Pose3, Pose3)>,
    mapping: Mapping,
    slam: Option<HectorSlam>,
    /// The SLAM's last scan: `map_from_body` and the odometry pose then.
    last_slam: Option<(Pose2, Pose2)>,
    /// Per scan: the pose the map used and the true one (for the ATE).
    trajectory: Vec<(Pose2, Pose2)>,
    /// The SLAM's scans and keyframes, for the map drawn again at the end.
    record: Option<SlamRecord>,
    /// What the keyframe graph did, once it refined the map ([`Self::refine_map`]).
    keyframe_graph: Option<KeyframeGraphReport>,
    collisions: u64,
    goal_frontier: Option<Point2<f64>>,
    /// Backing off along its own track after a collision, until this time at most.
    backing_off_until_s: Option<f64>,
    next_plan_s: f64,
    next_record_s: f64,
    stuck: usize,
    samples: Vec<Sample>,
    walked_in_map: Vec<Point2<f64>>,
    unreachable_frontiers: usize,
    stop_reason: Option<&'static str>,
    max_duration_s: f64,
    wall_clock: Instant,
}

impl<'a> ExploreSession<'a> {
    pub fn new(
        indoor: &'a IndoorSite,
        seed: u64,
        max_duration_s: f64,
        mapping: Mapping,
    ) -> ExploreSession<'a> {
        let params = RobotParams::ugv();
        let body_from_laser = params.body_from_lidar;
        let laser_height_m = params.body_height_m + body_from_laser.translation.z;
        // The odometry drifts as a wheel odometry does; exact, it would hand the SLAM the answer.
        let sim_config = SimConfig {
            drift: Some(DriftConfig::wheel_odometry()),
            ..SimConfig::new(RobotKind::Ugv, seed)
        };
        let sim = Simulation::new(&indoor.site, sim_config);
        let start_xy = Point2::from(indoor.site.start_pose().translation.vector);
        let mapper = LogOddsMapper::new(start_xy, MapperParams::default());
        let truth = Truth::new(indoor, mapper.frame(), laser_height_m, start_xy);
        let slam = (mapping == Mapping::Hector).then(|| {
            let mut slam = HectorSlam::new(SlamParams::default());
            slam.set_robot_from_laser(pose2_from_pose3(&body_from_laser));
            slam
        });
        ExploreSession {
            mapping,
            slam,
            last_slam: None,
            trajectory: Vec::new(),
            record: (mapping == Mapping::Hector)
                .then(|| SlamRecord::new(pose2_from_pose3(&body_from_laser))),
            keyframe_graph: None,
            seed,
            sim,
            body_from_laser,
            start_xy,
            mapper,
            explorer: Explorer::new(ExploreParams::default(), seed),
            truth,
            poses: VecDeque::new(),
            collisions: 0,
            goal_frontier: None,
            backing_off_until_s: None,
            next_plan_s: INITIAL_SCAN_S,
            next_record_s: 0.0,
            stuck: 0,
            samples: Vec::new(),
            walked_in_map: vec![start_xy],
            unreachable_frontiers: 0,
            stop_reason: None,
            max_duration_s,
            wall_clock: Instant::now(),
        }
    }

    /// Simulated seconds since the start.
    pub fn elapsed_s(&self) -> f64 {
        self.sim.elapsed_s()
    }

    /// Runs one slice (scans into the map, a planning round when due); false once stopped.
    pub fn advance(&mut self) -> bool {
        if self.stop_reason.is_some() {
            return false;
        }
        let (mut arrived, mut collided) = (false, false);
        for event in self.sim.advance(SLICE_S, &Sequential) {
            match event {
                SimEvent::Pose {
                    stamp,
                    world_from_body,
                    odom_from_body,
                } => self
                    .poses
                    .push_back((stamp, world_from_body, odom_from_body)),
                SimEvent::Scan { scan, .. } => self.insert(&scan),
                SimEvent::Collision { .. } => {
                    self.collisions += 1;
                    collided = true;
                }
                SimEvent::CommandDone { .. } => arrived = true,
                _ => {}
            }
        }
        let here = self.map_from_body().translation.vector;
        self.walked_in_map.push(Point2::from(here));
        while self.poses.len() > 400 {
            self.poses.pop_front();
        }
        let t = self.sim.elapsed_s();
        if t >= self.next_record_s {
            let grid = self.mapper.grid(self.sim.time(), "map");
            self.samples.push(Sample {
                t_s: t,
                free_area_m2: self.mapper.free_area_m2(),
                explored_fraction: self.truth.explored_fraction(&grid),
            });
            self.next_record_s += RECORD_S;
        }
        if t >= self.max_duration_s {
            return self.stop("time_limit");
        }
        if collided {
            if self.backing_off_until_s.take().is_none() {
                self.back_off(t);
                return true;
            }
            // Blocked on the way back too: backing off again would retrace the way to the
            // first obstacle, so plan from here.
            self.next_plan_s = t;
        }
        if let Some(until_s) = self.backing_off_until_s {
            if !arrived && t < until_s {
                return true;
            }
            // Backed off (or gave up trying): plan afresh from here; the frontier was not
            // reached.
            self.backing_off_until_s = None;
            arrived = false;
        }
        if !(arrived || t >= self.next_plan_s) {
            return true;
        }
        if arrived && let Some(f) = self.goal_frontier.take() {
            self.explorer.reached(f);
        }
        self.next_plan_s = t + REPLAN_S;
        let grid = self.mapper.planning_grid(self.sim.time(), "map");
        let robot = self.map_from_body();
        match self.explorer.plan(&grid, &robot) {
            Decision::Goal(goal) => {
                self.stuck = 0;
                self.goal_frontier = Some(goal.frontier_in_map);
                // The base tracks the map-frame path with the map's idea of where it is: in
                // the world that is the path moved by the localisation's error.
                let world_from_map = self.sim.robot().planar_pose() * robot.inverse();
                self.sim.command(&RobotCommand::FollowWaypoints {
                    waypoints_m: goal
                        .waypoints_in_map
                        .iter()
                        .map(|p| world_from_map * p)
                        .collect(),
                    speed_mps: Some(SPEED_MPS),
                });
            }
            Decision::Done { unreachable } => {
                self.unreachable_frontiers = unreachable;
                return self.stop("no_reachable_frontier");
            }
            Decision::Stuck => {
                self.stuck += 1;
                if self.stuck >= MAX_STUCK {
                    return self.stop("stuck");
                }
            }
        }
        true
    }

    /// After a collision the robot stands blocked against the obstacle, where every new path
    /// would start: it first goes back along its own track (free, it came that way) by
    /// [`BACK_OFF_M`], then plans again.
    fn back_off(&mut self, t: f64) {
        let here = self.map_from_body();
        let mut previous = Point2::from(here.translation.vector);
        let (mut to, mut along_m) = (None, 0.0);
        for p in self.walked_in_map.iter().rev() {
            along_m += (p - previous).norm();
            previous = *p;
            to = Some(*p);
            if along_m >= BACK_OFF_M {
                break;
            }
        }
        let Some(to) = to.filter(|_| along_m > 0.05) else {
            return;
        };
        let world_from_map = self.sim.robot().planar_pose() * here.inverse();
        self.sim.command(&RobotCommand::FollowWaypoints {
            waypoints_m: vec![world_from_map * to],
            speed_mps: Some(0.5 * SPEED_MPS),
        });
        self.backing_off_until_s = Some(t + BACK_OFF_TIMEOUT_S);
        self.goal_frontier = None;
    }

    /// One scan into the map: at the true poses, or at the SLAM's pose of the scan moved along
    /// the odometry within it (the laser turns for 0.18 s while the robot drives).
    fn insert(&mut self, scan: &LaserScan) {
        let body_from_laser = pose2_from_pose3(&self.body_from_laser);
        let (poses, sim) = (&self.poses, &self.sim);
        let at = |s: f64| {
            let t = scan.stamp + std::time::Duration::from_secs_f64(s.max(0.0));
            nearest_pose(poses, t).unwrap_or_else(|| {
                let b = sim.robot().world_from_body();
                (b, b)
            })
        };
        let truth0 = pose2_from_pose3(&at(0.0).0);
        match &mut self.slam {
            None => {
                self.mapper
                    .insert(scan, |s| pose2_from_pose3(&at(s).0) * body_from_laser);
                self.trajectory.push((truth0, truth0));
            }
            Some(slam) => {
                // The A1's range noise is 1 % of the range; matched raw, the SLAM's trajectory
                // came out 1 % too small (see `smoothed_ranges`). The map takes the same ranges.
                let scan = &smoothed_ranges(scan);
                let odom0 = pose2_from_pose3(&at(0.0).1);
                let map_from_body = slam.update_deskewed(scan, |s| pose2_from_pose3(&at(s).1));
                let odom0_inv = odom0.inverse();
                self.mapper.insert(scan, |s| {
                    map_from_body * odom0_inv * pose2_from_pose3(&at(s).1) * body_from_laser
                });
                if let Some(record) = &mut self.record {
                    record.add(scan, map_from_body, slam.params(), |s| {
                        odom0_inv * pose2_from_pose3(&at(s).1)
                    });
                }
                self.last_slam = Some((map_from_body, odom0));
                self.trajectory.push((map_from_body, truth0));
            }
        }
    }

    /// Where the map thinks the body is now: the true pose, or the SLAM's last pose moved
    /// along the odometry since.
    pub fn map_from_body(&self) -> Pose2 {
        match (self.mapping, self.last_slam, self.poses.back()) {
            (Mapping::Hector, Some((map_from_body, odom)), Some((_, _, odom_now))) => {
                map_from_body * odom.inverse() * pose2_from_pose3(odom_now)
            }
            (Mapping::Hector, _, _) => Pose2::translation(self.start_xy.x, self.start_xy.y),
            (Mapping::TruePose, _, _) => self.sim.robot().planar_pose(),
        }
    }

    fn stop(&mut self, reason: &'static str) -> bool {
        self.stop_reason = Some(reason);
        self.sim.command(&RobotCommand::Stop);
        false
    }

    /// The map, the path and the explorer's frontiers as they are now.
    pub fn view(&self) -> ExploreView {
        let grid = self.mapper.grid(self.sim.time(), "map");
        let mapping = match self.mapping {
            Mapping::TruePose => "mapped from the true poses",
            Mapping::Hector if self.keyframe_graph.is_some() => {
                "Hector SLAM, refined by its keyframe graph"
            }
            Mapping::Hector => "Hector SLAM",
        };
        ExploreView {
            source: format!("simulated building {}, {mapping}", self.seed),
            t_s: self.sim.elapsed_s(),
            explored_fraction: Some(self.truth.explored_fraction(&grid)),
            grid,
            walked_in_map: self.walked_in_map.clone(),
            map_from_robot: self.map_from_body(),
            start_in_map: self.start_xy,
            frontiers_in_map: self.explorer.frontier_points().copied().collect(),
            goal_frontier_in_map: self.goal_frontier,
            collisions: Some(self.collisions),
            stop_reason: self.stop_reason,
        }
    }

    /// Once stopped, with SLAM: the keyframe graph refines HectorSlam's trajectory and the map
    /// is drawn again at its poses (`sitescan_core::slam2d::keyframes`); the view, the drone's
    /// path and the checks use that map from then on. Does nothing before the stop, without
    /// SLAM, or a second time.
    pub fn refine_map(&mut self) {
        if self.stop_reason.is_none() {
            return;
        }
        let Some(record) = self.record.take() else {
            return;
        };
        let (front_end, reference): (Vec<Pose2>, Vec<Pose2>) =
            self.trajectory.iter().copied().unzip();
        let redrawn = record.redrawn(self.start_xy, self.mapper.params().clone());
        self.mapper = redrawn.mapper;
        for ((estimate, _), refined) in self.trajectory.iter_mut().zip(&redrawn.map_from_body) {
            *estimate = *refined;
        }
        if let (Some((pose, _)), Some(last)) = (&mut self.last_slam, redrawn.map_from_body.last()) {
            *pose = *last;
        }
        self.walked_in_map = std::iter::once(self.start_xy)
            .chain(
                redrawn
                    .map_from_body
                    .iter()
                    .map(|p| Point2::from(p.translation.vector)),
            )
            .collect();
        self.keyframe_graph = Some(KeyframeGraphReport {
            keyframes: record.keyframes(),
            matches: redrawn.refined.matches,
            rejected: redrawn.refined.rejected,
            front_end_ate_rmse_m: ate(&front_end, &reference).map(|a| a.rmse_m),
        });
    }

    /// Stops (if it has not), plans the drone's path from the start to the farthest place it
    /// can reach, checks the map against the truth and draws the optional picture.
    pub fn finish(mut self, map_png: Option<&std::path::Path>) -> anyhow::Result<ExploreReport> {
        if self.stop_reason.is_none() {
            self.stop("stopped");
        }
        self.refine_map();
        let (sim, truth, start_xy) = (&self.sim, &self.truth, self.start_xy);
        let grid = self.mapper.grid(sim.time(), "map");
        // A SLAM map's frame is its own: it is compared with the truth after the rigid
        // alignment of its trajectory to the true one (the ATE's), as slam2d compares maps.
        let (estimate, reference): (Vec<Pose2>, Vec<Pose2>) =
            self.trajectory.iter().copied().unzip();
        let alignment = match self.mapping {
            Mapping::TruePose => None,
            Mapping::Hector => ate(&estimate, &reference),
        };
        let truth_from_map = alignment.map_or_else(Pose2::identity, |a| a.reference_from_estimate);
        let aligned = resampled(&grid, &truth.frame, &truth_from_map);
        let explored_fraction = truth.explored_fraction(&aligned);
        let mut samples = std::mem::take(&mut self.samples);
        samples.push(Sample {
            t_s: sim.elapsed_s(),
            free_area_m2: self.mapper.free_area_m2(),
            explored_fraction,
        });
        let walls = truth.wall_distances(&grid, &truth_from_map);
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
                    Some(
                        truth.path_clearance_m(
                            &p.waypoints_in_map
                                .iter()
                                .map(|q| truth_from_map * q)
                                .collect::<Vec<_>>(),
                        ),
                    ),
                    p.waypoints_in_map.iter().map(|q| [q.x, q.y]).collect(),
                    None,
                    p.roadmap.nodes.len(),
                    p.roadmap.edges.len(),
                ),
                Err(e) => (None, None, None, Vec::new(), Some(e.to_string()), 0, 0),
            };
        if let Some(out) = map_png {
            // In the truth's frame, where the marks are.
            let in_truth = |points: &[Point2<f64>]| -> Vec<Point2<f64>> {
                points.iter().map(|q| truth_from_map * q).collect()
            };
            let mut picture = MapPicture::new(&aligned)?;
            picture.polyline(&in_truth(&self.walked_in_map), [40, 90, 220]);
            if let Ok(p) = &uav {
                picture.polyline(&in_truth(&p.waypoints_in_map), [20, 170, 60]);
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
            site: self.seed,
            mapping: self.mapping.name(),
            explored_fraction,
            hausdorff_m: walls.map_to_truth_m.max(walls.truth_to_map_m),
            hausdorff_map_to_truth_m: walls.map_to_truth_m,
            hausdorff_truth_to_map_m: walls.truth_to_map_m,
            hausdorff_truth_to_map_faces_m: walls.truth_to_map_faces_m,
            hausdorff_all_occupied_m: walls.all_occupied_m,
            wall_distance_p95_m: walls.p95_m,
            ate_rmse_m: alignment.map(|a| a.rmse_m),
            keyframe_graph: self.keyframe_graph.take(),
            duration_s: sim.elapsed_s(),
            collisions: self.collisions,
            walked_m: sim.walked_m(),
            stop_reason: self.stop_reason.unwrap_or("stopped"),
            unreachable_frontiers: self.unreachable_frontiers,
            planning_rounds: self.explorer.rounds(),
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
            seconds: self.wall_clock.elapsed().as_secs_f64(),
        })
    }
}

/// The buffered pose nearest in time.
fn nearest_pose(poses: &VecDeque<(Time, Pose3, Pose3)>, t: Time) -> Option<(Pose3, Pose3)> {
    poses
        .iter()
        .min_by_key(|(s, _, _)| s.ns.abs_diff(t.ns))
        .map(|(_, world, odom)| (*world, *odom))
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

#[cfg(test)]
mod tests {
    use sitescan_core::sim::IndoorConfig;

    use super::*;

    /// A robot that hit something goes back along its own track by [`BACK_OFF_M`] and then
    /// plans again, rather than starting every new path against the obstacle (site 19 with
    /// SLAM on a 3-level map, a variant tried and not kept, pushed against an obstacle 572
    /// times in 1038 s that way; with the back-off it ends in 237 s after one collision).
    #[test]
    fn after_a_collision_the_robot_backs_off_along_its_track_then_plans_again() {
        let indoor = IndoorSite::generate(1, &IndoorConfig::small()).expect("a building");
        let mut session = ExploreSession::new(&indoor, 1, 600.0, Mapping::TruePose);
        while session.sim.walked_m() < 2.0 {
            assert!(session.advance(), "stopped before walking 2 m");
        }
        let track = session.walked_in_map.clone();
        let here = session.map_from_body().translation.vector;
        session.back_off(session.elapsed_s());
        let until_s = session.backing_off_until_s.expect("backing off");
        assert_eq!(session.goal_frontier, None, "the old goal is dropped");
        // The target: the first point of the track 0.4 m back along it.
        let mut along_m = 0.0;
        let mut previous = Point2::from(here);
        let mut target = previous;
        for p in track.iter().rev() {
            along_m += (p - previous).norm();
            previous = *p;
            target = *p;
            if along_m >= BACK_OFF_M {
                break;
            }
        }
        assert!(along_m >= BACK_OFF_M, "track only {along_m} m long");
        let mut closest_m = f64::INFINITY;
        while session.backing_off_until_s.is_some() {
            assert!(session.elapsed_s() <= until_s + SLICE_S, "never ended");
            assert!(session.advance(), "stopped while backing off");
            let at = session.map_from_body().translation.vector;
            closest_m = closest_m.min((at - target.coords).norm());
        }
        assert!(closest_m < 0.05, "came within {closest_m} m of the target");
        assert!(
            session.elapsed_s() < until_s,
            "the back-off timed out instead of arriving"
        );
        // Planning resumes: within a couple of rounds the robot heads for a frontier again.
        let resumed_s = session.elapsed_s();
        while session.goal_frontier.is_none() {
            assert!(session.advance(), "stopped after backing off");
            assert!(
                session.elapsed_s() < resumed_s + 3.0 * REPLAN_S,
                "no new goal"
            );
        }
    }
}
