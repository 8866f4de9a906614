//! Topic roles: which topic is the registered scan, the raw scan, the odometry, and so on.
//!
//! Owns the rules of `DESIGN.md` "Data in": a role is given by schema and well-known name, or
//! by the user. A topic of the right schema whose name is not a well-known one gets a role only
//! by a stated name hint, and that is reported; two candidates for one role, or a role nobody
//! fills, are reported too. Nothing is guessed silently.

use std::collections::BTreeMap;
use std::fmt;
use std::str::FromStr;

use super::msgs::MessageKind;

/// What a topic is for in a mission.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// A scan already registered in the map frame (LIO-SAM `cloud_registered_raw`).
    RegisteredScan,
    /// A scan in the sensor frame.
    RawScan,
    /// The robot's pose: odometry, pose or path.
    Odometry,
    Imu,
    /// A 2D laser scan.
    Scan2d,
    /// A 2D occupancy map.
    Map2d,
    Transforms,
    /// Simulator or reference truth: read by metrics only.
    GroundTruth,
}

impl Role {
    pub const ALL: [Role; 8] = [
        Role::RegisteredScan,
        Role::RawScan,
        Role::Odometry,
        Role::Imu,
        Role::Scan2d,
        Role::Map2d,
        Role::Transforms,
        Role::GroundTruth,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Role::RegisteredScan => "registered_scan",
            Role::RawScan => "raw_scan",
            Role::Odometry => "odometry",
            Role::Imu => "imu",
            Role::Scan2d => "scan_2d",
            Role::Map2d => "map_2d",
            Role::Transforms => "transforms",
            Role::GroundTruth => "ground_truth",
        }
    }

    /// Well-known topic names, most preferred first.
    fn well_known(self) -> &'static [&'static str] {
        match self {
            Role::RegisteredScan => &[
                "/lio_sam/mapping/cloud_registered_raw",
                "/lio_sam/mapping/cloud_registered",
            ],
            Role::RawScan => &[
                "/os_cloud_node/points",
                "/points_raw",
                "/points",
                "/velodyne_points",
            ],
            Role::Odometry => &[
                "/lio_sam/mapping/odometry",
                "/slam_out_pose",
                "/lio_sam/mapping/path",
            ],
            Role::Imu => &["/imu/data", "/imu_raw"],
            Role::Scan2d => &["/scan"],
            Role::Map2d => &["/map"],
            Role::Transforms => &["/tf", "/tf_static"],
            Role::GroundTruth => &[],
        }
    }

    /// The schemas a topic of this role may carry.
    fn accepts(self, kind: MessageKind) -> bool {
        use MessageKind as K;
        match self {
            Role::RegisteredScan | Role::RawScan => kind == K::PointCloud2,
            Role::Odometry => matches!(kind, K::Odometry | K::PoseStamped | K::Path),
            Role::Imu => kind == K::Imu,
            Role::Scan2d => kind == K::LaserScan,
            Role::Map2d => kind == K::OccupancyGrid,
            Role::Transforms => kind == K::TfMessage,
            Role::GroundTruth => true,
        }
    }

    /// A role every topic of a kind can only have (no naming needed).
    fn only_role_of(kind: MessageKind) -> Option<Role> {
        match kind {
            MessageKind::Imu => Some(Role::Imu),
            MessageKind::LaserScan => Some(Role::Scan2d),
            MessageKind::OccupancyGrid => Some(Role::Map2d),
            MessageKind::TfMessage => Some(Role::Transforms),
            MessageKind::Odometry | MessageKind::PoseStamped | MessageKind::Path => {
                Some(Role::Odometry)
            }
            MessageKind::PointCloud2 | MessageKind::Image | MessageKind::CompressedImage => None,
        }
    }
}

impl fmt::Display for Role {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Role {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Role::ALL
            .into_iter()
            .find(|r| r.name() == s)
            .ok_or_else(|| {
                format!(
                    "unknown role `{s}` (roles: {})",
                    Role::ALL.map(Role::name).join(", ")
                )
            })
    }
}

/// Why a topic has its role.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RoleSource {
    /// A well-known name with the right schema.
    WellKnownName,
    /// The schema allows only this role.
    Schema,
    /// The right schema and a telling word in the name (reported).
    NameHint,
    /// Given by the user.
    Override,
}

/// The role of one topic.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct TopicRole {
    pub topic: String,
    pub role: Option<Role>,
    pub source: Option<RoleSource>,
    /// True for the one topic that fills its role (the others of the same role are ignored).
    pub primary: bool,
}

/// The roles of a recording's topics and what was unclear about them.
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize)]
pub struct RoleAssignment {
    pub topics: Vec<TopicRole>,
    /// Ambiguities, guesses by name hint, missing roles: for the user to read and override.
    pub notes: Vec<String>,
}

