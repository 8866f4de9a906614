//! The floor plan of a recording under review: the robot's own 2D maps (`/map`, e.g.
//! hector_mapping's or `sitescan slam2d --out`'s) as they came, and its trail, at the cursor.
//!
//! Owns [`RecordedMaps`]: every grid of the file, zstd-compressed as it is read (a grid is
//! mostly runs of unknown and free cells: 30 to 100 times smaller), with its frontiers made
//! once, and the view for a cursor: the last grid at or before it, the trail of poses up to it.
//! The grid shown last is kept unpacked, so that playing through one grid unpacks it once.

use nalgebra::Point2;
use sitescan_core::types::{OccupancyGrid, Pose2};

use crate::explore::ExploreView;
use crate::ui::panels::floor_plan::{REVIEW, grid_frontiers, map_view};

/// The trail keeps a pose once the robot is this far from the last one kept (metres), as the
/// live link's does.
const TRAIL_STEP_M: f64 = 0.05;

/// One grid of the recording, its cells compressed.
struct PackedGrid {
    time_s: f64,
    /// The grid with its cells taken out.
    header: OccupancyGrid,
    cells: usize,
    zstd: Vec<u8>,
    frontiers_in_map: Vec<Point2<f64>>,
}

/// The recording's 2D maps, in the order of their times.
#[derive(Default)]
pub struct RecordedMaps {
    topic: String,
    grids: Vec<PackedGrid>,
    /// The grid unpacked last: its index and cells.
    unpacked: Option<(usize, Vec<i8>)>,
}

impl RecordedMaps {
    /// Keeps a grid that came on `topic` at `time_s` (seconds into the recording). A grid that
    /// cannot be compressed (the allocator said no) is skipped: the error names the time.
    pub fn push(
        &mut self,
        topic: &str,
        time_s: f64,
        mut grid: OccupancyGrid,
    ) -> Result<(), String> {
        let frontiers_in_map = grid_frontiers(&grid);
        let bytes: Vec<u8> = grid.data.iter().map(|&v| v as u8).collect();
        let zstd = zstd::bulk::compress(&bytes, 1)
            .map_err(|e| format!("the map on {topic} at {time_s:.1} s: not kept: {e}"))?;
        let cells = grid.data.len();
        grid.data = Vec::new();
        self.topic = topic.to_string();
        self.grids.push(PackedGrid {
            time_s,
            header: grid,
            cells,
            zstd,
            frontiers_in_map,
        });
        Ok(())
    }

    pub fn len(&self) -> usize {
        self.grids.len()
    }

    pub fn is_empty(&self) -> bool {
        self.grids.is_empty()
    }

    /// Bytes the compressed grids take.
    pub fn packed_bytes(&self) -> usize {
        self.grids.iter().map(|g| g.zstd.len()).sum()
    }

    /// The floor plan at `cursor_s`: the last grid at or before it (before the first, none),
    /// the trail of `poses` (time, pose, speed; in time order) up to it and the pose there.
    pub fn view_at(&mut self, cursor_s: f64, poses: &[(f64, Pose2, f64)]) -> Option<ExploreView> {
        let k = self
            .grids
            .partition_point(|g| g.time_s <= cursor_s)
            .checked_sub(1)?;
        if self.unpacked.as_ref().is_none_or(|(i, _)| *i != k) {
            let g = &self.grids[k];
            let bytes = zstd::bulk::decompress(&g.zstd, g.cells).ok()?;
            self.unpacked = Some((k, bytes.into_iter().map(|b| b as i8).collect()));
        }
        let (_, cells) = self.unpacked.as_ref()?;
        let g = &self.grids[k];
        let grid = OccupancyGrid {
            data: cells.clone(),
            ..g.header.clone()
        };
        let upto = poses.partition_point(|(t, _, _)| *t <= cursor_s);
        let trail = thin_trail(&poses[..upto]);
        let pose = upto.checked_sub(1).map(|i| poses[i].1);
        Some(map_view(
            format!(
                "review: {} of {} on {} (at {:.1} s), {} trail points",
                k + 1,
                self.grids.len(),
                self.topic,
                g.time_s,
                trail.len()
            ),
            grid,
            g.frontiers_in_map.clone(),
            &trail,
            pose,
            cursor_s,
            REVIEW,
        ))
    }
}

/// The positions of `poses`, a point whenever the robot moved [`TRAIL_STEP_M`].
fn thin_trail(poses: &[(f64, Pose2, f64)]) -> Vec<Point2<f64>> {
    let mut trail: Vec<Point2<f64>> = Vec::new();
    for (_, pose, _) in poses {
        let p = Point2::from(pose.translation.vector);
        if trail.last().is_none_or(|q| (p - q).norm() >= TRAIL_STEP_M) {
            trail.push(p);
        }
    }
    trail
}

#[cfg(test)]
mod tests {
    use sitescan_core::types::{Pose3, Time};

    use super::*;

    fn grid(known: usize) -> OccupancyGrid {
        let mut g = OccupancyGrid::unknown("map", 0.05, 60, 40, Pose3::identity());
        for v in g.data.iter_mut().take(known) {
            *v = OccupancyGrid::FREE;
        }
        g.stamp = Time::from_ns(known as i64);
        g
    }

    #[test]
    fn the_view_at_a_cursor_is_the_last_grid_before_it_with_the_trail_up_to_it() {
        let mut maps = RecordedMaps::default();
        maps.push("/map", 2.0, grid(100)).expect("kept");
        maps.push("/map", 5.0, grid(900)).expect("kept");
        assert_eq!(maps.len(), 2);
        assert!(
            maps.packed_bytes() < 2 * 60 * 40 / 10,
            "{}",
            maps.packed_bytes()
        );
        let poses: Vec<(f64, Pose2, f64)> = (0..80)
            .map(|i| {
                let t = f64::from(i) * 0.1;
                (t, Pose2::translation(f64::from(i) * 0.02, 0.0), 0.2)
            })
            .collect();
        assert!(
            maps.view_at(1.9, &poses).is_none(),
            "no grid before the first"
        );
        let early = maps.view_at(3.0, &poses).expect("the first grid");
        assert_eq!(early.grid, grid(100), "unpacked as it was");
        assert_eq!(early.stop_reason, Some(REVIEW));
        assert_eq!(early.t_s, 3.0);
        // 31 poses 2 cm apart up to 3.0 s: one kept per 5 cm (every third), the start first.
        assert_eq!(early.walked_in_map.len(), 11);
        assert!((early.map_from_robot.translation.x - 0.6).abs() < 1e-9);
        let late = maps.view_at(100.0, &poses).expect("the last grid");
        assert_eq!(late.grid, grid(900));
        assert!(late.source.contains("2 of 2 on /map"), "{}", late.source);
        // Back again: the first grid comes back unchanged.
        assert_eq!(maps.view_at(4.0, &poses).expect("first").grid, grid(100));
    }
}
