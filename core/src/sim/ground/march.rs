//! The ground's ray march: the first triangle of the heightfield a beam meets.
//!
//! A two-level 2D DDA (Amanatides & Woo): the ray walks the 8 x 8-cell tiles, and inside each
//! it keeps only the stretch where its height above the tile's best-fit plane lies within the
//! residuals of the tile's vertices (elsewhere it is above the ground, or below having met it).
//! Only the cells of that stretch are tested, each first against its highest vertex and then
//! exactly: along a ray the height above a triangle is linear, so the root is one division.

use nalgebra::{Point3, Vector3};

use super::{Ground, TILE};

/// Cells [`Ground::ray_hit_soon`] looks at.
pub const SOON_CELLS: usize = 3;

impl Ground {
    /// The first point where the ray meets the ground before `t_max`: distance and normal.
    pub fn ray_hit(
        &self,
        o: &Point3<f64>,
        d: &Vector3<f64>,
        t_max: f64,
    ) -> Option<(f64, Vector3<f64>)> {
        self.ray_hit_between(o, d, 0.0, t_max)
    }

    /// [`Ground::ray_hit`] for the part of the ray from `t_min` on, for a caller that knows the
    /// ray cannot meet the ground before `t_min` (distances still count from `o`). A ray that is
    /// under the ground at `t_min` hits there.
    pub fn ray_hit_between(
        &self,
        o: &Point3<f64>,
        d: &Vector3<f64>,
        t_min: f64,
        t_max: f64,
    ) -> Option<(f64, Vector3<f64>)> {
        let ray = Walk::new(o, d);
        // Only where the ray is inside the band of heights can it meet the ground.
        let eps = 1e-6;
        let (mut t0, mut t1) = (t_min.max(0.0), t_max);
        if ray.inv_dz == 0.0 {
            if o.z > self.max_z + eps || o.z < self.min_z - eps {
                return None;
            }
        } else {
            let ta = (self.max_z + eps - o.z) * ray.inv_dz;
            let tb = (self.min_z - eps - o.z) * ray.inv_dz;
            let (lo, hi) = if ta < tb { (ta, tb) } else { (tb, ta) };
            t0 = if lo > t0 { lo } else { t0 };
            t1 = if hi < t1 { hi } else { t1 };
        }
        if t0 >= t1 {
            return None;
        }
        if self.nx == 0 {
            return self.plane_hit(o, d, t0, t1);
        }
        // The part of [t0, t1] over the grid.
        let (gx0, gx1) = (self.x0, self.x0 + (self.nx - 1) as f64 * self.cell_m);
        let (gy0, gy1) = (self.y0, self.y0 + (self.ny - 1) as f64 * self.cell_m);
        let (mut g0, mut g1) = (t0, t1);
        for (oc, inv, lo, hi) in [(o.x, ray.inv_dx, gx0, gx1), (o.y, ray.inv_dy, gy0, gy1)] {
            if inv == 0.0 {
                if oc < lo || oc > hi {
                    g0 = f64::INFINITY;
                }
            } else {
                let (a, b) = ((lo - oc) * inv, (hi - oc) * inv);
                let (a, b) = if a < b { (a, b) } else { (b, a) };
                g0 = if a > g0 { a } else { g0 };
                g1 = if b < g1 { b } else { g1 };
            }
        }
        if g0 >= g1 {
            return self.plane_hit(o, d, t0, t1);
        }
        if let Some(hit) = self.plane_hit(o, d, t0, g0) {
            return Some(hit);
        }
        if let Some(hit) = self.march(o, d, &ray, g0, g1) {
            return Some(hit);
        }
        self.plane_hit(o, d, g1, t1)
    }

