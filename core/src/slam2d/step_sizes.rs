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
//! cluster at, and a log whose steps do not cluster (a laser at a fixed rate on a robot that
//! stops and goes) gets no prior at all.

use std::collections::VecDeque;

use crate::types::Pose2;

/// The steps the estimate is made from: the latest this many.
const WINDOW: usize = 64;
/// No estimate from fewer steps.
const MIN_STEPS: usize = 8;
/// No distance threshold is learned from fewer steps that did not turn near the angle
/// threshold.
const MIN_DRIVEN: usize = 3;
/// A step is near the thresholds when it reaches this fraction of either.
const NEAR: f64 = 0.7;
/// The log is taken as sub-sampled when at least this share of its steps is near the
/// thresholds (the four CARMEN logs: 0.88-1.0 over any 64 steps; a robot at a fixed scan rate
/// that stops a third of the time: 0.6-0.8).
const SAMPLED_SHARE: f64 = 0.9;
/// Thresholds are at least this (a robot that never turns has no angle threshold to learn).
const MIN_DISTANCE_M: f64 = 0.01;
const MIN_ANGLE_RAD: f64 = 0.01;

/// The recent steps between scans, `previous_from_current`, as distance and absolute turn.
#[derive(Debug, Clone, Default)]
pub struct StepSizes {
    /// Distance and absolute turn of each step.
    steps: VecDeque<[f64; 2]>,
}

/// The distance and the angle after which the log kept its next scan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepThresholds {
    pub distance_m: f64,
    pub angle_rad: f64,
}

impl StepThresholds {
    /// The step's size against the thresholds: the larger of its distance and its turn, each
    /// over its threshold (1 at a threshold).
    pub fn reach(&self, step: &Pose2) -> f64 {
        let [distance_m, angle_rad] = size(step);
        (distance_m / self.distance_m).max(angle_rad / self.angle_rad)
    }

    /// How far the step falls short of both thresholds: 0 at or past either, 1 for no motion.
    pub fn shortfall(&self, step: &Pose2) -> f64 {
        (1.0 - self.reach(step)).max(0.0)
    }
}

impl StepSizes {
    pub fn push(&mut self, step: &Pose2) {
        if self.steps.len() == WINDOW {
            self.steps.pop_front();
        }
        self.steps.push_back(size(step));
    }

    /// The thresholds the recent steps cluster at, or `None` when there are too few steps or
    /// they do not cluster (the log is not sub-sampled by distance and angle).
    pub fn thresholds(&self) -> Option<StepThresholds> {
        if self.steps.len() < MIN_STEPS {
            return None;
        }
        // The turns cluster at the angle threshold (the robot turned in place); the distances
        // of the steps that did not turn that far cluster at the distance threshold.
        let angle_rad = upper_cluster(self.steps.iter().map(|s| s[1])).max(MIN_ANGLE_RAD);
        let driven: Vec<f64> = self
            .steps
            .iter()
            .filter(|s| s[1] < NEAR * angle_rad)
            .map(|s| s[0])
            .collect();
        if driven.len() < MIN_DRIVEN {
            return None;
        }
        let thresholds = StepThresholds {
            distance_m: upper_cluster(driven.into_iter()).max(MIN_DISTANCE_M),
            angle_rad,
        };
        let near = self
            .steps
            .iter()
            .filter(|s| (s[0] / thresholds.distance_m).max(s[1] / thresholds.angle_rad) >= NEAR)
            .count();
        (near as f64 >= SAMPLED_SHARE * self.steps.len() as f64).then_some(thresholds)
    }
}

fn size(step: &Pose2) -> [f64; 2] {
    [step.translation.vector.norm(), step.rotation.angle().abs()]
}

/// Where the larger values cluster: the median of those at least half the 90th percentile.
/// A sub-sampled log's distances are of two kinds, about the threshold (the robot drove) and
/// near zero (it turned in place); the same for its turns.
fn upper_cluster(values: impl Iterator<Item = f64>) -> f64 {
    let mut sorted: Vec<f64> = values.filter(|v| v.is_finite()).collect();
    if sorted.is_empty() {
        return 0.0;
    }
    sorted.sort_by(f64::total_cmp);
    let p90 = sorted[(sorted.len() - 1) * 9 / 10];
    let upper: Vec<f64> = sorted.into_iter().filter(|&v| v >= 0.5 * p90).collect();
    upper[upper.len() / 2]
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
        let t = sizes.thresholds().expect("a sub-sampled log");
        assert!((t.distance_m - 1.0).abs() < 0.05, "{t:?}");
        assert!((t.angle_rad - 0.5).abs() < 0.03, "{t:?}");
        // The robot staying put falls short by all of it, half a metre by half, a metre or a
        // turn of 30 deg not at all.
        assert!((t.shortfall(&Pose2::identity()) - 1.0).abs() < 1e-9);
        assert!((t.shortfall(&step(t.distance_m * 0.5, 0.0)) - 0.5).abs() < 1e-9);
        assert_eq!(t.shortfall(&step(t.distance_m, 0.0)), 0.0);
        assert_eq!(t.shortfall(&step(0.0, -t.angle_rad)), 0.0);
    }

    /// A laser at a fixed rate on a robot that drives 0.1 m a scan and stops now and then:
    /// its steps do not cluster, and no prior is given.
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
