//! RRT frontier detectors (seed 1; rrt_exploration's global and local detectors).
//!
//! Owns [`RrtTree`]: a rapidly exploring random tree over an occupancy grid that grows by
//! steering `eta_m` towards a uniform sample from its nearest node. An edge into known free
//! space adds a node; an edge that touches an occupied cell is dropped; an edge that reaches an
//! unknown cell adds nothing but reports a frontier point (the first unknown cell on it). The
//! global tree is rooted at the start and keeps growing over the whole run, so it finds
//! frontiers anywhere; the local tree is rooted at the robot and starts again from the robot
//! each time it reports one, so it finds the frontiers near the robot fast. Nearest nodes come
//! from a bucket grid. Deterministic: the caller's seeded RNG draws every sample.
//! Does not own clustering or ranking ([`super::frontier`]).

use nalgebra::Point2;
use rand::{Rng, RngExt};

use crate::plan::brushfire::{GridFrame, OCCUPIED_PERCENT};
use crate::types::OccupancyGrid;

/// Side of a bucket of the nearest-node index, metres.
const BUCKET_M: f64 = 1.0;

/// One tree.
#[derive(Debug, Clone)]
pub struct RrtTree {
    eta_m: f64,
    nodes: Vec<Point2<f64>>,
    /// (bucket x, bucket y) -> node indices, in a sorted map so iteration is deterministic.
    buckets: std::collections::BTreeMap<(i64, i64), Vec<u32>>,
}

/// What the segment from a node to a new point runs into.
enum Edge {
    Free,
    Obstacle,
    Unknown(Point2<f64>),
}

impl RrtTree {
    pub fn new(root: Point2<f64>, eta_m: f64) -> RrtTree {
        let mut t = RrtTree {
            eta_m,
            nodes: Vec::new(),
            buckets: Default::default(),
        };
        t.add(root);
        t
    }

    /// Starts again from `root` (the local detector after a frontier).
    pub fn reset(&mut self, root: Point2<f64>) {
        self.nodes.clear();
        self.buckets.clear();
        self.add(root);
    }

    pub fn nodes(&self) -> &[Point2<f64>] {
        &self.nodes
    }

    fn key(p: Point2<f64>) -> (i64, i64) {
        (
            (p.x / BUCKET_M).floor() as i64,
            (p.y / BUCKET_M).floor() as i64,
        )
    }

    fn add(&mut self, p: Point2<f64>) {
        self.buckets
            .entry(Self::key(p))
            .or_default()
            .push(self.nodes.len() as u32);
        self.nodes.push(p);
    }

    /// The node nearest to `p`: buckets ring by ring until no nearer node can lie farther out.
    fn nearest(&self, p: Point2<f64>) -> Point2<f64> {
        let (kx, ky) = Self::key(p);
        let mut best: Option<(f64, u32)> = None;
        let max_ring = 1 + self
            .buckets
            .keys()
            .map(|&(x, y)| (x - kx).abs().max((y - ky).abs()))
            .max()
            .unwrap_or(0);
        for ring in 0..=max_ring {
            if let Some((d, _)) = best
                && d < (ring as f64 - 1.0).max(0.0) * BUCKET_M
            {
                break;
            }
            for bx in (kx - ring)..=(kx + ring) {
                for by in (ky - ring)..=(ky + ring) {
                    if (bx - kx).abs().max((by - ky).abs()) != ring {
                        continue;
                    }
                    for &i in self.buckets.get(&(bx, by)).into_iter().flatten() {
                        let d = (self.nodes[i as usize] - p).norm();
                        if best.is_none_or(|(bd, bi)| d < bd || (d == bd && i < bi)) {
                            best = Some((d, i));
                        }
                    }
                }
            }
        }
        best.map_or(self.nodes[0], |(_, i)| self.nodes[i as usize])
    }

