//! Delayed decisions of [`GraphSlam`]'s front end: a scan that two distinct turns fit about
//! equally well is decided by the scans after it.
//!
//! Owns [`GraphSlam::update`] and the [`Branch`] it keeps open. At an ambiguous scan (the
//! cheapest candidate turned [`DISTINCT_RAD`] or more from the best costs at most
//! [`AMBIGUOUS_RATIO`] times as much) the whole pipeline is copied, the copy takes the
//! runner-up, and both take the next `decision_scans` scans as they come, each matching them
//! against its own submaps. The copy replaces the pipeline when its matches over those scans cost
//! under [`SWITCH_RATIO`] times as much, per endpoint, summed. A wrong pose leaves the scans
//! after it to fit a map drawn askew, and where they come back onto the old map they jump; the
//! right one's scans fit on. One branch at a time: an ambiguous scan while one is open is decided
//! at once, as without delay. No wall clock, no threads: the answer is the same on every run.

use super::GraphSlam;
use crate::slam2d::matching::Candidate;
use crate::types::{LaserScan, Pose2};

/// A candidate whose heading is this far from the best's is another hypothesis: 0.5 rad (29
/// degrees), a turn the other way or one of a different size, which is what a sub-sampled log
/// without odometry gets wrong (csail's scan 53: 84 degrees). Over the 30 runs from other first
/// scans (intel and csail ten each, freiburg-101 and seattle five each) 0.3 and 1.0 rad gave
/// the same ATE, RPE, breaks and loops; so did candidates apart by 0.3 m or 0.15 rad, which
/// opened 15 decisions on intel (none changed) against none, and 10 on csail against 4.
const DISTINCT_RAD: f64 = 0.5;
/// The runner-up opens a branch when it costs at most this many times the best. 1.5: at csail's
/// scan 53 the right pose's map fit is better but the constant-velocity prior (it predicts a
/// turn the other way) makes it dearer. intel and csail, each from ten first scans (with
/// candidates 0.3 m or 0.15 rad apart and a window of 10 scans): 10/10 and
/// 6/10 runs within the bar at 1.3, 9/10 and 7/10 at 1.5, 9/10 and 4/10 at 2 (where
/// more branches are open, one is more often open already when the scan that needs it comes).
const AMBIGUOUS_RATIO: f64 = 1.5;
/// The copy wins when its cost over the window is under this fraction of the pipeline's. 0.8:
/// the costs of two branches over the same scans differ by a few per cent where both fit
/// (a pose a cell off), and by half where one of them broke (csail's scan 53: 0.43 against
/// 0.92 over ten scans).
const SWITCH_RATIO: f64 = 0.8;

/// The other hypothesis of an ambiguous scan, followed until the decision.
#[derive(Debug, Clone)]
pub(super) struct Branch {
    alt: GraphSlam,
    scans_left: usize,
}

impl GraphSlam {
    /// Matches one scan and returns the robot's pose `world_from_robot` in the optimised map.
    /// `odometry_prior` is as in [`super::super::HectorSlam::update`]. While a decision is
    /// delayed the pose is the current branch's; a later scan may replace the poses since the
    /// ambiguous one ([`Self::poses`] always gives the kept ones).
    pub fn update(&mut self, scan: &LaserScan, odometry_prior: Option<Pose2>) -> Pose2 {
        if let Some(branch) = self.branch.as_mut() {
            let matched = branch.alt.match_scan(scan, odometry_prior);
            let best = matched.candidates.first().copied();
            branch.alt.add(matched, best);
            branch.scans_left = branch.scans_left.saturating_sub(1);
        }
        let matched = self.match_scan(scan, odometry_prior);
        let best = matched.candidates.first().copied();
        let runner = runner_up(&matched.candidates)
            .filter(|_| self.branch.is_none() && self.params.decision_scans > 0);
        if let Some(runner) = runner {
            let mut alt = self.clone();
            alt.add(matched.clone(), Some(runner));
            alt.window_cost = 0.0;
            self.branch = Some(Box::new(Branch {
                alt,
                scans_left: self.params.decision_scans,
            }));
            self.delayed_decisions += 1;
        }
        let pose = self.add(matched, best);
        if runner.is_some() {
            // The decision weighs the scans after the ambiguous one: at that scan the best
            // is cheaper by definition.
            self.window_cost = 0.0;
        }
        self.decide().unwrap_or(pose)
    }

    /// Decides an open delayed decision on the scans seen so far (the log ended before its
    /// window did); with none seen the pipeline's choice stands.
    pub(super) fn decide_now(&mut self) {
        if let Some(branch) = self.branch.as_mut() {
            branch.scans_left = 0;
        }
        self.decide();
    }

    /// At the end of a branch's window, keeps the cheaper hypothesis; returns the latest pose
    /// when the copy replaced the pipeline.
    fn decide(&mut self) -> Option<Pose2> {
        if self.branch.as_ref().is_none_or(|b| b.scans_left > 0) {
            return None;
        }
        let branch = self.branch.take()?;
        if branch.alt.window_cost >= SWITCH_RATIO * self.window_cost {
            return None;
        }
        let (delayed, changed) = (self.delayed_decisions, self.changed_decisions + 1);
        *self = branch.alt;
        self.delayed_decisions = delayed;
        self.changed_decisions = changed;
        self.graph.nodes().last().copied()
    }
}

/// The cheapest candidate turned [`DISTINCT_RAD`] or more from the best when it costs at most
/// [`AMBIGUOUS_RATIO`] times the best (`candidates` least cost first).
pub(super) fn runner_up(candidates: &[Candidate]) -> Option<Candidate> {
    let best = candidates.first()?;
    let distinct = candidates.iter().skip(1).find(|c| {
        let d = best.world_from_robot.inverse() * c.world_from_robot;
        d.rotation.angle().abs() >= DISTINCT_RAD
    })?;
    (distinct.cost <= AMBIGUOUS_RATIO * best.cost).then_some(*distinct)
}

#[cfg(test)]
mod tests {
    use nalgebra::Vector2;

    use super::*;

    fn at(x_m: f64, yaw_rad: f64, cost: f64) -> Candidate {
        Candidate {
            world_from_robot: Pose2::new(Vector2::new(x_m, 0.0), yaw_rad),
            cost,
        }
    }

    #[test]
    fn the_runner_up_is_the_cheapest_other_turn_within_the_ratio() {
        let best = at(0.0, 0.0, 1.0);
        // The same pose refined a little differently, or a metre along a corridor, is no
        // hypothesis: the other turn is.
        let same = at(0.1, 0.02, 1.01);
        let along = at(1.0, 0.0, 1.05);
        let turned = at(0.3, 0.6, 1.4);
        assert_eq!(runner_up(&[best, same, along, turned]), Some(turned));
        assert_eq!(
            runner_up(&[best, at(0.0, -0.5, 1.2)]),
            Some(at(0.0, -0.5, 1.2))
        );
        // Too dear: the best is not in doubt (candidates come least cost first).
        let dear = at(0.0, 1.5, 1.6);
        assert_eq!(runner_up(&[best, same, dear]), None);
        assert_eq!(runner_up(&[best, same, along]), None);
        assert_eq!(runner_up(&[best]), None);
        assert_eq!(runner_up(&[]), None);
    }
}
