//! Recordings in and out: MCAP (ROS 2 `cdr` or ROS 1 `ros1` messages) and ROS 1 `.bag`.
//!
//! Owns opening a recording of either container ([`Recording::open`] sniffs the magic), the one
//! log-time ordered message stream across topics (lazy, with seek), decoding of the message
//! types sitescan uses, topic roles, `info` statistics, sitescan's own MCAP writer, and point
//! cloud export (PLY in `ply`, LAS 1.2 in `las`), and CARMEN laser logs (`carmen`, text).
//! Layers, bottom up: `wire` (bytes) -> `msgs`/`pointcloud2` (layouts) ; `mcap_read`/`bag`
//! (containers) -> `raw` (their common records) -> `merge` (ordering) -> [`Recording`].

mod bag;
mod carmen;
mod cloud_layout;
mod error;
mod info;
mod las;
mod mcap_frame;
mod mcap_read;
mod mcap_write;
mod merge;
mod msgs;
mod ply;
mod pointcloud2;
mod raw;
mod roles;
mod schemas;
pub mod wire;

use std::path::{Path, PathBuf};
use std::sync::Arc;

pub use bag::BagFile;
pub use carmen::{CarmenError, CarmenLog, CarmenScan};
pub use cloud_layout::{CloudLayout, FieldType, RawCloud};
pub use error::ReadError;
pub use info::{RecordingInfo, TopicInfo};
pub use las::{IntensityScale, LasError, LasOptions, LasQuantization, write_las};
pub use mcap_read::McapFile;
pub use mcap_write::{McapWriter, WriteError};
pub use merge::MessageStream;
pub use msgs::{Message, MessageKind, decode, encode};
pub use ply::{PlyError, PlyFormat, write_ply};
pub use raw::{BlockInfo, BlockSource, Catalog, Channel, MessageEncoding, RawMessage};
pub use roles::{Role, RoleAssignment, RoleOverride, RoleSource, TopicRole, assign_roles};
pub use schemas::ros2msg;

use crate::types::Time;

/// The container of a recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    Mcap,
    Bag,
}

/// A decoded message with where it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Envelope {
    pub topic: Arc<str>,
    pub log_time: Time,
    pub message: Message,
}

/// An open recording: its catalog, topic roles, and message streams.
pub struct Recording {
    path: PathBuf,
    format: Format,
    source: Box<dyn BlockSource>,
    roles: RoleAssignment,
    /// Per channel id (index into catalog.channels): the decodable kind and the topic name.
    kinds: Vec<(u32, Option<MessageKind>, Arc<str>)>,
}

impl Recording {
    /// Opens an MCAP or ROS 1 bag file, chosen by its magic bytes, not its name.
    pub fn open(path: &Path) -> Result<Self, ReadError> {
        Self::open_with_roles(path, &[])
    }

    pub fn open_with_roles(path: &Path, overrides: &[RoleOverride]) -> Result<Self, ReadError> {
        let mut magic = [0u8; 13];
        let n = std::fs::File::open(path)
            .and_then(|mut f| std::io::Read::read(&mut f, &mut magic))
            .map_err(|e| ReadError::new(path, "file", 0, format!("cannot read: {e}")))?;
        let head = &magic[..n];
        if head.starts_with(b"#ROSBAG V2.0") {
            Ok(Self::from_source(
                path,
                Format::Bag,
                Box::new(BagFile::open(path)?),
                overrides,
            ))
        } else if head.starts_with(b"#ROSBAG") {
            Err(ReadError::new(
                path,
                "bag header",
                0,
                format!(
                    "unsupported ROS bag version `{}` (only V2.0 is read)",
                    String::from_utf8_lossy(head).trim()
                ),
            ))
        } else {
            Ok(Self::from_source(
                path,
                Format::Mcap,
                Box::new(McapFile::open(path)?),
                overrides,
            ))
        }
    }

    /// Opens a recording held in memory (tests, fuzzing); `name` stands for the file in errors.
    pub fn from_bytes(name: &Path, bytes: bytes::Bytes) -> Result<Self, ReadError> {
        if bytes.starts_with(b"#ROSBAG") {
            Ok(Self::from_source(
                name,
                Format::Bag,
                Box::new(BagFile::from_bytes(name, bytes)?),
                &[],
            ))
        } else {
            Ok(Self::from_source(
                name,
                Format::Mcap,
                Box::new(McapFile::from_bytes(name, bytes)?),
                &[],
            ))
        }
    }

