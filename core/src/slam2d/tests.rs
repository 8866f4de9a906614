//! Stories of the SLAM on a small synthetic room: matching recovers known offsets, the map
//! is updated only after the threshold, a walk through the room stays on the true path.

use nalgebra::{Point2, Vector2};

use super::*;
use super::{icp, keyframes, matching, multires, scan_points, step_sizes};
use crate::types::{LaserScan, OccupancyGrid, Pose2};

/// Walls of a 10 m x 6 m room with a pillar and an alcove, so no pose is ambiguous.
fn room_segments() -> Vec<[Point2<f64>; 2]> {
    let p = Point2::new;
    vec![
        [p(-5.0, -3.0), p(5.0, -3.0)],
        [p(5.0, -3.0), p(5.0, 3.0)],
        [p(5.0, 3.0), p(1.0, 3.0)],
        [p(1.0, 3.0), p(1.0, 4.0)],
        [p(1.0, 4.0), p(-1.0, 4.0)],
        [p(-1.0, 4.0), p(-1.0, 3.0)],
        [p(-1.0, 3.0), p(-5.0, 3.0)],
        [p(-5.0, 3.0), p(-5.0, -3.0)],
        [p(2.0, -1.0), p(2.6, -1.0)],
        [p(2.6, -1.0), p(2.6, -0.4)],
        [p(2.6, -0.4), p(2.0, -0.4)],
        [p(2.0, -0.4), p(2.0, -1.0)],
    ]
}

/// A 270 degree, 0.5 degree laser at `world_from_robot` in the room (exact ranges).
fn scan_at(world_from_robot: &Pose2) -> LaserScan {
    scan_while_moving(&|_| *world_from_robot, 0.0)
}

/// [`scan_at`] taken while the robot moves: beam `i` fires `i * dt_s` after the stamp, from
/// `world_from_robot_at(i * dt_s)`.
fn scan_while_moving(world_from_robot_at: &dyn Fn(f64) -> Pose2, dt_s: f64) -> LaserScan {
    scan_of(&room_segments(), 20.0, world_from_robot_at, dt_s)
}

/// The scan of a 270 degree, 0.5 degree laser of range `range_max_m` among `segments`.
fn scan_of(
    segments: &[[Point2<f64>; 2]],
    range_max_m: f64,
    world_from_robot_at: &dyn Fn(f64) -> Pose2,
    dt_s: f64,
) -> LaserScan {
    let n = 541;
    let angle_min = -135f64.to_radians();
    let inc = 0.5f64.to_radians();
    let ranges_m = (0..n)
        .map(|i| {
            let at = world_from_robot_at(i as f64 * dt_s);
            let a = at.rotation.angle() + angle_min + i as f64 * inc;
            let dir = Vector2::new(a.cos(), a.sin());
            let r = segments
                .iter()
                .filter_map(|[a, b]| ray_hits_segment(at * Point2::origin(), dir, *a, *b))
                .fold(f64::INFINITY, f64::min);
            if r <= range_max_m {
                r as f32
            } else {
                f32::INFINITY
            }
        })
        .collect();
    LaserScan {
        angle_min_rad: angle_min as f32,
        angle_max_rad: (angle_min + (n - 1) as f64 * inc) as f32,
        angle_increment_rad: inc as f32,
        time_increment_s: dt_s as f32,
        range_min_m: 0.05,
        range_max_m: range_max_m as f32,
        ranges_m,
        ..LaserScan::default()
    }
}

fn ray_hits_segment(
    o: Point2<f64>,
    d: Vector2<f64>,
    a: Point2<f64>,
    b: Point2<f64>,
) -> Option<f64> {
    let e = b - a;
    let denom = d.x * e.y - d.y * e.x;
    if denom.abs() < 1e-12 {
        return None;
    }
    let w = a - o;
    let t = (w.x * e.y - w.y * e.x) / denom;
    let u = (w.x * d.y - w.y * d.x) / denom;
    (t > 0.0 && (0.0..=1.0).contains(&u)).then_some(t)
}

fn pose(x: f64, y: f64, yaw: f64) -> Pose2 {
    Pose2::new(Vector2::new(x, y), yaw)
}

fn error(a: &Pose2, b: &Pose2) -> (f64, f64) {
    let d = a.inverse() * b;
    (d.translation.vector.norm(), d.rotation.angle().abs())
}

