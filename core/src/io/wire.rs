//! Byte-level readers and writers of the two ROS serializations: ROS 2 CDR and ROS 1.
//!
//! Owns alignment, endianness, strings and sequence lengths; the message layouts are in `msgs`.
//! One reader serves both encodings, so every message decoder is written once:
//! - CDR (XCDR1, what ROS 2 uses): a 4-byte encapsulation header (`00 01` little-endian,
//!   `00 00` big-endian), primitives aligned to their size relative to the end of that header,
//!   strings as u32 length including a NUL terminator. XCDR2 headers (`00 06`/`00 07`, plain
//!   final types) align 8-byte primitives to 4.
//! - ROS 1: packed little-endian, no alignment, strings as u32 length without terminator, and a
//!   `seq` field at the start of every `std_msgs/Header`.

use std::fmt;

/// Why bytes could not be read as the expected message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WireError {
    /// Byte offset in the message where reading failed.
    pub offset: usize,
    pub detail: String,
}

impl fmt::Display for WireError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} (at byte {} of the message)",
            self.detail, self.offset
        )
    }
}

impl std::error::Error for WireError {}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Flavor {
    Ros1,
    Cdr {
        little_endian: bool,
        max_align: usize,
    },
}

/// A cursor over one serialized message.
#[derive(Debug, Clone)]
pub struct WireReader<'a> {
    buf: &'a [u8],
    pos: usize,
    /// Where alignment is counted from (after the CDR encapsulation header).
    origin: usize,
    flavor: Flavor,
}

macro_rules! read_prim {
    ($name:ident, $t:ty, $n:expr) => {
        pub fn $name(&mut self) -> Result<$t, WireError> {
            self.align($n)?;
            let bytes: [u8; $n] = self.take_array()?;
            Ok(if self.little_endian() {
                <$t>::from_le_bytes(bytes)
            } else {
                <$t>::from_be_bytes(bytes)
            })
        }
    };
}

impl<'a> WireReader<'a> {
    /// A reader of ROS 1 serialized bytes.
    pub fn ros1(buf: &'a [u8]) -> Self {
        Self {
            buf,
            pos: 0,
            origin: 0,
            flavor: Flavor::Ros1,
        }
    }

    /// A reader of CDR bytes: reads and checks the encapsulation header.
    pub fn cdr(buf: &'a [u8]) -> Result<Self, WireError> {
        let header = buf.get(..4).ok_or_else(|| WireError {
            offset: 0,
            detail: format!(
                "CDR message of {} bytes is shorter than its 4-byte header",
                buf.len()
            ),
        })?;
        let (little_endian, max_align) = match (header[0], header[1]) {
            (0x00, 0x00) => (false, 8),
            (0x00, 0x01) => (true, 8),
            (0x00, 0x06) => (false, 4),
            (0x00, 0x07) => (true, 4),
            (a, b) => {
                return Err(WireError {
                    offset: 0,
                    detail: format!(
                        "unsupported CDR encapsulation {a:02x} {b:02x} (expected 00 01 little-endian or 00 00 big-endian)"
                    ),
                });
            }
        };
        Ok(Self {
            buf,
            pos: 4,
            origin: 4,
            flavor: Flavor::Cdr {
                little_endian,
                max_align,
            },
        })
    }

    pub fn is_ros1(&self) -> bool {
        self.flavor == Flavor::Ros1
    }

    pub fn little_endian(&self) -> bool {
        match self.flavor {
            Flavor::Ros1 => true,
            Flavor::Cdr { little_endian, .. } => little_endian,
        }
    }

    pub fn position(&self) -> usize {
        self.pos
    }

    pub fn remaining(&self) -> usize {
        self.buf.len().saturating_sub(self.pos)
    }

    fn error(&self, detail: impl Into<String>) -> WireError {
        WireError {
            offset: self.pos,
            detail: detail.into(),
        }
    }

    fn align(&mut self, size: usize) -> Result<(), WireError> {
        if let Flavor::Cdr { max_align, .. } = self.flavor {
            let a = size.min(max_align);
            let rel = self.pos - self.origin;
            let pad = (a - rel % a) % a;
            if self.remaining() < pad {
                return Err(self.error(format!(
                    "message ends inside alignment padding ({} bytes long)",
                    self.buf.len()
                )));
            }
            self.pos += pad;
        }
        Ok(())
    }

