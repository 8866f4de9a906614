//! A log-odds occupancy grid from 2D laser scans at given poses: the map exploration runs on
//! when no SLAM gives one (in the simulator, with the true poses; said so in every output).
//!
//! Owns [`LogOddsMapper`] and [`MapperParams`]. Each beam is traced (Bresenham) from the
//! laser's cell to its end point's: the cells on the way get the miss update, the end cell the
//! hit update (Hector's `logit(0.4)` and `logit(0.9)`; the hit scaled down where the range
//! noise spreads a return over more than a cell). Every beam is placed with the laser's
//! pose at its own time (the caller hands a pose per offset into the scan), so a moving robot's
//! walls stay straight. Beams without a return are skipped; returns beyond `max_range_m` clear
//! free space up to there and mark nothing. [`LogOddsMapper::planning_grid`] is the map the
//! explorer plans on: free space no beam passed within `detail_range_m` of the laser is not yet
//! explored there. Does not own scan matching (`slam2d` does).

use nalgebra::{Isometry2, Point2};

use crate::plan::brushfire::{GridFrame, is_free};
use crate::types::{LaserScan, OccupancyGrid, Pose2, Pose3, Time};

/// Settings of the mapper.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct MapperParams {
    /// 0.05 m: Hector's default resolution.
    pub cell_m: f64,
    /// Side of the square map centred on where mapping starts. 48 m: a building wing with room.
    pub size_m: f64,
    /// Log-odds added at a return. logit(0.9) = 2.2: one return marks a cell occupied.
    pub hit_logodds: f32,
    /// Log-odds added where a beam passes. logit(0.4) = -0.41: six passes clear one return.
    pub miss_logodds: f32,
    /// Log-odds stay within +-this, so a cell can still change its mind. 6: about 15 updates.
    pub clamp_logodds: f32,
    /// Returns farther than this only clear space. 8 m: the A1's range noise there (8 cm) is
    /// about the map's accuracy bar; nearer returns of the same wall are better.
    pub max_range_m: f64,
    /// Range noise of the laser as a fraction of the range (the RPLidar A1's datasheet: 1 %).
    /// A return whose noise spreads over more than a cell says less about that cell: its hit
    /// is scaled by the cell over twice the noise, so far returns do not grow walls into the
    /// room (beams passing through still clear them).
    pub range_noise_fraction: f64,
    /// Free space first counts as explored when a beam passed it from at most this far
    /// ([`LogOddsMapper::planning_grid`]). 2.5 m: the A1's beams are 1 deg apart, 4.4 cm
    /// there, so a table leg (5 cm) nearer than this is hit by at least one beam of every
    /// scan; from a room's door, farther off, it falls between beams and the room looks empty.
    pub detail_range_m: f64,
}

impl Default for MapperParams {
    fn default() -> Self {
        Self {
            cell_m: 0.05,
            size_m: 48.0,
            hit_logodds: 2.197,
            miss_logodds: -0.405,
            clamp_logodds: 6.0,
            max_range_m: 8.0,
            range_noise_fraction: 0.01,
            detail_range_m: 2.5,
        }
    }
}

/// What [`LogOddsMapper::planning_grid`] holds a free cell seen only from afar at: above
/// [`crate::plan::brushfire::FREE_PERCENT`], under 50 %, so unexplored to the frontier search.
const SEEN_FROM_AFAR_PERCENT: i8 = 30;

/// A growing log-odds map.
#[derive(Debug, Clone)]
pub struct LogOddsMapper {
    params: MapperParams,
    frame: GridFrame,
    logodds: Vec<f32>,
    seen: Vec<bool>,
    /// Passed or hit by a beam within `detail_range_m` of the laser.
    seen_near: Vec<bool>,
    scans: usize,
}

