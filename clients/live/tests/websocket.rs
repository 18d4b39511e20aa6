//! The live view end to end (feature `foxglove`): a fake stack publishes in a private domain,
//! the live view serves it on an ephemeral port, and a real WebSocket client speaking the
//! Foxglove protocol checks what a Foxglove app would get: `serverInfo`, the advertised
//! channels with their encodings and schemas, and — after `subscribe` — binary message frames
//! (opcode 1) carrying the values that were published. Then the binary itself: it serves until
//! SIGTERM and exits 0, and refuses bad arguments with exit 2.
#![cfg(feature = "foxglove")]
#![allow(clippy::unwrap_used)]

mod common;

use std::collections::HashMap;
use std::io::{BufRead, BufReader};
use std::net::{SocketAddr, TcpStream};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use bilbo_live::server::LiveServer;
use bilbo_live::topics;
use bilbo_shm_types::domain::{remove_global_mgmt_files, unique_test_prefix};
use bilbo_shm_types::{Arm, open, qos};
use common::{FakeStack, LiveLoop, WATCHDOG};
use foxglove::Decode;
use foxglove::schemas::{Log, PointCloud};
use serde_json::{Value, json};
use tungstenite::client::IntoClientRequest;
use tungstenite::http::HeaderValue;
use tungstenite::{Message, WebSocket};

/// The subprotocol the test client offers (the Foxglove app offers it too).
const SUBPROTOCOL: &str = "foxglove.sdk.v1";

/// A minimal Foxglove WebSocket client.
struct Client {
    ws: WebSocket<TcpStream>,
    server_info: Option<Value>,
    /// Advertised channels by topic.
    channels: HashMap<String, Value>,
    /// Subscription id → topic.
    subscriptions: HashMap<u32, String>,
}

/// One message data frame.
struct Data {
    topic: String,
    payload: Vec<u8>,
}

impl Client {
    fn connect(addr: SocketAddr) -> Client {
        let stream = TcpStream::connect(addr).unwrap();
        let mut request = format!("ws://{addr}").into_client_request().unwrap();
        request.headers_mut().insert(
            "Sec-WebSocket-Protocol",
            HeaderValue::from_static(SUBPROTOCOL),
        );
        let (ws, response) = tungstenite::client(request, stream).unwrap();
        assert_eq!(
            response.headers().get("Sec-WebSocket-Protocol").unwrap(),
            SUBPROTOCOL,
            "the server accepted the Foxglove subprotocol"
        );
        // Short reads from here on, so the test can keep publishing while it waits.
        ws.get_ref()
            .set_read_timeout(Some(Duration::from_millis(20)))
            .unwrap();
        Client {
            ws,
            server_info: None,
            channels: HashMap::new(),
            subscriptions: HashMap::new(),
        }
    }

    /// Reads what arrived within one short timeout: control messages are filed, message data
    /// frames returned.
    fn poll(&mut self) -> Vec<Data> {
        let mut data = Vec::new();
        loop {
            match self.ws.read() {
                Ok(Message::Text(text)) => {
                    let v: Value = serde_json::from_str(text.as_str()).unwrap();
                    match v["op"].as_str() {
                        Some("serverInfo") => self.server_info = Some(v),
                        Some("advertise") => {
                            for c in v["channels"].as_array().unwrap() {
                                let topic = c["topic"].as_str().unwrap().to_owned();
                                self.channels.insert(topic, c.clone());
                            }
                        }
                        _ => {}
                    }
                }
                Ok(Message::Binary(bytes)) => {
                    assert_eq!(bytes[0], 1, "opcode 1: message data");
                    let id = u32::from_le_bytes(bytes[1..5].try_into().unwrap());
                    let topic = self.subscriptions[&id].clone();
                    data.push(Data {
                        topic,
                        payload: bytes[13..].to_vec(),
                    });
                }
                Ok(_) => {}
                Err(tungstenite::Error::Io(e))
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) =>
                {
                    return data;
                }
                Err(e) => panic!("the WebSocket failed: {e}"),
            }
        }
    }

    /// Waits until every topic in `topics` is advertised.
    fn wait_for_channels(&mut self, topics: &[&str]) {
        let started = Instant::now();
        while !topics.iter().all(|t| self.channels.contains_key(*t)) {
            assert!(
                started.elapsed() < WATCHDOG,
                "advertised only {:?}",
                self.channels.keys().collect::<Vec<_>>()
            );
            self.poll();
        }
    }

    /// Closes the connection the way the Foxglove app does (a close handshake), waiting a
    /// little for the server's reply.
    fn close(mut self) {
        if self.ws.close(None).is_err() {
            return;
        }
        let started = Instant::now();
        while started.elapsed() < Duration::from_secs(2) {
            match self.ws.read() {
                Err(tungstenite::Error::ConnectionClosed | tungstenite::Error::AlreadyClosed) => {
                    return;
                }
                Err(tungstenite::Error::Io(e))
                    if e.kind() != std::io::ErrorKind::WouldBlock
                        && e.kind() != std::io::ErrorKind::TimedOut =>
                {
                    return;
                }
                _ => {}
            }
        }
    }

    fn subscribe(&mut self, topics: &[&str]) {
        let mut subs = Vec::new();
        for (i, topic) in topics.iter().enumerate() {
            let id = i as u32 + 1;
            let channel = self.channels[*topic]["id"].as_u64().unwrap();
            subs.push(json!({"id": id, "channelId": channel}));
            self.subscriptions.insert(id, (*topic).to_owned());
        }
        let msg = json!({"op": "subscribe", "subscriptions": subs}).to_string();
        self.ws.send(Message::text(msg)).unwrap();
    }
}

