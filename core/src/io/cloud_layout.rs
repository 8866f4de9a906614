//! Writing PointCloud2 messages with any field layout: the organized Ouster layout of
//! ouster-ros, and sitescan's ground-truth label cloud.
//!
//! Owns [`CloudLayout`] (named fields at offsets, a point step) and [`RawCloud`], a cloud whose
//! point bytes are laid out by the caller; `encode_cdr` serializes it as `sensor_msgs/PointCloud2`.

use super::wire::WireWriter;
use crate::types::Time;

/// A PointField datatype.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum FieldType {
    I8 = 1,
    U8 = 2,
    I16 = 3,
    U16 = 4,
    I32 = 5,
    U32 = 6,
    F32 = 7,
    F64 = 8,
}

impl FieldType {
    pub fn size(self) -> u32 {
        match self {
            Self::I8 | Self::U8 => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::F64 => 8,
        }
    }
}

/// The fields of a point and where they sit.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CloudLayout {
    pub fields: Vec<(&'static str, u32, FieldType)>,
    pub point_step: u32,
}

impl CloudLayout {
    /// The ouster-ros driver layout (the one in ../shared/data/ouster-os1-128): x y z f32 @0/4/8,
    /// intensity f32 @16, t u32 @20, reflectivity u16 @24, ring u16 @26, ambient u16 @28,
    /// range u32 @32, point_step 48, padding zero.
    pub fn ouster() -> Self {
        Self {
            fields: vec![
                ("x", 0, FieldType::F32),
                ("y", 4, FieldType::F32),
                ("z", 8, FieldType::F32),
                ("intensity", 16, FieldType::F32),
                ("t", 20, FieldType::U32),
                ("reflectivity", 24, FieldType::U16),
                ("ring", 26, FieldType::U16),
                ("ambient", 28, FieldType::U16),
                ("range", 32, FieldType::U32),
            ],
            point_step: 48,
        }
    }

    /// PCL PointXYZI (LIO-SAM's registered clouds): x y z f32 @0/4/8, intensity f32 @16, step 32.
    pub fn xyzi() -> Self {
        Self {
            fields: vec![
                ("x", 0, FieldType::F32),
                ("y", 4, FieldType::F32),
                ("z", 8, FieldType::F32),
                ("intensity", 16, FieldType::F32),
            ],
            point_step: 32,
        }
    }

    /// sitescan's ground-truth label cloud: x y z f32 (map frame), `object` u32 (object id of
    /// the site), `class` u8 (`sim::ObjectClass::code`), point_step 20.
    pub fn labels() -> Self {
        Self {
            fields: vec![
                ("x", 0, FieldType::F32),
                ("y", 4, FieldType::F32),
                ("z", 8, FieldType::F32),
                ("object", 12, FieldType::U32),
                ("class", 16, FieldType::U8),
            ],
            point_step: 20,
        }
    }

    pub fn offset_of(&self, name: &str) -> Option<usize> {
        self.fields
            .iter()
            .find(|f| f.0 == name)
            .map(|f| f.1 as usize)
    }
}

/// A cloud whose point bytes (little-endian) follow a [`CloudLayout`].
#[derive(Debug, Clone, PartialEq)]
pub struct RawCloud {
    pub stamp: Time,
    pub frame_id: String,
    pub height: u32,
    pub width: u32,
    pub layout: CloudLayout,
    pub is_dense: bool,
    /// `height * width * point_step` bytes.
    pub data: Vec<u8>,
}

impl RawCloud {
    /// An all-zero cloud of `height x width` points, to be filled with [`RawCloud::put`].
    pub fn zeroed(
        stamp: Time,
        frame_id: impl Into<String>,
        height: u32,
        width: u32,
        layout: CloudLayout,
    ) -> Self {
        let len = height as usize * width as usize * layout.point_step as usize;
        Self {
            stamp,
            frame_id: frame_id.into(),
            height,
            width,
            layout,
            is_dense: true,
            data: vec![0; len],
        }
    }

    /// Writes little-endian `bytes` into field `offset` of point `index`. Out-of-range writes
    /// are ignored (the caller's layout is fixed; this is not outside data).
    pub fn put(&mut self, index: usize, offset: usize, bytes: &[u8]) {
        let at = index * self.layout.point_step as usize + offset;
        if let Some(dst) = self.data.get_mut(at..at + bytes.len()) {
            dst.copy_from_slice(bytes);
        }
    }

    /// Serializes as ROS 2 CDR `sensor_msgs/msg/PointCloud2`.
    pub fn encode_cdr(&self) -> Vec<u8> {
        let mut w = WireWriter::cdr();
        w.header(self.stamp, &self.frame_id);
        w.u32(self.height);
        w.u32(self.width);
        w.u32(self.layout.fields.len() as u32);
        for (name, offset, datatype) in &self.layout.fields {
            w.string(name);
            w.u32(*offset);
            w.u8(*datatype as u8);
            w.u32(1);
        }
        w.bool(false);
        w.u32(self.layout.point_step);
        w.u32(self.layout.point_step * self.width);
        w.byte_seq(&self.data);
        w.bool(self.is_dense);
        w.finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::{Message, MessageEncoding, MessageKind, decode};

    #[test]
    fn an_ouster_layout_cloud_decodes_with_its_fields() {
        let mut c = RawCloud::zeroed(Time::from_ns(7), "os_sensor", 2, 3, CloudLayout::ouster());
        for i in 0..6 {
            let l = c.layout.clone();
            c.put(i, 0, &(i as f32).to_le_bytes());
            c.put(i, 8, &1.5f32.to_le_bytes());
            c.put(
                i,
                l.offset_of("intensity").unwrap_or(0),
                &(10.0 * i as f32).to_le_bytes(),
            );
            c.put(
                i,
                l.offset_of("t").unwrap_or(0),
                &(i as u32 * 1000).to_le_bytes(),
            );
            c.put(
                i,
                l.offset_of("ring").unwrap_or(0),
                &((i / 3) as u16).to_le_bytes(),
            );
        }
        let Ok(Message::PointCloud(p)) = decode(
            MessageKind::PointCloud2,
            MessageEncoding::Cdr,
            &c.encode_cdr(),
        ) else {
            panic!("decodes")
        };
        assert_eq!(p.len(), 6);
        assert_eq!(p.positions_m[4], [4.0, 0.0, 1.5]);
        assert_eq!(p.intensity[5], 50.0);
        assert_eq!(p.ring, Some(vec![0, 0, 0, 1, 1, 1]));
        assert!((p.point_time_s.as_ref().map_or(0.0, |t| t[2]) - 2e-6).abs() < 1e-12);
    }
}
