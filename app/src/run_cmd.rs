//! `sitescan run`: the robot dog goes through a whole mission on a simulated site, headless, the
//! mission core and the simulator closing the loop; the recording gets the mission's own topics
//! and the journal is written as the decisions are made.
//!
//! Owns the edge of a closed-loop run: the site and detector from the command line, the threads
//! that cast the sweeps, the MCAP (the simulator's topics plus `/sitescan/mission/*`), the
//! journal file (append-only, `sync_data` after every decision so a crash loses at most the
//! line being written), and the scoring against the ground truth: scaffolds scanned, surface
//! coverage, collisions, and the tour against seed 0's nearest-first order over the same scan
//! points on the same final map. The loop itself is `sitescan_core::closed_loop`.

use std::fs::{File, OpenOptions};
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use nalgebra::Point2;
use serde_json::json;
use sitescan_core::closed_loop::{ClosedLoop, ClosedLoopConfig};
use sitescan_core::io::{McapWriter, Message};
use sitescan_core::metrics::{CoverageCounter, CoverageParams, ScaffoldCoverage};
use sitescan_core::mission::{Event, JournalWriter, MissionConfig, TourOrder};
use sitescan_core::plan::{
    CostField, TraversabilityGrid, distance_matrix, nearest_first, plan_tour,
};
use sitescan_core::scaffold::{Scaffold, Status};
use sitescan_core::sim::Site;
use sitescan_core::sim::truth::GroundTruth;
use sitescan_core::types::{Path as RosPath, Pose3, PoseStamped, Time};

use crate::eval_cmd::{DetectorChoice, make_detector};
use crate::sim_cmd::{Parallel, load_site};
use crate::sim_topics::{CloudTopics, SimTopics};

/// How a run is set up.
pub struct RunArgs<'a> {
    pub seed: Option<u64>,
    pub config: Option<&'a Path>,
    pub detector: &'a DetectorChoice,
    pub out: Option<&'a Path>,
    /// The journal file; default: beside `out` (`OUT.journal.jsonl`), none without `out`.
    pub journal: Option<&'a Path>,
    /// Simulated seconds after which the run gives up.
    pub max_duration_s: f64,
    /// Only approved scaffolds are visited (none are approved in a headless run: the robot only
    /// explores). Default: seed 0's behaviour, detected scaffolds are visited.
    pub wait_for_approval: bool,
    /// Registered clouds written per second (a sweep is 3 MB; the map is rebuilt from them).
    pub cloud_hz: f64,
    /// Also write Ouster's raw clouds (6 MB a sweep, at `cloud_hz`).
    pub raw_clouds: bool,
    /// Columns per sweep of the OS1-128 (Ouster's modes 512x10, 1024x10, 2048x10).
    pub lidar_columns: usize,
    /// Also run the baseline mission (seed 0's nearest-first order) for `baseline_path_m`.
    pub baseline: bool,
    /// The mission's own tour order (the baseline's is always seed 0's).
    pub tour_order: TourOrder,
    /// The mission's [`sitescan_core::mission::MissionConfig::frontiers_during_tour`].
    pub frontiers_during_tour: bool,
}

/// The baseline mission: the same site, robot, detector, viewpoints and paths, visited in
/// seed 0's nearest-first order.
#[derive(Debug, Clone, serde::Serialize)]
pub struct BaselineRun {
    pub path_m: f64,
    pub duration_s: f64,
    pub done: bool,
    pub collisions: u64,
    pub viewpoints_scanned: usize,
}

/// One ground-truth scaffold in the region and what the mission did about it.
#[derive(Debug, Clone, serde::Serialize)]
pub struct TruthOutcome {
    pub id: u32,
    pub scanned: bool,
    pub coverage: f64,
    /// Registry ids of the scanned scaffolds that overlap it.
    pub registry_ids: Vec<u32>,
}

