//! The operator workstation: an eframe + wgpu window over a live source.
//!
//! Owns [`WorkstationApp`] (the source, the view built from its updates, the panels in their
//! dock layout, the menu, the shortcuts, the status bar, the persisted settings), [`run`] (the
//! window) and the `--screenshot` mode. The mission runs on the source's worker thread; the UI
//! only polls its updates and sends commands, so it never waits on the mission.
//!
//! Shortcuts: Esc emergency stop (always, even while typing), Space held = teleop dead-man with
//! W A S D / arrows, P pause / resume, R replan, G pick a goal on the map, T top view,
//! F follow the robot, Ctrl+Shift+L reset the layout.

mod export;
pub mod layout;
mod link_dialogs;
pub mod link_feed;
pub mod live;
pub mod panels;
pub mod replay;
mod timeline;
pub mod view;

use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use eframe::egui::{self, Color32, Key, RichText};
use sitescan_core::mission::{Action, MissionState, OperatorCommand};

use crate::renderer::{GpuScene, UploadCounter};
use layout::{Behavior, Pane, Panels, default_tree, has_every_pane};
use link_dialogs::{ConnectDialog, link_status_ui};
use live::{LiveSource, SourceChoice, operator_command, state_name};
use panels::Shared;
use panels::plan::emergency_stop_button;
use view::MissionView;

const STORAGE_KEY: &str = "sitescan workstation";

#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum ThemeChoice {
    Dark,
    Light,
}

/// What is saved between runs (eframe persistence).
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(default)]
struct Persisted {
    theme: ThemeChoice,
    sim_speed: f64,
    tree: egui_tiles::Tree<Pane>,
    panels: Panels,
}

impl Default for Persisted {
    fn default() -> Self {
        Self {
            theme: ThemeChoice::Dark,
            sim_speed: 1.0,
            tree: default_tree(),
            panels: Panels::new(),
        }
    }
}

/// A screenshot to take once the window has run this long.
pub struct ScreenshotPlan {
    pub path: PathBuf,
    pub after_s: f64,
    /// Set when the screenshot was written (Ok) or failed.
    pub result: Arc<Mutex<Option<anyhow::Result<()>>>>,
}

pub struct WorkstationApp {
    source: LiveSource,
    source_label: String,
    pub view: MissionView,
    pub shared: Shared,
    pub panels: Panels,
    tree: egui_tiles::Tree<Pane>,
    theme: ThemeChoice,
    sim_speed: f64,
    counter: Arc<UploadCounter>,
    next_command: u64,
    /// Every command sent, in order (the log and the tests read it).
    pub sent: Vec<OperatorCommand>,
    screenshot: Option<ScreenshotPlan>,
    screenshot_requested: bool,
    started: Instant,
    frame_ms: f32,
    /// Whether settings are read from and written to storage (not for screenshots and tests).
    persist: bool,
    /// The File > Connect to robot dialog, while open.
    connect_dialog: Option<ConnectDialog>,
    /// The File > Record dialog (the MCAP path), while open.
    record_dialog: Option<String>,
    /// The record dialog's "Browse…" answer, while the system's dialog is open.
    record_pick: Option<std::sync::mpsc::Receiver<Option<PathBuf>>>,
    /// Whether the source is a link (recording is offered then).
    is_link: bool,
    /// The file dialog's answer, while it is open.
    file_pick: Option<std::sync::mpsc::Receiver<Option<PathBuf>>>,
    /// Why the last recording could not be opened (shown until dismissed).
    open_error: Option<String>,
    /// The save dialog's answer for an export, while it is open.
    export_pick: Option<std::sync::mpsc::Receiver<Option<(u32, PathBuf)>>>,
    /// Finished exports (the log says what came of them).
    exports: std::sync::mpsc::Receiver<export::ExportResult>,
    exports_tx: std::sync::mpsc::Sender<export::ExportResult>,
}

impl WorkstationApp {
    /// The app of the window on a source, installing the 3D renderer into its render state.
    pub fn new(
        cc: &eframe::CreationContext<'_>,
        source: LiveSource,
        source_label: String,
        persist: bool,
    ) -> Self {
        let stored: Option<Persisted> = if persist {
            cc.storage.and_then(|s| eframe::get_value(s, STORAGE_KEY))
        } else {
            None
        };
        Self::with_settings(
            &cc.egui_ctx,
            cc.wgpu_render_state.as_ref(),
            source,
            source_label,
            persist,
            stored,
        )
    }

