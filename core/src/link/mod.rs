//! The live link's protocol: the Foxglove WebSocket protocol (`foxglove.websocket.v1`, and the
//! same wire format under the SDK's name `foxglove.sdk.v1`), plus sitescan's operator channel.
//!
//! Owns the pure codec, no sockets and no threads (those are the app's edge, `app/src/link`):
//! - [`protocol`]: the JSON control messages (`serverInfo`, `status`, `advertise`,
//!   `unadvertise`, `subscribe`, `unsubscribe`, client `advertise` / `unadvertise`), parsed
//!   leniently (unknown ops and fields are carried, never fatal);
//! - [`frame`]: the binary frames (server message data and time, client message data), with a
//!   decoder that refuses short or unknown frames with a clear error (fuzzed: `fuzz/`);
//! - [`handshake`]: subprotocol negotiation, the bearer-token check of the upgrade request, and
//!   the rule that a non-loopback listen needs a token;
//! - [`operator`]: the operator command JSON and its acknowledgement
//!   (`docs/operator-protocol.md`), mapped to and from [`crate::mission::OperatorCommand`];
//! - [`ros`]: the ROS 2 CDR payloads the link itself reads or writes (`geometry_msgs/msg/Twist`
//!   for teleop, `std_msgs/msg/String`) and the channel descriptions of sitescan's topics, with
//!   the same `ros2msg` schema texts the MCAP writer embeds;
//! - [`topics`]: the names of a sitescan robot's own topics.
//!
//! It knows neither the mission nor the simulator: the robot edge (`sitescan robot`) decides
//! what to publish and what a command does; only the operator command's wire form maps onto the
//! mission's command type, so that both sides agree on it.

pub mod frame;
pub mod handshake;
pub mod operator;
pub mod protocol;
pub mod ros;
pub mod topics;

pub use frame::{ClientBinary, FrameError, ServerBinary};
pub use handshake::{AuthError, SUBPROTOCOLS, check_listen, check_token, choose_subprotocol};
pub use operator::{OperatorAck, OperatorError, WireCommand};
pub use protocol::{
    Capability, ClientChannel, ClientMessage, ProtocolError, ServerChannel, ServerInfo,
    ServerMessage, Subscription,
};
