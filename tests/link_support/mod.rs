//! Helpers of the live-link tests: the peers (Node's `@foxglove/ws-protocol-examples`, Python's
//! `foxglove-sdk`, both installed by tests/run.sh into target/), processes that are killed when a
//! test ends, free loopback ports, and a raw WebSocket upgrade request.
#![allow(dead_code)]

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStderr, ChildStdout, Command, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::time::Duration;

pub use crate::common::repo_root;

/// The binary under test (`SITESCAN_BIN` overrides it, for a target folder shared by builds of
/// several trees).
pub fn sitescan() -> Command {
    match std::env::var_os("SITESCAN_BIN") {
        Some(bin) => Command::new(bin),
        None => Command::new(env!("CARGO_BIN_EXE_sitescan")),
    }
}

fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| !v.is_empty() && v != "0" && !v.eq_ignore_ascii_case("false"))
}

/// The `node_modules` folder with `@foxglove/ws-protocol-examples`; None (the test skips, saying
/// so) only outside CI when it is not installed.
pub fn node_peers_or_skip(test: &str) -> Option<PathBuf> {
    let dir = std::env::var_os("SITESCAN_PEER_NODE_MODULES")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo_root().join("target/peers-node/node_modules"));
    if dir.join("@foxglove/ws-protocol-examples").exists() {
        return Some(dir);
    }
    assert!(
        !in_ci(),
        "{test}: @foxglove/ws-protocol-examples not installed in {}: tests/run.sh installs it",
        dir.display()
    );
    eprintln!("{test}: SKIPPED: the Node peers are not installed; run tests/run.sh");
    None
}

