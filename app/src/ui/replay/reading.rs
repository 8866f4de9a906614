//! Reading a recording into the replay: each message through the mission core as it was
//! recorded, what the robot's own topics said, and a snapshot of the panels every
//! [`SNAPSHOT_PERIOD_S`] of recording time.
//!
//! Owns [`ReplayFeed::read`] and what it calls. Does not own the timeline over what was read
//! (`replay`'s seek, play and update).

use std::time::Instant;

use serde_json::Value;
use sitescan_core::bev::BevScale;
use sitescan_core::io::{Envelope, Message, Role};
use sitescan_core::link::topics::{SCAFFOLDS_TOPIC, STATE_TOPIC};
use sitescan_core::mission::{Event, MissionConfig, MissionState, SensorMessage};
use sitescan_core::scaffold::Scaffold;
use sitescan_core::types::{Time, pose2_from_pose3};

use super::packed_bev::PackedBev;
use super::{READ_UPDATE_PERIOD, ReplayFeed, SNAPSHOT_PERIOD_S, Snapshot};
use crate::ui::link_feed::parse;
use crate::ui::live::{BevFrame, ScaffoldRow, state_name};

/// One message as the read-ahead made it.
enum Read {
    Message(Envelope),
    Json(std::sync::Arc<str>, Value),
}

impl ReplayFeed {
    /// Reads the whole file, calling `progress` every [`READ_UPDATE_PERIOD`] (it returns false
    /// to stop: the window went away). A message that does not decode is logged and skipped.
    pub(super) fn read(&mut self, progress: &mut dyn FnMut(&mut ReplayFeed) -> bool) {
        let Some(recording) = self.recording.take() else {
            return;
        };
        let roles = recording.roles();
        let cloud_topic = roles.topic_for(Role::RegisteredScan).map(str::to_string);
        let odom_topic = roles.topic_for(Role::Odometry).map(str::to_string);
        let map_topic = roles.topic_for(Role::Map2d).map(str::to_string);
        let rec = &recording;
        // Decoding runs in the stream's parallel read-ahead.
        let stream = recording.raw_messages().map_ahead(move |raw| {
            let topic = rec.topic_of(&raw)?.clone();
            let t = Time::from_log_time(raw.log_time_ns);
            let item = match &*topic {
                STATE_TOPIC | SCAFFOLDS_TOPIC => serde_json::from_slice::<Value>(&raw.data)
                    .map(|v| Read::Json(topic.clone(), v))
                    .map_err(|e| format!("{topic} at {t}: not JSON: {e}")),
                tp if [&cloud_topic, &odom_topic, &map_topic]
                    .iter()
                    .any(|wanted| wanted.as_deref() == Some(tp)) =>
                {
                    match rec.decode(&raw) {
                        Ok(Some(env)) => Ok(Read::Message(env)),
                        Ok(None) => return None,
                        Err(e) => Err(e.to_string()),
                    }
                }
                _ => return None,
            };
            Some((t, item))
        });
        // The first message is shown at once (and the timeline's controls are taken then).
        let mut last_update = Instant::now() - READ_UPDATE_PERIOD;
        let mut next_snapshot_s = 0.0;
        let mut skipped = 0u64;
        for item in stream {
            let (stamp, read) = match item {
                Ok(Some((stamp, Ok(read)))) => (stamp, read),
                Ok(None) => continue,
                Ok(Some((_, Err(e)))) => {
                    skipped += 1;
                    if skipped <= 20 {
                        self.log.push(format!("skipped: {e}"));
                    }
                    continue;
                }
                Err(e) => {
                    self.log.push(format!("skipped a damaged part: {e}"));
                    continue;
                }
            };
            let t = self.rel_s(stamp);
            self.take(read, stamp, t);
            self.read_s = self.read_s.max(t);
            if self.read_s >= next_snapshot_s {
                self.snapshot(self.read_s);
                next_snapshot_s = self.read_s + SNAPSHOT_PERIOD_S;
            }
            if last_update.elapsed() >= READ_UPDATE_PERIOD {
                last_update = Instant::now();
                if self.follow_reading {
                    self.cursor_s = self.read_s;
                }
                if !progress(self) {
                    return;
                }
            }
        }
        if skipped > 20 {
            self.log.push(format!("{skipped} messages skipped in all"));
        }
        let error = recording
            .catalog()
            .error
            .as_ref()
            .map(|e| format!("the file ends early: {e}"));
        if let Some(e) = &error {
            self.log.push(e.clone());
        }
        let end = self.read_s;
        self.snapshot(end);
        self.finish(error);
    }

