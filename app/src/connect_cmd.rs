//! `sitescan connect URL`: the workstation's live link without a window. Connects to a robot
//! (or any Foxglove WebSocket server), subscribes by topic role (`--all`: everything), and
//! prints what arrived: per topic the type, count, rate and bytes, the latency, dropped and
//! malformed counts, reconnections; optionally sends operator commands (`--command`, retried
//! until acknowledged), drives by teleop and measures its round trip (`--teleop-probe`), and
//! records the session to MCAP (`--record`).
//!
//! Owns the command's loop and its report (`--json` keys in the README); the link itself is
//! `crate::link::client`.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use serde::Serialize;
use serde_json::json;
use sitescan_core::link::operator::parse_command;
use sitescan_core::types::Twist;

use crate::link::{ClientOptions, LinkClient, LinkEvent, Payload, SubscribeTo};
use sitescan_core::link::topics::ROBOT_COMMAND_TOPIC;

pub struct ConnectArgs {
    pub url: String,
    pub duration_s: f64,
    pub token: Option<String>,
    pub all: bool,
    pub once: bool,
    pub record: Option<PathBuf>,
    /// Operator commands (wire JSON) to send once connected.
    pub commands: Vec<String>,
    /// Twists to send at 10 Hz, timing each one's round trip to the robot's command topic.
    pub teleop_probe: usize,
    pub json: bool,
}

#[derive(Debug, Serialize)]
struct TopicReport {
    topic: String,
    schema_name: String,
    count: u64,
    rate_hz: Option<f64>,
    bytes: u64,
    decode_errors: u64,
}

#[derive(Debug, Serialize)]
struct AckReport {
    id: String,
    accepted: bool,
    reason: String,
    round_trip_ms: f64,
}

#[derive(Debug, Serialize, Default)]
struct Percentiles {
    n: usize,
    p50: Option<f64>,
    p99: Option<f64>,
    max: Option<f64>,
}

fn percentiles(mut v: Vec<f64>) -> Percentiles {
    v.sort_by(f64::total_cmp);
    let at = |q: f64| {
        v.get(((v.len() as f64 - 1.0) * q).round() as usize)
            .copied()
    };
    Percentiles {
        n: v.len(),
        p50: at(0.5),
        p99: at(0.99),
        max: v.last().copied(),
    }
}

#[derive(Debug, Serialize)]
struct Report {
    url: String,
    server_name: Option<String>,
    subprotocol: Option<String>,
    state: crate::link::client::LinkState,
    connects: u64,
    disconnects: Vec<String>,
    duration_s: f64,
    topics: Vec<TopicReport>,
    advertised: Vec<String>,
    dropped: u64,
    malformed: u64,
    latency_ms: Percentiles,
    /// Messages that arrived more than [`LATE_MS`] after the server sent them.
    late: usize,
    /// This process's resident memory, sampled once a second.
    memory: MemoryReport,
    acks: Vec<AckReport>,
    pending: Vec<String>,
    retries: u64,
    teleop_round_trip_ms: Percentiles,
    statuses: Vec<String>,
    recorded: Option<String>,
}

/// A message later than this behind its sending is counted as late (the bound).
const LATE_MS: f64 = 300.0;

/// Resident memory of this process over the run, in MiB: the first sample after connecting,
/// the sample a tenth into the run (after warm-up), the last, and the largest.
#[derive(Debug, Serialize, Default)]
struct MemoryReport {
    samples: usize,
    first_mib: Option<f64>,
    after_warmup_mib: Option<f64>,
    last_mib: Option<f64>,
    max_mib: Option<f64>,
}

impl MemoryReport {
    fn from_samples(samples: &[f64]) -> MemoryReport {
        MemoryReport {
            samples: samples.len(),
            first_mib: samples.first().copied(),
            after_warmup_mib: samples.get(samples.len() / 10).copied(),
            last_mib: samples.last().copied(),
            max_mib: samples.iter().copied().reduce(f64::max),
        }
    }
}

/// `VmRSS` of `/proc/self/status` in MiB (None where there is no procfs).
fn resident_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

