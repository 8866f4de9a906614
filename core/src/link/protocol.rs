//! The JSON control messages of the Foxglove WebSocket protocol (text frames with an `op`).
//!
//! Owns [`ServerMessage`] (what a server sends: `serverInfo`, `status`, `removeStatus`,
//! `advertise`, `unadvertise`) and [`ClientMessage`] (what a client sends: `subscribe`,
//! `unsubscribe`, and with `clientPublish` its own `advertise` / `unadvertise`). Parsing is
//! lenient the way the protocol asks: unknown fields are ignored and an unknown `op` (parameters,
//! services, connection graph, assets) comes back as `Other`, so that a newer peer never breaks
//! the link. Binary frames are [`super::frame`].

use serde::{Deserialize, Serialize};

/// Why a text frame is not a control message we can use.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ProtocolError {
    #[error("control message is not a JSON object: {0}")]
    NotJson(String),
    #[error("control message has no string `op` field")]
    NoOp,
    #[error("`{op}` message is malformed: {detail}")]
    Malformed { op: String, detail: String },
}

/// Server capabilities (the ones sitescan knows by name; others are kept as text).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Capability {
    ClientPublish,
    Parameters,
    ParametersSubscribe,
    Time,
    Services,
    ConnectionGraph,
    Assets,
}

impl Capability {
    pub fn as_str(self) -> &'static str {
        match self {
            Capability::ClientPublish => "clientPublish",
            Capability::Parameters => "parameters",
            Capability::ParametersSubscribe => "parametersSubscribe",
            Capability::Time => "time",
            Capability::Services => "services",
            Capability::ConnectionGraph => "connectionGraph",
            Capability::Assets => "assets",
        }
    }
}

/// `serverInfo`, always the server's first message.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "camelCase")]
pub struct ServerInfo {
    pub name: String,
    #[serde(default)]
    pub capabilities: Vec<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub supported_encodings: Option<Vec<String>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub metadata: Option<std::collections::BTreeMap<String, String>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub session_id: Option<String>,
}

impl ServerInfo {
    pub fn has(&self, capability: Capability) -> bool {
        self.capabilities.iter().any(|c| c == capability.as_str())
    }
}

/// A channel the server advertises.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct ServerChannel {
    pub id: u64,
    pub topic: String,
    /// Message encoding: `cdr`, `ros1`, `json`, `protobuf`, ...
    pub encoding: String,
    pub schema_name: String,
    /// The schema text (`ros2msg` text, JSON schema; base64 for binary schema encodings).
    #[serde(default)]
    pub schema: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub schema_encoding: Option<String>,
}

/// A channel a client advertises for publishing (`clientPublish`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct ClientChannel {
    pub id: u32,
    pub topic: String,
    pub encoding: String,
    #[serde(default)]
    pub schema_name: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub schema: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub schema_encoding: Option<String>,
}

/// One subscription: the client's id for it and the server's channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Subscription {
    pub id: u32,
    pub channel_id: u64,
}

/// What a server sends as text.
#[derive(Debug, Clone, PartialEq)]
pub enum ServerMessage {
    ServerInfo(ServerInfo),
    /// `level` 0 info, 1 warning, 2 error.
    Status {
        level: u8,
        message: String,
        id: Option<String>,
    },
    RemoveStatus {
        status_ids: Vec<String>,
    },
    Advertise {
        channels: Vec<ServerChannel>,
    },
    Unadvertise {
        channel_ids: Vec<u64>,
    },
    /// An op sitescan does not use (parameters, services, graph, assets); carried by name.
    Other {
        op: String,
    },
}

/// What a client sends as text.
#[derive(Debug, Clone, PartialEq)]
pub enum ClientMessage {
    Subscribe { subscriptions: Vec<Subscription> },
    Unsubscribe { subscription_ids: Vec<u32> },
    Advertise { channels: Vec<ClientChannel> },
    Unadvertise { channel_ids: Vec<u32> },
    Other { op: String },
}

