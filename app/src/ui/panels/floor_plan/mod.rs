//! The floor plan panel (seed 1): a UGV explores a simulated building with its 2D laser, and
//! the panel shows the occupancy grid it makes, the robot's path, the explorer's frontiers, the
//! Voronoi roadmap and the drone's path; a click on the map picks the drone's goal.
//!
//! Owns [`FloorPlanPanel`] and its two workers: the exploration (a thread that runs an
//! [`ExploreSession`] at the chosen pace and sends a view every half second of simulated time)
//! and the drone planner (a thread per request: the roadmap of the newest grid, and the path
//! from the start to the goal). The UI only polls their channels, so it never waits on them.
//! The algorithms are `sitescan_core::plan` (explore, brushfire, voronoi).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError};
use std::time::{Duration, Instant};

use eframe::egui::{self, Color32, Pos2, Rect, RichText, Sense, Stroke, Vec2};
use nalgebra::Point2;
use sitescan_core::plan::voronoi::UavPathParams;

use super::zoomed_image_rect;
use crate::explore::{ExploreView, Mapping};
use crate::ui::timeline::pick_recording_file;

mod image;
mod workers;

use image::{GridGeometry, grid_image};
pub use workers::{DronePath, DronePlan, LIVE, RECORDED, REVIEW, grid_frontiers, map_view};
use workers::{explore_worker, plan, read_map};

/// The roadmap is redrawn at most this often while the map grows (wall-clock seconds).
const REPLAN_EVERY_S: f64 = 2.0;

/// The exploration thread, as the panel sees it.
struct ExploreWorker {
    views: Receiver<anyhow::Result<ExploreView>>,
    stop: Arc<AtomicBool>,
    /// The pace (simulated over wall-clock time; 0 = as fast as it runs), as f64 bits.
    speed: Arc<AtomicU64>,
}

impl Drop for ExploreWorker {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

#[derive(serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct FloorPlanPanel {
    /// The building's seed (from 10000 up are held out).
    pub seed: u64,
    /// A small building (one or two rooms a side).
    pub small: bool,
    /// Map with Hector SLAM (else with the simulator's true poses).
    pub slam: bool,
    /// Simulated over wall-clock time; 0 runs as fast as it can.
    pub speed: f64,
    pub show_frontiers: bool,
    pub show_roadmap: bool,
    zoom: f32,
    offset: Vec2,
    #[serde(skip)]
    worker: Option<ExploreWorker>,
    /// The newest view and its version (counts views).
    #[serde(skip)]
    pub latest: Option<ExploreView>,
    #[serde(skip)]
    version: u64,
    /// The grid's picture, the view version it shows and where it lies.
    #[serde(skip)]
    texture: Option<(u64, egui::TextureHandle, GridGeometry)>,
    /// The drone's goal the inspector clicked.
    #[serde(skip)]
    pub drone_goal_in_map: Option<Point2<f64>>,
    #[serde(skip)]
    pub drone: Option<DronePlan>,
    #[serde(skip)]
    planning: Option<(Receiver<DronePlan>, Instant)>,
    #[serde(skip)]
    error: Option<String>,
    /// The file dialog's answer, while it is open.
    #[serde(skip)]
    file_pick: Option<Receiver<Option<std::path::PathBuf>>>,
    /// Where the map was drawn last frame (grid geometry, image rectangle): tests click by it.
    #[serde(skip)]
    last_placement: Option<(GridGeometry, Rect)>,
    /// The newest map of a robot over the live link (shown unless the inspector chose another).
    #[serde(skip)]
    pub link_view: Option<ExploreView>,
}

impl Default for FloorPlanPanel {
    fn default() -> Self {
        Self {
            seed: 0,
            small: false,
            slam: true,
            speed: 4.0,
            show_frontiers: true,
            show_roadmap: true,
            zoom: 1.0,
            offset: Vec2::ZERO,
            worker: None,
            latest: None,
            version: 0,
            texture: None,
            drone_goal_in_map: None,
            drone: None,
            planning: None,
            error: None,
            file_pick: None,
            last_placement: None,
            link_view: None,
        }
    }
}

