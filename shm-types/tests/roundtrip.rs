//! Every wire type through a real iceoryx2 service (one process, own domain per test): what
//! arrives is what was sent, and it validates.
// Helpers outside #[test] fns unwrap too: a failed set-up is a failed test.
#![allow(clippy::unwrap_used)]

mod common;

use core::fmt::Debug;

use bilbo_shm_types::setpoint::BLACKBOARD_KEY;
use bilbo_shm_types::*;
use common::{TestDomain, samples};
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;

/// Equality that treats NaN as equal to NaN (metrics carry NaN for "undefined").
fn assert_same<T: Debug>(sent: &T, received: &T) {
    assert_eq!(format!("{sent:?}"), format!("{received:?}"));
}

/// Sends `value` through a plain pub/sub service of `T` and returns what the subscriber got.
fn through_pub_sub<T: Debug + ZeroCopySend + Copy + 'static>(
    d: &TestDomain,
    service: &str,
    value: T,
) -> T {
    let svc = d
        .node()
        .service_builder(&ServiceName::new(service).unwrap())
        .publish_subscribe::<T>()
        .open_or_create()
        .unwrap();
    let subscriber = svc.subscriber_builder().create().unwrap();
    let publisher = svc.publisher_builder().create().unwrap();
    assert_eq!(
        publisher.send_copy(value).unwrap(),
        1,
        "one subscriber reached"
    );
    let sample = subscriber.receive().unwrap().expect("a sample");
    let got = *sample.payload();
    assert!(subscriber.receive().unwrap().is_none());
    got
}

#[test]
fn every_fixed_size_type_round_trips_through_pub_sub() {
    let d = TestDomain::new();
    macro_rules! check {
        ($name:literal, $value:expr) => {{
            let sent = $value;
            sent.validate().unwrap();
            let got = through_pub_sub(&d, $name, sent);
            assert_same(&sent, &got);
            got.validate().unwrap();
        }};
    }
    check!("t/setpoint", samples::setpoint(5));
    check!("t/setpoint_unset", JointSetpoint::UNSET);
    check!("t/arm_state", samples::arm_state(5));
    check!("t/arm_state_error", samples::arm_state_error());
    check!("t/plan_request", samples::plan_request());
    check!("t/plan_reply", samples::plan_reply());
    check!("t/plan_reply_failed", samples::plan_reply_failed());
    check!("t/bag_metrics", samples::bag_metrics());
    check!("t/markers", samples::marker_frame());
    check!("t/episode_command", samples::episode_start());
    check!(
        "t/episode_abort",
        EpisodeCommand::simple(22, CommandCode::Abort)
    );
    check!("t/episode_reply", samples::episode_reply());
    check!("t/episode_event", samples::episode_event());
    check!("t/heartbeat", samples::heartbeat());
    // The slice element and the user header also travel alone.
    let s = samples::bimanual_sample(3, 10);
    assert_eq!(through_pub_sub(&d, "t/sample", s), s);
    let (h, _) = samples::trajectory(10);
    assert_eq!(through_pub_sub(&d, "t/header", h), h);
}

#[test]
fn type_names_are_the_explicit_v1_names() {
    // The explicit names are what lets two binaries (or Python) agree on a type; a default
    // `core::any::type_name` would carry the crate path. (`ZeroCopySend::type_name` is an
    // `unsafe fn` and unsafe code is denied here, so read them from the service's static config.)
    let d = TestDomain::new();
    let svc = open::heartbeat(d.node(), &d.names, ProcessKind::Planner).unwrap();
    let details = svc.static_config().message_type_details();
    assert_eq!(
        details.payload.type_name().to_string(),
        "bilbo::v1::Heartbeat"
    );
    assert_eq!(details.payload.size(), size_of::<Heartbeat>());
    let traj = open::trajectory(d.node(), &d.names).unwrap();
    let details = traj.static_config().message_type_details();
    assert_eq!(
        details.payload.type_name().to_string(),
        "bilbo::v1::BimanualSample"
    );
    assert_eq!(
        details.user_header.type_name().to_string(),
        "bilbo::v1::TrajectoryHeader"
    );
}

