//! MCAP record framing from raw bytes, and the checks run on a record before the `mcap` crate
//! parses it.
//!
//! Owns [`frame`] (split a byte range into records, stopping at the first that does not fit),
//! [`strings_fit`] (every string length inside a record body fits that body) and the summary
//! section's check. Does not own reading the file, the summary's use or chunk decompression
//! (`mcap_read`).

use mcap::records::{Record, op};

/// One framed record: opcode, body range and the record's own offset.
pub(super) struct Framed {
    pub(super) opcode: u8,
    pub(super) offset: usize,
    pub(super) body: (usize, usize),
}

/// Splits `buf[start..end]` into records; stops at the first record that does not fit.
pub(super) fn frame(
    buf: &[u8],
    start: usize,
    end: usize,
) -> (Vec<Framed>, Option<(usize, String)>) {
    let mut out = Vec::new();
    let mut pos = start;
    while pos < end {
        let Some(head) = buf.get(pos..pos + 9).filter(|_| pos + 9 <= end) else {
            return (
                out,
                Some((
                    pos,
                    format!("record header needs 9 bytes, {} left", end - pos),
                )),
            );
        };
        let opcode = head[0];
        let len = u64::from_le_bytes([
            head[1], head[2], head[3], head[4], head[5], head[6], head[7], head[8],
        ]);
        let body_start = pos + 9;
        let body_end = usize::try_from(len)
            .ok()
            .and_then(|l| body_start.checked_add(l))
            .filter(|&e| e <= end);
        let Some(body_end) = body_end else {
            return (
                out,
                Some((
                    pos,
                    format!(
                        "record (opcode 0x{opcode:02x}) of {len} bytes runs past the end ({} bytes left)",
                        end - body_start
                    ),
                )),
            );
        };
        out.push(Framed {
            opcode,
            offset: pos,
            body: (body_start, body_end),
        });
        pos = body_end;
    }
    (out, None)
}

/// One group of fields of a record body, as far as [`strings_fit`] needs to know its layout.
#[derive(Clone, Copy)]
enum Part {
    /// Fixed-size fields of this many bytes.
    Fixed(usize),
    /// A u32 length, then that many bytes.
    Str,
    /// A u32 byte length, then string pairs up to it.
    StrMap,
    /// A u32 byte length, then fixed-size entries of this many bytes up to it.
    IntMap(usize),
}

/// Checks that every string length in a record body fits in the body, before the `mcap` crate
/// parses it: the crate reserves the declared length of a string up front, so a damaged length
/// would make it allocate up to 4 GiB for a record of a few bytes. Parts that run past the end
/// are left to the crate, which fails on them without allocating.
fn strings_fit(opcode: u8, body: &[u8]) -> Result<(), String> {
    use Part::*;
    let layout: &[Part] = match opcode {
        op::HEADER => &[Str, Str],
        op::SCHEMA => &[Fixed(2), Str, Str],
        op::CHANNEL => &[Fixed(4), Str, Str, StrMap],
        op::CHUNK => &[Fixed(28), Str],
        op::CHUNK_INDEX => &[Fixed(32), IntMap(10), Fixed(8), Str],
        op::ATTACHMENT => &[Fixed(16), Str, Str],
        op::ATTACHMENT_INDEX => &[Fixed(40), Str, Str],
        op::METADATA => &[Str, StrMap],
        op::METADATA_INDEX => &[Fixed(16), Str],
        _ => &[],
    };
    let u32_at = |pos: usize| {
        let b = body.get(pos..pos.checked_add(4)?)?;
        Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
    };
    // Moves `pos` over one string; None when the crate will fail on its own (too short).
    let string = |pos: &mut usize| -> Result<Option<()>, String> {
        let Some(len) = u32_at(*pos) else {
            return Ok(None);
        };
        let left = body.len() - (*pos + 4);
        if len > left {
            return Err(format!(
                "record (opcode 0x{opcode:02x}) has a string of {len} bytes at byte {pos} of \
                 its body, with {left} bytes left"
            ));
        }
        *pos += 4 + len;
        Ok(Some(()))
    };
    let mut pos = 0usize;
    for part in layout {
        match *part {
            Fixed(n) => pos += n,
            Str => {
                if string(&mut pos)?.is_none() {
                    return Ok(());
                }
            }
            StrMap | IntMap(_) => {
                let Some(byte_len) = u32_at(pos) else {
                    return Ok(());
                };
                pos += 4;
                let start = pos;
                while pos - start < byte_len {
                    match *part {
                        IntMap(n) => pos += n,
                        _ => {
                            for _ in 0..2 {
                                if string(&mut pos)?.is_none() {
                                    return Ok(());
                                }
                            }
                        }
                    }
                    if pos > body.len() {
                        return Ok(());
                    }
                }
            }
        }
        if pos > body.len() {
            return Ok(());
        }
    }
    Ok(())
}

/// `mcap::parse_record` after [`strings_fit`].
pub(super) fn parse_record(opcode: u8, body: &[u8]) -> Result<Record<'_>, String> {
    strings_fit(opcode, body)?;
    mcap::parse_record(opcode, body).map_err(|e| e.to_string())
}

/// Runs [`strings_fit`] over the records of the summary section, which `mcap::read::Summary`
/// parses. A chunk there (the crate would decompress and parse its records) is refused too.
pub(super) fn summary_strings_fit(buf: &[u8]) -> Result<(), String> {
    const FOOTER_AND_MAGIC: usize = 1 + 8 + 20 + 8;
    let Some(footer) = buf.len().checked_sub(FOOTER_AND_MAGIC).map(|at| &buf[at..]) else {
        return Ok(());
    };
    let summary_start = u64::from_le_bytes(footer[9..17].try_into().unwrap_or_default());
    let Some(start) = usize::try_from(summary_start)
        .ok()
        .filter(|&s| s != 0 && s < buf.len())
    else {
        return Ok(());
    };
    for r in frame(buf, start, buf.len()).0 {
        if r.opcode == op::CHUNK {
            return Err(format!(
                "chunk record at {} in the summary section",
                r.offset
            ));
        }
        strings_fit(r.opcode, &buf[r.body.0..r.body.1])
            .map_err(|e| format!("{e} (summary record at {})", r.offset))?;
    }
    Ok(())
}
