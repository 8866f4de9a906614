//! The drone's flight path over the Voronoi roadmap (seed 1, Fig. 6): start to goal at the
//! greatest clearance the map allows, then smoothed without giving clearance away.
//!
//! Owns [`uav_path`], its [`UavPathParams`] and [`UavPathError`]. Unknown cells count as
//! obstacles (the drone does not fly where the map has not looked). Steps:
//! 1. Brushfire and GVD of the map ([`super::Gvd`]), GVD cells under the safety radius dropped.
//! 2. A* from start to goal over cells with at least the safety radius of clearance (a
//!    diagonal step only where both cells beside it have it: it passes their corner); a step on
//!    the GVD costs its length, a step off it `off_roadmap_factor` times more, and every step
//!    more near obstacles (`1 + w (1/c - 1/comfort)` under `comfort_m`). So the path leaves the
//!    start by the shortest way to the roadmap, follows the roadmap, and leaves it for the goal:
//!    seed 1's "connect start and goal to the roadmap and search on it", with the roadmap's gaps
//!    (a door narrower than the pruning keeps) bridged at a price instead of failing.
//! 3. Shortcuts (string pulling) only where the straight segment's least clearance is at least
//!    the safety radius and at least the least clearance of the stretch it replaces (capped at
//!    `comfort_m`): the path straightens in open rooms and never gets nearer a wall than the
//!    roadmap took it.
//!
//! Clearance is measured as the brushfire's (between cell centres), the least of every cell the
//! path crosses.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use nalgebra::Point2;

use super::{Gvd, Roadmap};
use crate::plan::brushfire::{Brushfire, GridFrame, Obstacles};
use crate::types::OccupancyGrid;

/// Settings of the drone's path.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct UavPathParams {
    /// No point of the path is nearer an obstacle or unknown cell. 0.4 m: a 0.25 m micro
    /// quadrotor's half span (seed 1 flies a Tello-class MAV) plus 0.15 m for its position
    /// error and the map's.
    pub safety_radius_m: f64,
    /// Beyond this clearance a metre costs a metre. 1.0 m: a room's middle is no safer.
    pub comfort_m: f64,
    /// `w` of the clearance penalty.
    pub clearance_weight: f64,
    /// A step off the roadmap costs this many times a step on it. 3: joining the roadmap is
    /// worth a detour of up to three times the straight way.
    pub off_roadmap_factor: f64,
}

impl Default for UavPathParams {
    fn default() -> Self {
        Self {
            safety_radius_m: 0.4,
            comfort_m: 1.0,
            clearance_weight: 1.0,
            off_roadmap_factor: 3.0,
        }
    }
}

/// Why no path came out.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum UavPathError {
    #[error("uav path: {what} ({x_m:.2}, {y_m:.2}) m lies outside the map")]
    OutsideMap {
        what: &'static str,
        x_m: f64,
        y_m: f64,
    },
    #[error(
        "uav path: {what} ({x_m:.2}, {y_m:.2}) m has {clearance_m:.2} m of clearance, under the safety radius {safety_radius_m:.2} m"
    )]
    TooClose {
        what: &'static str,
        x_m: f64,
        y_m: f64,
        clearance_m: f64,
        safety_radius_m: f64,
    },
    #[error(
        "uav path: the goal ({gx:.2}, {gy:.2}) m cannot be reached from ({sx:.2}, {sy:.2}) m with {safety_radius_m:.2} m of clearance"
    )]
    Unreachable {
        sx: f64,
        sy: f64,
        gx: f64,
        gy: f64,
        safety_radius_m: f64,
    },
    #[error("uav path: {field} = {value} is invalid")]
    InvalidParams { field: &'static str, value: f64 },
}

/// The drone's path and what it was planned on.
#[derive(Debug, Clone, PartialEq)]
pub struct UavPath {
    /// Start, the kept corners, goal (map frame).
    pub waypoints_in_map: Vec<Point2<f64>>,
    pub length_m: f64,
    /// The least clearance along the smoothed path.
    pub min_clearance_m: f64,
    /// The same before smoothing.
    pub unsmoothed_length_m: f64,
    pub unsmoothed_min_clearance_m: f64,
    /// Share of the searched path's cells that lie on the roadmap.
    pub on_roadmap_fraction: f64,
    pub gvd_cells: usize,
    pub roadmap: Roadmap,
}