/// What a run did (`--json` keys in the README).
#[derive(Debug, Clone, serde::Serialize)]
pub struct RunSummary {
    pub site: String,
    /// Ground-truth scaffolds inside the mission's region of interest.
    pub scaffolds_total: usize,
    /// Of those, the ones every run of which was scanned by the robot.
    pub scaffolds_scanned: usize,
    /// Mean over those scaffolds of the covered fraction of their surface (docs/metrics.md).
    pub coverage: f64,
    pub collisions: u64,
    /// Walked by the robot, the whole mission (exploration included).
    pub path_m: f64,
    /// Simulated seconds.
    pub duration_s: f64,
    /// Whether the mission reached `done` (else it ran out of time).
    pub done: bool,
    /// The scanned viewpoints in the order the robot scanned them, from the start, as
    /// obstacle-aware path lengths on the final map.
    pub tour_path_m: f64,
    /// Seed 0's nearest-first order over the same viewpoints, same paths, same map.
    pub nearest_first_tour_m: f64,
    /// What the baseline mission walked (`baseline.path_m`): the same mission closed-loop on
    /// the same site with seed 0's nearest-first order. None with `--no-baseline`.
    pub baseline_path_m: Option<f64>,
    pub baseline: Option<BaselineRun>,
    /// The tour planner (nearest neighbour, 2-opt, or-opt) over the same, knowing them all.
    pub optimized_path_m: f64,
    pub viewpoints_scanned: usize,
    /// Scaffolds the robot scanned that match no ground-truth scaffold (false detections).
    pub false_scaffolds_scanned: usize,
    pub registry_scaffolds: usize,
    pub journal_lines: usize,
    pub wall_s: f64,
    pub truth: Vec<TruthOutcome>,
}

/// The mission's own topics (JSON, one schema each; see the README).
const STATE_TOPIC: &str = "/sitescan/mission/state";
const PLAN_TOPIC: &str = "/sitescan/mission/plan";
const SCAN_POINTS_TOPIC: &str = "/sitescan/mission/scan_points";
const SCAFFOLDS_TOPIC: &str = "/sitescan/mission/scaffolds";
const DECISIONS_TOPIC: &str = "/sitescan/mission/decisions";
const DETECTIONS_TOPIC: &str = "/sitescan/mission/detections";
const PLANNED_PATH_TOPIC: &str = "/sitescan/mission/planned_path";

/// An open JSON schema: the messages are documented in the README, not constrained here.
const ANY_SCHEMA: &str = r#"{"type":"object"}"#;

