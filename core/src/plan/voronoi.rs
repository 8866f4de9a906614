//! Seed 1's Voronoi roadmap: the generalized Voronoi diagram (GVD) of an occupancy grid and the
//! roadmap graph it makes.
//!
//! Owns [`Gvd`] (cells equidistant to two or more distinct obstacles, found on the
//! [`Brushfire`]), its thinning to a one-cell skeleton, and [`Roadmap`] (nodes at junctions and
//! ends, edges with their length and least clearance). The drone's path over it is in
//! [`uav_path`]. Does not own the distance transform ([`super::brushfire`]).
//!
//! A cell is on the GVD when one of its 4-neighbours has a different nearest obstacle and the
//! two obstacle cells are *distinct* (the rule of dynamicvoronoi, Lau et al. 2013, with the
//! theta pruning of Foskey et al. 2003, "theta-simplified medial axis"): farther apart than two
//! cells and than the cell's own clearance, i.e. they subtend more than about 60 deg at it.
//! Two cells of one rough wall are never distinct, so map noise grows no spurs; the two walls
//! of a corridor, a door's jambs, and the two walls of a room's corner are. Of the two cells of
//! such a pair only the one nearer the bisector is marked (dynamicvoronoi's stability test),
//! so the diagram is one or two cells thick before thinning.

use nalgebra::Point2;

use super::brushfire::{Brushfire, GridFrame};

pub mod uav_path;

pub use uav_path::{UavPath, UavPathError, UavPathParams, uav_path};

/// The generalized Voronoi diagram of a grid, thinned to a skeleton.
#[derive(Debug, Clone, PartialEq)]
pub struct Gvd {
    frame: GridFrame,
    on: Vec<bool>,
}

impl Gvd {
    /// The GVD of the brushfire's grid, keeping cells with at least `min_clearance_m`.
    pub fn new(bf: &Brushfire, min_clearance_m: f64) -> Gvd {
        let frame = *bf.frame();
        let mut on = vec![false; frame.len()];
        for i in 0..frame.len() {
            if bf.is_obstacle(i) {
                continue;
            }
            let (c, r) = frame.col_row(i);
            let right = (c + 1 < frame.cols).then(|| i + 1);
            let up = (r + 1 < frame.rows).then(|| i + frame.cols);
            for j in [right, up].into_iter().flatten() {
                if bf.is_obstacle(j) {
                    continue;
                }
                let (Some(oi), Some(oj)) = (bf.nearest_obstacle(i), bf.nearest_obstacle(j)) else {
                    continue;
                };
                if oi == oj {
                    continue;
                }
                let sep = cells_apart(&frame, oi, oj);
                let need = 2.0f64.max(bf.clearance_m(i).min(bf.clearance_m(j)) / frame.cell_m);
                if sep <= need {
                    continue;
                }
                // Stability: how much farther each cell is from the other's obstacle.
                let si = cells_apart(&frame, i, oj) - cells_apart(&frame, i, oi);
                let sj = cells_apart(&frame, j, oi) - cells_apart(&frame, j, oj);
                if si <= sj {
                    on[i] = true;
                }
                if sj <= si {
                    on[j] = true;
                }
            }
        }
        for (i, v) in on.iter_mut().enumerate() {
            if bf.clearance_m(i) < min_clearance_m {
                *v = false;
            }
        }
        thin(&frame, &mut on);
        Gvd { frame, on }
    }

    pub fn frame(&self) -> &GridFrame {
        &self.frame
    }

    pub fn contains(&self, i: usize) -> bool {
        self.on[i]
    }

    /// The GVD cells, in index order.
    pub fn cells(&self) -> impl Iterator<Item = usize> + '_ {
        self.on
            .iter()
            .enumerate()
            .filter(|(_, v)| **v)
            .map(|(i, _)| i)
    }

    pub fn len(&self) -> usize {
        self.on.iter().filter(|v| **v).count()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The 8-ring of a cell, counter-clockwise from east: whether each neighbour is on the GVD.
    fn ring(&self, i: usize) -> [bool; 8] {
        ring_of(&self.frame, &self.on, i)
    }
}

