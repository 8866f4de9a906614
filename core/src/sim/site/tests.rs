//! Tests of whole generated sites: determinism, promised ranges, placement, reachability,
//! the object table, and ray-casting speed (printed, never asserted).

use std::time::Instant;

use nalgebra::{Point3, Vector3};

use super::*;
use crate::sim::layout::{distance_between, distance_to_point};
use crate::sim::truth::{Footprint, PartKind, ScaffoldKind};
use crate::sim::{RayCaster, Terrain};

fn all_footprints(site: &Site) -> Vec<(Footprint, &'static str, u32)> {
    let mut out = Vec::new();
    for b in &site.truth.buildings {
        out.push((b.footprint, "building", b.object_id));
    }
    for s in &site.truth.scaffolds {
        for r in &s.runs {
            out.push((r.footprint, "scaffold", s.id));
        }
    }
    for c in &site.truth.clutter {
        out.push((c.footprint, "clutter", c.object_id));
    }
    out
}

#[test]
fn the_same_seed_gives_the_same_site_and_other_seeds_differ() {
    let config = SiteConfig::default();
    let a = Site::generate(42, &config);
    let b = Site::generate(42, &config);
    assert_eq!(a, b);
    assert_eq!(a.truth_json(), b.truth_json());
    let c = Site::generate(43, &config);
    assert_ne!(a.truth, c.truth);
    assert_ne!(a.world, c.world);
}

#[test]
fn clutter_settings_do_not_move_the_scaffolds() {
    let mut config = SiteConfig::default();
    let a = Site::generate(5, &config);
    config.clutter.count = [0, 0];
    let b = Site::generate(5, &config);
    assert!(b.truth.clutter.is_empty());
    let fp = |s: &Site| {
        s.truth
            .scaffolds
            .iter()
            .flat_map(|s| s.runs.iter().map(|r| r.footprint))
            .collect::<Vec<_>>()
    };
    assert_eq!(fp(&a), fp(&b));
}

/// Seeds 0..50 (development seeds) with the default config: every count, size and placement
/// the config promises.
#[test]
fn seeds_0_to_50_keep_every_promised_range_and_gap() {
    let config = SiteConfig::default();
    let half = config.region_size_m * 0.5;
    for seed in 0..50 {
        let site = Site::generate(seed, &config);
        let t = &site.truth;
        assert!(
            (1..=2).contains(&t.buildings.len()),
            "seed {seed}: {} buildings",
            t.buildings.len()
        );
        assert!(
            (2..=6).contains(&t.scaffolds.len()),
            "seed {seed}: {} scaffolds",
            t.scaffolds.len()
        );
        assert!(
            (10..=30).contains(&t.clutter.len()),
            "seed {seed}: {} clutter",
            t.clutter.len()
        );
        let all = all_footprints(&site);
        for s in &t.scaffolds {
            assert_eq!(
                s.runs.len(),
                if matches!(s.kind, ScaffoldKind::LShape | ScaffoldKind::CornerWrap) {
                    2
                } else {
                    1
                }
            );
            if s.kind == ScaffoldKind::CornerWrap {
                assert!(
                    s.building.is_some(),
                    "seed {seed}: a corner wrap needs its building"
                );
            }
            for r in &s.runs {
                let length = r.bays as f64 * r.bay_length_m;
                assert!(
                    (4.0 - 1e-9..=30.0 + 1e-9).contains(&length),
                    "seed {seed}: run length {length}"
                );
                assert!(
                    (4.0..=20.0 + 1e-9).contains(&r.height_m),
                    "seed {seed}: height {}",
                    r.height_m
                );
                assert!(
                    (1.8..=3.0).contains(&r.bay_length_m),
                    "seed {seed}: bay {}",
                    r.bay_length_m
                );
                assert!(
                    (1.9..=2.1).contains(&r.lift_height_m),
                    "seed {seed}: lift {}",
                    r.lift_height_m
                );
                assert!((1..=2).contains(&r.bays_deep));
                for (x, y) in r.footprint.corners() {
                    assert!(
                        x.abs() <= half && y.abs() <= half,
                        "seed {seed}: run {} leaves the region",
                        r.id
                    );
                }
                assert!(distance_to_point(&r.footprint, 0.0, 0.0) >= config.start_clear_radius_m);
                // Clear of buildings (but its own), clutter and other scaffolds.
                for (other, what, id) in &all {
                    let gap = match *what {
                        "building" if s.building == Some(*id) => 0.0,
                        "scaffold" if *id == s.id => continue,
                        "scaffold" => config.scaffolds.min_spacing_m,
                        _ => config.walkable_gap_m,
                    };
                    let d = distance_between(&r.footprint, other);
                    assert!(
                        d >= gap - 1e-6,
                        "seed {seed}: scaffold {} run {} {d:.2} m from {what} {id}",
                        s.id,
                        r.id
                    );
                }
            }
        }
    }
}

