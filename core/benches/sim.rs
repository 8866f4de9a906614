//! Simulator speed: simulated seconds per wall second of the OS1-128 robot dog walking its
//! survey route on site 0, on one thread and on all cores, and rays per second of the sweeps.
//!
//! `cargo bench -p sitescan-core --bench sim -- [SECONDS] [sensor|whole]` (default 30 simulated
//! seconds; `sensor`: the sensor alone, `whole`: the whole simulation on one thread, each alone
//! for a profiler).
//! Also the OS1-128 sensor model alone: sweeps from poses along the same route, one thread.
//! Times are wall time and, for one thread, the thread's CPU time (which a busy machine
//! disturbs less). Results go to BENCHMARKS.md by hand, with the machine.

use std::time::Instant;

use nalgebra::{Point2, Translation3, UnitQuaternion, Vector3};
use rayon::prelude::*;
use sitescan_core::sim::fan::{Fan, FanScratch};
use sitescan_core::sim::lidar::ColumnBlock;
use sitescan_core::sim::survey::{FreeGrid, survey_route, survey_stops};
use sitescan_core::sim::{
    ColumnRunner, RobotKind, RobotParams, Sequential, SimConfig, SimEvent, Simulation, Site,
    SiteConfig, Terrain,
};
use sitescan_core::sim::{LidarSweep, Os1Config, Os1Lidar, RayCaster};
use sitescan_core::types::{Pose3, RobotCommand, Time};

struct Parallel;

impl ColumnRunner for Parallel {
    fn run(&self, n: usize, block: &(dyn Fn(usize) -> ColumnBlock + Sync)) -> Vec<ColumnBlock> {
        (0..n).into_par_iter().map(block).collect()
    }
}

fn route(site: &Site) -> Vec<Point2<f64>> {
    let p = RobotParams::dog();
    let r = &site.truth.region;
    let grid = FreeGrid::build(
        &site.world,
        |x, y| site.world.ground_height_m(x, y),
        Point2::new(r.min_x_m, r.min_y_m),
        Point2::new(r.max_x_m, r.max_y_m),
        0.25,
        Vector3::new(
            p.body_half_extents_m.x + 0.25,
            p.body_half_extents_m.y + 0.25,
            p.body_half_extents_m.z,
        ),
        p.body_height_m,
    );
    survey_route(&grid, Point2::new(0.0, 0.0), &survey_stops(&site.truth)).0
}

/// CPU seconds this thread has run (Linux schedstat), or `None` elsewhere.
fn thread_cpu_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    Some(stat.split_whitespace().next()?.parse::<f64>().ok()? * 1e-9)
}

/// OS1-128 sweeps alone from `sweeps` poses along the route (sensor 0.6 m above the ground,
/// pitched 3 deg down, turning with the route): (wall s, CPU s, returns).
fn sensor_alone(site: &Site, sweeps: usize) -> (f64, Option<f64>, u64) {
    let path = route(site);
    let mut lidar = Os1Lidar::new(Os1Config::default(), 7);
    let poses: Vec<Pose3> = (0..sweeps)
        .map(|k| {
            let i = (k * path.len().max(1)) / sweeps.max(1);
            let (p, q) = (
                path[i.min(path.len() - 1)],
                path[(i + 1).min(path.len() - 1)],
            );
            let yaw = (q.y - p.y).atan2(q.x - p.x);
            Pose3::from_parts(
                Translation3::new(p.x, p.y, site.world.ground_height_m(p.x, p.y) + 0.6),
                UnitQuaternion::from_euler_angles(0.0, 3f64.to_radians(), yaw),
            )
        })
        .collect();
    let mut sweep = LidarSweep::default();
    let (wall, cpu0) = (Instant::now(), thread_cpu_s());
    let mut returns = 0u64;
    for (k, pose) in poses.iter().enumerate() {
        let start = Time::from_ns(k as i64 * 100_000_000);
        lidar.sweep_into(&site.world, start, &|_| *pose, &mut sweep);
        returns += sweep.returns() as u64;
    }
    let cpu = cpu0.and_then(|c0| Some(thread_cpu_s()? - c0));
    (wall.elapsed().as_secs_f64(), cpu, returns)
}