impl LogOddsMapper {
    /// An empty map centred on `center_in_map`.
    pub fn new(center_in_map: Point2<f64>, params: MapperParams) -> LogOddsMapper {
        let cell_m = params.cell_m.max(1e-3);
        let side = (params.size_m / cell_m).ceil().max(1.0) as usize;
        let half = side as f64 * cell_m * 0.5;
        let frame = GridFrame {
            cols: side,
            rows: side,
            cell_m,
            map_from_grid: Isometry2::translation(center_in_map.x - half, center_in_map.y - half),
        };
        LogOddsMapper {
            params,
            frame,
            logodds: vec![0.0; side * side],
            seen: vec![false; side * side],
            seen_near: vec![false; side * side],
            scans: 0,
        }
    }

    pub fn frame(&self) -> &GridFrame {
        &self.frame
    }

    pub fn scans(&self) -> usize {
        self.scans
    }

    /// Adds one scan; `map_from_laser_at(s)` is the laser's planar pose `s` seconds after the
    /// scan's stamp.
    pub fn insert(&mut self, scan: &LaserScan, map_from_laser_at: impl Fn(f64) -> Pose2) {
        self.scans += 1;
        let max_range = self.params.max_range_m.min(f64::from(scan.range_max_m));
        for (i, &r) in scan.ranges_m.iter().enumerate() {
            if !scan.is_valid_range(r) {
                continue;
            }
            let pose = map_from_laser_at(i as f64 * f64::from(scan.time_increment_s));
            let a = f64::from(scan.beam_angle_rad(i));
            let r = f64::from(r);
            let hit = r <= max_range;
            let end = pose * Point2::new(a.cos() * r.min(max_range), a.sin() * r.min(max_range));
            let sigma_m = self.params.range_noise_fraction * r;
            let weight = if sigma_m > 0.0 {
                (self.frame.cell_m / (2.0 * sigma_m)).min(1.0) as f32
            } else {
                1.0
            };
            // The last sigma of a hit's beam may lie behind the surface: it frees nothing there.
            let keep_m = if hit { sigma_m } else { 0.0 };
            self.trace(
                Point2::from(pose.translation.vector),
                end,
                hit,
                weight,
                keep_m,
            );
        }
    }

    /// Misses from `from` to `to` but on the last `keep_m` (whole cells), a hit of `hit_weight`
    /// times the hit update at `to` when `hit`.
    fn trace(
        &mut self,
        from: Point2<f64>,
        to: Point2<f64>,
        hit: bool,
        hit_weight: f32,
        keep_m: f64,
    ) {
        let (a, b) = (self.frame.in_cells(from), self.frame.in_cells(to));
        let (mut c, mut r) = (a.x.floor() as i64, a.y.floor() as i64);
        let (c1, r1) = (b.x.floor() as i64, b.y.floor() as i64);
        let (dc, dr) = ((c1 - c).abs(), -(r1 - r).abs());
        let (sc, sr) = (if c < c1 { 1 } else { -1 }, if r < r1 { 1 } else { -1 });
        let mut err = dc + dr;
        let (cols, rows) = (self.frame.cols as i64, self.frame.rows as i64);
        let p = &self.params;
        // Bresenham visits max(dc, -dr) cells after the first over the line's length.
        let steps = dc.max(-dr);
        let length_cells = (b - a).norm();
        let keep_steps = if length_cells > 0.0 {
            (keep_m / self.frame.cell_m * steps as f64 / length_cells).floor() as i64
        } else {
            0
        };
        let near_steps = if length_cells > 0.0 {
            (p.detail_range_m / self.frame.cell_m * steps as f64 / length_cells).floor() as i64
        } else {
            steps
        };
        let mut step = 0i64;
        loop {
            let last = c == c1 && r == r1;
            let kept = !last && step >= steps - keep_steps;
            if c >= 0 && r >= 0 && c < cols && r < rows && !kept {
                let i = (r * cols + c) as usize;
                let delta = if last && hit {
                    p.hit_logodds * hit_weight
                } else {
                    p.miss_logodds
                };
                self.logodds[i] =
                    (self.logodds[i] + delta).clamp(-p.clamp_logodds, p.clamp_logodds);
                self.seen[i] = true;
                self.seen_near[i] |= step <= near_steps;
            }
            if last {
                break;
            }
            step += 1;
            let e2 = 2 * err;
            if e2 >= dr {
                err += dr;
                c += sc;
            }
            if e2 <= dc {
                err += dc;
                r += sr;
            }
        }
    }