const ALL_TOPICS: [&str; 9] = [
    topics::ARM_LEFT,
    topics::ARM_RIGHT,
    topics::MARKERS,
    topics::METRICS,
    topics::EVENTS,
    topics::LOG,
    topics::STATUS,
    topics::LIVE,
    topics::FRAMES,
];

#[test]
fn a_foxglove_client_gets_the_channels_and_the_stacks_values() {
    let stack = FakeStack::new();
    let left = stack.arm(Arm::Left);
    let metrics = stack.publisher(open::bag_metrics, &qos::BAG_METRICS);
    let markers = stack.publisher(open::markers, &qos::MARKERS);
    let events = stack.publisher(open::events, &qos::EVENTS);
    let (server, sink) = LiveServer::start("127.0.0.1:0".parse().unwrap(), "test stack").unwrap();
    assert_ne!(server.addr().port(), 0, "an ephemeral port was chosen");
    let live = LiveLoop::start(stack.options(Duration::from_millis(20)), sink);

    let mut client = Client::connect(server.addr());
    client.wait_for_channels(&ALL_TOPICS);
    let info = client.server_info.clone().unwrap();
    assert_eq!(info["name"], "test stack");

    for t in [
        topics::ARM_LEFT,
        topics::METRICS,
        topics::EVENTS,
        topics::LIVE,
    ] {
        let c = &client.channels[t];
        assert_eq!(c["encoding"], "json", "{t}");
        assert_eq!(c["schemaEncoding"], "jsonschema", "{t}");
        assert!(
            c["schemaName"].as_str().unwrap().starts_with("bilbo.live."),
            "{t}"
        );
        let schema: Value = serde_json::from_str(c["schema"].as_str().unwrap()).unwrap();
        assert_eq!(schema["type"], "object", "{t}");
    }
    assert_eq!(
        client.channels[topics::METRICS]["schema"]
            .as_str()
            .map(|s| s.contains("\"targets\"")),
        Some(true)
    );
    for (t, schema) in [
        (topics::MARKERS, "foxglove.PointCloud"),
        (topics::LOG, "foxglove.Log"),
        (topics::FRAMES, "foxglove.FrameTransforms"),
    ] {
        assert_eq!(client.channels[t]["encoding"], "protobuf", "{t}");
        assert_eq!(client.channels[t]["schemaName"], schema, "{t}");
    }

    let wanted = [
        topics::ARM_LEFT,
        topics::METRICS,
        topics::MARKERS,
        topics::EVENTS,
        topics::LOG,
        topics::LIVE,
    ];
    client.subscribe(&wanted);
    metrics.wait_for_subscriber();
    markers.wait_for_subscriber();
    events.wait_for_subscriber();
    // One corrupt sample first: it must be counted and never shown.
    metrics.send(common::corrupt_metrics(1));

    let points = [[0.05, 1.25, -0.4], [0.1, 1.2, -0.35], [-0.2, 1.3, 0.0]];
    let mut got: HashMap<String, Vec<Vec<u8>>> = HashMap::new();
    let mut seq = 0;
    let started = Instant::now();
    let complete = |got: &HashMap<String, Vec<Vec<u8>>>| {
        let stats_counted = got.get(topics::LIVE).is_some_and(|all| {
            all.iter().any(|p| {
                let v: Value = serde_json::from_slice(p).unwrap();
                v["sources"][3]["invalid"] == 1
            })
        });
        stats_counted && wanted.iter().all(|t| got.contains_key(*t))
    };
    while !complete(&got) {
        assert!(
            started.elapsed() < WATCHDOG,
            "got only {:?}",
            got.keys().collect::<Vec<_>>()
        );
        seq += 1;
        left.write(common::arm_state(Arm::Left, seq, 0.3));
        // A client that subscribed a moment after the live view's subscriber appeared may
        // miss a sample; the stack keeps publishing, as a real one does.
        if seq % 3 == 0 {
            metrics.send(common::metrics(seq, 0.64, 0.71, 1.15));
            markers.send(common::marker_frame(seq, &points));
        }
        if seq % 10 == 0 {
            events.send(common::episode_started(seq, 4));
        }
        for d in client.poll() {
            got.entry(d.topic).or_default().push(d.payload);
        }
    }

    let arm: Value = serde_json::from_slice(&got[topics::ARM_LEFT][0]).unwrap();
    let state = common::arm_state(Arm::Left, arm["seq"].as_u64().unwrap(), 0.3);
    assert_eq!(arm["arm"], "left");
    assert_eq!(arm["position"], json!(state.q));
    assert_eq!(arm["velocity"], json!(state.dq));

    for p in &got[topics::METRICS] {
        let m: Value = serde_json::from_slice(p).unwrap();
        assert_ne!(m["frame_number"], 1, "the corrupt sample was shown");
        assert_eq!(m["area_ratio"], 0.64);
        assert_eq!(m["volume_ratio"], 0.71);
        assert_eq!(m["elongation"], 1.15);
        assert_eq!(m["targets"]["area_ratio"], 0.6);
        assert_eq!(m["targets"]["volume_ratio"], 0.7);
        assert_eq!(m["targets"]["elongation_max"], 1.2);
    }

    let cloud = PointCloud::decode(got[topics::MARKERS][0].as_slice()).unwrap();
    assert_eq!(cloud.frame_id, "mocap");
    assert_eq!(cloud.point_stride, 24);
    let names: Vec<&str> = cloud.fields.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, ["x", "y", "z"]);
    assert_eq!(cloud.data.len(), points.len() * 24);
    for (i, p) in points.iter().enumerate() {
        for (axis, field) in cloud.fields.iter().enumerate() {
            let at = i * 24 + field.offset as usize;
            let v = f64::from_le_bytes(cloud.data[at..at + 8].try_into().unwrap());
            assert_eq!(v, p[axis], "point {i} {}", field.name);
        }
    }

    let event: Value = serde_json::from_slice(&got[topics::EVENTS][0]).unwrap();
    assert_eq!(event["kind"], "episode_started");
    assert_eq!(event["episode_id"], 4);
    assert_eq!(event["text"], "bag A, hard, opt");
    let log = Log::decode(got[topics::LOG][0].as_slice()).unwrap();
    assert!(log.message.contains("episode_started"), "{}", log.message);
    assert!(log.message.ends_with("bag A, hard, opt"), "{}", log.message);
    assert_eq!(log.level, foxglove::schemas::log::Level::Info as i32);

    let stats: Value = got[topics::LIVE]
        .iter()
        .map(|p| serde_json::from_slice::<Value>(p).unwrap())
        .find(|v| v["sources"][3]["invalid"] == 1)
        .unwrap();
    assert_eq!(stats["sources"][3]["service"], "bag_metrics");
    let why = stats["sources"][3]["last_error"].as_str().unwrap();
    assert!(why.contains("area_ratio"), "{why}");

    client.close();
    live.stop();
    server.stop();
}

