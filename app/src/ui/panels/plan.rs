//! The plan panel: the mission state, the operator's goal, the tour of viewpoints, and the
//! buttons that steer the mission (replan, set goal, clear goal, pause, resume, emergency stop).
//!
//! Owns nothing but its drawing: every button becomes an operator action in [`Shared`].

use eframe::egui::{self, Color32, RichText};
use sitescan_core::mission::{Action, MissionState};

use super::Shared;
use crate::ui::live::state_name;
use crate::ui::view::MissionView;

#[derive(Default)]
pub struct PlanPanel;

/// The big red button (also in the top bar, and on Esc).
pub fn emergency_stop_button(ui: &mut egui::Ui, shared: &mut Shared) {
    let button = egui::Button::new(
        RichText::new("  EMERGENCY STOP (Esc)  ")
            .strong()
            .color(Color32::WHITE),
    )
    .fill(Color32::from_rgb(200, 30, 30));
    if ui.add(button).clicked() {
        shared.outbox.push(Action::EmergencyStop);
    }
}

impl PlanPanel {
    pub fn ui(&mut self, ui: &mut egui::Ui, view: &MissionView, shared: &mut Shared) {
        ui.horizontal(|ui| {
            ui.label("state:");
            let color = match view.state {
                MissionState::Stopped => Color32::from_rgb(255, 70, 60),
                MissionState::Teleop | MissionState::Paused => Color32::from_rgb(255, 170, 0),
                _ => ui.visuals().strong_text_color(),
            };
            ui.label(RichText::new(state_name(&view.state)).strong().color(color));
        });
        // A recording has no robot to command: the controls show, greyed out, and say why.
        let live = view.replay.is_none();
        ui.horizontal_wrapped(|ui| {
            if !live {
                ui.disable();
            }
            if ui.button("replan (R)").clicked() {
                shared.outbox.push(Action::Replan);
            }
            let pick = ui.selectable_label(shared.picking_goal, "set goal by click (G)");
            if pick.clicked() {
                shared.picking_goal = !shared.picking_goal;
            }
            if ui.button("clear goal").clicked() {
                shared.outbox.push(Action::ClearGoal);
            }
            if ui.button("pause (P)").clicked() {
                shared.outbox.push(Action::Pause);
            }
            if ui.button("resume").clicked() {
                shared.outbox.push(Action::Resume);
            }
        });
        emergency_stop_button(ui, shared);
        ui.separator();
        match view.goal {
            Some(g) => ui.label(format!(
                "operator goal: x {:.1} m, y {:.1} m (before the tour)",
                g.x, g.y
            )),
            None => ui.weak("no operator goal: the robot follows the tour"),
        };
        ui.label(RichText::new(format!("tour: {} viewpoints", view.tour.len())).strong());
        egui::ScrollArea::vertical().id_salt("tour").show(ui, |ui| {
            for (i, v) in view.tour.iter().enumerate() {
                let text = format!(
                    "{:2}. scaffold #{}  at ({:.1}, {:.1})  d {:.1} m",
                    i + 1,
                    v.scaffold_id,
                    v.position_in_map.x,
                    v.position_in_map.y,
                    v.distance_m
                );
                let selected = shared.selected == Some(v.scaffold_id);
                if ui
                    .selectable_label(selected, RichText::new(text).monospace())
                    .clicked()
                {
                    shared.selected = Some(v.scaffold_id);
                }
            }
            if view.tour.is_empty() {
                ui.weak("no viewpoints planned yet");
            }
        });
    }
}
