//! Core data types: what every part of sitescan speaks.
//!
//! Owns time ([`Time`]), poses ([`Pose2`], [`Pose3`], stamped forms), point clouds as struct of
//! arrays ([`PointCloud`]), [`Twist`], [`Imu`], [`Odometry`], [`LaserScan`], [`OccupancyGrid`],
//! oriented ground rectangles ([`Footprint`]), images, and the [`RobotCommand`]s a mission gives a robot. Knows nothing of files or wire formats (that is `io`).

mod command;
mod footprint;
mod grid;
mod image;
mod laser;
mod pointcloud;
mod pose;
mod time;

pub use command::RobotCommand;
pub use footprint::{Footprint, wrap_angle};
pub use grid::{GridCell, OccupancyGrid};
pub use image::{CompressedImage, Image};
pub use laser::LaserScan;
pub use pointcloud::{PointCloud, PointCloudError};
pub use pose::{
    Imu, Odometry, Path, Pose2, Pose3, PoseStamped, TransformStamped, Twist, pose2_from_pose3,
    pose3_from_pose2, yaw_of,
};
pub use time::Time;
