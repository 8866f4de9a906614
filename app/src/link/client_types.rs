//! What the live-link client hands its user: options, events, decoded messages and counters.
//!
//! Owns the plain data types of [`super::client::LinkClient`]'s API (no sockets, no threads), so
//! that a UI panel reads them without reading the connection code.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use sitescan_core::io::{Message as RosMessage, Role};
use sitescan_core::link::{OperatorAck, ServerChannel, ServerInfo};
use sitescan_core::types::Time;

/// Which channels to subscribe to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SubscribeTo {
    /// Topics with a role (`io::roles`, ground truth excluded) and sitescan's own `/sitescan/*`
    /// topics (mission state, acknowledgements).
    Roles,
    /// Every channel the server advertises.
    All,
}

#[derive(Debug, Clone)]
pub struct ClientOptions {
    /// Sent as `Authorization: Bearer` on the upgrade.
    pub token: Option<String>,
    pub subscribe: SubscribeTo,
    /// Messages the caller may leave unread before new ones are dropped.
    pub event_capacity: usize,
    /// An operator command not acknowledged after this long is sent again.
    pub retry_after: Duration,
    /// First and longest wait between reconnection attempts (doubling in between).
    pub backoff_min: Duration,
    pub backoff_max: Duration,
    /// Record every message that arrives, as it came, into this MCAP.
    pub record: Option<PathBuf>,
}

impl Default for ClientOptions {
    fn default() -> Self {
        Self {
            token: None,
            subscribe: SubscribeTo::Roles,
            // About 10 s of a 200 Hz IMU plus clouds: a UI frame hitch never loses data.
            event_capacity: 4096,
            // Well above a loopback or Wi-Fi round trip; short enough to feel responsive.
            retry_after: Duration::from_secs(1),
            backoff_min: Duration::from_millis(250),
            // A robot restarting takes seconds; don't wait much longer than that to see it back.
            backoff_max: Duration::from_secs(4),
            record: None,
        }
    }
}

/// A decoded payload.
#[derive(Debug, Clone, PartialEq)]
pub enum Payload {
    Ros(RosMessage),
    Json(serde_json::Value),
    /// A type or encoding sitescan does not decode (carried, counted).
    Undecoded,
}

/// One message that arrived.
#[derive(Debug, Clone)]
pub struct LinkMessage {
    pub topic: Arc<str>,
    pub schema_name: Arc<str>,
    pub role: Option<Role>,
    pub log_time: Time,
    pub received: Instant,
    /// Wall-clock receive time minus log time, ms, when the server stamps with the wall clock
    /// (within a minute of ours: sitescan's robot and foxglove_bridge do, a replayed file not).
    pub latency_ms: Option<f64>,
    pub payload: Payload,
}

/// What the client tells its user.
#[derive(Debug, Clone)]
pub enum LinkEvent {
    Connected {
        server: ServerInfo,
        subprotocol: String,
    },
    /// The link went down; the client is reconnecting (everything received stays the caller's).
    Disconnected {
        reason: String,
    },
    /// The server's channels changed (all of them now known, and which are subscribed).
    Channels {
        channels: Vec<ServerChannel>,
        subscribed: Vec<String>,
    },
    Message(LinkMessage),
    /// The robot answered an operator command; `round_trip` from its first sending.
    Ack {
        ack: OperatorAck,
        round_trip: Duration,
    },
    /// A `status` message of the server.
    Status {
        level: u8,
        message: String,
    },
}

/// Where the link stands.
#[derive(Debug, Clone, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LinkState {
    #[default]
    Connecting,
    Connected,
    Down,
}

/// Per topic counters.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct TopicStats {
    pub schema_name: String,
    pub count: u64,
    pub bytes: u64,
    pub decode_errors: u64,
    pub first_received_s: Option<f64>,
    pub last_received_s: Option<f64>,
}

/// The link's counters, read with [`LinkClient::stats`].
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct LinkStats {
    pub state: LinkState,
    pub server_name: Option<String>,
    pub subprotocol: Option<String>,
    pub last_error: Option<String>,
    pub connects: u64,
    pub topics: BTreeMap<String, TopicStats>,
    /// Messages the caller did not read in time (events channel full).
    pub dropped: u64,
    /// Frames that did not parse or decode (skipped).
    pub malformed: u64,
    /// Wall-clock receive time minus log time of the latest message, ms, when the server stamps
    /// messages with the wall clock (within a minute of ours); else None.
    pub latency_ms: Option<f64>,
    /// Round trip of the latest acknowledged operator command, ms.
    pub ack_round_trip_ms: Option<f64>,
    /// Operator commands sent and not yet acknowledged, by id.
    pub pending: Vec<String>,
    pub acked: u64,
    pub retries: u64,
    /// The MCAP being recorded, if any.
    pub recording: Option<String>,
    /// Seconds since the client started, for the per-topic times.
    pub elapsed_s: f64,
}