    /// The map as `nav_msgs/OccupancyGrid` (occupancy in percent, -1 never seen).
    pub fn grid(&self, stamp: Time, frame_id: &str) -> OccupancyGrid {
        let o = self.frame.map_from_grid.translation.vector;
        let data = (0..self.logodds.len()).map(|i| self.value(i)).collect();
        OccupancyGrid {
            stamp,
            frame_id: frame_id.to_string(),
            resolution_m: self.frame.cell_m as f32,
            width: self.frame.cols as u32,
            height: self.frame.rows as u32,
            map_from_grid: Pose3::translation(o.x, o.y, 0.0),
            data,
        }
    }

    /// The map the explorer plans on: [`Self::grid`], but a free cell no beam passed within
    /// `detail_range_m` is not yet known free (between free and occupied, as a cell passed by
    /// too few beams is): the robot goes near enough to see what small obstacles stand there.
    pub fn planning_grid(&self, stamp: Time, frame_id: &str) -> OccupancyGrid {
        let mut grid = self.grid(stamp, frame_id);
        for (v, &near) in grid.data.iter_mut().zip(&self.seen_near) {
            if !near && is_free(*v) {
                *v = SEEN_FROM_AFAR_PERCENT;
            }
        }
        grid
    }

    /// A cell's occupancy in percent, -1 never seen.
    fn value(&self, i: usize) -> i8 {
        if self.seen[i] {
            (100.0 / (1.0 + (-self.logodds[i]).exp())).round() as i8
        } else {
            OccupancyGrid::UNKNOWN
        }
    }

    /// Takes `near`'s cells wherever it saw them, keeps its own elsewhere: a map of all
    /// returns overlaid with one of the near returns (a map drawn again at the end of a run).
    /// `None` when the two maps' frames differ.
    pub fn overlaid_with(mut self, near: &LogOddsMapper) -> Option<LogOddsMapper> {
        if self.frame != near.frame {
            return None;
        }
        for i in 0..self.logodds.len() {
            if near.seen[i] {
                self.logodds[i] = near.logodds[i];
                self.seen[i] = true;
                self.seen_near[i] = near.seen_near[i];
            }
        }
        self.scans = self.scans.max(near.scans);
        Some(self)
    }

    pub fn params(&self) -> &MapperParams {
        &self.params
    }

    /// Area of the known free cells ([`is_free`]), square metres.
    pub fn free_area_m2(&self) -> f64 {
        let n = (0..self.logodds.len())
            .filter(|&i| is_free(self.value(i)))
            .count();
        n as f64 * self.frame.cell_m * self.frame.cell_m
    }
}

