//! The order in which the robot visits its pending scan points.
//!
//! Owns the obstacle-aware [`DistanceMatrix`] (one Dijkstra search per point on the
//! [`super::CostField`], each stopping once it has settled every point after it; the length of
//! each cheapest path, so the matrix is what the robot walks), seed 0's nearest-first order
//! ([`nearest_first`]: the closest unvisited point by path from where the robot stands, next)
//! and the better one ([`plan_tour`]: nearest neighbour, then 2-opt and or-opt moves until none
//! shortens the tour). Tours are open: they start at the robot and end at the last point. Every
//! step is deterministic (first improving move in a fixed scan order). Does not own what the
//! points are ([`super::scan_points`]) or the paths between them ([`super::astar`]).

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use nalgebra::Point2;

use super::astar::{Key, ordered, standing_cell};
use super::{CostField, PlanError};

/// Improvements smaller than this (metres) are rounding, not improvements.
const MIN_GAIN_M: f64 = 1e-9;

/// Path lengths between the robot (node 0) and the points (nodes 1..=n), metres; infinite where
/// no path joins two nodes. Symmetric.
#[derive(Debug, Clone, PartialEq)]
pub struct DistanceMatrix {
    nodes: usize,
    length_m: Vec<f64>,
}

impl DistanceMatrix {
    /// A matrix from given lengths (row-major, `nodes` x `nodes`, node 0 the start); for tests
    /// and callers that measure distances their own way. None when the sizes disagree.
    pub fn from_lengths(nodes: usize, length_m: Vec<f64>) -> Option<DistanceMatrix> {
        (length_m.len() == nodes * nodes).then_some(DistanceMatrix { nodes, length_m })
    }

    /// Number of nodes, the robot included.
    pub fn nodes(&self) -> usize {
        self.nodes
    }

    /// Path length from node `a` to node `b` (0 is the robot, `i + 1` the point `i`).
    #[inline]
    pub fn get(&self, a: usize, b: usize) -> f64 {
        self.length_m[a * self.nodes + b]
    }

    /// The matrix of the first `nodes` nodes (the robot and the points before the others).
    pub fn leading(&self, nodes: usize) -> DistanceMatrix {
        let nodes = nodes.min(self.nodes);
        let mut length_m = Vec::with_capacity(nodes * nodes);
        for a in 0..nodes {
            length_m.extend((0..nodes).map(|b| self.get(a, b)));
        }
        DistanceMatrix { nodes, length_m }
    }

    /// Length of the open tour from the robot through `order` (point indices).
    pub fn tour_length_m(&self, order: &[usize]) -> f64 {
        let mut at = 0;
        let mut sum = 0.0;
        for &p in order {
            sum += self.get(at, p + 1);
            at = p + 1;
        }
        sum
    }
}