#[test]
fn setpoint_blackboard_update_and_get() {
    let d = TestDomain::new();
    // The control creates the blackboard; the arm (another node) opens it.
    let created = open::create_setpoint_blackboard(d.node(), &d.names, Arm::Left).unwrap();
    let arm_node = d.second_node();
    let opened = open::open_setpoint_blackboard(&arm_node, &d.names, Arm::Left).unwrap();
    let writer = created.writer_builder().create().unwrap();
    let entry_mut = writer.entry::<JointSetpoint>(&BLACKBOARD_KEY).unwrap();
    let reader = opened.reader_builder().create().unwrap();
    let entry = reader.entry::<JointSetpoint>(&BLACKBOARD_KEY).unwrap();

    // Before the first tick the reader sees the placeholder, which validates and says so.
    let first = *entry.get();
    first.validate().unwrap();
    assert!(first.is_unset());

    let mut last_seq = 0;
    for seq in 1..=5 {
        entry_mut.update_with_copy(samples::setpoint(seq));
        let got = entry.get();
        assert!(entry.is_up_to_date(&got));
        got.validate().unwrap();
        assert_eq!(*got, samples::setpoint(seq));
        assert!(got.seq > last_seq, "a new tick is a new seq");
        last_seq = got.seq;
    }
    // No update: the same seq again means "no new setpoint".
    assert_eq!(entry.get().seq, last_seq);

    // The other arm's blackboard is a different service.
    assert!(open::open_setpoint_blackboard(&arm_node, &d.names, Arm::Right).is_err());
}

#[test]
fn arm_state_blackboard_update_and_get() {
    let d = TestDomain::new();
    let created = open::create_arm_state_blackboard(d.node(), &d.names, Arm::Right).unwrap();
    let control = d.second_node();
    let opened = open::open_arm_state_blackboard(&control, &d.names, Arm::Right).unwrap();
    let writer = created.writer_builder().create().unwrap();
    let entry_mut = writer.entry::<ArmState>(&BLACKBOARD_KEY).unwrap();
    let reader = opened.reader_builder().create().unwrap();
    let entry = reader.entry::<ArmState>(&BLACKBOARD_KEY).unwrap();

    let first = *entry.get();
    first.validate().unwrap();
    assert!(first.is_unset());
    assert_eq!(first.arm().unwrap(), Arm::Right);

    entry_mut.update_with_copy(samples::arm_state(8));
    let got = *entry.get();
    got.validate().unwrap();
    assert_eq!(got, samples::arm_state(8));
    entry_mut.update_with_copy(samples::arm_state_error());
    let got = *entry.get();
    got.validate().unwrap();
    assert_eq!(got.mode().unwrap(), ArmMode::Error);
    let names: Vec<_> = got.errors().unwrap().names().collect();
    assert_eq!(
        names,
        ["joint_reflex", "communication_constraints_violation"]
    );
}

#[test]
fn plan_request_and_reply_through_the_plan_service() {
    let d = TestDomain::new();
    let planner = d.second_node();
    let server_side = open::plan(&planner, &d.names).unwrap();
    let client_side = open::plan(d.node(), &d.names).unwrap();
    let server = server_side.server_builder().create().unwrap();
    let client = client_side.client_builder().create().unwrap();

    let request = samples::plan_request();
    let pending = client.send_copy(request).unwrap();
    let active = server.receive().unwrap().expect("a request");
    let got = *active.payload();
    got.validate().unwrap();
    assert_eq!(got, request);
    let reply = PlanReply::planned(got.request_id, 7, 20_000);
    active.send_copy(reply).unwrap();
    drop(active);
    let response = pending.receive().unwrap().expect("a reply");
    response.payload().validate().unwrap();
    assert_eq!(*response.payload(), reply);
    assert_eq!(response.payload().status().unwrap(), PlanStatus::Planned);
}

#[test]
fn episode_command_and_reply_through_the_episode_service() {
    let d = TestDomain::new();
    let control = d.second_node();
    let server = open::episode(&control, &d.names)
        .unwrap()
        .server_builder()
        .create()
        .unwrap();
    let svc = open::episode(d.node(), &d.names).unwrap();
    let client = svc.client_builder().create().unwrap();

    let pending = client.send_copy(samples::episode_start()).unwrap();
    let active = server.receive().unwrap().expect("a command");
    active.payload().validate().unwrap();
    assert_eq!(*active.payload(), samples::episode_start());
    assert_eq!(active.payload().command().unwrap(), CommandCode::Start);
    active.send_copy(samples::episode_reply()).unwrap();
    drop(active);
    let response = pending.receive().unwrap().expect("a reply");
    response.payload().validate().unwrap();
    assert_eq!(*response.payload(), samples::episode_reply());
}

