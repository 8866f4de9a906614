//! Where the robot can stand: a 2D grid over the registered map, each cell free, an obstacle,
//! a step, or never seen, with its clearance to the nearest obstacle.
//!
//! Owns [`TraversabilityGrid`] and its [`TraversabilityParams`]. Built from the robot's own
//! [`VoxelMap`] (never from the simulator's world) and the map's coarse ground estimate. Does not
//! own path costs ([`super::CostField`]) or searches. Rebuilt whole from the map on each call (a
//! 60 m x 60 m site at 0.1 m takes tens of milliseconds, see the tests); no incremental update
//! from `changes_since` yet.
//!
//! Per cell (the points of the map that fall in its column):
//! 1. Local ground: the lowest point no higher than the coarse ground (the map's
//!    [`crate::map::GroundGrid`], 1 m cells) plus [`GROUND_BAND_M`]; without one, the coarse
//!    ground.
//! 2. Obstacle: a point between `step_height_m` and `body_top_m` above the local ground (what
//!    the body would hit; lower is stepped over, higher, such as a scaffold deck, is walked
//!    under).
//! 3. Roofed: seen ground with a point between `body_top_m` and `roof_below_m` above it (a
//!    ceiling, a door's lintel, a scaffold's deck, a tree's crown). The body would fit, but the
//!    robot's centre does not go there: it keeps the dog out of buildings (through their doors)
//!    and from under structures it cannot see the top of. Not an obstacle for clearance.
//! 4. Step: two 4-neighbours that both have their own ground differ by more than
//!    `step_height_m` (a kerb, a pit's edge, a pallet whose top is all the sensor saw).
//! 5. Unknown: no point at body height or below within `seen_gap_m` (the sensor never looked).
//!    [`UnknownPolicy`] says whether such cells are forbidden or cost more; within
//!    `robot_blind_radius_m` of the robot they are allowed (the LiDAR cannot see the ground
//!    right under the robot).
//!
//! Clearance: the exact Euclidean distance from the cell's centre to the nearest obstacle or
//! step cell, less half a cell (the obstacle's point may lie anywhere in its cell), so it never
//! overstates. The grid also keeps which 0.25 m cubes of each column above the ground hold a
//! point ([`Columns`]), for the lines of sight of the viewpoints ([`super::sight`]).
//! A cell is traversable when its clearance is at least `robot_radius_m` (the
//! inflation by the robot's footprint) and it is neither roofed nor forbidden unknown space.

use nalgebra::Point2;

use super::PlanError;
use super::clearance::distance_transform_m;
use super::sight::Columns;
use crate::map::VoxelMap;

/// How far above the coarse ground a point may be and still be taken for the ground of its
/// cell: the 1 m coarse estimate follows slopes and bumps to within a few centimetres, and a
/// pallet or a kerb higher than this is caught by the step check instead.
pub const GROUND_BAND_M: f32 = 0.3;

/// Largest grid built (cells): 16 Mi cells = a 400 m x 400 m site at 0.1 m, ~200 MB.
const MAX_CELLS: usize = 1 << 24;

/// What to do with cells the sensor never saw.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum UnknownPolicy {
    /// Never plan through them (except near the robot): safe on a site with trenches.
    Forbid,
    /// Plan through them at `factor` times the cost of a seen cell (>= 1).
    Cost { factor: f32 },
}

/// Settings of the grid, defaults for seed 0's dog ([`crate::sim::RobotParams::dog`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct TraversabilityParams {
    /// Cell edge. 0.1 m: two map voxels, the dog's radius is four cells, and a 60 m x 60 m
    /// site is 360 000 cells.
    pub cell_m: f64,
    /// Points lower than this above the local ground are stepped over, and neighbouring ground
    /// may differ by this much. 0.10 m: the dog's step height.
    pub step_height_m: f64,
    /// Points higher than this above the ground pass over the robot. 1.0 m: the dog's body top
    /// is at 0.6 m, its LiDAR on top at 0.75 m, and it tilts in its scanning motion.
    pub body_top_m: f64,
    /// A point between `body_top_m` and this above the ground makes its cell roofed (see the
    /// module doc). 4.0 m: over a storey's ceiling (2.6-3.5 m) and a door's lintel (2.3 m),
    /// under what stands clear of a site (crane booms, power lines). Equal to `body_top_m`:
    /// nothing is roofed.
    pub roof_below_m: f64,
    /// The robot as a disc: the inflation radius. 0.4 m: the dog's body (half extents
    /// 0.35 m x 0.15 m) fits a disc of 0.38 m at any heading.
    pub robot_radius_m: f64,
    /// Cells never seen. Default forbid: a hole looks like unseen ground.
    pub unknown: UnknownPolicy,
    /// Unseen cells this close to a seen one count as seen. 0.5 m: ground returns 10 m out lie
    /// about 1 m apart (OS1-128 rings, 0.35 deg apart, from 0.6 m height).
    pub seen_gap_m: f64,
    /// Unseen cells this close to the robot are allowed. 1.5 m: the OS1 at 0.6 m height, 22.5
    /// deg down, sees no ground nearer than 1.45 m, and the robot stands there.
    pub robot_blind_radius_m: f64,
}