    /// A quick look at the few cells after `t_min` (at most [`SOON_CELLS`]), for a ray that is
    /// above the ground up to `t_min` and likely to meet it right after (the next beam of a
    /// LiDAR column): `Ok` with the hit, or `Err(t)` when there is none before `t`, from where
    /// [`Ground::ray_hit_between`] goes on.
    pub fn ray_hit_soon(
        &self,
        o: &Point3<f64>,
        d: &Vector3<f64>,
        t_min: f64,
        t_max: f64,
    ) -> Result<(f64, Vector3<f64>), f64> {
        let t_min = t_min.max(0.0);
        if self.nx == 0 || t_min >= t_max {
            return Err(t_min);
        }
        let (x, y) = (o.x + d.x * t_min, o.y + d.y * t_min);
        let (gx1, gy1) = (
            self.x0 + (self.nx - 1) as f64 * self.cell_m,
            self.y0 + (self.ny - 1) as f64 * self.cell_m,
        );
        // Well inside the grid only, so that the walk's cells are the ray's cells.
        let inside = |v: f64, lo: f64, hi: f64| v > lo + 1e-6 && v < hi - 1e-6;
        if !inside(x, self.x0, gx1) || !inside(y, self.y0, gy1) {
            return Err(t_min);
        }
        let ray = Walk::new(o, d);
        let cell_grid = Grid2 {
            x0: self.x0,
            y0: self.y0,
            size: self.cell_m,
            inv_size: self.inv_cell,
            nx: self.nx - 1,
            ny: self.ny - 1,
        };
        let down = d.z < 0.0;
        let mut cells = Dda::new(&cell_grid, &ray, t_min, t_max);
        let mut t_done = t_min;
        for _ in 0..SOON_CELLS {
            let Some((i, j, c0, c1)) = cells.next() else {
                return Err(t_done);
            };
            let z_low = o.z + d.z * if down { c1 } else { c0 };
            if let Some(hit) = self.cell_hit(i, j, o, d, &ray, c0, c1, z_low) {
                return Ok(hit);
            }
            t_done = c1;
        }
        Err(t_done)
    }

    fn plane_hit(
        &self,
        o: &Point3<f64>,
        d: &Vector3<f64>,
        t0: f64,
        t1: f64,
    ) -> Option<(f64, Vector3<f64>)> {
        if d.z >= 0.0 || t0 >= t1 {
            return None;
        }
        let t = (self.outside_z - o.z) / d.z;
        (t >= t0 && t < t1).then_some((t.max(0.0), Vector3::z()))
    }

    /// Tile walk over [t0, t1] (inside the grid), cell walk inside tiles the ray comes down into.
    fn march(
        &self,
        o: &Point3<f64>,
        d: &Vector3<f64>,
        ray: &Walk,
        t0: f64,
        t1: f64,
    ) -> Option<(f64, Vector3<f64>)> {
        let tile_m = self.cell_m * TILE as f64;
        let grid = |size: f64, inv_size: f64, nx: usize, ny: usize| Grid2 {
            x0: self.x0,
            y0: self.y0,
            size,
            inv_size,
            nx,
            ny,
        };
        let tile_grid = grid(
            tile_m,
            self.inv_cell / TILE as f64,
            self.tiles_x,
            self.tiles_y,
        );
        let cell_grid = grid(self.cell_m, self.inv_cell, self.nx - 1, self.ny - 1);
        let mut tiles = Dda::new(&tile_grid, ray, t0, t1);
        // The lowest point of a piece of the ray is its far end going down, its near end going up.
        let down = d.z < 0.0;
        let mut first = true;
        while let Some((tx, ty, s0, s1)) = tiles.next() {
            // Above the tile's plane the ray's height is linear in t: g(t) = g0 + g1 t. It can
            // only meet the tile where g lies within the vertices' residuals [lo, hi]; above
            // that it is over the ground, below it under (having met it, entering from above).
            let b = &self.tile_bounds[ty * self.tiles_x + tx];
            let g0 = o.z - (b.z + b.slope_x * (o.x - b.x) + b.slope_y * (o.y - b.y));
            let g1 = d.z - b.slope_x * d.x - b.slope_y * d.y;
            let (ga, gb) = (g0 + g1 * s0, g0 + g1 * s1);
            let (lo, hi) = (b.lo - 1e-6, b.hi + 1e-6);
            if ga > hi && gb > hi {
                first = false;
                continue;
            }
            if first && ga < lo {
                // The ray starts under the ground.
                let p = o + d * s0;
                return Some((s0, self.normal_at(p.x, p.y)));
            }
            first = false;
            let (mut s0, mut s1) = (s0, s1);
            if g1 != 0.0 {
                let inv = 1.0 / g1;
                let (ta, tb) = ((hi - g0) * inv, (lo - g0) * inv);
                let (ta, tb) = if ta < tb { (ta, tb) } else { (tb, ta) };
                s0 = if ta > s0 { ta } else { s0 };
                s1 = if tb + 1e-9 < s1 { tb + 1e-9 } else { s1 };
            }
            if s0 >= s1 {
                continue;
            }
            let mut cells = Dda::new(&cell_grid, ray, s0, s1);
            while let Some((i, j, c0, c1)) = cells.next() {
                let z_low = o.z + d.z * if down { c1 } else { c0 };
                if let Some(hit) = self.cell_hit(i, j, o, d, ray, c0, c1, z_low) {
                    return Some(hit);
                }
            }
        }
        None
    }

