//! The first byte picks a message kind, the rest is one message in the cdr encoding.
//! Decoding may fail, never panic, hang or allocate without bound.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sitescan_core::io::{MessageEncoding, MessageKind, decode};

fuzz_target!(|data: &[u8]| {
    let Some((&pick, message)) = data.split_first() else {
        return;
    };
    let kind = MessageKind::ALL[usize::from(pick) % MessageKind::ALL.len()];
    if let Err(e) = decode(kind, MessageEncoding::Cdr, message) {
        let _ = e.to_string();
    }
});
