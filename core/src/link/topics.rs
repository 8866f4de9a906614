//! The names of the topics a sitescan robot serves beyond the ROS ones, shared by the robot
//! (`sitescan robot`) and its clients. Their JSON is documented in `docs/operator-protocol.md`.

/// The mission's state: `{"state": {...}, "from"?, "reason"?, "time_s"}` on every change and
/// once a second.
pub const STATE_TOPIC: &str = "/sitescan/mission/state";
/// The latest plan: `{"tour", "uncovered", "path_in_map"}`.
pub const PLAN_TOPIC: &str = "/sitescan/mission/plan";
/// The scaffold registry: `{"scaffolds": [...]}`.
pub const SCAFFOLDS_TOPIC: &str = "/sitescan/mission/scaffolds";
/// The viewpoints still to scan, in tour order: `{"scan_points": [...]}`.
pub const SCAN_POINTS_TOPIC: &str = "/sitescan/mission/scan_points";
/// Every command the mission gives the robot base: `{"command", "time_s"}`.
pub const ROBOT_COMMAND_TOPIC: &str = "/sitescan/mission/robot_command";
