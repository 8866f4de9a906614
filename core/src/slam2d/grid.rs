//! One level of the multi-resolution map: a dense log-odds occupancy grid that grows on demand.
//!
//! Owns the cell storage (log-odds, the matching probability `M`, and which scan last touched a
//! cell), the cache of `M` by log-odds value that spares the updates most of their `exp`, the
//! box of observed cells, the world <-> cell transforms, growth, and the update of
//! one cell or of a Bresenham line of them. Cells are axis-aligned with the world; the grid's
//! corner is always a whole number of cells from the world origin, so that the levels of
//! [`super::MultiResolutionMap`] stay aligned. Does not own interpolation ([`super::bilinear`])
//! or which cells a scan updates ([`super::ray_update`]).

use nalgebra::{Point2, Vector2};

/// Cells added on a side when the grid grows: growth is rare and copying is cheap.
const GROW_CELLS: i64 = 128;
/// Log-odds are clamped to this magnitude so that a cell seen wrong for a while can recover.
const LOG_ODDS_LIMIT: f32 = 8.0;

/// `x.floor() as i64`, without the call into libm that `floor` is on x86-64's baseline (no
/// SSE4.1): exact for every `f64`, saturating like `as` (NaN gives 0).
#[inline]
pub fn floor_to_i64(x: f64) -> i64 {
    let toward_zero = x as i64;
    toward_zero.saturating_sub(i64::from((toward_zero as f64) > x))
}

/// The bits a cell of probability `p` stores: zero for 0.5, and exactly reversible.
#[inline]
fn encode_prob(p: f32) -> u32 {
    p.to_bits() ^ 0.5f32.to_bits()
}

#[inline]
fn decode_prob(bits: u32) -> f32 {
    f32::from_bits(bits ^ 0.5f32.to_bits())
}

/// The words of a cell (see [`LogOddsGrid`]'s `cells`).
const LOG_ODDS: usize = 0;
const PROB: usize = 1;
const STAMP: usize = 2;

/// Adds `delta` to a cell's log-odds (clamped), updates its `M` and marks it changed by update
/// `stamp`. A cell already at the limit keeps its probability: no `exp` for it.
#[inline]
fn add_to_cell(cell: &mut [u32; 3], delta: f32, stamp: u32, probs: &mut ProbCache) {
    let old = f32::from_bits(cell[LOG_ODDS]);
    let l = (old + delta).clamp(-LOG_ODDS_LIMIT, LOG_ODDS_LIMIT);
    if l != old || cell[STAMP] == 0 {
        cell[LOG_ODDS] = l.to_bits();
        cell[PROB] = probs.encoded_prob(l);
    }
    cell[STAMP] = stamp;
}

/// [`ProbCache`] has `2^PROB_CACHE_BITS` entries.
const PROB_CACHE_BITS: u32 = 8;
const PROB_CACHE_SIZE: usize = 1 << PROB_CACHE_BITS;

/// The encoded `M` of the log-odds values met lately, so that a map update calls `exp` once per
/// value rather than once per cell: the cells a beam frees take the same few values (0, one
/// free step, two, ...), each the same float however many cells reach it. Direct-mapped on the
/// log-odds' bits; an entry holds them and `M`'s bits, so a hit gives exactly what `exp` would.
#[derive(Debug, Clone)]
struct ProbCache {
    entries: Box<[(u32, u32); PROB_CACHE_SIZE]>,
}

impl Default for ProbCache {
    fn default() -> Self {
        // Log-odds 0 maps to 0.5, encoded as 0: the zeroed entries are already right.
        Self {
            entries: Box::new([(0, 0); PROB_CACHE_SIZE]),
        }
    }
}

impl ProbCache {
    #[inline]
    fn encoded_prob(&mut self, l: f32) -> u32 {
        let bits = l.to_bits();
        // Fibonacci hashing: the top bits of the product spread nearby values apart.
        let slot = (bits.wrapping_mul(0x9E37_79B9) >> (32 - PROB_CACHE_BITS)) as usize;
        let entry = &mut self.entries[slot];
        if entry.0 != bits {
            *entry = (bits, encode_prob(1.0 - 1.0 / (1.0 + l.exp())));
        }
        entry.1
    }
}

