//! What the panels read: the UI's copy of the source's state, built from its updates.
//!
//! Owns [`MissionView`] (the latest snapshot, the map points shared with the renderer, the BEV
//! image and its version, the trajectory, the time series for the plots and the log). Does not
//! own drawing (the panels) or the source (`live`).

use std::collections::VecDeque;
use std::sync::{Arc, RwLock};

use nalgebra::Point2;
use sitescan_core::detect::Detection;
use sitescan_core::mission::MissionState;
use sitescan_core::plan::Viewpoint;
use sitescan_core::types::{Pose2, RobotCommand};

use super::link_feed::LinkStatus;
use super::live::{BevFrame, ScaffoldRow, Update};
use super::replay::ReplayStatus;
use crate::renderer::PointChunks;

/// The trajectory keeps a point when the robot moved this far (enough for a smooth line).
const TRAJECTORY_STEP_M: f64 = 0.1;
/// Log lines kept.
const LOG_LINES: usize = 500;
/// Plot samples kept (one per update: 10 Hz, an hour).
const PLOT_SAMPLES: usize = 36_000;

/// One sample of the time series.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    pub time_s: f64,
    pub map_points: usize,
    pub scaffolds: usize,
    pub detections: Option<usize>,
    pub speed_mps: f64,
    pub step_ms: f64,
}

pub struct MissionView {
    pub time_s: f64,
    pub state: MissionState,
    pub pose: Option<Pose2>,
    pub path_in_map: Vec<Point2<f64>>,
    pub tour: Vec<Viewpoint>,
    pub scaffolds: Vec<ScaffoldRow>,
    pub detections: Vec<Detection>,
    pub points: Arc<RwLock<PointChunks>>,
    pub map_points: usize,
    pub map_version: u64,
    pub bev: Option<BevFrame>,
    /// Goes up by one with every new BEV image (the texture is made again only then).
    pub bev_version: u64,
    pub trajectory: Vec<[f32; 3]>,
    /// Goes up when the trajectory, path, tour or scaffolds changed (the 3D lines are rebuilt
    /// only then).
    pub overlay_version: u64,
    pub samples: Vec<Sample>,
    pub log: VecDeque<String>,
    pub acks: Vec<(String, bool, String)>,
    /// Every robot command issued, the latest last (bounded).
    pub robot_commands: VecDeque<RobotCommand>,
    pub goal: Option<Point2<f64>>,
    pub updates: u64,
    pub done: bool,
    /// The link's latest state (a robot over the link only).
    pub link: Option<LinkStatus>,
    /// The timeline of a recording under review.
    pub replay: Option<ReplayStatus>,
}

impl Default for MissionView {
    fn default() -> Self {
        Self {
            time_s: 0.0,
            state: MissionState::Idle,
            pose: None,
            path_in_map: Vec::new(),
            tour: Vec::new(),
            scaffolds: Vec::new(),
            detections: Vec::new(),
            points: PointChunks::shared(),
            map_points: 0,
            map_version: 0,
            bev: None,
            bev_version: 0,
            trajectory: Vec::new(),
            overlay_version: 0,
            samples: Vec::new(),
            log: VecDeque::new(),
            acks: Vec::new(),
            robot_commands: VecDeque::new(),
            goal: None,
            updates: 0,
            done: false,
            link: None,
            replay: None,
        }
    }
}

impl MissionView {
    /// Forgets everything for a new source; the point store is kept (the renderer holds it)
    /// and cleared, and the versions go on so that the texture and lines are made again.
    pub fn reset(&mut self) {
        if let Ok(mut store) = self.points.write() {
            store.clear();
        }
        *self = MissionView {
            points: self.points.clone(),
            bev_version: self.bev_version + 1,
            overlay_version: self.overlay_version + 1,
            ..MissionView::default()
        };
    }

