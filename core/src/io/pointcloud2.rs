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
mod tests {
    use super::*;
    use crate::io::wire::WireWriter;
    use crate::types::Time;
    use proptest::prelude::*;

    /// The straightforward per-point decoder the fixed-type paths must match exactly.
    fn reference(
        l: &Layout<'_>,
        [x, y, z]: [FieldReader; 3],
        intensity: Option<FieldReader>,
        time_ns: Option<FieldReader>,
        time_s: Option<FieldReader>,
        ring: Option<FieldReader>,
    ) -> PointCloud {
        let mut cloud = PointCloud::default();
        let mut times = (time_ns.is_some() || time_s.is_some()).then(Vec::new);
        let mut rings = ring.map(|_| Vec::new());
        for row in 0..l.height {
            let row_bytes = &l.data[row * l.row_step..row * l.row_step + l.width * l.point_step];
            for point in row_bytes.chunks_exact(l.point_step) {
                let p = [x.read_f32(point), y.read_f32(point), z.read_f32(point)];
                if !(p[0].is_finite() && p[1].is_finite() && p[2].is_finite()) {
                    continue;
                }
                cloud.positions_m.push(p);
                cloud
                    .intensity
                    .push(intensity.map_or(0.0, |f| f.read_f32(point)));
                if let Some(t) = &mut times {
                    t.push(match (time_ns, time_s) {
                        (Some(f), _) => (f.read(point) * 1e-9) as f32,
                        (None, Some(f)) => f.read(point) as f32,
                        (None, None) => 0.0,
                    });
                }
                if let (Some(rs), Some(f)) = (&mut rings, ring) {
                    rs.push(f.read(point).clamp(0.0, f64::from(u16::MAX)) as u16);
                }
            }
        }
        cloud.point_time_s = times;
        cloud.ring = rings;
        cloud
    }

    /// Bit patterns, so that NaN intensities and times compare equal to themselves. A NaN's
    /// payload is not kept by every path (Rust leaves it open whether `f32 as f64 as f32`
    /// quiets a signaling NaN), so NaNs compare as one.
    type Bits = (Vec<[u32; 3]>, Vec<u32>, Option<Vec<u32>>, Option<Vec<u16>>);

    fn bits(c: &PointCloud) -> Bits {
        let b = |v: f32| {
            if v.is_nan() {
                f32::NAN.to_bits()
            } else {
                v.to_bits()
            }
        };
        (
            c.positions_m.iter().map(|p| p.map(f32::to_bits)).collect(),
            c.intensity.iter().map(|&v| b(v)).collect(),
            c.point_time_s
                .as_ref()
                .map(|t| t.iter().map(|&v| b(v)).collect()),
            c.ring.clone(),
        )
    }

    const TYPES: [Datatype; 8] = [
        Datatype::I8,
        Datatype::U8,
        Datatype::I16,
        Datatype::U16,
        Datatype::I32,
        Datatype::U32,
        Datatype::F32,
        Datatype::F64,
    ];

    /// A field: (datatype index, present, extra padding before it). Fixed-type-friendly
    /// datatypes are drawn often so that every path is taken.
    fn field(likely: usize) -> impl Strategy<Value = (usize, bool, usize)> {
        (
            prop_oneof![3 => Just(likely), 1 => 0..8usize],
            any::<bool>(),
            0..3usize,
        )
    }

