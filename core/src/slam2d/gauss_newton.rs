//! Scan-to-map matching on one map level by Gauss-Newton (seed 1, Eq. 2-5).
//!
//! Owns the minimisation of `sum_i [1 - M(S_i(xi))]^2` (Eq. 2) over `xi = (p_x, p_y, psi)`
//! (Eq. 1), with `S_i(xi)` the scan endpoint in the world (Eq. 3), the step
//! `dxi = H^-1 sum_i [∇M dS_i/dxi]^T [1 - M(S_i(xi))]` (Eq. 4) and the Gauss-Newton Hessian
//! `H = sum_i [∇M dS_i/dxi]^T [∇M dS_i/dxi]` (Eq. 5). Does not own the choice of level or start
//! ([`super::HectorSlam`]).

use nalgebra::{Matrix3, Point2, Vector2, Vector3};

use super::bilinear::value_and_gradient;
use super::grid::LogOddsGrid;
use crate::types::Pose2;

/// The largest yaw step of one iteration (hector's clamp): beyond it the linearisation of
/// `dS/dpsi` is poor and the step overshoots.
const MAX_YAW_STEP_RAD: f64 = 0.2;

/// Runs `iterations` Gauss-Newton steps from `start` and returns the refined `world_from_robot`.
/// A Gaussian prior on the pose: `weight * |xi - xi_prior|^2` is added to Eq. 2 (metres and
/// radians alike). Weak, it decides only where the map does not: along a featureless corridor.
/// (Without the yaw term, freiburg-101's ATE grew from 0.08 to 0.36 m.)
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PosePrior {
    pub world_from_robot: Pose2,
    pub weight: f64,
}

impl PosePrior {
    /// `xi_prior - xi`, yaw wrapped to (-pi, pi].
    fn residual(&self, xi: &Vector3<f64>) -> Vector3<f64> {
        let p = &self.world_from_robot;
        let yaw = (p.rotation.angle() - xi.z + std::f64::consts::PI)
            .rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        Vector3::new(p.translation.x - xi.x, p.translation.y - xi.y, yaw)
    }
}

pub fn match_scan(
    grid: &LogOddsGrid,
    points_in_robot: &[Point2<f64>],
    start: Pose2,
    iterations: usize,
    prior: Option<&PosePrior>,
) -> Pose2 {
    let mut xi = Vector3::new(
        start.translation.x,
        start.translation.y,
        start.rotation.angle(),
    );
    for _ in 0..iterations {
        let Some(step) = step(grid, points_in_robot, &xi, prior) else {
            break;
        };
        xi += step;
        if step.xy().norm() < 1e-5 && step.z.abs() < 1e-5 {
            break;
        }
    }
    Pose2::new(Vector2::new(xi.x, xi.y), xi.z)
}

/// One Gauss-Newton step `dxi` (Eq. 4-5), `None` where `H` is singular (no map structure seen).
fn step(
    grid: &LogOddsGrid,
    points_in_robot: &[Point2<f64>],
    xi: &Vector3<f64>,
    prior: Option<&PosePrior>,
) -> Option<Vector3<f64>> {
    let (sin, cos) = xi.z.sin_cos();
    // H's six distinct entries (it is symmetric) and b, summed point by point.
    let [mut h_xx, mut h_xy, mut h_xt, mut h_yy, mut h_yt, mut h_tt] = [0.0; 6];
    let mut b = Vector3::zeros();
    for p in points_in_robot {
        // Eq. 3: S_i(xi) = R(psi) s_i + (p_x, p_y).
        let s = Point2::new(cos * p.x - sin * p.y + xi.x, sin * p.x + cos * p.y + xi.y);
        let (m, grad) = value_and_gradient(grid, s);
        // dS/dpsi = (-sin x - cos y, cos x - sin y).
        let ds_dpsi = Vector2::new(-sin * p.x - cos * p.y, cos * p.x - sin * p.y);
        let g = Vector3::new(grad.x, grad.y, grad.dot(&ds_dpsi));
        h_xx += g.x * g.x;
        h_xy += g.x * g.y;
        h_xt += g.x * g.z;
        h_yy += g.y * g.y;
        h_yt += g.y * g.z;
        h_tt += g.z * g.z;
        b += g * (1.0 - m);
    }
    #[rustfmt::skip]
    let mut h = Matrix3::new(
        h_xx, h_xy, h_xt,
        h_xy, h_yy, h_yt,
        h_xt, h_yt, h_tt,
    );
    if let Some(prior) = prior {
        h += Matrix3::identity() * prior.weight;
        b += prior.residual(xi) * prior.weight;
    }
    // A small damping keeps H invertible in a corridor (no gradient along it).
    let damping = 1e-9 * (h.trace() + 1e-9);
    let mut step = (h + Matrix3::identity() * damping).try_inverse()? * b;
    step.z = step.z.clamp(-MAX_YAW_STEP_RAD, MAX_YAW_STEP_RAD);
    step.iter().all(|v| v.is_finite()).then_some(step)
}

/// The Gauss-Newton Hessian `H` (Eq. 5) at a pose: how sharply the map pins each direction of
/// `(x, y, yaw)` (small along a corridor). The information of the match, up to a scale.
pub fn hessian(
    grid: &LogOddsGrid,
    points_in_robot: &[Point2<f64>],
    world_from_robot: &Pose2,
) -> Matrix3<f64> {
    let (sin, cos) = world_from_robot.rotation.angle().sin_cos();
    let mut h = Matrix3::zeros();
    for p in points_in_robot {
        let (_, grad) = value_and_gradient(grid, world_from_robot * p);
        let ds_dpsi = Vector2::new(-sin * p.x - cos * p.y, cos * p.x - sin * p.y);
        let g = Vector3::new(grad.x, grad.y, grad.dot(&ds_dpsi));
        h += g * g.transpose();
    }
    h
}

/// The mean map value `M` at the scan's endpoints: 1 where every endpoint lies on an occupied
/// cell. Compares match candidates.
pub fn score(grid: &LogOddsGrid, points_in_robot: &[Point2<f64>], world_from_robot: &Pose2) -> f64 {
    if points_in_robot.is_empty() {
        return 0.0;
    }
    let sum: f64 = points_in_robot
        .iter()
        .map(|p| value_and_gradient(grid, world_from_robot * p).0)
        .sum();
    sum / points_in_robot.len() as f64
}

/// Eq. 2 with the prior: `sum_i [1 - M(S_i(xi))]^2 + weight |xi - xi_prior|^2`. Lower is better;
/// compares match candidates.
pub fn cost(
    grid: &LogOddsGrid,
    points_in_robot: &[Point2<f64>],
    world_from_robot: &Pose2,
    prior: Option<&PosePrior>,
) -> f64 {
    let misfit: f64 = points_in_robot
        .iter()
        .map(|p| (1.0 - value_and_gradient(grid, world_from_robot * p).0).powi(2))
        .sum();
    let xi = Vector3::new(
        world_from_robot.translation.x,
        world_from_robot.translation.y,
        world_from_robot.rotation.angle(),
    );
    misfit + prior.map_or(0.0, |p| p.weight * p.residual(&xi).norm_squared())
}
