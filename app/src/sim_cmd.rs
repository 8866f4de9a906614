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
use serde_json::json;
use sitescan_core::io::{CloudLayout, McapWriter, Message, RawCloud};
use sitescan_core::sim::lidar::{ColumnBlock, LidarSweep};
use sitescan_core::sim::{
    ColumnRunner, DriftConfig, RobotKind, RobotParams, SimConfig, SimEvent, Simulation, Site,
    SiteConfig,
};
use sitescan_core::types::{
    Odometry, Path as RosPath, Pose3, PoseStamped, RobotCommand, TransformStamped,
};

/// Column blocks of a sweep on the rayon pool (the result is the same on any number of threads).
struct Parallel;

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

fn pose_json(p: &Pose3) -> serde_json::Value {
    let t = p.translation.vector;
    let q = p.rotation;
    json!({"x": t.x, "y": t.y, "z": t.z, "qx": q.i, "qy": q.j, "qz": q.k, "qw": q.w})
}

/// The Ouster-layout raw cloud (sensor frame, organized, no-return points zero).
fn raw_cloud(sweep: &LidarSweep) -> RawCloud {
    let layout = CloudLayout::ouster();
    let mut c = RawCloud::zeroed(
        sweep.stamp,
        "os_sensor",
        sweep.channels as u32,
        sweep.columns as u32,
        layout,
    );
    c.is_dense = false;
    for i in 0..sweep.len() {
        let p = sweep.xyz_m[i];
        c.put(i, 0, &p[0].to_le_bytes());
        c.put(i, 4, &p[1].to_le_bytes());
        c.put(i, 8, &p[2].to_le_bytes());
        c.put(i, 16, &sweep.intensity[i].to_le_bytes());
        c.put(i, 20, &sweep.t_ns[i].to_le_bytes());
        c.put(i, 24, &sweep.reflectivity[i].to_le_bytes());
        c.put(i, 26, &sweep.ring[i].to_le_bytes());
        c.put(i, 28, &sweep.ambient[i].to_le_bytes());
        c.put(i, 32, &sweep.range_mm[i].to_le_bytes());
    }
    c
}

