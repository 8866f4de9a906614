//! Decoding of the ROS message types sitescan uses, from ROS 2 CDR and ROS 1 bytes alike.
//!
//! Owns the message layouts (sensor_msgs, nav_msgs, geometry_msgs, tf2_msgs) and the mapping
//! from a schema name to a [`MessageKind`]. Each layout is written once against [`WireReader`],
//! which hides the differences of the two encodings. Types not listed are carried raw and
//! reported as unsupported, never guessed at.

use nalgebra::{Quaternion, Translation3, UnitQuaternion, Vector3};

use super::MessageEncoding;
use super::pointcloud2::decode_pointcloud2_body;
use super::wire::{WireError, WireReader, WireWriter};
use crate::types::{
    CompressedImage, Image, Imu, LaserScan, OccupancyGrid, Odometry, Path, PointCloud, Pose3,
    PoseStamped, TransformStamped, Twist,
};

/// The message types sitescan decodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
pub enum MessageKind {
    PointCloud2,
    Imu,
    LaserScan,
    Image,
    CompressedImage,
    Odometry,
    Path,
    OccupancyGrid,
    PoseStamped,
    TfMessage,
}

impl MessageKind {
    pub const ALL: [MessageKind; 10] = [
        Self::PointCloud2,
        Self::Imu,
        Self::LaserScan,
        Self::Image,
        Self::CompressedImage,
        Self::Odometry,
        Self::Path,
        Self::OccupancyGrid,
        Self::PoseStamped,
        Self::TfMessage,
    ];

    /// The kind of a schema name, ROS 1 (`sensor_msgs/PointCloud2`) or ROS 2
    /// (`sensor_msgs/msg/PointCloud2`) spelling.
    pub fn from_schema_name(name: &str) -> Option<Self> {
        let (package, rest) = name.split_once('/')?;
        let ty = rest.strip_prefix("msg/").unwrap_or(rest);
        Self::ALL.into_iter().find(|k| {
            let (p, t) = k.package_and_type();
            p == package && t == ty
        })
    }

    pub fn package_and_type(self) -> (&'static str, &'static str) {
        match self {
            Self::PointCloud2 => ("sensor_msgs", "PointCloud2"),
            Self::Imu => ("sensor_msgs", "Imu"),
            Self::LaserScan => ("sensor_msgs", "LaserScan"),
            Self::Image => ("sensor_msgs", "Image"),
            Self::CompressedImage => ("sensor_msgs", "CompressedImage"),
            Self::Odometry => ("nav_msgs", "Odometry"),
            Self::Path => ("nav_msgs", "Path"),
            Self::OccupancyGrid => ("nav_msgs", "OccupancyGrid"),
            Self::PoseStamped => ("geometry_msgs", "PoseStamped"),
            Self::TfMessage => ("tf2_msgs", "TFMessage"),
        }
    }

    /// The ROS 2 type name, e.g. `sensor_msgs/msg/PointCloud2`.
    pub fn ros2_name(self) -> String {
        let (p, t) = self.package_and_type();
        format!("{p}/msg/{t}")
    }
}

/// A decoded message.
#[derive(Debug, Clone, PartialEq)]
pub enum Message {
    PointCloud(PointCloud),
    Imu(Imu),
    LaserScan(LaserScan),
    Image(Image),
    CompressedImage(CompressedImage),
    Odometry(Odometry),
    Path(Path),
    OccupancyGrid(OccupancyGrid),
    Pose(PoseStamped),
    Tf(Vec<TransformStamped>),
}

impl Message {
    pub fn kind(&self) -> MessageKind {
        match self {
            Self::PointCloud(_) => MessageKind::PointCloud2,
            Self::Imu(_) => MessageKind::Imu,
            Self::LaserScan(_) => MessageKind::LaserScan,
            Self::Image(_) => MessageKind::Image,
            Self::CompressedImage(_) => MessageKind::CompressedImage,
            Self::Odometry(_) => MessageKind::Odometry,
            Self::Path(_) => MessageKind::Path,
            Self::OccupancyGrid(_) => MessageKind::OccupancyGrid,
            Self::Pose(_) => MessageKind::PoseStamped,
            Self::Tf(_) => MessageKind::TfMessage,
        }
    }
}

