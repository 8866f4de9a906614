//! The robot side's WebSocket server of the Foxglove protocol (sync `tungstenite`, threads).
//!
//! Owns the sockets: the accept thread, one thread per client that reads and writes its
//! non-blocking socket, the upgrade checks (subprotocol, token: `sitescan_core::link::handshake`),
//! subscriptions, and each client's bounded outbox. What to publish and what a client's message
//! means are the caller's (`robot_cmd`): messages from clients come out of [`LinkServer::start`]'s
//! receiver as [`ServerEvent`]s, in arrival order.
//!
//! Slow clients: each client's outbox keeps its control messages and small messages in order
//! (bounded, oldest dropped past [`Outbox::MAX_PRIORITY`]) and at most
//! [`Outbox::MAX_BULK_PER_CHANNEL`] frames of each bulk channel (clouds): a newer cloud replaces
//! the oldest one waiting, and the drop is counted. The socket thread reads before it writes and
//! never blocks on a write, so a client's teleop is read while its clouds wait.

use std::cell::{Cell, RefCell};
use std::collections::{HashMap, HashSet, VecDeque};
use std::io::ErrorKind;
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::rc::Rc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use anyhow::Context;
use sitescan_core::link::frame::encode_message_data;
use sitescan_core::link::{
    ClientBinary, ClientChannel, ClientMessage, ServerChannel, ServerInfo, ServerMessage,
    check_listen, check_token, choose_subprotocol,
};
use tungstenite::handshake::server::{ErrorResponse, Request, Response};
use tungstenite::http::{HeaderValue, StatusCode};
use tungstenite::protocol::WebSocketConfig;
use tungstenite::{Message, WebSocket};

/// How the server is set up.
#[derive(Debug, Clone)]
pub struct ServerConfig {
    pub listen: SocketAddr,
    /// Required from clients when set; a non-loopback `listen` needs one.
    pub token: Option<String>,
    pub name: String,
    /// Channels of this kind queue at most a few frames per client (newest kept).
    pub bulk_channels: HashSet<u64>,
}

/// What clients did, for the caller.
#[derive(Debug, Clone, PartialEq)]
pub enum ServerEvent {
    Connected {
        client: u64,
        peer: SocketAddr,
        subprotocol: &'static str,
    },
    Disconnected {
        client: u64,
        reason: String,
    },
    /// An upgrade refused (no or wrong token, no subprotocol we speak).
    Refused {
        peer: SocketAddr,
        reason: String,
    },
    /// A client published a message on a channel it advertised.
    Published {
        client: u64,
        topic: String,
        encoding: String,
        schema_name: String,
        payload: Vec<u8>,
        received: Instant,
    },
    /// A frame or control message that could not be used (logged and skipped).
    Malformed {
        client: u64,
        detail: String,
    },
}

/// One client's queue of frames to send (see the module doc).
#[derive(Debug, Default)]
struct Outbox {
    priority: VecDeque<Message>,
    bulk: VecDeque<(u64, Message)>,
    dropped: u64,
    closed: bool,
    /// channel id -> this client's subscription ids on it
    subscriptions: HashMap<u64, Vec<u32>>,
}

impl Outbox {
    /// Control and small messages waiting, at most (then the oldest small message is dropped).
    const MAX_PRIORITY: usize = 4096;
    /// Bulk frames (clouds) waiting per channel, at most: two lets one be written while the
    /// next waits, so a fast client loses nothing and a slow one gets the newest.
    const MAX_BULK_PER_CHANNEL: usize = 2;

    fn push(&mut self, channel: Option<u64>, msg: Message) {
        match channel {
            Some(c) => {
                let waiting = self.bulk.iter().filter(|(ch, _)| *ch == c).count();
                if waiting >= Self::MAX_BULK_PER_CHANNEL
                    && let Some(i) = self.bulk.iter().position(|(ch, _)| *ch == c)
                {
                    self.bulk.remove(i);
                    self.dropped += 1;
                }
                self.bulk.push_back((c, msg));
            }
            None => {
                if self.priority.len() >= Self::MAX_PRIORITY
                    && let Some(i) = self.priority.iter().position(|m| m.is_binary())
                {
                    self.priority.remove(i);
                    self.dropped += 1;
                }
                self.priority.push_back(msg);
            }
        }
    }

    fn pop(&mut self) -> Option<Message> {
        self.priority
            .pop_front()
            .or_else(|| self.bulk.pop_front().map(|(_, m)| m))
    }
}

