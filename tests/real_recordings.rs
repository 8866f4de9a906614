//! The real recordings in ../shared/data: true counts, and the same data in different
//! containers and encodings decodes to the same values.

use crate::common;

use sitescan_core::io::{Envelope, Message, Recording, RecordingInfo, Role};
use sitescan_core::types::Time;

fn decoded(rel: &str) -> Vec<Envelope> {
    let rec = Recording::open(&common::shared_data(rel)).expect("opens");
    rec.messages().map(|m| m.expect("decodes")).collect()
}

fn counts(rel: &str) -> Vec<(String, String, u64)> {
    let rec = Recording::open(&common::shared_data(rel)).expect("opens");
    let info = RecordingInfo::gather(&rec, true);
    assert!(info.complete, "{rel}: {:?}", info.errors);
    info.topics
        .iter()
        .map(|t| (t.topic.clone(), t.type_name.clone(), t.count))
        .collect()
}

#[test]
fn laser_bag_and_its_mcap_have_360_scans_with_identical_values() {
    assert_eq!(
        counts("laser-bag/demo_2022_frameid_fixed.bag"),
        [(
            "/scan".to_string(),
            "sensor_msgs/LaserScan".to_string(),
            360
        )]
    );
    assert_eq!(
        counts("laser-bag/demo_2022_frameid_fixed.mcap"),
        [(
            "/scan".to_string(),
            "sensor_msgs/msg/LaserScan".to_string(),
            360
        )]
    );
    let bag = decoded("laser-bag/demo_2022_frameid_fixed.bag");
    let mcap = decoded("laser-bag/demo_2022_frameid_fixed.mcap");
    assert_eq!(bag.len(), 360);
    assert_eq!(bag, mcap, "ROS 1 and ROS 2 CDR decoding of the same scans");
    let Message::LaserScan(first) = &bag[0].message else {
        panic!("a LaserScan")
    };
    assert_eq!(first.stamp, Time::from_sec_nsec(1282836370, 970876375));
    assert_eq!(first.frame_id, "laser");
    assert_eq!(first.ranges_m.len(), 681);
    assert!(first.intensities.is_empty());
    assert!((first.angle_min_rad + 2.0862138).abs() < 1e-6);
    assert!((first.range_max_m - 5.6).abs() < 1e-6);
    // The README's count of readings below range_min over the whole log.
    let invalid: usize = bag
        .iter()
        .map(|e| match &e.message {
            Message::LaserScan(s) => s.ranges_m.iter().filter(|&&r| r < s.range_min_m).count(),
            _ => 0,
        })
        .sum();
    assert_eq!(invalid, 13_342);
}

#[test]
fn husky_bag_and_both_mcaps_agree() {
    let want = |imu: &str, odom: &str, fix: &str| {
        vec![
            ("/imu/data".to_string(), imu.to_string(), 11_865),
            (
                "/husky_velocity_controller/odom".to_string(),
                odom.to_string(),
                3_952,
            ),
            ("/fix".to_string(), fix.to_string(), 989),
        ]
    };
    let mut bag = counts("husky-imu-odom/test1.bag");
    bag.sort();
    let mut w = want(
        "sensor_msgs/Imu",
        "nav_msgs/Odometry",
        "sensor_msgs/NavSatFix",
    );
    w.sort();
    assert_eq!(bag, w);
    let mut ros1 = counts("husky-imu-odom/test1_ros1.mcap");
    ros1.sort();
    assert_eq!(ros1, w);
    let mut ros2 = counts("husky-imu-odom/test1_ros2.mcap");
    ros2.sort();
    let mut w2 = want(
        "sensor_msgs/msg/Imu",
        "nav_msgs/msg/Odometry",
        "sensor_msgs/msg/NavSatFix",
    );
    w2.sort();
    assert_eq!(ros2, w2);

    let a = decoded("husky-imu-odom/test1.bag");
    let b = decoded("husky-imu-odom/test1_ros1.mcap");
    let c = decoded("husky-imu-odom/test1_ros2.mcap");
    assert_eq!(a.len(), 11_865 + 3_952, "NavSatFix is carried, not decoded");
    assert_eq!(a, b, "bag and ROS 1 MCAP");
    assert_eq!(a, c, "bag and ROS 2 MCAP");
    // The first IMU stamp is 36 ms before its record time (README).
    let first_imu = a
        .iter()
        .find(|e| matches!(e.message, Message::Imu(_)))
        .expect("imu");
    let Message::Imu(imu) = &first_imu.message else {
        unreachable!()
    };
    assert_eq!(imu.stamp, Time::from_sec_nsec(1432235497, 988949113));
    assert!(first_imu.log_time > imu.stamp);
    // Gravity on the IMU's +y axis.
    let mean_y: f64 = a
        .iter()
        .filter_map(|e| match &e.message {
            Message::Imu(m) => Some(m.linear_acceleration_mps2.y),
            _ => None,
        })
        .sum::<f64>()
        / 11_865.0;
    assert!((mean_y - 9.79).abs() < 0.05, "mean y acceleration {mean_y}");
}

