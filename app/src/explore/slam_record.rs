//! The SLAM arm's record of one exploration: every scan as the map took it and the keyframes
//! of the trajectory, so that at the end the map is drawn again at the poses of the keyframe
//! graph (`sitescan_core::slam2d::keyframes`).
//!
//! Owns the scans kept (the smoothed ranges, the SLAM's pose at the stamp, the odometry's motion
//! through the scan) and the redrawing. Does not own the SLAM nor the mapper's rules.

use nalgebra::{Point2, Vector2};
use sitescan_core::plan::explore::{LogOddsMapper, MapperParams};
use sitescan_core::slam2d::SlamParams;
use sitescan_core::slam2d::keyframes::{KeyframeParams, Keyframes, Refined};
use sitescan_core::slam2d::scan_points::endpoints_in_robot_deskewed;
use sitescan_core::types::{LaserScan, Pose2};

struct Recorded {
    scan: LaserScan,
    /// The SLAM's `map_from_body` at the stamp.
    map_from_body: Pose2,
    /// The body's motion through the scan (odometry): its pose at the last beam in its frame at
    /// the stamp. Beams in between are placed along it linearly.
    start_from_end: Pose2,
    /// The keyframe at or before this scan.
    keyframe: usize,
}

pub struct SlamRecord {
    scans: Vec<Recorded>,
    keyframes: Keyframes,
    /// Per keyframe, the index of its scan in `scans`.
    keyframe_scans: Vec<usize>,
    body_from_laser: Pose2,
}

/// The map drawn again, and each scan's refined pose.
pub struct Redrawn {
    pub mapper: LogOddsMapper,
    /// Per recorded scan, its `map_from_body` after the refinement.
    pub map_from_body: Vec<Pose2>,
    pub refined: Refined,
}

impl SlamRecord {
    pub fn new(body_from_laser: Pose2) -> Self {
        Self {
            scans: Vec::new(),
            keyframes: Keyframes::new(KeyframeParams::default()),
            keyframe_scans: Vec::new(),
            body_from_laser,
        }
    }

    /// Records a scan the SLAM placed at `map_from_body`; `start_from_body_at(s)` is the body's
    /// odometry pose `s` seconds after the stamp in its frame at the stamp.
    pub fn add(
        &mut self,
        scan: &LaserScan,
        map_from_body: Pose2,
        slam: &SlamParams,
        start_from_body_at: impl Fn(f64) -> Pose2,
    ) {
        if self.keyframes.wants(&map_from_body) {
            let points = endpoints_in_robot_deskewed(
                scan,
                &self.body_from_laser,
                slam.min_range_m,
                slam.max_range_m,
                &start_from_body_at,
            );
            self.keyframes.add(&points, map_from_body);
            self.keyframe_scans.push(self.scans.len());
        }
        self.scans.push(Recorded {
            scan: scan.clone(),
            map_from_body,
            start_from_end: start_from_body_at(last_beam_s(scan)),
            keyframe: self.keyframes.len().saturating_sub(1),
        });
    }

    pub fn keyframes(&self) -> usize {
        self.keyframes.len()
    }

    /// Refines the keyframes and draws every scan again at its pose moved by the correction of
    /// the keyframes around it: first with only the returns whose range noise is within a
    /// cell ([`near_range_m`]), then the cells those left unseen from all returns (same rules
    /// as the live mapper otherwise).
    ///
    /// Why: the live map adds up every return, and a wall seen from afar along a corridor
    /// (noise up to 8 cm) grows a cell into the room that the few near scans do not clear; with
    /// poses a centimetre off that made walls two cells off the truth (sites 0-59: 6 of 60
    /// beyond 0.10 m drawn in one pass, 1 in two).
    pub fn redrawn(&self, start_xy: Point2<f64>, mapper: MapperParams) -> Redrawn {
        let refined = self.keyframes.refine();
        let corrections: Vec<Pose2> = refined
            .world_from_robot
            .iter()
            .zip(self.keyframes.front_end_poses())
            .map(|(after, before)| after * before.inverse())
            .collect();
        let map_from_body: Vec<Pose2> = self
            .scans
            .iter()
            .enumerate()
            .map(|(i, r)| self.correction_at(i, r.keyframe, &corrections) * r.map_from_body)
            .collect();
        let all = self.drawn(&map_from_body, start_xy, mapper.clone());
        let near_m = near_range_m(&mapper);
        let out = if near_m < mapper.max_range_m {
            let near_params = MapperParams {
                max_range_m: near_m,
                ..mapper
            };
            let near = self.drawn(&map_from_body, start_xy, near_params);
            all.clone().overlaid_with(&near).unwrap_or(all)
        } else {
            all
        };
        Redrawn {
            mapper: out,
            map_from_body,
            refined,
        }
    }

