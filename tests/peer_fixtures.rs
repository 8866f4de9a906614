//! Recordings written by other writers (PyPI mcap + mcap-ros2-support / mcap-ros1-support,
//! rosbags) decode to exactly what those writers were given (tests/peers/manifest.json).

use crate::common;

use std::collections::BTreeMap;

use serde_json::Value;
use sitescan_core::io::{Format, Message, Recording};

fn f64_of(v: &Value) -> f64 {
    match v {
        Value::String(s) if s == "nan" => f64::NAN,
        Value::String(s) if s == "inf" => f64::INFINITY,
        Value::String(s) if s == "-inf" => f64::NEG_INFINITY,
        v => v.as_f64().unwrap_or_else(|| panic!("not a number: {v}")),
    }
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .map(|a| a.iter().map(f64_of).collect())
        .unwrap_or_default()
}

fn same(a: f64, b: f64) -> bool {
    (a.is_nan() && b.is_nan()) || a == b || (a - b).abs() <= 1e-6 * a.abs().max(b.abs()).max(1.0)
}

fn check_floats(what: &str, got: &[f64], want: &[f64]) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(same(*g, *w), "{what}[{i}]: got {g}, want {w}");
    }
}

fn quat(q: &nalgebra::UnitQuaternion<f64>) -> Vec<f64> {
    vec![q.i, q.j, q.k, q.w]
}

fn check_pose(
    what: &str,
    pose: &sitescan_core::types::Pose3,
    position: &Value,
    orientation: &Value,
) {
    check_floats(
        &format!("{what} position"),
        pose.translation.vector.as_slice(),
        &floats(position),
    );
    // Quaternions are normalized by the reader; the fixtures write unit quaternions.
    let want = floats(orientation);
    let got = quat(&pose.rotation);
    let sign = if got.iter().zip(&want).map(|(a, b)| a * b).sum::<f64>() < 0.0 {
        -1.0
    } else {
        1.0
    };
    for (g, w) in got.iter().zip(&want) {
        assert!(
            (sign * g - w).abs() < 1e-9,
            "{what} orientation: got {got:?}, want {want:?}"
        );
    }
}

fn stamp(v: &Value) -> i64 {
    v["stamp_ns"].as_i64().expect("stamp_ns")
}

