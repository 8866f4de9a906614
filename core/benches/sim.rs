//! Simulator speed: simulated seconds per wall second of the OS1-128 robot dog walking its
//! survey route on site 0, on one thread and on all cores, and rays per second of the sweeps.
//!
//! `cargo bench -p sitescan-core --bench sim -- [SECONDS]` (default 30 simulated seconds).
//! Also the OS1-128 sensor model alone: sweeps from poses along the same route, one thread.
//! Times are wall time and, for one thread, the thread's CPU time (which a busy machine
//! disturbs less). Results go to BENCHMARKS.md by hand, with the machine.

use std::time::Instant;

use nalgebra::{Point2, Translation3, UnitQuaternion, Vector3};
use rayon::prelude::*;
use sitescan_core::sim::lidar::ColumnBlock;
use sitescan_core::sim::survey::{FreeGrid, survey_route, survey_stops};
use sitescan_core::sim::{
    ColumnRunner, RobotKind, RobotParams, Sequential, SimConfig, SimEvent, Simulation, Site,
    SiteConfig, Terrain,
};
use sitescan_core::sim::{LidarSweep, Os1Config, Os1Lidar};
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
    for (name, runner, threads) in [
        ("1 thread", &Sequential as &dyn ColumnRunner, 1),
        ("all cores", &Parallel, rayon::current_num_threads()),
    ] {
        let (wall_s, cpu_s, sweeps, returns) = run(&site, seconds, runner);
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