    pub fn apply(&mut self, u: Update) {
        self.updates += 1;
        if u.link.is_some() {
            self.link = u.link;
        }
        self.time_s = u.time_s;
        self.state = u.state;
        if !u.new_points.is_empty()
            && let Ok(mut store) = self.points.write()
        {
            store.extend(&u.new_points);
        }
        self.map_points = u.map_points;
        self.map_version = u.map_version;
        if let Some(bev) = u.bev {
            self.bev = Some(bev);
            self.bev_version += 1;
        }
        let mut overlay_changed = false;
        if let Some(pose) = u.pose {
            let p = [pose.translation.x as f32, pose.translation.y as f32, 0.0];
            let moved = self.trajectory.last().is_none_or(|q| {
                let (dx, dy) = (f64::from(p[0] - q[0]), f64::from(p[1] - q[1]));
                (dx * dx + dy * dy).sqrt() >= TRAJECTORY_STEP_M
            });
            if moved {
                self.trajectory.push(p);
                overlay_changed = true;
            }
        }
        overlay_changed |= self.pose != u.pose;
        self.pose = u.pose;
        if self.path_in_map != u.path_in_map {
            self.path_in_map = u.path_in_map;
            overlay_changed = true;
        }
        if let Some(tour) = u.tour {
            self.tour = tour;
            overlay_changed = true;
        }
        if self.scaffolds != u.scaffolds {
            self.scaffolds = u.scaffolds;
            overlay_changed = true;
        }
        if self.goal != u.goal {
            self.goal = u.goal;
            overlay_changed = true;
        }
        if overlay_changed {
            self.overlay_version += 1;
        }
        let detections = u.detections.as_ref().map(Vec::len);
        if let Some(d) = u.detections {
            self.detections = d;
        }
        for line in u.log {
            if self.log.len() == LOG_LINES {
                self.log.pop_front();
            }
            self.log.push_back(line);
        }
        self.acks.extend(u.acks);
        for c in u.robot_commands {
            if self.robot_commands.len() == LOG_LINES {
                self.robot_commands.pop_front();
            }
            self.robot_commands.push_back(c);
        }
        if self.samples.len() == PLOT_SAMPLES {
            self.samples.remove(0);
        }
        self.samples.push(Sample {
            time_s: u.time_s,
            map_points: u.map_points,
            scaffolds: self.scaffolds.len(),
            detections,
            speed_mps: u.speed_mps,
            step_ms: u.step_ms,
        });
        self.done = u.done;
        if let Some(mut replay) = u.replay {
            // The timeline's cursor decides the trajectory and the plots, not the order of
            // updates (a seek goes back).
            let trajectory = std::mem::take(&mut replay.trajectory);
            if trajectory != self.trajectory {
                self.trajectory = trajectory;
                self.overlay_version += 1;
            }
            self.samples = std::mem::take(&mut replay.samples);
            self.replay = Some(replay);
        }
    }

    /// The scaffold with this id, if known.
    pub fn scaffold(&self, id: u32) -> Option<&ScaffoldRow> {
        self.scaffolds.iter().find(|s| s.scaffold.id == id)
    }

    /// The scaffold whose footprint holds map point (x, y), the smallest first.
    pub fn scaffold_at(&self, x_m: f64, y_m: f64) -> Option<u32> {
        self.scaffolds
            .iter()
            .filter(|s| footprint_contains(&s.scaffold.footprint, x_m, y_m, 0.3))
            .min_by(|a, b| {
                let area =
                    |s: &ScaffoldRow| s.scaffold.footprint.length_m * s.scaffold.footprint.depth_m;
                area(a).total_cmp(&area(b))
            })
            .map(|s| s.scaffold.id)
    }
}

/// Whether (x, y) lies inside the footprint grown by `margin_m` on every side.
pub fn footprint_contains(
    f: &sitescan_core::types::Footprint,
    x_m: f64,
    y_m: f64,
    margin_m: f64,
) -> bool {
    let (s, c) = f.yaw_rad.sin_cos();
    let (dx, dy) = (x_m - f.center_x_m, y_m - f.center_y_m);
    let u = c * dx + s * dy;
    let v = -s * dx + c * dy;
    u.abs() <= f.length_m * 0.5 + margin_m && v.abs() <= f.depth_m * 0.5 + margin_m
}

/// The four corners of a footprint (map frame), counter-clockwise.
pub fn footprint_corners(f: &sitescan_core::types::Footprint) -> [(f64, f64); 4] {
    let (s, c) = f.yaw_rad.sin_cos();
    let (hl, hd) = (f.length_m * 0.5, f.depth_m * 0.5);
    [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].map(|(u, v)| {
        let (du, dv) = (u * hl, v * hd);
        (
            f.center_x_m + c * du - s * dv,
            f.center_y_m + s * du + c * dv,
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use sitescan_core::types::Footprint;

    #[test]
    fn a_turned_footprint_holds_its_centre_and_not_a_point_past_its_end() {
        let f = Footprint {
            center_x_m: 5.0,
            center_y_m: 5.0,
            length_m: 10.0,
            depth_m: 1.0,
            yaw_rad: std::f64::consts::FRAC_PI_2,
        };
        assert!(footprint_contains(&f, 5.0, 5.0, 0.0));
        assert!(
            footprint_contains(&f, 5.0, 9.5, 0.0),
            "along the long axis (north)"
        );
        assert!(!footprint_contains(&f, 9.5, 5.0, 0.0), "across it (east)");
    }
}
