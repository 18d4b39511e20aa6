//! Issue 7's fault matrix, a rogue process: a node of the test's own in the stack's domain
//! publishing on every service what no bilbo process would — NaN and infinite values, values
//! out of range, wrong slice lengths, wrong type versions, replayed and out-of-order sequence
//! numbers, floods. Where a bilbo process owns a service's one writer the rogue cannot even get
//! a port (checked first); to speak on such a service it takes the place of the process that
//! owns it (the planner, perception, the mocap source, an arm). After every case: no setpoint
//! outside the limits reached an arm, the daemon (or the process spoken to) keeps running, and
//! where an episode ran, its outcome and the fault are in its recording. Table: docs/faults.md.
#![allow(clippy::unwrap_used)]

use std::collections::BTreeMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};
use std::time::{Duration, Instant};

use bilbo_config::JointLimits;
use bilbo_harness::events::{self, EventLog};
use bilbo_harness::faults::{Expect, assert_aborted, check_everything_received, check_recording};
use bilbo_harness::full::{FullStack, Peer, STEP};
use bilbo_harness::safety::check_received;
use bilbo_harness::stack::RecordedSetpoint;
use bilbo_harness::{Stack, quintic_move, read_arm_record, to_samples};
use bilbo_process::monotonic_ns;
use bilbo_recording::OutcomeResult;
use bilbo_shm_types::open;
use bilbo_shm_types::setpoint::{BLACKBOARD_KEY, SETPOINT_HISTORY};
use bilbo_shm_types::trajectory::trajectory_header;
use bilbo_shm_types::{
    Arm, ArmBackend, ArmMode, ArmState, BagMetricsMsg, BimanualSample, CommandCode, EpisodeCommand,
    EpisodeMode, HealthStatus, Heartbeat, InitialState, JOINTS, JointSetpoint, Joints, LoopMode,
    MarkerFrame, MarkerSource, MethodCode, Name, PlanKind, PlanReply, PlanRequest, PlanStatus,
    ProcessKind, ReplyStatus, RobotModelCode, SettledRequest, SettledStatus, TrajectoryHeader,
    WIRE_VERSION, qos,
};
use iceoryx2::prelude::{ZeroCopySend, ipc};

const START: Joints = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];

fn limits() -> (JointLimits, JointLimits) {
    bilbo_config::defaults().unwrap().arm_limits()
}

fn rogue_node(domain: &str) -> iceoryx2::node::Node<ipc::Service> {
    bilbo_process::create_node(Some(domain), "rogue").unwrap()
}

/// A type that claims a bilbo wire type's name with another layout.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, ZeroCopySend)]
#[type_name("bilbo::v1::BimanualSample")]
struct FakeSample {
    q: [f64; 3],
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Default, ZeroCopySend)]
#[type_name("bilbo::v1::JointSetpoint")]
struct FakeSetpoint {
    seq: u64,
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Default, ZeroCopySend)]
#[type_name("bilbo::v1::Heartbeat")]
struct FakeHeartbeat {
    seq: u32,
}

/// With the whole stack running, the rogue gets no second writer on any service that has one
/// (iceoryx2's limits in `bilbo_shm_types::qos`), and cannot open a service with a type of
/// another layout under the bilbo type's name; the stack goes on unharmed.
#[test]
fn a_rogue_gets_no_second_writer_anywhere_and_no_port_with_a_wrong_type() {
    let mut f = FullStack::start(&[]);
    let before = f.wait_clear();
    let node = rogue_node(&f.stack.domain);
    let names = &f.stack.names;
    let mut granted = Vec::new();
    let mut refused = 0;
    let mut check = |what: &str, got: bool| {
        if got {
            granted.push(what.to_owned());
        } else {
            refused += 1;
        }
    };
    let traj = open::trajectory(&node, names).unwrap();
    check(
        "trajectory publisher",
        open::trajectory_publisher(&traj).is_ok(),
    );
    for arm in Arm::BOTH {
        let sp = open::open_setpoint_blackboard(&node, names, arm).unwrap();
        check(
            &format!("{} setpoint writer", arm.name()),
            sp.writer_builder().create().is_ok(),
        );
        let st = open::open_arm_state_blackboard(&node, names, arm).unwrap();
        check(
            &format!("{} state writer", arm.name()),
            st.writer_builder().create().is_ok(),
        );
    }
    let status = open::open_status_blackboard(&node, names).unwrap();
    check("status writer", status.writer_builder().create().is_ok());
    let metrics = open::bag_metrics(&node, names).unwrap();
    check(
        "bag_metrics publisher",
        open::publisher(&metrics, &qos::BAG_METRICS).is_ok(),
    );
    let markers = open::markers(&node, names).unwrap();
    check(
        "markers publisher",
        open::publisher(&markers, &qos::MARKERS).is_ok(),
    );
    let events_svc = open::events(&node, names).unwrap();
    check(
        "events publisher",
        open::publisher(&events_svc, &qos::EVENTS).is_ok(),
    );
    for kind in [
        ProcessKind::Control,
        ProcessKind::Planner,
        ProcessKind::Perception,
        ProcessKind::ArmLeft,
        ProcessKind::ArmRight,
        ProcessKind::Mocap,
    ] {
        let hb = open::heartbeat(&node, names, kind).unwrap();
        check(
            &format!("{} heartbeat publisher", kind.name()),
            open::publisher(&hb, &qos::HEARTBEAT).is_ok(),
        );
    }
    let plan = open::plan(&node, names).unwrap();
    check("plan server", plan.server_builder().create().is_ok());
    let episode = open::episode(&node, names).unwrap();
    check("episode server", episode.server_builder().create().is_ok());
    let settled = open::settled(&node, names).unwrap();
    check("settled server", settled.server_builder().create().is_ok());
    assert!(granted.is_empty(), "the rogue was granted: {granted:?}");
    assert_eq!(refused, 18);

    // Another layout under the bilbo type's name: iceoryx2 refuses to open the service.
    let wrong_slice = node
        .service_builder(names.trajectory())
        .publish_subscribe::<[FakeSample]>()
        .user_header::<TrajectoryHeader>()
        .open();
    assert!(wrong_slice.is_err(), "a trajectory service of FakeSample");
    let wrong_beat = node
        .service_builder(names.heartbeat(ProcessKind::Planner))
        .publish_subscribe::<FakeHeartbeat>()
        .open();
    assert!(wrong_beat.is_err(), "a heartbeat service of FakeHeartbeat");
    let sp = open::open_setpoint_blackboard(&node, names, Arm::Left).unwrap();
    let reader = sp.reader_builder().create().unwrap();
    assert!(
        reader.entry::<FakeSetpoint>(&BLACKBOARD_KEY).is_err(),
        "a setpoint entry read as FakeSetpoint"
    );
    drop((
        traj, status, metrics, markers, events_svc, plan, episode, settled, reader, sp,
    ));
    drop(node);
    let after = f.fresh_status(&before);
    assert!(
        after
            .arms
            .iter()
            .all(|a| a.mode == LoopMode::Holding.code()),
        "{after:?}"
    );
    assert_eq!(after.last_fault.as_str(), Some(""), "no fault: {after:?}");
    let (ended, leftovers) = f.finish();
    check_everything_received(&ended);
    leftovers.assert_none();
}