/// The Python with `foxglove-sdk`; None (skip) only outside CI when it is not installed.
pub fn sdk_python_or_skip(test: &str) -> Option<PathBuf> {
    let py = std::env::var_os("SITESCAN_LINK_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo_root().join("target/link-peers-venv/bin/python"));
    if py.exists() {
        return Some(py);
    }
    assert!(
        !in_ci(),
        "{test}: the foxglove-sdk venv is missing at {}: tests/run.sh installs it",
        py.display()
    );
    eprintln!("{test}: SKIPPED: foxglove-sdk is not installed; run tests/run.sh");
    None
}

/// A `ws-protocol-examples` command under Node, with the port override preloaded.
pub fn node_example(modules: &PathBuf, args: &[&str]) -> Command {
    let mut c = Command::new("node");
    c.arg("-r")
        .arg(repo_root().join("tests/peers/ws_port.cjs"))
        .arg(
            modules
                .join("@foxglove/ws-protocol-examples/dist/cjs/ws-protocol-examples/src/index.js"),
        )
        .args(args)
        .env("NODE_PATH", modules)
        .env("SITESCAN_WS_PORT", "0");
    c
}

/// A child process killed (and reaped) when dropped, with its output lines on channels.
pub struct Proc {
    pub child: Child,
    pub stdout: Receiver<String>,
    pub stderr: Receiver<String>,
}

fn lines<R: Read + Send + 'static>(r: R) -> Receiver<String> {
    let (tx, rx) = channel();
    std::thread::spawn(move || {
        for line in BufReader::new(r).lines() {
            let Ok(line) = line else { break };
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    rx
}

impl Proc {
    pub fn spawn(mut cmd: Command) -> Proc {
        let mut child = cmd
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .stdin(Stdio::null())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {cmd:?}: {e}"));
        let out: ChildStdout = child.stdout.take().expect("piped stdout");
        let err: ChildStderr = child.stderr.take().expect("piped stderr");
        Proc {
            child,
            stdout: lines(out),
            stderr: lines(err),
        }
    }

    /// Waits (at most `limit`) for a line on stdout or stderr matching `f`; all lines seen are
    /// returned too, for the failure message.
    pub fn wait_line<T>(
        &self,
        limit: Duration,
        f: impl Fn(&str) -> Option<T>,
    ) -> (Option<T>, Vec<String>) {
        let end = std::time::Instant::now() + limit;
        let mut seen = Vec::new();
        while std::time::Instant::now() < end {
            for rx in [&self.stdout, &self.stderr] {
                while let Ok(line) = rx.try_recv() {
                    if let Some(v) = f(&line) {
                        seen.push(line);
                        return (Some(v), seen);
                    }
                    seen.push(line);
                }
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        (None, seen)
    }

    pub fn drain(&self) -> Vec<String> {
        let mut v = Vec::new();
        for rx in [&self.stdout, &self.stderr] {
            while let Ok(l) = rx.try_recv() {
                v.push(l);
            }
        }
        v
    }

    /// SIGINT (so a recorder finishes its file), then wait at most `limit`, then kill.
    pub fn interrupt(&mut self, limit: Duration) {
        let _ = Command::new("kill")
            .arg("-INT")
            .arg(self.child.id().to_string())
            .status();
        let end = std::time::Instant::now() + limit;
        while std::time::Instant::now() < end {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }

    pub fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        self.kill();
    }
}

/// A loopback port free right now.
pub fn free_port() -> u16 {
    let l = TcpListener::bind("127.0.0.1:0").expect("bind a loopback port");
    l.local_addr().expect("local addr").port()
}

/// Starts `sitescan robot` on a free loopback port (extra args appended); returns it and its port.
pub fn start_robot(extra: &[&str]) -> (Proc, u16) {
    let mut cmd = sitescan();
    // One ray-casting thread per robot: tests run side by side on a small machine.
    cmd.args(["robot", "--site", "3", "--listen", "127.0.0.1:0"])
        .args(extra)
        .env("RAYON_NUM_THREADS", "1");
    let robot = Proc::spawn(cmd);
    let (port, seen) = robot.wait_line(Duration::from_secs(120), |l| {
        l.strip_prefix("sitescan robot: listening on ws://127.0.0.1:")
            .and_then(|p| p.trim().parse::<u16>().ok())
    });
    let port = port.unwrap_or_else(|| panic!("the robot did not start: {seen:#?}"));
    (robot, port)
}

/// Starts `sitescan robot` on the given port.
pub fn start_robot_on(port: u16) -> Proc {
    let mut cmd = sitescan();
    cmd.args([
        "robot",
        "--site",
        "3",
        "--listen",
        &format!("127.0.0.1:{port}"),
    ])
    .env("RAYON_NUM_THREADS", "1");
    let robot = Proc::spawn(cmd);
    let (ok, seen) = robot.wait_line(Duration::from_secs(120), |l| {
        l.starts_with("sitescan robot: listening on").then_some(())
    });
    assert!(ok.is_some(), "the robot did not start on {port}: {seen:#?}");
    robot
}

/// Sends a WebSocket upgrade request with these extra header lines to `path`; returns the status
/// code and the response head.
pub fn raw_upgrade(port: u16, path: &str, headers: &[&str]) -> (u16, String) {
    let mut s = TcpStream::connect(("127.0.0.1", port)).expect("connect to the server");
    s.set_read_timeout(Some(Duration::from_secs(10)))
        .expect("timeout");
    let mut req = format!(
        "GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Version: 13\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
    );
    for h in headers {
        req.push_str(h);
        req.push_str("\r\n");
    }
    req.push_str("\r\n");
    s.write_all(req.as_bytes()).expect("send the upgrade");
    let mut head = Vec::new();
    let mut buf = [0u8; 1];
    while !head.ends_with(b"\r\n\r\n") && head.len() < 16 * 1024 {
        match s.read(&mut buf) {
            Ok(1) => head.push(buf[0]),
            _ => break,
        }
    }
    let head = String::from_utf8_lossy(&head).into_owned();
    let code = head
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    (code, head)
}

/// Runs `sitescan connect URL --json ...` and returns its JSON report.
pub fn connect_json(url: &str, extra: &[&str]) -> serde_json::Value {
    let out = sitescan()
        .args(["connect", url, "--json"])
        .args(extra)
        .output()
        .expect("run sitescan connect");
    let text = String::from_utf8_lossy(&out.stdout);
    serde_json::from_str(&text).unwrap_or_else(|e| {
        panic!(
            "connect printed no JSON ({e}): stdout {text}\nstderr {}",
            String::from_utf8_lossy(&out.stderr)
        )
    })
}

/// Per topic counts of a `connect` report.
pub fn topic_counts(report: &serde_json::Value) -> std::collections::BTreeMap<String, u64> {
    report["topics"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|t| Some((t["topic"].as_str()?.to_string(), t["count"].as_u64()?)))
                .collect()
        })
        .unwrap_or_default()
}

/// Starts `sitescan serve FILE` on a free loopback port (extra args appended).
pub fn start_serve(file: &Path, extra: &[&str]) -> (Proc, u16) {
    let mut cmd = sitescan();
    cmd.arg("serve")
        .arg(file)
        .args(["--listen", "127.0.0.1:0"])
        .args(extra);
    let server = Proc::spawn(cmd);
    let (port, seen) = server.wait_line(Duration::from_secs(30), |l| {
        l.strip_prefix("sitescan serve: listening on ws://127.0.0.1:")
            .and_then(|p| p.trim().parse::<u16>().ok())
    });
    let port = port.unwrap_or_else(|| panic!("sitescan serve did not start: {seen:#?}"));
    (server, port)
}
