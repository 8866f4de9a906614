//! The state machine of seed 0, Fig. 6, run by [`Mission::tick`]: nothing known -> scanning
//! motion, then explore; scaffolds known -> tour over their viewpoints, approach, scan, mark
//! scanned, next; done when every scaffold to visit in the ROI is scanned.
//!
//! Owns the autonomy's transitions (and the teleop dead-man, checked on each tick). Choosing
//! the next target, in order: the operator's goal; the initial scanning motion when nothing is
//! known yet; with `survey_first`, the nearest frontier until, once, none is left (the region
//! is mapped before the tour is planned over it); a frontier near the robot when a walk over
//! frontiers first makes a clearly shorter plan than leaving them for later (planned order
//! only; `planning`); the first viewpoint of the
//! tour (over the viewpoints of [`crate::plan::scan_points`] not scanned yet, a near first leg,
//! the current target kept unless a tour is clearly shorter: `planning`); the nearest frontier; else
//! `Done` (or `Idle` while detected scaffolds wait for approval). A route is planned again
//! when the map shows it blocked ([`crate::plan::first_blocked`]), when scaffolds appear or
//! change status, and on `Replan`; the way to a frontier ends early once the sweeps on it saw
//! the ground behind the frontier. A robot standing where the grid says it may not steps out
//! without turning before it follows a route.

use nalgebra::Point2;

use super::planning::{self, Route, Target};

/// The robot has made progress once it is this far from where it last did. 0.3 m: more than
/// the gait's sway and a turn on the spot, less than a second of walking.
const PROGRESS_M: f64 = 0.3;
/// Speed of a step out of a cell the robot may not stand on, sideways or backwards. 0.3 m/s:
/// the way out is at most a metre, and slow enough to stop on the next tick.
const STEP_OUT_MPS: f64 = 0.3;
use super::{Decision, Event, Mission, MissionState, Tick, ViewpointRef};
use crate::plan::PlanError;
use crate::scaffold::Status;
use crate::types::{RobotCommand, Time, Twist};

impl Mission {
    /// Advances the mission to `now`: the robot commands to send and the events.
    pub fn tick(&mut self, now: Time) -> Tick {
        self.now = self.now.max(now);
        let mut out = Tick::default();
        match self.state {
            MissionState::Stopped | MissionState::Paused => {}
            MissionState::Teleop => self.deadman(now, &mut out),
            _ => self.autonomy(now, &mut out),
        }
        out
    }

    /// Stops the robot once when no twist came for the dead-man time.
    fn deadman(&mut self, now: Time, out: &mut Tick) {
        let limit_ns = (self.config.deadman_s * 1e9) as i64;
        let fire = self
            .teleop
            .as_ref()
            .is_some_and(|t| !t.stopped && now - t.last_twist_at >= limit_ns);
        if fire {
            if let Some(t) = self.teleop.as_mut() {
                t.stopped = true;
            }
            self.issue(RobotCommand::Stop, out);
        }
    }

    fn autonomy(&mut self, now: Time, out: &mut Tick) {
        let Some(robot) = self.position() else {
            return;
        };
        let version = self.map.version();
        match self.state {
            MissionState::Idle => {
                if self.replan.is_some() || self.failed_at_version != Some(version) {
                    let reason = self.replan.take().unwrap_or_else(|| "start".into());
                    self.choose_next(robot, &reason, out);
                }
            }
            MissionState::Done => {
                if let Some(reason) = self.replan.take() {
                    self.choose_next(robot, &reason, out);
                }
            }
            MissionState::InitialScan => {
                if self.scan_over(now) {
                    self.initial_scan_done = true;
                    self.choose_next(robot, "scanning motion done", out);
                }
            }
            MissionState::Scanning { viewpoint } => {
                let rejected = self
                    .registry
                    .get(viewpoint.scaffold_id)
                    .is_none_or(|s| s.status == Status::Rejected);
                if rejected {
                    self.choose_next(robot, "scaffold rejected during its scan", out);
                } else if self.scan_over(now) {
                    self.finish_scan(&viewpoint, out);
                    self.choose_next(robot, "scan done", out);
                }
            }
            MissionState::Approaching { .. }
            | MissionState::Exploring { .. }
            | MissionState::GoingToGoal { .. } => self.walking(robot, now, out),
            MissionState::Teleop | MissionState::Paused | MissionState::Stopped => {}
        }
    }

    fn scan_over(&self, now: Time) -> bool {
        let duration_ns = (self.config.scan_duration_s * 1e9) as i64;
        self.scan_started.is_none_or(|t| now - t >= duration_ns)
    }

