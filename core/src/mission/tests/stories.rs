//! Stories of the autonomy (seed 0, Fig. 6) and of the operator's overrides.

use super::*;

#[test]
fn scans_first_then_detects_approaches_scans_and_finishes() {
    let mut run = Run::new(config(), &[(6.0, 0.0)]);
    run.run_until(80.0);
    let states = run.states();
    assert_eq!(
        states.first(),
        Some(&MissionState::InitialScan),
        "{states:?}"
    );
    assert_eq!(states.last(), Some(&MissionState::Done), "{states:?}");
    let scans: Vec<_> = states
        .iter()
        .filter_map(|s| match s {
            MissionState::Scanning { viewpoint } => Some(*viewpoint),
            _ => None,
        })
        .collect();
    assert_eq!(scans.len(), 2, "one view per long face: {states:?}");
    assert!(scans[0].y_m * scans[1].y_m < 0.0, "both faces: {scans:?}");
    let s = run.mission.registry().get(1).unwrap();
    assert_eq!(s.status, Status::Scanned);
    let motions = run
        .robot_commands()
        .iter()
        .filter(|c| matches!(c, RobotCommand::ScanMotion { duration_s } if *duration_s == 10.0))
        .count();
    assert_eq!(motions, 3, "initial scan and one per viewpoint");
    assert!(
        run.events
            .iter()
            .any(|e| matches!(e, Event::PlanUpdated { tour, .. } if tour.len() == 2))
    );
}

#[test]
fn rejected_scaffold_is_never_visited() {
    let mut run = Run::new(config(), &[(6.0, 0.0), (-6.0, 0.0)]);
    run.run_until(3.0);
    assert_eq!(run.mission.registry().scaffolds().len(), 2);
    let ack = run.command("r1", Action::Reject { scaffold: 1 });
    assert!(
        matches!(&ack[0], Event::Ack { accepted: true, .. }),
        "{ack:?}"
    );
    run.run_until(80.0);
    assert!(!run.visited(1), "{:?}", run.states());
    assert!(run.visited(2));
    assert_eq!(
        run.mission.registry().get(2).unwrap().status,
        Status::Scanned
    );
    assert_eq!(
        run.mission.registry().get(1).unwrap().status,
        Status::Rejected
    );
    assert_eq!(run.mission.state(), MissionState::Done);
}

#[test]
fn set_goal_goes_first() {
    let mut run = Run::new(config(), &[(6.0, 0.0)]);
    run.run_until(11.0);
    assert!(matches!(
        run.mission.state(),
        MissionState::Approaching { .. }
    ));
    run.set_goal(-5.0, 5.0);
    run.step();
    assert_eq!(
        run.mission.state(),
        MissionState::GoingToGoal {
            x_m: -5.0,
            y_m: 5.0
        }
    );
    let mut reached_goal = false;
    while run.t_ns < 40_000_000_000 && !matches!(run.mission.state(), MissionState::Scanning { .. })
    {
        reached_goal |= (run.position - Point2::new(-5.0, 5.0)).norm() < 0.31;
        run.step();
    }
    assert!(reached_goal, "the robot went to the goal before scanning");
    assert!(matches!(run.mission.state(), MissionState::Scanning { .. }));
}

#[test]
fn teleop_yields_and_dead_man_stops_after_half_a_second() {
    let mut run = Run::new(config(), &[(6.0, 0.0)]);
    run.run_until(3.0);
    let events = run.command(
        "drive",
        Action::Teleop {
            twist: Twist::planar(0.5, 0.0, 0.0),
        },
    );
    assert!(
        events
            .iter()
            .any(|e| matches!(e, Event::RobotCommandIssued(RobotCommand::Velocity(_))))
    );
    assert_eq!(run.mission.state(), MissionState::Teleop);
    let before = run.robot_commands().len();
    let mut stop_at = None;
    while run.t_ns < 8_000_000_000 {
        let n = run.robot_commands().len();
        run.step();
        for c in &run.robot_commands()[n..] {
            assert_eq!(
                **c,
                RobotCommand::Stop,
                "autonomy yields: only the dead-man's stop"
            );
            stop_at.get_or_insert(run.t_ns - DT_NS);
        }
    }
    assert_eq!(
        stop_at,
        Some(3_500_000_000),
        "stopped 0.5 s after the last twist"
    );
    assert_eq!(run.robot_commands().len(), before + 1);
    run.command("back", Action::Resume);
    run.run_until(10.0);
    assert!(!run.mission.state().is_held());
}