/// A dense occupancy grid in log-odds, axis-aligned with the world frame.
#[derive(Debug)]
pub struct LogOddsGrid {
    cell_m: f64,
    /// Cell index (in whole cells from the world origin) of this grid's cell (0, 0).
    origin_cell: [i64; 2],
    width: usize,
    height: usize,
    /// Each cell's three words, together so that a ray's update touches one cache line:
    /// - its log-odds (f32 bits),
    /// - `M`, its occupancy probability, 0.5 where nothing is known, stored as its bits XOR
    ///   those of 0.5 ([`encode_prob`]),
    /// - the map update (1-based) that last changed it; 0 = never observed.
    ///
    /// An unknown cell is all zero bits, so a new or grown grid is zeroed memory, which the
    /// allocator can hand out untouched: cells the robot never sees cost no page.
    cells: Vec<[u32; 3]>,
    /// A box (columns, then rows, inclusive) that holds every observed cell; empty when
    /// `lo > hi`.
    observed_lo: [i64; 2],
    observed_hi: [i64; 2],
    probs: ProbCache,
}

impl Clone for LogOddsGrid {
    /// Copies the observed box only: every other cell is unknown, all zero bits, and stays
    /// untouched zeroed memory in the copy as in the original (a submap sized for what its scans
    /// can reach is mostly never seen; copying all of it cost a page fault per 4 KiB).
    fn clone(&self) -> Self {
        let mut cells = vec![[0; 3]; self.cells.len()];
        if let Some((lo, hi)) = self.observed_box() {
            let (c0, c1) = (lo[0] as usize, hi[0] as usize + 1);
            for row in lo[1] as usize..=hi[1] as usize {
                let range = row * self.width + c0..row * self.width + c1;
                cells[range.clone()].copy_from_slice(&self.cells[range]);
            }
        }
        Self {
            cell_m: self.cell_m,
            origin_cell: self.origin_cell,
            width: self.width,
            height: self.height,
            cells,
            observed_lo: self.observed_lo,
            observed_hi: self.observed_hi,
            probs: self.probs.clone(),
        }
    }
}

impl LogOddsGrid {
    /// An empty grid (every cell unknown) with square cells of `cell_m`.
    pub fn new(cell_m: f64) -> Self {
        Self {
            cell_m,
            origin_cell: [0, 0],
            width: 0,
            height: 0,
            cells: Vec::new(),
            observed_lo: [i64::MAX, i64::MAX],
            observed_hi: [i64::MIN, i64::MIN],
            probs: ProbCache::default(),
        }
    }

    /// An unknown grid of exactly the cells that hold the world box (no room to grow into),
    /// for a map whose extent is known before it is drawn.
    pub fn covering(cell_m: f64, min_in_world: Point2<f64>, max_in_world: Point2<f64>) -> Self {
        let mut grid = Self::new(cell_m);
        let lo = grid.cell_of(min_in_world);
        let hi = grid.cell_of(max_in_world);
        let width = (hi[0] - lo[0] + 1).max(0) as usize;
        let height = (hi[1] - lo[1] + 1).max(0) as usize;
        grid.origin_cell = lo;
        grid.width = width;
        grid.height = height;
        grid.cells = vec![[0; 3]; width * height];
        grid
    }