fn split_op(text: &str) -> Result<(String, serde_json::Value), ProtocolError> {
    let value: serde_json::Value =
        serde_json::from_str(text).map_err(|e| ProtocolError::NotJson(e.to_string()))?;
    if !value.is_object() {
        return Err(ProtocolError::NotJson("not an object".into()));
    }
    let op = value
        .get("op")
        .and_then(|v| v.as_str())
        .ok_or(ProtocolError::NoOp)?
        .to_string();
    Ok((op, value))
}

fn field<T: serde::de::DeserializeOwned>(
    op: &str,
    value: &serde_json::Value,
    name: &str,
) -> Result<T, ProtocolError> {
    let v = value.get(name).ok_or_else(|| ProtocolError::Malformed {
        op: op.into(),
        detail: format!("no `{name}` field"),
    })?;
    T::deserialize(v).map_err(|e| ProtocolError::Malformed {
        op: op.into(),
        detail: format!("`{name}`: {e}"),
    })
}

fn with_op(op: &str, mut value: serde_json::Value) -> String {
    if let Some(map) = value.as_object_mut() {
        map.insert("op".into(), serde_json::Value::String(op.into()));
    }
    value.to_string()
}

impl ServerMessage {
    pub fn parse(text: &str) -> Result<Self, ProtocolError> {
        let (op, value) = split_op(text)?;
        Ok(match op.as_str() {
            "serverInfo" => {
                ServerMessage::ServerInfo(ServerInfo::deserialize(&value).map_err(|e| {
                    ProtocolError::Malformed {
                        op: op.clone(),
                        detail: e.to_string(),
                    }
                })?)
            }
            "status" => ServerMessage::Status {
                level: field(&op, &value, "level")?,
                message: field(&op, &value, "message")?,
                id: value.get("id").and_then(|v| v.as_str()).map(String::from),
            },
            "removeStatus" => ServerMessage::RemoveStatus {
                status_ids: field(&op, &value, "statusIds")?,
            },
            "advertise" => ServerMessage::Advertise {
                channels: field(&op, &value, "channels")?,
            },
            "unadvertise" => ServerMessage::Unadvertise {
                channel_ids: field(&op, &value, "channelIds")?,
            },
            _ => ServerMessage::Other { op },
        })
    }

    /// The text frame. `Other` has no body to send and gives `{"op": ...}`.
    pub fn to_json(&self) -> String {
        use serde_json::json;
        match self {
            ServerMessage::ServerInfo(info) => with_op(
                "serverInfo",
                serde_json::to_value(info).unwrap_or_else(|_| json!({})),
            ),
            ServerMessage::Status { level, message, id } => {
                let mut v = json!({"level": level, "message": message});
                if let Some(id) = id {
                    v["id"] = json!(id);
                }
                with_op("status", v)
            }
            ServerMessage::RemoveStatus { status_ids } => {
                with_op("removeStatus", json!({"statusIds": status_ids}))
            }
            ServerMessage::Advertise { channels } => {
                with_op("advertise", json!({"channels": channels}))
            }
            ServerMessage::Unadvertise { channel_ids } => {
                with_op("unadvertise", json!({"channelIds": channel_ids}))
            }
            ServerMessage::Other { op } => with_op(op, json!({})),
        }
    }
}

impl ClientMessage {
    pub fn parse(text: &str) -> Result<Self, ProtocolError> {
        let (op, value) = split_op(text)?;
        Ok(match op.as_str() {
            "subscribe" => ClientMessage::Subscribe {
                subscriptions: field(&op, &value, "subscriptions")?,
            },
            "unsubscribe" => ClientMessage::Unsubscribe {
                subscription_ids: field(&op, &value, "subscriptionIds")?,
            },
            "advertise" => ClientMessage::Advertise {
                channels: field(&op, &value, "channels")?,
            },
            "unadvertise" => ClientMessage::Unadvertise {
                channel_ids: field(&op, &value, "channelIds")?,
            },
            _ => ClientMessage::Other { op },
        })
    }

