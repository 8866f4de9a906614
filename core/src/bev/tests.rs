//! Stories of the BEV: a pole on flat ground, the density formula, pixel geometry, the
//! incremental update against a full projection, PNG files, and the simulator's seed-0 site.

use super::*;
use crate::map::testscans::{cloud, plane, sim_scans};
use crate::map::{MapConfig, VoxelMap};
use crate::types::Footprint;

fn grid_10m() -> BevGrid {
    BevGrid::centered(0.0, 0.0, 10.0, 10.0, 0.05).unwrap()
}

/// Flat ground at 0.51 m over 10 m x 10 m and a pole at (2.025, 3.025) up to 10.51 m (heights
/// a fifth of a voxel off the voxel boundaries, so each pole point has its own voxel).
fn ground_and_pole() -> VoxelMap {
    let mut m = VoxelMap::new(MapConfig::default()).unwrap();
    let mut points = plane(-4.975, -4.975, 4.975, 4.975, 0.51, 0.05);
    points.extend((1..=200).map(|k| [2.025, 3.025, 0.51 + 0.05 * k as f32]));
    m.insert(&cloud(&points, 300.0)).unwrap();
    m
}

#[test]
fn a_10_m_pole_on_flat_ground_is_one_pixel_of_height_10() {
    let m = ground_and_pole();
    let bev = Bev::project(grid_10m(), &m);
    let (col, row) = bev.grid().pixel_of(2.025, 3.025).unwrap();
    assert_eq!(
        (col, row),
        (140, 39),
        "x = 2.025 is column 140, y = 3.025 row 39 from the top"
    );
    let h = bev.height_m(col, row, m.ground()).unwrap();
    assert!((h - 10.0).abs() < 1e-4, "{h}");
    assert_eq!(
        bev.count(col, row),
        201,
        "the pole's 200 voxels and the ground's one"
    );
    assert_eq!(bev.density(col, row), 1.0);
    let heights = bev.height_plane(m.ground());
    let tall: Vec<usize> = (0..heights.len()).filter(|&i| heights[i] > 0.01).collect();
    assert_eq!(
        tall,
        vec![row as usize * 200 + col as usize],
        "only the pole stands up"
    );
    assert_eq!(bev.density(col + 1, row), density_of_count(1));
}

#[test]
fn density_follows_complex_yolo() {
    assert_eq!(density_of_count(0), 0.0);
    assert!((density_of_count(1) - 2f32.ln() / 64f32.ln()).abs() < 1e-7);
    assert!(
        (density_of_count(7) - 0.5).abs() < 1e-6,
        "ln 8 / ln 64 = 1/2"
    );
    assert!((density_of_count(63) - 1.0).abs() < 1e-6);
    assert_eq!(density_of_count(10_000), 1.0, "clamped");
    assert_eq!(
        density_of_count(64),
        1.0,
        "the plane's table of 64 values holds every other"
    );
}

#[test]
fn config_reads_from_partial_toml_with_defaults() {
    let c: BevConfig = toml::from_str("resolution_m = 0.1\n[region]\nsize_x_m = 50.0\n").unwrap();
    assert_eq!(c.resolution_m, 0.1);
    assert_eq!((c.region.size_x_m, c.region.size_y_m), (50.0, 30.0));
    assert_eq!(c.scale, BevScale::default());
    let g = c.grid().unwrap();
    assert_eq!((g.width_px, g.height_px), (500, 300));
    assert_eq!((g.min_x_m, g.min_y_m), (-25.0, -15.0));
    let back: BevConfig = toml::from_str(&toml::to_string(&c).unwrap()).unwrap();
    assert_eq!(back, c);
}

#[test]
fn pixel_centres_map_back_to_their_pixel_everywhere_including_edges_and_negative_coordinates() {
    let g = BevGrid::centered(-7.3, -2.1, 3.0, 2.0, 0.05).unwrap();
    assert_eq!((g.width_px, g.height_px), (60, 40));
    for row in 0..g.height_px {
        for col in 0..g.width_px {
            let (x, y) = g.map_from_pixel(col, row);
            assert_eq!(g.pixel_of(x, y), Some((col, row)));
        }
    }
    // North up: row 0 holds the max y.
    let (x, y) = g.map_from_pixel(0, 0);
    assert!((x - (-8.8 + 0.025)).abs() < 1e-9 && (y - (-1.1 - 0.025)).abs() < 1e-9);
    // Half-open: the west and south edges are in, the east and north edges are out.
    assert_eq!(g.pixel_of(g.min_x_m, g.min_y_m), Some((0, 39)));
    assert_eq!(g.pixel_of(g.max_x_m(), -2.0), None);
    assert_eq!(g.pixel_of(-7.0, g.max_y_m()), None);
    assert_eq!(g.pixel_of(-7.0, g.max_y_m() - 1e-9).map(|p| p.1), Some(0));
    assert_eq!(g.pixel_of(g.min_x_m - 1e-9, -2.0), None);
    assert_eq!(g.pixel_of(f64::NAN, -2.0), None);
    assert_eq!(BevConfig::default().grid().unwrap().width_px, 600);
    assert!(BevGrid::new(0.0, 0.0, 0.0, 10, 10).is_err());
}