    pub fn cell_m(&self) -> f64 {
        self.cell_m
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    /// World position of the corner of cell (0, 0).
    pub fn origin_m(&self) -> Vector2<f64> {
        Vector2::new(
            self.origin_cell[0] as f64 * self.cell_m,
            self.origin_cell[1] as f64 * self.cell_m,
        )
    }

    /// Continuous grid coordinates of a world point, with cell centres at whole numbers.
    pub fn to_grid(&self, point_in_world: Point2<f64>) -> Vector2<f64> {
        (point_in_world.coords - self.origin_m()) / self.cell_m - Vector2::new(0.5, 0.5)
    }

    /// The cell (column, row) containing a world point; it may lie outside the grid.
    pub fn cell_of(&self, point_in_world: Point2<f64>) -> [i64; 2] {
        let g = (point_in_world.coords - self.origin_m()) / self.cell_m;
        [floor_to_i64(g.x), floor_to_i64(g.y)]
    }

    fn index(&self, col: i64, row: i64) -> Option<usize> {
        (col >= 0 && row >= 0 && (col as usize) < self.width && (row as usize) < self.height)
            .then(|| row as usize * self.width + col as usize)
    }

    /// `M` of a cell: its occupancy probability, 0.5 outside the grid or where unobserved.
    #[inline]
    pub fn prob(&self, col: i64, row: i64) -> f32 {
        self.index(col, row)
            .map_or(0.5, |i| decode_prob(self.cells[i][PROB]))
    }

    /// `M` of the four cells (col, row), (col + 1, row), (col, row + 1), (col + 1, row + 1), as
    /// [`Self::prob`] gives each: what bilinear interpolation reads, with one bounds test where
    /// all four lie inside the grid (Gauss-Newton's inner loop).
    #[inline(always)]
    pub fn prob_quad(&self, col: i64, row: i64) -> [f32; 4] {
        let inside = col >= 0
            && row >= 0
            && ((col + 1) as usize) < self.width
            && ((row + 1) as usize) < self.height;
        if !inside {
            return self.prob_quad_at_edge(col, row);
        }
        let i = row as usize * self.width + col as usize;
        let j = i + self.width;
        let (below, above) = (&self.cells[i..i + 2], &self.cells[j..j + 2]);
        [below[0], below[1], above[0], above[1]].map(|cell| decode_prob(cell[PROB]))
    }

    /// [`Self::prob_quad`] where some of the four cells lie outside the grid: rare, so kept out
    /// of the inner loop.
    #[cold]
    #[inline(never)]
    fn prob_quad_at_edge(&self, col: i64, row: i64) -> [f32; 4] {
        [
            self.prob(col, row),
            self.prob(col + 1, row),
            self.prob(col, row + 1),
            self.prob(col + 1, row + 1),
        ]
    }

    /// Row `row`'s `M` with unobserved cells as 0 (not 0.5): what a correlative matcher scores,
    /// so that a pose cannot win by putting a scan where the map saw nothing.
    pub fn observed_prob_row(&self, row: usize) -> impl Iterator<Item = f32> + '_ {
        let range = if row < self.height {
            row * self.width..(row + 1) * self.width
        } else {
            0..0
        };
        self.cells[range].iter().map(|cell| {
            if cell[STAMP] == 0 {
                0.0
            } else {
                decode_prob(cell[PROB])
            }
        })
    }

    /// Columns and rows (inclusive) of a box that holds every observed cell, or `None` when no
    /// cell is.
    pub fn observed_box(&self) -> Option<([i64; 2], [i64; 2])> {
        (self.observed_lo[0] <= self.observed_hi[0] && self.observed_lo[1] <= self.observed_hi[1])
            .then_some((self.observed_lo, self.observed_hi))
    }

    fn note_observed(&mut self, a: [i64; 2], b: [i64; 2]) {
        for k in 0..2 {
            self.observed_lo[k] = self.observed_lo[k].min(a[k]).min(b[k]);
            self.observed_hi[k] = self.observed_hi[k].max(a[k]).max(b[k]);
        }
    }

    /// The cell's log-odds (0 where unobserved or outside).
    pub fn log_odds(&self, col: i64, row: i64) -> f32 {
        self.index(col, row)
            .map_or(0.0, |i| f32::from_bits(self.cells[i][LOG_ODDS]))
    }

    /// Whether any map update touched the cell.
    pub fn is_observed(&self, col: i64, row: i64) -> bool {
        self.index(col, row)
            .is_some_and(|i| self.cells[i][STAMP] != 0)
    }

    /// Adds `delta` log-odds to a cell unless update `stamp` already changed it; returns whether
    /// it did. The cell must lie inside the grid (see [`Self::ensure_covers`]).
    #[inline]
    pub fn add_once(&mut self, col: i64, row: i64, delta: f32, stamp: u32) -> bool {
        let Some(i) = self.index(col, row) else {
            return false;
        };
        if self.cells[i][STAMP] == stamp {
            return false;
        }
        add_to_cell(&mut self.cells[i], delta, stamp, &mut self.probs);
        self.note_observed([col, row], [col, row]);
        true
    }

    /// Adds `delta` log-odds, as [`Self::add_once`], to the first `count` cells of the
    /// Bresenham line from `start` towards `end` (never `end` itself). Both ends must lie inside
    /// the grid (then so does the line); otherwise nothing changes.
    pub fn add_once_along(
        &mut self,
        start: [i64; 2],
        end: [i64; 2],
        count: usize,
        delta: f32,
        stamp: u32,
    ) {
        let (Some(mut i), Some(_)) = (self.index(start[0], start[1]), self.index(end[0], end[1]))
        else {
            return;
        };
        if count > 0 {
            self.note_observed(start, end);
        }
        // Bresenham's all-octant walk, by raster index alone: it takes one step per cell of the
        // longer axis, so the cells before `end` are exactly that many.
        let dx = (end[0] - start[0]).abs();
        let dy = -(end[1] - start[1]).abs();
        let step_x: isize = if end[0] >= start[0] { 1 } else { -1 };
        let step_y = if end[1] >= start[1] { 1 } else { -1 } * self.width as isize;
        let steps = dx.max(-dy) as usize;
        let mut err = dx + dy;
        for _ in 0..count.min(steps) {
            let cell = &mut self.cells[i];
            if cell[STAMP] != stamp {
                add_to_cell(cell, delta, stamp, &mut self.probs);
            }
            let e2 = 2 * err;
            if e2 >= dy {
                err += dy;
                i = i.wrapping_add_signed(step_x);
            }
            if e2 <= dx {
                err += dx;
                i = i.wrapping_add_signed(step_y);
            }
        }
    }

