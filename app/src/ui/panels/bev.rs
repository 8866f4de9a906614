//! The BEV panel: the bird's-eye-view image the detector sees, with the scaffolds, the latest
//! detections and their scores, the robot, its path and goal; hover shows map coordinates,
//! a click selects a scaffold (or sets the goal when picking one).
//!
//! Owns the BEV texture (made again only when a new BEV image came), zoom and pan.

use eframe::egui::{self, Color32, Pos2, Rect, Sense, Stroke, Vec2};
use sitescan_core::bev::{BevGrid, PixelFormat};

use super::map3d::status_word;
use super::{Shared, status_color, zoomed_image_rect};
use crate::ui::view::{MissionView, footprint_corners};

#[derive(Default, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct BevPanel {
    /// 1 = the whole image fits the panel.
    zoom: f32,
    /// Pan of the image centre from the panel centre, points.
    offset: Vec2,
    pub show_detections: bool,
    #[serde(skip)]
    texture: Option<(u64, egui::TextureHandle)>,
    /// How many times the texture was made (for tests: once per BEV version).
    #[serde(skip)]
    pub texture_uploads: u64,
    /// Where the image was drawn in the last frame.
    #[serde(skip)]
    last_placement: Option<(BevGrid, Rect)>,
}

/// Map frame <-> screen for the image drawn in `image_rect`.
struct Placement {
    grid: BevGrid,
    image_rect: Rect,
}

impl Placement {
    fn px_per_pixel(&self) -> f32 {
        self.image_rect.width() / self.grid.width_px as f32
    }

    fn to_screen(&self, x_m: f64, y_m: f64) -> Pos2 {
        let g = &self.grid;
        let col = (x_m - g.min_x_m) / g.resolution_m;
        let row = f64::from(g.height_px) - (y_m - g.min_y_m) / g.resolution_m;
        self.image_rect.min + Vec2::new(col as f32, row as f32) * self.px_per_pixel()
    }

    fn to_map(&self, pos: Pos2) -> (f64, f64) {
        let g = &self.grid;
        let d = (pos - self.image_rect.min) / self.px_per_pixel();
        (
            g.min_x_m + f64::from(d.x) * g.resolution_m,
            g.min_y_m + (f64::from(g.height_px) - f64::from(d.y)) * g.resolution_m,
        )
    }
}

impl BevPanel {
    /// Where map point (x, y) was on screen in the last frame (None before the first BEV).
    pub fn screen_of(&self, x_m: f64, y_m: f64) -> Option<Pos2> {
        let (grid, image_rect) = self.last_placement?;
        Some(Placement { grid, image_rect }.to_screen(x_m, y_m))
    }

    pub fn new() -> Self {
        Self {
            zoom: 1.0,
            show_detections: true,
            ..Self::default()
        }
    }