/// Flood fill over a 0.25 m grid of the region from the start, with every footprint grown by
/// the half width of a robot dog.
#[test]
fn a_robot_dog_can_walk_from_the_start_to_every_scaffold() {
    let config = SiteConfig::default();
    let cell = 0.25;
    let half = config.region_size_m * 0.5;
    let n = (config.region_size_m / cell) as usize;
    let centre = |i: usize| -half + (i as f64 + 0.5) * cell;
    for seed in (0..50).step_by(5) {
        let site = Site::generate(seed, &config);
        let all = all_footprints(&site);
        let blocked: Vec<bool> = (0..n * n)
            .map(|k| {
                let (x, y) = (centre(k % n), centre(k / n));
                all.iter().any(|(f, _, _)| f.contains(x, y, 0.3))
            })
            .collect();
        let mut reached = vec![false; n * n];
        let start = (n / 2) * n + n / 2;
        let mut queue = vec![start];
        reached[start] = true;
        while let Some(k) = queue.pop() {
            let (i, j) = (k % n, k / n);
            let neighbours = [
                (i.wrapping_sub(1), j),
                (i + 1, j),
                (i, j.wrapping_sub(1)),
                (i, j + 1),
            ];
            for (a, b) in neighbours {
                if a < n && b < n && !blocked[b * n + a] && !reached[b * n + a] {
                    reached[b * n + a] = true;
                    queue.push(b * n + a);
                }
            }
        }
        for s in &site.truth.scaffolds {
            let near = (0..n * n).any(|k| {
                reached[k]
                    && s.runs
                        .iter()
                        .any(|r| r.footprint.contains(centre(k % n), centre(k / n), 1.0))
            });
            assert!(near, "seed {seed}: scaffold {} cannot be reached", s.id);
        }
    }
}

#[test]
fn every_hit_names_an_object_and_every_part_is_listed_once() {
    let site = Site::generate(3, &SiteConfig::default());
    for (i, o) in site.objects.iter().enumerate() {
        assert_eq!(o.id as usize, i);
    }
    assert!(
        site.world
            .primitives()
            .iter()
            .all(|p| (p.object_id as usize) < site.objects.len())
    );
    let mut listed = vec![0u32; site.objects.len()];
    for s in &site.truth.scaffolds {
        for r in &s.runs {
            for p in &r.parts {
                listed[p.object_id as usize] += 1;
                let o = &site.objects[p.object_id as usize];
                assert_eq!((o.scaffold, o.run), (Some(s.id), Some(r.id)));
                let cover = matches!(p.kind, PartKind::Netting | PartKind::Sheeting);
                assert_eq!(o.class == ObjectClass::ScaffoldCover, cover);
            }
        }
    }
    for o in &site.objects {
        let is_part = matches!(o.class, ObjectClass::Scaffold | ObjectClass::ScaffoldCover);
        assert_eq!(listed[o.id as usize], u32::from(is_part), "object {}", o.id);
    }
}

#[test]
fn the_ground_truth_survives_a_json_round_trip() {
    let site = Site::demo();
    let json = site.truth_json();
    let back: GroundTruth = serde_json::from_str(&json).unwrap();
    assert_eq!(back, site.truth);
    assert!(
        json.contains("\"kind\": \"corner_wrap\"")
            && json.contains("\"state\": \"partly_erected\"")
    );
}

#[test]
fn the_start_is_clear_and_on_the_ground() {
    let site = Site::demo();
    let start = site.start_pose();
    assert_eq!(
        (
            start.translation.x,
            start.translation.y,
            start.rotation.angle()
        ),
        (0.0, 0.0, 0.0)
    );
    let z = site.world.ground_height_m(0.0, 0.0);
    let hit = site
        .world
        .cast_ray(&Point3::new(0.0, 0.0, z + 50.0), &-Vector3::z(), 100.0)
        .unwrap();
    assert_eq!(hit.object_id, crate::sim::world::GROUND_OBJECT_ID);
    assert!((hit.distance_m - 50.0).abs() < 1e-6);
}

/// Seconds this thread has run on a CPU (Linux: /proc/thread-self/schedstat), so that other
/// processes sharing the machine do not count; wall-clock seconds elsewhere.
fn thread_cpu_secs(wall: &Instant) -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .map_or_else(|| wall.elapsed().as_secs_f64(), |ns| ns * 1e-9)
}

/// The beams of one OS1-128 sweep: 128 rows over -22.5..+22.5 deg, 1024 columns.
fn os1_128_directions() -> Vec<Vector3<f64>> {
    (0..128)
        .flat_map(|row| {
            let el = (-22.5 + 45.0 * row as f64 / 127.0_f64).to_radians();
            (0..1024).map(move |col| {
                let az = col as f64 * std::f64::consts::TAU / 1024.0;
                Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin())
            })
        })
        .collect()
}