    /// Every scan drawn into a new mapper at its pose.
    fn drawn(
        &self,
        map_from_body: &[Pose2],
        start_xy: Point2<f64>,
        params: MapperParams,
    ) -> LogOddsMapper {
        let mut out = LogOddsMapper::new(start_xy, params);
        for (r, pose) in self.scans.iter().zip(map_from_body) {
            let end_s = last_beam_s(&r.scan);
            out.insert(&r.scan, |s| {
                pose * along(&r.start_from_end, s / end_s) * self.body_from_laser
            });
        }
        out
    }

    /// The correction of scan `i`, after keyframe `k`: the keyframes' corrections before and
    /// after it, interpolated by the scan's place between their scans.
    fn correction_at(&self, i: usize, k: usize, corrections: &[Pose2]) -> Pose2 {
        let Some(before) = corrections.get(k) else {
            return Pose2::identity();
        };
        let (Some(after), Some(&from), Some(&to)) = (
            corrections.get(k + 1),
            self.keyframe_scans.get(k),
            self.keyframe_scans.get(k + 1),
        ) else {
            return *before;
        };
        let f = (i.saturating_sub(from)) as f64 / (to - from).max(1) as f64;
        let d = before.inverse() * after;
        before * along(&d, f)
    }
}

/// The range within which the mapper's range noise is at most a cell (5 m for 1 % and 0.05 m).
fn near_range_m(mapper: &MapperParams) -> f64 {
    if mapper.range_noise_fraction > 0.0 {
        mapper.cell_m / mapper.range_noise_fraction
    } else {
        mapper.max_range_m
    }
}

/// Seconds from the stamp to the scan's last beam (at least a microsecond).
fn last_beam_s(scan: &LaserScan) -> f64 {
    (scan.ranges_m.len().saturating_sub(1) as f64 * f64::from(scan.time_increment_s)).max(1e-6)
}

/// The pose a fraction of the way from the identity to `end` (translation and turn linearly).
fn along(end: &Pose2, fraction: f64) -> Pose2 {
    let f = if fraction.is_finite() {
        fraction.clamp(0.0, 1.0)
    } else {
        0.0
    };
    Pose2::new(
        Vector2::from(end.translation.vector * f),
        end.rotation.angle() * f,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_scan_between_two_keyframes_takes_its_share_of_both_corrections() {
        let mut record = SlamRecord::new(Pose2::identity());
        record.keyframe_scans = vec![0, 4];
        let before = Pose2::new(Vector2::new(1.0, -2.0), 0.5);
        let step = Pose2::new(Vector2::new(0.4, 0.0), 0.2);
        let corrections = [before, before * step];
        let halfway = record.correction_at(2, 0, &corrections);
        let expected = before * Pose2::new(Vector2::new(0.2, 0.0), 0.1);
        assert!((halfway.translation.vector - expected.translation.vector).norm() < 1e-12);
        assert!((halfway.rotation.angle() - 0.6).abs() < 1e-12);
        assert_eq!(record.correction_at(0, 0, &corrections), before);
        let after_the_last = record.correction_at(6, 1, &corrections);
        assert_eq!(after_the_last, corrections[1]);
        assert_eq!(record.correction_at(1, 3, &corrections), Pose2::identity());
    }
}
