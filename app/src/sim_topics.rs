//! The simulator's topics in an MCAP, laid out like a real robot's: Ouster's raw cloud, the IMU,
//! LIO-SAM's registered cloud, odometry and path, the 2D laser, `/tf`, and the ground truth
//! beside them.
//!
//! Owns [`SimTopics`]: what `sitescan sim` and `sitescan run` write for each [`SimEvent`], the
//! topic names and rates (`/tf` and the truth pose at 10 Hz, the path at 1 Hz), and the counts.
//! Does not own the simulation (`sitescan_core::sim`) or the mission's own topics (`run_cmd`).

use std::io::{Seek, Write};

use serde_json::json;
use sitescan_core::io::{CloudLayout, McapWriter, Message, RawCloud};
use sitescan_core::sim::lidar::LidarSweep;
use sitescan_core::sim::{SimEvent, Simulation, Site};
use sitescan_core::types::{Odometry, Path as RosPath, Pose3, PoseStamped, Time, TransformStamped};

/// How many messages of each sensor were written.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct SimCounts {
    pub sweeps: u64,
    pub scans: u64,
    pub imu: u64,
    pub returns: u64,
    pub collisions: u64,
}

/// Which of the heavy topics are written.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CloudTopics {
    /// Ouster's raw organised cloud (`/os_cloud_node/points`, 6 MB a sweep).
    pub raw: bool,
    /// The truth label cloud beside the registered one (`/sitescan/ground_truth/labels`).
    pub labels: bool,
    /// Least time between two written sweeps (registered cloud, labels, raw); 0: every sweep.
    pub min_period_s: f64,
}

impl CloudTopics {
    /// Every sweep, every cloud: what `sitescan sim` writes.
    pub fn all() -> Self {
        Self {
            raw: true,
            labels: true,
            min_period_s: 0.0,
        }
    }
}

/// Writes a simulation's events as robot topics (see the module doc).
pub struct SimTopics {
    clouds: CloudTopics,
    next_cloud: Time,
    t0: Time,
    path: RosPath,
    next_tf: Time,
    next_path: Time,
    body_from_lidar: Pose3,
    pub counts: SimCounts,
}

fn pose_json(p: &Pose3) -> serde_json::Value {
    let t = p.translation.vector;
    let q = p.rotation;
    json!({"x": t.x, "y": t.y, "z": t.z, "qx": q.i, "qy": q.j, "qz": q.k, "qw": q.w})
}

/// The Ouster-layout raw cloud (sensor frame, organized, no-return points zero).
pub(crate) fn raw_cloud(sweep: &LidarSweep) -> RawCloud {
    let layout = CloudLayout::ouster();
    let mut c = RawCloud::zeroed(
        sweep.stamp,
        "os_sensor",
        sweep.channels as u32,
        sweep.columns as u32,
        layout,
    );
    c.is_dense = false;
    for i in 0..sweep.len() {
        let p = sweep.xyz_m[i];
        c.put(i, 0, &p[0].to_le_bytes());
        c.put(i, 4, &p[1].to_le_bytes());
        c.put(i, 8, &p[2].to_le_bytes());
        c.put(i, 16, &sweep.intensity[i].to_le_bytes());
        c.put(i, 20, &sweep.t_ns[i].to_le_bytes());
        c.put(i, 24, &sweep.reflectivity[i].to_le_bytes());
        c.put(i, 26, &sweep.ring[i].to_le_bytes());
        c.put(i, 28, &sweep.ambient[i].to_le_bytes());
        c.put(i, 32, &sweep.range_mm[i].to_le_bytes());
    }
    c
}

/// The registered (deskewed, map-frame) cloud in LIO-SAM's XYZI layout, and the label cloud.
fn registered_clouds(
    site: &Site,
    sweep: &LidarSweep,
    odom_from_world: &Pose3,
) -> (RawCloud, RawCloud) {
    let (world, ids) = sweep.deskewed_in_world();
    let n = world.len() as u32;
    let mut reg = RawCloud::zeroed(sweep.stamp, "odom", 1, n, CloudLayout::xyzi());
    let mut labels = RawCloud::zeroed(sweep.stamp, "map", 1, n, CloudLayout::labels());
    for (i, p) in world.points().enumerate() {
        let q = odom_from_world * p;
        reg.put(i, 0, &(q.x as f32).to_le_bytes());
        reg.put(i, 4, &(q.y as f32).to_le_bytes());
        reg.put(i, 8, &(q.z as f32).to_le_bytes());
        reg.put(i, 16, &world.intensity[i].to_le_bytes());
        labels.put(i, 0, &(p.x as f32).to_le_bytes());
        labels.put(i, 4, &(p.y as f32).to_le_bytes());
        labels.put(i, 8, &(p.z as f32).to_le_bytes());
        let id = ids.get(i).copied().unwrap_or(0);
        labels.put(i, 12, &id.to_le_bytes());
        let class = site.object(id).map_or(0, |o| o.class.code());
        labels.put(i, 16, &[class]);
    }
    (reg, labels)
}