#[test]
fn emergency_stop_stops_and_acknowledges() {
    let mut run = Run::new(config(), &[(6.0, 0.0)]);
    run.run_until(12.0);
    let events = run.command("stop", Action::EmergencyStop);
    assert!(matches!(&events[0], Event::Ack { id, accepted: true, .. } if id == "stop"));
    assert!(events.contains(&Event::RobotCommandIssued(RobotCommand::Stop)));
    assert_eq!(run.mission.state(), MissionState::Stopped);
    let n = run.robot_commands().len();
    run.run_until(20.0);
    assert_eq!(
        run.robot_commands().len(),
        n,
        "nothing moves it after an e-stop"
    );
    for (id, action) in [
        ("resume", Action::Resume),
        (
            "teleop",
            Action::Teleop {
                twist: Twist::planar(1.0, 0.0, 0.0),
            },
        ),
    ] {
        let events = run.command(id, action);
        assert!(
            matches!(
                &events[0],
                Event::Ack {
                    accepted: false,
                    ..
                }
            ),
            "{events:?}"
        );
    }
    assert_eq!(run.mission.state(), MissionState::Stopped);
}

#[test]
fn a_wall_across_the_path_makes_it_replan_around() {
    let mut run = Run::new(config(), &[(6.0, 0.0)]);
    run.run_until(11.0);
    assert!(matches!(
        run.mission.state(),
        MissionState::Approaching { .. }
    ));
    let t = run.t_ns;
    run.feed(stamped(&wall(1.5, 3.5, 4.5, 1.0), t));
    run.step();
    let replanned = run.events.iter().any(
        |e| matches!(e, Event::StateChanged { reason, .. } if reason.contains("path blocked")),
    ) || run.events.iter().any(|e| {
        matches!(e, Event::Decision(JournalEntry { decision: Decision::Plan { .. }, time }) if *time == Time::from_ns(t))
    });
    assert!(replanned, "{:?}", run.states());
    let path = run.mission.path_in_map().unwrap().to_vec();
    let (a, b) = (Point2::new(1.5, 3.5), Point2::new(4.5, 1.0));
    let cross = |o: Point2<f64>, p: Point2<f64>, q: Point2<f64>| (p - o).perp(&(q - o));
    for w in path.windows(2) {
        let crosses = cross(a, b, w[0]) * cross(a, b, w[1]) < 0.0
            && cross(w[0], w[1], a) * cross(w[0], w[1], b) < 0.0;
        assert!(!crosses, "the new path keeps off the wall: {path:?}");
    }
    run.run_until(80.0);
    assert_eq!(
        run.mission.state(),
        MissionState::Done,
        "{:?}",
        run.states()
    );
    assert_eq!(
        run.mission.registry().get(1).unwrap().status,
        Status::Scanned
    );
}

#[test]
fn unapproved_scaffolds_wait_for_the_inspector() {
    let mut config = config();
    config.visit_unapproved = false;
    let mut run = Run::new(config, &[(6.0, 0.0)]);
    run.run_until(15.0);
    assert_eq!(run.mission.state(), MissionState::Idle);
    assert!(!run.visited(1));
    run.command("ok", Action::Approve { scaffold: 1 });
    run.run_until(80.0);
    assert_eq!(
        run.mission.registry().get(1).unwrap().status,
        Status::Scanned
    );
    assert_eq!(run.mission.state(), MissionState::Done);
}

#[test]
fn with_nothing_found_it_explores_a_frontier() {
    let mut run = Run::with_ground(config(), &[], 2.0);
    run.run_until(10.5);
    let state = run.mission.state();
    assert!(
        matches!(state, MissionState::Exploring { x_m, .. } if x_m > 1.5),
        "{state:?}"
    );
}