struct ClientHandle {
    id: u64,
    outbox: Mutex<Outbox>,
    wake: Condvar,
}

impl ClientHandle {
    fn send(&self, channel: Option<u64>, msg: Message) {
        if let Ok(mut o) = self.outbox.lock() {
            o.push(channel, msg);
        }
        self.wake.notify_one();
    }
}

/// Counters of the whole server.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ServerStats {
    pub clients: usize,
    /// Frames dropped from slow clients' outboxes since the start (all clients).
    pub dropped: u64,
}

struct Shared {
    config: ServerConfig,
    info: ServerInfo,
    channels: Vec<ServerChannel>,
    clients: Mutex<Vec<Arc<ClientHandle>>>,
    events: Sender<ServerEvent>,
    stop: AtomicBool,
    next_client: AtomicU64,
    dropped_gone: AtomicU64,
}

/// The running server; dropping it stops it.
pub struct LinkServer {
    shared: Arc<Shared>,
    addr: SocketAddr,
    accept: Option<JoinHandle<()>>,
}

impl LinkServer {
    /// Binds and starts serving `channels` (their ids are the caller's) with the
    /// `clientPublish` capability. Refuses a non-loopback address without a token.
    pub fn start(
        config: ServerConfig,
        channels: Vec<ServerChannel>,
    ) -> anyhow::Result<(LinkServer, Receiver<ServerEvent>)> {
        check_listen(config.listen, config.token.as_deref())?;
        let listener = TcpListener::bind(config.listen)
            .with_context(|| format!("cannot listen on {}", config.listen))?;
        let addr = listener.local_addr()?;
        listener.set_nonblocking(true)?;
        let (tx, rx) = channel();
        let info = ServerInfo {
            name: config.name.clone(),
            capabilities: vec!["clientPublish".into()],
            supported_encodings: Some(vec!["json".into(), "cdr".into(), "ros1".into()]),
            metadata: None,
            session_id: Some(
                std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .map(|d| d.as_millis())
                    .unwrap_or(0)
                    .to_string(),
            ),
        };
        let shared = Arc::new(Shared {
            config,
            info,
            channels,
            clients: Mutex::new(Vec::new()),
            events: tx,
            stop: AtomicBool::new(false),
            next_client: AtomicU64::new(1),
            dropped_gone: AtomicU64::new(0),
        });
        let s = shared.clone();
        let accept = std::thread::Builder::new()
            .name("link-accept".into())
            .spawn(move || accept_loop(&s, listener))?;
        Ok((
            LinkServer {
                shared,
                addr,
                accept: Some(accept),
            },
            rx,
        ))
    }

    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// Sends a message on `channel` to every client subscribed to it.
    pub fn publish(&self, channel: u64, log_time_ns: u64, payload: &[u8]) {
        let bulk = self.shared.config.bulk_channels.contains(&channel);
        let Ok(clients) = self.shared.clients.lock() else {
            return;
        };
        for c in clients.iter() {
            let subs = match c.outbox.lock() {
                Ok(o) => o.subscriptions.get(&channel).cloned().unwrap_or_default(),
                Err(_) => continue,
            };
            for sub in subs {
                let frame = Message::binary(encode_message_data(sub, log_time_ns, payload));
                c.send(bulk.then_some(channel), frame);
            }
        }
    }

    /// Whether any client is subscribed to `channel` (to skip encoding what nobody reads).
    pub fn has_subscribers(&self, channel: u64) -> bool {
        let Ok(clients) = self.shared.clients.lock() else {
            return false;
        };
        clients.iter().any(|c| {
            c.outbox
                .lock()
                .is_ok_and(|o| o.subscriptions.get(&channel).is_some_and(|s| !s.is_empty()))
        })
    }

    /// A `status` message to one client (level 0 info, 1 warning, 2 error).
    pub fn send_status(&self, client: u64, level: u8, message: &str) {
        let text = ServerMessage::Status {
            level,
            message: message.into(),
            id: None,
        }
        .to_json();
        if let Ok(clients) = self.shared.clients.lock()
            && let Some(c) = clients.iter().find(|c| c.id == client)
        {
            c.send(None, Message::text(text));
        }
    }

    pub fn stats(&self) -> ServerStats {
        let clients = self
            .shared
            .clients
            .lock()
            .map(|c| c.clone())
            .unwrap_or_default();
        let dropped = clients
            .iter()
            .map(|c| c.outbox.lock().map(|o| o.dropped).unwrap_or(0))
            .sum::<u64>()
            + self.shared.dropped_gone.load(Ordering::Relaxed);
        ServerStats {
            clients: clients.len(),
            dropped,
        }
    }
}