impl Default for TraversabilityParams {
    fn default() -> Self {
        Self {
            cell_m: 0.1,
            step_height_m: 0.10,
            body_top_m: 1.0,
            roof_below_m: 4.0,
            robot_radius_m: 0.4,
            unknown: UnknownPolicy::Forbid,
            seen_gap_m: 0.5,
            robot_blind_radius_m: 1.5,
        }
    }
}

impl TraversabilityParams {
    /// Checks every setting; [`TraversabilityGrid::build`] calls it.
    pub fn validate(&self) -> Result<(), PlanError> {
        let bad = |field, value, reason| {
            Err(PlanError::InvalidConfig {
                field,
                value,
                reason,
            })
        };
        if !(self.cell_m >= 0.01 && self.cell_m <= 5.0) {
            return bad("cell_m", self.cell_m, "must be in 0.01..=5");
        }
        if !(self.step_height_m >= 0.0 && self.step_height_m < self.body_top_m) {
            return bad(
                "step_height_m",
                self.step_height_m,
                "must be in 0..body_top_m",
            );
        }
        if !(self.roof_below_m.is_finite() && self.roof_below_m >= self.body_top_m) {
            return bad(
                "roof_below_m",
                self.roof_below_m,
                "must be finite and >= body_top_m",
            );
        }
        if !(self.robot_radius_m.is_finite() && self.robot_radius_m >= 0.0) {
            return bad("robot_radius_m", self.robot_radius_m, "must be >= 0");
        }
        for (field, v) in [
            ("seen_gap_m", self.seen_gap_m),
            ("robot_blind_radius_m", self.robot_blind_radius_m),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(field, v, "must be >= 0");
            }
        }
        if let UnknownPolicy::Cost { factor } = self.unknown
            && !(factor.is_finite() && factor >= 1.0)
        {
            return bad("unknown.factor", f64::from(factor), "must be >= 1");
        }
        Ok(())
    }
}

/// What a cell is, from the map's points alone.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
pub enum CellClass {
    /// Seen ground, nothing at body height.
    Free,
    /// A point at body height.
    Obstacle,
    /// The ground jumps by more than a step to a neighbour.
    Step,
    /// Seen, nothing at body height, but something overhead below `roof_below_m` (indoors,
    /// under a deck or a crown): not stood on, no obstacle to the body.
    Roofed,
    /// Never seen (see [`UnknownPolicy`]).
    Unknown,
}

/// The grid (see the module doc). Cells are row-major from `origin_in_map` (the min corner),
/// index `row * cols + col`.
#[derive(Debug, Clone)]
pub struct TraversabilityGrid {
    params: TraversabilityParams,
    origin_in_map: Point2<f64>,
    cols: usize,
    rows: usize,
    class: Vec<CellClass>,
    ground_z_m: Vec<f32>,
    /// Which 0.25 m cubes above the ground hold a point: lines of sight ([`super::sight`]).
    columns: Columns,
    clearance_m: Vec<f32>,
    /// Cost multiplier of standing in the cell from the unknown policy: 1 seen, the policy's
    /// factor for unseen, infinite for forbidden.
    unknown_factor: Vec<f32>,
    map_version: u64,
}

