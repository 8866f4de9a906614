//! The live link's sockets: the robot's server and the workstation's client of the Foxglove
//! WebSocket protocol, on sync `tungstenite` with threads at this edge.
//!
//! The protocol itself (messages, frames, handshake rules, the operator command) is the core's
//! pure codec, `sitescan_core::link`. Here: [`server::LinkServer`] (accept, per-client threads,
//! bounded outboxes that drop old clouds, never blocking teleop), [`client::LinkClient`]
//! (connect, subscribe by role, decode, operator commands retried until acknowledged, counters,
//! reconnect with backoff) and [`record::LiveRecorder`] (what arrived, into MCAP as it came).
#![allow(dead_code)] // The client's API is for the workstation's panels too, not only `connect`.

pub mod client;
pub mod client_types;
pub mod record;
pub mod server;

pub use client::{ClientOptions, LinkClient, LinkEvent, Payload, SubscribeTo};
pub use client_types::{LinkMessage, LinkState, LinkStats};
pub use server::{LinkServer, ServerConfig, ServerEvent};
