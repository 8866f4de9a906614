//! Container-level records shared by every recording format: channels, raw messages, blocks.
//!
//! Owns the vocabulary between a container reader (MCAP, ROS 1 bag) and the rest of `io`: a
//! reader describes its file as a [`Catalog`] of channels and time-stamped [`BlockInfo`]s and
//! loads one block at a time through [`BlockSource`]; `merge` turns that into one log-time
//! ordered stream. It knows nothing of message contents (that is `msgs`).

use std::sync::Arc;

use bytes::Bytes;

use super::ReadError;

/// How the messages of a channel are serialized.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum MessageEncoding {
    /// ROS 2 CDR (with the 4-byte encapsulation header), MCAP encoding `cdr`.
    Cdr,
    /// ROS 1 serialization (packed little-endian), MCAP encoding `ros1` and every `.bag`.
    Ros1,
    /// Anything else (json, protobuf, ...): carried, not decoded.
    Other,
}

impl MessageEncoding {
    pub fn from_mcap(name: &str) -> Self {
        match name {
            "cdr" => Self::Cdr,
            "ros1" => Self::Ros1,
            _ => Self::Other,
        }
    }
}

/// One channel (topic) of a recording as its container describes it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Channel {
    /// Container-local id, unique within one file.
    pub id: u32,
    pub topic: String,
    /// The type name as written in the file: `sensor_msgs/msg/PointCloud2` (ROS 2) or
    /// `sensor_msgs/PointCloud2` (ROS 1). Empty when the file gives none.
    pub schema_name: String,
    /// `ros2msg`, `ros1msg`, ... as written in the file. Empty when the file gives none.
    pub schema_encoding: String,
    /// The message definition text, as written in the file.
    pub schema: Arc<str>,
    pub message_encoding: MessageEncoding,
    /// The encoding name as written in the file (kept for `info`, e.g. `json`).
    pub message_encoding_name: String,
}

/// One message as stored in the container: not decoded yet.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawMessage {
    pub channel_id: u32,
    pub log_time_ns: u64,
    pub publish_time_ns: u64,
    /// Serialized message bytes (for CDR including the encapsulation header). Cheap to clone:
    /// a view into the decompressed chunk or the mapped file.
    pub data: Bytes,
    /// Byte offset in the file of the record the message came from (its chunk for chunked
    /// files), for error messages.
    pub offset: u64,
}

/// A unit of a recording that is loaded at once: an MCAP chunk, a bag chunk, or a run of
/// top-level messages of an unchunked MCAP.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BlockInfo {
    /// Earliest log time of any message in the block.
    pub start_ns: u64,
    /// Latest log time of any message in the block.
    pub end_ns: u64,
    /// Byte offset of the block's record in the file.
    pub offset: u64,
    /// Number of messages, when the container says so.
    pub message_count: Option<u64>,
}

/// Everything a reader knows about a file before reading its messages.
#[derive(Debug, Clone, Default)]
pub struct Catalog {
    /// Channels, ordered by id.
    pub channels: Vec<Channel>,
    /// Blocks in file order.
    pub blocks: Vec<BlockInfo>,
    /// Message count per channel id, when the container keeps statistics or the reader counted.
    pub message_counts: Vec<(u32, u64)>,
    /// Why the reader could not describe the whole file (truncation, damage): everything before
    /// `error.offset` is described and readable.
    pub error: Option<ReadError>,
    /// True when the catalog came from the file's own index (summary / bag index), false when
    /// the reader had to scan the file.
    pub indexed: bool,
}

impl Catalog {
    pub fn channel(&self, id: u32) -> Option<&Channel> {
        self.channels
            .binary_search_by_key(&id, |c| c.id)
            .ok()
            .map(|i| &self.channels[i])
    }
}

/// A container that can load its blocks independently (so they can be loaded in parallel and
/// in any order).
pub trait BlockSource: Send + Sync {
    fn catalog(&self) -> &Catalog;

    /// Loads block `index` of `catalog().blocks`: every message in it, in any order. A damaged
    /// block returns the messages it could read before the damage and the error.
    fn load_block(&self, index: usize) -> (Vec<RawMessage>, Option<ReadError>);
}