    proptest! {
        #[test]
        fn fixed_type_paths_decode_exactly_like_the_general_reader(
            xyz in (field(6), field(6), field(6)),
            intensity in field(6),
            time_ns in field(5),
            time_s in field(6),
            ring in field(3),
            big_endian in prop::bool::weighted(0.2),
            width in 0..7usize,
            height in 1..4usize,
            row_pad in 0..9usize,
            point_pad in 0..5usize,
            seed in any::<u64>(),
            nan_share in 0..4u32,
        ) {
            let mut offset = 0;
            let mut place = |(t, present, pad): (usize, bool, usize), force: bool| {
                (present || force).then(|| {
                    let datatype = TYPES[t];
                    offset += pad;
                    let f = FieldReader { offset, datatype, big_endian };
                    offset += datatype.size();
                    f
                })
            };
            let x = place(xyz.0, true).unwrap();
            let y = place(xyz.1, true).unwrap();
            let z = place(xyz.2, true).unwrap();
            let intensity = place(intensity, false);
            let time_ns = place(time_ns, false);
            let time_s = place(time_s, false);
            let ring = place(ring, false);
            let point_step = offset + point_pad;
            let row_step = width * point_step + row_pad;
            let mut state = seed | 1;
            let mut data: Vec<u8> = (0..row_step * height)
                .map(|_| {
                    state ^= state << 13;
                    state ^= state >> 7;
                    state ^= state << 17;
                    state as u8
                })
                .collect();
            // Some points get a NaN coordinate (when it is a float), some an infinite one.
            for i in 0..width * height {
                let at = (i / width) * row_step + (i % width) * point_step;
                let f = [x, y, z][i % 3];
                let v = match (i as u32 + seed as u32) % 4 {
                    k if k < nan_share => f64::NAN,
                    _ if i % 7 == 0 => f64::INFINITY,
                    _ => continue,
                };
                let bytes: Vec<u8> = match (f.datatype, big_endian) {
                    (Datatype::F32, false) => (v as f32).to_le_bytes().to_vec(),
                    (Datatype::F32, true) => (v as f32).to_be_bytes().to_vec(),
                    (Datatype::F64, false) => v.to_le_bytes().to_vec(),
                    (Datatype::F64, true) => v.to_be_bytes().to_vec(),
                    _ => continue,
                };
                data[at + f.offset..at + f.offset + bytes.len()].copy_from_slice(&bytes);
            }
            let layout = Layout { data: &data, height, width, point_step, row_step };
            let expected = reference(&layout, [x, y, z], intensity, time_ns, time_s, ring);
            let mut cloud = PointCloud::default();
            let (times, rings) =
                decode_points(&layout, [x, y, z], intensity, time_ns, time_s, ring, &mut cloud);
            cloud.point_time_s = times;
            cloud.ring = rings;
            prop_assert_eq!(bits(&cloud), bits(&expected));
        }
    }

    #[test]
    fn ouster_cloud_with_row_padding_keeps_finite_points_with_their_fields() {
        // Ouster layout, 2 rows of 3 points, 8 bytes of padding after each row.
        let (width, height, step, row_step) = (3usize, 2usize, 48usize, 3 * 48 + 8);
        let mut data = vec![0u8; row_step * height];
        for row in 0..height {
            for col in 0..width {
                let i = row * width + col;
                let p = &mut data[row * row_step + col * step..][..step];
                let v = if i == 4 { f32::NAN } else { i as f32 };
                p[0..4].copy_from_slice(&v.to_le_bytes());
                p[4..8].copy_from_slice(&(i as f32 + 0.5).to_le_bytes());
                p[8..12].copy_from_slice(&(-(i as f32)).to_le_bytes());
                p[16..20].copy_from_slice(&(100.0 + i as f32).to_le_bytes());
                p[20..24].copy_from_slice(&(i as u32 * 1_000_000).to_le_bytes());
                p[26..28].copy_from_slice(&(row as u16).to_le_bytes());
            }
        }
        let mut w = WireWriter::cdr();
        w.u32(height as u32);
        w.u32(width as u32);
        let fields = [
            ("x", 0, 7u8),
            ("y", 4, 7),
            ("z", 8, 7),
            ("intensity", 16, 7),
            ("t", 20, 6),
            ("ring", 26, 4),
        ];
        w.u32(fields.len() as u32);
        for (name, offset, datatype) in fields {
            w.string(name);
            w.u32(offset);
            w.u8(datatype);
            w.u32(1);
        }
        w.bool(false);
        w.u32(step as u32);
        w.u32(row_step as u32);
        w.byte_seq(&data);
        w.bool(false);
        let bytes = w.finish();
        let mut r = WireReader::cdr(&bytes).unwrap();
        let mut cloud = PointCloud::new(Time::ZERO, "os_sensor");
        decode_pointcloud2_body(&mut r, &mut cloud).unwrap();
        let kept = [0usize, 1, 2, 3, 5];
        assert_eq!(
            cloud.positions_m,
            kept.map(|i| [i as f32, i as f32 + 0.5, -(i as f32)])
                .to_vec()
        );
        assert_eq!(cloud.intensity, kept.map(|i| 100.0 + i as f32).to_vec());
        assert_eq!(
            cloud.point_time_s,
            Some(
                kept.map(|i| (f64::from(i as u32 * 1_000_000) * 1e-9) as f32)
                    .to_vec()
            )
        );
        assert_eq!(cloud.ring, Some(vec![0, 0, 0, 1, 1]));
    }
}
