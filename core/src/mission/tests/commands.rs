//! Every command answered once, the same inputs giving the same events, and the journal.

use super::*;

/// A scripted mission with commands of every kind, good and bad.
fn scripted() -> Run {
    let mut run = Run::new(config(), &[(6.0, 0.0), (-6.0, 0.0)]);
    run.run_until(3.0);
    run.command("a1", Action::Approve { scaffold: 1 });
    run.command("a99", Action::Approve { scaffold: 99 });
    run.command("clear", Action::ClearGoal);
    run.command(
        "far",
        Action::SetGoal {
            x_m: 50.0,
            y_m: 0.0,
            yaw_rad: 0.0,
        },
    );
    run.run_until(12.0);
    run.command("p1", Action::Pause);
    run.command("p2", Action::Pause);
    run.command("r", Action::Resume);
    run.command("r again", Action::Resume);
    run.command("replan", Action::Replan);
    run.run_until(16.0);
    run.command("stop", Action::EmergencyStop);
    run.command("resume", Action::Resume);
    run.run_until(17.0);
    run
}

#[test]
fn every_command_gets_exactly_one_ack() {
    let run = scripted();
    let ids = [
        "a1", "a99", "clear", "far", "p1", "p2", "r", "r again", "replan", "stop", "resume",
    ];
    for id in ids {
        let acks: Vec<bool> = run
            .events
            .iter()
            .filter_map(|e| match e {
                Event::Ack {
                    id: i, accepted, ..
                } if i == id => Some(*accepted),
                _ => None,
            })
            .collect();
        assert_eq!(acks.len(), 1, "{id}: {acks:?}");
    }
    let acks = run
        .events
        .iter()
        .filter(|e| matches!(e, Event::Ack { .. }))
        .count();
    assert_eq!(acks, ids.len());
}

#[test]
fn same_inputs_give_identical_event_streams() {
    let (a, b) = (scripted(), scripted());
    assert!(!a.events.is_empty());
    assert_eq!(a.events, b.events);
}

#[test]
fn journal_round_trips_and_replays_the_mission() {
    let run = scripted();
    let mut writer = JournalWriter::new(Vec::new());
    writer.append_events(&run.events).unwrap();
    let text = String::from_utf8(writer.into_inner()).unwrap();
    let entries = parse_journal(&text).unwrap();
    let original: Vec<JournalEntry> = run
        .events
        .iter()
        .filter_map(|e| match e {
            Event::Decision(d) => Some(d.clone()),
            _ => None,
        })
        .collect();
    assert_eq!(entries, original);
    assert!(
        entries
            .iter()
            .any(|e| matches!(e.decision, Decision::Plan { .. }))
    );
    let mut fresh = Mission::new(config(), stub(&run.scaffolds)).unwrap();
    let replayed = fresh.replay(run.inputs.clone(), &entries);
    assert_eq!(replayed, run.events);
}

#[test]
fn a_torn_journal_line_is_named_by_its_number() {
    let entry = JournalEntry {
        time: Time::from_ns(5),
        decision: Decision::Command {
            id: "x".into(),
            action: Action::Replan,
            accepted: true,
            reason: "replanning".into(),
        },
    };
    let line = to_json_line(&entry).unwrap();
    let text = format!("{line}\n{line}{{\"time\":{{\"ns\":7}},\"decis");
    let err = parse_journal(&text).unwrap_err();
    assert!(err.to_string().starts_with("journal line 4:"), "{err}");
    assert_eq!(
        parse_journal(&format!("{line}{line}")).unwrap(),
        vec![entry.clone(), entry]
    );
}
