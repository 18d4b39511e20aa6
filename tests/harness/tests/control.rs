//! bilbo-control with two simulated arms, through real processes (issue 5's harness cases).
#![allow(clippy::unwrap_used)]

use std::time::{Duration, Instant};

use bilbo_config::JointLimits;
use bilbo_harness::stack::RecordedSetpoint;
use bilbo_harness::{Stack, quintic_move, read_arm_record, to_samples};
use bilbo_shm_types::trajectory::trajectory_header;
use bilbo_shm_types::{
    CommandCode, EpisodeCommand, JOINTS, Joints, LoopMode, MethodCode, PlanKind, ReplyStatus,
    RobotModelCode,
};
use bilbo_trajectory::{FciChecker, RestTolerance};

const START: Joints = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];
const T: Duration = Duration::from_secs(20);

fn limits() -> (JointLimits, JointLimits) {
    bilbo_config::defaults().unwrap().arm_limits()
}

fn target(delta: f64) -> Joints {
    let mut q = START;
    for j in 0..JOINTS {
        q[j] += delta * if j % 2 == 0 { 1.0 } else { -1.0 };
    }
    q
}

/// A stack with both simulated arms and the control, holding.
fn stack() -> (Stack, usize, usize, usize) {
    let mut s = Stack::new();
    let left = s.spawn_arm("left", &[]);
    let right = s.spawn_arm("right", &[]);
    let control = s.spawn_control(&[]);
    s.wait_holding(T);
    (s, left, right, control)
}

fn publish(s: &mut Stack, plan_id: u64, left: &[Joints], right: &[Joints]) {
    let samples = to_samples(left, right);
    let header = trajectory_header(
        plan_id,
        plan_id,
        samples.len() as u32,
        PlanKind::DynamicPrimitive,
        MethodCode::Opt,
        [RobotModelCode::Fer, RobotModelCode::Fr3],
        left[0],
        right[0],
    );
    s.publish_trajectory(header, &samples);
}

fn execute(s: &mut Stack) -> bilbo_shm_types::EpisodeReply {
    s.command(|id| EpisodeCommand::simple(id, CommandCode::Execute))
}

/// Stops an arm with SIGTERM and returns what it recorded.
fn stop_arm(s: &mut Stack, index: usize, name: &str) -> Vec<RecordedSetpoint> {
    s.proc(index).signal(libc::SIGTERM);
    let status = s.proc(index).wait(T);
    assert!(status.success(), "bilbo-arm {name} exit {status}");
    read_arm_record(&s.path(&format!("record_{name}.csv")))
}

/// Every setpoint the arm received passes the FCI check of its limits (the safety invariant on
/// what left bilbo-control), in seq order with no gap.
fn assert_safe(record: &[RecordedSetpoint], limits: &JointLimits, arm: &str) {
    assert!(!record.is_empty(), "{arm} arm received nothing");
    for w in record.windows(2) {
        assert_eq!(
            w[1].seq,
            w[0].seq + 1,
            "{arm} arm: setpoints out of order or missing"
        );
    }
    let mut checker = FciChecker::at_rest(limits, &record[0].q);
    let mut first = None;
    for (k, r) in record.iter().enumerate() {
        checker.step(&r.q, k, true, &mut |v| {
            if first.is_none() {
                first = Some(v);
            }
        });
    }
    assert!(
        first.is_none(),
        "{arm} arm received a violating setpoint: {first:?}"
    );
}

#[test]
fn a_trajectory_reaches_both_arms_complete_in_order_and_within_the_limits() {
    let (mut s, left_arm, right_arm, control) = stack();
    let (ll, rl) = limits();
    let left = quintic_move(&START, &target(0.15), 1.5);
    let right = quintic_move(&START, &target(-0.15), 1.5);
    // The test's own check of what it sends.
    let rest = RestTolerance::default();
    assert!(bilbo_trajectory::verify(&left, &ll, rest, Some(&START)).passed());
    assert!(bilbo_trajectory::verify(&right, &rl, rest, Some(&START)).passed());

    publish(&mut s, 7, &left, &right);
    let reply = execute(&mut s);
    assert_eq!(
        reply.status,
        ReplyStatus::Accepted.code(),
        "{:?}",
        reply.text.as_str()
    );
    s.wait_for("plan 7 to finish on both arms", T, |s| {
        s.status().is_some_and(|st| {
            st.arms
                .iter()
                .all(|a| a.finished_plan_id == 7 && a.mode == LoopMode::Holding.code())
        })
    });
    // The control ends cleanly on SIGTERM; then the arms write what they received.
    s.proc(control).signal(libc::SIGTERM);
    assert!(s.proc(control).wait(T).success());
    let got_left = stop_arm(&mut s, left_arm, "left");
    let got_right = stop_arm(&mut s, right_arm, "right");
    for (got, sent, limits, arm) in [
        (&got_left, &left, &ll, "left"),
        (&got_right, &right, &rl, "right"),
    ] {
        assert_safe(got, limits, arm);
        let on_plan: Vec<&RecordedSetpoint> = got.iter().filter(|r| r.plan_id == 7).collect();
        assert_eq!(
            on_plan.len(),
            sent.len(),
            "{arm}: every sample of the plan arrived"
        );
        for (k, r) in on_plan.iter().enumerate() {
            assert_eq!(r.sample as usize, k, "{arm}: in order");
            assert_eq!(r.q, sent[k], "{arm}: sample {k} arrived bit for bit");
        }
    }
}