/// The registered (deskewed, map-frame) cloud in LIO-SAM's XYZI layout, and the label cloud.
fn registered_clouds(
    site: &Site,
    sweep: &LidarSweep,
    odom_from_world: &Pose3,
) -> (RawCloud, RawCloud) {
    let (world, ids) = sweep.deskewed_in_world();
    let n = world.len() as u32;
    let mut reg = RawCloud::zeroed(sweep.stamp, "odom", 1, n, CloudLayout::xyzi());
    let mut labels = RawCloud::zeroed(sweep.stamp, "map", 1, n, CloudLayout::labels());
    for (i, p) in world.points().enumerate() {
        let q = odom_from_world * p;
        reg.put(i, 0, &(q.x as f32).to_le_bytes());
        reg.put(i, 4, &(q.y as f32).to_le_bytes());
        reg.put(i, 8, &(q.z as f32).to_le_bytes());
        reg.put(i, 16, &world.intensity[i].to_le_bytes());
        labels.put(i, 0, &(p.x as f32).to_le_bytes());
        labels.put(i, 4, &(p.y as f32).to_le_bytes());
        labels.put(i, 8, &(p.z as f32).to_le_bytes());
        let id = ids.get(i).copied().unwrap_or(0);
        labels.put(i, 12, &id.to_le_bytes());
        let class = site.object(id).map_or(0, |o| o.class.code());
        labels.put(i, 16, &[class]);
    }
    (reg, labels)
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
    let t0 = sim.time();
    out.write_string(
        "/sitescan/ground_truth",
        t0,
        &json!({"kind": "site", "truth": &site.truth}).to_string(),
    )?;
    let statics: Vec<TransformStamped> = sim
        .body_from_sensors()
        .into_iter()
        .map(|(frame, pose)| TransformStamped {
            stamp: t0,
            parent_frame: "base_link".into(),
            child_frame: frame.into(),
            parent_from_child: pose,
        })
        .chain(std::iter::once(TransformStamped {
            stamp: t0,
            parent_frame: "map".into(),
            child_frame: "odom".into(),
            parent_from_child: Pose3::identity(),
        }))
        .collect();
    out.write("/tf_static", t0, &Message::Tf(statics))?;

    let max_s = args.duration_s.unwrap_or(1800.0);
    let started = Instant::now();
    let (mut sweeps, mut scans, mut imu, mut returns) = (0u64, 0u64, 0u64, 0u64);
    let mut path = RosPath {
        stamp: t0,
        frame_id: "odom".into(),
        poses: Vec::new(),
    };
    let body_from_lidar = params.body_from_lidar;
    let mut next_tf = t0;
    let mut next_path = t0;
    let mut route_done = false;
    while sim.elapsed_s() < max_s {
        for event in sim.advance(0.1, &Parallel) {
            match event {
                SimEvent::Imu(m) => {
                    imu += 1;
                    out.write("/imu/data", m.stamp, &Message::Imu(m))?;
                }
                SimEvent::Scan { scan, .. } => {
                    scans += 1;
                    let log = sim.time();
                    out.write("/scan", log, &Message::LaserScan(scan))?;
                }
                SimEvent::Sweep {
                    sweep,
                    odom_from_world,
                } => {
                    sweeps += 1;
                    returns += sweep.returns() as u64;
                    let log = sim.time();
                    out.write_cloud("/os_cloud_node/points", log, &raw_cloud(&sweep))?;
                    let (reg, labels) = registered_clouds(&site, &sweep, &odom_from_world);
                    out.write_cloud("/lio_sam/mapping/cloud_registered_raw", log, &reg)?;
                    out.write_cloud("/sitescan/ground_truth/labels", log, &labels)?;
                    // LIO-SAM's odometry: the body at the scan's stamp (its start), in odom.
                    let world_from_body = sweep
                        .world_from_sensor_start()
                        .copied()
                        .unwrap_or_else(Pose3::identity)
                        * body_from_lidar.inverse();
                    let odom = Odometry {
                        stamp: sweep.stamp,
                        frame_id: "odom".into(),
                        child_frame_id: "base_link".into(),
                        frame_from_child: odom_from_world * world_from_body,
                        twist: sim.robot().body_twist(),
                    };
                    out.write("/lio_sam/mapping/odometry", log, &Message::Odometry(odom))?;
                }
                SimEvent::Pose {
                    stamp,
                    world_from_body,
                    odom_from_body,
                } => {
                    if stamp >= next_tf {
                        let tf = TransformStamped {
                            stamp,
                            parent_frame: "odom".into(),
                            child_frame: "base_link".into(),
                            parent_from_child: odom_from_body,
                        };
                        out.write("/tf", stamp, &Message::Tf(vec![tf]))?;
                        out.write_string("/sitescan/ground_truth", stamp, &json!({"kind": "pose", "stamp_ns": stamp.ns, "world_from_body": pose_json(&world_from_body)}).to_string())?;
                        next_tf = stamp + std::time::Duration::from_millis(100);
                    }
                    if stamp >= next_path {
                        path.stamp = stamp;
                        path.poses.push(PoseStamped {
                            stamp,
                            frame_id: "odom".into(),
                            pose: odom_from_body,
                        });
                        out.write("/lio_sam/mapping/path", stamp, &Message::Path(path.clone()))?;
                        next_path = stamp + std::time::Duration::from_secs(1);
                    }
                }
                SimEvent::Collision { stamp, object_id } => {
                    let class = site.object(object_id).map(|o| o.class);
                    eprintln!(
                        "sitescan sim: warning: collision with object {object_id} ({class:?}) at t = {:.2} s",
                        (stamp - t0) as f64 * 1e-9
                    );
                    out.write_string(
                        "/sitescan/ground_truth",
                        stamp,
                        &json!({"kind": "collision", "stamp_ns": stamp.ns, "object_id": object_id})
                            .to_string(),
                    )?;
                }
                SimEvent::CommandDone { .. } => route_done = true,
            }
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
        sweeps,
        scans,
        imu_samples: imu,
        lidar_returns: returns,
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