/// The obstacle-aware matrix between `start_in_map` and `points_in_map`. A point where the robot
/// cannot stand, or that no path reaches, is infinitely far. Error: the robot itself cannot
/// stand where it is.
pub fn distance_matrix(
    field: &CostField<'_>,
    start_in_map: Point2<f64>,
    points_in_map: &[Point2<f64>],
) -> Result<DistanceMatrix, PlanError> {
    let grid = field.grid();
    let start = standing_cell(grid, "robot", start_in_map)?;
    let nodes = points_in_map.len() + 1;
    let cells: Vec<Option<usize>> = std::iter::once(Some(start))
        .chain(
            points_in_map
                .iter()
                .map(|&p| standing_cell(grid, "scan point", p).ok()),
        )
        .collect();
    let mut length_m = vec![f64::INFINITY; nodes * nodes];
    for i in 0..nodes {
        length_m[i * nodes + i] = 0.0;
    }
    let n = grid.len();
    let mut g = vec![f64::INFINITY; n];
    let mut len = vec![0.0f64; n];
    let mut closed = vec![false; n];
    let mut touched: Vec<usize> = Vec::new();
    for s in 0..nodes {
        let Some(source) = cells[s] else { continue };
        // The nodes after s that a search must settle, by cell.
        let mut wanted: Vec<(usize, usize)> = (s + 1..nodes)
            .filter_map(|t| cells[t].map(|c| (c, t)))
            .collect();
        if wanted.is_empty() {
            break;
        }
        wanted.sort_unstable();
        let mut left = wanted.len();
        for &c in &touched {
            (g[c], len[c], closed[c]) = (f64::INFINITY, 0.0, false);
        }
        touched.clear();
        let mut open: BinaryHeap<Key> = BinaryHeap::new();
        g[source] = 0.0;
        touched.push(source);
        open.push(Reverse((0, 0, source)));
        while let Some(Reverse((_, _, cell))) = open.pop() {
            if closed[cell] {
                continue;
            }
            closed[cell] = true;
            let from = wanted.partition_point(|&(c, _)| c < cell);
            for &(c, t) in wanted[from..].iter().take_while(|&&(c, _)| c == cell) {
                debug_assert_eq!(c, cell);
                length_m[s * nodes + t] = len[cell];
                length_m[t * nodes + s] = len[cell];
                left -= 1;
            }
            if left == 0 {
                break;
            }
            for (next, step) in grid.neighbours(cell) {
                if closed[next] || !field.weight(next).is_finite() {
                    continue;
                }
                let cand = g[cell] + field.step_cost(cell, next, step);
                if cand < g[next] {
                    if g[next].is_infinite() {
                        touched.push(next);
                    }
                    g[next] = cand;
                    len[next] = len[cell] + step * grid.cell_m();
                    open.push(Reverse((ordered(cand), 0, next)));
                }
            }
        }
    }
    Ok(DistanceMatrix { nodes, length_m })
}

/// A visiting order.
#[derive(Debug, Clone, PartialEq)]
pub struct Tour {
    /// Indices into the points, in visiting order: the reachable ones only.
    pub order: Vec<usize>,
    /// Points no path reaches from the robot, ascending.
    pub unreachable: Vec<usize>,
    /// Path length of the open tour from the robot, metres.
    pub length_m: f64,
}

/// Seed 0's order: from where the robot stands, the nearest unvisited point by path length,
/// then the nearest from there, and so on (ties: the lower index).
pub fn nearest_first(matrix: &DistanceMatrix) -> Tour {
    let points = matrix.nodes().saturating_sub(1);
    let (mut reachable, unreachable): (Vec<usize>, Vec<usize>) =
        (0..points).partition(|&p| matrix.get(0, p + 1).is_finite());
    let mut order = Vec::with_capacity(reachable.len());
    let mut at = 0;
    while !reachable.is_empty() {
        let mut best = 0;
        for k in 1..reachable.len() {
            if matrix.get(at, reachable[k] + 1) < matrix.get(at, reachable[best] + 1) {
                best = k;
            }
        }
        let p = reachable.remove(best);
        order.push(p);
        at = p + 1;
    }
    Tour {
        length_m: matrix.tour_length_m(&order),
        order,
        unreachable,
    }
}

/// Nearest neighbour, then 2-opt (reverse a stretch) and or-opt (move a run of 1-3 points
/// elsewhere) until no move shortens the open tour: never longer than [`nearest_first`].
pub fn plan_tour(matrix: &DistanceMatrix) -> Tour {
    let mut tour = nearest_first(matrix);
    // Nodes: 0 (the robot) then the points as nodes p + 1.
    let mut seq: Vec<usize> = std::iter::once(0)
        .chain(tour.order.iter().map(|&p| p + 1))
        .collect();
    let d = |a: usize, b: usize| matrix.get(a, b);
    // Each round makes the tour strictly shorter; the cap only bounds pathological rounding.
    for _round in 0..1000 {
        if !(two_opt(&mut seq, &d) || or_opt(&mut seq, &d)) {
            break;
        }
    }
    tour.order = seq[1..].iter().map(|&n| n - 1).collect();
    tour.length_m = matrix.tour_length_m(&tour.order);
    tour
}

