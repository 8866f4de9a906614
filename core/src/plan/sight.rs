//! Whether a place to stand sees a scaffold's face, or something solid stands between: lines
//! of sight through the map's points, for [`super::scan_points`].
//!
//! Owns [`Columns`] (which 0.25 m cube of each 0.25 m column above the ground holds a point
//! of the map, built with the traversability grid) and [`face_in_sight`]. From the LiDAR
//! ([`SENSOR_HEIGHT_M`] above the ground where the robot stands), rays go to the face at three
//! places along it and three heights; the face is in sight when at least [`RAYS_NEEDED`] reach
//! it without passing through an occupied cube. A building's walls, floor slabs and inner
//! walls stop every ray; a scaffold, a fence, a pole or a person in between lets most through
//! (the cubes of its tubes are few along a ray), and a hoarding or a container is looked
//! over. Space the map never saw lets rays through: what was not seen is not assumed solid.
//! Cubes inside the scaffold's own footprint, and the last [`NEAR_FACE_M`] before the face,
//! do not count: a face is not hidden by its own tubes or by the wall it is tied to.

use nalgebra::Point2;

use super::TraversabilityGrid;
use crate::types::Footprint;

/// The LiDAR above the ground, metres: seed 0's dog carries its OS1 at about 0.75 m.
const SENSOR_HEIGHT_M: f64 = 0.75;
/// Edge of the cubes. 0.25 m: a wall seen from 20 m (returns 12 cm apart) fills them, the
/// tubes of a scaffold fill few of those a ray crosses.
const CUBE_M: f64 = 0.25;
/// Points this low above their ground are ground, not obstacles to a line of sight.
const ABOVE_GROUND_M: f64 = 0.3;
/// Cubes of a column: 128 of 0.25 m, 32 m above the ground (the map's ROI ends 30 m above the
/// start).
const LEVELS: usize = 128;
/// Heights of the rays' ends on the face, as fractions of the scaffold's height (at least
/// [`MIN_TARGET_M`] up).
const TARGET_HEIGHTS: [f64; 3] = [0.3, 0.55, 0.8];
const MIN_TARGET_M: f64 = 1.2;
/// Rays of the nine that must reach the face. 2: one ray through a window or past a corner is
/// not a view; two of nine are, and a scaffold in between stops about half of them.
const RAYS_NEEDED: usize = 2;
/// A ray ends this far before the face: 0.25 m, where the scaffold's outer tubes and the wall
/// it is tied to (0.15-0.3 m off) stand.
const NEAR_FACE_M: f64 = 0.25;
/// Steps along a ray: 0.1 m, under half a cube.
const RAY_STEP_M: f64 = 0.1;

/// Which cubes of each column above the ground hold a point (see the module doc).
#[derive(Debug, Clone)]
pub struct Columns {
    origin_in_map: Point2<f64>,
    cols: usize,
    rows: usize,
    /// Per column, bit `k`: a point between `k` and `k + 1` cubes above its ground.
    bits: Vec<u128>,
}

impl Columns {
    /// Empty columns over the box from `origin_in_map`, `width_m` x `height_m`.
    pub fn new(origin_in_map: Point2<f64>, width_m: f64, height_m: f64) -> Columns {
        let cols = (width_m / CUBE_M).ceil().max(1.0) as usize;
        let rows = (height_m / CUBE_M).ceil().max(1.0) as usize;
        Columns {
            origin_in_map,
            cols,
            rows,
            bits: vec![0; cols * rows],
        }
    }

    fn column(&self, x_m: f64, y_m: f64) -> Option<usize> {
        let c = (x_m - self.origin_in_map.x) / CUBE_M;
        let r = (y_m - self.origin_in_map.y) / CUBE_M;
        (c >= 0.0 && r >= 0.0 && c < self.cols as f64 && r < self.rows as f64)
            .then(|| r as usize * self.cols + c as usize)
    }