    /// The app without a window (tests): default settings, nothing persisted, the 3D renderer
    /// installed into `render_state`. Draw a frame with [`WorkstationApp::frame_ui`].
    pub fn headless(
        ctx: &egui::Context,
        render_state: Option<&eframe::egui_wgpu::RenderState>,
        source: LiveSource,
        source_label: String,
    ) -> Self {
        Self::with_settings(ctx, render_state, source, source_label, false, None)
    }

    fn with_settings(
        ctx: &egui::Context,
        render_state: Option<&eframe::egui_wgpu::RenderState>,
        source: LiveSource,
        source_label: String,
        persist: bool,
        stored: Option<Persisted>,
    ) -> Self {
        let counter = UploadCounter::shared();
        match render_state {
            Some(rs) => GpuScene::install(rs, counter.clone()),
            None => log::error!("no wgpu render state: the 3D view stays empty"),
        }
        let mut p = stored.unwrap_or_default();
        if !has_every_pane(&p.tree) {
            p.tree = default_tree();
        }
        let (exports_tx, exports) = std::sync::mpsc::channel();
        let mut app = Self {
            source,
            source_label,
            view: MissionView::default(),
            shared: Shared::default(),
            panels: p.panels,
            tree: p.tree,
            theme: p.theme,
            sim_speed: p.sim_speed,
            counter,
            next_command: 1,
            sent: Vec::new(),
            screenshot: None,
            screenshot_requested: false,
            started: Instant::now(),
            frame_ms: 0.0,
            persist,
            connect_dialog: None,
            record_dialog: None,
            record_pick: None,
            is_link: false,
            file_pick: None,
            open_error: None,
            export_pick: None,
            exports,
            exports_tx,
        };
        if let LiveSource::Failed(e) = &app.source {
            app.open_error = Some(e.clone());
        }
        app.source.set_speed(app.sim_speed);
        app.apply_theme(ctx);
        app
    }

    pub fn with_screenshot(mut self, plan: ScreenshotPlan) -> Self {
        self.screenshot = Some(plan);
        self
    }

    /// Bytes uploaded to the GPU so far, by kind.
    pub fn upload_counter(&self) -> &UploadCounter {
        &self.counter
    }

    /// Steps a stepped source (tests) `n` times; its updates are applied on the next frame.
    pub fn step_source(&mut self, n: usize) {
        self.source.step(n);
    }

    fn apply_theme(&self, ctx: &egui::Context) {
        ctx.set_theme(match self.theme {
            ThemeChoice::Dark => egui::Theme::Dark,
            ThemeChoice::Light => egui::Theme::Light,
        });
    }

    fn send(&mut self, action: Action) {
        if self.view.replay.is_some() {
            // A recording has no robot behind it: say so rather than drop it silently.
            self.view.log.push_back(format!(
                "{action:?}: not sent, this is a recording (connect to a robot or open a live site to command one)"
            ));
            return;
        }
        let command = operator_command(self.next_command, action);
        self.next_command += 1;
        self.sent.push(command.clone());
        self.source.send(command);
    }

    fn shortcuts(&mut self, ctx: &egui::Context) {
        let typing = ctx.egui_wants_keyboard_input();
        let (esc, p, r, g, t, f, reset) = ctx.input(|i| {
            let ctrl_shift = i.modifiers.command && i.modifiers.shift;
            (
                i.key_pressed(Key::Escape),
                !typing && i.key_pressed(Key::P),
                !typing && i.key_pressed(Key::R),
                !typing && i.key_pressed(Key::G),
                !typing && i.key_pressed(Key::T),
                !typing && i.key_pressed(Key::F),
                ctrl_shift && i.key_pressed(Key::L),
            )
        });
        if esc {
            self.shared.outbox.push(Action::EmergencyStop);
        }
        if p {
            let action = if self.view.state == MissionState::Paused {
                Action::Resume
            } else {
                Action::Pause
            };
            self.shared.outbox.push(action);
        }
        if r {
            self.shared.outbox.push(Action::Replan);
        }
        if g {
            self.shared.picking_goal = !self.shared.picking_goal;
        }
        if t {
            self.panels.map3d.camera.top_view();
        }
        if f {
            self.panels.map3d.follow_robot = !self.panels.map3d.follow_robot;
        }
        if reset {
            self.tree = default_tree();
        }
    }