#[test]
fn metrics_markers_events_and_heartbeats_through_their_services() {
    let d = TestDomain::new();
    let other = d.second_node();

    let metrics = open::bag_metrics(&other, &d.names).unwrap();
    let m_pub = open::publisher(&metrics, &qos::BAG_METRICS).unwrap();
    let m_sub = open::bag_metrics(d.node(), &d.names)
        .unwrap()
        .subscriber_builder()
        .create()
        .unwrap();
    m_pub.send_copy(samples::bag_metrics()).unwrap();
    let got = *m_sub.receive().unwrap().expect("metrics").payload();
    got.validate().unwrap();
    assert_same(&samples::bag_metrics(), &got);
    assert_eq!(got.get(Metric::AreaRatio), Some(0.785));
    assert_eq!(got.get(Metric::AutobagElongation), None);
    assert_eq!((got.open(), got.refine()), (Some(true), Some(true)));

    let markers = open::markers(&other, &d.names).unwrap();
    let k_pub = open::publisher(&markers, &qos::MARKERS).unwrap();
    let k_sub = open::markers(d.node(), &d.names)
        .unwrap()
        .subscriber_builder()
        .create()
        .unwrap();
    k_pub.send_copy(samples::marker_frame()).unwrap();
    let got = *k_sub.receive().unwrap().expect("frame").payload();
    got.validate().unwrap();
    assert_eq!(got.points(), samples::marker_frame().points());
    assert_eq!(got.points().len(), 48);

    // Events keep a history, so a watcher that subscribes after they were sent still gets them.
    let events = open::events(&other, &d.names).unwrap();
    let e_pub = open::publisher(&events, &qos::EVENTS).unwrap();
    for seq in 1..=3 {
        e_pub
            .send_copy(EpisodeEvent {
                seq,
                ..samples::episode_event()
            })
            .unwrap();
    }
    let e_sub = open::events(d.node(), &d.names)
        .unwrap()
        .subscriber_builder()
        .create()
        .unwrap();
    // iceoryx2 0.10 delivers history from the publisher's side: when it next sends or, as
    // here, updates its connections.
    assert!(e_sub.receive().unwrap().is_none());
    e_pub.update_connections().unwrap();
    let mut seqs = Vec::new();
    while let Some(s) = e_sub.receive().unwrap() {
        s.payload().validate().unwrap();
        seqs.push(s.payload().seq);
    }
    assert_eq!(seqs, [1, 2, 3]);

    for process in ProcessKind::ALL {
        let svc = open::heartbeat(&other, &d.names, *process).unwrap();
        let h_pub = open::publisher(&svc, &qos::HEARTBEAT).unwrap();
        let h_sub = open::heartbeat(d.node(), &d.names, *process)
            .unwrap()
            .subscriber_builder()
            .create()
            .unwrap();
        let hb = Heartbeat {
            process: process.code(),
            ..samples::heartbeat()
        };
        h_pub.send_copy(hb).unwrap();
        let got = *h_sub.receive().unwrap().expect("heartbeat").payload();
        got.validate().unwrap();
        assert_eq!(got, hb);
    }
}

#[test]
fn the_wake_up_event_shares_its_data_service_name() {
    let d = TestDomain::new();
    let name = d.names.bag_metrics();
    let _data = open::bag_metrics(d.node(), &d.names).unwrap();
    let wake = open::wake_up(d.node(), name, &qos::WAKE_UP).unwrap();
    let listener = wake.listener_builder().create().unwrap();
    let notifier = wake.notifier_builder().create().unwrap();
    notifier.notify().unwrap();
    let mut woke = 0;
    listener.try_wait(|_| woke += 1).unwrap();
    assert_eq!(woke, 1);
}

#[test]
fn opening_with_a_different_payload_type_is_refused() {
    // The point of one contract crate: a process that got the type wrong cannot connect.
    let d = TestDomain::new();
    let _ok = open::bag_metrics(d.node(), &d.names).unwrap();
    let wrong = open::pub_sub::<_, Heartbeat>(d.node(), d.names.bag_metrics(), &qos::BAG_METRICS);
    let err = wrong.unwrap_err();
    // iceoryx2's own error is kept as the source: the caller can tell which refusal it was.
    use iceoryx2::service::builder::publish_subscribe::{
        PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError,
    };
    assert_eq!(
        err.source
            .downcast_ref::<PublishSubscribeOpenOrCreateError>(),
        Some(
            &PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
                PublishSubscribeOpenError::IncompatibleTypes
            )
        ),
        "{err}"
    );
    assert!(err.to_string().contains("IncompatibleTypes"), "{err}");
}
