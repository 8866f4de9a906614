//! A scan-matching front end's trajectory refined by a pose graph over its keyframes.
//!
//! Owns the choice of keyframes (a scan every [`KeyframeParams::distance_m`] or
//! [`KeyframeParams::angle_rad`] of the front end's motion), their constraints (point-to-line
//! ICP between the raw scans, [`super::icp`]: each keyframe against the few before it and the
//! older ones nearby) and the optimised keyframe poses ([`super::pose_graph`]). Does not own the
//! front end ([`super::HectorSlam`]) nor the map drawn at the refined poses (the caller's).
//!
//! Why: a scan matched against a log-odds grid drawn from scans with range noise is pulled back
//! toward where those scans were taken, a little each map update. In the simulated buildings
//! (RPLiDAR-class noise, 1 % of the range) HectorSlam's steps between keyframes came out
//! 0.4-0.7 % short (sites 0-3), ICP's between the same scans 0.1 % or less off, either way.

use nalgebra::{Matrix3, Point2};

use super::icp::{IcpParams, IcpTarget, align};
use super::pose_graph::{Constraint, PoseGraph};
use crate::types::Pose2;

/// The few parameters of [`Keyframes`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeyframeParams {
    /// A scan becomes a keyframe once the front end moved this far since the last one (its
    /// map update distance: 0.4 m) ...
    pub distance_m: f64,
    /// ... or turned this much.
    pub angle_rad: f64,
    /// Each keyframe is matched against this many keyframes before it ...
    pub sequential: usize,
    /// ... and against at most this many older ones whose front-end position lies within
    /// [`Self::nearby_m`], nearest first: where the robot came back.
    pub nearby: usize,
    pub nearby_m: f64,
    /// A match is kept when at least this fraction of the scan's points (of those on a line)
    /// found a partner ...
    pub min_overlap: f64,
    /// ... and it lies within this of the front end's relative pose (the front end drifts by
    /// centimetres; a match metres off is a wrong one).
    pub max_correction_m: f64,
    pub max_correction_rad: f64,
    pub icp: IcpParams,
}

impl Default for KeyframeParams {
    fn default() -> Self {
        Self {
            distance_m: 0.4,
            angle_rad: 0.5,
            sequential: 4,
            nearby: 6,
            nearby_m: 3.0,
            min_overlap: 0.4,
            max_correction_m: 0.3,
            max_correction_rad: 0.1,
            icp: IcpParams::default(),
        }
    }
}

/// The spread of a point-to-line residual that turns an ICP Hessian into an information: at
/// least 1 cm (the points are reused by many matches, which are therefore not independent).
const MIN_RESIDUAL_SIGMA_M: f64 = 0.01;
/// The front end's relative pose between consecutive keyframes, as a weak constraint: it
/// decides only where the scans leave a direction free (along a corridor).
const FRONT_END_SIGMA_M: f64 = 0.05;
const FRONT_END_SIGMA_RAD: f64 = 0.02;
/// Gauss-Newton iterations of the graph.
const GRAPH_ITERATIONS: usize = 20;

struct Keyframe {
    /// The front end's pose of the keyframe.
    world_from_robot: Pose2,
    scan: IcpTarget,
}

/// The keyframes of one run, in order.
pub struct Keyframes {
    params: KeyframeParams,
    keyframes: Vec<Keyframe>,
}

/// The refined trajectory and what went into it.
#[derive(Debug, Clone, PartialEq)]
pub struct Refined {
    /// Per keyframe, its refined `world_from_robot` (the first keyframe stays where it was).
    pub world_from_robot: Vec<Pose2>,
    /// ICP matches kept as constraints, and those rejected.
    pub matches: usize,
    pub rejected: usize,
}

impl Keyframes {
    pub fn new(params: KeyframeParams) -> Self {
        Self {
            params,
            keyframes: Vec::new(),
        }
    }

    pub fn len(&self) -> usize {
        self.keyframes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.keyframes.is_empty()
    }