impl RoleAssignment {
    /// The topic that fills `role`, if any.
    pub fn topic_for(&self, role: Role) -> Option<&str> {
        self.topics
            .iter()
            .find(|t| t.primary && t.role == Some(role))
            .map(|t| t.topic.as_str())
    }

    pub fn role_of(&self, topic: &str) -> Option<Role> {
        self.topics
            .iter()
            .find(|t| t.topic == topic)
            .and_then(|t| t.role)
    }
}

/// A user's override: `TOPIC=ROLE`, or `TOPIC=none` to ignore a topic.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RoleOverride {
    pub topic: String,
    pub role: Option<Role>,
}

impl FromStr for RoleOverride {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (topic, role) = s
            .split_once('=')
            .ok_or_else(|| format!("role override `{s}` is not TOPIC=ROLE"))?;
        let role = if role == "none" {
            None
        } else {
            Some(role.parse()?)
        };
        Ok(Self {
            topic: topic.to_string(),
            role,
        })
    }
}

fn name_hint(topic: &str, kind: MessageKind) -> Option<(Role, &'static str)> {
    let lower = topic.to_ascii_lowercase();
    if lower.starts_with("/sitescan/ground_truth") {
        return Some((Role::GroundTruth, "sitescan/ground_truth"));
    }
    if kind != MessageKind::PointCloud2 {
        return None;
    }
    for word in ["registered", "map_cloud", "cloud_map"] {
        if lower.contains(word) {
            return Some((Role::RegisteredScan, word));
        }
    }
    for word in ["points", "velodyne", "lidar", "ouster", "livox", "cloud"] {
        if lower.contains(word) {
            return Some((Role::RawScan, word));
        }
    }
    None
}

/// Assigns roles to `(topic, schema name)` pairs; `overrides` win over every rule.
pub fn assign_roles<'a>(
    topics: impl IntoIterator<Item = (&'a str, &'a str)>,
    overrides: &[RoleOverride],
) -> RoleAssignment {
    let mut out = RoleAssignment::default();
    for (topic, schema) in topics {
        if out.topics.iter().any(|t| t.topic == topic) {
            continue; // several bag connections on one topic
        }
        let kind = MessageKind::from_schema_name(schema);
        let (role, source) = if let Some(o) = overrides.iter().find(|o| o.topic == topic) {
            (o.role, Some(RoleSource::Override))
        } else if topic.starts_with("/sitescan/ground_truth") {
            (Some(Role::GroundTruth), Some(RoleSource::WellKnownName))
        } else if let Some(kind) = kind {
            if let Some(r) = Role::ALL
                .into_iter()
                .find(|r| r.accepts(kind) && r.well_known().contains(&topic))
            {
                (Some(r), Some(RoleSource::WellKnownName))
            } else if let Some(r) = Role::only_role_of(kind) {
                (Some(r), Some(RoleSource::Schema))
            } else if let Some((r, word)) = name_hint(topic, kind) {
                out.notes.push(format!("{topic}: taken as {r} because its name contains `{word}` (override with {topic}=ROLE)"));
                (Some(r), Some(RoleSource::NameHint))
            } else {
                if kind == MessageKind::PointCloud2 {
                    out.notes.push(format!("{topic}: a PointCloud2 of no known role; set {topic}=registered_scan or {topic}=raw_scan to use it"));
                }
                (None, None)
            }
        } else {
            (None, None)
        };
        out.topics.push(TopicRole {
            topic: topic.to_string(),
            role,
            source,
            primary: false,
        });
    }
    choose_primaries(&mut out);
    out
}

