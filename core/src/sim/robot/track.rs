//! A robot's recent poses by time, for sensors that need the pose at any instant of a sweep
//! (the OS1's rolling shutter, the 2D laser's beam times).

use std::collections::VecDeque;

use crate::types::{Pose3, Time};

/// Poses in time order; between two samples the pose is interpolated (translation linearly,
/// rotation by slerp), outside them it is held at the nearest end.
#[derive(Debug, Clone, Default)]
pub struct PoseTrack {
    samples: VecDeque<(Time, Pose3)>,
}

impl PoseTrack {
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a pose; a stamp not after the last one replaces the samples from it on.
    pub fn push(&mut self, stamp: Time, pose: Pose3) {
        while self.samples.back().is_some_and(|(t, _)| *t >= stamp) {
            self.samples.pop_back();
        }
        self.samples.push_back((stamp, pose));
    }

    /// Drops the samples older than `stamp`, keeping one at or before it for interpolation.
    pub fn forget_before(&mut self, stamp: Time) {
        while self.samples.len() > 1 && self.samples[1].0 <= stamp {
            self.samples.pop_front();
        }
    }

    pub fn len(&self) -> usize {
        self.samples.len()
    }

    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// The pose at `stamp`, or None when the track is empty.
    pub fn at(&self, stamp: Time) -> Option<Pose3> {
        let after = self.samples.partition_point(|(t, _)| *t <= stamp);
        if after == 0 {
            return self.samples.front().map(|(_, p)| *p);
        }
        let (t0, p0) = self.samples[after - 1];
        let Some(&(t1, p1)) = self.samples.get(after) else {
            return Some(p0);
        };
        let s = (stamp - t0) as f64 / (t1 - t0) as f64;
        let translation = p0.translation.vector.lerp(&p1.translation.vector, s);
        let rotation = p0
            .rotation
            .try_slerp(&p1.rotation, s, 1e-12)
            .unwrap_or(p1.rotation);
        Some(Pose3::from_parts(translation.into(), rotation))
    }

    /// The pose `offset_s` seconds after `start` (the form the sensors' sweeps ask for).
    pub fn at_offset(&self, start: Time, offset_s: f64) -> Option<Pose3> {
        self.at(Time::from_ns(
            start.ns.saturating_add((offset_s * 1e9).round() as i64),
        ))
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::{Translation3, UnitQuaternion};

    use super::*;

    #[test]
    fn poses_between_samples_are_interpolated_and_held_at_the_ends() {
        let mut track = PoseTrack::new();
        assert_eq!(track.at(Time::ZERO), None);
        let yawed = |x: f64, yaw: f64| {
            Pose3::from_parts(
                Translation3::new(x, 0.0, 0.0),
                UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
            )
        };
        track.push(Time::from_ns(1_000), yawed(0.0, 0.0));
        track.push(Time::from_ns(2_000), yawed(1.0, 1.0));
        let mid = track.at(Time::from_ns(1_250)).expect("pose");
        assert!((mid.translation.x - 0.25).abs() < 1e-12);
        assert!((mid.rotation.euler_angles().2 - 0.25).abs() < 1e-12);
        assert_eq!(track.at(Time::ZERO), Some(yawed(0.0, 0.0)));
        assert_eq!(track.at(Time::from_ns(5_000)), Some(yawed(1.0, 1.0)));
        let offset = track.at_offset(Time::from_ns(1_000), 5e-7).expect("pose");
        assert!((offset.translation.x - 0.5).abs() < 1e-12);

        track.push(Time::from_ns(3_000), yawed(2.0, 0.0));
        track.forget_before(Time::from_ns(2_500));
        assert_eq!(track.len(), 2);
        track.push(Time::from_ns(2_000), yawed(9.0, 0.0));
        assert_eq!(
            track.len(),
            1,
            "an earlier stamp replaces the later samples"
        );
    }
}