impl FloorPlanPanel {
    /// Starts exploring the panel's building (a running exploration is stopped first).
    pub fn start(&mut self) {
        let (tx, rx) = std::sync::mpsc::channel();
        let stop = Arc::new(AtomicBool::new(false));
        let speed = Arc::new(AtomicU64::new(self.speed.to_bits()));
        let (seed, small) = (self.seed, self.small);
        let mapping = if self.slam {
            Mapping::Hector
        } else {
            Mapping::TruePose
        };
        let (stop2, speed2) = (stop.clone(), speed.clone());
        let spawned = std::thread::Builder::new()
            .name("floor plan exploration".into())
            .spawn(move || explore_worker(seed, small, mapping, &tx, &stop2, &speed2));
        if let Err(e) = spawned {
            self.error = Some(format!("could not start the exploration: {e}"));
            return;
        }
        self.worker = Some(ExploreWorker {
            views: rx,
            stop,
            speed,
        });
        self.latest = None;
        self.drone = None;
        self.drone_goal_in_map = None;
        self.error = None;
        self.planning = None;
    }

    /// Shows the last map of a recording (read in a thread of its own); a running exploration
    /// stops.
    pub fn open_map(&mut self, path: std::path::PathBuf) {
        let (tx, rx) = std::sync::mpsc::channel();
        let spawned = std::thread::Builder::new()
            .name("floor plan reader".into())
            .spawn(move || {
                let _ = tx.send(read_map(&path));
            });
        if let Err(e) = spawned {
            self.error = Some(format!("could not read the map: {e}"));
            return;
        }
        self.worker = Some(ExploreWorker {
            views: rx,
            stop: Arc::new(AtomicBool::new(false)),
            speed: Arc::new(AtomicU64::new(0)),
        });
        self.latest = None;
        self.drone = None;
        self.drone_goal_in_map = None;
        self.error = None;
        self.planning = None;
    }

    /// A robot's map over the live link ([`LIVE`]) or a recording's at the review's cursor
    /// ([`REVIEW`]): shown, keeping the drone's goal, while the panel shows the source's map or
    /// nothing; kept for the "robot's map" button while the inspector looks at an exploration
    /// or a file.
    pub fn show_link_map(&mut self, view: ExploreView) {
        let showing_link = self.latest.as_ref().is_none_or(follows_source);
        if self.worker.is_none() && showing_link {
            // Only a new grid is a new version (a new picture and roadmap); a pose moves the
            // robot and its trail.
            let same_grid = self.latest.as_ref().is_some_and(|v| v.grid == view.grid);
            self.latest = Some(view.clone());
            if !same_grid {
                self.version += 1;
            }
        }
        self.link_view = Some(view);
    }

    /// Whether the panel shows the map of the source: a robot over the link, or the recording
    /// under review.
    pub fn shows_link_map(&self) -> bool {
        self.latest.as_ref().is_some_and(follows_source)
    }

    /// Back to the robot's map from an exploration or a file (which stops).
    fn follow_link(&mut self) {
        let Some(view) = self.link_view.clone() else {
            return;
        };
        self.worker = None;
        self.latest = Some(view);
        self.version += 1;
        self.drone = None;
        self.drone_goal_in_map = None;
        self.error = None;
        self.planning = None;
    }

    fn pick_map(&mut self) {
        match pick_recording_file("Open a recording with a 2D map") {
            Ok(rx) => self.file_pick = Some(rx),
            Err(e) => self.error = Some(format!("cannot open the file dialog: {e}")),
        }
    }

    /// Whether the exploration thread is still sending.
    pub fn is_exploring(&self) -> bool {
        self.worker.is_some()
    }

    /// Whether a drone plan is being made.
    pub fn is_planning(&self) -> bool {
        self.planning.is_some()
    }

    /// Sets the drone's goal and plans its path on the newest map.
    pub fn set_drone_goal(&mut self, goal_in_map: Point2<f64>) {
        self.drone_goal_in_map = Some(goal_in_map);
        self.plan_drone(true);
    }

    /// Where a map point was drawn last frame (for tests that click on the map).
    pub fn screen_of(&self, p: Point2<f64>) -> Option<Pos2> {
        let (g, image) = self.last_placement?;
        Some(g.to_screen(image, p))
    }

