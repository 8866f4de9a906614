//! `sitescan sim`: a simulated robot walks its survey route through a generated site and the
//! run is written as an MCAP laid out like a real robot's (LIO-SAM and Ouster topics), with the
//! ground truth beside it.
//!
//! Owns the edge of the simulation: the site from a seed and config file, the survey route,
//! the threads that ray cast a sweep's columns, and the topics written. The simulation itself
//! is `sitescan_core::sim`.

use std::path::Path;
use std::time::Instant;

use anyhow::Context;
use nalgebra::Point2;
use rayon::prelude::*;
use sitescan_core::io::McapWriter;
use sitescan_core::sim::lidar::ColumnBlock;
use sitescan_core::sim::{
    ColumnRunner, DriftConfig, RobotKind, RobotParams, SimConfig, SimEvent, Simulation, Site,
    SiteConfig,
};
use sitescan_core::types::RobotCommand;

use crate::sim_topics::{CloudTopics, SimTopics};

/// Column blocks of a sweep on the rayon pool (the result is the same on any number of threads).
pub struct Parallel;

impl ColumnRunner for Parallel {
    fn run(&self, n: usize, block: &(dyn Fn(usize) -> ColumnBlock + Sync)) -> Vec<ColumnBlock> {
        (0..n).into_par_iter().map(block).collect()
    }
}

pub struct SimArgs<'a> {
    pub seed: Option<u64>,
    pub config: Option<&'a Path>,
    pub robot: RobotKind,
    pub duration_s: Option<f64>,
    pub out: &'a Path,
    pub drift: bool,
    pub threads: Option<usize>,
}

/// What a run did, printed at the end (`--json` keys in the README).
#[derive(Debug, serde::Serialize)]
pub struct SimSummary {
    pub site: String,
    pub robot: RobotKind,
    pub out: String,
    pub sim_duration_s: f64,
    pub wall_s: f64,
    pub realtime_factor: f64,
    pub sweeps: u64,
    pub scans: u64,
    pub imu_samples: u64,
    pub lidar_returns: u64,
    pub path_m: f64,
    pub collisions: u64,
    pub survey_stops: usize,
    pub unreachable_stops: usize,
    pub route_done: bool,
    pub scaffolds: usize,
}

pub fn load_site(seed: Option<u64>, config: Option<&Path>) -> anyhow::Result<Site> {
    let config = match config {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading site config {}", path.display()))?;
            SiteConfig::from_toml_str(&text)
                .with_context(|| format!("site config {}", path.display()))?
        }
        None => SiteConfig::default(),
    };
    Ok(match seed {
        Some(seed) => Site::generate(seed, &config),
        None => Site::demo(),
    })
}

/// The survey route of a site for a robot: every reachable stop, nearest first, and back.
pub fn plan_survey(site: &Site, params: &RobotParams) -> (Vec<Point2<f64>>, usize, usize) {
    sitescan_core::sim::survey_scan::plan_survey_route(site, params)
}

pub fn run(args: &SimArgs<'_>) -> anyhow::Result<SimSummary> {
    if let Some(n) = args.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .context("thread pool")?;
    }
    let site = load_site(args.seed, args.config)?;
    let mut config = SimConfig::new(args.robot, site.seed);
    config.drift = args.drift.then(DriftConfig::default);
    let params = RobotParams::for_kind(args.robot);
    let (route, stops, unreachable) = plan_survey(&site, &params);
    let mut sim = Simulation::new(&site, config);
    sim.command(&RobotCommand::FollowWaypoints {
        waypoints_m: route,
        speed_mps: None,
    });

    let mut out =
        McapWriter::create(args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let mut topics = SimTopics::begin(&mut out, &sim, CloudTopics::all())?;
    let max_s = args.duration_s.unwrap_or(1800.0);
    let started = Instant::now();
    let mut route_done = false;
    while sim.elapsed_s() < max_s {
        for event in sim.advance(0.1, &Parallel) {
            topics.write(&mut out, &sim, &event)?;
            route_done |= matches!(event, SimEvent::CommandDone { .. });
        }
        if route_done && args.duration_s.is_none() {
            break;
        }
        if sim.robot().is_idle() && args.duration_s.is_none() && sim.elapsed_s() > 1.0 {
            break;
        }
    }
    out.finish()?;
    let wall_s = started.elapsed().as_secs_f64();
    let sim_s = sim.elapsed_s();
    Ok(SimSummary {
        site: args
            .seed
            .map_or_else(|| "demo".to_string(), |s| s.to_string()),
        robot: args.robot,
        out: args.out.display().to_string(),
        sim_duration_s: sim_s,
        wall_s,
        realtime_factor: if wall_s > 0.0 { sim_s / wall_s } else { 0.0 },
        sweeps: topics.counts.sweeps,
        scans: topics.counts.scans,
        imu_samples: topics.counts.imu,
        lidar_returns: topics.counts.returns,
        path_m: sim.walked_m(),
        collisions: sim.collisions(),
        survey_stops: stops,
        unreachable_stops: unreachable,
        route_done,
        scaffolds: site.truth.scaffolds.len(),
    })
}

pub fn print_summary(summary: &SimSummary, json: bool) -> anyhow::Result<()> {
    if json {
        println!("{}", serde_json::to_string_pretty(summary)?);
    } else {
        println!(
            "{}: {:.1} s simulated in {:.1} s ({:.1}x real time), {} sweeps, {} scans, {:.1} m walked, {} collisions, {} of {} survey stops unreachable",
            summary.out,
            summary.sim_duration_s,
            summary.wall_s,
            summary.realtime_factor,
            summary.sweeps,
            summary.scans,
            summary.path_m,
            summary.collisions,
            summary.unreachable_stops,
            summary.survey_stops
        );
    }
    Ok(())
}