    pub fn ui(&mut self, ui: &mut egui::Ui, view: &MissionView, shared: &mut Shared) {
        if self.zoom <= 0.0 {
            self.zoom = 1.0;
        }
        ui.horizontal(|ui| {
            ui.label("R height · G density · B intensity");
            ui.checkbox(&mut self.show_detections, "last detections");
            if ui.button("fit").clicked() {
                self.zoom = 1.0;
                self.offset = Vec2::ZERO;
            }
        });
        let Some(bev) = &view.bev else {
            ui.centered_and_justified(|ui| ui.weak("no BEV yet: waiting for the first scans"));
            return;
        };
        if self.texture.as_ref().map(|(v, _)| *v) != Some(view.bev_version) {
            let img = &bev.image;
            let size = [img.width_px as usize, img.height_px as usize];
            let color = match img.format {
                PixelFormat::Rgb8 => egui::ColorImage::from_rgb(size, &img.pixels),
                PixelFormat::Gray8 => egui::ColorImage::from_gray(size, &img.pixels),
            };
            let handle =
                ui.ctx()
                    .load_texture("sitescan bev", color, egui::TextureOptions::NEAREST);
            self.texture = Some((view.bev_version, handle));
            self.texture_uploads += 1;
        }
        let Some((_, texture)) = &self.texture else {
            return;
        };
        let (rect, response) = ui.allocate_exact_size(ui.available_size(), Sense::click_and_drag());
        let grid = bev.grid;
        let aspect = grid.width_px as f32 / grid.height_px.max(1) as f32;
        let image_rect = zoomed_image_rect(ui, &response, aspect, &mut self.zoom, &mut self.offset);
        let place = Placement { grid, image_rect };
        self.last_placement = Some((grid, image_rect));
        let painter = ui.painter_at(rect);
        painter.rect_filled(rect, 0.0, Color32::BLACK);
        painter.image(
            texture.id(),
            image_rect,
            Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0)),
            Color32::WHITE,
        );
        self.overlay(&painter, &place, view, shared);

        if let Some(pos) = response.hover_pos() {
            let (x, y) = place.to_map(pos);
            let mut text = format!("x {x:.2} m, y {y:.2} m");
            if let Some(id) = view.scaffold_at(x, y) {
                text += &format!("  ·  scaffold #{id}");
            }
            painter.text(
                rect.left_bottom() + Vec2::new(6.0, -6.0),
                egui::Align2::LEFT_BOTTOM,
                text,
                egui::FontId::monospace(13.0),
                Color32::WHITE,
            );
        }
        if response.clicked()
            && let Some(pos) = response.interact_pointer_pos()
        {
            let (x, y) = place.to_map(pos);
            shared.click_on_map(view, x, y);
        }
    }

    fn overlay(
        &self,
        painter: &egui::Painter,
        place: &Placement,
        view: &MissionView,
        shared: &Shared,
    ) {
        let font = egui::FontId::proportional(13.0);
        if self.show_detections {
            for d in &view.detections {
                let pts: Vec<Pos2> = footprint_corners(&d.footprint)
                    .iter()
                    .map(|&(x, y)| place.to_screen(x, y))
                    .collect();
                painter.add(egui::Shape::closed_line(
                    pts,
                    Stroke::new(1.0, Color32::WHITE),
                ));
            }
        }
        for s in &view.scaffolds {
            let f = &s.scaffold.footprint;
            let color = status_color(s.scaffold.status);
            let selected = shared.selected == Some(s.scaffold.id);
            let pts: Vec<Pos2> = footprint_corners(f)
                .iter()
                .map(|&(x, y)| place.to_screen(x, y))
                .collect();
            let width = if selected { 3.5 } else { 2.0 };
            painter.add(egui::Shape::closed_line(
                pts.clone(),
                Stroke::new(width, color),
            ));
            if selected {
                painter.add(egui::Shape::closed_line(
                    pts,
                    Stroke::new(1.0, Color32::WHITE),
                ));
            }
            let at = place.to_screen(f.center_x_m, f.center_y_m);
            let text = format!(
                "#{} {:.2} {}",
                s.scaffold.id,
                s.scaffold.score,
                status_word(s.scaffold.status)
            );
            let galley = painter.layout_no_wrap(text, font.clone(), color);
            let r = Rect::from_center_size(at, galley.size() + Vec2::splat(4.0));
            painter.rect_filled(r, 2.0, Color32::from_black_alpha(180));
            painter.galley(r.min + Vec2::splat(2.0), galley, color);
        }
        let path: Vec<Pos2> = view
            .path_in_map
            .iter()
            .map(|p| place.to_screen(p.x, p.y))
            .collect();
        if path.len() >= 2 {
            painter.add(egui::Shape::line(
                path,
                Stroke::new(2.0, Color32::from_rgb(0, 200, 255)),
            ));
        }
        for v in &view.tour {
            let c = place.to_screen(v.position_in_map.x, v.position_in_map.y);
            painter.circle_stroke(c, 4.0, Stroke::new(1.5, Color32::from_rgb(255, 0, 255)));
        }
        let traj: Vec<Pos2> = view
            .trajectory
            .iter()
            .map(|p| place.to_screen(f64::from(p[0]), f64::from(p[1])))
            .collect();
        if traj.len() >= 2 {
            painter.add(egui::Shape::line(
                traj,
                Stroke::new(1.0, Color32::from_white_alpha(160)),
            ));
        }
        if let Some(g) = view.goal {
            let c = place.to_screen(g.x, g.y);
            let s = Stroke::new(2.0, Color32::from_rgb(255, 220, 0));
            painter.line_segment([c - Vec2::splat(6.0), c + Vec2::splat(6.0)], s);
            painter.line_segment([c + Vec2::new(-6.0, 6.0), c + Vec2::new(6.0, -6.0)], s);
        }
        if let Some(pose) = view.pose {
            let c = place.to_screen(pose.translation.x, pose.translation.y);
            let yaw = pose.rotation.angle() as f32;
            let robot = Color32::from_rgb(255, 140, 0);
            painter.circle(c, 6.0, robot, Stroke::new(1.5, Color32::BLACK));
            painter.arrow(
                c,
                Vec2::new(yaw.cos(), -yaw.sin()) * 16.0,
                Stroke::new(2.5, robot),
            );
        }
    }
}
