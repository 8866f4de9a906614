//! The workstation's panels, each a struct that owns its state and draws itself with
//! `ui(&mut self, ui, view, shared)`, and the small context they share.
//!
//! Owns [`Shared`] (the selection, the goal-picking mode, the operator actions the panels asked
//! for this frame) and the colours of scaffold statuses. The panels read the mission only
//! through [`MissionView`]; they never talk to the source directly.

pub mod bev;
pub mod floor_plan;
pub mod log;
pub mod map3d;
pub mod plan;
pub mod plots;
pub mod scaffolds;
pub mod teleop;

use eframe::egui::{self, Color32, Rect, Vec2};
use sitescan_core::mission::Action;
use sitescan_core::scaffold::Status;

use super::view::MissionView;

/// What the panels share in one frame.
#[derive(Debug, Default)]
pub struct Shared {
    /// The scaffold selected everywhere (table, BEV, 3D).
    pub selected: Option<u32>,
    /// The next click on the BEV or the 3D ground sets the robot's goal.
    pub picking_goal: bool,
    /// Operator actions to send (the app sends them after the panels ran).
    pub outbox: Vec<Action>,
    /// A scaffold whose points the inspector wants in a file (the app asks where).
    pub export_request: Option<u32>,
}

impl Shared {
    /// A click on the map at (x, y): the goal when picking one, else the scaffold there (or
    /// none).
    pub fn click_on_map(&mut self, view: &MissionView, x_m: f64, y_m: f64) {
        if self.picking_goal {
            self.picking_goal = false;
            let yaw_rad = view.pose.map_or(0.0, |p| {
                (y_m - p.translation.y).atan2(x_m - p.translation.x)
            });
            self.outbox.push(Action::SetGoal { x_m, y_m, yaw_rad });
        } else {
            self.selected = view.scaffold_at(x_m, y_m);
        }
    }
}

/// The colour of a scaffold status, the same in every panel.
pub fn status_color(status: Status) -> Color32 {
    match status {
        Status::Detected => Color32::from_rgb(255, 200, 0),
        Status::Approved => Color32::from_rgb(60, 200, 255),
        Status::Rejected => Color32::from_rgb(150, 150, 150),
        Status::Scanned => Color32::from_rgb(60, 220, 90),
    }
}

/// Where a picture of `aspect` (width over height) goes in the response's rectangle: fitted,
/// then zoomed by the scroll wheel over it and moved by dragging (both kept in `zoom` and
/// `offset`). The BEV and the floor plan share it.
pub fn zoomed_image_rect(
    ui: &egui::Ui,
    response: &egui::Response,
    aspect: f32,
    zoom: &mut f32,
    offset: &mut Vec2,
) -> Rect {
    let rect = response.rect;
    let fit = if rect.width() / rect.height().max(1.0) > aspect {
        Vec2::new(rect.height() * aspect, rect.height())
    } else {
        Vec2::new(rect.width(), rect.width() / aspect)
    };
    if response.hovered() {
        let scroll = ui.input(|i| i.smooth_scroll_delta.y);
        if scroll != 0.0 {
            *zoom = (*zoom * (scroll * 0.004).exp()).clamp(0.5, 40.0);
        }
    }
    if response.dragged() {
        *offset += response.drag_delta();
    }
    Rect::from_center_size(rect.center() + *offset, fit * *zoom)
}