#[test]
fn a_limit_violating_trajectory_is_rejected_before_a_single_setpoint_is_sent() {
    let (mut s, left_arm, right_arm, control) = stack();
    // 0.15 rad in 50 ms: about 5.6 rad/s, beyond every joint's velocity limit.
    let left = quintic_move(&START, &target(0.15), 0.05);
    let right = quintic_move(&START, &target(-0.15), 0.05);
    publish(&mut s, 3, &left, &right);
    let reply = execute(&mut s);
    assert_eq!(reply.status, ReplyStatus::Rejected.code());
    let text = reply.text.as_str().unwrap().to_owned();
    assert!(
        text.contains("rejected before any setpoint was sent"),
        "{text}"
    );
    assert!(
        text.contains("joint"),
        "the rejection names the joint: {text}"
    );
    // A plan that does not start where the arms are is refused too.
    let away = quintic_move(&target(0.05), &target(0.1), 1.0);
    publish(&mut s, 4, &away, &away);
    let reply = execute(&mut s);
    assert_eq!(reply.status, ReplyStatus::Rejected.code());
    s.wait_for("the status to count both rejections", T, |s| {
        s.status().is_some_and(|st| st.rejected == 2)
    });
    assert_eq!(s.status().unwrap().accepted, 0);
    s.proc(control).signal(libc::SIGTERM);
    assert!(s.proc(control).wait(T).success());
    for (i, arm) in [(left_arm, "left"), (right_arm, "right")] {
        let got = stop_arm(&mut s, i, arm);
        assert!(
            got.iter().all(|r| r.plan_id == 0),
            "{arm}: no plan setpoint was sent"
        );
    }
}

#[test]
fn sigterm_mid_motion_stops_both_arms_inside_the_limits() {
    let (mut s, left_arm, right_arm, control) = stack();
    let (ll, rl) = limits();
    let left = quintic_move(&START, &target(0.4), 3.0);
    let right = quintic_move(&START, &target(-0.4), 3.0);
    publish(&mut s, 11, &left, &right);
    assert_eq!(execute(&mut s).status, ReplyStatus::Accepted.code());
    // Mid-motion: fast enough that the stop has real work to do.
    s.wait_for("the arms to be 1 s into the plan", T, |s| {
        s.status()
            .is_some_and(|st| st.arms.iter().all(|a| a.sample > 1000))
    });
    s.proc(control).signal(libc::SIGTERM);
    let status = s.proc(control).wait(T);
    assert!(
        status.success(),
        "bilbo-control exit {status}\n{}",
        s.logs()
    );
    let log = s.proc(control).log_text();
    assert!(log.contains("SIGTERM") || log.contains("Sigterm"), "{log}");
    for (i, arm, limits, sent) in [
        (left_arm, "left", &ll, &left),
        (right_arm, "right", &rl, &right),
    ] {
        let got = stop_arm(&mut s, i, arm);
        assert_safe(&got, limits, arm);
        let on_plan = got.iter().filter(|r| r.plan_id == 11).count();
        assert!(
            on_plan > 1000 && on_plan < sent.len(),
            "{arm}: stopped mid-plan ({on_plan})"
        );
        // The last setpoints are at rest.
        let n = got.len();
        for j in 0..JOINTS {
            let v = (got[n - 1].q[j] - got[n - 2].q[j]) * 1000.0;
            assert!(
                v.abs() < 1e-6,
                "{arm} joint {}: still moving at {v} rad/s",
                j + 1
            );
        }
    }
}