#[test]
fn matching_recovers_a_known_offset_in_the_room() {
    let mut slam = HectorSlam::new(SlamParams::default());
    slam.update(&scan_at(&Pose2::identity()), None);
    let truth = pose(0.3, -0.2, 0.12);
    let estimate = slam.update(&scan_at(&truth), None);
    let (dt, dr) = error(&truth, &estimate);
    assert!(dt < 0.02 && dr < 0.005, "off by {dt} m, {dr} rad");
}

#[test]
fn gauss_newton_on_one_level_converges_from_a_small_offset() {
    let mut map = MultiResolutionMap::new(0.05, 1);
    let scan = scan_at(&Pose2::identity());
    let points = scan_points::endpoints_in_robot(&scan, &Pose2::identity(), 0.1, 30.0);
    map.integrate(Point2::origin(), &points, logit(0.9), logit(0.4));
    let start = pose(0.04, -0.03, 0.02);
    let result = gauss_newton::match_scan(map.finest(), &points, start, 20, None);
    let (dt, dr) = error(&Pose2::identity(), &result);
    assert!(dt < 0.01 && dr < 0.006, "off by {dt} m, {dr} rad");
    assert!(
        gauss_newton::score(map.finest(), &points, &result)
            > gauss_newton::score(map.finest(), &points, &start)
    );
}

#[test]
fn a_walk_through_the_room_stays_on_the_true_path() {
    let mut slam = HectorSlam::new(SlamParams::default());
    let mut worst = 0.0f64;
    for k in 0..40 {
        let t = k as f64 / 39.0;
        let truth = pose(-3.5 + 6.0 * t, -1.5 + 2.5 * t * t, 0.8 * (3.0 * t).sin());
        // The world frame is the first pose, which is the truth's first pose shifted.
        let estimate = slam.update(&scan_at(&truth), None);
        let first = pose(-3.5, -1.5, 0.0);
        let (dt, _) = error(&(first.inverse() * truth), &estimate);
        worst = worst.max(dt);
    }
    assert!(worst < 0.05, "worst position error {worst} m");
}

#[test]
fn the_map_is_updated_only_after_the_robot_moved_enough() {
    let mut slam = HectorSlam::new(SlamParams::default());
    for k in 0..5 {
        slam.update(&scan_at(&pose(0.05 * k as f64, 0.0, 0.0)), None);
    }
    assert_eq!(
        slam.map().updates(),
        1,
        "0.2 m in all is below the 0.4 m threshold"
    );
    slam.update(&scan_at(&pose(0.5, 0.0, 0.0)), None);
    assert_eq!(slam.map().updates(), 2);
}

#[test]
fn odometry_prior_is_the_start_and_is_reported() {
    let mut slam = HectorSlam::new(SlamParams::default());
    let odom0 = pose(10.0, 5.0, 1.0);
    slam.update(&scan_at(&Pose2::identity()), Some(odom0));
    let step = pose(0.3, 0.1, 0.05);
    let estimate = slam.update(&scan_at(&step), Some(odom0 * step));
    let (dt, dr) = error(&(odom0 * step), &estimate);
    assert!(dt < 0.02 && dr < 0.005, "off by {dt} m, {dr} rad");
    assert!(slam.used_odometry());
}

#[test]
fn the_occupancy_grid_follows_the_ros_convention() {
    let mut slam = HectorSlam::new(SlamParams::default());
    // The robot 2 cm off the origin keeps the wall at x = 5 m off a cell boundary.
    slam.update(&scan_at(&pose(0.02, 0.02, 0.0)), None);
    let grid = slam.occupancy_grid();
    let at = |x: f64, y: f64| {
        let cell = grid.cell_at(Point2::new(x, y)).expect("inside the grid");
        grid.get(cell).expect("a cell")
    };
    assert_eq!(at(0.0, 0.0), OccupancyGrid::FREE);
    assert_eq!(at(4.975, 0.0), OccupancyGrid::OCCUPIED);
    assert_eq!(at(7.0, 0.0), OccupancyGrid::UNKNOWN);
    assert!(grid.data.iter().all(|&v| v == -1 || v == 0 || v == 100));
}

#[test]
fn a_turn_of_80_degrees_in_place_is_found_without_odometry() {
    // The Radish seattle log turns 80.6 degrees between two scans.
    let mut slam = HectorSlam::new(SlamParams::default());
    slam.update(&scan_at(&pose(-2.0, -1.0, 0.0)), None);
    let truth = pose(-2.0, -1.0, -80f64.to_radians());
    let estimate = slam.update(&scan_at(&truth), None);
    let (dt, dr) = error(&(pose(-2.0, -1.0, 0.0).inverse() * truth), &estimate);
    assert!(dt < 0.03 && dr < 0.01, "off by {dt} m, {dr} rad");
}

