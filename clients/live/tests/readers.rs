//! The live view's shared-memory side against a fake stack in a private domain, without the
//! Foxglove server: every source reaches the sink with its values, invalid samples are counted
//! and skipped, and an arm blackboard whose writer is gone is let go.
#![allow(clippy::unwrap_used)]

mod common;

use std::sync::mpsc::{Receiver, Sender, channel};
use std::time::{Duration, Instant};

use bilbo_live::events::{EventView, LogLevel, LogLine};
use bilbo_live::joints::JointStateView;
use bilbo_live::markers::MarkerCloud;
use bilbo_live::metrics::MetricsView;
use bilbo_live::sink::Sink;
use bilbo_live::stats::{Source, StatsView};
use bilbo_live::status::StatusView;
use bilbo_shm_types::{Arm, open, qos};
use common::{FakeStack, LiveLoop, WATCHDOG};

/// What the loop handed to the sink.
#[derive(Debug)]
enum Got {
    Joint(JointStateView),
    Markers(MarkerCloud),
    Metrics(MetricsView),
    Event(EventView, LogLine),
    Status(StatusView),
    Stats(Box<StatsView>),
}

/// A sink that passes everything to the test thread.
struct Recorder(Sender<Got>);

impl Sink for Recorder {
    fn joint_state(&mut self, v: &JointStateView) {
        let _ = self.0.send(Got::Joint(v.clone()));
    }
    fn markers(&mut self, c: &MarkerCloud) {
        let _ = self.0.send(Got::Markers(c.clone()));
    }
    fn metrics(&mut self, v: &MetricsView) {
        let _ = self.0.send(Got::Metrics(v.clone()));
    }
    fn event(&mut self, v: &EventView, l: &LogLine) {
        let _ = self.0.send(Got::Event(v.clone(), l.clone()));
    }
    fn status(&mut self, v: &StatusView) {
        let _ = self.0.send(Got::Status(v.clone()));
    }
    fn stats(&mut self, v: &StatsView) {
        let _ = self.0.send(Got::Stats(Box::new(v.clone())));
    }
}

/// What the sink got, in order, with what the test has not looked at yet kept back.
struct Inbox {
    rx: Receiver<Got>,
    backlog: Vec<Got>,
}

impl Inbox {
    fn new(rx: Receiver<Got>) -> Self {
        Inbox {
            rx,
            backlog: Vec::new(),
        }
    }

    /// The first message `pick` accepts (earlier ones included), calling `meanwhile` every
    /// 20 ms to keep the fake stack writing; panics naming `what` after the watchdog.
    fn expect<T>(
        &mut self,
        what: &str,
        mut meanwhile: impl FnMut(),
        mut pick: impl FnMut(&Got) -> Option<T>,
    ) -> T {
        if let Some(t) = self.backlog.iter().find_map(&mut pick) {
            return t;
        }
        let started = Instant::now();
        loop {
            assert!(started.elapsed() < WATCHDOG, "gave up waiting for {what}");
            meanwhile();
            if let Ok(got) = self.rx.recv_timeout(Duration::from_millis(20)) {
                if let Some(t) = pick(&got) {
                    return t;
                }
                self.backlog.push(got);
            }
        }
    }
}