/// The drone's path from `start_in_map` to `goal_in_map` over `grid` (see the module doc).
pub fn uav_path(
    grid: &OccupancyGrid,
    start_in_map: Point2<f64>,
    goal_in_map: Point2<f64>,
    params: &UavPathParams,
) -> Result<UavPath, UavPathError> {
    for (field, value) in [
        ("safety_radius_m", params.safety_radius_m),
        ("comfort_m", params.comfort_m),
        ("clearance_weight", params.clearance_weight),
    ] {
        if !(value.is_finite() && value >= 0.0) {
            return Err(UavPathError::InvalidParams { field, value });
        }
    }
    if !(params.off_roadmap_factor.is_finite() && params.off_roadmap_factor >= 1.0) {
        return Err(UavPathError::InvalidParams {
            field: "off_roadmap_factor",
            value: params.off_roadmap_factor,
        });
    }
    let bf = Brushfire::of_grid(grid, Obstacles::OccupiedOrUnknown);
    let frame = *bf.frame();
    let safety = params.safety_radius_m;
    let end_cell = |what: &'static str, p: Point2<f64>| {
        let cell = frame.cell_of(p).ok_or(UavPathError::OutsideMap {
            what,
            x_m: p.x,
            y_m: p.y,
        })?;
        let clearance_m = bf.clearance_m(cell);
        if clearance_m < safety {
            return Err(UavPathError::TooClose {
                what,
                x_m: p.x,
                y_m: p.y,
                clearance_m,
                safety_radius_m: safety,
            });
        }
        Ok(cell)
    };
    let start = end_cell("start", start_in_map)?;
    let goal = end_cell("goal", goal_in_map)?;
    let gvd = Gvd::new(&bf, safety);
    let roadmap = Roadmap::new(&gvd, &bf);
    let cells = search(&bf, &gvd, start, goal, params).ok_or(UavPathError::Unreachable {
        sx: start_in_map.x,
        sy: start_in_map.y,
        gx: goal_in_map.x,
        gy: goal_in_map.y,
        safety_radius_m: safety,
    })?;
    let on_roadmap = cells.iter().filter(|&&c| gvd.contains(c)).count();
    // The cells' centres, with the start and the goal themselves at the ends (both, also when
    // they share a cell).
    let inner = cells.len().saturating_sub(1).max(1);
    let points: Vec<Point2<f64>> = std::iter::once(start_in_map)
        .chain(cells[1..inner].iter().map(|&c| frame.center_in_map(c)))
        .chain(std::iter::once(goal_in_map))
        .collect();
    let unsmoothed_length_m = polyline_m(&points);
    let unsmoothed_min_clearance_m = path_clearance_m(&bf, &points);
    let waypoints_in_map = shortcut(&bf, &points, params);
    Ok(UavPath {
        length_m: polyline_m(&waypoints_in_map),
        min_clearance_m: path_clearance_m(&bf, &waypoints_in_map),
        waypoints_in_map,
        unsmoothed_length_m,
        unsmoothed_min_clearance_m,
        on_roadmap_fraction: on_roadmap as f64 / cells.len() as f64,
        gvd_cells: gvd.len(),
        roadmap,
    })
}

