//! `sensor_msgs/PointCloud2` decoding into a struct-of-arrays [`PointCloud`].
//!
//! Owns the field layout logic: any field order, offsets and padding, every PointField datatype,
//! `point_step`/`row_step` (organized clouds with row padding), both endiannesses, and
//! `is_dense = false` clouds whose non-finite points are dropped. Names follow the drivers:
//! `x y z`, `intensity` (or `reflectivity`/`i`), per-point time `t` (u32 ns, Ouster) or
//! `time`/`timestamp`/`time_stamp` (float seconds, Velodyne and others), `ring` (or `channel`).

use super::wire::{WireError, WireReader};
use crate::types::PointCloud;

/// PointField datatypes (sensor_msgs/PointField).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Datatype {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Datatype {
    fn from_code(code: u8) -> Option<Self> {
        Some(match code {
            1 => Self::I8,
            2 => Self::U8,
            3 => Self::I16,
            4 => Self::U16,
            5 => Self::I32,
            6 => Self::U32,
            7 => Self::F32,
            8 => Self::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Self::I8 | Self::U8 => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::F64 => 8,
        }
    }
}

/// Where one field of interest sits in a point, and how to read it.
#[derive(Debug, Clone, Copy)]
struct FieldReader {
    offset: usize,
    datatype: Datatype,
    big_endian: bool,
}

impl FieldReader {
    #[inline(always)]
    fn read(&self, point: &[u8]) -> f64 {
        let o = self.offset;
        macro_rules! get {
            ($t:ty, $n:expr) => {{
                let mut b = [0u8; $n];
                b.copy_from_slice(&point[o..o + $n]);
                if self.big_endian {
                    <$t>::from_be_bytes(b)
                } else {
                    <$t>::from_le_bytes(b)
                }
            }};
        }
        match self.datatype {
            Datatype::I8 => f64::from(point[o] as i8),
            Datatype::U8 => f64::from(point[o]),
            Datatype::I16 => f64::from(get!(i16, 2)),
            Datatype::U16 => f64::from(get!(u16, 2)),
            Datatype::I32 => f64::from(get!(i32, 4)),
            Datatype::U32 => f64::from(get!(u32, 4)),
            Datatype::F32 => f64::from(get!(f32, 4)),
            Datatype::F64 => get!(f64, 8),
        }
    }

    /// Fast path for the overwhelmingly common little-endian float32 coordinates.
    #[inline(always)]
    fn read_f32(&self, point: &[u8]) -> f32 {
        if self.datatype == Datatype::F32 && !self.big_endian {
            let o = self.offset;
            f32::from_le_bytes([point[o], point[o + 1], point[o + 2], point[o + 3]])
        } else {
            self.read(point) as f32
        }
    }
}

struct Field {
    name: String,
    offset: u32,
    datatype: u8,
}

/// Decodes a PointCloud2 (after its header has been read by the caller: pass the reader
/// positioned at `height`).
pub(crate) fn decode_pointcloud2_body(
    r: &mut WireReader<'_>,
    cloud: &mut PointCloud,
) -> Result<(), WireError> {
    let height = r.u32()? as usize;
    let width = r.u32()? as usize;
    let n_fields = r.seq_len(9)?;
    let mut fields = Vec::with_capacity(n_fields);
    for _ in 0..n_fields {
        let name = r.string()?;
        let offset = r.u32()?;
        let datatype = r.u8()?;
        let _count = r.u32()?;
        fields.push(Field {
            name,
            offset,
            datatype,
        });
    }
    let big_endian = r.bool()?;
    let point_step = r.u32()? as usize;
    let row_step = r.u32()? as usize;
    let data_at = r.position();
    let data = r.byte_seq()?;
    let _is_dense = r.bool()?;
    let bad = |detail: String| WireError {
        offset: data_at,
        detail,
    };

    let find = |names: &[&str]| -> Result<Option<FieldReader>, WireError> {
        let Some(f) = fields.iter().find(|f| names.contains(&f.name.as_str())) else {
            return Ok(None);
        };
        let datatype = Datatype::from_code(f.datatype).ok_or_else(|| {
            bad(format!(
                "field `{}` has unknown datatype {}",
                f.name, f.datatype
            ))
        })?;
        let offset = f.offset as usize;
        if offset + datatype.size() > point_step {
            return Err(bad(format!(
                "field `{}` at offset {offset} ({} bytes) does not fit in point_step {point_step}",
                f.name,
                datatype.size()
            )));
        }
        Ok(Some(FieldReader {
            offset,
            datatype,
            big_endian,
        }))
    };
    let points = width
        .checked_mul(height)
        .ok_or_else(|| bad("width x height overflows".into()))?;
    if points == 0 {
        return Ok(());
    }
    let (Some(x), Some(y), Some(z)) = (find(&["x"])?, find(&["y"])?, find(&["z"])?) else {
        let names: Vec<&str> = fields.iter().map(|f| f.name.as_str()).collect();
        return Err(bad(format!(
            "cloud has no x, y and z fields (fields: {names:?})"
        )));
    };
    let intensity = find(&["intensity", "i", "reflectivity"])?;
    let time_ns = find(&["t"])?;
    let time_s = find(&["time", "timestamp", "time_stamp", "offset_time"])?;
    let ring = find(&["ring", "channel", "line"])?;

    if point_step == 0 || row_step < width * point_step {
        return Err(bad(format!(
            "row_step {row_step} is smaller than width {width} x point_step {point_step}"
        )));
    }
    let needed = row_step * (height - 1) + width * point_step;
    if data.len() < needed {
        return Err(bad(format!(
            "data has {} bytes but height {height}, width {width}, point_step {point_step} and row_step {row_step} need {needed}",
            data.len()
        )));
    }

    cloud.positions_m.reserve(points);
    cloud.intensity.reserve(points);
    let mut times = (time_ns.is_some() || time_s.is_some()).then(|| Vec::with_capacity(points));
    let mut rings = ring.map(|_| Vec::with_capacity(points));
    for row in 0..height {
        let row_bytes = &data[row * row_step..row * row_step + width * point_step];
        for point in row_bytes.chunks_exact(point_step) {
            let p = [x.read_f32(point), y.read_f32(point), z.read_f32(point)];
            if !(p[0].is_finite() && p[1].is_finite() && p[2].is_finite()) {
                continue;
            }
            cloud.positions_m.push(p);
            cloud
                .intensity
                .push(intensity.map_or(0.0, |f| f.read_f32(point)));
            if let Some(t) = &mut times {
                let secs = match (time_ns, time_s) {
                    (Some(f), _) => (f.read(point) * 1e-9) as f32,
                    (None, Some(f)) => f.read(point) as f32,
                    (None, None) => 0.0,
                };
                t.push(secs);
            }
            if let (Some(rs), Some(f)) = (&mut rings, ring) {
                rs.push(f.read(point).clamp(0.0, f64::from(u16::MAX)) as u16);
            }
        }
    }
    cloud.point_time_s = times;
    cloud.ring = rings;
    Ok(())
}
