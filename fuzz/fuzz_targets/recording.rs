//! The input is a whole recording (MCAP or ROS 1 bag): open it, read every raw and decoded
//! message (bounded), and gather `info` with `check`. Nothing may panic, hang or allocate
//! without bound; errors are fine.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use sitescan_core::io::{Recording, RecordingInfo};

/// Items read from each stream, at most (a small input may describe many messages).
const MAX_ITEMS: usize = 10_000;

fuzz_target!(|data: &[u8]| {
    let name = Path::new("fuzz-input");
    let Ok(rec) = Recording::from_bytes(name, bytes::Bytes::copy_from_slice(data)) else {
        return;
    };
    let _ = rec.catalog();
    for item in rec.raw_messages().take(MAX_ITEMS) {
        if let Ok(raw) = item {
            let _ = rec.topic_of(&raw);
            let _ = rec.decode(&raw);
        }
    }
    for item in rec.messages().take(MAX_ITEMS) {
        if let Err(e) = item {
            let _ = e.to_string();
        }
    }
    let info = RecordingInfo::gather(&rec, true);
    let _ = info.to_text();
});