/// `/tf_static` of a simulated robot at its start: body to each sensor, and map to odom.
pub(crate) fn static_transforms(sim: &Simulation<'_>) -> Vec<TransformStamped> {
    let t0 = sim.time();
    sim.body_from_sensors()
        .into_iter()
        .map(|(frame, pose)| TransformStamped {
            stamp: t0,
            parent_frame: "base_link".into(),
            child_frame: frame.into(),
            parent_from_child: pose,
        })
        .chain(std::iter::once(TransformStamped {
            stamp: t0,
            parent_frame: "map".into(),
            child_frame: "odom".into(),
            parent_from_child: Pose3::identity(),
        }))
        .collect()
}

impl SimTopics {
    /// Writes what holds for the whole run (the site's truth, `/tf_static`) and starts counting.
    pub fn begin<W: Write + Seek>(
        out: &mut McapWriter<W>,
        sim: &Simulation<'_>,
        clouds: CloudTopics,
    ) -> anyhow::Result<Self> {
        let t0 = sim.time();
        let site = sim.site();
        out.write_string(
            "/sitescan/ground_truth",
            t0,
            &json!({"kind": "site", "truth": &site.truth}).to_string(),
        )?;
        let statics = static_transforms(sim);
        out.write("/tf_static", t0, &Message::Tf(statics))?;
        Ok(Self {
            clouds,
            next_cloud: t0,
            t0,
            path: RosPath {
                stamp: t0,
                frame_id: "odom".into(),
                poses: Vec::new(),
            },
            next_tf: t0,
            next_path: t0,
            body_from_lidar: sim.robot().params().body_from_lidar,
            counts: SimCounts::default(),
        })
    }

    /// Writes one event (logged at the simulation's current time where the event has no stamp
    /// of its own that a driver would log it at).
    pub fn write<W: Write + Seek>(
        &mut self,
        out: &mut McapWriter<W>,
        sim: &Simulation<'_>,
        event: &SimEvent,
    ) -> anyhow::Result<()> {
        let site = sim.site();
        match event {
            SimEvent::Imu(m) => {
                self.counts.imu += 1;
                out.write("/imu/data", m.stamp, &Message::Imu(m.clone()))?;
            }
            SimEvent::Scan { scan, .. } => {
                self.counts.scans += 1;
                out.write("/scan", sim.time(), &Message::LaserScan(scan.clone()))?;
            }
            SimEvent::Sweep {
                sweep,
                odom_from_world,
            } => {
                self.counts.sweeps += 1;
                self.counts.returns += sweep.returns() as u64;
                let log = sim.time();
                if log >= self.next_cloud {
                    self.next_cloud =
                        log + std::time::Duration::from_secs_f64(self.clouds.min_period_s.max(0.0));
                    if self.clouds.raw {
                        out.write_cloud("/os_cloud_node/points", log, &raw_cloud(sweep))?;
                    }
                    let (reg, labels) = registered_clouds(site, sweep, odom_from_world);
                    out.write_cloud("/lio_sam/mapping/cloud_registered_raw", log, &reg)?;
                    if self.clouds.labels {
                        out.write_cloud("/sitescan/ground_truth/labels", log, &labels)?;
                    }
                }
                // LIO-SAM's odometry: the body at the scan's stamp (its start), in odom.
                let world_from_body = sweep
                    .world_from_sensor_start()
                    .copied()
                    .unwrap_or_else(Pose3::identity)
                    * self.body_from_lidar.inverse();
                let odom = Odometry {
                    stamp: sweep.stamp,
                    frame_id: "odom".into(),
                    child_frame_id: "base_link".into(),
                    frame_from_child: odom_from_world * world_from_body,
                    twist: sim.robot().body_twist(),
                };
                out.write("/lio_sam/mapping/odometry", log, &Message::Odometry(odom))?;
            }
            SimEvent::Pose {
                stamp,
                world_from_body,
                odom_from_body,
            } => {
                let stamp = *stamp;
                if stamp >= self.next_tf {
                    let tf = TransformStamped {
                        stamp,
                        parent_frame: "odom".into(),
                        child_frame: "base_link".into(),
                        parent_from_child: *odom_from_body,
                    };
                    out.write("/tf", stamp, &Message::Tf(vec![tf]))?;
                    out.write_string(
                        "/sitescan/ground_truth",
                        stamp,
                        &json!({"kind": "pose", "stamp_ns": stamp.ns, "world_from_body": pose_json(world_from_body)}).to_string(),
                    )?;
                    self.next_tf = stamp + std::time::Duration::from_millis(100);
                }
                if stamp >= self.next_path {
                    self.path.stamp = stamp;
                    self.path.poses.push(PoseStamped {
                        stamp,
                        frame_id: "odom".into(),
                        pose: *odom_from_body,
                    });
                    out.write(
                        "/lio_sam/mapping/path",
                        stamp,
                        &Message::Path(self.path.clone()),
                    )?;
                    self.next_path = stamp + std::time::Duration::from_secs(1);
                }
            }
            SimEvent::Collision { stamp, object_id } => {
                self.counts.collisions += 1;
                let class = site.object(*object_id).map(|o| o.class);
                eprintln!(
                    "sitescan: warning: collision with object {object_id} ({class:?}) at t = {:.2} s",
                    (*stamp - self.t0) as f64 * 1e-9
                );
                out.write_string(
                    "/sitescan/ground_truth",
                    *stamp,
                    &json!({"kind": "collision", "stamp_ns": stamp.ns, "object_id": object_id})
                        .to_string(),
                )?;
            }
            SimEvent::CommandDone { .. } => {}
        }
        Ok(())
    }
}
