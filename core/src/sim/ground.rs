//! The ground: a triangulated heightfield with gentle undulations and a few cm of roughness.
//!
//! Owns the heights (one per grid vertex, every cell split into two triangles along its
//! u + v = 1 diagonal), [`Ground::height_at`] (what `Terrain::ground_height_m` answers), the
//! per-tile bounds the ray march skips by, and (in `march`) [`Ground::ray_hit`], the first
//! triangle a beam meets. Both read the same triangles, so a ray hit lies on `height_at` to
//! rounding. Beyond the grid the ground is the flat plane `z = outside_z` (the heights taper to
//! it at the grid's border, so there is no step). Rays that leave the band between the lowest
//! and highest vertex never walk the grid: a beam pointing up from above the ground costs a few
//! comparisons.

use nalgebra::Vector3;
use rand::{Rng, RngExt};

use super::config::GroundConfig;

mod march;

/// Cells per tile side (the march skips whole tiles).
const TILE: usize = 8;

/// The ground surface. `Ground::flat(z)` is the plane z everywhere (for hand-made worlds).
#[derive(Debug, Clone, PartialEq)]
pub struct Ground {
    x0: f64,
    y0: f64,
    cell_m: f64,
    inv_cell: f64,
    /// Vertices per row and per column (0 for a flat ground).
    nx: usize,
    ny: usize,
    heights: Vec<f32>,
    tiles_x: usize,
    tiles_y: usize,
    /// Each tile's best-fit plane and how far its vertices lie below and above it.
    tile_bounds: Vec<TileBounds>,
    min_z: f64,
    max_z: f64,
    outside_z: f64,
    /// Steepest slope of any triangle (rise over run): the ground's Lipschitz constant.
    max_slope: f64,
}

impl Ground {
    /// The plane `z = z_m` everywhere.
    pub fn flat(z_m: f64) -> Ground {
        Ground {
            x0: 0.0,
            y0: 0.0,
            cell_m: 1.0,
            inv_cell: 1.0,
            nx: 0,
            ny: 0,
            heights: Vec::new(),
            tiles_x: 0,
            tiles_y: 0,
            tile_bounds: Vec::new(),
            min_z: z_m,
            max_z: z_m,
            outside_z: z_m,
            max_slope: 0.0,
        }
    }

    /// A heightfield over the square `[-half, half]^2`, `half = region / 2 + margin`, with its
    /// height at the origin at zero.
    pub fn generate<R: Rng>(config: &GroundConfig, region_size_m: f64, rng: &mut R) -> Ground {
        let half = region_size_m * 0.5 + config.margin_m;
        let cell = config.cell_size_m;
        let n_cells = ((2.0 * half / cell).ceil() as usize).max(1);
        let n = n_cells + 1;
        let x0 = -(n_cells as f64) * cell * 0.5;
        // Three long waves of random direction and phase; amplitudes 50/30/20 % of the peak.
        let waves: Vec<(f64, f64, f64, f64)> = [(1.0, 0.5), (0.7, 0.3), (1.45, 0.2)]
            .iter()
            .map(|&(scale, share)| {
                let wavelength =
                    config.undulation_wavelength_m * scale * rng.random_range(0.85..1.15);
                let heading: f64 = rng.random_range(0.0..std::f64::consts::TAU);
                let phase: f64 = rng.random_range(0.0..std::f64::consts::TAU);
                let k = std::f64::consts::TAU / wavelength;
                (
                    k * heading.cos(),
                    k * heading.sin(),
                    phase,
                    share * config.undulation_amplitude_m,
                )
            })
            .collect();
        let wave = |x: f64, y: f64| {
            waves
                .iter()
                .map(|&(kx, ky, ph, a)| a * (kx * x + ky * y + ph).cos())
                .sum::<f64>()
        };
        let at_origin = wave(0.0, 0.0);
        let taper_m = config.margin_m.min(30.0).max(cell);
        let edge = (n_cells as f64) * cell * 0.5;
        let window = |c: f64| {
            let s = ((edge - c.abs()) / taper_m).clamp(0.0, 1.0);
            s * s * (3.0 - 2.0 * s)
        };
        // cos(kx x + ky y + phase) = cos(kx x) cos(ky y + phase) - sin(kx x) sin(ky y + phase):
        // the trigonometry is done once per row and once per column.
        let coords: Vec<f64> = (0..n).map(|i| x0 + i as f64 * cell).collect();
        let along = |k: usize, phase: bool| -> Vec<(f64, f64)> {
            coords
                .iter()
                .map(|&c| {
                    let (kx, ky, ph, _) = waves[k];
                    let arg = if phase { ky * c + ph } else { kx * c };
                    (arg.cos(), arg.sin())
                })
                .collect()
        };
        let cols: Vec<Vec<(f64, f64)>> = (0..waves.len()).map(|k| along(k, false)).collect();
        let rows: Vec<Vec<(f64, f64)>> = (0..waves.len()).map(|k| along(k, true)).collect();
        let windows: Vec<f64> = coords.iter().map(|&c| window(c)).collect();
        let mut heights = Vec::with_capacity(n * n);
        for j in 0..n {
            for i in 0..n {
                let mut h = -at_origin;
                for k in 0..waves.len() {
                    let ((cx, sx), (cy, sy)) = (cols[k][i], rows[k][j]);
                    h += waves[k].3 * (cx * cy - sx * sy);
                }
                if config.roughness_m > 0.0 {
                    h += rng.random_range(-config.roughness_m..=config.roughness_m);
                }
                heights.push((h * windows[i] * windows[j]) as f32);
            }
        }
        // The undulation is zero at the origin, so the start is at z = 0 give or take roughness.
        Ground::from_heights(x0, x0, cell, n, n, heights, 0.0)
    }