    /// The next `n` bytes, unaligned.
    pub fn bytes(&mut self, n: usize) -> Result<&'a [u8], WireError> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|&e| e <= self.buf.len())
            .ok_or_else(|| {
                self.error(format!(
                    "needs {n} more bytes but the message has {} left",
                    self.remaining()
                ))
            })?;
        let out = &self.buf[self.pos..end];
        self.pos = end;
        Ok(out)
    }

    fn take_array<const N: usize>(&mut self) -> Result<[u8; N], WireError> {
        let s = self.bytes(N)?;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        Ok(a)
    }

    pub fn u8(&mut self) -> Result<u8, WireError> {
        Ok(self.bytes(1)?[0])
    }

    pub fn i8(&mut self) -> Result<i8, WireError> {
        Ok(self.u8()? as i8)
    }

    pub fn bool(&mut self) -> Result<bool, WireError> {
        Ok(self.u8()? != 0)
    }

    read_prim!(u16, u16, 2);
    read_prim!(u32, u32, 4);
    read_prim!(i32, i32, 4);
    read_prim!(u64, u64, 8);
    read_prim!(f32, f32, 4);
    read_prim!(f64, f64, 8);

    /// A sequence length, checked against the bytes left so that a damaged length cannot make
    /// the decoder allocate gigabytes: `elem_size` is the smallest size of one element.
    pub fn seq_len(&mut self, elem_size: usize) -> Result<usize, WireError> {
        let at = self.pos;
        let n = self.u32()? as usize;
        if n.saturating_mul(elem_size.max(1)) > self.remaining() {
            return Err(WireError {
                offset: at,
                detail: format!(
                    "sequence of {n} elements of at least {elem_size} bytes does not fit in the {} bytes left",
                    self.remaining()
                ),
            });
        }
        Ok(n)
    }

    pub fn string(&mut self) -> Result<String, WireError> {
        let at = self.pos;
        let n = self.seq_len(1)?;
        let raw = self.bytes(n)?;
        let text = if self.is_ros1() {
            raw
        } else {
            match raw.split_last() {
                Some((0, text)) => text,
                Some(_) => {
                    return Err(WireError {
                        offset: at,
                        detail: "CDR string is not NUL-terminated".into(),
                    });
                }
                None => raw,
            }
        };
        Ok(String::from_utf8_lossy(text).into_owned())
    }

    /// A `uint8[]`/`int8[]` sequence as a byte slice, without copying.
    pub fn byte_seq(&mut self) -> Result<&'a [u8], WireError> {
        let n = self.seq_len(1)?;
        self.bytes(n)
    }

    pub fn f32_seq(&mut self) -> Result<Vec<f32>, WireError> {
        let n = self.seq_len(4)?;
        self.align(4)?;
        let le = self.little_endian();
        let raw = self.bytes(n * 4)?;
        Ok(raw
            .chunks_exact(4)
            .map(|c| {
                let b = [c[0], c[1], c[2], c[3]];
                if le {
                    f32::from_le_bytes(b)
                } else {
                    f32::from_be_bytes(b)
                }
            })
            .collect())
    }

    pub fn f64_array<const N: usize>(&mut self) -> Result<[f64; N], WireError> {
        let mut out = [0.0; N];
        for v in &mut out {
            *v = self.f64()?;
        }
        Ok(out)
    }

    /// A ROS time (`builtin_interfaces/Time` or ROS 1 `time`) as nanoseconds. ROS 1 seconds
    /// are unsigned, ROS 2 seconds are signed.
    pub fn time(&mut self) -> Result<crate::types::Time, WireError> {
        let sec_bits = self.u32()?;
        let nsec = self.u32()?;
        let sec = if self.is_ros1() {
            i64::from(sec_bits)
        } else {
            i64::from(sec_bits as i32)
        };
        Ok(crate::types::Time::from_sec_nsec(sec, nsec))
    }

    /// A `std_msgs/Header`: stamp and frame id (ROS 1's `seq` is read and dropped).
    pub fn header(&mut self) -> Result<(crate::types::Time, String), WireError> {
        if self.is_ros1() {
            self.u32()?;
        }
        let stamp = self.time()?;
        let frame_id = self.string()?;
        Ok((stamp, frame_id))
    }
}

/// The writer twin of [`WireReader`], for CDR little-endian (sitescan's own output) and ROS 1.
#[derive(Debug, Clone)]
pub struct WireWriter {
    buf: Vec<u8>,
    origin: usize,
    ros1: bool,
}

impl WireWriter {
    /// A CDR little-endian writer; the encapsulation header is written first.
    pub fn cdr() -> Self {
        Self {
            buf: vec![0x00, 0x01, 0x00, 0x00],
            origin: 4,
            ros1: false,
        }
    }

    pub fn ros1() -> Self {
        Self {
            buf: Vec::new(),
            origin: 0,
            ros1: true,
        }
    }

    pub fn finish(self) -> Vec<u8> {
        self.buf
    }