fn check_message(what: &str, message: &Message, want: &Value) {
    let s = |k: &str| want[k].as_str().unwrap_or_default().to_string();
    match (message, want["kind"].as_str().unwrap_or_default()) {
        (Message::PointCloud(c), "pointcloud") => {
            assert_eq!(c.stamp.ns, stamp(want), "{what} stamp");
            assert_eq!(c.frame_id, s("frame_id"), "{what} frame");
            let points: Vec<Vec<f64>> = want["points"]
                .as_array()
                .expect("points")
                .iter()
                .map(floats)
                .collect();
            assert_eq!(
                c.len(),
                points.len(),
                "{what}: number of points after dropping non-finite ones"
            );
            for (i, (p, q)) in c.positions_m.iter().zip(&points).enumerate() {
                for k in 0..3 {
                    assert!(
                        same(f64::from(p[k]), q[k]) || (f64::from(p[k]) - q[k]).abs() < 1e-5,
                        "{what} point {i}: got {p:?}, want {q:?}"
                    );
                }
            }
            match want["intensity"].as_array() {
                Some(_) => check_floats(
                    &format!("{what} intensity"),
                    &c.intensity
                        .iter()
                        .map(|&v| f64::from(v))
                        .collect::<Vec<_>>(),
                    &floats(&want["intensity"]),
                ),
                None => assert!(
                    c.intensity.iter().all(|&v| v == 0.0),
                    "{what}: no intensity field, intensity must be 0"
                ),
            }
            match (&c.point_time_s, want["time_s"].as_array()) {
                (Some(t), Some(_)) => {
                    let w = floats(&want["time_s"]);
                    assert_eq!(t.len(), w.len(), "{what} time length");
                    for (i, (g, w)) in t.iter().zip(&w).enumerate() {
                        assert!(
                            (f64::from(*g) - w).abs() <= 1e-7 * w.abs().max(1e-3),
                            "{what} time[{i}]: got {g}, want {w}"
                        );
                    }
                }
                (None, None) => {}
                (got, want) => panic!(
                    "{what}: per-point time present in reader {} / in file {}",
                    got.is_some(),
                    want.is_some()
                ),
            }
            match (&c.ring, want["ring"].as_array()) {
                (Some(r), Some(w)) => {
                    let w: Vec<u16> = w.iter().map(|v| v.as_u64().expect("ring") as u16).collect();
                    assert_eq!(r, &w, "{what} ring");
                }
                (None, None) => {}
                (got, want) => panic!(
                    "{what}: ring present in reader {} / in file {}",
                    got.is_some(),
                    want.is_some()
                ),
            }
            assert!(c.validate().is_ok());
        }
        (Message::Imu(m), "imu") => {
            assert_eq!(m.stamp.ns, stamp(want), "{what} stamp");
            assert_eq!(m.frame_id, s("frame_id"));
            let q = m.orientation.as_ref().expect("orientation");
            check_floats(
                &format!("{what} orientation"),
                &quat(q),
                &floats(&want["orientation"]),
            );
            check_floats(
                &format!("{what} angular velocity"),
                m.angular_velocity_radps.as_slice(),
                &floats(&want["angular_velocity"]),
            );
            check_floats(
                &format!("{what} acceleration"),
                m.linear_acceleration_mps2.as_slice(),
                &floats(&want["linear_acceleration"]),
            );
        }
        (Message::LaserScan(m), "laser_scan") => {
            assert_eq!(m.stamp.ns, stamp(want), "{what} stamp");
            assert_eq!(m.frame_id, s("frame_id"));
            let got = [
                m.angle_min_rad,
                m.angle_max_rad,
                m.angle_increment_rad,
                m.range_min_m,
                m.range_max_m,
            ]
            .map(f64::from);
            let keys = [
                "angle_min",
                "angle_max",
                "angle_increment",
                "range_min",
                "range_max",
            ];
            check_floats(
                &format!("{what} scan parameters"),
                &got,
                &keys.map(|k| f64_of(&want[k])),
            );
            check_floats(
                &format!("{what} ranges"),
                &m.ranges_m.iter().map(|&v| f64::from(v)).collect::<Vec<_>>(),
                &floats(&want["ranges"]),
            );
            check_floats(
                &format!("{what} intensities"),
                &m.intensities
                    .iter()
                    .map(|&v| f64::from(v))
                    .collect::<Vec<_>>(),
                &floats(&want["intensities"]),
            );
        }
        (Message::Odometry(m), "odometry") => {
            assert_eq!(m.stamp.ns, stamp(want), "{what} stamp");
            assert_eq!(
                (m.frame_id.clone(), m.child_frame_id.clone()),
                (s("frame_id"), s("child_frame_id"))
            );
            check_pose(
                what,
                &m.frame_from_child,
                &want["position"],
                &want["orientation"],
            );
            check_floats(
                &format!("{what} linear"),
                m.twist.linear_mps.as_slice(),
                &floats(&want["linear"]),
            );
            check_floats(
                &format!("{what} angular"),
                m.twist.angular_radps.as_slice(),
                &floats(&want["angular"]),
            );
        }
        (Message::Pose(m), "pose") => {
            assert_eq!(m.stamp.ns, stamp(want), "{what} stamp");
            assert_eq!(m.frame_id, s("frame_id"));
            check_pose(what, &m.pose, &want["position"], &want["orientation"]);
        }
        (Message::Path(m), "path") => {
            assert_eq!(m.stamp.ns, stamp(want), "{what} stamp");
            assert_eq!(m.frame_id, s("frame_id"));
            let poses = want["poses"].as_array().expect("poses");
            assert_eq!(m.poses.len(), poses.len(), "{what} path length");
            for (p, w) in m.poses.iter().zip(poses) {
                assert_eq!(p.stamp.ns, stamp(w));
                assert_eq!(p.frame_id, w["frame_id"].as_str().unwrap_or_default());
                check_pose(what, &p.pose, &w["position"], &w["orientation"]);
            }
        }
        (Message::Tf(ts), "tf") => {
            let want = want["transforms"].as_array().expect("transforms");
            assert_eq!(ts.len(), want.len(), "{what} transforms");
            for (t, w) in ts.iter().zip(want) {
                assert_eq!(t.stamp.ns, stamp(w));
                assert_eq!(t.parent_frame, w["parent"].as_str().unwrap_or_default());
                assert_eq!(t.child_frame, w["child"].as_str().unwrap_or_default());
                check_pose(
                    what,
                    &t.parent_from_child,
                    &w["translation"],
                    &w["rotation"],
                );
            }
        }
        (Message::Image(m), "image") => {
            assert_eq!(m.stamp.ns, stamp(want), "{what} stamp");
            assert_eq!(m.frame_id, s("frame_id"));
            assert_eq!(
                (m.width, m.height, m.step),
                (
                    want["width"].as_u64().unwrap_or(0) as u32,
                    want["height"].as_u64().unwrap_or(0) as u32,
                    want["step"].as_u64().unwrap_or(0) as u32
                )
            );
            assert_eq!(m.encoding, s("encoding"));
            assert_eq!(
                m.is_bigendian,
                want["is_bigendian"].as_bool().unwrap_or(false)
                    || want["is_bigendian"].as_u64() == Some(1)
            );
            assert_eq!(m.data.len() as u64, want["data_len"].as_u64().unwrap_or(0));
            assert_eq!(
                m.data.iter().map(|&b| u64::from(b)).sum::<u64>(),
                want["data_sum"].as_u64().unwrap_or(0)
            );
        }
        (Message::CompressedImage(m), "compressed_image") => {
            assert_eq!(m.stamp.ns, stamp(want), "{what} stamp");
            assert_eq!(
                (m.frame_id.clone(), m.format.clone()),
                (s("frame_id"), s("format"))
            );
            assert_eq!(m.data.len() as u64, want["data_len"].as_u64().unwrap_or(0));
            assert_eq!(
                m.data.iter().map(|&b| u64::from(b)).sum::<u64>(),
                want["data_sum"].as_u64().unwrap_or(0)
            );
        }
        (Message::OccupancyGrid(g), "occupancy_grid") => {
            assert_eq!(g.stamp.ns, stamp(want), "{what} stamp");
            assert_eq!(g.frame_id, s("frame_id"));
            assert!(same(f64::from(g.resolution_m), f64_of(&want["resolution"])));
            assert_eq!(
                (u64::from(g.width), u64::from(g.height)),
                (
                    want["width"].as_u64().unwrap_or(0),
                    want["height"].as_u64().unwrap_or(0)
                )
            );
            check_pose(
                what,
                &g.map_from_grid,
                &want["origin_position"],
                &want["origin_orientation"],
            );
            let data: Vec<i8> = want["data"]
                .as_array()
                .expect("data")
                .iter()
                .map(|v| v.as_i64().unwrap_or(0) as i8)
                .collect();
            assert_eq!(g.data, data, "{what} cells");
        }
        (m, kind) => panic!("{what}: decoded as {:?}, manifest expects {kind}", m.kind()),
    }
}

