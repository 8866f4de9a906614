//! `sitescan robot` behind the live link: the upgrade rules (both subprotocol names, tokens,
//! loopback), the protocol's real clients (`mcap-record`, `publish-client` of npm
//! `@foxglove/ws-protocol-examples`), operator commands and their acknowledgements, malformed
//! frames, and the workstation client riding out a robot restart.

use std::net::TcpStream;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use crate::link_support::*;
use sitescan_core::io::Recording;
use sitescan_core::link::frame::encode_client_message_data;
use sitescan_core::link::{
    ClientChannel, ClientMessage, ServerBinary, ServerMessage, Subscription,
};
use tungstenite::client::IntoClientRequest;
use tungstenite::{Message, WebSocket};

fn scratch(name: &str) -> std::path::PathBuf {
    let d = repo_root().join("target/test-scratch").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch dir");
    d
}

#[test]
fn a_listen_beyond_loopback_without_a_token_is_refused() {
    let out = sitescan()
        .args([
            "robot",
            "--site",
            "3",
            "--listen",
            "0.0.0.0:0",
            "--duration",
            "1",
        ])
        .output()
        .expect("run sitescan robot");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("needs --token"), "{err}");
}

#[test]
fn upgrade_accepts_both_subprotocol_names_and_refuses_others() {
    let (_robot, port) = start_robot(&[]);
    for name in ["foxglove.websocket.v1", "foxglove.sdk.v1"] {
        let (code, head) = raw_upgrade(port, "/", &[&format!("Sec-WebSocket-Protocol: {name}")]);
        assert_eq!(code, 101, "{head}");
        assert!(
            head.to_ascii_lowercase()
                .contains(&format!("sec-websocket-protocol: {name}")),
            "{head}"
        );
    }
    let (code, head) = raw_upgrade(port, "/", &["Sec-WebSocket-Protocol: foxglove.sdk.v1.1"]);
    assert_eq!(code, 400, "{head}");
    let (code, head) = raw_upgrade(port, "/", &[]);
    assert_eq!(code, 400, "{head}");
}

#[test]
fn upgrade_without_the_token_is_refused_and_with_it_accepted() {
    let (_robot, port) = start_robot(&["--token", "s3cret"]);
    let proto = "Sec-WebSocket-Protocol: foxglove.websocket.v1";
    assert_eq!(raw_upgrade(port, "/", &[proto]).0, 401);
    assert_eq!(
        raw_upgrade(port, "/", &[proto, "Authorization: Bearer wrong"]).0,
        401
    );
    assert_eq!(
        raw_upgrade(port, "/", &[proto, "Authorization: Bearer s3cret"]).0,
        101
    );
    assert_eq!(raw_upgrade(port, "/?token=s3cret", &[proto]).0, 101);
    // The workstation's client sends the token as a bearer header.
    let url = format!("ws://127.0.0.1:{port}");
    let report = connect_json(&url, &["--duration", "3", "--token", "s3cret"]);
    assert_eq!(report["connects"], 1, "{report:#}");
}

#[test]
fn mcap_record_of_the_robot_reads_back_with_the_served_topics() {
    let Some(modules) = node_peers_or_skip("mcap-record peer") else {
        return;
    };
    let (robot, port) = start_robot(&[]);
    let dir = scratch("link_mcap_record");
    let file = dir.join("robot.mcap");
    // mcap-record attaches its serverInfo and advertise handlers only after its "open" promise
    // resolves; when the server's first frames come in the same read as the 101 (which happens
    // on a loaded machine) the peer misses them and waits forever. So a recorder that has not
    // subscribed within 20 s is restarted, at most three times; the server is the same one.
    let mut attempts = Vec::new();
    let mut rec = None;
    for _ in 0..3 {
        let _ = std::fs::remove_file(&file);
        let candidate = Proc::spawn(node_example(
            &modules,
            &[
                "mcap-record",
                &format!("ws://127.0.0.1:{port}"),
                "-o",
                file.to_str().unwrap(),
            ],
        ));
        let (subscribed, seen) = candidate.wait_line(Duration::from_secs(20), |l| {
            l.contains("subscribing to /sitescan/operator_ack")
                .then_some(())
        });
        if subscribed.is_some() {
            rec = Some(candidate);
            break;
        }
        attempts.push(seen);
    }
    let Some(mut rec) = rec else {
        panic!(
            "mcap-record never subscribed: {attempts:#?}\nthe robot said: {:#?}",
            robot.drain()
        );
    };
    // Record a few seconds once it has subscribed to everything.
    std::thread::sleep(Duration::from_secs(5));
    rec.interrupt(Duration::from_secs(20));
    let out = sitescan()
        .args(["info", file.to_str().unwrap(), "--json"])
        .output()
        .expect("sitescan info");
    let info: serde_json::Value = serde_json::from_slice(&out.stdout).expect("info prints JSON");
    let topics: Vec<&str> = info["topics"]
        .as_array()
        .expect("topics")
        .iter()
        .filter_map(|t| t["topic"].as_str())
        .collect();
    for want in [
        "/imu/data",
        "/lio_sam/mapping/odometry",
        "/lio_sam/mapping/cloud_registered_raw",
        "/os_cloud_node/points",
        "/tf",
        "/sitescan/mission/state",
        "/sitescan/operator_ack",
    ] {
        assert!(topics.contains(&want), "{want} not recorded: {info:#}");
    }
    let imu = info["topics"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["topic"] == "/imu/data")
        .unwrap();
    assert!(imu["count"].as_u64().unwrap() > 100, "{imu:#}");
    assert_eq!(imu["type"], "sensor_msgs/msg/Imu");
    // Every ROS message the robot served decodes.
    let recording = Recording::open(&file).expect("open");
    assert_eq!(recording.messages().filter(|m| m.is_err()).count(), 0);
}

