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

use eframe::egui::Color32;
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