/// Walls 3 m apart along x, longer than the laser reaches either way, with a pilaster (0.2 m
/// wide, 0.1 m deep) every metre on both: the same every metre.
fn corridor_segments() -> Vec<[Point2<f64>; 2]> {
    let p = Point2::new;
    let mut segments = vec![
        [p(-60.0, -1.5), p(60.0, -1.5)],
        [p(-60.0, 1.5), p(60.0, 1.5)],
    ];
    for k in -60..=60 {
        let x = f64::from(k);
        for (wall, face) in [(-1.5, -1.1), (1.5, 1.1)] {
            segments.push([p(x - 0.2, wall), p(x - 0.2, face)]);
            segments.push([p(x - 0.2, face), p(x + 0.2, face)]);
            segments.push([p(x + 0.2, face), p(x + 0.2, wall)]);
        }
    }
    segments
}

/// A log kept the way the Radish logs were, a scan after each metre driven or half radian
/// turned, in a corridor that looks the same every metre (a corridor's evenly spaced doors),
/// already mapped from x = 0 to 8 m. Back at x = 3 m the robot crept 0.2 m while it turned
/// back, and drives on to x = 4 m: constant velocity says it creeps and turns again, and the
/// map fits the scan as well at x = 3 m as at 4 m. With the log's step size the match goes on
/// a metre; without it, it stays put.
#[test]
fn in_a_corridor_alike_every_metre_the_step_size_of_a_sub_sampled_log_decides_the_match() {
    let params = SlamParams::default();
    let walls = corridor_segments();
    let points = |at: &Pose2| {
        scan_points::endpoints_in_robot(
            &scan_of(&walls, 6.0, &|_| *at, 0.0),
            &Pose2::identity(),
            params.min_range_m,
            params.max_range_m,
        )
    };
    let mut map = multires::MultiResolutionMap::new(params.resolution_m, params.levels);
    for x in 0..=8 {
        let at = pose(f64::from(x), 0.0, 0.0);
        let (sensor, endpoints) = scan_points::in_world(&points(&at), &at, &Pose2::identity());
        map.integrate(
            sensor,
            &endpoints,
            params.log_odds_hit,
            params.log_odds_free,
        );
    }
    let previous = pose(3.0, 0.0, 0.0);
    let last_step = pose(0.2, 0.0, -0.5);
    let truth = pose(4.0, 0.0, 0.0);
    let scan = points(&truth);
    let thresholds = step_sizes::StepThresholds::new(1.0, 0.5);
    let matched = |params: &SlamParams, sub_sampled: Option<&step_sizes::StepThresholds>| {
        let starts = matching::starts(
            &map,
            params,
            &previous,
            &scan,
            &last_step,
            None,
            sub_sampled,
        );
        let sub_sampled = sub_sampled.map(|thresholds| matching::SubSampled {
            previous: &previous,
            thresholds,
        });
        matching::best_match(&map, params, &scan, &starts, sub_sampled)
    };
    let (kept_m, kept_rad) = error(&truth, &matched(&params, Some(&thresholds)));
    assert!(
        kept_m < 0.2 && kept_rad < 0.02,
        "off by {kept_m} m, {kept_rad} rad"
    );
    let (without_m, _) = error(&truth, &matched(&params, None));
    assert!(
        without_m > 0.7,
        "without the step size off by only {without_m} m"
    );
    // The starts a metre on are there, but without the weight the match stays put all the same.
    let unweighted = SlamParams {
        step_shortfall_weight_per_point: 0.0,
        ..params.clone()
    };
    let (unweighted_m, _) = error(&truth, &matched(&unweighted, Some(&thresholds)));
    assert!(
        unweighted_m > 0.7,
        "without the weight off by only {unweighted_m} m"
    );
}

