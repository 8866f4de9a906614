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

    /// Refines the keyframes and draws every scan again into a new mapper (same rules as the
    /// live one) at its pose moved by its keyframe's correction.
    pub fn redrawn(&self, start_xy: Point2<f64>, mapper: MapperParams) -> Redrawn {
        let refined = self.keyframes.refine();
        let corrections: Vec<Pose2> = refined
            .world_from_robot
            .iter()
            .zip(self.keyframes.front_end_poses())
            .map(|(after, before)| after * before.inverse())
            .collect();
        let mut out = LogOddsMapper::new(start_xy, mapper);
        let mut map_from_body = Vec::with_capacity(self.scans.len());
        for r in &self.scans {
            let correction = corrections
                .get(r.keyframe)
                .copied()
                .unwrap_or_else(Pose2::identity);
            let pose = correction * r.map_from_body;
            let end_s = last_beam_s(&r.scan);
            out.insert(&r.scan, |s| {
                pose * along(&r.start_from_end, s / end_s) * self.body_from_laser
            });
            map_from_body.push(pose);
        }
        Redrawn {
            mapper: out,
            map_from_body,
            refined,
        }
    }
}

/// Seconds from the stamp to the scan's last beam (at least a microsecond).
fn last_beam_s(scan: &LaserScan) -> f64 {
    (scan.ranges_m.len().saturating_sub(1) as f64 * f64::from(scan.time_increment_s)).max(1e-6)
}

/// The pose a fraction of the way from the identity to `end` (translation and turn linearly).
fn along(end: &Pose2, fraction: f64) -> Pose2 {
    let f = fraction.clamp(0.0, 1.0);
    Pose2::new(
        Vector2::from(end.translation.vector * f),
        end.rotation.angle() * f,
    )
}