pub fn run(args: &RunArgs<'_>) -> anyhow::Result<RunSummary> {
    let site = load_site(args.seed, args.config)?;
    let mut config = ClosedLoopConfig::for_site(&site);
    config.mission.visit_unapproved = !args.wait_for_approval;
    config.sim.os1.columns = args.lidar_columns;
    config.mission.tour_order = args.tour_order;
    config.mission.frontiers_during_tour = args.frontiers_during_tour;
    let mission_config = config.mission.clone();
    let baseline_config = args.baseline.then(|| {
        let mut c = config.clone();
        c.mission.tour_order = TourOrder::NearestFirst;
        c.mission.survey_first = false;
        c
    });
    let detector = make_detector(args.detector)?;
    let mut lp = ClosedLoop::new(&site, config, detector).context("starting the mission")?;

    let mut out = match args.out {
        Some(path) => {
            Some(McapWriter::create(path).with_context(|| format!("creating {}", path.display()))?)
        }
        None => None,
    };
    let clouds = CloudTopics {
        raw: args.raw_clouds,
        labels: false,
        min_period_s: 1.0 / args.cloud_hz.max(1e-3),
    };
    let mut topics = match out.as_mut() {
        Some(o) => Some(SimTopics::begin(o, lp.simulation(), clouds)?),
        None => None,
    };
    let journal_path: Option<PathBuf> = args.journal.map(Path::to_path_buf).or_else(|| {
        args.out.map(|o| {
            let mut s = o.as_os_str().to_owned();
            s.push(".journal.jsonl");
            PathBuf::from(s)
        })
    });
    let mut journal = match &journal_path {
        Some(p) => Some(JournalWriter::new(
            // A new mission gets a new journal: an old one is a record, never appended to.
            OpenOptions::new()
                .create_new(true)
                .append(true)
                .open(p)
                .with_context(|| {
                    format!(
                        "creating the journal {} (an existing journal is never overwritten: move it or pass --journal)",
                        p.display()
                    )
                })?,
        )),
        None => None,
    };

    let in_roi = |id: u32| truth_in_roi(&site.truth, &mission_config, id);
    let mut coverage = CoverageCounter::new(&site.truth, CoverageParams::default(), in_roi);
    coverage.only_where_built(site.world.primitives());
    let started = Instant::now();
    let start = site.start_pose();
    let start_in_map = Point2::new(start.translation.x, start.translation.y);
    let mut next_progress_s = 60.0;
    while !lp.is_done() && lp.elapsed_s() < args.max_duration_s {
        let step = lp.step(&Parallel);
        if lp.elapsed_s() >= next_progress_s {
            next_progress_s += 60.0;
            let m = lp.mission();
            eprintln!(
                "sitescan run: {:.0} s simulated ({:.0} s wall): {:?}, {} scaffolds known, {} viewpoints scanned, {:.0} m walked",
                lp.elapsed_s(),
                started.elapsed().as_secs_f64(),
                m.state(),
                m.registry().scaffolds().len(),
                m.scanned_viewpoints().len(),
                lp.simulation().walked_m()
            );
        }
        for (cloud, ids) in step.clouds_in_map.iter().zip(&step.object_ids) {
            coverage.add(&cloud.positions_m, ids);
        }
        if let (Some(o), Some(t)) = (out.as_mut(), topics.as_mut()) {
            for e in &step.sim_events {
                t.write(o, lp.simulation(), e)?;
            }
            write_mission_topics(
                o,
                lp.time(),
                &step.events,
                lp.mission().registry().scaffolds(),
                &lp.mission().config().roi,
            )?;
        }
        if let (Some(j), Some(p)) = (journal.as_mut(), &journal_path) {
            let before = j.lines();
            j.append_events(&step.events)
                .with_context(|| format!("writing the journal {}", p.display()))?;
            if j.lines() != before {
                j.get_mut()
                    .sync_data()
                    .with_context(|| format!("syncing the journal {}", p.display()))?;
            }
        }
    }
    if let Some(o) = out {
        o.finish()?;
    }
    let wall_s = started.elapsed().as_secs_f64();

    let mission = lp.mission();
    let scaffolds = mission.registry().scaffolds();
    let per_truth = coverage.report();
    let truth = score_truth(&site, &per_truth, scaffolds);
    let matched: Vec<u32> = truth.iter().flat_map(|t| t.registry_ids.clone()).collect();
    let false_scaffolds_scanned = scaffolds
        .iter()
        .filter(|s| s.status == Status::Scanned && !matched.contains(&s.id))
        .count();
    let (tour_path_m, nearest_first_tour_m, optimized_path_m) =
        tour_lengths(&lp, &mission_config, start_in_map)?;
    let path_m = lp.simulation().walked_m();
    let baseline = match baseline_config {
        Some(c) => Some(run_baseline(&site, c, args)?),
        None => None,
    };
    Ok(RunSummary {
        site: args.seed.map_or_else(|| "demo".into(), |s| s.to_string()),
        scaffolds_total: truth.len(),
        scaffolds_scanned: truth.iter().filter(|t| t.scanned).count(),
        coverage: coverage.mean(),
        collisions: lp.collisions(),
        path_m,
        duration_s: lp.elapsed_s(),
        done: lp.is_done(),
        tour_path_m,
        nearest_first_tour_m,
        baseline_path_m: baseline.as_ref().map(|b| b.path_m),
        baseline,
        optimized_path_m,
        viewpoints_scanned: mission.scanned_viewpoints().len(),
        false_scaffolds_scanned,
        registry_scaffolds: scaffolds.len(),
        journal_lines: journal.as_ref().map_or(0, JournalWriter::lines),
        wall_s,
        truth,
    })
}