#[test]
fn perf_test_client_receives_every_topic_at_the_served_rates() {
    let Some(modules) = node_peers_or_skip("perf-test-client peer") else {
        return;
    };
    let (robot, port) = start_robot(&[]);
    let mut client = Proc::spawn(node_example(
        &modules,
        &["perf-test-client", &format!("ws://127.0.0.1:{port}")],
    ));
    let (connected, seen) = robot.wait_line(Duration::from_secs(60), |l| {
        l.contains("connected from").then_some(())
    });
    assert!(
        connected.is_some(),
        "perf-test-client never connected: {seen:#?}"
    );
    let listened = Instant::now();
    std::thread::sleep(Duration::from_secs(8));
    // On SIGINT it prints one table row per subscribed topic: | topic | msgs | kB |.
    client.interrupt(Duration::from_secs(20));
    let listened_s = listened.elapsed().as_secs_f64();
    let lines = client.drain();
    let mut counts = std::collections::BTreeMap::new();
    for line in &lines {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        if let [_, topic, msgs, _kb, _] = cells.as_slice()
            && topic.starts_with('/')
            && let Ok(n) = msgs.parse::<u64>()
        {
            counts.insert(topic.to_string(), n);
        }
    }
    for topic in [
        "/os_cloud_node/points",
        "/lio_sam/mapping/cloud_registered_raw",
        "/lio_sam/mapping/odometry",
        "/imu/data",
        "/tf",
        "/sitescan/mission/state",
    ] {
        assert!(
            counts.get(topic).is_some_and(|&n| n > 0),
            "{topic} not received: {lines:#?}"
        );
    }
    // The robot's clock runs at real time at most, so over the listening time the counts can
    // not exceed the served rates (IMU 200 Hz, odometry 10 Hz; a margin for the connection's
    // start), and the IMU arrives at some rate even on a loaded machine.
    let imu = counts["/imu/data"] as f64;
    let odom = counts["/lio_sam/mapping/odometry"] as f64;
    assert!(
        imu <= 200.0 * (listened_s + 3.0),
        "{imu} IMU messages in {listened_s:.1} s"
    );
    assert!(
        odom <= 10.0 * (listened_s + 3.0),
        "{odom} odometry messages in {listened_s:.1} s"
    );
    assert!(imu >= 50.0, "{imu} IMU messages in {listened_s:.1} s");
}

#[test]
fn publish_client_reaches_the_robot() {
    let Some(modules) = node_peers_or_skip("publish-client peer") else {
        return;
    };
    let (robot, port) = start_robot(&[]);
    let mut client = Proc::spawn(node_example(
        &modules,
        &["publish-client", &format!("ws://127.0.0.1:{port}")],
    ));
    let (heard, seen) = robot.wait_line(Duration::from_secs(30), |l| {
        l.contains("publishes on /chatter").then_some(())
    });
    client.interrupt(Duration::from_secs(5));
    assert!(heard.is_some(), "the robot never heard /chatter: {seen:#?}");
}

