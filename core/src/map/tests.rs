//! Stories of the map: dedupe, crop, the change contract, the ground under a deck, and the
//! cost of a real scan.

use super::testscans::{cloud, plane, sim_scans};
use super::*;

fn map() -> VoxelMap {
    VoxelMap::new(MapConfig::default()).unwrap()
}

#[test]
fn the_same_scan_twice_adds_nothing_but_hits() {
    let mut m = map();
    let scan = cloud(&plane(0.025, 0.025, 2.0, 2.0, 0.01, 0.05), 100.0);
    let first = m.insert(&scan).unwrap();
    assert_eq!(
        first.new_voxels,
        scan.len(),
        "one voxel per point on a 5 cm lattice"
    );
    let (len, version) = (m.len(), m.version());
    let again = m.insert(&scan).unwrap();
    assert_eq!(again.new_voxels, 0);
    assert_eq!(again.merged, scan.len());
    assert_eq!(m.len(), len);
    assert_eq!(m.version(), version, "nothing a copy must re-read changed");
    assert_eq!(m.hits(0), Some(2));
    assert!(m.changes_since(version).unwrap().is_empty());
}

#[test]
fn a_voxel_keeps_its_first_point_and_its_brightest_intensity() {
    let mut m = map();
    m.insert(&cloud(&[[0.01, 0.01, 0.01]], 50.0)).unwrap();
    m.insert(&cloud(&[[0.04, 0.04, 0.04]], 80.0)).unwrap();
    m.insert(&cloud(&[[0.02, 0.03, 0.02]], 10.0)).unwrap();
    assert_eq!(m.len(), 1);
    assert_eq!(
        m.point_in_map(0),
        Some([0.01, 0.01, 0.01]),
        "the first point stays"
    );
    assert_eq!(m.max_intensity(0), Some(80.0));
    assert_eq!(m.hits(0), Some(3));
    assert_eq!(
        m.version(),
        2,
        "the brighter point raised a version, the dimmer one did not"
    );
    assert_eq!(m.voxel_index(&[0.049, 0.0, 0.0]), Some(0));
    assert_eq!(m.voxel_index(&[0.051, 0.0, 0.0]), None);
}

#[test]
fn points_outside_the_roi_and_broken_points_are_ignored_and_counted() {
    let config = MapConfig {
        roi: Some(MapRoi::around(0.0, 0.0, 10.0, 10.0, -2.0, 20.0)),
        ..MapConfig::default()
    };
    let mut m = VoxelMap::new(config).unwrap();
    let points = [
        [1.0, 1.0, 0.0],
        [4.9, -4.9, 19.0],
        [5.1, 0.0, 0.0],      // beyond x
        [0.0, 0.0, -3.0],     // below
        [f32::NAN, 0.0, 0.0], // broken
        [0.0, f32::INFINITY, 0.0],
    ];
    let stats = m.insert(&cloud(&points, 1.0)).unwrap();
    assert_eq!(stats.points, 6);
    assert_eq!(stats.new_voxels, 2);
    assert_eq!(stats.outside_roi, 2);
    assert_eq!(stats.invalid, 2);
    assert_eq!(m.totals(), &stats);

    // No ROI: a NaN is still refused, a far point is kept.
    let mut m = map();
    let stats = m.insert(&cloud(&points, 1.0)).unwrap();
    assert_eq!(
        (stats.new_voxels, stats.outside_roi, stats.invalid),
        (4, 0, 2)
    );
}

#[test]
fn changes_since_hands_out_exactly_what_a_copy_lacks() {
    let mut m = map();
    assert_eq!(m.version(), 0);
    let c0 = m.changes_since(0).unwrap();
    assert!(c0.is_empty());

    m.insert(&cloud(&[[0.01, 0.0, 0.0], [1.01, 0.0, 0.0]], 10.0))
        .unwrap(); // v1: points 0, 1
    m.insert(&cloud(&[[2.01, 0.0, 0.0]], 10.0)).unwrap(); // v2: point 2
    // v3: point 0 brighter, point 3 new, point 3 brighter again in the same scan.
    let mut scan = cloud(
        &[[0.02, 0.0, 0.0], [3.01, 0.0, 0.0], [3.02, 0.0, 0.0]],
        10.0,
    );
    scan.intensity = vec![99.0, 5.0, 7.0];
    m.insert(&scan).unwrap();
    assert_eq!(m.version(), 3);

    let all = m.changes_since(0).unwrap();
    assert_eq!((all.since_version, all.version), (0, 3));
    assert_eq!(all.new_points, 0..4);
    assert_eq!(
        all.raised_intensity().count(),
        0,
        "all new: nothing is merely raised"
    );

    let since1 = m.changes_since(1).unwrap();
    assert_eq!(since1.new_points, 2..4);
    assert_eq!(since1.raised_intensity().collect::<Vec<_>>(), vec![0]);

    let since2 = m.changes_since(2).unwrap();
    assert_eq!(since2.new_points, 3..4);
    assert_eq!(since2.raised_intensity().collect::<Vec<_>>(), vec![0]);
    assert_eq!(m.max_intensity(3), Some(7.0));

    assert!(m.changes_since(3).unwrap().is_empty());
    assert_eq!(
        m.changes_since(4),
        Err(MapError::FutureVersion {
            asked: 4,
            current: 3
        })
    );
}