#[test]
fn the_highest_pixel_inside_a_turned_box_is_its_max_height() {
    let mut m = VoxelMap::new(MapConfig::default()).unwrap();
    let mut points = plane(-4.975, -4.975, 4.975, 4.975, 0.01, 0.05);
    // A box 4 m long, 1 m deep, turned 45 degrees about the origin; a 3 m post inside it on its
    // axis and a 6 m post outside it, but inside its axis-aligned bounds.
    points.extend((1..=60).map(|k| [1.025, 1.025, 0.01 + 0.05 * k as f32]));
    points.extend((1..=120).map(|k| [1.275, -0.475, 0.01 + 0.05 * k as f32]));
    m.insert(&cloud(&points, 1.0)).unwrap();
    let bev = Bev::project(grid_10m(), &m);
    let turned = Footprint {
        center_x_m: 0.0,
        center_y_m: 0.0,
        length_m: 4.0,
        depth_m: 1.0,
        yaw_rad: std::f64::consts::FRAC_PI_4,
    };
    let h = bev.max_height_in(&turned, m.ground()).unwrap();
    assert!((h - 3.0).abs() < 1e-4, "{h}");
    let axis_aligned = Footprint::axis_aligned(-2.0, -2.0, 2.0, 2.0);
    let h = bev.max_height_in(&axis_aligned, m.ground()).unwrap();
    assert!((h - 6.0).abs() < 1e-4, "{h}");
    let far = Footprint::axis_aligned(40.0, 40.0, 41.0, 41.0);
    assert_eq!(bev.max_height_in(&far, m.ground()), None);
}

#[test]
fn incremental_updates_over_20_scans_equal_a_full_projection_bit_for_bit() {
    let (_site, scans) = sim_scans(0, 20, 6.0);
    let mut map = VoxelMap::new(MapConfig::default()).unwrap();
    let grid = BevConfig::default().grid().unwrap();
    let mut bev = Bev::new(grid);
    let (mut raised, mut dirty_tiles) = (0, 0);
    for scan in &scans {
        map.insert(scan).unwrap();
        let u = bev.update(&map).unwrap();
        assert_eq!(u.version, map.version());
        raised += u.raised;
        dirty_tiles += u.dirty_tiles.len();
        if let Some(d) = u.dirty {
            for t in &u.dirty_tiles {
                let overlaps = t.col < d.col + d.width
                    && d.col < t.col + t.width
                    && t.row < d.row + d.height
                    && d.row < t.row + t.height;
                assert!(overlaps, "tile {t:?} outside the dirty rectangle {d:?}");
            }
        }
    }
    assert!(raised > 0, "later scans raised older voxels' intensity");
    assert!(dirty_tiles > 0);
    let full = Bev::project(grid, &map);
    let bits = |b: &Bev| {
        let (z, n, i) = b.raw_planes();
        let z: Vec<u32> = z.iter().map(|v| v.to_bits()).collect();
        let i: Vec<u32> = i.iter().map(|v| v.to_bits()).collect();
        (z, n, i)
    };
    assert!(
        bits(&bev) == bits(&full),
        "incremental and full planes differ"
    );
    assert_eq!(bev.map_version(), full.map_version());
    // Nothing new: an update touches nothing.
    let u = bev.update(&map).unwrap();
    assert_eq!((u.new_points, u.raised, u.dirty), (0, 0, None));
}

#[test]
fn an_update_from_another_map_is_refused() {
    let m = ground_and_pole();
    let mut bev = Bev::project(grid_10m(), &m);
    let other = VoxelMap::new(MapConfig::default()).unwrap();
    let e = bev.update(&other).unwrap_err();
    assert!(
        matches!(
            e,
            BevError::MapBehind {
                bev_version: 1,
                map_version: 0
            }
        ),
        "{e}"
    );
}