pub fn run(args: &ConnectArgs) -> anyhow::Result<bool> {
    let commands = args
        .commands
        .iter()
        .map(|c| parse_command(c.as_bytes()).map_err(|e| anyhow::anyhow!("--command {c}: {e}")))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let options = ClientOptions {
        token: args.token.clone(),
        subscribe: if args.all {
            SubscribeTo::All
        } else {
            SubscribeTo::Roles
        },
        record: args.record.clone(),
        ..ClientOptions::default()
    };
    let client = LinkClient::connect(&args.url, options);
    let started = Instant::now();
    let end = started + Duration::from_secs_f64(args.duration_s.max(0.0));
    let (mut latencies, mut acks, mut disconnects, mut statuses) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut advertised = Vec::new();
    let mut sent_commands = false;
    // Teleop probe: (forward speed sent, when) and the round trips seen.
    let mut probes: Vec<(f64, Instant)> = Vec::new();
    let mut round_trips = Vec::new();
    let mut next_probe = Instant::now();
    let mut connected = false;
    let mut memory = Vec::new();
    let mut next_memory = Instant::now();
    while Instant::now() < end {
        if connected && Instant::now() >= next_memory {
            next_memory += Duration::from_secs(1);
            memory.extend(resident_mib());
        }
        if connected && probes.len() < args.teleop_probe && Instant::now() >= next_probe {
            // Distinct speeds, so that each answer is matched to its twist.
            let forward = 0.2 + probes.len() as f64 * 1e-4;
            client.send_twist(Twist::planar(forward, 0.0, 0.0));
            probes.push((forward, Instant::now()));
            next_probe += Duration::from_millis(100);
        }
        let wait = end
            .saturating_duration_since(Instant::now())
            .min(Duration::from_millis(20));
        let Ok(event) = client.events().recv_timeout(wait) else {
            continue;
        };
        match event {
            LinkEvent::Connected { .. } => {
                connected = true;
                next_probe = Instant::now();
                if !sent_commands {
                    sent_commands = true;
                    for c in &commands {
                        client.send_operator(c.clone());
                    }
                }
            }
            LinkEvent::Disconnected { reason } => {
                connected = false;
                disconnects.push(reason);
                if args.once {
                    break;
                }
            }
            LinkEvent::Channels { channels, .. } => {
                advertised = channels.iter().map(|c| c.topic.clone()).collect();
                advertised.sort();
                advertised.dedup();
            }
            LinkEvent::Message(m) => {
                if let Some(l) = m.latency_ms {
                    latencies.push(l);
                }
                if &*m.topic == ROBOT_COMMAND_TOPIC
                    && let Payload::Json(v) = &m.payload
                    && let Some(x) = v["command"]["Velocity"]["linear_mps"][0].as_f64()
                    && let Some(&(_, sent)) = probes.iter().find(|(f, _)| (f - x).abs() < 1e-9)
                {
                    round_trips.push(m.received.duration_since(sent).as_secs_f64() * 1e3);
                }
            }
            LinkEvent::Ack { ack, round_trip } => acks.push(AckReport {
                id: ack.id,
                accepted: ack.accepted,
                reason: ack.reason,
                round_trip_ms: round_trip.as_secs_f64() * 1e3,
            }),
            LinkEvent::Status { level, message } => statuses.push(format!("[{level}] {message}")),
        }
    }
    let stats = client.stats();
    client.close();
    let duration_s = started.elapsed().as_secs_f64();
    let topics = stats
        .topics
        .iter()
        .map(|(topic, t)| TopicReport {
            topic: topic.clone(),
            schema_name: t.schema_name.clone(),
            count: t.count,
            rate_hz: match (t.first_received_s, t.last_received_s) {
                (Some(a), Some(b)) if t.count > 1 && b > a => Some((t.count - 1) as f64 / (b - a)),
                _ => None,
            },
            bytes: t.bytes,
            decode_errors: t.decode_errors,
        })
        .collect();
    let late = latencies.iter().filter(|&&l| l > LATE_MS).count();
    let report = Report {
        url: args.url.clone(),
        server_name: stats.server_name.clone(),
        subprotocol: stats.subprotocol.clone(),
        state: stats.state.clone(),
        connects: stats.connects,
        disconnects,
        duration_s,
        topics,
        advertised,
        dropped: stats.dropped,
        malformed: stats.malformed,
        latency_ms: percentiles(latencies),
        late,
        memory: MemoryReport::from_samples(&memory),
        acks,
        pending: stats.pending.clone(),
        retries: stats.retries,
        teleop_round_trip_ms: percentiles(round_trips),
        statuses,
        recorded: args.record.as_ref().map(|p| p.display().to_string()),
    };
    print_report(&report, args);
    Ok(stats.connects > 0)
}

fn print_report(r: &Report, args: &ConnectArgs) {
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(r)
                .unwrap_or_else(|e| json!({"error": e.to_string()}).to_string())
        );
        return;
    }
    println!(
        "{}: {} ({}), {} connection(s) in {:.1} s",
        r.url,
        r.server_name.as_deref().unwrap_or("no server"),
        r.subprotocol.as_deref().unwrap_or("-"),
        r.connects,
        r.duration_s
    );
    for d in &r.disconnects {
        println!("  link down: {d}");
    }
    println!(
        "  {:<44} {:<32} {:>8} {:>8} {:>12}",
        "topic", "type", "count", "Hz", "bytes"
    );
    for t in &r.topics {
        println!(
            "  {:<44} {:<32} {:>8} {:>8} {:>12}",
            t.topic,
            t.schema_name,
            t.count,
            t.rate_hz.map_or("-".into(), |h| format!("{h:.1}")),
            t.bytes
        );
    }
    let fmt = |p: &Percentiles| match (p.p50, p.p99) {
        (Some(a), Some(b)) => format!("p50 {a:.1} ms, p99 {b:.1} ms (n = {})", p.n),
        _ => "-".into(),
    };
    println!(
        "  latency: {}; {} later than {LATE_MS} ms",
        fmt(&r.latency_ms),
        r.late
    );
    if let (Some(first), Some(last), Some(max)) =
        (r.memory.first_mib, r.memory.last_mib, r.memory.max_mib)
    {
        println!(
            "  memory: {first:.0} MiB at the start, {last:.0} MiB at the end, {max:.0} MiB at most"
        );
    }
    println!("  dropped: {}, malformed: {}", r.dropped, r.malformed);
    for a in &r.acks {
        println!(
            "  ack {}: {}{} ({:.1} ms)",
            a.id,
            if a.accepted { "accepted" } else { "refused" },
            if a.reason.is_empty() {
                String::new()
            } else {
                format!(": {}", a.reason)
            },
            a.round_trip_ms
        );
    }
    if !r.pending.is_empty() {
        println!("  pending (not acknowledged): {}", r.pending.join(", "));
    }
    if r.teleop_round_trip_ms.n > 0 {
        println!("  teleop round trip: {}", fmt(&r.teleop_round_trip_ms));
    }
    if let Some(p) = &r.recorded {
        println!("  recorded to {p}");
    }
}
