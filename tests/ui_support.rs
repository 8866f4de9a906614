//! What the window tests share: the real app headless on the wgpu renderer (software Vulkan
//! here), and waiting on what it shows for sources that run in real time.

use std::time::{Duration, Instant};

use eframe::egui;
use eframe::egui_wgpu::RendererOptions;
use egui_kittest::Harness;
use egui_kittest::wgpu::{WgpuTestRenderer, create_render_state, default_wgpu_setup};
use sitescan_workstation::ui::WorkstationApp;
use sitescan_workstation::ui::live::{LiveSource, SiteChoice};

/// The window on the demo site, held (stepped only by the test), its source labelled `label`;
/// 1500 x 950 points, dark theme.
pub fn harness(label: &str) -> Harness<'static, WorkstationApp> {
    let render_state = create_render_state(default_wgpu_setup(), RendererOptions::PREDICTABLE);
    let source = LiveSource::stepped(SiteChoice::Demo).expect("the demo site starts");
    let ctx = egui::Context::default();
    let app = WorkstationApp::headless(&ctx, Some(&render_state), source, label.into());
    Harness::builder()
        .with_size([1500.0, 950.0])
        .with_context_setup(move |c| c.set_theme(egui::Theme::Dark))
        .renderer(WgpuTestRenderer::from_render_state(render_state))
        .build_ui_state(|ui, app: &mut WorkstationApp| app.frame_ui(ui), app)
}

/// Runs frames (a worker thread fills the view in real time) until `done` holds; panics after
/// `limit` with what the window had.
pub fn wait_for(
    h: &mut Harness<'static, WorkstationApp>,
    limit: Duration,
    what: &str,
    done: impl Fn(&WorkstationApp) -> bool,
) {
    let end = Instant::now() + limit;
    while Instant::now() < end {
        h.run_steps(1);
        if done(h.state()) {
            return;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let app = h.state();
    panic!(
        "not seen within {limit:?}: {what}; link {:?}, replay {:?}, state {:?}, {} map points, log {:#?}",
        app.view
            .link
            .as_ref()
            .map(|l| (&l.stats.state, &l.stats.last_error)),
        app.view
            .replay
            .as_ref()
            .map(|r| (r.read_s, r.cursor_s, r.done_reading)),
        app.view.state,
        app.view.map_points,
        app.view.log
    );
}
