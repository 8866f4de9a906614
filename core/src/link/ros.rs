//! ROS 2 payloads the link itself reads and writes, and channel descriptions of sitescan topics.
//!
//! Owns `geometry_msgs/msg/Twist` (teleop on `/cmd_vel`: CDR as ROS 2 sends it, ROS 1 and JSON
//! as other clients may), `std_msgs/msg/String` (a JSON command sent by a ROS tool), and the
//! [`ServerChannel`] of a topic: ROS 2 CDR with the same `ros2msg` schema text that sitescan's
//! MCAP writer embeds (`io::ros2msg`), or JSON with a JSON schema. Every other message type is
//! encoded and decoded by `io` (`io::encode`, `io::decode`).

use nalgebra::Vector3;

use super::protocol::ServerChannel;
use crate::io::wire::{WireError, WireReader, WireWriter};
use crate::io::{MessageKind, ros2msg};
use crate::types::Twist;

pub const CMD_VEL_TOPIC: &str = "/cmd_vel";
pub const TWIST_SCHEMA_NAME: &str = "geometry_msgs/msg/Twist";
pub const STRING_SCHEMA_NAME: &str = "std_msgs/msg/String";

/// The `ros2msg` text of `geometry_msgs/msg/Twist`.
pub const TWIST_ROS2MSG: &str = "geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n================================================================================\nMSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n";

/// A channel of ROS 2 CDR messages of `kind`, with its `ros2msg` schema.
pub fn ros2_channel(id: u64, topic: &str, kind: MessageKind) -> ServerChannel {
    ServerChannel {
        id,
        topic: topic.into(),
        encoding: "cdr".into(),
        schema_name: kind.ros2_name(),
        schema: ros2msg(kind),
        schema_encoding: Some("ros2msg".into()),
    }
}

/// A channel of JSON messages with a JSON schema.
pub fn json_channel(id: u64, topic: &str, schema_name: &str, json_schema: &str) -> ServerChannel {
    ServerChannel {
        id,
        topic: topic.into(),
        encoding: "json".into(),
        schema_name: schema_name.into(),
        schema: json_schema.into(),
        schema_encoding: Some("jsonschema".into()),
    }
}

/// `geometry_msgs/msg/Twist` as ROS 2 CDR (little-endian).
pub fn encode_twist_cdr(t: &Twist) -> Vec<u8> {
    let mut w = WireWriter::cdr();
    w.f64s(t.linear_mps.as_slice());
    w.f64s(t.angular_radps.as_slice());
    w.finish()
}

/// A twist in the message encoding a client declared: `cdr`, `ros1` or `json`
/// (`{"linear": {"x", "y", "z"}, "angular": {...}}`). Non-finite values are refused.
pub fn decode_twist(encoding: &str, data: &[u8]) -> Result<Twist, WireError> {
    let twist = match encoding {
        "cdr" | "ros1" => {
            let mut r = if encoding == "cdr" {
                WireReader::cdr(data)?
            } else {
                WireReader::ros1(data)
            };
            let linear = r.f64_array::<3>()?;
            let angular = r.f64_array::<3>()?;
            Twist {
                linear_mps: Vector3::from(linear),
                angular_radps: Vector3::from(angular),
            }
        }
        "json" => {
            let v: serde_json::Value = serde_json::from_slice(data).map_err(|e| WireError {
                offset: 0,
                detail: format!("twist JSON: {e}"),
            })?;
            let vec3 = |name: &str| -> Vector3<f64> {
                let part = &v[name];
                Vector3::new(
                    part["x"].as_f64().unwrap_or(0.0),
                    part["y"].as_f64().unwrap_or(0.0),
                    part["z"].as_f64().unwrap_or(0.0),
                )
            };
            Twist {
                linear_mps: vec3("linear"),
                angular_radps: vec3("angular"),
            }
        }
        other => {
            return Err(WireError {
                offset: 0,
                detail: format!("twist in encoding `{other}` (cdr, ros1 or json expected)"),
            });
        }
    };
    let finite = twist.linear_mps.iter().all(|v| v.is_finite())
        && twist.angular_radps.iter().all(|v| v.is_finite());
    if !finite {
        return Err(WireError {
            offset: 0,
            detail: "twist has a non-finite value".into(),
        });
    }
    Ok(twist)
}

/// `std_msgs/msg/String` as ROS 2 CDR.
pub fn encode_string_cdr(text: &str) -> Vec<u8> {
    let mut w = WireWriter::cdr();
    w.string(text);
    w.finish()
}

/// The text of a `std_msgs/msg/String` in CDR.
pub fn decode_string_cdr(data: &[u8]) -> Result<String, WireError> {
    WireReader::cdr(data)?.string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn twist_cdr_round_trips_and_has_the_ros2_layout() {
        let t = Twist::planar(0.5, -0.1, 0.3);
        let bytes = encode_twist_cdr(&t);
        // 4-byte encapsulation header, then six f64 (8-byte aligned after the header).
        assert_eq!(bytes.len(), 4 + 48);
        assert_eq!(&bytes[..4], &[0, 1, 0, 0]);
        assert_eq!(decode_twist("cdr", &bytes).unwrap(), t);
    }

    #[test]
    fn twist_from_json_and_bad_twists() {
        let t = decode_twist(
            "json",
            br#"{"linear":{"x":1.0,"y":0,"z":0},"angular":{"x":0,"y":0,"z":-0.5}}"#,
        )
        .unwrap();
        assert_eq!(t, Twist::planar(1.0, 0.0, -0.5));
        assert!(decode_twist("cdr", &[0, 1, 0, 0, 1, 2]).is_err());
        assert!(decode_twist("protobuf", b"").is_err());
        let mut nan = Twist::planar(0.0, 0.0, 0.0);
        nan.linear_mps.x = f64::NAN;
        assert!(decode_twist("cdr", &encode_twist_cdr(&nan)).is_err());
    }

    #[test]
    fn string_round_trips() {
        let b = encode_string_cdr(r#"{"id":"1","command":"stop"}"#);
        assert_eq!(
            decode_string_cdr(&b).unwrap(),
            r#"{"id":"1","command":"stop"}"#
        );
    }

    #[test]
    fn ros2_channels_carry_the_mcap_writers_schema() {
        let c = ros2_channel(3, "/imu/data", MessageKind::Imu);
        assert_eq!(c.schema_name, "sensor_msgs/msg/Imu");
        assert_eq!(c.encoding, "cdr");
        assert_eq!(c.schema, ros2msg(MessageKind::Imu));
        assert!(c.schema.contains("MSG: geometry_msgs/Quaternion"));
    }
}
