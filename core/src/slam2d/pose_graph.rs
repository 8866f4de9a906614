//! A 2D pose graph and its least-squares solution: the back end of the loop-closing SLAM.
//!
//! Owns the nodes (`world_from_robot` of each keyframe scan), the relative-pose constraints
//! between them (`from_from_to`, measured by scan matching, with an information matrix in the
//! `from` frame) and Gauss-Newton over all poses at once (Grisetti et al. 2010, "A tutorial on
//! graph-based SLAM", 2D case). Loop constraints get a Cauchy kernel (reweighted each
//! iteration), so that a false match far off the rest barely pulls; with [`Robust::All`] the
//! sequential ones too, so that a broken match gives way to the loops that contradict it. The
//! normal equations are sparse (3 x 3 blocks per constraint); they are solved by conjugate
//! gradients, matrix-free, so nothing dense of the graph's size is ever built. The preconditioner is the scan chain's own system, exact: the
//! constraints between consecutive nodes make a block tridiagonal matrix, solved in O(n)
//! ([`ChainPreconditioner`]), so conjugate gradients only has to resolve what the loops add (a
//! block-Jacobi preconditioner needed about as many iterations as there are nodes on a long
//! chain). Node 0 is held fixed.
//! Does not own where constraints come from ([`super::GraphSlam`], [`super::keyframes`]).

use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};

use crate::types::Pose2;

/// One measured relative pose: node `to` seen from node `from`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Constraint {
    pub from: usize,
    pub to: usize,
    /// The measurement `from_from_to`.
    pub from_from_to: Pose2,
    /// Information (inverse covariance) of the error `(x, y, yaw)` in the measurement's frame.
    pub information: Matrix3<f64>,
    /// Whether the constraint closes a loop (robust kernel) or follows the scan sequence
    /// (robust only with [`Robust::All`]).
    pub is_loop: bool,
}

/// Which constraints the Cauchy kernel weighs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Robust {
    /// The loops only: the sequence's constraints are trusted.
    #[default]
    Loops,
    /// Every constraint. For a front end that can break: a scan matched a metre or two off
    /// (along a corridor, or turned the wrong way after a turn) ties its node to the last one
    /// by a constraint as tight as a right match, and the loops that later see the place right
    /// cannot move it while the chain counts in full. intel from its first scan: 0.31 m ATE
    /// with the loops alone robust, 0.13 m with all.
    All,
}

/// The scale of the Cauchy kernel, in standard deviations: a constraint 3 sigma off counts
/// half, one 30 sigma off (a false match) about 1 %, so that it cannot drag the graph.
const CAUCHY_SIGMA: f64 = 3.0;

#[derive(Debug, Clone, Default)]
pub struct PoseGraph {
    nodes: Vec<Pose2>,
    constraints: Vec<Constraint>,
    robust: Robust,
}

/// What one optimisation did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Optimized {
    pub iterations: usize,
    /// Sum of the (robust) squared errors before and after.
    pub cost_before: f64,
    pub cost_after: f64,
}

impl PoseGraph {
    pub fn new() -> Self {
        Self::default()
    }

    /// An empty graph whose kernel weighs `robust`.
    pub fn with_robust(robust: Robust) -> Self {
        Self {
            robust,
            ..Self::default()
        }
    }

    /// Whether the kernel weighs `c`.
    fn is_robust(&self, c: &Constraint) -> bool {
        c.is_loop || self.robust == Robust::All
    }

    /// Adds a node at its initial estimate and returns its index.
    pub fn add_node(&mut self, world_from_robot: Pose2) -> usize {
        self.nodes.push(world_from_robot);
        self.nodes.len() - 1
    }

    /// Adds a constraint between existing nodes; one naming a missing node is ignored.
    pub fn add_constraint(&mut self, constraint: Constraint) {
        if constraint.from < self.nodes.len() && constraint.to < self.nodes.len() {
            self.constraints.push(constraint);
        }
    }

    pub fn nodes(&self) -> &[Pose2] {
        &self.nodes
    }

    pub fn constraints(&self) -> &[Constraint] {
        &self.constraints
    }