    /// Takes what the workers sent.
    fn poll(&mut self) {
        if let Some(rx) = &self.file_pick {
            match rx.try_recv() {
                Ok(Some(path)) => {
                    self.file_pick = None;
                    self.open_map(path);
                }
                Ok(None) | Err(TryRecvError::Disconnected) => self.file_pick = None,
                Err(TryRecvError::Empty) => {}
            }
        }
        if let Some(worker) = &self.worker {
            loop {
                match worker.views.try_recv() {
                    Ok(Ok(view)) => {
                        self.latest = Some(view);
                        self.version += 1;
                    }
                    Ok(Err(e)) => self.error = Some(format!("{e:#}")),
                    Err(TryRecvError::Empty) => break,
                    Err(TryRecvError::Disconnected) => {
                        self.worker = None;
                        break;
                    }
                }
            }
        }
        if let Some((rx, _)) = &self.planning {
            match rx.try_recv() {
                Ok(plan) => {
                    self.drone = Some(plan);
                    self.planning = None;
                }
                Err(TryRecvError::Empty) => {}
                Err(TryRecvError::Disconnected) => self.planning = None,
            }
        }
        // The roadmap follows the growing map, at most every REPLAN_EVERY_S.
        let stale = self
            .drone
            .as_ref()
            .is_none_or(|d| d.version != self.version);
        let due = self
            .planning
            .as_ref()
            .is_none_or(|(_, since)| since.elapsed().as_secs_f64() >= REPLAN_EVERY_S);
        if self.latest.is_some() && stale && self.planning.is_none() && due {
            self.plan_drone(false);
        }
    }

    /// Plans on the newest grid in a thread of its own; `now` replaces one in progress.
    fn plan_drone(&mut self, now: bool) {
        let Some(view) = &self.latest else {
            return;
        };
        if self.planning.is_some() && !now {
            return;
        }
        let (tx, rx) = std::sync::mpsc::channel();
        let (grid, start, goal, version) = (
            view.grid.clone(),
            view.start_in_map,
            self.drone_goal_in_map,
            self.version,
        );
        let spawned = std::thread::Builder::new()
            .name("drone planner".into())
            .spawn(move || {
                let _ = tx.send(plan(&grid, start, goal, version));
            });
        match spawned {
            Ok(_) => self.planning = Some((rx, Instant::now())),
            Err(e) => self.error = Some(format!("could not start the drone planner: {e}")),
        }
    }

    pub fn ui(&mut self, ui: &mut egui::Ui) {
        self.poll();
        self.controls_ui(ui);
        if let Some(e) = &self.error {
            ui.colored_label(Color32::from_rgb(255, 90, 80), e);
        }
        let Some(view) = &self.latest else {
            ui.centered_and_justified(|ui| {
                ui.weak(if self.worker.is_some() {
                    "starting the exploration…"
                } else {
                    "press \"explore\" to let the UGV map a simulated building, or \"open map…\" for a recorded one"
                })
            });
            return;
        };
        if self.texture.as_ref().map(|t| t.0) != Some(self.version) {
            let (image, geometry) = grid_image(&view.grid);
            let handle =
                ui.ctx()
                    .load_texture("sitescan floor plan", image, egui::TextureOptions::NEAREST);
            self.texture = Some((self.version, handle, geometry));
        }
        self.status_ui(ui);
        self.map_ui(ui);
        if self.worker.is_some() || self.planning.is_some() || self.file_pick.is_some() {
            ui.ctx().request_repaint_after(Duration::from_millis(100));
        }
    }