/// Casting alone (no noise, no sensor model) from the same poses as [`sensor_alone`], one ray at
/// a time and one column at a time: (CPU or wall s per ray, per column).
fn casting_alone(site: &Site, sweeps: usize) -> (f64, f64) {
    let path = route(site);
    let beams: Vec<(f64, f64)> = (0..128)
        .map(|ring| {
            let (s, c) = (22.5 - 45.0 * ring as f64 / 127.0_f64)
                .to_radians()
                .sin_cos();
            (c, s)
        })
        .collect();
    let fans: Vec<(nalgebra::Point3<f64>, Vector3<f64>, Vector3<f64>)> = (0..sweeps)
        .flat_map(|k| {
            let i = ((k * path.len().max(1)) / sweeps.max(1)).min(path.len() - 1);
            let p = path[i];
            let z = site.world.ground_height_m(p.x, p.y) + 0.6;
            let tilt = UnitQuaternion::from_euler_angles(0.0, 3f64.to_radians(), 0.0);
            (0..1024).map(move |col| {
                let az = col as f64 * std::f64::consts::TAU / 1024.0;
                let horizontal = tilt * Vector3::new(az.cos(), az.sin(), 0.0);
                (
                    nalgebra::Point3::new(p.x, p.y, z),
                    horizontal,
                    tilt * Vector3::z(),
                )
            })
        })
        .collect();
    let clock = || thread_cpu_s().unwrap_or_else(wall_s);
    let mut scratch = FanScratch::default();
    let mut hits = 0usize;
    let t0 = clock();
    for (origin, horizontal, up) in &fans {
        let fan = Fan {
            origin: *origin,
            horizontal: *horizontal,
            up: *up,
            beams: &beams,
            max_range_m: 120.0,
        };
        scratch.set_directions(&fan);
        for b in 0..beams.len() {
            hits += site
                .world
                .cast_ray(origin, &scratch.dir(b), 120.0)
                .is_some() as usize;
        }
    }
    let t1 = clock();
    for (origin, horizontal, up) in &fans {
        let fan = Fan {
            origin: *origin,
            horizontal: *horizontal,
            up: *up,
            beams: &beams,
            max_range_m: 120.0,
        };
        site.world.prepare_fan(&fan, &mut scratch);
        for b in 0..beams.len() {
            hits += site
                .world
                .cast_fan_beam(&fan, &scratch, b, 0.0, 120.0)
                .is_some() as usize;
        }
    }
    let t2 = clock();
    std::hint::black_box(hits);
    (t1 - t0, t2 - t1)
}

/// Seconds since the first call (a fallback clock where there is no thread CPU clock).
fn wall_s() -> f64 {
    static START: std::sync::OnceLock<Instant> = std::sync::OnceLock::new();
    START.get_or_init(Instant::now).elapsed().as_secs_f64()
}

fn run(site: &Site, seconds: f64, runner: &dyn ColumnRunner) -> (f64, Option<f64>, u64, u64) {
    let mut sim = Simulation::new(site, SimConfig::new(RobotKind::Dog, 0));
    sim.command(&RobotCommand::FollowWaypoints {
        waypoints_m: route(site),
        speed_mps: None,
    });
    let (started, cpu0) = (Instant::now(), thread_cpu_s());
    let (mut sweeps, mut returns) = (0u64, 0u64);
    while sim.elapsed_s() < seconds {
        for e in sim.advance(0.1, runner) {
            if let SimEvent::Sweep { sweep, .. } = e {
                sweeps += 1;
                returns += sweep.returns() as u64;
            }
        }
    }
    let cpu = cpu0.and_then(|c0| Some(thread_cpu_s()? - c0));
    (started.elapsed().as_secs_f64(), cpu, sweeps, returns)
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    if std::env::args().all(|a| a != "--bench") {
        println!("sim bench: run with `cargo bench -p sitescan-core --bench sim -- [SECONDS]`");
        return;
    }
    let seconds: f64 = args.first().and_then(|s| s.parse().ok()).unwrap_or(30.0);
    let site = Site::generate(0, &SiteConfig::default());
    let sweeps = (seconds * 10.0).round().max(1.0) as usize;
    let only = |part: &str| args.iter().skip(1).all(|a| a == part);
    if !only("sensor") {
        whole_simulation(&site, seconds, only("whole"));
        return;
    }
    let (wall_s, cpu_s, returns) = sensor_alone(&site, sweeps);
    let rays = (sweeps * 128 * 1024) as f64;
    let per = |s: f64| {
        format!(
            "{:.2} M rays/s = {:.2}x real time",
            rays / s * 1e-6,
            rays / s / 1_310_720.0
        )
    };
    println!(
        "OS1-128 alone, 1 thread: {sweeps} sweeps in {wall_s:.2} s wall: {}; CPU {}; {:.1} % returns",
        per(wall_s),
        cpu_s.map_or("unknown".to_string(), |c| format!("{c:.2} s: {}", per(c))),
        100.0 * returns as f64 / rays
    );
    if args.len() > 1 {
        return; // `-- SECONDS sensor`: the sensor alone (for a profiler)
    }
    let (per_ray_s, per_column_s) = casting_alone(&site, sweeps);
    println!(
        "casting alone, 1 thread, CPU time: one ray at a time {}; one column at a time {} ({:.2}x)",
        per(per_ray_s),
        per(per_column_s),
        per_ray_s / per_column_s.max(1e-9)
    );
    whole_simulation(&site, seconds, false);
}

/// The whole simulation on one thread and, unless `one_thread_only`, on all cores.
fn whole_simulation(site: &Site, seconds: f64, one_thread_only: bool) {
    let runners = [
        ("1 thread", &Sequential as &dyn ColumnRunner, 1),
        ("all cores", &Parallel, rayon::current_num_threads()),
    ];
    let count = if one_thread_only { 1 } else { runners.len() };
    for &(name, runner, threads) in &runners[..count] {
        let (wall_s, cpu_s, sweeps, returns) = run(site, seconds, runner);
        let rays = sweeps * 128 * 1024;
        let cpu = match cpu_s.filter(|_| threads == 1) {
            Some(cpu_s) => format!(
                " ({:.2} per CPU s of this thread)",
                seconds / cpu_s.max(1e-9)
            ),
            None => String::new(),
        };
        println!(
            "whole simulation, {name} ({threads} threads): {seconds:.0} s simulated in {wall_s:.2} s = {:.2} simulated s per wall s{cpu}; {sweeps} sweeps, {:.2} M rays/s, {:.1} % returns",
            seconds / wall_s,
            rays as f64 / wall_s * 1e-6,
            100.0 * returns as f64 / rays.max(1) as f64
        );
    }
}