    /// The error `t2v(Z^-1 (X_from^-1 X_to))` of a constraint and its Jacobians with respect to
    /// `(x, y, yaw)` of `from` and of `to`.
    fn linearize(&self, c: &Constraint) -> (Vector3<f64>, Matrix3<f64>, Matrix3<f64>) {
        let (a, b) = (&self.nodes[c.from], &self.nodes[c.to]);
        let (ta, tb) = (a.translation.vector, b.translation.vector);
        let ra = a.rotation.to_rotation_matrix().into_inner();
        let rz = c.from_from_to.rotation.to_rotation_matrix().into_inner();
        let theta_a = a.rotation.angle();
        let (s, co) = theta_a.sin_cos();
        let dra_t = Matrix2::new(-s, co, -co, -s); // d(R_a^T)/d(theta_a)
        let dt = tb - ta;
        let e_t = rz.transpose() * (ra.transpose() * dt - c.from_from_to.translation.vector);
        let e_yaw = wrap(b.rotation.angle() - theta_a - c.from_from_to.rotation.angle());
        let a_t = -(rz.transpose() * ra.transpose());
        let a_yaw: Vector2<f64> = rz.transpose() * dra_t * dt;
        let mut j_from = Matrix3::zeros();
        j_from.fixed_view_mut::<2, 2>(0, 0).copy_from(&a_t);
        j_from.fixed_view_mut::<2, 1>(0, 2).copy_from(&a_yaw);
        j_from[(2, 2)] = -1.0;
        let mut j_to = Matrix3::zeros();
        j_to.fixed_view_mut::<2, 2>(0, 0)
            .copy_from(&(rz.transpose() * ra.transpose()));
        j_to[(2, 2)] = 1.0;
        (Vector3::new(e_t.x, e_t.y, e_yaw), j_from, j_to)
    }

    /// The weight of a constraint with error `e`: 1, or Cauchy's `1 / (1 + chi^2 / c^2)` where
    /// the kernel weighs it ([`Self::is_robust`]).
    fn weight(&self, c: &Constraint, e: &Vector3<f64>) -> f64 {
        let chi2 = e.dot(&(c.information * e)).max(0.0);
        if self.is_robust(c) {
            1.0 / (1.0 + chi2 / CAUCHY_SIGMA.powi(2))
        } else {
            1.0
        }
    }

    fn cost(&self) -> f64 {
        self.constraints
            .iter()
            .map(|c| {
                let (e, _, _) = self.linearize(c);
                let chi2 = e.dot(&(c.information * e)).max(0.0);
                if self.is_robust(c) {
                    let c2 = CAUCHY_SIGMA.powi(2);
                    c2 * (1.0 + chi2 / c2).ln()
                } else {
                    chi2
                }
            })
            .sum()
    }

    /// Gauss-Newton (iteratively reweighted for the loops) for at most `iterations` steps, until
    /// the largest pose change is under a millimetre and 0.01 mrad.
    pub fn optimize(&mut self, iterations: usize) -> Optimized {
        let cost_before = self.cost();
        let mut done = 0;
        for _ in 0..iterations {
            done += 1;
            let Some(step) = self.solve_step() else {
                break;
            };
            let mut largest = 0.0f64;
            for (node, d) in self.nodes.iter_mut().zip(&step).skip(1) {
                let t = node.translation.vector + d.xy();
                *node = Pose2::new(t, node.rotation.angle() + d.z);
                largest = largest.max(d.xy().norm()).max(d.z.abs() * 100.0);
            }
            if largest < 1e-3 {
                break;
            }
        }
        Optimized {
            iterations: done,
            cost_before,
            cost_after: self.cost(),
        }
    }