    /// A heightfield from vertex heights (row-major, `heights[j * nx + i]` at
    /// `(x0 + i cell, y0 + j cell)`), flat `outside_z` beyond.
    pub fn from_heights(
        x0: f64,
        y0: f64,
        cell_m: f64,
        nx: usize,
        ny: usize,
        heights: Vec<f32>,
        outside_z: f64,
    ) -> Ground {
        if nx < 2 || ny < 2 || heights.len() != nx * ny || cell_m <= 0.0 {
            return Ground::flat(outside_z);
        }
        let tiles_x = (nx - 1).div_ceil(TILE);
        let tiles_y = (ny - 1).div_ceil(TILE);
        let mut tile_bounds = Vec::with_capacity(tiles_x * tiles_y);
        for ty in 0..tiles_y {
            for tx in 0..tiles_x {
                let (i0, i1) = (tx * TILE, ((tx + 1) * TILE).min(nx - 1));
                let (j0, j1) = (ty * TILE, ((ty + 1) * TILE).min(ny - 1));
                tile_bounds.push(TileBounds::fit(
                    &heights,
                    nx,
                    (i0, i1),
                    (j0, j1),
                    x0,
                    y0,
                    cell_m,
                ));
            }
        }
        let (mut min_z, mut max_z) = (outside_z, outside_z);
        for &h in &heights {
            min_z = min_z.min(h as f64);
            max_z = max_z.max(h as f64);
        }
        let mut max_slope_sq = 0.0f64;
        for j in 0..ny - 1 {
            for i in 0..nx - 1 {
                let h = |i: usize, j: usize| heights[j * nx + i] as f64;
                let (h00, h10, h01, h11) = (h(i, j), h(i + 1, j), h(i, j + 1), h(i + 1, j + 1));
                for (gx, gy) in [(h10 - h00, h01 - h00), (h11 - h01, h11 - h10)] {
                    max_slope_sq = max_slope_sq.max(gx * gx + gy * gy);
                }
            }
        }
        Ground {
            max_slope: max_slope_sq.sqrt() / cell_m,
            x0,
            y0,
            cell_m,
            inv_cell: 1.0 / cell_m,
            nx,
            ny,
            heights,
            tiles_x,
            tiles_y,
            tile_bounds,
            min_z,
            max_z,
            outside_z,
        }
    }

    /// The steepest rise over run of the surface anywhere (0 for flat ground): heights at two
    /// points differ by at most this times their horizontal distance.
    pub fn max_slope(&self) -> f64 {
        self.max_slope
    }

    /// Lowest and highest ground anywhere.
    pub fn z_range(&self) -> (f64, f64) {
        (self.min_z, self.max_z)
    }

    #[inline]
    fn h(&self, i: usize, j: usize) -> f64 {
        self.heights[j * self.nx + i] as f64
    }

