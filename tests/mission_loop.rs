//! The inspector's overrides, end to end: the mission core and the simulator close the loop on
//! the demo site (the robot dog, the geometric detector), and an operator steps in: rejects a
//! scaffold, sets a goal, drives by hand during a scan. Each story acts once and checks what the
//! inspector would see the robot do. Bounded in simulated time; a coarse OS1 mode (32 x 512)
//! keeps it quick, the loop is the one `sitescan run` uses.

use nalgebra::Point2;
use sitescan_core::closed_loop::{ClosedLoop, ClosedLoopConfig, LoopStep};
use sitescan_core::detect::geometric::GeometricDetector;
use sitescan_core::mission::{Action, Event, MissionState, OperatorCommand};
use sitescan_core::scaffold::RegistryChange;
use sitescan_core::sim::{Sequential, Site};
use sitescan_core::types::{RobotCommand, Twist};

fn start(site: &Site) -> ClosedLoop<'_> {
    let mut config = ClosedLoopConfig::for_site(site);
    config.sim.os1.channels = 64;
    config.sim.os1.columns = 512;
    ClosedLoop::new(site, config, Box::new(GeometricDetector::default()))
        .expect("the demo mission starts")
}

fn states(step: &LoopStep) -> Vec<MissionState> {
    step.events
        .iter()
        .filter_map(|e| match e {
            Event::StateChanged { to, .. } => Some(*to),
            _ => None,
        })
        .collect()
}

fn position(lp: &ClosedLoop<'_>) -> Point2<f64> {
    let p = lp.simulation().robot().planar_pose();
    Point2::new(p.translation.x, p.translation.y)
}

/// Steps until `until` holds for a step, at most `max_s` simulated seconds; the steps taken.
fn run_until(
    lp: &mut ClosedLoop<'_>,
    max_s: f64,
    mut until: impl FnMut(&ClosedLoop<'_>, &LoopStep) -> bool,
) -> Vec<LoopStep> {
    let end_s = lp.elapsed_s() + max_s;
    let mut steps = Vec::new();
    while lp.elapsed_s() < end_s {
        let step = lp.step(&Sequential);
        let done = until(lp, &step);
        steps.push(step);
        if done {
            break;
        }
    }
    steps
}

fn first_created(step: &LoopStep) -> Option<u32> {
    step.events.iter().find_map(|e| match e {
        Event::Registry { changes } => changes.iter().find_map(|c| match c {
            RegistryChange::Created { id } => Some(*id),
            _ => None,
        }),
        _ => None,
    })
}

fn acked(events: &[Event], id: &str) -> bool {
    events
        .iter()
        .any(|e| matches!(e, Event::Ack { id: a, accepted: true, .. } if a == id))
}

#[test]
fn rejected_scaffold_is_never_visited() {
    let site = Site::demo();
    let mut lp = start(&site);
    let mut found = None;
    run_until(&mut lp, 60.0, |_, s| {
        found = first_created(s);
        found.is_some()
    });
    let rejected = found.expect("the demo's scaffolds are found within a minute");
    let events = lp.command(OperatorCommand::new(
        "r1",
        Action::Reject { scaffold: rejected },
    ));
    assert!(acked(&events, "r1"));
    // Until three other scaffolds have been walked to (or the mission ends).
    let mut visited: Vec<u32> = Vec::new();
    run_until(&mut lp, 240.0, |lp, s| {
        for state in states(s) {
            if let MissionState::Approaching { viewpoint } | MissionState::Scanning { viewpoint } =
                state
            {
                visited.push(viewpoint.scaffold_id);
            }
        }
        let mut distinct = visited.clone();
        distinct.sort_unstable();
        distinct.dedup();
        lp.is_done() || distinct.len() >= 3
    });
    assert!(
        !visited.is_empty(),
        "the mission went on to the other scaffolds"
    );
    assert!(
        !visited.contains(&rejected),
        "scaffold {rejected} was rejected but visited: {visited:?}"
    );
    assert_eq!(lp.collisions(), 0);
}

#[test]
fn a_goal_set_by_the_inspector_is_where_the_robot_goes_first() {
    let site = Site::demo();
    let mut lp = start(&site);
    // Through the initial scanning motion (seed 0: 10 s), then a goal 4 m behind the start.
    run_until(&mut lp, 12.0, |_, _| false);
    let goal = Point2::new(-4.0, 0.0);
    let events = lp.command(OperatorCommand::new(
        "g1",
        Action::SetGoal {
            x_m: goal.x,
            y_m: goal.y,
            yaw_rad: 0.0,
        },
    ));
    assert!(acked(&events, "g1"));
    let mut order = Vec::new();
    let mut reached_at = None;
    run_until(&mut lp, 60.0, |lp, s| {
        order.extend(states(s));
        if (position(lp) - goal).norm() < 0.5 && reached_at.is_none() {
            reached_at = Some(order.len());
        }
        reached_at.is_some()
    });
    let reached_at = reached_at.expect("the robot reaches the goal within a minute");
    assert!(
        order[..reached_at].iter().all(|s| !matches!(
            s,
            MissionState::Approaching { .. } | MissionState::Scanning { .. }
        )),
        "nothing else came before the goal: {order:?}"
    );
    assert!(
        order
            .iter()
            .any(|s| matches!(s, MissionState::GoingToGoal { .. })),
        "the mission said it was going to the goal: {order:?}"
    );
}

#[test]
fn teleop_during_a_scan_yields_and_the_deadman_stops_the_robot() {
    let site = Site::demo();
    let mut lp = start(&site);
    let steps = run_until(&mut lp, 150.0, |lp, _| {
        matches!(lp.mission().state(), MissionState::Scanning { .. })
    });
    assert!(
        matches!(lp.mission().state(), MissionState::Scanning { .. }),
        "a scan at a viewpoint began within 150 s (steps: {})",
        steps.len()
    );
    let before = position(&lp);
    let events = lp.command(OperatorCommand::new(
        "t1",
        Action::Teleop {
            twist: Twist::planar(0.4, 0.0, 0.0),
        },
    ));
    assert!(acked(&events, "t1"));
    assert_eq!(lp.mission().state(), MissionState::Teleop);
    // 0.3 s of driving, then no twist: the dead-man (0.5 s) stops it.
    run_until(&mut lp, 0.3, |_, _| false);
    assert!(
        (position(&lp) - before).norm() > 0.02,
        "the twist moved the robot (1 m/s^2 from standing: 4.5 cm in 0.3 s)"
    );
    let mut stop_at = None;
    // Seconds since the driving ended (the last twist was 0.3 s before).
    let mut t = 0.0;
    run_until(&mut lp, 1.5, |_, s| {
        t += 0.1;
        if stop_at.is_none()
            && s.events
                .iter()
                .any(|e| matches!(e, Event::RobotCommandIssued(RobotCommand::Stop)))
        {
            stop_at = Some(t);
        }
        false
    });
    let stop_at = stop_at.expect("the dead-man stopped the robot");
    assert!(
        (0.1..=1.0).contains(&stop_at),
        "stopped {stop_at:.1} s after the driving ended"
    );
    let a = position(&lp);
    run_until(&mut lp, 0.5, |_, _| false);
    assert!((position(&lp) - a).norm() < 0.01, "the robot stands still");
    assert_eq!(
        lp.mission().state(),
        MissionState::Teleop,
        "autonomy waits for the inspector's resume"
    );
}
