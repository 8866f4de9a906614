//! BEV projection and map insert speed on registered OS1-128 scans of the simulator (the dog
//! walking its survey route on site 0). The NumPy peer (`benches/bev_peer.py`) projects the
//! same final map; the driver `benches/bev.sh` runs both and prints the table of BENCHMARKS.md.
//!
//! ```text
//! cargo bench -p sitescan-core --bench bev -- DIR [--sweeps 200] [--reps 5]
//! ```
//!
//! DIR must be absolute (cargo runs the binary in `core/`). Measured:
//!
//! - **map insert**: each scan into the growing `VoxelMap` (points per second of scan points);
//!   also the voxel lookup alone, one hash entry per voxel with `std`'s SipHash and with the
//!   map's `GridHasher`, and the map's brick index (`VoxelIndex`), on the same scans (why the
//!   map uses neither `std`'s default hasher nor one entry per voxel);
//! - **BEV incremental**: `Bev::update` after each insert (the default 30 m x 30 m grid);
//! - **BEV full**: `Bev::project` of the final map, `--reps` times (median), into the default
//!   grid and into a grid over the whole site; and reading the height plane and the RGB image;
//! - **geometric detection**: `GeometricDetector::detect` on the final 30 m x 30 m BEV at
//!   0.05 m/px (600 x 600 px), median of at least 5 runs, and the planes' preparation.
//!
//! Writes to DIR: `map_xyzi.f32` (the final map, x y z max-intensity, f32 little-endian),
//! `grids.json` (the grids), `planes_<grid>.bin` (max z f32, count u32, max intensity f32,
//! row-major, for the peer to compare) and `rust.json` (the numbers).

use std::collections::HashMap;
use std::hash::BuildHasher;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use nalgebra::{Point2, Vector3};
use rayon::prelude::*;
use sitescan_core::bev::{Bev, BevConfig, BevGrid, BevScale};
use sitescan_core::detect::geometric::GeometricDetector;
use sitescan_core::detect::{DetectInput, Detector};
use sitescan_core::map::{GridBuildHasher, MapConfig, VoxelIndex, VoxelKey, VoxelMap};
use sitescan_core::sim::lidar::ColumnBlock;
use sitescan_core::sim::survey::{FreeGrid, survey_route, survey_stops};
use sitescan_core::sim::{
    ColumnRunner, RobotKind, RobotParams, SimConfig, SimEvent, Simulation, Site, SiteConfig,
    Terrain,
};
use sitescan_core::types::{PointCloud, RobotCommand, Time};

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

