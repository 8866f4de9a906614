//! Tests of the OS1 model against geometry worked out by hand.

use nalgebra::{Translation3, UnitQuaternion, Vector3};

use super::*;
use crate::sim::Material;
use crate::sim::testworld::{GROUND_ID, TestCylinder, TestWorld};

/// The OS1 with its beams leaving from the sensor origin, so that ranges are plain distances.
fn centred_lidar(seed: u64) -> Os1Lidar {
    Os1Lidar::new(
        Os1Config {
            beam_origin_offset_m: 0.0,
            ..Os1Config::default()
        },
        seed,
    )
}

fn at(x: f64, y: f64, z: f64) -> Pose3 {
    Pose3::translation(x, y, z)
}

fn range_m(sweep: &LidarSweep, i: usize) -> f64 {
    f64::from(sweep.range_mm[i]) * 1e-3
}

fn sigma_m(range_m: f64) -> f64 {
    let c = Os1Config::default();
    c.range_noise_sigma_m + c.range_noise_per_m * range_m
}

/// A concrete wall whose face is the plane x = `x_m`, spanning |y| <= `half_y`, |z| <= `half_z`.
fn wall(world: TestWorld, id: u32, x_m: f64, half_y: f64, half_z: f64) -> TestWorld {
    world.with_aabb(
        id,
        Material::Concrete,
        [x_m, -half_y, -half_z],
        [x_m + 0.2, half_y, half_z],
    )
}