    /// The ray against the two triangles of cell (i, j) over [c0, c1], whose lowest point is at
    /// `z_low`. Skips the cell at once when the ray stays above its highest vertex (most cells);
    /// otherwise the height above the triangle is linear along each piece of the ray, so its
    /// root is one division.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn cell_hit(
        &self,
        i: usize,
        j: usize,
        o: &Point3<f64>,
        d: &Vector3<f64>,
        ray: &Walk,
        c0: f64,
        c1: f64,
        z_low: f64,
    ) -> Option<(f64, Vector3<f64>)> {
        let k = j * self.nx + i;
        let (Some(&h00), Some(&h10), Some(&h01), Some(&h11)) = (
            self.heights.get(k),
            self.heights.get(k + 1),
            self.heights.get(k + self.nx),
            self.heights.get(k + self.nx + 1),
        ) else {
            return None;
        };
        let top = fmax(fmax(h00, h10), fmax(h01, h11));
        if z_low > top as f64 {
            return None;
        }
        let (h00, h10, h01, h11) = (h00 as f64, h10 as f64, h01 as f64, h11 as f64);
        let inv = self.inv_cell;
        let u0 = (o.x + d.x * c0 - (self.x0 + i as f64 * self.cell_m)) * inv;
        let v0 = (o.y + d.y * c0 - (self.y0 + j as f64 * self.cell_m)) * inv;
        let (du, dv) = (d.x * inv, d.y * inv);
        // Above-ground height of the ray at t, over the lower (u + v <= 1) or upper triangle.
        let above = |t: f64, lower: bool| {
            let (u, v) = (u0 + du * (t - c0), v0 + dv * (t - c0));
            let h = if lower {
                h00 + u * (h10 - h00) + v * (h01 - h00)
            } else {
                h11 + (1.0 - u) * (h01 - h11) + (1.0 - v) * (h10 - h11)
            };
            o.z + d.z * t - h
        };
        let normal = |lower: bool| {
            let (gx, gy) = if lower {
                (h10 - h00, h01 - h00)
            } else {
                (h11 - h01, h11 - h10)
            };
            let (nx, ny) = (-gx * inv, -gy * inv);
            let scale = 1.0 / (nx * nx + ny * ny + 1.0).sqrt();
            Vector3::new(nx * scale, ny * scale, scale)
        };
        let (s0, ds) = (u0 + v0, du + dv);
        // Where the ray crosses the diagonal u + v = 1 (1 / (dx + dy) is precomputed).
        let tc = if ray.inv_dxy != 0.0 {
            c0 + (1.0 - s0) * self.cell_m * ray.inv_dxy
        } else {
            f64::INFINITY
        };
        let pieces = if tc > c0 && tc < c1 {
            [(c0, tc), (tc, c1)]
        } else {
            [(c0, c1), (c1, c1)]
        };
        for (n, &(ta, tb)) in pieces.iter().enumerate() {
            if tb <= ta && n > 0 {
                break;
            }
            let lower = s0 + ds * (0.5 * (ta + tb) - c0) <= 1.0;
            let fa = above(ta, lower);
            if fa <= 0.0 && n == 0 {
                // Already at or below the surface where this cell starts (a ray from underground,
                // or rounding at a cell edge): the hit is here.
                return Some((ta, normal(lower)));
            }
            let fb = above(tb, lower);
            if fb <= 0.0 {
                let t = if fa > 0.0 {
                    ta + (tb - ta) * fa / (fa - fb)
                } else {
                    ta
                };
                return Some((t, normal(lower)));
            }
        }
        None
    }
}