    /// The front end's poses of the keyframes, in order.
    pub fn front_end_poses(&self) -> impl Iterator<Item = Pose2> + '_ {
        self.keyframes.iter().map(|k| k.world_from_robot)
    }

    /// Whether a scan at the front end's `world_from_robot` is the next keyframe.
    pub fn wants(&self, world_from_robot: &Pose2) -> bool {
        self.keyframes.last().is_none_or(|last| {
            let d = last.world_from_robot.inverse() * world_from_robot;
            d.translation.vector.norm() >= self.params.distance_m
                || d.rotation.angle().abs() >= self.params.angle_rad
        })
    }

    /// Adds a keyframe: the scan's points in the robot frame (motion-corrected, as the front end
    /// matched them) at the front end's pose.
    pub fn add(&mut self, points_in_robot: &[Point2<f64>], world_from_robot: Pose2) {
        self.keyframes.push(Keyframe {
            world_from_robot,
            scan: IcpTarget::new(points_in_robot, &self.params.icp),
        });
    }

    /// The keyframes' poses after the graph of their matches is optimised.
    pub fn refine(&self) -> Refined {
        let mut graph = PoseGraph::new();
        for k in &self.keyframes {
            graph.add_node(k.world_from_robot);
        }
        let front_end_information = Matrix3::from_diagonal(&nalgebra::Vector3::new(
            FRONT_END_SIGMA_M.powi(-2),
            FRONT_END_SIGMA_M.powi(-2),
            FRONT_END_SIGMA_RAD.powi(-2),
        ));
        let (mut matches, mut rejected) = (0, 0);
        for to in 1..self.keyframes.len() {
            graph.add_constraint(Constraint {
                from: to - 1,
                to,
                from_from_to: self.relative(to - 1, to),
                information: front_end_information,
                is_loop: false,
            });
            for from in self.partners(to) {
                match self.matched(from, to) {
                    Some(constraint) => {
                        graph.add_constraint(constraint);
                        matches += 1;
                    }
                    None => rejected += 1,
                }
            }
        }
        graph.optimize(GRAPH_ITERATIONS);
        Refined {
            world_from_robot: graph.nodes().to_vec(),
            matches,
            rejected,
        }
    }

    fn relative(&self, from: usize, to: usize) -> Pose2 {
        self.keyframes[from].world_from_robot.inverse() * self.keyframes[to].world_from_robot
    }

    /// The keyframes `to` is matched against: the [`KeyframeParams::sequential`] before it, and
    /// the nearest older ones within [`KeyframeParams::nearby_m`].
    fn partners(&self, to: usize) -> Vec<usize> {
        let first_sequential = to.saturating_sub(self.params.sequential);
        let mut partners: Vec<usize> = (first_sequential..to).collect();
        let here = self.keyframes[to].world_from_robot.translation.vector;
        let mut nearby: Vec<(f64, usize)> = (0..first_sequential)
            .map(|i| {
                let there = self.keyframes[i].world_from_robot.translation.vector;
                ((there - here).norm(), i)
            })
            .filter(|&(d, _)| d <= self.params.nearby_m)
            .collect();
        nearby.sort_by(|a, b| a.0.total_cmp(&b.0));
        partners.extend(nearby.iter().take(self.params.nearby).map(|&(_, i)| i));
        partners
    }

    /// The ICP match of keyframe `to` onto `from` as a constraint, `None` when it is not one to
    /// trust (little overlap, or far from the front end's).
    fn matched(&self, from: usize, to: usize) -> Option<Constraint> {
        let p = &self.params;
        let start = self.relative(from, to);
        let source = &self.keyframes[to].scan;
        let found = align(&self.keyframes[from].scan, source, start, &p.icp)?;
        let correction = start.inverse() * found.target_from_source;
        let overlap = found.inliers as f64 / source.with_normals().max(1) as f64;
        if overlap < p.min_overlap
            || correction.translation.vector.norm() > p.max_correction_m
            || correction.rotation.angle().abs() > p.max_correction_rad
        {
            return None;
        }
        let sigma = found.rms_m.max(MIN_RESIDUAL_SIGMA_M);
        // The Hessian is in the target's frame; the constraint's error is in the measurement's.
        let r = found
            .target_from_source
            .rotation
            .to_rotation_matrix()
            .into_inner();
        let mut rotate = Matrix3::identity();
        rotate.fixed_view_mut::<2, 2>(0, 0).copy_from(&r);
        let information = rotate.transpose() * found.hessian * rotate / sigma.powi(2);
        Some(Constraint {
            from,
            to,
            from_from_to: found.target_from_source,
            information,
            is_loop: to - from > p.sequential,
        })
    }
}
