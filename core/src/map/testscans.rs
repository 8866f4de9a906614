//! Test helpers: registered scans from the simulator and small hand-made clouds.

use nalgebra::Point2;

use crate::sim::RobotKind;
use crate::sim::{Sequential, SimConfig, SimEvent, Simulation, Site, SiteConfig};
use crate::types::{PointCloud, RobotCommand, Time};

/// The first `sweeps` registered (deskewed, world = map frame) OS1-128 scans of the dog on the
/// site of `seed`, walking `walk_m` straight ahead from the start (0: standing still).
pub(crate) fn sim_scans(seed: u64, sweeps: usize, walk_m: f64) -> (Site, Vec<PointCloud>) {
    let site = Site::generate(seed, &SiteConfig::default());
    let scans = {
        let mut sim = Simulation::new(&site, SimConfig::new(RobotKind::Dog, 7));
        if walk_m > 0.0 {
            sim.command(&RobotCommand::FollowWaypoints {
                waypoints_m: vec![Point2::new(walk_m, 0.0)],
                speed_mps: None,
            });
        }
        let mut scans = Vec::new();
        while scans.len() < sweeps {
            for e in sim.advance(0.1, &Sequential) {
                if let SimEvent::Sweep { sweep, .. } = e {
                    scans.push(sweep.deskewed_in_world().0);
                }
            }
        }
        scans.truncate(sweeps);
        scans
    };
    (site, scans)
}

/// A cloud in frame `map` from points and one intensity for all.
pub(crate) fn cloud(points: &[[f32; 3]], intensity: f32) -> PointCloud {
    let mut c = PointCloud::new(Time::from_ns(0), "map");
    c.positions_m = points.to_vec();
    c.intensity = vec![intensity; points.len()];
    c
}

/// Points every `step_m` on the rectangle [x0, x1] x [y0, y1] at height z.
pub(crate) fn plane(x0: f32, y0: f32, x1: f32, y1: f32, z: f32, step_m: f32) -> Vec<[f32; 3]> {
    let nx = ((x1 - x0) / step_m).round() as i32;
    let ny = ((y1 - y0) / step_m).round() as i32;
    let mut out = Vec::new();
    for j in 0..=ny {
        for i in 0..=nx {
            out.push([x0 + i as f32 * step_m, y0 + j as f32 * step_m, z]);
        }
    }
    out
}