/// Decodes one message of `kind` serialized with `encoding`.
pub fn decode(
    kind: MessageKind,
    encoding: MessageEncoding,
    data: &[u8],
) -> Result<Message, WireError> {
    let mut r = match encoding {
        MessageEncoding::Cdr => WireReader::cdr(data)?,
        MessageEncoding::Ros1 => WireReader::ros1(data),
        MessageEncoding::Other => {
            return Err(WireError {
                offset: 0,
                detail: "message encoding is neither cdr nor ros1".into(),
            });
        }
    };
    let r = &mut r;
    Ok(match kind {
        MessageKind::PointCloud2 => {
            let (stamp, frame_id) = r.header()?;
            let mut cloud = PointCloud::new(stamp, frame_id);
            decode_pointcloud2_body(r, &mut cloud)?;
            Message::PointCloud(cloud)
        }
        MessageKind::Imu => Message::Imu(imu(r)?),
        MessageKind::LaserScan => Message::LaserScan(laser_scan(r)?),
        MessageKind::Image => Message::Image(image(r)?),
        MessageKind::CompressedImage => {
            let (stamp, frame_id) = r.header()?;
            let format = r.string()?;
            let data = r.byte_seq()?.to_vec();
            Message::CompressedImage(CompressedImage {
                stamp,
                frame_id,
                format,
                data,
            })
        }
        MessageKind::Odometry => Message::Odometry(odometry(r)?),
        MessageKind::Path => {
            let (stamp, frame_id) = r.header()?;
            let n = r.seq_len(64)?;
            let poses = (0..n).map(|_| pose_stamped(r)).collect::<Result<_, _>>()?;
            Message::Path(Path {
                stamp,
                frame_id,
                poses,
            })
        }
        MessageKind::OccupancyGrid => Message::OccupancyGrid(occupancy_grid(r)?),
        MessageKind::PoseStamped => Message::Pose(pose_stamped(r)?),
        MessageKind::TfMessage => {
            let n = r.seq_len(64)?;
            Message::Tf(
                (0..n)
                    .map(|_| transform_stamped(r))
                    .collect::<Result<_, _>>()?,
            )
        }
    })
}

fn vector3(r: &mut WireReader<'_>) -> Result<Vector3<f64>, WireError> {
    Ok(Vector3::from(r.f64_array::<3>()?))
}

/// A quaternion (x, y, z, w); an all-zero quaternion (uninitialised in many drivers) is identity.
fn quaternion(r: &mut WireReader<'_>) -> Result<UnitQuaternion<f64>, WireError> {
    let [x, y, z, w] = r.f64_array::<4>()?;
    let q = Quaternion::new(w, x, y, z);
    let norm = q.norm();
    Ok(if (norm - 1.0).abs() < 1e-9 {
        // Already unit: keep the bits as written, so that a round trip is exact.
        UnitQuaternion::new_unchecked(q)
    } else if norm > 1e-12 && norm.is_finite() {
        UnitQuaternion::from_quaternion(q)
    } else {
        UnitQuaternion::identity()
    })
}

fn pose(r: &mut WireReader<'_>) -> Result<Pose3, WireError> {
    let position = vector3(r)?;
    let rotation = quaternion(r)?;
    Ok(Pose3::from_parts(Translation3::from(position), rotation))
}

fn pose_stamped(r: &mut WireReader<'_>) -> Result<PoseStamped, WireError> {
    let (stamp, frame_id) = r.header()?;
    Ok(PoseStamped {
        stamp,
        frame_id,
        pose: pose(r)?,
    })
}

fn transform_stamped(r: &mut WireReader<'_>) -> Result<TransformStamped, WireError> {
    let (stamp, parent_frame) = r.header()?;
    let child_frame = r.string()?;
    let translation = vector3(r)?;
    let rotation = quaternion(r)?;
    Ok(TransformStamped {
        stamp,
        parent_frame,
        child_frame,
        parent_from_child: Pose3::from_parts(Translation3::from(translation), rotation),
    })
}

fn imu(r: &mut WireReader<'_>) -> Result<Imu, WireError> {
    let (stamp, frame_id) = r.header()?;
    let orientation = quaternion(r)?;
    let orientation_covariance = r.f64_array::<9>()?;
    let angular_velocity_radps = vector3(r)?;
    r.f64_array::<9>()?;
    let linear_acceleration_mps2 = vector3(r)?;
    r.f64_array::<9>()?;
    Ok(Imu {
        stamp,
        frame_id,
        // ROS: covariance[0] = -1 means "no orientation estimate".
        orientation: (orientation_covariance[0] != -1.0).then_some(orientation),
        angular_velocity_radps,
        linear_acceleration_mps2,
    })
}

