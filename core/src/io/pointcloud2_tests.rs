//! Tests of `pointcloud2`.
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