    fn from_source(
        path: &Path,
        format: Format,
        source: Box<dyn BlockSource>,
        overrides: &[RoleOverride],
    ) -> Self {
        let catalog = source.catalog();
        let roles = assign_roles(
            catalog
                .channels
                .iter()
                .map(|c| (c.topic.as_str(), c.schema_name.as_str())),
            overrides,
        );
        let kinds = catalog
            .channels
            .iter()
            .map(|c| {
                (
                    c.id,
                    MessageKind::from_schema_name(&c.schema_name),
                    Arc::from(c.topic.as_str()),
                )
            })
            .collect();
        Self {
            path: path.to_path_buf(),
            format,
            source,
            roles,
            kinds,
        }
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn format(&self) -> Format {
        self.format
    }

    pub fn catalog(&self) -> &Catalog {
        self.source.catalog()
    }

    pub fn roles(&self) -> &RoleAssignment {
        &self.roles
    }

    /// Every raw message in log-time order.
    pub fn raw_messages(&self) -> MessageStream<'_> {
        MessageStream::new(self.source.as_ref())
    }

    /// Raw messages of the given topics, in log-time order.
    pub fn raw_messages_on(&self, topics: &[&str]) -> MessageStream<'_> {
        let ids = self
            .catalog()
            .channels
            .iter()
            .filter(|c| topics.contains(&c.topic.as_str()))
            .map(|c| c.id);
        MessageStream::new(self.source.as_ref()).with_channels(ids)
    }

    fn channel_entry(&self, id: u32) -> Option<&(u32, Option<MessageKind>, Arc<str>)> {
        self.kinds
            .binary_search_by_key(&id, |k| k.0)
            .ok()
            .map(|i| &self.kinds[i])
    }

    /// The topic of a raw message's channel.
    pub fn topic_of(&self, raw: &RawMessage) -> Option<&Arc<str>> {
        self.channel_entry(raw.channel_id).map(|k| &k.2)
    }

    /// Decodes one raw message. `Ok(None)` for a type sitescan does not decode; `Err` names the
    /// file, topic and record offset of a message that does not decode.
    pub fn decode(&self, raw: &RawMessage) -> Result<Option<Envelope>, ReadError> {
        let channel = self.catalog().channel(raw.channel_id);
        let (Some(channel), Some((_, kind, topic))) = (channel, self.channel_entry(raw.channel_id))
        else {
            return Err(ReadError::new(
                &self.path,
                format!("message on channel {}", raw.channel_id),
                raw.offset,
                "message refers to a channel the file never defines",
            ));
        };
        let Some(kind) = kind else {
            return Ok(None);
        };
        let message = decode(*kind, channel.message_encoding, &raw.data).map_err(|e| {
            ReadError::new(
                &self.path,
                format!(
                    "{} message on {} at log time {}",
                    channel.schema_name,
                    channel.topic,
                    Time::from_log_time(raw.log_time_ns)
                ),
                raw.offset,
                e.to_string(),
            )
        })?;
        Ok(Some(Envelope {
            topic: topic.clone(),
            log_time: Time::from_log_time(raw.log_time_ns),
            message,
        }))
    }

    /// Decoded messages of every decodable topic, in log-time order, from `start` on. Errors
    /// (damaged blocks, messages that do not decode) are items; the stream goes on after them.
    pub fn messages_from(
        &self,
        start: Time,
    ) -> impl Iterator<Item = Result<Envelope, ReadError>> + '_ {
        let ids = self.kinds.iter().filter(|k| k.1.is_some()).map(|k| k.0);
        let mut stream = MessageStream::new(self.source.as_ref()).with_channels(ids);
        stream.seek(start.as_log_time());
        // Decoding runs in the read-ahead, on every core, right after each block loads.
        stream
            .map_ahead(move |raw| self.decode(&raw))
            .filter_map(|item| match item {
                Ok(decoded) => decoded.transpose(),
                Err(e) => Some(Err(e)),
            })
    }

    /// Decoded messages of every decodable topic, in log-time order.
    pub fn messages(&self) -> impl Iterator<Item = Result<Envelope, ReadError>> + '_ {
        self.messages_from(Time::ZERO)
    }
}