    fn menu_ui(&mut self, ui: &mut egui::Ui) {
        egui::MenuBar::new().ui(ui, |ui| {
            ui.menu_button("File", |ui| {
                ui.label(format!("source: {}", self.source_label));
                if ui
                    .button("Open recording…")
                    .on_hover_text("an MCAP or ROS 1 bag to review (or drop it on the window)")
                    .clicked()
                {
                    self.pick_recording();
                }
                if ui.button("Connect to robot…").clicked() {
                    self.connect_dialog = Some(ConnectDialog {
                        url: "ws://127.0.0.1:8765".into(),
                        token: String::new(),
                    });
                }
                let recording = self
                    .view
                    .link
                    .as_ref()
                    .and_then(|l| l.stats.recording.clone());
                match recording {
                    Some(path) => {
                        if ui.button(format!("Stop recording {path}")).clicked() {
                            self.record(None);
                        }
                    }
                    None => {
                        if ui
                            .add_enabled(self.is_link, egui::Button::new("Record to MCAP…"))
                            .on_disabled_hover_text("recording is for a live link; `sitescan run --out` records a simulated mission")
                            .clicked()
                        {
                            let stamp = std::time::SystemTime::now()
                                .duration_since(std::time::UNIX_EPOCH)
                                .map_or(0, |d| d.as_secs());
                            self.record_dialog = Some(format!("sitescan-live-{stamp}.mcap"));
                        }
                    }
                }
                ui.separator();
                if ui.button("Quit").clicked() {
                    ui.ctx().send_viewport_cmd(egui::ViewportCommand::Close);
                }
            });
            ui.menu_button("View", |ui| {
                ui.label("theme");
                let before = self.theme;
                ui.radio_value(&mut self.theme, ThemeChoice::Dark, "dark");
                ui.radio_value(&mut self.theme, ThemeChoice::Light, "light");
                if self.theme != before {
                    self.apply_theme(ui.ctx());
                }
                ui.separator();
                if ui.button("reset layout (Ctrl+Shift+L)").clicked() {
                    self.tree = default_tree();
                }
            });
            ui.menu_button("Simulation", |ui| {
                for speed in [0.0, 0.5, 1.0, 2.0, 5.0] {
                    let label = if speed == 0.0 {
                        "hold".to_string()
                    } else {
                        format!("{speed}x real time")
                    };
                    if ui.radio_value(&mut self.sim_speed, speed, label).clicked() {
                        self.source.set_speed(self.sim_speed);
                    }
                }
            });
            ui.menu_button("Help", |ui| {
                ui.label("Esc: emergency stop (always)");
                ui.label("Space held + W A S D / arrows: drive (dead-man)");
                ui.label("P: pause / resume   R: replan   G: set goal by click");
                ui.label("T: top view   F: follow robot");
                ui.label("3D: drag to orbit, right-drag to pan, scroll to zoom");
                ui.label("BEV: click a scaffold to select it, scroll to zoom");
            });
            ui.separator();
            let state_color = match self.view.state {
                MissionState::Stopped => Color32::from_rgb(255, 70, 60),
                MissionState::Teleop | MissionState::Paused => Color32::from_rgb(255, 170, 0),
                _ => ui.visuals().strong_text_color(),
            };
            ui.label(
                RichText::new(format!("robot: {}", state_name(&self.view.state)))
                    .strong()
                    .color(state_color),
            );
            ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                emergency_stop_button(ui, &mut self.shared);
                if self.view.state.is_held() && ui.button("resume").clicked() {
                    self.shared.outbox.push(Action::Resume);
                }
            });
        });
    }

    fn status_bar_ui(&self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.label(format!("source: {}", self.source_label));
            ui.separator();
            if let Some(link) = &self.view.link {
                link_status_ui(ui, link);
                ui.separator();
            }
            ui.label(format!("robot: {}", state_name(&self.view.state)));
            ui.separator();
            let t = self.view.time_s;
            ui.label(format!(
                "mission time {:02}:{:04.1}",
                (t / 60.0).floor(),
                t % 60.0
            ));
            ui.separator();
            ui.label(format!("map {} points", self.view.map_points));
            ui.separator();
            ui.label(format!("{} scaffolds", self.view.scaffolds.len()));
            ui.separator();
            let fps = if self.frame_ms > 0.0 {
                1000.0 / self.frame_ms
            } else {
                0.0
            };
            ui.label(format!("{fps:.0} fps"));
            ui.separator();
            ui.label(format!(
                "GPU uploads: map {:.1} MB, lines {:.1} kB",
                self.counter.point_bytes() as f64 / 1e6,
                self.counter.line_bytes() as f64 / 1e3
            ));
            if self.view.done {
                ui.separator();
                ui.label(RichText::new("mission done").strong());
            }
        });
    }

    fn screenshot_step(&mut self, ctx: &egui::Context) {
        let Some(plan) = &self.screenshot else {
            return;
        };
        if !self.screenshot_requested && self.started.elapsed().as_secs_f64() >= plan.after_s {
            self.screenshot_requested = true;
            let (path, result, ctx2) = (plan.path.clone(), plan.result.clone(), ctx.clone());
            ctx.request_screenshot(move |image| {
                let written = write_png(&path, &image);
                if let Ok(mut slot) = result.lock() {
                    *slot = Some(written);
                }
                ctx2.send_viewport_cmd(egui::ViewportCommand::Close);
                ctx2.request_repaint();
            });
        }
        ctx.request_repaint();
    }
}

