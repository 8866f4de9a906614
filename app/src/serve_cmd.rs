//! `sitescan serve FILE`: a recording (MCAP or ROS 1 bag) served over the live link at its
//! recorded pace, the way `mcap-play` serves one and foxglove_bridge serves a robot: every
//! channel with its own encoding and schema, log times moved to the wall clock of sending (so
//! a client's latency is what the link adds), optionally looping. Point clouds and images are
//! bulk channels: a slow client gets the newest frames, never a growing queue.
//!
//! A recording has no robot to drive, so a twist on `/cmd_vel` is answered at once on
//! `/sitescan/mission/robot_command` with the velocity command it would have become: a client's
//! teleop round trip through this server is the link's share of the robot's round trip.
//!
//! Owns the pacing loop and the answer to teleop; the server is `crate::link::server`.

use std::collections::HashSet;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::Context;
use serde_json::json;
use sitescan_core::io::Recording;
use sitescan_core::link::ServerChannel;
use sitescan_core::link::ros::{CMD_VEL_TOPIC, decode_twist, json_channel};
use sitescan_core::link::topics::ROBOT_COMMAND_TOPIC;
use sitescan_core::types::RobotCommand;

use crate::link::{LinkServer, ServerConfig, ServerEvent};

pub struct ServeArgs {
    pub path: PathBuf,
    pub listen: SocketAddr,
    pub token: Option<String>,
    /// Start again from the beginning at the end of the file.
    pub repeat: bool,
    /// Recorded seconds per wall-clock second.
    pub rate: f64,
    /// Stop after this many wall-clock seconds (default: at the end of the file).
    pub duration_s: Option<f64>,
}

fn wall_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

/// Schema names of the channels whose frames a slow client may miss (the newest is kept).
fn is_bulk(schema_name: &str) -> bool {
    ["PointCloud2", "Image", "CompressedImage"]
        .iter()
        .any(|t| schema_name.ends_with(t))
}

/// Counters of one run, for the last line.
#[derive(Debug, Default)]
struct Served {
    messages: u64,
    passes: u64,
    twists: u64,
    unreadable: u64,
}

