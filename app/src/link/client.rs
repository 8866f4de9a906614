//! The workstation side's client of the Foxglove protocol: one thread per connection that
//! connects, subscribes by topic role, decodes, publishes operator commands and teleop, and
//! reconnects.
//!
//! Owns the client socket (sync `tungstenite`, non-blocking after the upgrade), the choice of
//! subscriptions, decoding into the core's types (`io::decode` for `cdr`/`ros1` channels, JSON
//! values for `json` ones), retries of unacknowledged operator commands, the link's counters
//! ([`LinkStats`]), reconnection with backoff, and the optional MCAP recording of what arrived
//! (`record`). What the messages mean is the caller's.
//!
//! Use from a UI or a command:
//! ```ignore
//! let client = LinkClient::connect("ws://127.0.0.1:8765", ClientOptions::default());
//! client.send_operator(OperatorCommand::new("c1", Action::Replan));
//! client.send_twist(Twist::planar(0.3, 0.0, 0.0));
//! while let Ok(event) = client.events().recv_timeout(Duration::from_millis(50)) {
//!     match event { LinkEvent::Message(m) => { /* m.topic, m.role, m.payload */ } _ => {} }
//! }
//! let stats = client.stats(); // state, latency, dropped, pending commands
//! ```
//! The events channel is bounded ([`ClientOptions::event_capacity`]): when the caller falls
//! behind, new events are dropped (messages counted in `dropped`) rather than queued without
//! bound; the counters in [`LinkStats`] stay exact whatever the caller reads.

use std::collections::{BTreeMap, HashMap};
use std::io::ErrorKind;
use std::net::{TcpStream, ToSocketAddrs};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{
    Receiver, Sender, SyncSender, TryRecvError, TrySendError, channel, sync_channel,
};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use sitescan_core::io::{MessageEncoding, MessageKind, Role, assign_roles, decode};
use sitescan_core::link::frame::encode_client_message_data;
use sitescan_core::link::handshake::SUBPROTOCOLS;
use sitescan_core::link::operator::{
    OPERATOR_ACK_TOPIC, OPERATOR_JSON_SCHEMA, OPERATOR_SCHEMA_NAME, OPERATOR_TOPIC, encode_command,
};
use sitescan_core::link::ros::{CMD_VEL_TOPIC, TWIST_ROS2MSG, TWIST_SCHEMA_NAME, encode_twist_cdr};
use sitescan_core::link::{
    ClientChannel, ClientMessage, OperatorAck, ServerBinary, ServerChannel, ServerMessage,
    Subscription,
};
use sitescan_core::mission::OperatorCommand;
use sitescan_core::types::{Time, Twist};
use tungstenite::client::IntoClientRequest;
use tungstenite::http::HeaderValue;
use tungstenite::{Message, WebSocket};

pub use super::client_types::{
    ClientOptions, LinkEvent, LinkMessage, LinkState, LinkStats, Payload, SubscribeTo,
};
use super::record::LiveRecorder;
use super::server::websocket_config;

enum Outgoing {
    Operator(OperatorCommand),
    Twist(Twist),
    /// Start recording into this MCAP (finishing any recording before), or stop.
    Record(Option<std::path::PathBuf>),
}