#[test]
fn operator_commands_are_acknowledged_and_bad_ones_refused_with_a_reason() {
    let (_robot, port) = start_robot(&[]);
    let report = connect_json(
        &format!("ws://127.0.0.1:{port}"),
        &[
            "--duration",
            "6",
            "--command",
            r#"{"id":"pause-1","command":"pause"}"#,
            "--command",
            r#"{"id":"approve-404","command":"approve","scaffold":404}"#,
        ],
    );
    let acks = report["acks"].as_array().expect("acks");
    let find = |id: &str| acks.iter().find(|a| a["id"] == id);
    let pause = find("pause-1").unwrap_or_else(|| panic!("no ack of pause-1: {report:#}"));
    assert_eq!(pause["accepted"], true, "{report:#}");
    let approve =
        find("approve-404").unwrap_or_else(|| panic!("no ack of approve-404: {report:#}"));
    assert_eq!(approve["accepted"], false, "{report:#}");
    assert!(
        !approve["reason"].as_str().unwrap_or("").is_empty(),
        "{report:#}"
    );
    assert_eq!(
        report["pending"].as_array().map(Vec::len),
        Some(0),
        "{report:#}"
    );
}

fn ws_connect(port: u16) -> WebSocket<TcpStream> {
    let mut req = format!("ws://127.0.0.1:{port}")
        .into_client_request()
        .expect("request");
    req.headers_mut().insert(
        "sec-websocket-protocol",
        "foxglove.websocket.v1".parse().unwrap(),
    );
    let stream = TcpStream::connect(("127.0.0.1", port)).expect("connect");
    stream
        .set_read_timeout(Some(Duration::from_secs(10)))
        .unwrap();
    tungstenite::client::client(req, stream).expect("upgrade").0
}

