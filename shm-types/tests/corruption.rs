//! Corrupted copies of every wire type — NaN, out of range, wrong version, count over capacity,
//! unknown codes and flags, bad UTF-8, contradictory fields — go through shared memory like
//! any sample and are rejected on the far side, with the field named.
// Helpers outside #[test] fns unwrap too: a failed set-up is a failed test.
#![allow(clippy::unwrap_used)]

mod common;

use core::fmt::Debug;

use bilbo_shm_types::*;
use common::{TestDomain, samples};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

/// A publisher and a subscriber of `T` in the test's domain.
struct Pipe<T: Debug + ZeroCopySend + Copy + 'static> {
    publisher: Publisher<ipc::Service, T, ()>,
    subscriber: Subscriber<ipc::Service, T, ()>,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Pipe<T> {
    fn new(d: &TestDomain, name: &str) -> Self {
        let svc = d
            .node()
            .service_builder(&ServiceName::new(name).unwrap())
            .publish_subscribe::<T>()
            .open_or_create()
            .unwrap();
        Pipe {
            subscriber: svc.subscriber_builder().create().unwrap(),
            publisher: svc.publisher_builder().create().unwrap(),
        }
    }

    fn carry(&self, v: T) -> T {
        assert_eq!(self.publisher.send_copy(v).unwrap(), 1);
        *self
            .subscriber
            .receive()
            .unwrap()
            .expect("sample")
            .payload()
    }
}

/// Sends `bad` through `pipe`, validates what arrives, and checks the error names `field`
/// (and `index`, if given) and has the expected shape.
fn expect_rejected<T: Debug + ZeroCopySend + Copy + 'static>(
    pipe: &Pipe<T>,
    bad: T,
    validate: impl Fn(&T) -> Result<(), WireError>,
    field: &str,
    index: Option<u32>,
    shape: impl Fn(&WireError) -> bool,
) {
    let received = pipe.carry(bad);
    let err = validate(&received).expect_err(&format!("{received:?} must be rejected"));
    let at = err.at();
    assert_eq!(at.name, field, "wrong field in: {err}");
    if index.is_some() {
        assert_eq!(at.index, index, "wrong index in: {err}");
    }
    assert!(shape(&err), "unexpected error shape: {err:?}");
    // The message names the type, the field and (for numbers) the value.
    let text = err.to_string();
    assert!(text.contains(at.ty) && text.contains(field), "{text}");
}

macro_rules! cases {
    ($pipe:expr, $good:expr, $validate:expr; $( |$v:ident| $mutate:expr => $field:literal $([$idx:literal])?, $pat:pat ,)+) => {{
        let good = $good;
        $validate(&$pipe.carry(good)).expect("the unmodified value is valid");
        $(
            let mut $v = good;
            $mutate;
            #[allow(unused_mut, unused_assignments)]
            let mut index = None;
            $( index = Some($idx); )?
            expect_rejected(&$pipe, $v, $validate, $field, index, |e| matches!(e, $pat));
        )+
    }};
}

const NAN: f64 = f64::NAN;