#[test]
fn rings_span_plus_minus_22_5_degrees_uniformly_from_the_top() {
    let lidar = centred_lidar(0);
    assert!((lidar.elevation_rad(0).to_degrees() - 22.5).abs() < 1e-12);
    assert!((lidar.elevation_rad(127).to_degrees() + 22.5).abs() < 1e-12);
    for ring in 1..128 {
        let step = lidar.elevation_rad(ring - 1) - lidar.elevation_rad(ring);
        assert!((step.to_degrees() - 45.0 / 127.0).abs() < 1e-12);
    }

    // Inside a silo every beam returns; each point's elevation is its ring's.
    let world = TestWorld::empty().with_cylinder(TestCylinder {
        id: 7,
        material: Material::Concrete,
        centre_xy_m: [0.0, 0.0],
        radius_m: 10.0,
        z_min_m: -10.0,
        z_max_m: 10.0,
    });
    let sweep = centred_lidar(1).sweep(&world, Time::ZERO, &|_| Pose3::identity());
    assert_eq!(sweep.returns(), 128 * 1024);
    for i in 0..sweep.len() {
        let [x, y, z] = sweep.xyz_m[i].map(f64::from);
        let elevation = z.atan2(x.hypot(y));
        assert!((elevation - lidar.elevation_rad(usize::from(sweep.ring[i]))).abs() < 1e-5);
        let azimuth = y.atan2(x).rem_euclid(std::f64::consts::TAU);
        let expected = lidar.azimuth_rad(sweep.column_of(i));
        let diff = (azimuth - expected + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        assert!(
            diff.abs() < 1e-5,
            "point {i}: azimuth {azimuth} vs {expected}"
        );
    }
}

#[test]
fn wall_at_5_m_returns_its_distance_within_noise() {
    let world = wall(TestWorld::empty(), 5, 5.0, 3.0, 2.0);
    let mut lidar = centred_lidar(2);
    let sweep = lidar.sweep(&world, Time::ZERO, &|_| Pose3::identity());
    let (mut hits, mut sum_err, mut sum_sq) = (0usize, 0.0, 0.0);
    for ring in 0..128 {
        for column in 0..1024 {
            let dir = lidar.beam_dir_in_sensor(ring, column);
            let i = sweep.index(ring, column);
            let t = 5.0 / dir.x;
            let (y, z) = (t * dir.y, t * dir.z);
            let inside = dir.x > 0.0 && y.abs() < 2.99 && z.abs() < 1.99;
            let outside = dir.x <= 0.0 || y.abs() > 3.01 || z.abs() > 2.01;
            if inside {
                assert!(
                    sweep.is_return(i),
                    "ring {ring} column {column} misses the wall"
                );
                assert_eq!(sweep.truth.object_id[i], 5);
                let err = range_m(&sweep, i) - t;
                assert!(err.abs() < 5.0 * sigma_m(t), "range error {err}");
                hits += 1;
                sum_err += err;
                sum_sq += err * err;
            } else if outside {
                assert!(
                    !sweep.is_return(i),
                    "ring {ring} column {column} hits nothing real"
                );
            }
        }
    }
    let mean = sum_err / hits as f64;
    let std = (sum_sq / hits as f64 - mean * mean).sqrt();
    assert!(hits > 10_000, "{hits} wall hits");
    assert!(mean.abs() < 0.001, "mean range error {mean}");
    assert!((std / sigma_m(5.5) - 1.0).abs() < 0.15, "range noise {std}");
}

#[test]
fn pole_is_hit_by_as_many_columns_as_its_angular_width() {
    let pole = |id, x: f64, radius_m| TestCylinder {
        id,
        material: Material::Steel,
        centre_xy_m: [x, 0.0],
        radius_m,
        z_min_m: -5.0,
        z_max_m: 5.0,
    };
    let world = TestWorld::empty()
        .with_cylinder(pole(8, 5.0, 0.1))
        .with_cylinder(pole(9, -10.0, 0.3));
    let mut lidar = Os1Lidar::new(Os1Config::default(), 3);
    let sweep = lidar.sweep(&world, Time::ZERO, &|_| Pose3::identity());
    let column_step = std::f64::consts::TAU / 1024.0;
    for (id, d, r) in [(8, 5.0f64, 0.1f64), (9, 10.0, 0.3)] {
        let expected = 2.0 * (r / d).asin() / column_step;
        for ring in [60, 63, 64, 67] {
            let columns = (0..1024)
                .filter(|&c| sweep.truth.object_id[sweep.index(ring, c)] == id)
                .count();
            assert!(
                (columns as f64 - expected).abs() <= 1.5,
                "pole {id}, ring {ring}: {columns} columns, expected {expected:.2}"
            );
        }
    }
}

#[test]
fn ground_range_of_a_downward_ring_is_height_over_sine() {
    let height_m = 1.2;
    let world = TestWorld::flat_ground();
    let mut lidar = centred_lidar(4);
    let sweep = lidar.sweep(&world, Time::ZERO, &|_| at(0.0, 0.0, height_m));
    for ring in 0..128 {
        let elevation = lidar.elevation_rad(ring);
        let hits: Vec<f64> = (0..1024)
            .map(|c| sweep.index(ring, c))
            .filter(|&i| sweep.is_return(i))
            .map(|i| range_m(&sweep, i))
            .collect();
        if elevation >= 0.0 {
            assert!(hits.is_empty(), "ring {ring} looks up but hits the ground");
        } else if elevation < -2f64.to_radians() {
            let expected = height_m / (-elevation).sin();
            assert_eq!(hits.len(), 1024, "ring {ring}");
            let mean = hits.iter().sum::<f64>() / hits.len() as f64;
            assert!(
                (mean - expected).abs() < 0.003,
                "ring {ring}: {mean} vs {expected}"
            );
            let worst = hits
                .iter()
                .map(|r| (r - expected).abs())
                .fold(0.0, f64::max);
            assert!(
                worst < 5.5 * sigma_m(expected),
                "ring {ring}: {worst} m off"
            );
        }
    }
}

#[test]
fn rolling_shutter_distorts_a_moving_sweep_and_deskewing_removes_it() {
    // Driving at 5 m/s towards a wall 10 m ahead while turning at 1 rad/s.
    let world = wall(TestWorld::empty(), 5, 10.0, 30.0, 10.0);
    let moving = |s: f64| {
        Pose3::from_parts(
            Translation3::new(5.0 * s, 0.0, 0.0),
            UnitQuaternion::from_euler_angles(0.0, 0.0, 1.0 * s),
        )
    };
    let sweep = centred_lidar(5).sweep(&world, Time::ZERO, &moving);
    let (deskewed, ids) = sweep.deskewed_in_world();
    assert!(deskewed.len() > 1000);
    assert!(ids.iter().all(|&id| id == 5));
    let worst_deskewed = deskewed
        .positions_m
        .iter()
        .map(|p| (f64::from(p[0]) - 10.0).abs())
        .fold(0.0, f64::max);
    assert!(
        worst_deskewed < 5.0 * sigma_m(30.0),
        "deskewed off the wall by {worst_deskewed}"
    );

    // Taking the whole sweep at the start pose misplaces the late columns by up to ~0.5 m.
    let start = *sweep.world_from_sensor_start().expect("poses");
    let naive = sweep.to_point_cloud().transformed(&start, "world");
    let worst_naive = naive
        .positions_m
        .iter()
        .map(|p| (f64::from(p[0]) - 10.0).abs())
        .fold(0.0, f64::max);
    assert!(
        worst_naive > 0.3,
        "expected motion distortion, got {worst_naive}"
    );

    // Deskewed into the start frame, then moved by the start pose: the same world points.
    let (in_start, _) = sweep.deskewed_in_start_frame();
    let again = in_start.transformed(&start, "world");
    for (a, b) in again.positions_m.iter().zip(&deskewed.positions_m) {
        assert!((0..3).all(|k| (a[k] - b[k]).abs() < 1e-3));
    }
}

#[test]
fn intensity_falls_with_incidence_angle() {
    let panel = |yaw: f64| {
        TestWorld::empty().with_box(
            6,
            Material::Concrete,
            Pose3::from_parts(
                Translation3::new(5.0, 0.0, 0.0),
                UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
            ),
            Vector3::new(0.005, 3.0, 3.0),
        )
    };
    let mean_near_axis = |world: &TestWorld| {
        let sweep = centred_lidar(6).sweep(world, Time::ZERO, &|_| Pose3::identity());
        let (mut signal, mut refl, mut n) = (0.0, 0.0, 0.0);
        for ring in 56..72 {
            for column in (1020..1024).chain(0..5) {
                let i = sweep.index(ring, column);
                assert_eq!(sweep.truth.object_id[i], 6);
                signal += f64::from(sweep.intensity[i]);
                refl += f64::from(sweep.reflectivity[i]);
                n += 1.0;
            }
        }
        (signal / n, refl / n)
    };
    let (head_on, head_on_refl) = mean_near_axis(&panel(0.0));
    let (oblique, _) = mean_near_axis(&panel(60f64.to_radians()));
    // Concrete (0.35) head-on at 5 m: 1000 * 0.35 / (1 + 1) = 175 counts; reflectivity 35.
    assert!((head_on - 175.0).abs() < 8.0, "head-on signal {head_on}");
    assert!(
        (head_on_refl - 35.0).abs() < 2.0,
        "head-on reflectivity {head_on_refl}"
    );
    let ratio = oblique / head_on;
    assert!(
        (ratio - 0.5).abs() < 0.05,
        "signal at 60 deg / head-on = {ratio}"
    );
}

#[test]
fn netting_returns_about_one_minus_its_pass_through() {
    let world = wall(TestWorld::empty(), 21, 8.0, 20.0, 20.0).with_aabb(
        20,
        Material::Netting,
        [5.0, -2.0, -2.0],
        [5.004, 2.0, 2.0],
    );
    let mut lidar = centred_lidar(7);
    let sweep = lidar.sweep(&world, Time::ZERO, &|_| Pose3::identity());
    let (mut behind_netting, mut from_netting) = (0usize, 0usize);
    for ring in 0..128 {
        for column in 0..1024 {
            let dir = lidar.beam_dir_in_sensor(ring, column);
            let t = 5.0 / dir.x;
            if dir.x > 0.0 && (t * dir.y).abs() < 1.99 && (t * dir.z).abs() < 1.99 {
                let i = sweep.index(ring, column);
                behind_netting += 1;
                match sweep.truth.object_id[i] {
                    20 => from_netting += 1,
                    21 => assert!(range_m(&sweep, i) > 7.9),
                    other => panic!("beam through the netting hit {other}"),
                }
            }
        }
    }
    let fraction = from_netting as f64 / behind_netting as f64;
    let expected = 1.0 - f64::from(Material::Netting.pass_through());
    assert!(behind_netting > 10_000);
    assert!(
        (fraction - expected).abs() < 0.02,
        "netting returned {fraction}"
    );
}

#[test]
fn beam_origin_offset_keeps_points_on_the_surface() {
    let world = wall(TestWorld::empty(), 5, 5.0, 3.0, 2.0);
    let sweep =
        Os1Lidar::new(Os1Config::default(), 8).sweep(&world, Time::ZERO, &|_| Pose3::identity());
    let wall_points: Vec<usize> = (0..sweep.len())
        .filter(|&i| sweep.truth.object_id[i] == 5)
        .collect();
    assert!(wall_points.len() > 10_000);
    for &i in &wall_points {
        assert!((f64::from(sweep.xyz_m[i][0]) - 5.0).abs() < 5.0 * sigma_m(6.0));
    }
    // Head-on, the reported range is the offset plus the distance from the beam origin: 5 m.
    let i = sweep.index(63, 0);
    assert!((range_m(&sweep, i) - 5.0).abs() < 5.0 * sigma_m(5.0));
}

fn busy_world() -> TestWorld {
    wall(TestWorld::flat_ground(), 21, 8.0, 20.0, 20.0)
        .with_aabb(20, Material::Netting, [5.0, -2.0, -2.0], [5.004, 2.0, 2.0])
        .with_aabb(
            22,
            Material::Vegetation,
            [-4.0, -6.0, 0.0],
            [-3.0, 6.0, 2.0],
        )
}

fn walking(s: f64) -> Pose3 {
    Pose3::from_parts(
        Translation3::new(0.8 * s, 0.1 * s, 0.6 + 0.01 * (12.0 * s).sin()),
        UnitQuaternion::from_euler_angles(0.2 * s, -0.3 * s, 0.5 * s),
    )
}

#[test]
fn same_seed_gives_the_same_sweep_and_a_split_sweep_equals_the_sequential_one() {
    let world = busy_world();
    let mut sequential = Os1Lidar::new(Os1Config::default(), 42);
    let first = sequential.sweep(&world, Time::from_ns(7), &walking);
    assert_eq!(
        first,
        Os1Lidar::new(Os1Config::default(), 42).sweep(&world, Time::from_ns(7), &walking)
    );
    assert_ne!(
        first,
        Os1Lidar::new(Os1Config::default(), 43).sweep(&world, Time::from_ns(7), &walking)
    );
    let second = sequential.sweep(&world, Time::from_ns(7), &walking);
    assert_ne!(
        first.range_mm, second.range_mm,
        "each sweep draws new noise"
    );

    let mut split = Os1Lidar::new(Os1Config::default(), 42);
    let index = split.begin_sweep();
    let bounds = [0, 100, 101, 517, 900, 1024];
    let blocks: Vec<ColumnBlock> = std::thread::scope(|scope| {
        let handles: Vec<_> = bounds
            .windows(2)
            .rev()
            .map(|w| {
                let (lidar, world) = (&split, &world);
                scope.spawn(move || lidar.sweep_columns(world, index, w[0]..w[1], &walking))
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("thread"))
            .collect()
    });
    let assembled = split
        .assemble(Time::from_ns(7), index, blocks)
        .expect("whole sweep");
    assert_eq!(assembled, first);
}

#[test]
fn assembling_needs_every_column_once() {
    let world = TestWorld::flat_ground();
    let mut lidar = centred_lidar(9);
    let index = lidar.begin_sweep();
    let pose = |_| at(0.0, 0.0, 1.0);
    let part = lidar.sweep_columns(&world, index, 0..500, &pose);
    assert_eq!(
        lidar.assemble(Time::ZERO, index, vec![part.clone()]),
        Err(AssembleError::Coverage {
            column: 500,
            times: 0
        })
    );
    assert_eq!(
        lidar.assemble(Time::ZERO, index + 1, vec![part]),
        Err(AssembleError::WrongSweep {
            sweep: index + 1,
            block: index
        })
    );
}

#[test]
fn point_cloud_holds_the_valid_returns_with_time_and_ring() {
    let world = busy_world();
    let sweep = Os1Lidar::new(Os1Config::default(), 10).sweep(&world, Time::from_ns(5), &walking);
    let cloud = sweep.to_point_cloud();
    assert!(cloud.validate().is_ok());
    assert_eq!(cloud.len(), sweep.returns());
    assert_eq!(cloud.frame_id, OS1_FRAME_ID);
    let times = cloud.point_time_s.as_ref().expect("times");
    assert!(times.iter().all(|&t| (0.0..0.1).contains(&t)));
    assert!(cloud.ring.as_ref().expect("rings").iter().all(|&r| r < 128));
    assert_eq!(sweep.t_ns[sweep.index(5, 512)], 50_000_000);
    assert!(sweep.truth.object_id.contains(&GROUND_ID));
    assert!((0..sweep.len()).all(|i| sweep.is_return(i) || sweep.xyz_m[i] == [0.0; 3]));
}

/// Sensor cost per ray against trivial worlds. Run with
/// `cargo test --release -p sitescan-core sim::lidar -- --ignored --nocapture`.
#[test]
#[ignore = "timing; run in release"]
fn sensor_overhead_per_ray() {
    struct Nothing;
    impl RayCaster for Nothing {
        fn cast_ray(
            &self,
            _: &Point3<f64>,
            _: &Vector3<f64>,
            _: f64,
        ) -> Option<crate::sim::RayHit> {
            None
        }
    }
    /// Every ray hits concrete 10 m away, head-on: no geometry at all.
    struct Everywhere;
    impl RayCaster for Everywhere {
        fn cast_ray(
            &self,
            _: &Point3<f64>,
            dir: &Vector3<f64>,
            _: f64,
        ) -> Option<crate::sim::RayHit> {
            Some(crate::sim::RayHit {
                distance_m: 10.0,
                normal: -dir,
                object_id: 2,
                material: Material::Concrete,
            })
        }
    }
    let ground = TestWorld::flat_ground();
    let netting = TestWorld::empty().with_cylinder(TestCylinder {
        id: 3,
        material: Material::Netting,
        centre_xy_m: [0.0, 0.0],
        radius_m: 10.0,
        z_min_m: -20.0,
        z_max_m: 20.0,
    });
    let mut lidar = Os1Lidar::new(Os1Config::default(), 11);
    let pose = |_| at(0.0, 0.0, 0.6);
    // CPU time of this thread (Linux), so that a busy machine does not inflate the numbers.
    let cpu_ns = || -> Option<f64> {
        let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
        text.split_whitespace().next()?.parse().ok()
    };
    let rays = (20 * 128 * 1024) as f64;
    let report = |name: &str, cpu: Option<f64>, wall: std::time::Instant, returns: usize| {
        let wall_ns = wall.elapsed().as_nanos() as f64 / rays;
        let cpu_per_ray = cpu_ns()
            .zip(cpu)
            .map(|(b, a)| (b - a) / rays)
            .unwrap_or(f64::NAN);
        println!(
            "{name}: {cpu_per_ray:.1} ns CPU ({wall_ns:.1} ns wall) per ray, {returns} returns"
        );
    };
    let mut sweep = LidarSweep::default();
    let mut time = |name: &str, world: &dyn RayCaster, lidar: &mut Os1Lidar| {
        // The world's own share: the same rays, cast once each, without the sensor.
        let (wall, cpu) = (std::time::Instant::now(), cpu_ns());
        let mut hits = 0;
        let origin = Point3::new(0.0, 0.0, 0.6);
        for _ in 0..20 {
            for ring in 0..128 {
                for column in 0..1024 {
                    let dir = lidar.beam_dir_in_sensor(ring, column);
                    hits += usize::from(
                        std::hint::black_box(world.cast_ray(&origin, &dir, 120.0)).is_some(),
                    );
                }
            }
        }
        report(&format!("{name}, world only"), cpu, wall, hits);
        let (wall, cpu) = (std::time::Instant::now(), cpu_ns());
        let mut returns = 0;
        for _ in 0..20 {
            lidar.sweep_into(world, Time::ZERO, &pose, &mut sweep);
            returns += std::hint::black_box(&sweep).returns();
        }
        report(&format!("{name}, sweep_into"), cpu, wall, returns);
        let (wall, cpu) = (std::time::Instant::now(), cpu_ns());
        let mut returns = 0;
        for _ in 0..20 {
            returns += std::hint::black_box(lidar.sweep(world, Time::ZERO, &pose)).returns();
        }
        report(&format!("{name}, fresh sweep"), cpu, wall, returns);
    };
    time("no hit (pure sensor overhead)", &Nothing, &mut lidar);
    time(
        "constant hit (sensor overhead per return)",
        &Everywhere,
        &mut lidar,
    );
    time("ground plane (half the rays hit)", &ground, &mut lidar);
    time(
        "netting silo (every ray, pass-through)",
        &netting,
        &mut lidar,
    );
}
