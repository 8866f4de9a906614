//! Point-to-line ICP between two 2D point sets (scans in their robot frames).
//!
//! Owns the target's line normals (from its nearest neighbours) and the robust Gauss-Newton
//! alignment of a source onto it. Does not own which scans are aligned ([`super::keyframes`]).
//! Unlike a match against a log-odds grid, the points are compared as they were measured, so
//! range noise spreads the match but does not shift it.

use std::num::NonZero;

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::{Matrix2, Matrix3, Point2, Vector2, Vector3};

use crate::types::Pose2;

/// The few parameters of [`align`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IcpParams {
    /// A source point farther than this from every target point has no partner (the start is
    /// within a few centimetres, from the scan matcher).
    pub max_correspondence_m: f64,
    /// Scale of the Geman-McClure kernel: residuals well past it (another surface) weigh
    /// little. 5 cm: a few sigma of a 1 % range noise at a few metres.
    pub kernel_m: f64,
    pub iterations: usize,
    /// A target point's line is fitted to its neighbours within this radius.
    pub normal_radius_m: f64,
}

impl Default for IcpParams {
    fn default() -> Self {
        Self {
            max_correspondence_m: 0.3,
            kernel_m: 0.05,
            iterations: 30,
            normal_radius_m: 0.3,
        }
    }
}

/// Neighbours a target point's line is fitted to (itself included).
const NORMAL_NEIGHBOURS: usize = 7;
/// A neighbourhood is a line when its spread across is at most this fraction of its spread
/// along (eigenvalues); a corner or a cluster of clutter gives no normal.
const MAX_FLATNESS: f64 = 0.1;

/// A target point set with its k-d tree and each point's line normal (`None` where its
/// neighbourhood is no line).
pub struct IcpTarget {
    points: Vec<Point2<f64>>,
    normals: Vec<Option<Vector2<f64>>>,
    tree: ImmutableKdTree<f64, 2>,
}

