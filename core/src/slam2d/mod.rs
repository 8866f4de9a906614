//! 2D SLAM from a laser alone: Hector-style scan-to-map matching (seed 1, Eq. 1-5; Kohlbrecher
//! et al. 2011) on a multi-resolution log-odds occupancy map.
//!
//! Owns the map levels ([`grid`], [`multires`]), the bilinear map value and gradient
//! ([`bilinear`]), Gauss-Newton matching ([`gauss_newton`]), the start search without odometry
//! and the choice among starts ([`matching`], [`branch_and_bound`], with a sub-sampled log's
//! step size learned by [`step_sizes`]), the map update by ray
//! casting ([`ray_update`]), the scan endpoints ([`scan_points`]) and two pipelines: Hector's
//! own ([`HectorSlam`]: one map, no loop closure) and one that closes loops ([`GraphSlam`]:
//! the same matching on local submaps, a [`pose_graph`] over every scan, loop constraints found
//! by branch and bound, and ambiguous scans decided by the scans after them). [`keyframes`] refines a front end's trajectory afterwards: a pose
//! graph over keyframes matched by point-to-line [`icp`]. None reads ground truth; trajectory and map errors are in
//! [`crate::metrics`]. Reading logs is [`crate::io`]'s.
//!
//! ```
//! use sitescan_core::slam2d::{HectorSlam, SlamParams};
//! use sitescan_core::types::LaserScan;
//!
//! let mut slam = HectorSlam::new(SlamParams::default());
//! let scan = LaserScan {
//!     angle_min_rad: -1.5,
//!     angle_max_rad: 1.5,
//!     angle_increment_rad: 0.01,
//!     range_min_m: 0.1,
//!     range_max_m: 20.0,
//!     ranges_m: vec![3.0; 301],
//!     ..LaserScan::default()
//! };
//! let world_from_robot = slam.update(&scan, None); // None: no odometry prior
//! let map = slam.occupancy_grid(); // ROS convention: 0 free, 100 occupied, -1 unknown
//! assert_eq!(slam.poses().len(), 1);
//! assert!(map.data.contains(&100));
//! # let _ = world_from_robot;
//! ```

pub mod bilinear;
pub mod branch_and_bound;
pub mod gauss_newton;
pub mod graph_slam;
pub mod grid;
mod hector;
pub mod icp;
pub mod keyframes;
pub mod matching;
pub mod multires;
mod params;
pub mod pose_graph;
pub mod ray_update;
pub mod scan_points;
pub mod step_sizes;
#[cfg(test)]
mod tests;

pub use graph_slam::GraphSlam;
pub use grid::LogOddsGrid;
pub use hector::{HectorSlam, StampedPose2};
pub use multires::MultiResolutionMap;
pub use params::{SlamParams, logit};
