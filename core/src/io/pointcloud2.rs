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

/// How one value of a point is read: a fixed-type read for the common layouts (no per-point
/// match on the datatype), or the general [`FieldReader`]. Each reads what the general path
/// would, converted the same way (the payload of a NaN aside).
trait Get: Copy {
    type Out: Copy;
    /// False for a field the cloud does not have (nothing is stored for it).
    const PRESENT: bool = true;
    fn get(self, point: &[u8]) -> Self::Out;
}

#[inline(always)]
fn le4(point: &[u8], o: usize) -> [u8; 4] {
    // One bounds check and one load (the field was checked to fit in the point).
    let mut b = [0u8; 4];
    b.copy_from_slice(&point[o..o + 4]);
    b
}

/// x, y, z all little-endian float32.
#[derive(Clone, Copy)]
struct XyzF32Le([usize; 3]);
impl Get for XyzF32Le {
    type Out = [f32; 3];
    #[inline(always)]
    fn get(self, point: &[u8]) -> [f32; 3] {
        let [x, y, z] = self.0;
        [
            f32::from_le_bytes(le4(point, x)),
            f32::from_le_bytes(le4(point, y)),
            f32::from_le_bytes(le4(point, z)),
        ]
    }
}

#[derive(Clone, Copy)]
struct XyzAny([FieldReader; 3]);
impl Get for XyzAny {
    type Out = [f32; 3];
    #[inline(always)]
    fn get(self, point: &[u8]) -> [f32; 3] {
        let [x, y, z] = self.0;
        [x.read_f32(point), y.read_f32(point), z.read_f32(point)]
    }
}

/// A little-endian float32 intensity.
#[derive(Clone, Copy)]
struct F32Le(usize);
impl Get for F32Le {
    type Out = f32;
    #[inline(always)]
    fn get(self, point: &[u8]) -> f32 {
        f32::from_le_bytes(le4(point, self.0))
    }
}

/// Any intensity, or none (0).
#[derive(Clone, Copy)]
struct IntensityAny(Option<FieldReader>);
impl Get for IntensityAny {
    type Out = f32;
    #[inline(always)]
    fn get(self, point: &[u8]) -> f32 {
        self.0.map_or(0.0, |f| f.read_f32(point))
    }
}

/// Per-point time in u32 little-endian nanoseconds (Ouster `t`), as seconds.
#[derive(Clone, Copy)]
struct TimeNsU32Le(usize);
impl Get for TimeNsU32Le {
    type Out = f32;
    #[inline(always)]
    fn get(self, point: &[u8]) -> f32 {
        (f64::from(u32::from_le_bytes(le4(point, self.0))) * 1e-9) as f32
    }
}

/// Per-point time in float32 little-endian seconds (Velodyne `time`).
#[derive(Clone, Copy)]
struct TimeSecsF32Le(usize);
impl Get for TimeSecsF32Le {
    type Out = f32;
    #[inline(always)]
    fn get(self, point: &[u8]) -> f32 {
        f64::from(f32::from_le_bytes(le4(point, self.0))) as f32
    }
}

/// Per-point time from a nanosecond field (preferred) or a seconds field, any datatype (at
/// least one of them).
#[derive(Clone, Copy)]
struct TimeAny(Option<FieldReader>, Option<FieldReader>);
impl Get for TimeAny {
    type Out = f32;
    #[inline(always)]
    fn get(self, point: &[u8]) -> f32 {
        match (self.0, self.1) {
            (Some(f), _) => (f.read(point) * 1e-9) as f32,
            (None, Some(f)) => f.read(point) as f32,
            (None, None) => 0.0,
        }
    }
}

/// A u16 little-endian ring.
#[derive(Clone, Copy)]
struct RingU16Le(usize);
impl Get for RingU16Le {
    type Out = u16;
    #[inline(always)]
    fn get(self, point: &[u8]) -> u16 {
        let mut b = [0u8; 2];
        b.copy_from_slice(&point[self.0..self.0 + 2]);
        u16::from_le_bytes(b)
    }
}

#[derive(Clone, Copy)]
struct RingAny(FieldReader);
impl Get for RingAny {
    type Out = u16;
    #[inline(always)]
    fn get(self, point: &[u8]) -> u16 {
        self.0.read(point).clamp(0.0, f64::from(u16::MAX)) as u16
    }
}

/// A field the cloud does not have.
#[derive(Clone, Copy)]
struct Absent<T>(std::marker::PhantomData<T>);
impl<T: Copy + Default> Get for Absent<T> {
    type Out = T;
    const PRESENT: bool = false;
    #[inline(always)]
    fn get(self, _: &[u8]) -> T {
        T::default()
    }
}

fn absent<T>() -> Absent<T> {
    Absent(std::marker::PhantomData)
}

/// The validated geometry of a cloud's data.
struct Layout<'a> {
    data: &'a [u8],
    height: usize,
    width: usize,
    point_step: usize,
    row_step: usize,
}

impl FieldReader {
    fn is_le(&self, datatype: Datatype) -> bool {
        self.datatype == datatype && !self.big_endian
    }
}

