//! The review feed's timeline while a recording is read: what the inspector asks for holds.

use super::*;

fn husky() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/husky-imu-odom/test1_ros2.mcap")
}

#[test]
fn the_timeline_goes_into_what_has_been_read_while_the_rest_is_read() {
    let mut feed = ReplayFeed::open(&husky()).expect("the Husky recording opens");
    let mut seen: Vec<(f64, f64)> = Vec::new();
    feed.read(&mut |feed| {
        if seen.is_empty() {
            // The inspector takes the cursor back to the start at the first update, and
            // asks to play while there: it must stay with what was asked, not the reading.
            feed.control(Control::Seek(0.0));
        }
        seen.push((feed.cursor_s, feed.read_s));
        true
    });
    assert!(!seen.is_empty(), "the first message gave an update");
    assert!(seen.iter().all(|&(cursor, _)| cursor == 0.0), "{seen:?}");
    assert!(feed.done_reading && feed.read_s > 60.0, "{}", feed.read_s);
    assert_eq!(
        feed.cursor_s, 0.0,
        "the end of reading leaves the cursor where it was put"
    );
    let shown = feed.update().expect("an update for the cursor");
    assert_eq!(shown.time_s, 0.0);
    // Playing from there moves on; a seek to the end stops at the end.
    feed.control(Control::Speed(10.0));
    feed.play(1.0);
    assert!((feed.cursor_s - 10.0).abs() < 1e-9, "{}", feed.cursor_s);
    feed.control(Control::Seek(1e9));
    assert_eq!(feed.cursor_s, feed.duration_s);
}

#[test]
fn while_following_the_reading_a_speed_does_not_start_playing_behind_it() {
    let mut feed = ReplayFeed::open(&husky()).expect("the Husky recording opens");
    let mut calls = 0;
    feed.read(&mut |feed| {
        calls += 1;
        // The window's first speed (the simulated source's setting) arrives while reading.
        feed.control(Control::Speed(1.0));
        assert!(!feed.playing && feed.follow_reading);
        assert_eq!(feed.cursor_s, feed.read_s);
        true
    });
    assert!(calls > 0);
    assert_eq!(feed.cursor_s, feed.read_s, "the review starts at the end");
}
