//! The map value `M(P_m)` and its gradient `∇M(P_m)` at a continuous point, by bilinear
//! interpolation of the four surrounding cells (seed 1, Eq. 4-5 use them; Kohlbrecher et al.
//! 2011, Eq. 6-8).
//!
//! Owns only the interpolation. The gradient is the correct derivative of the interpolant:
//! `dM/dx = (1-fy)(I1-I0) + fy(I3-I2)`, `dM/dy = (1-fx)(I2-I0) + fx(I3-I1)` (hector_mapping's
//! code swaps the weights, its issues #16 and #36).

use nalgebra::{Point2, Vector2};

use super::grid::{LogOddsGrid, floor_to_i64};

/// `M` at a world point and `∇M` in 1/metre. Cells are sampled at their centres: I0 = (x0, y0),
/// I1 = (x0+1, y0), I2 = (x0, y0+1), I3 = (x0+1, y0+1), with fx, fy the fractions past x0, y0.
#[inline(always)]
pub fn value_and_gradient(grid: &LogOddsGrid, point_in_world: Point2<f64>) -> (f64, Vector2<f64>) {
    let g = grid.to_grid(point_in_world);
    let (c, r) = (floor_to_i64(g.x), floor_to_i64(g.y));
    let fx = g.x - c as f64;
    let fy = g.y - r as f64;
    let [i0, i1, i2, i3] = grid.prob_quad(c, r).map(f64::from);
    let value = (1.0 - fy) * ((1.0 - fx) * i0 + fx * i1) + fy * ((1.0 - fx) * i2 + fx * i3);
    let d_dx = (1.0 - fy) * (i1 - i0) + fy * (i3 - i2);
    let d_dy = (1.0 - fx) * (i2 - i0) + fx * (i3 - i1);
    (value, Vector2::new(d_dx, d_dy) / grid.cell_m())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn random_grid(seed: u64) -> LogOddsGrid {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let mut grid = LogOddsGrid::new(0.1);
        grid.ensure_covers(Point2::new(0.0, 0.0), Point2::new(2.0, 2.0));
        for row in 0..20 {
            for col in 0..20 {
                grid.add_once(col, row, rng.random_range(-3.0..3.0), 1);
            }
        }
        grid
    }

    #[test]
    fn gradient_matches_finite_differences() {
        let grid = random_grid(3);
        let mut rng = rand_pcg::Pcg64::seed_from_u64(4);
        let h = 1e-6;
        for _ in 0..500 {
            let p = Point2::new(rng.random_range(0.2..1.8), rng.random_range(0.2..1.8));
            let (_, grad) = value_and_gradient(&grid, p);
            let fd = |d: Vector2<f64>| {
                (value_and_gradient(&grid, p + d).0 - value_and_gradient(&grid, p - d).0)
                    / (2.0 * h)
            };
            let fd_x = fd(Vector2::new(h, 0.0));
            let fd_y = fd(Vector2::new(0.0, h));
            // Skip points within h of a cell-centre line, where the interpolant has a kink.
            let g = grid.to_grid(p);
            let near_kink = |v: f64| (v - v.round()).abs() < 1e-4;
            if near_kink(g.x) || near_kink(g.y) {
                continue;
            }
            assert!((grad.x - fd_x).abs() < 1e-5, "{p}: {} vs {fd_x}", grad.x);
            assert!((grad.y - fd_y).abs() < 1e-5, "{p}: {} vs {fd_y}", grad.y);
        }
    }

    #[test]
    fn value_at_a_cell_centre_is_the_cell() {
        let grid = random_grid(5);
        let centre = Point2::new(0.75, 1.35);
        let [c, r] = grid.cell_of(centre);
        let (v, _) = value_and_gradient(&grid, centre);
        assert!((v - f64::from(grid.prob(c, r))).abs() < 1e-6);
    }
}
