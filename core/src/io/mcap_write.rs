//! sitescan's own MCAP output: ROS 2 CDR messages with their `ros2msg` schemas embedded.
//!
//! Owns the writer configuration (profile `ros2`, zstd chunks, summary with statistics and
//! indexes, single-threaded compression so the same input gives the same bytes on every
//! machine) and channel bookkeeping. Serialization itself is `msgs::encode`.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::Path;

use super::cloud_layout::RawCloud;
use super::msgs::{Message, MessageKind, encode};
use super::schemas::ros2msg;
use super::wire::WireWriter;
use crate::types::Time;

#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("writing MCAP: {0}")]
    Mcap(#[from] mcap::McapError),
    #[error("topic {topic} was first written as {first} and now as {now}")]
    TopicTypeChanged {
        topic: String,
        first: String,
        now: String,
    },
}

/// Writes a ROS 2 MCAP. Call [`McapWriter::finish`] to write the summary; a writer dropped
/// without it leaves a file that sitescan (and `mcap recover`) can still read up to its end.
pub struct McapWriter<W: Write + Seek> {
    writer: mcap::Writer<W>,
    /// topic -> (channel id, schema name)
    channels: HashMap<String, (u16, String)>,
    schemas: HashMap<String, u16>,
    sequence: u32,
}

impl McapWriter<BufWriter<File>> {
    pub fn create(path: &Path) -> Result<Self, WriteError> {
        let file = File::create(path).map_err(|source| WriteError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::new(BufWriter::new(file))
    }
}

impl<W: Write + Seek> McapWriter<W> {
    pub fn new(w: W) -> Result<Self, WriteError> {
        let writer = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("sitescan ", env!("CARGO_PKG_VERSION")))
            .compression(Some(mcap::Compression::Zstd))
            .compression_threads(0)
            .create(w)?;
        Ok(Self {
            writer,
            channels: HashMap::new(),
            schemas: HashMap::new(),
            sequence: 0,
        })
    }

    fn channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema_encoding: &str,
        schema: &[u8],
        message_encoding: &str,
    ) -> Result<u16, WriteError> {
        if let Some((id, first)) = self.channels.get(topic) {
            if first != schema_name {
                return Err(WriteError::TopicTypeChanged {
                    topic: topic.into(),
                    first: first.clone(),
                    now: schema_name.into(),
                });
            }
            return Ok(*id);
        }
        let schema_id = match self.schemas.get(schema_name) {
            Some(&id) => id,
            None => {
                let id = self
                    .writer
                    .add_schema(schema_name, schema_encoding, schema)?;
                self.schemas.insert(schema_name.to_string(), id);
                id
            }
        };
        let id = self
            .writer
            .add_channel(schema_id, topic, message_encoding, &BTreeMap::new())?;
        self.channels
            .insert(topic.to_string(), (id, schema_name.to_string()));
        Ok(id)
    }

    /// Writes a message as ROS 2 CDR on `topic` at `log_time` (also its publish time).
    pub fn write(
        &mut self,
        topic: &str,
        log_time: Time,
        message: &Message,
    ) -> Result<(), WriteError> {
        let kind: MessageKind = message.kind();
        let name = kind.ros2_name();
        let id = self.channel(topic, &name, "ros2msg", ros2msg(kind).as_bytes(), "cdr")?;
        self.write_raw(id, log_time, &encode(message, false))
    }

    /// Writes a PointCloud2 with the caller's field layout (Ouster raw clouds, label clouds).
    pub fn write_cloud(
        &mut self,
        topic: &str,
        log_time: Time,
        cloud: &RawCloud,
    ) -> Result<(), WriteError> {
        let kind = MessageKind::PointCloud2;
        let id = self.channel(
            topic,
            &kind.ros2_name(),
            "ros2msg",
            ros2msg(kind).as_bytes(),
            "cdr",
        )?;
        self.write_raw(id, log_time, &cloud.encode_cdr())
    }

    /// Writes a `std_msgs/msg/String`: sitescan's JSON topics (ground truth, mission state) ride
    /// in it, so that every channel of a sitescan recording is ROS 2 CDR.
    pub fn write_string(
        &mut self,
        topic: &str,
        log_time: Time,
        text: &str,
    ) -> Result<(), WriteError> {
        let id = self.channel(
            topic,
            "std_msgs/msg/String",
            "ros2msg",
            b"string data\n",
            "cdr",
        )?;
        let mut w = WireWriter::cdr();
        w.string(text);
        self.write_raw(id, log_time, &w.finish())
    }

    /// Writes a JSON message (schema encoding `jsonschema`), for sitescan's own mission topics.
    pub fn write_json(
        &mut self,
        topic: &str,
        schema_name: &str,
        json_schema: &str,
        log_time: Time,
        value: &serde_json::Value,
    ) -> Result<(), WriteError> {
        let id = self.channel(
            topic,
            schema_name,
            "jsonschema",
            json_schema.as_bytes(),
            "json",
        )?;
        self.write_raw(id, log_time, value.to_string().as_bytes())
    }

    fn write_raw(
        &mut self,
        channel_id: u16,
        log_time: Time,
        data: &[u8],
    ) -> Result<(), WriteError> {
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time: log_time.as_log_time(),
            publish_time: log_time.as_log_time(),
        };
        self.sequence = self.sequence.wrapping_add(1);
        self.writer.write_to_known_channel(&header, data)?;
        Ok(())
    }

    /// Writes the summary and flushes; returns the underlying writer.
    pub fn finish(mut self) -> Result<W, WriteError> {
        self.writer.finish()?;
        Ok(self.writer.into_inner())
    }
}
