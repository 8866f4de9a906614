//! The window's side of the live link: File > Connect to robot and File > Record to MCAP (the
//! dialogs and what their buttons do) and the link's part of the status bar.
//!
//! Owns [`ConnectDialog`] and the `WorkstationApp` methods that switch the source to a robot
//! and start or finish a recording; the link itself is `crate::link`, the feed `link_feed`.

use std::path::PathBuf;

use eframe::egui::{self, Color32, RichText};

use super::WorkstationApp;
use super::link_feed;
use super::live::SourceChoice;

/// What the connect dialog holds while it is open.
#[derive(Debug, Clone, Default)]
pub struct ConnectDialog {
    pub url: String,
    pub token: String,
}

impl WorkstationApp {
    /// Drops the current source and connects to a robot at `url` (`ws://HOST:PORT`); the
    /// view starts empty and fills from the robot.
    pub fn connect(&mut self, ctx: &egui::Context, url: &str, token: Option<String>) {
        let choice = SourceChoice::Link {
            url: url.trim().to_string(),
            token: token.filter(|t| !t.is_empty()),
        };
        let ctx = ctx.clone();
        self.source = choice.start(move || ctx.request_repaint());
        self.source_label = choice.label();
        self.is_link = true;
        self.view.reset();
        self.view
            .log
            .push_back(format!("source: {}", self.source_label));
    }

    /// Records the live link's session into `path` from now on, or finishes it (`None`).
    pub fn record(&mut self, path: Option<PathBuf>) {
        self.source.record(path);
    }

    /// Opens File > Connect to robot with this URL in it (tests; the menu opens it too).
    pub fn open_connect_dialog(&mut self, url: &str) {
        self.connect_dialog = Some(ConnectDialog {
            url: url.to_string(),
            token: String::new(),
        });
    }

    /// Opens File > Record with this path in it (tests; the menu opens it too).
    pub fn open_record_dialog(&mut self, path: &str) {
        self.record_dialog = Some(path.to_string());
    }

    /// Marks the source as a link (a window opened on `ws://...`).
    pub fn set_link_source(&mut self, is_link: bool) {
        self.is_link = is_link;
    }

    pub(super) fn dialogs_ui(&mut self, ctx: &egui::Context) {
        let mut connect_to = None;
        if let Some(d) = &mut self.connect_dialog {
            let mut open = true;
            egui::Window::new("Connect to robot")
                .collapsible(false)
                .resizable(false)
                .open(&mut open)
                .show(ctx, |ui| {
                    ui.label(
                        "A sitescan robot or any Foxglove WebSocket server (foxglove_bridge).",
                    );
                    egui::Grid::new("connect grid")
                        .num_columns(2)
                        .show(ui, |ui| {
                            ui.label("URL");
                            ui.add(
                                egui::TextEdit::singleline(&mut d.url)
                                    .hint_text("ws://127.0.0.1:8765")
                                    .desired_width(260.0),
                            );
                            ui.end_row();
                            ui.label("token");
                            ui.add(
                                egui::TextEdit::singleline(&mut d.token)
                                    .password(true)
                                    .hint_text("only if the robot asks for one")
                                    .desired_width(260.0),
                            );
                            ui.end_row();
                        });
                    let valid = d.url.trim().starts_with("ws://");
                    if !valid {
                        ui.label(
                            RichText::new("the URL starts with ws://")
                                .color(ui.visuals().warn_fg_color),
                        );
                    }
                    if ui
                        .add_enabled(valid, egui::Button::new("Connect"))
                        .clicked()
                    {
                        connect_to = Some(d.clone());
                    }
                });
            if !open {
                self.connect_dialog = None;
            }
        }
        if let Some(d) = connect_to {
            self.connect_dialog = None;
            self.connect(ctx, &d.url, Some(d.token));
        }
        let mut start = None;
        let mut browse = false;
        // The save dialog's answer, when it came.
        if let Some(rx) = &self.record_pick {
            match rx.try_recv() {
                Ok(picked) => {
                    self.record_pick = None;
                    if let (Some(p), Some(path)) = (picked, self.record_dialog.as_mut()) {
                        *path = p.display().to_string();
                    }
                }
                Err(std::sync::mpsc::TryRecvError::Disconnected) => self.record_pick = None,
                Err(std::sync::mpsc::TryRecvError::Empty) => {}
            }
        }
        if let Some(path) = &mut self.record_dialog {
            let mut open = true;
            egui::Window::new("Record the live session")
                .collapsible(false)
                .resizable(false)
                .open(&mut open)
                .show(ctx, |ui| {
                    ui.label("Every message that arrives from now on, as it came, into an MCAP.");
                    ui.horizontal(|ui| {
                        ui.label("file");
                        ui.add(egui::TextEdit::singleline(path).desired_width(320.0));
                        browse = ui.button("Browse…").clicked();
                    });
                    let valid = path.trim().ends_with(".mcap");
                    if ui
                        .add_enabled(valid, egui::Button::new("Start recording"))
                        .clicked()
                    {
                        start = Some(PathBuf::from(path.trim()));
                    }
                });
            if !open {
                self.record_dialog = None;
            }
        }
        if let Some(path) = start {
            self.record_dialog = None;
            self.record(Some(path));
        }
        if browse {
            self.pick_record_path();
        }
    }