/// The baseline mission (see [`BaselineRun`]), headless, nothing written.
fn run_baseline(
    site: &Site,
    config: ClosedLoopConfig,
    args: &RunArgs<'_>,
) -> anyhow::Result<BaselineRun> {
    let detector = make_detector(args.detector)?;
    let mut lp = ClosedLoop::new(site, config, detector).context("starting the baseline")?;
    let started = Instant::now();
    let mut next_progress_s = 60.0;
    while !lp.is_done() && lp.elapsed_s() < args.max_duration_s {
        lp.step(&Parallel);
        if lp.elapsed_s() >= next_progress_s {
            next_progress_s += 60.0;
            eprintln!(
                "sitescan run: baseline (nearest-first): {:.0} s simulated ({:.0} s wall), {} viewpoints scanned, {:.0} m walked",
                lp.elapsed_s(),
                started.elapsed().as_secs_f64(),
                lp.mission().scanned_viewpoints().len(),
                lp.simulation().walked_m()
            );
        }
    }
    Ok(BaselineRun {
        path_m: lp.simulation().walked_m(),
        duration_s: lp.elapsed_s(),
        done: lp.is_done(),
        collisions: lp.collisions(),
        viewpoints_scanned: lp.mission().scanned_viewpoints().len(),
    })
}

/// Whether ground-truth scaffold `id` stands in the mission's region (any run's centre inside).
fn truth_in_roi(truth: &GroundTruth, config: &MissionConfig, id: u32) -> bool {
    truth
        .scaffolds
        .iter()
        .filter(|s| s.id == id)
        .flat_map(|s| &s.runs)
        .any(|r| {
            config
                .roi
                .contains(r.footprint.center_x_m, r.footprint.center_y_m)
        })
}

/// Each truth scaffold in the region: scanned when every run of it overlaps a scaffold the robot
/// scanned (the registry's footprint, widened by 0.5 m for the detector's box error).
fn score_truth(
    site: &Site,
    coverage: &[ScaffoldCoverage],
    scaffolds: &[Scaffold],
) -> Vec<TruthOutcome> {
    let scanned: Vec<&Scaffold> = scaffolds
        .iter()
        .filter(|s| s.status == Status::Scanned)
        .collect();
    coverage
        .iter()
        .filter_map(|c| {
            let truth = site
                .truth
                .scaffolds
                .iter()
                .find(|s| s.id == c.scaffold_id)?;
            let mut registry_ids = Vec::new();
            let mut every_run = true;
            for run in &truth.runs {
                let mut widened = run.footprint;
                widened.length_m += 1.0;
                widened.depth_m += 1.0;
                let hits: Vec<u32> = scanned
                    .iter()
                    .filter(|s| {
                        sitescan_core::metrics::intersection_area_m2(&widened, &s.footprint) > 0.0
                    })
                    .map(|s| s.id)
                    .collect();
                every_run &= !hits.is_empty();
                registry_ids.extend(hits);
            }
            registry_ids.sort_unstable();
            registry_ids.dedup();
            Some(TruthOutcome {
                id: c.scaffold_id,
                scanned: every_run,
                coverage: c.fraction,
                registry_ids,
            })
        })
        .collect()
}

/// How far a scanned viewpoint may move to a cell the final map lets the robot stand on.
const SNAP_RADIUS_M: f64 = 1.0;

/// The scanned viewpoints as walked, in nearest-first order and in the planner's order, from
/// the start, as path lengths on a grid of the final map (see [`RunSummary`]).
fn tour_lengths(
    lp: &ClosedLoop<'_>,
    config: &MissionConfig,
    start_in_map: Point2<f64>,
) -> anyhow::Result<(f64, f64, f64)> {
    let mission = lp.mission();
    let points: Vec<Point2<f64>> = mission
        .scanned_viewpoints()
        .iter()
        .map(|(_, p)| *p)
        .collect();
    if points.is_empty() {
        return Ok((0.0, 0.0, 0.0));
    }
    let grid = TraversabilityGrid::build(mission.map(), start_in_map, &config.traversability)
        .context("the grid of the final map")?;
    // The robot stood at each of these, but the final map may have closed a cell of them (a
    // crown seen later roofs it, an obstacle's inflation grew): the nearest open cell within a
    // body length stands in for it.
    let snap = |p: Point2<f64>| grid.nearest_traversable(p, SNAP_RADIUS_M).unwrap_or(p);
    let points: Vec<Point2<f64>> = points.into_iter().map(snap).collect();
    let start_in_map = snap(start_in_map);
    let field = CostField::new(&grid, &config.path_cost);
    let matrix = distance_matrix(&field, start_in_map, &points)
        .context("path lengths between the scanned viewpoints")?;
    let walked: Vec<usize> = (0..points.len()).collect();
    Ok((
        matrix.tour_length_m(&walked),
        nearest_first(&matrix).length_m,
        plan_tour(&matrix).length_m,
    ))
}

