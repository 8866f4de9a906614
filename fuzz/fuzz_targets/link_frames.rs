//! The live link's decoders on arbitrary bytes: byte 0 picks the decoder (server binary frame,
//! client binary frame, server control JSON, client control JSON, operator command JSON, twist
//! CDR), the rest is its input. Decoding may fail, never panic, hang or allocate without bound.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sitescan_core::link::operator::parse_command;
use sitescan_core::link::ros::decode_twist;
use sitescan_core::link::{ClientBinary, ClientMessage, OperatorAck, ServerBinary, ServerMessage};

fuzz_target!(|data: &[u8]| {
    let Some((&pick, rest)) = data.split_first() else {
        return;
    };
    match pick % 6 {
        0 => {
            let _ = ServerBinary::decode(rest);
        }
        1 => {
            let _ = ClientBinary::decode(rest);
        }
        2 => {
            if let Ok(text) = std::str::from_utf8(rest)
                && let Ok(m) = ServerMessage::parse(text)
            {
                let _ = ServerMessage::parse(&m.to_json());
            }
        }
        3 => {
            if let Ok(text) = std::str::from_utf8(rest)
                && let Ok(m) = ClientMessage::parse(text)
            {
                let _ = ClientMessage::parse(&m.to_json());
            }
        }
        4 => {
            let _ = parse_command(rest);
            let _ = OperatorAck::parse(rest);
        }
        _ => {
            let _ = decode_twist("cdr", rest);
            let _ = decode_twist("json", rest);
        }
    }
});