/// An OS1-128 sweep (128 x 1024 beams, 0.3-120 m) from 0.6 m above the start, on one thread,
/// cast one ray at a time and column by column (as the sensor model casts). Prints rays per
/// second of this thread's CPU time over repeated sweeps (at least half a second, as the
/// kernel's CPU clock ticks in milliseconds) and of wall time; run with `--release` for the
/// numbers that matter. Nothing is asserted on time.
#[test]
fn ray_casting_speed_of_an_os1_128_sweep() {
    let dirs = os1_128_directions();
    let beams: Vec<(f64, f64)> = (0..128)
        .map(|row| {
            let el = (-22.5 + 45.0 * row as f64 / 127.0_f64).to_radians();
            (el.cos(), el.sin())
        })
        .collect();
    let min_secs = if cfg!(debug_assertions) { 0.0 } else { 0.5 };
    for (name, site) in [
        ("demo", Site::demo()),
        ("seed 0", Site::generate(0, &SiteConfig::default())),
    ] {
        let origin = Point3::new(0.0, 0.0, site.world.ground_height_m(0.0, 0.0) + 0.6);
        for by_column in [false, true] {
            let wall = Instant::now();
            let cpu0 = thread_cpu_secs(&wall);
            let (mut sweeps, mut hits) = (0usize, 0usize);
            let mut scratch = crate::sim::fan::FanScratch::default();
            while sweeps == 0 || thread_cpu_secs(&wall) - cpu0 < min_secs {
                hits = 0;
                if by_column {
                    for col in 0..1024 {
                        let az = col as f64 * std::f64::consts::TAU / 1024.0;
                        let fan = crate::sim::fan::Fan {
                            origin,
                            horizontal: Vector3::new(az.cos(), az.sin(), 0.0),
                            up: Vector3::z(),
                            beams: &beams,
                            max_range_m: 120.0,
                        };
                        site.world.prepare_fan(&fan, &mut scratch);
                        hits += (0..beams.len())
                            .filter(|&b| {
                                site.world
                                    .cast_fan_beam(&fan, &scratch, b, 0.0, 120.0)
                                    .is_some_and(|h| h.distance_m >= 0.3)
                            })
                            .count();
                    }
                } else {
                    hits = dirs
                        .iter()
                        .filter(|d| {
                            site.world
                                .cast_ray(&origin, d, 120.0)
                                .is_some_and(|h| h.distance_m >= 0.3)
                        })
                        .count();
                }
                sweeps += 1;
            }
            let rays = (dirs.len() * sweeps) as f64;
            let (cpu_rate, wall_rate) = (
                rays / (thread_cpu_secs(&wall) - cpu0),
                rays / wall.elapsed().as_secs_f64(),
            );
            println!(
                "{name}, {}: {} primitives; {:.2} M rays/s per CPU-second ({:.1}x real time for a 10 Hz OS1-128), {:.2} M rays/s wall; {:.0} % of beams return",
                if by_column {
                    "column by column"
                } else {
                    "ray by ray"
                },
                site.world.primitives().len(),
                cpu_rate / 1e6,
                cpu_rate / 1_310_720.0,
                wall_rate / 1e6,
                100.0 * hits as f64 / dirs.len() as f64
            );
        }
    }
}

/// Writes top views of the demo and seeds 0-2 for people to look at:
/// `SITESCAN_RENDER_DIR=/tmp/sites cargo test --release -p sitescan-core render_top_views -- --ignored`.
#[test]
#[ignore = "writes PNG files; run by hand"]
fn render_top_views() {
    let dir = std::path::PathBuf::from(
        std::env::var("SITESCAN_RENDER_DIR").unwrap_or_else(|_| "/tmp/sites".into()),
    );
    std::fs::create_dir_all(&dir).unwrap();
    let mut sites = vec![("demo".to_string(), Site::demo())];
    for seed in 0..3 {
        sites.push((
            format!("seed_{seed}"),
            Site::generate(seed, &SiteConfig::default()),
        ));
    }
    for (name, site) in &sites {
        let path = dir.join(format!("{name}.png"));
        crate::sim::render_top_view_png(site, &path, 10.0).unwrap();
        let eye = Point3::new(0.0, 0.0, site.world.ground_height_m(0.0, 0.0) + 0.6);
        let pano = dir.join(format!("{name}_panorama.png"));
        crate::sim::render::render_panorama_png(site, &eye, &pano, 4.0).unwrap();
        println!("{} {}", path.display(), pano.display());
    }
    let demo = &sites[0].1;
    let crop = dir.join("demo_corner.png");
    crate::sim::render::render_top_view_region_png(demo, (8.0, 4.0), 12.0, &crop, 60.0).unwrap();
    let eye = Point3::new(-2.0, -4.0, demo.world.ground_height_m(-2.0, -4.0) + 0.6);
    crate::sim::render::render_panorama_png(demo, &eye, &dir.join("demo_panorama_close.png"), 8.0)
        .unwrap();
}

#[test]
fn a_world_can_be_shared_between_threads() {
    fn shareable<T: Send + Sync>() {}
    shareable::<World>();
    shareable::<Site>();
}
