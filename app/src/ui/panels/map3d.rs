//! The 3D map panel: the registered cloud, trajectory, robot, scaffold boxes, path and scan
//! points, drawn by the renderer; labels and the robot marker painted by egui over it.
//!
//! Owns the panel's camera and view settings and the translation of mission state into renderer
//! inputs (lines, boxes). Does not own the GPU (`renderer`).

use std::sync::Arc;

use eframe::egui::{self, Color32, Pos2, Sense, Stroke, Vec2};
use sitescan_core::scaffold::Status;

use super::{Shared, status_color};
use crate::renderer::{
    ColorMode, LineVertex, MAX_OBJECTS, ObjectBox, OrbitCamera, SceneCallback, SceneFrame,
    push_box, push_polyline, push_segment,
};
use crate::ui::view::MissionView;

#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum ColorBy {
    Height,
    Intensity,
    /// Each scaffold's points in its own colour, the rest grey.
    Object,
}

#[derive(serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct Map3dPanel {
    pub camera: OrbitCamera,
    pub follow_robot: bool,
    pub color_by: ColorBy,
    pub point_size_px: f32,
    pub show_labels: bool,
    #[serde(skip)]
    lines: Arc<Vec<LineVertex>>,
    #[serde(skip)]
    lines_built_for: Option<(u64, Option<u32>)>,
    #[serde(skip)]
    lines_version: u64,
}

impl Default for Map3dPanel {
    fn default() -> Self {
        Self {
            camera: OrbitCamera::default(),
            follow_robot: true,
            color_by: ColorBy::Height,
            point_size_px: 2.0,
            show_labels: true,
            lines: Arc::new(Vec::new()),
            lines_built_for: None,
            lines_version: 0,
        }
    }
}

/// Linear 0..1 RGBA of an egui colour (the 3D target is not sRGB: egui's bytes as they are).
fn rgba(c: Color32) -> [f32; 4] {
    [c.r(), c.g(), c.b(), c.a()].map(|v| f32::from(v) / 255.0)
}

impl Map3dPanel {
    pub fn ui(&mut self, ui: &mut egui::Ui, view: &MissionView, shared: &mut Shared) {
        ui.horizontal(|ui| {
            ui.selectable_value(&mut self.color_by, ColorBy::Height, "height");
            ui.selectable_value(&mut self.color_by, ColorBy::Intensity, "intensity");
            ui.selectable_value(&mut self.color_by, ColorBy::Object, "object")
                .on_hover_text(format!(
                    "each scaffold's points in its own colour (up to {MAX_OBJECTS}, rejected ones \
                     left out); grey: not in a scaffold"
                ));
            ui.separator();
            ui.checkbox(&mut self.follow_robot, "follow robot (F)");
            if ui.button("top view (T)").clicked() {
                self.camera.top_view();
            }
            if ui.button("oblique").clicked() {
                let target = self.camera.target;
                self.camera = OrbitCamera {
                    target,
                    ..OrbitCamera::default()
                };
            }
            ui.checkbox(&mut self.show_labels, "labels");
            ui.add(egui::Slider::new(&mut self.point_size_px, 1.0..=6.0).text("px"))
                .on_hover_text("point size, pixels");
        });
        let (rect, response) = ui.allocate_exact_size(ui.available_size(), Sense::click_and_drag());
        self.handle_input(ui, &response, rect);
        if self.follow_robot
            && let Some(pose) = view.pose
        {
            self.camera.target = [pose.translation.x as f32, pose.translation.y as f32, 0.0];
        }
        self.rebuild_lines(view, shared.selected);

        let ppp = ui.ctx().pixels_per_point();
        let size_px = [
            (rect.width() * ppp).round().max(1.0) as u32,
            (rect.height() * ppp).round().max(1.0) as u32,
        ];
        let dark = ui.visuals().dark_mode;
        let frame = SceneFrame {
            camera: self.camera,
            size_px,
            point_size_px: self.point_size_px * ppp,
            color_mode: match self.color_by {
                ColorBy::Height => ColorMode::Height,
                ColorBy::Intensity => ColorMode::Intensity,
                ColorBy::Object => ColorMode::Object,
            },
            color_range: match self.color_by {
                ColorBy::Height | ColorBy::Object => [-0.5, 12.0],
                ColorBy::Intensity => [0.0, 1000.0],
            },
            objects: if self.color_by == ColorBy::Object {
                object_boxes(view)
            } else {
                Vec::new()
            },
            clear_color: if dark {
                [0.06, 0.07, 0.08, 1.0]
            } else {
                [0.93, 0.94, 0.95, 1.0]
            },
            points: view.points.clone(),
            visible_points: view.replay.as_ref().map(|r| r.visible_points),
            lines: self.lines.clone(),
            lines_version: self.lines_version,
        };
        ui.painter()
            .add(eframe::egui_wgpu::Callback::new_paint_callback(
                rect,
                SceneCallback(frame),
            ));
        self.overlay_ui(ui, rect, view, shared);

        // Click: a goal (when picking one) or a scaffold.
        if response.clicked()
            && let Some(pos) = response.interact_pointer_pos()
        {
            let at = [pos.x - rect.min.x, pos.y - rect.min.y];
            if let Some(g) = self
                .camera
                .ground_point(at, [rect.width(), rect.height()], 0.0)
            {
                shared.click_on_map(view, f64::from(g[0]), f64::from(g[1]));
            }
        }
    }

