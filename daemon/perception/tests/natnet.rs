//! Live NatNet end to end over loopback: a synthetic NatNet server in the test (UDP on
//! 127.0.0.1, answering NAT_CONNECT with SERVERINFO and streaming frame-of-data packets written
//! byte by byte from the SDK layout) → `bilbo-natnet` → `bilbo-perception` → bag metrics
//! received by the test on iceoryx2, checked against `compute_metrics` of the same markers.
//! Garbage packets, packets from another address, NaN frames and repeated frames are counted
//! and dropped; both processes survive. NatNet 3.1 (multicast), 4.0 (both frame-suffix
//! layouts) and 4.1 (unicast) are streamed.
#![allow(clippy::unwrap_used)]

mod common;

use std::net::{Ipv4Addr, SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use bilbo_metrics::{BagProfile, MetricsConfig, compute_metrics};
use bilbo_mocap::MARKER_UNLABELED;
use bilbo_mocap::natnet_synthetic::{
    SyntheticFrame, SyntheticLayout, SyntheticMarker, server_info_datagram,
};
use bilbo_perception::to_wire;
use bilbo_shm_types::domain::{domain_config, unique_test_prefix};
use bilbo_shm_types::{
    BagMetricsMsg, HealthStatus, MarkerFrame, MarkerSource, ProcessKind, ServiceNames, open,
};
use common::{ChildGuard, DomainCleanup, heartbeat_with, receive_until, round_rim, wait_until};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::{NodeBuilder, PortFactory, ipc};

const FREQ: u64 = 10_000_000;
/// The server reports 1.5 ms from mid-exposure to transmit.
const LATENCY_TICKS: u64 = 15_000;
const LATENCY_NS: u64 = 1_500_000;
const GROUP: Ipv4Addr = Ipv4Addr::new(239, 255, 42, 99);

fn monotonic_ns() -> u64 {
    let t = rustix::time::clock_gettime(rustix::time::ClockId::Monotonic);
    t.tv_sec as u64 * 1_000_000_000 + t.tv_nsec as u64
}

/// A NatNet server on 127.0.0.1: its command socket answers NAT_CONNECT (in a thread) and
/// counts keep-alives and disconnects; frames go to the connected client (unicast) or to the
/// group (multicast, from a socket bound to 127.0.0.1 so they travel over loopback).
struct SyntheticServer {
    command: UdpSocket,
    multicast_port: Option<u16>,
    data: UdpSocket,
    client: Arc<Mutex<Option<SocketAddr>>>,
    connects: Arc<AtomicU64>,
    keepalives: Arc<AtomicU64>,
    disconnects: Arc<AtomicU64>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl SyntheticServer {
    fn start(version: [u8; 4], multicast_port: Option<u16>) -> SyntheticServer {
        let command = UdpSocket::bind("127.0.0.1:0").unwrap();
        command
            .set_read_timeout(Some(Duration::from_millis(20)))
            .unwrap();
        let info = server_info_datagram(
            "Motive (synthetic)",
            version,
            FREQ,
            multicast_port.unwrap_or(1511),
            multicast_port.map(|_| GROUP.octets()),
        );
        let client = Arc::new(Mutex::new(None));
        let connects = Arc::new(AtomicU64::new(0));
        let keepalives = Arc::new(AtomicU64::new(0));
        let disconnects = Arc::new(AtomicU64::new(0));
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let socket = command.try_clone().unwrap();
            let (client, connects, keepalives, disconnects, stop) = (
                Arc::clone(&client),
                Arc::clone(&connects),
                Arc::clone(&keepalives),
                Arc::clone(&disconnects),
                Arc::clone(&stop),
            );
            std::thread::spawn(move || {
                let mut buf = [0u8; 2048];
                while !stop.load(Ordering::Relaxed) {
                    let Ok((len, from)) = socket.recv_from(&mut buf) else {
                        continue;
                    };
                    if len < 2 {
                        continue;
                    }
                    match u16::from_le_bytes([buf[0], buf[1]]) {
                        0 => {
                            socket.send_to(&info, from).unwrap();
                            *client.lock().unwrap() = Some(from);
                            connects.fetch_add(1, Ordering::Relaxed);
                        }
                        9 => {
                            disconnects.fetch_add(1, Ordering::Relaxed);
                        }
                        10 => {
                            keepalives.fetch_add(1, Ordering::Relaxed);
                        }
                        _ => {}
                    }
                }
            })
        };
        SyntheticServer {
            command,
            multicast_port,
            data: UdpSocket::bind("127.0.0.1:0").unwrap(),
            client,
            connects,
            keepalives,
            disconnects,
            stop,
            thread: Some(thread),
        }
    }

    fn address(&self) -> String {
        self.command.local_addr().unwrap().to_string()
    }

    fn client(&self) -> Option<SocketAddr> {
        *self.client.lock().unwrap()
    }

    /// Where frames go: the connected client, or the multicast group.
    fn destination(&self) -> SocketAddr {
        match self.multicast_port {
            Some(port) => SocketAddr::from((GROUP, port)),
            None => self.client().expect("a connected client"),
        }
    }

    /// Sends a datagram as the server would.
    fn send(&self, datagram: &[u8]) {
        let socket = match self.multicast_port {
            Some(_) => &self.data,
            None => &self.command,
        };
        socket.send_to(datagram, self.destination()).unwrap();
    }

    /// Sends a datagram from another address of this host (127.0.0.2).
    fn send_foreign(&self, datagram: &[u8]) {
        let intruder = UdpSocket::bind("127.0.0.2:0").unwrap();
        intruder.send_to(datagram, self.destination()).unwrap();
    }
}

impl Drop for SyntheticServer {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// A NatNet frame of `points` (f32 on the wire): every odd marker flagged unlabeled, and one
/// extra occluded entry whose position is garbage (it must never be published).
fn natnet_frame(n: i32, points: &[[f64; 3]]) -> SyntheticFrame {
    let mut markers: Vec<SyntheticMarker> = points
        .iter()
        .enumerate()
        .map(|(i, p)| SyntheticMarker {
            id: 1000 + i as i32,
            position: p.map(|c| c as f32),
            params: if i % 2 == 1 { MARKER_UNLABELED } else { 0 },
        })
        .collect();
    markers.insert(
        3,
        SyntheticMarker {
            id: 65537,
            position: [f32::NAN, 1e6, 0.0],
            params: bilbo_mocap::MARKER_OCCLUDED,
        },
    );
    SyntheticFrame {
        frame_number: n,
        labeled_markers: markers,
        timestamp_s: f64::from(n) / 120.0,
        camera_mid_exposure: 1_000_000 + 83_333 * n as u64,
        transmit: 1_000_000 + 83_333 * n as u64 + LATENCY_TICKS,
        // (Written only in the layouts that have it.)
        precision_timestamp: (1_766_500_000 + n as u32, 83_333 * n as u32),
        ..SyntheticFrame::default()
    }
}

/// What bilbo-natnet publishes for `points`: the f32 wire values widened to f64.
fn as_received(points: &[[f64; 3]]) -> Vec<[f64; 3]> {
    points
        .iter()
        .map(|p| p.map(|c| f64::from(c as f32)))
        .collect()
}

/// The processes and the test's node. Fields drop in declaration order: the node first, then
/// the children (killed and reaped if a test failed before terminating them), the server, and
/// the domain's files last.
struct Stack {
    node: iceoryx2::node::Node<ipc::Service>,
    natnet: Option<ChildGuard>,
    perception: Option<ChildGuard>,
    server: SyntheticServer,
    _cleanup: DomainCleanup,
}

impl Stack {
    fn natnet(&mut self) -> &mut ChildGuard {
        self.natnet.as_mut().expect("running")
    }

    fn perception(&mut self) -> &mut ChildGuard {
        self.perception.as_mut().expect("running")
    }
}

fn start_stack(server: SyntheticServer) -> (Stack, ServiceNames) {
    let prefix = unique_test_prefix();
    let cleanup = DomainCleanup(prefix.clone());
    let perception = ChildGuard::spawn(
        env!("CARGO_BIN_EXE_bilbo-perception"),
        &["--domain", &prefix, "--bag", "B"],
    );
    let natnet = ChildGuard::spawn(
        env!("CARGO_BIN_EXE_bilbo-natnet"),
        &[
            "--domain",
            &prefix,
            "--server",
            &server.address(),
            "--interface",
            "127.0.0.1",
        ],
    );
    let node = NodeBuilder::new()
        .config(&domain_config(&prefix).unwrap())
        .create::<ipc::Service>()
        .unwrap();
    (
        Stack {
            node,
            natnet: Some(natnet),
            perception: Some(perception),
            server,
            _cleanup: cleanup,
        },
        ServiceNames::new("bilbo").unwrap(),
    )
}

/// Sends frame `n` of `points`, then checks what bilbo-natnet published and the metrics
/// bilbo-perception computed from it; returns the marker frame.
fn send_and_check(
    server: &SyntheticServer,
    layout: SyntheticLayout,
    markers: &Subscriber<ipc::Service, MarkerFrame, ()>,
    metrics: &Subscriber<ipc::Service, BagMetricsMsg, ()>,
    n: i32,
    expected_frame_number: u64,
    points: &[[f64; 3]],
) -> MarkerFrame {
    let before = monotonic_ns();
    server.send(&natnet_frame(n, points).datagram(layout));
    let frame = receive_until(markers, "a MarkerFrame", |_| true);
    let after = monotonic_ns();
    frame.validate().unwrap();
    assert_eq!(frame.frame_number, expected_frame_number);
    assert_eq!(frame.source, MarkerSource::NatNet.code());
    let expected = as_received(points);
    assert_eq!(frame.points(), expected.as_slice());
    // CLOCK_MONOTONIC receive time minus the server's reported latency.
    assert!(
        frame.t_ns + LATENCY_NS >= before && frame.t_ns + LATENCY_NS <= after,
        "t_ns {} not within [{before}, {after}] − latency",
        frame.t_ns
    );
    let got = receive_until(metrics, "a BagMetricsMsg", |_| true);
    let m = compute_metrics(
        &expected,
        BagProfile::builtin("B").unwrap(),
        &MetricsConfig::default(),
    )
    .unwrap();
    assert_eq!(got, to_wire(&m, expected_frame_number, frame.t_ns));
    assert!(got.get(bilbo_shm_types::Metric::AreaAlphaCm2).is_some());
    frame
}

fn summary_count(stderr: &str, key: &str) -> u64 {
    let line = stderr
        .lines()
        .find(|l| l.contains("bilbo-natnet: terminating"))
        .unwrap_or_else(|| panic!("no summary line in:\n{stderr}"));
    let token = line
        .split_whitespace()
        .find_map(|t| t.strip_prefix(&format!("{key}=")))
        .unwrap_or_else(|| panic!("no {key}= in {line}"));
    token.parse().unwrap()
}

#[test]
fn unicast_natnet_4_1_frames_become_bag_metrics_and_bad_packets_are_dropped() {
    let server = SyntheticServer::start([4, 1, 0, 0], None);
    let (mut stack, names) = start_stack(server);
    let layout = SyntheticLayout::V4_1;
    let heartbeat_service = open::heartbeat(&stack.node, &names, ProcessKind::Mocap).unwrap();
    let heartbeats = heartbeat_service.subscriber_builder().create().unwrap();
    let metrics_service = open::bag_metrics(&stack.node, &names).unwrap();
    let metrics = metrics_service.subscriber_builder().create().unwrap();
    let marker_service = open::markers(&stack.node, &names).unwrap();
    let markers = marker_service.subscriber_builder().create().unwrap();

    wait_until(
        "bilbo-natnet to connect and both processes to open the markers",
        || {
            assert!(stack.natnet().still_running(), "bilbo-natnet exited early");
            assert!(
                stack.perception().still_running(),
                "bilbo-perception exited early"
            );
            let c = marker_service.dynamic_config();
            stack.server.client().is_some()
                && c.number_of_publishers() == 1
                && c.number_of_subscribers() == 2
        },
    );
    assert_eq!(stack.server.connects.load(Ordering::Relaxed), 1);

    let mut last = 0;
    for (n, scale) in [(1, 1.0), (2, 1.1), (3, 0.9)] {
        last = send_and_check(
            &stack.server,
            layout,
            &markers,
            &metrics,
            n,
            n as u64,
            &round_rim(scale),
        )
        .t_ns;
    }
    heartbeat_with(
        &heartbeats,
        ProcessKind::Mocap,
        stack.natnet().pid(),
        HealthStatus::Ready,
    );

    // Garbage from the server's address, a truncated frame, a good frame from another
    // address, a frame with a NaN marker, a repeated frame: all dropped.
    let good = natnet_frame(4, &round_rim(1.2)).datagram(layout);
    stack.server.send(&[0x07, 0x00, 0xff, 0xff, 1, 2, 3, 4, 5]);
    stack.server.send(&good[..good.len() / 2]);
    stack.server.send_foreign(&good);
    let mut nan = round_rim(1.2);
    nan[7][1] = f64::NAN;
    stack.server.send(&natnet_frame(5, &nan).datagram(layout));
    stack
        .server
        .send(&natnet_frame(3, &round_rim(1.0)).datagram(layout));
    // The next good frame is the next frame published and the next metrics.
    let f = send_and_check(
        &stack.server,
        layout,
        &markers,
        &metrics,
        6,
        6,
        &round_rim(1.05),
    );
    assert!(f.t_ns > last);
    assert!(markers.receive().unwrap().is_none());
    assert!(metrics.receive().unwrap().is_none());
    assert!(stack.natnet().still_running() && stack.perception().still_running());
    assert!(
        stack.server.keepalives.load(Ordering::Relaxed) >= 1,
        "a unicast client keeps its subscription alive"
    );

    let natnet_pid = stack.natnet().pid();
    let (status, stderr) = stack.natnet.take().unwrap().terminate();
    assert!(
        status.is_some_and(|s| s.success()),
        "bilbo-natnet did not exit 0 on SIGTERM: {status:?}\n{stderr}"
    );
    heartbeat_with(
        &heartbeats,
        ProcessKind::Mocap,
        natnet_pid,
        HealthStatus::Stopping,
    );
    for (key, value) in [
        ("published", 4),
        ("frames", 4),
        ("foreign", 1),
        ("undecodable", 2),
        ("non_finite", 1),
        ("out_of_order", 1),
        ("too_many_markers", 0),
        ("absurd_coordinate", 0),
        ("occluded_skipped", 4),
        ("connects", 1),
    ] {
        assert_eq!(summary_count(&stderr, key), value, "{key}");
    }
    wait_until("the NAT_DISCONNECT of a unicast client", || {
        stack.server.disconnects.load(Ordering::Relaxed) == 1
    });
    assert!(stack.perception().still_running());
    let (status, _) = stack.perception.take().unwrap().terminate();
    assert!(status.is_some_and(|s| s.success()));
}

/// NatNet 4.0 (Motive 3.0) in the layout of NaturalPoint's C++ SDK 4.0 and in the one its
/// Python depacketizer reads (8 more bytes: the precision timestamp; docs/natnet.md): both
/// reach perception and become metrics.
#[test]
fn unicast_natnet_4_0_frames_in_either_suffix_layout_become_bag_metrics() {
    let server = SyntheticServer::start([4, 0, 0, 0], None);
    let (mut stack, names) = start_stack(server);
    let metrics_service = open::bag_metrics(&stack.node, &names).unwrap();
    let metrics = metrics_service.subscriber_builder().create().unwrap();
    let marker_service = open::markers(&stack.node, &names).unwrap();
    let markers = marker_service.subscriber_builder().create().unwrap();
    wait_until(
        "bilbo-natnet to connect and both processes to open the markers",
        || {
            assert!(stack.natnet().still_running(), "bilbo-natnet exited early");
            let c = marker_service.dynamic_config();
            stack.server.client().is_some()
                && c.number_of_publishers() == 1
                && c.number_of_subscribers() == 2
        },
    );
    for (n, layout, scale) in [
        (1, SyntheticLayout::V3, 1.0),
        (2, SyntheticLayout::V4_0WithPrecision, 1.1),
        (3, SyntheticLayout::V3, 0.9),
        (4, SyntheticLayout::V4_0WithPrecision, 1.05),
    ] {
        send_and_check(
            &stack.server,
            layout,
            &markers,
            &metrics,
            n,
            n as u64,
            &round_rim(scale),
        );
    }
    let (status, stderr) = stack.natnet.take().unwrap().terminate();
    assert!(status.is_some_and(|s| s.success()), "{status:?}\n{stderr}");
    for (key, value) in [
        ("published", 4),
        ("frames", 4),
        ("undecodable", 0),
        ("precision_in_4_0", 2),
    ] {
        assert_eq!(summary_count(&stderr, key), value, "{key}");
    }
    let (status, _) = stack.perception.take().unwrap().terminate();
    assert!(status.is_some_and(|s| s.success()));
}

/// Sends `datagram` every 20 ms until a marker frame arrives (a multicast join completes
/// shortly after the handshake; frames sent before it are lost, as on a real network).
fn probe_until_received(
    server: &SyntheticServer,
    datagram: &[u8],
    markers: &Subscriber<ipc::Service, MarkerFrame, ()>,
) -> MarkerFrame {
    let mut got = None;
    wait_until("a multicast frame to arrive", || {
        server.send(datagram);
        std::thread::sleep(Duration::from_millis(20));
        got = markers.receive().unwrap().map(|s| *s);
        got.is_some()
    });
    got.unwrap()
}

/// A free UDP port for the multicast data channel.
fn free_port() -> u16 {
    UdpSocket::bind("0.0.0.0:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

#[test]
fn multicast_natnet_3_1_frames_and_a_server_restart() {
    let server = SyntheticServer::start([3, 1, 0, 0], Some(free_port()));
    let (mut stack, names) = start_stack(server);
    let layout = SyntheticLayout::V3;
    let heartbeat_service = open::heartbeat(&stack.node, &names, ProcessKind::Mocap).unwrap();
    let heartbeats = heartbeat_service.subscriber_builder().create().unwrap();
    let metrics_service = open::bag_metrics(&stack.node, &names).unwrap();
    let metrics = metrics_service.subscriber_builder().create().unwrap();
    let marker_service = open::markers(&stack.node, &names).unwrap();
    let markers = marker_service.subscriber_builder().create().unwrap();
    wait_until(
        "bilbo-natnet to connect and both processes to open the markers",
        || {
            assert!(stack.natnet().still_running(), "bilbo-natnet exited early");
            let c = marker_service.dynamic_config();
            stack.server.client().is_some()
                && c.number_of_publishers() == 1
                && c.number_of_subscribers() == 2
        },
    );
    // The join happens right after the handshake; frames sent before it would be lost, so
    // send until the first one arrives.
    let probe = natnet_frame(1000, &round_rim(1.0)).datagram(layout);
    let first = probe_until_received(&stack.server, &probe, &markers);
    assert_eq!(first.frame_number, 1000);
    receive_until(&metrics, "its metrics", |_| true);
    while markers.receive().unwrap().is_some() {}
    while metrics.receive().unwrap().is_some() {}

    send_and_check(
        &stack.server,
        layout,
        &markers,
        &metrics,
        1001,
        1001,
        &round_rim(1.1),
    );
    stack
        .server
        .send_foreign(&natnet_frame(1002, &round_rim(1.0)).datagram(layout));
    send_and_check(
        &stack.server,
        layout,
        &markers,
        &metrics,
        1003,
        1003,
        &round_rim(0.95),
    );
    assert!(markers.receive().unwrap().is_none());

    // The server goes silent (Motive restarted): degraded after 1 s, a new NAT_CONNECT after
    // 2 s; the restarted counter (1, 2, ...) continues the published numbers.
    heartbeat_with(
        &heartbeats,
        ProcessKind::Mocap,
        stack.natnet().pid(),
        HealthStatus::Degraded,
    );
    wait_until("bilbo-natnet to reconnect", || {
        stack.server.connects.load(Ordering::Relaxed) == 2
    });
    let probe = natnet_frame(1, &round_rim(1.0)).datagram(layout);
    let first = probe_until_received(&stack.server, &probe, &markers);
    assert_eq!(first.frame_number, 1004);
    while markers.receive().unwrap().is_some() {}
    while metrics.receive().unwrap().is_some() {}
    send_and_check(
        &stack.server,
        layout,
        &markers,
        &metrics,
        2,
        1005,
        &round_rim(1.0),
    );
    heartbeat_with(
        &heartbeats,
        ProcessKind::Mocap,
        stack.natnet().pid(),
        HealthStatus::Ready,
    );

    let (status, stderr) = stack.natnet.take().unwrap().terminate();
    assert!(status.is_some_and(|s| s.success()), "{status:?}\n{stderr}");
    assert_eq!(summary_count(&stderr, "foreign"), 1);
    assert_eq!(summary_count(&stderr, "restarts"), 1);
    assert_eq!(summary_count(&stderr, "connects"), 2);
    assert_eq!(stack.server.keepalives.load(Ordering::Relaxed), 0);
    let (status, _) = stack.perception.take().unwrap().terminate();
    assert!(status.is_some_and(|s| s.success()));
}