impl IcpTarget {
    pub fn new(points: &[Point2<f64>], params: &IcpParams) -> Self {
        let coords: Vec<[f64; 2]> = points.iter().map(|p| [p.x, p.y]).collect();
        let tree: ImmutableKdTree<f64, 2> = ImmutableKdTree::new_from_slice(&coords);
        let k = NonZero::new(NORMAL_NEIGHBOURS).unwrap_or(NonZero::<usize>::MIN);
        let radius2 = params.normal_radius_m.powi(2);
        let normals = points
            .iter()
            .map(|p| {
                let near =
                    tree.nearest_n_within::<SquaredEuclidean>(&[p.x, p.y], radius2, k, false);
                let neighbours: Vec<Point2<f64>> =
                    near.iter().map(|n| points[n.item as usize]).collect();
                // Facing the robot frame's origin (near the sensor), so that the two faces of a wall
                // differ.
                line_normal(&neighbours).map(|n| if n.dot(&p.coords) > 0.0 { -n } else { n })
            })
            .collect();
        Self {
            points: points.to_vec(),
            normals,
            tree,
        }
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Points whose neighbourhood is a line: those that can find a partner.
    pub fn with_normals(&self) -> usize {
        self.normals.iter().filter(|n| n.is_some()).count()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}

/// The normal of the line through `points`, `None` for fewer than three or no line.
fn line_normal(points: &[Point2<f64>]) -> Option<Vector2<f64>> {
    if points.len() < 3 {
        return None;
    }
    let n = points.len() as f64;
    let mean = points.iter().map(|p| p.coords).sum::<Vector2<f64>>() / n;
    let cov = points
        .iter()
        .map(|p| (p.coords - mean) * (p.coords - mean).transpose())
        .sum::<Matrix2<f64>>()
        / n;
    let eigen = cov.symmetric_eigen();
    let (small, large) = if eigen.eigenvalues[0] <= eigen.eigenvalues[1] {
        (0, 1)
    } else {
        (1, 0)
    };
    (eigen.eigenvalues[large] > 0.0
        && eigen.eigenvalues[small] <= MAX_FLATNESS * eigen.eigenvalues[large])
        .then(|| eigen.eigenvectors.column(small).into_owned())
}

/// The result of [`align`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IcpMatch {
    pub target_from_source: Pose2,
    /// Source points with a partner at the end.
    pub inliers: usize,
    /// The Gauss-Newton Hessian at the end (robust weights, sum over the inliers of J^T J):
    /// how well each direction of `(x, y, yaw)` is pinned; divided by the residual's variance
    /// it is an information.
    pub hessian: Matrix3<f64>,
    /// Root mean square of the inliers' point-to-line residuals.
    pub rms_m: f64,
}

/// Partners whose normals (each facing its own sensor) differ by more than this are the two
/// faces of a wall, or a wall and clutter: cos 45 deg.
const MIN_NORMAL_COS: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// Aligns `source` onto `target` from `start` (`target_from_source`) by point-to-line
/// Gauss-Newton with a Geman-McClure kernel. Source points without a normal, and partners
/// whose normals disagree, are left out. A direction no normal pins (along a corridor) keeps
/// the start's value and shows as nil in the Hessian. `None` when fewer than three points find
/// a partner, or the Hessian cannot be inverted, or the step is not finite.
pub fn align(
    target: &IcpTarget,
    source: &IcpTarget,
    start: Pose2,
    params: &IcpParams,
) -> Option<IcpMatch> {
    let mut xi = Vector3::new(
        start.translation.x,
        start.translation.y,
        start.rotation.angle(),
    );
    let max2 = params.max_correspondence_m.powi(2);
    let k2 = params.kernel_m.powi(2);
    let mut last = None;
    for _ in 0..params.iterations.max(1) {
        let (sin, cos) = xi.z.sin_cos();
        let mut h = Matrix3::zeros();
        let mut b = Vector3::zeros();
        let (mut inliers, mut sum2) = (0usize, 0.0);
        for (p, source_normal) in source.points.iter().zip(&source.normals) {
            let Some(source_normal) = source_normal else {
                continue;
            };
            let s = Point2::new(cos * p.x - sin * p.y + xi.x, sin * p.x + cos * p.y + xi.y);
            let nearest = target.tree.nearest_one::<SquaredEuclidean>(&[s.x, s.y]);
            if nearest.distance > max2 {
                continue;
            }
            let i = nearest.item as usize;
            let Some(n) = target.normals[i] else {
                continue;
            };
            let turned = Vector2::new(
                cos * source_normal.x - sin * source_normal.y,
                sin * source_normal.x + cos * source_normal.y,
            );
            if turned.dot(&n) < MIN_NORMAL_COS {
                continue;
            }
            let r = n.dot(&(s - target.points[i]));
            let ds_dpsi = Vector2::new(-sin * p.x - cos * p.y, cos * p.x - sin * p.y);
            let j = Vector3::new(n.x, n.y, n.dot(&ds_dpsi));
            let w = k2 * k2 / (k2 + r * r).powi(2);
            h += j * j.transpose() * w;
            b += j * (w * r);
            inliers += 1;
            sum2 += r * r;
        }
        if inliers < 3 {
            return None;
        }
        // A small damping keeps H invertible along a corridor (no normal along it); the step
        // there is then nil.
        let damping = Matrix3::identity() * (1e-9 * (h.trace() + 1e-9));
        let step = -((h + damping).try_inverse()? * b);
        if !step.iter().all(|v| v.is_finite()) {
            return None;
        }
        xi += step;
        last = Some((h, inliers, (sum2 / inliers as f64).sqrt()));
        if step.xy().norm() < 1e-6 && step.z.abs() < 1e-6 {
            break;
        }
    }
    let (hessian, inliers, rms_m) = last?;
    Some(IcpMatch {
        target_from_source: Pose2::new(Vector2::new(xi.x, xi.y), xi.z),
        inliers,
        hessian,
        rms_m,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A wall 1 m from the sensor, along x, as seen from the sensor at the origin: a point every
    /// 2 cm from x = -2 to 2 m at `y_m`.
    fn wall(y_m: f64) -> Vec<Point2<f64>> {
        (0..=200)
            .map(|i| Point2::new(-2.0 + 0.02 * i as f64, y_m))
            .collect()
    }

    #[test]
    fn a_wall_seen_from_one_side_is_matched_across_it() {
        let params = IcpParams::default();
        let target = IcpTarget::new(&[wall(-1.0), vec![Point2::new(2.0, 0.0)]].concat(), &params);
        let source = IcpTarget::new(&wall(-1.0), &params);
        // Only y is pinned by one wall; a start 4 cm off across it comes back.
        let start = Pose2::new(Vector2::new(0.0, 0.04), 0.0);
        let Some(found) = align(&target, &source, start, &params) else {
            panic!("no match");
        };
        assert!(found.target_from_source.translation.y.abs() < 1e-6);
        assert_eq!(found.inliers, source.with_normals());
    }

    /// A 12 cm wall seen from both sides: a scan of its far face, placed 2 cm from its near face,
    /// finds no partner there (the normals face opposite ways), so it is not pulled onto it.
    #[test]
    fn the_two_faces_of_a_wall_are_not_partners() {
        let params = IcpParams::default();
        let target = IcpTarget::new(&wall(-1.0), &params);
        // The source's sensor stands on the other side: its face lies 1 m above it.
        let source = IcpTarget::new(&wall(1.0), &params);
        let start = Pose2::new(Vector2::new(0.0, -2.02), 0.0);
        assert!(align(&target, &source, start, &params).is_none());
    }

    #[test]
    fn a_corner_and_a_lone_point_have_no_normal() {
        let p = Point2::new;
        let corner = [
            p(0.0, 0.0),
            p(0.1, 0.0),
            p(0.2, 0.0),
            p(0.0, 0.1),
            p(0.0, 0.2),
        ];
        assert!(line_normal(&corner).is_none());
        assert!(line_normal(&[p(0.0, 0.0), p(0.1, 0.0)]).is_none());
        let line = [p(0.0, 0.0), p(0.1, 0.001), p(0.2, 0.0), p(0.3, 0.001)];
        let n = line_normal(&line).expect("a line");
        assert!(n.y.abs() > 0.999);
    }
}
