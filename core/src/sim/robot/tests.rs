//! Tests of the robot bases in small hand-made worlds.

use nalgebra::{Point2, Vector2};

use super::*;
use crate::sim::Material;
use crate::sim::testworld::TestWorld;

const DT_S: f64 = 0.01;

fn start_at(x: f64, y: f64, yaw: f64) -> Pose2 {
    Pose2::new(Vector2::new(x, y), yaw)
}

fn waypoints(points: &[(f64, f64)]) -> RobotCommand {
    RobotCommand::FollowWaypoints {
        waypoints_m: points.iter().map(|&(x, y)| Point2::new(x, y)).collect(),
        speed_mps: None,
    }
}

/// Steps until the robot is idle (or `max_s` passes); returns the outcomes.
fn run_until_idle(robot: &mut SimRobot, world: &TestWorld, max_s: f64) -> Vec<StepOutcome> {
    let mut outcomes = Vec::new();
    for _ in 0..(max_s / DT_S) as usize {
        outcomes.push(robot.step(DT_S, world));
        if robot.is_idle() {
            break;
        }
    }
    outcomes
}

fn planar_distance(robot: &SimRobot, x: f64, y: f64) -> f64 {
    let t = robot.world_from_body().translation;
    (t.x - x).hypot(t.y - y)
}

#[test]
fn dog_walks_a_square_of_waypoints_and_stops_within_10_cm() {
    let world = TestWorld::flat_ground();
    let mut dog = SimRobot::new(RobotParams::dog(), &start_at(0.0, 0.0, 0.0), &world);
    let corners = [(4.0, 0.0), (4.0, 4.0), (0.0, 4.0), (0.0, 0.5)];
    dog.apply(&waypoints(&corners));
    assert_eq!(dog.state(), RobotState::Following);
    let mut closest = [f64::INFINITY; 4];
    let mut outcomes = Vec::new();
    for _ in 0..(90.0 / DT_S) as usize {
        let outcome = dog.step(DT_S, &world);
        outcomes.push(outcome);
        for (c, &(x, y)) in closest.iter_mut().zip(&corners) {
            *c = c.min(planar_distance(&dog, x, y));
        }
        assert!(
            dog.body_twist().linear_mps.xy().norm() <= 1.0 + 0.05,
            "too fast"
        );
        let z = dog.world_from_body().translation.z;
        assert!((z - 0.45).abs() <= 0.0101, "body height {z}");
        if dog.is_idle() {
            break;
        }
    }
    assert!(dog.is_idle(), "still walking after 90 s");
    assert_eq!(dog.state(), RobotState::Idle);
    assert!(planar_distance(&dog, 0.0, 0.5) < 0.1);
    assert!(
        closest[..3].iter().all(|&d| d < 0.35),
        "corners passed at {closest:?}"
    );
    assert_eq!(outcomes.iter().filter(|o| o.finished).count(), 1);
    assert!(outcomes.iter().all(|o| o.collision.is_none()));
}

#[test]
fn a_wall_in_the_way_stops_the_dog_with_a_reported_collision() {
    let world = TestWorld::flat_ground().with_aabb(
        10,
        Material::Concrete,
        [3.0, -2.0, 0.0],
        [3.2, 2.0, 2.0],
    );
    let mut dog = SimRobot::new(RobotParams::dog(), &start_at(0.0, 0.0, 0.0), &world);
    dog.apply(&waypoints(&[(6.0, 0.0)]));
    let mut collision = None;
    for _ in 0..(20.0 / DT_S) as usize {
        let outcome = dog.step(DT_S, &world);
        for (pose, half) in dog.collision_boxes(&world) {
            assert_eq!(
                world.box_collision(&pose, &half),
                None,
                "the dog is inside the wall"
            );
        }
        if outcome.collision.is_some() {
            collision = outcome.collision;
            break;
        }
    }
    assert_eq!(collision, Some(10));
    assert_eq!(dog.state(), RobotState::Blocked { object_id: 10 });
    let front_m = dog.world_from_body().translation.x + 0.35;
    assert!(
        (2.95..=3.0).contains(&front_m),
        "stopped with its front at {front_m}"
    );

    // Blocked until a new command: it holds its pose.
    let held = dog.world_from_body();
    for _ in 0..100 {
        dog.step(DT_S, &world);
    }
    assert_eq!(dog.world_from_body(), held);
    assert!(dog.is_idle());

    // Backing off first: turning in place this close would swing its corners into the wall.
    dog.apply(&RobotCommand::Velocity(Twist::planar(-0.5, 0.0, 0.0)));
    for _ in 0..150 {
        assert_eq!(dog.step(DT_S, &world).collision, None);
    }
    dog.apply(&waypoints(&[(0.0, 0.0)]));
    let outcomes = run_until_idle(&mut dog, &world, 30.0);
    assert!(outcomes.iter().all(|o| o.collision.is_none()));
    assert!(planar_distance(&dog, 0.0, 0.0) < 0.1);
}