fn laser_scan(r: &mut WireReader<'_>) -> Result<LaserScan, WireError> {
    let (stamp, frame_id) = r.header()?;
    Ok(LaserScan {
        stamp,
        frame_id,
        angle_min_rad: r.f32()?,
        angle_max_rad: r.f32()?,
        angle_increment_rad: r.f32()?,
        time_increment_s: r.f32()?,
        scan_time_s: r.f32()?,
        range_min_m: r.f32()?,
        range_max_m: r.f32()?,
        ranges_m: r.f32_seq()?,
        intensities: r.f32_seq()?,
    })
}

fn image(r: &mut WireReader<'_>) -> Result<Image, WireError> {
    let (stamp, frame_id) = r.header()?;
    let height = r.u32()?;
    let width = r.u32()?;
    let encoding = r.string()?;
    let is_bigendian = r.u8()? != 0;
    let step = r.u32()?;
    let data = r.byte_seq()?.to_vec();
    Ok(Image {
        stamp,
        frame_id,
        width,
        height,
        encoding,
        is_bigendian,
        step,
        data,
    })
}

fn odometry(r: &mut WireReader<'_>) -> Result<Odometry, WireError> {
    let (stamp, frame_id) = r.header()?;
    let child_frame_id = r.string()?;
    let frame_from_child = pose(r)?;
    r.f64_array::<36>()?;
    let linear_mps = vector3(r)?;
    let angular_radps = vector3(r)?;
    r.f64_array::<36>()?;
    Ok(Odometry {
        stamp,
        frame_id,
        child_frame_id,
        frame_from_child,
        twist: Twist {
            linear_mps,
            angular_radps,
        },
    })
}

fn occupancy_grid(r: &mut WireReader<'_>) -> Result<OccupancyGrid, WireError> {
    let (stamp, frame_id) = r.header()?;
    let _map_load_time = r.time()?;
    let resolution_m = r.f32()?;
    let width = r.u32()?;
    let height = r.u32()?;
    let map_from_grid = pose(r)?;
    let at = r.position();
    let data: Vec<i8> = r.byte_seq()?.iter().map(|&b| b as i8).collect();
    if data.len() != width as usize * height as usize {
        return Err(WireError {
            offset: at,
            detail: format!(
                "grid of {width} x {height} cells carries {} values",
                data.len()
            ),
        });
    }
    Ok(OccupancyGrid {
        stamp,
        frame_id,
        resolution_m,
        width,
        height,
        map_from_grid,
        data,
    })
}

// ---- encoding (sitescan's own output and the tests) -------------------------------------------