    fn level(above_ground_m: f64) -> Option<u32> {
        (above_ground_m >= ABOVE_GROUND_M && above_ground_m < LEVELS as f64 * CUBE_M)
            .then(|| (above_ground_m / CUBE_M) as u32)
    }

    /// Marks the cube of a point `above_ground_m` over the ground at map (x, y).
    pub fn mark(&mut self, x_m: f64, y_m: f64, above_ground_m: f64) {
        if let (Some(i), Some(k)) = (self.column(x_m, y_m), Self::level(above_ground_m)) {
            self.bits[i] |= 1u128 << k;
        }
    }

    /// Whether the cube at map (x, y), `above_ground_m` over the ground, holds a point.
    pub fn occupied(&self, x_m: f64, y_m: f64, above_ground_m: f64) -> bool {
        match (self.column(x_m, y_m), Self::level(above_ground_m)) {
            (Some(i), Some(k)) => self.bits[i] & (1u128 << k) != 0,
            _ => false,
        }
    }
}

/// Whether standing at `from_in_map` the LiDAR sees the face through `face_points_in_map`
/// (points on it, map frame) of the scaffold with footprint `own`, `height_m` tall: at least
/// [`RAYS_NEEDED`] rays to those points at [`TARGET_HEIGHTS`] pass no occupied cube.
pub fn face_in_sight(
    grid: &TraversabilityGrid,
    from_in_map: Point2<f64>,
    face_points_in_map: &[Point2<f64>],
    own: &Footprint,
    height_m: f64,
) -> bool {
    let Some(from_cell) = grid.cell_of(from_in_map) else {
        return false;
    };
    let sensor_z = f64::from(grid.ground_z_m(from_cell)) + SENSOR_HEIGHT_M;
    let mut through = 0;
    for &to in face_points_in_map {
        let Some(to_cell) = grid.cell_of(to) else {
            continue;
        };
        let ground_z = f64::from(grid.ground_z_m(to_cell));
        for fraction in TARGET_HEIGHTS {
            let to_z = ground_z + (fraction * height_m).max(MIN_TARGET_M);
            if ray_clear(grid, (from_in_map, sensor_z), (to, to_z), own) {
                through += 1;
                if through >= RAYS_NEEDED {
                    return true;
                }
            }
        }
    }
    false
}

/// Whether the ray from `from` to `to` (map x, y and z) passes no occupied cube, outside
/// `own` and short of [`NEAR_FACE_M`] before `to`.
fn ray_clear(
    grid: &TraversabilityGrid,
    (from, from_z): (Point2<f64>, f64),
    (to, to_z): (Point2<f64>, f64),
    own: &Footprint,
) -> bool {
    let length_m = (to - from).norm();
    let columns = grid.columns();
    let mut at_m = RAY_STEP_M;
    while at_m < length_m - NEAR_FACE_M {
        let t = at_m / length_m;
        let p = from + (to - from) * t;
        at_m += RAY_STEP_M;
        if own.contains(p.x, p.y, 0.0) {
            continue;
        }
        let Some(cell) = grid.cell_of(p) else {
            continue;
        };
        let z = from_z + (to_z - from_z) * t;
        if columns.occupied(p.x, p.y, z - f64::from(grid.ground_z_m(cell))) {
            return false;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cube_is_marked_by_its_column_and_height_above_the_ground() {
        let mut c = Columns::new(Point2::new(-1.0, -1.0), 2.0, 2.0);
        c.mark(0.1, 0.1, 2.6);
        assert!(c.occupied(0.2, 0.2, 2.55));
        assert!(!c.occupied(0.2, 0.2, 2.45), "the cube below");
        assert!(!c.occupied(0.3, 0.2, 2.6), "the next column");
        // Ground points, and points past the top or off the box, mark nothing.
        c.mark(0.6, 0.6, 0.1);
        c.mark(0.6, 0.6, 40.0);
        c.mark(5.0, 0.0, 2.0);
        assert!(!c.occupied(0.6, 0.6, 0.1) && !c.occupied(0.6, 0.6, 31.9));
        assert!(!c.occupied(5.0, 0.0, 2.0));
    }
}