/// For every role, the one topic that fills it: an override first, then the most preferred
/// well-known name, then the first by name. The others are reported.
fn choose_primaries(out: &mut RoleAssignment) {
    let mut by_role: BTreeMap<Role, Vec<usize>> = BTreeMap::new();
    for (i, t) in out.topics.iter().enumerate() {
        if let Some(r) = t.role {
            by_role.entry(r).or_default().push(i);
        }
    }
    for (role, mut candidates) in by_role {
        // Several transform and ground-truth topics all count (/tf and /tf_static together).
        if matches!(role, Role::Transforms | Role::GroundTruth) {
            for &i in &candidates {
                out.topics[i].primary = true;
            }
            continue;
        }
        let rank = |t: &TopicRole| {
            let source_rank = match t.source {
                Some(RoleSource::Override) => 0,
                Some(RoleSource::WellKnownName) => 1,
                Some(RoleSource::Schema) => 2,
                _ => 3,
            };
            let name_rank = role
                .well_known()
                .iter()
                .position(|n| *n == t.topic)
                .unwrap_or(usize::MAX);
            (source_rank, name_rank, t.topic.clone())
        };
        candidates.sort_by_key(|&i| rank(&out.topics[i]));
        out.topics[candidates[0]].primary = true;
        // Passing over a well-known name of lower preference (LIO-SAM's path when its
        // odometry is there) goes without saying; passing over any other topic is reported.
        let passed_over_unknown = candidates[1..]
            .iter()
            .any(|&i| out.topics[i].source != Some(RoleSource::WellKnownName));
        if passed_over_unknown {
            let others: Vec<&str> = candidates[1..]
                .iter()
                .map(|&i| out.topics[i].topic.as_str())
                .collect();
            out.notes.push(format!(
                "{role}: {} chosen over {} (override with TOPIC={role})",
                out.topics[candidates[0]].topic,
                others.join(", ")
            ));
        }
    }
    let has = |r: Role| out.topics.iter().any(|t| t.primary && t.role == Some(r));
    if !has(Role::RegisteredScan) && !has(Role::RawScan) && !has(Role::Scan2d) {
        out.notes
            .push("no scan topic (registered, raw or 2D): there is nothing to map".into());
    } else if !has(Role::RegisteredScan) && has(Role::RawScan) {
        out.notes
            .push("no registered scan: raw scans will be registered by LiDAR odometry".into());
    }
    if (has(Role::RegisteredScan) || has(Role::RawScan)) && !has(Role::Odometry) {
        out.notes.push(
            "no odometry or pose topic: the robot's pose comes from scan registration".into(),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lio_sam_topics_get_their_roles_by_name() {
        let a = assign_roles(
            [
                (
                    "/lio_sam/mapping/cloud_registered_raw",
                    "sensor_msgs/msg/PointCloud2",
                ),
                ("/os_cloud_node/points", "sensor_msgs/msg/PointCloud2"),
                ("/lio_sam/mapping/odometry", "nav_msgs/msg/Odometry"),
                ("/imu/data", "sensor_msgs/Imu"),
            ],
            &[],
        );
        assert_eq!(
            a.topic_for(Role::RegisteredScan),
            Some("/lio_sam/mapping/cloud_registered_raw")
        );
        assert_eq!(a.topic_for(Role::RawScan), Some("/os_cloud_node/points"));
        assert_eq!(
            a.topic_for(Role::Odometry),
            Some("/lio_sam/mapping/odometry")
        );
        assert_eq!(a.topic_for(Role::Imu), Some("/imu/data"));
        assert!(a.notes.is_empty(), "{:?}", a.notes);
    }

    #[test]
    fn an_unknown_cloud_name_is_reported_not_silently_used() {
        let a = assign_roles([("/sensor_a", "sensor_msgs/msg/PointCloud2")], &[]);
        assert_eq!(a.role_of("/sensor_a"), None);
        assert!(
            a.notes
                .iter()
                .any(|n| n.contains("/sensor_a") && n.contains("no known role"))
        );
    }

    #[test]
    fn a_name_hint_is_used_and_said() {
        let a = assign_roles(
            [("/hesai/lidar_points", "sensor_msgs/msg/PointCloud2")],
            &[],
        );
        assert_eq!(a.topic_for(Role::RawScan), Some("/hesai/lidar_points"));
        assert!(
            a.notes
                .iter()
                .any(|n| n.contains("because its name contains"))
        );
    }

    #[test]
    fn two_candidates_are_reported_and_the_well_known_one_wins() {
        let a = assign_roles(
            [
                ("/odom_wheel", "nav_msgs/Odometry"),
                ("/lio_sam/mapping/odometry", "nav_msgs/Odometry"),
            ],
            &[],
        );
        assert_eq!(
            a.topic_for(Role::Odometry),
            Some("/lio_sam/mapping/odometry")
        );
        assert!(
            a.notes
                .iter()
                .any(|n| n.contains("chosen over /odom_wheel"))
        );
    }

    #[test]
    fn overrides_win() {
        let o: RoleOverride = "/odom_wheel=odometry".parse().expect("valid");
        let ignore: RoleOverride = "/imu/data=none".parse().expect("valid");
        let a = assign_roles(
            [
                ("/odom_wheel", "nav_msgs/Odometry"),
                ("/lio_sam/mapping/odometry", "nav_msgs/Odometry"),
                ("/imu/data", "sensor_msgs/Imu"),
            ],
            &[o, ignore],
        );
        assert_eq!(a.topic_for(Role::Odometry), Some("/odom_wheel"));
        assert_eq!(a.topic_for(Role::Imu), None);
        assert!("/x=bogus".parse::<RoleOverride>().is_err());
    }

    #[test]
    fn missing_roles_are_reported() {
        let a = assign_roles([("/imu/data", "sensor_msgs/msg/Imu")], &[]);
        assert!(a.notes.iter().any(|n| n.contains("nothing to map")));
    }
}