/// A ray's direction with its inverse, for grid walks.
struct Walk {
    ox: f64,
    oy: f64,
    dx: f64,
    dy: f64,
    /// 1 / d, or 0 along an axis the ray does not move on.
    inv_dx: f64,
    inv_dy: f64,
    inv_dz: f64,
    /// 1 / (dx + dy), or 0: for crossing a cell's diagonal.
    inv_dxy: f64,
}

impl Walk {
    fn new(o: &Point3<f64>, d: &Vector3<f64>) -> Walk {
        let inv = |v: f64| if v.abs() > 1e-12 { 1.0 / v } else { 0.0 };
        Walk {
            ox: o.x,
            oy: o.y,
            dx: d.x,
            dy: d.y,
            inv_dx: inv(d.x),
            inv_dy: inv(d.y),
            inv_dz: inv(d.z),
            inv_dxy: inv(d.x + d.y),
        }
    }
}

/// A square grid of `nx` x `ny` cells of `size` from (x0, y0).
struct Grid2 {
    x0: f64,
    y0: f64,
    size: f64,
    inv_size: f64,
    nx: usize,
    ny: usize,
}

/// 2D grid walk (Amanatides & Woo) of a ray over [t0, t1]: yields (i, j, t_enter, t_exit).
struct Dda {
    i: isize,
    j: isize,
    nx: isize,
    ny: isize,
    step_i: isize,
    step_j: isize,
    t_next_x: f64,
    t_next_y: f64,
    dt_x: f64,
    dt_y: f64,
    t: f64,
    t_end: f64,
}

impl Dda {
    #[inline]
    fn new(g: &Grid2, w: &Walk, t0: f64, t1: f64) -> Dda {
        // Truncation is floor here: negative positions clamp to cell 0 either way.
        let cell = |p: f64, origin: f64, n: usize| {
            (((p - origin) * g.inv_size).max(0.0) as isize).min(n as isize - 1)
        };
        let (px, py) = (w.ox + w.dx * t0, w.oy + w.dy * t0);
        let (i, j) = (cell(px, g.x0, g.nx), cell(py, g.y0, g.ny));
        let axis = |p: f64, inv: f64, origin: f64, c: isize| -> (isize, f64, f64) {
            if inv > 0.0 {
                (
                    1,
                    t0 + (origin + (c + 1) as f64 * g.size - p) * inv,
                    g.size * inv,
                )
            } else if inv < 0.0 {
                (
                    -1,
                    t0 + (origin + c as f64 * g.size - p) * inv,
                    -g.size * inv,
                )
            } else {
                (0, f64::INFINITY, f64::INFINITY)
            }
        };
        let (step_i, t_next_x, dt_x) = axis(px, w.inv_dx, g.x0, i);
        let (step_j, t_next_y, dt_y) = axis(py, w.inv_dy, g.y0, j);
        Dda {
            i,
            j,
            nx: g.nx as isize,
            ny: g.ny as isize,
            step_i,
            step_j,
            t_next_x,
            t_next_y,
            dt_x,
            dt_y,
            t: t0,
            t_end: t1,
        }
    }

    /// The next cell; the step is written as selects so that it compiles without a branch.
    #[inline]
    fn next(&mut self) -> Option<(usize, usize, f64, f64)> {
        if self.t >= self.t_end
            || self.i < 0
            || self.j < 0
            || self.i >= self.nx
            || self.j >= self.ny
        {
            return None;
        }
        let along_x = self.t_next_x < self.t_next_y;
        let mut exit = if along_x {
            self.t_next_x
        } else {
            self.t_next_y
        };
        exit = if exit > self.t_end { self.t_end } else { exit };
        exit = if exit < self.t { self.t } else { exit };
        let out = (self.i as usize, self.j as usize, self.t, exit);
        self.t = exit;
        self.i += if along_x { self.step_i } else { 0 };
        self.j += if along_x { 0 } else { self.step_j };
        self.t_next_x += if along_x { self.dt_x } else { 0.0 };
        self.t_next_y += if along_x { 0.0 } else { self.dt_y };
        Some(out)
    }
}

#[inline(always)]
fn fmax(a: f32, b: f32) -> f32 {
    if a > b { a } else { b }
}