/// The starts of a sub-sampled log are its distance threshold ahead of the robot (in the
/// robot's frame, not the world's), its angle threshold either way, and both at once; with
/// odometry, or with the weight at 0, there are no thresholds at all.
#[test]
fn a_sub_sampled_logs_starts_are_its_thresholds_ahead_and_turned_either_way() {
    let params = SlamParams::default();
    let map = multires::MultiResolutionMap::new(params.resolution_m, params.levels);
    let previous = pose(2.0, 1.0, 1.2);
    let thresholds = step_sizes::StepThresholds::new(1.0, 0.5);
    let starts = matching::starts(
        &map,
        &params,
        &previous,
        &[],
        &Pose2::identity(),
        None,
        Some(&thresholds),
    );
    for step in [
        pose(1.0, 0.0, 0.0),
        pose(0.0, 0.0, 0.5),
        pose(0.0, 0.0, -0.5),
        pose(1.0, 0.0, 0.5),
        pose(1.0, 0.0, -0.5),
    ] {
        let wanted = previous * step;
        let found = starts.iter().any(|s| {
            let (dt, dr) = error(s, &wanted);
            dt < 1e-9 && dr < 1e-9
        });
        assert!(found, "no start at {wanted:?} among {starts:?}");
    }
    let mut sizes = step_sizes::StepSizes::default();
    for k in 0..40 {
        sizes.push(&if k % 2 == 0 {
            pose(1.0, 0.0, 0.0)
        } else {
            pose(0.0, 0.0, 0.5)
        });
    }
    assert!(matching::sub_sampled_thresholds(&sizes, &params, None).is_some());
    let odometry = Some(pose(1.0, 0.0, 0.0));
    assert!(matching::sub_sampled_thresholds(&sizes, &params, odometry).is_none());
    let off = SlamParams {
        step_shortfall_weight_per_point: 0.0,
        ..params
    };
    assert!(matching::sub_sampled_thresholds(&sizes, &off, None).is_none());
}

/// Three laps of a loop through the room, one scan every ~0.4 m: the laps after the first find
/// loops against the first, and every pose stays on the true path.
#[test]
fn laps_of_the_room_close_loops_and_stay_on_the_true_path() {
    let mut slam = GraphSlam::new(SlamParams::default());
    let first = pose(-3.0, 0.0, -std::f64::consts::FRAC_PI_2);
    let per_lap = 40;
    let mut truths = Vec::new();
    for k in 0..3 * per_lap {
        let a = std::f64::consts::TAU * k as f64 / per_lap as f64;
        // An ellipse round the pillar, heading along it.
        let truth = pose(
            -3.0 * a.cos(),
            -1.8 * a.sin(),
            (-1.8 * a.cos()).atan2(3.0 * a.sin()),
        );
        slam.update(&scan_at(&truth), None);
        truths.push(first.inverse() * truth);
    }
    slam.optimize();
    assert!(slam.loop_closures() > 0, "no loop was closed");
    let poses = slam.poses();
    assert_eq!(poses.len(), truths.len());
    let worst = poses
        .iter()
        .zip(&truths)
        .map(|(p, t)| error(t, &p.world_from_robot).0)
        .fold(0.0f64, f64::max);
    assert!(worst < 0.05, "worst position error {worst} m");
    // Sequential constraints: one per scan after the first; the loops come on top.
    let sequential = slam.constraints().iter().filter(|c| !c.is_loop).count();
    assert_eq!(sequential, truths.len() - 1);
    let grid = slam.occupancy_grid();
    assert!(grid.data.contains(&OccupancyGrid::OCCUPIED));
}

#[test]
fn scans_without_returns_neither_panic_nor_lose_the_poses_so_far() {
    let mut slam = GraphSlam::new(SlamParams::default());
    let blind = LaserScan {
        ranges_m: vec![f32::INFINITY; 541],
        ..scan_at(&Pose2::identity())
    };
    slam.update(&blind, None);
    slam.update(&scan_at(&Pose2::identity()), None);
    slam.update(&blind, None);
    let truth = pose(0.3, 0.1, 0.05);
    let estimate = slam.update(&scan_at(&truth), None);
    assert_eq!(slam.poses().len(), 4);
    assert!(estimate.translation.vector.iter().all(|v| v.is_finite()));
    let mut hector = HectorSlam::new(SlamParams::default());
    hector.update(&blind, None);
    hector.update(&blind, None);
    assert_eq!(hector.poses().len(), 2);
}

