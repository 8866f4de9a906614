//! ROS 2 message definitions (`ros2msg` schema text) of the types sitescan writes.
//!
//! Owns the exact text embedded in sitescan's MCAP output, in the layout rosbag2 and
//! `mcap-ros2-support` read: the type's own fields, then each dependency after a line of 80
//! `=` and a `MSG: package/Type` line.

use super::msgs::MessageKind;

const SEPARATOR: &str =
    "================================================================================";

const TIME: &str = "int32 sec\nuint32 nanosec\n";
const HEADER: &str = "builtin_interfaces/Time stamp\nstring frame_id\n";
const POINT: &str = "float64 x\nfloat64 y\nfloat64 z\n";
const QUATERNION: &str = "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n";
const VECTOR3: &str = "float64 x\nfloat64 y\nfloat64 z\n";
const POSE: &str = "Point position\nQuaternion orientation\n";
const POSE_STAMPED: &str = "std_msgs/Header header\nPose pose\n";
const TWIST: &str = "Vector3 linear\nVector3 angular\n";
const POINT_FIELD: &str = "uint8 INT8    = 1\nuint8 UINT8   = 2\nuint8 INT16   = 3\nuint8 UINT16  = 4\nuint8 INT32   = 5\nuint8 UINT32  = 6\nuint8 FLOAT32 = 7\nuint8 FLOAT64 = 8\nstring name\nuint32 offset\nuint8  datatype\nuint32 count\n";
const TRANSFORM_STAMPED: &str =
    "std_msgs/Header header\nstring child_frame_id\nTransform transform\n";
const TRANSFORM: &str = "Vector3 translation\nQuaternion rotation\n";
const MAP_META_DATA: &str = "builtin_interfaces/Time map_load_time\nfloat32 resolution\nuint32 width\nuint32 height\ngeometry_msgs/Pose origin\n";

/// The main definition of a kind and its dependencies `(full name, text)`, in order.
fn parts(kind: MessageKind) -> (&'static str, Vec<(&'static str, &'static str)>) {
    let header = [
        ("std_msgs/Header", HEADER),
        ("builtin_interfaces/Time", TIME),
    ];
    match kind {
        MessageKind::PointCloud2 => (
            "std_msgs/Header header\nuint32 height\nuint32 width\nPointField[] fields\nbool    is_bigendian\nuint32  point_step\nuint32  row_step\nuint8[] data\nbool is_dense\n",
            [&header[..], &[("sensor_msgs/PointField", POINT_FIELD)]].concat(),
        ),
        MessageKind::Imu => (
            "std_msgs/Header header\ngeometry_msgs/Quaternion orientation\nfloat64[9] orientation_covariance\ngeometry_msgs/Vector3 angular_velocity\nfloat64[9] angular_velocity_covariance\ngeometry_msgs/Vector3 linear_acceleration\nfloat64[9] linear_acceleration_covariance\n",
            [
                &header[..],
                &[
                    ("geometry_msgs/Quaternion", QUATERNION),
                    ("geometry_msgs/Vector3", VECTOR3),
                ],
            ]
            .concat(),
        ),
        MessageKind::LaserScan => (
            "std_msgs/Header header\nfloat32 angle_min\nfloat32 angle_max\nfloat32 angle_increment\nfloat32 time_increment\nfloat32 scan_time\nfloat32 range_min\nfloat32 range_max\nfloat32[] ranges\nfloat32[] intensities\n",
            header.to_vec(),
        ),
        MessageKind::Image => (
            "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\nuint32 step\nuint8[] data\n",
            header.to_vec(),
        ),
        MessageKind::CompressedImage => (
            "std_msgs/Header header\nstring format\nuint8[] data\n",
            header.to_vec(),
        ),
        MessageKind::Odometry => (
            "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\ngeometry_msgs/TwistWithCovariance twist\n",
            [
                &header[..],
                &[
                    (
                        "geometry_msgs/PoseWithCovariance",
                        "Pose pose\nfloat64[36] covariance\n",
                    ),
                    ("geometry_msgs/Pose", POSE),
                    ("geometry_msgs/Point", POINT),
                    ("geometry_msgs/Quaternion", QUATERNION),
                    (
                        "geometry_msgs/TwistWithCovariance",
                        "Twist twist\nfloat64[36] covariance\n",
                    ),
                    ("geometry_msgs/Twist", TWIST),
                    ("geometry_msgs/Vector3", VECTOR3),
                ],
            ]
            .concat(),
        ),
        MessageKind::Path => (
            "std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses\n",
            [
                &header[..],
                &[
                    ("geometry_msgs/PoseStamped", POSE_STAMPED),
                    ("geometry_msgs/Pose", POSE),
                    ("geometry_msgs/Point", POINT),
                    ("geometry_msgs/Quaternion", QUATERNION),
                ],
            ]
            .concat(),
        ),
        MessageKind::OccupancyGrid => (
            "std_msgs/Header header\nMapMetaData info\nint8[] data\n",
            [
                &header[..],
                &[
                    ("nav_msgs/MapMetaData", MAP_META_DATA),
                    ("geometry_msgs/Pose", POSE),
                    ("geometry_msgs/Point", POINT),
                    ("geometry_msgs/Quaternion", QUATERNION),
                ],
            ]
            .concat(),
        ),
        MessageKind::PoseStamped => (
            POSE_STAMPED,
            [
                &header[..],
                &[
                    ("geometry_msgs/Pose", POSE),
                    ("geometry_msgs/Point", POINT),
                    ("geometry_msgs/Quaternion", QUATERNION),
                ],
            ]
            .concat(),
        ),
        MessageKind::TfMessage => (
            "geometry_msgs/TransformStamped[] transforms\n",
            [
                &[("geometry_msgs/TransformStamped", TRANSFORM_STAMPED)][..],
                &header[..],
                &[
                    ("geometry_msgs/Transform", TRANSFORM),
                    ("geometry_msgs/Vector3", VECTOR3),
                    ("geometry_msgs/Quaternion", QUATERNION),
                ],
            ]
            .concat(),
        ),
    }
}

/// The full `ros2msg` schema text of a kind.
pub fn ros2msg(kind: MessageKind) -> String {
    let (main, deps) = parts(kind);
    let mut text = main.to_string();
    for (name, body) in deps {
        text.push_str(SEPARATOR);
        text.push_str("\nMSG: ");
        text.push_str(name);
        text.push('\n');
        text.push_str(body);
    }
    text
}