    /// The system's save dialog for the recording, on its own thread (it must not hold the
    /// frame); the path it gives replaces the dialog's.
    fn pick_record_path(&mut self) {
        let name = self.record_dialog.clone().unwrap_or_default();
        let (tx, rx) = std::sync::mpsc::channel();
        let spawned = std::thread::Builder::new()
            .name("sitescan save dialog".into())
            .spawn(move || {
                let picked = rfd::FileDialog::new()
                    .set_title("Record the live session to")
                    .set_file_name(name)
                    .add_filter("MCAP", &["mcap"])
                    .save_file();
                let _ = tx.send(picked);
            });
        match spawned {
            Ok(_) => self.record_pick = Some(rx),
            Err(e) => self
                .view
                .log
                .push_back(format!("cannot open the save dialog: {e}")),
        }
    }
}

/// The link's state, latency, drops and pending commands, for the status bar.
pub(super) fn link_status_ui(ui: &mut egui::Ui, link: &link_feed::LinkStatus) {
    use crate::link::LinkState;
    let s = &link.stats;
    let (text, color) = match s.state {
        LinkState::Connected => (
            format!(
                "link up: {}",
                s.server_name.as_deref().unwrap_or(link.url.as_str())
            ),
            Color32::from_rgb(80, 200, 120),
        ),
        LinkState::Connecting => (
            format!("link: connecting to {}", link.url),
            Color32::from_rgb(255, 170, 0),
        ),
        LinkState::Down => (
            "LINK DOWN: reconnecting, showing what arrived".to_string(),
            Color32::from_rgb(255, 70, 60),
        ),
    };
    let mut hover = format!(
        "{}\nconnects: {}  retries: {}  acknowledged: {}",
        link.url, s.connects, s.retries, s.acked
    );
    if let Some(e) = &s.last_error {
        hover.push_str(&format!("\nlast error: {e}"));
    }
    ui.label(RichText::new(text).strong().color(color))
        .on_hover_text(hover);
    let latency = s
        .latency_ms
        .map_or("latency -".to_string(), |l| format!("latency {l:.0} ms"));
    ui.label(latency);
    ui.label(format!("dropped {}  malformed {}", s.dropped, s.malformed));
    if !s.pending.is_empty() {
        ui.label(
            RichText::new(format!("pending: {}", s.pending.join(", ")))
                .color(Color32::from_rgb(255, 170, 0)),
        )
        .on_hover_text("sent to the robot, not acknowledged yet (sent again every second)");
    }
    if let Some(path) = &s.recording {
        ui.label(
            RichText::new(" REC ")
                .strong()
                .color(Color32::WHITE)
                .background_color(Color32::from_rgb(200, 40, 30)),
        )
        .on_hover_text("recording every message that arrives");
        ui.label(path);
    }
}
