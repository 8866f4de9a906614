//! Poses, transforms, twists and the pose-carrying messages (IMU, odometry, path).
//!
//! A pose is a rigid transform named by what it maps: `world_from_robot` takes a point in the
//! robot frame to the world frame. 3D poses are `nalgebra::Isometry3<f64>`, 2D are `Isometry2`.

use nalgebra::{Isometry2, Isometry3, UnitQuaternion, Vector3};

use super::Time;

/// A 3D rigid transform (rotation then translation), `a_from_b`.
pub type Pose3 = Isometry3<f64>;
/// A planar rigid transform: x, y, yaw.
pub type Pose2 = Isometry2<f64>;

/// Yaw (rotation about z) of a 3D rotation, in radians, in (-pi, pi].
pub fn yaw_of(rotation: &UnitQuaternion<f64>) -> f64 {
    rotation.euler_angles().2
}

/// The planar part of a 3D pose: x, y and yaw (z, roll and pitch are dropped).
pub fn pose2_from_pose3(pose: &Pose3) -> Pose2 {
    Pose2::new(
        nalgebra::Vector2::new(pose.translation.x, pose.translation.y),
        yaw_of(&pose.rotation),
    )
}

/// A 2D pose lifted to 3D at height `z_m`.
pub fn pose3_from_pose2(pose: &Pose2, z_m: f64) -> Pose3 {
    Pose3::from_parts(
        nalgebra::Translation3::new(pose.translation.x, pose.translation.y, z_m),
        UnitQuaternion::from_euler_angles(0.0, 0.0, pose.rotation.angle()),
    )
}

/// Linear (m/s) and angular (rad/s) velocity, in the robot's body frame unless said otherwise.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Twist {
    pub linear_mps: Vector3<f64>,
    pub angular_radps: Vector3<f64>,
}

impl Twist {
    /// A planar body twist: forward, left, and turn rate.
    pub fn planar(forward_mps: f64, left_mps: f64, yaw_rate_radps: f64) -> Self {
        Self {
            linear_mps: Vector3::new(forward_mps, left_mps, 0.0),
            angular_radps: Vector3::new(0.0, 0.0, yaw_rate_radps),
        }
    }

    pub fn is_zero(&self) -> bool {
        self.linear_mps == Vector3::zeros() && self.angular_radps == Vector3::zeros()
    }
}

/// A pose with its time and frame (`geometry_msgs/PoseStamped`): `frame_from_body`.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseStamped {
    pub stamp: Time,
    pub frame_id: String,
    pub pose: Pose3,
}

/// One transform of a TF tree: `parent_from_child` at `stamp`.
#[derive(Debug, Clone, PartialEq)]
pub struct TransformStamped {
    pub stamp: Time,
    pub parent_frame: String,
    pub child_frame: String,
    pub parent_from_child: Pose3,
}

/// An IMU sample (`sensor_msgs/Imu`), in the IMU frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Imu {
    pub stamp: Time,
    pub frame_id: String,
    /// None when the driver does not estimate orientation (ROS: covariance[0] = -1).
    pub orientation: Option<UnitQuaternion<f64>>,
    pub angular_velocity_radps: Vector3<f64>,
    pub linear_acceleration_mps2: Vector3<f64>,
}

/// Odometry (`nav_msgs/Odometry`): `frame_from_child` and the child's twist (in the child frame).
#[derive(Debug, Clone, PartialEq)]
pub struct Odometry {
    pub stamp: Time,
    pub frame_id: String,
    pub child_frame_id: String,
    pub frame_from_child: Pose3,
    pub twist: Twist,
}

/// A trajectory (`nav_msgs/Path`).
#[derive(Debug, Clone, PartialEq)]
pub struct Path {
    pub stamp: Time,
    pub frame_id: String,
    pub poses: Vec<PoseStamped>,
}

impl Path {
    /// Length along the poses, in metres.
    pub fn length_m(&self) -> f64 {
        self.poses
            .windows(2)
            .map(|w| (w[1].pose.translation.vector - w[0].pose.translation.vector).norm())
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Point3, Translation3};
    use proptest::prelude::*;

    fn pose_strategy() -> impl Strategy<Value = Pose3> {
        (
            -100.0..100.0f64,
            -100.0..100.0f64,
            -10.0..10.0f64,
            -3.0..3.0f64,
            -1.5..1.5f64,
            -3.1..3.1f64,
        )
            .prop_map(|(x, y, z, roll, pitch, yaw)| {
                Pose3::from_parts(
                    Translation3::new(x, y, z),
                    UnitQuaternion::from_euler_angles(roll, pitch, yaw),
                )
            })
    }

    proptest! {
        #[test]
        fn composed_transforms_read_right_to_left(
            world_from_robot in pose_strategy(),
            robot_from_lidar in pose_strategy(),
            x in -50.0..50.0f64, y in -50.0..50.0f64, z in -5.0..5.0f64,
        ) {
            let point_in_lidar = Point3::new(x, y, z);
            let world_from_lidar = world_from_robot * robot_from_lidar;
            let direct = world_from_lidar * point_in_lidar;
            let stepwise = world_from_robot * (robot_from_lidar * point_in_lidar);
            prop_assert!((direct - stepwise).norm() < 1e-9);
            let back = world_from_lidar.inverse() * direct;
            prop_assert!((back - point_in_lidar).norm() < 1e-9);
        }

        #[test]
        fn planar_pose_round_trips_through_3d(x in -100.0..100.0f64, y in -100.0..100.0f64, yaw in -3.1..3.1f64, z in -5.0..5.0f64) {
            let planar = Pose2::new(nalgebra::Vector2::new(x, y), yaw);
            let lifted = pose3_from_pose2(&planar, z);
            prop_assert!((lifted.translation.z - z).abs() < 1e-12);
            let back = pose2_from_pose3(&lifted);
            prop_assert!((back.translation.vector - planar.translation.vector).norm() < 1e-9);
            prop_assert!((back.rotation.angle() - yaw).abs() < 1e-9);
        }
    }

    #[test]
    fn yaw_of_a_quarter_turn() {
        let q = UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        assert!((yaw_of(&q) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }

    #[test]
    fn path_length_sums_segments() {
        let poses = [(0.0, 0.0), (3.0, 4.0), (3.0, 10.0)]
            .iter()
            .map(|&(x, y)| PoseStamped {
                stamp: Time::ZERO,
                frame_id: "map".into(),
                pose: Pose3::translation(x, y, 0.0),
            })
            .collect();
        let path = Path {
            stamp: Time::ZERO,
            frame_id: "map".into(),
            poses,
        };
        assert!((path.length_m() - 11.0).abs() < 1e-12);
    }
}