#[test]
fn new_points_come_as_chunk_ranges_for_the_gpu() {
    let mut m = map();
    // CHUNK_POINTS + 10 distinct voxels on one line, 5 cm apart, in two scans.
    let points: Vec<[f32; 3]> = (0..CHUNK_POINTS + 10)
        .map(|i| {
            [
                0.025 + 0.05 * (i % 1000) as f32,
                0.025 + 0.05 * (i / 1000) as f32,
                0.0,
            ]
        })
        .collect();
    m.insert(&cloud(&points[..CHUNK_POINTS - 5], 1.0)).unwrap();
    let v = m.version();
    m.insert(&cloud(&points[CHUNK_POINTS - 5..], 1.0)).unwrap();
    assert_eq!(m.len(), CHUNK_POINTS + 10);
    assert_eq!(m.chunks().len(), 2);
    assert_eq!(m.chunks()[0].positions_m.len(), CHUNK_POINTS);
    let ranges: Vec<_> = m.changes_since(v).unwrap().new_chunk_ranges().collect();
    assert_eq!(
        ranges,
        vec![(0, CHUNK_POINTS - 5..CHUNK_POINTS), (1, 0..10)]
    );
    assert_eq!(m.point_in_map(CHUNK_POINTS), Some(points[CHUNK_POINTS]));
}

#[test]
fn a_scan_in_another_frame_or_with_ragged_arrays_is_refused_whole() {
    let mut m = map();
    m.insert(&cloud(&[[0.0, 0.0, 0.0]], 1.0)).unwrap();
    let mut other = cloud(&[[1.0, 0.0, 0.0]], 1.0);
    other.frame_id = "odom".into();
    let e = m.insert(&other).unwrap_err();
    assert!(matches!(e, MapError::FrameMismatch { .. }), "{e}");
    assert!(e.to_string().contains("\"odom\""), "{e}");
    let mut ragged = cloud(&[[1.0, 0.0, 0.0]], 1.0);
    ragged.intensity.clear();
    assert!(matches!(m.insert(&ragged), Err(MapError::BadCloud { .. })));
    assert_eq!(m.len(), 1);
}

#[test]
fn bad_configs_name_the_setting() {
    let bad = MapConfig {
        voxel_size_m: 0.0,
        ..MapConfig::default()
    };
    let e = VoxelMap::new(bad).unwrap_err();
    assert!(e.to_string().contains("voxel_size_m"), "{e}");
    let mut bad = MapConfig::default();
    bad.ground.rank = 0;
    assert!(
        VoxelMap::new(bad)
            .unwrap_err()
            .to_string()
            .contains("ground.rank")
    );
}

#[test]
fn config_reads_from_partial_toml_with_defaults() {
    let c: MapConfig = toml::from_str("voxel_size_m = 0.1\n[ground]\nrank = 4\n").unwrap();
    assert_eq!(c.voxel_size_m, 0.1);
    assert_eq!(c.ground.rank, 4);
    assert_eq!(c.ground.cell_size_m, 1.0);
    assert_eq!(c.roi, None);
    let back: MapConfig = toml::from_str(&toml::to_string(&c).unwrap()).unwrap();
    assert_eq!(back, c);
}

/// 10 m x 10 m of ground at 0.3 m; a 4 m x 4 m scaffold deck at 2.3 m over x, y in [2, 6], with
/// the ground seen under it between the standards (a sparser lattice); a 2 m x 2 m container
/// top at 2.9 m over x, y in [-4, -2] with no ground seen under it.
fn ground_deck_and_container() -> VoxelMap {
    let mut m = map();
    let mut points = Vec::new();
    for p in plane(-4.975, -4.975, 9.975, 9.975, 0.3, 0.05) {
        let under_container = (-4.0..-2.0).contains(&p[0]) && (-4.0..-2.0).contains(&p[1]);
        let under_deck = (2.0..6.0).contains(&p[0]) && (2.0..6.0).contains(&p[1]);
        let seen_under_deck = (p[0] * 20.0) as i32 % 4 == 0;
        if !under_container && (!under_deck || seen_under_deck) {
            points.push(p);
        }
    }
    points.extend(plane(2.025, 2.025, 5.975, 5.975, 2.3, 0.05));
    points.extend(plane(-3.975, -3.975, -2.025, -2.025, 2.9, 0.05));
    // Stray returns below the ground: 5 per square metre in a few cells.
    for k in 0..5 {
        points.push([0.5 + 0.1 * k as f32, 0.5, -0.6]);
    }
    m.insert(&cloud(&points, 10.0)).unwrap();
    m
}