#[test]
fn kill_9_of_one_arm_stops_the_other() {
    let (mut s, left_arm, right_arm, control) = stack();
    let (_, rl) = limits();
    let left = quintic_move(&START, &target(0.4), 3.0);
    let right = quintic_move(&START, &target(-0.4), 3.0);
    publish(&mut s, 5, &left, &right);
    assert_eq!(execute(&mut s).status, ReplyStatus::Accepted.code());
    s.wait_for("the arms to be 1 s into the plan", T, |s| {
        s.status()
            .is_some_and(|st| st.arms.iter().all(|a| a.sample > 1000))
    });
    s.proc(left_arm).signal(libc::SIGKILL);
    let _ = s.proc(left_arm).wait(T);
    s.wait_for(
        "the control to latch the stale left arm and stop the right",
        T,
        |s| {
            s.status().is_some_and(|st| {
                st.last_fault
                    .as_str()
                    .is_some_and(|f| f.contains("left arm state is stale"))
                    && st.arms[1].mode == LoopMode::Holding.code()
                    && st.arms[1].stops >= 1
            })
        },
    );
    assert!(s.proc(control).running(), "the daemon keeps running");
    let got = stop_arm(&mut s, right_arm, "right");
    assert_safe(&got, &rl, "right");
    let on_plan = got.iter().filter(|r| r.plan_id == 5).count();
    assert!(
        on_plan < right.len(),
        "the right arm did not finish the plan alone"
    );
}

#[test]
fn the_daemon_restarted_after_kill_9_comes_up_cleanly() {
    let (mut s, _left, _right, control) = stack();
    s.proc(control).signal(libc::SIGKILL);
    let _ = s.proc(control).wait(T);
    // `status()` opens and lets go each time, as bilboctl does, so the test never keeps the dead
    // daemon's status service alive.
    let restarted = Instant::now();
    let again = s.spawn_control(&[]);
    s.wait_for("the restarted daemon's first status report", T, |s| {
        s.status().is_some_and(|st| {
            st.pid == s.proc(again).pid()
                && st.arms.iter().all(|a| a.mode != LoopMode::Starting.code())
        })
    });
    eprintln!(
        "restart after kill -9: first status with both arm loops running after {:?} (not asserted: \
         wall-clock; see the bench)",
        restarted.elapsed()
    );
    let st = s.status().unwrap();
    // The arms lost the setpoint stream for the restart's duration: with more than 20 lost
    // packets the (simulated) controller stops with communication_constraints_violation, as the
    // real one would, and the restarted daemon reports it instead of driving a faulted arm.
    let fault = st.last_fault.as_str().unwrap_or_default().to_owned();
    assert!(
        fault.is_empty() || fault.contains("reports errors"),
        "unexpected fault after restart: {fault}"
    );
    s.proc(again).signal(libc::SIGTERM);
    assert!(s.proc(again).wait(T).success());
}

/// A stack started for one bag and simulated state (`bilboctl up --bag A --state hard` hands
/// both to the control) refuses episodes asking for another, naming both and the fix; the
/// stack's own bag and state (any case) are accepted.
#[test]
fn episodes_for_another_bag_or_state_than_the_stacks_are_refused() {
    use bilbo_shm_types::{EpisodeMode, InitialState, Name};
    let mut s = Stack::new();
    s.spawn_arm("left", &[]);
    s.spawn_arm("right", &[]);
    s.spawn_control(&["--bag", "A", "--sim-state", "hard"]);
    s.wait_holding(T);
    let mut start = |bag: &str, state| {
        let bag = Name::new(bag).unwrap();
        let reply = s.command(|id| {
            EpisodeCommand::start(id, bag, state, EpisodeMode::Bilbo, MethodCode::Opt)
        });
        (reply.status, reply.text.as_str().unwrap().to_owned())
    };
    let rejected = |(status, text): (u8, String)| {
        assert_eq!(status, ReplyStatus::Rejected.code(), "{text}");
        text
    };
    let other_bag = rejected(start("B", InitialState::Hard));
    assert!(
        other_bag.contains("measures bag A, not B") && other_bag.contains("bilboctl up --bag B"),
        "{other_bag}"
    );
    let other_state = rejected(start("A", InitialState::Easy));
    assert!(
        other_state.contains("in the hard state, not easy") && other_state.contains("--state easy"),
        "{other_state}"
    );
    let (status, own) = start("a", InitialState::Hard);
    assert_eq!(status, ReplyStatus::Accepted.code(), "{own}");
    let abort = s.command(|id| EpisodeCommand::simple(id, CommandCode::Abort));
    assert_eq!(abort.status, ReplyStatus::Accepted.code());
}