    fn align(&mut self, size: usize) {
        if !self.ros1 {
            let rel = self.buf.len() - self.origin;
            let pad = (size - rel % size) % size;
            self.buf.resize(self.buf.len() + pad, 0);
        }
    }

    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }

    pub fn bool(&mut self, v: bool) {
        self.buf.push(u8::from(v));
    }

    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn f32(&mut self, v: f32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    fn len_u32(&mut self, n: usize) {
        self.u32(u32::try_from(n).unwrap_or(u32::MAX));
    }

    pub fn string(&mut self, s: &str) {
        if self.ros1 {
            self.len_u32(s.len());
            self.buf.extend_from_slice(s.as_bytes());
        } else {
            self.len_u32(s.len() + 1);
            self.buf.extend_from_slice(s.as_bytes());
            self.buf.push(0);
        }
    }

    pub fn byte_seq(&mut self, data: &[u8]) {
        self.len_u32(data.len());
        self.buf.extend_from_slice(data);
    }

    pub fn f32_seq(&mut self, data: &[f32]) {
        self.len_u32(data.len());
        for &v in data {
            self.f32(v);
        }
    }

    pub fn f64s(&mut self, data: &[f64]) {
        for &v in data {
            self.f64(v);
        }
    }

    pub fn time(&mut self, t: crate::types::Time) {
        let (sec, nsec) = t.to_sec_nsec();
        if self.ros1 {
            self.u32(u32::try_from(sec).unwrap_or(0));
        } else {
            self.i32(i32::try_from(sec).unwrap_or(if sec < 0 { i32::MIN } else { i32::MAX }));
        }
        self.u32(nsec);
    }

    pub fn header(&mut self, stamp: crate::types::Time, frame_id: &str) {
        if self.ros1 {
            self.u32(0);
        }
        self.time(stamp);
        self.string(frame_id);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::Time;

    #[test]
    fn cdr_aligns_relative_to_the_encapsulation_header() {
        // u8, then f64 aligned to 8 after the header: 7 bytes of padding.
        let mut bytes = vec![0x00, 0x01, 0x00, 0x00, 0xAB];
        bytes.extend_from_slice(&[0xEE; 7]);
        bytes.extend_from_slice(&1.5f64.to_le_bytes());
        let mut r = WireReader::cdr(&bytes).expect("header");
        assert_eq!(r.u8(), Ok(0xAB));
        assert_eq!(r.f64(), Ok(1.5));
        assert_eq!(r.remaining(), 0);
    }

    #[test]
    fn cdr_big_endian_and_xcdr2_alignment() {
        let mut be = vec![0x00, 0x00, 0x00, 0x00];
        be.extend_from_slice(&7u32.to_be_bytes());
        assert_eq!(WireReader::cdr(&be).and_then(|mut r| r.u32()), Ok(7));

        // XCDR2: an f64 after a u32 is aligned to 4, not 8.
        let mut x2 = vec![0x00, 0x07, 0x00, 0x00];
        x2.extend_from_slice(&3u32.to_le_bytes());
        x2.extend_from_slice(&2.5f64.to_le_bytes());
        let mut r = WireReader::cdr(&x2).expect("header");
        assert_eq!(r.u32(), Ok(3));
        assert_eq!(r.f64(), Ok(2.5));
    }

    #[test]
    fn strings_and_headers_differ_between_ros1_and_cdr() {
        let stamp = Time::from_sec_nsec(1282836370, 970876375);
        for ros1 in [false, true] {
            let mut w = if ros1 {
                WireWriter::ros1()
            } else {
                WireWriter::cdr()
            };
            w.header(stamp, "laser");
            w.f64(0.25);
            let bytes = w.finish();
            let mut r = if ros1 {
                WireReader::ros1(&bytes)
            } else {
                WireReader::cdr(&bytes).expect("header")
            };
            assert_eq!(r.header(), Ok((stamp, "laser".to_string())));
            assert_eq!(r.f64(), Ok(0.25));
            assert_eq!(r.remaining(), 0);
        }
    }

    #[test]
    fn absurd_sequence_length_is_an_error_not_an_allocation() {
        let mut bytes = vec![0x00, 0x01, 0x00, 0x00];
        bytes.extend_from_slice(&u32::MAX.to_le_bytes());
        let err = WireReader::cdr(&bytes)
            .and_then(|mut r| r.f32_seq())
            .expect_err("too long");
        assert_eq!(err.offset, 4);
        assert!(err.detail.contains("does not fit"), "{err}");
    }

    #[test]
    fn truncated_message_names_the_offset() {
        let bytes = [0x00, 0x01, 0x00, 0x00, 1, 2];
        let err = WireReader::cdr(&bytes)
            .and_then(|mut r| r.u32())
            .expect_err("short");
        assert_eq!(err.offset, 4);
    }

    #[test]
    fn unknown_encapsulation_is_refused() {
        assert!(WireReader::cdr(&[0x00, 0x03, 0, 0]).is_err());
        assert!(WireReader::cdr(&[0x00]).is_err());
    }
}
