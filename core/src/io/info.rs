//! `info` statistics of a recording: format, encodings, time span, and per topic the type,
//! role, count and rate, plus every piece of damage found and how far reading got.
//!
//! Owns one pass over the raw messages (no decoding unless asked: `check` decodes every
//! message of a decodable type to find the ones that do not decode).

use std::collections::BTreeMap;

use super::{Format, MessageKind, ReadError, Recording, Role, RoleSource};

/// One topic of a recording.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TopicInfo {
    pub topic: String,
    /// The type name as written in the file.
    #[serde(rename = "type")]
    pub type_name: String,
    pub schema_encoding: String,
    pub message_encoding: String,
    /// Whether sitescan decodes this type.
    pub decodable: bool,
    pub role: Option<Role>,
    pub role_source: Option<RoleSource>,
    /// True when this topic is the one that fills its role.
    pub primary: bool,
    pub count: u64,
    pub first_ns: Option<u64>,
    pub last_ns: Option<u64>,
    /// Messages per second between the first and the last message; None for fewer than two.
    pub rate_hz: Option<f64>,
    /// Messages that did not decode (only counted with `check`).
    pub decode_errors: u64,
}

/// What `sitescan info` prints.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RecordingInfo {
    pub file: String,
    pub format: Format,
    /// Message encodings in the file (`cdr`, `ros1`, ...).
    pub message_encodings: Vec<String>,
    /// Whether the file's own index was used (summary / bag index) or it had to be scanned.
    pub indexed: bool,
    pub message_count: u64,
    pub start_ns: Option<u64>,
    pub end_ns: Option<u64>,
    pub duration_s: f64,
    pub topics: Vec<TopicInfo>,
    pub role_notes: Vec<String>,
    /// Every damage found, as readable sentences with file, place and byte offset.
    pub errors: Vec<String>,
    /// True when every record was read without damage.
    pub complete: bool,
    /// Log time of the last message read (how far reading got).
    pub read_until_ns: Option<u64>,
    /// Whether `check` decoded every message.
    pub checked: bool,
}

impl RecordingInfo {
    /// Reads every message once. With `check`, decodes every message of a decodable type.
    pub fn gather(recording: &Recording, check: bool) -> Self {
        let catalog = recording.catalog();
        let mut per: BTreeMap<u32, (u64, Option<u64>, Option<u64>, u64)> = BTreeMap::new();
        let mut errors: Vec<ReadError> = Vec::new();
        let mut last = None;
        for item in recording.raw_messages() {
            match item {
                Ok(raw) => {
                    let e = per.entry(raw.channel_id).or_insert((0, None, None, 0));
                    e.0 += 1;
                    e.1 = Some(e.1.map_or(raw.log_time_ns, |t: u64| t.min(raw.log_time_ns)));
                    e.2 = Some(e.2.map_or(raw.log_time_ns, |t: u64| t.max(raw.log_time_ns)));
                    last = Some(raw.log_time_ns);
                    if check && let Err(err) = recording.decode(&raw) {
                        e.3 += 1;
                        if errors.len() < 100 {
                            errors.push(err);
                        }
                    }
                }
                Err(e) => errors.push(e),
            }
        }
        let roles = recording.roles();
        let mut topics = Vec::new();
        let mut encodings: Vec<String> = Vec::new();
        for c in &catalog.channels {
            let (count, first, last, bad) = per.get(&c.id).copied().unwrap_or((0, None, None, 0));
            let role = roles.topics.iter().find(|t| t.topic == c.topic);
            let rate_hz = match (first, last) {
                (Some(a), Some(b)) if count > 1 && b > a => {
                    Some((count - 1) as f64 / ((b - a) as f64 * 1e-9))
                }
                _ => None,
            };
            if !encodings.contains(&c.message_encoding_name) {
                encodings.push(c.message_encoding_name.clone());
            }
            topics.push(TopicInfo {
                topic: c.topic.clone(),
                type_name: c.schema_name.clone(),
                schema_encoding: c.schema_encoding.clone(),
                message_encoding: c.message_encoding_name.clone(),
                decodable: MessageKind::from_schema_name(&c.schema_name).is_some(),
                role: role.and_then(|r| r.role),
                role_source: role.and_then(|r| r.source),
                primary: role.is_some_and(|r| r.primary),
                count,
                first_ns: first,
                last_ns: last,
                rate_hz,
                decode_errors: bad,
            });
        }
        let start_ns = per.values().filter_map(|v| v.1).min();
        let end_ns = per.values().filter_map(|v| v.2).max();
        let duration_s = match (start_ns, end_ns) {
            (Some(a), Some(b)) => (b - a) as f64 * 1e-9,
            _ => 0.0,
        };
        let complete = errors.is_empty();
        Self {
            file: recording.path().display().to_string(),
            format: recording.format(),
            message_encodings: encodings,
            indexed: catalog.indexed,
            message_count: per.values().map(|v| v.0).sum(),
            start_ns,
            end_ns,
            duration_s,
            topics,
            role_notes: roles.notes.clone(),
            errors: errors.iter().map(ToString::to_string).collect(),
            complete,
            read_until_ns: last,
            checked: check,
        }
    }