    fn finish(&mut self, error: Option<String>) {
        self.done_reading = true;
        self.error = error;
        self.duration_s = self.read_s;
        if self.follow_reading {
            self.cursor_s = self.read_s;
        }
        self.log.push(format!(
            "read {:.1} s of recording: {} map points, {} scaffolds; the timeline goes anywhere in it",
            self.read_s,
            self.mission.map().len(),
            self.mission.registry().scaffolds().len()
        ));
        if !self.maps.is_empty() {
            self.log.push(format!(
                "{} 2D maps ({} KB compressed): the floor plan shows the one at the cursor",
                self.maps.len(),
                self.maps.packed_bytes() / 1024
            ));
        }
    }

    /// One message of the recording into the mission (or the robot's recorded topics).
    fn take(&mut self, read: Read, stamp: Time, t: f64) {
        let events = match read {
            Read::Message(Envelope {
                message: Message::PointCloud(cloud),
                ..
            }) => {
                let mut events = self.mission.ingest(SensorMessage::Cloud(cloud));
                self.map_sizes.push((t, self.mission.map().len()));
                events.extend(self.mission.tick(stamp).events);
                events
            }
            Read::Message(Envelope {
                message: Message::Odometry(odom),
                ..
            }) => {
                let pose = pose2_from_pose3(&odom.frame_from_child);
                let speed = odom.twist.linear_mps.xy().norm();
                self.poses.push((t, pose, speed));
                self.mission.ingest(SensorMessage::Odometry(odom))
            }
            Read::Message(Envelope {
                message: Message::Pose(p),
                ..
            }) => {
                // A 2D robot's pose (hector_mapping's `/slam_out_pose`): the trail, no mission.
                self.poses.push((t, pose2_from_pose3(&p.pose), 0.0));
                Vec::new()
            }
            Read::Message(Envelope {
                topic,
                message: Message::OccupancyGrid(grid),
                ..
            }) => {
                if let Err(e) = self.maps.push(&topic, t, grid) {
                    self.log.push(format!("skipped: {e}"));
                }
                Vec::new()
            }
            Read::Message(_) => Vec::new(),
            Read::Json(topic, v) if &*topic == SCAFFOLDS_TOPIC => {
                if let Some(list) = parse::<Vec<Scaffold>>(v.get("scaffolds")) {
                    self.recorded.scaffolds = Some(rows(list));
                }
                Vec::new()
            }
            Read::Json(_, v) => {
                if let Some(s) = parse::<MissionState>(v.get("state").or(v.get("to"))) {
                    if self.recorded.state != Some(s) {
                        self.log
                            .push(format!("{t:7.1} s  robot: {}", state_name(&s)));
                    }
                    self.recorded.state = Some(s);
                }
                Vec::new()
            }
        };
        for e in events {
            match e {
                Event::StateChanged { from, to, reason } if !self.has_recorded_topics => {
                    self.log.push(format!(
                        "{t:7.1} s  {} -> {}: {reason}",
                        state_name(&from),
                        state_name(&to)
                    ));
                }
                Event::Detections { detections, .. } => self.detections = detections,
                Event::PlanUpdated { tour, .. } => self.tour = tour,
                _ => {}
            }
        }
    }

    /// What the panels show now, kept for time `t`.
    fn snapshot(&mut self, t: f64) {
        let mission = &self.mission;
        let map = mission.map();
        let bev_version = mission.bev().map_version();
        let bev = match self.bevs.last() {
            Some(b) if b.map_version == bev_version => Some(self.bevs.len() - 1),
            _ if map.is_empty() => None,
            _ => {
                let frame = BevFrame {
                    grid: *mission.bev().grid(),
                    image: mission.bev().to_rgb8(map.ground(), &BevScale::default()),
                    map_version: bev_version,
                };
                PackedBev::pack(&frame).map(|p| {
                    self.bevs.push(p);
                    self.bevs.len() - 1
                })
            }
        };
        let scaffolds = match &self.recorded.scaffolds {
            Some(list) if self.has_recorded_topics => list.clone(),
            _ => rows(mission.registry().scaffolds().to_vec()),
        };
        let state = match self.recorded.state {
            Some(s) if self.has_recorded_topics => s,
            _ => mission.state(),
        };
        self.snapshots.push(Snapshot {
            time_s: t,
            state,
            path_in_map: mission.path_in_map().map(<[_]>::to_vec).unwrap_or_default(),
            tour: self.tour.clone(),
            scaffolds,
            detections: self.detections.clone(),
            map_points: map.len(),
            map_version: map.version(),
            bev,
            log_lines: self.log.len(),
        });
    }
}

fn rows(list: Vec<Scaffold>) -> Vec<ScaffoldRow> {
    ScaffoldRow::rows(list, &MissionConfig::default().scan_points.distance)
}
