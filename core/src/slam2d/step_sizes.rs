//! The size of the steps between the scans of a sub-sampled log, learned from the front end's
//! own matches.
//!
//! Owns [`StepSizes`] (the recent steps and the distance and angle they cluster at) and
//! [`StepThresholds`] (how far a candidate step falls short of them). Does not own the choice
//! among candidates ([`super::matching::best_match`] weighs the shortfall).
//!
//! Logs kept by a SLAM keep a scan only once the robot has moved a set distance or turned a set
//! angle since the last: the Radish and Freiburg "corrected" CARMEN logs were made by a
//! filter that processes a scan after 1 m or 0.5 rad of odometry (GMapping's `linearUpdate`
//! and `angularUpdate` defaults). Between two of their scans the robot has moved about that far
//! or turned about that much, however long it took: on intel, csail, freiburg-101 and seattle
//! 90 % of the reference's steps are within 0.8-1.7 of the nearer of the two. Without odometry
//! that is the best prior the front end has. Along a corridor whose walls ahead were seen only
//! edge-on, a scan taken a metre on fits the map best near where the robot last was (the walls
//! there are solid, ahead they are dotted lines of hits) and the match stays put; a step that
//! falls short of both thresholds is what the logging rule says did not happen.
//!
//! Nothing here is told the thresholds: they are the distance and angle the steps so far
//! cluster at, and a log whose steps are not near that cluster nine times in ten (a laser at a
//! fixed rate on a robot that stops and goes) gets no prior at all.

use std::collections::VecDeque;

use crate::types::Pose2;

/// The steps the estimate is made from: the latest this many.
const WINDOW: usize = 64;
/// No thresholds from fewer steps.
const MIN_STEPS: usize = 8;
/// No thresholds from fewer steps that did not turn near the angle threshold (they are what
/// the distance threshold is learned from).
const MIN_DRIVEN: usize = 3;
/// A step is near the thresholds when it reaches this fraction of either.
const NEAR: f64 = 0.7;
/// The log is taken as sub-sampled when at least this share of its steps is near the
/// thresholds. The four CARMEN logs' reference steps: 0.88-1.0 over any 64 (so a window of
/// csail's, which turns while it drives, can fall under it); a robot at a fixed scan rate that
/// stops a third of the time: 0.6-0.8, its stops being nowhere near its steps' cluster.
const SAMPLED_SHARE: f64 = 0.9;
/// The distance threshold is at least this.
const MIN_DISTANCE_M: f64 = 0.01;
/// The angle threshold is at least this (6 deg): a robot that never turns gives only the
/// noise of its heading, and a match that stays put while it turns by that noise must not
/// count as having reached a threshold.
const MIN_ANGLE_RAD: f64 = 0.1;

/// One step between scans, `previous_from_current`: its length and its absolute turn.
#[derive(Debug, Clone, Copy, PartialEq)]
struct StepSize {
    distance_m: f64,
    angle_rad: f64,
}

impl StepSize {
    fn of(step: &Pose2) -> Self {
        Self {
            distance_m: step.translation.vector.norm(),
            angle_rad: step.rotation.angle().abs(),
        }
    }
}

/// The recent steps between scans.
#[derive(Debug, Clone, Default)]
pub struct StepSizes {
    steps: VecDeque<StepSize>,
}

/// The distance and the angle after which the log kept its next scan (each at least its
/// floor, so that a step's reach is always finite).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepThresholds {
    distance_m: f64,
    angle_rad: f64,
}

impl StepThresholds {
    pub fn new(distance_m: f64, angle_rad: f64) -> Self {
        Self {
            distance_m: distance_m.max(MIN_DISTANCE_M),
            angle_rad: angle_rad.max(MIN_ANGLE_RAD),
        }
    }

    pub fn distance_m(&self) -> f64 {
        self.distance_m
    }

    pub fn angle_rad(&self) -> f64 {
        self.angle_rad
    }

    /// The step's size against the thresholds: the larger of its distance and its turn, each
    /// over its threshold (1 at a threshold).
    pub fn reach(&self, step: &Pose2) -> f64 {
        self.reach_of(StepSize::of(step))
    }

    /// How far the step falls short of both thresholds: 0 at or past either, 1 for no motion.
    pub fn shortfall(&self, step: &Pose2) -> f64 {
        (1.0 - self.reach(step)).max(0.0)
    }

    fn reach_of(&self, size: StepSize) -> f64 {
        (size.distance_m / self.distance_m).max(size.angle_rad / self.angle_rad)
    }
}