impl TraversabilityGrid {
    /// The grid over the map's region of interest (or, without one, the points' extent and the
    /// robot, plus a metre), with unknown space allowed around `robot_in_map`.
    pub fn build(
        map: &VoxelMap,
        robot_in_map: Point2<f64>,
        params: &TraversabilityParams,
    ) -> Result<TraversabilityGrid, PlanError> {
        let (min, max) = match &map.config().roi {
            Some(roi) => (
                Point2::new(roi.min_m[0], roi.min_m[1]),
                Point2::new(roi.max_m[0], roi.max_m[1]),
            ),
            None => {
                let (mut lo, mut hi) = (robot_in_map, robot_in_map);
                for chunk in map.chunks() {
                    for p in &chunk.positions_m {
                        let (x, y) = (f64::from(p[0]), f64::from(p[1]));
                        lo = Point2::new(lo.x.min(x), lo.y.min(y));
                        hi = Point2::new(hi.x.max(x), hi.y.max(y));
                    }
                }
                (lo.map(|v| v - 1.0), hi.map(|v| v + 1.0))
            }
        };
        Self::build_in(map, robot_in_map, min, max, params)
    }

    /// The grid over the box `min_in_map`..`max_in_map`.
    pub fn build_in(
        map: &VoxelMap,
        robot_in_map: Point2<f64>,
        min_in_map: Point2<f64>,
        max_in_map: Point2<f64>,
        params: &TraversabilityParams,
    ) -> Result<TraversabilityGrid, PlanError> {
        params.validate()?;
        let cell_m = params.cell_m;
        let span = |lo: f64, hi: f64| ((hi - lo) / cell_m).ceil().max(1.0);
        let (cols_f, rows_f) = (
            span(min_in_map.x, max_in_map.x),
            span(min_in_map.y, max_in_map.y),
        );
        let cells = cols_f * rows_f;
        if cells.is_nan() || cells > MAX_CELLS as f64 {
            return Err(PlanError::GridTooLarge {
                cols: cols_f as usize,
                rows: rows_f as usize,
            });
        }
        let (cols, rows) = (cols_f as usize, rows_f as usize);
        let n = cols * rows;
        let raster = map.ground().raster(
            min_in_map.x,
            min_in_map.y,
            min_in_map.x + cols_f * cell_m,
            min_in_map.y + rows_f * cell_m,
        );
        let mut coarse_m = vec![0.0f32; n];
        for (i, z) in coarse_m.iter_mut().enumerate() {
            let (x, y) = center(min_in_map, cell_m, cols, i);
            *z = raster
                .height_at(x, y)
                .ok_or(PlanError::NoGround { points: map.len() })?;
        }
        let cell_of = |p: &[f32; 3]| -> Option<usize> {
            let c = (f64::from(p[0]) - min_in_map.x) / cell_m;
            let r = (f64::from(p[1]) - min_in_map.y) / cell_m;
            (c >= 0.0 && r >= 0.0 && c < cols_f && r < rows_f)
                .then(|| r as usize * cols + c as usize)
        };
        // Pass 1: the local ground, the lowest ground-like point of each cell.
        let mut own_ground = vec![f32::INFINITY; n];
        for chunk in map.chunks() {
            for p in &chunk.positions_m {
                if let Some(i) = cell_of(p)
                    && p[2] <= coarse_m[i] + GROUND_BAND_M
                {
                    own_ground[i] = own_ground[i].min(p[2]);
                }
            }
        }
        let ground_z_m: Vec<f32> = own_ground
            .iter()
            .zip(&coarse_m)
            .map(|(&own, &coarse)| if own.is_finite() { own } else { coarse })
            .collect();
        // Pass 2: points at body height, and which cells were seen at all.
        let (step, top) = (params.step_height_m as f32, params.body_top_m as f32);
        let roof = params.roof_below_m as f32;
        let mut class = vec![CellClass::Unknown; n];
        let mut roofed = vec![false; n];
        let mut columns = Columns::new(min_in_map, cols_f * cell_m, rows_f * cell_m);
        for chunk in map.chunks() {
            for p in &chunk.positions_m {
                let Some(i) = cell_of(p) else { continue };
                let above = p[2] - ground_z_m[i];
                columns.mark(f64::from(p[0]), f64::from(p[1]), f64::from(above));
                if above > step && above <= top {
                    class[i] = CellClass::Obstacle;
                } else if above <= top && class[i] == CellClass::Unknown {
                    class[i] = CellClass::Free;
                } else if above > top && above <= roof {
                    roofed[i] = true;
                }
            }
        }
        for (k, &r) in class.iter_mut().zip(&roofed) {
            if r && matches!(*k, CellClass::Free | CellClass::Unknown) {
                *k = CellClass::Roofed;
            }
        }
        // Steps between 4-neighbours with ground of their own.
        for r in 0..rows {
            for c in 0..cols {
                let i = r * cols + c;
                for j in [
                    (c + 1 < cols).then_some(i + 1),
                    (r + 1 < rows).then_some(i + cols),
                ]
                .into_iter()
                .flatten()
                {
                    if own_ground[i].is_finite()
                        && own_ground[j].is_finite()
                        && (own_ground[i] - own_ground[j]).abs() > step
                    {
                        for k in [i, j] {
                            if class[k] != CellClass::Obstacle {
                                class[k] = CellClass::Step;
                            }
                        }
                    }
                }
            }
        }
        // Unseen gaps next to seen cells count as seen ground.
        let to_seen_m =
            distance_transform_m(cols, rows, cell_m, |i| class[i] != CellClass::Unknown);
        let gap = params.seen_gap_m as f32;
        for (k, d) in class.iter_mut().zip(&to_seen_m) {
            if *k == CellClass::Unknown && *d <= gap {
                *k = CellClass::Free;
            }
        }
        let blocked = |i: usize| matches!(class[i], CellClass::Obstacle | CellClass::Step);
        let half_cell = (0.5 * cell_m) as f32;
        let clearance_m: Vec<f32> = distance_transform_m(cols, rows, cell_m, blocked)
            .into_iter()
            .map(|d| (d - half_cell).max(0.0))
            .collect();
        let blind2 = params.robot_blind_radius_m * params.robot_blind_radius_m;
        let unknown_factor = (0..n)
            .map(|i| {
                if class[i] != CellClass::Unknown {
                    return 1.0;
                }
                let (x, y) = center(min_in_map, cell_m, cols, i);
                let (dx, dy) = (x - robot_in_map.x, y - robot_in_map.y);
                match params.unknown {
                    _ if dx * dx + dy * dy <= blind2 => 1.0,
                    UnknownPolicy::Forbid => f32::INFINITY,
                    UnknownPolicy::Cost { factor } => factor,
                }
            })
            .collect();
        Ok(TraversabilityGrid {
            params: params.clone(),
            origin_in_map: min_in_map,
            cols,
            rows,
            class,
            ground_z_m,
            columns,
            clearance_m,
            unknown_factor,
            map_version: map.version(),
        })
    }