impl Drop for LinkServer {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Relaxed);
        if let Ok(clients) = self.shared.clients.lock() {
            for c in clients.iter() {
                if let Ok(mut o) = c.outbox.lock() {
                    o.closed = true;
                }
                c.wake.notify_one();
            }
        }
        if let Some(t) = self.accept.take() {
            let _ = t.join();
        }
    }
}

fn accept_loop(shared: &Arc<Shared>, listener: TcpListener) {
    while !shared.stop.load(Ordering::Relaxed) {
        match listener.accept() {
            Ok((stream, peer)) => {
                let s = shared.clone();
                let spawned = std::thread::Builder::new()
                    .name(format!("link-client-{peer}"))
                    .spawn(move || serve_client(&s, stream, peer));
                if let Err(e) = spawned {
                    eprintln!("link: cannot start a thread for {peer}: {e}");
                }
            }
            Err(e) if e.kind() == ErrorKind::WouldBlock => {
                std::thread::sleep(Duration::from_millis(10));
            }
            Err(e) => {
                eprintln!("link: accept failed: {e}");
                std::thread::sleep(Duration::from_millis(100));
            }
        }
    }
}

/// The WebSocket settings of both sides: a write buffer that holds a few full OS1-128 clouds
/// (6.3 MB each) before it refuses more, and a message size limit well above one.
pub fn websocket_config() -> WebSocketConfig {
    WebSocketConfig::default()
        .max_write_buffer_size(64 << 20)
        .max_message_size(Some(256 << 20))
        .max_frame_size(Some(256 << 20))
}

fn refuse(status: StatusCode, reason: String) -> ErrorResponse {
    let mut r = ErrorResponse::new(Some(reason));
    *r.status_mut() = status;
    r
}

fn handshake(
    shared: &Shared,
    stream: TcpStream,
    peer: SocketAddr,
) -> Result<(WebSocket<TcpStream>, &'static str), String> {
    stream
        .set_read_timeout(Some(Duration::from_secs(5)))
        .map_err(|e| e.to_string())?;
    // The callback lives inside the handshake's result, so it shares these rather than borrow.
    let chosen: Rc<Cell<Option<&'static str>>> = Rc::new(Cell::new(None));
    let refusal: Rc<RefCell<Option<String>>> = Rc::new(RefCell::new(None));
    let (chosen_in, refusal_in) = (chosen.clone(), refusal.clone());
    let callback = move |req: &Request, mut resp: Response| -> Result<Response, ErrorResponse> {
        let auth = req
            .headers()
            .get("authorization")
            .and_then(|v| v.to_str().ok());
        if let Err(e) = check_token(shared.config.token.as_deref(), auth, req.uri().query()) {
            *refusal_in.borrow_mut() = Some(e.to_string());
            return Err(refuse(StatusCode::UNAUTHORIZED, e.to_string()));
        }
        let offered = req
            .headers()
            .get_all("sec-websocket-protocol")
            .iter()
            .filter_map(|v| v.to_str().ok());
        let Some(proto) = choose_subprotocol(offered) else {
            let why = "no subprotocol sitescan speaks (foxglove.sdk.v1, foxglove.websocket.v1)";
            *refusal_in.borrow_mut() = Some(why.into());
            return Err(refuse(StatusCode::BAD_REQUEST, why.into()));
        };
        chosen_in.set(Some(proto));
        resp.headers_mut()
            .insert("sec-websocket-protocol", HeaderValue::from_static(proto));
        Ok(resp)
    };
    let ws = tungstenite::accept_hdr_with_config(stream, callback, Some(websocket_config()));
    match (ws, chosen.get()) {
        (Ok(ws), Some(p)) => Ok((ws, p)),
        (Ok(_), None) => Err("upgrade without a subprotocol".into()),
        (Err(e), _) => Err(refusal
            .borrow_mut()
            .take()
            .unwrap_or_else(|| format!("handshake with {peer}: {e}"))),
    }
}