/// The first `sweeps` registered scans (world = map frame) of the dog on its survey route.
fn scans(site: &Site, sweeps: usize) -> Vec<PointCloud> {
    let mut sim = Simulation::new(site, SimConfig::new(RobotKind::Dog, 0));
    sim.command(&RobotCommand::FollowWaypoints {
        waypoints_m: route(site),
        speed_mps: None,
    });
    let mut out = Vec::with_capacity(sweeps);
    while out.len() < sweeps {
        for e in sim.advance(0.1, &Parallel) {
            if let SimEvent::Sweep { sweep, .. } = e {
                out.push(sweep.deskewed_in_world().0);
            }
        }
    }
    out.truncate(sweeps);
    out
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Seconds to look up (and insert) every point's voxel in a `HashMap` with hasher `S`.
fn voxel_lookup_s<S: BuildHasher + Default>(map: &VoxelMap, scans: &[PointCloud]) -> f64 {
    let mut voxels: HashMap<VoxelKey, u32, S> = HashMap::default();
    let started = Instant::now();
    for scan in scans {
        for p in &scan.positions_m {
            if let Some(k) = map.voxel_of(p) {
                let n = voxels.len() as u32;
                voxels.entry(k).or_insert(n);
            }
        }
    }
    let s = started.elapsed().as_secs_f64();
    std::hint::black_box(voxels.len());
    s
}

/// Seconds to look up (and insert) every point's voxel in the map's brick index.
fn brick_lookup_s(map: &VoxelMap, scans: &[PointCloud]) -> f64 {
    let mut voxels = VoxelIndex::default();
    let mut n = 0u32;
    let started = Instant::now();
    for scan in scans {
        for p in &scan.positions_m {
            if let Some(k) = map.voxel_of(p) {
                voxels.get_or_insert_with(&k, || {
                    n += 1;
                    n - 1
                });
            }
        }
    }
    let s = started.elapsed().as_secs_f64();
    std::hint::black_box(voxels.bricks());
    s
}

fn write_planes(path: &Path, bev: &Bev) {
    let (z, n, i) = bev.raw_planes();
    let mut bytes = Vec::with_capacity(z.len() * 12);
    z.iter()
        .for_each(|v| bytes.extend_from_slice(&v.to_le_bytes()));
    n.iter()
        .for_each(|v| bytes.extend_from_slice(&v.to_le_bytes()));
    i.iter()
        .for_each(|v| bytes.extend_from_slice(&v.to_le_bytes()));
    std::fs::write(path, bytes).expect("write planes");
}

fn grid_json(g: &BevGrid) -> serde_json::Value {
    serde_json::json!({
        "min_x_m": g.min_x_m, "min_y_m": g.min_y_m, "resolution_m": g.resolution_m,
        "width_px": g.width_px, "height_px": g.height_px,
    })
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.iter().all(|a| a != "--bench") {
        println!("bev bench: run with `cargo bench -p sitescan-core --bench bev -- DIR`");
        return;
    }
    let args: Vec<&String> = args.iter().filter(|a| *a != "--bench").collect();
    let value = |name: &str| {
        args.iter()
            .position(|a| *a == name)
            .and_then(|i| args.get(i + 1))
            .and_then(|v| v.parse::<usize>().ok())
    };
    let sweeps = value("--sweeps").unwrap_or(200);
    let reps = value("--reps").unwrap_or(5).max(1);
    let dir = args
        .iter()
        .find(|a| !a.starts_with("--") && a.parse::<usize>().is_err())
        .map_or_else(
            || Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/bench-data/bev"),
            PathBuf::from,
        );
    std::fs::create_dir_all(&dir).expect("create DIR");

    eprintln!("simulating {sweeps} sweeps of site 0 ...");
    let site = Site::generate(0, &SiteConfig::default());
    let scans = scans(&site, sweeps);
    let scan_points: usize = scans.iter().map(PointCloud::len).sum();

    // Map insert and incremental BEV, scan after scan.
    let mut map = VoxelMap::new(MapConfig::default()).expect("default config");
    let roi_grid = BevConfig::default().grid().expect("default grid");
    let mut bev = Bev::new(roi_grid);
    let (mut insert_s, mut update_s) = (Vec::new(), Vec::new());
    let mut updated_points = 0usize;
    for scan in &scans {
        let t = Instant::now();
        map.insert(scan).expect("insert");
        insert_s.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        let u = bev.update(&map).expect("update");
        update_s.push(t.elapsed().as_secs_f64());
        updated_points += u.new_points + u.raised;
    }
    let insert_total: f64 = insert_s.iter().sum();
    let mut slowest: Vec<(usize, f64)> = insert_s.iter().copied().enumerate().collect();
    slowest.sort_by(|a, b| b.1.total_cmp(&a.1));
    slowest.truncate(5);
    let update_total: f64 = update_s.iter().sum();
    let std_s = voxel_lookup_s::<std::collections::hash_map::RandomState>(&map, &scans);
    let grid_s = voxel_lookup_s::<GridBuildHasher>(&map, &scans);
    let brick_s = brick_lookup_s(&map, &scans);

    // Full projections of the final map.
    let r = &site.truth.region;
    let site_grid = BevGrid::centered(
        0.5 * (r.min_x_m + r.max_x_m),
        0.5 * (r.min_y_m + r.max_y_m),
        r.max_x_m - r.min_x_m + 20.0,
        r.max_y_m - r.min_y_m + 20.0,
        0.05,
    )
    .expect("site grid");
    let mut full = serde_json::Map::new();
    let mut grids = serde_json::Map::new();
    for (name, grid) in [("roi30", roi_grid), ("site", site_grid)] {
        let mut times: Vec<f64> = (0..reps)
            .map(|_| {
                let t = Instant::now();
                std::hint::black_box(Bev::project(grid, &map));
                t.elapsed().as_secs_f64()
            })
            .collect();
        let best = times.iter().copied().fold(f64::INFINITY, f64::min);
        let projected = Bev::project(grid, &map);
        if name == "roi30" {
            assert!(
                projected == bev,
                "incremental BEV differs from the full projection"
            );
        }
        let mut read_s: Vec<f64> = (0..reps)
            .map(|_| {
                let t = Instant::now();
                std::hint::black_box(projected.to_rgb8(map.ground(), &BevScale::default()));
                t.elapsed().as_secs_f64()
            })
            .collect();
        write_planes(&dir.join(format!("planes_{name}.bin")), &projected);
        full.insert(
            name.into(),
            serde_json::json!({
                "project_s": median(&mut times), "project_best_s": best,
                "to_rgb8_s": median(&mut read_s),
                "pixels": grid.len(),
            }),
        );
        grids.insert(name.into(), grid_json(&grid));
    }

    // Geometric detection on the 30 m x 30 m grid at 0.05 m/px, planes ready (what the
    // workstation does after each BEV update), and the planes' preparation apart.
    let t = Instant::now();
    let planes = (
        bev.height_plane(map.ground()),
        bev.density_plane(),
        bev.intensity_plane()
            .iter()
            .map(|i| (i / 1000.0).clamp(0.0, 1.0))
            .collect::<Vec<f32>>(),
    );
    let planes_s = t.elapsed().as_secs_f64();
    let input = DetectInput {
        stamp: Time::ZERO,
        width: roi_grid.width_px as usize,
        height: roi_grid.height_px as usize,
        resolution_m: roi_grid.resolution_m,
        left_x_m: roi_grid.min_x_m,
        top_y_m: roi_grid.max_y_m(),
        height_above_ground_m: &planes.0,
        density: &planes.1,
        intensity: &planes.2,
    };
    let mut detector = GeometricDetector::default();
    let mut detections = 0;
    let mut detect_s: Vec<f64> = (0..reps.max(5))
        .map(|_| {
            let t = Instant::now();
            detections = detector.detect(&input).expect("valid planes").len();
            t.elapsed().as_secs_f64()
        })
        .collect();
    let detect_best_s = detect_s.iter().copied().fold(f64::INFINITY, f64::min);

    // The final map for the peer.
    let mut f = std::io::BufWriter::new(
        std::fs::File::create(dir.join("map_xyzi.f32")).expect("create map file"),
    );
    for chunk in map.chunks() {
        for (p, stats) in chunk.positions_m.iter().zip(&chunk.stats) {
            for v in [p[0], p[1], p[2], stats.max_intensity] {
                f.write_all(&v.to_le_bytes()).expect("write map");
            }
        }
    }
    f.flush().expect("write map");
    std::fs::write(
        dir.join("grids.json"),
        serde_json::to_string_pretty(&serde_json::Value::Object(grids)).expect("json"),
    )
    .expect("write grids");

    let ms = |s: f64| s * 1e3;
    let out = serde_json::json!({
        "detect_roi30_s": median(&mut detect_s), "detect_roi30_best_s": detect_best_s,
        "detect_planes_s": planes_s, "detections": detections,
        "sweeps": sweeps, "reps": reps, "scan_points": scan_points, "map_points": map.len(),
        "insert_s": insert_total, "insert_median_ms": ms(median(&mut insert_s)),
        "insert_max_ms": ms(insert_s.iter().copied().fold(0.0, f64::max)),
        "insert_slowest_scan_ms": slowest.iter().map(|&(i, s)| (i, ms(s))).collect::<Vec<_>>(),
        "update_s": update_total, "update_median_ms": ms(median(&mut update_s)),
        "update_max_ms": ms(update_s.iter().copied().fold(0.0, f64::max)),
        "updated_points": updated_points,
        "voxel_lookup_std_s": std_s, "voxel_lookup_grid_s": grid_s,
        "voxel_lookup_bricks_s": brick_s, "bricks": map.bricks(),
        "full": full,
    });
    let text = serde_json::to_string_pretty(&out).expect("json");
    std::fs::write(dir.join("rust.json"), text.clone() + "\n").expect("write rust.json");
    println!("{text}");
}
