//! Read errors of recordings: what was wrong, in which file, which record or topic, at which byte.
//!
//! Owns [`ReadError`], the one error type of `io`. It is a value, not a panic: readers hand it out
//! beside the messages they could still read, so nothing read before the damage is lost.

use std::path::PathBuf;

/// Something in a recording that could not be read or decoded.
///
/// `Display` reads as `FILE: WHERE at byte OFFSET: DETAIL`, which is what an inspector needs to
/// find the damage with a hex viewer or to report it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}: {location} at byte {offset}: {detail}", file.display())]
pub struct ReadError {
    /// The file the error is in.
    pub file: PathBuf,
    /// The record, chunk or topic the error is in, e.g. `chunk 3` or `message on /points`.
    pub location: String,
    /// Byte offset in the file of the record that failed (the start of the record).
    pub offset: u64,
    /// What was wrong.
    pub detail: String,
}

impl ReadError {
    pub fn new(
        file: impl Into<PathBuf>,
        location: impl Into<String>,
        offset: u64,
        detail: impl Into<String>,
    ) -> Self {
        Self {
            file: file.into(),
            location: location.into(),
            offset,
            detail: detail.into(),
        }
    }
}