/// Picks the fixed-type readers that fit the fields (falling back to the general ones) and
/// decodes every point; returns the per-point times and rings when the cloud has them.
fn decode_points(
    layout: &Layout<'_>,
    xyz: [FieldReader; 3],
    intensity: Option<FieldReader>,
    time_ns: Option<FieldReader>,
    time_s: Option<FieldReader>,
    ring: Option<FieldReader>,
    cloud: &mut PointCloud,
) -> (Option<Vec<f32>>, Option<Vec<u16>>) {
    let fields = Fields {
        time_ns,
        time_s,
        ring,
    };
    if !xyz.iter().all(|f| f.is_le(Datatype::F32)) {
        return with_time(layout, XyzAny(xyz), IntensityAny(intensity), fields, cloud);
    }
    let xyz = XyzF32Le(xyz.map(|f| f.offset));
    match intensity {
        Some(f) if f.is_le(Datatype::F32) => with_time(layout, xyz, F32Le(f.offset), fields, cloud),
        _ => with_time(layout, xyz, IntensityAny(intensity), fields, cloud),
    }
}

/// The optional per-point fields still to be dispatched on.
struct Fields {
    time_ns: Option<FieldReader>,
    time_s: Option<FieldReader>,
    ring: Option<FieldReader>,
}

fn with_time<X: Get<Out = [f32; 3]>, I: Get<Out = f32>>(
    layout: &Layout<'_>,
    xyz: X,
    intensity: I,
    fields: Fields,
    cloud: &mut PointCloud,
) -> (Option<Vec<f32>>, Option<Vec<u16>>) {
    let ring = fields.ring;
    match (fields.time_ns, fields.time_s) {
        (None, None) => with_ring(layout, xyz, intensity, absent::<f32>(), ring, cloud),
        (Some(f), _) if f.is_le(Datatype::U32) => {
            with_ring(layout, xyz, intensity, TimeNsU32Le(f.offset), ring, cloud)
        }
        (None, Some(f)) if f.is_le(Datatype::F32) => {
            with_ring(layout, xyz, intensity, TimeSecsF32Le(f.offset), ring, cloud)
        }
        (ns, s) => with_ring(layout, xyz, intensity, TimeAny(ns, s), ring, cloud),
    }
}

fn with_ring<X: Get<Out = [f32; 3]>, I: Get<Out = f32>, T: Get<Out = f32>>(
    layout: &Layout<'_>,
    xyz: X,
    intensity: I,
    time: T,
    ring: Option<FieldReader>,
    cloud: &mut PointCloud,
) -> (Option<Vec<f32>>, Option<Vec<u16>>) {
    match ring {
        None => points_loop(layout, xyz, intensity, time, absent::<u16>(), cloud),
        Some(f) if f.is_le(Datatype::U16) => {
            points_loop(layout, xyz, intensity, time, RingU16Le(f.offset), cloud)
        }
        Some(f) => points_loop(layout, xyz, intensity, time, RingAny(f), cloud),
    }
}

/// Appends the points with finite x, y and z to `cloud`. Every point is written at the next
/// free slot and the slot is kept only when the point is finite (no branch on the data).
#[inline(always)]
fn points_loop<X, I, T, R>(
    layout: &Layout<'_>,
    xyz: X,
    intensity: I,
    time: T,
    ring: R,
    cloud: &mut PointCloud,
) -> (Option<Vec<f32>>, Option<Vec<u16>>)
where
    X: Get<Out = [f32; 3]>,
    I: Get<Out = f32>,
    T: Get<Out = f32>,
    R: Get<Out = u16>,
{
    let &Layout {
        data,
        height,
        width,
        point_step,
        row_step,
    } = layout;
    let points = width * height;
    let has_time = T::PRESENT;
    let has_ring = R::PRESENT;
    let mut times: Vec<f32> = Vec::with_capacity(if has_time { points } else { 0 });
    let mut rings: Vec<u16> = Vec::with_capacity(if has_ring { points } else { 0 });
    cloud.positions_m.reserve(points);
    cloud.intensity.reserve(points);
    let kept = {
        let positions = &mut cloud.positions_m.spare_capacity_mut()[..points];
        let intensities = &mut cloud.intensity.spare_capacity_mut()[..points];
        let time_out = &mut times.spare_capacity_mut()[..if has_time { points } else { 0 }];
        let ring_out = &mut rings.spare_capacity_mut()[..if has_ring { points } else { 0 }];
        let mut k = 0usize;
        for row in 0..height {
            let row_bytes = &data[row * row_step..row * row_step + width * point_step];
            for point in row_bytes.chunks_exact(point_step) {
                let p = xyz.get(point);
                positions[k].write(p);
                intensities[k].write(intensity.get(point));
                if has_time {
                    time_out[k].write(time.get(point));
                }
                if has_ring {
                    ring_out[k].write(ring.get(point));
                }
                k += usize::from(p[0].is_finite() & p[1].is_finite() & p[2].is_finite());
            }
        }
        k
    };
    // SAFETY: slot j < kept of each array was written, last by the j-th kept point (a slot is
    // written for every point until a finite one moves `k` past it), and `kept <= points`, the
    // capacity reserved past each array's length.
    unsafe {
        let n = cloud.positions_m.len();
        cloud.positions_m.set_len(n + kept);
        let n = cloud.intensity.len();
        cloud.intensity.set_len(n + kept);
        if has_time {
            times.set_len(kept);
        }
        if has_ring {
            rings.set_len(kept);
        }
    }
    (has_time.then_some(times), has_ring.then_some(rings))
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

    let layout = Layout {
        data,
        height,
        width,
        point_step,
        row_step,
    };
    let (times, rings) = decode_points(&layout, [x, y, z], intensity, time_ns, time_s, ring, cloud);
    cloud.point_time_s = times;
    cloud.ring = rings;
    Ok(())
}

#[cfg(test)]
#[path = "pointcloud2_tests.rs"]
mod tests;