    fn handle_input(&mut self, ui: &egui::Ui, response: &egui::Response, rect: egui::Rect) {
        if response.dragged_by(egui::PointerButton::Primary) {
            let d = response.drag_delta();
            self.camera.orbit(d.x, d.y);
        }
        if response.dragged_by(egui::PointerButton::Secondary)
            || response.dragged_by(egui::PointerButton::Middle)
        {
            let d = response.drag_delta();
            self.follow_robot = false;
            self.camera.pan(d.x, d.y, rect.height());
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                self.camera.zoom((scroll * 0.004).exp());
            }
        }
    }

    fn rebuild_lines(&mut self, view: &MissionView, selected: Option<u32>) {
        let key = (view.overlay_version, selected);
        if self.lines_built_for == Some(key) {
            return;
        }
        self.lines_built_for = Some(key);
        self.lines_version += 1;
        let mut lines = Vec::new();
        let traj_color = rgba(Color32::from_rgb(255, 255, 255));
        let lifted: Vec<[f32; 3]> = view.trajectory.iter().map(|p| [p[0], p[1], 0.05]).collect();
        push_polyline(&mut lines, &lifted, traj_color);
        let path: Vec<[f32; 3]> = view
            .path_in_map
            .iter()
            .map(|p| [p.x as f32, p.y as f32, 0.1])
            .collect();
        push_polyline(&mut lines, &path, rgba(Color32::from_rgb(0, 200, 255)));
        for s in &view.scaffolds {
            let f = &s.scaffold.footprint;
            let mut color = rgba(status_color(s.scaffold.status));
            if selected == Some(s.scaffold.id) {
                color = rgba(Color32::WHITE);
            }
            push_box(
                &mut lines,
                [f.center_x_m as f32, f.center_y_m as f32],
                [f.length_m as f32, f.depth_m as f32],
                0.0,
                s.scaffold.height_m.max(0.5) as f32,
                f.yaw_rad as f32,
                color,
            );
        }
        // Scan points: a short stick with the heading.
        let vp_color = rgba(Color32::from_rgb(255, 0, 255));
        for v in &view.tour {
            let (x, y) = (v.position_in_map.x as f32, v.position_in_map.y as f32);
            let (s, c) = (v.yaw_rad as f32).sin_cos();
            push_segment(&mut lines, [x, y, 0.0], [x, y, 1.5], vp_color);
            push_segment(&mut lines, [x, y, 1.5], [x + c, y + s, 1.5], vp_color);
        }
        if let Some(g) = view.goal {
            let (x, y) = (g.x as f32, g.y as f32);
            let gc = rgba(Color32::from_rgb(255, 220, 0));
            push_segment(&mut lines, [x - 0.7, y, 0.1], [x + 0.7, y, 0.1], gc);
            push_segment(&mut lines, [x, y - 0.7, 0.1], [x, y + 0.7, 0.1], gc);
            push_segment(&mut lines, [x, y, 0.0], [x, y, 3.0], gc);
        }
        self.lines = Arc::new(lines);
    }

    /// Labels, the robot and the banners, painted by egui over the 3D view.
    fn overlay_ui(&self, ui: &egui::Ui, rect: egui::Rect, view: &MissionView, shared: &Shared) {
        let painter = ui.painter_at(rect);
        let size = [rect.width(), rect.height()];
        let to_screen = |p: [f32; 3]| -> Option<Pos2> {
            let s = self.camera.project(p, size)?;
            let pos = Pos2::new(rect.min.x + s[0], rect.min.y + s[1]);
            rect.contains(pos).then_some(pos)
        };
        if self.show_labels {
            for s in &view.scaffolds {
                let f = &s.scaffold.footprint;
                let top = [
                    f.center_x_m as f32,
                    f.center_y_m as f32,
                    s.scaffold.height_m as f32 + 0.5,
                ];
                if let Some(pos) = to_screen(top) {
                    let color = status_color(s.scaffold.status);
                    let text = format!("#{} {}", s.scaffold.id, status_word(s.scaffold.status));
                    let galley =
                        painter.layout_no_wrap(text, egui::FontId::proportional(13.0), color);
                    let r = egui::Rect::from_center_size(pos, galley.size() + Vec2::splat(6.0));
                    painter.rect_filled(r, 3.0, Color32::from_black_alpha(170));
                    if shared.selected == Some(s.scaffold.id) {
                        painter.rect_stroke(
                            r,
                            3.0,
                            Stroke::new(1.5, Color32::WHITE),
                            egui::StrokeKind::Outside,
                        );
                    }
                    painter.galley(r.min + Vec2::splat(3.0), galley, color);
                }
            }
        }
        if let Some(pose) = view.pose {
            let (x, y) = (pose.translation.x as f32, pose.translation.y as f32);
            let yaw = pose.rotation.angle() as f32;
            if let (Some(c), Some(nose)) = (
                to_screen([x, y, 0.3]),
                to_screen([x + 1.2 * yaw.cos(), y + 1.2 * yaw.sin(), 0.3]),
            ) {
                let robot_color = Color32::from_rgb(255, 140, 0);
                painter.circle(c, 7.0, robot_color, Stroke::new(2.0, Color32::BLACK));
                painter.arrow(c, nose - c, Stroke::new(3.0, robot_color));
                painter.text(
                    c + Vec2::new(10.0, -10.0),
                    egui::Align2::LEFT_BOTTOM,
                    "robot",
                    egui::FontId::proportional(12.0),
                    robot_color,
                );
            }
        }
        if view.state.is_held() {
            let text = match view.state {
                sitescan_core::mission::MissionState::Teleop => {
                    "TELEOP: autonomy yields to the operator"
                }
                sitescan_core::mission::MissionState::Paused => "PAUSED",
                _ => "EMERGENCY STOP",
            };
            painter.text(
                rect.center_top() + Vec2::new(0.0, 12.0),
                egui::Align2::CENTER_TOP,
                text,
                egui::FontId::proportional(20.0),
                Color32::from_rgb(255, 80, 60),
            );
        }
        if shared.picking_goal {
            painter.text(
                rect.center_bottom() - Vec2::new(0.0, 12.0),
                egui::Align2::CENTER_BOTTOM,
                "click the ground to set the robot's goal",
                egui::FontId::proportional(16.0),
                Color32::from_rgb(255, 220, 0),
            );
        }
        if view.map_points == 0 {
            painter.text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                "waiting for the first scan...",
                egui::FontId::proportional(16.0),
                ui.visuals().weak_text_color(),
            );
        }
    }
}