    /// On the way: arrived, told to replan, or blocked by new map data?
    fn walking(&mut self, robot: Point2<f64>, now: Time, out: &mut Tick) {
        if let Some(reason) = self.replan.take() {
            self.choose_next(robot, &reason, out);
            return;
        }
        let Some(route) = self.route.clone() else {
            self.choose_next(robot, "no route", out);
            return;
        };
        let goal = route.target.position();
        if (goal - robot).norm() <= self.config.arrival_tolerance_m {
            self.arrived(robot, &route, now, out);
            return;
        }
        if route.stepping_out && self.stepped_out(robot, &route.path_in_map) {
            self.follow(&route.path_in_map, out);
            if let Some(r) = self.route.as_mut() {
                r.stepping_out = false;
            }
        }
        let stall_ns = (self.config.stall_timeout_s * 1e9) as i64;
        match self.progress {
            Some((since, at, towards))
                if (robot - at).norm() < PROGRESS_M
                    && (towards - goal).norm() <= planning::SAME_VIEWPOINT_M =>
            {
                if now - since >= stall_ns {
                    self.stalled(robot, goal, &route.target, out);
                    return;
                }
            }
            _ => self.progress = Some((now, robot, goal)),
        }
        // The walking check rebuilds the grid at most once per `blocked_check_period_s`: a
        // rebuild reads the whole map, and the map changes with every sweep.
        let period_ns = (self.config.blocked_check_period_s * 1e9) as i64;
        let stale = self
            .grid
            .as_ref()
            .is_none_or(|g| g.map_version() != self.map.version())
            && self.grid_built_at.is_none_or(|t| now - t >= period_ns);
        if !stale || self.ensure_grid(robot).is_err() {
            return;
        }
        if let Some(cell) = self.route_blocked(robot) {
            let reason = format!("path blocked at ({:.2}, {:.2}) m", cell.x, cell.y);
            self.choose_next(robot, &reason, out);
        } else if let Target::Frontier(f) = route.target
            && !self.frontier_open(f)
        {
            self.explored.push(f);
            let reason = format!("frontier at ({:.1}, {:.1}) m seen on the way", f.x, f.y);
            self.choose_next(robot, &reason, out);
        }
    }

    /// No progress towards `goal` for the stall time (the base refused to move on, or keeps
    /// missing the target): plan again, and after `stall_retries` more stalls on the same
    /// target give it up (a viewpoint is skipped, a frontier counts as explored, a goal is
    /// dropped), so the mission goes on instead of waiting forever.
    fn stalled(&mut self, robot: Point2<f64>, goal: Point2<f64>, target: &Target, out: &mut Tick) {
        self.progress = None;
        let count = match self
            .stalls
            .iter_mut()
            .find(|(p, _)| (*p - goal).norm() <= planning::SAME_VIEWPOINT_M)
        {
            Some((_, n)) => {
                *n += 1;
                *n
            }
            None => {
                self.stalls.push((goal, 1));
                1
            }
        };
        let secs = self.config.stall_timeout_s;
        let mut reason = format!(
            "no progress for {secs:.0} s towards ({:.2}, {:.2}) m",
            goal.x, goal.y
        );
        if count > self.config.stall_retries {
            match target {
                Target::Viewpoint(v) => {
                    self.skipped.push((v.scaffold_id, v.position_in_map));
                    reason.push_str(&format!(
                        "; viewpoint of scaffold {} given up",
                        v.scaffold_id
                    ));
                }
                Target::Frontier(f) => {
                    self.explored.push(*f);
                    reason.push_str("; frontier given up");
                }
                Target::Goal(_) => {
                    self.goal = None;
                    reason.push_str("; operator goal given up");
                }
            }
        }
        self.choose_next(robot, &reason, out);
    }

    fn arrived(&mut self, robot: Point2<f64>, route: &Route, now: Time, out: &mut Tick) {
        match &route.target {
            Target::Viewpoint(v) => {
                self.route = None;
                self.scan_started = Some(now);
                self.issue(
                    RobotCommand::ScanMotion {
                        duration_s: self.config.scan_duration_s,
                    },
                    out,
                );
                let viewpoint = ViewpointRef::of(v);
                self.set_state(
                    MissionState::Scanning { viewpoint },
                    format!("at a viewpoint of scaffold {}", v.scaffold_id),
                    &mut out.events,
                );
            }
            Target::Goal(_) => {
                self.goal = None;
                self.choose_next(robot, "goal reached", out);
            }
            Target::Frontier(f) => {
                self.explored.push(*f);
                self.choose_next(robot, "frontier reached", out);
            }
        }
    }