#[test]
fn the_ground_under_a_scaffold_deck_is_the_ground_not_the_deck() {
    let m = ground_deck_and_container();
    let g = m.ground();
    for (x, y) in [(4.0, 4.0), (2.5, 5.5), (3.3, 2.7)] {
        let z = g.height_at(x, y).unwrap();
        assert!((z - 0.3).abs() < 0.01, "under the deck at ({x}, {y}): {z}");
    }
    assert_eq!(
        g.cell_low_m((4, 4)),
        Some(0.3),
        "the lowest points of the column"
    );
}

#[test]
fn a_container_top_with_no_ground_under_it_takes_the_ground_around_it() {
    let m = ground_deck_and_container();
    let g = m.ground();
    assert_eq!(
        g.cell_low_m((-4, -4)),
        Some(2.9),
        "the cell itself saw only the top"
    );
    let z = g.height_at(-3.0, -3.0).unwrap();
    assert!((z - 0.3).abs() < 0.01, "{z}");
}

#[test]
fn stray_points_below_the_ground_do_not_pull_it_down() {
    let m = ground_deck_and_container();
    let z = m.ground().height_at(0.5, 0.5).unwrap();
    assert!((z - 0.3).abs() < 0.01, "{z}");
}

#[test]
fn where_nothing_was_seen_the_ground_comes_from_the_neighbours_or_the_whole_map() {
    let mut m = map();
    assert_eq!(
        m.ground().height_at(0.0, 0.0),
        None,
        "an empty map knows no ground"
    );
    // Two patches of ground: 1.0 m high around x = 0, 2.0 m high around x = 20.
    let mut points = plane(-1.975, -1.975, 1.975, 1.975, 1.0, 0.05);
    points.extend(plane(18.025, -1.975, 21.975, 1.975, 2.0, 0.05));
    points.extend(plane(38.025, -1.975, 41.975, 1.975, 2.0, 0.05));
    m.insert(&cloud(&points, 1.0)).unwrap();
    let g = m.ground();
    let near = g.height_at(3.5, 0.0).unwrap();
    assert!(
        (near - 1.0).abs() < 1e-4,
        "two cells past the patch: {near}"
    );
    assert_eq!(g.global_height_m(), Some(2.0), "median of the cells");
    let far = g.height_at(10.0, 30.0).unwrap();
    assert!((far - 2.0).abs() < 1e-4, "far from every cell: {far}");
}

#[test]
fn ground_on_a_slope_is_bilinear_between_cell_centres() {
    let mut m = map();
    // z = 0.1 x: a 10 % slope, sampled every 5 cm.
    let points: Vec<[f32; 3]> = plane(0.025, 0.025, 9.975, 9.975, 0.0, 0.05)
        .into_iter()
        .map(|[x, y, _]| [x, y, 0.1 * x])
        .collect();
    m.insert(&cloud(&points, 1.0)).unwrap();
    for x in [2.5f32, 3.0, 3.7, 6.2] {
        let z = m.ground().height_at(f64::from(x), 5.0).unwrap();
        // The 8th-lowest voxel of a cell lies near its low (west) edge: under 0.1 m of the truth.
        assert!(z <= 0.1 * x && z > 0.1 * x - 0.1, "x = {x}: {z}");
    }
}

#[test]
fn inserting_a_real_100k_point_scan_is_cheap() {
    let (_site, scans) = sim_scans(0, 3, 0.0);
    let mut m = map();
    for (i, scan) in scans.iter().enumerate() {
        let started = std::time::Instant::now();
        let stats = m.insert(scan).unwrap();
        let ms = started.elapsed().as_secs_f64() * 1e3;
        println!(
            "scan {i}: {} points, {} new voxels, {} merged: insert {ms:.2} ms ({:.1} Mpts/s; this is a {} build)",
            stats.points,
            stats.new_voxels,
            stats.merged,
            stats.points as f64 / ms * 1e-3,
            if cfg!(debug_assertions) {
                "debug"
            } else {
                "release"
            }
        );
        assert!(stats.points > 50_000, "an OS1-128 scan: {}", stats.points);
    }
    assert!(
        m.totals().merged > m.totals().new_voxels,
        "standing still, scans overlap"
    );
}

#[test]
fn the_fast_floor_agrees_with_f64_floor_and_refuses_what_i32_cannot_hold() {
    use super::voxel::floor_i32;
    for v in [
        0.0,
        -0.0,
        0.5,
        -0.5,
        1.0,
        -1.0,
        -1e-12,
        2.999_999,
        -2.000_001,
        123_456.7,
        -123_456.7,
        2_147_483_647.5,
        -2_147_483_648.0,
        -2_147_483_647.5,
    ] {
        assert_eq!(floor_i32(v), Some(v.floor() as i32), "{v}");
    }
    for v in [
        2_147_483_648.0,
        -2_147_483_648.5,
        f64::NAN,
        f64::INFINITY,
        -1e300,
    ] {
        assert_eq!(floor_i32(v), None, "{v}");
    }
}