/// A connection to a robot or any Foxglove WebSocket server (see the module doc).
pub struct LinkClient {
    out: Sender<Outgoing>,
    events: Receiver<LinkEvent>,
    stats: Arc<Mutex<LinkStats>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl LinkClient {
    /// Starts connecting to `url` (`ws://HOST:PORT[/path][?token=T]`) in the background; never
    /// fails here: a bad URL or a refused connection shows as `Down` with its reason, retried.
    pub fn connect(url: &str, options: ClientOptions) -> LinkClient {
        let (out_tx, out_rx) = channel();
        let (ev_tx, ev_rx) = sync_channel(options.event_capacity.max(16));
        let stats = Arc::new(Mutex::new(LinkStats::default()));
        let stop = Arc::new(AtomicBool::new(false));
        let mut worker = Worker {
            url: url.to_string(),
            options,
            out: out_rx,
            events: ev_tx,
            stats: stats.clone(),
            stop: stop.clone(),
            started: Instant::now(),
            pending: BTreeMap::new(),
            recorder: None,
        };
        let thread = std::thread::Builder::new()
            .name("link-client".into())
            .spawn(move || worker.run())
            .ok();
        LinkClient {
            out: out_tx,
            events: ev_rx,
            stats,
            stop,
            thread,
        }
    }

    pub fn events(&self) -> &Receiver<LinkEvent> {
        &self.events
    }

    /// Sends an operator command; it is sent again every `retry_after` (and after a reconnect)
    /// until the robot acknowledges it. Teleop goes through [`Self::send_twist`].
    pub fn send_operator(&self, command: OperatorCommand) {
        let _ = self.out.send(Outgoing::Operator(command));
    }

    /// Sends one teleop twist on `/cmd_vel` at once (not retried: the next twist supersedes it,
    /// and the robot stops by itself 0.5 s after the last one).
    pub fn send_twist(&self, twist: Twist) {
        let _ = self.out.send(Outgoing::Twist(twist));
    }

    /// Records what arrives from now on into `path` (a recording already going is finished
    /// first); `None` finishes the recording. Whether it worked shows in
    /// [`LinkStats::recording`] and [`LinkStats::last_error`].
    pub fn record(&self, path: Option<std::path::PathBuf>) {
        let _ = self.out.send(Outgoing::Record(path));
    }

    pub fn stats(&self) -> LinkStats {
        self.stats.lock().map(|s| s.clone()).unwrap_or_default()
    }

    /// Closes the link (and finishes the recording).
    pub fn close(mut self) {
        self.shutdown();
    }

    fn shutdown(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for LinkClient {
    fn drop(&mut self) {
        self.shutdown();
    }
}

struct PendingCommand {
    json: String,
    first_sent: Instant,
    last_sent: Option<Instant>,
}

struct Worker {
    url: String,
    options: ClientOptions,
    out: Receiver<Outgoing>,
    events: SyncSender<LinkEvent>,
    stats: Arc<Mutex<LinkStats>>,
    stop: Arc<AtomicBool>,
    started: Instant,
    pending: BTreeMap<String, PendingCommand>,
    recorder: Option<LiveRecorder>,
}

/// One connection's channels and subscriptions.
#[derive(Default)]
struct Session {
    channels: HashMap<u64, ServerChannel>,
    /// subscription id -> (channel id, topic, schema, kind, encoding, role)
    subs: HashMap<u32, SubInfo>,
    next_sub: u32,
    can_publish: bool,
    operator_channel: Option<u32>,
    cmd_vel_channel: Option<u32>,
}

struct SubInfo {
    channel: ServerChannel,
    topic: Arc<str>,
    schema_name: Arc<str>,
    kind: Option<MessageKind>,
    role: Option<Role>,
}

impl Worker {
    fn update(&self, f: impl FnOnce(&mut LinkStats)) {
        if let Ok(mut s) = self.stats.lock() {
            s.elapsed_s = self.started.elapsed().as_secs_f64();
            f(&mut s);
        }
    }

    /// Link events wait for room (they are few); messages are dropped when the caller lags.
    fn emit(&self, e: LinkEvent) {
        if matches!(e, LinkEvent::Message(_)) {
            match self.events.try_send(e) {
                Ok(()) | Err(TrySendError::Disconnected(_)) => {}
                Err(TrySendError::Full(_)) => self.update(|s| s.dropped += 1),
            }
        } else {
            let _ = self.events.try_send(e);
        }
    }

    /// Finishes the recording going (if any), then starts one into `path` (if given) with the
    /// channels subscribed now.
    fn set_recording(&mut self, path: Option<std::path::PathBuf>, session: &Session) {
        if let Some(r) = self.recorder.take() {
            let finished = r.finish();
            self.update(|s| {
                s.recording = None;
                if let Err(e) = finished {
                    s.last_error = Some(format!("recording: {e:#}"));
                }
            });
        }
        let Some(path) = path else { return };
        let mut recorder = match LiveRecorder::create(&path) {
            Ok(r) => r,
            Err(e) => {
                self.update(|s| s.last_error = Some(format!("recording: {e:#}")));
                return;
            }
        };
        let mut subs: Vec<&SubInfo> = session.subs.values().collect();
        subs.sort_by_key(|s| s.channel.id);
        for sub in subs {
            if let Err(e) = recorder.add_channel(&sub.channel) {
                self.update(|s| s.last_error = Some(format!("recording: {e:#}")));
            }
        }
        self.recorder = Some(recorder);
        self.update(|s| s.recording = Some(path.display().to_string()));
    }

    fn run(&mut self) {
        if let Some(path) = self.options.record.clone() {
            self.set_recording(Some(path), &Session::default());
        }
        let mut backoff = self.options.backoff_min;
        while !self.stop.load(Ordering::Relaxed) {
            self.update(|s| s.state = LinkState::Connecting);
            let reason = match self.open() {
                Ok((mut ws, proto)) => {
                    backoff = self.options.backoff_min;
                    self.update(|s| {
                        s.connects += 1;
                        s.subprotocol = Some(proto.clone());
                    });
                    let r = self.session(&mut ws, proto);
                    let _ = ws.close(None);
                    let _ = ws.flush();
                    r
                }
                Err(e) => e,
            };
            if self.stop.load(Ordering::Relaxed) {
                break;
            }
            self.update(|s| {
                s.state = LinkState::Down;
                s.last_error = Some(reason.clone());
            });
            self.emit(LinkEvent::Disconnected { reason });
            // Keep taking commands while down: they wait as pending and go out on reconnect.
            let until = Instant::now() + backoff;
            while Instant::now() < until && !self.stop.load(Ordering::Relaxed) {
                let _ = self.take_outgoing(None, &mut Session::default());
                std::thread::sleep(Duration::from_millis(20));
            }
            backoff = (backoff * 2).min(self.options.backoff_max);
        }
        self.set_recording(None, &Session::default());
    }

    fn open(&self) -> Result<(WebSocket<TcpStream>, String), String> {
        let mut request = self
            .url
            .as_str()
            .into_client_request()
            .map_err(|e| format!("bad URL {}: {e}", self.url))?;
        let headers = request.headers_mut();
        headers.insert(
            "sec-websocket-protocol",
            HeaderValue::from_str(&SUBPROTOCOLS.join(", ")).map_err(|e| e.to_string())?,
        );
        if let Some(t) = &self.options.token {
            headers.insert(
                "authorization",
                HeaderValue::from_str(&format!("Bearer {t}"))
                    .map_err(|_| "the token has characters a header cannot carry".to_string())?,
            );
        }
        let uri = request.uri();
        let host = uri
            .host()
            .ok_or_else(|| format!("no host in {}", self.url))?;
        let host = host.trim_start_matches('[').trim_end_matches(']');
        let port = uri.port_u16().unwrap_or(80);
        let addr = (host, port)
            .to_socket_addrs()
            .map_err(|e| format!("cannot resolve {host}: {e}"))?
            .next()
            .ok_or_else(|| format!("{host} has no address"))?;
        let stream = TcpStream::connect_timeout(&addr, Duration::from_secs(3))
            .map_err(|e| format!("cannot connect to {addr}: {e}"))?;
        let _ = stream.set_nodelay(true);
        let _ = stream.set_read_timeout(Some(Duration::from_secs(5)));
        let (ws, response) =
            tungstenite::client::client_with_config(request, stream, Some(websocket_config()))
                .map_err(|e| match e {
                    tungstenite::HandshakeError::Failure(tungstenite::Error::Http(r)) => format!(
                        "upgrade refused: HTTP {} {}",
                        r.status(),
                        r.body()
                            .as_ref()
                            .map(|b| String::from_utf8_lossy(b).into_owned())
                            .unwrap_or_default()
                    ),
                    e => format!("upgrade failed: {e}"),
                })?;
        let proto = response
            .headers()
            .get("sec-websocket-protocol")
            .and_then(|v| v.to_str().ok())
            .unwrap_or("")
            .to_string();
        ws.get_ref()
            .set_nonblocking(true)
            .map_err(|e| format!("socket: {e}"))?;
        Ok((ws, proto))
    }

    /// One connection, until it ends; returns why.
    fn session(&mut self, ws: &mut WebSocket<TcpStream>, proto: String) -> String {
        let mut session = Session::default();
        let mut proto = Some(proto);
        loop {
            if self.stop.load(Ordering::Relaxed) {
                return "closed".into();
            }
            let mut busy = false;
            loop {
                match ws.read() {
                    Ok(Message::Text(t)) => {
                        busy = true;
                        if let Err(e) = self.on_text(ws, &mut session, t.as_str(), &mut proto) {
                            return e;
                        }
                    }
                    Ok(Message::Binary(b)) => {
                        busy = true;
                        self.on_binary(&session, &b);
                    }
                    Ok(Message::Close(_)) => return "server closed the connection".into(),
                    Ok(_) => {}
                    Err(tungstenite::Error::Io(e)) if e.kind() == ErrorKind::WouldBlock => break,
                    Err(e) => return format!("read: {e}"),
                }
            }
            if let Err(e) = self.take_outgoing(Some(ws), &mut session) {
                return e;
            }
            match ws.flush() {
                Ok(()) => {}
                Err(tungstenite::Error::Io(e)) if e.kind() == ErrorKind::WouldBlock => {}
                Err(e) => return format!("write: {e}"),
            }
            if !busy {
                std::thread::sleep(Duration::from_millis(1));
            }
        }
    }

    fn send(ws: &mut WebSocket<TcpStream>, msg: Message) -> Result<(), String> {
        match ws.write(msg) {
            Ok(()) => Ok(()),
            Err(tungstenite::Error::Io(e)) if e.kind() == ErrorKind::WouldBlock => Ok(()),
            Err(e) => Err(format!("write: {e}")),
        }
    }

    /// Takes new commands and twists, and (when connected) sends them and due retries.
    fn take_outgoing(
        &mut self,
        mut ws: Option<&mut WebSocket<TcpStream>>,
        session: &mut Session,
    ) -> Result<(), String> {
        loop {
            match self.out.try_recv() {
                Ok(Outgoing::Operator(c)) => match encode_command(&c) {
                    Ok(json) => {
                        self.pending.insert(
                            c.id.clone(),
                            PendingCommand {
                                json,
                                first_sent: Instant::now(),
                                last_sent: None,
                            },
                        );
                    }
                    Err(e) => self.update(|s| s.last_error = Some(e.to_string())),
                },
                Ok(Outgoing::Twist(t)) => {
                    if let (Some(ws), Some(ch)) = (ws.as_deref_mut(), session.cmd_vel_channel) {
                        let frame = encode_client_message_data(ch, &encode_twist_cdr(&t));
                        Self::send(ws, Message::binary(frame))?;
                    }
                }
                Ok(Outgoing::Record(path)) => self.set_recording(path, session),
                Err(TryRecvError::Empty | TryRecvError::Disconnected) => break,
            }
        }
        if let (Some(ws), Some(ch)) = (ws, session.operator_channel) {
            let now = Instant::now();
            let mut retried = 0;
            for p in self.pending.values_mut() {
                let due = p
                    .last_sent
                    .is_none_or(|t| now.duration_since(t) >= self.options.retry_after);
                if due {
                    if p.last_sent.is_some() {
                        retried += 1;
                    }
                    p.last_sent = Some(now);
                    let frame = encode_client_message_data(ch, p.json.as_bytes());
                    Self::send(ws, Message::binary(frame))?;
                }
            }
            if retried > 0 {
                self.update(|s| s.retries += retried);
            }
        }
        let pending: Vec<String> = self.pending.keys().cloned().collect();
        self.update(|s| s.pending = pending);
        Ok(())
    }
}

#[path = "client_incoming.rs"]
mod incoming;