#[test]
fn corrupted_setpoints_and_arm_states_are_rejected() {
    let d = TestDomain::new();
    let pipe = Pipe::<JointSetpoint>::new(&d, "c/setpoint");
    cases!(pipe, samples::setpoint(3), JointSetpoint::validate;
        |v| v.version = 2 => "version", WireError::Version { found: 2, expected: 1, .. },
        |v| v.version = 0 => "version", WireError::Version { found: 0, .. },
        |v| v.q[3] = NAN => "q"[3], WireError::NotFinite { .. },
        |v| v.q[6] = 7.0 => "q"[6], WireError::OutOfRange { .. },
        |v| v.dq[0] = 50.0 => "dq"[0], WireError::OutOfRange { value: 50.0, .. },
        |v| v.ddq[2] = f64::INFINITY => "ddq"[2], WireError::NotFinite { .. },
        |v| v.sample = 30_000 => "sample", WireError::IntOutOfRange { value: 30_000, .. },
        |v| { v.plan_id = 0; v.sample = 5 } => "sample", WireError::Inconsistent { .. },
        |v| v.seq = 0 => "seq", WireError::Inconsistent { .. },
    );

    let pipe = Pipe::<ArmState>::new(&d, "c/arm_state");
    cases!(pipe, samples::arm_state(3), ArmState::validate;
        |v| v.version = 7 => "version", WireError::Version { found: 7, .. },
        |v| v.arm = 3 => "arm", WireError::UnknownCode { code: 3, what: "arm", .. },
        |v| v.mode = 0 => "mode", WireError::UnknownCode { code: 0, .. },
        |v| v.mode = 9 => "mode", WireError::UnknownCode { code: 9, .. },
        |v| v.robot_model = 4 => "robot_model", WireError::UnknownCode { .. },
        |v| v.backend = 0 => "backend", WireError::UnknownCode { .. },
        |v| v.error_flags = 1 << 45 => "error_flags", WireError::UnknownFlags { unknown: 0x2000_0000_0000, .. },
        |v| v.q[1] = NAN => "q"[1], WireError::NotFinite { .. },
        |v| v.dq[4] = -11.0 => "dq"[4], WireError::OutOfRange { .. },
        |v| v.q_commanded[6] = 6.3 => "q_commanded"[6], WireError::OutOfRange { .. },
        |v| v.error_flags = ArmErrorFlags::JOINT_REFLEX.bits() => "error_flags", WireError::Inconsistent { .. },
        |v| v.mode = ArmMode::Error.code() => "error_flags", WireError::Inconsistent { .. },
        |v| { v.seq = 0; v.q = [0.0; 7]; v.dq = [0.0; 7]; v.q_commanded = [0.0; 7] } => "seq", WireError::Inconsistent { .. },
    );
    // A state of the right arm read from the left arm's service is refused.
    let right = pipe.carry(samples::arm_state(3));
    right.validate_for(Arm::Right).unwrap();
    let err = right.validate_for(Arm::Left).unwrap_err();
    assert_eq!(err.at().name, "arm");
    assert_eq!(
        err.to_string(),
        "ArmState.arm: the state comes from the other arm"
    );
}

#[test]
fn corrupted_trajectories_are_rejected() {
    let d = TestDomain::new();
    let (good, samples_) = samples::trajectory(100);
    let pipe = Pipe::<TrajectoryHeader>::new(&d, "c/header");
    cases!(pipe, good, TrajectoryHeader::validate;
        |v| v.version = 2 => "version", WireError::Version { .. },
        |v| v.samples = 30_001 => "samples", WireError::IntOutOfRange { value: 30_001, max: 30_000, .. },
        |v| v.samples = 1 => "samples", WireError::IntOutOfRange { value: 1, min: 2, .. },
        |v| v.dt_ns = 2_000_000 => "dt_ns", WireError::IntOutOfRange { .. },
        |v| v.plan_id = 0 => "plan_id", WireError::IntOutOfRange { .. },
        |v| v.request_id = 0 => "request_id", WireError::IntOutOfRange { .. },
        |v| v.start_left[2] = NAN => "start_left"[2], WireError::NotFinite { .. },
        |v| v.start_right[0] = -7.0 => "start_right"[0], WireError::OutOfRange { .. },
        |v| v.flags = 1 << 5 => "flags", WireError::UnknownFlags { .. },
        |v| v.kind = 3 => "kind", WireError::UnknownCode { .. },
        |v| v.method = 0 => "method", WireError::UnknownCode { .. },
        |v| v.method = MethodCode::Linear.code() => "method", WireError::Inconsistent { .. },
        |v| v.robot_right = 9 => "robot_right", WireError::UnknownCode { .. },
    );

    // Header against the slice actually received, through the trajectory service itself.
    let svc = open::trajectory(d.node(), &d.names).unwrap();
    let publisher = open::trajectory_publisher(&svc).unwrap();
    let subscriber = svc.subscriber_builder().create().unwrap();
    let send = |header: TrajectoryHeader, s: &[BimanualSample]| {
        let mut loan = publisher.loan_slice_uninit(s.len()).unwrap();
        *loan.user_header_mut() = header;
        loan.write_from_fn(|i| s[i]).send().unwrap();
        let got = subscriber.receive().unwrap().expect("trajectory");
        validate_trajectory(got.user_header(), got.payload())
    };
    send(good, &samples_).unwrap();

    let err = send(good, &samples_[..99]).unwrap_err();
    assert!(
        matches!(
            err,
            WireError::LengthMismatch {
                declared: 100,
                actual: 99,
                ..
            }
        ),
        "{err}"
    );
    assert_eq!(err.at().name, "samples");

    let mut bad = samples_.clone();
    bad[81].q_left[3] = NAN;
    let err = send(good, &bad).unwrap_err();
    assert_eq!(
        (err.at().element, err.at().name, err.at().index),
        (Some(81), "q_left", Some(3))
    );
    assert_eq!(
        err.to_string(),
        "BimanualSample[81].q_left[3] = NaN is not a finite number"
    );

    let mut bad = samples_.clone();
    bad[42].dq_right[6] = 12.5;
    let err = send(good, &bad).unwrap_err();
    assert!(matches!(err, WireError::OutOfRange { value: 12.5, .. }));
    assert_eq!((err.at().element, err.at().name), (Some(42), "dq_right"));

    let mut moved = good;
    moved.start_right[5] += 1e-9;
    let err = send(moved, &samples_).unwrap_err();
    assert!(matches!(err, WireError::Inconsistent { .. }));
    assert_eq!(
        (err.at().element, err.at().name, err.at().index),
        (Some(0), "q_right", Some(5))
    );
}