fn serve_client(shared: &Arc<Shared>, stream: TcpStream, peer: SocketAddr) {
    let _ = stream.set_nodelay(true);
    let (mut ws, subprotocol) = match handshake(shared, stream, peer) {
        Ok(x) => x,
        Err(reason) => {
            let _ = shared.events.send(ServerEvent::Refused { peer, reason });
            return;
        }
    };
    if let Err(e) = ws.get_mut().set_nonblocking(true) {
        let _ = shared.events.send(ServerEvent::Refused {
            peer,
            reason: format!("socket: {e}"),
        });
        return;
    }
    let id = shared.next_client.fetch_add(1, Ordering::Relaxed);
    let handle = Arc::new(ClientHandle {
        id,
        outbox: Mutex::new(Outbox::default()),
        wake: Condvar::new(),
    });
    handle.send(
        None,
        Message::text(ServerMessage::ServerInfo(shared.info.clone()).to_json()),
    );
    handle.send(None, advertise(shared));
    if let Ok(mut clients) = shared.clients.lock() {
        clients.push(handle.clone());
    }
    let _ = shared.events.send(ServerEvent::Connected {
        client: id,
        peer,
        subprotocol,
    });
    let reason = client_loop(shared, &handle, &mut ws);
    if let Ok(mut clients) = shared.clients.lock() {
        clients.retain(|c| c.id != id);
    }
    let dropped = handle.outbox.lock().map(|o| o.dropped).unwrap_or(0);
    shared.dropped_gone.fetch_add(dropped, Ordering::Relaxed);
    let _ = ws.close(None);
    let _ = ws.flush();
    let _ = shared
        .events
        .send(ServerEvent::Disconnected { client: id, reason });
}

/// The advertise of every channel the server serves.
fn advertise(shared: &Shared) -> Message {
    Message::text(
        ServerMessage::Advertise {
            channels: shared.channels.clone(),
        }
        .to_json(),
    )
}

/// When a client that has not subscribed to anything gets the advertise again (see
/// `client_loop`).
const READVERTISE_AFTER: [Duration; 2] = [Duration::from_secs(2), Duration::from_secs(6)];

/// Reads what arrived, writes what waits, sleeps until woken or 1 ms passed. Returns why it ended.
fn client_loop(shared: &Shared, handle: &ClientHandle, ws: &mut WebSocket<TcpStream>) -> String {
    let mut client_channels: HashMap<u32, ClientChannel> = HashMap::new();
    let mut stalled = false;
    let connected = Instant::now();
    let mut readvertised = 0;
    loop {
        if shared.stop.load(Ordering::Relaxed) {
            return "server stopped".into();
        }
        // A client that has subscribed to nothing after a while may have missed the first
        // advertise: the reference client (`@foxglove/ws-protocol`'s examples) attaches its
        // handlers only after its `open` promise resolves, and frames that came in the same read
        // as the upgrade response are gone by then. The channels are advertised again, twice at
        // most; a client that knew them already keeps them (same ids).
        if let Some(&after) = READVERTISE_AFTER.get(readvertised)
            && connected.elapsed() >= after
        {
            readvertised += 1;
            let unsubscribed = handle
                .outbox
                .lock()
                .map(|o| o.subscriptions.is_empty())
                .unwrap_or(false);
            if unsubscribed && !shared.channels.is_empty() {
                handle.send(None, advertise(shared));
            }
        }
        // 1. Read everything that arrived: teleop and commands never wait behind our writes.
        loop {
            match ws.read() {
                Ok(Message::Text(text)) => {
                    handle_control(shared, handle, &mut client_channels, text.as_str())
                }
                Ok(Message::Binary(data)) => handle_binary(shared, handle, &client_channels, &data),
                Ok(Message::Close(_)) => return "client closed".into(),
                Ok(_) => {}
                Err(tungstenite::Error::Io(e)) if e.kind() == ErrorKind::WouldBlock => break,
                Err(tungstenite::Error::ConnectionClosed | tungstenite::Error::AlreadyClosed) => {
                    return "connection closed".into();
                }
                Err(tungstenite::Error::Protocol(e)) => return format!("protocol error: {e}"),
                Err(e) => return format!("read: {e}"),
            }
        }
        // 2. Write what waits, unless the socket is full.
        if !stalled {
            loop {
                let next = match handle.outbox.lock() {
                    Ok(o) if o.closed => return "server stopped".into(),
                    Ok(mut o) => o.pop(),
                    Err(_) => return "outbox poisoned".into(),
                };
                let Some(msg) = next else { break };
                match ws.write(msg) {
                    Ok(()) => {}
                    // Kept in tungstenite's buffer; the flush below tells whether the socket is full.
                    Err(tungstenite::Error::Io(e)) if e.kind() == ErrorKind::WouldBlock => break,
                    Err(tungstenite::Error::WriteBufferFull(_)) => break,
                    Err(e) => return format!("write: {e}"),
                }
            }
        }
        match ws.flush() {
            Ok(()) => stalled = false,
            Err(tungstenite::Error::Io(e)) if e.kind() == ErrorKind::WouldBlock => stalled = true,
            Err(e) => return format!("flush: {e}"),
        }
        // 3. Wait for new frames (woken at once) or 1 ms, to read again.
        let Ok(o) = handle.outbox.lock() else {
            return "outbox poisoned".into();
        };
        let idle = o.priority.is_empty() && o.bulk.is_empty();
        if idle || stalled {
            let _ = handle.wake.wait_timeout(o, Duration::from_millis(1));
        }
    }
}