#[test]
fn every_source_reaches_the_sink_and_garbage_is_counted() {
    let stack = FakeStack::new();
    let left = stack.arm(Arm::Left);
    let right = stack.arm(Arm::Right);
    let metrics = stack.publisher(open::bag_metrics, &qos::BAG_METRICS);
    let markers = stack.publisher(open::markers, &qos::MARKERS);
    let events = stack.publisher(open::events, &qos::EVENTS);
    let control = stack.status(common::status_report(3, 4242));
    let (tx, rx) = channel();
    let mut inbox = Inbox::new(rx);
    let live = LiveLoop::start(stack.options(Duration::from_millis(20)), Recorder(tx));

    // The arms tick; the right one writes garbage (a NaN joint).
    let mut seq = 0;
    let mut tick = || {
        seq += 1;
        left.write(common::arm_state(Arm::Left, seq, 0.5));
        let mut bad = common::arm_state(Arm::Right, seq, -0.5);
        bad.q[4] = f64::NAN;
        right.write(bad);
    };
    let joint = inbox.expect("a left joint state", &mut tick, |g| match g {
        Got::Joint(v) => Some(v.clone()),
        _ => None,
    });
    assert_eq!(joint.arm, "left", "the right arm's states are all invalid");
    let expected = common::arm_state(Arm::Left, joint.seq, 0.5);
    assert_eq!(joint.position, expected.q);
    assert_eq!(joint.velocity, expected.dq);
    assert_eq!(joint.mode, "moving");

    metrics.wait_for_subscriber();
    markers.wait_for_subscriber();
    events.wait_for_subscriber();
    metrics.send(common::corrupt_metrics(1));
    metrics.send(common::metrics(2, 0.64, 0.71, 1.15));
    let points = [[0.1, 1.2, -0.3], [0.2, 1.1, -0.2]];
    markers.send(common::marker_frame(3, &points));
    events.send(common::episode_started(1, 4));

    let m = inbox.expect(
        "the valid metrics sample",
        || {},
        |g| match g {
            Got::Metrics(v) => Some(v.clone()),
            _ => None,
        },
    );
    assert_eq!(
        m.frame_number, 2,
        "the corrupt frame 1 was skipped, not shown"
    );
    assert_eq!(
        (m.area_ratio, m.volume_ratio, m.elongation),
        (Some(0.64), Some(0.71), Some(1.15))
    );
    assert_eq!(
        (m.area_met, m.volume_met, m.round),
        (Some(true), Some(true), Some(true))
    );
    assert_eq!(m.targets, common::targets());

    let cloud = inbox.expect(
        "the marker cloud",
        || {},
        |g| match g {
            Got::Markers(c) => Some(c.clone()),
            _ => None,
        },
    );
    assert_eq!(
        (cloud.frame_number, cloud.count, cloud.source),
        (3, 2, "sim")
    );
    assert_eq!(cloud.data.len(), 2 * 24);

    let (event, line) = inbox.expect(
        "the event",
        || {},
        |g| match g {
            Got::Event(v, l) => Some((v.clone(), l.clone())),
            _ => None,
        },
    );
    assert_eq!(
        (event.kind, event.episode_id, event.text.as_str()),
        ("episode_started", 4, "bag A, hard, opt")
    );
    assert_eq!(line.level, LogLevel::Info);

    let stats = inbox.expect("counts of both invalid sources", &mut tick, |g| match g {
        Got::Stats(s)
            if s.get(Source::Metrics).invalid >= 1 && s.get(Source::ArmRight).invalid >= 1 =>
        {
            Some(s.clone())
        }
        _ => None,
    });
    assert_eq!(stats.get(Source::Metrics).invalid, 1);
    assert!(stats.get(Source::Metrics).forwarded >= 1);
    assert_eq!(stats.get(Source::ArmRight).forwarded, 0);
    let why = stats.get(Source::ArmRight).last_error.clone().unwrap();
    assert!(why.contains("ArmState.q"), "{why}");
    assert!(stats.get(Source::ArmLeft).connected);
    assert!(stats.get(Source::Events).connected);

    let status = inbox.expect(
        "the control's status",
        || {},
        |g| match g {
            Got::Status(v) => Some(v.clone()),
            _ => None,
        },
    );
    assert_eq!((status.seq, status.pid), (3, 4242));
    assert_eq!(status.arms[0].mode, "streaming");
    assert_eq!(status.arms[0].progress, Some(0.5));
    live.stop();
    drop(control);
}

#[test]
fn the_live_view_creates_no_service_and_lets_go_of_a_gone_publisher() {
    let stack = FakeStack::new();
    let (tx, rx) = channel();
    let mut inbox = Inbox::new(rx);
    let live = LiveLoop::start(stack.options(Duration::from_millis(20)), Recorder(tx));
    // A second's connect round without a stack: nothing may appear.
    inbox.expect(
        "a stats report",
        || {},
        |g| matches!(g, Got::Stats(_)).then_some(()),
    );
    assert!(
        !common::metrics_service_exists(&stack),
        "the live view created a service"
    );

    let metrics = stack.publisher(open::bag_metrics, &qos::BAG_METRICS);
    metrics.wait_for_subscriber();
    drop(metrics);
    common::wait_until("the metrics service is gone", || {
        !common::metrics_service_exists(&stack)
    });
    live.stop();
}

#[test]
fn an_arm_that_stops_ticking_is_let_go_though_its_writer_port_remains() {
    // A killed bilbo-arm's writer port stays until iceoryx2's dead-node cleanup; only its
    // seq stands still. The live view must not be one more reader holding the blackboard.
    let stack = FakeStack::new();
    let (tx, rx) = channel();
    let mut inbox = Inbox::new(rx);
    let live = LiveLoop::start(stack.options(Duration::from_millis(20)), Recorder(tx));
    let arm = stack.arm(Arm::Left);
    let mut seq = 0;
    inbox.expect(
        "a joint state",
        || {
            seq += 1;
            arm.write(common::arm_state(Arm::Left, seq, 0.1));
        },
        |g| matches!(g, Got::Joint(_)).then_some(()),
    );
    assert_eq!(arm.readers(), 1, "the live view reads the blackboard");
    common::wait_until("the live view lets go of the frozen arm", || {
        arm.readers() == 0
    });
    live.stop();
}

#[test]
fn an_arm_blackboard_whose_writer_is_gone_is_let_go() {
    let stack = FakeStack::new();
    let (tx, rx) = channel();
    let mut inbox = Inbox::new(rx);
    let live = LiveLoop::start(stack.options(Duration::from_millis(20)), Recorder(tx));
    let arm = stack.arm(Arm::Left);
    let mut seq = 0;
    inbox.expect(
        "a joint state",
        || {
            seq += 1;
            arm.write(common::arm_state(Arm::Left, seq, 0.1));
        },
        |g| matches!(g, Got::Joint(_)).then_some(()),
    );
    assert_eq!(arm.readers(), 1, "the live view reads the blackboard");

    // The arm stops ticking. The live view must let go, or a restarted bilbo-arm could not
    // take the blackboard anew: it is only removed once no port holds it.
    drop(arm);
    let started = Instant::now();
    loop {
        assert!(
            started.elapsed() < WATCHDOG,
            "the live view kept the dead arm's blackboard alive"
        );
        if let Ok(board) = open::create_arm_state_blackboard(stack.node(), &stack.names, Arm::Left)
        {
            drop(board);
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    live.stop();
}