    /// One Gauss-Newton step: solves `H dx = -b` by preconditioned conjugate gradients.
    fn solve_step(&self) -> Option<Vec<Vector3<f64>>> {
        let n = self.nodes.len();
        if n < 2 || self.constraints.is_empty() {
            return None;
        }
        // Each constraint's weighted Jacobian blocks, and the gradient and block diagonal.
        let mut blocks = Vec::with_capacity(self.constraints.len());
        let mut b = vec![Vector3::zeros(); n];
        let mut diagonal = vec![Matrix3::zeros(); n];
        // below[i]: the block H(i, i - 1) of the constraints between consecutive nodes.
        let mut below = vec![Matrix3::zeros(); n];
        for c in &self.constraints {
            let (e, ja, jb) = self.linearize(c);
            let omega = c.information * self.weight(c, &e);
            b[c.from] += ja.transpose() * omega * e;
            b[c.to] += jb.transpose() * omega * e;
            diagonal[c.from] += ja.transpose() * omega * ja;
            diagonal[c.to] += jb.transpose() * omega * jb;
            if c.to == c.from + 1 {
                below[c.to] += jb.transpose() * omega * ja;
            } else if c.from == c.to + 1 {
                below[c.from] += ja.transpose() * omega * jb;
            }
            blocks.push((c.from, c.to, ja, jb, omega));
        }
        // Node 0 is fixed: its row and column are the identity's.
        diagonal[0] = Matrix3::identity();
        below[1] = Matrix3::zeros();
        let preconditioner = ChainPreconditioner::new(&diagonal, below);
        let multiply = |x: &[Vector3<f64>], out: &mut [Vector3<f64>]| {
            out.iter_mut().for_each(|v| *v = Vector3::zeros());
            for (a, bn, ja, jb, omega) in &blocks {
                let r = omega * (ja * x[*a] + jb * x[*bn]);
                out[*a] += ja.transpose() * r;
                out[*bn] += jb.transpose() * r;
            }
            out[0] = Vector3::zeros(); // node 0 is fixed
        };
        let rhs: Vec<Vector3<f64>> = std::iter::once(Vector3::zeros())
            .chain(b.iter().skip(1).map(|v| -v))
            .collect();
        conjugate_gradients(
            &rhs,
            |r, z| preconditioner.solve(r, z),
            multiply,
            4 * n + 100,
        )
    }
}

/// The exact inverse of a symmetric block tridiagonal matrix (diagonal blocks `D_i`, blocks
/// `L_i = H(i, i - 1)` below them), by block LDL^T: `S_0 = D_0`,
/// `S_i = D_i - L_i S_{i-1}^-1 L_i^T`, then a forward and a backward sweep per solve.
struct ChainPreconditioner {
    s_inverse: Vec<Matrix3<f64>>,
    /// `L_i S_{i-1}^-1` (index 0 unused).
    gain: Vec<Matrix3<f64>>,
    below: Vec<Matrix3<f64>>,
}

impl ChainPreconditioner {
    fn new(diagonal: &[Matrix3<f64>], below: Vec<Matrix3<f64>>) -> Self {
        let n = diagonal.len();
        let mut s_inverse = Vec::with_capacity(n);
        let mut gain = vec![Matrix3::zeros(); n];
        for i in 0..n {
            let s = if i == 0 {
                diagonal[0]
            } else {
                gain[i] = below[i] * s_inverse[i - 1];
                diagonal[i] - gain[i] * below[i].transpose()
            };
            let s = s + Matrix3::identity() * 1e-9;
            s_inverse.push(s.try_inverse().unwrap_or_else(Matrix3::zeros));
        }
        Self {
            s_inverse,
            gain,
            below,
        }
    }

    /// `z = M^-1 r`.
    fn solve(&self, r: &[Vector3<f64>], z: &mut [Vector3<f64>]) {
        let n = r.len();
        if n == 0 {
            return;
        }
        z[0] = r[0];
        for i in 1..n {
            z[i] = r[i] - self.gain[i] * z[i - 1];
        }
        z[n - 1] = self.s_inverse[n - 1] * z[n - 1];
        for i in (0..n - 1).rev() {
            z[i] = self.s_inverse[i] * (z[i] - self.below[i + 1].transpose() * z[i + 1]);
        }
    }
}