#[test]
fn a_frontier_whose_ground_the_sweeps_saw_on_the_way_is_not_walked_to() {
    // Ground up to x = 4: the frontier ahead is at x = 3.9, four seconds' walk.
    let mut run = Run::with_ground(config(), &[], 4.0);
    run.run_until(10.5);
    let state = run.mission.state();
    assert!(
        matches!(state, MissionState::Exploring { x_m, .. } if x_m > 3.5),
        "{state:?}"
    );
    // A sweep on the way sees the rest of the region's ground.
    let t_ns = run.t_ns;
    run.feed(stamped(&plane(3.0, -10.0, 10.0, 10.0, 0.0, 0.05), t_ns));
    run.run_until(12.5);
    let reasons = run.reasons();
    assert!(
        reasons.iter().any(|r| r.contains("seen on the way")),
        "{reasons:?}"
    );
    assert!(run.position.x < 3.0, "turned back at {:?}", run.position);
    assert_eq!(run.mission.state(), MissionState::Done, "{reasons:?}");
}

#[test]
fn a_robot_that_cannot_move_on_gives_its_viewpoints_up_and_the_mission_ends() {
    let mut run = Run::new(config(), &[(6.0, 0.0)]);
    run.run_until(11.0);
    assert!(
        matches!(run.mission.state(), MissionState::Approaching { .. }),
        "{:?}",
        run.states()
    );
    run.stuck = true;
    run.run_until(120.0);
    let reasons = run.reasons();
    assert!(
        reasons.iter().any(|r| r.contains("no progress for 8 s")),
        "{reasons:?}"
    );
    assert_eq!(
        run.mission.skipped_viewpoints().len(),
        2,
        "both faces' viewpoints given up: {reasons:?}"
    );
    assert_eq!(
        run.mission.registry().get(1).unwrap().status,
        Status::Detected,
        "not scanned"
    );
    assert_eq!(run.mission.state(), MissionState::Done, "{reasons:?}");
}

#[test]
fn replans_every_second_do_not_hide_a_robot_that_stands_still() {
    let mut run = Run::new(config(), &[(6.0, 0.0)]);
    run.run_until(11.0);
    run.stuck = true;
    // An inspector (or new detections) asks for a plan every second; each gives the same target.
    for k in 0..60 {
        run.command(&format!("r{k}"), Action::Replan);
        run.run_until(12.0 + k as f64);
    }
    assert_eq!(
        run.mission.skipped_viewpoints().len(),
        2,
        "the stall clock ran through the replans: {:?}",
        run.states()
    );
}

#[test]
fn it_surveys_the_region_before_the_first_scan_unless_told_to_scan_as_it_finds() {
    // A scaffold on seen ground at x = -6; the ground is unseen beyond x = 2.
    let first_after_initial_scan = |survey_first: bool| {
        let config = MissionConfig {
            survey_first,
            ..config()
        };
        let mut run = Run::with_ground(config, &[(-6.0, 0.0)], 2.0);
        run.run_until(20.0);
        let states = run.states();
        states
            .iter()
            .find(|s| !matches!(s, MissionState::InitialScan | MissionState::Idle))
            .copied()
    };
    assert!(
        matches!(first_after_initial_scan(true), Some(MissionState::Exploring { x_m, .. }) if x_m > 1.5),
        "{:?}",
        first_after_initial_scan(true)
    );
    assert!(
        matches!(first_after_initial_scan(false), Some(MissionState::Approaching { viewpoint }) if viewpoint.scaffold_id == 1),
        "{:?}",
        first_after_initial_scan(false)
    );
}

#[test]
fn a_scan_from_the_place_of_another_scaffolds_viewpoint_counts_for_it() {
    // Where one scaffold's +y viewpoint stands (its scan distance off the face).
    let mut alone = Run::new(config(), &[(5.0, 0.0)]);
    alone.run_until(15.0);
    let v = alone
        .mission
        .planned_viewpoints()
        .iter()
        .map(|p| p.position_in_map.y)
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(v > 1.0 && v < 4.5, "{v}");
    // Two parallel scaffolds at y = -v and +v: the first's +y viewpoint and the second's -y one
    // are the same place, (5, 0).
    let mut run = Run::new(config(), &[(5.0, -v), (5.0, v)]);
    run.run_until(200.0);
    let scans = run
        .states()
        .iter()
        .filter(|s| matches!(s, MissionState::Scanning { .. }))
        .count();
    assert_eq!(
        run.mission.state(),
        MissionState::Done,
        "{:?}",
        run.states()
    );
    for id in [1, 2] {
        assert_eq!(
            run.mission.registry().get(id).unwrap().status,
            Status::Scanned
        );
    }
    assert_eq!(
        scans,
        3,
        "four viewpoints, two of them one place: {:?}",
        run.states()
    );
}

