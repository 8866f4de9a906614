//! Time: nanoseconds since the Unix epoch (or since the start of a simulation), as ROS stamps it.

use std::fmt;
use std::ops::{Add, Sub};

/// A point in time in nanoseconds. Signed so that differences and pre-epoch stamps work; ROS 1
/// (u32 s) and ROS 2 (i32 s) stamps both fit.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    PartialOrd,
    Ord,
    Hash,
    Default,
    serde::Serialize,
    serde::Deserialize,
)]
pub struct Time {
    pub ns: i64,
}

impl Time {
    pub const ZERO: Time = Time { ns: 0 };

    pub const fn from_ns(ns: i64) -> Self {
        Self { ns }
    }

    /// From a ROS stamp: whole seconds and nanoseconds (`nanosec` may exceed 1e9; it carries).
    pub fn from_sec_nsec(sec: i64, nanosec: u32) -> Self {
        Self {
            ns: sec
                .saturating_mul(1_000_000_000)
                .saturating_add(i64::from(nanosec)),
        }
    }

    /// Seconds as a float (for display and rates; loses precision below ~100 ns for epoch stamps).
    pub fn from_secs_f64(secs: f64) -> Self {
        Self {
            ns: (secs * 1e9).round() as i64,
        }
    }

    pub fn as_secs_f64(self) -> f64 {
        self.ns as f64 * 1e-9
    }

    /// The ROS split: whole seconds (floor) and the nanoseconds within that second (0..1e9).
    pub fn to_sec_nsec(self) -> (i64, u32) {
        let sec = self.ns.div_euclid(1_000_000_000);
        let nsec = self.ns.rem_euclid(1_000_000_000) as u32;
        (sec, nsec)
    }

    /// Log times of containers are unsigned; anything past i64::MAX saturates.
    pub fn from_log_time(ns: u64) -> Self {
        Self {
            ns: i64::try_from(ns).unwrap_or(i64::MAX),
        }
    }

    pub fn as_log_time(self) -> u64 {
        u64::try_from(self.ns).unwrap_or(0)
    }
}

impl Add<std::time::Duration> for Time {
    type Output = Time;
    fn add(self, d: std::time::Duration) -> Time {
        Time {
            ns: self
                .ns
                .saturating_add(i64::try_from(d.as_nanos()).unwrap_or(i64::MAX)),
        }
    }
}

impl Sub for Time {
    /// The difference in nanoseconds.
    type Output = i64;
    fn sub(self, rhs: Time) -> i64 {
        self.ns.saturating_sub(rhs.ns)
    }
}

impl fmt::Display for Time {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (sec, nsec) = self.to_sec_nsec();
        write!(f, "{sec}.{nsec:09}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn sec_nsec_round_trips(sec in -2_000_000_000i64..4_000_000_000i64, nsec in 0u32..1_000_000_000) {
            let t = Time::from_sec_nsec(sec, nsec);
            prop_assert_eq!(t.to_sec_nsec(), (sec, nsec));
        }

        #[test]
        fn log_time_round_trips(ns in 0u64..(i64::MAX as u64)) {
            prop_assert_eq!(Time::from_log_time(ns).as_log_time(), ns);
        }
    }

    #[test]
    fn displays_as_ros_seconds() {
        assert_eq!(
            Time::from_sec_nsec(1282836370, 970876375).to_string(),
            "1282836370.970876375"
        );
        assert_eq!(Time::from_ns(-1).to_string(), "-1.999999999");
    }

    #[test]
    fn nanoseconds_past_a_second_carry() {
        assert_eq!(
            Time::from_sec_nsec(1, 1_500_000_000).to_sec_nsec(),
            (2, 500_000_000)
        );
    }
}