fn cells_apart(frame: &GridFrame, a: usize, b: usize) -> f64 {
    let ((ac, ar), (bc, br)) = (frame.col_row(a), frame.col_row(b));
    let (dx, dy) = (ac.abs_diff(bc) as f64, ar.abs_diff(br) as f64);
    (dx * dx + dy * dy).sqrt()
}

/// Ring offsets, counter-clockwise from east.
const RING: [(i64, i64); 8] = [
    (1, 0),
    (1, 1),
    (0, 1),
    (-1, 1),
    (-1, 0),
    (-1, -1),
    (0, -1),
    (1, -1),
];

fn ring_cell(frame: &GridFrame, i: usize, k: usize) -> Option<usize> {
    let (c, r) = frame.col_row(i);
    let (dc, dr) = RING[k];
    let (nc, nr) = (c as i64 + dc, r as i64 + dr);
    (nc >= 0 && nr >= 0 && nc < frame.cols as i64 && nr < frame.rows as i64)
        .then(|| frame.index(nc as usize, nr as usize))
}

fn ring_of(frame: &GridFrame, on: &[bool], i: usize) -> [bool; 8] {
    std::array::from_fn(|k| ring_cell(frame, i, k).is_some_and(|j| on[j]))
}

/// Number of separate runs of set cells around the ring (the crossing number).
fn runs(ring: &[bool; 8]) -> usize {
    let n = (0..8).filter(|&k| !ring[k] && ring[(k + 1) % 8]).count();
    if n == 0 && ring.iter().all(|v| *v) {
        1
    } else {
        n
    }
}

/// Zhang-Suen thinning (1984) to an 8-connected skeleton one cell wide.
fn thin(frame: &GridFrame, on: &mut [bool]) {
    // Zhang-Suen's P2..P9 are N, NE, E, SE, S, SW, W, NW: ring indices 2, 1, 0, 7, 6, 5, 4, 3.
    const ZS: [usize; 8] = [2, 1, 0, 7, 6, 5, 4, 3];
    let mut candidates: Vec<usize> = (0..on.len()).filter(|&i| on[i]).collect();
    loop {
        let mut changed = false;
        for pass in 0..2 {
            let mut drop = Vec::new();
            for &i in &candidates {
                if !on[i] {
                    continue;
                }
                let ring = ring_of(frame, on, i);
                let p: [bool; 8] = std::array::from_fn(|k| ring[ZS[k]]);
                let b = p.iter().filter(|v| **v).count();
                let a = (0..8).filter(|&k| !p[k] && p[(k + 1) % 8]).count();
                // P2 P4 P6 / P4 P6 P8 (first pass); P2 P4 P8 / P2 P6 P8 (second).
                let (c1, c2) = if pass == 0 {
                    (!(p[0] && p[2] && p[4]), !(p[2] && p[4] && p[6]))
                } else {
                    (!(p[0] && p[2] && p[6]), !(p[0] && p[4] && p[6]))
                };
                if (2..=6).contains(&b) && a == 1 && c1 && c2 {
                    drop.push(i);
                }
            }
            for &i in &drop {
                on[i] = false;
            }
            changed |= !drop.is_empty();
        }
        if !changed {
            break;
        }
        candidates.retain(|&i| on[i]);
    }
}

/// A roadmap node: a junction (three or more branches meet) or an end of the GVD.
#[derive(Debug, Clone, PartialEq)]
pub struct RoadmapNode {
    pub position_in_map: Point2<f64>,
    /// The GVD cells that make the node (neighbouring junction cells are one node).
    pub cells: Vec<usize>,
    pub clearance_m: f64,
}

/// A roadmap edge: a chain of GVD cells between two nodes.
#[derive(Debug, Clone, PartialEq)]
pub struct RoadmapEdge {
    pub from: usize,
    pub to: usize,
    /// The cells between the nodes, in order from `from`.
    pub cells: Vec<usize>,
    pub length_m: f64,
    /// The least clearance along the edge (its end nodes included).
    pub min_clearance_m: f64,
}

/// The GVD as a graph.
#[derive(Debug, Clone, PartialEq)]
pub struct Roadmap {
    pub nodes: Vec<RoadmapNode>,
    pub edges: Vec<RoadmapEdge>,
}