#[test]
fn corrupted_plan_messages_are_rejected() {
    let d = TestDomain::new();
    let pipe = Pipe::<PlanRequest>::new(&d, "c/plan_request");
    cases!(pipe, samples::plan_request(), PlanRequest::validate;
        |v| v.version = 9 => "version", WireError::Version { .. },
        |v| v.kind = 0 => "kind", WireError::UnknownCode { .. },
        |v| v.method = 6 => "method", WireError::UnknownCode { .. },
        |v| v.method = MethodCode::Tau.code() => "method", WireError::Inconsistent { .. },
        |v| v.request_id = 0 => "request_id", WireError::IntOutOfRange { .. },
        |v| v.step_m = 0.0 => "step_m", WireError::Inconsistent { .. },
        |v| v.step_m = 0.5 => "step_m", WireError::OutOfRange { .. },
        |v| v.step_m = NAN => "step_m", WireError::NotFinite { .. },
        |v| { v.kind = PlanKind::DynamicPrimitive.code(); v.method = MethodCode::Opt.code() } => "step_m", WireError::OutOfRange { .. },
        |v| v.start_right[4] = NAN => "start_right"[4], WireError::NotFinite { .. },
        |v| v.bag.bytes[0] = 0xC3 => "bag", WireError::NotUtf8 { valid_up_to: 0, .. },
        |v| v.bag.len = 40 => "bag", WireError::OverCapacity { count: 40, capacity: 32, .. },
        |v| v.bag = Name::empty() => "bag", WireError::Inconsistent { .. },
        |v| v.bag = Name::new("a\u{7}").unwrap() => "bag", WireError::Inconsistent { .. },
        |v| v.bag.bytes[20] = b'x' => "bag", WireError::Inconsistent { .. },
        |v| v.reserved[1] = 1 => "reserved", WireError::Inconsistent { .. },
        |v| v.reserved2[3] = 1 => "reserved2", WireError::Inconsistent { .. },
    );

    let pipe = Pipe::<PlanReply>::new(&d, "c/plan_reply");
    cases!(pipe, samples::plan_reply(), PlanReply::validate;
        |v| v.version = 0 => "version", WireError::Version { .. },
        |v| v.status = 0 => "status", WireError::UnknownCode { .. },
        |v| v.status = 6 => "status", WireError::UnknownCode { .. },
        |v| v.plan_id = 0 => "plan_id", WireError::IntOutOfRange { .. },
        |v| v.samples = 30_001 => "samples", WireError::IntOutOfRange { .. },
        |v| v.error = Text::new("oops").unwrap() => "error", WireError::Inconsistent { .. },
        |v| v.status = PlanStatus::PlanningFailed.code() => "plan_id", WireError::IntOutOfRange { .. },
        |v| v.request_id = 0 => "request_id", WireError::IntOutOfRange { .. },
    );
    cases!(pipe, samples::plan_reply_failed(), PlanReply::validate;
        |v| v.error = Text::empty() => "error", WireError::Inconsistent { .. },
        |v| v.error.bytes[3] = 0xFF => "error", WireError::NotUtf8 { valid_up_to: 3, .. },
        |v| v.error.len = 257 => "error", WireError::OverCapacity { count: 257, capacity: 256, .. },
        |v| v.samples = 10 => "samples", WireError::IntOutOfRange { .. },
    );
}