/// The best tour that visits point `first` first: [`plan_tour`] over the others from there.
/// What a robot already on its way to `first` compares a fresh plan with. `first` out of range
/// or unreachable: [`plan_tour`].
pub fn plan_tour_from(matrix: &DistanceMatrix, first: usize) -> Tour {
    let n = matrix.nodes();
    if first + 1 >= n || !matrix.get(0, first + 1).is_finite() {
        return plan_tour(matrix);
    }
    // The matrix seen from `first`: node 0 is `first`, then the other points in order.
    let others: Vec<usize> = (0..n - 1).filter(|&p| p != first).collect();
    let node = |k: usize| if k == 0 { first + 1 } else { others[k - 1] + 1 };
    let lengths = (0..n - 1)
        .flat_map(|a| (0..n - 1).map(move |b| (a, b)))
        .map(|(a, b)| matrix.get(node(a), node(b)))
        .collect();
    let Some(rest_matrix) = DistanceMatrix::from_lengths(n - 1, lengths) else {
        return plan_tour(matrix);
    };
    let rest = plan_tour(&rest_matrix);
    let order: Vec<usize> = std::iter::once(first)
        .chain(rest.order.iter().map(|&k| others[k]))
        .collect();
    let mut unreachable: Vec<usize> = rest.unreachable.iter().map(|&k| others[k]).collect();
    unreachable.sort_unstable();
    Tour {
        length_m: matrix.tour_length_m(&order),
        order,
        unreachable,
    }
}

/// The first reversal of `seq[i..=j]` (i >= 1) that shortens the open tour; applies it.
fn two_opt(seq: &mut [usize], d: &impl Fn(usize, usize) -> f64) -> bool {
    let m = seq.len();
    for i in 1..m {
        for j in i + 1..m {
            let before = d(seq[i - 1], seq[i])
                + if j + 1 < m {
                    d(seq[j], seq[j + 1])
                } else {
                    0.0
                };
            let after = d(seq[i - 1], seq[j])
                + if j + 1 < m {
                    d(seq[i], seq[j + 1])
                } else {
                    0.0
                };
            if after + MIN_GAIN_M < before {
                seq[i..=j].reverse();
                return true;
            }
        }
    }
    false
}

/// The first move of a run `seq[i..i + len]` (len 1-3, i >= 1) to between two other nodes,
/// either way round, that shortens the open tour; applies it.
fn or_opt(seq: &mut Vec<usize>, d: &impl Fn(usize, usize) -> f64) -> bool {
    let m = seq.len();
    let edge = |a: usize, b: Option<usize>| b.map_or(0.0, |b| d(a, b));
    for len in 1..=3usize {
        for i in 1..m {
            let end = i + len; // one past the run
            if end > m {
                break;
            }
            let (first, last) = (seq[i], seq[end - 1]);
            let prev = seq[i - 1];
            let next = seq.get(end).copied();
            // Taking the run out joins prev and next.
            let removed = d(prev, first) + edge(last, next) - edge(prev, next);
            // Put it between k and k + 1 (k outside the run, k + 1 may be the end).
            for k in 0..m {
                if k + 1 >= i && k < end {
                    continue;
                }
                let after_k = seq.get(k + 1).copied();
                let cut = edge(seq[k], after_k);
                for reversed in [false, true] {
                    let (a, b) = if reversed {
                        (last, first)
                    } else {
                        (first, last)
                    };
                    let added = d(seq[k], a) + edge(b, after_k) - cut;
                    if added + MIN_GAIN_M < removed {
                        let mut run: Vec<usize> = seq.drain(i..end).collect();
                        if reversed {
                            run.reverse();
                        }
                        let at = if k < i { k + 1 } else { k + 1 - len };
                        seq.splice(at..at, run);
                        return true;
                    }
                }
            }
        }
    }
    false
}
