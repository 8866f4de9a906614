//! LAS 1.2 export of point clouds: point data format 0, intensity scaled to u16.
//!
//! Owns the LAS writer for exported scaffold clouds (what CloudCompare, PDAL, LAStools and laspy
//! read): the 227-byte public header block with no variable-length records, coordinates as
//! i32 counts of `scale` from an offset chosen from the bounds, every point "return 1 of 1",
//! class 0 (never classified). Writes to any `std::io::Write`.

use std::io::Write;

use crate::types::{PointCloud, PointCloudError};

/// LAS 1.2 public header block size and point data format 0 record length, bytes.
const HEADER_SIZE: u16 = 227;
const RECORD_LENGTH: u16 = 20;

/// How the cloud's intensities become LAS's u16.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum IntensityScale {
    /// The cloud's largest intensity becomes 65535 (relative intensities kept; units are not).
    #[default]
    FitToRange,
    /// `u16 = round(intensity * factor)`, clamped to 0..=65535.
    Factor(f32),
}

/// What the writer chooses; the defaults are what exports use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LasOptions {
    /// Coordinate resolution, m. 0.001: a millimetre, far below a LiDAR's noise, and room for
    /// +-2000 km about the offset. Grown tenfold at a time if a cloud spans more than that.
    pub scale_m: f64,
    pub intensity: IntensityScale,
    /// File creation date (day of year 1-366, year); 0 = unknown, so that the same cloud gives the
    /// same bytes.
    pub creation_day_of_year: u16,
    pub creation_year: u16,
}