/// Preconditioned conjugate gradients for `A x = rhs`, `A` given by `multiply`, `M^-1` by
/// `precondition`; stops when the residual falls under 1e-10 of its start.
fn conjugate_gradients(
    rhs: &[Vector3<f64>],
    precondition: impl Fn(&[Vector3<f64>], &mut [Vector3<f64>]),
    multiply: impl Fn(&[Vector3<f64>], &mut [Vector3<f64>]),
    max_iterations: usize,
) -> Option<Vec<Vector3<f64>>> {
    let n = rhs.len();
    let dot = |a: &[Vector3<f64>], b: &[Vector3<f64>]| -> f64 {
        a.iter().zip(b).map(|(x, y)| x.dot(y)).sum()
    };
    let mut x = vec![Vector3::zeros(); n];
    let mut r = rhs.to_vec();
    let mut z = vec![Vector3::zeros(); n];
    precondition(&r, &mut z);
    let mut p = z.clone();
    let mut ap = vec![Vector3::zeros(); n];
    let mut rz = dot(&r, &z);
    let start = dot(&r, &r).sqrt();
    if !start.is_finite() {
        return None;
    }
    if start == 0.0 {
        return Some(x);
    }
    for _ in 0..max_iterations {
        multiply(&p, &mut ap);
        let pap = dot(&p, &ap);
        if pap <= 0.0 || !pap.is_finite() {
            break;
        }
        let alpha = rz / pap;
        for i in 0..n {
            x[i] += p[i] * alpha;
            r[i] -= ap[i] * alpha;
        }
        if dot(&r, &r).sqrt() < 1e-10 * start {
            break;
        }
        precondition(&r, &mut z);
        let rz_next = dot(&r, &z);
        let beta = rz_next / rz;
        rz = rz_next;
        for i in 0..n {
            p[i] = z[i] + p[i] * beta;
        }
    }
    x.iter()
        .all(|v| v.iter().all(|c| c.is_finite()))
        .then_some(x)
}

/// An angle in (-pi, pi].
pub fn wrap(angle_rad: f64) -> f64 {
    let a = (angle_rad + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU);
    a - std::f64::consts::PI
}

#[cfg(test)]
mod tests {
    use super::*;

    fn odometry(from: usize, to: usize, z: Pose2, is_loop: bool) -> Constraint {
        Constraint {
            from,
            to,
            from_from_to: z,
            information: Matrix3::from_diagonal(&Vector3::new(100.0, 100.0, 400.0)),
            is_loop,
        }
    }

    /// A square loop walked with a yaw bias: the loop constraint pulls the end back to the start.
    #[test]
    fn a_loop_constraint_closes_a_drifted_square() {
        let mut graph = PoseGraph::new();
        let mut truth = vec![Pose2::identity()];
        let step = |k: usize| {
            if k % 5 == 4 {
                Pose2::new(Vector2::new(1.0, 0.0), std::f64::consts::FRAC_PI_2)
            } else {
                Pose2::new(Vector2::new(1.0, 0.0), 0.0)
            }
        };
        for k in 0..20 {
            truth.push(truth[k] * step(k));
        }
        let mut estimate = Pose2::identity();
        graph.add_node(estimate);
        for k in 0..20 {
            let biased = step(k) * Pose2::new(Vector2::zeros(), 0.02);
            estimate *= biased;
            graph.add_node(estimate);
            graph.add_constraint(odometry(k, k + 1, biased, false));
        }
        let drift = (graph.nodes()[20].translation.vector - truth[20].translation.vector).norm();
        assert!(drift > 0.5, "the test needs drift, got {drift}");
        graph.add_constraint(odometry(0, 20, truth[0].inverse() * truth[20], true));
        let result = graph.optimize(10);
        assert!(result.cost_after < result.cost_before);
        for (node, t) in graph.nodes().iter().zip(&truth) {
            let err = (node.translation.vector - t.translation.vector).norm();
            assert!(err < 0.35, "{err}");
        }
        let end = (graph.nodes()[20].translation.vector - truth[20].translation.vector).norm();
        assert!(end < 0.1, "end {end} (drift was {drift})");
    }

    /// One wrong loop among right ones: the Cauchy kernel keeps the graph near the truth.
    #[test]
    fn a_false_loop_bends_the_graph_less_than_the_true_ones() {
        let mut graph = PoseGraph::new();
        for k in 0..=10 {
            graph.add_node(Pose2::new(Vector2::new(k as f64, 0.0), 0.0));
        }
        let one = Pose2::new(Vector2::new(1.0, 0.0), 0.0);
        for k in 0..10 {
            graph.add_constraint(odometry(k, k + 1, one, false));
        }
        for k in 0..8 {
            let z = Pose2::new(Vector2::new(2.0, 0.0), 0.0);
            graph.add_constraint(odometry(k, k + 2, z, true));
        }
        graph.add_constraint(odometry(
            0,
            10,
            Pose2::new(Vector2::new(5.0, 3.0), 1.0),
            true,
        ));
        graph.optimize(20);
        let end = graph.nodes()[10];
        assert!((end.translation.vector - Vector2::new(10.0, 0.0)).norm() < 1.0);
        assert!(end.rotation.angle().abs() < 0.1);
    }