#[test]
fn long_steps_cannot_jump_over_a_thin_wall() {
    let world = TestWorld::flat_ground().with_aabb(
        11,
        Material::Sheeting,
        [2.0, -2.0, 0.0],
        [2.005, 2.0, 2.0],
    );
    let mut ugv = SimRobot::new(RobotParams::ugv(), &start_at(0.0, 0.0, 0.0), &world);
    ugv.apply(&RobotCommand::Velocity(Twist::planar(0.8, 0.0, 0.0)));
    let mut collisions = 0;
    for _ in 0..20 {
        collisions += usize::from(ugv.step(0.5, &world).collision.is_some());
        assert!(ugv.world_from_body().translation.x + 0.35 <= 2.0);
    }
    assert_eq!(collisions, 1);
    assert_eq!(ugv.state(), RobotState::Blocked { object_id: 11 });
}

#[test]
fn scan_motion_lasts_10_s_with_roll_and_pitch_within_limits() {
    let world = TestWorld::flat_ground();
    let mut dog = SimRobot::new(RobotParams::dog(), &start_at(2.0, 1.0, 0.7), &world);
    let scan = RobotParams::dog().scan;
    dog.apply(&RobotCommand::ScanMotion {
        duration_s: SCAN_MOTION_DURATION_S,
    });
    let (mut scanning_s, mut max_roll, mut max_pitch) = (0.0, 0.0f64, 0.0f64);
    let mut finished = 0;
    for _ in 0..(12.0 / DT_S) as usize {
        let outcome = dog.step(DT_S, &world);
        finished += usize::from(outcome.finished);
        if outcome.state == RobotState::Scanning {
            scanning_s += DT_S;
        }
        let (roll, pitch, yaw) = dog.world_from_body().rotation.euler_angles();
        max_roll = max_roll.max(roll.abs());
        max_pitch = max_pitch.max(pitch.abs());
        assert!((yaw - 0.7).abs() < 1e-9);
        assert!(
            planar_distance(&dog, 2.0, 1.0) < 1e-9,
            "the dog stands while scanning"
        );
    }
    assert!(
        (scanning_s - 10.0).abs() < 0.015,
        "scanned for {scanning_s} s"
    );
    assert_eq!(finished, 1);
    assert!(max_roll <= scan.roll_amplitude_rad + 1e-9 && max_roll > 0.9 * scan.roll_amplitude_rad);
    assert!(
        max_pitch <= scan.pitch_amplitude_rad + 1e-9 && max_pitch > 0.9 * scan.pitch_amplitude_rad
    );
    let (roll, pitch, _) = dog.world_from_body().rotation.euler_angles();
    assert!(roll.abs() < 1e-9 && pitch.abs() < 1e-9, "ends level");
    assert_eq!(dog.state(), RobotState::Idle);
}

#[test]
fn a_walking_dog_stands_before_it_scans() {
    let world = TestWorld::flat_ground();
    let mut dog = SimRobot::new(RobotParams::dog(), &start_at(0.0, 0.0, 0.0), &world);
    dog.apply(&RobotCommand::Velocity(Twist::planar(1.0, 0.0, 0.0)));
    for _ in 0..200 {
        dog.step(DT_S, &world);
    }
    dog.apply(&RobotCommand::ScanMotion { duration_s: 2.0 });
    let x_at_command = dog.world_from_body().translation.x;
    let outcomes = run_until_idle(&mut dog, &world, 5.0);
    let scanning = outcomes
        .iter()
        .filter(|o| o.state == RobotState::Scanning)
        .count();
    // Braking at 2 m/s^2 from 1 m/s takes 0.5 s (0.25 m), then 2 s of scanning.
    assert!(
        (scanning as f64 * DT_S - 2.5).abs() < 0.05,
        "{scanning} scanning steps"
    );
    let braked_m = dog.world_from_body().translation.x - x_at_command;
    assert!((braked_m - 0.25).abs() < 0.02, "braked over {braked_m} m");
}