/// A* over cells with at least the safety radius of clearance (costs in the module doc),
/// stepping diagonally only between cells whose two common neighbours keep it too.
fn search(
    bf: &Brushfire,
    gvd: &Gvd,
    start: usize,
    goal: usize,
    params: &UavPathParams,
) -> Option<Vec<usize>> {
    let frame = *bf.frame();
    let at_comfort = 1.0 / params.comfort_m.max(1e-3);
    let weight = |i: usize| {
        let c = bf.clearance_m(i);
        if c < params.safety_radius_m {
            return f64::INFINITY;
        }
        let penalty = params.clearance_weight * (1.0 / c.max(1e-3) - at_comfort).max(0.0);
        let off = if gvd.contains(i) {
            1.0
        } else {
            params.off_roadmap_factor
        };
        off * (1.0 + penalty)
    };
    let h = |i: usize| octile_cells(&frame, i, goal);
    let n = frame.len();
    let mut g = vec![f64::INFINITY; n];
    let mut parent = vec![usize::MAX; n];
    let mut open = BinaryHeap::new();
    g[start] = 0.0;
    open.push(Reverse((h(start).to_bits(), start)));
    while let Some(Reverse((_, cell))) = open.pop() {
        if cell == goal {
            let mut path = vec![goal];
            let mut c = goal;
            while c != start {
                c = parent[c];
                path.push(c);
            }
            path.reverse();
            return Some(path);
        }
        let wc = weight(cell);
        let (col, row) = frame.col_row(cell);
        for (next, len) in frame.neighbours(cell) {
            let wn = weight(next);
            if !wn.is_finite() {
                continue;
            }
            // A diagonal step passes the corner of the two cells beside it: both must keep the
            // radius too, or the path cuts the corner of one under it.
            let (next_col, next_row) = frame.col_row(next);
            if next_col != col && next_row != row {
                let beside = [frame.index(next_col, row), frame.index(col, next_row)];
                if beside.iter().any(|&b| !weight(b).is_finite()) {
                    continue;
                }
            }
            let cand = g[cell] + len * 0.5 * (wc + wn);
            if cand < g[next] {
                g[next] = cand;
                parent[next] = cell;
                open.push(Reverse(((cand + h(next)).to_bits(), next)));
            }
        }
    }
    None
}

fn octile_cells(frame: &GridFrame, a: usize, b: usize) -> f64 {
    let ((ac, ar), (bc, br)) = (frame.col_row(a), frame.col_row(b));
    let (dx, dy) = (ac.abs_diff(bc) as f64, ar.abs_diff(br) as f64);
    dx.max(dy) + (std::f64::consts::SQRT_2 - 1.0) * dx.min(dy)
}

pub(crate) fn polyline_m(points: &[Point2<f64>]) -> f64 {
    points.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
}

/// The least clearance of every cell the segment crosses ([`GridFrame::cells_crossed`]); a
/// cell outside the grid has none.
fn segment_clearance_m(bf: &Brushfire, a: Point2<f64>, b: Point2<f64>) -> f64 {
    bf.frame()
        .cells_crossed(a, b)
        .into_iter()
        .map(|cell| cell.map_or(0.0, |i| bf.clearance_m(i)))
        .fold(f64::INFINITY, f64::min)
}

/// The least clearance along a polyline.
pub fn path_clearance_m(bf: &Brushfire, points: &[Point2<f64>]) -> f64 {
    if points.len() == 1 {
        return bf.clearance_at_m(points[0]);
    }
    points
        .windows(2)
        .map(|w| segment_clearance_m(bf, w[0], w[1]))
        .fold(f64::INFINITY, f64::min)
}

