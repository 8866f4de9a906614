//! Tests of `plan`: small worlds built as synthetic registered clouds (ground as a point plane,
//! walls as point sheets) inserted into a [`VoxelMap`], as the robot's own map would hold them.

mod grid_tests;
mod path_tests;
mod scan_tests;
mod tour_tests;

use nalgebra::Point2;

use crate::map::testscans::{cloud, plane};
use crate::map::{MapConfig, VoxelMap};

use super::{TraversabilityGrid, TraversabilityParams};

/// Voxel spacing of the synthetic clouds (the map's voxel).
pub(super) const STEP_M: f32 = 0.05;

/// Flat ground at z = 0 over [x0, x1] x [y0, y1].
pub(super) fn ground(x0: f32, y0: f32, x1: f32, y1: f32) -> Vec<[f32; 3]> {
    plane(x0, y0, x1, y1, 0.0, STEP_M)
}

/// A vertical sheet of points from (x0, y0) to (x1, y1), from the ground to `height_m`.
pub(super) fn wall(x0: f32, y0: f32, x1: f32, y1: f32, height_m: f32) -> Vec<[f32; 3]> {
    let len = ((x1 - x0).powi(2) + (y1 - y0).powi(2)).sqrt();
    let n = (len / STEP_M).round().max(1.0) as i32;
    let nz = (height_m / STEP_M).round() as i32;
    let mut out = Vec::new();
    for i in 0..=n {
        let t = i as f32 / n as f32;
        for k in 0..=nz {
            out.push([x0 + t * (x1 - x0), y0 + t * (y1 - y0), k as f32 * STEP_M]);
        }
    }
    out
}

/// A square post of `half_m` half width around (x, y), `height_m` tall (its four faces).
pub(super) fn post(x: f32, y: f32, half_m: f32, height_m: f32) -> Vec<[f32; 3]> {
    let (a, b) = (x - half_m, x + half_m);
    let (c, d) = (y - half_m, y + half_m);
    let mut out = wall(a, c, b, c, height_m);
    out.extend(wall(b, c, b, d, height_m));
    out.extend(wall(b, d, a, d, height_m));
    out.extend(wall(a, d, a, c, height_m));
    out
}

/// A map holding these points (one registered scan).
pub(super) fn map_of(points: &[[f32; 3]]) -> VoxelMap {
    let mut map = VoxelMap::new(MapConfig::default()).unwrap();
    map.insert(&cloud(points, 10.0)).unwrap();
    map
}

/// The default grid of a map, the robot at `robot`.
pub(super) fn grid_of(map: &VoxelMap, robot: (f64, f64)) -> TraversabilityGrid {
    TraversabilityGrid::build(map, p(robot), &TraversabilityParams::default()).unwrap()
}

pub(super) fn p((x, y): (f64, f64)) -> Point2<f64> {
    Point2::new(x, y)
}