#[test]
fn a_pocket_of_unknown_ground_beside_the_robot_is_explored_before_it_walks_away_from_it() {
    // A scaffold far on the seen side (x = -9); a pocket of unseen ground beside the robot,
    // 2 m x 5 m (x from 1 to 3, y within 2.5 m). Seed 0's order walks to the scaffold first and
    // comes back for the pocket after. (Unseen ground along the whole 20 m side, which one walk
    // after the tour sweeps about as cheaply as a walk now, waits: the frontier tests of
    // `planning`.)
    let first_after_initial_scan = |tour_order: TourOrder, frontiers_during_tour: bool| {
        let config = MissionConfig {
            tour_order,
            frontiers_during_tour,
            ..config()
        };
        let mut run = Run::with_ground(config, &[(-9.0, 0.0)], 1.0);
        for (x0, y0, x1, y1) in [
            (1.0, -10.0, 10.0, -2.5),
            (1.0, 2.5, 10.0, 10.0),
            (3.0, -2.5, 10.0, 2.5),
        ] {
            run.feed(stamped(&plane(x0, y0, x1, y1, 0.0, 0.05), 0));
        }
        run.run_until(60.0);
        let first = run
            .states()
            .into_iter()
            .find(|s| !matches!(s, MissionState::InitialScan | MissionState::Idle));
        (first, run.visited(1))
    };
    let (planned, then_the_scaffold) = first_after_initial_scan(TourOrder::Planned, true);
    assert!(
        matches!(planned, Some(MissionState::Exploring { x_m, .. }) if x_m > 0.5),
        "{planned:?}"
    );
    assert!(
        then_the_scaffold,
        "the scaffold is visited after the pocket"
    );
    // Seed 0's order, and the planner told to leave frontiers until the tour is empty, walk to
    // the scaffold first.
    for (order, frontiers_during_tour) in
        [(TourOrder::NearestFirst, true), (TourOrder::Planned, false)]
    {
        let (first, _) = first_after_initial_scan(order, frontiers_during_tour);
        assert!(
            matches!(first, Some(MissionState::Approaching { viewpoint }) if viewpoint.scaffold_id == 1),
            "{order:?}, frontiers during the tour {frontiers_during_tour}: {first:?}"
        );
    }
}

#[test]
fn a_robot_left_beside_a_wall_steps_away_from_it_before_it_turns() {
    let mut run = Run::new(config(), &[(6.0, 0.0)]);
    run.run_until(11.0);
    // The robot walks on, then stops with a wall 0.25 m ahead of it (nearer than its radius):
    // the map shows it only now.
    run.stuck = true;
    run.step();
    run.stuck = false;
    let (x, t) = (run.position.x, run.t_ns);
    run.feed(stamped(&wall(x + 0.25, -2.0, x + 0.25, 2.0), t));
    run.set_goal(-5.0, 5.0);
    let issued = run.robot_commands().len();
    run.step();
    let after: Vec<RobotCommand> = run.robot_commands()[issued..]
        .iter()
        .map(|c| (*c).clone())
        .collect();
    // First a slow step straight back, away from the wall, not the waypoints (a turn there
    // swings the body's corners into it).
    match after.first() {
        Some(RobotCommand::Velocity(twist)) => {
            assert!(twist.linear_mps.x < -0.1, "{twist:?}");
            assert!(twist.linear_mps.xy().norm() <= 0.31, "{twist:?}");
            assert_eq!(twist.angular_radps.z, 0.0, "{twist:?}");
        }
        other => panic!("expected a step back, got {other:?} ({after:?})"),
    }
    // Once out, the waypoints; the robot never came nearer the wall, and reaches the goal.
    let mut followed = false;
    let mut reached = false;
    while run.t_ns < t + 30_000_000_000 && !reached {
        run.step();
        assert!(
            run.position.x <= x + 1e-9,
            "towards the wall: {}",
            run.position
        );
        followed |= run.robot_commands()[issued..]
            .iter()
            .any(|c| matches!(c, RobotCommand::FollowWaypoints { .. }));
        reached = (run.position - Point2::new(-5.0, 5.0)).norm() < 0.31;
    }
    assert!(followed && reached, "{:?}", run.reasons());
}