    fn controls_ui(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            ui.label("building seed");
            ui.add(egui::DragValue::new(&mut self.seed).range(0..=9999));
            ui.checkbox(&mut self.small, "small");
            ui.checkbox(&mut self.slam, "Hector SLAM")
                .on_hover_text("map with the SLAM's poses (off: the simulator's true poses)");
            let label = if self.worker.is_some() {
                "restart"
            } else {
                "explore"
            };
            if ui
                .button(label)
                .on_hover_text("the UGV explores the building on its own (RRT frontiers)")
                .clicked()
            {
                self.start();
            }
            if self.worker.is_some() && ui.button("stop").clicked() {
                self.worker = None;
            }
            if ui
                .button("open map…")
                .on_hover_text(
                    "the last 2D map of a recording and its poses (e.g. `sitescan slam2d --out`)",
                )
                .clicked()
            {
                self.pick_map();
            }
            if self.link_view.is_some()
                && !self.shows_link_map()
                && ui
                    .button("robot's map")
                    .on_hover_text(
                        "back to the map the robot on the link publishes, or the recording's at the cursor",
                    )
                    .clicked()
            {
                self.follow_link();
            }
            ui.separator();
            ui.label("pace");
            let before = self.speed;
            egui::ComboBox::from_id_salt("floor plan pace")
                .selected_text(pace_label(self.speed))
                .show_ui(ui, |ui| {
                    for s in [1.0, 4.0, 16.0, 0.0] {
                        ui.selectable_value(&mut self.speed, s, pace_label(s));
                    }
                });
            if self.speed != before
                && let Some(w) = &self.worker
            {
                w.speed.store(self.speed.to_bits(), Ordering::Relaxed);
            }
            ui.separator();
            ui.checkbox(&mut self.show_frontiers, "frontiers");
            ui.checkbox(&mut self.show_roadmap, "roadmap");
            if ui.button("fit").clicked() {
                self.zoom = 1.0;
                self.offset = Vec2::ZERO;
            }
        });
    }

    fn status_ui(&self, ui: &mut egui::Ui) {
        let Some(view) = &self.latest else {
            return;
        };
        ui.horizontal_wrapped(|ui| {
            let state = match view.stop_reason {
                None if self.worker.is_some() => "exploring".to_string(),
                None => "stopped".to_string(),
                Some("no_reachable_frontier") => "done: no reachable frontier left".to_string(),
                Some(RECORDED) => "recorded map".to_string(),
                Some(LIVE) => "live: the robot's map".to_string(),
                Some(REVIEW) => "review: the robot's map at the cursor".to_string(),
                Some(r) => format!("stopped: {r}"),
            };
            ui.label(RichText::new(state).strong());
            ui.label(&view.source);
            let mut text = format!("t {:.0} s", view.t_s);
            if let Some(f) = view.explored_fraction {
                text += &format!(" · explored {:.1} % (vs the building's truth)", f * 100.0);
            }
            text += &format!(" · {} frontier points", view.frontiers_in_map.len());
            ui.label(text);
            if let Some(n) = view.collisions {
                let collisions = format!("{n} collisions");
                if n > 0 {
                    ui.colored_label(Color32::from_rgb(255, 90, 80), collisions);
                } else {
                    ui.label(collisions);
                }
            }
        });
        ui.horizontal_wrapped(|ui| {
            let safety = UavPathParams::default().safety_radius_m;
            match self.drone.as_ref().and_then(|d| d.path.as_ref()) {
                Some(Ok(p)) => {
                    let color = if p.min_clearance_m >= safety {
                        Color32::from_rgb(90, 220, 120)
                    } else {
                        Color32::from_rgb(255, 90, 80)
                    };
                    ui.label(RichText::new(format!(
                        "drone path {:.1} m, least clearance {:.2} m (safety radius {safety:.2} m)",
                        p.length_m, p.min_clearance_m
                    )).color(color));
                }
                Some(Err(e)) => {
                    ui.colored_label(
                        Color32::from_rgb(255, 170, 0),
                        format!("no drone path: {e}"),
                    );
                }
                None if self.drone_goal_in_map.is_some() => {
                    ui.weak("planning the drone's path…");
                }
                None => {
                    ui.weak(
                        "click on the map to pick the drone's goal (it takes off at the start)",
                    );
                }
            }
            if let Some(d) = &self.drone {
                ui.weak(format!(
                    "roadmap {} edges ({:.2} s)",
                    d.roadmap_in_map.len(),
                    d.seconds
                ));
            }
        });
    }

    fn map_ui(&mut self, ui: &mut egui::Ui) {
        let (Some(view), Some((_, texture, geometry))) = (&self.latest, &self.texture) else {
            return;
        };
        let geometry = *geometry;
        let image_size = Vec2::new(geometry.cols as f32, geometry.rows as f32);
        let (rect, response) = ui.allocate_exact_size(ui.available_size(), Sense::click_and_drag());
        let aspect = image_size.x / image_size.y.max(1.0);
        let image = zoomed_image_rect(ui, &response, aspect, &mut self.zoom, &mut self.offset);
        self.last_placement = Some((geometry, image));
        let to_screen = |p: Point2<f64>| geometry.to_screen(image, p);
        let painter = ui.painter_at(rect);
        painter.rect_filled(rect, 0.0, Color32::from_gray(40));
        painter.image(
            texture.id(),
            image,
            Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0)),
            Color32::WHITE,
        );
        let px_per_m = image.width() / (geometry.cols as f64 * geometry.cell_m) as f32;
        if self.show_roadmap
            && let Some(d) = &self.drone
        {
            for edge in &d.roadmap_in_map {
                let pts: Vec<Pos2> = edge.iter().map(|&p| to_screen(p)).collect();
                painter.add(egui::Shape::line(
                    pts,
                    Stroke::new(1.0, Color32::from_rgb(0, 170, 200)),
                ));
            }
        }
        let walked: Vec<Pos2> = view.walked_in_map.iter().map(|&p| to_screen(p)).collect();
        painter.add(egui::Shape::line(
            walked,
            Stroke::new(1.5, Color32::from_rgb(40, 90, 220)),
        ));
        if self.show_frontiers {
            for &f in &view.frontiers_in_map {
                painter.circle_filled(to_screen(f), 2.5, Color32::from_rgb(255, 140, 0));
            }
            if let Some(g) = view
                .goal_frontier_in_map
                .filter(|_| view.stop_reason.is_none())
            {
                painter.circle_stroke(
                    to_screen(g),
                    6.0,
                    Stroke::new(2.0, Color32::from_rgb(255, 140, 0)),
                );
            }
        }
        if let Some(Some(Ok(p))) = self.drone.as_ref().map(|d| d.path.as_ref()) {
            let pts: Vec<Pos2> = p.waypoints_in_map.iter().map(|&q| to_screen(q)).collect();
            // The band the drone's safety radius sweeps, then the path itself.
            let radius = UavPathParams::default().safety_radius_m as f32 * px_per_m;
            painter.add(egui::Shape::line(
                pts.clone(),
                Stroke::new(
                    2.0 * radius,
                    Color32::from_rgba_unmultiplied(40, 200, 90, 40),
                ),
            ));
            painter.add(egui::Shape::line(
                pts,
                Stroke::new(3.0, Color32::from_rgb(30, 190, 80)),
            ));
        }
        // The robot: a triangle along its heading.
        let pose = view.map_from_robot;
        let tip = |d: f64, a: f64| {
            let p = pose * Point2::new(d * a.cos(), d * a.sin());
            to_screen(p)
        };
        painter.add(egui::Shape::convex_polygon(
            vec![tip(0.35, 0.0), tip(0.25, 2.5), tip(0.25, -2.5)],
            Color32::from_rgb(255, 60, 60),
            Stroke::new(1.0, Color32::WHITE),
        ));
        let font = egui::FontId::proportional(13.0);
        let start = to_screen(view.start_in_map);
        painter.circle_stroke(start, 6.0, Stroke::new(2.0, Color32::from_rgb(30, 190, 80)));
        painter.text(
            start + Vec2::new(8.0, -8.0),
            egui::Align2::LEFT_BOTTOM,
            "start",
            font.clone(),
            Color32::from_rgb(30, 190, 80),
        );
        if let Some(g) = self.drone_goal_in_map {
            let at = to_screen(g);
            painter.circle_filled(at, 5.0, Color32::from_rgb(30, 190, 80));
            painter.text(
                at + Vec2::new(8.0, -8.0),
                egui::Align2::LEFT_BOTTOM,
                "drone goal",
                font,
                Color32::from_rgb(30, 190, 80),
            );
        }
        if let Some(pos) = response.hover_pos() {
            let p = geometry.to_map(image, pos);
            painter.text(
                rect.left_bottom() + Vec2::new(6.0, -6.0),
                egui::Align2::LEFT_BOTTOM,
                format!("x {:.2} m, y {:.2} m", p.x, p.y),
                egui::FontId::monospace(13.0),
                Color32::WHITE,
            );
        }
        if response.clicked()
            && let Some(pos) = response.interact_pointer_pos()
        {
            let goal = geometry.to_map(image, pos);
            self.set_drone_goal(goal);
        }
    }
}

fn pace_label(speed: f64) -> String {
    if speed <= 0.0 {
        "as fast as it runs".into()
    } else {
        format!("{speed}x real time")
    }
}

/// Whether a view is the source's own map (the link's robot, or the recording under review),
/// which the panel follows, rather than an exploration or a file the inspector opened.
fn follows_source(view: &ExploreView) -> bool {
    matches!(view.stop_reason, Some(LIVE | REVIEW))
}
