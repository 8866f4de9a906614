//! `sitescan slam2d FILE`: 2D SLAM on a laser log (loop-closing by default, `--hector` for
//! Hector alone), with its errors against the log's reference poses where it has them.
//!
//! Owns reading the input (LaserScan topics of MCAP or ROS 1 `.bag` recordings, with their
//! odometry as the prior when they have one; CARMEN `FLASER` logs, plain or gzip'd, whose poses
//! are a reference and never reach the matcher), timing the SLAM, the report (text or JSON), the
//! map picture and the output MCAP (`/map`, `/slam_out_pose`). The SLAM is `core::slam2d`, the
//! errors `core::metrics`.

use std::io::Read;
use std::path::Path;
use std::time::Instant;

use anyhow::Context;
use nalgebra::Point2;
use sitescan_core::io::{CarmenLog, McapWriter, Message, Recording, Role};
use sitescan_core::metrics::hausdorff::{Hausdorff, hausdorff, occupied_points, transformed};
use sitescan_core::metrics::trajectory::{DEFAULT_RPE_SEGMENTS_M, ate, breaks, motion_error, rpe};
use sitescan_core::slam2d::{
    GraphSlam, HectorSlam, MultiResolutionMap, SlamParams, StampedPose2, scan_points,
};
use sitescan_core::types::{
    LaserScan, OccupancyGrid, Pose2, PoseStamped, pose2_from_pose3, pose3_from_pose2,
};
use sitescan_workstation::map_picture::MapPicture;

/// What the CARMEN "corrected" poses are, printed beside every number computed against them.
pub const CARMEN_REFERENCE: &str = "CARMEN corrected poses: the output of another SLAM system \
    (a reference trajectory, not ground truth); the matcher never saw them";

/// A laser log read into memory: scans, odometry priors and reference poses, index-paired.
struct LaserLog {
    format: &'static str,
    scans: Vec<LaserScan>,
    odometry: Vec<Option<Pose2>>,
    reference: Option<Vec<Pose2>>,
    reference_note: Option<&'static str>,
    robot_from_laser: Pose2,
}

/// The report of one run; JSON keys are the field names.
#[derive(Debug, serde::Serialize)]
pub struct Slam2dReport {
    pub input: String,
    pub format: &'static str,
    /// `graph` (submaps, pose graph, loop closures; the default) or `hector` (`--hector`).
    pub method: &'static str,
    /// Loop constraints the graph took (0 for `hector`).
    pub loop_closures: usize,
    /// Scans two distinct poses fitted about equally, decided by the scans after them (`graph`
    /// only; `core::slam2d::graph_slam::delayed`), and of those the ones where the runner-up won.
    pub delayed_decisions: usize,
    pub changed_decisions: usize,
    pub scans: usize,
    /// SLAM updates per second of wall time (reading the log excluded), one thread.
    pub scans_per_s: f64,
    /// Observed cells (free or occupied) of the finest map level.
    pub map_cells: usize,
    pub map_occupied_cells: usize,
    pub resolution_m: f64,
    pub used_odometry: bool,
    pub reference: Option<&'static str>,
    pub ate_rmse_m: Option<f64>,
    pub ate_max_m: Option<f64>,
    pub rpe_trans_pct: Option<f64>,
    pub rpe_rot_deg_per_m: Option<f64>,
    pub rpe_segment_lengths_m: Vec<f64>,
    /// Between the SLAM map (aligned by the ATE alignment) and a map built from the reference
    /// poses with the same scans.
    pub hausdorff: Option<Hausdorff>,
    /// The scan whose motion since the previous scan differs most from the reference's.
    pub worst_step: Option<WorstStep>,
    /// Where the estimate breaks from the reference: the first scan of each run of scans whose
    /// motion over three scans differs from the reference's by more than 0.3 m or 5 deg
    /// (`core::metrics::trajectory::breaks`). Empty on a run that never broke.
    pub breaks: Option<Vec<usize>>,
}

/// The largest error of one scan-to-scan motion against the reference: where a run broke.
#[derive(Debug, serde::Serialize)]
pub struct WorstStep {
    pub scan: usize,
    pub trans_m: f64,
    pub rot_deg: f64,
}

fn worst_step(estimate: &[Pose2], reference: &[Pose2]) -> Option<WorstStep> {
    (1..estimate.len().min(reference.len()))
        .map(|i| {
            let d = motion_error(estimate, reference, i - 1, i);
            WorstStep {
                scan: i,
                trans_m: d.translation.vector.norm(),
                rot_deg: d.rotation.angle().abs().to_degrees(),
            }
        })
        .max_by(|a, b| (a.trans_m + a.rot_deg / 10.0).total_cmp(&(b.trans_m + b.rot_deg / 10.0)))
}