impl Roadmap {
    /// Nodes where the skeleton does not simply pass through (crossing number != 2), edges by
    /// walking each branch from a node to the next. A closed loop with no junction gets one
    /// node of its own.
    pub fn new(gvd: &Gvd, bf: &Brushfire) -> Roadmap {
        let frame = *gvd.frame();
        let n = frame.len();
        let is_node: Vec<bool> = (0..n)
            .map(|i| gvd.on[i] && runs(&gvd.ring(i)) != 2)
            .collect();
        // Neighbouring node cells form one node (flood fill over 8-neighbours).
        let mut node_of = vec![usize::MAX; n];
        let mut nodes: Vec<RoadmapNode> = Vec::new();
        let make_node = |seed: usize, node_of: &mut Vec<usize>, nodes: &mut Vec<RoadmapNode>| {
            let id = nodes.len();
            let mut cells = vec![seed];
            node_of[seed] = id;
            let mut k = 0;
            while k < cells.len() {
                let c = cells[k];
                for (j, _) in frame.neighbours(c) {
                    if is_node[j] && node_of[j] == usize::MAX {
                        node_of[j] = id;
                        cells.push(j);
                    }
                }
                k += 1;
            }
            let sum = cells.iter().fold(nalgebra::Vector2::zeros(), |s, &c| {
                s + frame.center_in_map(c).coords
            });
            let clearance_m = cells
                .iter()
                .map(|&c| bf.clearance_m(c))
                .fold(f64::INFINITY, f64::min);
            nodes.push(RoadmapNode {
                position_in_map: Point2::from(sum / cells.len() as f64),
                cells,
                clearance_m,
            });
        };
        for i in 0..n {
            if is_node[i] && node_of[i] == usize::MAX {
                make_node(i, &mut node_of, &mut nodes);
            }
        }
        let mut visited = vec![false; n];
        let mut edges = Vec::new();
        let trace = |start_node: usize,
                     from_cell: usize,
                     first: usize,
                     visited: &mut Vec<bool>,
                     node_of: &Vec<usize>,
                     nodes: &Vec<RoadmapNode>,
                     edges: &mut Vec<RoadmapEdge>| {
            let mut cells = Vec::new();
            let mut prev = from_cell;
            let mut cur = first;
            let mut length = 0.0;
            let mut min_c = nodes[start_node].clearance_m;
            loop {
                length += (frame.center_in_map(cur) - frame.center_in_map(prev)).norm();
                min_c = min_c.min(bf.clearance_m(cur));
                if node_of[cur] != usize::MAX {
                    if node_of[cur] != start_node || !cells.is_empty() {
                        edges.push(RoadmapEdge {
                            from: start_node,
                            to: node_of[cur],
                            cells,
                            length_m: length,
                            min_clearance_m: min_c,
                        });
                    }
                    return;
                }
                visited[cur] = true;
                cells.push(cur);
                // Next: an unvisited chain cell (4-neighbours first, so a staircase is walked
                // step by step), else a node cell (the start's own only after a few steps).
                const ORDER: [usize; 8] = [0, 2, 4, 6, 1, 3, 5, 7];
                let chain = ORDER.into_iter().find_map(|k| {
                    let j = ring_cell(&frame, cur, k)?;
                    (gvd.on[j] && j != prev && node_of[j] == usize::MAX && !visited[j]).then_some(j)
                });
                let next = chain.or_else(|| {
                    ORDER.into_iter().find_map(|k| {
                        let j = ring_cell(&frame, cur, k)?;
                        let node = node_of[j];
                        (node != usize::MAX && (node != start_node || cells.len() > 2)).then_some(j)
                    })
                });
                match next {
                    Some(j) => {
                        prev = cur;
                        cur = j;
                    }
                    None => return,
                }
            }
        };
        for id in 0..nodes.len() {
            let node_cells = nodes[id].cells.clone();
            for &c in &node_cells {
                for k in 0..8 {
                    let Some(j) = ring_cell(&frame, c, k) else {
                        continue;
                    };
                    if gvd.on[j] && node_of[j] == usize::MAX && !visited[j] {
                        trace(id, c, j, &mut visited, &node_of, &nodes, &mut edges);
                    }
                }
            }
        }
        // Loops without a junction: make one of their cells a node and walk round.
        for i in 0..n {
            if gvd.on[i] && node_of[i] == usize::MAX && !visited[i] {
                let id = nodes.len();
                node_of[i] = id;
                nodes.push(RoadmapNode {
                    position_in_map: frame.center_in_map(i),
                    cells: vec![i],
                    clearance_m: bf.clearance_m(i),
                });
                visited[i] = true;
                if let Some(j) = (0..8)
                    .find_map(|k| ring_cell(&frame, i, k).filter(|&j| gvd.on[j] && !visited[j]))
                {
                    trace(id, i, j, &mut visited, &node_of, &nodes, &mut edges);
                }
            }
        }
        Roadmap { nodes, edges }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::brushfire::Obstacles;
    use crate::types::{OccupancyGrid, Pose3};

    /// A grid from rows of text, top row last in the map ('#' occupied, '.' free, '?' unknown).
    pub(crate) fn grid_of(rows: &[&str], cell_m: f32) -> OccupancyGrid {
        let h = rows.len() as u32;
        let w = rows[0].len() as u32;
        let mut g = OccupancyGrid::unknown("map", cell_m, w, h, Pose3::identity());
        for (k, line) in rows.iter().enumerate() {
            let r = (h as usize - 1 - k) * w as usize;
            for (c, ch) in line.chars().enumerate() {
                g.data[r + c] = match ch {
                    '#' => 100,
                    '.' => 0,
                    _ => -1,
                };
            }
        }
        g
    }

    /// A corridor 9 cells wide (walls at rows 0 and 10) and 40 long, closed at the ends.
    pub(crate) fn corridor() -> OccupancyGrid {
        let mut rows = vec!["#".repeat(40)];
        for _ in 0..9 {
            rows.push(format!("#{}#", ".".repeat(38)));
        }
        rows.push("#".repeat(40));
        let refs: Vec<&str> = rows.iter().map(String::as_str).collect();
        grid_of(&refs, 0.1)
    }

    #[test]
    fn a_corridors_voronoi_diagram_is_its_centre_line() {
        let grid = corridor();
        let bf = Brushfire::of_grid(&grid, Obstacles::OccupiedOrUnknown);
        let gvd = Gvd::new(&bf, 0.0);
        let frame = *gvd.frame();
        // Row 5 is the centre (walls at rows 0 and 10); away from the end walls it is all there.
        let centre: Vec<usize> = (8..32).map(|c| frame.index(c, 5)).collect();
        assert!(
            centre.iter().all(|&i| gvd.contains(i)),
            "centre line broken"
        );
        for i in gvd.cells() {
            let (c, r) = frame.col_row(i);
            if (8..32).contains(&c) {
                assert_eq!(r, 5, "off-centre GVD cell at ({c}, {r})");
            }
        }
        let roadmap = Roadmap::new(&gvd, &bf);
        assert!(!roadmap.edges.is_empty());
        let longest = roadmap
            .edges
            .iter()
            .max_by(|a, b| a.length_m.total_cmp(&b.length_m))
            .expect("an edge");
        assert!(longest.length_m > 2.0, "{:?}", longest.length_m);
        assert!((longest.min_clearance_m - 0.5).abs() < 0.15);
    }

    #[test]
    fn a_rough_wall_grows_no_spurs_above_the_pruning_clearance() {
        // The corridor with bumps of one cell on its south wall: the notches between bumps have
        // their own little medial axis, under 0.3 m of clearance; above it, one line.
        let mut grid = corridor();
        for c in (4..36).step_by(3) {
            grid.data[40 + c] = 100;
        }
        let bf = Brushfire::of_grid(&grid, Obstacles::OccupiedOrUnknown);
        let gvd = Gvd::new(&bf, 0.3);
        let frame = *gvd.frame();
        assert!(gvd.len() > 15);
        for i in gvd.cells() {
            let (c, r) = frame.col_row(i);
            if (9..31).contains(&c) {
                assert!((5..=6).contains(&r), "spur at ({c}, {r})");
            }
        }
    }
}