/// Planar pose of a 3D pose, as the mapper wants it.
pub fn planar(pose: &Pose3) -> Pose2 {
    crate::types::pose2_from_pose3(pose)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::testworld::TestWorld;
    use crate::sim::{Laser2d, Laser2dConfig};

    #[test]
    fn a_scan_in_a_square_room_maps_its_walls_and_frees_the_inside() {
        let world = TestWorld::empty().square_room(3.0);
        let mut laser = Laser2d::new(Laser2dConfig::default(), 1);
        let mut mapper = LogOddsMapper::new(
            Point2::origin(),
            MapperParams {
                size_m: 10.0,
                ..MapperParams::default()
            },
        );
        // Beams a degree apart leave gaps near far walls: scan from a few places.
        for (x, y) in [
            (0.0, 0.0),
            (1.5, 1.5),
            (-1.5, 1.5),
            (-1.5, -1.5),
            (1.5, -1.5),
        ] {
            let scan = laser.scan(&world, Time::ZERO, &|_| Pose3::translation(x, y, 0.3));
            mapper.insert(&scan, |_| Pose2::translation(x, y));
        }
        let grid = mapper.grid(Time::ZERO, "map");
        let at = |x: f64, y: f64| {
            grid.get(grid.cell_at(Point2::new(x, y)).expect("inside"))
                .expect("cell")
        };
        assert!(is_free(at(1.0, 0.5)), "inside is free");
        assert!(
            at(2.99, 0.0) >= 65 || at(3.01, 0.0) >= 65,
            "east wall occupied"
        );
        assert_eq!(
            at(4.0, 0.0),
            OccupancyGrid::UNKNOWN,
            "behind the wall unknown"
        );
        // Free means map_server's "free" (under 20 %): cells near the walls that few beams
        // crossed are not free yet, so most of the room, not all of it.
        let free = mapper.free_area_m2();
        assert!(free > 30.0 && free < 36.5, "{free} m2 of a 36 m2 room");
    }

    /// A map of near returns keeps what it saw and takes from another map only the cells it
    /// never saw (the far half, the far wall); maps of other frames are not mixed.
    #[test]
    fn a_map_of_all_returns_overlaid_with_the_near_returns_keeps_what_they_saw() {
        let world = TestWorld::empty().square_room(4.0);
        let mut laser = Laser2d::new(Laser2dConfig::default(), 3);
        let params = MapperParams {
            size_m: 12.0,
            ..MapperParams::default()
        };
        let near_params = MapperParams {
            max_range_m: 3.0,
            ..params.clone()
        };
        let mut near = LogOddsMapper::new(Point2::origin(), near_params);
        let mut all = LogOddsMapper::new(Point2::origin(), params.clone());
        for _ in 0..20 {
            let scan = laser.scan(&world, Time::ZERO, &|_| Pose3::translation(-3.0, 0.0, 0.3));
            near.insert(&scan, |_| Pose2::translation(-3.0, 0.0));
            let scan = laser.scan(&world, Time::ZERO, &|_| Pose3::translation(3.0, 0.0, 0.3));
            all.insert(&scan, |_| Pose2::translation(3.0, 0.0));
        }
        let value = |grid: &OccupancyGrid, x: f64| {
            grid.get(grid.cell_at(Point2::new(x, 0.02)).expect("inside"))
                .expect("cell")
        };
        let near_grid = near.grid(Time::ZERO, "map");
        assert!(value(&near_grid, -3.99) >= 65 || value(&near_grid, -4.01) >= 65);
        let filled = all.clone().overlaid_with(&near).expect("one frame");
        let (filled, all) = (filled.grid(Time::ZERO, "map"), all.grid(Time::ZERO, "map"));
        // Beyond 3 m: unseen in the near map, as the map of all returns has them.
        for x in [0.5, 2.0, 3.0, 3.97, 4.02, 4.07] {
            assert_eq!(
                value(&near_grid, x),
                OccupancyGrid::UNKNOWN,
                "x {x} beyond 3 m"
            );
            assert_eq!(value(&filled, x), value(&all, x), "x {x}");
        }
        assert!(is_free(value(&filled, 2.0)));
        assert!(
            [3.97, 4.02, 4.07].iter().any(|&x| value(&filled, x) >= 50),
            "the far wall"
        );
        // Within 3 m: the near map's own, also where the other map differs.
        let near_cells = [-4.02, -3.97, -3.92, -2.0, -0.5];
        for x in near_cells {
            assert_eq!(
                value(&filled, x),
                value(&near_grid, x),
                "near cell at x {x}"
            );
        }
        assert!(
            near_cells
                .iter()
                .any(|&x| value(&all, x) != value(&near_grid, x))
        );
        let elsewhere = LogOddsMapper::new(Point2::new(1.0, 0.0), params);
        assert!(elsewhere.overlaid_with(&near).is_none());
    }

    /// A long room seen from one end: the far half is known free in the map, but not in the
    /// map the explorer plans on until the laser has been within `detail_range_m` of it.
    #[test]
    fn free_space_seen_only_from_afar_is_not_yet_explored_for_the_planner() {
        let world = TestWorld::empty().square_room(4.0);
        let mut laser = Laser2d::new(Laser2dConfig::default(), 2);
        let mut mapper = LogOddsMapper::new(
            Point2::origin(),
            MapperParams {
                size_m: 12.0,
                ..MapperParams::default()
            },
        );
        let scan_from = |mapper: &mut LogOddsMapper, laser: &mut Laser2d, x: f64| {
            for _ in 0..5 {
                let scan = laser.scan(&world, Time::ZERO, &|_| Pose3::translation(x, 0.0, 0.3));
                mapper.insert(&scan, |_| Pose2::translation(x, 0.0));
            }
        };
        scan_from(&mut mapper, &mut laser, -3.0);
        let value = |grid: &OccupancyGrid, x: f64| {
            grid.get(grid.cell_at(Point2::new(x, 0.3)).expect("inside"))
                .expect("cell")
        };
        let (grid, planning) = (
            mapper.grid(Time::ZERO, "map"),
            mapper.planning_grid(Time::ZERO, "map"),
        );
        // 1 m and 5 m from the laser.
        assert!(is_free(value(&grid, -2.0)) && is_free(value(&planning, -2.0)));
        assert!(is_free(value(&grid, 2.0)), "{}", value(&grid, 2.0));
        assert!(!is_free(value(&planning, 2.0)), "{}", value(&planning, 2.0));
        scan_from(&mut mapper, &mut laser, 1.0);
        let planning = mapper.planning_grid(Time::ZERO, "map");
        assert!(is_free(value(&planning, 2.0)), "{}", value(&planning, 2.0));
    }

    /// A wall seen head-on from 6.5 to 7.7 m: the A1's range noise there (7 cm) lands returns
    /// two cells in front of the face's. Without the noise model some of those cells stay
    /// occupied; with it the beams that pass through clear them, and the face stays.
    #[test]
    fn far_returns_do_not_grow_a_wall_into_the_room() {
        // In the middle of a cell (cells are 5 cm from the map's corner at -24 m).
        let face_m = 8.025;
        let world = TestWorld::empty().with_aabb(
            1,
            crate::sim::Material::Concrete,
            [face_m, -3.0, 0.0],
            [face_m + 0.2, 3.0, 2.0],
        );
        // Occupied cells along the wall (41 of them) two cells in front of the face's, and in it.
        let occupied = |params: MapperParams| {
            let mut laser = Laser2d::new(Laser2dConfig::default(), 3);
            let mut mapper = LogOddsMapper::new(Point2::origin(), params);
            for k in 0..300 {
                let t = Time::from_secs_f64(k as f64 * 0.1);
                let x = [0.3, 0.6, 0.9, 1.2, 1.5][k % 5];
                let scan = laser.scan(&world, t, &|_| Pose3::translation(x, 0.0, 0.3));
                mapper.insert(&scan, |_| Pose2::translation(x, 0.0));
            }
            let grid = mapper.grid(Time::ZERO, "map");
            let count = |x: f64| {
                (-20..=20)
                    .filter(|k| {
                        grid.cell_at(Point2::new(x, f64::from(*k) * 0.05))
                            .and_then(|c| grid.get(c))
                            .is_some_and(|v| v >= 65)
                    })
                    .count()
            };
            (count(face_m - 0.1), count(face_m))
        };
        let (in_front, face) = occupied(MapperParams::default());
        let (unweighted, unweighted_face) = occupied(MapperParams {
            range_noise_fraction: 0.0,
            ..MapperParams::default()
        });
        assert_eq!(in_front, 0, "cells two in front of the face occupied");
        assert!(
            unweighted >= 3,
            "unweighted hits leave only {unweighted} in front"
        );
        // From this far the face itself is not whole either way; the weighting keeps it.
        assert!(face >= 33, "only {face} of 41 face cells occupied");
        assert!(
            face + 2 >= unweighted_face,
            "{face} vs {unweighted_face} face cells"
        );
    }
}