fn handle_control(
    shared: &Shared,
    handle: &ClientHandle,
    client_channels: &mut HashMap<u32, ClientChannel>,
    text: &str,
) {
    let malformed = |detail: String| {
        let _ = shared.events.send(ServerEvent::Malformed {
            client: handle.id,
            detail: detail.clone(),
        });
        handle.send(
            None,
            Message::text(
                ServerMessage::Status {
                    level: 1,
                    message: detail,
                    id: None,
                }
                .to_json(),
            ),
        );
    };
    let msg = match ClientMessage::parse(text) {
        Ok(m) => m,
        Err(e) => return malformed(e.to_string()),
    };
    match msg {
        ClientMessage::Subscribe { subscriptions } => {
            let mut unknown = Vec::new();
            if let Ok(mut o) = handle.outbox.lock() {
                for s in subscriptions {
                    if shared.channels.iter().any(|c| c.id == s.channel_id) {
                        let subs = o.subscriptions.entry(s.channel_id).or_default();
                        if !subs.contains(&s.id) {
                            subs.push(s.id);
                        }
                    } else {
                        unknown.push(s.channel_id);
                    }
                }
            }
            if !unknown.is_empty() {
                malformed(format!("subscribe to unknown channels {unknown:?}"));
            }
        }
        ClientMessage::Unsubscribe { subscription_ids } => {
            if let Ok(mut o) = handle.outbox.lock() {
                for subs in o.subscriptions.values_mut() {
                    subs.retain(|s| !subscription_ids.contains(s));
                }
            }
        }
        ClientMessage::Advertise { channels } => {
            for c in channels {
                client_channels.insert(c.id, c);
            }
        }
        ClientMessage::Unadvertise { channel_ids } => {
            for id in channel_ids {
                client_channels.remove(&id);
            }
        }
        ClientMessage::Other { op } => malformed(format!("`{op}` is not supported by this server")),
    }
}

fn handle_binary(
    shared: &Shared,
    handle: &ClientHandle,
    client_channels: &HashMap<u32, ClientChannel>,
    data: &[u8],
) {
    let received = Instant::now();
    let event = match ClientBinary::decode(data) {
        Ok(ClientBinary::MessageData {
            channel_id,
            payload,
        }) => match client_channels.get(&channel_id) {
            Some(c) => ServerEvent::Published {
                client: handle.id,
                topic: c.topic.clone(),
                encoding: c.encoding.clone(),
                schema_name: c.schema_name.clone(),
                payload: payload.to_vec(),
                received,
            },
            None => ServerEvent::Malformed {
                client: handle.id,
                detail: format!("message on client channel {channel_id}, never advertised"),
            },
        },
        Ok(ClientBinary::Other { opcode }) => ServerEvent::Malformed {
            client: handle.id,
            detail: format!("binary opcode 0x{opcode:02x} is not supported by this server"),
        },
        Err(e) => ServerEvent::Malformed {
            client: handle.id,
            detail: e.to_string(),
        },
    };
    let _ = shared.events.send(event);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_slow_clients_outbox_keeps_the_newest_clouds_and_every_control_message() {
        let mut o = Outbox::default();
        o.push(None, Message::text("serverInfo"));
        for i in 0..10u8 {
            o.push(Some(7), Message::binary(vec![i]));
        }
        o.push(None, Message::binary(vec![100]));
        assert_eq!(o.dropped, 8);
        assert_eq!(o.pop(), Some(Message::text("serverInfo")));
        assert_eq!(o.pop(), Some(Message::binary(vec![100])));
        assert_eq!(o.pop(), Some(Message::binary(vec![8])));
        assert_eq!(o.pop(), Some(Message::binary(vec![9])));
        assert_eq!(o.pop(), None);
    }
}
