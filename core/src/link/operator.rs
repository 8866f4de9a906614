//! The operator command and its acknowledgement as they travel (`docs/operator-protocol.md`).
//!
//! Owns the wire JSON of a command, `{"id", "command", "scaffold"?, "goal"?: {"x", "y", "yaw"}}`
//! on `/sitescan/operator`, and of its answer, `{"id", "accepted", "reason"?}` on
//! `/sitescan/operator_ack`, their JSON schemas, and the mapping to and from the mission's
//! [`OperatorCommand`]. Teleop is not an operator command on the wire: it has its own channel
//! (`/cmd_vel`, [`super::ros`]) so that it never waits behind anything.

use serde::{Deserialize, Serialize};

use crate::mission::{Action, OperatorCommand};

pub const OPERATOR_TOPIC: &str = "/sitescan/operator";
pub const OPERATOR_ACK_TOPIC: &str = "/sitescan/operator_ack";
pub const OPERATOR_SCHEMA_NAME: &str = "sitescan/OperatorCommand";
pub const OPERATOR_ACK_SCHEMA_NAME: &str = "sitescan/OperatorAck";

/// JSON schema of the command (schema encoding `jsonschema`).
pub const OPERATOR_JSON_SCHEMA: &str = r#"{"type":"object","required":["id","command"],"properties":{"id":{"type":"string"},"command":{"enum":["approve","reject","replan","set_goal","clear_goal","pause","resume","stop"]},"scaffold":{"type":"integer","minimum":0},"goal":{"type":"object","required":["x","y"],"properties":{"x":{"type":"number"},"y":{"type":"number"},"yaw":{"type":"number"}}}}}"#;

/// JSON schema of the acknowledgement.
pub const OPERATOR_ACK_JSON_SCHEMA: &str = r#"{"type":"object","required":["id","accepted"],"properties":{"id":{"type":"string"},"accepted":{"type":"boolean"},"reason":{"type":"string"}}}"#;

/// A command that could not be read; `id` is set when the command had one, so that it can
/// still be answered (refused, with `reason`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OperatorError {
    pub id: Option<String>,
    pub reason: String,
}

impl std::fmt::Display for OperatorError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.id {
            Some(id) => write!(f, "operator command {id:?}: {}", self.reason),
            None => write!(f, "operator command: {}", self.reason),
        }
    }
}

impl std::error::Error for OperatorError {}

/// A goal in the map frame: metres and radians.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WireGoal {
    pub x: f64,
    pub y: f64,
    #[serde(default)]
    pub yaw: f64,
}

/// The command as it travels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WireCommand {
    pub id: String,
    pub command: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scaffold: Option<u32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal: Option<WireGoal>,
}

impl WireCommand {
    /// The wire form of a mission command; `Teleop` has none (it goes on `/cmd_vel`).
    pub fn from_command(c: &OperatorCommand) -> Result<Self, OperatorError> {
        let (command, scaffold, goal) = match &c.action {
            Action::Approve { scaffold } => ("approve", Some(*scaffold), None),
            Action::Reject { scaffold } => ("reject", Some(*scaffold), None),
            Action::Replan => ("replan", None, None),
            Action::SetGoal { x_m, y_m, yaw_rad } => (
                "set_goal",
                None,
                Some(WireGoal {
                    x: *x_m,
                    y: *y_m,
                    yaw: *yaw_rad,
                }),
            ),
            Action::ClearGoal => ("clear_goal", None, None),
            Action::Pause => ("pause", None, None),
            Action::Resume => ("resume", None, None),
            Action::EmergencyStop => ("stop", None, None),
            Action::Teleop { .. } => {
                return Err(OperatorError {
                    id: Some(c.id.clone()),
                    reason: "teleop travels on /cmd_vel as geometry_msgs/msg/Twist, not as an operator command".into(),
                });
            }
        };
        Ok(WireCommand {
            id: c.id.clone(),
            command: command.into(),
            scaffold,
            goal,
        })
    }

    /// The mission command this wire command asks for.
    pub fn to_command(&self) -> Result<OperatorCommand, OperatorError> {
        let fail = |reason: String| OperatorError {
            id: Some(self.id.clone()),
            reason,
        };
        let scaffold = || {
            self.scaffold
                .ok_or_else(|| fail(format!("`{}` needs a `scaffold` id", self.command)))
        };
        let action = match self.command.as_str() {
            "approve" => Action::Approve {
                scaffold: scaffold()?,
            },
            "reject" => Action::Reject {
                scaffold: scaffold()?,
            },
            "replan" => Action::Replan,
            "set_goal" => {
                let g = self
                    .goal
                    .ok_or_else(|| fail("`set_goal` needs a `goal` {x, y, yaw}".into()))?;
                if !(g.x.is_finite() && g.y.is_finite() && g.yaw.is_finite()) {
                    return Err(fail("`goal` has a non-finite value".into()));
                }
                Action::SetGoal {
                    x_m: g.x,
                    y_m: g.y,
                    yaw_rad: g.yaw,
                }
            }
            "clear_goal" => Action::ClearGoal,
            "pause" => Action::Pause,
            "resume" => Action::Resume,
            "stop" => Action::EmergencyStop,
            other => {
                return Err(fail(format!(
                    "unknown command `{other}` (approve, reject, replan, set_goal, clear_goal, pause, resume, stop)"
                )));
            }
        };
        Ok(OperatorCommand::new(self.id.clone(), action))
    }
}