    /// A corridor walked in 1 m steps whose front end slid 2 m at one scan (step 15 measured
    /// as 3 m, as tight as the rest), and loops that see every node against the one six back
    /// right: with the loops alone robust much of the slide stays, the loops that contradict it
    /// weighed down; with every constraint robust the one broken match gives way.
    fn slid_corridor(robust: Robust) -> Vec<f64> {
        let mut graph = PoseGraph::with_robust(robust);
        let step = |k: usize| Pose2::new(Vector2::new(if k == 15 { 3.0 } else { 1.0 }, 0.0), 0.0);
        let mut estimate = Pose2::identity();
        graph.add_node(estimate);
        for k in 0..30 {
            estimate *= step(k);
            graph.add_node(estimate);
            graph.add_constraint(odometry(k, k + 1, step(k), false));
        }
        for k in 0..24 {
            let z = Pose2::new(Vector2::new(6.0, 0.0), 0.0);
            graph.add_constraint(odometry(k, k + 6, z, true));
        }
        graph.optimize(50);
        graph
            .nodes()
            .iter()
            .enumerate()
            .map(|(k, node)| (node.translation.vector - Vector2::new(k as f64, 0.0)).norm())
            .collect()
    }

    #[test]
    fn a_broken_match_gives_way_to_the_loops_only_when_every_constraint_is_robust() {
        let worst = |errors: Vec<f64>| errors.into_iter().fold(0.0f64, f64::max);
        let loops_only = worst(slid_corridor(Robust::Loops));
        // 0.73 m of the 2 m stay: the loops that contradict the slide count for little.
        assert!(loops_only > 0.5, "the slide stays: {loops_only} m");
        let all = worst(slid_corridor(Robust::All));
        assert!(
            all < 0.1,
            "every node back in place: {all} m (loops alone robust: {loops_only} m)"
        );
    }

    /// The preconditioner inverts a block tridiagonal matrix exactly.
    #[test]
    fn the_chain_preconditioner_solves_its_tridiagonal_system() {
        let n = 6;
        let block =
            |i: usize, k: f64| Matrix3::from_fn(|r, c| ((i * 7 + r * 3 + c) as f64 * k).sin());
        let below: Vec<Matrix3<f64>> = (0..n)
            .map(|i| {
                if i == 0 {
                    Matrix3::zeros()
                } else {
                    block(i, 0.7)
                }
            })
            .collect();
        // Diagonally dominant, so the matrix is positive definite.
        let diagonal: Vec<Matrix3<f64>> = (0..n)
            .map(|i| {
                let b = block(i, 1.3);
                b * b.transpose() + Matrix3::identity() * 8.0
            })
            .collect();
        let r: Vec<Vector3<f64>> = (0..n)
            .map(|i| Vector3::new(i as f64, 1.0 - i as f64, 0.5))
            .collect();
        let mut z = vec![Vector3::zeros(); n];
        ChainPreconditioner::new(&diagonal, below.clone()).solve(&r, &mut z);
        for i in 0..n {
            let mut hz = diagonal[i] * z[i];
            if i > 0 {
                hz += below[i] * z[i - 1];
            }
            if i + 1 < n {
                hz += below[i + 1].transpose() * z[i + 1];
            }
            assert!((hz - r[i]).norm() < 1e-9, "row {i}: {hz} against {}", r[i]);
        }
    }

    #[test]
    fn a_graph_without_constraints_stays_put() {
        let mut graph = PoseGraph::new();
        graph.add_node(Pose2::identity());
        graph.add_node(Pose2::new(Vector2::new(1.0, 2.0), 0.3));
        graph.add_constraint(odometry(0, 7, Pose2::identity(), false));
        assert!(graph.constraints().is_empty());
        graph.optimize(5);
        assert_eq!(graph.nodes()[1], Pose2::new(Vector2::new(1.0, 2.0), 0.3));
    }
}