#[test]
fn ugv_moves_sideways_without_turning() {
    let world = TestWorld::flat_ground();
    let mut ugv = SimRobot::new(RobotParams::ugv(), &start_at(0.0, 0.0, 0.0), &world);
    ugv.apply(&waypoints(&[(0.0, 3.0)]));
    let outcomes = run_until_idle(&mut ugv, &world, 20.0);
    assert!(outcomes.iter().any(|o| o.finished));
    assert!(planar_distance(&ugv, 0.0, 3.0) < 0.1);
    assert!(
        ugv.planar_pose().rotation.angle().abs() < 1e-9,
        "the UGV kept its heading"
    );
    assert!(ugv.world_from_body().translation.x.abs() < 1e-9);

    ugv.apply(&RobotCommand::Velocity(Twist::planar(0.0, -0.5, 0.0)));
    for _ in 0..200 {
        ugv.step(DT_S, &world);
    }
    assert!(ugv.body_twist().linear_mps.y < -0.49);
    assert!(ugv.world_from_body().translation.y < 2.2);
}

#[test]
fn a_velocity_command_lasts_until_replaced_and_stop_holds() {
    let world = TestWorld::flat_ground();
    let mut dog = SimRobot::new(RobotParams::dog(), &start_at(0.0, 0.0, 0.0), &world);
    dog.apply(&RobotCommand::Velocity(Twist::planar(5.0, 3.0, 9.0)));
    for _ in 0..1000 {
        dog.step(DT_S, &world);
    }
    assert_eq!(dog.state(), RobotState::Velocity);
    let twist = dog.body_twist();
    assert!(
        (twist.linear_mps.x - 1.0).abs() < 0.05 && (twist.linear_mps.y - 0.4).abs() < 0.05,
        "{twist:?}"
    );
    assert!(
        (twist.angular_radps.z - 1.5).abs() < 0.05,
        "turn rate is limited"
    );

    dog.apply(&RobotCommand::Stop);
    assert_eq!(dog.state(), RobotState::Stopped);
    assert!(!dog.is_idle(), "still braking");
    for _ in 0..100 {
        dog.step(DT_S, &world);
    }
    assert!(dog.is_idle());
    assert!(dog.body_twist().linear_mps.norm() < 1e-9);
}

#[test]
fn broken_commands_do_nothing_harmful() {
    let world = TestWorld::flat_ground();
    let mut ugv = SimRobot::new(RobotParams::ugv(), &start_at(0.0, 0.0, 0.0), &world);
    ugv.apply(&RobotCommand::Velocity(Twist::planar(
        f64::NAN,
        f64::INFINITY,
        0.0,
    )));
    ugv.step(DT_S, &world);
    assert!(
        ugv.world_from_body()
            .translation
            .vector
            .iter()
            .all(|v| v.is_finite())
    );
    ugv.apply(&RobotCommand::FollowWaypoints {
        waypoints_m: vec![Point2::new(f64::NAN, 1.0)],
        speed_mps: Some(f64::NAN),
    });
    assert_eq!(ugv.state(), RobotState::Idle);
    ugv.step(0.0, &world);
    ugv.step(f64::NAN, &world);
    assert!(ugv.is_idle());
}

#[test]
fn the_body_rests_on_a_slope() {
    // Ground rising 10 % along +x: the dog walking uphill pitches nose up by atan(0.1).
    let world = TestWorld {
        ground: Some([0.5, 0.1, 0.0]),
        ..TestWorld::default()
    };
    let dog = SimRobot::new(RobotParams::dog(), &start_at(2.0, 0.0, 0.0), &world);
    let (roll, pitch, _) = dog.world_from_body().rotation.euler_angles();
    assert!((pitch + 0.1f64.atan()).abs() < 1e-12 && roll.abs() < 1e-12);
    assert!((dog.world_from_body().translation.z - (0.5 + 0.2 + 0.45)).abs() < 1e-12);
    // Turned to face +y, the same slope rolls it (left side down).
    let dog = SimRobot::new(
        RobotParams::dog(),
        &start_at(2.0, 0.0, std::f64::consts::FRAC_PI_2),
        &world,
    );
    let (roll, pitch, _) = dog.world_from_body().rotation.euler_angles();
    assert!(
        (roll + 0.1f64.atan()).abs() < 1e-9 && pitch.abs() < 1e-9,
        "roll {roll} pitch {pitch}"
    );
}

