//! The scaffold panel: the registry as a table (id, position, footprint, height, scan
//! distance, observations, status) with approve and reject, sort and filter, and the export of
//! the selected scaffold's points.
//!
//! Owns the sort column, the filter and the scroll to a selection made elsewhere.

use eframe::egui::{self, RichText};
use egui_extras::{Column, TableBuilder};
use sitescan_core::mission::Action;
use sitescan_core::scaffold::Status;

use super::map3d::status_word;
use super::{Shared, status_color};
use crate::ui::live::ScaffoldRow;
use crate::ui::view::MissionView;

#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum SortBy {
    Id,
    Height,
    Distance,
    Observations,
    Status,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum StatusFilter {
    All,
    /// Waiting for the operator.
    Detected,
    Approved,
    Rejected,
    Scanned,
}

#[derive(serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct ScaffoldPanel {
    pub sort_by: SortBy,
    pub descending: bool,
    pub filter: StatusFilter,
    #[serde(skip)]
    scrolled_to: Option<u32>,
}

impl Default for ScaffoldPanel {
    fn default() -> Self {
        Self {
            sort_by: SortBy::Id,
            descending: false,
            filter: StatusFilter::All,
            scrolled_to: None,
        }
    }
}

fn status_rank(s: Status) -> u8 {
    match s {
        Status::Detected => 0,
        Status::Approved => 1,
        Status::Scanned => 2,
        Status::Rejected => 3,
    }
}