/// Serializes a message with CDR (`ros1 = false`) or ROS 1. The inverse of [`decode`] for
/// everything `decode` keeps: covariances are written as zeros, Imu without orientation as
/// covariance[0] = -1, clouds as x y z intensity f32 (+ t u32 ns, ring u16 when present).
pub fn encode(message: &Message, ros1: bool) -> Vec<u8> {
    let mut w = if ros1 {
        WireWriter::ros1()
    } else {
        WireWriter::cdr()
    };
    let w = &mut w;
    match message {
        Message::PointCloud(c) => encode_pointcloud(w, c),
        Message::Imu(m) => {
            w.header(m.stamp, &m.frame_id);
            encode_quaternion(w, &m.orientation.unwrap_or_else(UnitQuaternion::identity));
            let mut cov = [0.0; 9];
            if m.orientation.is_none() {
                cov[0] = -1.0;
            }
            w.f64s(&cov);
            w.f64s(m.angular_velocity_radps.as_slice());
            w.f64s(&[0.0; 9]);
            w.f64s(m.linear_acceleration_mps2.as_slice());
            w.f64s(&[0.0; 9]);
        }
        Message::LaserScan(s) => {
            w.header(s.stamp, &s.frame_id);
            for v in [
                s.angle_min_rad,
                s.angle_max_rad,
                s.angle_increment_rad,
                s.time_increment_s,
                s.scan_time_s,
                s.range_min_m,
                s.range_max_m,
            ] {
                w.f32(v);
            }
            w.f32_seq(&s.ranges_m);
            w.f32_seq(&s.intensities);
        }
        Message::Image(i) => {
            w.header(i.stamp, &i.frame_id);
            w.u32(i.height);
            w.u32(i.width);
            w.string(&i.encoding);
            w.bool(i.is_bigendian);
            w.u32(i.step);
            w.byte_seq(&i.data);
        }
        Message::CompressedImage(i) => {
            w.header(i.stamp, &i.frame_id);
            w.string(&i.format);
            w.byte_seq(&i.data);
        }
        Message::Odometry(o) => {
            w.header(o.stamp, &o.frame_id);
            w.string(&o.child_frame_id);
            encode_pose(w, &o.frame_from_child);
            w.f64s(&[0.0; 36]);
            w.f64s(o.twist.linear_mps.as_slice());
            w.f64s(o.twist.angular_radps.as_slice());
            w.f64s(&[0.0; 36]);
        }
        Message::Path(p) => {
            w.header(p.stamp, &p.frame_id);
            w.u32(p.poses.len() as u32);
            for ps in &p.poses {
                w.header(ps.stamp, &ps.frame_id);
                encode_pose(w, &ps.pose);
            }
        }
        Message::OccupancyGrid(g) => {
            w.header(g.stamp, &g.frame_id);
            w.time(g.stamp);
            w.f32(g.resolution_m);
            w.u32(g.width);
            w.u32(g.height);
            encode_pose(w, &g.map_from_grid);
            let bytes: Vec<u8> = g.data.iter().map(|&v| v as u8).collect();
            w.byte_seq(&bytes);
        }
        Message::Pose(p) => {
            w.header(p.stamp, &p.frame_id);
            encode_pose(w, &p.pose);
        }
        Message::Tf(ts) => {
            w.u32(ts.len() as u32);
            for t in ts {
                w.header(t.stamp, &t.parent_frame);
                w.string(&t.child_frame);
                w.f64s(t.parent_from_child.translation.vector.as_slice());
                encode_quaternion(w, &t.parent_from_child.rotation);
            }
        }
    }
    std::mem::replace(w, WireWriter::cdr()).finish()
}

fn encode_quaternion(w: &mut WireWriter, q: &UnitQuaternion<f64>) {
    w.f64s(&[q.i, q.j, q.k, q.w]);
}

fn encode_pose(w: &mut WireWriter, p: &Pose3) {
    w.f64s(p.translation.vector.as_slice());
    encode_quaternion(w, &p.rotation);
}

fn encode_pointcloud(w: &mut WireWriter, c: &PointCloud) {
    const F32: u8 = 7;
    const U32: u8 = 6;
    const U16: u8 = 4;
    let mut fields: Vec<(&str, u32, u8)> = vec![
        ("x", 0, F32),
        ("y", 4, F32),
        ("z", 8, F32),
        ("intensity", 12, F32),
    ];
    let mut step = 16;
    if c.point_time_s.is_some() {
        fields.push(("t", step, U32));
        step += 4;
    }
    if c.ring.is_some() {
        fields.push(("ring", step, U16));
        step += 4; // keep 4-byte alignment of the next point
    }
    w.header(c.stamp, &c.frame_id);
    w.u32(1);
    w.u32(c.len() as u32);
    w.u32(fields.len() as u32);
    for (name, offset, datatype) in &fields {
        w.string(name);
        w.u32(*offset);
        w.u8(*datatype);
        w.u32(1);
    }
    w.bool(false);
    w.u32(step);
    w.u32(step * c.len() as u32);
    let mut data = Vec::with_capacity(step as usize * c.len());
    for i in 0..c.len() {
        for v in c.positions_m[i] {
            data.extend_from_slice(&v.to_le_bytes());
        }
        data.extend_from_slice(&c.intensity.get(i).copied().unwrap_or(0.0).to_le_bytes());
        if let Some(t) = &c.point_time_s {
            let ns = (f64::from(t.get(i).copied().unwrap_or(0.0)) * 1e9)
                .round()
                .max(0.0) as u32;
            data.extend_from_slice(&ns.to_le_bytes());
        }
        if let Some(r) = &c.ring {
            data.extend_from_slice(&r.get(i).copied().unwrap_or(0).to_le_bytes());
            data.extend_from_slice(&[0, 0]);
        }
    }
    w.byte_seq(&data);
    w.bool(true);
}