    /// Records a viewpoint as scanned, and each scaffold all of whose viewpoints are now
    /// scanned (its own, or another's nearby scan covered them).
    fn finish_scan(&mut self, v: &ViewpointRef, out: &mut Tick) {
        self.scan_started = None;
        self.scanned_at.push((v.scaffold_id, v.position_in_map()));
        let mut ids: Vec<u32> = self.planned.iter().map(|p| p.scaffold_id).collect();
        ids.sort_unstable();
        ids.dedup();
        // The scanned scaffold first, then any other this scan finished.
        ids.sort_by_key(|&id| id != v.scaffold_id);
        for id in ids {
            let all_done = self
                .planned
                .iter()
                .filter(|p| p.scaffold_id == id)
                .all(|p| self.viewpoint_done(p));
            let to_visit = self.registry.get(id).is_some_and(|s| self.to_visit(s));
            if !all_done || !to_visit {
                continue;
            }
            if let Ok(change) = self.registry.mark_scanned(id)
                && change.from != change.to
            {
                out.events.push(Event::ScaffoldStatus(change));
                self.decide(
                    &mut out.events,
                    Decision::ScaffoldStatus {
                        scaffold: change.id,
                        from: Some(change.from),
                        to: change.to,
                    },
                );
            }
        }
    }

    /// Picks the next target (see the module doc) and sends the robot there.
    fn choose_next(&mut self, robot: Point2<f64>, reason: &str, out: &mut Tick) {
        self.replan = None;
        let heading_to = match self.route.take().map(|r| r.target) {
            Some(Target::Viewpoint(v)) => Some(v),
            _ => None,
        };
        if let Err(e) = self.try_choose_next(robot, reason, heading_to.as_ref(), out) {
            self.failed_at_version = Some(self.map.version());
            self.stop_into(
                MissionState::Idle,
                format!("{reason}; cannot plan: {e}"),
                out,
            );
        }
    }

    fn try_choose_next(
        &mut self,
        robot: Point2<f64>,
        reason: &str,
        heading_to: Option<&crate::plan::Viewpoint>,
        out: &mut Tick,
    ) -> Result<(), PlanError> {
        if let Some((goal, _yaw)) = self.goal {
            self.ensure_grid(robot)?;
            let path = self.path_from_robot(robot, goal)?;
            let state = MissionState::GoingToGoal {
                x_m: goal.x,
                y_m: goal.y,
            };
            self.start_route(Target::Goal(goal), path, state, reason, out);
            return Ok(());
        }
        if !self.initial_scan_done && self.registry.scaffolds().is_empty() {
            self.scan_started = Some(self.now);
            let duration_s = self.config.scan_duration_s;
            self.issue(RobotCommand::ScanMotion { duration_s }, out);
            let why = format!("{reason}; nothing known: scanning motion");
            self.set_state(MissionState::InitialScan, why, &mut out.events);
            return Ok(());
        }
        self.ensure_grid(robot)?;
        let origin = self.plan_origin(robot);
        if self.config.survey_first && !self.survey_done {
            if self.explore(
                robot,
                origin,
                &format!("{reason}; surveying the region first"),
                out,
            )? {
                return Ok(());
            }
            self.survey_done = true;
        }
        let plan = self.tour_plan(origin, heading_to)?;
        self.planned = plan.all;
        if let Some(f) = plan.frontier_first {
            match self.path_from_robot(robot, f) {
                Ok(path) => {
                    let state = MissionState::Exploring { x_m: f.x, y_m: f.y };
                    let why = format!(
                        "{reason}; frontier at ({:.1}, {:.1}) m first: cheaper now than later in the tour",
                        f.x, f.y
                    );
                    self.start_route(Target::Frontier(f), path, state, &why, out);
                    return Ok(());
                }
                Err(_) => self.explored.push(f),
            }
        }
        if let Some(first) = plan.tour.first().copied() {
            let path = self.path_from_robot(robot, first.position_in_map)?;
            out.events.push(Event::PlanUpdated {
                tour: plan.tour.clone(),
                uncovered: plan.uncovered,
                path_in_map: path.clone(),
            });
            self.decide(
                &mut out.events,
                Decision::Plan {
                    tour: plan.tour.iter().map(ViewpointRef::of).collect(),
                    path_in_map: path.clone(),
                    tour_length_m: plan.tour_length_m,
                },
            );
            let viewpoint = ViewpointRef::of(&first);
            let why = format!("{reason}; next: scaffold {}", first.scaffold_id);
            let state = MissionState::Approaching { viewpoint };
            self.start_route(Target::Viewpoint(first), path, state, &why, out);
            return Ok(());
        }
        if self.explore(robot, origin, &format!("{reason}; exploring"), out)? {
            return Ok(());
        }
        let waiting: Vec<u32> = self
            .registry
            .scaffolds()
            .iter()
            .filter(|s| s.status == Status::Detected && !self.config.visit_unapproved)
            .map(|s| s.id)
            .collect();
        if !waiting.is_empty() {
            let why = format!("{reason}; waiting for approval of scaffolds {waiting:?}");
            self.failed_at_version = Some(self.map.version());
            self.stop_into(MissionState::Idle, why, out);
            return Ok(());
        }
        let unreached: Vec<u32> = self
            .registry
            .scaffolds()
            .iter()
            .filter(|s| self.to_visit(s))
            .map(|s| s.id)
            .collect();
        let why = if unreached.is_empty() {
            format!("{reason}; every scaffold to visit is scanned")
        } else {
            format!("{reason}; no place to scan scaffolds {unreached:?} from")
        };
        self.stop_into(MissionState::Done, why, out);
        Ok(())
    }

