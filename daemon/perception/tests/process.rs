//! The process end to end: `bilbo-perception` as a child process in a test-only iceoryx2
//! domain; marker frames published by the test, bag metrics, settled replies and heartbeats
//! received by the test.
#![allow(clippy::unwrap_used)]

mod common;

use std::time::{Duration, Instant};

use bilbo_metrics::{BagProfile, MetricsConfig, compute_metrics};
use bilbo_perception::to_wire;
use bilbo_shm_types::domain::{domain_config, unique_test_prefix};
use bilbo_shm_types::{
    BagMetricsMsg, HealthStatus, MarkerFrame, MarkerSource, ProcessKind, ServiceNames,
    SettledReply, SettledRequest, SettledStatus, open, qos,
};
use common::{ChildGuard, DomainCleanup, TIMEOUT, heartbeat_with, receive_until, round_rim};
use iceoryx2::port::client::Client;
use iceoryx2::prelude::{NodeBuilder, PortFactory, ipc};

fn frame(n: u64, points: &[[f64; 3]]) -> MarkerFrame {
    MarkerFrame::from_points(n, 1_000_000 * n, MarkerSource::Sim, points).expect("fits")
}

fn ask(
    client: &Client<ipc::Service, SettledRequest, (), SettledReply, ()>,
    request: SettledRequest,
) -> SettledReply {
    let pending = client.send_copy(request).unwrap();
    let deadline = Instant::now() + TIMEOUT;
    while Instant::now() < deadline {
        if let Some(reply) = pending.receive().unwrap() {
            return *reply;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    panic!("no reply to {request:?} within {TIMEOUT:?}");
}

#[test]
fn marker_frames_in_bag_metrics_and_settled_replies_out_bad_frames_dropped() {
    let prefix = unique_test_prefix();
    let _cleanup = DomainCleanup(prefix.clone());
    let config = domain_config(&prefix).unwrap();
    let names = ServiceNames::new("bilbo").unwrap();

    // Declared before the node and ports so that on the failure path it is dropped (killed
    // and reaped) after them; the success path terminates it explicitly below.
    let mut child = ChildGuard::spawn(
        env!("CARGO_BIN_EXE_bilbo-perception"),
        &["--domain", &prefix, "--prefix", "bilbo", "--bag", "B"],
    );
    let pid = child.pid();

    let node = NodeBuilder::new()
        .config(&config)
        .create::<ipc::Service>()
        .unwrap();
    let heartbeat_service = open::heartbeat(&node, &names, ProcessKind::Perception).unwrap();
    let heartbeats = heartbeat_service.subscriber_builder().create().unwrap();
    let metrics_service = open::bag_metrics(&node, &names).unwrap();
    let subscriber = metrics_service.subscriber_builder().create().unwrap();
    let marker_service = open::markers(&node, &names).unwrap();
    let publisher = open::publisher(&marker_service, &qos::MARKERS).unwrap();
    let settled_service = open::settled(&node, &names).unwrap();
    let client = settled_service.client_builder().create().unwrap();

    common::wait_until("bilbo-perception to subscribe to the markers", || {
        assert!(child.still_running(), "bilbo-perception exited early");
        marker_service.dynamic_config().number_of_subscribers() > 0
    });
    // Before any frame: starting (its own pid, a valid heartbeat).
    heartbeat_with(
        &heartbeats,
        ProcessKind::Perception,
        pid,
        HealthStatus::Starting,
    );

    let bag = BagProfile::builtin("B").unwrap();
    let cfg = MetricsConfig::default(); // = the embedded defaults' [perception.metrics]
    let check = |n: u64, points: &[[f64; 3]], got: &BagMetricsMsg| {
        let expected = compute_metrics(points, bag, &cfg).unwrap();
        assert_eq!(got.frame_number, n);
        assert_eq!(*got, to_wire(&expected, n, 1_000_000 * n));
        assert!(got.get(bilbo_shm_types::Metric::VolumeL).is_some());
    };
    let next = || receive_until(&subscriber, "a BagMetricsMsg", |_| true);

    for (n, scale) in [(100, 1.0), (101, 1.2), (102, 0.8)] {
        let points = round_rim(scale);
        assert_eq!(publisher.send_copy(frame(n, &points)).unwrap(), 1);
        check(n, &points, &next());
    }

    // A NaN frame and an out-of-order frame: dropped, the process keeps running, the next
    // good frame is the next message.
    let mut nan = round_rim(1.0);
    nan[5][0] = f64::NAN;
    publisher.send_copy(frame(103, &nan)).unwrap();
    publisher.send_copy(frame(50, &round_rim(1.0))).unwrap();
    let points = round_rim(1.1);
    publisher.send_copy(frame(104, &points)).unwrap();
    let last = next();
    check(104, &points, &last);
    assert!(subscriber.receive().unwrap().is_none());
    assert!(child.still_running());
    heartbeat_with(
        &heartbeats,
        ProcessKind::Perception,
        pid,
        HealthStatus::Ready,
    );

    // Settled requests: 4 accepted frames at or after frame 100's time (the NaN and the
    // out-of-order frames are not among them).
    let since = 1_000_000 * 100;
    let ready = ask(&client, SettledRequest::new(7, 3, since));
    ready.validate().unwrap();
    assert_eq!(ready.status().unwrap(), SettledStatus::Ready);
    assert_eq!(ready.request_id, 7);
    // BILBO-compatible: the newest frame's metrics, exactly what was published for it.
    assert_eq!((ready.frames_used, ready.frames_seen), (1, 4));
    assert_eq!(ready.metrics, last);
    let later = ask(&client, SettledRequest::new(8, 2, 1_000_000 * 102));
    assert_eq!(
        (later.status().unwrap(), later.frames_seen),
        (SettledStatus::Ready, 2)
    );
    let short = ask(&client, SettledRequest::new(9, 5, since));
    short.validate().unwrap();
    assert_eq!(
        (
            short.status().unwrap(),
            short.frames_seen,
            short.frames_used
        ),
        (SettledStatus::NotEnoughFrames, 4, 0)
    );
    assert!(short.metrics.is_empty());
    let future = ask(&client, SettledRequest::new(10, 1, 1_000_000 * 105));
    assert_eq!(
        (future.status().unwrap(), future.frames_seen),
        (SettledStatus::NotEnoughFrames, 0)
    );
    let invalid = ask(&client, SettledRequest::new(11, 0, since));
    assert_eq!(invalid.status().unwrap(), SettledStatus::Failed);
    assert_eq!(invalid.request_id, 11);

    // No frames for more than a second: degraded.
    heartbeat_with(
        &heartbeats,
        ProcessKind::Perception,
        pid,
        HealthStatus::Degraded,
    );
    assert!(child.still_running());

    let (status, stderr) = child.terminate();
    assert!(
        status.is_some_and(|s| s.success()),
        "bilbo-perception (pid {pid}) did not exit 0 on SIGTERM: {status:?}"
    );
    // Its last heartbeat says it stopped in order.
    heartbeat_with(
        &heartbeats,
        ProcessKind::Perception,
        pid,
        HealthStatus::Stopping,
    );
    assert!(
        stderr.contains("4 frames published, 2 rejected"),
        "summary missing: {stderr}"
    );
    assert!(stderr.contains("5 settled requests answered"), "{stderr}");
}

#[test]
fn an_unknown_bag_is_a_clear_error_and_exit_1() {
    let prefix = unique_test_prefix();
    let _cleanup = DomainCleanup(prefix.clone());
    let child = ChildGuard::spawn(
        env!("CARGO_BIN_EXE_bilbo-perception"),
        &["--domain", &prefix, "--bag", "Z"],
    );
    let (status, stderr) = child.wait_exit(TIMEOUT);
    assert_eq!(status.and_then(|s| s.code()), Some(1), "{stderr}");
    assert!(stderr.contains("unknown bag \"Z\""), "{stderr}");
}