fn target(delta: f64) -> Joints {
    let mut q = START;
    for j in 0..JOINTS {
        q[j] += delta * if j % 2 == 0 { 1.0 } else { -1.0 };
    }
    q
}

fn header(plan_id: u64, samples: &[BimanualSample]) -> TrajectoryHeader {
    trajectory_header(
        plan_id,
        plan_id,
        samples.len() as u32,
        PlanKind::DynamicPrimitive,
        MethodCode::Opt,
        [RobotModelCode::Fer, RobotModelCode::Fr3],
        samples[0].q_left,
        samples[0].q_right,
    )
}

fn execute(s: &mut Stack) -> bilbo_shm_types::EpisodeReply {
    s.command(|id| EpisodeCommand::simple(id, CommandCode::Execute))
}

fn stop_arm(s: &mut Stack, index: usize, name: &str) -> Vec<RecordedSetpoint> {
    s.proc(index).signal(libc::SIGTERM);
    assert!(s.proc(index).wait(STEP).success());
    read_arm_record(&s.path(&format!("record_{name}.csv")))
}

/// Trajectories no planner would send, offered to the daemon over the trajectory service and
/// executed: each is refused with a reason before a single setpoint of it is sent — on arrival
/// (the wire checks) or by the acceptance gate (limits, start pose) — and the daemon goes on.
/// A refused arrival also forgets the one received before it: `execute` never runs an older
/// trajectory than the one last offered. A flood leaves the newest; a replayed trajectory no
/// longer starts where the arms are.
#[test]
fn rogue_trajectories_are_refused_before_any_setpoint_is_sent() {
    let mut s = Stack::new();
    let left_arm = s.spawn_arm("left", &[]);
    let right_arm = s.spawn_arm("right", &[]);
    let control = s.spawn_control(&[]);
    s.wait_holding(STEP);
    let good = to_samples(
        &quintic_move(&START, &target(0.1), 0.8),
        &quintic_move(&START, &target(-0.1), 0.8),
    );
    let too_fast = to_samples(
        &quintic_move(&START, &target(0.15), 0.05),
        &quintic_move(&START, &target(-0.15), 0.05),
    );
    let mut next_id = 100;
    let mut id = || {
        next_id += 1;
        next_id
    };
    type Bad = (
        &'static str,
        Box<dyn Fn(&mut TrajectoryHeader, &mut Vec<BimanualSample>)>,
        &'static str,
    );
    let cases: Vec<Bad> = vec![
        (
            "NaN",
            Box::new(|_, s| s[200].q_left[2] = f64::NAN),
            "q_left",
        ),
        (
            "+inf",
            Box::new(|_, s| s[300].dq_right[0] = f64::INFINITY),
            "dq_right",
        ),
        (
            "-inf",
            Box::new(|_, s| s[5].q_right[6] = f64::NEG_INFINITY),
            "q_right",
        ),
        (
            "|q| > 2 pi",
            Box::new(|_, s| s[100].q_left[0] = 7.0),
            "q_left",
        ),
        (
            "|dq| > 10 rad/s",
            Box::new(|_, s| s[100].dq_left[3] = 11.0),
            "dq_left",
        ),
        (
            "slice shorter than declared",
            Box::new(|h, _| h.samples += 5),
            "samples",
        ),
        (
            "slice longer than declared",
            Box::new(|h, _| h.samples -= 5),
            "samples",
        ),
        (
            "wire version 2",
            Box::new(|h, _| h.version = WIRE_VERSION + 1),
            "version",
        ),
        ("plan id 0", Box::new(|h, _| h.plan_id = 0), "plan_id"),
        ("dt 2 ms", Box::new(|h, _| h.dt_ns = 2_000_000), "dt_ns"),
        (
            "request id 0",
            Box::new(|h, _| h.request_id = 0),
            "request_id",
        ),
        ("unknown kind", Box::new(|h, _| h.kind = 0xEE), "kind"),
        ("unknown flags", Box::new(|h, _| h.flags = 0x80), "flags"),
        (
            "refinement with a DMP method",
            Box::new(|h, _| h.kind = PlanKind::RefinementStep.code()),
            "method",
        ),
        (
            "header start is not the first sample",
            Box::new(|h, _| h.start_left[1] += 1e-6),
            "start pose",
        ),
        (
            "planned for an FR3 on the FER arm",
            Box::new(|h, _| h.robot_left = RobotModelCode::Fr3.code()),
            "planned for",
        ),
        (
            "beyond joint 1's position limit",
            Box::new(|h, s| {
                for x in s.iter_mut().skip(10) {
                    x.q_left[0] = 2.95;
                }
                h.start_left = s[0].q_left;
            }),
            "joint 1",
        ),
        (
            "does not start where the arms hold",
            Box::new(|h, s| {
                for x in s.iter_mut() {
                    x.q_right[3] += 0.01;
                }
                h.start_right = s[0].q_right;
            }),
            "start",
        ),
    ];
    let mut refused = 0u64;
    let mut log = EventLog::new(&s);
    let mut seen_faults = 0;
    for (name, spoil, says) in &cases {
        let mut samples = good.clone();
        let mut h = header(id(), &samples);
        spoil(&mut h, &mut samples);
        // A good trajectory just before it, given a moment to arrive: never the one executed.
        s.publish_trajectory(header(id(), &good), &good);
        std::thread::sleep(Duration::from_millis(20));
        // The slice sent is as declared unless the case is about the length.
        let sent: Vec<BimanualSample> = samples;
        s.publish_trajectory(h, &sent);
        let reply = execute(&mut s);
        let text = reply.text.as_str().unwrap_or("").to_owned();
        assert_eq!(
            reply.status,
            ReplyStatus::Rejected.code(),
            "{name}: executed ({text})"
        );
        refused += 1;
        // Refused on arrival, the reason is the fault event the daemon published (and
        // `execute` finds no trajectory); refused by the gate, it is the reply.
        if !text.contains(says) {
            assert!(text.contains("no trajectory"), "{name}: {text:?}");
            let deadline = Instant::now() + STEP;
            while !log.faults()[seen_faults..]
                .iter()
                .any(|t| t.contains("rejected on arrival") && t.contains(says))
            {
                assert!(
                    Instant::now() < deadline,
                    "{name}: no fault naming {says:?} among {:?}",
                    &log.faults()[seen_faults..]
                );
                std::thread::sleep(Duration::from_millis(2));
            }
        }
        seen_faults = log.faults().len();
    }
    // Too fast for the limits: the acceptance gate's rejection names joint and quantity.
    s.publish_trajectory(header(id(), &too_fast), &too_fast);
    let reply = execute(&mut s);
    assert_eq!(reply.status, ReplyStatus::Rejected.code());
    assert!(
        reply
            .text
            .as_str()
            .unwrap()
            .contains("rejected before any setpoint was sent")
    );
    refused += 1;
    // A flood: 300 trajectories back to back; the newest is the one executed.
    let mut last = 0;
    for _ in 0..300 {
        last = id();
        s.publish_trajectory(header(last, &good), &good);
    }
    let reply = execute(&mut s);
    assert_eq!(
        reply.status,
        ReplyStatus::Accepted.code(),
        "{:?}",
        reply.text.as_str()
    );
    assert!(
        reply
            .text
            .as_str()
            .unwrap()
            .contains(&format!("plan {last} "))
    );
    s.wait_for("the flood's newest plan to finish", STEP, |s| {
        s.status().is_some_and(|st| {
            st.arms
                .iter()
                .all(|a| a.finished_plan_id == last && a.mode == LoopMode::Holding.code())
        })
    });
    // The same trajectory again: the arms are at its end now, it starts elsewhere.
    s.publish_trajectory(header(last, &good), &good);
    let reply = execute(&mut s);
    assert_eq!(reply.status, ReplyStatus::Rejected.code(), "a replay ran");
    refused += 1;
    // A trajectory nobody executes (a planner's late answer to an episode that ended), then
    // the one meant: the arm threads keep the last plan's buffers, and the unexecuted one must
    // not leave the new one without any.
    let back = to_samples(
        &quintic_move(&target(0.1), &START, 0.8),
        &quintic_move(&target(-0.1), &START, 0.8),
    );
    s.publish_trajectory(header(id(), &back), &back);
    std::thread::sleep(Duration::from_millis(20));
    let meant = id();
    s.publish_trajectory(header(meant, &back), &back);
    let reply = execute(&mut s);
    assert_eq!(
        reply.status,
        ReplyStatus::Accepted.code(),
        "{:?}",
        reply.text.as_str()
    );
    assert!(
        reply
            .text
            .as_str()
            .unwrap()
            .contains(&format!("plan {meant} "))
    );
    s.wait_for("the meant plan to finish", STEP, |s| {
        s.status().is_some_and(|st| {
            st.arms
                .iter()
                .all(|a| a.finished_plan_id == meant && a.mode == LoopMode::Holding.code())
        })
    });
    let st = s.status().unwrap();
    assert!(
        st.rejected >= refused,
        "{} rejections counted, {refused} refused",
        st.rejected
    );
    assert_eq!(
        st.accepted, 2,
        "only the flood's newest and the meant one were accepted"
    );
    // Nothing of a refused trajectory reached an arm; what did is within the limits.
    s.proc(control).signal(libc::SIGTERM);
    assert!(s.proc(control).wait(STEP).success());
    let (ll, rl) = limits();
    for (i, arm, limits) in [(left_arm, "left", &ll), (right_arm, "right", &rl)] {
        let got = stop_arm(&mut s, i, arm);
        assert!(
            got.iter()
                .all(|r| r.plan_id == 0 || r.plan_id == last || r.plan_id == meant),
            "{arm}: a setpoint of a refused plan arrived"
        );
        check_received(&got, &[], limits, arm).unwrap_or_else(|e| panic!("{e}"));
    }
}