    /// Cell index and the position inside it, or `None` outside the grid.
    #[inline]
    fn locate(&self, x: f64, y: f64) -> Option<(usize, usize, f64, f64)> {
        if self.nx < 2 || self.ny < 2 {
            return None;
        }
        let gx = (x - self.x0) * self.inv_cell;
        let gy = (y - self.y0) * self.inv_cell;
        let (cx, cy) = ((self.nx - 1) as f64, (self.ny - 1) as f64);
        if !(0.0..=cx).contains(&gx) || !(0.0..=cy).contains(&gy) {
            return None;
        }
        // gx, gy >= 0 here, so truncation is floor.
        let i = (gx as usize).min(self.nx - 2);
        let j = (gy as usize).min(self.ny - 2);
        Some((i, j, gx - i as f64, gy - j as f64))
    }

    /// Height of the surface at (x, y).
    pub fn height_at(&self, x: f64, y: f64) -> f64 {
        let Some((i, j, u, v)) = self.locate(x, y) else {
            return self.outside_z;
        };
        if u + v <= 1.0 {
            let h00 = self.h(i, j);
            h00 + u * (self.h(i + 1, j) - h00) + v * (self.h(i, j + 1) - h00)
        } else {
            let h11 = self.h(i + 1, j + 1);
            h11 + (1.0 - u) * (self.h(i, j + 1) - h11) + (1.0 - v) * (self.h(i + 1, j) - h11)
        }
    }

    /// Upward unit normal of the surface at (x, y).
    pub fn normal_at(&self, x: f64, y: f64) -> Vector3<f64> {
        let Some((i, j, u, v)) = self.locate(x, y) else {
            return Vector3::z();
        };
        let c = self.cell_m;
        let (gx, gy) = if u + v <= 1.0 {
            let h00 = self.h(i, j);
            ((self.h(i + 1, j) - h00) / c, (self.h(i, j + 1) - h00) / c)
        } else {
            let h11 = self.h(i + 1, j + 1);
            ((h11 - self.h(i, j + 1)) / c, (h11 - self.h(i + 1, j)) / c)
        };
        Vector3::new(-gx, -gy, 1.0).normalize()
    }

    /// Lowest and highest ground over a set of points (e.g. a footprint's corners and inside).
    pub fn range_over(&self, points: impl IntoIterator<Item = (f64, f64)>) -> (f64, f64) {
        points
            .into_iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (x, y)| {
                let h = self.height_at(x, y);
                (lo.min(h), hi.max(h))
            })
    }

    /// Lowest and highest ground under an oriented rectangle, sampled at the cell size.
    pub fn range_under_rect(
        &self,
        center: (f64, f64),
        half: (f64, f64),
        yaw_rad: f64,
    ) -> (f64, f64) {
        let (c, s) = (yaw_rad.cos(), yaw_rad.sin());
        let step = self.cell_m.max(0.1);
        let nu = ((2.0 * half.0 / step).ceil() as usize).clamp(1, 400);
        let nv = ((2.0 * half.1 / step).ceil() as usize).clamp(1, 400);
        let points = (0..=nu).flat_map(move |a| {
            (0..=nv).map(move |b| {
                let u = -half.0 + 2.0 * half.0 * a as f64 / nu as f64;
                let v = -half.1 + 2.0 * half.1 * b as f64 / nv as f64;
                (center.0 + c * u - s * v, center.1 + s * u + c * v)
            })
        });
        self.range_over(points)
    }
}

/// A tile's best-fit plane `z + slope_x (x - x0) + slope_y (y - y0)` (through its centre
/// (x0, y0)) and the lowest and highest residual of its vertices. Inside a triangle the
/// surface's residual is linear, so the vertices bound it.
#[derive(Debug, Clone, Copy, PartialEq)]
struct TileBounds {
    x: f64,
    y: f64,
    z: f64,
    slope_x: f64,
    slope_y: f64,
    lo: f64,
    hi: f64,
}

