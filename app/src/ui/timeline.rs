//! The window's side of reviewing a recording: opening one (File > Open recording… through the
//! system's file dialog, a file dropped on the window, a path on the command line) and the
//! timeline bar (reading progress, play, pause, speed, scrub).
//!
//! Owns the `WorkstationApp` methods that switch the source to a recording and [`timeline_ui`];
//! reading and the snapshots are `replay`.

use std::path::{Path, PathBuf};
use std::sync::mpsc;

use eframe::egui::{self, Color32, RichText};

use super::WorkstationApp;
use super::live::{LiveSource, SourceChoice};
use super::replay::ReplayStatus;

/// Playback speeds offered (recorded seconds per second).
const SPEEDS: [f64; 6] = [0.5, 1.0, 2.0, 5.0, 10.0, 30.0];

/// The system's dialog for a recording (MCAP or bag) on its own thread (it must not hold the
/// frame); a later frame takes the choice (`None`: cancelled) from the channel.
pub(crate) fn pick_recording_file(title: &str) -> std::io::Result<mpsc::Receiver<Option<PathBuf>>> {
    let (tx, rx) = mpsc::channel();
    let title = title.to_string();
    std::thread::Builder::new()
        .name("sitescan file dialog".into())
        .spawn(move || {
            let picked = rfd::FileDialog::new()
                .set_title(title)
                .add_filter("recordings", &["mcap", "bag"])
                .add_filter("all files", &["*"])
                .pick_file();
            let _ = tx.send(picked);
        })?;
    Ok(rx)
}

impl WorkstationApp {
    /// Drops the current source and opens `path` for review; an error (not a recording, no
    /// clouds or poses in it) goes to the log and the previous view stays.
    pub fn open_recording(&mut self, ctx: &egui::Context, path: &Path) {
        let ctx2 = ctx.clone();
        match LiveSource::open_recording(path, move || ctx2.request_repaint()) {
            Ok(source) => {
                self.source = source;
                self.source_label = SourceChoice::Recording(path.to_path_buf()).label();
                self.is_link = false;
                self.view.reset();
                self.view
                    .log
                    .push_back(format!("source: {}", self.source_label));
            }
            Err(e) => {
                self.view
                    .log
                    .push_back(format!("cannot open {}: {e:#}", path.display()));
                self.open_error = Some(format!("{e:#}"));
            }
        }
    }

    /// File > Open recording…: the system's file dialog on its own thread (it must not hold
    /// the frame); the choice is picked up by a later frame.
    pub(super) fn pick_recording(&mut self) {
        match pick_recording_file("Open a recording") {
            Ok(rx) => self.file_pick = Some(rx),
            Err(e) => self.open_error = Some(format!("cannot open the file dialog: {e}")),
        }
    }

    /// A file picked in the dialog or dropped on the window opens; errors show in a window.
    pub(super) fn file_inputs(&mut self, ctx: &egui::Context) {
        if let Some(rx) = &self.file_pick {
            match rx.try_recv() {
                Ok(Some(path)) => {
                    self.file_pick = None;
                    self.open_recording(ctx, &path);
                }
                Ok(None) | Err(mpsc::TryRecvError::Disconnected) => self.file_pick = None,
                Err(mpsc::TryRecvError::Empty) => {}
            }
        }
        let dropped: Vec<PathBuf> = ctx.input(|i| {
            i.raw
                .dropped_files
                .iter()
                .map(|f| f.path().to_path_buf())
                .filter(|p| !p.as_os_str().is_empty())
                .collect()
        });
        if let Some(path) = dropped.first() {
            self.open_recording(ctx, path);
        }
        if ctx.input(|i| !i.raw.hovered_files.is_empty()) {
            egui::Area::new(egui::Id::unique("drop hint"))
                .anchor(egui::Align2::CENTER_CENTER, [0.0, 0.0])
                .show(ctx, |ui| {
                    ui.label(
                        RichText::new("drop a recording (MCAP or ROS 1 bag) to review it")
                            .size(22.0)
                            .strong()
                            .background_color(Color32::from_black_alpha(200)),
                    );
                });
        }
        let mut close = false;
        if let Some(e) = &self.open_error {
            egui::Window::new("Cannot open the recording")
                .collapsible(false)
                .resizable(false)
                .show(ctx, |ui| {
                    ui.label(e.as_str());
                    close = ui.button("OK").clicked();
                });
        }
        if close {
            self.open_error = None;
        }
    }

    /// Moves a recording's timeline to `time_s` (what the slider does; tests call it).
    pub fn seek_timeline(&mut self, time_s: f64) {
        self.source.seek(time_s);
    }

    /// The timeline bar of a recording (nothing for live sources).
    pub(super) fn timeline_ui(&mut self, ui: &mut egui::Ui) {
        let Some(status) = self.view.replay.clone() else {
            return;
        };
        if let Some(action) = timeline_ui(ui, &status) {
            match action {
                TimelineAction::Seek(t) => self.source.seek(t),
                TimelineAction::Play(speed) => self.source.set_speed(speed),
                TimelineAction::Pause => self.source.set_speed(0.0),
            }
        }
    }
}

/// What the timeline bar asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimelineAction {
    Seek(f64),
    Play(f64),
    Pause,
}

fn clock(t: f64) -> String {
    format!("{:02}:{:04.1}", (t / 60.0).floor(), t % 60.0)
}

/// The bar: reading progress while the file is read; play or pause, speed, the scrub slider
/// (while reading, it goes as far as what has been read) and the cursor's time.
pub fn timeline_ui(ui: &mut egui::Ui, s: &ReplayStatus) -> Option<TimelineAction> {
    let mut action = None;
    ui.horizontal(|ui| {
        if !s.done_reading {
            let fraction = if s.duration_s > 0.0 {
                (s.read_s / s.duration_s).clamp(0.0, 1.0) as f32
            } else {
                0.0
            };
            ui.label("reading");
            ui.add(
                egui::ProgressBar::new(fraction)
                    .desired_width(220.0)
                    .text(format!(
                        "{} of {} ({:.0} %)",
                        clock(s.read_s),
                        clock(s.duration_s),
                        fraction * 100.0
                    )),
            )
            .on_hover_text("the timeline goes anywhere in what has been read so far");
            ui.separator();
        }
        if s.playing {
            if ui.button("pause").clicked() {
                action = Some(TimelineAction::Pause);
            }
        } else if ui.button("play").clicked() {
            action = Some(TimelineAction::Play(s.speed));
        }
        let mut speed = s.speed;
        egui::ComboBox::from_id_salt("replay speed")
            .width(60.0)
            .selected_text(format!("{speed}x"))
            .show_ui(ui, |ui| {
                for v in SPEEDS {
                    ui.selectable_value(&mut speed, v, format!("{v}x"));
                }
            });
        if speed != s.speed {
            // A new speed plays at it.
            action = Some(TimelineAction::Play(speed));
        }
        ui.label(clock(s.cursor_s));
        let mut cursor = s.cursor_s;
        ui.spacing_mut().slider_width = (ui.available_width() - 90.0).max(100.0);
        let slider = ui.add(
            egui::Slider::new(&mut cursor, 0.0..=s.duration_s.max(1e-3))
                .show_value(false)
                .clamping(egui::SliderClamping::Always),
        );
        if slider.changed() {
            action = Some(TimelineAction::Seek(cursor));
        }
        ui.label(clock(s.duration_s));
    });
    if let Some(e) = &s.error {
        ui.label(RichText::new(e.as_str()).color(ui.visuals().warn_fg_color));
    }
    action
}