#[test]
fn ouster_os1_128_clouds_decode_with_their_fields_and_registration() {
    let rec = Recording::open(&common::shared_data(
        "ouster-os1-128/OS-1-128_v2.3.0_1024x10_lb_n3.mcap",
    ))
    .expect("opens");
    assert_eq!(
        rec.roles().topic_for(Role::RawScan),
        Some("/os_cloud_node/points")
    );
    assert_eq!(
        rec.roles().topic_for(Role::RegisteredScan),
        Some("/lio_sam/mapping/cloud_registered_raw")
    );
    assert_eq!(
        rec.roles().topic_for(Role::Odometry),
        Some("/lio_sam/mapping/odometry")
    );
    let all: Vec<Envelope> = rec.messages().map(|m| m.expect("decodes")).collect();
    assert_eq!(all.len(), 9);
    let on = |topic: &'static str| {
        all.iter()
            .filter(move |e| &*e.topic == topic)
            .map(|e| &e.message)
    };
    let raw: Vec<_> = on("/os_cloud_node/points").collect();
    let registered: Vec<_> = on("/lio_sam/mapping/cloud_registered_raw").collect();
    let odom: Vec<_> = on("/lio_sam/mapping/odometry").collect();
    let valid = [107_647, 107_357, 107_532];
    for i in 0..3 {
        let (Message::PointCloud(raw), Message::PointCloud(reg), Message::Odometry(odom)) =
            (raw[i], registered[i], odom[i])
        else {
            panic!("types")
        };
        // Organized 128 x 1024, no NaNs: no-return points are zeros and are kept by the decoder.
        assert_eq!(raw.len(), 131_072);
        let returns: Vec<usize> = (0..raw.len())
            .filter(|&k| raw.positions_m[k] != [0.0; 3])
            .collect();
        assert_eq!(returns.len(), valid[i], "frame {i} valid points");
        let rings = raw.ring.as_ref().expect("ring");
        assert_eq!(rings[0], 0);
        assert_eq!(rings[131_071], 127);
        let t = raw.point_time_s.as_ref().expect("t");
        assert!(
            t.iter().all(|&s| (0.0..0.1).contains(&s)),
            "t within the 100 ms sweep"
        );
        assert!(raw.intensity.iter().all(|&v| (0.0..=255.0).contains(&v)));
        assert_eq!(reg.len(), valid[i]);
        assert_eq!(reg.frame_id, "odom");
        // Registered = odometry pose applied to the valid raw points (float32 rounding).
        for (n, &k) in returns.iter().enumerate().step_by(997) {
            let p = raw.points().nth(k).expect("point");
            let q = odom.frame_from_child * p;
            let r = reg.positions_m[n];
            let d = ((q.x - f64::from(r[0])).powi(2)
                + (q.y - f64::from(r[1])).powi(2)
                + (q.z - f64::from(r[2])).powi(2))
            .sqrt();
            assert!(d < 1e-3, "frame {i} point {k}: {d} m off");
        }
    }
}

#[test]
fn seek_starts_at_the_first_message_at_or_after_the_time() {
    let rec =
        Recording::open(&common::shared_data("husky-imu-odom/test1_ros2.mcap")).expect("opens");
    let all: Vec<Time> = rec
        .messages()
        .map(|m| m.expect("decodes").log_time)
        .collect();
    for k in [0, 1, 5000, 15_000, all.len() - 1] {
        let from: Vec<Time> = rec
            .messages_from(all[k])
            .map(|m| m.expect("decodes").log_time)
            .collect();
        let first = all.iter().position(|&t| t >= all[k]).expect("exists");
        assert_eq!(from, all[first..], "seek to message {k}");
    }
    assert_eq!(rec.messages_from(Time::from_ns(i64::MAX)).count(), 0);
}