#[test]
fn dirty_tiles_cover_exactly_the_changed_pixels() {
    let mut m = VoxelMap::new(MapConfig::default()).unwrap();
    let mut bev = Bev::new(grid_10m());
    m.insert(&cloud(&[[-4.9, 4.9, 0.0]], 1.0)).unwrap();
    bev.update(&m).unwrap();
    m.insert(&cloud(&[[0.01, 0.01, 1.0], [4.9, -4.9, 0.0]], 1.0))
        .unwrap();
    let u = bev.update(&m).unwrap();
    assert_eq!(u.new_points, 2);
    // 200 px: tiles of 64 px, the last ones 8 px wide.
    assert_eq!(
        u.dirty_tiles,
        vec![
            PixelRect {
                col: 64,
                row: 64,
                width: 64,
                height: 64
            },
            PixelRect {
                col: 192,
                row: 192,
                width: 8,
                height: 8
            },
        ]
    );
    assert_eq!(
        u.dirty,
        Some(PixelRect {
            col: 100,
            row: 99,
            width: 99,
            height: 100
        }),
        "from (0.01, 0.01) at column 100, row 99 to (4.9, -4.9) at column 198, row 198"
    );
}

#[test]
fn png_files_decode_back_to_the_same_pixels() {
    let m = ground_and_pole();
    let bev = Bev::project(grid_10m(), &m);
    let scale = BevScale::default();
    let dir = std::env::temp_dir().join(format!("sitescan-bev-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for image in [
        bev.to_rgb8(m.ground(), &scale),
        bev.to_gray8(BevPlane::Height, m.ground(), &scale),
    ] {
        let path = dir.join(format!("{:?}.png", image.format));
        image.write_png(&path).unwrap();
        let decoder =
            png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&path).unwrap()));
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (200, 200));
        assert_eq!(&buf[..info.buffer_size()], &image.pixels[..]);
    }
    let rgb = bev.to_rgb8(m.ground(), &scale);
    let (col, row) = bev.grid().pixel_of(2.025, 3.025).unwrap();
    let at = (row as usize * 200 + col as usize) * 3;
    assert_eq!(
        &rgb.pixels[at..at + 3],
        &[255, 255, 77],
        "10 m tall, dense, 300 / 1000"
    );
    let missing = dir.join("no/such/dir/x.png");
    let e = rgb.write_png(&missing).unwrap_err();
    assert!(e.to_string().contains("no/such/dir/x.png"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_bev_of_seed_0_stands_tall_where_the_truth_has_scaffolds() {
    let (site, scans) = sim_scans(0, 5, 0.0);
    let mut map = VoxelMap::new(MapConfig::default()).unwrap();
    for scan in &scans {
        map.insert(scan).unwrap();
    }
    let bev = Bev::project(BevConfig::default().grid().unwrap(), &map);
    let ground = map.ground();
    let (mut near, mut tall) = (0, 0);
    for scaffold in &site.truth.scaffolds {
        for run in &scaffold.runs {
            let f = &run.footprint;
            let distance_m = f.center_x_m.hypot(f.center_y_m);
            let Some(h) = bev.max_height_in(f, ground) else {
                continue;
            };
            println!(
                "scaffold {} run {}: {distance_m:.1} m away, truth {:.2} m tall, BEV max {h:.2} m",
                scaffold.id, run.id, run.height_m
            );
            assert!(h < run.height_m as f32 + 0.5, "never taller than the truth");
            if distance_m < 14.0 {
                near += 1;
                tall += usize::from(h > 2.0);
            }
        }
    }
    if let Ok(dir) = std::env::var("SITESCAN_BEV_DIR") {
        let path = std::path::Path::new(&dir).join("seed_0_start.png");
        bev.to_rgb8(ground, &BevScale::default())
            .write_png(&path)
            .unwrap();
    }
    assert!(near > 0, "seed 0 has scaffolds within 14 m of the start");
    assert!(
        tall * 4 >= near * 3,
        "{tall} of {near} near runs stand tall in the BEV"
    );
    // The open ground round the start is flat in the height plane.
    let heights = bev.height_plane(ground);
    let mut ring: Vec<f32> = (0..heights.len())
        .filter_map(|i| {
            let (c, r) = ((i % 600) as u32, (i / 600) as u32);
            let (x, y) = bev.grid().map_from_pixel(c, r);
            let d = x.hypot(y);
            (d > 1.5 && d < site.truth.start.clear_radius_m && bev.count(c, r) > 0)
                .then_some(heights[i])
        })
        .collect();
    ring.sort_by(f32::total_cmp);
    assert!(!ring.is_empty());
    let p90 = ring[ring.len() * 9 / 10];
    assert!(
        p90 < 0.15,
        "90 % of the clear ground round the start under 15 cm: {p90}"
    );
}