impl TileBounds {
    fn fit(
        heights: &[f32],
        nx: usize,
        (i0, i1): (usize, usize),
        (j0, j1): (usize, usize),
        x0: f64,
        y0: f64,
        cell: f64,
    ) -> TileBounds {
        let (ic, jc) = (0.5 * (i0 + i1) as f64, 0.5 * (j0 + j1) as f64);
        let (mut n, mut sum, mut sxh, mut syh, mut sxx, mut syy) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        for j in j0..=j1 {
            for i in i0..=i1 {
                let (u, v, h) = (
                    (i as f64 - ic) * cell,
                    (j as f64 - jc) * cell,
                    heights[j * nx + i] as f64,
                );
                n += 1.0;
                sum += h;
                sxh += u * h;
                syh += v * h;
                sxx += u * u;
                syy += v * v;
            }
        }
        // A regular grid: the x and y slopes decouple.
        let slope_x = if sxx > 0.0 { sxh / sxx } else { 0.0 };
        let slope_y = if syy > 0.0 { syh / syy } else { 0.0 };
        let (x, y, z) = (x0 + ic * cell, y0 + jc * cell, sum / n);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for j in j0..=j1 {
            for i in i0..=i1 {
                let plane =
                    z + slope_x * (x0 + i as f64 * cell - x) + slope_y * (y0 + j as f64 * cell - y);
                let r = heights[j * nx + i] as f64 - plane;
                lo = lo.min(r);
                hi = hi.max(r);
            }
        }
        TileBounds {
            x,
            y,
            z,
            slope_x,
            slope_y,
            lo,
            hi,
        }
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::Point3;
    use rand::SeedableRng;
    use rand_pcg::Pcg64;

    use super::*;

    fn rough_ground() -> Ground {
        let config = GroundConfig {
            roughness_m: 0.05,
            margin_m: 20.0,
            ..GroundConfig::default()
        };
        Ground::generate(&config, 40.0, &mut Pcg64::seed_from_u64(3))
    }

    #[test]
    fn a_ray_straight_down_hits_the_ground_at_its_height() {
        let ground = rough_ground();
        for k in 0..200 {
            let (x, y) = (-25.0 + 0.37 * k as f64, 13.0 - 0.21 * k as f64);
            let (t, n) = ground
                .ray_hit(&Point3::new(x, y, 10.0), &-Vector3::z(), 100.0)
                .unwrap();
            assert!(
                (10.0 - t - ground.height_at(x, y)).abs() < 1e-9,
                "at ({x}, {y})"
            );
            assert!(n.z > 0.9);
        }
        assert!(
            ground.height_at(0.0, 0.0).abs() < 0.06,
            "start is near z = 0"
        );
    }

    #[test]
    fn shallow_rays_land_on_the_surface_they_report() {
        let ground = rough_ground();
        let origin = Point3::new(0.5, -0.3, ground.height_at(0.5, -0.3) + 0.6);
        for k in 0..360 {
            let az = k as f64 * std::f64::consts::TAU / 360.0;
            let el = -0.01 - 0.3 * (k % 7) as f64 / 7.0;
            let d = Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
            let Some((t, _)) = ground.ray_hit(&origin, &d, 500.0) else {
                panic!("ray {k} misses the ground")
            };
            let p = origin + d * t;
            assert!(
                (p.z - ground.height_at(p.x, p.y)).abs() < 1e-6,
                "ray {k}: {} vs {}",
                p.z,
                ground.height_at(p.x, p.y)
            );
            // Nothing nearer: the ray is above the ground just before the hit.
            let q = origin + d * (t * 0.98);
            assert!(q.z > ground.height_at(q.x, q.y));
        }
    }

    #[test]
    fn the_ground_meets_the_flat_plane_beyond_the_grid() {
        let ground = rough_ground();
        assert_eq!(ground.height_at(500.0, 0.0), 0.0);
        assert!(
            ground.height_at(39.9, 0.0).abs() < 1e-3,
            "tapered at the border"
        );
        let (t, _) = ground
            .ray_hit(
                &Point3::new(0.0, 0.0, 2.0),
                &Vector3::new(1.0, 0.0, -0.002).normalize(),
                2000.0,
            )
            .unwrap();
        assert!(t > 900.0, "hits the plane far away, {t}");
        assert!(
            ground
                .ray_hit(
                    &Point3::new(0.0, 0.0, 2.0),
                    &Vector3::new(1.0, 0.0, 0.1).normalize(),
                    2000.0
                )
                .is_none()
        );
    }
}
