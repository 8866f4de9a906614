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
pub fn match_scan(
    grid: &LogOddsGrid,
    points_in_robot: &[Point2<f64>],
    start: Pose2,
    iterations: usize,
) -> Pose2 {
    let mut xi = Vector3::new(
        start.translation.x,
        start.translation.y,
        start.rotation.angle(),
    );
    for _ in 0..iterations {
        let Some(step) = step(grid, points_in_robot, &xi) else {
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
) -> Option<Vector3<f64>> {
    let (sin, cos) = xi.z.sin_cos();
    let mut h = Matrix3::zeros();
    let mut b = Vector3::zeros();
    for p in points_in_robot {
        // Eq. 3: S_i(xi) = R(psi) s_i + (p_x, p_y).
        let s = Point2::new(cos * p.x - sin * p.y + xi.x, sin * p.x + cos * p.y + xi.y);
        let (m, grad) = value_and_gradient(grid, s);
        // dS/dpsi = (-sin x - cos y, cos x - sin y).
        let ds_dpsi = Vector2::new(-sin * p.x - cos * p.y, cos * p.x - sin * p.y);
        let g = Vector3::new(grad.x, grad.y, grad.dot(&ds_dpsi));
        h += g * g.transpose();
        b += g * (1.0 - m);
    }
    // A small damping keeps H invertible in a corridor (no gradient along it).
    let damping = 1e-9 * (h.trace() + 1e-9);
    let mut step = (h + Matrix3::identity() * damping).try_inverse()? * b;
    step.z = step.z.clamp(-MAX_YAW_STEP_RAD, MAX_YAW_STEP_RAD);
    step.iter().all(|v| v.is_finite()).then_some(step)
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