    /// The human-readable form.
    pub fn to_text(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let format = match self.format {
            Format::Mcap => "MCAP",
            Format::Bag => "ROS 1 bag v2.0",
        };
        let _ = writeln!(s, "file:      {}", self.file);
        let _ = writeln!(
            s,
            "format:    {format} ({}), {}",
            self.message_encodings.join(", "),
            if self.indexed {
                "indexed"
            } else {
                "scanned (no usable index)"
            }
        );
        let _ = writeln!(s, "messages:  {}", self.message_count);
        if let (Some(a), Some(b)) = (self.start_ns, self.end_ns) {
            let t = |ns: u64| crate::types::Time::from_log_time(ns);
            let _ = writeln!(
                s,
                "time:      {} .. {} ({:.3} s)",
                t(a),
                t(b),
                self.duration_s
            );
        }
        let width = self
            .topics
            .iter()
            .map(|t| t.topic.len())
            .max()
            .unwrap_or(5)
            .max(5);
        let type_width = self
            .topics
            .iter()
            .map(|t| t.type_name.len())
            .max()
            .unwrap_or(4)
            .max(4);
        let _ = writeln!(
            s,
            "\n{:width$}  {:type_width$}  {:>16}  {:>8}  {:>9}",
            "topic", "type", "role", "count", "rate"
        );
        for t in &self.topics {
            let role = match (t.role, t.primary) {
                (Some(r), true) => r.to_string(),
                (Some(r), false) => format!("({r})"),
                (None, _) if !t.decodable => "-".to_string(),
                (None, _) => "none".to_string(),
            };
            let rate = t
                .rate_hz
                .map_or_else(|| "-".to_string(), |r| format!("{r:.2} Hz"));
            let _ = writeln!(
                s,
                "{:width$}  {:type_width$}  {role:>16}  {:>8}  {rate:>9}",
                t.topic, t.type_name, t.count
            );
            if t.decode_errors > 0 {
                let _ = writeln!(
                    s,
                    "{:width$}  {} messages do not decode",
                    "", t.decode_errors
                );
            }
        }
        for note in &self.role_notes {
            let _ = writeln!(s, "note: {note}");
        }
        for e in &self.errors {
            let _ = writeln!(s, "error: {e}");
        }
        if !self.complete {
            let until = self.read_until_ns.map_or_else(
                || "before the first message".to_string(),
                |t| format!("up to log time {}", crate::types::Time::from_log_time(t)),
            );
            let _ = writeln!(s, "read {} messages, {until}", self.message_count);
        }
        s
    }
}