#[test]
fn corrupted_metrics_and_marker_frames_are_rejected() {
    let d = TestDomain::new();
    let pipe = Pipe::<BagMetricsMsg>::new(&d, "c/metrics");
    cases!(pipe, samples::bag_metrics(), BagMetricsMsg::validate;
        |v| v.version = 2 => "version", WireError::Version { .. },
        |v| v.mode = 0 => "mode", WireError::UnknownCode { .. },
        |v| v.status = 1 << 31 => "status", WireError::UnknownFlags { .. },
        |v| v.validity = 1 << 20 => "validity", WireError::UnknownFlags { .. },
        |v| v.volume_l = NAN => "volume_l", WireError::NotFinite { .. },
        |v| v.volume_l = -1.0 => "volume_l", WireError::OutOfRange { .. },
        |v| v.area_alpha_cm2 = 1e9 => "area_alpha_cm2", WireError::OutOfRange { .. },
        |v| v.autobag_elongation = 3.0 => "autobag_elongation", WireError::Inconsistent { .. },
        |v| v.open = 2 => "open", WireError::UnknownCode { code: 2, .. },
        |v| v.open = 0 => "refine", WireError::Inconsistent { .. },
        |v| v.validity &= !MetricValidity::REFINE.bits() => "refine", WireError::Inconsistent { .. },
        |v| v.n_valid = 65 => "n_valid", WireError::Inconsistent { .. },
        |v| v.n_rim = 61 => "n_rim", WireError::Inconsistent { .. },
        |v| v.hull2d_nverts = 31 => "hull2d_nverts", WireError::Inconsistent { .. },
        |v| v.reserved = 1 => "reserved", WireError::Inconsistent { .. },
    );

    let pipe = Pipe::<MarkerFrame>::new(&d, "c/markers");
    cases!(pipe, samples::marker_frame(), MarkerFrame::validate;
        |v| v.version = 3 => "version", WireError::Version { .. },
        |v| v.count = 513 => "count", WireError::OverCapacity { count: 513, capacity: 512, .. },
        |v| v.source = 0 => "source", WireError::UnknownCode { .. },
        |v| v.markers[5][1] = NAN => "markers"[5], WireError::NotFinite { .. },
        |v| v.markers[47][2] = 1000.0 => "markers"[47], WireError::OutOfRange { .. },
        |v| v.reserved[0] = 9 => "reserved", WireError::Inconsistent { .. },
    );
    // Entries past `count` are not part of the frame.
    let mut v = samples::marker_frame();
    v.markers[48] = [NAN; 3];
    pipe.carry(v).validate().unwrap();
}