impl StepSizes {
    /// Adds the step just taken, `previous_from_current`; the oldest of a full window goes.
    pub fn push(&mut self, step: &Pose2) {
        if self.steps.len() == WINDOW {
            self.steps.pop_front();
        }
        self.steps.push_back(StepSize::of(step));
    }

    /// The thresholds the recent steps cluster at, or `None` when there are too few steps or
    /// too few of them are near the cluster (the log is not sub-sampled by distance and angle).
    pub fn thresholds(&self) -> Option<StepThresholds> {
        if self.steps.len() < MIN_STEPS {
            return None;
        }
        // The turns cluster at the angle threshold (the robot turned in place); the distances
        // of the steps that did not turn that far cluster at the distance threshold.
        let angle_rad = upper_cluster(self.steps.iter().map(|s| s.angle_rad)).max(MIN_ANGLE_RAD);
        let driven: Vec<f64> = self
            .steps
            .iter()
            .filter(|s| s.angle_rad < NEAR * angle_rad)
            .map(|s| s.distance_m)
            .collect();
        if driven.len() < MIN_DRIVEN {
            return None;
        }
        let thresholds = StepThresholds::new(upper_cluster(driven.into_iter()), angle_rad);
        let near = self
            .steps
            .iter()
            .filter(|s| thresholds.reach_of(**s) >= NEAR)
            .count();
        (near as f64 >= SAMPLED_SHARE * self.steps.len() as f64).then_some(thresholds)
    }
}

/// Where the larger values cluster: the median of those at least half the 90th percentile
/// (0 without finite values). A sub-sampled log's distances are of two kinds, about the
/// threshold (the robot drove) and near zero (it turned in place); the same for its turns.
fn upper_cluster(values: impl Iterator<Item = f64>) -> f64 {
    let mut sorted: Vec<f64> = values.filter(|v| v.is_finite()).collect();
    sorted.sort_by(f64::total_cmp);
    let Some(&p90) = sorted.get(sorted.len().saturating_sub(1) * 9 / 10) else {
        return 0.0;
    };
    let upper: Vec<f64> = sorted.into_iter().filter(|&v| v >= 0.5 * p90).collect();
    upper.get(upper.len() / 2).copied().unwrap_or(p90)
}

#[cfg(test)]
mod tests {
    use nalgebra::Vector2;

    use super::*;

    fn step(distance_m: f64, angle_rad: f64) -> Pose2 {
        Pose2::new(Vector2::new(distance_m, 0.0), angle_rad)
    }

    /// A robot that drives a metre or turns half a radian between the scans it keeps, with
    /// the overshoot of a rule checked at a fixed rate.
    #[test]
    fn the_thresholds_of_a_log_kept_every_metre_or_half_radian_are_learned() {
        let mut sizes = StepSizes::default();
        for k in 0..40 {
            let over = 1.0 + 0.01 * (k % 7) as f64;
            match k % 3 {
                0 => sizes.push(&step(0.05, -0.5 * over)),
                1 => sizes.push(&step(1.0 * over, 0.1)),
                _ => sizes.push(&step(0.98 * over, -0.2)),
            }
            if k + 1 < MIN_STEPS {
                assert_eq!(sizes.thresholds(), None);
            }
        }
        let Some(t) = sizes.thresholds() else {
            panic!("no thresholds for a sub-sampled log");
        };
        assert!((t.distance_m - 1.0).abs() < 0.05, "{t:?}");
        assert!((t.angle_rad - 0.5).abs() < 0.03, "{t:?}");
        // The robot staying put falls short by all of it, half a metre by half, a metre or a
        // turn of 30 deg not at all.
        assert!((t.shortfall(&Pose2::identity()) - 1.0).abs() < 1e-9);
        assert!((t.shortfall(&step(t.distance_m * 0.5, 0.0)) - 0.5).abs() < 1e-9);
        assert_eq!(t.shortfall(&step(t.distance_m, 0.0)), 0.0);
        assert_eq!(t.shortfall(&step(0.0, -t.angle_rad)), 0.0);
    }

    /// A laser at a fixed rate on a robot that drives 0.1 m a scan and stops a third of the
    /// time: its stops are nowhere near the cluster of its steps, and no prior is given.
    #[test]
    fn a_log_at_a_fixed_rate_with_stops_gets_no_thresholds() {
        let mut sizes = StepSizes::default();
        for k in 0..200 {
            let moving = (k / 20) % 3 != 2;
            sizes.push(&step(if moving { 0.1 } else { 0.001 }, 0.002));
            if k >= 60 {
                assert_eq!(sizes.thresholds(), None, "step {k}");
            }
        }
    }
}