    pub fn params(&self) -> &TraversabilityParams {
        &self.params
    }

    pub fn cols(&self) -> usize {
        self.cols
    }

    pub fn rows(&self) -> usize {
        self.rows
    }

    pub fn len(&self) -> usize {
        self.class.len()
    }

    pub fn is_empty(&self) -> bool {
        self.class.is_empty()
    }

    pub fn cell_m(&self) -> f64 {
        self.params.cell_m
    }

    /// The min corner of cell 0, map frame.
    pub fn origin_in_map(&self) -> Point2<f64> {
        self.origin_in_map
    }

    /// The map version the grid was built from.
    pub fn map_version(&self) -> u64 {
        self.map_version
    }

    /// The cell a map-frame point falls in, None outside the grid.
    pub fn cell_of(&self, point_in_map: Point2<f64>) -> Option<usize> {
        let c = (point_in_map.x - self.origin_in_map.x) / self.params.cell_m;
        let r = (point_in_map.y - self.origin_in_map.y) / self.params.cell_m;
        (c >= 0.0 && r >= 0.0 && c < self.cols as f64 && r < self.rows as f64)
            .then(|| r as usize * self.cols + c as usize)
    }

    /// (col, row) of a cell.
    pub fn col_row(&self, cell: usize) -> (usize, usize) {
        (cell % self.cols, cell / self.cols)
    }

    /// The centre of a cell, map frame.
    pub fn center_in_map(&self, cell: usize) -> Point2<f64> {
        let (x, y) = center(self.origin_in_map, self.params.cell_m, self.cols, cell);
        Point2::new(x, y)
    }

    pub fn class(&self, cell: usize) -> CellClass {
        self.class[cell]
    }

    /// Distance to the nearest obstacle or step cell, metres (infinite when there is none).
    pub fn clearance_m(&self, cell: usize) -> f32 {
        self.clearance_m[cell]
    }

    /// The local ground height of a cell, map frame z.
    pub fn ground_z_m(&self, cell: usize) -> f32 {
        self.ground_z_m[cell]
    }

