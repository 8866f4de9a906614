//! Simulator speed: simulated seconds per wall second of the OS1-128 robot dog walking its
//! survey route on site 0, on one thread and on all cores, and rays per second of the sweeps.
//!
//! `cargo bench -p sitescan-core --bench sim -- [SECONDS]` (default 30 simulated seconds).
//! Results go to BENCHMARKS.md by hand, with the machine.

use std::time::Instant;

use nalgebra::{Point2, Vector3};
use rayon::prelude::*;
use sitescan_core::sim::lidar::ColumnBlock;
use sitescan_core::sim::survey::{FreeGrid, survey_route, survey_stops};
use sitescan_core::sim::{
    ColumnRunner, RobotKind, RobotParams, Sequential, SimConfig, SimEvent, Simulation, Site,
    SiteConfig, Terrain,
};
use sitescan_core::types::RobotCommand;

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

fn run(site: &Site, seconds: f64, runner: &dyn ColumnRunner) -> (f64, u64, u64) {
    let mut sim = Simulation::new(site, SimConfig::new(RobotKind::Dog, 0));
    sim.command(&RobotCommand::FollowWaypoints {
        waypoints_m: route(site),
        speed_mps: None,
    });
    let started = Instant::now();
    let (mut sweeps, mut returns) = (0u64, 0u64);
    while sim.elapsed_s() < seconds {
        for e in sim.advance(0.1, runner) {
            if let SimEvent::Sweep { sweep, .. } = e {
                sweeps += 1;
                returns += sweep.returns() as u64;
            }
        }
    }
    (started.elapsed().as_secs_f64(), sweeps, returns)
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
    for (name, runner, threads) in [
        ("1 thread", &Sequential as &dyn ColumnRunner, 1),
        ("all cores", &Parallel, rayon::current_num_threads()),
    ] {
        let (wall_s, sweeps, returns) = run(&site, seconds, runner);
        let rays = sweeps * 128 * 1024;
        println!(
            "{name} ({threads} threads): {seconds:.0} s simulated in {wall_s:.2} s = {:.2} simulated s per wall s; {sweeps} sweeps, {:.2} M rays/s (whole simulation), {:.1} % returns",
            seconds / wall_s,
            rays as f64 / wall_s * 1e-6,
            100.0 * returns as f64 / rays.max(1) as f64
        );
    }
}