impl Default for LasOptions {
    fn default() -> Self {
        Self {
            scale_m: 0.001,
            intensity: IntensityScale::FitToRange,
            creation_day_of_year: 0,
            creation_year: 0,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum LasError {
    #[error("LAS export: {0}")]
    Cloud(#[from] PointCloudError),
    #[error("LAS export: point {index} has a non-finite coordinate {position:?}")]
    NonFinite { index: usize, position: [f32; 3] },
    #[error("LAS export: {points} points do not fit LAS 1.2's 32-bit point count")]
    TooManyPoints { points: usize },
    #[error("LAS export: scale {scale_m} m is not a positive finite number")]
    Scale { scale_m: f64 },
    #[error("LAS export: writing {what}: {source}")]
    Io {
        what: &'static str,
        source: std::io::Error,
    },
}

/// The scale and offset of each axis, and the bounds as readers will decode them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LasQuantization {
    pub scale_m: [f64; 3],
    pub offset_m: [f64; 3],
    pub min_m: [f64; 3],
    pub max_m: [f64; 3],
}

impl LasQuantization {
    /// Offsets at the whole metre at or below the least coordinate; scales from `scale_m` up
    /// until the farthest point fits an i32.
    fn choose(cloud: &PointCloud, scale_m: f64) -> Result<Self, LasError> {
        if !(scale_m.is_finite() && scale_m > 0.0) {
            return Err(LasError::Scale { scale_m });
        }
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for (index, p) in cloud.positions_m.iter().enumerate() {
            if !p.iter().all(|v| v.is_finite()) {
                return Err(LasError::NonFinite {
                    index,
                    position: *p,
                });
            }
            for k in 0..3 {
                lo[k] = lo[k].min(f64::from(p[k]));
                hi[k] = hi[k].max(f64::from(p[k]));
            }
        }
        let mut q = LasQuantization {
            scale_m: [scale_m; 3],
            offset_m: [0.0; 3],
            min_m: [0.0; 3],
            max_m: [0.0; 3],
        };
        if cloud.is_empty() {
            return Ok(q);
        }
        for k in 0..3 {
            q.offset_m[k] = lo[k].floor();
            while (hi[k] - q.offset_m[k]) / q.scale_m[k] > f64::from(i32::MAX) {
                q.scale_m[k] *= 10.0;
            }
            q.min_m[k] = q.decode(k, q.encode(k, lo[k]));
            q.max_m[k] = q.decode(k, q.encode(k, hi[k]));
        }
        Ok(q)
    }

    fn encode(&self, axis: usize, v_m: f64) -> i32 {
        // In range by construction of the scale; `as` saturates otherwise.
        ((v_m - self.offset_m[axis]) / self.scale_m[axis]).round() as i32
    }

    fn decode(&self, axis: usize, count: i32) -> f64 {
        f64::from(count) * self.scale_m[axis] + self.offset_m[axis]
    }
}

/// Writes `cloud` as LAS 1.2, point data format 0; returns the quantization it chose.
pub fn write_las<W: Write>(
    out: W,
    cloud: &PointCloud,
    options: &LasOptions,
) -> Result<LasQuantization, LasError> {
    cloud.validate()?;
    let points = u32::try_from(cloud.len()).map_err(|_| LasError::TooManyPoints {
        points: cloud.len(),
    })?;
    let q = LasQuantization::choose(cloud, options.scale_m)?;
    let factor = match options.intensity {
        IntensityScale::Factor(f) => f,
        IntensityScale::FitToRange => {
            let max = cloud.intensity.iter().copied().fold(0.0f32, f32::max);
            if max > 0.0 { 65535.0 / max } else { 1.0 }
        }
    };

    let mut h: Vec<u8> = Vec::with_capacity(usize::from(HEADER_SIZE));
    h.extend_from_slice(b"LASF");
    h.extend_from_slice(&0u16.to_le_bytes()); // file source id
    h.extend_from_slice(&0u16.to_le_bytes()); // global encoding
    h.extend_from_slice(&[0u8; 16]); // project GUID
    h.extend_from_slice(&[1, 2]); // version 1.2
    h.extend_from_slice(&fixed::<32>("sitescan"));
    h.extend_from_slice(&fixed::<32>(concat!(
        "sitescan ",
        env!("CARGO_PKG_VERSION")
    )));
    h.extend_from_slice(&options.creation_day_of_year.to_le_bytes());
    h.extend_from_slice(&options.creation_year.to_le_bytes());
    h.extend_from_slice(&HEADER_SIZE.to_le_bytes());
    h.extend_from_slice(&u32::from(HEADER_SIZE).to_le_bytes()); // offset to point data
    h.extend_from_slice(&0u32.to_le_bytes()); // variable length records
    h.push(0); // point data format 0
    h.extend_from_slice(&RECORD_LENGTH.to_le_bytes());
    h.extend_from_slice(&points.to_le_bytes());
    for by_return in [points, 0, 0, 0, 0] {
        h.extend_from_slice(&by_return.to_le_bytes());
    }
    for v in q.scale_m.iter().chain(&q.offset_m) {
        h.extend_from_slice(&v.to_le_bytes());
    }
    for k in 0..3 {
        h.extend_from_slice(&q.max_m[k].to_le_bytes());
        h.extend_from_slice(&q.min_m[k].to_le_bytes());
    }
    debug_assert_eq!(h.len(), usize::from(HEADER_SIZE));

    let mut w = std::io::BufWriter::new(out);
    let io = |what| move |source| LasError::Io { what, source };
    w.write_all(&h).map_err(io("header"))?;
    for (p, i) in cloud.positions_m.iter().zip(&cloud.intensity) {
        let mut record = [0u8; RECORD_LENGTH as usize];
        for k in 0..3 {
            let count = q.encode(k, f64::from(p[k]));
            record[4 * k..4 * k + 4].copy_from_slice(&count.to_le_bytes());
        }
        let intensity = (i * factor).round().clamp(0.0, 65535.0) as u16;
        record[12..14].copy_from_slice(&intensity.to_le_bytes());
        record[14] = 0b0000_1001; // return number 1, number of returns 1
        // Classification, scan angle rank, user data, point source id: all 0.
        w.write_all(&record).map_err(io("points"))?;
    }
    w.flush().map_err(io("points"))?;
    Ok(q)
}

/// `text` as a NUL-padded fixed-size field (cut at N bytes).
fn fixed<const N: usize>(text: &str) -> [u8; N] {
    let mut field = [0u8; N];
    for (dst, src) in field.iter_mut().zip(text.bytes()) {
        *dst = src;
    }
    field
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::Time;

    fn read_f64(b: &[u8], at: usize) -> f64 {
        f64::from_le_bytes(b[at..at + 8].try_into().unwrap())
    }

    fn read_u32(b: &[u8], at: usize) -> u32 {
        u32::from_le_bytes(b[at..at + 4].try_into().unwrap())
    }

    #[test]
    fn header_counts_bounds_and_offset_to_points() {
        let mut c = PointCloud::new(Time::ZERO, "map");
        c.positions_m = vec![[500_000.5, 10.25, -3.0], [500_010.0, 20.0, 12.5]];
        c.intensity = vec![50.0, 200.0];
        let mut b = Vec::new();
        let q = write_las(&mut b, &c, &LasOptions::default()).unwrap();
        assert_eq!(b.len(), 227 + 2 * 20);
        assert_eq!(&b[0..4], b"LASF");
        assert_eq!((b[24], b[25]), (1, 2));
        assert_eq!(u16::from_le_bytes([b[94], b[95]]), 227, "header size");
        assert_eq!(read_u32(&b, 96), 227, "offset to point data");
        assert_eq!(b[104], 0, "point format");
        assert_eq!(read_u32(&b, 107), 2, "point count");
        assert_eq!(read_u32(&b, 111), 2, "points of return 1");
        assert_eq!(read_f64(&b, 131), 0.001);
        assert_eq!(q.offset_m, [500_000.0, 10.0, -3.0]);
        assert_eq!(read_f64(&b, 155), 500_000.0, "x offset");
        assert_eq!(
            (read_f64(&b, 179), read_f64(&b, 187)),
            (500_010.0, 500_000.5)
        );
        assert_eq!((read_f64(&b, 211), read_f64(&b, 219)), (12.5, -3.0));
        // First point: x = 0.5 m past the offset = 500 counts; intensity 50 of max 200.
        assert_eq!(i32::from_le_bytes(b[227..231].try_into().unwrap()), 500);
        assert_eq!(u16::from_le_bytes([b[239], b[240]]), 16384);
        assert_eq!(b[241], 9);
    }

    #[test]
    fn a_nan_point_is_named() {
        let mut c = PointCloud::new(Time::ZERO, "map");
        c.positions_m = vec![[0.0; 3], [0.0, f32::NAN, 0.0]];
        c.intensity = vec![0.0; 2];
        let err = write_las(Vec::new(), &c, &LasOptions::default()).unwrap_err();
        assert!(matches!(err, LasError::NonFinite { index: 1, .. }), "{err}");
    }

    #[test]
    fn an_empty_cloud_is_a_valid_file() {
        let c = PointCloud::new(Time::ZERO, "map");
        let mut b = Vec::new();
        write_las(&mut b, &c, &LasOptions::default()).unwrap();
        assert_eq!(b.len(), 227);
        assert_eq!(read_u32(&b, 107), 0);
    }
}