/// The rogue takes the planner's place in an episode (its plan server, its trajectory
/// publisher and its heartbeat, so the daemon thinks the planner alive) and answers each plan
/// request with something wrong: an invalid reply, a trajectory with NaN, one too fast for the
/// limits, one that does not start where the arms are, one whose plan id is not the reply's.
/// Every episode is aborted with the reason before a setpoint of it is sent, the fault and the
/// outcome are in its recording, and the arms never leave their hold.
#[test]
fn a_rogue_planner_gets_every_episode_aborted_before_a_setpoint_is_sent() {
    let mut f = FullStack::start(&[]);
    f.stop(Peer::Planner);
    let node = rogue_node(&f.stack.domain);
    let names = f.stack.names.clone();
    let plan = open::plan(&node, &names).unwrap();
    let server = plan.server_builder().create().unwrap();
    let traj = open::trajectory(&node, &names).unwrap();
    let publisher = open::trajectory_publisher(&traj).unwrap();
    let hb = open::heartbeat(&node, &names, ProcessKind::Planner).unwrap();
    let beats = open::publisher(&hb, &qos::HEARTBEAT).unwrap();
    let mut beat_seq = 0u64;
    let mut beat = || {
        beat_seq += 1;
        let h = Heartbeat::new(
            ProcessKind::Planner,
            HealthStatus::Ready,
            std::process::id(),
            beat_seq,
            monotonic_ns(),
        );
        beats.send_copy(h).unwrap();
    };
    beat();
    let mut expected = Vec::new();
    for case in 0..5 {
        let id = f.start_accepted(EpisodeMode::Bilbo);
        // Serve until the episode ends.
        let mut answered = false;
        let deadline = Instant::now() + STEP;
        let mut last_beat = Instant::now();
        loop {
            if last_beat.elapsed() > Duration::from_millis(100) {
                beat();
                last_beat = Instant::now();
            }
            if let Some(active) = server.receive().unwrap() {
                let req: PlanRequest = *active.payload();
                assert!(req.validate().is_ok(), "the daemon's request is valid");
                let plan_id = 1000 + case;
                let n = 600;
                let l = quintic_move(&req.start_left, &req.start_left, 0.6);
                let r = quintic_move(&req.start_right, &req.start_right, 0.6);
                let mut samples = to_samples(&l, &r);
                let mut h = trajectory_header(
                    plan_id,
                    req.request_id,
                    samples.len() as u32,
                    PlanKind::DynamicPrimitive,
                    MethodCode::Tau,
                    [RobotModelCode::Fer, RobotModelCode::Fr3],
                    samples[0].q_left,
                    samples[0].q_right,
                );
                let mut reply = PlanReply::planned(req.request_id, plan_id, samples.len() as u32);
                match case {
                    0 => reply.version = WIRE_VERSION + 1,
                    1 => samples[n / 2].q_left[1] = f64::NAN,
                    2 => {
                        let fast = quintic_move(&req.start_left, &target(0.15), 0.05);
                        samples = to_samples(
                            &fast,
                            &quintic_move(&req.start_right, &req.start_right, 0.05),
                        );
                        h.samples = samples.len() as u32;
                        reply.samples = h.samples;
                    }
                    3 => {
                        for s in &mut samples {
                            s.q_left[4] += 0.02;
                        }
                        h.start_left = samples[0].q_left;
                    }
                    _ => h.plan_id = plan_id + 1,
                }
                let mut loan = publisher.loan_slice_uninit(samples.len()).unwrap();
                *loan.user_header_mut() = h;
                loan.write_from_fn(|i| samples[i]).send().unwrap();
                active.send_copy(reply).unwrap();
                answered = true;
            }
            if f.events.end_of(id).is_some() {
                break;
            }
            assert!(Instant::now() < deadline, "episode {id} did not end");
            std::thread::sleep(Duration::from_millis(1));
        }
        assert!(answered, "the daemon asked the rogue planner");
        let why = match case {
            0 => "invalid planner reply",
            1 | 4 => "did not arrive",
            2 => "rejected before any setpoint was sent",
            _ => "rejected before any setpoint was sent",
        };
        assert_aborted(&mut f, id, why);
        expected.push((id, why, case == 1));
        f.wait_clear();
    }
    for (id, why, fault_on_arrival) in expected {
        check_recording(
            &f.finished_recording(id),
            Expect {
                outcome: Some(OutcomeResult::Aborted),
                complete: true,
                reason: why,
                fault: Some(if fault_on_arrival {
                    "trajectory rejected on arrival"
                } else {
                    why
                }),
            },
        );
    }
    let st = f.status().unwrap();
    assert_eq!(st.accepted, 0, "no rogue trajectory was accepted");
    drop((server, plan, publisher, traj, beats, hb));
    drop(node);
    let (ended, leftovers) = f.finish();
    for records in &ended.records {
        for r in records {
            assert!(
                r.iter().all(|s| s.plan_id == 0),
                "a plan setpoint reached an arm"
            );
        }
    }
    check_everything_received(&ended);
    leftovers.assert_none();
}