/// With `--out`, the map is published every this many scans as the SLAM goes (and at the
/// end), so that a served recording shows it grow; 20 scans: 15 maps on freiburg-101, 46 on
/// intel.
const MAP_EVERY_SCANS: usize = 20;

/// What a run of either pipeline leaves: the poses, the map, the loops it closed.
struct SlamResult {
    poses: Vec<StampedPose2>,
    grid: OccupancyGrid,
    /// The maps published on the way (every [`MAP_EVERY_SCANS`]), when asked for.
    growing: Vec<OccupancyGrid>,
    /// Time spent making those maps, seconds (not the SLAM's own).
    growing_s: f64,
    used_odometry: bool,
    loop_closures: usize,
    delayed_decisions: usize,
    changed_decisions: usize,
}

fn run_slam(log: &LaserLog, params: &SlamParams, hector: bool, keep_growing: bool) -> SlamResult {
    let scans = log.scans.iter().zip(&log.odometry).enumerate();
    let (mut growing, mut growing_s) = (Vec::new(), 0.0);
    let mut snapshot = |k: usize, grid: &dyn Fn() -> OccupancyGrid| {
        if keep_growing && (k + 1).is_multiple_of(MAP_EVERY_SCANS) {
            let clock = Instant::now();
            growing.push(grid());
            growing_s += clock.elapsed().as_secs_f64();
        }
    };
    if hector {
        let mut slam = HectorSlam::new(params.clone());
        slam.set_robot_from_laser(log.robot_from_laser);
        for (k, (scan, odom)) in scans {
            slam.update(scan, *odom);
            snapshot(k, &|| slam.occupancy_grid());
        }
        SlamResult {
            poses: slam.poses().to_vec(),
            grid: slam.occupancy_grid(),
            growing,
            growing_s,
            used_odometry: slam.used_odometry(),
            loop_closures: 0,
            delayed_decisions: 0,
            changed_decisions: 0,
        }
    } else {
        let mut slam = GraphSlam::new(params.clone());
        slam.set_robot_from_laser(log.robot_from_laser);
        for (k, (scan, odom)) in scans {
            slam.update(scan, *odom);
            snapshot(k, &|| slam.occupancy_grid());
        }
        slam.optimize();
        SlamResult {
            poses: slam.poses(),
            grid: slam.occupancy_grid(),
            growing,
            growing_s,
            used_odometry: slam.used_odometry(),
            loop_closures: slam.loop_closures(),
            delayed_decisions: slam.delayed_decisions(),
            changed_decisions: slam.changed_decisions(),
        }
    }
}

/// Runs the SLAM on `file` and writes the optional map picture and MCAP.
pub fn run(
    file: &Path,
    map_png: Option<&Path>,
    out: Option<&Path>,
    hector: bool,
) -> anyhow::Result<Slam2dReport> {
    let log = read_log(file)?;
    let params = SlamParams::default();
    let started = Instant::now();
    let result = run_slam(&log, &params, hector, out.is_some());
    let elapsed_s = started.elapsed().as_secs_f64() - result.growing_s;
    let grid = result.grid;
    let estimate: Vec<Pose2> = result.poses.iter().map(|p| p.world_from_robot).collect();

    let ate = log.reference.as_ref().and_then(|r| ate(&estimate, r));
    let rpe = log
        .reference
        .as_ref()
        .and_then(|r| rpe(&estimate, r, &DEFAULT_RPE_SEGMENTS_M));
    let map_hausdorff = match (&log.reference, &ate) {
        (Some(reference), Some(ate)) => {
            let reference_grid = map_from_poses(&log, reference, &params);
            let slam_points = transformed(&occupied_points(&grid), &ate.reference_from_estimate);
            hausdorff(&slam_points, &occupied_points(&reference_grid))
        }
        _ => None,
    };
    let breaks = log.reference.as_ref().map(|r| breaks(&estimate, r));
    if let Some(path) = map_png {
        write_map_png(&grid, &estimate, breaks.as_deref().unwrap_or(&[]), path)?;
    }
    if let Some(path) = out {
        write_mcap(&result.poses, &result.growing, &grid, path)?;
    }
    Ok(Slam2dReport {
        input: file.display().to_string(),
        format: log.format,
        method: if hector { "hector" } else { "graph" },
        loop_closures: result.loop_closures,
        delayed_decisions: result.delayed_decisions,
        changed_decisions: result.changed_decisions,
        scans: log.scans.len(),
        scans_per_s: log.scans.len() as f64 / elapsed_s.max(1e-9),
        map_cells: grid
            .data
            .iter()
            .filter(|&&v| v != OccupancyGrid::UNKNOWN)
            .count(),
        map_occupied_cells: grid
            .data
            .iter()
            .filter(|&&v| v == OccupancyGrid::OCCUPIED)
            .count(),
        resolution_m: params.resolution_m,
        used_odometry: result.used_odometry,
        reference: log.reference_note,
        ate_rmse_m: ate.map(|a| a.rmse_m),
        ate_max_m: ate.map(|a| a.max_m),
        rpe_trans_pct: rpe.as_ref().map(|r| r.trans_pct),
        rpe_rot_deg_per_m: rpe.as_ref().map(|r| r.rot_deg_per_m),
        rpe_segment_lengths_m: DEFAULT_RPE_SEGMENTS_M.to_vec(),
        hausdorff: map_hausdorff,
        worst_step: log
            .reference
            .as_ref()
            .and_then(|r| worst_step(&estimate, r)),
        breaks,
    })
}