pub fn run(args: &ServeArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.rate.is_finite() && args.rate > 0.0,
        "--rate must be a positive number, not {}",
        args.rate
    );
    sitescan_core::link::check_listen(args.listen, args.token.as_deref())?;
    let recording = Recording::open(&args.path)?;
    let catalog = recording.catalog();
    let mut channels: Vec<ServerChannel> = catalog
        .channels
        .iter()
        .map(|c| ServerChannel {
            id: u64::from(c.id),
            topic: c.topic.clone(),
            encoding: c.message_encoding_name.clone(),
            schema_name: c.schema_name.clone(),
            schema: c.schema.to_string(),
            schema_encoding: (!c.schema_encoding.is_empty()).then(|| c.schema_encoding.clone()),
        })
        .collect();
    let bulk_channels: HashSet<u64> = channels
        .iter()
        .filter(|c| is_bulk(&c.schema_name))
        .map(|c| c.id)
        .collect();
    // The teleop answer's channel, after the file's own (unless the file has that topic).
    let answer_channel = match channels.iter().find(|c| c.topic == ROBOT_COMMAND_TOPIC) {
        Some(c) => c.id,
        None => {
            let id = channels.iter().map(|c| c.id).max().unwrap_or(0) + 1;
            channels.push(json_channel(
                id,
                ROBOT_COMMAND_TOPIC,
                "sitescan/RobotCommand",
                r#"{"type":"object"}"#,
            ));
            id
        }
    };
    let config = ServerConfig {
        listen: args.listen,
        token: args.token.clone(),
        name: format!("sitescan serve {}", args.path.display()),
        bulk_channels,
    };
    let (server, events) = LinkServer::start(config, channels)?;
    // Tests and scripts read the address from this line (port 0 picks a free one).
    println!("sitescan serve: listening on ws://{}", server.local_addr());

    let started = Instant::now();
    let end = args
        .duration_s
        .map(|s| started + Duration::from_secs_f64(s.max(0.0)));
    let mut served = Served::default();
    let answer = |events: &Receiver<ServerEvent>, until: Instant, served: &mut Served| {
        loop {
            let wait = until.saturating_duration_since(Instant::now());
            let Ok(event) = events.recv_timeout(wait) else {
                return;
            };
            match event {
                ServerEvent::Published {
                    topic,
                    encoding,
                    payload,
                    ..
                } if topic == CMD_VEL_TOPIC => match decode_twist(&encoding, &payload) {
                    Ok(twist) => {
                        served.twists += 1;
                        let command = json!({"command": RobotCommand::Velocity(twist)});
                        server.publish(answer_channel, wall_ns(), command.to_string().as_bytes());
                    }
                    Err(e) => eprintln!("sitescan serve: skipped a twist: {e}"),
                },
                ServerEvent::Connected { client, peer, .. } => {
                    eprintln!("sitescan serve: client {client} connected from {peer}")
                }
                ServerEvent::Disconnected { client, reason } => {
                    eprintln!("sitescan serve: client {client} disconnected: {reason}")
                }
                ServerEvent::Refused { peer, reason } => {
                    eprintln!("sitescan serve: refused {peer}: {reason}")
                }
                ServerEvent::Malformed { client, detail } => {
                    eprintln!("sitescan serve: skipped from client {client}: {detail}")
                }
                ServerEvent::Published { .. } => {}
            }
        }
    };
    // Like `mcap-play`, playing starts with the first client's subscriptions, so that a
    // client sees the file from its beginning.
    eprintln!("sitescan serve: waiting for a client to subscribe");
    let subscribable: Vec<u64> = catalog.channels.iter().map(|c| u64::from(c.id)).collect();
    while !subscribable.iter().any(|&c| server.has_subscribers(c)) {
        if end.is_some_and(|end| Instant::now() >= end) {
            return Ok(());
        }
        answer(
            &events,
            Instant::now() + Duration::from_millis(10),
            &mut served,
        );
    }
    // The rest of a client's subscriptions may come in the next frames.
    answer(
        &events,
        Instant::now() + Duration::from_millis(100),
        &mut served,
    );
    'passes: loop {
        let pass_started = Instant::now();
        let mut first_ns = None;
        for raw in recording.raw_messages() {
            let raw = match raw {
                Ok(raw) => raw,
                Err(e) => {
                    // A damaged block is skipped; what is readable is still served.
                    served.unreadable += 1;
                    eprintln!("sitescan serve: {e}");
                    continue;
                }
            };
            let first = *first_ns.get_or_insert(raw.log_time_ns);
            let offset_s = raw.log_time_ns.saturating_sub(first) as f64 * 1e-9 / args.rate;
            let mut due = pass_started + Duration::from_secs_f64(offset_s);
            if let Some(end) = end {
                due = due.min(end);
            }
            answer(&events, due, &mut served);
            if end.is_some_and(|end| Instant::now() >= end) {
                break 'passes;
            }
            if server.has_subscribers(u64::from(raw.channel_id)) {
                server.publish(u64::from(raw.channel_id), wall_ns(), &raw.data);
            }
            served.messages += 1;
        }
        served.passes += 1;
        if !args.repeat || first_ns.is_none() {
            break;
        }
    }
    // Let the last frames go out before the server stops.
    answer(
        &events,
        Instant::now() + Duration::from_millis(200),
        &mut served,
    );
    let stats = server.stats();
    eprintln!(
        "sitescan serve: {} messages in {} pass(es) over {:.1} s, {} twists answered, {} frames dropped for slow clients, {} unreadable blocks skipped",
        served.messages,
        served.passes,
        started.elapsed().as_secs_f64(),
        served.twists,
        stats.dropped,
        served.unreadable
    );
    if served.messages == 0 {
        return Err(anyhow::anyhow!(
            "{} has no messages to serve",
            args.path.display()
        ))
        .context("sitescan serve");
    }
    Ok(())
}
