//! Occupancy grids (`nav_msgs/OccupancyGrid`) and the exact cell <-> map transforms.
//!
//! Cell values follow ROS: 0 free, 100 occupied, values between are probabilities in percent,
//! -1 unknown. Cell (col, row) covers the square from `map_from_grid * (col, row) * resolution`
//! to one cell further; `data` is row-major starting at row 0 (the grid origin's row).

use nalgebra::{Point2, Point3};

use super::{Pose3, Time};

/// A cell index: column (along the grid's x) and row (along its y).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct GridCell {
    pub col: u32,
    pub row: u32,
}

#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyGrid {
    pub stamp: Time,
    pub frame_id: String,
    pub resolution_m: f32,
    pub width: u32,
    pub height: u32,
    /// The pose of cell (0, 0)'s corner in `frame_id`.
    pub map_from_grid: Pose3,
    /// Row-major, `width * height` values.
    pub data: Vec<i8>,
}

impl OccupancyGrid {
    pub const UNKNOWN: i8 = -1;
    pub const FREE: i8 = 0;
    pub const OCCUPIED: i8 = 100;

    /// A grid of unknown cells.
    pub fn unknown(
        frame_id: impl Into<String>,
        resolution_m: f32,
        width: u32,
        height: u32,
        map_from_grid: Pose3,
    ) -> Self {
        Self {
            stamp: Time::ZERO,
            frame_id: frame_id.into(),
            resolution_m,
            width,
            height,
            map_from_grid,
            data: vec![Self::UNKNOWN; width as usize * height as usize],
        }
    }

    pub fn index(&self, cell: GridCell) -> Option<usize> {
        (cell.col < self.width && cell.row < self.height)
            .then(|| cell.row as usize * self.width as usize + cell.col as usize)
    }

    pub fn get(&self, cell: GridCell) -> Option<i8> {
        self.index(cell).and_then(|i| self.data.get(i).copied())
    }

    /// The centre of a cell in the map frame (z of the grid plane).
    pub fn cell_center_in_map(&self, cell: GridCell) -> Point3<f64> {
        let r = f64::from(self.resolution_m);
        let in_grid = Point3::new(
            (f64::from(cell.col) + 0.5) * r,
            (f64::from(cell.row) + 0.5) * r,
            0.0,
        );
        self.map_from_grid * in_grid
    }

    /// The cell containing a map point (projected onto the grid plane), if inside the grid.
    pub fn cell_at(&self, point_in_map: Point2<f64>) -> Option<GridCell> {
        let in_grid = self.map_from_grid.inverse()
            * Point3::new(
                point_in_map.x,
                point_in_map.y,
                self.map_from_grid.translation.z,
            );
        let r = f64::from(self.resolution_m);
        let col = (in_grid.x / r).floor();
        let row = (in_grid.y / r).floor();
        let inside =
            col >= 0.0 && row >= 0.0 && col < f64::from(self.width) && row < f64::from(self.height);
        inside.then_some(GridCell {
            col: col as u32,
            row: row as u32,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn cell_centre_maps_back_to_its_cell(
            ox in -20.0..20.0f64, oy in -20.0..20.0f64, yaw in -3.1..3.1f64,
            col in 0u32..200, row in 0u32..100, res in prop::sample::select(vec![0.05f32, 0.1, 0.25]),
        ) {
            let origin = Pose3::from_parts(Translation3::new(ox, oy, 0.0), UnitQuaternion::from_euler_angles(0.0, 0.0, yaw));
            let grid = OccupancyGrid::unknown("map", res, 200, 100, origin);
            let c = grid.cell_center_in_map(GridCell { col, row });
            prop_assert_eq!(grid.cell_at(Point2::new(c.x, c.y)), Some(GridCell { col, row }));
        }
    }

    #[test]
    fn outside_points_have_no_cell() {
        let grid = OccupancyGrid::unknown("map", 0.5, 4, 2, Pose3::translation(-1.0, -1.0, 0.0));
        assert_eq!(grid.cell_at(Point2::new(-1.01, 0.0)), None);
        assert_eq!(
            grid.cell_at(Point2::new(0.99, -0.01)),
            Some(GridCell { col: 3, row: 1 })
        );
        assert_eq!(grid.cell_at(Point2::new(1.0, 0.0)), None);
        assert_eq!(grid.index(GridCell { col: 3, row: 1 }), Some(7));
        assert_eq!(grid.index(GridCell { col: 4, row: 0 }), None);
    }
}
