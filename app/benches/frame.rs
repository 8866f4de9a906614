//! The workstation's CPU time per frame with a large map, and what it uploads per frame.
//!
//!   cargo bench -p sitescan --bench frame -- [POINTS] [RECORDING.mcap]
//!
//! Drives the real app headless (egui_kittest with the wgpu renderer; here Mesa's lavapipe, a
//! software Vulkan, so the raster itself is CPU work too and is not counted). With POINTS map
//! points (default 20 M, a synthetic site-sized cloud) in the view: the app's update (the UI
//! pass: panels, tiles, tessellation) and the 3D view's prepare (uploads and command encoding)
//! per frame, and the bytes uploaded per frame while the map is static and while it grows by
//! one OS1-128 sweep (131 072 points) per frame, as at 10 Hz. With a recording: the time from
//! opening it to the first frame that shows its map. Rerun's published reference is 17.7 ms of
//! CPU per frame for 4.6 M points.

use std::time::{Duration, Instant};

use eframe::egui;
use eframe::egui_wgpu::RendererOptions;
use egui_kittest::Harness;
use egui_kittest::wgpu::{WgpuTestRenderer, create_render_state, default_wgpu_setup};
use sitescan_workstation::ui::WorkstationApp;
use sitescan_workstation::ui::live::{LiveSource, SiteChoice};

const SWEEP_POINTS: usize = 131_072;

fn harness() -> Harness<'static, WorkstationApp> {
    let render_state = create_render_state(default_wgpu_setup(), RendererOptions::PREDICTABLE);
    // Never stepped: the view holds what the benchmark puts in it.
    let source = LiveSource::stepped(SiteChoice::Demo).expect("the demo site starts");
    let ctx = egui::Context::default();
    let app = WorkstationApp::headless(&ctx, Some(&render_state), source, "benchmark".into());
    Harness::builder()
        .with_size([1600.0, 1000.0])
        .renderer(WgpuTestRenderer::from_render_state(render_state))
        .build_ui_state(|ui, app: &mut WorkstationApp| app.frame_ui(ui), app)
}

/// Points of a 120 m x 120 m site: ground and walls, deterministic (a small LCG).
fn synthetic(n: usize, seed: u64) -> Vec<[f32; 4]> {
    let mut s = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
    let mut next = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 33) as f32) / (1u64 << 31) as f32
    };
    (0..n)
        .map(|i| {
            let (x, y) = (next() * 120.0 - 60.0, next() * 120.0 - 60.0);
            let z = if i % 3 == 0 {
                next() * 12.0
            } else {
                next() * 0.2
            };
            [x, y, z, next() * 1000.0]
        })
        .collect()
}

fn add_points(h: &mut Harness<'static, WorkstationApp>, points: &[[f32; 4]]) {
    let app = h.state_mut();
    if let Ok(mut store) = app.view.points.write() {
        store.extend(points);
    }
    app.view.map_points += points.len();
    app.view.map_version += 1;
}

struct FrameStats {
    update_ms: Vec<f64>,
    prepare_ms: Vec<f64>,
    bytes: Vec<u64>,
}

/// `frames` frames: the UI pass timed alone, then the render (whose prepare the counter times).
fn frames(
    h: &mut Harness<'static, WorkstationApp>,
    frames: usize,
    grow: bool,
    seed: u64,
) -> FrameStats {
    let mut stats = FrameStats {
        update_ms: Vec::new(),
        prepare_ms: Vec::new(),
        bytes: Vec::new(),
    };
    for k in 0..frames {
        if grow {
            add_points(h, &synthetic(SWEEP_POINTS, seed + k as u64));
        }
        let bytes_before = h.state().upload_counter().point_bytes();
        let (n0, ns0) = h.state().upload_counter().prepare_time();
        let started = Instant::now();
        h.step();
        stats.update_ms.push(started.elapsed().as_secs_f64() * 1e3);
        if let Err(e) = h.render() {
            eprintln!("render failed: {e}");
        }
        let (n1, ns1) = h.state().upload_counter().prepare_time();
        if n1 > n0 {
            stats
                .prepare_ms
                .push((ns1 - ns0) as f64 / (n1 - n0) as f64 / 1e6);
        }
        stats
            .bytes
            .push(h.state().upload_counter().point_bytes() - bytes_before);
    }
    stats
}

fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

fn report(what: &str, s: &FrameStats) {
    let bytes = s.bytes.iter().sum::<u64>() as f64 / s.bytes.len().max(1) as f64;
    let (update, prepare) = (median(&s.update_ms), median(&s.prepare_ms));
    println!(
        "| {what} | {update:.2} | {prepare:.2} | {:.2} | {bytes:.0} |",
        update + prepare
    );
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let points: usize = args
        .first()
        .and_then(|a| a.parse().ok())
        .unwrap_or(20_000_000);
    if points > 0 {
        map_frames(points);
    }
    if let Some(file) = args.get(1) {
        first_frame_of(std::path::Path::new(file));
    }
}

fn map_frames(points: usize) {
    let mut h = harness();
    h.run_steps(3);
    let load = Instant::now();
    for part in synthetic(points, 7).chunks(1 << 20) {
        add_points(&mut h, part);
    }
    println!(
        "{points} points made in {:.1} s",
        load.elapsed().as_secs_f64()
    );
    let first = Instant::now();
    let upload = frames(&mut h, 1, false, 0);
    println!(
        "first frame with the map: {:.0} ms wall (update {:.1} ms, prepare {:.1} ms, {:.0} MB uploaded)",
        first.elapsed().as_secs_f64() * 1e3,
        upload.update_ms[0],
        upload.prepare_ms.first().copied().unwrap_or(f64::NAN),
        upload.bytes[0] as f64 / 1e6
    );
    println!(
        "| {points} points | update ms (median) | prepare ms | CPU ms per frame | bytes uploaded per frame |"
    );
    println!("|---|---|---|---|---|");
    report("static map", &frames(&mut h, 10, false, 0));
    report(
        "growing by one OS1-128 sweep per frame",
        &frames(&mut h, 10, true, 100),
    );
}

fn first_frame_of(path: &std::path::Path) {
    // `cargo bench` runs in app/: a relative path is taken from where the command was typed.
    let size = match std::fs::metadata(path) {
        Ok(m) => m.len(),
        Err(e) => {
            eprintln!("{}: {e} (give an absolute path)", path.display());
            std::process::exit(1);
        }
    };
    {
        let mut h = harness();
        h.run_steps(2);
        let ctx = h.ctx.clone();
        let started = Instant::now();
        h.state_mut().open_recording(&ctx, path);
        let limit = started + Duration::from_secs(600);
        while Instant::now() < limit {
            h.run_steps(1);
            if h.state().view.map_points > 0 {
                break;
            }
            if h.state()
                .view
                .log
                .iter()
                .any(|l| l.starts_with("cannot open"))
            {
                eprintln!("{:?}", h.state().view.log);
                std::process::exit(1);
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        println!(
            "{} ({:.2} GB): first frame with its map {:.0} ms after opening ({} points)",
            path.display(),
            size as f64 / 1e9,
            started.elapsed().as_secs_f64() * 1e3,
            h.state().view.map_points
        );
    }
}