#[test]
fn malformed_frames_are_skipped_and_the_robot_still_answers() {
    let (_robot, port) = start_robot(&[]);
    let mut ws = ws_connect(port);
    // serverInfo, then the advertisement of the robot's channels.
    let mut ack_channel = None;
    let end = Instant::now() + Duration::from_secs(10);
    while ack_channel.is_none() && Instant::now() < end {
        if let Ok(Message::Text(t)) = ws.read()
            && let Ok(ServerMessage::Advertise { channels }) = ServerMessage::parse(t.as_str())
        {
            ack_channel = channels
                .iter()
                .find(|c| c.topic == "/sitescan/operator_ack")
                .map(|c| c.id);
        }
    }
    let ack_channel = ack_channel.expect("the robot advertises /sitescan/operator_ack");
    for bad in [
        vec![],
        vec![0x01, 0x00],
        vec![0xff, 1, 2, 3],
        vec![0x01, 9, 0, 0, 0, 1],
    ] {
        ws.send(Message::binary(bad)).expect("send");
    }
    for bad in [
        "nonsense",
        r#"{"op":"subscribe","subscriptions":"x"}"#,
        r#"{"no":"op"}"#,
    ] {
        ws.send(Message::text(bad)).expect("send");
    }
    let subscribe = ClientMessage::Subscribe {
        subscriptions: vec![Subscription {
            id: 5,
            channel_id: ack_channel,
        }],
    };
    ws.send(Message::text(subscribe.to_json())).expect("send");
    let advertise = ClientMessage::Advertise {
        channels: vec![ClientChannel {
            id: 3,
            topic: "/sitescan/operator".into(),
            encoding: "json".into(),
            schema_name: "sitescan/OperatorCommand".into(),
            schema: None,
            schema_encoding: None,
        }],
    };
    ws.send(Message::text(advertise.to_json())).expect("send");
    ws.send(Message::binary(encode_client_message_data(3, b"{not json")))
        .expect("send");
    ws.send(Message::binary(encode_client_message_data(
        3,
        br#"{"id":"after-garbage","command":"replan"}"#,
    )))
    .expect("send");
    let mut statuses = 0;
    let mut ack = None;
    let end = Instant::now() + Duration::from_secs(20);
    while ack.is_none() && Instant::now() < end {
        match ws.read() {
            Ok(Message::Binary(b)) => {
                if let Ok(ServerBinary::MessageData {
                    subscription_id: 5,
                    payload,
                    ..
                }) = ServerBinary::decode(&b)
                {
                    ack = Some(String::from_utf8_lossy(payload).into_owned());
                }
            }
            Ok(Message::Text(t)) => {
                if matches!(
                    ServerMessage::parse(t.as_str()),
                    Ok(ServerMessage::Status { .. })
                ) {
                    statuses += 1;
                }
            }
            Ok(_) => {}
            Err(e) => panic!("the robot closed the link after malformed frames: {e}"),
        }
    }
    let ack = ack.expect("the command after the garbage is acknowledged");
    assert!(ack.contains(r#""id":"after-garbage""#), "{ack}");
    assert!(
        statuses >= 3,
        "malformed input is reported back as status: {statuses}"
    );
}

#[test]
fn client_reconnects_and_resubscribes_when_the_robot_restarts() {
    let port = free_port();
    let mut robot = start_robot_on(port);
    let dir = scratch("link_reconnect");
    let record = dir.join("live.mcap");
    let mut cmd = sitescan();
    cmd.args([
        "connect",
        &format!("ws://127.0.0.1:{port}"),
        "--json",
        "--duration",
        "25",
        "--record",
        record.to_str().unwrap(),
    ]);
    let client = Proc::spawn(cmd);
    std::thread::sleep(Duration::from_secs(5));
    robot.kill();
    std::thread::sleep(Duration::from_secs(2));
    let restarted_ns = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64;
    let _robot2 = start_robot_on(port);
    let mut client = client;
    let end = Instant::now() + Duration::from_secs(60);
    while client.child.try_wait().ok().flatten().is_none() && Instant::now() < end {
        std::thread::sleep(Duration::from_millis(100));
    }
    let text: Vec<String> = client.drain();
    let json_start = text
        .iter()
        .position(|l| l.starts_with('{'))
        .expect("a report");
    let report: serde_json::Value =
        serde_json::from_str(&text[json_start..].join("\n")).expect("JSON report");
    assert!(report["connects"].as_u64().unwrap() >= 2, "{report:#}");
    assert!(
        !report["disconnects"].as_array().unwrap().is_empty(),
        "{report:#}"
    );
    // Messages stamped after the restart arrived: the client subscribed again.
    let rec = Recording::open(&record).expect("the live recording");
    let after = rec
        .raw_messages()
        .filter_map(Result::ok)
        .filter(|m| m.log_time_ns > restarted_ns)
        .count();
    assert!(
        after > 10,
        "only {after} messages after the restart: {report:#}"
    );
}

#[test]
fn a_server_that_sends_garbage_does_not_stop_the_client() {
    // A minimal server of our own: serverInfo, one channel, garbage, then good messages.
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    let server = std::thread::spawn(move || {
        let (stream, _) = listener.accept().unwrap();
        let callback = |_: &tungstenite::handshake::server::Request,
                        mut resp: tungstenite::handshake::server::Response| {
            resp.headers_mut().insert(
                "sec-websocket-protocol",
                "foxglove.websocket.v1".parse().unwrap(),
            );
            Ok(resp)
        };
        let mut ws = tungstenite::accept_hdr(stream, callback).unwrap();
        ws.send(Message::text(
            r#"{"op":"serverInfo","name":"garbage","capabilities":[]}"#,
        ))
        .unwrap();
        ws.send(Message::text(r#"{"op":"advertise","channels":[{"id":1,"topic":"/chatter","encoding":"json","schemaName":"std_msgs/String","schema":"{}"}]}"#)).unwrap();
        // Wait for the subscription.
        let sub = loop {
            if let Message::Text(t) = ws.read().unwrap()
                && let Ok(ClientMessage::Subscribe { subscriptions }) =
                    ClientMessage::parse(t.as_str())
            {
                break subscriptions[0].id;
            }
        };
        ws.send(Message::text("{ broken")).unwrap();
        ws.send(Message::binary(vec![1u8, 2])).unwrap();
        ws.send(Message::binary(
            sitescan_core::link::frame::encode_message_data(sub, 1, b"{oops"),
        ))
        .unwrap();
        ws.send(Message::binary(
            sitescan_core::link::frame::encode_message_data(77, 1, b"{}"),
        ))
        .unwrap();
        for i in 0..10 {
            let payload = format!(r#"{{"data":"hello {i}"}}"#);
            ws.send(Message::binary(
                sitescan_core::link::frame::encode_message_data(sub, i, payload.as_bytes()),
            ))
            .unwrap();
        }
        std::thread::sleep(Duration::from_millis(500));
        let _ = ws.close(None);
    });
    let report = connect_json(
        &format!("ws://127.0.0.1:{port}"),
        &["--all", "--once", "--duration", "20"],
    );
    server.join().expect("server thread");
    assert_eq!(report["topics"][0]["topic"], "/chatter", "{report:#}");
    // 10 good ones plus the one whose JSON is broken (counted, reported as a decode error).
    assert_eq!(report["topics"][0]["count"], 11, "{report:#}");
    assert_eq!(report["topics"][0]["decode_errors"], 1, "{report:#}");
    assert_eq!(report["malformed"], 4, "{report:#}");
}