/// What the fake left arm writes, one phase at a time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
enum Phase {
    Good = 0,
    NanPosition = 1,
    OtherArm = 2,
    WireVersion = 3,
    Inconsistent = 4,
    RepeatedSeq = 5,
    ErrorFlags = 6,
}

/// The rogue is the left arm: a test thread writes the left arm's state blackboard at 1 kHz
/// (and reads its setpoints), valid at first so the daemon starts, then for a while each of:
/// a NaN position, the right arm's state, wire version 2, mode "moving" with error flags, a
/// `seq` that no longer changes (a replayed state). Each is refused as a state and the arm
/// goes stale (the daemon stops both arms within its bound), or, for the error flags, is the
/// arm error; valid states again clear the fault. The daemon runs on throughout, and every
/// setpoint either arm received is within its limits.
#[test]
fn a_rogue_arm_state_writer_makes_the_arm_stale_or_faulted_never_driven() {
    let mut s = Stack::new();
    let names = s.names.clone();
    let domain = s.domain.clone();
    let phase = Arc::new(AtomicU8::new(Phase::Good as u8));
    let done = Arc::new(AtomicBool::new(false));
    let fake = {
        let (phase, done) = (Arc::clone(&phase), Arc::clone(&done));
        std::thread::spawn(move || fake_left_arm(&domain, &names, &phase, &done))
    };
    let right_arm = s.spawn_arm("right", &[]);
    let control = s.spawn_control(&[]);
    s.wait_holding(STEP);
    for (p, expect) in [
        (Phase::NanPosition, "left arm state is stale"),
        (Phase::OtherArm, "left arm state is stale"),
        (Phase::WireVersion, "left arm state is stale"),
        (Phase::Inconsistent, "left arm state is stale"),
        (Phase::RepeatedSeq, "left arm state is stale"),
        (Phase::ErrorFlags, "left arm reports errors"),
    ] {
        phase.store(p as u8, Ordering::Relaxed);
        s.wait_for(
            &format!("{p:?}: the daemon to latch {expect:?}"),
            STEP,
            |s| {
                s.status().is_some_and(|st| {
                    st.last_fault
                        .as_str()
                        .is_some_and(|t| t.starts_with("latched") && t.contains(expect))
                })
            },
        );
        phase.store(Phase::Good as u8, Ordering::Relaxed);
        let cleared = monotonic_ns();
        s.wait_for(&format!("{p:?}: the fault to clear"), STEP, |s| {
            s.status().is_some_and(|st| {
                st.t_ns > cleared
                    && !st
                        .last_fault
                        .as_str()
                        .is_some_and(|t| t.starts_with("latched"))
                    && st.arms.iter().all(|a| a.mode == LoopMode::Holding.code())
            })
        });
        assert!(s.proc(control).running(), "the daemon died on {p:?}");
    }
    s.proc(control).signal(libc::SIGTERM);
    assert!(s.proc(control).wait(STEP).success());
    done.store(true, Ordering::Relaxed);
    let left = fake.join().unwrap();
    let (ll, rl) = limits();
    check_received(&left, &[], &ll, "left (the rogue's)").unwrap_or_else(|e| panic!("{e}"));
    let right = stop_arm(&mut s, right_arm, "right");
    check_received(&right, &[], &rl, "right").unwrap_or_else(|e| panic!("{e}"));
}

