//! The log panel: the mission's state changes, acknowledgements of operator commands and
//! warnings, newest at the bottom.

use eframe::egui;

use crate::ui::view::MissionView;

#[derive(Default)]
pub struct LogPanel;

impl LogPanel {
    pub fn ui(&mut self, ui: &mut egui::Ui, view: &MissionView) {
        egui::ScrollArea::vertical()
            .id_salt("log")
            .stick_to_bottom(true)
            .auto_shrink([false, false])
            .show(ui, |ui| {
                for line in &view.log {
                    ui.monospace(line);
                }
            });
    }
}