pub fn print_report(report: &Slam2dReport, json: bool) -> anyhow::Result<()> {
    if json {
        println!("{}", serde_json::to_string_pretty(report)?);
        return Ok(());
    }
    println!(
        "{} ({}): {} scans, {:.0} scans/s, {} ({} loop closures, {} of {} delayed decisions changed)",
        report.input,
        report.format,
        report.scans,
        report.scans_per_s,
        report.method,
        report.loop_closures,
        report.changed_decisions,
        report.delayed_decisions
    );
    println!(
        "map: {} observed cells, {} occupied, {} m cells; odometry {}",
        report.map_cells,
        report.map_occupied_cells,
        report.resolution_m,
        if report.used_odometry {
            "used as the prior"
        } else {
            "not used"
        }
    );
    if let Some(note) = report.reference {
        println!("reference: {note}");
    }
    if let (Some(ate), Some(t), Some(r)) = (
        report.ate_rmse_m,
        report.rpe_trans_pct,
        report.rpe_rot_deg_per_m,
    ) {
        println!(
            "ATE RMSE {ate:.3} m after rigid 2D alignment; RPE {t:.2} % and {r:.3} deg/m over {:?} m segments",
            report.rpe_segment_lengths_m
        );
    } else if let Some(ate) = report.ate_rmse_m {
        println!("ATE RMSE {ate:.3} m after rigid 2D alignment (path too short for the RPE)");
    }
    if let Some(w) = &report.worst_step {
        println!(
            "worst scan-to-scan motion vs the reference: scan {}, {:.3} m, {:.2} deg",
            w.scan, w.trans_m, w.rot_deg
        );
    }
    if let Some(b) = &report.breaks {
        match b.as_slice() {
            [] => println!("breaks from the reference: none"),
            _ => println!(
                "breaks from the reference (over 0.3 m or 5 deg in three scans): {} (near scans {:?})",
                b.len(),
                b
            ),
        }
    }
    if let Some(h) = &report.hausdorff {
        println!(
            "map vs reference map: Hausdorff {:.2} m, 95th percentile {:.2} m, mean {:.3} / {:.3} m",
            h.hausdorff_m, h.p95_m, h.a_to_b_mean_m, h.b_to_a_mean_m
        );
    }
    Ok(())
}

/// Reads a recording (MCAP or bag, by magic) or else a CARMEN log.
fn read_log(file: &Path) -> anyhow::Result<LaserLog> {
    let mut head = [0u8; 8];
    let n = std::fs::File::open(file)
        .and_then(|mut f| f.read(&mut head))
        .with_context(|| format!("cannot read {}", file.display()))?;
    let head = &head[..n];
    if head.starts_with(b"#ROSBAG") || head.starts_with(b"\x89MCAP") {
        read_recording(file)
    } else {
        let log = CarmenLog::read(file)?;
        let reference = log.scans.iter().map(|s| s.world_from_robot).collect();
        Ok(LaserLog {
            format: "carmen",
            odometry: vec![None; log.scans.len()],
            scans: log.scans.into_iter().map(|s| s.scan).collect(),
            reference: Some(reference),
            reference_note: Some(CARMEN_REFERENCE),
            robot_from_laser: log.robot_from_laser,
        })
    }
}