impl ScaffoldPanel {
    /// The rows shown, filtered and sorted; the robot's distance is from its pose.
    fn rows<'v>(&self, view: &'v MissionView) -> Vec<(&'v ScaffoldRow, Option<f64>)> {
        let mut rows: Vec<_> = view
            .scaffolds
            .iter()
            .filter(|r| match self.filter {
                StatusFilter::All => true,
                StatusFilter::Detected => r.scaffold.status == Status::Detected,
                StatusFilter::Approved => r.scaffold.status == Status::Approved,
                StatusFilter::Rejected => r.scaffold.status == Status::Rejected,
                StatusFilter::Scanned => r.scaffold.status == Status::Scanned,
            })
            .map(|r| {
                let d = view.pose.map(|p| {
                    let f = &r.scaffold.footprint;
                    (f.center_x_m - p.translation.x).hypot(f.center_y_m - p.translation.y)
                });
                (r, d)
            })
            .collect();
        rows.sort_by(|(a, da), (b, db)| {
            let (a, b) = (&a.scaffold, &b.scaffold);
            let o = match self.sort_by {
                SortBy::Id => a.id.cmp(&b.id),
                SortBy::Height => a.height_m.total_cmp(&b.height_m),
                SortBy::Distance => da.unwrap_or(f64::MAX).total_cmp(&db.unwrap_or(f64::MAX)),
                SortBy::Observations => a.observations.cmp(&b.observations),
                SortBy::Status => status_rank(a.status).cmp(&status_rank(b.status)),
            };
            let o = o.then(a.id.cmp(&b.id));
            if self.descending { o.reverse() } else { o }
        });
        rows
    }

    pub fn ui(&mut self, ui: &mut egui::Ui, view: &MissionView, shared: &mut Shared) {
        let waiting = view
            .scaffolds
            .iter()
            .filter(|r| r.scaffold.status == Status::Detected)
            .count();
        ui.horizontal(|ui| {
            ui.label(format!(
                "{} scaffolds, {waiting} waiting for approval",
                view.scaffolds.len()
            ));
            ui.separator();
            egui::ComboBox::from_label("shown")
                .selected_text(format!("{:?}", self.filter).to_lowercase())
                .show_ui(ui, |ui| {
                    for f in [
                        StatusFilter::All,
                        StatusFilter::Detected,
                        StatusFilter::Approved,
                        StatusFilter::Rejected,
                        StatusFilter::Scanned,
                    ] {
                        ui.selectable_value(&mut self.filter, f, format!("{f:?}").to_lowercase());
                    }
                });
            if let Some(id) = shared.selected.filter(|id| view.scaffold(*id).is_some()) {
                ui.separator();
                if ui
                    .button(format!("export #{id} points…"))
                    .on_hover_text(
                        "the map points inside its footprint (grown by 0.3 m), as PLY or LAS",
                    )
                    .clicked()
                {
                    shared.export_request = Some(id);
                }
            }
        });
        let rows = self.rows(view);
        let selected_row = shared
            .selected
            .filter(|id| self.scrolled_to != Some(*id))
            .and_then(|id| rows.iter().position(|(r, _)| r.scaffold.id == id));
        self.scrolled_to = shared.selected;

        let mut table = TableBuilder::new(ui)
            .id_salt("scaffold table")
            .striped(true)
            .sense(egui::Sense::click())
            .cell_layout(egui::Layout::left_to_right(egui::Align::Center))
            .column(Column::exact(40.0))
            .column(Column::auto().at_least(90.0))
            .column(Column::auto().at_least(80.0))
            .column(Column::auto().at_least(50.0))
            .column(Column::auto().at_least(55.0))
            .column(Column::auto().at_least(55.0))
            .column(Column::auto().at_least(40.0))
            .column(Column::auto().at_least(70.0))
            .column(Column::remainder().at_least(120.0));
        if let Some(i) = selected_row {
            table = table.scroll_to_row(i, Some(egui::Align::Center));
        }
        let headers: [(&str, Option<SortBy>); 9] = [
            ("id", Some(SortBy::Id)),
            ("x, y (m)", None),
            ("footprint (m)", None),
            ("height", Some(SortBy::Height)),
            ("scan d", None),
            ("robot d", Some(SortBy::Distance)),
            ("obs", Some(SortBy::Observations)),
            ("status", Some(SortBy::Status)),
            ("decision", None),
        ];
        table
            .header(22.0, |mut header| {
                for (name, sort) in headers {
                    header.col(|ui| {
                        let Some(sort) = sort else {
                            ui.strong(name);
                            return;
                        };
                        let arrow = if self.sort_by == sort {
                            if self.descending { " v" } else { " ^" }
                        } else {
                            ""
                        };
                        if ui
                            .button(RichText::new(format!("{name}{arrow}")).strong())
                            .clicked()
                        {
                            if self.sort_by == sort {
                                self.descending = !self.descending;
                            } else {
                                self.sort_by = sort;
                                self.descending = false;
                            }
                        }
                    });
                }
            })
            .body(|mut body| {
                for (r, robot_d) in &rows {
                    let s = &r.scaffold;
                    let f = &s.footprint;
                    body.row(24.0, |mut row| {
                        row.set_selected(shared.selected == Some(s.id));
                        row.col(|ui| {
                            ui.label(format!("#{}", s.id));
                        });
                        row.col(|ui| {
                            ui.label(format!("{:.1}, {:.1}", f.center_x_m, f.center_y_m));
                        });
                        row.col(|ui| {
                            ui.label(format!("{:.1} x {:.1}", f.length_m, f.depth_m));
                        });
                        row.col(|ui| {
                            ui.label(format!("{:.1} m", s.height_m));
                        });
                        row.col(|ui| {
                            ui.label(
                                r.scan_distance_m
                                    .map_or("-".into(), |d| format!("{d:.1} m")),
                            );
                        });
                        row.col(|ui| {
                            ui.label(robot_d.map_or("-".into(), |d| format!("{d:.1} m")));
                        });
                        row.col(|ui| {
                            ui.label(s.observations.to_string());
                        });
                        row.col(|ui| {
                            ui.label(
                                RichText::new(status_word(s.status)).color(status_color(s.status)),
                            );
                        });
                        row.col(|ui| {
                            // The registry's legal moves: approve from detected; reject from
                            // anything but rejected (final).
                            // A recording has no robot to decide for: greyed out.
                            let live = view.replay.is_none();
                            ui.add_enabled_ui(live && s.status == Status::Detected, |ui| {
                                if ui.small_button(format!("approve #{}", s.id)).clicked() {
                                    shared.outbox.push(Action::Approve { scaffold: s.id });
                                }
                            });
                            ui.add_enabled_ui(live && s.status != Status::Rejected, |ui| {
                                if ui.small_button(format!("reject #{}", s.id)).clicked() {
                                    shared.outbox.push(Action::Reject { scaffold: s.id });
                                }
                            });
                        });
                        if row.response().clicked() {
                            shared.selected = Some(s.id);
                            self.scrolled_to = Some(s.id);
                        }
                    });
                }
            });
        if rows.is_empty() {
            ui.weak("no scaffold detected yet");
        }
    }
}