    pub fn to_json(&self) -> String {
        use serde_json::json;
        match self {
            ClientMessage::Subscribe { subscriptions } => {
                with_op("subscribe", json!({"subscriptions": subscriptions}))
            }
            ClientMessage::Unsubscribe { subscription_ids } => {
                with_op("unsubscribe", json!({"subscriptionIds": subscription_ids}))
            }
            ClientMessage::Advertise { channels } => {
                with_op("advertise", json!({"channels": channels}))
            }
            ClientMessage::Unadvertise { channel_ids } => {
                with_op("unadvertise", json!({"channelIds": channel_ids}))
            }
            ClientMessage::Other { op } => with_op(op, json!({})),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn server_info_of_the_spec_parses_with_unknown_fields() {
        let text = r#"{"op":"serverInfo","name":"example server","capabilities":["clientPublish","time"],
            "supportedEncodings":["json"],"metadata":{"key":"value"},"sessionId":"1675789422160","future":1}"#;
        let ServerMessage::ServerInfo(info) = ServerMessage::parse(text).unwrap() else {
            panic!("not serverInfo");
        };
        assert_eq!(info.name, "example server");
        assert!(info.has(Capability::ClientPublish));
        assert!(info.has(Capability::Time));
        assert!(!info.has(Capability::Services));
        assert_eq!(info.session_id.as_deref(), Some("1675789422160"));
    }

    #[test]
    fn advertise_round_trips_with_camel_case_fields() {
        let msg = ServerMessage::Advertise {
            channels: vec![ServerChannel {
                id: 7,
                topic: "/imu/data".into(),
                encoding: "cdr".into(),
                schema_name: "sensor_msgs/msg/Imu".into(),
                schema: "std_msgs/Header header\n".into(),
                schema_encoding: Some("ros2msg".into()),
            }],
        };
        let text = msg.to_json();
        assert!(
            text.contains(r#""schemaName":"sensor_msgs/msg/Imu""#),
            "{text}"
        );
        assert!(text.contains(r#""schemaEncoding":"ros2msg""#), "{text}");
        assert!(text.contains(r#""op":"advertise""#), "{text}");
        assert_eq!(ServerMessage::parse(&text).unwrap(), msg);
    }

    #[test]
    fn client_messages_round_trip() {
        for msg in [
            ClientMessage::Subscribe {
                subscriptions: vec![Subscription {
                    id: 0,
                    channel_id: 3,
                }],
            },
            ClientMessage::Unsubscribe {
                subscription_ids: vec![0, 1],
            },
            ClientMessage::Advertise {
                channels: vec![ClientChannel {
                    id: 2,
                    topic: "/cmd_vel".into(),
                    encoding: "cdr".into(),
                    schema_name: "geometry_msgs/msg/Twist".into(),
                    schema: None,
                    schema_encoding: None,
                }],
            },
            ClientMessage::Unadvertise {
                channel_ids: vec![2],
            },
        ] {
            let text = msg.to_json();
            assert_eq!(ClientMessage::parse(&text).unwrap(), msg, "{text}");
        }
        let text = r#"{"op":"subscribe","subscriptions":[{"id":4,"channelId":9}]}"#;
        assert_eq!(
            ClientMessage::parse(text).unwrap(),
            ClientMessage::Subscribe {
                subscriptions: vec![Subscription {
                    id: 4,
                    channel_id: 9
                }]
            }
        );
    }

    #[test]
    fn unknown_ops_are_carried_and_garbage_is_an_error() {
        assert_eq!(
            ServerMessage::parse(r#"{"op":"parameterValues","parameters":[]}"#).unwrap(),
            ServerMessage::Other {
                op: "parameterValues".into()
            }
        );
        assert_eq!(
            ClientMessage::parse(r#"{"op":"getParameters","parameterNames":[]}"#).unwrap(),
            ClientMessage::Other {
                op: "getParameters".into()
            }
        );
        assert!(matches!(
            ServerMessage::parse("not json"),
            Err(ProtocolError::NotJson(_))
        ));
        assert_eq!(
            ServerMessage::parse(r#"{"name":"x"}"#),
            Err(ProtocolError::NoOp)
        );
        assert!(matches!(
            ClientMessage::parse(r#"{"op":"subscribe","subscriptions":"all"}"#),
            Err(ProtocolError::Malformed { .. })
        ));
    }
}