/// The scan_2d topic's scans, each with the latest odometry pose at or before it.
fn read_recording(file: &Path) -> anyhow::Result<LaserLog> {
    let rec = Recording::open(file)?;
    let format = match rec.format() {
        sitescan_core::io::Format::Mcap => "mcap",
        sitescan_core::io::Format::Bag => "bag",
    };
    let scan_topic = rec
        .roles()
        .topic_for(Role::Scan2d)
        .with_context(|| format!("{} has no LaserScan (scan_2d) topic", file.display()))?
        .to_string();
    let odom_topic = rec.roles().topic_for(Role::Odometry).map(str::to_string);
    let mut topics = vec![scan_topic.as_str()];
    topics.extend(odom_topic.as_deref());
    let (mut scans, mut odometry) = (Vec::new(), Vec::new());
    let mut latest_odom: Option<Pose2> = None;
    for raw in rec.raw_messages_on(&topics) {
        let Some(env) = rec.decode(&raw?)? else {
            continue;
        };
        match env.message {
            Message::LaserScan(scan) => {
                scans.push(scan);
                odometry.push(latest_odom);
            }
            Message::Odometry(o) => latest_odom = Some(pose2_from_pose3(&o.frame_from_child)),
            Message::Pose(p) => latest_odom = Some(pose2_from_pose3(&p.pose)),
            _ => {}
        }
    }
    anyhow::ensure!(
        !scans.is_empty(),
        "{}: no LaserScan message on {scan_topic}",
        file.display()
    );
    Ok(LaserLog {
        format,
        scans,
        odometry,
        reference: None,
        reference_note: None,
        robot_from_laser: Pose2::identity(),
    })
}

/// The occupancy map the same scans make from the reference poses (one level, same model).
fn map_from_poses(log: &LaserLog, reference: &[Pose2], params: &SlamParams) -> OccupancyGrid {
    let mut map = MultiResolutionMap::new(params.resolution_m, 1);
    for (scan, world_from_robot) in log.scans.iter().zip(reference) {
        let points = scan_points::endpoints_in_robot(
            scan,
            &log.robot_from_laser,
            params.min_range_m,
            params.max_range_m,
        );
        let (sensor, endpoints) =
            scan_points::in_world(&points, world_from_robot, &log.robot_from_laser);
        map.integrate(
            sensor,
            &endpoints,
            params.log_odds_hit,
            params.log_odds_free,
        );
    }
    map.occupancy_grid("map", sitescan_core::types::Time::ZERO)
}

/// The radius of the ring round a break on the map picture: 0.75 m, wider than half a corridor,
/// so that it stands out over the path.
const BREAK_RING_M: f64 = 0.75;

/// The map as a picture: the path red and, where the run broke from the reference, a blue ring
/// round the scan's pose.
fn write_map_png(
    grid: &OccupancyGrid,
    path_in_map: &[Pose2],
    breaks: &[usize],
    out: &Path,
) -> anyhow::Result<()> {
    let mut picture = MapPicture::new(grid)?;
    let path: Vec<Point2<f64>> = path_in_map
        .iter()
        .map(|p| Point2::new(p.translation.x, p.translation.y))
        .collect();
    picture.polyline(&path, [220, 30, 30]);
    for p in breaks.iter().filter_map(|&i| path.get(i)) {
        picture.ring(*p, BREAK_RING_M, [30, 90, 230]);
    }
    picture.write(out)
}

/// `/slam_out_pose` per scan and `/map` as hector_mapping publishes them: the maps made on the
/// way (each stamped with its last scan) and the final one, in time order.
fn write_mcap(
    poses: &[StampedPose2],
    growing: &[OccupancyGrid],
    grid: &OccupancyGrid,
    out: &Path,
) -> anyhow::Result<()> {
    let mut writer =
        McapWriter::create(out).with_context(|| format!("creating {}", out.display()))?;
    let mut maps = growing.iter().chain(std::iter::once(grid)).peekable();
    for p in poses {
        let msg = Message::Pose(PoseStamped {
            stamp: p.stamp,
            frame_id: "map".into(),
            pose: pose3_from_pose2(&p.world_from_robot, 0.0),
        });
        writer.write("/slam_out_pose", p.stamp, &msg)?;
        while let Some(map) = maps.next_if(|m| m.stamp <= p.stamp) {
            writer.write("/map", map.stamp, &Message::OccupancyGrid(map.clone()))?;
        }
    }
    for map in maps {
        writer.write("/map", map.stamp, &Message::OccupancyGrid(map.clone()))?;
    }
    writer.finish()?;
    Ok(())
}