#[test]
fn imu_quantities_integrate_back_to_the_poses() {
    let world = TestWorld::flat_ground();
    let mut dog = SimRobot::new(RobotParams::dog(), &start_at(0.0, 0.0, 0.3), &world);
    assert_eq!(dog.linear_acceleration_world_mps2(), Vector3::zeros());
    let mut rotation = dog.world_from_body().rotation;
    let mut position = dog.world_from_body().translation.vector;
    let mut velocity = Vector3::zeros();
    let commands = [
        RobotCommand::Velocity(Twist::planar(0.8, 0.1, 0.5)),
        RobotCommand::ScanMotion { duration_s: 3.0 },
        waypoints(&[(1.0, 2.0)]),
    ];
    for command in &commands {
        dog.apply(command);
        for _ in 0..400 {
            dog.step(DT_S, &world);
            rotation *= UnitQuaternion::from_scaled_axis(dog.angular_velocity_body_radps() * DT_S);
            velocity += dog.linear_acceleration_world_mps2() * DT_S;
            position += velocity * DT_S;
        }
    }
    let truth = dog.world_from_body();
    assert!(rotation.angle_to(&truth.rotation) < 1e-9);
    assert!((position - truth.translation.vector).norm() < 1e-9);
    assert!((velocity - dog.linear_velocity_world_mps()).norm() < 1e-9);
}

#[test]
fn the_lidar_rides_on_the_body() {
    let world = TestWorld::flat_ground();
    let dog = SimRobot::new(
        RobotParams::dog(),
        &start_at(1.0, 2.0, std::f64::consts::FRAC_PI_2),
        &world,
    );
    let lidar = dog.world_from_lidar().translation.vector;
    // 5 cm behind the centre (towards -y when facing +y), 0.15 m above it.
    assert!((lidar - Vector3::new(1.0, 1.95, 0.6)).norm() < 1e-12);
}

#[test]
fn a_walking_dog_scans_a_wall_and_the_deskewed_points_lie_on_it() {
    use crate::sim::testworld::GROUND_ID;
    use crate::sim::{ImuConfig, ImuModel, Os1Config, Os1Lidar};
    use crate::types::Time;

    // The loop a simulator runs: step at the IMU rate, sample the IMU, keep the LiDAR's track,
    // and sweep with the pose at each column's own time.
    let world = TestWorld::flat_ground().with_aabb(
        10,
        Material::Concrete,
        [6.0, -10.0, 0.0],
        [6.2, 10.0, 3.0],
    );
    let mut dog = SimRobot::new(RobotParams::dog(), &start_at(0.0, 0.0, -0.2), &world);
    let mut lidar = Os1Lidar::new(Os1Config::default(), 1);
    let mut imu = ImuModel::new(ImuConfig::default(), 2);
    let mut track = PoseTrack::new();
    let step_ns = 5_000_000;
    track.push(Time::ZERO, dog.world_from_lidar());
    dog.apply(&RobotCommand::Velocity(Twist::planar(1.0, 0.0, 0.5)));
    let mut specific_force_z = Vec::new();
    for k in 1..=220 {
        dog.step(step_ns as f64 * 1e-9, &world);
        let stamp = Time::from_ns(k * step_ns);
        track.push(stamp, dog.world_from_lidar());
        let sample = imu.sample(
            stamp,
            &dog.world_from_body(),
            &dog.angular_velocity_body_radps(),
            &dog.linear_acceleration_world_mps2(),
        );
        specific_force_z.push(sample.linear_acceleration_mps2.z);
    }
    let start = Time::from_ns(200 * step_ns);
    let sweep = lidar.sweep(&world, start, &|s| {
        track
            .at_offset(start, s)
            .unwrap_or_else(|| dog.world_from_lidar())
    });
    let (cloud, ids) = sweep.deskewed_in_world();
    let (mut on_wall, mut on_ground) = (0, 0);
    for (p, id) in cloud.positions_m.iter().zip(&ids) {
        match *id {
            10 => {
                on_wall += 1;
                assert!(
                    (f64::from(p[0]) - 6.0).abs() < 0.06,
                    "wall point at x = {}",
                    p[0]
                );
            }
            GROUND_ID => {
                on_ground += 1;
                assert!(f64::from(p[2]).abs() < 0.06, "ground point at z = {}", p[2]);
            }
            other => panic!("hit {other}"),
        }
    }
    assert!(
        on_wall > 5_000 && on_ground > 5_000,
        "{on_wall} wall, {on_ground} ground"
    );
    let mean_z = specific_force_z.iter().sum::<f64>() / specific_force_z.len() as f64;
    assert!(
        (mean_z - 9.81).abs() < 0.3,
        "mean specific force z {mean_z}"
    );
}