/// The mission's events as its own topics.
fn write_mission_topics(
    out: &mut McapWriter<BufWriter<File>>,
    now: Time,
    events: &[Event],
    scaffolds: &[Scaffold],
    roi: &sitescan_core::mission::MissionRoi,
) -> anyhow::Result<()> {
    let mut registry_changed = false;
    for e in events {
        match e {
            Event::StateChanged { from, to, reason } => out.write_json(
                STATE_TOPIC,
                "sitescan.MissionState",
                ANY_SCHEMA,
                now,
                // `state` as the live robot sends it; `roi` so that a review maps the same region.
                &json!({"from": from, "to": to, "state": to, "reason": reason, "roi": roi}),
            )?,
            Event::PlanUpdated {
                tour,
                uncovered,
                path_in_map,
            } => {
                let path: Vec<[f64; 2]> = path_in_map.iter().map(|p| [p.x, p.y]).collect();
                out.write_json(
                    PLAN_TOPIC,
                    "sitescan.Plan",
                    ANY_SCHEMA,
                    now,
                    &json!({"tour": tour, "uncovered": uncovered, "path_in_map": path}),
                )?;
                out.write_json(
                    SCAN_POINTS_TOPIC,
                    "sitescan.ScanPoints",
                    ANY_SCHEMA,
                    now,
                    &json!({"scan_points": tour}),
                )?;
                let poses = path_in_map
                    .iter()
                    .map(|p| PoseStamped {
                        stamp: now,
                        frame_id: "map".into(),
                        pose: Pose3::translation(p.x, p.y, 0.0),
                    })
                    .collect();
                let path = RosPath {
                    stamp: now,
                    frame_id: "map".into(),
                    poses,
                };
                out.write(PLANNED_PATH_TOPIC, now, &Message::Path(path))?;
            }
            Event::Detections { stamp, detections } => out.write_json(
                DETECTIONS_TOPIC,
                "sitescan.Detections",
                ANY_SCHEMA,
                now,
                &json!({"stamp_ns": stamp.ns, "detections": detections}),
            )?,
            Event::Decision(entry) => out.write_json(
                DECISIONS_TOPIC,
                "sitescan.Decision",
                ANY_SCHEMA,
                now,
                &serde_json::to_value(entry)?,
            )?,
            Event::Registry { .. } | Event::ScaffoldStatus(_) => registry_changed = true,
            _ => {}
        }
    }
    if registry_changed {
        out.write_json(
            SCAFFOLDS_TOPIC,
            "sitescan.Scaffolds",
            ANY_SCHEMA,
            now,
            &json!({"scaffolds": scaffolds}),
        )?;
    }
    Ok(())
}

pub fn print_summary(summary: &RunSummary, json: bool) -> anyhow::Result<()> {
    if json {
        println!("{}", serde_json::to_string_pretty(summary)?);
        return Ok(());
    }
    println!(
        "site {}: {} of {} scaffolds scanned, coverage {:.2}, {} collisions, {:.1} m walked in {:.0} s simulated ({:.0} s wall){}",
        summary.site,
        summary.scaffolds_scanned,
        summary.scaffolds_total,
        summary.coverage,
        summary.collisions,
        summary.path_m,
        summary.duration_s,
        summary.wall_s,
        out_of_time(summary.done)
    );
    println!(
        "tour over the {} scanned viewpoints: {:.1} m as walked, {:.1} m nearest-first (seed 0), {:.1} m planned knowing all",
        summary.viewpoints_scanned,
        summary.tour_path_m,
        summary.nearest_first_tour_m,
        summary.optimized_path_m,
    );
    if let Some(b) = &summary.baseline {
        println!(
            "baseline, the same mission in seed 0's nearest-first order: {:.1} m walked in {:.0} s simulated, {} viewpoints scanned, {} collisions{}",
            b.path_m,
            b.duration_s,
            b.viewpoints_scanned,
            b.collisions,
            out_of_time(b.done)
        );
    }
    Ok(())
}

/// What the summary lines add for a mission that ran out of time.
fn out_of_time(done: bool) -> &'static str {
    if done { "" } else { ", NOT done (out of time)" }
}