/// Runs `bilbo-live` with `args`.
fn bilbo_live(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_bilbo-live"));
    c.args(args).env("RUST_LOG", "warn");
    c
}

/// The child process, killed if the test ends before it exited.
struct Child(std::process::Child);

impl Drop for Child {
    fn drop(&mut self) {
        if self.0.try_wait().ok().flatten().is_none() {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
}

#[test]
fn the_binary_serves_until_sigterm_and_exits_0() {
    let domain = unique_test_prefix();
    let mut child = Child(
        bilbo_live(&["--domain", &domain, "--bind", "127.0.0.1:0", "--rate", "20"])
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap(),
    );
    let mut first = String::new();
    BufReader::new(child.0.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    let url = first
        .split_whitespace()
        .find(|w| w.starts_with("ws://"))
        .unwrap_or_else(|| panic!("no URL in {first:?}"));
    let addr: SocketAddr = url.trim_start_matches("ws://").parse().unwrap();

    let mut client = Client::connect(addr);
    client.wait_for_channels(&ALL_TOPICS);
    let name = client.server_info.as_ref().unwrap()["name"].clone();
    assert!(name.as_str().unwrap().contains(&domain), "{name}");
    client.close();

    let killed = Command::new("kill")
        .args(["-TERM", &child.0.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let started = Instant::now();
    let status = loop {
        if let Some(s) = child.0.try_wait().unwrap() {
            break s;
        }
        assert!(
            started.elapsed() < WATCHDOG,
            "bilbo-live did not stop on SIGTERM"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    assert_eq!(status.code(), Some(0));
    let _ = remove_global_mgmt_files(&domain);
}

#[test]
fn bad_arguments_exit_2_naming_the_flag() {
    for (args, says) in [
        (&["--rate", "0"][..], "--rate 0"),
        (&["--rate", "5000"][..], "--rate 5000"),
        (&["--prefix", "a//b"][..], "--prefix"),
        (&["--bind", "localhost"][..], "--bind"),
        (
            &["--set", "episode.open_area_ratio=lots"][..],
            "episode.open_area_ratio",
        ),
    ] {
        let out = bilbo_live(args).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(says), "{args:?}: {stderr}");
    }
}