fn write_png(path: &std::path::Path, image: &egui::ColorImage) -> anyhow::Result<()> {
    use anyhow::Context;
    let [w, h] = image.size;
    let file =
        std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), w as u32, h as u32);
    encoder.set_color(png::ColorType::Rgba);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder
        .write_header()
        .with_context(|| format!("writing {}", path.display()))?;
    let bytes: Vec<u8> = image
        .pixels
        .iter()
        .flat_map(|c| c.to_srgba_unmultiplied())
        .collect();
    writer
        .write_image_data(&bytes)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

impl eframe::App for WorkstationApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.frame_ui(ui);
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        if !self.persist {
            return;
        }
        let p = Persisted {
            theme: self.theme,
            sim_speed: self.sim_speed,
            tree: self.tree.clone(),
            panels: std::mem::take(&mut self.panels),
        };
        eframe::set_value(storage, STORAGE_KEY, &p);
        self.panels = p.panels;
    }
}

impl WorkstationApp {
    /// One frame of the whole window.
    pub fn frame_ui(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        let frame_started = Instant::now();
        for mut update in self.source.poll() {
            if let Some(floor_plan) = update.floor_plan.take() {
                self.panels.floor_plan.show_link_map(floor_plan);
            }
            self.view.apply(update);
        }
        self.shortcuts(&ctx);
        self.panels.teleop.drive(&ctx, &mut self.shared);

        egui::Panel::top("menu").show(ui, |ui| self.menu_ui(ui));
        egui::Panel::bottom("status").show(ui, |ui| self.status_bar_ui(ui));
        if self.view.replay.is_some() {
            egui::Panel::bottom("timeline").show(ui, |ui| self.timeline_ui(ui));
        }
        egui::CentralPanel::default().show(ui, |ui| {
            let mut behavior = Behavior {
                panels: &mut self.panels,
                view: &self.view,
                shared: &mut self.shared,
            };
            self.tree.ui(&mut behavior, ui);
        });

        self.dialogs_ui(&ctx);
        self.file_inputs(&ctx);
        self.export_requested();
        self.export_progress();
        for action in std::mem::take(&mut self.shared.outbox) {
            self.send(action);
        }
        self.screenshot_step(&ctx);
        let ms = frame_started.elapsed().as_secs_f32() * 1e3;
        let dt_ms = ctx.input(|i| i.stable_dt) * 1e3;
        self.frame_ms = dt_ms.max(ms);
        // The worker wakes the UI on every update; this keeps the clock and plots moving
        // while it holds.
        ctx.request_repaint_after(std::time::Duration::from_millis(250));
    }
}

/// How the window is opened.
pub struct RunOptions {
    pub source: SourceChoice,
    pub screenshot: Option<(PathBuf, f64)>,
}

/// Opens the workstation window on a live simulated site; returns when it is closed.
pub fn run(options: RunOptions) -> anyhow::Result<()> {
    let screenshot_result = Arc::new(Mutex::new(None));
    let screenshot = options.screenshot.clone();
    let persist = screenshot.is_none();
    let native = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("sitescan workstation")
            .with_inner_size([1600.0, 1000.0])
            .with_min_inner_size([800.0, 500.0]),
        persist_window: persist,
        ..Default::default()
    };
    let result = screenshot_result.clone();
    let choice = options.source.clone();
    eframe::run_native(
        "sitescan",
        native,
        Box::new(move |cc| {
            let ctx = cc.egui_ctx.clone();
            let source = choice.start(move || ctx.request_repaint());
            let mut app = WorkstationApp::new(cc, source, choice.label(), persist);
            app.set_link_source(matches!(choice, SourceChoice::Link { .. }));
            if let Some((path, after_s)) = screenshot {
                app = app.with_screenshot(ScreenshotPlan {
                    path,
                    after_s,
                    result,
                });
            }
            Ok(Box::new(app))
        }),
    )
    .map_err(|e| anyhow::anyhow!("the workstation window: {e}"))?;
    if let Some((path, _)) = options.screenshot {
        let taken = screenshot_result.lock().ok().and_then(|mut s| s.take());
        match taken {
            Some(r) => r?,
            None => anyhow::bail!(
                "the window closed before the screenshot {} was taken",
                path.display()
            ),
        }
    }
    Ok(())
}