/// A robot that drives at 0.5 m/s and turns at 1.5 rad/s, with a laser that takes 0.18 s per
/// scan (the RPLidar A1's 5.5 Hz): a scan is bent by 9 cm and 15 deg. Corrected with the
/// odometry, the matcher stays on the true path (3.5 cm, 0.1 deg at worst here, within the
/// 5 cm of the walk above); matched as if taken at one pose, it loses it (0.46 m, 16 deg).
#[test]
fn a_scan_taken_while_the_robot_moves_is_matched_once_corrected_for_the_motion() {
    let world_from_robot_at = |t: f64| pose(-3.0 + 0.5 * t, -1.0, 1.5 * t);
    let dt_s = 0.18 / 541.0;
    let run = |deskew: bool| {
        let mut slam = HectorSlam::new(SlamParams::default());
        let mut worst = (0.0f64, 0.0f64);
        for k in 0..20 {
            let t0 = k as f64 * 0.18;
            let at = |s: f64| world_from_robot_at(t0 + s);
            let scan = scan_while_moving(&at, dt_s);
            // Odometry: the truth (the first pose defines the SLAM's world frame).
            let estimate = if deskew {
                slam.update_deskewed(&scan, at)
            } else {
                slam.update(&scan, Some(at(0.0)))
            };
            let (dt, dr) = error(&at(0.0), &estimate);
            worst = (worst.0.max(dt), worst.1.max(dr));
        }
        worst
    };
    let (corrected_m, corrected_rad) = run(true);
    let (bent_m, bent_rad) = run(false);
    assert!(
        corrected_m < 0.05 && corrected_rad < 0.01,
        "corrected: off by {corrected_m} m, {corrected_rad} rad"
    );
    assert!(
        bent_m > 4.0 * corrected_m && bent_rad > 4.0 * corrected_rad,
        "uncorrected: off by {bent_m} m, {bent_rad} rad"
    );
}

/// [`scan_at`] with the range noise of an RPLiDAR-class laser: 1 % of the range (Gaussian).
fn noisy_scan_at(world_from_robot: &Pose2, rng: &mut rand_pcg::Pcg64) -> LaserScan {
    use rand::RngExt;
    let mut scan = scan_at(world_from_robot);
    for r in &mut scan.ranges_m {
        // Box-Muller.
        let (u1, u2): (f64, f64) = (rng.random_range(1e-12..1.0), rng.random_range(0.0..1.0));
        let gaussian = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
        *r *= (1.0 + 0.01 * gaussian) as f32;
    }
    scan
}

fn icp_points(scan: &LaserScan) -> Vec<Point2<f64>> {
    scan_points::endpoints_in_robot(scan, &Pose2::identity(), 0.4, 30.0)
}

#[test]
fn icp_recovers_a_known_offset_between_two_scans() {
    let params = icp::IcpParams::default();
    let (a, b) = (pose(-1.0, 0.5, 0.2), pose(-0.6, 0.3, 0.35));
    let target = icp::IcpTarget::new(&icp_points(&scan_at(&a)), &params);
    let source = icp::IcpTarget::new(&icp_points(&scan_at(&b)), &params);
    let truth = a.inverse() * b;
    let start = truth * pose(0.08, -0.06, 0.04);
    let Some(found) = icp::align(&target, &source, start, &params) else {
        panic!("no match");
    };
    let (dxy, dyaw) = error(&found.target_from_source, &truth);
    assert!(dxy < 0.002 && dyaw < 0.001, "{dxy} m, {dyaw} rad off");
    assert!(found.inliers > source.len() / 2);
}

/// The story of `keyframes`: with the range noise of an RPLiDAR, the keyframe graph of ICP
/// matches between HectorSlam's scans brings a walk nearer the true path than HectorSlam's own
/// poses (in the simulated buildings the gain is larger: there HectorSlam's path also comes
/// out short, which this room does not reproduce).
#[test]
fn the_keyframe_graph_brings_a_noisy_walk_nearer_the_true_path() {
    let (mut hector_sum, mut refined_sum) = (0.0, 0.0);
    for seed in 1..=4 {
        let (hector_m, refined_m) = keyframe_walk(seed);
        assert!(refined_m < 0.015, "seed {seed}: {refined_m} m");
        hector_sum += hector_m;
        refined_sum += refined_m;
    }
    assert!(
        refined_sum < 0.8 * hector_sum,
        "mean {} m refined, {} m HectorSlam",
        refined_sum / 4.0,
        hector_sum / 4.0
    );
}