    /// Which cubes above the ground hold a point, for lines of sight.
    pub fn columns(&self) -> &Columns {
        &self.columns
    }

    /// The unknown policy's cost factor of the cell (1 for seen cells, infinite: forbidden).
    pub fn unknown_factor(&self, cell: usize) -> f32 {
        self.unknown_factor[cell]
    }

    /// Whether the robot may stand in the cell: clearance at least its radius, not roofed, not
    /// forbidden.
    pub fn is_traversable(&self, cell: usize) -> bool {
        f64::from(self.clearance_m[cell]) >= self.params.robot_radius_m
            && self.class[cell] != CellClass::Roofed
            && self.unknown_factor[cell].is_finite()
    }

    /// [`Self::is_traversable`] at a map-frame point (false outside the grid).
    pub fn traversable_at(&self, point_in_map: Point2<f64>) -> bool {
        self.cell_of(point_in_map)
            .is_some_and(|c| self.is_traversable(c))
    }

    /// The centre of the traversable cell nearest to `point_in_map` within `radius_m` (the point
    /// itself when the robot may stand there); None when there is none.
    pub fn nearest_traversable(
        &self,
        point_in_map: Point2<f64>,
        radius_m: f64,
    ) -> Option<Point2<f64>> {
        if self.traversable_at(point_in_map) {
            return Some(point_in_map);
        }
        let cell_m = self.params.cell_m;
        let reach = (radius_m / cell_m).ceil() as i64;
        let c0 = ((point_in_map.x - self.origin_in_map.x) / cell_m).floor() as i64;
        let r0 = ((point_in_map.y - self.origin_in_map.y) / cell_m).floor() as i64;
        let mut best: Option<(f64, Point2<f64>)> = None;
        for r in (r0 - reach).max(0)..(r0 + reach + 1).min(self.rows as i64) {
            for c in (c0 - reach).max(0)..(c0 + reach + 1).min(self.cols as i64) {
                let i = r as usize * self.cols + c as usize;
                if !self.is_traversable(i) {
                    continue;
                }
                let p = self.center_in_map(i);
                let d = (p - point_in_map).norm();
                if d <= radius_m && best.is_none_or(|(bd, _)| d < bd) {
                    best = Some((d, p));
                }
            }
        }
        best.map(|(_, p)| p)
    }

    /// The 8-neighbours of a cell inside the grid, with the step length in cells (1 or sqrt 2).
    pub(crate) fn neighbours(&self, cell: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        const D: [(i64, i64, f64); 8] = [
            (1, 0, 1.0),
            (-1, 0, 1.0),
            (0, 1, 1.0),
            (0, -1, 1.0),
            (1, 1, std::f64::consts::SQRT_2),
            (-1, 1, std::f64::consts::SQRT_2),
            (1, -1, std::f64::consts::SQRT_2),
            (-1, -1, std::f64::consts::SQRT_2),
        ];
        let (c, r) = ((cell % self.cols) as i64, (cell / self.cols) as i64);
        let (cols, rows) = (self.cols as i64, self.rows as i64);
        D.iter().filter_map(move |&(dc, dr, len)| {
            let (nc, nr) = (c + dc, r + dr);
            (nc >= 0 && nr >= 0 && nc < cols && nr < rows).then(|| ((nr * cols + nc) as usize, len))
        })
    }

    /// Which cells the robot can reach from `start_in_map` over traversable cells
    /// (8-connected); all false when the start is not traversable.
    pub fn reachable_from(&self, start_in_map: Point2<f64>) -> Vec<bool> {
        let mut seen = vec![false; self.len()];
        let Some(start) = self
            .cell_of(start_in_map)
            .filter(|&c| self.is_traversable(c))
        else {
            return seen;
        };
        seen[start] = true;
        let mut stack = vec![start];
        while let Some(c) = stack.pop() {
            for (n, _) in self.neighbours(c) {
                if !seen[n] && self.is_traversable(n) {
                    seen[n] = true;
                    stack.push(n);
                }
            }
        }
        seen
    }
}

fn center(origin: Point2<f64>, cell_m: f64, cols: usize, i: usize) -> (f64, f64) {
    (
        origin.x + ((i % cols) as f64 + 0.5) * cell_m,
        origin.y + ((i / cols) as f64 + 0.5) * cell_m,
    )
}