#[test]
fn corrupted_episode_messages_and_heartbeats_are_rejected() {
    let d = TestDomain::new();
    let pipe = Pipe::<EpisodeCommand>::new(&d, "c/command");
    cases!(pipe, samples::episode_start(), EpisodeCommand::validate;
        |v| v.version = 2 => "version", WireError::Version { .. },
        |v| v.command = 9 => "command", WireError::UnknownCode { .. },
        |v| v.state = 0 => "state", WireError::UnknownCode { .. },
        |v| v.mode = 7 => "mode", WireError::UnknownCode { .. },
        |v| v.method = MethodCode::Linear.code() => "method", WireError::Inconsistent { .. },
        |v| v.mode = EpisodeMode::RefinementOnly.code() => "method", WireError::Inconsistent { .. },
        |v| v.bag = Name::new("bag\tB").unwrap() => "bag", WireError::Inconsistent { .. },
        |v| v.bag.bytes[0] = 0x80 => "bag", WireError::NotUtf8 { .. },
        |v| v.request_id = 0 => "request_id", WireError::IntOutOfRange { .. },
    );
    cases!(pipe, EpisodeCommand::simple(5, CommandCode::Abort), EpisodeCommand::validate;
        |v| v.bag = Name::new("B").unwrap() => "bag", WireError::Inconsistent { .. },
        |v| v.mode = 1 => "mode", WireError::Inconsistent { .. },
        |v| v.reserved[2] = 1 => "reserved", WireError::Inconsistent { .. },
    );

    let pipe = Pipe::<EpisodeReply>::new(&d, "c/reply");
    cases!(pipe, samples::episode_reply(), EpisodeReply::validate;
        |v| v.version = 0 => "version", WireError::Version { .. },
        |v| v.status = 3 => "status", WireError::UnknownCode { .. },
        |v| v.phase = 0 => "phase", WireError::UnknownCode { .. },
        |v| v.stage = 4 => "stage", WireError::UnknownCode { .. },
        |v| v.stage = EpisodeStage::NotRunning.code() => "stage", WireError::Inconsistent { .. },
        |v| v.episode_id = 0 => "episode_id", WireError::Inconsistent { .. },
        |v| v.phase = EpisodePhase::Idle.code() => "episode_id", WireError::Inconsistent { .. },
        |v| { v.status = ReplyStatus::Rejected.code(); v.text = Text::empty() } => "text", WireError::Inconsistent { .. },
        |v| v.text.bytes[1] = 0xFE => "text", WireError::NotUtf8 { valid_up_to: 1, .. },
    );

    let pipe = Pipe::<EpisodeEvent>::new(&d, "c/event");
    cases!(pipe, samples::episode_event(), EpisodeEvent::validate;
        |v| v.version = 4 => "version", WireError::Version { .. },
        |v| v.kind = 0 => "kind", WireError::UnknownCode { .. },
        |v| v.stage = 0 => "stage", WireError::UnknownCode { .. },
        |v| v.has_metrics = 2 => "has_metrics", WireError::UnknownCode { .. },
        |v| v.seq = 0 => "seq", WireError::IntOutOfRange { .. },
        |v| v.episode_id = 0 => "episode_id", WireError::IntOutOfRange { .. },
        |v| v.metrics.area_ratio = NAN => "area_ratio", WireError::NotFinite { .. },
        |v| v.has_metrics = 0 => "metrics", WireError::Inconsistent { .. },
        |v| { v.has_metrics = 0; v.metrics = BagMetricsMsg::default() } => "has_metrics", WireError::Inconsistent { .. },
        |v| v.reserved3[0] = 1 => "reserved3", WireError::Inconsistent { .. },
    );
    // An error inside the embedded snapshot says where it is embedded.
    let mut v = samples::episode_event();
    v.metrics.area_ratio = NAN;
    let err = pipe.carry(v).validate().unwrap_err();
    assert_eq!(err.at().within, Some(("EpisodeEvent", "metrics")));
    assert_eq!(
        err.to_string(),
        "EpisodeEvent.metrics → BagMetricsMsg.area_ratio = NaN is not a finite number"
    );

    let pipe = Pipe::<Heartbeat>::new(&d, "c/heartbeat");
    cases!(pipe, samples::heartbeat(), Heartbeat::validate;
        |v| v.version = 2 => "version", WireError::Version { .. },
        |v| v.process = 0 => "process", WireError::UnknownCode { .. },
        |v| v.status = 6 => "status", WireError::UnknownCode { .. },
        |v| v.pid = 0 => "pid", WireError::IntOutOfRange { .. },
        |v| v.seq = 0 => "seq", WireError::IntOutOfRange { .. },
        |v| v.reserved2[1] = 1 => "reserved2", WireError::Inconsistent { .. },
    );
}