/// String pulling that keeps clearance (module doc, step 3).
fn shortcut(bf: &Brushfire, points: &[Point2<f64>], params: &UavPathParams) -> Vec<Point2<f64>> {
    let Some(&first) = points.first() else {
        return Vec::new();
    };
    let clear: Vec<f64> = points.iter().map(|&p| bf.clearance_at_m(p)).collect();
    let mut out = vec![first];
    let mut anchor = 0;
    while anchor + 1 < points.len() {
        let mut reach = anchor + 1;
        let mut stretch_min = clear[anchor].min(clear[reach]);
        while reach + 1 < points.len() {
            let candidate_min = stretch_min.min(clear[reach + 1]);
            let need = params
                .safety_radius_m
                .max(candidate_min.min(params.comfort_m));
            if segment_clearance_m(bf, points[anchor], points[reach + 1]) + 1e-9 < need {
                break;
            }
            reach += 1;
            stretch_min = candidate_min;
        }
        out.push(points[reach]);
        anchor = reach;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::voronoi::tests::{corridor, grid_of};

    #[test]
    fn in_a_corridor_the_drone_flies_the_centre_line() {
        let grid = corridor();
        let params = UavPathParams {
            safety_radius_m: 0.3,
            ..UavPathParams::default()
        };
        // Start one cell off the centre row (y = 0.55 m), goal on it.
        let path = uav_path(
            &grid,
            Point2::new(0.55, 0.45),
            Point2::new(3.45, 0.55),
            &params,
        )
        .expect("a path");
        assert!(
            path.on_roadmap_fraction > 0.8,
            "{}",
            path.on_roadmap_fraction
        );
        for p in &path.waypoints_in_map {
            assert!((p.y - 0.55).abs() < 0.11, "waypoint {p}");
        }
        assert!(
            (path.min_clearance_m - 0.4).abs() < 1e-6,
            "{}",
            path.min_clearance_m
        );
        assert!(path.length_m <= path.unsmoothed_length_m + 1e-9);
        assert!((2.9..3.0).contains(&path.length_m), "{}", path.length_m);
    }

    #[test]
    fn round_a_corner_smoothing_straightens_the_path_but_keeps_its_clearance() {
        // An L: a corridor along x (rows 1..9) that turns north (columns 19..27) up to row 32.
        let mut rows = Vec::new();
        for r in (0..34).rev() {
            let line: String = (0..30)
                .map(|c| {
                    let along = (1..10).contains(&r) && (1..28).contains(&c);
                    let up = (1..33).contains(&r) && (19..28).contains(&c);
                    if along || up { '.' } else { '#' }
                })
                .collect();
            rows.push(line);
        }
        let refs: Vec<&str> = rows.iter().map(String::as_str).collect();
        let grid = grid_of(&refs, 0.1);
        let params = UavPathParams {
            safety_radius_m: 0.3,
            ..UavPathParams::default()
        };
        let path = uav_path(
            &grid,
            Point2::new(0.55, 0.55),
            Point2::new(2.35, 2.75),
            &params,
        )
        .expect("a path round the corner");
        assert!(path.min_clearance_m >= 0.3);
        assert!(path.min_clearance_m + 1e-9 >= path.unsmoothed_min_clearance_m);
        assert!(path.length_m < path.unsmoothed_length_m);
        assert!(
            path.waypoints_in_map.len() <= 6,
            "{:?}",
            path.waypoints_in_map
        );
        assert!(!path.roadmap.edges.is_empty());
    }

    fn two_rooms(door_cells: usize) -> OccupancyGrid {
        // Two 14 x 14 rooms side by side, a wall between with a door of `door_cells` from row 4 up.
        let mut rows = Vec::new();
        rows.push("#".repeat(31));
        for r in 0..14 {
            let in_door = (3..3 + door_cells).contains(&r);
            let mid = if in_door { '.' } else { '#' };
            rows.push(format!("#{}{}{}#", ".".repeat(14), mid, ".".repeat(14)));
        }
        rows.push("#".repeat(31));
        let refs: Vec<&str> = rows.iter().map(String::as_str).collect();
        grid_of(&refs, 0.1)
    }

    #[test]
    fn between_two_rooms_the_path_goes_through_the_door_at_its_middle() {
        let grid = two_rooms(8);
        let params = UavPathParams {
            safety_radius_m: 0.3,
            ..UavPathParams::default()
        };
        let path = uav_path(
            &grid,
            Point2::new(0.45, 0.35),
            Point2::new(2.65, 1.25),
            &params,
        )
        .expect("a path through the door");
        assert!(path.min_clearance_m >= 0.3);
        // Where it crosses the wall (x = 1.55 m), it is mid-door: rows 4..12, y = 0.8 m.
        let crossing = path
            .waypoints_in_map
            .windows(2)
            .find(|w| w[0].x <= 1.55 && w[1].x >= 1.55)
            .expect("crosses the wall");
        let t = (1.55 - crossing[0].x) / (crossing[1].x - crossing[0].x);
        let y = crossing[0].y + t * (crossing[1].y - crossing[0].y);
        assert!((y - 0.8).abs() < 0.15, "crosses the wall at y = {y}");
    }

    #[test]
    fn a_door_narrower_than_the_drone_needs_is_a_clear_error() {
        let grid = two_rooms(4);
        let params = UavPathParams {
            safety_radius_m: 0.3,
            ..UavPathParams::default()
        };
        let err = uav_path(
            &grid,
            Point2::new(0.75, 0.75),
            Point2::new(2.35, 0.75),
            &params,
        )
        .expect_err("the door is 0.4 m wide");
        assert!(matches!(err, UavPathError::Unreachable { .. }), "{err}");
        assert!(err.to_string().contains("cannot be reached"));
        let err = uav_path(
            &grid,
            Point2::new(0.15, 0.15),
            Point2::new(2.35, 0.75),
            &params,
        )
        .expect_err("start in a corner");
        assert!(matches!(err, UavPathError::TooClose { what: "start", .. }));
    }

    #[test]
    fn unknown_space_is_no_place_to_fly() {
        // The corridor with its far half unknown: the goal there has no clearance.
        let mut grid = corridor();
        for r in 1..10 {
            for c in 20..39 {
                grid.data[r * 40 + c] = -1;
            }
        }
        let err = uav_path(
            &grid,
            Point2::new(0.55, 0.55),
            Point2::new(3.0, 0.55),
            &UavPathParams::default(),
        )
        .expect_err("unknown");
        assert!(matches!(err, UavPathError::TooClose { what: "goal", .. }));
    }

    /// Random rooms of clutter, random start and goal: every path found keeps the safety
    /// radius at every sample, before smoothing and after, also where it steps diagonally past
    /// a cell under the radius (the sample at the corner between two cells lies in a third).
    #[test]
    fn no_path_over_random_clutter_comes_nearer_than_the_safety_radius() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        let params = UavPathParams {
            safety_radius_m: 0.3,
            ..UavPathParams::default()
        };
        let mut paths = 0;
        for _ in 0..40 {
            let (cols, rows) = (48, 40);
            let mut cells = vec![vec!['.'; cols]; rows];
            for _ in 0..rng.random_range(6..16) {
                let (c, r) = (rng.random_range(0..cols), rng.random_range(0..rows));
                let (w, h) = (rng.random_range(1..5), rng.random_range(1..5));
                for row in cells.iter_mut().skip(r).take(h) {
                    for cell in row.iter_mut().skip(c).take(w) {
                        *cell = '#';
                    }
                }
            }
            for (r, row) in cells.iter_mut().enumerate() {
                for (c, cell) in row.iter_mut().enumerate() {
                    if r == 0 || c == 0 || r == rows - 1 || c == cols - 1 {
                        *cell = '#';
                    }
                }
            }
            let lines: Vec<String> = cells.iter().map(|r| r.iter().collect()).collect();
            let refs: Vec<&str> = lines.iter().map(String::as_str).collect();
            let grid = grid_of(&refs, 0.1);
            let bf = Brushfire::of_grid(&grid, Obstacles::OccupiedOrUnknown);
            let frame = *bf.frame();
            let safe: Vec<usize> = (0..frame.len())
                .filter(|&i| bf.clearance_m(i) >= params.safety_radius_m)
                .collect();
            if safe.len() < 2 {
                continue;
            }
            for _ in 0..10 {
                let pick = |rng: &mut rand_pcg::Pcg64| {
                    let centre = frame.center_in_map(safe[rng.random_range(0..safe.len())]);
                    let off = nalgebra::Vector2::new(
                        rng.random_range(-0.049..0.049),
                        rng.random_range(-0.049..0.049),
                    );
                    centre + off
                };
                let (start, goal) = (pick(&mut rng), pick(&mut rng));
                let Ok(path) = uav_path(&grid, start, goal, &params) else {
                    continue;
                };
                paths += 1;
                for clearance in [path.unsmoothed_min_clearance_m, path.min_clearance_m] {
                    assert!(
                        clearance >= params.safety_radius_m - 1e-9,
                        "{start} to {goal}: {clearance} m"
                    );
                }
                // Checked apart from the code's own measure: every 1/100 of a cell.
                for w in path.waypoints_in_map.windows(2) {
                    let n = ((w[1] - w[0]).norm() / 0.001).ceil() as usize;
                    for k in 0..=n {
                        let p = w[0] + (w[1] - w[0]) * (k as f64 / n.max(1) as f64);
                        let c = bf.clearance_at_m(p);
                        assert!(
                            c >= params.safety_radius_m - 1e-9,
                            "{start} to {goal}: {p} has {c} m"
                        );
                    }
                }
                assert_eq!(path.waypoints_in_map.first(), Some(&start));
                assert_eq!(path.waypoints_in_map.last(), Some(&goal));
            }
        }
        assert!(paths > 100, "only {paths} paths");
    }
}