/// Reads a command from its JSON bytes.
pub fn parse_command(json: &[u8]) -> Result<OperatorCommand, OperatorError> {
    let value: serde_json::Value = serde_json::from_slice(json).map_err(|e| OperatorError {
        id: None,
        reason: format!("not JSON: {e}"),
    })?;
    let id = value.get("id").and_then(|v| v.as_str()).map(String::from);
    let wire = WireCommand::deserialize(&value).map_err(|e| OperatorError {
        id: id.clone(),
        reason: e.to_string(),
    })?;
    if wire.id.is_empty() {
        return Err(OperatorError {
            id: None,
            reason: "`id` is empty".into(),
        });
    }
    wire.to_command()
}

/// The JSON text of a command.
pub fn encode_command(c: &OperatorCommand) -> Result<String, OperatorError> {
    let wire = WireCommand::from_command(c)?;
    serde_json::to_string(&wire).map_err(|e| OperatorError {
        id: Some(c.id.clone()),
        reason: e.to_string(),
    })
}

/// The robot's answer to one command.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct OperatorAck {
    pub id: String,
    pub accepted: bool,
    /// Why not, when refused (absent when accepted).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub reason: String,
}

impl OperatorAck {
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).unwrap_or_else(|_| {
            // A struct of two strings and a bool always serializes; keep a sane fallback anyway.
            format!("{{\"id\":{:?},\"accepted\":{}}}", self.id, self.accepted)
        })
    }

    pub fn parse(json: &[u8]) -> Result<Self, OperatorError> {
        serde_json::from_slice(json).map_err(|e| OperatorError {
            id: None,
            reason: format!("acknowledgement: {e}"),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_wire_command_maps_to_its_action_and_back() {
        let cases = [
            (
                r#"{"id":"a","command":"approve","scaffold":3}"#,
                Action::Approve { scaffold: 3 },
            ),
            (
                r#"{"id":"a","command":"reject","scaffold":4}"#,
                Action::Reject { scaffold: 4 },
            ),
            (r#"{"id":"a","command":"replan"}"#, Action::Replan),
            (
                r#"{"id":"a","command":"set_goal","goal":{"x":1.5,"y":-2.0,"yaw":0.25}}"#,
                Action::SetGoal {
                    x_m: 1.5,
                    y_m: -2.0,
                    yaw_rad: 0.25,
                },
            ),
            (r#"{"id":"a","command":"clear_goal"}"#, Action::ClearGoal),
            (r#"{"id":"a","command":"pause"}"#, Action::Pause),
            (r#"{"id":"a","command":"resume"}"#, Action::Resume),
            (r#"{"id":"a","command":"stop"}"#, Action::EmergencyStop),
        ];
        for (json, action) in cases {
            let c = parse_command(json.as_bytes()).unwrap();
            assert_eq!(c, OperatorCommand::new("a", action), "{json}");
            let text = encode_command(&c).unwrap();
            assert_eq!(parse_command(text.as_bytes()).unwrap(), c, "{text}");
        }
    }

    #[test]
    fn bad_commands_are_refused_with_their_id_when_they_have_one() {
        let e = parse_command(br#"{"id":"x1","command":"approve"}"#).unwrap_err();
        assert_eq!(e.id.as_deref(), Some("x1"));
        assert!(e.reason.contains("scaffold"), "{e}");
        let e = parse_command(br#"{"id":"x2","command":"dance"}"#).unwrap_err();
        assert_eq!(e.id.as_deref(), Some("x2"));
        assert!(e.reason.contains("dance"), "{e}");
        let e = parse_command(br#"{"id":"x3","command":"set_goal"}"#).unwrap_err();
        assert!(e.reason.contains("goal"), "{e}");
        let e =
            parse_command(br#"{"id":"x4","command":"approve","scaffold":"three"}"#).unwrap_err();
        assert_eq!(e.id.as_deref(), Some("x4"));
        assert_eq!(parse_command(b"{oops").unwrap_err().id, None);
        assert_eq!(
            parse_command(br#"{"command":"stop"}"#).unwrap_err().id,
            None
        );
        let teleop = OperatorCommand::new(
            "t",
            Action::Teleop {
                twist: crate::types::Twist::planar(0.1, 0.0, 0.0),
            },
        );
        assert!(encode_command(&teleop).is_err());
    }

    #[test]
    fn ack_omits_the_reason_when_accepted() {
        let ok = OperatorAck {
            id: "a".into(),
            accepted: true,
            reason: String::new(),
        };
        assert_eq!(ok.to_json(), r#"{"id":"a","accepted":true}"#);
        let no = OperatorAck {
            id: "b".into(),
            accepted: false,
            reason: "no scaffold 9".into(),
        };
        assert_eq!(OperatorAck::parse(no.to_json().as_bytes()).unwrap(), no);
        assert_eq!(
            OperatorAck::parse(br#"{"id":"a","accepted":true}"#).unwrap(),
            ok
        );
    }
}