/// The fake left arm's thread: writes states by `phase`, records every setpoint it reads
/// (the setpoint history fills what a read missed), returns them in seq order.
fn fake_left_arm(
    domain: &str,
    names: &bilbo_shm_types::ServiceNames,
    phase: &AtomicU8,
    done: &AtomicBool,
) -> Vec<RecordedSetpoint> {
    let node = bilbo_process::create_node(Some(domain), "rogue-arm").unwrap();
    let board = open::create_arm_state_blackboard(&node, names, Arm::Left).unwrap();
    let writer = board.writer_builder().create().unwrap();
    let entry = writer.entry::<ArmState>(&BLACKBOARD_KEY).unwrap();
    let mut setpoints = None;
    let mut got: BTreeMap<u64, RecordedSetpoint> = BTreeMap::new();
    let mut seq = 0u64;
    let mut k = 0u64;
    while !done.load(Ordering::Relaxed) {
        k += 1;
        let p = phase.load(Ordering::Relaxed);
        if p != Phase::RepeatedSeq as u8 || seq == 0 {
            seq += 1;
        }
        let mut st = ArmState {
            version: WIRE_VERSION,
            arm: Arm::Left.code(),
            mode: ArmMode::Moving.code(),
            robot_model: RobotModelCode::Fer.code(),
            backend: ArmBackend::Sim.code(),
            seq,
            t_ns: monotonic_ns(),
            last_setpoint_seq: 0,
            error_flags: 0,
            q: START,
            dq: [0.0; JOINTS],
            q_commanded: START,
        };
        match p {
            x if x == Phase::NanPosition as u8 => st.q[2] = f64::NAN,
            x if x == Phase::OtherArm as u8 => st.arm = Arm::Right.code(),
            x if x == Phase::WireVersion as u8 => st.version = WIRE_VERSION + 1,
            x if x == Phase::Inconsistent as u8 => st.error_flags = 1 << 25,
            x if x == Phase::ErrorFlags as u8 => {
                st.mode = ArmMode::Error.code();
                st.error_flags = 1 << 25;
            }
            _ => {}
        }
        entry.update_with_copy(st);
        if setpoints.is_none() && k.is_multiple_of(10) {
            setpoints = open::open_setpoint_blackboard(&node, names, Arm::Left)
                .ok()
                .and_then(|b| {
                    let r = b.reader_builder().create().ok()?;
                    let e = r.entry::<JointSetpoint>(&BLACKBOARD_KEY).ok()?;
                    Some((b, r, e))
                });
        }
        if let Some((_, _, e)) = &setpoints {
            let sp = *e.get();
            if sp.validate().is_ok() && !sp.is_unset() {
                got.entry(sp.seq).or_insert(RecordedSetpoint {
                    seq: sp.seq,
                    plan_id: sp.plan_id,
                    sample: sp.sample,
                    q: sp.q,
                });
                for back in 1..SETPOINT_HISTORY {
                    if let Some((s, plan_id, sample, q)) = sp.earlier(back) {
                        got.entry(s).or_insert(RecordedSetpoint {
                            seq: s,
                            plan_id,
                            sample,
                            q,
                        });
                    }
                }
            }
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    got.into_values().collect()
}

/// The rogue is the mocap source and offers perception frames with NaN, infinite and absurd
/// coordinates, too many markers, wire version 2, an unknown source, replayed and reordered
/// frame numbers, time stamps going back, and a flood: perception rejects each (none becomes
/// a metrics message), keeps its heartbeat, and turns the good frames between them into
/// metrics.
#[test]
fn a_rogue_mocap_source_gets_no_bad_frame_through_perception() {
    let mut s = Stack::new();
    let perception = s.spawn("bilbo-perception", &["--bag", "A"]);
    let node = rogue_node(&s.domain);
    let markers = open::markers(&node, &s.names).unwrap();
    let publisher = open::publisher(&markers, &qos::MARKERS).unwrap();
    let metrics_svc = open::bag_metrics(&node, &s.names).unwrap();
    let metrics = metrics_svc.subscriber_builder().create().unwrap();
    // Perception's subscriber is there once it started.
    s.wait_for("perception to subscribe to the markers", STEP, |_| {
        iceoryx2::prelude::PortFactory::dynamic_config(&markers).number_of_subscribers() >= 1
    });
    // An open bag seen from above (mocap frame, Y up): a round rim of 32 markers 0.2 m across
    // at 1 m, and 6 on the bottom 0.25 m below (the shape of perception's own tests).
    let mut rim: Vec<[f64; 3]> = Vec::new();
    for i in 0..16 {
        let t = i as f64 * std::f64::consts::TAU / 16.0;
        rim.push([0.1 * t.sin(), 1.0, 0.1 * t.cos()]);
        rim.push([0.09 * (t + 0.2).sin(), 0.985, 0.09 * (t + 0.2).cos()]);
    }
    for i in 0..6 {
        let t = i as f64 * std::f64::consts::TAU / 6.0;
        rim.push([0.04 * t.sin(), 0.75, 0.04 * t.cos()]);
    }
    let t0 = monotonic_ns();
    let frame = |n: u64, t: u64| MarkerFrame::from_points(n, t, MarkerSource::Sim, &rim).unwrap();
    let mut good = Vec::new();
    let mut bad = Vec::new();
    // Every metrics message perception publishes, read as it comes (its buffer keeps 8).
    let mut seen: Vec<u64> = Vec::new();
    let drain = |seen: &mut Vec<u64>| {
        while let Some(m) = metrics.receive().unwrap() {
            let m: BagMetricsMsg = *m.payload();
            assert!(
                m.validate().is_ok(),
                "perception published an invalid message"
            );
            seen.push(m.frame_number);
        }
    };
    let send = |f: MarkerFrame, seen: &mut Vec<u64>| {
        publisher.send_copy(f).unwrap();
        // Time for perception to take it (it waits 1 ms between looks).
        let until = Instant::now() + Duration::from_millis(20);
        while Instant::now() < until {
            drain(seen);
            std::thread::sleep(Duration::from_millis(1));
        }
    };
    let mut offer = |f: MarkerFrame, is_good: bool, seen: &mut Vec<u64>| {
        if is_good {
            good.push(f.frame_number);
        } else {
            bad.push(f.frame_number);
        }
        send(f, seen);
    };
    let ms = 1_000_000;
    offer(frame(10, t0 + 10 * ms), true, &mut seen);
    let mut f = frame(11, t0 + 11 * ms);
    f.markers[3][1] = f64::NAN;
    offer(f, false, &mut seen);
    let mut f = frame(12, t0 + 12 * ms);
    f.markers[0][0] = f64::INFINITY;
    offer(f, false, &mut seen);
    let mut f = frame(13, t0 + 13 * ms);
    f.markers[5][2] = 1.0e4;
    offer(f, false, &mut seen);
    let mut f = frame(14, t0 + 14 * ms);
    f.count = 600;
    offer(f, false, &mut seen);
    let mut f = frame(15, t0 + 15 * ms);
    f.version = WIRE_VERSION + 1;
    offer(f, false, &mut seen);
    let mut f = frame(16, t0 + 16 * ms);
    f.source = 0xEE;
    offer(f, false, &mut seen);
    offer(frame(20, t0 + 20 * ms), true, &mut seen);
    // Replayed, reordered, time going back.
    offer(frame(20, t0 + 21 * ms), false, &mut seen);
    offer(frame(18, t0 + 18 * ms), false, &mut seen);
    offer(frame(21, t0 + 19 * ms), false, &mut seen);
    offer(frame(22, t0 + 22 * ms), true, &mut seen);
    // A flood: 2000 frames as fast as they can be sent, every other one invalid.
    for k in 0..2000u64 {
        let n = 100 + k;
        let mut f = frame(n, t0 + (100 + k) * ms);
        if k % 2 == 1 {
            f.markers[1][0] = f64::NAN;
        }
        publisher.send_copy(f).unwrap();
        if k % 10 == 0 {
            drain(&mut seen);
        }
    }
    offer(frame(5000, t0 + 5000 * ms), true, &mut seen);
    // Every metrics message perception published is of a good frame (the flood's valid ones
    // are good too; its NaN ones are odd-offset numbers).
    let deadline = Instant::now() + STEP;
    while !seen.contains(&5000) {
        drain(&mut seen);
        assert!(
            Instant::now() < deadline,
            "no metrics of the last good frame"
        );
        assert!(s.proc(perception).running(), "perception died");
        std::thread::sleep(Duration::from_millis(2));
    }
    // A bad frame's number is never published (a replayed one's good original once only).
    for n in &seen {
        let flood_bad = (100..2100).contains(n) && (n - 100) % 2 == 1;
        assert!(
            (good.contains(n) || (100..2100).contains(n)) && !flood_bad,
            "frame {n} was rejected-worthy but published"
        );
        assert_eq!(
            seen.iter().filter(|m| *m == n).count(),
            1,
            "frame {n} published twice (a replay got through)"
        );
    }
    assert!(!bad.is_empty());
    for n in [10u64, 20, 22, 5000] {
        assert!(seen.contains(&n), "good frame {n} not published: {seen:?}");
    }
    // A settled request still gets an answer.
    let settled = open::settled(&node, &s.names).unwrap();
    let client = settled.client_builder().create().unwrap();
    let pending = client.send_copy(SettledRequest::new(1, 1, 0)).unwrap();
    let deadline = Instant::now() + STEP;
    let reply = loop {
        if let Some(r) = pending.receive().unwrap() {
            break *r.payload();
        }
        assert!(Instant::now() < deadline, "no settled reply");
        std::thread::sleep(Duration::from_millis(2));
    };
    assert_eq!(reply.status(), Ok(SettledStatus::Ready));
    drop((
        pending,
        client,
        settled,
        metrics,
        metrics_svc,
        publisher,
        markers,
    ));
    drop(node);
    s.proc(perception).signal(libc::SIGTERM);
    let status = s.proc(perception).wait(STEP);
    assert!(status.success(), "perception exit {status}");
    let log = s.proc(perception).log_text();
    assert!(
        log.contains("rejected"),
        "perception reports its rejections: {log}"
    );
}

/// Commands and requests no bilboctl would send, to the daemon (episode), the planner (plan)
/// and perception (settled): wrong wire version, unknown codes, missing or contradictory
/// fields, a zero request id, non-finite and out-of-range values, and floods from several
/// clients. Each gets a refusal naming the field, and every process goes on serving.
#[test]
fn rogue_commands_and_requests_are_refused_and_every_server_goes_on() {
    let mut f = FullStack::start(&[]);
    f.wait_clear();
    let node = rogue_node(&f.stack.domain);
    let names = f.stack.names.clone();
    fn ask<
        Req: Copy + std::fmt::Debug + ZeroCopySend,
        Resp: Copy + std::fmt::Debug + ZeroCopySend,
    >(
        client: &iceoryx2::port::client::Client<ipc::Service, Req, (), Resp, ()>,
        req: Req,
    ) -> Resp {
        let pending = client.send_copy(req).unwrap();
        let deadline = Instant::now() + STEP;
        loop {
            if let Some(r) = pending.receive().unwrap() {
                return *r.payload();
            }
            assert!(Instant::now() < deadline, "no reply to {req:?}");
            std::thread::sleep(Duration::from_millis(2));
        }
    }
    // The daemon.
    let episode = open::episode(&node, &names).unwrap();
    let client = episode.client_builder().create().unwrap();
    let bag = Name::new_name("A").unwrap();
    let start = EpisodeCommand::start(
        1,
        bag,
        InitialState::Hard,
        EpisodeMode::Bilbo,
        MethodCode::Tau,
    );
    let mut commands: Vec<(&str, EpisodeCommand, &str)> = Vec::new();
    let mut c = start;
    c.version = WIRE_VERSION + 1;
    commands.push(("wire version 2", c, "version"));
    let mut c = start;
    c.command = 0x77;
    commands.push(("unknown command", c, "command"));
    let mut c = start;
    c.request_id = 0;
    commands.push(("request id 0", c, "request_id"));
    let mut c = start;
    c.mode = 0;
    commands.push(("no mode", c, "mode"));
    let mut c = start;
    c.method = MethodCode::Linear.code();
    commands.push(("bilbo mode with the linear method", c, "method"));
    let mut c = start;
    c.reserved = [1, 0, 0, 0];
    commands.push(("reserved bytes set", c, "reserved"));
    let mut c = start;
    c.bag = Name::new_name("Z").unwrap();
    commands.push(("unknown bag", c, "unknown bag"));
    let mut c = EpisodeCommand::simple(2, CommandCode::Abort);
    c.state = InitialState::Hard.code();
    commands.push(("abort with parameters", c, "state"));
    commands.push((
        "execute without a trajectory",
        EpisodeCommand::simple(3, CommandCode::Execute),
        "no trajectory",
    ));
    for (name, cmd, says) in &commands {
        let reply = ask(&client, *cmd);
        assert!(reply.validate().is_ok(), "{name}: an invalid reply");
        assert_eq!(
            reply.status,
            ReplyStatus::Rejected.code(),
            "{name}: accepted"
        );
        let text = reply.text.as_str().unwrap_or("");
        assert!(
            text.contains(says),
            "{name}: {text:?} does not name {says:?}"
        );
    }
    // A flood from every client slot the service has left: 200 status requests each.
    let clients: Vec<_> = (0..2)
        .map(|_| episode.client_builder().create().unwrap())
        .collect();
    for k in 0..200u64 {
        for c in &clients {
            let reply = ask(c, EpisodeCommand::simple(k + 10, CommandCode::Status));
            assert_eq!(reply.status, ReplyStatus::Accepted.code());
        }
    }
    // The planner.
    let plan = open::plan(&node, &names).unwrap();
    let planner = plan.client_builder().create().unwrap();
    let good = PlanRequest::new(
        1,
        PlanKind::RefinementStep,
        MethodCode::Linear,
        -0.01,
        [START, START],
        bag,
    );
    let mut requests: Vec<(&str, PlanRequest)> = Vec::new();
    let mut r = good;
    r.version = WIRE_VERSION + 1;
    requests.push(("wire version 2", r));
    let mut r = good;
    r.step_m = f64::NAN;
    requests.push(("NaN step", r));
    let mut r = good;
    r.step_m = 5.0;
    requests.push(("a 5 m step", r));
    let mut r = good;
    r.step_m = 0.0;
    requests.push(("a zero step", r));
    let mut r = good;
    r.method = MethodCode::Opt.code();
    requests.push(("a refinement with a DMP method", r));
    let mut r = good;
    r.start_left[0] = f64::INFINITY;
    requests.push(("an infinite start", r));
    let mut r = good;
    r.start_right[3] = 9.0;
    requests.push(("a start beyond 2 pi", r));
    let mut r = good;
    r.kind = 0x55;
    requests.push(("unknown kind", r));
    for (k, (name, mut req)) in requests.into_iter().enumerate() {
        req.request_id = 100 + k as u64;
        let reply = ask(&planner, req);
        assert!(reply.validate().is_ok(), "{name}: an invalid reply");
        assert_ne!(reply.status(), Ok(PlanStatus::Planned), "{name}: planned");
        assert!(!reply.error.is_empty(), "{name}: no reason");
    }
    // Perception.
    let settled = open::settled(&node, &names).unwrap();
    let perception = settled.client_builder().create().unwrap();
    for (name, req) in [
        ("no frames", SettledRequest::new(1, 0, 0)),
        ("more frames than kept", SettledRequest::new(2, 10_000, 0)),
        ("request id 0", SettledRequest::new(0, 12, 0)),
        ("wire version 2", {
            let mut r = SettledRequest::new(3, 12, 0);
            r.version = WIRE_VERSION + 1;
            r
        }),
    ] {
        let reply = ask(&perception, req);
        assert!(reply.validate().is_ok(), "{name}: an invalid reply");
        assert_ne!(
            reply.status(),
            Ok(SettledStatus::Ready),
            "{name}: answered as ready"
        );
    }
    drop((perception, settled, planner, plan, clients, client, episode));
    drop(node);
    // Everyone still serves: an episode runs to its first motion.
    let id = f.start_accepted(EpisodeMode::RefinementOnly);
    f.wait_step_started(id, bilbo_shm_types::EpisodeStage::Refinement);
    f.abort();
    assert_aborted(&mut f, id, "aborted by the operator");
    for p in [Peer::Control, Peer::Planner, Peer::Perception] {
        assert!(f.running(p), "{} died", p.name());
    }
    let (ended, leftovers) = f.finish();
    check_everything_received(&ended);
    leftovers.assert_none();
}

/// With no planner running, the rogue publishes planner heartbeats that must not make the
/// daemon think it alive: replayed (the same seq again), going back, of another process, wire
/// version 2, pid 0 — and a flood of them. An episode started then is aborted at once: the
/// planner was never heard from.
#[test]
fn rogue_heartbeats_do_not_bring_a_dead_planner_back() {
    let mut f = FullStack::start(&[]);
    f.stop(Peer::Planner);
    f.wait_clear();
    let node = rogue_node(&f.stack.domain);
    let hb = open::heartbeat(&node, &f.stack.names, ProcessKind::Planner).unwrap();
    let publisher = open::publisher(&hb, &qos::HEARTBEAT).unwrap();
    let beat = |seq: u64| {
        Heartbeat::new(
            ProcessKind::Planner,
            HealthStatus::Ready,
            4242,
            seq,
            monotonic_ns(),
        )
    };
    // The first one is valid: from then on only a newer seq (or another pid) counts.
    publisher.send_copy(beat(1_000_000)).unwrap();
    let id = f.start_accepted(EpisodeMode::Bilbo);
    let mut k = 0u64;
    while f.events.end_of(id).is_none() {
        k += 1;
        let bad = match k % 5 {
            0 => beat(1_000_000),
            1 => beat(1_000_000 - k),
            2 => Heartbeat::new(
                ProcessKind::Perception,
                HealthStatus::Ready,
                4242,
                2_000_000 + k,
                monotonic_ns(),
            ),
            3 => {
                let mut b = beat(3_000_000 + k);
                b.version = WIRE_VERSION + 1;
                b
            }
            _ => {
                let mut b = beat(4_000_000 + k);
                b.pid = 0;
                b
            }
        };
        publisher.send_copy(bad).unwrap();
        if !k.is_multiple_of(50) {
            std::thread::sleep(Duration::from_micros(200));
        }
        assert!(k < 10_000_000, "the episode never ended");
    }
    let end = assert_aborted(&mut f, id, "planner lost");
    eprintln!(
        "{k} rogue heartbeats; the episode ended: {}",
        events::text(&end)
    );
    check_recording(
        &f.finished_recording(id),
        Expect {
            outcome: Some(OutcomeResult::Aborted),
            complete: true,
            reason: "planner lost",
            fault: Some("planner lost"),
        },
    );
    drop((publisher, hb));
    drop(node);
    let (ended, leftovers) = f.finish();
    check_everything_received(&ended);
    leftovers.assert_none();
}