/// A walk back and forth along the room, 5 cm a scan (8 m, about 20 keyframes), with noisy
/// ranges: the RMS position error of HectorSlam's keyframe poses and of the refined ones.
fn keyframe_walk(seed: u64) -> (f64, f64) {
    use rand::SeedableRng;
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let mut slam = HectorSlam::new(SlamParams::default());
    let mut keyframes = keyframes::Keyframes::new(keyframes::KeyframeParams::default());
    let mut truths = Vec::new();
    for k in 0..=160 {
        let x = -3.5 + 0.05 * (k as f64).min(160.0 - k as f64);
        let truth = pose(x, -1.0 + 0.002 * k as f64, 0.1);
        let scan = noisy_scan_at(&truth, &mut rng);
        let estimate = slam.update(&scan, None);
        if keyframes.wants(&estimate) {
            keyframes.add(&icp_points(&scan), estimate);
            truths.push(truth);
        }
    }
    let refined = keyframes.refine();
    assert!(refined.matches >= keyframes.len(), "{refined:?}");
    // The world frame is the first keyframe's pose.
    let first = truths[0].inverse();
    let rms = |poses: &[Pose2]| -> f64 {
        let sum: f64 = poses
            .iter()
            .zip(&truths)
            .map(|(p, t)| error(p, &(first * t)).0.powi(2))
            .sum();
        (sum / poses.len() as f64).sqrt()
    };
    let front_end: Vec<Pose2> = keyframes.front_end_poses().collect();
    (rms(&front_end), rms(&refined.world_from_robot))
}

/// A front end that turned a keyframe 0.12 rad off: ICP finds the true pose from there, but it
/// lies farther from the front end's than a front end drifts (0.1 rad), so the match is
/// rejected and the graph keeps the front end's poses.
#[test]
fn a_keyframe_match_far_from_the_front_end_is_rejected() {
    let params = keyframes::KeyframeParams::default();
    let (a, b) = (pose(-2.0, 0.0, 0.0), pose(-1.5, 0.0, 0.0));
    let wrong = pose(-1.5, 0.0, 0.12);
    let (points_a, points_b) = (icp_points(&scan_at(&a)), icp_points(&scan_at(&b)));
    let found = icp::align(
        &icp::IcpTarget::new(&points_a, &params.icp),
        &icp::IcpTarget::new(&points_b, &params.icp),
        a.inverse() * wrong,
        &params.icp,
    )
    .expect("a match");
    let (dxy, dyaw) = error(&found.target_from_source, &(a.inverse() * b));
    assert!(dxy < 0.01 && dyaw < 0.005, "ICP off by {dxy} m, {dyaw} rad");
    let mut keyframes = keyframes::Keyframes::new(params);
    keyframes.add(&points_a, a);
    assert!(keyframes.wants(&wrong));
    keyframes.add(&points_b, wrong);
    let refined = keyframes.refine();
    assert_eq!((refined.matches, refined.rejected), (0, 1));
    let (dxy, dyaw) = error(&refined.world_from_robot[1], &wrong);
    assert!(dxy < 1e-6 && dyaw < 1e-9, "moved by {dxy} m, {dyaw} rad");
}

/// Two keyframes in a corridor along x, the second turned 60 degrees, which the front end
/// puts 5 cm across the corridor. ICP pins only the across direction (neither keyframe's x
/// or y), so the graph must turn the match's information into the constraint's frame to take
/// those 5 cm out; along the corridor the front end's step stands.
#[test]
fn a_corridor_match_turned_60_degrees_pins_the_keyframe_across_the_corridor() {
    let walls: Vec<Point2<f64>> = (-120..=120)
        .flat_map(|i| {
            let x = f64::from(i) * 0.05;
            [Point2::new(x, 1.0), Point2::new(x, -1.0)]
        })
        .collect();
    let seen_from = |world_from_robot: &Pose2| -> Vec<Point2<f64>> {
        let robot_from_world = world_from_robot.inverse();
        walls.iter().map(|p| robot_from_world * p).collect()
    };
    let truth = pose(0.3, 0.0, std::f64::consts::FRAC_PI_3);
    let front_end = pose(0.3 + 0.04, 0.05, std::f64::consts::FRAC_PI_3);
    let mut keyframes = keyframes::Keyframes::new(keyframes::KeyframeParams::default());
    keyframes.add(&seen_from(&Pose2::identity()), Pose2::identity());
    assert!(keyframes.wants(&front_end));
    keyframes.add(&seen_from(&truth), front_end);
    let refined = keyframes.refine();
    assert_eq!((refined.matches, refined.rejected), (1, 0));
    let b = refined.world_from_robot[1].translation.vector;
    assert!(b.y.abs() < 0.005, "across the corridor {} m off", b.y);
    assert!((b.x - 0.34).abs() < 0.005, "along the corridor {} m", b.x);
}
