//! The binary frames of the Foxglove WebSocket protocol: a one-byte opcode, then little-endian
//! integers and the payload.
//!
//! Owns encoding and decoding of server message data (`0x01`: u32 subscription id, u64 log time
//! ns, payload) and time (`0x02`: u64 ns), and of client message data (`0x01`: u32 client
//! channel id, payload). Other opcodes (service calls and responses, asset responses) decode as
//! `Other` with their opcode, so that the caller can log and skip them. Decoding never panics and
//! borrows the payload (fuzzed by `fuzz/fuzz_targets/link_frames.rs`).

/// Why a binary frame could not be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FrameError {
    #[error("empty binary frame")]
    Empty,
    #[error(
        "binary frame with opcode 0x{opcode:02x} is {len} bytes, shorter than its {need}-byte header"
    )]
    Short { opcode: u8, len: usize, need: usize },
}

/// A binary frame from the server.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ServerBinary<'a> {
    MessageData {
        subscription_id: u32,
        log_time_ns: u64,
        payload: &'a [u8],
    },
    Time {
        time_ns: u64,
    },
    /// Service call response (0x03), fetch asset response (0x04), or an opcode of a newer
    /// protocol version.
    Other {
        opcode: u8,
    },
}

/// A binary frame from a client.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ClientBinary<'a> {
    MessageData {
        channel_id: u32,
        payload: &'a [u8],
    },
    /// Service call request (0x02) or a newer opcode.
    Other {
        opcode: u8,
    },
}

pub const OP_MESSAGE_DATA: u8 = 0x01;
pub const OP_TIME: u8 = 0x02;

fn u32_at(b: &[u8], at: usize) -> u32 {
    let mut a = [0u8; 4];
    a.copy_from_slice(&b[at..at + 4]);
    u32::from_le_bytes(a)
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    let mut a = [0u8; 8];
    a.copy_from_slice(&b[at..at + 8]);
    u64::from_le_bytes(a)
}

fn need(frame: &[u8], n: usize) -> Result<(), FrameError> {
    if frame.len() < n {
        Err(FrameError::Short {
            opcode: frame[0],
            len: frame.len(),
            need: n,
        })
    } else {
        Ok(())
    }
}

impl<'a> ServerBinary<'a> {
    pub fn decode(frame: &'a [u8]) -> Result<Self, FrameError> {
        let &opcode = frame.first().ok_or(FrameError::Empty)?;
        match opcode {
            OP_MESSAGE_DATA => {
                need(frame, 13)?;
                Ok(ServerBinary::MessageData {
                    subscription_id: u32_at(frame, 1),
                    log_time_ns: u64_at(frame, 5),
                    payload: &frame[13..],
                })
            }
            OP_TIME => {
                need(frame, 9)?;
                Ok(ServerBinary::Time {
                    time_ns: u64_at(frame, 1),
                })
            }
            opcode => Ok(ServerBinary::Other { opcode }),
        }
    }
}

impl<'a> ClientBinary<'a> {
    pub fn decode(frame: &'a [u8]) -> Result<Self, FrameError> {
        let &opcode = frame.first().ok_or(FrameError::Empty)?;
        match opcode {
            OP_MESSAGE_DATA => {
                need(frame, 5)?;
                Ok(ClientBinary::MessageData {
                    channel_id: u32_at(frame, 1),
                    payload: &frame[5..],
                })
            }
            opcode => Ok(ClientBinary::Other { opcode }),
        }
    }
}

/// Server message data: `0x01`, subscription id, log time, payload.
pub fn encode_message_data(subscription_id: u32, log_time_ns: u64, payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(13 + payload.len());
    out.push(OP_MESSAGE_DATA);
    out.extend_from_slice(&subscription_id.to_le_bytes());
    out.extend_from_slice(&log_time_ns.to_le_bytes());
    out.extend_from_slice(payload);
    out
}

/// Server time: `0x02`, u64 ns.
pub fn encode_time(time_ns: u64) -> Vec<u8> {
    let mut out = Vec::with_capacity(9);
    out.push(OP_TIME);
    out.extend_from_slice(&time_ns.to_le_bytes());
    out
}

/// Client message data: `0x01`, client channel id, payload.
pub fn encode_client_message_data(channel_id: u32, payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(5 + payload.len());
    out.push(OP_MESSAGE_DATA);
    out.extend_from_slice(&channel_id.to_le_bytes());
    out.extend_from_slice(payload);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn message_data_round_trips_little_endian() {
        let frame = encode_message_data(0x0102_0304, 0x1122_3344_5566_7788, b"abc");
        assert_eq!(
            &frame[..13],
            &[
                1, 4, 3, 2, 1, 0x88, 0x77, 0x66, 0x55, 0x44, 0x33, 0x22, 0x11
            ]
        );
        assert_eq!(
            ServerBinary::decode(&frame).unwrap(),
            ServerBinary::MessageData {
                subscription_id: 0x0102_0304,
                log_time_ns: 0x1122_3344_5566_7788,
                payload: b"abc"
            }
        );
        let frame = encode_client_message_data(9, b"");
        assert_eq!(
            ClientBinary::decode(&frame).unwrap(),
            ClientBinary::MessageData {
                channel_id: 9,
                payload: b""
            }
        );
        assert_eq!(
            ServerBinary::decode(&encode_time(42)).unwrap(),
            ServerBinary::Time { time_ns: 42 }
        );
    }

    #[test]
    fn short_empty_and_unknown_frames_are_reported_not_panics() {
        assert_eq!(ServerBinary::decode(&[]), Err(FrameError::Empty));
        assert_eq!(
            ServerBinary::decode(&[1, 0, 0, 0, 0, 0]),
            Err(FrameError::Short {
                opcode: 1,
                len: 6,
                need: 13
            })
        );
        assert_eq!(
            ServerBinary::decode(&[2, 1]),
            Err(FrameError::Short {
                opcode: 2,
                len: 2,
                need: 9
            })
        );
        assert_eq!(
            ClientBinary::decode(&[1, 0, 0]),
            Err(FrameError::Short {
                opcode: 1,
                len: 3,
                need: 5
            })
        );
        assert_eq!(
            ServerBinary::decode(&[3, 9, 9]),
            Ok(ServerBinary::Other { opcode: 3 })
        );
        assert_eq!(
            ClientBinary::decode(&[2]),
            Ok(ClientBinary::Other { opcode: 2 })
        );
    }
}