#[test]
fn every_peer_fixture_decodes_to_what_its_writer_was_given() {
    let dir = common::fixtures_dir();
    let manifest: Value =
        serde_json::from_slice(&std::fs::read(dir.join("manifest.json")).expect("manifest"))
            .expect("manifest json");
    let files = manifest["files"].as_array().expect("files");
    assert!(
        files.len() >= 10,
        "the generator writes at least 10 fixtures"
    );
    for f in files {
        let name = f["file"].as_str().expect("file");
        let path = dir.join(name);
        let rec = Recording::open(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        let want_format = if f["format"] == "bag" {
            Format::Bag
        } else {
            Format::Mcap
        };
        assert_eq!(rec.format(), want_format, "{name}");
        let enc = f["message_encoding"].as_str().expect("encoding");
        assert!(
            rec.catalog()
                .channels
                .iter()
                .all(|c| c.message_encoding_name == enc),
            "{name}: encodings"
        );

        // Topics, types and counts as the writer wrote them.
        let mut types: BTreeMap<String, String> = BTreeMap::new();
        for c in &rec.catalog().channels {
            types.insert(c.topic.clone(), c.schema_name.clone());
        }
        let want_topics = f["topics"].as_object().expect("topics");
        for (topic, t) in want_topics {
            assert_eq!(
                types.get(topic).map(String::as_str),
                t["type"].as_str(),
                "{name}: type of {topic}"
            );
        }

        // The one stream: every message, in log-time order.
        let mut per_topic: BTreeMap<String, Vec<(u64, sitescan_core::io::RawMessage)>> =
            BTreeMap::new();
        let mut last = 0;
        let mut total = 0;
        for item in rec.raw_messages() {
            let raw = item.unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(
                raw.log_time_ns >= last,
                "{name}: log time went back from {last} to {}",
                raw.log_time_ns
            );
            last = raw.log_time_ns;
            total += 1;
            let topic = rec.topic_of(&raw).expect("topic").to_string();
            per_topic
                .entry(topic)
                .or_default()
                .push((raw.log_time_ns, raw));
        }
        assert_eq!(
            total,
            f["message_count"].as_u64().expect("count"),
            "{name}: message count"
        );
        for (topic, t) in want_topics {
            assert_eq!(
                per_topic.get(topic).map_or(0, Vec::len) as u64,
                t["count"].as_u64().expect("count"),
                "{name}: count of {topic}"
            );
        }
        let first = per_topic.values().flat_map(|v| v.iter().map(|m| m.0)).min();
        assert_eq!(first, f["start_ns"].as_u64(), "{name}: start");
        assert_eq!(Some(last), f["end_ns"].as_u64(), "{name}: end");

        // Contents.
        for m in f["messages"].as_array().expect("messages") {
            let topic = m["topic"].as_str().expect("topic");
            let index = m["index"].as_u64().expect("index") as usize;
            let what = format!("{name} {topic}[{index}]");
            let (log_time, raw) = &per_topic[topic][index];
            assert_eq!(
                Some(*log_time),
                m["log_time_ns"].as_u64(),
                "{what}: log time"
            );
            let expect = &m["expect"];
            match expect["kind"].as_str() {
                Some("unknown") => assert_eq!(
                    rec.decode(raw),
                    Ok(None),
                    "{what}: unknown types are carried, not decoded"
                ),
                Some("error") => {
                    let err = rec.decode(raw).expect_err("must not decode");
                    let text = err.to_string();
                    assert!(
                        text.contains(expect["contains"].as_str().unwrap_or_default()),
                        "{what}: {text}"
                    );
                    assert!(
                        text.contains(name) && text.contains(topic),
                        "{what}: the error names the file and topic: {text}"
                    );
                }
                _ => {
                    let env = rec
                        .decode(raw)
                        .unwrap_or_else(|e| panic!("{what}: {e}"))
                        .expect("decodable");
                    check_message(&what, &env.message, expect);
                }
            }
        }
    }
}