    /// Sends the robot to the nearest frontier it has a path to; false when none is left.
    fn explore(
        &mut self,
        robot: Point2<f64>,
        origin: Point2<f64>,
        why: &str,
        out: &mut Tick,
    ) -> Result<bool, PlanError> {
        while let Some(f) = self.frontier(origin)? {
            match self.path_from_robot(robot, f) {
                Ok(path) => {
                    let state = MissionState::Exploring { x_m: f.x, y_m: f.y };
                    self.start_route(Target::Frontier(f), path, state, why, out);
                    return Ok(true);
                }
                Err(_) => self.explored.push(f),
            }
        }
        Ok(false)
    }

    fn start_route(
        &mut self,
        target: Target,
        path_in_map: Vec<Point2<f64>>,
        state: MissionState,
        reason: &str,
        out: &mut Tick,
    ) {
        let step_out = self.step_out_twist(&path_in_map);
        let stepping_out = step_out.is_some();
        match step_out {
            Some(twist) => self.issue(RobotCommand::Velocity(twist), out),
            None => self.follow(&path_in_map, out),
        }
        let goal = target.position();
        self.route = Some(Route {
            target,
            path_in_map,
            stepping_out,
        });
        let same_target = self
            .progress
            .is_some_and(|(_, _, towards)| (towards - goal).norm() <= planning::SAME_VIEWPOINT_M);
        if !same_target {
            self.progress = self.position().map(|p| (self.now, p, goal));
        }
        self.set_state(state, reason, &mut out.events);
    }

    /// Sends the robot along `path_in_map` (its first point is where the robot stands).
    fn follow(&self, path_in_map: &[Point2<f64>], out: &mut Tick) {
        let waypoints_m = match path_in_map.len() {
            0 | 1 => path_in_map.to_vec(),
            _ => path_in_map[1..].to_vec(),
        };
        self.issue(
            RobotCommand::FollowWaypoints {
                waypoints_m,
                speed_mps: None,
            },
            out,
        );
    }

    /// When the robot stands where the grid says it may not (nearer something than its
    /// radius) and the path first steps out to a cell where it may: the body twist that walks
    /// it there without turning. A turn on the spot there swings the body's corners (0.38 m
    /// from its centre) into what stands nearer than that: on site 14 the dog, left 0.33 m from
    /// a container's corner, hit it again at every turn it was sent to make for 80 s.
    fn step_out_twist(&self, path_in_map: &[Point2<f64>]) -> Option<Twist> {
        let (grid, pose) = (self.grid.as_ref()?, self.pose?);
        let (&from, &to) = (path_in_map.first()?, path_in_map.get(1)?);
        if grid.traversable_at(from) || !grid.traversable_at(to) {
            return None;
        }
        let to_in_robot = pose.inverse() * to;
        let along = to_in_robot.coords;
        let distance_m = along.norm();
        if distance_m < 1e-6 || distance_m > planning::ESCAPE_RADIUS_M + grid.cell_m() {
            return None;
        }
        let v = along * (STEP_OUT_MPS / distance_m);
        Some(Twist::planar(v.x, v.y, 0.0))
    }

    /// Whether a step out (see [`Self::step_out_twist`]) is over: the robot stands where it
    /// may, or it walked as far as the step.
    fn stepped_out(&self, robot: Point2<f64>, path_in_map: &[Point2<f64>]) -> bool {
        let (Some(&from), Some(&to)) = (path_in_map.first(), path_in_map.get(1)) else {
            return true;
        };
        self.grid.as_ref().is_none_or(|g| g.traversable_at(robot))
            || (robot - from).norm() >= (to - from).norm()
    }

    /// Stops the robot (when it was moving) and enters `state`.
    fn stop_into(&mut self, state: MissionState, reason: String, out: &mut Tick) {
        if self.state != state {
            self.issue(RobotCommand::Stop, out);
        }
        self.set_state(state, reason, &mut out.events);
    }
}