    /// Grows the grid (keeping its content) so that it holds every cell of the world box.
    pub fn ensure_covers(&mut self, min_in_world: Point2<f64>, max_in_world: Point2<f64>) {
        let lo = self.cell_of(min_in_world);
        let hi = self.cell_of(max_in_world);
        let inside = self.width > 0
            && lo[0] >= 0
            && lo[1] >= 0
            && (hi[0] as usize) < self.width
            && (hi[1] as usize) < self.height;
        if inside {
            return;
        }
        let (old_lo, old_hi) = if self.width == 0 {
            (lo, hi)
        } else {
            ([0, 0], [self.width as i64 - 1, self.height as i64 - 1])
        };
        // Grow by a margin and by half the present size, so that growth is amortised.
        let grow = [
            GROW_CELLS.max(self.width as i64 / 2),
            GROW_CELLS.max(self.height as i64 / 2),
        ];
        let empty = self.width == 0;
        let new_lo = [
            if empty || lo[0] < old_lo[0] {
                lo[0] - grow[0]
            } else {
                old_lo[0]
            },
            if empty || lo[1] < old_lo[1] {
                lo[1] - grow[1]
            } else {
                old_lo[1]
            },
        ];
        let new_hi = [
            if empty || hi[0] > old_hi[0] {
                hi[0] + grow[0]
            } else {
                old_hi[0]
            },
            if empty || hi[1] > old_hi[1] {
                hi[1] + grow[1]
            } else {
                old_hi[1]
            },
        ];
        // Keep the old content where it was when the grid had some.
        let (new_lo, new_hi) = if self.width == 0 {
            (new_lo, new_hi)
        } else {
            (
                [new_lo[0].min(0), new_lo[1].min(0)],
                [
                    new_hi[0].max(self.width as i64 - 1),
                    new_hi[1].max(self.height as i64 - 1),
                ],
            )
        };
        let width = (new_hi[0] - new_lo[0] + 1) as usize;
        let height = (new_hi[1] - new_lo[1] + 1) as usize;
        let mut cells = vec![[0; 3]; width * height];
        for row in 0..self.height {
            let src = row * self.width;
            let dst = (row as i64 - new_lo[1]) as usize * width + (-new_lo[0]) as usize;
            cells[dst..dst + self.width].copy_from_slice(&self.cells[src..src + self.width]);
        }
        if self.observed_box().is_some() {
            for (k, shift) in new_lo.iter().enumerate() {
                self.observed_lo[k] -= shift;
                self.observed_hi[k] -= shift;
            }
        }
        self.origin_cell = [
            self.origin_cell[0] + new_lo[0],
            self.origin_cell[1] + new_lo[1],
        ];
        self.width = width;
        self.height = height;
        self.cells = cells;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn growing_keeps_cells_at_their_world_place() {
        let mut grid = LogOddsGrid::new(0.1);
        grid.ensure_covers(Point2::new(0.0, 0.0), Point2::new(1.0, 1.0));
        let p = Point2::new(0.55, 0.25);
        let [c, r] = grid.cell_of(p);
        assert!(grid.add_once(c, r, 2.0, 1));
        grid.ensure_covers(Point2::new(-50.0, -30.0), Point2::new(40.0, 2.0));
        let [c2, r2] = grid.cell_of(p);
        assert_eq!(grid.log_odds(c2, r2), 2.0);
        assert!(grid.is_observed(c2, r2));
        assert!(grid.prob(c2, r2) > 0.85);
        assert!(grid.cell_of(Point2::new(-50.0, -30.0))[0] >= 0);
        assert_eq!(grid.observed_box(), Some(([c2, r2], [c2, r2])));
    }

    #[test]
    fn a_covering_grid_holds_its_box_exactly() {
        let grid = LogOddsGrid::covering(0.1, Point2::new(-1.02, 0.33), Point2::new(2.0, 0.91));
        assert_eq!(grid.cell_of(Point2::new(-1.02, 0.33)), [0, 0]);
        let [c, r] = grid.cell_of(Point2::new(2.0, 0.91));
        assert_eq!(
            [c as usize + 1, r as usize + 1],
            [grid.width(), grid.height()]
        );
        assert_eq!(grid.prob(0, 0), 0.5);
        assert!(!grid.is_observed(c, r));
    }

    #[test]
    fn a_cell_changes_once_per_update() {
        let mut grid = LogOddsGrid::new(0.05);
        grid.ensure_covers(Point2::new(0.0, 0.0), Point2::new(1.0, 1.0));
        assert!(grid.add_once(3, 4, 1.0, 7));
        assert!(!grid.add_once(3, 4, 1.0, 7));
        assert!(grid.add_once(3, 4, 1.0, 8));
        assert_eq!(grid.log_odds(3, 4), 2.0);
    }

    #[test]
    fn floor_to_i64_is_floor() {
        for x in [
            0.0, -0.0, 0.5, -0.5, 1.0, -1.0, 2.999_999, -2.000_001, 1e-300, -1e-300, 7.0e15,
            -7.0e15, 1e30, -1e30,
        ] {
            assert_eq!(floor_to_i64(x), x.floor() as i64, "{x}");
        }
        assert_eq!(floor_to_i64(f64::NAN), 0);
        assert_eq!(floor_to_i64(f64::NEG_INFINITY), i64::MIN);
    }

    /// Inside, on every edge and corner, and off the grid, the four cells read at once are
    /// what four reads of [`LogOddsGrid::prob`] give.
    #[test]
    fn four_cells_read_at_once_are_four_reads() {
        let mut grid = LogOddsGrid::covering(0.1, Point2::new(0.0, 0.0), Point2::new(0.59, 0.39));
        let (w, h) = (grid.width() as i64, grid.height() as i64);
        for (k, (c, r)) in (0..w).flat_map(|c| (0..h).map(move |r| (c, r))).enumerate() {
            grid.add_once(c, r, (k as f32 * 0.37).sin() * 4.0, 1);
        }
        for c in -2..=w + 1 {
            for r in -2..=h + 1 {
                let four =
                    [(c, r), (c + 1, r), (c, r + 1), (c + 1, r + 1)].map(|(c, r)| grid.prob(c, r));
                assert_eq!(grid.prob_quad(c, r), four, "({c}, {r})");
            }
        }
    }

    /// A cached `M` is exactly what `exp` gives, for values met again and for values that
    /// share a slot.
    #[test]
    fn cached_probabilities_are_exact() {
        let mut probs = ProbCache::default();
        let exact = |l: f32| encode_prob(1.0 - 1.0 / (1.0 + l.exp()));
        let values: Vec<f32> = (-2000..=2000).map(|k| k as f32 * 0.004).collect();
        for _ in 0..2 {
            for &l in &values {
                assert_eq!(probs.encoded_prob(l), exact(l), "{l}");
            }
        }
        assert_eq!(probs.encoded_prob(0.0), exact(0.0));
        assert_eq!(probs.encoded_prob(-0.0), exact(-0.0));
    }

    /// A copy holds every cell the original does, inside the observed box and out (unknown),
    /// and takes updates of its own.
    #[test]
    fn a_copy_is_the_grid() {
        let mut grid = LogOddsGrid::covering(0.1, Point2::new(0.0, 0.0), Point2::new(2.99, 1.99));
        grid.add_once_along([3, 2], [20, 15], 30, -0.4, 1);
        assert!(grid.add_once(20, 15, 2.2, 1));
        assert!(grid.add_once(4, 17, 1.1, 2));
        let mut copy = grid.clone();
        let (w, h) = (grid.width() as i64, grid.height() as i64);
        for c in -1..=w {
            for r in -1..=h {
                assert_eq!(copy.log_odds(c, r), grid.log_odds(c, r), "({c}, {r})");
                assert_eq!(copy.prob(c, r), grid.prob(c, r), "({c}, {r})");
                assert_eq!(copy.is_observed(c, r), grid.is_observed(c, r), "({c}, {r})");
            }
        }
        assert_eq!(copy.observed_box(), grid.observed_box());
        assert!(copy.add_once(28, 1, 1.0, 3));
        assert!(copy.is_observed(28, 1) && !grid.is_observed(28, 1));
    }

    #[test]
    fn outside_cells_are_unknown() {
        let grid = LogOddsGrid::new(0.05);
        assert_eq!(grid.prob(-1, 5), 0.5);
        assert!(!grid.is_observed(0, 0));
    }
}