/// The colour of scaffold `id` when points are coloured by object: hues a golden angle apart,
/// so that neighbouring ids differ.
pub fn object_color(id: u32) -> Color32 {
    let hue = (id as f32 * 0.381_966).fract();
    egui::ecolor::Hsva::new(hue, 0.85, 1.0, 1.0).into()
}

/// The scaffolds as object boxes (rejected ones left out): footprint, from 0.2 m above the map's
/// zero (the ground under them stays grey) to 0.5 m over the top.
fn object_boxes(view: &MissionView) -> Vec<ObjectBox> {
    view.scaffolds
        .iter()
        .filter(|s| s.scaffold.status != Status::Rejected)
        .take(MAX_OBJECTS)
        .map(|s| {
            let f = &s.scaffold.footprint;
            let c = rgba(object_color(s.scaffold.id));
            ObjectBox {
                center_m: [f.center_x_m as f32, f.center_y_m as f32],
                yaw_rad: f.yaw_rad as f32,
                half_extent_m: [0.5 * f.length_m as f32, 0.5 * f.depth_m as f32],
                bottom_m: 0.2,
                top_m: s.scaffold.height_m as f32 + 0.5,
                rgb: [c[0], c[1], c[2]],
            }
        })
        .collect()
}

pub fn status_word(status: Status) -> &'static str {
    match status {
        Status::Detected => "detected",
        Status::Approved => "approved",
        Status::Rejected => "rejected",
        Status::Scanned => "scanned",
    }
}