    /// Draws `samples` points uniformly in `bounds` (min, max corners) and grows towards each;
    /// frontier points found are appended to `frontiers`. With `reset_at`, the tree starts
    /// again from there after each frontier (the local detector).
    pub fn grow<R: Rng>(
        &mut self,
        grid: &OccupancyGrid,
        bounds: (Point2<f64>, Point2<f64>),
        samples: usize,
        reset_at: Option<Point2<f64>>,
        rng: &mut R,
        frontiers: &mut Vec<Point2<f64>>,
    ) {
        let frame = GridFrame::of(grid);
        let (lo, hi) = bounds;
        if !(hi.x > lo.x && hi.y > lo.y) {
            return;
        }
        for _ in 0..samples {
            let sample = Point2::new(rng.random_range(lo.x..hi.x), rng.random_range(lo.y..hi.y));
            let near = self.nearest(sample);
            let d = (sample - near).norm();
            if d < 1e-9 {
                continue;
            }
            let new = if d > self.eta_m {
                near + (sample - near) * (self.eta_m / d)
            } else {
                sample
            };
            match edge(&frame, grid, near, new) {
                Edge::Free => self.add(new),
                Edge::Obstacle => {}
                Edge::Unknown(p) => {
                    frontiers.push(p);
                    if let Some(root) = reset_at {
                        self.reset(root);
                    }
                }
            }
        }
    }
}

/// Walks the segment a quarter cell at a time.
fn edge(frame: &GridFrame, grid: &OccupancyGrid, a: Point2<f64>, b: Point2<f64>) -> Edge {
    let step = frame.cell_m * 0.25;
    let n = ((b - a).norm() / step).ceil().max(1.0) as usize;
    for k in 0..=n {
        let p = a + (b - a) * (k as f64 / n as f64);
        let Some(i) = frame.cell_of(p) else {
            return Edge::Obstacle;
        };
        let v = grid.data[i];
        if v >= OCCUPIED_PERCENT {
            return Edge::Obstacle;
        }
        if v < 0 {
            return Edge::Unknown(frame.center_in_map(i));
        }
    }
    Edge::Free
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::Pose3;
    use rand::SeedableRng;

    #[test]
    fn trees_find_the_unknown_half_of_a_room_and_never_cross_a_wall() {
        // 10 m x 5 m at 0.1 m: x < 5 known free, x >= 5 unknown, a wall along y = 2.5 m with
        // unknown space behind it that no edge may reach.
        let mut grid = OccupancyGrid::unknown("map", 0.1, 100, 50, Pose3::identity());
        for r in 0..50 {
            for c in 0..100 {
                grid.data[r * 100 + c] = match (c, r) {
                    (_, 25) => 100,
                    (c, r) if c < 50 && r < 25 => 0,
                    _ => -1,
                };
            }
        }
        let mut rng = rand_pcg::Pcg64::seed_from_u64(1);
        let bounds = (Point2::new(0.0, 0.0), Point2::new(10.0, 5.0));
        let mut global = RrtTree::new(Point2::new(1.0, 1.0), 0.5);
        let mut local = RrtTree::new(Point2::new(1.0, 1.0), 0.5);
        let mut frontiers = Vec::new();
        global.grow(&grid, bounds, 400, None, &mut rng, &mut frontiers);
        local.grow(
            &grid,
            bounds,
            400,
            Some(Point2::new(1.0, 1.0)),
            &mut rng,
            &mut frontiers,
        );
        assert!(frontiers.len() >= 10, "{} frontiers", frontiers.len());
        for f in &frontiers {
            assert!(f.x >= 5.0 && f.x < 5.1 && f.y < 2.5, "frontier {f}");
        }
        assert!(global.nodes().len() > 20);
        assert!(global.nodes().iter().all(|n| n.y < 2.5 && n.x < 5.0));
        // Same seed, same frontiers.
        let mut rng2 = rand_pcg::Pcg64::seed_from_u64(1);
        let mut again = Vec::new();
        let mut g2 = RrtTree::new(Point2::new(1.0, 1.0), 0.5);
        g2.grow(&grid, bounds, 400, None, &mut rng2, &mut again);
        assert_eq!(&frontiers[..again.len()], &again[..]);
    }
}
